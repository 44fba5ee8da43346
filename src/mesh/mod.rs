//! Surfaces of a frame, for rendering: the liquid's codimensions each meshed by a method that
//! suits it, since a density level set captures a volume but turns a one-particle sheet into
//! holes or blobs.
//!
//! - volumes (codim 0 and the skin that bounds them): SPH density splatting and marching cubes
//!   through `splashsurf_lib`, with its Laplacian smoothing ([`volume`]);
//! - films (codim 1 with a thickness): a triangulation from each particle's tangent
//!   neighbourhood, the restricted local Delaunay of the sheet ([`film`]), carrying thickness;
//! - filaments (codim 2): tubes of the particles' radius along their links, droplets (codim 3)
//!   spheres of their radius ([`tube`]).
//!
//! The parts are meshed apart and joined into one [`TriMesh`] with a per-vertex `part` and
//! `thickness`, written as PLY, OBJ or VTU by [`crate::mesh::write`].

pub mod film;
pub mod tube;
pub mod volume;
pub mod write;

use crate::particles::Particles;
use nalgebra::Vector3;
use std::collections::HashMap;
use thiserror::Error;

/// Which codimension a vertex's surface came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Part {
    /// The volume's iso-surface.
    Volume = 0,
    /// A film.
    Film = 1,
    /// A filament's tube.
    Filament = 2,
    /// A droplet's sphere.
    Droplet = 3,
}

/// A triangle mesh with per-vertex film thickness (m; 0 off films) and part.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions (m).
    pub vertices: Vec<Vector3<f64>>,
    /// Triangles, counter-clockwise seen from the side their normal points to.
    pub triangles: Vec<[u32; 3]>,
    /// Film thickness per vertex (m), 0 off films.
    pub thickness: Vec<f64>,
    /// Part per vertex.
    pub part: Vec<Part>,
}

impl TriMesh {
    /// Append `other`, renumbering its vertices.
    pub fn append(&mut self, other: &TriMesh) {
        let off = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.thickness.extend_from_slice(&other.thickness);
        self.part.extend_from_slice(&other.part);
        self.triangles
            .extend(other.triangles.iter().map(|t| t.map(|v| v + off)));
    }

    /// Total area (m²).
    pub fn area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| self.vertices[v as usize]);
                0.5 * (b - a).cross(&(c - a)).norm()
            })
            .sum()
    }

    /// Enclosed volume (m³) by the divergence theorem; the volume of a closed, outward-oriented
    /// mesh.
    pub fn volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| self.vertices[v as usize]);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    /// How many triangles use each undirected edge.
    pub fn edge_uses(&self) -> HashMap<(u32, u32), u32> {
        let mut uses = HashMap::with_capacity(self.triangles.len() * 3 / 2);
        for t in &self.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *uses.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
        uses
    }

    /// Closed and edge-manifold: every edge is shared by exactly two triangles.
    pub fn is_closed_manifold(&self) -> bool {
        !self.triangles.is_empty() && self.edge_uses().values().all(|&u| u == 2)
    }

    /// Edges used by more than two triangles.
    pub fn non_manifold_edges(&self) -> usize {
        self.edge_uses().values().filter(|&&u| u > 2).count()
    }

    /// Number of closed loops formed by the boundary edges (edges of one triangle): one for a
    /// disc, two for an open tube, none for a closed surface. A boundary vertex where several
    /// loops touch joins them.
    pub fn boundary_loops(&self) -> usize {
        let edges: Vec<(u32, u32)> = self
            .edge_uses()
            .into_iter()
            .filter(|(_, u)| *u == 1)
            .map(|(e, _)| e)
            .collect();
        let mut dsu = Dsu::new(self.vertices.len());
        let mut on = vec![false; self.vertices.len()];
        for (a, b) in &edges {
            dsu.union(*a as usize, *b as usize);
            on[*a as usize] = true;
            on[*b as usize] = true;
        }
        (0..self.vertices.len())
            .filter(|&v| on[v] && dsu.find(v) == v)
            .count()
    }

    /// Number of connected pieces (vertices joined through triangles; unused vertices are not
    /// counted).
    pub fn components(&self) -> usize {
        let mut dsu = Dsu::new(self.vertices.len());
        let mut used = vec![false; self.vertices.len()];
        for t in &self.triangles {
            dsu.union(t[0] as usize, t[1] as usize);
            dsu.union(t[1] as usize, t[2] as usize);
            for v in t {
                used[*v as usize] = true;
            }
        }
        (0..self.vertices.len())
            .filter(|&v| used[v] && dsu.find(v) == v)
            .count()
    }
}

/// Union–find over vertex indices.
struct Dsu(Vec<usize>);

impl Dsu {
    fn new(n: usize) -> Self {
        Self((0..n).collect())
    }
    fn find(&mut self, mut v: usize) -> usize {
        while self.0[v] != v {
            self.0[v] = self.0[self.0[v]];
            v = self.0[v];
        }
        v
    }
    fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.0[ra.max(rb)] = ra.min(rb);
        }
    }
}

