//! Free-surface pressure projection on the MAC grid (paper Alg. 1 step 7 without the coupling),
//! with solid walls as fractional face openings (cut cells, in the style of Batty et al. 2007).
//!
//! Unknowns are `p̄ = Δt p / ρ` (m²/s) in fluid cells; air cells hold `p̄ = 0` (free surface).
//! With open fractions `θ_f ∈ [0, 1]` (1 = fully open, 0 = solid), the discrete divergence of a
//! cell is `div_c = Σ_a (θ u)_{c+a} − (θ u)_{c−a}` over `dx`, the system is
//! `Σ_f θ_f (p̄_c − p̄_n) / dx² = −div_c` (SPD: `θ` is shared by the two cells of a face), and the
//! update is `u_f ← u_f − (p̄_+ − p̄_−)/dx` on faces with `θ_f > 0`; faces with `θ_f = 0` take
//! the solid's velocity `u_s` (0 for solids at rest; a jet's pipe moves, see
//! [`Domain::set_solid_velocity`]), and a moving solid's closed part of a face adds its flux
//! `(1 − θ_f) u_s` to the divergence.
//!
//! Face fractions: `θ_f` is the part of the face's area outside the solid, from a solid
//! signed distance `φ` (> 0 outside) at the face's four corners ([`square_fraction_inside`],
//! exact for planar solids, as in Batty et al. 2007). A cell whose centre is inside the solid
//! but which is joined to fluid through an open face holds a pressure unknown (the liquid is
//! extrapolated into the solid); a cell with no open face is solid. Designed so the coupling of paper §7 can add
//! constraint faces and impulse unknowns as extra rows and columns of the same system.

use super::mac::MacGrid;
use crate::solver::{
    CsrMatrix, GridCell, GridCells, LinearSolver, LinearSolverExt, SolveError, SolveInfo,
};
use nalgebra::Vector3;
use std::sync::Arc;

/// A solid signed distance `φ(x)` (m), positive outside the solid.
pub type SolidPhi<'a> = &'a (dyn Fn(&Vector3<f64>) -> f64 + Sync);

/// The solids' velocity `u_s(x)` (m/s), for solids that move.
pub type SolidVelocity<'a> = &'a (dyn Fn(&Vector3<f64>) -> Vector3<f64> + Sync);

/// What a cell holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellLabel {
    /// Contains codim-0 particles: a pressure unknown.
    Fluid,
    /// Empty: `p = 0`.
    Air,
    /// Inside a solid.
    Solid,
}

/// Cell labels and face fractions for one projection.
#[derive(Debug, Clone)]
pub struct Domain {
    /// Label per cell, `i + nx (j + ny k)`. Not to be changed once the domain is used:
    /// [`Domain::faces_touching_fluid`] keeps what it derived from the labels.
    pub label: Vec<CellLabel>,
    /// Open fraction per face, per component (same layout as [`MacGrid::u`]); shared with
    /// the [`SolidGeometry`] it came from.
    pub theta: Arc<[Vec<f64>; 3]>,
    /// The solids' velocity component on each face (m/s, same layout), where a solid moves
    /// (a jet's pipe pushing its liquid out); `None`: every solid is at rest.
    pub solid_u: Option<[Vec<f64>; 3]>,
    /// The faces not fully open (`θ_f < 1`), per component.
    partial: Arc<[Vec<usize>; 3]>,
    /// [`Domain::faces_touching_fluid`], found at its first call.
    touching: std::sync::OnceLock<[Vec<usize>; 3]>,
}

/// What solids that do not move make of a grid: every face's open fraction `θ_f`, the cells
/// with no open face (solid whatever they hold), and the other cells whose centre lies inside
/// a solid (fluid only when an open face joins them to fluid). It depends on the grid and the
/// solids alone, so a backend computes it once ([`super::MacBackend`]) instead of evaluating
/// `φ` at every node and cell centre each step: on the 192³ water bell that was a quarter of
/// a step.
#[derive(Debug, Clone)]
pub struct SolidGeometry {
    dims: [usize; 3],
    dx: f64,
    origin: Vector3<f64>,
    with_solids: bool,
    theta: Arc<[Vec<f64>; 3]>,
    partial: Arc<[Vec<usize>; 3]>,
    closed: Vec<usize>,
    inside: Vec<usize>,
}

