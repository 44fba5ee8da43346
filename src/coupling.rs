//! The monolithic coupling of surface tension with incompressibility (SPEC §7, paper
//! eqs. 18–24): one linear system for the pressure, the codim-1/2 velocities and one impulse per
//! constraint face.
//!
//! Definitions (SPEC §7). A **fluid cell** holds a codim-0 particle ([`Domain`]). A
//! **constraint face** is an open face (`θ > 0`) next to a fluid cell whose control volume
//! (the `Δx` cube centred on it) holds a codim-1/2 particle. `J` interpolates particle velocity
//! components to faces with trilinear weights normalised per face (`Σ_p w̃_fp = 1`, so the
//! impulse a face takes from the grid is exactly what its particles receive: momentum is
//! conserved). The constraint (eq. 18) is `v_f = (J u)_f` on constraint faces.
//!
//! Unknowns, in this order: `q = Δt p / ρ` (m²/s) per fluid cell (as in
//! [`crate::grid::projection`]), `u` (m/s, three per codim-1/2 particle, `3i + a`), and
//! `μ_f = λ_f / M_f` (m/s) per constraint face, the impulse `λ_f` (kg·m/s) over the face mass
//! `M_f = ρ Δx³`. The grid velocity after the solve is `v = v** − G q + μ` (with `μ` on
//! constraint faces only) and the particles' momentum is
//! `M u = M u** + Δt f̄ + L̄ u − Jᵀ M_f μ`. Rows, each in m/s (eq. 24 up to row scaling):
//! ```text
//! cell c:     Δx (A q)_c + Δx (D μ)_c                   = Δx (t_c − (D v**)_c)
//! particle p: ((L̄ − M) u)_p / m_p − (M_f / m_p)(Jᵀ μ)_p = −Δt f̄_p / m_p − u**_p
//! face f:     −(G q)_f + μ_f − (J u)_f                  = −v**_f
//! ```
//! with `A = −D G` the projection's matrix, `D` the θ-weighted divergence and `t` the volume
//! correction's divergence target. The system is not symmetric (the MLS `L` is not); the paper
//! solves it with BiCGSTAB and incomplete LU (`bicgstab-ilu0` here).

use crate::forces::surface_tension::SurfaceSystem;
use crate::grid::projection::{divergence, CellLabel, Domain};
use crate::grid::MacGrid;
use crate::solver::{CsrMatrix, SolveError, SolveInfo};
use nalgebra::Vector3;
use std::path::Path;

/// The codim-1/2 side of a coupled projection.
pub struct Coupling<'a> {
    /// `L̄`, `f̄`, masses over the codim-1/2 subset.
    pub surface: &'a SurfaceSystem,
    /// Subset positions `xⁿ` (m), for `J`.
    pub x: &'a [Vector3<f64>],
    /// Subset velocities: `u**` on entry, `uⁿ⁺¹` after the solve (m/s).
    pub u: &'a mut [Vector3<f64>],
    /// Keep the assembled system (for `codim run --dump-system`).
    pub keep_system: bool,
    /// The system, when `keep_system` was set.
    pub kept: Option<CoupledSystem>,
    /// Constraint faces of the last solve.
    pub constraint_faces: usize,
    /// Pressure `p = ρ q / Δt` (Pa) per grid cell after the solve (0 outside fluid cells).
    pub pressure: Vec<f64>,
    /// Outward unit normals of a volume's skin (subset order; zero for others). When given,
    /// faces between a fluid and an air cell place the free surface where the skin is
    /// (ghost-fluid, Gibou et al. 2002): their pressure gradient is `1/θ` times steeper and
    /// their mass `θ ρ Δx³`, `θ = φ_c / (φ_c − φ_a)` from the skin's signed distance `φ`
    /// (clamped to [0.1, 1]).
    pub skin_normals: Option<&'a [Vector3<f64>]>,
    /// Set by [`crate::grid::step::step_coupled`]: the grid velocity's change through the
    /// solve, `vⁿ⁺¹ − v**` per face (m/s), extrapolated like the velocity, for the skin's FLIP
    /// update.
    pub grid_change: Option<[Vec<f64>; 3]>,
    /// Ask for [`Coupling::grid_change`] (a copy of the grid velocity and one more
    /// extrapolation per step; off by default).
    pub want_grid_change: bool,
}

