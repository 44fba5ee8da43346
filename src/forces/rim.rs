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
    /// A saw-tooth of the yaw angle on it (the fluid polygon), or none.
    pub modulation: Option<Modulation>,
}

/// The rim tension's factor `1 + a (2 frac(N θ / 2π) − 1)` at the yaw angle `θ` of a position
/// about an axis (paper §10.2: "we multiply the rim surface tension with a period saw-tooth
/// function parameterized by the yaw angle of the relative particle position").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Modulation {
    /// Periods `N` over a turn.
    pub corners: usize,
    /// Amplitude `a`, in [0, 1).
    pub amplitude: f64,
    /// A point on the axis (m).
    pub center: Vector3<f64>,
    /// The axis (unit).
    pub axis: Vector3<f64>,
    /// The directions `θ = 0` and `θ = π/2` normal to the axis (unit).
    e1: Vector3<f64>,
    e2: Vector3<f64>,
}

impl Modulation {
    /// From a scene's `fluid.rim_modulation` (checked there: axis ≠ 0).
    pub fn new(corners: usize, amplitude: f64, center: Vector3<f64>, axis: Vector3<f64>) -> Self {
        let axis = axis.normalize();
        let e1 = axis.cross(&Vector3::x());
        let e1 = if e1.norm_squared() > 1e-6 {
            e1.normalize()
        } else {
            axis.cross(&Vector3::z()).normalize()
        };
        Self {
            corners,
            amplitude,
            center,
            axis,
            e1,
            e2: axis.cross(&e1),
        }
    }

    /// The yaw angle `θ ∈ (−π, π]` of `x` about the axis, from a fixed direction normal to it
    /// (`axis × x̂`, or `axis × ẑ` for an axis along `x`); 0 on the axis.
    pub fn yaw(&self, x: &Vector3<f64>) -> f64 {
        let d = x - self.center;
        d.dot(&self.e2).atan2(d.dot(&self.e1))
    }

    /// The factor at `x`, in `[1 − a, 1 + a)`.
    pub fn factor(&self, x: &Vector3<f64>) -> f64 {
        let turns = self.corners as f64 * self.yaw(x) / std::f64::consts::TAU;
        1.0 + self.amplitude * (2.0 * turns.rem_euclid(1.0) - 1.0)
    }
}

impl Force for RimTension {
    fn name(&self) -> &'static str {
        "rim-tension"
    }
    fn add_force(
        &self,
        ctx: &ForceContext<'_>,
        x: &[Vector3<f64>],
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
            let k = self.modulation.map_or(1.0, |m| m.factor(&x[i]));
            f[i] += k * self.sigma * g.areas[i].rim / rp * g.rim_dir[i];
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
