//! Films as triangles: each film particle's tangent neighbourhood triangulated by the local
//! Delaunay criterion (Gopi, Krishnan and Silva 2000, "Surface reconstruction based on lower
//! dimensional localized Delaunay triangulation"), the triangles that neighbourhoods agree
//! on kept.
//!
//! For a particle `p` with normal `n_p` (its own, or the PCA normal of its neighbours, paper
//! App. A), the neighbours within `reach` are projected onto the tangent plane and the
//! Voronoi cell of `p` among them is cut out of a square of half-side `reach` by the
//! bisector of each neighbour. Consecutive edges of the cell, counter-clockwise about `n_p`,
//! belong to neighbours `a`, `b` that make the Delaunay triangle `(p, a, b)`; an edge left on
//! the square is the film's open boundary, where no triangle is made, and a corner of the
//! cell farther than `0.6 · reach` from `p` (an empty circle wider than the sampling) is a
//! hole, not a triangle. The triangles the fans make are taken most-voted first (a triangle
//! all three of its vertices' fans make before one only one fan makes), then by smallest
//! circumcircle, each only where the mesh stays an oriented manifold: no edge shared by three
//! triangles, none traversed twice in one direction (an overlap). Positions are
//! perturbed by 10⁻⁶ of the reach in the predicates only (never in the mesh), so that
//! co-circular samples — a regular lattice — get one triangulation that all neighbourhoods
//! share.

use super::{Part, TriMesh};
use crate::mls::frame::pca_frame;
use crate::neighbors::{CellGrid, NeighborSearch};
use crate::particles::{Codim, Particles};
use crate::scene::emit::complete_frame;
use nalgebra::{Vector2, Vector3};
use rayon::prelude::*;
use std::collections::HashMap;

/// Is particle `i` a film (codim 1 with a thickness)?
pub fn is_film(p: &Particles, i: usize) -> bool {
    p.codim[i] == Codim::Sheet && p.thickness[i] > 0.0
}

/// A deterministic offset in [−1, 1]³ for point `k` (SplitMix64).
fn jitter(k: usize) -> Vector3<f64> {
    let mut z = (k as u64).wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut next = || {
        z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut x = z;
        x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        x ^= x >> 31;
        (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    };
    Vector3::new(next(), next(), next())
}

/// The mesh of every film in `p`, one vertex per film particle, with its thickness.
pub fn film_mesh(p: &Particles, reach: f64) -> TriMesh {
    let films: Vec<usize> = (0..p.len()).filter(|&i| is_film(p, i)).collect();
    let n = films.len();
    if n < 3 {
        return TriMesh::default();
    }
    let x: Vec<Vector3<f64>> = films
        .iter()
        .enumerate()
        .map(|(k, &i)| p.x[i] + jitter(k) * (1e-6 * reach))
        .collect();
    let grid = CellGrid::new(&x, reach);
    let normals: Vec<Vector3<f64>> = films.iter().map(|&i| p.normal[i]).collect();
    let fans: Vec<Vec<[u32; 3]>> = (0..n)
        .into_par_iter()
        .map_init(Vec::new, |buf, k| fan(k, &x, &normals, &grid, reach, buf))
        .collect();
    let mut votes: HashMap<[u32; 3], (u32, [u32; 3])> = HashMap::new();
    for t in fans.into_iter().flatten() {
        let mut key = t;
        key.sort_unstable();
        votes.entry(key).or_insert((0, t)).0 += 1;
    }
    let mut triangles = without_overlaps(votes, &x);
    // Coincident particles (the jitter separated them only for the predicates) make
    // triangles of no area: dropped.
    let tiny = 1e-12 * reach * reach;
    triangles.retain(|t| {
        let [a, b, c] = t.map(|v| p.x[films[v as usize]]);
        (b - a).cross(&(c - a)).norm() > tiny
    });
    triangles.sort_unstable();
    TriMesh {
        vertices: films.iter().map(|&i| p.x[i]).collect(),
        triangles,
        thickness: films.iter().map(|&i| p.thickness[i]).collect(),
        part: vec![Part::Film; n],
    }
}

/// The triangles of the fans, taken most-voted and then smallest circumcircle first, each
/// where it keeps the mesh an oriented manifold: none of its edges has two triangles already,
/// and none is traversed in the same direction by a triangle taken before (the fans are
/// counter-clockwise about normals that agree, so two triangles on one side of an edge —
/// an overlap — would traverse it alike). Where the projections of a curved film disagree on
/// a quadrilateral's diagonal, the pair that fits is kept, a triangle one fan alone made
/// included, and no hole is left.
fn without_overlaps(
    votes: HashMap<[u32; 3], (u32, [u32; 3])>,
    x: &[Vector3<f64>],
) -> Vec<[u32; 3]> {
    let circumradius = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|v| x[v as usize]);
        let (ab, bc, ca) = ((b - a).norm(), (c - b).norm(), (a - c).norm());
        let twice_area = (b - a).cross(&(c - a)).norm();
        if twice_area > 0.0 {
            ab * bc * ca / (2.0 * twice_area)
        } else {
            f64::INFINITY
        }
    };
    let mut cand: Vec<(u32, f64, [u32; 3])> = votes
        .into_values()
        .map(|(c, t)| (c, circumradius(&t), t))
        .collect();
    cand.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.total_cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut uses: HashMap<(u32, u32), u8> = HashMap::with_capacity(cand.len() * 3 / 2);
    let mut directed: std::collections::HashSet<(u32, u32)> =
        std::collections::HashSet::with_capacity(cand.len() * 3);
    let edge = |t: &[u32; 3], k: usize| {
        let (a, b) = (t[k], t[(k + 1) % 3]);
        (a.min(b), a.max(b))
    };
    let mut out = Vec::with_capacity(cand.len());
    for (_, _, t) in cand {
        let fits = (0..3).all(|k| {
            uses.get(&edge(&t, k)).copied().unwrap_or(0) < 2
                && !directed.contains(&(t[k], t[(k + 1) % 3]))
        });
        if fits {
            for k in 0..3 {
                *uses.entry(edge(&t, k)).or_insert(0) += 1;
                directed.insert((t[k], t[(k + 1) % 3]));
            }
            out.push(t);
        }
    }
    out
}