impl SolidGeometry {
    /// The fractions and solid cells of `grid` for `solid_phi` (m, > 0 outside solids;
    /// `None` = no solids: every inner face open). The outer boundary is a solid wall.
    pub fn new(grid: &MacGrid, solid_phi: Option<SolidPhi<'_>>) -> Self {
        let node_phi = solid_phi.map(|phi| phi_at_nodes(grid, phi));
        let theta = face_fractions(grid, node_phi.as_deref());
        let partial: [Vec<usize>; 3] =
            std::array::from_fn(|a| (0..theta[a].len()).filter(|&f| theta[a][f] < 1.0).collect());
        let (closed, inside) = match solid_phi {
            Some(phi) => solid_cells(grid, phi, &theta),
            None => (Vec::new(), Vec::new()),
        };
        Self {
            dims: grid.n,
            dx: grid.dx,
            origin: grid.origin,
            with_solids: solid_phi.is_some(),
            theta: Arc::new(theta),
            partial: Arc::new(partial),
            closed,
            inside,
        }
    }

    /// Was this computed for `grid` (its size, cell and origin), with solids (`with_solids`)
    /// or without?
    pub fn fits(&self, grid: &MacGrid, with_solids: bool) -> bool {
        self.dims == grid.n
            && self.dx == grid.dx
            && self.origin == grid.origin
            && self.with_solids == with_solids
    }
}

impl Domain {
    /// Label cells from particle positions (a cell with a particle is fluid, unless it is
    /// solid) and compute face fractions from `solid_phi` (m, > 0 outside solids; `None` = no
    /// solids). The outer boundary of the grid is a solid wall.
    pub fn new(
        grid: &MacGrid,
        particles: &[Vector3<f64>],
        solid_phi: Option<SolidPhi<'_>>,
    ) -> Self {
        Self::with_solids(grid, particles, &SolidGeometry::new(grid, solid_phi))
    }

    /// [`Domain::new`] with the solids' part already computed (`solids` must be of `grid`).
    pub fn with_solids(grid: &MacGrid, particles: &[Vector3<f64>], solids: &SolidGeometry) -> Self {
        let mut label = occupied_cells(grid, particles);
        relabel_solid_cells(grid, solids, &mut label);
        Self {
            label,
            theta: Arc::clone(&solids.theta),
            solid_u: None,
            partial: Arc::clone(&solids.partial),
            touching: std::sync::OnceLock::new(),
        }
    }

    /// Give the solids the velocity `v(x)` (m/s): every face not fully open (`θ_f < 1`) takes
    /// the component of `v` at its centre. A closed face then carries that velocity, and a
    /// partly open one adds its closed part's flux `(1 − θ_f) u_s` to the divergence.
    pub fn set_solid_velocity(&mut self, grid: &MacGrid, v: SolidVelocity<'_>) {
        let mut us = [
            vec![0.0; self.theta[0].len()],
            vec![0.0; self.theta[1].len()],
            vec![0.0; self.theta[2].len()],
        ];
        for (a, u) in us.iter_mut().enumerate() {
            for &f in &self.partial[a] {
                let q = grid.face_ijk(a, f);
                u[f] = v(&grid.face_position(a, q[0], q[1], q[2]))[a];
            }
        }
        self.solid_u = us.iter().any(|u| u.iter().any(|&c| c != 0.0)).then_some(us);
    }

    /// The solid's velocity component on face `f` of axis `a` (m/s; 0 for solids at rest).
    pub fn solid_velocity(&self, a: usize, f: usize) -> f64 {
        self.solid_u.as_ref().map_or(0.0, |u| u[a][f])
    }
}

