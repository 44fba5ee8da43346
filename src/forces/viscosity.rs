//! Implicit MLS viscosity on the codim-1/2 particles (paper eq. 13): `f = μ V L u` with the
//! joint diffusion operator (`w21 = 0.25`) and particle volumes `V = m/ρ`, so `f̄ = f(x, 0) = 0`
//! and `L̄ = Δt ∂f/∂u = μ Δt V L` (kg). It enters the viscosity solve
//! `(M − μ Δt V L) u** = M u*` before the coupling ([`ForceStage::Viscous`]).

use super::{Force, ForceContext, ForceError, ForceStage};
use nalgebra::Vector3;

/// Viscosity of dynamic viscosity `mu` (Pa·s) at rest density `density` (kg/m³).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MlsViscosity {
    /// Dynamic viscosity μ (Pa·s).
    pub mu: f64,
    /// Rest density ρ (kg/m³), for `V = m/ρ`.
    pub density: f64,
}

impl MlsViscosity {
    /// `μ τ V_i` per row (`τ = 1` for the force, `Δt` for `L̄`), 0 for fixed rows and rows that
    /// are no diffusion stencil.
    fn coefficients(&self, ctx: &ForceContext<'_>, tau: f64) -> Result<Vec<f64>, ForceError> {
        let g = ctx.diffusion()?;
        let s = ctx.subset;
        Ok((0..s.len())
            .map(|i| {
                if s.fixed[i] || !g.diffusive[i] {
                    0.0
                } else {
                    self.mu * tau * s.mass[i] / self.density
                }
            })
            .collect())
    }
}

impl Force for MlsViscosity {
    fn name(&self) -> &'static str {
        "mls-viscosity"
    }
    fn stage(&self) -> ForceStage {
        ForceStage::Viscous
    }
    fn add_force(
        &self,
        ctx: &ForceContext<'_>,
        _x: &[Vector3<f64>],
        u: &[Vector3<f64>],
        f: &mut [Vector3<f64>],
    ) -> Result<(), ForceError> {
        if self.mu == 0.0 {
            return Ok(());
        }
        let c = self.coefficients(ctx, 1.0)?;
        let st = &ctx.diffusion()?.stencils.stencils;
        for i in 0..f.len() {
            if c[i] == 0.0 {
                continue;
            }
            let lu: Vector3<f64> = st[i]
                .neighbors
                .iter()
                .zip(&st[i].lap)
                .map(|(&q, &w)| w * u[q])
                .sum();
            f[i] += c[i] * lu;
        }
        Ok(())
    }
    fn add_implicit(
        &self,
        ctx: &ForceContext<'_>,
        lbar: &mut Vec<(usize, usize, f64)>,
    ) -> Result<(), ForceError> {
        if self.mu == 0.0 {
            return Ok(());
        }
        let scale = self.coefficients(ctx, ctx.dt)?;
        lbar.extend(ctx.diffusion()?.scaled_triplets(&scale));
        Ok(())
    }
}
