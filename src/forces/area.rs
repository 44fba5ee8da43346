//! Control areas (paper App. D, §6), in m².
//!
//! - **Codim 1**: a local Voronoi area. The neighbours within `h` are projected onto the
//!   particle's tangent plane (weighted-PCA frame, paper App. A), and the particle's Voronoi cell
//!   among them is cut from a square of side `2h` by the bisector of each neighbour; `S` is
//!   that polygon's area; the square's half-side is the mean distance to the four nearest
//!   neighbours (at most `h`, see [`voronoi_bound`]), so an open edge's cell stays the size of
//!   its neighbours' instead of reaching out to `h`. A free film (`thickness > 0`, not the skin of a volume) has tension
//!   on both sides: its area is doubled.
//! - **Codim 2**: a tube of radius `r_p` and length `l_p`, half the distance along its tangent
//!   between its nearest codim-2 neighbours ahead and behind (`= s` on a uniformly sampled
//!   filament; see `filament_length`): `S = 2π r_p l_p`.
//! - **Rim** (a codim-2 particle on a sheet's edge, Bush and Hasha 2004): the rim-tension area
//!   `S_r = 2 r_p l_p` (the tube's section) and the filament area `S_f = 2(π − 1) r_p l_p`.
//! - **Bud** (a filament's end): `S_b = π r_p²`.
//!
//! Fallbacks: a codim-1 particle with no neighbour gets the area of a disc of radius `r_p`
//! (never 0, never NaN); a codim-2 particle with fewer than two codim-2 neighbours uses the one
//! it has, or `2 r_p` with none.

use crate::mls::frame::pca_frame;
use crate::neighbors::{CellGrid, NeighborLists};
use crate::particles::{Codim, Particles};
use nalgebra::{Vector2, Vector3};
use rayon::prelude::*;

/// Area of the Voronoi cell of the origin among planar `points` (m, tangent coordinates),
/// bounded by the square `[−h, h]²`: the square clipped by each bisector half-plane
/// `{y : y·q ≤ |q|²/2}` (Sutherland–Hodgman), then the shoelace formula.
pub fn voronoi_cell_area(points: &[Vector2<f64>], h: f64) -> f64 {
    voronoi_cell_area_in(points, h, &mut Vec::new(), &mut Vec::new())
}

/// [`voronoi_cell_area`] with the clipped polygon's two buffers given (one allocation per
/// thread instead of two per particle).
fn voronoi_cell_area_in(
    points: &[Vector2<f64>],
    h: f64,
    poly: &mut Vec<Vector2<f64>>,
    next: &mut Vec<Vector2<f64>>,
) -> f64 {
    poly.clear();
    poly.extend([
        Vector2::new(-h, -h),
        Vector2::new(h, -h),
        Vector2::new(h, h),
        Vector2::new(-h, h),
    ]);
    // The largest squared distance of a vertex from the origin: a bisector beyond it
    // (`|q|/2 > √r2`, with a margin for rounding) has the whole polygon on its inner side,
    // and clipping by it would return the polygon unchanged, so it is skipped (most
    // neighbours, once the nearest have clipped).
    let mut r2 = 2.0 * h * h;
    for q in points {
        let qq = q.norm_squared();
        if !(qq > 0.0) {
            continue; // A coincident neighbour carries no bisector.
        }
        if 0.25 * qq > r2 * (1.0 + 1e-9) {
            continue;
        }
        let f = |y: &Vector2<f64>| y.dot(q) - 0.5 * qq;
        next.clear();
        for e in 0..poly.len() {
            let (a, b) = (poly[e], poly[(e + 1) % poly.len()]);
            let (fa, fb) = (f(&a), f(&b));
            if fa <= 0.0 {
                next.push(a);
            }
            if (fa <= 0.0) != (fb <= 0.0) {
                let t = fa / (fa - fb);
                next.push(a + t * (b - a));
            }
        }
        std::mem::swap(poly, next);
        if poly.len() < 3 {
            return 0.0;
        }
        r2 = poly.iter().map(|y| y.norm_squared()).fold(0.0, f64::max);
    }
    let mut area = 0.0;
    for e in 0..poly.len() {
        let (a, b) = (poly[e], poly[(e + 1) % poly.len()]);
        area += a.x * b.y - b.x * a.y;
    }
    0.5 * area.abs()
}

