//! A free filament's own capillary pressure along it, and its radius from its mass and length
//! (paper App. D: a codim-2 particle is a tube of radius `r_p` and length `l_p` holding its
//! mass, `m_p = ρ π r_p² l_p`, with surface `2π r_p l_p`).
//!
//! The paper's filament tension `σ ∇²x S` (eq. 14) is the curvature vector `κ n` times an area:
//! normal to the filament, zero on a straight one. It moves a filament sideways but never
//! along itself, so a straight filament never pinches (the Rayleigh–Plateau instability is a
//! flow along the filament, from its thin parts, where the pressure `σ/r` is high, to its thick
//! parts), and its ends retract only through the bud tension. Here (an addition to the paper)
//! the filament's surface energy is the sum of the lateral areas of the frusta between
//! neighbours `a`, `b` at distance `d_ab`:
//!
//! ```text
//! E = σ Σ_(a,b) π (r_a + r_b) √(d_ab² + (r_a − r_b)²),   r_p = √(m_p / (ρ π l_p)),
//! l_p = ½ (d_ahead + d_behind)   (d of its one neighbour at an end),
//! ```
//!
//! with `r_p` capped at `2h` (a tube thicker than its support is not resolved, and the cap
//! keeps the energy bounded where neighbours come together, `l_p → 0`). Its exact gradient is a tension
//! `T_ab = ∂E/∂d_ab` (N) in each link, `−∂E/∂x_p = Σ_b T_pb (x_b − x_p)/d_pb`; on a uniform
//! filament `T = σ π r`, the tension of a liquid cylinder (`2πrσ` of surface minus `πr² σ/r`
//! of pressure), interior particles feel nothing and an end is pulled in with `σ π r`
//! (which is what the bud tension `σ S_b / r_p` also gives: the two are not enabled together).
//! A small varicose wave `r = r₀(1 + ε cos kz)` on it grows at the rate of the inviscid
//! slender-jet (one-dimensional) model, `ω² = σ/(2ρr₀³) · x²(1 − x²)` with `x = k r₀`
//! (Eggers and Dupont 1994), the long-wave limit of Rayleigh's `ω² = σ/(ρr₀³) · x I₁(x)/I₀(x)
//! (1 − x²)` (1879): fastest at `x = 1/√2`, where the two differ by 3% in `ω`.
//!
//! Only the part along each particle's tangent is kept (the sideways part is the paper's
//! tension, already in the coupled solve). Links: each free filament particle's nearest free
//! filament neighbour ahead and behind along its tangent, within `h`. A free filament
//! particle is a codim-2 particle that is not fixed and has no codim-1 particle within `h`
//! (a rim's tension is the rim tension's).

use crate::neighbors::{CellGrid, NeighborSearch};
use crate::particles::{Codim, Particles};
use nalgebra::Vector3;
use std::collections::BTreeSet;

/// The free filament particles of `p` at support `h` (m): codim 2, not fixed, no codim-1
/// particle within `h`. Ascending indices.
pub fn free_filaments(p: &Particles, h: f64) -> Vec<usize> {
    let fil = p.indices_of(Codim::Filament);
    if fil.is_empty() || !(h > 0.0) {
        return Vec::new();
    }
    let sheets = p.indices_of(Codim::Sheet);
    let xs: Vec<Vector3<f64>> = sheets.iter().map(|&i| p.x[i]).collect();
    let search = CellGrid::new(&xs, h);
    let mut nb = Vec::new();
    fil.into_iter()
        .filter(|&i| {
            if p.fixed[i] {
                return false;
            }
            nb.clear();
            search.within(&p.x[i], h, &mut nb);
            nb.is_empty()
        })
        .collect()
}

/// What the filament pressure computed on the free filament particles `idx` (same order).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FilamentPressure {
    /// Particle indices (free filament particles).
    pub idx: Vec<usize>,
    /// Tube length `l_p` (m).
    pub length: Vec<f64>,
    /// Radius `r_p = √(m_p/(ρπl_p))`, capped at the ball of the particle's mass (m).
    pub radius: Vec<f64>,
    /// `−∂E/∂x_p` along the particle's tangent (N).
    pub force: Vec<Vector3<f64>>,
    /// The links `(a, b)` (positions in `idx`, `a < b`).
    pub links: Vec<(usize, usize)>,
    /// The surface energy `E` (J).
    pub energy: f64,
}

/// The radius (m) of a tube of mass `m` (kg), length `l` (m), density `ρ` (kg/m³), capped at
/// `cap` (m); and `∂r/∂l` (0 where capped).
fn tube_radius(m: f64, l: f64, rho: f64, cap: f64) -> (f64, f64) {
    if !(l > 0.0) {
        return (cap, 0.0);
    }
    let r = (m / (rho * std::f64::consts::PI * l)).sqrt();
    if r >= cap {
        (cap, 0.0)
    } else {
        (r, -0.5 * r / l)
    }
}

