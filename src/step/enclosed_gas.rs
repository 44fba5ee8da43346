//! Enclosed gas (ours; the paper names its absence as a limit, §11): a closed film holds the
//! gas inside it, an isothermal ideal gas `p V = const`, so a bubble keeps its size instead of
//! collapsing under its own tension.
//!
//! After the solve, each step:
//! 1. **Closed films.** The free film particles (codim 1 with a thickness, not fixed) are
//!    linked to those within `h`; a connected piece is a bubble when no codim-2 particle (a
//!    rim, a ring) lies within `h` of it and its vector area closes, `|Σ_p A_p n̂_p| ≤ 0.1 Σ_p
//!    A_p`, with `A_p = S_p/2` the one-sided area and `n̂_p` the normal turned away from the
//!    piece's centroid `c` (so a bubble is taken as star-shaped about `c`). Its volume is the
//!    divergence theorem's `V = ⅓ Σ_p A_p (x_p − c)·n̂_p`.
//! 2. **Its gas.** A bubble seen for the first time holds `pV` at the pressure that balances its
//!    two surfaces, `p = p_a + 4σ/R`, `R = (3V/4π)^{1/3}`, `p_a` the ambient pressure; a bubble
//!    seen before (its centroid within its mean radius of one of the last step's) keeps its
//!    `pV`; pieces of one bubble share it by volume.
//! 3. **The pressure, implicitly.** The excess pressure `Δp` accelerates the bubble's film
//!    along its normals, `uⁿ⁺¹_p = u*_p + Δt Δp (A/M) n̂_p` with `A = Σ A_p` and `M = Σ m_p`
//!    (the pressure per area of a film of the bubble's mean thickness), taken at the end of the
//!    step (backward Euler, so that the stiff gas, whose volume mode is far faster than any
//!    step, cannot blow up): with `W = V + Δt Σ A_p n̂_p·u*_p` and `K = A²/M`, the volume after
//!    the step is `W + Δt² K Δp`, and `(p_a + Δp)(W + Δt² K Δp) = pV`, a quadratic in `Δp`
//!    whose positive-pressure root is taken. The velocity change's mean over mass (zero on a
//!    closed smooth surface, small on a sampled one) is taken back, so momentum is exact.
//!    The pressure per particle, `Δt Δp A_p/m_p = Δt Δp/(ρ τ_p)`, was tried first: a thinner
//!    patch is pushed out faster, thins as it bulges (`τ = 2m/(ρS)`), and a bubble of 320
//!    particles (2.5 supports per radius) broke up within 80 steps, at half the step too; with
//!    the mean acceleration it stays whole.
//!
//! What it leaves out: the gas's own energy (`pV ln(V₀/V)`) is not in the energy budget; a
//! bubble that is not star-shaped about its centroid is measured wrongly (its normals turn
//! inwards in places); a resumed run takes each bubble's gas afresh from its volume at the
//! resume; a sealed volume of liquid around a gas pocket is not handled (films only).

use super::{Stage, StageId, StepContext, StepError};
use crate::neighbors::CellGrid;
use crate::particles::{Codim, Particles};
use nalgebra::Vector3;

/// The vector-area closure below which a film piece counts as closed: `|Σ A n̂| / Σ A`.
pub const CLOSURE: f64 = 0.1;

/// A closed film and what it encloses.
#[derive(Debug, Clone, PartialEq)]
pub struct Bubble {
    /// Its particles.
    pub members: Vec<usize>,
    /// Centroid of its particles (m).
    pub centroid: Vector3<f64>,
    /// Mean distance of its particles from the centroid (m).
    pub radius: f64,
    /// Enclosed volume (m³).
    pub volume: f64,
    /// Each member's one-sided area times its outward normal (m²).
    pub area_normal: Vec<Vector3<f64>>,
}

