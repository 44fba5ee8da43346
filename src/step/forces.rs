//! The codim-1/2 forces of the coupled solve (paper eqs. 14–17): `f̄` and `L̄` summed over the
//! forces of [`ForceStage::Coupled`], and the particles' control areas and normals refreshed
//! from the tension geometry.

use super::{Stage, StageId, StepContext, StepError, SurfaceConfig, SurfaceState};
use crate::forces::{ContactLine, ForceContext, ForceStage, Subset, SurfaceSystem};
use nalgebra::Vector3;

/// The forces stage.
#[derive(Debug, Clone, Copy)]
pub struct Forces {
    /// MLS support and basis.
    pub surface: SurfaceConfig,
}

impl Stage for Forces {
    fn name(&self) -> &'static str {
        StageId::Forces.name()
    }
    fn run(&mut self, ctx: &mut StepContext<'_>) -> Result<(), StepError> {
        let clock = std::time::Instant::now();
        let p = &ctx.state.particles;
        let subset = Subset::of(p);
        let fc = ForceContext::new(
            p,
            &subset,
            self.surface.h,
            self.surface.basis,
            ctx.config.dt,
        )?
        .with_solid(ctx.solid);
        let sys = SurfaceSystem::assemble(&fc, ctx.forces, ForceStage::Coupled)?;
        drop(fc);
        let p = &mut ctx.state.particles;
        if sys.areas.len() == sys.rows.len() {
            for (k, &i) in sys.rows.iter().enumerate() {
                p.area[i] = sys.areas[k].surface;
                // Keep the normal's sign (outward for a volume's skin), take the fit's line.
                let d = sys.directions[k];
                if d != Vector3::zeros() {
                    p.normal[i] = if d.dot(&p.normal[i]) < 0.0 { -d } else { d };
                }
            }
        }
        ctx.stats.non_diffusive = sys.non_diffusive;
        ctx.stats.skin_edges = sys.count(ContactLine::NAME);
        ctx.stats.force_counts = sys.counts.clone();
        let u = sys.rows.iter().map(|&i| p.u[i]).collect();
        ctx.surface = Some(SurfaceState {
            system: sys,
            x: subset.x,
            u,
        });
        ctx.stats.wall.surface += clock.elapsed().as_secs_f64();
        Ok(())
    }
}
