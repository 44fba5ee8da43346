//! The codim-1/2 forces of the coupled solve (paper eqs. 14–17): `f̄` and `L̄` summed over the
//! forces of [`ForceStage::Coupled`], and the particles' control areas and normals refreshed
//! from the tension geometry.
//!
//! Two changes to the paper's system, each measured on an oscillating drop
//! (docs/accuracy/surface-tension.md):
//!
//! - **Tension damping δ.** The paper takes the force at `xⁿ⁺¹ = xⁿ + Δt uⁿ⁺¹` (a backward
//!   step: `M uⁿ⁺¹ = M u** + Δt f̄ + L̄ uⁿ⁺¹`), which damps a capillary mode of frequency ω by
//!   about `π ω Δt` of its amplitude per period. Here the force is taken at
//!   `xⁿ + Δt (uⁿ⁺¹ − (1 − δ) u**)`: `Δt f̄` gains `−(1 − δ) L̄ u**`. For a linear oscillator
//!   the update's determinant is `(1 + (1 − δ) ω²Δt²)/(1 + ω²Δt²)`: 1 (no damping) at
//!   δ = 0, and it stays stable at every Δt (trace in (1, 2]).
//! - **Skin inertia.** A volume skin particle's mass is already on the grid (the faces'
//!   `θ ρ Δx³` reach the skin), so its rows carry `numerics.skin_inertia` of it.

use super::{Stage, StageId, StepConfig, StepContext, StepError, SurfaceConfig, SurfaceState};
use crate::forces::{ContactLine, ForceContext, ForceStage, Subset, SurfaceSystem};
use crate::particles::Particles;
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
        crate::forces::filament::update_tube_radii(
            &mut ctx.state.particles,
            self.surface.h,
            ctx.config.density,
        );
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
        // A coupling that takes the tension explicitly (weak tension on a volume's skin) uses
        // no `L̄`: none is built.
        let skin_only = ctx.has_grid()
            && subset
                .rows
                .iter()
                .all(|&i| p.fixed[i] || p.is_volume_skin(i));
        let implicit = ctx.coupling.uses_implicit(ctx.config.dt, skin_only);
        let mut sys = SurfaceSystem::assemble_with(&fc, ctx.forces, ForceStage::Coupled, implicit)?;
        drop(fc);
        let u: Vec<Vector3<f64>> = sys.rows.iter().map(|&i| ctx.state.particles.u[i]).collect();
        relax_damping(&mut sys, &u, ctx.config);
        if ctx.has_grid() {
            // Without a grid no face holds the skin's mass: it keeps all of it.
            scale_skin_inertia(&mut sys, &ctx.state.particles, ctx.config.skin_inertia);
        }
        let p = &mut ctx.state.particles;
        if sys.areas.len() == sys.rows.len() {
            for (k, &i) in sys.rows.iter().enumerate() {
                p.area[i] = sys.areas[k].surface;
                film_thickness(p, i, ctx.config.density);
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
        ctx.stats.energy.surface = sys.energy;
        ctx.surface = Some(SurfaceState {
            system: sys,
            x: subset.x,
            u,
        });
        ctx.stats.wall.surface += clock.elapsed().as_secs_f64();
        Ok(())
    }
}

/// The tension damping δ: `f̄ −= (1 − δ) L̄ u** / Δt`, so that the coupled forces act at
/// `xⁿ + Δt (uⁿ⁺¹ − (1 − δ) u**)` (module docs). Nothing at δ = 1.
fn relax_damping(sys: &mut SurfaceSystem, u: &[Vector3<f64>], cfg: &StepConfig) {
    let keep = 1.0 - cfg.tension_damping;
    if keep <= 0.0 || sys.lbar.nnz() == 0 {
        return;
    }
    for (k, f) in sys.fbar.iter_mut().enumerate() {
        let (cols, vals) = sys.lbar.row(k);
        let lu: Vector3<f64> = cols
            .iter()
            .zip(vals)
            .map(|(&q, &v)| v * u[q as usize])
            .sum();
        *f -= keep / cfg.dt * lu;
    }
}

/// A volume skin particle's rows carry `share` of its mass (module docs).
fn scale_skin_inertia(sys: &mut SurfaceSystem, p: &Particles, share: f64) {
    if share == 1.0 {
        return;
    }
    for (k, &i) in sys.rows.iter().enumerate() {
        if p.is_volume_skin(i) {
            sys.mass[k] *= share;
        }
    }
}

/// A free film particle's thickness from its mass and area (paper App. D: a film particle is
/// a patch of liquid of one-sided area `S/2`, `S` its doubled Voronoi area):
/// `τ = 2 m / (ρ S)` (m), so a film that stretches thins and one that gathers liquid thickens.
/// A volume's skin (thickness 0), a fixed particle and an area of 0 are left as they are.
fn film_thickness(p: &mut Particles, i: usize, rho: f64) {
    if p.is_free_film(i) && p.area[i] > 0.0 {
        let tau = 2.0 * p.m[i] / (rho * p.area[i]);
        if tau.is_finite() && tau > 0.0 {
            p.thickness[i] = tau;
        }
    }
}