impl<'a> Coupling<'a> {
    /// A coupling of `surface` at subset positions `x` with subset velocities `u` (`u**`).
    pub fn new(
        surface: &'a SurfaceSystem,
        x: &'a [Vector3<f64>],
        u: &'a mut [Vector3<f64>],
    ) -> Self {
        Self {
            surface,
            x,
            u,
            keep_system: false,
            kept: None,
            constraint_faces: 0,
            pressure: Vec::new(),
            skin_normals: None,
            grid_change: None,
            want_grid_change: false,
        }
    }
}

/// An assembled coupled system.
#[derive(Debug, Clone)]
pub struct CoupledSystem {
    /// The matrix (rows as in the module docs).
    pub matrix: CsrMatrix,
    /// Right-hand side.
    pub rhs: Vec<f64>,
    /// The solution found.
    pub solution: Vec<f64>,
    /// Fluid-cell unknowns (first block).
    pub cells: usize,
    /// Velocity unknowns `3 n` (second block).
    pub velocities: usize,
    /// Constraint faces (last block).
    pub faces: usize,
}

impl CoupledSystem {
    /// Write `matrix.mtx`, `rhs.mtx`, `solution.mtx` and `layout.json` into `dir`.
    ///
    /// # Errors
    /// I/O errors.
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        crate::io::mtx::write_matrix(&dir.join("matrix.mtx"), &self.matrix.to_sprs())?;
        crate::io::mtx::write_vector(&dir.join("rhs.mtx"), &self.rhs)?;
        crate::io::mtx::write_vector(&dir.join("solution.mtx"), &self.solution)?;
        let layout = serde_json::json!({
            "rows": self.rhs.len(),
            "blocks": [
                {"name": "pressure q = dt p / rho (m^2/s), one per fluid cell", "start": 0, "len": self.cells},
                {"name": "codim-1/2 velocity (m/s), 3 per particle", "start": self.cells, "len": self.velocities},
                {"name": "constraint impulse mu = lambda / M_f (m/s), one per face", "start": self.cells + self.velocities, "len": self.faces},
            ],
            "symmetric": false,
            "solved_with": "numerics.coupled_solver (default bicgstab-ilu0)",
        });
        crate::io::write_json(&dir.join("layout.json"), &layout)
    }
}

/// `(i, j, k)` of flat face `f` of component `a`.
fn face_ijk(grid: &MacGrid, a: usize, f: usize) -> [usize; 3] {
    let d = grid.face_dims(a);
    [f % d[0], (f / d[0]) % d[1], f / (d[0] * d[1])]
}

