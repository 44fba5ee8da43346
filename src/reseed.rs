//! Reseeding of codim-1 and codim-2 particles (paper §9, Fig. 14): a sheet that stretches opens gaps and
//! one that is compressed crowds; insertion fills the gaps, removal thins the crowds, with mass
//! and momentum conserved ([`crate::particles::edit`]).
//!
//! **Insertion.** At each sheet particle `p` the sheet neighbours within `h` are projected onto
//! a 5 × 5 grid of cells of edge `0.4h` in the tangent plane `(b1, b2)` of `p`'s weighted-PCA
//! frame (paper App. A), centred at `x_p`. Every empty cell of the inner 3 × 3 that is
//! surrounded by filled cells gets a new particle, placed at the centroid (in the tangent
//! plane) of the particle of each filled neighbouring cell nearest to the empty cell, i.e. at
//! the centre of the gap they ring, which the cell's centre is not where the grid is not
//! aligned with the gap, and lifted onto the local MLS surface: the weighted least-squares
//! quadratic height `z(ξ, η) = c₀ + c₁ξ + c₂η + c₃ξ² + c₄ξη + c₅η²` of the neighbours over the
//! tangent plane (weights `(1 − d²/h²)³`; the tangent plane through `x_p` when fewer than six
//! neighbours or a singular fit), its normal the surface's there. Its mass comes from the
//! particles of the filled neighbouring cells (its donors), each giving `m_k/(n + 1)`, so a
//! hole ringed by `n` equal particles leaves all `n + 1` equal; its velocity is its donors'
//! (momentum exact), its thickness, radius and area their mean. Decisions of ours, where the
//! paper is silent or its rule fails a test:
//! - "surrounded" is read as: the directions from the empty cell to the filled cells of the
//!   5 × 5 grid leave no open angle of `3π/4` or more ([`OPEN_ANGLE`]). The literal reading,
//!   all eight neighbouring cells filled, never holds in a sheet stretched along one
//!   direction: its gaps open between rows of particles, and each empty cell of a gap has
//!   empty cells beside it along the row. With it, a sphere of 5,000 particles in LeVeque's
//!   deformation field (`cos(πt/T)`, `T` = 1.22 s; area ×1.29 at `T/2`) went down to 4,896
//!   particles and had holes of 0.95h at `T/2`; with ours it has 6,204 and 0.32h
//!   (docs/accuracy/reseeding.md). At a sheet's edge the filled cells lie on one side
//!   (an open angle of π or more), so edges do not grow;
//! - a candidate closer than `0.3h` (three quarters of a cell) to a sheet particle is moved to
//!   the empty cell's centre, and dropped if that is as close: the grid turns with the frame,
//!   and a uniform sheet of spacing `s` (a volume's skin has `s = h/3`) leaves a cell empty
//!   wherever the cell's diagonal lines up across the lattice, while no point is farther than
//!   `s/√2` = 0.24h from it; without this such a skin would grow particles it does not need;
//! - two particles that see the same hole from their own grids propose two candidates, so of
//!   candidates closer than `0.3h` only the first in index order is inserted;
//! - a candidate that would take a donor below half its mass is dropped;
//! - no insertion around a particle whose neighbours the height fit misses by more than
//!   `0.05h` (weighted rms, [`MAX_RESIDUAL`]): two sheets within `h` of each other (a fold, a
//!   film over a film) are no single height, and their gap would look like a hole;
//! - a fit that puts the particle farther than `0.1h` from its ring's mean height (a
//!   one-sided, stretched neighbourhood) is not trusted: the particle goes into the ring's
//!   mean plane.
//!
//! **Removal.** For every sheet particle in index order, its closest sheet neighbour closer
//! than `δ` (the paper's threshold, in `[0.1h, 0.2h]`) is removed and its mass and momentum
//! go to that particle, which is then kept for the rest of the pass (so of a close pair one
//! goes, and a heir is never removed after it inherited). Insertion runs first; removal sees
//! the inserted particles.
//!
//! **Light particles** (a rule of ours; the paper is silent): a particle that gives mass to
//! insertions step after step (at a stretching sheet's edge, up to half its mass a step) ends
//! far lighter than its neighbours (on two colliding jets at sampling 3, skin particles of
//! 1e-9 of their seeded mass by step 200), and a light particle coupled to the grid makes the
//! coupled system ill-conditioned (its row carries `M_f/m_p` times the grid's impulse: there,
//! BiCGSTAB-ILU(0) went from 40 to 600 iterations and stagnated). So a skin particle (codim 1
//! of no thickness, a volume's surface) lighter than [`LIGHT`] of the mean mass of the skin
//! within `h` is removed and its mass and momentum go to its nearest skin neighbour
//! ([`plan_light_removals`]). Free films and filaments are left alone: they are solved without
//! the grid, and a film drawn out of its ring's rows is light where it is drawn (the small
//! catenoid of `docs/validation.md` tore at 0.79 R when its light films were removed).
//!
//! **Codim 2** (the paper's "similar process" on a one-dimensional grid): five cells of `0.4h`
//! along a filament particle's `b1`; an empty cell next to it whose far neighbour cell is filled
//! gets a particle midway between the two particles bounding the gap (the nearest of each
//! neighbour cell), lifted onto the weighted
//! quadratic curve of the neighbours (its tangent the curve's), mass and velocity as above;
//! removal as for sheets. Each codim sees only its own particles.
//!
//! Films and skins are reseeded alike (both codim 1); fixed particles (a ring's) are neither
//! donors, heirs nor removed.

