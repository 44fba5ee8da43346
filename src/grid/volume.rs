//! Particle volume on the grid and the volume correction (paper §5; our addition for the
//! particle drift of FLIP): the fill `r_c` of each cell, two volume estimates, and the
//! divergence target that lets over-full cells re-expand.

use super::mac::{Lattice, MacGrid};
use super::projection::{faces, CellLabel, Domain};
use nalgebra::Vector3;

/// Particle volume per cell relative to the cell's volume, `r_c = Σ_p V_p w_cp / Δx³`, with
/// `V_p = m_p / ρ` (m³) and trilinear weights `w_cp` on cell centres (a stencil reaching past
/// the grid is clamped to the boundary cells, so `Σ_c r_c Δx³ = Σ_p V_p` exactly). `r_c = 1`
/// is a cell at rest density; `r_c > 1` a compressed one.
pub fn cell_fill(grid: &Lattice, x: &[Vector3<f64>], m: &[f64], density: f64) -> Vec<f64> {
    let n = grid.n;
    let mut r = vec![0.0; n[0] * n[1] * n[2]];
    let inv = 1.0 / (density * grid.dx.powi(3));
    for (p, mp) in x.iter().zip(m) {
        let s = (p - grid.origin) / grid.dx - Vector3::repeat(0.5);
        if !s.iter().all(|v| v.is_finite()) {
            continue;
        }
        let mut base = [0isize; 3];
        let mut f = [0.0; 3];
        for a in 0..3 {
            let fl = s[a].floor();
            base[a] = fl as isize;
            f[a] = s[a] - fl;
        }
        for c in 0..8 {
            let o = [c & 1, (c >> 1) & 1, (c >> 2) & 1];
            let mut w = mp * inv;
            let mut idx = [0usize; 3];
            for a in 0..3 {
                w *= if o[a] == 1 { f[a] } else { 1.0 - f[a] };
                idx[a] = (base[a] + o[a] as isize).clamp(0, n[a] as isize - 1) as usize;
            }
            r[grid.cell_index(idx[0], idx[1], idx[2])] += w;
        }
    }
    r
}

/// Fluid volume estimates (m³) from [`cell_fill`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VolumeEstimate {
    /// `Σ_c min(r_c, 1) Δx³`: the volume the particles fill at rest density, less what
    /// compression has lost (blind to gaps).
    pub filled: f64,
    /// `Δx³ · #{c : r_c ≥ ½}`: the volume inside the half-full iso-surface of the fill, which
    /// shrinks under compression and grows when gaps open; stray spray particles (each a small
    /// fraction of a cell) do not count, unlike a count of cells holding a particle.
    pub half_full: f64,
}

/// Both [`VolumeEstimate`]s for particles `x` (m) of mass `m` (kg) at rest density `density`.
pub fn volume_estimate(
    grid: &Lattice,
    x: &[Vector3<f64>],
    m: &[f64],
    density: f64,
) -> VolumeEstimate {
    let fill = cell_fill(grid, x, m, density);
    let cv = grid.dx.powi(3);
    VolumeEstimate {
        filled: fill.iter().map(|r| r.min(1.0)).sum::<f64>() * cv,
        half_full: fill.iter().filter(|r| **r >= 0.5).count() as f64 * cv,
    }
}

/// The volume correction's divergence target (1/s) per cell: `κ (r_c − 1)/Δt` where the
/// cell is over-full (`r_c > 1`), or under-full and interior; 0 elsewhere. Interior means that
/// the cell and its six face neighbours are fluid cells whose faces inside the grid are all
/// fully open (measured: counting diagonal neighbours too keeps fewer cells and lets the dam
/// break lose 5.3% instead of 3.7%). Surface and cut cells are partly empty by nature and are never pulled together; interior ones are,
/// so gaps that FLIP noise opens close again.
pub fn volume_target(grid: &MacGrid, dom: &Domain, fill: &[f64], kappa: f64, dt: f64) -> Vec<f64> {
    let n = grid.n;
    let mut clean = vec![false; fill.len()];
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let c = grid.cell_index(i, j, k);
                let idx = [i, j, k];
                clean[c] = dom.label[c] == CellLabel::Fluid
                    && faces(grid, i, j, k).iter().all(|&(a, lo, hi)| {
                        (idx[a] == 0 || dom.theta[a][lo] == 1.0)
                            && (idx[a] + 1 == n[a] || dom.theta[a][hi] == 1.0)
                    });
            }
        }
    }
    let mut t = vec![0.0; fill.len()];
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let c = grid.cell_index(i, j, k);
                if dom.label[c] != CellLabel::Fluid {
                    continue;
                }
                let r = fill[c];
                let interior = || {
                    let idx = [i, j, k];
                    clean[c]
                        && (0..3).all(|a| {
                            let mut ok = true;
                            for q in [idx[a].wrapping_sub(1), idx[a] + 1] {
                                if q < n[a] {
                                    let mut nb = idx;
                                    nb[a] = q;
                                    ok &= clean[grid.cell_index(nb[0], nb[1], nb[2])];
                                }
                            }
                            ok
                        })
                };
                if r > 1.0 || (r < 1.0 && interior()) {
                    t[c] = kappa * (r - 1.0) / dt;
                }
            }
        }
    }
    t
}
