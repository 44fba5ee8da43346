//! New particles from the scene's jets: every disc layer due by the step's time (paper App. E:
//! jets as discs whose outline is codim 1).

use super::{Stage, StepContext, StepError};
use crate::particles::Particles;
use crate::scene::emit;
use crate::scene::format::{Emitter, Solid};
use nalgebra::Vector3;

/// Where new particles go and what they start with.
#[derive(Debug, Clone)]
pub struct Emit {
    /// The scene's emitters (only jets emit during a run).
    pub emitters: Vec<Emitter>,
    /// Particle spacing `s` (m).
    pub spacing: f64,
    /// Rest density ρ (kg/m³).
    pub density: f64,
    /// Solids (samples inside them are dropped), when enabled.
    pub solids: Option<Vec<Solid>>,
}

impl Emit {
    /// Append `samples` with velocity `u` (and a film thickness, fixed flag) to `p`, dropping
    /// those inside a solid.
    pub fn add(
        &self,
        p: &mut Particles,
        samples: &[emit::Sample],
        u: Vector3<f64>,
        thickness: Option<f64>,
        fixed: bool,
    ) {
        let kept: Vec<emit::Sample> = samples
            .iter()
            .filter(|s| {
                self.solids
                    .as_ref()
                    .is_none_or(|so| emit::solid_distance(so, &s.x) > 0.0)
            })
            .copied()
            .collect();
        emit::append(p, &kept, u, self.density, self.spacing, thickness, fixed);
    }

    /// Emit every jet layer due by time `t` (s): layer `k` leaves the nozzle when the jet has
    /// run `k s`, and is placed where it has travelled since. `emitted[i]` counts emitter
    /// `i`'s layers so far.
    pub fn jets(&self, p: &mut Particles, emitted: &mut [u64], t: f64) {
        let s = self.spacing;
        for (i, e) in self.emitters.iter().enumerate() {
            let Emitter::Jet {
                center,
                direction,
                radius,
                speed,
                start,
                stop,
                ..
            } = *e
            else {
                continue;
            };
            let until = stop.map_or(t, |st| t.min(st));
            if until < start {
                continue;
            }
            let run = speed * (until - start);
            let due = (run / s).floor() as u64 + 1;
            let dir = Vector3::from_column_slice(&direction).normalize();
            while emitted[i] < due {
                let k = emitted[i];
                let travelled = speed * (t - start) - k as f64 * s;
                let layer = emit::jet_layer(&center, &direction, radius, s, travelled.max(0.0));
                self.add(p, &layer, dir * speed, None, false);
                emitted[i] += 1;
            }
        }
    }

    /// Does any emitter emit during a run?
    pub fn has_jets(&self) -> bool {
        self.emitters
            .iter()
            .any(|e| matches!(e, Emitter::Jet { .. }))
    }
}

impl Stage for Emit {
    fn name(&self) -> &'static str {
        super::StageId::Emit.name()
    }
    fn run(&mut self, ctx: &mut StepContext<'_>) -> Result<(), StepError> {
        let c = std::time::Instant::now();
        let st = &mut *ctx.state;
        self.jets(&mut st.particles, &mut st.emitted_layers, ctx.time);
        ctx.stats.wall.emit = c.elapsed().as_secs_f64();
        Ok(())
    }
}