/// Fluid where a particle is, air elsewhere.
fn occupied_cells(grid: &MacGrid, particles: &[Vector3<f64>]) -> Vec<CellLabel> {
    let n = grid.n;
    let mut label = vec![CellLabel::Air; n[0] * n[1] * n[2]];
    for x in particles {
        let s = (x - grid.origin) / grid.dx;
        if s.iter().all(|v| *v >= 0.0)
            && (s.x as usize) < n[0]
            && (s.y as usize) < n[1]
            && (s.z as usize) < n[2]
        {
            label[grid.cell_index(s.x as usize, s.y as usize, s.z as usize)] = CellLabel::Fluid;
        }
    }
    label
}

/// `φ` at the grid nodes, `i + (nx + 1)(j + (ny + 1) k)`: each face's fraction needs its four
/// corners.
fn phi_at_nodes(grid: &MacGrid, phi: SolidPhi<'_>) -> Vec<f64> {
    let n = grid.n;
    let nodes = [n[0] + 1, n[1] + 1, n[2] + 1];
    let mut v = vec![0.0; nodes.iter().product()];
    for k in 0..nodes[2] {
        for j in 0..nodes[1] {
            for i in 0..nodes[0] {
                let x = grid.origin + Vector3::new(i as f64, j as f64, k as f64) * grid.dx;
                v[i + nodes[0] * (j + nodes[1] * k)] = phi(&x);
            }
        }
    }
    v
}

/// Open fraction of every face: 0 on the grid's outer walls, `1 − (part inside a solid)` from
/// the node values `node_phi` (1 without solids).
fn face_fractions(grid: &MacGrid, node_phi: Option<&[f64]>) -> [Vec<f64>; 3] {
    let n = grid.n;
    let nodes = [n[0] + 1, n[1] + 1, n[2] + 1];
    let node = |q: [usize; 3]| q[0] + nodes[0] * (q[1] + nodes[1] * q[2]);
    let mut theta = [
        vec![0.0; grid.u[0].len()],
        vec![0.0; grid.u[1].len()],
        vec![0.0; grid.u[2].len()],
    ];
    for (a, th) in theta.iter_mut().enumerate() {
        let d = grid.face_dims(a);
        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..d[0] {
                    let idx = [i, j, k];
                    // Faces on the outer boundary are walls.
                    if idx[a] == 0 || idx[a] == n[a] {
                        continue;
                    }
                    let f = grid.face_index(a, i, j, k);
                    th[f] = match node_phi {
                        None => 1.0,
                        Some(v) => {
                            let corner = |ob: usize, oc: usize| {
                                let mut q = idx;
                                q[b] += ob;
                                q[c] += oc;
                                v[node(q)]
                            };
                            1.0 - square_fraction_inside([
                                corner(0, 0),
                                corner(1, 0),
                                corner(0, 1),
                                corner(1, 1),
                            ])
                        }
                    };
                }
            }
        }
    }
    theta
}

/// The cells with no open face, and the other cells whose centre is inside the solid
/// (`φ < 0`), for [`relabel_solid_cells`].
fn solid_cells(
    grid: &MacGrid,
    phi: SolidPhi<'_>,
    theta: &[Vec<f64>; 3],
) -> (Vec<usize>, Vec<usize>) {
    let n = grid.n;
    let (mut closed, mut inside) = (Vec::new(), Vec::new());
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let c = grid.cell_index(i, j, k);
                let shut = faces(grid, i, j, k)
                    .iter()
                    .all(|&(a, lo, hi)| theta[a][lo] == 0.0 && theta[a][hi] == 0.0);
                let x = grid.origin
                    + Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * grid.dx;
                if shut {
                    closed.push(c);
                } else if phi(&x) < 0.0 {
                    inside.push(c);
                }
            }
        }
    }
    (closed, inside)
}

