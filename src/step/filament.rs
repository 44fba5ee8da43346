//! A free filament's own capillary pressure along it ([`crate::forces::filament`]), after the
//! solve: each free filament particle's radius becomes `r_p = √(m_p/(ρπl_p))` of its tube at
//! `xⁿ`, and its velocity gains `Δt F_p / m_p` along its tangent (explicit, like the bud
//! tension it replaces; the solve's own change along the tangent has been dropped).

use super::{Stage, StageId, StepContext, StepError};
use crate::forces::filament::{filament_pressure, free_filaments, spacing_wave_frequency};

/// The filament-pressure stage.
#[derive(Debug, Clone, Copy)]
pub struct FilamentPressure {
    /// MLS support radius `h` (m): links reach at most this far.
    pub h: f64,
    /// Surface tension σ (N/m).
    pub sigma: f64,
    /// Liquid density ρ (kg/m³).
    pub density: f64,
}

impl Stage for FilamentPressure {
    fn name(&self) -> &'static str {
        StageId::FilamentPressure.name()
    }
    fn run(&mut self, ctx: &mut StepContext<'_>) -> Result<(), StepError> {
        let clock = std::time::Instant::now();
        let p = &ctx.state.particles;
        let free = free_filaments(p, self.h);
        if free.is_empty() {
            return Ok(());
        }
        let fp = filament_pressure(p, &free, self.h, self.sigma, self.density);
        let dt = ctx.config.dt;
        // Each particle's row in the solve's subset (the velocities the solve wrote).
        let row = ctx.subset_rows();
        let p = &mut ctx.state.particles;
        for (a, &i) in fp.idx.iter().enumerate() {
            if !fp.radius[a].is_finite() || !(fp.radius[a] > 0.0) {
                return Err(StepError::Stage {
                    stage: StageId::FilamentPressure.name(),
                    message: format!(
                        "filament particle {i} has radius {} m (mass {} kg, length {} m); check its mass",
                        fp.radius[a], p.m[i], fp.length[a]
                    ),
                });
            }
            p.r[i] = fp.radius[a];
            if !(p.m[i] > 0.0) {
                continue;
            }
            let du = dt * fp.force[a] / p.m[i];
            match (ctx.surface.as_mut(), row[i]) {
                (Some(s), Some(k)) => s.u[k] += du,
                _ => p.u[i] += du,
            }
        }
        ctx.stats
            .force_counts
            .push(("filament-pressure", fp.idx.len()));
        ctx.stats.filament_wave_step = fp
            .radius
            .iter()
            .zip(&fp.length)
            .filter(|(&r, _)| r < 2.0 * self.h)
            .map(|(&r, &l)| dt * spacing_wave_frequency(r, l, self.sigma, self.density))
            .fold(0.0, f64::max);
        ctx.stats.wall.surface += clock.elapsed().as_secs_f64();
        Ok(())
    }
}