/// The filament pressure on the free filament particles `idx` of `p`, support `h` (m),
/// surface tension `σ` (N/m), density `ρ` (kg/m³) (module docs). Particles without a tangent
/// (`normal` of length 0) get their links from the two nearest neighbours and no force.
pub fn filament_pressure(
    p: &Particles,
    idx: &[usize],
    h: f64,
    sigma: f64,
    rho: f64,
) -> FilamentPressure {
    let xs: Vec<Vector3<f64>> = idx.iter().map(|&i| p.x[i]).collect();
    let side = sides(p, idx, &xs, h);
    let links: Vec<(usize, usize)> = side
        .iter()
        .enumerate()
        .flat_map(|(a, s)| s.iter().flatten().map(move |&b| (a.min(b), a.max(b))))
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    let t = tubes(p, idx, &xs, &side, rho, 2.0 * h);
    let (tension, energy) = link_tensions(&xs, &side, &links, &t, sigma);
    let force = along_tangents(p, idx, &xs, &links, &tension);
    FilamentPressure {
        idx: idx.to_vec(),
        length: t.length,
        radius: t.radius,
        force,
        links,
        energy,
    }
}

/// The tube lengths `l_p` (m) of the free filament particles `idx` of `p`, support `h` (m):
/// the lengths [`filament_pressure`] reads, without its forces.
pub fn tube_lengths(p: &Particles, idx: &[usize], h: f64) -> Vec<f64> {
    let xs: Vec<Vector3<f64>> = idx.iter().map(|&i| p.x[i]).collect();
    let side = sides(p, idx, &xs, h);
    (0..idx.len())
        .map(|a| own_length(&xs, a, &side[a]))
        .collect()
}

/// Every codim-2 particle's radius from its mass and length (paper App. D, `m_p = ρ π r_p² l_p`):
/// `r_p = √(m_p / (ρ π l_p))`, capped at `2h`, with `l_p` of [`tube_lengths`] over the
/// codim-2 particles that are not fixed, rims and free filaments alike, at support `h` (m) and
/// density `ρ` (kg/m³). A particle without a neighbour or without mass keeps its radius; a
/// fixed one (a ring's) keeps the emitter's. So a rim that gathers film or shortens (a
/// retracting disc's) thickens, and one whose particles crowd along it (l_p → 0) does not grow
/// without bound. Rim accretion alone (`r ← r √((m + dm)/m)`, length fixed) had left the
/// Taylor–Culick rim 29% thinner than its mass per length at 0.3 R (this: 4%) and raised a
/// crowded rim's radii to 12.8 mm on two colliding jets at `h` = 1 mm, and with them its area
/// `2π r l` (docs/accuracy/transitions.md). Returns how many changed.
pub fn update_tube_radii(p: &mut Particles, h: f64, rho: f64) -> usize {
    let idx: Vec<usize> = (0..p.len())
        .filter(|&i| p.codim[i] == Codim::Filament && !p.fixed[i])
        .collect();
    if idx.is_empty() || !(h > 0.0) {
        return 0;
    }
    let lengths = tube_lengths(p, &idx, h);
    let mut changed = 0;
    for (&i, &l) in idx.iter().zip(&lengths) {
        if l > 0.0 && p.m[i] > 0.0 {
            let (r, _) = tube_radius(p.m[i], l, rho, 2.0 * h);
            if r != p.r[i] {
                p.r[i] = r;
                changed += 1;
            }
        }
    }
    changed
}

/// Each particle's link ahead and behind along its tangent within `h` (positions in `idx`);
/// without a tangent, its two nearest neighbours.
fn sides(p: &Particles, idx: &[usize], xs: &[Vector3<f64>], h: f64) -> Vec<[Option<usize>; 2]> {
    let search = CellGrid::new(xs, h.max(f64::MIN_POSITIVE));
    let mut nb = Vec::new();
    (0..idx.len())
        .map(|a| {
            nb.clear();
            search.within(&xs[a], h, &mut nb);
            let t = p.normal[idx[a]];
            let mut best = [(f64::INFINITY, None), (f64::INFINITY, None)];
            for &b in nb.iter().filter(|&&b| b != a) {
                let d = xs[b] - xs[a];
                let dist = d.norm();
                if !(dist > 0.0) {
                    continue;
                }
                // Without a tangent the new one may replace the farther of the two.
                let s = if t.norm_squared() > 0.5 {
                    usize::from(d.dot(&t) < 0.0)
                } else {
                    usize::from(best[0].0 <= best[1].0)
                };
                if dist < best[s].0 {
                    best[s] = (dist, Some(b));
                }
            }
            [best[0].1, best[1].1]
        })
        .collect()
}

