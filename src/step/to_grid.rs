//! Particles → grid (paper Alg. 1 steps 4–5): the particles the grid carries are rasterised,
//! gravity is added on every face, cells are labelled, and the volume correction's target is
//! set from the carried particles and, with codim-1/2 forces, the skin (part of its volume).

use super::{GridParticles, Stage, StageId, StepContext, StepError};
use crate::grid::{VolumeSources, VolumeTarget};

/// The particles → grid stage.
#[derive(Debug, Clone, Copy, Default)]
pub struct ToGrid;

impl ToGrid {
    /// The particles the grid carries ([`super::carried_by_grid`]).
    fn carried(ctx: &StepContext<'_>) -> GridParticles {
        let p = &ctx.state.particles;
        let index: Vec<usize> = ctx
            .carried(p)
            .iter()
            .enumerate()
            .filter_map(|(i, c)| c.then_some(i))
            .collect();
        GridParticles {
            x: index.iter().map(|&i| p.x[i]).collect(),
            u: index.iter().map(|&i| p.u[i]).collect(),
            m: index.iter().map(|&i| p.m[i]).collect(),
            index,
        }
    }
}

impl Stage for ToGrid {
    fn name(&self) -> &'static str {
        StageId::ToGrid.name()
    }
    fn run(&mut self, ctx: &mut StepContext<'_>) -> Result<(), StepError> {
        ctx.grid = Self::carried(ctx);
        if !ctx.has_grid() {
            // Films alone: the codim-1/2 rows are solved without a grid.
            return Ok(());
        }
        let cfg = ctx.config;
        let clock = std::time::Instant::now();
        let g = &ctx.grid;
        ctx.backend.to_grid(&g.x, &g.u, &g.m);
        ctx.stats.wall.transfer += clock.elapsed().as_secs_f64();
        if let Some(gr) = cfg.gravity {
            ctx.backend.add_acceleration(gr, cfg.dt);
        }
        let clock = std::time::Instant::now();
        ctx.backend.classify(&g.x, ctx.solid);
        if let Some(v) = ctx.solid_velocity {
            ctx.backend.set_solid_velocity(v);
        }
        // A skin the grid carries is in `g` already.
        let skin = cfg.surface.filter(|_| !cfg.skin_on_grid).map(|_| {
            let p = &ctx.state.particles;
            let rows = p.surface_indices();
            (
                rows.iter().map(|&i| p.x[i]).collect::<Vec<_>>(),
                rows.iter().map(|&i| p.m[i]).collect::<Vec<_>>(),
            )
        });
        ctx.backend
            .set_volume_target(cfg.volume_correction.map(|kappa| VolumeTarget {
                x: &g.x,
                m: &g.m,
                sources: skin.as_ref().map(|(x, m)| VolumeSources { x, m }),
                density: cfg.density,
                kappa,
                dt: cfg.dt,
            }));
        ctx.stats.wall.projection += clock.elapsed().as_secs_f64();
        Ok(())
    }
}
