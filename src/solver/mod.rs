//! The linear-solver layer: every later step solves through [`LinearSolver`].
//!
//! - [`LinearOperator`]: anything that applies `y = A x` (an assembled [`CsrMatrix`], or a
//!   block system applied without assembling it);
//! - [`Preconditioner`]: `z = M⁻¹ r` ([`Identity`], [`Jacobi`], [`Ilu0`], [`Ic0`]);
//! - iterative solvers over an operator and a preconditioner: [`Bicgstab`], [`Gmres`] (restarted),
//!   [`Cg`] (SPD only); the direct sparse [`DirectLu`] and [`DirectCholesky`] through faer,
//!   which keep the symbolic analysis while the sparsity pattern is unchanged;
//! - [`LinearSolver`] is the small core trait (set up for a matrix, solve), [`LinearSolverExt`]
//!   the blanket extension (solve from scratch, timing, an independent residual check);
//! - [`by_name`] builds a solver from names such as `bicgstab-ilu0`, `gmres-ilu0`, `cg-ic0`,
//!   `direct` (used by `codim solve` and scene files).
//!
//! All kernels are deterministic: reductions sum fixed-size chunks in a fixed order, so the
//! result does not depend on the number of threads.
//!
//! Reference: Saad, *Iterative Methods for Sparse Linear Systems* (2nd ed., 2003), §6.5
//! (GMRES), §7.4.2 (BiCGSTAB), §6.7 (CG), §10.3 (ILU(0)); van der Vorst 1992 (BiCGSTAB).

mod csr;
mod direct;
mod error;
pub mod gallery;
mod krylov;
mod precond;
mod trisolve;
pub mod vector;

pub use csr::CsrMatrix;
pub use direct::{DirectCholesky, DirectLu};
pub use error::SolveError;
pub use krylov::{bicgstab, cg, gmres, Bicgstab, Cg, Gmres};
pub use precond::{
    Ic0, Identity, Ilu0, Jacobi, PermutedPreconditioner, Preconditioner, PreconditionerKind,
};

use serde::Serialize;
use sprs::CsMat;
use std::time::Instant;

/// Anything that applies `y = A x` for a square `A`.
pub trait LinearOperator: Sync {
    /// Number of rows (= columns).
    fn dim(&self) -> usize;
    /// `y = A x`.
    fn apply(&self, x: &[f64], y: &mut [f64]);
}

/// Parameters of an iterative solve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Params {
    /// Relative residual tolerance `‖b − A x‖ / ‖b‖` (dimensionless). Default 1e-9, the
    /// paper's.
    pub tol: f64,
    /// Maximum iterations (GMRES: inner iterations in all). Default 10 000.
    pub max_iter: usize,
    /// GMRES restart length `m`. Default 50.
    pub restart: usize,
    /// Record the residual of every iteration. Default true.
    pub history: bool,
    /// Iterations over which the residual must fall by `stagnation_factor`, else
    /// [`SolveError::Stagnation`]. Default 1000.
    pub stagnation_window: usize,
    /// See `stagnation_window`. Default 0.999 (less than 0.1% progress).
    pub stagnation_factor: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            tol: 1e-9,
            max_iter: 10_000,
            restart: 50,
            history: true,
            stagnation_window: 1000,
            stagnation_factor: 0.999,
        }
    }
}

/// What a solve did.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SolveInfo {
    /// Solver name.
    pub solver: String,
    /// Iterations (0 for direct solves).
    pub iterations: usize,
    /// Final relative residual `‖b − A x‖ / ‖b‖`, recomputed from `x` (not the recursion).
    pub residual: f64,
    /// Relative residual per iteration (the solver's estimate), when recorded.
    pub history: Vec<f64>,
    /// Seconds spent in set-up (preconditioner or factorisation).
    pub setup_seconds: f64,
    /// Seconds spent in the solve proper.
    pub solve_seconds: f64,
}