/// The areas of one particle (m²).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Areas {
    /// Surface-tension area `S` (codim 1: Voronoi, doubled for films; codim 2: the tube's
    /// lateral area, or `S_f` for a rim particle); 0 for other codims.
    pub surface: f64,
    /// Rim-tension area `S_r` (rim particles only).
    pub rim: f64,
    /// Tube length `l_p` (codim 2), m.
    pub length: f64,
}

/// Control areas of every particle, with neighbourhoods of radius `h` (m). `rim[i]` marks a
/// codim-2 particle on a sheet's edge (its tube is split into `S_r` and `S_f`).
///
/// # Panics
/// If `rim` is not as long as the particles (a programming error).
pub fn control_areas(p: &Particles, h: f64, rim: &[bool]) -> Vec<Areas> {
    let grid = CellGrid::new(&p.x, h);
    control_areas_with(p, h, rim, &NeighborLists::build(&grid, &p.x, h))
}

/// [`control_areas`] with each particle's neighbours within `h` already listed (ascending,
/// as [`NeighborLists::build`] lists them over `p.x`): an MLS operator's lists over the same
/// particles, which then need no second search.
///
/// # Panics
/// If `rim` or `neighbors` does not have a row per particle (a programming error).
pub fn control_areas_with(
    p: &Particles,
    h: f64,
    rim: &[bool],
    neighbors: &NeighborLists,
) -> Vec<Areas> {
    assert_eq!(rim.len(), p.len(), "one rim flag per particle");
    assert_eq!(neighbors.len(), p.len(), "one neighbour list per particle");
    (0..p.len())
        .into_par_iter()
        .map_init(AreaScratch::default, |sc, i| {
            let nb = neighbors.of(i);
            let r = p.r[i];
            match p.codim[i] {
                Codim::Sheet => {
                    sc.same.clear();
                    sc.same.extend(
                        nb.iter()
                            .copied()
                            .filter(|&j| matches!(p.codim[j], Codim::Sheet | Codim::Filament)),
                    );
                    let frame = pca_frame(&p.x[i], &p.x, &sc.same, h);
                    let (b1, b2) = (frame.axes.column(0), frame.axes.column(1));
                    sc.planar.clear();
                    sc.planar
                        .extend(sc.same.iter().filter(|&&j| j != i).map(|&j| {
                            let d: Vector3<f64> = p.x[j] - p.x[i];
                            Vector2::new(d.dot(&b1), d.dot(&b2))
                        }));
                    let mut s = if sc.planar.is_empty() {
                        std::f64::consts::PI * r * r
                    } else {
                        let bound = voronoi_bound_in(&sc.planar, h, &mut sc.dist);
                        voronoi_cell_area_in(&sc.planar, bound, &mut sc.poly, &mut sc.next)
                    };
                    if p.thickness[i] > 0.0 {
                        s *= 2.0;
                    }
                    Areas {
                        surface: s,
                        rim: 0.0,
                        length: 0.0,
                    }
                }
                Codim::Filament => {
                    let l = filament_length(p, i, nb, r);
                    if rim[i] {
                        Areas {
                            surface: 2.0 * (std::f64::consts::PI - 1.0) * r * l,
                            rim: 2.0 * r * l,
                            length: l,
                        }
                    } else {
                        Areas {
                            surface: 2.0 * std::f64::consts::PI * r * l,
                            rim: 0.0,
                            length: l,
                        }
                    }
                }
                _ => Areas::default(),
            }
        })
        .collect()
}