/// The Delaunay triangles about film point `k`, counter-clockwise about its normal.
fn fan(
    k: usize,
    x: &[Vector3<f64>],
    normals: &[Vector3<f64>],
    grid: &CellGrid,
    reach: f64,
    buf: &mut Vec<usize>,
) -> Vec<[u32; 3]> {
    grid.within(&x[k], reach, buf);
    if buf.len() < 3 {
        return Vec::new();
    }
    let mut nrm = normals[k];
    if !(nrm.norm() > 0.5) {
        nrm = pca_frame(&x[k], x, buf, reach).axis(2);
    }
    let (t1, t2) = complete_frame(&nrm.normalize());
    let mut q: Vec<(f64, usize, Vector2<f64>)> = buf
        .iter()
        .filter(|&&j| j != k)
        .map(|&j| {
            let d = x[j] - x[k];
            let v = Vector2::new(d.dot(&t1), d.dot(&t2));
            (v.norm_squared(), j, v)
        })
        .filter(|(d2, _, _)| *d2 > 1e-24 * reach * reach)
        .collect();
    q.sort_by(|a, b| a.0.total_cmp(&b.0));
    let cell = voronoi_cell(&q, reach);
    let far = 0.6 * reach;
    let m = cell.len();
    let mut out = Vec::new();
    for e in 0..m {
        let (a, b) = (cell[e].1, cell[(e + 1) % m].1);
        let corner = cell[(e + 1) % m].0;
        if a >= 0 && b >= 0 && a != b && corner.norm() <= far {
            out.push([k as u32, a as u32, b as u32]);
        }
    }
    out
}

/// The Voronoi cell of the origin among the points `q` (sorted by distance) clipped to the
/// square of half-side `reach`: vertices counter-clockwise, each with the label of the edge
/// leaving it (the neighbour whose bisector it lies on, −1 for the square).
fn voronoi_cell(q: &[(f64, usize, Vector2<f64>)], reach: f64) -> Vec<(Vector2<f64>, i64)> {
    let mut poly: Vec<(Vector2<f64>, i64)> = vec![
        (Vector2::new(-reach, -reach), -1),
        (Vector2::new(reach, -reach), -1),
        (Vector2::new(reach, reach), -1),
        (Vector2::new(-reach, reach), -1),
    ];
    let mut next = Vec::with_capacity(16);
    for &(d2, j, v) in q {
        // The cell lies within the disc of twice its farthest vertex: a bisector farther than
        // that cannot cut it.
        let r2 = poly
            .iter()
            .map(|(c, _)| c.norm_squared())
            .fold(0.0, f64::max);
        if d2 > 4.0 * r2 {
            break;
        }
        let side = |c: &Vector2<f64>| c.dot(&v) - 0.5 * d2;
        next.clear();
        for a in 0..poly.len() {
            let (pa, la) = poly[a];
            let (pb, _) = poly[(a + 1) % poly.len()];
            let (fa, fb) = (side(&pa), side(&pb));
            if fa <= 0.0 {
                next.push((pa, la));
                if fb > 0.0 {
                    next.push((pa + (pb - pa) * (fa / (fa - fb)), j as i64));
                }
            } else if fb <= 0.0 {
                next.push((pa + (pb - pa) * (fa / (fa - fb)), la));
            }
        }
        std::mem::swap(&mut poly, &mut next);
        if poly.len() < 3 {
            break;
        }
    }
    poly
}
