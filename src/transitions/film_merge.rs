//! Two free films that meet coalesce into one (a rule of ours; the paper is silent on films
//! that touch: its sheets pass through each other).
//!
//! Two liquid films that touch join into one film holding both films' liquid. At our
//! resolution the films are sheets of particles a spacing apart; the MLS fit of a sheet
//! (paper §5) within `h` of another one mixes the two surfaces, and without a rule two films
//! flying at each other pass through each other. The rule pairs a particle of one sheet with
//! one across from it on the other and merges the pair:
//!
//! - **across**: `j` lies in the cone of half-angle π/4 about `i`'s normal `n_i`, and `i` in
//!   the one about `n_j`: with `d = (x_j − x_i)·n_i` and the lateral offset
//!   `ℓ = |x_j − x_i − d n_i|`, `|d| ≥ ℓ` (the same both ways). A neighbour on the same sheet
//!   lies beside a particle (`|d| ≪ ℓ`), so a sheet does not merge with itself.
//! - **meeting**: the gap `|d|` is below the merge distance `δ`, or it would fall below `δ` or
//!   change sign within the step at the pair's relative velocity, `d' = d + Δt (u_j − u_i)·n_i`
//!   (films flying at each other faster than `δ/Δt` would otherwise cross between two checks);
//!   and the pair is not separating (`d (d' − d) ≤ 0`).
//! - pairs are taken closest first, each particle at most once; the particle of lower index
//!   inherits the other (mass and momentum exact, through [`Removal`]), moves to the pair's
//!   centre of mass `(m_i x_i + m_j x_j)/(m_i + m_j)` (so the centre of mass is exact too) and
//!   thickens with the liquid it took, `τ_i ← τ_i (m_i + m_j)/m_i`. The forces stage then sets
//!   `τ = 2m/(ρS)` from the mass and the area as for every film. The merge is inelastic: the
//!   kinetic energy of the films' relative motion is lost, as in a coalescence.
//!
//! Where two sheets of unequal sampling meet, the particles left without a partner lie within
//! the merged sheet, half the gap off it; they merge at a later step if they are still across
//! from a particle, or stay as part of the sheet. Nothing turns a merged particle back into
//! two, so the rule cannot flicker. Only free films (codim 1 with a thickness) merge: a film
//! meeting a volume becomes its skin ([`super::film_capture`]), rims and fixed particles stay.

use crate::neighbors::CellGrid;
use crate::particles::{Particles, Removal};
use nalgebra::Vector3;
use rayon::prelude::*;

/// The default merge distance `δ`, in units of the support `h` (`numerics.film_merge`): half
/// the support, about the spacing of a sheet sampled two to a cell, where another sheet
/// starts to fill a particle's MLS neighbourhood.
pub const FILM_MERGE: f64 = 0.5;

/// Is `j` across from `i` (in the cone of half-angle π/4 about `i`'s normal)? Returns the
/// signed gap `d = (x_j − x_i)·n_i` when it is.
fn across(p: &Particles, i: usize, j: usize) -> Option<f64> {
    let n = p.normal[i];
    let dx = p.x[j] - p.x[i];
    let d = dx.dot(&n);
    let lateral = (dx - d * n).norm();
    (d.abs() >= lateral && d.is_finite()).then_some(d)
}

/// The fewest particles each of two sheets must show within `max(h, 1.5|d|)` of a particle
/// (`d` the gap) for a neighbour across to count as another sheet ([`two_layers`]).
pub const MIN_LAYER: usize = 3;

/// Do `i`'s film neighbours `within` (indices, `i` left out) lie in two layers at the gap `d`
/// along `n_i`, at least [`MIN_LAYER`] in each: its own (`|z| < |d|/2`, `z = (x_k − x_i)·n_i`)
/// and the other across (`|d|/2 ≤ z sgn d ≤ 3|d|/2`)? A single sheet, however rough, has its
/// particles near `i`'s tangent plane; a particle that a sheet's own noise or a reseeded row
/// put off it is one particle, or one row, not a layer.
fn two_layers(p: &Particles, i: usize, within: &[usize], d: f64) -> bool {
    let n = p.normal[i];
    let half = 0.5 * d.abs();
    let (mut own, mut other) = (0, 0);
    for &k in within {
        let z = (p.x[k] - p.x[i]).dot(&n) * d.signum();
        if z.abs() < half {
            own += 1;
        } else if z >= half && z <= 3.0 * half {
            other += 1;
        }
    }
    own >= MIN_LAYER && other >= MIN_LAYER
}

/// A merging pair `(i, j)` at separation `dist`: `i < j`.
#[derive(Debug, Clone, Copy)]
struct Pair {
    i: usize,
    j: usize,
    dist: f64,
}

/// Is `i`'s neighbour `j` a partner to merge with at merge distance `delta` (m) and step `dt`
/// (s)?
fn meets(p: &Particles, i: usize, j: usize, delta: f64, dt: f64) -> bool {
    let (Some(d), Some(_)) = (across(p, i, j), across(p, j, i)) else {
        return false;
    };
    let closing = dt * (p.u[j] - p.u[i]).dot(&p.normal[i]);
    let next = d + closing;
    if !next.is_finite() || d * closing > 0.0 {
        return false; // separating (or a non-finite velocity: leave it to the step's checks)
    }
    d.abs() < delta || next.abs() < delta || d * next <= 0.0
}

