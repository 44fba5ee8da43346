//! The line tension at a contact line: a volume skin's open edge on a solid.
//!
//! A surface's tension on a patch is `σ ∮ ν dl` over its boundary, which equals
//! `σ ∫ ∇²x dA` over the patch: inside a skin the MLS Laplacian carries all of it, but where
//! the liquid's surface ends (a skin ending on a wall: a drop's contact line, its spreading
//! lamella's rim) the boundary term, a line force `σ` per unit length pulling the edge back
//! into the skin, has no smooth part for a one-sided fit to see. paper §6 puts it on codim-2
//! rim particles (`2σ l_p`, two sides); a volume's skin has one side, so `σ l_p`. Only edges
//! near a solid get it: elsewhere a gap in a volume's skin is a sampling hole over liquid that
//! the 0 → 1 rule refills, not an end of the surface, and pulling its edge back would widen
//! it (measured: an oscillating droplet grew up to 32 such edges a step and its period moved
//! by 2.7 points). Measured on the droplet-on-plane scene: without it the lamella spread
//! faster and further (docs/validation.md).
//!
//! The edge test is paper §8's 1 → 2 rule: cones of half-angle π/6 along `±b2`, an edge when
//! exactly one holds codim-1/2 neighbours (within `h`, the stencil's). `b2` is the tangent-plane
//! direction of the neighbours' mean offset `ĉ` (for a half-disc of neighbours the PCA `b2`,
//! with its sign: into the skin). A wall does not fill a cone here: a skin that ends on a wall
//! has an edge there. `l_p` is the mean distance to the two nearest codim-1/2 neighbours.

use super::geometry::Subset;
use super::{Force, ForceContext, ForceError};
use crate::grid::projection::SolidPhi;
use crate::mls::StencilSet;
use crate::particles::{Codim, Particles};
use nalgebra::Vector3;
use std::sync::atomic::{AtomicUsize, Ordering};

/// `σ l_p ĉ` (N) on every contact-line particle of a volume's skin (codim 1, `thickness = 0`,
/// not fixed, on an open edge within `h` of a solid); nothing without a solid. Independent of
/// `x` and `u` at fixed geometry: no `L̄`.
#[derive(Debug, Default)]
pub struct ContactLine {
    /// Surface tension coefficient σ (N/m).
    pub sigma: f64,
    /// Edges found by the last [`Force::add_force`].
    edges: AtomicUsize,
}

impl ContactLine {
    /// Its name in reports.
    pub const NAME: &'static str = "contact-line";

    /// The contact-line tension with coefficient `sigma` (N/m).
    pub fn new(sigma: f64) -> Self {
        Self {
            sigma,
            edges: AtomicUsize::new(0),
        }
    }

    fn find_edges(&self, ctx: &ForceContext<'_>) -> Result<Vec<Option<Vector3<f64>>>, ForceError> {
        let Some(phi) = ctx.solid else {
            return Ok(vec![None; ctx.subset.len()]);
        };
        let g = ctx.tension()?;
        Ok(skin_edges(
            ctx.particles,
            ctx.subset,
            &g.operator.stencils,
            self.sigma,
            phi,
            ctx.h,
        ))
    }
}

impl Force for ContactLine {
    fn name(&self) -> &'static str {
        Self::NAME
    }
    fn add_force(
        &self,
        ctx: &ForceContext<'_>,
        _x: &[Vector3<f64>],
        _u: &[Vector3<f64>],
        f: &mut [Vector3<f64>],
    ) -> Result<(), ForceError> {
        let edges = self.find_edges(ctx)?;
        self.edges.store(
            edges.iter().filter(|e| e.is_some()).count(),
            Ordering::Relaxed,
        );
        for (fi, e) in f.iter_mut().zip(edges) {
            if let Some(e) = e {
                *fi += e;
            }
        }
        Ok(())
    }
    fn count(&self, _ctx: &ForceContext<'_>) -> Option<usize> {
        Some(self.edges.load(Ordering::Relaxed))
    }
}

/// Per subset entry: `Some(σ l_p ĉ)` on a contact line, `None` elsewhere.
fn skin_edges(
    p: &Particles,
    s: &Subset,
    st: &StencilSet,
    sigma: f64,
    solid: SolidPhi<'_>,
    h: f64,
) -> Vec<Option<Vector3<f64>>> {
    let rows = &s.rows;
    let cos_cone = (std::f64::consts::PI / 6.0).cos();
    (0..rows.len())
        .map(|i| {
            let g = rows[i];
            if s.codim[i] != Codim::Sheet
                || s.fixed[i]
                || p.thickness[g] != 0.0
                || !(solid(&s.x[i]) < h)
            {
                return None;
            }
            let n = st.stencils[i].direction;
            if !(n.norm() > 0.0) {
                return None;
            }
            // The subset holds codim-1/2 particles only, so every stencil neighbour counts.
            let offsets = || {
                st.stencils[i]
                    .neighbors
                    .iter()
                    .filter(move |&&j| j != i)
                    .map(|&j| s.x[j] - s.x[i])
                    .filter(|d| d.norm() > 0.0)
            };
            let (sum, count) =
                offsets().fold((Vector3::zeros(), 0usize), |(a, k), d| (a + d, k + 1));
            if count < 2 {
                return None;
            }
            let mean = sum / count as f64;
            let c = mean - n * n.dot(&mean);
            if !(c.norm() > 0.0) {
                return None;
            }
            let c = c.normalize();
            // One more pass: the two cones and the two nearest distances.
            let (mut inward, mut outward) = (false, false);
            let (mut d1, mut d2) = (f64::INFINITY, f64::INFINITY);
            for d in offsets() {
                let (along, len) = (d.dot(&c), d.norm());
                inward |= along >= cos_cone * len;
                outward |= -along >= cos_cone * len;
                if len < d1 {
                    (d1, d2) = (len, d1);
                } else if len < d2 {
                    d2 = len;
                }
            }
            if !inward || outward {
                return None;
            }
            let l = 0.5 * (d1 + d2);
            Some(sigma * l * c)
        })
        .collect()
}
