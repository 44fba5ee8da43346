//! Viscous decay of a shear mode on the MAC grid (the grid viscosity's check, paper eq. 13 for
//! codim 0): in a unit box
//! full of liquid with no-slip walls, `u_x = sin πx sin πy sin πz` decays under viscosity
//! alone as `exp(−ν k² t)`, `k² = 3π²`. The measured rate is read at the face nearest the box
//! centre.

use crate::grid::projection::Domain;
use crate::grid::viscosity::apply_viscosity;
use crate::grid::MacGrid;
use crate::solver::{LinearSolver, Params, SolveError, SolverSpec};
use nalgebra::Vector3;

/// What one run measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Report {
    /// Measured decay rate (1/s).
    pub measured: f64,
    /// `ν k² = 3π² ν` (1/s).
    pub exact: f64,
    /// Wall seconds per viscosity solve (three components).
    pub seconds_per_solve: f64,
    /// Largest |u_y|, |u_z| at the end (exactly 0 for the decoupled solve).
    pub cross_talk: f64,
}

/// `steps` backward-Euler viscosity steps of `dt` (s) with `nu` (m²/s) on an `nc³` grid,
/// solved by `solver` to relative tolerance `tol` (one solver per component, kept across the
/// steps so each reuses its pattern's analysis).
///
/// # Errors
/// [`SolveError`] from a viscosity solve.
pub fn run(
    nc: usize,
    nu: f64,
    dt: f64,
    steps: usize,
    solver: SolverSpec,
    tol: f64,
) -> Result<Report, SolveError> {
    let params = Params {
        tol,
        ..Params::default()
    };
    let mut solvers: [Box<dyn LinearSolver>; 3] = std::array::from_fn(|_| solver.build(params));
    let pi = std::f64::consts::PI;
    let dx = 1.0 / nc as f64;
    let mut g = MacGrid::new([nc, nc, nc], dx, Vector3::zeros());
    // One particle per cell marks every cell as fluid.
    let mut parts = Vec::with_capacity(nc * nc * nc);
    for k in 0..nc {
        for j in 0..nc {
            for i in 0..nc {
                parts.push(Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * dx);
            }
        }
    }
    let dom = Domain::new(&g, &parts, None);
    let d = g.face_dims(0);
    for k in 0..d[2] {
        for j in 0..d[1] {
            for i in 0..d[0] {
                let p = g.face_position(0, i, j, k);
                let f = g.face_index(0, i, j, k);
                g.u[0][f] = (pi * p.x).sin() * (pi * p.y).sin() * (pi * p.z).sin();
            }
        }
    }
    let probe = g.face_index(0, nc / 2, nc / 2, nc / 2);
    let a0 = g.u[0][probe];
    let clock = std::time::Instant::now();
    for _ in 0..steps {
        apply_viscosity(&mut g, &dom, nu, dt, &mut solvers)?;
    }
    let seconds_per_solve = clock.elapsed().as_secs_f64() / steps as f64;
    Ok(Report {
        measured: -(g.u[0][probe] / a0).ln() / (dt * steps as f64),
        exact: 3.0 * pi * pi * nu,
        seconds_per_solve,
        cross_talk: g.u[1]
            .iter()
            .chain(&g.u[2])
            .fold(0.0, |m: f64, v| m.max(v.abs())),
    })
}