/// Solve the coupled system and apply it: `grid.u` becomes `v = v** − G q + μ` and `c.u`
/// becomes `uⁿ⁺¹`. `target` is the divergence target per cell (1/s, `None` = 0), `density`
/// ρ (kg/m³), `dt` Δt (s), `solver` a [`by_name`] name, `tol` its relative tolerance.
///
/// # Errors
/// [`SolveError`] from the solve; then neither the particles nor the pressure part of the grid
/// are changed (solid faces are zeroed first, as in the plain projection).
#[allow(clippy::too_many_arguments)]
pub fn solve_coupled(
    grid: &mut MacGrid,
    dom: &Domain,
    target: Option<&[f64]>,
    c: &mut Coupling<'_>,
    density: f64,
    dt: f64,
    solver: &str,
    tol: f64,
) -> Result<SolveInfo, SolveError> {
    let dx = grid.dx;
    for a in 0..3 {
        for (u, &t) in grid.u[a].iter_mut().zip(&dom.theta[a]) {
            if t == 0.0 {
                *u = 0.0;
            }
        }
    }
    let mut cell_unknown = vec![usize::MAX; dom.label.len()];
    let mut nc = 0;
    for (i, l) in dom.label.iter().enumerate() {
        if *l == CellLabel::Fluid {
            cell_unknown[i] = nc;
            nc += 1;
        }
    }
    let ns = c.surface.rows.len();
    let nv = 3 * ns;
    // Constraint faces: the face nearest each particle (its control volume holds it), per
    // component, if open and next to a fluid cell.
    let mut face_unknown: [Vec<usize>; 3] = [
        vec![usize::MAX; grid.u[0].len()],
        vec![usize::MAX; grid.u[1].len()],
        vec![usize::MAX; grid.u[2].len()],
    ];
    let mut faces: Vec<(usize, usize)> = Vec::new();
    let mut stencils = Vec::with_capacity(ns);
    for xp in c.x {
        let st: [Option<crate::grid::Stencil8>; 3] = std::array::from_fn(|a| grid.stencil(a, xp));
        for (a, s) in st.iter().enumerate() {
            let Some(s) = s else { continue };
            let best = (0..8).fold(0, |b, k| if s.w[k] > s.w[b] { k } else { b });
            let f = s.idx[best];
            if face_unknown[a][f] == usize::MAX
                && dom.theta[a][f] > 0.0
                && dom.touches_fluid(grid, a, face_ijk(grid, a, f))
            {
                face_unknown[a][f] = faces.len();
                faces.push((a, f));
            }
        }
        stencils.push(st);
    }
    let nf = faces.len();
    c.constraint_faces = nf;
    // J: per constraint face, (particle, weight), normalised.
    let mut jrows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); nf];
    for (p, st) in stencils.iter().enumerate() {
        for (a, s) in st.iter().enumerate() {
            let Some(s) = s else { continue };
            for k in 0..8 {
                let l = face_unknown[a][s.idx[k]];
                if l != usize::MAX && s.w[k] > 0.0 {
                    jrows[l].push((p, s.w[k]));
                }
            }
        }
    }
    for row in &mut jrows {
        let sum: f64 = row.iter().map(|e| e.1).sum();
        for e in row.iter_mut() {
            e.1 /= sum;
        }
    }
    // Ghost-fluid fractions on fluid–air faces (1 elsewhere, or without skin normals).
    let mut ghost: [Vec<f64>; 3] = [
        vec![1.0; grid.u[0].len()],
        vec![1.0; grid.u[1].len()],
        vec![1.0; grid.u[2].len()],
    ];
    if let Some(normals) = c.skin_normals {
        ghost_fractions(grid, dom, c.x, normals, &mut ghost);
    }
    let n = nc + nv + nf;
    let (qo, uo, mo) = (0, nc, nc + nv);
    let mut trip: Vec<(usize, usize, f64)> =
        Vec::with_capacity(7 * nc + 3 * c.surface.lbar.nnz() + 16 * nf);
    let mut rhs = vec![0.0; n];
    // Cell rows.
    let div = divergence(grid, dom);
    let nn = grid.n;
    for kz in 0..nn[2] {
        for j in 0..nn[1] {
            for i in 0..nn[0] {
                let cell = grid.cell_index(i, j, kz);
                let row = cell_unknown[cell];
                if row == usize::MAX {
                    continue;
                }
                rhs[qo + row] = dx * (target.map_or(0.0, |t| t[cell]) - div[cell]);
                let idx = [i, j, kz];
                let mut diag = 0.0;
                for a in 0..3 {
                    for up in [false, true] {
                        let mut fi = idx;
                        if up {
                            fi[a] += 1;
                        }
                        let f = grid.face_index(a, fi[0], fi[1], fi[2]);
                        let t = dom.theta[a][f];
                        if t == 0.0 {
                            continue;
                        }
                        let gdx = ghost[a][f] * dx;
                        diag += t / gdx;
                        let nb = if up {
                            (idx[a] + 1 < nn[a]).then(|| {
                                let mut q = idx;
                                q[a] += 1;
                                grid.cell_index(q[0], q[1], q[2])
                            })
                        } else {
                            (idx[a] > 0).then(|| {
                                let mut q = idx;
                                q[a] -= 1;
                                grid.cell_index(q[0], q[1], q[2])
                            })
                        };
                        if let Some(nb) = nb {
                            if cell_unknown[nb] != usize::MAX {
                                trip.push((qo + row, qo + cell_unknown[nb], -t / gdx));
                            }
                        }
                        let l = face_unknown[a][f];
                        if l != usize::MAX {
                            trip.push((qo + row, mo + l, if up { t } else { -t }));
                        }
                    }
                }
                trip.push((qo + row, qo + row, diag));
            }
        }
    }
    // Particle rows.
    let mf0 = density * dx * dx * dx;
    let mut jt: Vec<Vec<(usize, f64)>> = vec![Vec::new(); ns];
    for (l, row) in jrows.iter().enumerate() {
        for &(p, w) in row {
            jt[p].push((l, w));
        }
    }
    let sys = c.surface;
    for p in 0..ns {
        for a in 0..3 {
            let r = uo + 3 * p + a;
            if sys.fixed[p] {
                trip.push((r, r, 1.0));
                rhs[r] = c.u[p][a];
                continue;
            }
            let m = sys.mass[p];
            trip.push((r, r, -1.0));
            let (cols, vals) = sys.lbar.row(p);
            for (&q, &v) in cols.iter().zip(vals) {
                trip.push((r, uo + 3 * q as usize + a, v / m));
            }
            for &(l, w) in &jt[p] {
                let (fa, ff) = faces[l];
                if fa == a {
                    trip.push((r, mo + l, -mf0 * ghost[fa][ff] / m * w));
                }
            }
            rhs[r] = -dt * sys.fbar[p][a] / m - c.u[p][a];
        }
    }
    // Constraint rows.
    for (l, &(a, f)) in faces.iter().enumerate() {
        let r = mo + l;
        let (lo, hi) = grid.face_cells(a, face_ijk(grid, a, f));
        let gdx = ghost[a][f] * dx;
        if let Some(hi) = hi.filter(|&h| cell_unknown[h] != usize::MAX) {
            trip.push((r, qo + cell_unknown[hi], -1.0 / gdx));
        }
        if let Some(lo) = lo.filter(|&h| cell_unknown[h] != usize::MAX) {
            trip.push((r, qo + cell_unknown[lo], 1.0 / gdx));
        }
        trip.push((r, r, 1.0));
        for &(p, w) in &jrows[l] {
            trip.push((r, uo + 3 * p + a, -w));
        }
        rhs[r] = -grid.u[a][f];
    }
    let matrix = CsrMatrix::from_triplets(n, n, &trip)?;
    let mut sol = vec![0.0; n];
    for p in 0..ns {
        for a in 0..3 {
            sol[uo + 3 * p + a] = c.u[p][a];
        }
    }
    // A stagnating BiCGSTAB falls back to the direct LU (measured: at 24 cells across,
    // BiCGSTAB-ILU(0) to 1e-6 stagnated at step 240 of a Rayleigh run).
    let info = crate::solver::solve_with_fallback(solver, tol, &matrix, &rhs, &mut sol)?;
    // Apply: v = v** − G q + μ.
    let qv = |cell: Option<usize>| {
        cell.and_then(|cc| (cell_unknown[cc] != usize::MAX).then(|| sol[qo + cell_unknown[cc]]))
            .unwrap_or(0.0)
    };
    for a in 0..3 {
        let d = grid.face_dims(a);
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..d[0] {
                    let f = grid.face_index(a, i, j, k);
                    if dom.theta[a][f] == 0.0 || !dom.touches_fluid(grid, a, [i, j, k]) {
                        continue;
                    }
                    let (lo, hi) = grid.face_cells(a, [i, j, k]);
                    grid.u[a][f] -= (qv(hi) - qv(lo)) / (ghost[a][f] * dx);
                    let l = face_unknown[a][f];
                    if l != usize::MAX {
                        grid.u[a][f] += sol[mo + l];
                    }
                }
            }
        }
    }
    for p in 0..ns {
        c.u[p] = Vector3::new(sol[uo + 3 * p], sol[uo + 3 * p + 1], sol[uo + 3 * p + 2]);
    }
    c.pressure = cell_unknown
        .iter()
        .map(|&k| {
            if k == usize::MAX {
                0.0
            } else {
                density * sol[qo + k] / dt
            }
        })
        .collect();
    if c.keep_system {
        c.kept = Some(CoupledSystem {
            matrix,
            rhs,
            solution: sol,
            cells: nc,
            velocities: nv,
            faces: nf,
        });
    }
    Ok(info)
}

