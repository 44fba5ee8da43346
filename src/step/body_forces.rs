//! Body forces on the particles the grid does not carry (paper Alg. 1 step 4): gravity on
//! codim 1–3 (`u* = uⁿ + g Δt`), and fixed (boundary) codim-1/2 particles held at rest. The
//! grid's particles get gravity on the grid ([`super::to_grid`]).

use super::{Stage, StageId, StepContext, StepError};
use crate::particles::Codim;
use nalgebra::Vector3;

/// Gravity `g` (m/s², when enabled) on codim 1–3; fixed codim-1/2 particles at rest.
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
        let p = &mut ctx.state.particles;
        if let Some(g) = self.gravity {
            for (u, c) in p.u.iter_mut().zip(&p.codim) {
                if *c != Codim::Volume {
                    *u += g * dt;
                }
            }
        }
        for (i, c) in p.codim.iter().enumerate() {
            if p.fixed[i] && *c != Codim::Volume {
                p.u[i] = Vector3::zeros();
            }
        }
        ctx.stats.wall.surface += c.elapsed().as_secs_f64();
        Ok(())
    }
}
