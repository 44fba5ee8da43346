//! Implicit grid viscosity in the full stress form, `ρ ∂u/∂t = ∇·(2μ D)`, `D = ½(∇u + ∇uᵀ)`,
//! discretised variationally on the MAC grid (Batty & Bridson 2008): the backward-Euler step
//! minimises
//! ```text
//! ½ Σ_f (u_f − u*_f)² + ν Δt [ Σ_cells V_c Σ_a (∂_a u_a)² + ½ Σ_edges V_e (∂_b u_a + ∂_a u_b)² ]
//! ```
//! over the open faces next to a fluid cell, so the three components are solved together
//! (one SPD system, `(I + ν Δt Dᵀ W D) u = u*`). The diagonal strain rates live at cell
//! centres (`V_c = 1` in a fluid cell, 0 elsewhere), the shear rates on the cell edges, where
//! `V_e` is the share of the edge's four cells that are fluid, solid or outside the grid (so a
//! free surface carries no shear stress and a wall carries all of it).
//!
//! Why it exists: the component-decoupled `(I − ν Δt ∇²)` of [`super::viscosity`] (the
//! paper's eq. 13 on the grid) equals this form only away from a free surface. A drop's
//! surface oscillation is an irrotational flow, `∇²u = 0`, whose whole viscous dissipation
//! comes from the traction-free surface (Lamb 1932, `τ = ρR²/((l − 1)(2l + 1)μ)`); the
//! decoupled form sees it only through its dropped air faces. Rigid motions have `D = 0`
//! exactly here (the differences are exact on linear fields), so a spinning or translating
//! blob is not slowed, which the decoupled form does at its surface.
//!
//! Boundary values: a closed face (`θ = 0`) is a no-slip 0; a face beyond the grid's outer
//! wall in a tangential direction is the mirror `−u` of the face inside (the wall half a cell
//! away), as in [`super::viscosity`]; an open face next to no fluid cell keeps its transferred
//! velocity as a known value.

use super::mac::MacGrid;
use super::projection::{CellLabel, Domain};
use crate::solver::{CsrMatrix, LinearSolver, LinearSolverExt, SolveError};

/// A face velocity in a strain term: an unknown, or a known value.
#[derive(Clone, Copy)]
enum Value {
    Unknown(usize),
    Known(f64),
}

/// The unknowns and the assembled normal equations.
struct System<'a> {
    grid: &'a MacGrid,
    dom: &'a Domain,
    /// Unknown per face, per component (`usize::MAX`: known).
    unknown: [Vec<usize>; 3],
    /// `(component, flat face)` of each unknown.
    faces: Vec<(usize, usize)>,
    trip: Vec<(usize, usize, f64)>,
    rhs: Vec<f64>,
}

impl<'a> System<'a> {
    fn new(grid: &'a MacGrid, dom: &'a Domain) -> Self {
        let mut unknown: [Vec<usize>; 3] =
            std::array::from_fn(|a| vec![usize::MAX; grid.u[a].len()]);
        let mut faces = Vec::new();
        let touching = dom.faces_touching_fluid(grid);
        for (a, un) in unknown.iter_mut().enumerate() {
            for &f in &touching[a] {
                if dom.theta[a][f] != 0.0 {
                    un[f] = faces.len();
                    faces.push((a, f));
                }
            }
        }
        let trip = (0..faces.len()).map(|k| (k, k, 1.0)).collect();
        let rhs = faces.iter().map(|&(a, f)| grid.u[a][f]).collect();
        Self {
            grid,
            dom,
            unknown,
            faces,
            trip,
            rhs,
        }
    }

    /// Face `idx` of component `a` as a signed value: mirrored with sign −1 across the grid's
    /// outer wall in a tangential direction; `None` beyond the grid along `a` itself.
    fn face(&self, a: usize, idx: [isize; 3]) -> Option<(Value, f64)> {
        let d = self.grid.face_dims(a);
        let mut q = [0usize; 3];
        let mut sign = 1.0;
        for b in 0..3 {
            let v = idx[b];
            if v < 0 || v as usize >= d[b] {
                if b == a {
                    return None;
                }
                sign = -sign;
                q[b] = if v < 0 { 0 } else { d[b] - 1 };
            } else {
                q[b] = v as usize;
            }
        }
        let f = self.grid.face_index(a, q[0], q[1], q[2]);
        let value = if self.unknown[a][f] != usize::MAX {
            Value::Unknown(self.unknown[a][f])
        } else if self.dom.theta[a][f] == 0.0 {
            Value::Known(self.dom.solid_velocity(a, f))
        } else {
            Value::Known(self.grid.u[a][f])
        };
        Some((value, sign))
    }

