//! Filaments as tubes and droplets as spheres, of the particles' own radius `r_p` (paper
//! App. F: a codim-2 particle is a tube of radius `r_p`, a codim-3 one a ball).
//!
//! A filament particle links to its nearest codim-2 neighbour within `link` and to the
//! nearest one on the other side of it (the two ends of its segment of the curve); each link
//! becomes a capped cylinder, `sides`-gonal, from the radius at one end to the radius at the
//! other, and a particle with no link (a filament of one particle) becomes a sphere. Each
//! piece is closed and outward-oriented, so a renderer can treat them as solids; the pieces
//! overlap at the joints.

use super::{Part, TriMesh};
use crate::neighbors::{CellGrid, NeighborSearch};
use crate::particles::{Codim, Particles};
use crate::scene::emit::complete_frame;
use nalgebra::Vector3;

/// The links of the codim-2 particles (index pairs into `p`, each once).
pub fn filament_links(p: &Particles, link: f64) -> Vec<(usize, usize)> {
    let fil: Vec<usize> = (0..p.len())
        .filter(|&i| p.codim[i] == Codim::Filament)
        .collect();
    if fil.len() < 2 {
        return Vec::new();
    }
    let x: Vec<Vector3<f64>> = fil.iter().map(|&i| p.x[i]).collect();
    let grid = CellGrid::new(&x, link);
    let mut buf = Vec::new();
    let mut links = Vec::new();
    for k in 0..fil.len() {
        grid.within(&x[k], link, &mut buf);
        let dist = |j: usize| (x[j] - x[k]).norm_squared();
        let nearest = buf
            .iter()
            .copied()
            .filter(|&j| j != k && dist(j) > 0.0)
            .min_by(|&a, &b| dist(a).total_cmp(&dist(b)));
        let Some(a) = nearest else { continue };
        links.push((k.min(a), k.max(a)));
        let da = x[a] - x[k];
        let other = buf
            .iter()
            .copied()
            .filter(|&j| j != k && dist(j) > 0.0 && (x[j] - x[k]).dot(&da) < 0.0)
            .min_by(|&a, &b| dist(a).total_cmp(&dist(b)));
        if let Some(b) = other {
            links.push((k.min(b), k.max(b)));
        }
    }
    links.sort_unstable();
    links.dedup();
    links.into_iter().map(|(a, b)| (fil[a], fil[b])).collect()
}

/// Tubes along the filaments' links, spheres for unlinked filament particles.
pub fn filament_tubes(p: &Particles, link: f64, sides: usize) -> TriMesh {
    let links = filament_links(p, link);
    let mut linked = vec![false; p.len()];
    let mut m = TriMesh::default();
    for &(a, b) in &links {
        linked[a] = true;
        linked[b] = true;
        cylinder(&mut m, p.x[a], p.r[a], p.x[b], p.r[b], sides);
    }
    let sphere = unit_sphere();
    for i in 0..p.len() {
        if p.codim[i] == Codim::Filament && !linked[i] {
            place(&mut m, &sphere, p.x[i], p.r[i], Part::Filament);
        }
    }
    m
}

/// A sphere of its radius for each droplet.
pub fn droplet_spheres(p: &Particles) -> TriMesh {
    let sphere = unit_sphere();
    let mut m = TriMesh::default();
    for i in 0..p.len() {
        if p.codim[i] == Codim::Droplet {
            place(&mut m, &sphere, p.x[i], p.r[i], Part::Droplet);
        }
    }
    m
}

fn push(m: &mut TriMesh, v: Vector3<f64>, part: Part) -> u32 {
    m.vertices.push(v);
    m.thickness.push(0.0);
    m.part.push(part);
    (m.vertices.len() - 1) as u32
}

/// A closed cylinder from (`xa`, `ra`) to (`xb`, `rb`), outward-oriented.
fn cylinder(m: &mut TriMesh, xa: Vector3<f64>, ra: f64, xb: Vector3<f64>, rb: f64, sides: usize) {
    let axis = xb - xa;
    let len = axis.norm();
    if !(len > 0.0) {
        return;
    }
    let d = axis / len;
    let (u, w) = complete_frame(&d);
    let ring = |c: Vector3<f64>, r: f64, k: usize| {
        let t = std::f64::consts::TAU * k as f64 / sides as f64;
        c + (u * t.cos() + w * t.sin()) * r
    };
    let base = m.vertices.len() as u32;
    for k in 0..sides {
        push(m, ring(xa, ra, k), Part::Filament);
    }
    for k in 0..sides {
        push(m, ring(xb, rb, k), Part::Filament);
    }
    let ca = push(m, xa, Part::Filament);
    let cb = push(m, xb, Part::Filament);
    let s = sides as u32;
    for k in 0..s {
        let k1 = (k + 1) % s;
        let (a0, a1, b0, b1) = (base + k, base + k1, base + s + k, base + s + k1);
        m.triangles.push([a0, a1, b0]);
        m.triangles.push([a1, b1, b0]);
        m.triangles.push([ca, a1, a0]);
        m.triangles.push([cb, b0, b1]);
    }
}

/// An icosahedron subdivided once (42 vertices, 80 triangles) on the unit sphere,
/// outward-oriented.
fn unit_sphere() -> TriMesh {
    let g = (1.0 + 5f64.sqrt()) / 2.0;
    let raw = [
        [-1.0, g, 0.0],
        [1.0, g, 0.0],
        [-1.0, -g, 0.0],
        [1.0, -g, 0.0],
        [0.0, -1.0, g],
        [0.0, 1.0, g],
        [0.0, -1.0, -g],
        [0.0, 1.0, -g],
        [g, 0.0, -1.0],
        [g, 0.0, 1.0],
        [-g, 0.0, -1.0],
        [-g, 0.0, 1.0],
    ];
    let faces: [[u32; 3]; 20] = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let mut m = TriMesh::default();
    for v in raw {
        push(&mut m, Vector3::from(v).normalize(), Part::Droplet);
    }
    let mut mid: std::collections::HashMap<(u32, u32), u32> = std::collections::HashMap::new();
    let mut midpoint = |m: &mut TriMesh, a: u32, b: u32| {
        *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
            let v = (m.vertices[a as usize] + m.vertices[b as usize]).normalize();
            push(m, v, Part::Droplet)
        })
    };
    for [a, b, c] in faces {
        let (ab, bc, ca) = (
            midpoint(&mut m, a, b),
            midpoint(&mut m, b, c),
            midpoint(&mut m, c, a),
        );
        m.triangles
            .extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
    }
    if m.volume() < 0.0 {
        for t in &mut m.triangles {
            t.swap(1, 2);
        }
    }
    m
}

/// `sphere` scaled by `r` about `c`, appended to `m` as `part`.
fn place(m: &mut TriMesh, sphere: &TriMesh, c: Vector3<f64>, r: f64, part: Part) {
    let base = m.vertices.len() as u32;
    for v in &sphere.vertices {
        push(m, c + v * r, part);
    }
    m.triangles
        .extend(sphere.triangles.iter().map(|t| t.map(|v| v + base)));
}
