//! The monolithic coupling of surface tension with incompressibility (paper §7,
//! eqs. 18–24; Wang et al. 2020): one linear system for the pressure, the codim-1/2 velocities and one impulse per
//! constraint face.
//!
//! Definitions (paper §7). A **fluid cell** holds a codim-0 particle ([`Domain`]). A
//! **constraint face** is an open face (`θ > 0`) next to a fluid cell whose control volume
//! (the `Δx` cube centred on it) holds a codim-1/2 particle. `J` interpolates particle velocity
//! components to faces with trilinear weights normalised per face (`Σ_p w̃_fp = 1`, so the
//! impulse a face takes from the grid is exactly what its particles receive: momentum is
//! conserved). The constraint (eq. 18) is `v_f = (J u)_f` on constraint faces.
//!
//! Unknowns, in this order: `u` (m/s, three per codim-1/2 particle, `3i + a`),
//! `μ_f = λ_f / M_f` (m/s) per constraint face, the impulse `λ_f` (kg·m/s) over the face mass
//! `M_f = ρ Δx³` (then an immersed skin's `ν`, below), and last `q = Δt p / ρ` (m²/s) per
//! fluid cell (as in [`crate::grid::projection`]). The pressure comes last so that ILU(0)
//! eliminates the particles and faces before it, as a Schur complement onto the pressure
//! would: on a dumped 64³ collision system BiCGSTAB-ILU(0) took 37 iterations in this order
//! against 66 with the pressure first (faces before the pressure is what matters: particles,
//! pressure, faces also took 66; faces first has zero pivots). The grid velocity after the solve is `v = v** − G q + μ` (with `μ` on
//! constraint faces only) and the particles' momentum is
//! `M u = M u** + Δt f̄ + L̄ u − Jᵀ M_f μ`. Rows, each in m/s (eq. 24 up to row scaling):
//! ```text
//! cell c:     Δx (A q)_c + Δx (D μ)_c                   = Δx (t_c − (D v**)_c)
//! particle p: ((L̄ − M) u)_p / m_p − (M_f / m_p)(Jᵀ μ)_p = −Δt f̄_p / m_p − u**_p
//! face f:     −(G q)_f + μ_f − (J u)_f                  = −v**_f
//! ```
//! with `A = −D G` the projection's matrix, `D` the θ-weighted divergence and `t` the volume
//! correction's divergence target. The system is not symmetric (the MLS `L` is not); the paper
//! solves it with BiCGSTAB and incomplete LU (`bicgstab-ilu0` here).
//!
//! The particle block is `I₃ ⊗ K` with `K = (L̄ − M)/m` row by row: `L̄` and the mass act on
//! each component alike. The system is assembled as a [`ReplicatedSystem`] that stores `K`
//! once; a Krylov solver with ILU(0) solves it in that form ([`crate::solver::ReplicatedIlu0`],
//! the assembled matrix's ILU(0) to rounding, so the same iterations), any other solver gets
//! the assembled matrix. On the dumped step-12 system of the 64³ droplet collision (87,876
//! unknowns, 5.76M non-zeros of which the particle block is 4.95M) the set-up took 0.21 s
//! against 0.59–0.73 s assembled and the 26 iterations 0.33–0.40 s against 0.60–0.72 s.

use super::ghost::ghost_fractions;
use super::immersed::Immersion;
use super::{Coupling, CouplingError, CouplingInput, CouplingReport, CouplingSolvers, SystemDump};
use crate::grid::projection::{cell_divergence, number_fluid_cells, zero_solid_faces, Domain};
use crate::grid::{FluidBackend, MacGrid, MacState, Weights8};
use crate::solver::split_rows;
use crate::solver::{CsrMatrix, LinearSolver, LinearSolverExt, ReplicatedSystem, SolveError};
use nalgebra::Vector3;
use rayon::prelude::*;
use std::path::Path;

/// `(row, column, value)` entries of a matrix being assembled.
type Triplets = Vec<(usize, usize, f64)>;

/// How a volume's skin particles enter the coupled system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SkinRows {
    /// The paper's rows: a skin particle has its own mass and velocity unknowns, tied to the
    /// grid by the constraint faces.
    #[default]
    Particle,
    /// Massless markers of the grid ([`super::immersed`]): `u = J̃ v`, forces spread to faces.
    Immersed,
}