/// The free films' connected pieces (particles linked within `h`) that are closed (module
/// docs, step 1), each with its volume.
pub fn closed_films(p: &Particles, h: f64) -> Vec<Bubble> {
    let films: Vec<usize> = (0..p.len())
        .filter(|&i| {
            p.is_free_film(i)
                && p.area[i] > 0.0
                && p.m[i] > 0.0
                && p.x[i].iter().all(|c| c.is_finite())
        })
        .collect();
    if films.len() < 4 || !(h > 0.0) {
        return Vec::new();
    }
    let xs: Vec<Vector3<f64>> = films.iter().map(|&i| p.x[i]).collect();
    let search = CellGrid::new(&xs, h);
    let pieces = search.pieces(&xs, h);
    let rims: Vec<Vector3<f64>> = (0..p.len())
        .filter(|&i| p.codim[i] == Codim::Filament)
        .map(|i| p.x[i])
        .collect();
    let rim_search = (!rims.is_empty()).then(|| CellGrid::new(&rims, h));
    let mut out = Vec::new();
    let mut nb = Vec::new();
    for piece in pieces {
        if piece.len() < 4 {
            continue;
        }
        let edged = rim_search.as_ref().is_some_and(|s| {
            piece.iter().any(|&a| {
                s.within_any_order(&xs[a], h, &mut nb);
                !nb.is_empty()
            })
        });
        if edged {
            continue;
        }
        let members: Vec<usize> = piece.iter().map(|&a| films[a]).collect();
        if let Some(b) = bubble_of(p, members) {
            out.push(b);
        }
    }
    out
}

/// The piece `members` as a bubble, if its vector area closes and it encloses a volume.
fn bubble_of(p: &Particles, members: Vec<usize>) -> Option<Bubble> {
    let n = members.len() as f64;
    let centroid: Vector3<f64> = members.iter().map(|&i| p.x[i]).sum::<Vector3<f64>>() / n;
    let radius = members
        .iter()
        .map(|&i| (p.x[i] - centroid).norm())
        .sum::<f64>()
        / n;
    let mut total = 0.0;
    let mut vector = Vector3::zeros();
    let mut volume = 0.0;
    let mut area_normal = Vec::with_capacity(members.len());
    for &i in &members {
        let r = p.x[i] - centroid;
        let nn = p.normal[i];
        if !(nn.norm_squared() > 0.5) {
            return None;
        }
        let outward = if r.dot(&nn) >= 0.0 { nn } else { -nn };
        let an = 0.5 * p.area[i] * outward;
        total += 0.5 * p.area[i];
        vector += an;
        volume += r.dot(&an) / 3.0;
        area_normal.push(an);
    }
    (vector.norm() <= CLOSURE * total && volume > 0.0 && volume.is_finite()).then_some(Bubble {
        members,
        centroid,
        radius,
        volume,
        area_normal,
    })
}

/// The excess pressure `Δp` (Pa) at the end of the step: the root of
/// `(p_a + Δp)(W + k Δp) = pv` with `k = Δt² K` (m³/Pa), the one with a positive gas pressure
/// `p_a + Δp`. `None` if there is none (a volume that would vanish).
pub fn implicit_pressure(ambient: f64, w: f64, k: f64, pv: f64) -> Option<f64> {
    // k Δp² + (W + k p_a) Δp + (p_a W − pV) = 0. With g = p_a + Δp: k g² + (W − k p_a) g − pV = 0.
    let b = w - k * ambient;
    let g = if k > 0.0 {
        // The positive root, in the form that does not cancel.
        let disc = b * b + 4.0 * k * pv;
        if !(disc >= 0.0) {
            return None;
        }
        if b >= 0.0 {
            2.0 * pv / (b + disc.sqrt())
        } else {
            (-b + disc.sqrt()) / (2.0 * k)
        }
    } else if w > 0.0 {
        pv / w
    } else {
        return None;
    };
    (g.is_finite() && g > 0.0).then_some(g - ambient)
}

/// One bubble the stage remembers.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Gas {
    centroid: Vector3<f64>,
    radius: f64,
    /// `p V` of its gas (J).
    pv: f64,
}

/// The enclosed-gas stage (module docs).
#[derive(Debug, Clone)]
pub struct EnclosedGas {
    /// MLS support radius `h` (m): the films' links and the rims' reach.
    pub h: f64,
    /// Surface tension σ (N/m), for a new bubble's pressure.
    pub sigma: f64,
    /// Ambient pressure `p_a` (Pa).
    pub ambient: f64,
    /// The bubbles of the last step.
    gases: Vec<Gas>,
}

impl EnclosedGas {
    /// The stage, with no bubble seen yet.
    pub fn new(h: f64, sigma: f64, ambient: f64) -> Self {
        Self {
            h,
            sigma,
            ambient,
            gases: Vec::new(),
        }
    }