use crate::mls::frame::pca_frame;
use crate::neighbors::{CellGrid, NeighborSearch};
use crate::particles::{Codim, Insertion, ParticleInit, Particles, Removal};
use nalgebra::{Matrix6, Vector3, Vector6};
use rayon::prelude::*;
use std::collections::HashMap;

/// Edge of the tangent grid's cells, as a share of `h` (paper §9).
pub const CELL: f64 = 0.4;
/// Candidates closer than this share of `h` are one hole.
pub const SAME_HOLE: f64 = 0.3;
/// The largest weighted rms miss of the local height fit, as a share of `h`, at which a
/// particle's neighbourhood still counts as one sheet (no insertion beyond it).
pub const MAX_RESIDUAL: f64 = 0.05;
/// The widest open angle (rad) the filled cells around an empty cell may leave for it to
/// count as inside the sheet (`surrounded`).
pub const OPEN_ANGLE: f64 = 0.75 * std::f64::consts::PI;

/// A skin particle lighter than this share of the mean mass of the skin within `h` is removed
/// into its nearest skin neighbour ([`plan_light_removals`]).
pub const LIGHT: f64 = 0.1;

/// What a reseeding pass did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct ReseedReport {
    /// Particles inserted.
    pub inserted: usize,
    /// Particles removed.
    pub removed: usize,
}

fn member(p: &Particles, i: usize, codim: Codim) -> bool {
    p.codim[i] == codim && !p.fixed[i]
}

/// The insertions of one pass at support `h` (m), in a deterministic order: the sheets'
/// (codim 1), then the filaments' (codim 2), each seeing only particles of its own codim.
pub fn plan_insertions(p: &Particles, h: f64) -> Vec<Insertion> {
    plan_insertions_spaced(p, h, 0.0)
}

/// [`plan_insertions`] for particles sampled at `spacing` (m): the sheets' tangent grid is
/// laid out at the reach `max(h, 3 · spacing)` instead of `h` (cells of `0.4` of it). The
/// paper's grid assumes a spacing of about `h/3` (its scenes sample `Δx/3` or `Δx/4` with
/// `h = Δx`). At `h/2` a curved uniform sheet gets particles it does not need: 54 into a
/// paraboloid of 225 (radius of curvature 10h), 756 into the 1,638 of a cylinder film of
/// radius 10h (whose catenoid run then had film particles of 1/270,000 of their mass by step
/// 103); at `3 · spacing` none (test
/// `a_sheet_sampled_at_half_the_support_is_reseeded_at_three_spacings`). Filaments keep `h`.
pub fn plan_insertions_spaced(p: &Particles, h: f64, spacing: f64) -> Vec<Insertion> {
    let mut out = plan_codim(p, h.max(3.0 * spacing), Codim::Sheet);
    out.extend(plan_codim(p, h, Codim::Filament));
    out
}

