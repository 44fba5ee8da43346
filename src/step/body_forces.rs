//! Body forces on the particles the grid does not carry (paper Alg. 1 step 4): gravity on
//! free codim 1–3 off the grid (`u* = uⁿ + g Δt`). Fixed (boundary) codim-1/2 particles, a ring's, feel
//! nothing: they keep the velocity they were emitted with (the ring's `velocity`, zero for a
//! ring at rest), which the solves take as Dirichlet values and advection moves them by. The
//! grid's particles get gravity on the grid ([`super::to_grid`]).

use super::{Stage, StageId, StepContext, StepError};
use nalgebra::Vector3;

/// Gravity `g` (m/s², when enabled) on free codim 1–3; fixed particles keep their velocity.
#[derive(Debug, Clone, Copy)]
pub struct BodyForces {
    /// Gravity (m/s²).
    pub gravity: Option<Vector3<f64>>,
}

impl Stage for BodyForces {
    fn name(&self) -> &'static str {
        StageId::BodyForces.name()
    }
    fn run(&mut self, ctx: &mut StepContext<'_>) -> Result<(), StepError> {
        let c = std::time::Instant::now();
        let dt = ctx.config.dt;
        if let Some(g) = self.gravity {
            let p = &mut ctx.state.particles;
            for i in 0..p.len() {
                if !p.fixed[i] && !super::is_carried(p, i, ctx.config) {
                    p.u[i] += g * dt;
                }
            }
        }
        ctx.stats.wall.surface += c.elapsed().as_secs_f64();
        Ok(())
    }
}