    /// `pV` of each bubble: the last step's where one matches (shared by volume among the
    /// pieces that match it), or the balancing pressure's for a new one.
    fn gas_of(&self, bubbles: &[Bubble]) -> Vec<f64> {
        let matched: Vec<Option<usize>> = bubbles
            .iter()
            .map(|b| {
                self.gases
                    .iter()
                    .enumerate()
                    .map(|(k, g)| (k, (g.centroid - b.centroid).norm()))
                    .filter(|&(k, d)| d <= self.gases[k].radius.max(b.radius))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|(k, _)| k)
            })
            .collect();
        bubbles
            .iter()
            .zip(&matched)
            .map(|(b, m)| match m {
                Some(k) => {
                    let share: f64 = bubbles
                        .iter()
                        .zip(&matched)
                        .filter(|(_, mm)| **mm == Some(*k))
                        .map(|(o, _)| o.volume)
                        .sum();
                    self.gases[*k].pv * b.volume / share
                }
                None => {
                    let r = (3.0 * b.volume / (4.0 * std::f64::consts::PI)).cbrt();
                    (self.ambient + 4.0 * self.sigma / r) * b.volume
                }
            })
            .collect()
    }
}

impl Stage for EnclosedGas {
    fn name(&self) -> &'static str {
        StageId::EnclosedGas.name()
    }
    fn run(&mut self, ctx: &mut StepContext<'_>) -> Result<(), StepError> {
        let clock = std::time::Instant::now();
        let dt = ctx.config.dt;
        let p = &ctx.state.particles;
        let bubbles = closed_films(p, self.h);
        let pvs = self.gas_of(&bubbles);
        // Each particle's row in the solve's subset (the velocities the solve wrote).
        let row = ctx.subset_rows();
        let mut pressures = Vec::with_capacity(bubbles.len());
        for (b, &pv) in bubbles.iter().zip(&pvs) {
            let u = |i: usize| match (ctx.surface.as_ref(), row[i]) {
                (Some(s), Some(k)) => s.u[k],
                _ => ctx.state.particles.u[i],
            };
            let pm = &ctx.state.particles.m;
            let rate: f64 = b
                .members
                .iter()
                .zip(&b.area_normal)
                .map(|(&i, an)| an.dot(&u(i)))
                .sum();
            let (area, mass): (f64, f64) = b
                .members
                .iter()
                .zip(&b.area_normal)
                .fold((0.0, 0.0), |(a, m), (&i, an)| (a + an.norm(), m + pm[i]));
            // The film's mean acceleration per pascal, A/M (m²/kg).
            let per_pa = area / mass;
            let w = b.volume + dt * rate;
            let k = area * per_pa;
            let dp = implicit_pressure(self.ambient, w, dt * dt * k, pv).ok_or_else(|| {
                StepError::Stage {
                    stage: StageId::EnclosedGas.name(),
                    message: format!(
                        "the bubble at {:?} m (volume {:.3e} m³) would close up within the step: its films move inwards at {:.3e} m³/s; take a smaller time step",
                        b.centroid.as_slice(), b.volume, rate
                    ),
                }
            })?;
            // The same normal acceleration for every particle, its mean over mass taken back.
            let du: Vec<Vector3<f64>> = b
                .area_normal
                .iter()
                .map(|an| dt * dp * per_pa * an.normalize())
                .collect();
            let drift: Vector3<f64> = b
                .members
                .iter()
                .zip(&du)
                .map(|(&i, d)| pm[i] * d)
                .sum::<Vector3<f64>>()
                / mass;
            for (&i, d) in b.members.iter().zip(&du) {
                let d = d - drift;
                match (ctx.surface.as_mut(), row[i]) {
                    (Some(s), Some(k)) => s.u[k] += d,
                    _ => ctx.state.particles.u[i] += d,
                }
            }
            pressures.push(dp);
        }
        self.gases = bubbles
            .iter()
            .zip(&pvs)
            .map(|(b, &pv)| Gas {
                centroid: b.centroid,
                radius: b.radius,
                pv,
            })
            .collect();
        ctx.stats.bubbles = bubbles
            .iter()
            .zip(&pressures)
            .map(|(b, &dp)| super::stats::BubbleStats {
                particles: b.members.len(),
                volume: b.volume,
                pressure: dp,
            })
            .collect();
        ctx.stats.wall.surface += clock.elapsed().as_secs_f64();
        Ok(())
    }
}