fn plan_codim(p: &Particles, h: f64, codim: Codim) -> Vec<Insertion> {
    let own: Vec<usize> = (0..p.len()).filter(|&i| member(p, i, codim)).collect();
    let least = if codim == Codim::Sheet { 9 } else { 3 };
    if own.len() < least || !(h > 0.0) {
        return Vec::new();
    }
    let xs: Vec<Vector3<f64>> = own.iter().map(|&i| p.x[i]).collect();
    let search = CellGrid::new(&xs, h);
    let proposals: Vec<Vec<Insertion>> = (0..own.len())
        .into_par_iter()
        .map_init(Vec::new, |nb: &mut Vec<usize>, k| {
            search.within(&xs[k], h, nb);
            if codim == Codim::Sheet {
                holes(p, &own, &xs, k, nb, h)
            } else {
                gaps(p, &own, &xs, k, nb, h)
            }
        })
        .collect();
    accept(p, proposals.into_iter().flatten().collect(), h)
}

/// The candidates along filament particle `own[k]` with filament neighbours `nb` (indices
/// into `xs`): the 1-D grid of five cells of `0.4h` along its frame's `b1`; an empty cell next
/// to `x_p` whose other neighbour cell is filled gets a particle midway between the particles
/// bounding the gap, lifted onto the weighted quadratic curve of the neighbours.
fn gaps(
    p: &Particles,
    own: &[usize],
    xs: &[Vector3<f64>],
    k: usize,
    nb: &[usize],
    h: f64,
) -> Vec<Insertion> {
    if nb.len() < 3 {
        return Vec::new();
    }
    let c = xs[k];
    let axes = pca_frame(&c, xs, nb, h).basis();
    let cell = CELL * h;
    let mut grid: [Vec<usize>; 5] = Default::default();
    for &j in nb {
        let a = ((xs[j] - c).dot(&axes[0]) / cell).round();
        if a.abs() <= 2.0 {
            grid[(a + 2.0) as usize].push(j);
        }
    }
    let fit = curve_fit(xs, nb, &c, &axes, h);
    let mut out = Vec::new();
    for a in [1usize, 3] {
        if !grid[a].is_empty() || grid[a - 1].is_empty() || grid[a + 1].is_empty() {
            continue;
        }
        // The particles bounding the gap: the nearest of each neighbour cell to it.
        let centre = axes[0] * ((a as f64 - 2.0) * cell);
        let ring: Vec<usize> = [&grid[a - 1], &grid[a + 1]]
            .iter()
            .filter_map(|g| nearest(g, xs, &c, &centre))
            .collect();
        let mean: Vector3<f64> =
            ring.iter().map(|&j| xs[j] - c).sum::<Vector3<f64>>() / ring.len() as f64;
        let xi = mean.dot(&axes[0]);
        let at = |f: &[f64; 3]| (f[0] + f[1] * xi + f[2] * xi * xi, f[1] + 2.0 * f[2] * xi);
        let ((y, dy), (z, dz)) = (at(&fit[0]), at(&fit[1]));
        let x = c + axes[0] * xi + axes[1] * y + axes[2] * z;
        if nb.iter().any(|&j| (xs[j] - x).norm() < SAME_HOLE * h) {
            continue;
        }
        let mut t = (axes[0] + axes[1] * dy + axes[2] * dz).normalize();
        if t.dot(&p.normal[own[k]]) < 0.0 {
            t = -t;
        }
        out.push(insertion(p, own, &ring, x, t, Codim::Filament));
    }
    out
}

/// The two transverse coordinates (along `b2`, `b3`) of a filament's neighbours as weighted
/// least-squares quadratics in `ξ` along `b1`: `[c₀, c₁, c₂]` each (m, 1, 1/m); a straight
/// line through `c` when fewer than three neighbours or a singular fit.
fn curve_fit(
    xs: &[Vector3<f64>],
    nb: &[usize],
    c: &Vector3<f64>,
    axes: &[Vector3<f64>; 3],
    h: f64,
) -> [[f64; 3]; 2] {
    let mut a = nalgebra::Matrix3::zeros();
    let (mut ry, mut rz) = (Vector3::zeros(), Vector3::zeros());
    for (d, w) in weighted(xs, nb, c, h) {
        let u = d.dot(&axes[0]) / h;
        let phi = Vector3::new(1.0, u, u * u);
        a += phi * phi.transpose() * w;
        ry += phi * (w * d.dot(&axes[1]));
        rz += phi * (w * d.dot(&axes[2]));
    }
    let solved = a
        .cholesky()
        .filter(|_| nb.len() >= 3 && a.diagonal().iter().all(|d| *d > 1e-12 * a[(0, 0)]))
        .map(|ch| (ch.solve(&ry), ch.solve(&rz)));
    match solved {
        Some((y, z)) if y.iter().chain(z.iter()).all(|v| v.is_finite()) => [
            [y[0], y[1] / h, y[2] / (h * h)],
            [z[0], z[1] / h, z[2] / (h * h)],
        ],
        _ => [[0.0; 3]; 2],
    }
}

