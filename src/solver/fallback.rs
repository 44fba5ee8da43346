//! An iterative solver with the direct sparse LU behind it: the documented fallback of the
//! non-symmetric codim-1/2 systems.
//!
//! If the primary solver breaks down, stagnates, runs out of iterations or overflows inside
//! its iteration, the same system is solved again by [`DirectLu`] from the same initial guess;
//! [`SolveInfo::fallback`] is then set and [`SolveInfo::solver`] reads
//! `"NAME → direct (fallback)"`. Measured reasons to keep it: at 24 cells across, BiCGSTAB-ILU(0)
//! to 1e-6 stagnated at step 240 of a Rayleigh run; an ILU(0) pivot near zero overflowed once,
//! at step 419 of a droplet spread on a plane at 32³.

use super::direct::DirectLu;
use super::{CsrMatrix, LinearSolver, ReplicatedSystem, ReuseStats, SolveError, SolveInfo};

/// `primary`, falling back to the direct LU where it fails numerically.
pub struct WithFallback<S: LinearSolver + ?Sized = dyn LinearSolver> {
    fallback: DirectLu,
    /// Solves the fallback answered.
    pub fallbacks: u64,
    /// The solver tried first.
    pub primary: Box<S>,
}

impl<S: LinearSolver + ?Sized> WithFallback<S> {
    /// `primary` with the direct LU behind it.
    pub fn new(primary: Box<S>) -> Self {
        Self {
            fallback: DirectLu::default(),
            fallbacks: 0,
            primary,
        }
    }
}

/// Errors after which the direct LU is tried: numerical failures of an iteration. An input
/// checked finite that turns non-finite inside the iteration is an overflow (an ILU(0) pivot
/// near zero), numerical like a breakdown.
fn numerical(e: &SolveError) -> bool {
    match e {
        SolveError::Stagnation { .. }
        | SolveError::NotConverged { .. }
        | SolveError::Breakdown { .. }
        | SolveError::Refinement { .. } => true,
        SolveError::NonFinite(what) => what.ends_with("iteration") || what.ends_with("refinement"),
        _ => false,
    }
}

impl<S: LinearSolver + ?Sized> WithFallback<S> {
    /// Answer `a x = b` with the direct LU from `guess` after the primary solver failed with
    /// `e`: the answer says so and why, and carries the LU's set-up, solve time and residual.
    fn fall_back(
        &mut self,
        a: &CsrMatrix,
        b: &[f64],
        x: &mut [f64],
        guess: &[f64],
        e: &SolveError,
    ) -> Result<SolveInfo, SolveError> {
        x.copy_from_slice(guess);
        let t0 = std::time::Instant::now();
        self.fallback.setup(a)?;
        let setup = t0.elapsed().as_secs_f64();
        let t1 = std::time::Instant::now();
        let mut info = self.fallback.solve_prepared(a, b, x)?;
        info.setup_seconds = setup;
        info.solve_seconds = t1.elapsed().as_secs_f64();
        info.residual = super::relative_residual(a, b, x);
        info.solver = format!("{} → direct (fallback)", self.primary.name());
        info.fallback = true;
        info.fallback_reason = Some(e.to_string());
        self.fallbacks += 1;
        Ok(info)
    }
}

impl<S: LinearSolver + ?Sized> LinearSolver for WithFallback<S> {
    fn name(&self) -> String {
        self.primary.name()
    }
    fn setup(&mut self, a: &CsrMatrix) -> Result<(), SolveError> {
        self.primary.setup(a)
    }
    fn solve_prepared(
        &mut self,
        a: &CsrMatrix,
        b: &[f64],
        x: &mut [f64],
    ) -> Result<SolveInfo, SolveError> {
        let guess = x.to_vec();
        match self.primary.solve_prepared(a, b, x) {
            Err(e) if numerical(&e) && !self.primary.is_direct() => {
                self.fall_back(a, b, x, &guess, &e)
            }
            r => r,
        }
    }
    fn reuse(&self) -> ReuseStats {
        self.primary.reuse()
    }
    fn fresh(&self) -> Box<dyn LinearSolver> {
        Box::new(WithFallback::new(self.primary.fresh()))
    }
    fn is_direct(&self) -> bool {
        self.primary.is_direct()
    }
    fn set_grid(&mut self, cells: Option<std::sync::Arc<super::GridCells>>) {
        self.primary.set_grid(cells);
    }
    fn uses_grid(&self) -> bool {
        self.primary.uses_grid()
    }
    fn solve_replicated(
        &mut self,
        sys: &ReplicatedSystem,
        b: &[f64],
        x: &mut [f64],
    ) -> Option<Result<SolveInfo, SolveError>> {
        let guess = x.to_vec();
        match self.primary.solve_replicated(sys, b, x)? {
            Err(e) if numerical(&e) && !self.primary.is_direct() => Some(
                sys.to_csr()
                    .and_then(|a| self.fall_back(&a, b, x, &guess, &e)),
            ),
            r => Some(r),
        }
    }
}
