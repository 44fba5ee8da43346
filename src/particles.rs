//! Particle storage as a struct of arrays, with a codimension per particle (paper §3).
//!
//! Every particle carries position `x` (m), velocity `u` (m/s), mass `m` (kg), radius `r` (m),
//! control area `S` (m², codim 1 and 2 only; 0 elsewhere) and its codimension `C`.
//! Boundary (solid) particles are static and only enter MLS stencils as Dirichlet neighbours;
//! they are flagged by [`Particles::fixed`].

pub mod edit;

pub use edit::{EditError, EditReport, Insertion, Origin, Removal};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Codimension of a particle: the dimension of space (3) minus the dimension of the manifold
/// it samples (paper §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[repr(u8)]
pub enum Codim {
    /// Codim 0: a volume particle (transferred to the MAC grid).
    Volume = 0,
    /// Codim 1: a sheet (thin film, or the skin of a volume).
    Sheet = 1,
    /// Codim 2: a filament (or a sheet's rim).
    Filament = 2,
    /// Codim 3: an isolated, ballistic droplet.
    Droplet = 3,
}

impl Codim {
    /// The integer codimension `C`.
    pub fn value(self) -> usize {
        self as usize
    }

    /// Parse the integer codimension; `None` for anything outside 0..=3.
    pub fn from_value(c: usize) -> Option<Self> {
        match c {
            0 => Some(Codim::Volume),
            1 => Some(Codim::Sheet),
            2 => Some(Codim::Filament),
            3 => Some(Codim::Droplet),
            _ => None,
        }
    }
}

/// All particles of a simulation, stored as parallel arrays (struct of arrays).
///
/// Invariant: every array has the same length [`Particles::len`]. Use [`Particles::push`] to
/// add particles so the invariant holds.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Particles {
    /// Position `x`, m.
    pub x: Vec<Vector3<f64>>,
    /// Velocity `u`, m/s.
    pub u: Vec<Vector3<f64>>,
    /// Mass `m`, kg.
    pub m: Vec<f64>,
    /// Radius `r`, m.
    pub r: Vec<f64>,
    /// Control area `S`, m² (codim 1 and 2; 0 otherwise).
    pub area: Vec<f64>,
    /// Codimension `C`.
    pub codim: Vec<Codim>,
    /// Unit normal (codim 1) or tangent (codim 2); zero where undefined.
    pub normal: Vec<Vector3<f64>>,
    /// Film thickness, m (codim 1 films; 0 elsewhere).
    pub thickness: Vec<f64>,
    /// Static boundary particle (Dirichlet neighbour only).
    pub fixed: Vec<bool>,
}

/// Initial attributes of one particle for [`Particles::push`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParticleInit {
    /// Position, m.
    pub x: Vector3<f64>,
    /// Velocity, m/s.
    pub u: Vector3<f64>,
    /// Mass, kg.
    pub m: f64,
    /// Radius, m.
    pub r: f64,
    /// Codimension.
    pub codim: Codim,
}

impl ParticleInit {
    /// A particle at rest at `x` with unit mass, zero radius and codimension `codim`.
    pub fn at(x: Vector3<f64>, codim: Codim) -> Self {
        Self {
            x,
            u: Vector3::zeros(),
            m: 1.0,
            r: 0.0,
            codim,
        }
    }
}

impl Particles {
    /// No particles.
    pub fn new() -> Self {
        Self::default()
    }

    /// Particles at the given positions, all of one codimension, at rest, unit mass.
    pub fn from_positions(points: &[Vector3<f64>], codim: Codim) -> Self {
        let mut p = Self::with_capacity(points.len());
        for &x in points {
            p.push(ParticleInit::at(x, codim));
        }
        p
    }

