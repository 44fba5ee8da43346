//! Free-surface pressure projection on the MAC grid (SPEC §5 step 7 without the coupling),
//! with solid walls as fractional face openings (cut cells, in the style of Batty et al. 2007).
//!
//! Unknowns are `p̄ = Δt p / ρ` (m²/s) in fluid cells; air cells hold `p̄ = 0` (free surface).
//! With open fractions `θ_f ∈ [0, 1]` (1 = fully open, 0 = solid), the discrete divergence of a
//! cell is `div_c = Σ_a (θ u)_{c+a} − (θ u)_{c−a}` over `dx`, the system is
//! `Σ_f θ_f (p̄_c − p̄_n) / dx² = −div_c` (SPD: `θ` is shared by the two cells of a face), and the
//! update is `u_f ← u_f − (p̄_+ − p̄_−)/dx` on faces with `θ_f > 0`; faces with `θ_f = 0` take
//! the solid's velocity (0 here).
//!
//! Face fractions: `θ_f = clamp(½ + φ(x_f)/dx, 0, 1)` from a solid signed distance `φ` (> 0
//! outside the solid) sampled at the face centre — a first-order stand-in for Batty's exact
//! area fractions, which are on the list. Designed so the coupling of SPEC §7 can add
//! constraint faces and impulse unknowns as extra rows and columns of the same system.

use super::mac::MacGrid;
use crate::solver::{by_name, CsrMatrix, LinearSolverExt, Params, SolveError, SolveInfo};
use nalgebra::Vector3;

/// A solid signed distance `φ(x)` (m), positive outside the solid.
pub type SolidPhi<'a> = &'a dyn Fn(&Vector3<f64>) -> f64;

/// What a cell holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellLabel {
    /// Contains codim-0 particles: a pressure unknown.
    Fluid,
    /// Empty: `p = 0`.
    Air,
    /// Inside a solid.
    Solid,
}

/// Cell labels and face fractions for one projection.
#[derive(Debug, Clone)]
pub struct Domain {
    /// Label per cell, `i + nx (j + ny k)`.
    pub label: Vec<CellLabel>,
    /// Open fraction per face, per component (same layout as [`MacGrid::u`]).
    pub theta: [Vec<f64>; 3],
}

impl Domain {
    /// Label cells from particle positions (a cell with a particle is fluid, unless it is
    /// solid) and compute face fractions from `solid_phi` (m, > 0 outside solids; `None` = no
    /// solids). The outer boundary of the grid is a solid wall.
    pub fn new(
        grid: &MacGrid,
        particles: &[Vector3<f64>],
        solid_phi: Option<SolidPhi<'_>>,
    ) -> Self {
        let n = grid.n;
        let cell = |i: usize, j: usize, k: usize| i + n[0] * (j + n[1] * k);
        let mut label = vec![CellLabel::Air; n[0] * n[1] * n[2]];
        let centre = |i: usize, j: usize, k: usize| {
            grid.origin + Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * grid.dx
        };
        for x in particles {
            let s = (x - grid.origin) / grid.dx;
            if s.iter().all(|v| *v >= 0.0)
                && (s.x as usize) < n[0]
                && (s.y as usize) < n[1]
                && (s.z as usize) < n[2]
            {
                label[cell(s.x as usize, s.y as usize, s.z as usize)] = CellLabel::Fluid;
            }
        }
        let mut theta = [
            vec![0.0; grid.u[0].len()],
            vec![0.0; grid.u[1].len()],
            vec![0.0; grid.u[2].len()],
        ];
        for a in 0..3 {
            let d = grid.face_dims(a);
            for k in 0..d[2] {
                for j in 0..d[1] {
                    for i in 0..d[0] {
                        let f = grid.face_index(a, i, j, k);
                        let idx = [i, j, k];
                        // Faces on the outer boundary are walls.
                        if idx[a] == 0 || idx[a] == n[a] {
                            continue;
                        }
                        theta[a][f] = match solid_phi {
                            Some(phi) => (0.5 + phi(&grid.face_position(a, i, j, k)) / grid.dx)
                                .clamp(0.0, 1.0),
                            None => 1.0,
                        };
                    }
                }
            }
        }
        if let Some(phi) = solid_phi {
            for k in 0..n[2] {
                for j in 0..n[1] {
                    for i in 0..n[0] {
                        if phi(&centre(i, j, k)) < 0.0 {
                            label[cell(i, j, k)] = CellLabel::Solid;
                        }
                    }
                }
            }
        }
        // A face between a fluid or air cell and a solid cell is closed: the solid cell holds
        // no pressure, and treating it as air would drain the fluid into the wall.
        if solid_phi.is_some() {
            for a in 0..3 {
                let d = grid.face_dims(a);
                for k in 0..d[2] {
                    for j in 0..d[1] {
                        for i in 0..d[0] {
                            let (lo, hi) = grid.face_cells(a, [i, j, k]);
                            let solid =
                                |c: Option<usize>| c.is_some_and(|c| label[c] == CellLabel::Solid);
                            if solid(lo) || solid(hi) {
                                theta[a][grid.face_index(a, i, j, k)] = 0.0;
                            }
                        }
                    }
                }
            }
        }
        Self { label, theta }
    }
}

