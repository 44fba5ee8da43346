//! Wind on films (effect `wind`, ours: the paper blows its bubble with "wind" and gives no
//! model). The air moving at `w` relative to a film particle presses on its face with the
//! stagnation pressure of the velocity across it,
//!
//! ```text
//! F_p = ½ ρ_air |v_n| v_n A_p n_p,    v_n = (w − u_p) · n_p,
//! ```
//!
//! with `A_p = S_p / 2` the one-sided area of the patch (`S_p` its doubled area, App. D) and
//! `n_p` its normal (either sign gives the same force). Air moving along the film presses
//! nothing, and a film carried with the wind feels none. `u_p` is the particle's velocity at
//! the step's start, so the force is independent of `x` and `u` at fixed geometry and its `L̄`
//! is zero, as for the rim tension. Only free films (codim 1 with a thickness, not fixed)
//! feel it: a volume's skin bounds liquid the grid moves, and the wind's traction on it is
//! not modelled.

use super::{Force, ForceContext, ForceError};
use crate::particles::Codim;
use nalgebra::Vector3;

/// Wind pressure on free films.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wind {
    /// Wind velocity `w` (m/s).
    pub velocity: Vector3<f64>,
    /// Air density `ρ_air` (kg/m³).
    pub air_density: f64,
}

impl Force for Wind {
    fn name(&self) -> &'static str {
        "wind"
    }
    fn add_force(
        &self,
        ctx: &ForceContext<'_>,
        _x: &[Vector3<f64>],
        _u: &[Vector3<f64>],
        f: &mut [Vector3<f64>],
    ) -> Result<(), ForceError> {
        let g = ctx.tension()?;
        let p = ctx.particles;
        for (k, fk) in f.iter_mut().enumerate() {
            let i = ctx.subset.rows[k];
            if ctx.subset.fixed[k] || p.codim[i] != Codim::Sheet || !(p.thickness[i] > 0.0) {
                continue;
            }
            let n = g.directions[k];
            if n.norm_squared() < 0.5 {
                continue;
            }
            let vn = (self.velocity - p.u[i]).dot(&n);
            let area = 0.5 * g.areas[k].surface;
            *fk += 0.5 * self.air_density * vn.abs() * vn * area * n;
        }
        Ok(())
    }
    fn count(&self, ctx: &ForceContext<'_>) -> Option<usize> {
        let p = ctx.particles;
        Some(
            ctx.subset
                .rows
                .iter()
                .zip(&ctx.subset.fixed)
                .filter(|(&i, &fixed)| !fixed && p.codim[i] == Codim::Sheet && p.thickness[i] > 0.0)
                .count(),
        )
    }
}