/// A cell with no open face is solid. A cell whose centre is inside the solid is fluid if an
/// open face joins it to a fluid cell (Batty's extrapolation of the liquid into the solid: its
/// pressure is an unknown, so a particle-free cut cell under the fluid is not a hole), solid
/// otherwise. The joins are read from the labels before any cell changes.
fn relabel_solid_cells(grid: &MacGrid, solids: &SolidGeometry, label: &mut [CellLabel]) {
    let n = grid.n;
    let theta = &solids.theta;
    let changes: Vec<(usize, CellLabel)> = solids
        .inside
        .iter()
        .filter(|&&c| label[c] != CellLabel::Fluid)
        .map(|&c| {
            let idx = grid.cell_ijk(c);
            let joined = faces(grid, idx[0], idx[1], idx[2])
                .iter()
                .any(|&(a, lo, hi)| {
                    let side = |f: usize, up: bool| {
                        if theta[a][f] == 0.0 {
                            return false;
                        }
                        let mut q = idx;
                        if up {
                            q[a] += 1;
                        } else {
                            q[a] -= 1;
                        }
                        label[grid.cell_index(q[0], q[1], q[2])] == CellLabel::Fluid
                    };
                    (idx[a] > 0 && side(lo, false)) || (idx[a] + 1 < n[a] && side(hi, true))
                });
            (
                c,
                if joined {
                    CellLabel::Fluid
                } else {
                    CellLabel::Solid
                },
            )
        })
        .collect();
    for &c in &solids.closed {
        label[c] = CellLabel::Solid;
    }
    for (c, l) in changes {
        label[c] = l;
    }
}

/// Fraction of the unit square with corner values `φ = [φ00, φ10, φ01, φ11]` where `φ < 0`
/// (Batty et al. 2007): the square is cut into four triangles about its centre (`φ` there is
/// the corner mean), and each triangle's fraction is exact for a linear `φ`. So the result is
/// exact for a planar solid.
pub fn square_fraction_inside(phi: [f64; 4]) -> f64 {
    let centre = 0.25 * phi.iter().sum::<f64>();
    // Corners in cyclic order around the square.
    let ring = [phi[0], phi[1], phi[3], phi[2]];
    (0..4)
        .map(|e| triangle_fraction_inside(centre, ring[e], ring[(e + 1) % 4]))
        .sum::<f64>()
        / 4.0
}

/// Fraction of a triangle where the linear interpolant of vertex values `a, b, c` is negative.
fn triangle_fraction_inside(a: f64, b: f64, c: f64) -> f64 {
    let mut v = [a, b, c];
    v.sort_by(f64::total_cmp);
    let [p, q, r] = v;
    if r <= 0.0 {
        1.0
    } else if p >= 0.0 {
        0.0
    } else if q <= 0.0 {
        // Two (or three) negative: all but the corner at r.
        1.0 - r * r / ((r - p) * (r - q))
    } else {
        // One negative, at p.
        p * p / ((p - q) * (p - r))
    }
}

impl Domain {
    /// The faces next to a fluid cell (on either side), per component, ascending: what
    /// `grid.faces(a)` filtered by [`Domain::touches_fluid`] gives, found from the fluid cells
    /// alone (a 192³ grid holds 7M faces a component; a jet's liquid a few per cent of them).
    /// Found once per domain (15 ms for 259k fluid cells on a 192³ grid; a coupled step asks
    /// for it three or four times).
    pub fn faces_touching_fluid(&self, grid: &MacGrid) -> &[Vec<usize>; 3] {
        self.touching
            .get_or_init(|| self.find_faces_touching_fluid(grid))
    }

    fn find_faces_touching_fluid(&self, grid: &MacGrid) -> [Vec<usize>; 3] {
        let fluid: Vec<usize> = (0..self.label.len())
            .filter(|&c| self.label[c] == CellLabel::Fluid)
            .collect();
        std::array::from_fn(|a| {
            let d = grid.face_dims(a);
            let stride = [1, d[0], d[0] * d[1]][a];
            let mut bits = vec![0u64; grid.u[a].len().div_ceil(64)];
            for &c in &fluid {
                let q = grid.cell_ijk(c);
                let lo = grid.face_index(a, q[0], q[1], q[2]);
                for f in [lo, lo + stride] {
                    bits[f / 64] |= 1 << (f % 64);
                }
            }
            let mut out = Vec::new();
            for (w, &b) in bits.iter().enumerate() {
                let mut b = b;
                while b != 0 {
                    out.push(64 * w + b.trailing_zeros() as usize);
                    b &= b - 1;
                }
            }
            out
        })
    }