impl Domain {
    /// Is either cell of face `idx` of component `a` a fluid cell?
    pub fn touches_fluid(&self, grid: &MacGrid, a: usize, idx: [usize; 3]) -> bool {
        let (lo, hi) = grid.face_cells(a, idx);
        [lo, hi]
            .iter()
            .any(|c| c.is_some_and(|c| self.label[c] == CellLabel::Fluid))
    }
}

/// Face indices around cell `(i, j, k)`: `(component, low face, high face)`.
fn faces(grid: &MacGrid, i: usize, j: usize, k: usize) -> [(usize, usize, usize); 3] {
    [
        (
            0,
            grid.face_index(0, i, j, k),
            grid.face_index(0, i + 1, j, k),
        ),
        (
            1,
            grid.face_index(1, i, j, k),
            grid.face_index(1, i, j + 1, k),
        ),
        (
            2,
            grid.face_index(2, i, j, k),
            grid.face_index(2, i, j, k + 1),
        ),
    ]
}

/// `div_c` (1/s) in every cell.
pub fn divergence(grid: &MacGrid, dom: &Domain) -> Vec<f64> {
    let n = grid.n;
    let mut div = vec![0.0; n[0] * n[1] * n[2]];
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let mut s = 0.0;
                for (a, lo, hi) in faces(grid, i, j, k) {
                    s += dom.theta[a][hi] * grid.u[a][hi] - dom.theta[a][lo] * grid.u[a][lo];
                }
                div[i + n[0] * (j + n[1] * k)] = s / grid.dx;
            }
        }
    }
    div
}

/// Project `grid.u` to be divergence-free in fluid cells, solving with `solver` (a name for
/// [`crate::solver::by_name`], e.g. `cg-mic0`) to relative tolerance `tol`.
///
/// # Errors
/// [`SolveError`] from the linear solve (for instance a closed container with no air, whose
/// pressure is defined only up to a constant, may fail to converge).
pub fn project(
    grid: &mut MacGrid,
    dom: &Domain,
    solver: &str,
    tol: f64,
) -> Result<SolveInfo, SolveError> {
    let n = grid.n;
    let cell = |i: usize, j: usize, k: usize| i + n[0] * (j + n[1] * k);
    let mut unknown = vec![usize::MAX; dom.label.len()];
    let mut count = 0;
    for (c, l) in dom.label.iter().enumerate() {
        if *l == CellLabel::Fluid {
            unknown[c] = count;
            count += 1;
        }
    }
    // Solid faces take the solid velocity.
    for a in 0..3 {
        for (u, &t) in grid.u[a].iter_mut().zip(&dom.theta[a]) {
            if t == 0.0 {
                *u = 0.0;
            }
        }
    }
    if count == 0 {
        return Ok(SolveInfo::default());
    }
    let div = divergence(grid, dom);
    let inv_dx2 = 1.0 / (grid.dx * grid.dx);
    let mut trip = Vec::with_capacity(count * 7);
    let mut rhs = vec![0.0; count];
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let c = cell(i, j, k);
                let Some(row) = (unknown[c] != usize::MAX).then_some(unknown[c]) else {
                    continue;
                };
                rhs[row] = -div[c];
                let mut diag = 0.0;
                let nbrs = [
                    (
                        0,
                        grid.face_index(0, i, j, k),
                        i.checked_sub(1).map(|i| cell(i, j, k)),
                    ),
                    (
                        0,
                        grid.face_index(0, i + 1, j, k),
                        (i + 1 < n[0]).then(|| cell(i + 1, j, k)),
                    ),
                    (
                        1,
                        grid.face_index(1, i, j, k),
                        j.checked_sub(1).map(|j| cell(i, j, k)),
                    ),
                    (
                        1,
                        grid.face_index(1, i, j + 1, k),
                        (j + 1 < n[1]).then(|| cell(i, j + 1, k)),
                    ),
                    (
                        2,
                        grid.face_index(2, i, j, k),
                        k.checked_sub(1).map(|k| cell(i, j, k)),
                    ),
                    (
                        2,
                        grid.face_index(2, i, j, k + 1),
                        (k + 1 < n[2]).then(|| cell(i, j, k + 1)),
                    ),
                ];
                for (a, f, nb) in nbrs {
                    let t = dom.theta[a][f];
                    if t == 0.0 {
                        continue;
                    }
                    diag += t * inv_dx2;
                    if let Some(nb) = nb {
                        if unknown[nb] != usize::MAX {
                            trip.push((row, unknown[nb], -t * inv_dx2));
                        }
                    }
                }
                trip.push((row, row, diag));
            }
        }
    }
    let a = CsrMatrix::from_triplets(count, count, &trip)?;
    let mut s = by_name(
        solver,
        Params {
            tol,
            ..Params::default()
        },
    )?;
    let (p, info) = s.solve(&a, &rhs)?;
    // u_f −= (p̄_hi − p̄_lo)/dx on open faces between a fluid cell and a fluid or air cell.
    let pval = |c: Option<usize>| {
        c.and_then(|c| (unknown[c] != usize::MAX).then(|| p[unknown[c]]))
            .unwrap_or(0.0)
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
                    if dom.touches_fluid(grid, a, [i, j, k]) {
                        grid.u[a][f] -= (pval(hi) - pval(lo)) / grid.dx;
                    }
                }
            }
        }
    }
    Ok(info)
}