/// The candidates around sheet particle `sheet[k]` with sheet neighbours `nb` (indices into
/// `xs`, itself included).
fn holes(
    p: &Particles,
    sheet: &[usize],
    xs: &[Vector3<f64>],
    k: usize,
    nb: &[usize],
    h: f64,
) -> Vec<Insertion> {
    if nb.len() < 9 {
        return Vec::new();
    }
    let c = xs[k];
    let [b1, b2, b3] = pca_frame(&c, xs, nb, h).basis();
    let cell = CELL * h;
    // Occupants of the 5 × 5 cells (indices into `xs`), cell (a, b) for a, b in −2..=2.
    let mut grid: [[Vec<usize>; 5]; 5] = Default::default();
    for &j in nb {
        let d = xs[j] - c;
        let (a, b) = ((d.dot(&b1) / cell).round(), (d.dot(&b2) / cell).round());
        if a.abs() <= 2.0 && b.abs() <= 2.0 {
            grid[(a + 2.0) as usize][(b + 2.0) as usize].push(j);
        }
    }
    let fit = height_fit(xs, nb, &c, [&b1, &b2, &b3], h);
    // Two sheets within `h` of each other (a fold, a film over a film) are no single height
    // over the tangent plane: their gap would look like a hole. No insertion where the fit
    // misses its neighbours by more than `MAX_RESIDUAL h` (weighted rms).
    if residual(&fit, xs, nb, &c, [&b1, &b2, &b3], h) > MAX_RESIDUAL * h {
        return Vec::new();
    }
    let mut out = Vec::new();
    for a in 1..4 {
        for b in 1..4 {
            if !grid[a][b].is_empty() || !surrounded(&grid, a, b) {
                continue;
            }
            // Of each filled neighbour cell, the particle nearest the empty cell's centre.
            let centre = b1 * ((a as f64 - 2.0) * cell) + b2 * ((b as f64 - 2.0) * cell);
            let ring: Vec<usize> = (a - 1..=a + 1)
                .flat_map(|ra| (b - 1..=b + 1).map(move |rb| (ra, rb)))
                .filter(|&cell| cell != (a, b))
                .filter_map(|(ra, rb)| nearest(&grid[ra][rb], xs, &c, &centre))
                .collect();
            if ring.len() < 3 {
                continue;
            }
            // At the centroid of those in the tangent plane (the centre of the gap they
            // surround, where the cell's centre need not be); at the cell's centre where the
            // centroid is no gap (the ring lies on one side, as beside a wide gap).
            let mean: Vector3<f64> =
                ring.iter().map(|&j| xs[j] - c).sum::<Vector3<f64>>() / ring.len() as f64;
            let lifted = |xi: f64, eta: f64| {
                let (mut z, mut zx, mut zy) = eval(&fit, xi, eta);
                // The fit is trusted only near the ring's own heights: where it strays
                // farther than `0.1h` (a fit over a stretched, one-sided neighbourhood) the
                // particle goes into the ring's mean plane instead.
                if (z - mean.dot(&b3)).abs() > 0.1 * h {
                    (z, zx, zy) = (mean.dot(&b3), 0.0, 0.0);
                }
                (c + b1 * xi + b2 * eta + b3 * z, zx, zy)
            };
            let clear = |x: &Vector3<f64>| nb.iter().all(|&j| (xs[j] - x).norm() >= SAME_HOLE * h);
            let at_mean = lifted(mean.dot(&b1), mean.dot(&b2));
            let Some((x, zx, zy)) = [at_mean, lifted(centre.dot(&b1), centre.dot(&b2))]
                .into_iter()
                .find(|(x, _, _)| clear(x))
            else {
                continue;
            };
            let mut n = (b3 - b1 * zx - b2 * zy).normalize();
            if n.dot(&p.normal[sheet[k]]) < 0.0 {
                n = -n;
            }
            out.push(insertion(p, sheet, &ring, x, n, Codim::Sheet));
        }
    }
    out
}