/// The monolithic solve of paper eq. 24 (the paper's coupling). With no volume it solves the
/// codim-1/2 rows alone (the film-only form, paper §7), as [`super::FilmOnly`] does.
#[derive(Debug, Clone, Copy, Default)]
pub struct Monolithic;

impl Coupling for Monolithic {
    fn name(&self) -> &'static str {
        "monolithic"
    }
    fn solve(
        &mut self,
        input: CouplingInput<'_>,
        volume: Option<&mut dyn FluidBackend>,
        solvers: CouplingSolvers<'_>,
    ) -> Result<CouplingReport, CouplingError> {
        solve_with(self.name(), SkinRows::Particle, input, volume, solvers)
    }
}

/// Eq. 24 with the skin entering as `skin`, or the film-only rows without a volume; `name`
/// names the coupling in errors.
pub(super) fn solve_with(
    name: &'static str,
    skin: SkinRows,
    input: CouplingInput<'_>,
    volume: Option<&mut dyn FluidBackend>,
    solvers: CouplingSolvers<'_>,
) -> Result<CouplingReport, CouplingError> {
    match volume {
        None => Ok(super::film_only::solve(input, solvers.coupled)?),
        Some(v) => Ok(solve_coupled(
            super::mac_of(v, name)?,
            input,
            true,
            skin,
            solvers.coupled,
        )?),
    }
}

/// An assembled coupled system.
#[derive(Debug, Clone)]
pub struct CoupledSystem {
    /// The matrix (rows as in the module docs).
    pub matrix: CsrMatrix,
    /// Right-hand side.
    pub rhs: Vec<f64>,
    /// The solution found.
    pub solution: Vec<f64>,
    /// Fluid-cell unknowns (the last block).
    pub cells: usize,
    /// Velocity unknowns `3 n` (the first block).
    pub velocities: usize,
    /// Constraint faces (the second block).
    pub faces: usize,
    /// Faces an immersed skin reaches, `(component, flat face)` (the third block: `ν`, m/s).
    pub immersed: Vec<(usize, usize)>,
}

impl CoupledSystem {
    /// Where the velocity unknowns start.
    pub fn velocity_start(&self) -> usize {
        0
    }
    /// Where the constraint faces' unknowns start.
    pub fn face_start(&self) -> usize {
        self.velocities
    }
    /// Where the immersed faces' unknowns start.
    pub fn immersed_start(&self) -> usize {
        self.velocities + self.faces
    }
    /// Where the pressure unknowns start.
    pub fn pressure_start(&self) -> usize {
        self.velocities + self.faces + self.immersed.len()
    }

    /// Write `matrix.mtx`, `rhs.mtx`, `solution.mtx` and `layout.json` into `dir`; `solver`
    /// names the solver that answered.
    ///
    /// # Errors
    /// I/O errors.
    pub fn write(&self, dir: &Path, solver: &str) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        crate::io::mtx::write_matrix(&dir.join("matrix.mtx"), &self.matrix.to_sprs())?;
        crate::io::mtx::write_vector(&dir.join("rhs.mtx"), &self.rhs)?;
        crate::io::mtx::write_vector(&dir.join("solution.mtx"), &self.solution)?;
        let mut blocks = vec![
            serde_json::json!({"name": "codim-1/2 velocity (m/s), 3 per particle", "start": self.velocity_start(), "len": self.velocities}),
            serde_json::json!({"name": "constraint impulse mu = lambda / M_f (m/s), one per face", "start": self.face_start(), "len": self.faces}),
        ];
        if !self.immersed.is_empty() {
            blocks.push(serde_json::json!({"name": "immersed skin impulse nu (m/s), one per face the skin reaches", "start": self.immersed_start(), "len": self.immersed.len()}));
        }
        blocks.push(serde_json::json!({"name": "pressure q = dt p / rho (m^2/s), one per fluid cell", "start": self.pressure_start(), "len": self.cells}));
        let layout = serde_json::json!({
            "rows": self.rhs.len(),
            "blocks": blocks,
            "symmetric": false,
            "solved_with": solver,
        });
        crate::io::write_json(&dir.join("layout.json"), &layout)
    }
}