/// `l_p = ½ (d_ahead + d_behind)`, the one link's `d` at an end, 0 without links.
fn own_length(xs: &[Vector3<f64>], a: usize, side: &[Option<usize>; 2]) -> f64 {
    let own: Vec<usize> = side.iter().flatten().copied().collect();
    let w = 1.0 / own.len().max(1) as f64;
    own.iter().map(|&b| w * (xs[b] - xs[a]).norm()).sum()
}

/// The tubes: length `l_p`, radius `r_p` and `∂r_p/∂l_p`.
struct Tubes {
    length: Vec<f64>,
    radius: Vec<f64>,
    dr: Vec<f64>,
}

/// The tubes of the particles with links `side`, radius capped at `cap` (m).
fn tubes(
    p: &Particles,
    idx: &[usize],
    xs: &[Vector3<f64>],
    side: &[[Option<usize>; 2]],
    rho: f64,
    cap: f64,
) -> Tubes {
    let length: Vec<f64> = side
        .iter()
        .enumerate()
        .map(|(a, s)| own_length(xs, a, s))
        .collect();
    let (radius, dr) = (0..idx.len())
        .map(|a| {
            if length[a] > 0.0 {
                tube_radius(p.m[idx[a]], length[a], rho, cap)
            } else {
                (p.r[idx[a]], 0.0)
            }
        })
        .unzip();
    Tubes { length, radius, dr }
}

/// The link tensions `T_s = ∂E/∂d_s` (N) and the energy `E` (J): the frusta's direct
/// dependence on `d_s`, and through `l_p` of each particle whose length reads `d_s`
/// (`∂l_p/∂d_s` = ½ inside, 1 at an end).
fn link_tensions(
    xs: &[Vector3<f64>],
    side: &[[Option<usize>; 2]],
    links: &[(usize, usize)],
    t: &Tubes,
    sigma: f64,
) -> (Vec<f64>, f64) {
    let pi = std::f64::consts::PI;
    let mut energy = 0.0;
    let mut tension = vec![0.0; links.len()];
    let mut de_dr = vec![0.0; xs.len()];
    for (s, &(a, b)) in links.iter().enumerate() {
        let (d, ra, rb) = ((xs[b] - xs[a]).norm(), t.radius[a], t.radius[b]);
        let w = (d * d + (ra - rb) * (ra - rb)).sqrt();
        energy += sigma * pi * (ra + rb) * w;
        if !(w > 0.0) {
            continue;
        }
        tension[s] = sigma * pi * (ra + rb) * d / w;
        let cross = (ra + rb) * (ra - rb) / w;
        de_dr[a] += sigma * pi * (w + cross);
        de_dr[b] += sigma * pi * (w - cross);
    }
    for (a, sd) in side.iter().enumerate() {
        let own: Vec<usize> = sd.iter().flatten().copied().collect();
        let w = 1.0 / own.len().max(1) as f64;
        for b in own {
            // `links` is sorted: every own link is in it.
            if let Ok(s) = links.binary_search(&(a.min(b), a.max(b))) {
                tension[s] += de_dr[a] * t.dr[a] * w;
            }
        }
    }
    (tension, energy)
}

/// `−∂E/∂x_p = Σ_b T_pb (x_b − x_p)/d_pb`, kept along each particle's tangent (zero without).
fn along_tangents(
    p: &Particles,
    idx: &[usize],
    xs: &[Vector3<f64>],
    links: &[(usize, usize)],
    tension: &[f64],
) -> Vec<Vector3<f64>> {
    let mut force = vec![Vector3::zeros(); xs.len()];
    for (s, &(a, b)) in links.iter().enumerate() {
        let d = xs[b] - xs[a];
        let len = d.norm();
        if len > 0.0 {
            let f = tension[s] / len * d;
            force[a] += f;
            force[b] -= f;
        }
    }
    for (a, f) in force.iter_mut().enumerate() {
        let t = p.normal[idx[a]];
        *f = if t.norm_squared() > 0.5 {
            t * t.dot(f)
        } else {
            Vector3::zeros()
        };
    }
    force
}

/// The angular frequency (rad/s) of the wave of a particle's own spacing on its tube: radius
/// `r` (m), length `l` (m), with `σ` (N/m), `ρ` (kg/m³). The slender-jet dispersion at
/// `x = π r / l`, `ω = √(σ/(2ρr³)) · x √(x² − 1)`, 0 for `x ≤ 1` (such a wave grows, at most
/// at `0.35 √(σ/(ρr³))`). The explicit filament pressure resolves it while `ω Δt` stays below
/// about 1 (docs/validation.md).
pub fn spacing_wave_frequency(r: f64, l: f64, sigma: f64, rho: f64) -> f64 {
    if !(r > 0.0 && l > 0.0) {
        return 0.0;
    }
    let x = std::f64::consts::PI * r / l;
    if x <= 1.0 {
        return 0.0;
    }
    (sigma / (2.0 * rho * r.powi(3))).sqrt() * x * (x * x - 1.0).sqrt()
}