/// Whether the empty cell `(a, b)` of the 5 × 5 grid lies inside the sheet: the directions
/// from its centre to the filled cells' centres leave no open angle of [`OPEN_ANGLE`] or more.
/// At a sheet's edge the filled cells lie on one side (an open angle of π or more); a gap
/// between two rows of particles, the way a sheet stretched along one direction opens, is
/// surrounded (an open angle near π/2), as is an isolated hole.
fn surrounded(grid: &[[Vec<usize>; 5]; 5], a: usize, b: usize) -> bool {
    let mut angles: Vec<f64> = (0..5)
        .flat_map(|ra| (0..5).map(move |rb| (ra, rb)))
        .filter(|&(ra, rb)| !grid[ra][rb].is_empty())
        .map(|(ra, rb)| (rb as f64 - b as f64).atan2(ra as f64 - a as f64))
        .collect();
    angles.len() >= 3 && widest_gap(&mut angles) < OPEN_ANGLE
}

/// The widest angle (rad) between consecutive directions `angles` (rad, any order; sorted in
/// place) around the circle: 2π for fewer than two.
pub fn widest_gap(angles: &mut [f64]) -> f64 {
    if angles.len() < 2 {
        return std::f64::consts::TAU;
    }
    angles.sort_by(f64::total_cmp);
    let wrap = angles[0] + std::f64::consts::TAU - angles[angles.len() - 1];
    angles.windows(2).map(|w| w[1] - w[0]).fold(wrap, f64::max)
}

/// Of the particles `cell` (indices into `xs`), the one nearest to `c + centre` (ties to
/// the lower index).
fn nearest(
    cell: &[usize],
    xs: &[Vector3<f64>],
    c: &Vector3<f64>,
    centre: &Vector3<f64>,
) -> Option<usize> {
    cell.iter().copied().min_by(|&i, &j| {
        let (di, dj) = ((xs[i] - c - centre).norm(), (xs[j] - c - centre).norm());
        di.total_cmp(&dj).then(i.cmp(&j))
    })
}

/// The insertion of codim `codim` at `x` with normal (or tangent) `n` taking its mass from
/// the ring's particles.
fn insertion(
    p: &Particles,
    sheet: &[usize],
    ring: &[usize],
    x: Vector3<f64>,
    n: Vector3<f64>,
    codim: Codim,
) -> Insertion {
    let donors: Vec<usize> = ring.iter().map(|&j| sheet[j]).collect();
    let total: f64 = donors.iter().map(|&i| p.m[i]).sum();
    let count = donors.len() as f64;
    let mean = |f: &dyn Fn(usize) -> f64| donors.iter().map(|&i| f(i)).sum::<f64>() / count;
    Insertion {
        particle: ParticleInit {
            x,
            u: Vector3::zeros(),
            m: total / (count + 1.0),
            r: mean(&|i| p.r[i]),
            codim,
        },
        normal: n,
        thickness: mean(&|i| p.thickness[i]),
        area: mean(&|i| p.area[i]),
        donors: donors.iter().map(|&i| (i, p.m[i])).collect(),
    }
}

