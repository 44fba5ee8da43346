//! Implicit, component-decoupled grid viscosity (paper §6 for codim 0, paper eq. 13 on the
//! grid): `(I − ν Δt ∇²) u** = u*` for each velocity component on its faces.
//!
//! Unknowns are the open faces (`θ > 0`) next to a fluid cell. Boundary conditions, documented
//! as the paper's "inexact" decoupled treatment: a closed face (`θ = 0`) or the wall face one
//! step beyond is a no-slip value 0 one `Δx` away; a missing neighbour across the grid's outer
//! wall in a tangential direction is mirrored (`u_ghost = −u`, the wall half a cell away); an
//! open face outside the fluid (air) is dropped (zero normal derivative, a free surface).
//! The matrix is SPD; it is built only when a scene enables viscosity.

use super::mac::MacGrid;
use super::projection::Domain;
use crate::solver::{CsrMatrix, LinearSolver, LinearSolverExt, SolveError};
use serde::{Deserialize, Serialize};

/// Which discretisation of the grid's viscous term a [`super::backend::MacBackend`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ViscosityForm {
    /// `(I − ν Δt ∇²) u** = u*` per component (this module; the paper's eq. 13).
    #[default]
    Decoupled,
    /// `∇·(2μ D)` with all components together and a traction-free surface
    /// ([`super::stress_viscosity`]).
    Stress,
}

impl ViscosityForm {
    /// The scene-file name.
    pub fn name(self) -> &'static str {
        match self {
            ViscosityForm::Decoupled => "decoupled",
            ViscosityForm::Stress => "stress",
        }
    }
}

/// Apply implicit viscosity with kinematic viscosity `nu` (m²/s) over `dt` (s), component `a`
/// solved by `solvers[a]` (one per component: their patterns differ, so each keeps its own
/// analysis across steps); returns the total solver iterations over the three components.
///
/// # Errors
/// [`SolveError`] from a component solve.
pub fn apply_viscosity(
    grid: &mut MacGrid,
    dom: &Domain,
    nu: f64,
    dt: f64,
    solvers: &mut [Box<dyn LinearSolver>; 3],
) -> Result<usize, SolveError> {
    let c = nu * dt / (grid.dx * grid.dx);
    let mut iterations = 0;
    let touching = dom.faces_touching_fluid(grid);
    for a in 0..3 {
        let d = grid.face_dims(a);
        let nf = grid.u[a].len();
        let mut unknown = vec![usize::MAX; nf];
        let mut faces = Vec::new();
        for &f in &touching[a] {
            if dom.theta[a][f] != 0.0 {
                unknown[f] = faces.len();
                faces.push(grid.face_ijk(a, f));
            }
        }
        if faces.is_empty() {
            continue;
        }
        let mut trip = Vec::with_capacity(faces.len() * 7);
        let mut rhs = Vec::with_capacity(faces.len());
        for (row, idx) in faces.iter().enumerate() {
            let f = grid.face_index(a, idx[0], idx[1], idx[2]);
            let (mut diag, mut wall) = (1.0, 0.0);
            for b in 0..3 {
                for off in [-1isize, 1] {
                    let v = idx[b] as isize + off;
                    if v < 0 || v as usize >= d[b] {
                        // Across the outer wall in a tangential direction: mirror.
                        diag += 2.0 * c;
                        continue;
                    }
                    let mut q = *idx;
                    q[b] = v as usize;
                    let g = grid.face_index(a, q[0], q[1], q[2]);
                    if unknown[g] != usize::MAX {
                        diag += c;
                        trip.push((row, unknown[g], -c));
                    } else if dom.theta[a][g] == 0.0 {
                        // A closed face: no-slip, the solid's velocity one Δx away.
                        diag += c;
                        wall += c * dom.solid_velocity(a, g);
                    }
                    // An open face outside the fluid: dropped (free surface).
                }
            }
            trip.push((row, row, diag));
            rhs.push(grid.u[a][f] + wall);
        }
        let m = CsrMatrix::from_triplets(faces.len(), faces.len(), &trip)?;
        let (x, info) = solvers[a].solve(&m, &rhs)?;
        iterations += info.iterations;
        for (row, idx) in faces.iter().enumerate() {
            let f = grid.face_index(a, idx[0], idx[1], idx[2]);
            grid.u[a][f] = x[row];
        }
    }
    Ok(iterations)
}