/// Ghost-fluid fractions `θ` of the faces between a fluid and an air cell, from the skin's
/// signed distance `φ(x) = (x − x_p)·n_p` to the nearest skin particle `p` within `1.5 Δx`
/// (m, > 0 outside the liquid). Faces without a skin particle near both cell centres keep 1.
fn ghost_fractions(
    grid: &MacGrid,
    dom: &Domain,
    xs: &[Vector3<f64>],
    normals: &[Vector3<f64>],
    ghost: &mut [Vec<f64>; 3],
) {
    use crate::neighbors::{CellGrid, NeighborSearch};
    let skin: Vec<usize> = (0..xs.len())
        .filter(|&i| normals[i] != Vector3::zeros())
        .collect();
    if skin.is_empty() {
        return;
    }
    let pts: Vec<Vector3<f64>> = skin.iter().map(|&i| xs[i]).collect();
    let search = CellGrid::new(&pts, grid.dx);
    let radius = 1.5 * grid.dx;
    let mut nb = Vec::new();
    let mut phi = |x: &Vector3<f64>| -> Option<f64> {
        nb.clear();
        search.within(x, radius, &mut nb);
        let k = nb.iter().copied().min_by(|&a, &b| {
            (pts[a] - x)
                .norm_squared()
                .total_cmp(&(pts[b] - x).norm_squared())
        })?;
        Some((x - pts[k]).dot(&normals[skin[k]]))
    };
    let centre = |cell: usize| {
        let n = grid.n;
        let (i, j, k) = (cell % n[0], (cell / n[0]) % n[1], cell / (n[0] * n[1]));
        grid.origin + Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * grid.dx
    };
    for a in 0..3 {
        let d = grid.face_dims(a);
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..d[0] {
                    let f = grid.face_index(a, i, j, k);
                    if dom.theta[a][f] == 0.0 {
                        continue;
                    }
                    let (lo, hi) = grid.face_cells(a, [i, j, k]);
                    let (Some(lo), Some(hi)) = (lo, hi) else {
                        continue;
                    };
                    let (fl, al) = (dom.label[lo], dom.label[hi]);
                    let (liquid, air) = match (fl, al) {
                        (CellLabel::Fluid, CellLabel::Air) => (lo, hi),
                        (CellLabel::Air, CellLabel::Fluid) => (hi, lo),
                        _ => continue,
                    };
                    let (Some(pl), Some(pa)) = (phi(&centre(liquid)), phi(&centre(air))) else {
                        continue;
                    };
                    let t = if pl < 0.0 && pa > 0.0 {
                        pl / (pl - pa)
                    } else if pl >= 0.0 {
                        0.0
                    } else {
                        1.0
                    };
                    ghost[a][f] = t.clamp(0.1, 1.0);
                }
            }
        }
    }
}