/// Where every unknown of the coupled system lives.
struct Layout {
    /// Unknown per cell (fluid cells; `usize::MAX` elsewhere) and their number.
    cell_unknown: Vec<usize>,
    nc: usize,
    /// Codim-1/2 particles (three velocity unknowns each).
    ns: usize,
    /// Unknown per face, per component (constraint faces; `usize::MAX` elsewhere).
    face_unknown: [Vec<usize>; 3],
    /// Constraint faces `(component, flat face)`, in unknown order.
    faces: Vec<(usize, usize)>,
    /// `J`: per constraint face, `(particle, weight)` normalised to sum 1.
    jrows: Vec<Vec<(usize, f64)>>,
    /// Ghost-fluid fraction per face (1 where there is no skin to place the surface at).
    ghost: [Vec<f64>; 3],
    /// The skin particles immersed in the grid and the faces they reach (unknowns `ν`).
    imm: Immersion,
}

impl Layout {
    /// Where `q`, `u` and `μ` start (module docs: `u`, `μ`, `ν`, then `q`).
    fn offsets(&self) -> (usize, usize, usize) {
        (
            3 * self.ns + self.faces.len() + self.imm.faces.len(),
            0,
            3 * self.ns,
        )
    }
    /// Push `scale (G q)_f` into row `r`: `(q_hi − q_lo) / (θ_f Δx)` over the fluid cells on
    /// either side of face `f` of component `a`.
    fn push_gradient(
        &self,
        grid: &MacGrid,
        r: usize,
        a: usize,
        f: usize,
        scale: f64,
        trip: &mut Triplets,
    ) {
        let (lo, hi) = grid.face_cells(a, grid.face_ijk(a, f));
        let g = scale / (self.ghost[a][f] * grid.dx);
        for (cell, sign) in [(hi, 1.0), (lo, -1.0)] {
            if let Some(k) = cell
                .map(|c| self.cell_unknown[c])
                .filter(|&k| k != usize::MAX)
            {
                trip.push((r, self.offsets().0 + k, sign * g));
            }
        }
    }
    /// Offset of the immersed faces' unknowns `ν`.
    fn no(&self) -> usize {
        3 * self.ns + self.faces.len()
    }
    fn len(&self) -> usize {
        self.no() + self.imm.faces.len() + self.nc
    }
}

/// Constraint faces: the face nearest each particle not `skip`ped (its control volume holds
/// it), per component, if open and next to a fluid cell. Returns the faces' unknowns, the
/// faces, and every particle's trilinear stencils (`None` for skipped ones).
#[allow(clippy::type_complexity)]
fn constraint_faces(
    grid: &MacGrid,
    dom: &Domain,
    x: &[Vector3<f64>],
    skip: impl Fn(usize) -> bool + Sync,
) -> (
    [Vec<usize>; 3],
    Vec<(usize, usize)>,
    Vec<[Option<Weights8>; 3]>,
) {
    let mut face_unknown: [Vec<usize>; 3] = [
        vec![usize::MAX; grid.u[0].len()],
        vec![usize::MAX; grid.u[1].len()],
        vec![usize::MAX; grid.u[2].len()],
    ];
    let mut faces: Vec<(usize, usize)> = Vec::new();
    // The stencils in parallel, the faces numbered after them in particle order.
    let stencils: Vec<[Option<Weights8>; 3]> = x
        .par_iter()
        .enumerate()
        .map(|(p, xp)| {
            if skip(p) {
                [None, None, None]
            } else {
                std::array::from_fn(|a| grid.weights(a, xp))
            }
        })
        .collect();
    for st in &stencils {
        for (a, s) in st.iter().enumerate() {
            let Some(s) = s else { continue };
            let best = (0..8).fold(0, |b, k| if s.w[k] > s.w[b] { k } else { b });
            let f = s.idx[best];
            if face_unknown[a][f] == usize::MAX
                && dom.theta[a][f] > 0.0
                && dom.touches_fluid(grid, a, grid.face_ijk(a, f))
            {
                face_unknown[a][f] = faces.len();
                faces.push((a, f));
            }
        }
    }
    (face_unknown, faces, stencils)
}

