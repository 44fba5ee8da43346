//! Viscosity (paper Alg. 1 step 6, eq. 13): implicit grid viscosity on the faces
//! `(I − ν Δt ∇²) u** = u*`, and implicit MLS viscosity on the codim-1/2 particles
//! `(M − L̄) u** = M u* + Δt f̄` from the forces of
//! [`crate::forces::ForceStage::Viscous`].

use super::energy::surface_kinetic;
use super::{Stage, StageId, StepContext, StepError, SurfaceConfig};

/// The viscosity stage: grid viscosity with kinematic viscosity `grid` (m²/s) when the grid is
/// in use, MLS viscosity when codim-1/2 forces are on and a viscous force is among them.
#[derive(Debug, Clone, Copy)]
pub struct Viscosity {
    /// Kinematic viscosity ν (m²/s) of the grid, if on.
    pub grid: Option<f64>,
    /// The MLS side, if on.
    pub surface: Option<SurfaceConfig>,
}

impl Viscosity {
    fn grid_viscosity(ctx: &mut StepContext<'_>, nu: f64) -> Result<(), StepError> {
        let clock = std::time::Instant::now();
        let before = ctx.backend.kinetic_energy();
        let (solves, it) =
            ctx.backend
                .viscosity(nu, ctx.config.dt, &mut ctx.solvers.grid_viscosity)?;
        if let (Some(a), Some(b)) = (before, ctx.backend.kinetic_energy()) {
            ctx.stats.energy.viscous_work += b - a;
        }
        ctx.stats.viscosity.calls += solves;
        ctx.stats.viscosity.iterations += it;
        ctx.stats.viscosity.seconds += clock.elapsed().as_secs_f64();
        ctx.stats.wall.viscosity += clock.elapsed().as_secs_f64();
        Ok(())
    }

    fn mls_viscosity(ctx: &mut StepContext<'_>, sc: SurfaceConfig) -> Result<(), StepError> {
        let clock = std::time::Instant::now();
        let before = surface_kinetic(&ctx.state.particles);
        let it = crate::forces::solve_viscous(
            &mut ctx.state.particles,
            ctx.forces,
            sc.h,
            sc.basis,
            ctx.config.dt,
            ctx.solid,
            ctx.solvers.mls_viscosity.as_mut(),
        )?;
        ctx.stats.energy.viscous_work += surface_kinetic(&ctx.state.particles) - before;
        ctx.stats.surface_tension.iterations += it;
        ctx.stats.wall.surface += clock.elapsed().as_secs_f64();
        Ok(())
    }
}

impl Stage for Viscosity {
    fn name(&self) -> &'static str {
        StageId::Viscosity.name()
    }
    fn run(&mut self, ctx: &mut StepContext<'_>) -> Result<(), StepError> {
        if let Some(sc) = self.surface {
            Self::mls_viscosity(ctx, sc)?;
        }
        if let (Some(nu), true) = (self.grid, ctx.has_grid()) {
            Self::grid_viscosity(ctx, nu)?;
        }
        Ok(())
    }
}