    /// Add the term `w (Σ c_i x_i)²` of the energy: rows of its unknowns get `2 w c_k c_l`,
    /// its known values move to the right-hand side.
    fn add(&mut self, w: f64, term: &[(Value, f64)]) {
        let known: f64 = term
            .iter()
            .map(|&(v, c)| match v {
                Value::Known(x) => c * x,
                Value::Unknown(_) => 0.0,
            })
            .sum();
        for &(vk, ck) in term {
            let Value::Unknown(k) = vk else { continue };
            for &(vl, cl) in term {
                if let Value::Unknown(l) = vl {
                    self.trip.push((k, l, 2.0 * w * ck * cl));
                }
            }
            self.rhs[k] -= 2.0 * w * ck * known;
        }
    }

    /// Is cell `(i, j, k)` fluid, solid or beyond the grid (it carries shear stress)?
    fn stressed(&self, c: [isize; 3]) -> (bool, bool) {
        let n = self.grid.n;
        if (0..3).any(|b| c[b] < 0 || c[b] as usize >= n[b]) {
            return (true, false);
        }
        let cell = self
            .grid
            .cell_index(c[0] as usize, c[1] as usize, c[2] as usize);
        match self.dom.label[cell] {
            CellLabel::Fluid => (true, true),
            CellLabel::Solid => (true, false),
            CellLabel::Air => (false, false),
        }
    }

    /// The diagonal strain rates `∂_a u_a` of every fluid cell, weight `ν Δt / Δx²`.
    fn cell_terms(&mut self, w: f64) {
        let n = self.grid.n;
        for k in 0..n[2] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    let cell = self.grid.cell_index(i, j, k);
                    if self.dom.label[cell] != CellLabel::Fluid {
                        continue;
                    }
                    let c = [i as isize, j as isize, k as isize];
                    for a in 0..3 {
                        let mut hi = c;
                        hi[a] += 1;
                        let (Some(lo), Some(up)) = (self.face(a, c), self.face(a, hi)) else {
                            continue;
                        };
                        self.add(w, &[(lo.0, -lo.1), (up.0, up.1)]);
                    }
                }
            }
        }
    }

    /// The shear rates `∂_b u_a + ∂_a u_b` on every edge along `c` with a fluid cell among its
    /// four, weight `ν Δt V_e / (2 Δx²)`.
    fn edge_terms(&mut self, w: f64, a: usize, b: usize) {
        let n = self.grid.n;
        let c = 3 - a - b;
        let mut e = [0isize; 3];
        for ic in 0..n[c] as isize {
            for ib in 0..=n[b] as isize {
                for ia in 0..=n[a] as isize {
                    e[a] = ia;
                    e[b] = ib;
                    e[c] = ic;
                    let (mut share, mut fluid) = (0.0, false);
                    for (da, db) in [(-1, -1), (-1, 0), (0, -1), (0, 0)] {
                        let mut cell = e;
                        cell[a] += da;
                        cell[b] += db;
                        let (s, f) = self.stressed(cell);
                        share += if s { 0.25 } else { 0.0 };
                        fluid |= f;
                    }
                    if !fluid {
                        continue;
                    }
                    let (mut ua_lo, mut ub_lo) = (e, e);
                    ua_lo[b] -= 1;
                    ub_lo[a] -= 1;
                    // Each face is off the grid only across a wall tangential to it (mirrored).
                    let (Some(p), Some(q), Some(r), Some(s)) = (
                        self.face(a, e),
                        self.face(a, ua_lo),
                        self.face(b, e),
                        self.face(b, ub_lo),
                    ) else {
                        continue;
                    };
                    let term = [(p.0, p.1), (q.0, -q.1), (r.0, r.1), (s.0, -s.1)];
                    self.add(0.5 * w * share, &term);
                }
            }
        }
    }
}

/// Apply implicit stress-form viscosity with kinematic viscosity `nu` (m²/s) over `dt` (s),
/// all three components in one SPD system solved by `solver`; returns its iterations.
///
/// # Errors
/// [`SolveError`] from the solve (the grid is then unchanged).
pub fn apply_stress_viscosity(
    grid: &mut MacGrid,
    dom: &Domain,
    nu: f64,
    dt: f64,
    solver: &mut dyn LinearSolver,
) -> Result<usize, SolveError> {
    let w = nu * dt / (grid.dx * grid.dx);
    let (faces, trip, rhs) = {
        let mut sys = System::new(grid, dom);
        if sys.faces.is_empty() {
            return Ok(0);
        }
        sys.cell_terms(w);
        for (a, b) in [(0, 1), (0, 2), (1, 2)] {
            sys.edge_terms(w, a, b);
        }
        (sys.faces, sys.trip, sys.rhs)
    };
    let m = CsrMatrix::from_triplets(faces.len(), faces.len(), &trip)?;
    let (x, info) = solver.solve(&m, &rhs)?;
    for (&(a, f), v) in faces.iter().zip(x) {
        grid.u[a][f] = v;
    }
    Ok(info.iterations)
}