/// The small core trait of a linear solver.
pub trait LinearSolver: Send {
    /// A short name (`bicgstab-ilu0`, `direct`, …).
    fn name(&self) -> String;
    /// Prepare for `a`: build the preconditioner or the factorisation. A direct solver keeps
    /// its symbolic analysis when `a` has the same pattern as last time.
    ///
    /// # Errors
    /// [`SolveError::Dimension`] for a non-square matrix; [`SolveError::Singular`] when a
    /// factorisation meets a zero pivot.
    fn setup(&mut self, a: &CsrMatrix) -> Result<(), SolveError>;
    /// Solve `a x = b` with the prepared `a`; `x` holds the initial guess on entry.
    ///
    /// # Errors
    /// See [`SolveError`]; `x` is left finite (the last good iterate or the guess).
    fn solve_prepared(
        &mut self,
        a: &CsrMatrix,
        b: &[f64],
        x: &mut [f64],
    ) -> Result<SolveInfo, SolveError>;
}

/// Extension methods for every [`LinearSolver`].
pub trait LinearSolverExt: LinearSolver {
    /// Set up for `a` and solve `a x = b` from `x = 0`; timings are filled in, and the final
    /// residual is recomputed independently of the solver.
    ///
    /// # Errors
    /// As [`LinearSolver::setup`] and [`LinearSolver::solve_prepared`].
    fn solve(&mut self, a: &CsrMatrix, b: &[f64]) -> Result<(Vec<f64>, SolveInfo), SolveError> {
        let mut x = vec![0.0; b.len()];
        let info = self.solve_with_guess(a, b, &mut x)?;
        Ok((x, info))
    }

    /// As [`LinearSolverExt::solve`] from the guess in `x`.
    ///
    /// # Errors
    /// As [`LinearSolverExt::solve`].
    fn solve_with_guess(
        &mut self,
        a: &CsrMatrix,
        b: &[f64],
        x: &mut [f64],
    ) -> Result<SolveInfo, SolveError> {
        check_dims(a, b, x)?;
        let t0 = Instant::now();
        self.setup(a)?;
        let setup = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let mut info = self.solve_prepared(a, b, x)?;
        info.solve_seconds = t1.elapsed().as_secs_f64();
        info.setup_seconds = setup;
        info.residual = relative_residual(a, b, x);
        Ok(info)
    }

    /// Solve an sprs matrix (converted once).
    ///
    /// # Errors
    /// As [`LinearSolverExt::solve`].
    fn solve_sprs(
        &mut self,
        a: &CsMat<f64>,
        b: &[f64],
    ) -> Result<(Vec<f64>, SolveInfo), SolveError> {
        let a = CsrMatrix::from_sprs(a)?;
        self.solve(&a, b)
    }
}

impl<T: LinearSolver + ?Sized> LinearSolverExt for T {}

/// `‖b − A x‖ / ‖b‖` (`‖b − A x‖` when `b = 0`).
pub fn relative_residual<A: LinearOperator + ?Sized>(a: &A, b: &[f64], x: &[f64]) -> f64 {
    let mut r = vec![0.0; b.len()];
    a.apply(x, &mut r);
    for (ri, bi) in r.iter_mut().zip(b) {
        *ri = bi - *ri;
    }
    let bn = vector::norm(b);
    let rn = vector::norm(&r);
    if bn > 0.0 {
        rn / bn
    } else {
        rn
    }
}

pub(crate) fn check_dims(a: &CsrMatrix, b: &[f64], x: &[f64]) -> Result<(), SolveError> {
    if a.nrows() != a.ncols() || b.len() != a.nrows() || x.len() != a.nrows() {
        return Err(SolveError::Dimension {
            rows: a.nrows(),
            cols: a.ncols(),
            rhs: b.len(),
            x: x.len(),
        });
    }
    Ok(())
}

/// The solver names [`by_name`] knows.
pub const SOLVER_NAMES: &[&str] = &[
    "bicgstab",
    "bicgstab-jacobi",
    "bicgstab-ilu0",
    "gmres",
    "gmres-jacobi",
    "gmres-ilu0",
    "cg",
    "cg-jacobi",
    "cg-ic0",
    "cg-mic0",
    "direct",
    "direct-lu",
    "direct-cholesky",
];