/// `J` (paper eq. 18): per constraint face, the particles whose trilinear stencil reaches it,
/// with weights normalised per face (`Σ_p w̃_fp = 1`).
fn interpolation_rows(
    stencils: &[[Option<Weights8>; 3]],
    face_unknown: &[Vec<usize>; 3],
    nf: usize,
) -> Vec<Vec<(usize, f64)>> {
    let mut jrows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); nf];
    for (p, st) in stencils.iter().enumerate() {
        for (a, s) in st.iter().enumerate() {
            let Some(s) = s else { continue };
            for k in 0..8 {
                let l = face_unknown[a][s.idx[k]];
                if l != usize::MAX && s.w[k] > 0.0 {
                    jrows[l].push((p, s.w[k]));
                }
            }
        }
    }
    for row in &mut jrows {
        let sum: f64 = row.iter().map(|e| e.1).sum();
        for e in row.iter_mut() {
            e.1 /= sum;
        }
    }
    jrows
}

/// Number every unknown: fluid cells, particles, constraint faces, `J`, ghost fractions.
fn layout(grid: &MacGrid, dom: &Domain, input: &CouplingInput<'_>, skin: SkinRows) -> Layout {
    let (cell_unknown, nc) = number_fluid_cells(dom);
    let imm = match (skin, input.volume_skin) {
        (SkinRows::Immersed, Some(s)) => Immersion::new(grid, dom, input.x, s),
        _ => Immersion::default(),
    };
    let (face_unknown, faces, stencils) =
        constraint_faces(grid, dom, input.x, |p| imm.is_immersed(p));
    let jrows = interpolation_rows(&stencils, &face_unknown, faces.len());
    let mut ghost: [Vec<f64>; 3] = [
        vec![1.0; grid.u[0].len()],
        vec![1.0; grid.u[1].len()],
        vec![1.0; grid.u[2].len()],
    ];
    if let Some(normals) = input.skin_normals.filter(|_| input.ghost_fluid) {
        ghost_fractions(grid, dom, input.x, normals, &mut ghost);
    }
    Layout {
        cell_unknown,
        nc,
        ns: input.surface.rows.len(),
        face_unknown,
        faces,
        jrows,
        ghost,
        imm,
    }
}

/// The cell `c` across face `idx` of component `a`, on the high (`up`) or low side.
fn across(grid: &MacGrid, idx: [usize; 3], a: usize, up: bool) -> Option<usize> {
    let nn = grid.n;
    if up {
        (idx[a] + 1 < nn[a]).then(|| {
            let mut q = idx;
            q[a] += 1;
            grid.cell_index(q[0], q[1], q[2])
        })
    } else {
        (idx[a] > 0).then(|| {
            let mut q = idx;
            q[a] -= 1;
            grid.cell_index(q[0], q[1], q[2])
        })
    }
}

/// Cell rows: `Δx (A q)_c + Δx (D μ)_c = Δx (t_c − (D v**)_c)`.
fn cell_rows(
    grid: &MacGrid,
    dom: &Domain,
    target: Option<&[f64]>,
    lay: &Layout,
    trip: &mut Triplets,
    rhs: &mut [f64],
) {
    let dx = grid.dx;
    let (qo, _, mo) = lay.offsets();
    let nn = grid.n;
    for kz in 0..nn[2] {
        for j in 0..nn[1] {
            for i in 0..nn[0] {
                let cell = grid.cell_index(i, j, kz);
                let row = lay.cell_unknown[cell];
                if row == usize::MAX {
                    continue;
                }
                rhs[qo + row] =
                    dx * (target.map_or(0.0, |t| t[cell]) - cell_divergence(grid, dom, i, j, kz));
                let idx = [i, j, kz];
                let mut diag = 0.0;
                for a in 0..3 {
                    for up in [false, true] {
                        let mut fi = idx;
                        if up {
                            fi[a] += 1;
                        }
                        let f = grid.face_index(a, fi[0], fi[1], fi[2]);
                        let t = dom.theta[a][f];
                        if t == 0.0 {
                            continue;
                        }
                        let gdx = lay.ghost[a][f] * dx;
                        diag += t / gdx;
                        if let Some(nb) = across(grid, idx, a, up) {
                            if lay.cell_unknown[nb] != usize::MAX {
                                trip.push((qo + row, qo + lay.cell_unknown[nb], -t / gdx));
                            }
                        }
                        let l = lay.face_unknown[a][f];
                        if l != usize::MAX {
                            trip.push((qo + row, mo + l, if up { t } else { -t }));
                        }
                        if let Some(l) = lay.imm.unknown(a, f) {
                            trip.push((qo + row, lay.no() + l, if up { t } else { -t }));
                        }
                    }
                }
                trip.push((qo + row, qo + row, diag));
            }
        }
    }
}

