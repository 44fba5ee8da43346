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
//! - solvers are values: `Bicgstab<Ilu0>`, `Cg<Mic0>` fix the preconditioner at compile time
//!   ([`Factor`]); kept alive across steps, they reuse the symbolic analysis and the ILU/IC
//!   pattern while the matrix pattern holds ([`LinearSolver::reuse`]);
//! - [`MgPcg`] (`cg-mg`): CG with a geometric multigrid V-cycle ([`Multigrid`]) for Poisson
//!   problems on grid cells, told the grid through [`LinearSolver::set_grid`];
//! - [`Scalar`]: matrices ([`CsrMatrix`]`<f32>`) and ILU/IC factors ([`Ilu0`]`<f32>`) are
//!   stored in f64 or f32; [`Params::precision`] ([`Precision`]) puts an iterative solver's
//!   factor, or its matrix and factor inside iterative refinement, in f32;
//! - [`WithFallback`] puts the direct LU behind an iterative solver;
//! - [`SolverSpec`] is a solver named in a scene file or on the command line (`bicgstab-ilu0`,
//!   `gmres-ilu0`, `cg-ic0`, `direct`); [`by_name`] parses and builds one.
//!
//! All kernels are deterministic: reductions sum fixed-size chunks in a fixed order, so the
//! result does not depend on the number of threads.
//!
//! Reference: Saad, *Iterative Methods for Sparse Linear Systems* (2nd ed., 2003), §6.5
//! (GMRES), §7.4.2 (BiCGSTAB), §6.7 (CG), §10.3 (ILU(0)); van der Vorst 1992 (BiCGSTAB);
//! McAdams, Sifakis and Teran 2010 (MGPCG).

mod csr;
mod direct;
mod error;
mod fallback;
pub mod gallery;
mod krylov;
mod multigrid;
mod precond;
mod replicated;
pub mod scalar;
mod spec;
mod trisolve;
pub mod vector;

pub(crate) use csr::split_rows;
pub use csr::CsrMatrix;
pub use direct::{DirectCholesky, DirectLu};
pub use error::SolveError;
pub use fallback::WithFallback;
pub use krylov::{bicgstab, cg, gmres, Bicgstab, Cg, Gmres};
pub use multigrid::{GridCell, GridCells, MgPcg, Multigrid, MultigridOptions};
pub use precond::{
    AnyPreconditioner, Factor, Ic0, Identity, Ilu0, Jacobi, Mic0, PermutedPreconditioner,
    Preconditioner, PreconditionerKind, MIC_OMEGA,
};
pub use replicated::{ReplicatedIlu0, ReplicatedSystem};
pub use scalar::{Precision, Scalar};
pub use spec::{Krylov, SolverSpec, SOLVER_NAMES};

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
    /// What is stored in f32 ([`Precision`]; the answer meets `tol` in every case). Default
    /// f64. Direct solvers and `cg-mg` (whose stencils are always f32) ignore it.
    pub precision: Precision,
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
            precision: Precision::F64,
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
    /// The direct LU answered after the configured solver failed ([`WithFallback`]).
    pub fallback: bool,
    /// Why the configured solver failed when the direct LU answered (its error).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fallback_reason: Option<String>,
}

/// How often a solver kept alive across solves could reuse its set-up work.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct ReuseStats {
    /// Set-ups done (numeric factorisations or preconditioner builds).
    pub setups: u64,
    /// Of those, the ones that kept the previous pattern's analysis (symbolic factorisation,
    /// level schedules) and only refreshed the values.
    pub reused: u64,
}

impl ReuseStats {
    /// Count one set-up, `reused` if the pattern's analysis was kept.
    pub fn record(&mut self, reused: bool) {
        self.setups += 1;
        self.reused += u64::from(reused);
    }