    /// Is either cell of face `idx` of component `a` a fluid cell?
    pub fn touches_fluid(&self, grid: &MacGrid, a: usize, idx: [usize; 3]) -> bool {
        let (lo, hi) = grid.face_cells(a, idx);
        [lo, hi]
            .iter()
            .any(|c| c.is_some_and(|c| self.label[c] == CellLabel::Fluid))
    }
}

/// Face indices around cell `(i, j, k)`: `(component, low face, high face)`.
pub(crate) fn faces(grid: &MacGrid, i: usize, j: usize, k: usize) -> [(usize, usize, usize); 3] {
    [
        (
            0,
            grid.face_index(0, i, j, k),
            grid.face_index(0, i + 1, j, k),
        ),
        (
            1,
            grid.face_index(1, i, j, k),
            grid.face_index(1, i, j + 1, k),
        ),
        (
            2,
            grid.face_index(2, i, j, k),
            grid.face_index(2, i, j, k + 1),
        ),
    ]
}

/// `div_c` (1/s) in every cell.
pub fn divergence(grid: &MacGrid, dom: &Domain) -> Vec<f64> {
    let n = grid.n;
    let mut div = vec![0.0; n[0] * n[1] * n[2]];
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                div[i + n[0] * (j + n[1] * k)] = cell_divergence(grid, dom, i, j, k);
            }
        }
    }
    div
}

/// `div_c` (1/s) of cell `(i, j, k)` alone ([`divergence`] of one cell: the systems need it
/// in their fluid cells only).
pub fn cell_divergence(grid: &MacGrid, dom: &Domain, i: usize, j: usize, k: usize) -> f64 {
    let mut s = 0.0;
    for (a, lo, hi) in faces(grid, i, j, k) {
        s += dom.theta[a][hi] * grid.u[a][hi] - dom.theta[a][lo] * grid.u[a][lo];
        if let Some(us) = dom.solid_u.as_ref() {
            s += (1.0 - dom.theta[a][hi]) * us[a][hi] - (1.0 - dom.theta[a][lo]) * us[a][lo];
        }
    }
    s / grid.dx
}

/// Unknown index per cell: the fluid cells numbered in storage order, `usize::MAX` elsewhere;
/// and their number.
pub fn number_fluid_cells(dom: &Domain) -> (Vec<usize>, usize) {
    let mut unknown = vec![usize::MAX; dom.label.len()];
    let mut count = 0;
    for (c, l) in dom.label.iter().enumerate() {
        if *l == CellLabel::Fluid {
            unknown[c] = count;
            count += 1;
        }
    }
    (unknown, count)
}

/// Solid faces (`θ = 0`) take the solid's velocity (0 for solids at rest).
pub fn zero_solid_faces(grid: &mut MacGrid, dom: &Domain) {
    for a in 0..3 {
        for (f, (u, &t)) in grid.u[a].iter_mut().zip(&dom.theta[a]).enumerate() {
            if t == 0.0 {
                *u = dom.solid_velocity(a, f);
            }
        }
    }
}

/// Project `grid.u` to be divergence-free in fluid cells, solving with `solver` (`cg-mic0`
/// is the default of scenes: the matrix is SPD).
///
/// # Errors
/// [`SolveError`] from the linear solve (for instance a closed container with no air, whose
/// pressure is defined only up to a constant, may fail to converge).
pub fn project(
    grid: &mut MacGrid,
    dom: &Domain,
    solver: &mut dyn LinearSolver,
) -> Result<SolveInfo, SolveError> {
    project_with_target(grid, dom, None, solver)
}

/// [`project`] towards a prescribed divergence: after the solve `div_c = target_c` (1/s) in
/// fluid cells instead of 0 (`None` = 0 everywhere). The volume correction uses it to let
/// over-full cells expand.
///
/// # Errors
/// As [`project`].
pub fn project_with_target(
    grid: &mut MacGrid,
    dom: &Domain,
    target: Option<&[f64]>,
    solver: &mut dyn LinearSolver,
) -> Result<SolveInfo, SolveError> {
    Ok(solve_and_apply(grid, dom, target, &SurfacePressure::default(), solver)?.0)
}