/// Particle rows: `((L̄ − M) u)_p / m_p − (M_f / m_p)(Jᵀ μ)_p = −Δt f̄_p / m_p − u**_p`; without
/// `forces` the `L̄` and `f̄` terms are left out (the split scheme's projection step). A fixed
/// particle keeps its velocity. The per-component block `K = (L̄ − M)/m` goes into `ktrip`
/// once per particle (`(p, q, K_pq)`), each row's entries in the other unknowns into `btrip`
/// (row `3p + a`, global column).
fn particle_rows(
    grid: &MacGrid,
    input: &CouplingInput<'_>,
    lay: &Layout,
    mf0: f64,
    forces: bool,
    btrip: &mut Triplets,
    rhs: &mut [f64],
) {
    let (_, uo, mo) = lay.offsets();
    let mut jt: Vec<Vec<(usize, f64)>> = vec![Vec::new(); lay.ns];
    for (l, row) in lay.jrows.iter().enumerate() {
        for &(p, w) in row {
            jt[p].push((l, w));
        }
    }
    let sys = input.surface;
    // One particle's three rows: their entries into `trip`, their right-hand sides into `out`.
    let rows_of = |p: usize, out: &mut [f64], trip: &mut Triplets| {
        if sys.fixed[p] {
            out.copy_from_slice(input.u[p].as_slice());
            return;
        }
        if lay.imm.is_immersed(p) {
            for (a, out) in out.iter_mut().enumerate() {
                *out = immersed_particle_row(grid, lay, 3 * p + a, trip);
            }
            return;
        }
        let m = sys.mass[p];
        for (a, out) in out.iter_mut().enumerate() {
            let r = uo + 3 * p + a;
            for &(l, w) in &jt[p] {
                let (fa, ff) = lay.faces[l];
                if fa == a {
                    trip.push((r, mo + l, -mf0 * lay.ghost[fa][ff] / m * w));
                }
            }
            let fbar = if forces { sys.fbar[p][a] } else { 0.0 };
            *out = -input.dt * fbar / m - input.u[p][a];
        }
    };
    // Chunks of particles in parallel, their entries joined in particle order (the serial
    // loop's order).
    const CHUNK: usize = 256;
    let parts: Vec<Triplets> = rhs[uo..uo + 3 * lay.ns]
        .par_chunks_mut(3 * CHUNK)
        .enumerate()
        .map(|(c, out)| {
            let mut trip = Triplets::new();
            for (k, out) in out.chunks_mut(3).enumerate() {
                rows_of(c * CHUNK + k, out, &mut trip);
            }
            trip
        })
        .collect();
    btrip.reserve(parts.iter().map(Vec::len).sum());
    for part in parts {
        btrip.extend(part);
    }
}