/// The first of candidates closer than [`SAME_HOLE`]` h`, and none that would take a donor
/// below half its mass.
fn accept(p: &Particles, cands: Vec<Insertion>, h: f64) -> Vec<Insertion> {
    let r = SAME_HOLE * h;
    let key = |x: &Vector3<f64>| {
        [
            (x.x / r).floor() as i64,
            (x.y / r).floor() as i64,
            (x.z / r).floor() as i64,
        ]
    };
    let mut taken: HashMap<[i64; 3], Vec<Vector3<f64>>> = HashMap::new();
    let mut asked = vec![0.0; p.len()];
    let mut out = Vec::new();
    for c in cands {
        let x = c.particle.x;
        let k = key(&x);
        let near = (-1..=1).any(|i| {
            (-1..=1).any(|j| {
                (-1..=1).any(|l| {
                    taken
                        .get(&[k[0] + i, k[1] + j, k[2] + l])
                        .is_some_and(|v| v.iter().any(|y| (y - x).norm() < r))
                })
            })
        });
        let total: f64 = c.donors.iter().map(|d| d.1).sum();
        let share = |w: f64| w / total * c.particle.m;
        let light = c
            .donors
            .iter()
            .any(|&(i, w)| asked[i] + share(w) > 0.5 * p.m[i]);
        if near || light || !(total > 0.0) {
            continue;
        }
        for &(i, w) in &c.donors {
            asked[i] += share(w);
        }
        taken.entry(k).or_default().push(x);
        out.push(c);
    }
    out
}

/// `(c₀ … c₅)` of the weighted quadratic height over `(b1, b2)` at `c`, or the plane.
fn height_fit(
    xs: &[Vector3<f64>],
    nb: &[usize],
    c: &Vector3<f64>,
    [b1, b2, b3]: [&Vector3<f64>; 3],
    h: f64,
) -> Vector6<f64> {
    if nb.len() < 6 {
        return Vector6::zeros();
    }
    let mut a = Matrix6::zeros();
    let mut rhs = Vector6::zeros();
    for (d, w) in weighted(xs, nb, c, h) {
        let (u, v) = (d.dot(b1) / h, d.dot(b2) / h);
        let phi = Vector6::new(1.0, u, v, u * u, u * v, v * v);
        a += phi * phi.transpose() * w;
        rhs += phi * (w * d.dot(b3));
    }
    // Fitted in coordinates scaled by h; back to metres in `eval`.
    match a.cholesky() {
        Some(ch) if a.diagonal().iter().all(|d| *d > 1e-12 * a[(0, 0)]) => {
            let s = ch.solve(&rhs);
            let ok = s.iter().all(|v| v.is_finite());
            if ok {
                Vector6::new(
                    s[0],
                    s[1] / h,
                    s[2] / h,
                    s[3] / (h * h),
                    s[4] / (h * h),
                    s[5] / (h * h),
                )
            } else {
                Vector6::zeros()
            }
        }
        _ => Vector6::zeros(),
    }
}

/// The neighbours `nb` of `c` within `h` as offsets `x_j − c` (m) with the fits' weights
/// `(1 − d²/h²)³`.
fn weighted<'a>(
    xs: &'a [Vector3<f64>],
    nb: &'a [usize],
    c: &'a Vector3<f64>,
    h: f64,
) -> impl Iterator<Item = (Vector3<f64>, f64)> + 'a {
    nb.iter().filter_map(move |&j| {
        let d = xs[j] - c;
        let q = 1.0 - d.norm_squared() / (h * h);
        (q > 0.0).then_some((d, q * q * q))
    })
}

/// The weighted rms (m) of the neighbours' heights over `(b1, b2)` from the fit `f`, with the
/// fit's weights `(1 − d²/h²)³`.
fn residual(
    f: &Vector6<f64>,
    xs: &[Vector3<f64>],
    nb: &[usize],
    c: &Vector3<f64>,
    [b1, b2, b3]: [&Vector3<f64>; 3],
    h: f64,
) -> f64 {
    let (mut sum, mut weight) = (0.0, 0.0);
    for (d, w) in weighted(xs, nb, c, h) {
        let miss = d.dot(b3) - eval(f, d.dot(b1), d.dot(b2)).0;
        sum += w * miss * miss;
        weight += w;
    }
    if weight > 0.0 {
        (sum / weight).sqrt()
    } else {
        0.0
    }
}

/// Height and slopes `(z, ∂z/∂ξ, ∂z/∂η)` of the fit at `(ξ, η)` (m).
fn eval(c: &Vector6<f64>, xi: f64, eta: f64) -> (f64, f64, f64) {
    (
        c[0] + c[1] * xi + c[2] * eta + c[3] * xi * xi + c[4] * xi * eta + c[5] * eta * eta,
        c[1] + 2.0 * c[3] * xi + c[4] * eta,
        c[2] + c[4] * xi + 2.0 * c[5] * eta,
    )
}