/// The projection's steps: number the fluid cells, close the solid faces, assemble against
/// `surface`, solve, apply. Returns the solve, the cells' unknowns and the pressure `p̄`.
fn solve_and_apply(
    grid: &mut MacGrid,
    dom: &Domain,
    target: Option<&[f64]>,
    surface: &SurfacePressure,
    solver: &mut dyn LinearSolver,
) -> Result<(SolveInfo, Vec<usize>, Vec<f64>), SolveError> {
    let (unknown, count) = number_fluid_cells(dom);
    zero_solid_faces(grid, dom);
    if count == 0 {
        return Ok((SolveInfo::default(), unknown, Vec::new()));
    }
    let (a, rhs) = pressure_system_with(grid, dom, target, &unknown, count, surface)?;
    if solver.uses_grid() {
        solver.set_grid(Some(Arc::new(grid_cells(grid, dom)?)));
    }
    let (p, info) = solver.solve(&a, &rhs)?;
    apply_pressure(grid, dom, &unknown, &p, surface);
    Ok((info, unknown, p))
}

/// The projection's unknowns as grid cells (fluid: unknown, air: Dirichlet `p̄ = 0`, solid and
/// the box beyond its walls: Neumann), for solvers that use the geometry (multigrid).
///
/// # Errors
/// [`SolveError::Grid`] for a grid of over 2³² cells.
pub fn grid_cells(grid: &MacGrid, dom: &Domain) -> Result<GridCells, SolveError> {
    let kind = dom
        .label
        .iter()
        .map(|l| match l {
            CellLabel::Fluid => GridCell::Unknown,
            CellLabel::Air => GridCell::Dirichlet,
            CellLabel::Solid => GridCell::Neumann,
        })
        .collect();
    GridCells::new(grid.n, kind, GridCell::Neumann)
}

/// The pressure matrix `Σ_f θ_f (p̄_c − p̄_n)/Δx²` (1/m², SPD) and right-hand side
/// `t_c − div_c` (1/s) over the fluid cells numbered by `unknown`.
pub fn pressure_system(
    grid: &MacGrid,
    dom: &Domain,
    target: Option<&[f64]>,
    unknown: &[usize],
    count: usize,
) -> Result<(CsrMatrix, Vec<f64>), SolveError> {
    pressure_system_with(
        grid,
        dom,
        target,
        unknown,
        count,
        &SurfacePressure::default(),
    )
}

/// A free surface that is not at rest at `p = 0`: the pressure the liquid meets at each air
/// cell next to it (a capillary pressure jump `σ κ`, Kang, Fedkiw & Liu 2000).
#[derive(Debug, Clone, Default)]
pub struct SurfacePressure {
    /// `p̄ = Δt p / ρ` (m²/s) per cell, read in air cells next to a fluid cell (empty: 0).
    pub air: Vec<f64>,
}

impl SurfacePressure {
    /// `p̄` of air cell `c` (0 when none is given).
    fn air(&self, c: usize) -> f64 {
        self.air.get(c).copied().unwrap_or(0.0)
    }
}