    /// The counts since `before` (for per-step reports).
    pub fn since(&self, before: &ReuseStats) -> ReuseStats {
        ReuseStats {
            setups: self.setups - before.setups,
            reused: self.reused - before.reused,
        }
    }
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
    /// Set-ups done so far, and how many reused the pattern's analysis.
    fn reuse(&self) -> ReuseStats {
        ReuseStats::default()
    }
    /// A new solver with the same settings and nothing set up (one per system when a caller
    /// solves several systems of different patterns, so each keeps its own analysis).
    fn fresh(&self) -> Box<dyn LinearSolver>;
    /// Does this solver factor the matrix exactly (no iteration to fail)?
    fn is_direct(&self) -> bool {
        false
    }
    /// The unknowns of the next [`LinearSolver::setup`] are the [`GridCell::Unknown`] cells
    /// of `cells`, in storage order (`None`: no grid). A solver that uses the geometry
    /// ([`MgPcg`]) keeps it; the others ignore it.
    fn set_grid(&mut self, cells: Option<std::sync::Arc<GridCells>>) {
        let _ = cells;
    }
    /// Does this solver use [`LinearSolver::set_grid`]'s cells? A caller builds them only
    /// then, so a solver that ignores them costs nothing extra.
    fn uses_grid(&self) -> bool {
        false
    }
    /// Set up for and solve `sys x = b` from the guess in `x` in the system's own storage,
    /// with timings and the independently recomputed residual filled in, where this solver
    /// has such a form (a Krylov method with ILU(0): [`ReplicatedIlu0`], the same factor as
    /// the assembled matrix's). `None`: it has none, and the caller assembles the matrix
    /// ([`ReplicatedSystem::to_csr`]) for [`LinearSolver::setup`] and
    /// [`LinearSolver::solve_prepared`].
    fn solve_replicated(
        &mut self,
        sys: &ReplicatedSystem,
        b: &[f64],
        x: &mut [f64],
    ) -> Option<Result<SolveInfo, SolveError>> {
        let _ = (sys, b, x);
        None
    }
}

impl<S: LinearSolver + ?Sized> LinearSolver for Box<S> {
    fn name(&self) -> String {
        (**self).name()
    }
    fn setup(&mut self, a: &CsrMatrix) -> Result<(), SolveError> {
        (**self).setup(a)
    }
    fn solve_prepared(
        &mut self,
        a: &CsrMatrix,
        b: &[f64],
        x: &mut [f64],
    ) -> Result<SolveInfo, SolveError> {
        (**self).solve_prepared(a, b, x)
    }
    fn reuse(&self) -> ReuseStats {
        (**self).reuse()
    }
    fn fresh(&self) -> Box<dyn LinearSolver> {
        (**self).fresh()
    }
    fn is_direct(&self) -> bool {
        (**self).is_direct()
    }
    fn set_grid(&mut self, cells: Option<std::sync::Arc<GridCells>>) {
        (**self).set_grid(cells);
    }
    fn uses_grid(&self) -> bool {
        (**self).uses_grid()
    }
    fn solve_replicated(
        &mut self,
        sys: &ReplicatedSystem,
        b: &[f64],
        x: &mut [f64],
    ) -> Option<Result<SolveInfo, SolveError>> {
        (**self).solve_replicated(sys, b, x)
    }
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

    /// Solve `a x = b` from the guess in `x` with the set-up already done ([`LinearSolver::setup`]
    /// for this `a`): several right-hand sides share one set-up. The solve time is filled in
    /// and the final residual recomputed independently of the solver.
    ///
    /// # Errors
    /// As [`LinearSolver::solve_prepared`].
    fn solve_prepared_checked(
        &mut self,
        a: &CsrMatrix,
        b: &[f64],
        x: &mut [f64],
    ) -> Result<SolveInfo, SolveError> {
        check_dims(a, b, x)?;
        let t1 = Instant::now();
        let mut info = self.solve_prepared(a, b, x)?;
        info.solve_seconds = t1.elapsed().as_secs_f64();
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

/// Build a solver from its name (see [`SolverSpec`] for the grammar).
///
/// # Errors
/// [`SolveError::UnknownSolver`] listing the known names.
pub fn by_name(name: &str, params: Params) -> Result<Box<dyn LinearSolver>, SolveError> {
    Ok(name.parse::<SolverSpec>()?.build(params))
}