/// Settings of the meshing. Lengths are relative to the particle spacing `s` of the run
/// (`cell_size / sampling`), so one set of settings suits every resolution.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshOptions {
    /// Marching-cubes cell of the volume, in units of the volume particles' radius
    /// (splashsurf's `cube_size`; its CLI suggests 0.5–1.0).
    pub cube_size: f64,
    /// Kernel support of the density, in units of the particles' radius (splashsurf's
    /// compact support, twice its "smoothing length"; 4 by its documentation's example).
    pub support: f64,
    /// Iso-value of the density relative to the rest density (splashsurf's default 0.6).
    pub iso: f64,
    /// Laplacian smoothing passes on the volume's mesh (β = 0.5 each); 0 = none. Default 5:
    /// on a resting drop it brings the volume error from +0.18% to +0.02% at no measurable
    /// cost and takes off the sampling's bumps (docs/accuracy/meshing.md).
    pub smoothing: usize,
    /// Neighbourhood of a film particle for its triangulation, in units of `s`.
    pub film_reach: f64,
    /// Sides of a filament's tube.
    pub tube_sides: usize,
}

impl Default for MeshOptions {
    fn default() -> Self {
        Self {
            cube_size: 0.5,
            support: 4.0,
            iso: 0.6,
            smoothing: 5,
            film_reach: 2.5,
            tube_sides: 8,
        }
    }
}

/// Why a frame could not be meshed.
#[derive(Debug, Error)]
pub enum MeshError {
    /// The volume's reconstruction failed (splashsurf's message).
    #[error("surface reconstruction of the volume failed: {0}; try a larger --cube-size")]
    Volume(String),
    /// A setting is outside its range.
    #[error("{0}")]
    Setting(String),
}

/// The meshes of one frame's particles, per part.
#[derive(Debug, Clone, Default)]
pub struct FrameMeshes {
    /// The volume's surface.
    pub volume: TriMesh,
    /// The films.
    pub films: TriMesh,
    /// Filament tubes.
    pub filaments: TriMesh,
    /// Droplet spheres.
    pub droplets: TriMesh,
}

impl FrameMeshes {
    /// All parts in one mesh.
    pub fn joined(&self) -> TriMesh {
        let mut m = TriMesh::default();
        for part in [&self.volume, &self.films, &self.filaments, &self.droplets] {
            m.append(part);
        }
        m
    }
}

/// Mesh every codimension of `p`; `density` (kg/m³) and the particle `spacing` (m) come from
/// the run's scene.
///
/// # Errors
/// [`MeshError`] for settings out of range or a failed volume reconstruction.
pub fn mesh_frame(
    p: &Particles,
    density: f64,
    spacing: f64,
    opts: &MeshOptions,
) -> Result<FrameMeshes, MeshError> {
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(MeshError::Setting(format!(
                "{name} = {v} must be a positive number"
            )))
        }
    };
    positive("cube size", opts.cube_size)?;
    positive("support", opts.support)?;
    positive("iso", opts.iso)?;
    positive("film reach", opts.film_reach)?;
    positive("density", density)?;
    positive("spacing", spacing)?;
    if opts.tube_sides < 3 {
        return Err(MeshError::Setting(format!(
            "tube sides = {} must be at least 3",
            opts.tube_sides
        )));
    }
    Ok(FrameMeshes {
        volume: volume::volume_mesh(p, density, opts)?,
        films: film::film_mesh(p, opts.film_reach * spacing),
        filaments: tube::filament_tubes(p, 2.0 * spacing, opts.tube_sides),
        droplets: tube::droplet_spheres(p),
    })
}

/// The particles of a frame as `codim run` writes it in PLY (`x y z`, `codim`, `mass`,
/// `radius`, and where present `area`, `nx ny nz`, `thickness`), for meshing a finished run.
///
/// # Errors
/// A message naming a missing column or an invalid codimension.
pub fn particles_of_frame(cloud: &crate::io::ply::PointCloud) -> Result<Particles, String> {
    use crate::particles::{Codim, ParticleInit};
    let col = |name: &str| {
        cloud
            .scalars
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    };
    let need = |name: &str| col(name).ok_or_else(|| format!("the frame has no `{name}` column"));
    let (codim, mass, radius) = (need("codim")?, need("mass")?, need("radius")?);
    let zeros = vec![0.0; cloud.positions.len()];
    let opt = |name: &str| col(name).unwrap_or(&zeros);
    let (area, thickness) = (opt("area"), opt("thickness"));
    let (nx, ny, nz) = (opt("nx"), opt("ny"), opt("nz"));
    let mut p = Particles::with_capacity(cloud.positions.len());
    for (i, x) in cloud.positions.iter().enumerate() {
        let c = Codim::from_value(codim[i] as usize)
            .filter(|_| codim[i].fract() == 0.0)
            .ok_or_else(|| format!("point {i} has codim {}, not 0–3", codim[i]))?;
        let k = p.push(ParticleInit {
            m: mass[i],
            r: radius[i],
            ..ParticleInit::at(Vector3::from(*x), c)
        });
        p.area[k] = area[i];
        p.normal[k] = Vector3::new(nx[i], ny[i], nz[i]);
        p.thickness[k] = thickness[i];
    }
    Ok(p)
}