/// The removals of one pass: each sheet (and filament) particle's closest neighbour of its
/// own codim closer than `delta` (m), given to it.
pub fn plan_removals(p: &Particles, delta: f64) -> Vec<Removal> {
    let mut out = removals_codim(p, delta, Codim::Sheet);
    out.extend(removals_codim(p, delta, Codim::Filament));
    out
}

fn removals_codim(p: &Particles, delta: f64, codim: Codim) -> Vec<Removal> {
    let sheet: Vec<usize> = (0..p.len()).filter(|&i| member(p, i, codim)).collect();
    if sheet.len() < 2 || !(delta > 0.0) {
        return Vec::new();
    }
    let xs: Vec<Vector3<f64>> = sheet.iter().map(|&i| p.x[i]).collect();
    let search = CellGrid::new(&xs, delta);
    let near: Vec<Vec<usize>> = (0..sheet.len())
        .into_par_iter()
        .map_init(Vec::new, |nb: &mut Vec<usize>, k| {
            search.within(&xs[k], delta, nb);
            let mut v: Vec<usize> = nb.iter().copied().filter(|&j| j != k).collect();
            v.sort_by(|&a, &b| {
                let (da, db) = ((xs[a] - xs[k]).norm(), (xs[b] - xs[k]).norm());
                da.total_cmp(&db).then(a.cmp(&b))
            });
            v
        })
        .collect();
    let mut gone = vec![false; sheet.len()];
    let mut heir = vec![false; sheet.len()];
    let mut out = Vec::new();
    for k in 0..sheet.len() {
        if gone[k] {
            continue;
        }
        if let Some(&j) = near[k].iter().find(|&&j| !gone[j]) {
            if heir[j] {
                continue;
            }
            gone[j] = true;
            heir[k] = true;
            out.push(Removal {
                index: sheet[j],
                heirs: vec![(sheet[k], 1.0)],
            });
        }
    }
    out
}

/// The light removals of one pass at support `h` (m) (module docs): every skin particle
/// (codim 1 of thickness 0, not fixed) lighter than [`LIGHT`] of the mean mass of the skin
/// within `h` goes, with its mass and momentum, to the nearest skin particle. In index order; a
/// particle that has received mass in this pass is kept, and one removed is no heir.
pub fn plan_light_removals(p: &Particles, h: f64) -> Vec<Removal> {
    let sheets: Vec<usize> = (0..p.len())
        .filter(|&i| p.codim[i] == Codim::Sheet && p.thickness[i] == 0.0 && !p.fixed[i])
        .collect();
    if sheets.len() < 2 || !(h > 0.0) {
        return Vec::new();
    }
    let xs: Vec<Vector3<f64>> = sheets.iter().map(|&i| p.x[i]).collect();
    let search = CellGrid::new(&xs, h);
    // Of each light particle, its neighbours of the same kind, nearest first.
    // Only the light ones keep their neighbour list: one search buffer per thread.
    let light: Vec<(usize, Vec<usize>)> = (0..sheets.len())
        .into_par_iter()
        .map_init(Vec::new, |nb: &mut Vec<usize>, k| {
            let i = sheets[k];
            nb.clear();
            search.within(&xs[k], h, nb);
            nb.retain(|&j| j != k);
            if nb.is_empty() {
                return None;
            }
            let mean = nb.iter().map(|&j| p.m[sheets[j]]).sum::<f64>() / nb.len() as f64;
            if !(p.m[i] < LIGHT * mean) {
                return None;
            }
            let mut nb = nb.clone();
            nb.sort_by(|&a, &b| {
                let (da, db) = ((xs[a] - xs[k]).norm(), (xs[b] - xs[k]).norm());
                da.total_cmp(&db).then(a.cmp(&b))
            });
            Some((k, nb))
        })
        .flatten()
        .collect();
    let mut gone = vec![false; sheets.len()];
    let mut heir = vec![false; sheets.len()];
    let mut out = Vec::new();
    for (k, nb) in light {
        if heir[k] {
            continue;
        }
        if let Some(&j) = nb.iter().find(|&&j| !gone[j]) {
            gone[k] = true;
            heir[j] = true;
            out.push(Removal {
                index: sheets[k],
                heirs: vec![(sheets[j], 1.0)],
            });
        }
    }
    out
}