/// Build a solver from its name: `KRYLOV[-PRECONDITIONER]` with KRYLOV in `bicgstab`,
/// `gmres`, `cg` and PRECONDITIONER in `jacobi`, `ilu0`, `ic0`, `mic0` (none = identity), or
/// `direct` (= `direct-lu`), `direct-cholesky`.
///
/// # Errors
/// [`SolveError::UnknownSolver`] listing the known names.
pub fn by_name(name: &str, params: Params) -> Result<Box<dyn LinearSolver>, SolveError> {
    let unknown = || SolveError::UnknownSolver {
        name: name.to_string(),
        known: SOLVER_NAMES.join(", "),
    };
    let (kry, pc) = match name.split_once('-') {
        Some((k, p)) => (k, p),
        None => (name, "none"),
    };
    if kry == "direct" {
        return match pc {
            "none" | "lu" => Ok(Box::new(DirectLu::default())),
            "cholesky" => Ok(Box::new(DirectCholesky::default())),
            _ => Err(unknown()),
        };
    }
    let pk = match pc {
        "none" | "identity" => PreconditionerKind::Identity,
        "jacobi" => PreconditionerKind::Jacobi,
        "ilu0" => PreconditionerKind::Ilu0,
        "ic0" => PreconditionerKind::Ic0,
        "mic0" => PreconditionerKind::Mic0,
        _ => return Err(unknown()),
    };
    match kry {
        "bicgstab" if !matches!(pk, PreconditionerKind::Ic0 | PreconditionerKind::Mic0) => {
            Ok(Box::new(Bicgstab::new(params, pk)))
        }
        "gmres" if !matches!(pk, PreconditionerKind::Ic0 | PreconditionerKind::Mic0) => {
            Ok(Box::new(Gmres::new(params, pk)))
        }
        "cg" if pk != PreconditionerKind::Ilu0 => Ok(Box::new(Cg::new(params, pk))),
        _ => Err(unknown()),
    }
}

/// Solve `a x = b` from the guess in `x` with the solver named `name` (see [`by_name`]) to
/// relative tolerance `tol`; if that iterative solver breaks down, stagnates, runs out of
/// iterations or overflows inside its iteration, solve again with the direct sparse LU (`direct`) from the same guess. The
/// returned [`SolveInfo::solver`] then reads `"NAME → direct (fallback)"`. This is the
/// documented fallback of the non-symmetric codim-1/2 systems.
///
/// # Errors
/// The first solver's error when it is not one of those three, or the direct solve's error.
pub fn solve_with_fallback(
    name: &str,
    tol: f64,
    a: &CsrMatrix,
    b: &[f64],
    x: &mut [f64],
) -> Result<SolveInfo, SolveError> {
    let guess = x.to_vec();
    let mut s = by_name(
        name,
        Params {
            tol,
            ..Params::default()
        },
    )?;
    match s.solve_with_guess(a, b, x) {
        Ok(info) => Ok(info),
        Err(
            SolveError::Stagnation { .. }
            | SolveError::NotConverged { .. }
            | SolveError::Breakdown { .. },
        ) if !name.starts_with("direct") => {
            x.copy_from_slice(&guess);
            let mut d = by_name("direct", Params::default())?;
            let mut info = d.solve_with_guess(a, b, x)?;
            info.solver = format!("{name} → direct (fallback)");
            Ok(info)
        }
        // The input was checked finite, so a non-finite iterate is an overflow inside the
        // iteration (an ILU(0) pivot near zero): numerical, like a breakdown (seen once, at
        // step 419 of a droplet spread on a plane at 32³).
        Err(SolveError::NonFinite(what))
            if what.ends_with("iteration") && !name.starts_with("direct") =>
        {
            x.copy_from_slice(&guess);
            let mut d = by_name("direct", Params::default())?;
            let mut info = d.solve_with_guess(a, b, x)?;
            info.solver = format!("{name} → direct (fallback)");
            Ok(info)
        }
        Err(e) => Err(e),
    }
}