/// [`pressure_system`] with a free surface's pressure: an open face between the fluid cell `c`
/// and an air cell `n` moves `θ_f p̄_n / Δx²` to the right-hand side.
fn pressure_system_with(
    grid: &MacGrid,
    dom: &Domain,
    target: Option<&[f64]>,
    unknown: &[usize],
    count: usize,
    surface: &SurfacePressure,
) -> Result<(CsrMatrix, Vec<f64>), SolveError> {
    let n = grid.n;
    let inv_dx2 = 1.0 / (grid.dx * grid.dx);
    let mut trip = Vec::with_capacity(count * 7);
    let mut rhs = vec![0.0; count];
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let c = grid.cell_index(i, j, k);
                let row = unknown[c];
                if row == usize::MAX {
                    continue;
                }
                rhs[row] = target.map_or(0.0, |t| t[c]) - cell_divergence(grid, dom, i, j, k);
                let mut diag = 0.0;
                for (a, f, nb) in cell_neighbours(grid, [i, j, k]) {
                    let t = dom.theta[a][f];
                    if t == 0.0 {
                        continue;
                    }
                    match nb {
                        Some(nb) if unknown[nb] != usize::MAX => {
                            diag += t * inv_dx2;
                            trip.push((row, unknown[nb], -t * inv_dx2));
                        }
                        Some(nb) if dom.label[nb] == CellLabel::Air => {
                            diag += t * inv_dx2;
                            rhs[row] += t * inv_dx2 * surface.air(nb);
                        }
                        _ => diag += t * inv_dx2,
                    }
                }
                trip.push((row, row, diag));
            }
        }
    }
    Ok((CsrMatrix::from_triplets(count, count, &trip)?, rhs))
}

/// [`project_with_target`] against a free surface's pressure ([`SurfacePressure`]): air cells
/// next to the liquid hold `surface.air`. Returns the solve and
/// `p̄` (m²/s) per cell (0 outside fluid cells).
///
/// # Errors
/// As [`project`].
pub fn project_with_surface(
    grid: &mut MacGrid,
    dom: &Domain,
    target: Option<&[f64]>,
    surface: &SurfacePressure,
    solver: &mut dyn LinearSolver,
) -> Result<(SolveInfo, Vec<f64>), SolveError> {
    let (info, unknown, p) = solve_and_apply(grid, dom, target, surface, solver)?;
    let per_cell = unknown
        .iter()
        .map(|&u| if u == usize::MAX { 0.0 } else { p[u] })
        .collect();
    Ok((info, per_cell))
}

/// The six faces of cell `idx` with the cell across each (`None` beyond the grid), in the
/// order −x, +x, −y, +y, −z, +z: `(component, face, neighbour)`.
pub fn cell_neighbours(grid: &MacGrid, idx: [usize; 3]) -> [(usize, usize, Option<usize>); 6] {
    let n = grid.n;
    let [i, j, k] = idx;
    [
        (
            0,
            grid.face_index(0, i, j, k),
            i.checked_sub(1).map(|i| grid.cell_index(i, j, k)),
        ),
        (
            0,
            grid.face_index(0, i + 1, j, k),
            (i + 1 < n[0]).then(|| grid.cell_index(i + 1, j, k)),
        ),
        (
            1,
            grid.face_index(1, i, j, k),
            j.checked_sub(1).map(|j| grid.cell_index(i, j, k)),
        ),
        (
            1,
            grid.face_index(1, i, j + 1, k),
            (j + 1 < n[1]).then(|| grid.cell_index(i, j + 1, k)),
        ),
        (
            2,
            grid.face_index(2, i, j, k),
            k.checked_sub(1).map(|k| grid.cell_index(i, j, k)),
        ),
        (
            2,
            grid.face_index(2, i, j, k + 1),
            (k + 1 < n[2]).then(|| grid.cell_index(i, j, k + 1)),
        ),
    ]
}

/// `u_f −= (p̄_hi − p̄_lo)/Δx` on open faces next to a fluid cell (air cells hold
/// `surface.air`, 0 by default).
fn apply_pressure(
    grid: &mut MacGrid,
    dom: &Domain,
    unknown: &[usize],
    p: &[f64],
    surface: &SurfacePressure,
) {
    let pval = |c: Option<usize>| {
        c.map_or(0.0, |c| {
            if unknown[c] != usize::MAX {
                p[unknown[c]]
            } else if dom.label[c] == CellLabel::Air {
                surface.air(c)
            } else {
                0.0
            }
        })
    };
    for (a, touching) in dom.faces_touching_fluid(grid).iter().enumerate() {
        for &f in touching {
            if dom.theta[a][f] == 0.0 {
                continue;
            }
            let (lo, hi) = grid.face_cells(a, grid.face_ijk(a, f));
            grid.u[a][f] -= (pval(hi) - pval(lo)) / grid.dx;
        }
    }
}
