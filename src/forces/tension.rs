//! Semi-implicit surface tension on sheets and filaments (paper eqs. 14–17):
//! `f = σ S ∇²x` with the joint MLS Laplacian `L`, so `f̄ = σ S L xⁿ` (N) and
//! `L̄ = Δt² ∂f/∂x = σ Δt² S L` (kg).

use super::{Force, ForceContext, ForceError, Modulation};
use nalgebra::Vector3;
use rayon::prelude::*;

/// The largest mean-curvature vector `|L x|` (1/m) that a surface sampled within the support
/// `h` (m) can show: that of a sphere of diameter `h`, `4/h`. A tighter bend is below what
/// the particles resolve; a stencil that reports one is a noisy fit (measured: a reseeded skin
/// particle in a Savart sheet's thick edge with `|L x|` of 2.7e5 1/m, 22 times this bound at
/// `h` = 1 mm, whose explicit force alone gave it 35 m/s in one step and threw 233 particles
/// of its neighbourhood to 5–24 m/s through the constraint faces).
pub fn max_curvature(h: f64) -> f64 {
    4.0 / h
}

/// Surface tension `σ S L x` on every codim-1/2 particle whose Laplacian row is a diffusion
/// stencil (see [`super::geometry`]), with `L x` held to [`max_curvature`] in length (the
/// implicit part, `σ Δt² S L`, is left whole: it only damps). With a [`Modulation`], particle
/// `p`'s σ is `σ k(x_pⁿ)` in its force, its row of `L̄` and its energy (`k` at the step's
/// geometry, like `S` and `L`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceTension {
    /// Surface tension coefficient σ (N/m).
    pub sigma: f64,
    /// A saw-tooth of the yaw angle on σ (the fluid polygon whose sheet's edge is volume, not
    /// rim), or none.
    pub modulation: Option<Modulation>,
}

impl SurfaceTension {
    /// Uniform tension σ (N/m).
    pub fn new(sigma: f64) -> Self {
        Self {
            sigma,
            modulation: None,
        }
    }

    /// σ at particle position `x` (N/m).
    fn sigma_at(&self, x: &Vector3<f64>) -> f64 {
        self.modulation
            .map_or(self.sigma, |m| self.sigma * m.factor(x))
    }

    fn check(&self) -> Result<(), ForceError> {
        if self.sigma.is_finite() && self.sigma >= 0.0 {
            Ok(())
        } else {
            Err(ForceError::Invalid(format!(
                "surface tension σ = {} N/m must be finite and ≥ 0",
                self.sigma
            )))
        }
    }
}

impl Force for SurfaceTension {
    fn name(&self) -> &'static str {
        "surface-tension"
    }
    fn add_force(
        &self,
        ctx: &ForceContext<'_>,
        x: &[Vector3<f64>],
        _u: &[Vector3<f64>],
        f: &mut [Vector3<f64>],
    ) -> Result<(), ForceError> {
        self.check()?;
        let g = ctx.tension()?;
        let st = &g.operator.stencils.stencils;
        let kmax = max_curvature(ctx.h);
        f.par_iter_mut().enumerate().for_each(|(i, fi)| {
            if ctx.subset.fixed[i] || !g.operator.diffusive[i] {
                return;
            }
            let kappa = st[i].mean_curvature_vector(x, i);
            let k = kappa.norm();
            let kappa = if k > kmax { kappa * (kmax / k) } else { kappa };
            *fi += self.sigma_at(&ctx.subset.x[i]) * g.areas[i].surface * kappa;
        });
        Ok(())
    }
    fn add_implicit(
        &self,
        ctx: &ForceContext<'_>,
        lbar: &mut Vec<(usize, usize, f64)>,
    ) -> Result<(), ForceError> {
        self.check()?;
        let g = ctx.tension()?;
        let scale: Vec<f64> = (0..ctx.subset.len())
            .map(|i| {
                if ctx.subset.fixed[i] || !g.operator.diffusive[i] {
                    0.0
                } else {
                    self.sigma_at(&ctx.subset.x[i]) * ctx.dt * ctx.dt * g.areas[i].surface
                }
            })
            .collect();
        let trip = g.operator.scaled_triplets(&scale);
        if lbar.is_empty() {
            // The first implicit force: its triplets are the list (no copy).
            *lbar = trip;
        } else {
            lbar.extend(trip);
        }
        Ok(())
    }
    fn energy(&self, ctx: &ForceContext<'_>) -> Result<Option<f64>, ForceError> {
        self.check()?;
        let g = ctx.tension()?;
        let energy = match self.modulation {
            None => self.sigma * g.areas.iter().map(|a| a.surface).sum::<f64>(),
            Some(_) => g
                .areas
                .iter()
                .zip(&ctx.subset.x)
                .map(|(a, x)| self.sigma_at(x) * a.surface)
                .sum(),
        };
        Ok(Some(energy))
    }
    fn count(&self, ctx: &ForceContext<'_>) -> Option<usize> {
        ctx.built_tension()
            .map(|g| g.operator.non_diffusive(&ctx.subset.fixed))
    }
}
