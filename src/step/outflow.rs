//! Open faces of the box (an outflow boundary, ours; the paper's jets run in closed boxes): a
//! particle in the grid's last cell layer at a face the scene opens (`domain.outflow`) leaves
//! the simulation, its mass and momentum with it, so jets and sheets that reach the box do not
//! pile up on its walls. What left is counted in `stats.jsonl` (`outflow`).

use super::{Stage, StageId, StepContext, StepError};
use crate::particles::Removal;
use crate::scene::BoxFace;
use serde::Serialize;

/// What left through the open faces in a step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct OutflowReport {
    /// Particles removed.
    pub particles: usize,
    /// Their mass (kg).
    pub mass: f64,
}

/// The outflow stage: removes the particles within one cell `Δx` of an open face.
#[derive(Debug, Clone, Default)]
pub struct Outflow {
    /// The open faces.
    pub faces: Vec<BoxFace>,
}

impl Outflow {
    /// The particles (indices) of `x` within `dx` (m) of an open face of the box `lo`–`hi`.
    pub fn leaving(
        &self,
        x: &[nalgebra::Vector3<f64>],
        lo: &nalgebra::Vector3<f64>,
        hi: &nalgebra::Vector3<f64>,
        dx: f64,
    ) -> Vec<usize> {
        (0..x.len())
            .filter(|&i| {
                self.faces.iter().any(|f| match f.axis() {
                    (a, true) => x[i][a] > hi[a] - dx,
                    (a, false) => x[i][a] < lo[a] + dx,
                })
            })
            .collect()
    }
}

impl Stage for Outflow {
    fn name(&self) -> &'static str {
        StageId::Outflow.name()
    }
    fn run(&mut self, ctx: &mut StepContext<'_>) -> Result<(), StepError> {
        let lat = ctx.backend.lattice();
        let p = &ctx.state.particles;
        let gone = self.leaving(&p.x, &lat.origin, &lat.upper(), lat.dx);
        if gone.is_empty() {
            return Ok(());
        }
        let mass = gone.iter().map(|&i| p.m[i]).sum();
        let removals: Vec<Removal> = gone
            .iter()
            .map(|&index| Removal {
                index,
                heirs: Vec::new(),
            })
            .collect();
        ctx.edit_particles(&[], &removals)
            .map_err(|e| StepError::Stage {
                stage: StageId::Outflow.name(),
                message: e.to_string(),
            })?;
        ctx.stats.outflow = OutflowReport {
            particles: gone.len(),
            mass,
        };
        Ok(())
    }
}