/// The particle block `K = (L̄ − M) / m` of the particle rows (one component's; the system is
/// `I₃ ⊗ K` there), built row by row from `L̄` in parallel: `−1 + L̄_pp / m_p` on the
/// diagonal, `L̄_pq / m_p` beside it; a fixed or immersed particle's row is the identity, and
/// without `forces` every row is `−1`.
///
/// Some rows of `K` hold their diagonal alone (a fixed or immersed particle's identity row;
/// a particle without off-diagonal `L̄` entries: one whose Laplacian row is not diffusive
/// gets an empty `L̄` row that step) while the rows around them keep `L̄` entries in their
/// column (measured on the 64³ collision at step 29: 72 such rows, 2,848 entries). Each such
/// entry gets an explicit zero at its transpose, so `K`'s pattern stays symmetric and its
/// ILU(0) sweeps run level-ordered on all threads (its two triangular sweeps share one
/// schedule only then; without, they ran serially). The zeros change no value: a
/// diagonal-only row has nothing to eliminate (its multipliers are 0 / u_kk = 0), so its
/// factor row is its diagonal, and the zeros only ever subtract zero.
fn particle_block(
    input: &CouplingInput<'_>,
    lay: &Layout,
    forces: bool,
) -> Result<CsrMatrix, SolveError> {
    let sys = input.surface;
    let identity = |p: usize| sys.fixed[p] || lay.imm.is_immersed(p);
    let diagonal_only: Vec<bool> = (0..lay.ns)
        .into_par_iter()
        .map(|p| {
            let (cols, _) = sys.lbar.row(p);
            identity(p) || !forces || cols.iter().all(|&q| q as usize == p)
        })
        .collect();
    // The transposed zeros: row q gets column p for each `L̄_pq` of a row p that has `L̄`.
    let mut zeros: Vec<Vec<u32>> = vec![Vec::new(); lay.ns];
    if forces && diagonal_only.iter().any(|&d| d) {
        for p in (0..lay.ns).filter(|&p| !identity(p)) {
            for &q in sys.lbar.row(p).0 {
                if diagonal_only[q as usize] && q as usize != p {
                    zeros[q as usize].push(p as u32);
                }
            }
        }
    }
    // A row's off-diagonal columns: `L̄`'s (over `m_p`), or a diagonal-only row's
    // transposed zeros; its diagonal `±1` plus `L̄_pp / m_p` where `L̄` acts and stores one.
    let off = |p: usize| -> (&[u32], Option<&[f64]>) {
        if diagonal_only[p] {
            (&zeros[p], None)
        } else {
            let (c, v) = sys.lbar.row(p);
            (c, Some(v))
        }
    };
    let diagonal = |p: usize| -> f64 {
        let d = if identity(p) { 1.0 } else { -1.0 };
        if !forces || identity(p) {
            return d;
        }
        let (c, v) = sys.lbar.row(p);
        c.binary_search(&(p as u32))
            .map_or(d, |k| d + v[k] / sys.mass[p])
    };
    // Lengths first, then every row written in place: no allocation per particle.
    let lens: Vec<usize> = (0..lay.ns)
        .into_par_iter()
        .map(|p| {
            let c = off(p).0;
            c.len() + usize::from(c.binary_search(&(p as u32)).is_err())
        })
        .collect();
    let mut indptr = Vec::with_capacity(lay.ns + 1);
    indptr.push(0);
    for n in &lens {
        indptr.push(indptr[indptr.len() - 1] + n);
    }
    let mut indices = vec![0u32; indptr[lay.ns]];
    let mut values = vec![0.0; indptr[lay.ns]];
    split_rows(&mut indices, &indptr)
        .into_par_iter()
        .zip(split_rows(&mut values, &indptr))
        .enumerate()
        .for_each(|(p, (c, v))| {
            let (cols, vals) = off(p);
            let m = sys.mass[p];
            let mut k = 0;
            let mut put = |q: u32, x: f64| {
                c[k] = q;
                v[k] = x;
                k += 1;
            };
            let mut placed = false;
            for (t, &q) in cols.iter().enumerate() {
                if q as usize == p {
                    continue;
                }
                if !placed && q as usize > p {
                    put(p as u32, diagonal(p));
                    placed = true;
                }
                put(q, vals.map_or(0.0, |x| x[t] / m));
            }
            if !placed {
                put(p as u32, diagonal(p));
            }
        });
    CsrMatrix::from_parts(lay.ns, lay.ns, indptr, indices, values)
}

/// Constraint rows: `−(G q)_f + μ_f − (J u)_f = −v**_f`.
fn constraint_rows(grid: &MacGrid, lay: &Layout, trip: &mut Triplets, rhs: &mut [f64]) {
    let (_, uo, mo) = lay.offsets();
    for (l, &(a, f)) in lay.faces.iter().enumerate() {
        let r = mo + l;
        lay.push_gradient(grid, r, a, f, -1.0, trip);
        trip.push((r, r, 1.0));
        if let Some(li) = lay.imm.unknown(a, f) {
            trip.push((r, lay.no() + li, 1.0));
        }
        for &(p, w) in &lay.jrows[l] {
            trip.push((r, uo + 3 * p + a, -w));
        }
        rhs[r] = -grid.u[a][f];
    }
}