/// The free films that meet at merge distance `delta` (m) within step `dt` (s) merge pairwise
/// (the module's rule), searched within `δ + 2 Δt max |u|`, at most `2 max(h, δ)` with the
/// support `h` (m): a pair farther apart is not tested (its particles would cross a support
/// in one step). Moves each heir to its pair's centre of mass and thickens it; returns the removals
/// that hand each merged particle's mass and momentum to its heir, to apply with
/// [`Particles::edit`]. Nothing merges with `delta ≤ 0`.
pub fn film_merging(p: &mut Particles, delta: f64, dt: f64, h: f64) -> Vec<Removal> {
    if !(delta > 0.0) || !dt.is_finite() || dt < 0.0 {
        return Vec::new();
    }
    let films = mergeable_films(p, h);
    if films.len() < 2 {
        return Vec::new();
    }
    let pairs = meeting_pairs(p, &films, delta, dt, h);
    merge_pairs(p, pairs)
}

/// The free films that may merge: finite, with mass and a unit normal, and no fixed particle
/// within `h` (a film a ring holds ends on its frame: its rows are drawn out of the ring and
/// reseeded beside it, and they do not merge).
fn mergeable_films(p: &Particles, h: f64) -> Vec<usize> {
    let films: Vec<usize> = (0..p.len())
        .filter(|&i| {
            p.is_free_film(i)
                && p.m[i] > 0.0
                && p.x[i].iter().all(|c| c.is_finite())
                && (p.normal[i].norm_squared() - 1.0).abs() < 1e-6
        })
        .collect();
    let held: Vec<Vector3<f64>> = (0..p.len())
        .filter(|&i| p.fixed[i])
        .map(|i| p.x[i])
        .collect();
    if held.is_empty() || !(h > 0.0) || films.len() < 2 {
        return films;
    }
    let rings = CellGrid::new(&held, h);
    films
        .into_par_iter()
        .map_init(Vec::new, |nb: &mut Vec<usize>, i| {
            rings.within_any_order(&p.x[i], h, nb);
            nb.is_empty().then_some(i)
        })
        .flatten()
        .collect()
}

/// Every pair of `films` (indices into `p`) that meets within the step ([`meets`]) and lies
/// across two layers each way ([`two_layers`]).
fn meeting_pairs(p: &Particles, films: &[usize], delta: f64, dt: f64, h: f64) -> Vec<Pair> {
    // The farthest pair that can meet within the step closes at twice the fastest speed.
    let fastest = films
        .iter()
        .map(|&i| p.u[i].norm())
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let reach = (delta + 2.0 * dt * fastest).min(2.0 * h.max(delta));
    let radius = reach.max(h);
    let xs: Vec<Vector3<f64>> = films.iter().map(|&i| p.x[i]).collect();
    let search = CellGrid::new(&xs, h.max(delta));
    // The two-layer test reads the particle's neighbours within `h`, or 1.5 |d| for a pair
    // that meets across a wider gap within the step; it runs only for the few pairs that
    // meet, so a film with nothing across from it costs one search within `reach`.
    let layer = |a: usize, b: usize, nb: &mut Vec<usize>| {
        let (i, j) = (films[a], films[b]);
        let d = (p.x[j] - p.x[i]).dot(&p.normal[i]);
        search.within_any_order(&xs[a], h.max(1.5 * d.abs()).min(radius), nb);
        nb.iter_mut().for_each(|k| *k = films[*k]);
        nb.retain(|&k| k != i);
        two_layers(p, i, nb, d)
    };
    (0..films.len())
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new()),
            |(nb, scratch): &mut (Vec<usize>, Vec<usize>), a| {
                let i = films[a];
                search.within_any_order(&xs[a], reach, nb);
                nb.iter()
                    .filter(|&&b| {
                        films[b] > i
                            && meets(p, i, films[b], delta, dt)
                            && layer(a, b, scratch)
                            && layer(b, a, scratch)
                    })
                    .map(|&b| Pair {
                        i,
                        j: films[b],
                        dist: (p.x[films[b]] - p.x[i]).norm(),
                    })
                    .collect::<Vec<_>>()
            },
        )
        .flatten()
        .collect()
}

/// Merge `pairs` closest first, each particle at most once: the lower index moves to the
/// pair's centre of mass and thickens with the liquid it takes; returns the removals.
fn merge_pairs(p: &mut Particles, mut pairs: Vec<Pair>) -> Vec<Removal> {
    pairs.sort_by(|a, b| {
        a.dist
            .total_cmp(&b.dist)
            .then(a.i.cmp(&b.i))
            .then(a.j.cmp(&b.j))
    });
    let mut used = vec![false; p.len()];
    let mut out = Vec::new();
    for Pair { i, j, .. } in pairs {
        if used[i] || used[j] {
            continue;
        }
        used[i] = true;
        used[j] = true;
        let (mi, mj) = (p.m[i], p.m[j]);
        p.x[i] = (mi * p.x[i] + mj * p.x[j]) / (mi + mj);
        p.thickness[i] *= (mi + mj) / mi;
        out.push(Removal {
            index: j,
            heirs: vec![(i, 1.0)],
        });
    }
    out.sort_by_key(|r| r.index);
    out
}
