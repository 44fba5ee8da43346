//! The codim-1/2 rows alone (paper eq. 17 and §7's reduced form): `(M − L̄) uⁿ⁺¹ = Δt f̄ + M u**`
//! per velocity component, for films with no volume (bubbles, the catenoid).

use super::{Coupling, CouplingError, CouplingInput, CouplingReport, CouplingSolvers, SystemDump};
use crate::grid::FluidBackend;
use crate::solver::{LinearSolver, SolveError};

/// The film-only solve; refuses a state with volume particles.
#[derive(Debug, Clone, Copy, Default)]
pub struct FilmOnly;

impl Coupling for FilmOnly {
    fn name(&self) -> &'static str {
        "film-only"
    }
    fn solve(
        &mut self,
        input: CouplingInput<'_>,
        volume: Option<&mut dyn FluidBackend>,
        solvers: CouplingSolvers<'_>,
    ) -> Result<CouplingReport, CouplingError> {
        if volume.is_some() || input.volume_particles > 0 {
            return Err(CouplingError::VolumeNotSupported {
                coupling: self.name(),
                particles: input.volume_particles,
            });
        }
        Ok(solve(input, solvers.coupled)?)
    }
}

/// Solve the film rows through `solver` (set up once for the three components).
///
/// # Errors
/// [`SolveError`] from a component solve (then `input.u` is unchanged).
pub fn solve(
    input: CouplingInput<'_>,
    solver: &mut dyn LinearSolver,
) -> Result<CouplingReport, SolveError> {
    let u_star = input.keep_system.then(|| input.u.to_vec());
    let infos = input.surface.solve_film(input.u, input.dt, solver)?;
    Ok(CouplingReport {
        solves: infos.to_vec(),
        system: u_star.map(|u_star| SystemDump::Film {
            u_star,
            u_new: input.u.to_vec(),
        }),
        ..CouplingReport::default()
    })
}
