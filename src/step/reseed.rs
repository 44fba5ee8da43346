//! Reseeding (paper Alg. 1 step 3, §9): codim-1 particles inserted into a sheet's gaps and
//! removed from its crowds ([`crate::reseed`]), mass, momentum and the transfer's state kept
//! ([`StepContext::edit_particles`]).
//!
//! Once a step ([`Stage::once_per_step`]): a step divided for its free films' capillary limit
//! ([`crate::step::capillary`]) reseeds in its first substep only. Each pass may take a donor
//! down to half its mass, and light films are what divide a step, so a pass in every substep
//! fed itself: at a water bell's torn sheet edge (one jet on a disc, Δx = 1 mm, sampling 3) the
//! lightest free film went from 2.6e-10 kg to 3e-20 kg in three steps of 9–16 substeps and the
//! step was refused (it would have needed 1.4 million substeps).

use super::{Stage, StageId, StepContext, StepError};
use crate::reseed::{plan_insertions_spaced, plan_light_removals, plan_removals, ReseedReport};

/// The reseeding stage at support `h` (m), removing below `delta` (m).
#[derive(Debug, Clone, Copy)]
pub struct Reseeding {
    /// MLS support radius `h` (m).
    pub h: f64,
    /// Removal distance `δ` (m; the paper's `0.1h–0.2h`).
    pub delta: f64,
    /// The scene's particle spacing `Δx / sampling` (m): sheets are reseeded at
    /// `max(h, 3 · spacing)` ([`plan_insertions_spaced`]).
    pub spacing: f64,
}

impl Stage for Reseeding {
    fn name(&self) -> &'static str {
        StageId::Reseeding.name()
    }
    fn once_per_step(&self) -> bool {
        true
    }
    fn run(&mut self, ctx: &mut StepContext<'_>) -> Result<(), StepError> {
        let clock = std::time::Instant::now();
        let fail = |e: crate::particles::EditError| StepError::Stage {
            stage: StageId::Reseeding.name(),
            message: e.to_string(),
        };
        // An empty plan (the usual step) edits nothing and remaps no transfer state.
        let ins = plan_insertions_spaced(&ctx.state.particles, self.h, self.spacing);
        if !ins.is_empty() {
            ctx.edit_particles(&ins, &[]).map_err(fail)?;
        }
        let rem = plan_removals(&ctx.state.particles, self.delta);
        if !rem.is_empty() {
            ctx.edit_particles(&[], &rem).map_err(fail)?;
        }
        let light = plan_light_removals(&ctx.state.particles, self.h);
        if !light.is_empty() {
            ctx.edit_particles(&[], &light).map_err(fail)?;
        }
        let (inserted, removed) = (ins.len(), rem.len() + light.len());
        ctx.stats.reseeding = ReseedReport { inserted, removed };
        ctx.stats.wall.surface += clock.elapsed().as_secs_f64();
        Ok(())
    }
}