/// An immersed particle's row `3 p + a` (written at row `uo + 3 p + a`):
/// `u_pa − Σ_f w̃_pf (−(G q)_f + μ_f + ν_f) = Σ_f w̃_pf v**_f`, its diagonal left to `K`;
/// returns the right-hand side.
fn immersed_particle_row(grid: &MacGrid, lay: &Layout, pa: usize, trip: &mut Triplets) -> f64 {
    let (_, uo, mo) = lay.offsets();
    let r = uo + pa;
    let mut rhs = 0.0;
    for &(l, w) in lay.imm.spread(pa / 3, pa % 3) {
        let (a, f) = lay.imm.faces[l];
        lay.push_gradient(grid, r, a, f, w, trip);
        let lc = lay.face_unknown[a][f];
        if lc != usize::MAX {
            trip.push((r, mo + lc, -w));
        }
        trip.push((r, lay.no() + l, -w));
        rhs += w * grid.u[a][f];
    }
    rhs
}

/// Immersed face rows: `ν_f − Σ_p w̃_pf (L̄ u)_p / M_f = Δt Σ_p w̃_pf f̄_p / M_f` with
/// `M_f = θ_f ρ Δx³`; without `forces`, `ν = 0`.
fn immersed_face_rows(
    input: &CouplingInput<'_>,
    lay: &Layout,
    mf0: f64,
    forces: bool,
    trip: &mut Triplets,
    rhs: &mut [f64],
) {
    let (_, uo, _) = lay.offsets();
    let no = lay.no();
    for l in 0..lay.imm.faces.len() {
        trip.push((no + l, no + l, 1.0));
    }
    if !forces {
        return;
    }
    let sys = input.surface;
    for p in (0..lay.ns).filter(|&p| lay.imm.is_immersed(p)) {
        let (cols, vals) = sys.lbar.row(p);
        for a in 0..3 {
            for &(l, w) in lay.imm.spread(p, a) {
                let (fa, ff) = lay.imm.faces[l];
                let mf = mf0 * lay.ghost[fa][ff];
                for (&q, &v) in cols.iter().zip(vals) {
                    trip.push((no + l, uo + 3 * q as usize + a, -w * v / mf));
                }
                rhs[no + l] += input.dt * w * sys.fbar[p][a] / mf;
            }
        }
    }
}

/// Assemble the rows of the module docs as a [`ReplicatedSystem`]: `K = (L̄ − M)/m` once per
/// particle, the particle rows' other entries, and the constraint, immersed-face and cell
/// rows; `rhs` is filled in.
fn assemble(
    grid: &MacGrid,
    dom: &Domain,
    target: Option<&[f64]>,
    lay: &Layout,
    input: &CouplingInput<'_>,
    forces: bool,
    rhs: &mut [f64],
) -> Result<ReplicatedSystem, SolveError> {
    let (n, n3) = (lay.len(), 3 * lay.ns);
    let mut btrip = Vec::with_capacity(8 * n3);
    let mut rtrip = Vec::with_capacity(7 * lay.nc + 16 * lay.faces.len());
    let mf0 = input.density * grid.dx * grid.dx * grid.dx;
    cell_rows(grid, dom, target, lay, &mut rtrip, rhs);
    particle_rows(grid, input, lay, mf0, forces, &mut btrip, rhs);
    constraint_rows(grid, lay, &mut rtrip, rhs);
    immersed_face_rows(input, lay, mf0, forces, &mut rtrip, rhs);
    for t in &mut btrip {
        t.1 -= n3;
    }
    for t in &mut rtrip {
        t.0 -= n3;
    }
    ReplicatedSystem::new(
        particle_block(input, lay, forces)?,
        CsrMatrix::from_triplets(n3, n - n3, &btrip)?,
        CsrMatrix::from_triplets(n - n3, n, &rtrip)?,
    )
}

