//! Errors of the linear-solver layer.

use thiserror::Error;

/// Why a solve failed. Every variant says what to try.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SolveError {
    /// Sizes disagree.
    #[error("dimension mismatch: matrix {rows}×{cols}, right-hand side {rhs}, solution {x}; the matrix must be square and the vectors match it")]
    Dimension {
        /// Matrix rows.
        rows: usize,
        /// Matrix columns.
        cols: usize,
        /// Right-hand-side length.
        rhs: usize,
        /// Solution length.
        x: usize,
    },
    /// A matrix split as a [`super::ReplicatedSystem`] whose leading block is not `I₃ ⊗ K`.
    #[error("row {row}: the leading block is not the same per-component block for each of three interleaved components; give the number of particles whose velocities come first (layout.json's velocity block / 3), or solve without --replicated")]
    NotReplicated {
        /// First row that differs.
        row: usize,
    },
    /// BiCGSTAB broke down (`ρ` or `ω` vanished) and restarting did not help.
    #[error("{solver} broke down {restarts} times (relative residual {residual:.3e}); try gmres or a direct solve")]
    Breakdown {
        /// Solver.
        solver: String,
        /// Restarts attempted.
        restarts: usize,
        /// Relative residual then.
        residual: f64,
    },
    /// The residual stopped falling.
    #[error("{solver} stagnated at relative residual {residual:.3e} after {iterations} iterations; use a stronger preconditioner (ilu0), gmres, or a direct solve")]
    Stagnation {
        /// Solver.
        solver: String,
        /// Iterations done.
        iterations: usize,
        /// Relative residual reached.
        residual: f64,
    },
    /// The iteration limit was reached.
    #[error("{solver} did not reach tol {tol:e} in {iterations} iterations (relative residual {residual:.3e}); raise max_iter, loosen tol or use a stronger preconditioner")]
    NotConverged {
        /// Solver.
        solver: String,
        /// Iterations done.
        iterations: usize,
        /// Relative residual reached.
        residual: f64,
        /// Requested tolerance.
        tol: f64,
    },
    /// f32 iterative refinement ([`super::Precision::Refined`]) stopped gaining: the f32
    /// matrix cannot resolve the correction (the system's condition number is beyond f32's
    /// round-off), or an inner solve failed to converge.
    #[error("{solver}: iterative refinement stopped at relative residual {residual:.3e} after {steps} steps ({iterations} iterations): the matrix in f32 cannot resolve this system; use precision f64 or mixed")]
    Refinement {
        /// Solver.
        solver: String,
        /// Refinement steps done.
        steps: usize,
        /// Inner iterations in all.
        iterations: usize,
        /// Best relative residual reached.
        residual: f64,
    },
    /// A factorisation met a zero or negative pivot.
    #[error("matrix is singular or not factorable: {detail}")]
    Singular {
        /// What happened.
        detail: String,
    },
    /// CG or Cholesky was given a matrix that is not symmetric positive definite.
    #[error("{solver} needs a symmetric positive definite matrix: {detail}; use bicgstab-ilu0, gmres-ilu0 or direct")]
    NotSpd {
        /// Solver.
        solver: String,
        /// What failed.
        detail: String,
    },
    /// A non-finite value in the input or the iteration.
    #[error("non-finite value in {0}; check the matrix and right-hand side for NaN/inf")]
    NonFinite(String),
    /// A grid layout given to a solver does not fit its matrix, or a solver that needs one
    /// ([`super::MgPcg`]) was given none.
    #[error("grid layout: {0}")]
    Grid(String),
    /// The solver name is not known.
    #[error("unknown solver `{name}`; known: {known}")]
    UnknownSolver {
        /// The name given.
        name: String,
        /// The names known.
        known: String,
    },
}