/// The length `l_p` (m) of filament particle `i` with neighbours `nb` and radius `r`: half the
/// distance, along its tangent `t` (its `normal`), between the nearest codim-2 neighbour ahead
/// and the nearest behind, `½ (min_{s_j > 0} s_j + min_{s_j < 0} |s_j|)` with
/// `s_j = (x_j − x_p)·t`; the one side's at an end; `2 r_p` with no neighbour. On a filament
/// sampled at spacing `s` this is `s`. A rim a few particles thick (a film's edge band turned
/// into rim together) shares its length: its particles' projections interleave, so the
/// lengths add up to the rim's and not to a multiple of it (with the distance to the two
/// closest neighbours each row counted the whole rim again, and the rim tension `2σ l_p`,
/// summed, pulled with twice the edge's `2σ` per length). Without a tangent, the mean distance
/// to the two closest neighbours.
fn filament_length(p: &Particles, i: usize, nb: &[usize], r: f64) -> f64 {
    let others = nb
        .iter()
        .filter(|&&j| j != i && p.codim[j] == Codim::Filament);
    let t = p.normal[i];
    if t.norm_squared() > 0.5 {
        let (mut ahead, mut behind) = (f64::INFINITY, f64::INFINITY);
        for &j in others {
            let s = (p.x[j] - p.x[i]).dot(&t);
            if s > 0.0 {
                ahead = ahead.min(s);
            } else if s < 0.0 {
                behind = behind.min(-s);
            }
        }
        return match (ahead.is_finite(), behind.is_finite()) {
            (true, true) => 0.5 * (ahead + behind),
            (true, false) => ahead,
            (false, true) => behind,
            (false, false) => 2.0 * r,
        };
    }
    let mut d: Vec<f64> = others
        .map(|&j| (p.x[j] - p.x[i]).norm())
        .filter(|d| *d > 0.0)
        .collect();
    d.sort_by(f64::total_cmp);
    match d.len() {
        0 => 2.0 * r,
        1 => d[0],
        _ => 0.5 * (d[0] + d[1]),
    }
}

/// Half-side (m) of the square that bounds a codim-1 Voronoi cell: the mean tangent-plane
/// distance to the particle's (up to) four nearest neighbours, at most `h`. Inside a sheet
/// the cell (half-width about half the spacing) lies well within it, so the bound changes
/// nothing; at a sheet's open edge (a skin ending on a wall, a film without its rim) the
/// cell would otherwise reach out to `h` on the open side, up to 30 times the area of an
/// inner particle at 4 particles per `h` (measured: such areas made `M − L̄` indefinite
/// at a droplet's contact line and the coupled solve needed thousands of iterations).
pub fn voronoi_bound(planar: &[Vector2<f64>], h: f64) -> f64 {
    voronoi_bound_in(planar, h, &mut Vec::new())
}

/// [`voronoi_bound`] with the distances' buffer given: the four nearest picked out without
/// sorting the rest (summed nearest first, as a full sort would).
fn voronoi_bound_in(planar: &[Vector2<f64>], h: f64, d: &mut Vec<f64>) -> f64 {
    d.clear();
    d.extend(planar.iter().map(|q| q.norm()).filter(|d| *d > 0.0));
    if d.is_empty() {
        return h;
    }
    let k = d.len().min(4);
    if d.len() > k {
        d.select_nth_unstable_by(k - 1, f64::total_cmp);
    }
    let nearest = &mut d[..k];
    nearest.sort_by(f64::total_cmp);
    (nearest.iter().sum::<f64>() / k as f64).min(h)
}

/// One thread's buffers for [`control_areas_with`].
#[derive(Default)]
struct AreaScratch {
    same: Vec<usize>,
    planar: Vec<Vector2<f64>>,
    dist: Vec<f64>,
    poly: Vec<Vector2<f64>>,
    next: Vec<Vector2<f64>>,
}

/// Bud-tension area `S_b = π r_p²` (m²) of a filament end of radius `r_p` (m).
pub fn bud_area(r: f64) -> f64 {
    std::f64::consts::PI * r * r
}