/// Apply the solution: `grid.u` becomes `v = v** − G q + μ`, the particles `uⁿ⁺¹`; returns the
/// pressure `p = ρ q / Δt` (Pa) per cell (0 outside fluid cells).
fn apply_solution(
    grid: &mut MacGrid,
    dom: &Domain,
    lay: &Layout,
    sol: &[f64],
    input: &mut CouplingInput<'_>,
) -> Vec<f64> {
    let dx = grid.dx;
    let (qo, uo, mo) = lay.offsets();
    let qv = |cell: Option<usize>| {
        cell.and_then(|cc| {
            (lay.cell_unknown[cc] != usize::MAX).then(|| sol[qo + lay.cell_unknown[cc]])
        })
        .unwrap_or(0.0)
    };
    for (a, touching) in dom.faces_touching_fluid(grid).iter().enumerate() {
        for &f in touching {
            if dom.theta[a][f] == 0.0 {
                continue;
            }
            let (lo, hi) = grid.face_cells(a, grid.face_ijk(a, f));
            grid.u[a][f] -= (qv(hi) - qv(lo)) / (lay.ghost[a][f] * dx);
            let l = lay.face_unknown[a][f];
            if l != usize::MAX {
                grid.u[a][f] += sol[mo + l];
            }
            if let Some(l) = lay.imm.unknown(a, f) {
                grid.u[a][f] += sol[lay.no() + l];
            }
        }
    }
    for p in 0..lay.ns {
        input.u[p] = Vector3::new(sol[uo + 3 * p], sol[uo + 3 * p + 1], sol[uo + 3 * p + 2]);
    }
    lay.cell_unknown
        .iter()
        .map(|&k| {
            if k == usize::MAX {
                0.0
            } else {
                input.density * sol[qo + k] / input.dt
            }
        })
        .collect()
}

/// Assemble and solve the coupled system on `mac` and apply it: the grid velocity becomes
/// `v = v** − G q + μ` and `input.u` becomes `uⁿ⁺¹`. With `forces = false` the system carries
/// no `f̄` and `L̄` (the projection step of the split scheme); `skin` says how a volume's skin
/// enters.
///
/// # Errors
/// [`SolveError`] from the solve; then neither the particles nor the pressure part of the grid
/// are changed (solid faces are zeroed first, as in the plain projection).
pub fn solve_coupled(
    mac: MacState<'_>,
    mut input: CouplingInput<'_>,
    forces: bool,
    skin: SkinRows,
    solver: &mut dyn LinearSolver,
) -> Result<CouplingReport, SolveError> {
    let MacState {
        grid,
        domain: dom,
        target,
    } = mac;
    zero_solid_faces(grid, dom);
    let lay = layout(grid, dom, &input, skin);
    let n = lay.len();
    let mut rhs = vec![0.0; n];
    let sys = assemble(grid, dom, target, &lay, &input, forces, &mut rhs)?;
    let (_, uo, _) = lay.offsets();
    let mut sol = vec![0.0; n];
    for p in 0..lay.ns {
        for a in 0..3 {
            sol[uo + 3 * p + a] = input.u[p][a];
        }
    }
    let info = match solver.solve_replicated(&sys, &rhs, &mut sol) {
        Some(answer) => answer?,
        None => solver.solve_with_guess(&sys.to_csr()?, &rhs, &mut sol)?,
    };
    let pressure = apply_solution(grid, dom, &lay, &sol, &mut input);
    let system = if input.keep_system {
        Some(SystemDump::Coupled(CoupledSystem {
            matrix: sys.to_csr()?,
            rhs,
            solution: sol,
            cells: lay.nc,
            velocities: 3 * lay.ns,
            faces: lay.faces.len(),
            immersed: lay.imm.faces.clone(),
        }))
    } else {
        None
    };
    Ok(CouplingReport {
        solves: vec![info],
        constraint_faces: lay.faces.len(),
        pressure,
        system,
        immersed: lay.imm.immersed,
    })
}

/// The coupled solve of eq. 24 directly on a grid and its labels (for tests and studies):
/// `c.u` holds `u**` on entry and `uⁿ⁺¹` after; `target` is the divergence target per cell
/// (1/s, `None` = 0).
///
/// # Errors
/// As [`solve_coupled`].
pub fn solve_on_grid(
    grid: &mut MacGrid,
    domain: &Domain,
    target: Option<&[f64]>,
    input: CouplingInput<'_>,
    solver: &mut dyn LinearSolver,
) -> Result<CouplingReport, SolveError> {
    solve_coupled(
        MacState {
            grid,
            domain,
            target,
        },
        input,
        true,
        SkinRows::Particle,
        solver,
    )
}