    /// Empty storage with room for `n` particles.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            x: Vec::with_capacity(n),
            u: Vec::with_capacity(n),
            m: Vec::with_capacity(n),
            r: Vec::with_capacity(n),
            area: Vec::with_capacity(n),
            codim: Vec::with_capacity(n),
            normal: Vec::with_capacity(n),
            thickness: Vec::with_capacity(n),
            fixed: Vec::with_capacity(n),
        }
    }

    /// The particles `rows` (indices into `self`), in that order, as a new set.
    pub fn select(&self, rows: &[usize]) -> Self {
        Self {
            x: rows.iter().map(|&i| self.x[i]).collect(),
            u: rows.iter().map(|&i| self.u[i]).collect(),
            m: rows.iter().map(|&i| self.m[i]).collect(),
            r: rows.iter().map(|&i| self.r[i]).collect(),
            area: rows.iter().map(|&i| self.area[i]).collect(),
            codim: rows.iter().map(|&i| self.codim[i]).collect(),
            normal: rows.iter().map(|&i| self.normal[i]).collect(),
            thickness: rows.iter().map(|&i| self.thickness[i]).collect(),
            fixed: rows.iter().map(|&i| self.fixed[i]).collect(),
        }
    }

    /// Make `self` a copy of `other`, reusing `self`'s allocations (a snapshot kept every
    /// step costs no allocation once warm).
    pub fn copy_from(&mut self, other: &Particles) {
        self.x.clone_from(&other.x);
        self.u.clone_from(&other.u);
        self.m.clone_from(&other.m);
        self.r.clone_from(&other.r);
        self.area.clone_from(&other.area);
        self.codim.clone_from(&other.codim);
        self.normal.clone_from(&other.normal);
        self.thickness.clone_from(&other.thickness);
        self.fixed.clone_from(&other.fixed);
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Append one particle; returns its index.
    pub fn push(&mut self, p: ParticleInit) -> usize {
        self.x.push(p.x);
        self.u.push(p.u);
        self.m.push(p.m);
        self.r.push(p.r);
        self.area.push(0.0);
        self.codim.push(p.codim);
        self.normal.push(Vector3::zeros());
        self.thickness.push(0.0);
        self.fixed.push(false);
        self.x.len() - 1
    }

    /// Indices of the codim-1 and codim-2 particles (sheets and filaments: the particles the
    /// MLS surface forces act on), in storage order.
    pub fn surface_indices(&self) -> Vec<usize> {
        (0..self.len())
            .filter(|&i| matches!(self.codim[i], Codim::Sheet | Codim::Filament))
            .collect()
    }

    /// Is particle `i` a free-moving skin of a volume: codim 1 without film thickness, not
    /// fixed (the particles whose mass the grid's faces already hold)?
    pub fn is_volume_skin(&self, i: usize) -> bool {
        self.codim[i] == Codim::Sheet && self.thickness[i] == 0.0 && !self.fixed[i]
    }

    /// Is particle `i` a free film: codim 1 with a film thickness, not fixed (moving with its
    /// own velocity, not the skin of a volume)?
    pub fn is_free_film(&self, i: usize) -> bool {
        self.codim[i] == Codim::Sheet && self.thickness[i] > 0.0 && !self.fixed[i]
    }

    /// Indices of the particles of codimension `c`, in storage order.
    pub fn indices_of(&self, c: Codim) -> Vec<usize> {
        (0..self.len()).filter(|&i| self.codim[i] == c).collect()
    }

    /// Number of particles of each codimension 0..=3.
    pub fn count_by_codim(&self) -> [usize; 4] {
        let mut n = [0; 4];
        for c in &self.codim {
            n[c.value()] += 1;
        }
        n
    }

    /// Check the struct-of-arrays invariant (all arrays the same length).
    pub fn is_consistent(&self) -> bool {
        let n = self.x.len();
        [
            self.u.len(),
            self.m.len(),
            self.r.len(),
            self.area.len(),
            self.codim.len(),
            self.normal.len(),
            self.thickness.len(),
            self.fixed.len(),
        ]
        .iter()
        .all(|&l| l == n)
    }
}
