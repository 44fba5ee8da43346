//! Explicit rim and bud tension on filaments (paper §6, App. D): a codim-2 particle at a
//! sheet's edge is pulled into the sheet with `σ S_r / r_p = 2σ l_p` (N) along `b2`, and a
//! filament's end into the filament with `σ S_b / r_p = σ π r_p` (N) along its tangent. Both
//! are independent of `x` and `u` at fixed geometry, so their `L̄` is zero.

use super::area::bud_area;
use super::{Force, ForceContext, ForceError};
use nalgebra::Vector3;

/// Rim tension `σ S_r / r_p` along the rim's direction into the sheet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RimTension {
    /// Surface tension coefficient σ (N/m).
    pub sigma: f64,
}

impl Force for RimTension {
    fn name(&self) -> &'static str {
        "rim-tension"
    }
    fn add_force(
        &self,
        ctx: &ForceContext<'_>,
        _x: &[Vector3<f64>],
        _u: &[Vector3<f64>],
        f: &mut [Vector3<f64>],
    ) -> Result<(), ForceError> {
        let g = ctx.tension()?;
        let r = &ctx.particles.r;
        for i in 0..f.len() {
            if ctx.subset.fixed[i] || !(g.areas[i].rim > 0.0) {
                continue;
            }
            let rp = r[ctx.subset.rows[i]].max(f64::MIN_POSITIVE);
            f[i] += self.sigma * g.areas[i].rim / rp * g.rim_dir[i];
        }
        Ok(())
    }
    fn count(&self, ctx: &ForceContext<'_>) -> Option<usize> {
        ctx.built_tension()
            .map(|g| g.areas.iter().filter(|a| a.rim > 0.0).count())
    }
}

/// Bud tension `σ S_b / r_p` at a filament's end, along its tangent into the filament.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BudTension {
    /// Surface tension coefficient σ (N/m).
    pub sigma: f64,
}

impl Force for BudTension {
    fn name(&self) -> &'static str {
        "bud-tension"
    }
    fn add_force(
        &self,
        ctx: &ForceContext<'_>,
        _x: &[Vector3<f64>],
        _u: &[Vector3<f64>],
        f: &mut [Vector3<f64>],
    ) -> Result<(), ForceError> {
        let g = ctx.tension()?;
        let r = &ctx.particles.r;
        for i in 0..f.len() {
            if ctx.subset.fixed[i] || g.bud_dir[i] == Vector3::zeros() {
                continue;
            }
            let rp = r[ctx.subset.rows[i]];
            f[i] += self.sigma * bud_area(rp) / rp.max(f64::MIN_POSITIVE) * g.bud_dir[i];
        }
        Ok(())
    }
    fn count(&self, ctx: &ForceContext<'_>) -> Option<usize> {
        ctx.built_tension()
            .map(|g| g.bud_dir.iter().filter(|d| **d != Vector3::zeros()).count())
    }
}
