//! Semi-implicit surface tension on sheets and filaments (paper eqs. 14–17):
//! `f = σ S ∇²x` with the joint MLS Laplacian `L`, so `f̄ = σ S L xⁿ` (N) and
//! `L̄ = Δt² ∂f/∂x = σ Δt² S L` (kg).

use super::{Force, ForceContext, ForceError};
use nalgebra::Vector3;

/// Surface tension `σ S L x` on every codim-1/2 particle whose Laplacian row is a diffusion
/// stencil (see [`super::geometry`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceTension {
    /// Surface tension coefficient σ (N/m).
    pub sigma: f64,
}

impl SurfaceTension {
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
        for i in 0..f.len() {
            if ctx.subset.fixed[i] || !g.operator.diffusive[i] {
                continue;
            }
            let kappa = st[i].mean_curvature_vector(x, i);
            f[i] += self.sigma * g.areas[i].surface * kappa;
        }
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
                    self.sigma * ctx.dt * ctx.dt * g.areas[i].surface
                }
            })
            .collect();
        lbar.extend(g.operator.scaled_triplets(&scale));
        Ok(())
    }
    fn energy(&self, ctx: &ForceContext<'_>) -> Result<Option<f64>, ForceError> {
        self.check()?;
        let g = ctx.tension()?;
        Ok(Some(
            self.sigma * g.areas.iter().map(|a| a.surface).sum::<f64>(),
        ))
    }
    fn count(&self, ctx: &ForceContext<'_>) -> Option<usize> {
        ctx.built_tension()
            .map(|g| g.operator.non_diffusive(&ctx.subset.fixed))
    }
}
