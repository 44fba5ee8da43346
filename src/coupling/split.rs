//! Tension first, then projection: a first-order splitting of the monolithic system (paper
//! eq. 24) and the cheap baseline to check it against.
//!
//! 1. The film solve `(M − L̄) u* = Δt f̄ + M u**` (eq. 17) moves the codim-1/2 particles under
//!    their forces alone.
//! 2. The coupled projection of eq. 24 without `f̄` and `L̄`, from `u*`: pressure, velocities
//!    and constraint impulses make the grid divergence-free and the skin agree with it.
//!
//! Both steps are the monolithic system's own pieces, so the difference from [`super::Monolithic`]
//! is the splitting error, `L̄ (uⁿ⁺¹ − u*)` in the particle rows: it vanishes with Δt
//! (`L̄ = O(Δt²)`). The second system has no MLS entries, so it is smaller and better
//! conditioned than the monolithic one.

use super::monolithic::{solve_coupled, SkinRows};
use super::{film_only, Coupling, CouplingError, CouplingInput, CouplingReport, CouplingSolvers};
use crate::grid::FluidBackend;
use crate::solver::LinearSolver;

/// The split coupling.
#[derive(Default)]
pub struct Split {
    /// The film solve's own solver (its pattern differs from the coupled system's), made from
    /// the coupled solver on first use.
    film: Option<Box<dyn LinearSolver>>,
}

impl Coupling for Split {
    fn name(&self) -> &'static str {
        "split"
    }
    fn solve(
        &mut self,
        input: CouplingInput<'_>,
        volume: Option<&mut dyn FluidBackend>,
        solvers: CouplingSolvers<'_>,
    ) -> Result<CouplingReport, CouplingError> {
        let Some(v) = volume else {
            return Ok(film_only::solve(input, solvers.coupled)?);
        };
        let mac = super::mac_of(v, self.name())?;
        let film = self.film.get_or_insert_with(|| solvers.coupled.fresh());
        let infos = input.surface.solve_film(input.u, input.dt, film.as_mut())?;
        let mut report = solve_coupled(mac, input, false, SkinRows::Particle, solvers.coupled)?;
        let mut solves = infos.to_vec();
        solves.append(&mut report.solves);
        report.solves = solves;
        Ok(report)
    }
}
