//! Geometric multigrid as a preconditioner of CG for a cell-centred Poisson problem on a
//! regular grid with air (Dirichlet) and solid (Neumann) cells: MGPCG, after McAdams, Sifakis
//! and Teran, "A parallel multigrid Poisson solver for fluids simulation on large grids"
//! (SCA 2010).
//!
//! The unknowns are the [`GridCell::Unknown`] cells of a [`GridCells`] layout, numbered in
//! storage order `i + nx (j + ny k)` (the free-surface projection's numbering). The matrix must
//! be a symmetric 7-point stencil over them (any cut-cell face fractions `θ_f`, any
//! Dirichlet contributions on the diagonal).
//!
//! One V-cycle, the preconditioner `z = M⁻¹ r`, works on dense per-level grids:
//!
//! - **Coarse cells.** A coarse cell covers 2×2×2 fine cells; it is an unknown if any child
//!   is, else Dirichlet (air) if any child is, else Neumann (solid). Unlike McAdams et al.,
//!   who rediscretise the coarse Laplacian on the coarse labels, the coarse operator is
//!   built from the fine one, `A_{2h} = ½ P_cᵀ A_h P_c` with `P_c` the piecewise-constant
//!   aggregation: a 7-point stencil again that keeps every face fraction and Dirichlet term of
//!   the fine matrix (summed over the four fine faces of each coarse face). The factor ½ makes
//!   it match `P_tᵀ A_h P_t` for the trilinear `P_t` on smooth errors (in 3-D the aggregated
//!   coupling is `4/h²` per coarse face, the trilinear one `8/(2h)² = 2/h²`).
//! - **Transfers.** Prolongation is cell-centred trilinear interpolation, weights
//!   `(¾, ¼)` per axis; a coarse neighbour that is air counts as 0 (Dirichlet), one that is
//!   solid or beyond the grid takes the value of the fine cell's own parent (Neumann: constant
//!   extrapolation). Restriction is its exact transpose, so the V-cycle is symmetric.
//! - **Smoothing.** Red–black Gauss–Seidel, `ν` sweeps red then black before the coarse
//!   correction and `ν` sweeps black then red after it (the adjoint order), so `M⁻¹` is
//!   symmetric positive definite and CG may use it.
//! - **Coarsest level.** A sparse Cholesky factor ([`DirectCholesky`]) once the level has at
//!   most [`MultigridOptions::coarsest_rows`] unknowns or no axis left to halve.
//!
//! Each level is parallel over its `z` slabs (colours of one sweep touch disjoint cells), so
//! the result does not depend on the thread count. Work per cycle is about `4ν + 4` stencil
//! passes over the fine level's rows of unknowns (rows with none are skipped).

use super::direct::DirectCholesky;
use super::krylov::cg;
use super::vector::SyncPtr;
use super::{CsrMatrix, LinearSolver, Params, Preconditioner, ReuseStats, SolveError, SolveInfo};
use rayon::prelude::*;
use std::sync::{Arc, Mutex};

/// What a cell of a [`GridCells`] layout holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GridCell {
    /// A row of the matrix.
    Unknown,
    /// A known value 0 (air at a free surface).
    Dirichlet,
    /// No flux across its faces (a solid).
    Neumann,
}

/// The regular grid whose cells carry a Poisson problem's unknowns: a solver that uses the
/// geometry ([`MgPcg`]) is told it through [`LinearSolver::set_grid`].
#[derive(Debug, Clone, PartialEq)]
pub struct GridCells {
    dims: [usize; 3],
    kind: Vec<GridCell>,
    outside: GridCell,
}

impl GridCells {
    /// Cells `kind[i + nx (j + ny k)]` of a grid of `dims` cells; beyond the grid lies
    /// `outside` (the projection's box walls are [`GridCell::Neumann`]).
    ///
    /// # Errors
    /// [`SolveError::Grid`] when `kind` does not have `nx ny nz` entries or `outside` is an
    /// unknown.
    pub fn new(
        dims: [usize; 3],
        kind: Vec<GridCell>,
        outside: GridCell,
    ) -> Result<Self, SolveError> {
        let cells = dims.iter().product::<usize>();
        if kind.len() != cells || dims.contains(&0) {
            return Err(SolveError::Grid(format!(
                "{} cell kinds for a {}×{}×{} grid",
                kind.len(),
                dims[0],
                dims[1],
                dims[2]
            )));
        }
        if outside == GridCell::Unknown || cells > u32::MAX as usize {
            return Err(SolveError::Grid(
                "beyond the grid must be Dirichlet or Neumann, and the grid under 2³² cells".into(),
            ));
        }
        Ok(Self {
            dims,
            kind,
            outside,
        })
    }

    /// Every cell an unknown, Dirichlet beyond the box (`codim gallery poisson`'s matrices).
    pub fn full_box(dims: [usize; 3]) -> Result<Self, SolveError> {
        let n = dims.iter().product();
        Self::new(dims, vec![GridCell::Unknown; n], GridCell::Dirichlet)
    }

    /// Cells per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Number of unknowns (rows).
    pub fn unknowns(&self) -> usize {
        self.kind
            .iter()
            .filter(|k| **k == GridCell::Unknown)
            .count()
    }
}

/// Settings of the V-cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MultigridOptions {
    /// Red–black Gauss–Seidel sweeps before and (in reverse order) after each coarse
    /// correction, `ν`. Default 2.
    pub sweeps: usize,
    /// A level with at most this many unknowns is solved by a sparse Cholesky factor. Default
    /// 512 (at 32³–48³ it was 1.0–1.6× faster than 2048; the size no longer matters from 64³).
    pub coarsest_rows: usize,
}

impl Default for MultigridOptions {
    fn default() -> Self {
        Self {
            sweeps: 2,
            coarsest_rows: 512,
        }
    }
}

/// An unknown whose stencil is not the level's uniform one (near a face, a solid or air).
const UNKNOWN: u8 = 0;
/// An unknown inside the liquid with the uniform stencil: six neighbours coupled by `−s`,
/// diagonal `6s` (most cells); the smoother reads no coefficient for it.
const REGULAR: u8 = 3;
const DIRICHLET: u8 = 1;
const NEUMANN: u8 = 2;

/// Is a cell of this kind a row of its level?
#[inline]
fn unknown(kind: u8) -> bool {
    kind == UNKNOWN || kind == REGULAR
}

fn kind_code(k: GridCell) -> u8 {
    match k {
        GridCell::Unknown => UNKNOWN,
        GridCell::Dirichlet => DIRICHLET,
        GridCell::Neumann => NEUMANN,
    }
}

/// One level: a 7-point symmetric stencil on a dense grid, `coef[c] = [1/a_cc, a_{c,c+x},
/// a_{c,c+y}, a_{c,c+z}]`, all 0 off the unknowns (and a coupling 0 where the neighbour is not
/// one; the inverse 0 where `a_cc ≤ 0`, a row the smoother then leaves alone). Stored in single precision: the V-cycle then preconditions a matrix within 1e-7 of
/// `A`, still symmetric, for half the memory traffic (the Krylov iteration stays in double).
struct Level {
    dims: [usize; 3],
    kind: Vec<u8>,
    coef: Vec<[f32; 4]>,
    /// Per `(j, k)` line, the range `[lo, hi)` of `i` holding unknowns (`lo = hi`: none).
    lines: Vec<(u32, u32)>,
    /// `(fine cell, parent, weight)`: the prolongation weight that a fine unknown's Neumann
    /// (or beyond-the-grid) coarse neighbours give to its parent, where it is not 0; empty on
    /// the coarsest level.
    fold: Vec<(u32, u32, f64)>,
    /// The uniform coupling `s` of [`REGULAR`] cells (1/m² on the finest level; doubled on
    /// each coarser one, as `½ P_cᵀ A P_c` gives).
    standard: f64,
}

/// Mark the unknowns whose stencil is the uniform one (`−s` to six neighbours, `6s` on the
/// diagonal, to 1e-6 relative) [`REGULAR`], and set their coefficients, and their neighbours'
/// couplings to them, to exactly those values, so the level's matrix stays symmetric.
fn regularise(dims: [usize; 3], kind: &mut [u8], coef: &mut [[f32; 4]], s: f64) {
    let [nx, ny, _] = dims;
    let strides = [1, nx, nx * ny];
    let near = |v: f32, want: f64| (wide(v) - want).abs() <= 1e-6 * want.abs();
    let inv6 = 1.0 / (6.0 * s);
    // One flag a cell (a byte, not an index list), decided before any coefficient is snapped.
    let regular: Vec<bool> = (0..kind.len())
        .into_par_iter()
        .map(|c| {
            let idx = [c % nx, (c / nx) % ny, c / (nx * ny)];
            unknown(kind[c])
                && (0..3).all(|a| idx[a] > 0 && idx[a] + 1 < dims[a])
                && near(coef[c][0], inv6)
                && (0..3).all(|a| near(coef[c][a + 1], -s) && near(coef[c - strides[a]][a + 1], -s))
        })
        .collect();
    for (c, _) in regular.iter().enumerate().filter(|(_, r)| **r) {
        kind[c] = REGULAR;
        coef[c] = [inv6 as f32, -s as f32, -s as f32, -s as f32];
        for a in 0..3 {
            coef[c - strides[a]][a + 1] = -s as f32;
        }
    }
}

/// `1/a` in single precision, 0 for `a ≤ 0`.
fn inverse(a: f64) -> f32 {
    if a > 0.0 {
        (1.0 / a) as f32
    } else {
        0.0
    }
}

/// A stencil entry in double precision.
#[inline]
fn wide(v: f32) -> f64 {
    f64::from(v)
}

impl Level {
    fn cells(&self) -> usize {
        self.dims.iter().product()
    }

    fn strides(&self) -> [usize; 3] {
        [1, self.dims[0], self.dims[0] * self.dims[1]]
    }

    fn is_unknown(&self, c: usize) -> bool {
        unknown(self.kind[c])
    }

    /// `(A x)_c − a_cc x_c` at an unknown `c = (i, j, k)`, reading `x` through `x(q)`.
    #[inline]
    fn off_times(&self, x: impl Fn(usize) -> f64, c: usize, idx: [usize; 3]) -> f64 {
        let s = self.strides();
        let here = &self.coef[c];
        let mut v = 0.0;
        for a in 0..3 {
            if idx[a] + 1 < self.dims[a] {
                v += wide(here[a + 1]) * x(c + s[a]);
            }
            if idx[a] > 0 {
                v += wide(self.coef[c - s[a]][a + 1]) * x(c - s[a]);
            }
        }
        v
    }

    /// [`Level::off_times`] with this cell's couplings `own` already loaded, and a fast path
    /// for a cell of an `inner` line (`0 < j < ny − 1`, `0 < k < nz − 1`) away from its ends.
    #[inline(always)]
    fn off_sum(
        &self,
        x: impl Fn(usize) -> f64,
        c: usize,
        idx: [usize; 3],
        inner: bool,
        own: [f32; 3],
    ) -> f64 {
        let [nx, ny, _] = self.dims;
        if inner && idx[0] > 0 && idx[0] + 1 < nx {
            let plane = nx * ny;
            wide(own[0]) * x(c + 1)
                + wide(self.coef[c - 1][1]) * x(c - 1)
                + wide(own[1]) * x(c + nx)
                + wide(self.coef[c - nx][2]) * x(c - nx)
                + wide(own[2]) * x(c + plane)
                + wide(self.coef[c - plane][3]) * x(c - plane)
        } else {
            self.off_times(x, c, idx)
        }
    }

    /// Is line `(j, k)` away from the level's faces in `y` and `z`?
    #[inline]
    fn inner_line(&self, j: usize, k: usize) -> bool {
        j > 0 && j + 1 < self.dims[1] && k > 0 && k + 1 < self.dims[2]
    }

    /// `1/(6s)` as [`REGULAR`] cells store it.
    fn coef_regular(&self) -> f32 {
        (1.0 / (6.0 * self.standard)) as f32
    }

    /// `a_cc` (0 off the unknowns).
    #[inline]
    fn diag(&self, c: usize) -> f64 {
        let inv = wide(self.coef[c][0]);
        if inv > 0.0 {
            1.0 / inv
        } else {
            0.0
        }
    }

    /// `(b − A x)_c` at cell `c = (i, j, k)` (0 off the unknowns).
    #[inline]
    fn residual_at(&self, b: &[f64], x: &[f64], c: usize, idx: [usize; 3]) -> f64 {
        if self.is_unknown(c) {
            b[c] - self.diag(c) * x[c] - self.off_times(|q| x[q], c, idx)
        } else {
            0.0
        }
    }

    /// Run `f([j, k], lo, hi, line, scratch)` over the lines with unknowns of every slab `k`,
    /// in parallel over slabs: `line` is `out`'s cells of that line, `scratch` a line of
    /// `n + 2` entries of the slab's own.
    fn for_each_line_padded<F>(&self, out: &mut [f64], n: usize, f: F)
    where
        F: Fn([usize; 2], usize, usize, &mut [f64], &mut [f64]) + Sync,
    {
        let [nx, ny, _] = self.dims;
        out.par_chunks_mut(nx * ny)
            .enumerate()
            .for_each(|(k, slab)| {
                let mut scratch = vec![0.0; n + 2];
                for j in 0..ny {
                    let (lo, hi) = self.lines[j + ny * k];
                    if lo < hi {
                        let line = &mut slab[nx * j..nx * (j + 1)];
                        f([j, k], lo as usize, hi as usize, line, &mut scratch);
                    }
                }
            });
    }

    /// Gauss–Seidel on the cells of colour `colour` (`(i + j + k) mod 2`) of plane `k`.
    ///
    /// # Safety
    /// `x` points at this level's vector; no other thread may write plane `k`'s cells of this
    /// colour or read them, nor write the other colour's cells of planes `k − 1 … k + 1`.
    unsafe fn update_plane(&self, b: &[f64], x: SyncPtr, k: usize, colour: usize) {
        let [nx, ny, _] = self.dims;
        let plane = nx * ny;
        let s = self.standard;
        let inv6 = wide(self.coef_regular());
        let read = |q: usize| unsafe { *x.ptr().add(q) };
        for j in 0..ny {
            let (lo, hi) = self.lines[j + ny * k];
            let (lo, hi) = (lo as usize, hi as usize);
            let start = nx * (j + ny * k);
            let first = lo + (colour + lo + j + k) % 2;
            let inner = self.inner_line(j, k);
            let kinds = &self.kind[start..start + nx];
            let bl = &b[start..start + nx];
            for i in (first..hi).step_by(2) {
                let c = start + i;
                let kind = kinds[i];
                if kind == REGULAR {
                    // SAFETY: a regular cell has all six neighbours inside the level.
                    unsafe {
                        let p = x.ptr().add(c);
                        let sum = *p.add(1)
                            + *p.sub(1)
                            + *p.add(nx)
                            + *p.sub(nx)
                            + *p.add(plane)
                            + *p.sub(plane);
                        *p = (bl[i] + s * sum) * inv6;
                    }
                    continue;
                }
                if kind != UNKNOWN {
                    continue;
                }
                let [inv, ox, oy, oz] = self.coef[c];
                if inv <= 0.0 {
                    continue;
                }
                // SAFETY: by the caller's contract (a 7-point stencil couples opposite colours).
                let rest = self.off_sum(read, c, [i, j, k], inner, [ox, oy, oz]);
                unsafe { *x.ptr().add(c) = (b[c] - rest) * wide(inv) };
            }
        }
    }

    /// One red–black Gauss–Seidel pair, colour `first` then the other, as one pass over the
    /// planes: each thread takes a run of planes and updates the second colour one plane
    /// behind the first, while the planes it needs are still in cache; the second colour of
    /// each run's end planes follows once every run is done. The arithmetic is that of two
    /// separate half-sweeps, so the result is the same for any number of threads.
    fn sweep_pair(&self, b: &[f64], x: &mut [f64], first: usize) {
        let nz = self.dims[2];
        let second = 1 - first;
        let xp = SyncPtr(x.as_mut_ptr());
        let runs = rayon::current_num_threads().min(nz / 4).max(1);
        if runs <= 1 {
            for colour in [first, second] {
                (0..nz).into_par_iter().for_each(|k| {
                    // SAFETY: one colour at a time, each plane by one thread.
                    unsafe { self.update_plane(b, xp, k, colour) }
                });
            }
            return;
        }
        let bounds: Vec<(usize, usize)> = (0..runs)
            .map(|r| (r * nz / runs, (r + 1) * nz / runs))
            .collect();
        bounds.par_iter().for_each(|&(s, e)| {
            for k in s..e {
                // SAFETY: plane k's first colour reads the second colour of k ± 1, which this
                // run updates only once plane k + 1's first colour is done (one plane behind)
                // and the other runs only inside their own interiors (not at s − 1 or e).
                unsafe { self.update_plane(b, xp, k, first) };
                if k >= s + 2 {
                    unsafe { self.update_plane(b, xp, k - 1, second) };
                }
            }
        });
        bounds
            .par_iter()
            .flat_map(|&(s, e)| [s, e - 1])
            .for_each(|k| {
                // SAFETY: every first-colour plane is done; second-colour planes read only
                // first-colour cells.
                unsafe { self.update_plane(b, xp, k, second) }
            });
    }
}

/// The cell-centred trilinear weights along one axis: fine index `i` has its parent `i / 2`
/// (weight ¾) and the neighbour on its side (¼), `None` when that lies beyond the level.
#[inline]
fn axis_weights(i: usize, coarse_n: usize) -> [(Option<usize>, f64); 2] {
    let p = i / 2;
    let other = if i.is_multiple_of(2) {
        p.checked_sub(1)
    } else {
        (p + 1 < coarse_n).then_some(p + 1)
    };
    [(Some(p), 0.75), (other, 0.25)]
}

/// The coarse neighbours of fine cell `idx` with their trilinear weights, `None` beyond the
/// coarse grid.
#[inline]
fn coarse_stencil(idx: [usize; 3], cd: [usize; 3]) -> [(Option<usize>, f64); 8] {
    let wx = axis_weights(idx[0], cd[0]);
    let wy = axis_weights(idx[1], cd[1]);
    let wz = axis_weights(idx[2], cd[2]);
    let mut out = [(None, 0.0); 8];
    let mut n = 0;
    for (z, wzv) in wz {
        for (y, wyv) in wy {
            for (x, wxv) in wx {
                let c = match (x, y, z) {
                    (Some(x), Some(y), Some(z)) => Some(x + cd[0] * (y + cd[1] * z)),
                    _ => None,
                };
                out[n] = (c, wxv * wyv * wzv);
                n += 1;
            }
        }
    }
    out
}

/// The coarse level of `fine`: kinds of the 2×2×2 aggregates and `A_{2h} = ½ P_cᵀ A_h P_c`;
/// also fills `fine.fold`.
fn coarsen(fine: &mut Level, outside: u8) -> Level {
    let fd = fine.dims;
    let cd = [fd[0].div_ceil(2), fd[1].div_ceil(2), fd[2].div_ceil(2)];
    let ncells = cd.iter().product::<usize>();
    let fs = fine.strides();
    let child_cells = |ci: [usize; 3]| {
        let mut v = [usize::MAX; 8];
        let mut n = 0;
        for dz in 0..2 {
            for dy in 0..2 {
                for dx in 0..2 {
                    let f = [2 * ci[0] + dx, 2 * ci[1] + dy, 2 * ci[2] + dz];
                    if f[0] < fd[0] && f[1] < fd[1] && f[2] < fd[2] {
                        v[n] = f[0] + fd[0] * (f[1] + fd[1] * f[2]);
                        n += 1;
                    }
                }
            }
        }
        v
    };
    let cells: Vec<(u8, [f32; 4])> = (0..ncells)
        .into_par_iter()
        .map(|c| {
            let ci = [c % cd[0], (c / cd[0]) % cd[1], c / (cd[0] * cd[1])];
            let mut kd = NEUMANN;
            let mut d = 0.0;
            for f in child_cells(ci).into_iter().filter(|&f| f != usize::MAX) {
                match fine.kind[f] {
                    UNKNOWN | REGULAR => kd = UNKNOWN,
                    DIRICHLET if kd == NEUMANN => kd = DIRICHLET,
                    _ => {}
                }
                d += fine.diag(f);
                // Couplings inside the aggregate count twice (both orders).
                let fi = [f % fd[0], (f / fd[0]) % fd[1], f / (fd[0] * fd[1])];
                for a in 0..3 {
                    if fi[a].is_multiple_of(2) && fi[a] + 1 < fd[a] {
                        d += 2.0 * wide(fine.coef[f][a + 1]);
                    }
                }
            }
            let mut o = [0.0; 3];
            for (a, oa) in o.iter_mut().enumerate() {
                if ci[a] + 1 >= cd[a] || 2 * ci[a] + 2 >= fd[a] {
                    continue;
                }
                // The four fine faces between this aggregate and its +a neighbour.
                let (b, bc) = ((a + 1) % 3, (a + 2) % 3);
                for db in 0..2 {
                    for dc in 0..2 {
                        let mut f = [0; 3];
                        f[a] = 2 * ci[a] + 1;
                        f[b] = 2 * ci[b] + db;
                        f[bc] = 2 * ci[bc] + dc;
                        if f[b] < fd[b] && f[bc] < fd[bc] {
                            *oa += wide(fine.coef[f[0] + f[1] * fs[1] + f[2] * fs[2]][a + 1]);
                        }
                    }
                }
            }
            if kd == UNKNOWN {
                let half = |v: f64| (0.5 * v) as f32;
                (kd, [inverse(0.5 * d), half(o[0]), half(o[1]), half(o[2])])
            } else {
                (kd, [0.0; 4])
            }
        })
        .collect();
    let (kind, coef): (Vec<u8>, Vec<[f32; 4]>) = cells.into_iter().unzip();
    let coarse_kind = &kind;
    let fold: Vec<(u32, u32, f64)> = (0..fine.cells())
        .into_par_iter()
        .filter_map(|f| {
            if !unknown(fine.kind[f]) {
                return None;
            }
            let fi = [f % fd[0], (f / fd[0]) % fd[1], f / (fd[0] * fd[1])];
            let w: f64 = coarse_stencil(fi, cd)
                .iter()
                .map(|&(c, w)| match c {
                    None if outside == NEUMANN => w,
                    Some(c) if coarse_kind[c] == NEUMANN => w,
                    _ => 0.0,
                })
                .sum();
            let parent = fi[0] / 2 + cd[0] * (fi[1] / 2 + cd[1] * (fi[2] / 2));
            (w > 0.0).then_some((f as u32, parent as u32, w))
        })
        .collect();
    fine.fold = fold;
    Level::new(cd, kind, coef, 2.0 * fine.standard)
}

impl Level {
    fn new(dims: [usize; 3], mut kind: Vec<u8>, mut coef: Vec<[f32; 4]>, standard: f64) -> Self {
        regularise(dims, &mut kind, &mut coef, standard);
        let [nx, ny, nz] = dims;
        let mut lines = vec![(0u32, 0u32); ny * nz];
        for (l, line) in lines.iter_mut().enumerate() {
            let row = &kind[l * nx..(l + 1) * nx];
            if let Some(lo) = row.iter().position(|&k| unknown(k)) {
                let hi = nx - row.iter().rev().position(|&k| unknown(k)).unwrap_or(0);
                *line = (lo as u32, hi as u32);
            }
        }
        Self {
            dims,
            kind,
            coef,
            lines,
            fold: Vec::new(),
            standard,
        }
    }

    fn unknowns(&self) -> usize {
        self.kind.iter().filter(|&&k| unknown(k)).count()
    }
}

/// The fine indices `2p − 1 … 2p + 2` (within `0..n`) that coarse index `p` gathers from,
/// with their weights ¼, ¾, ¾, ¼ (the transposed cell-centred linear interpolation).
#[inline]
fn gather_1d(p: usize, n: usize) -> impl Iterator<Item = (usize, f64)> {
    ((2 * p).saturating_sub(1)..(2 * p + 3).min(n))
        .map(move |t| (t, if t / 2 == p { 0.75 } else { 0.25 }))
}

/// One axis (`y` or `z`: the `x` pass is fused with the residual) of the transposed trilinear
/// interpolation: `out` (dims `d` with `d[axis]` halved, rounded up) gathers from the four
/// cells `2I − 1 … 2I + 2` of `inp` (dims `d`) along `axis`.
fn restrict_axis(inp: &[f64], d: [usize; 3], axis: usize, out: &mut [f64]) {
    debug_assert!(axis == 1 || axis == 2);
    let mut od = d;
    od[axis] = d[axis].div_ceil(2);
    let nx = d[0];
    out.par_chunks_mut(od[0] * od[1])
        .enumerate()
        .for_each(|(k, slab)| match axis {
            1 => {
                for p in 0..od[1] {
                    let dst = &mut slab[nx * p..][..nx];
                    dst.iter_mut().for_each(|v| *v = 0.0);
                    for (t, w) in gather_1d(p, d[1]) {
                        let src = &inp[nx * (t + d[1] * k)..][..nx];
                        dst.iter_mut().zip(src).for_each(|(v, s)| *v += w * s);
                    }
                }
            }
            _ => {
                slab.iter_mut().for_each(|v| *v = 0.0);
                let plane = d[0] * d[1];
                for (t, w) in gather_1d(k, d[2]) {
                    let src = &inp[plane * t..][..plane];
                    slab.iter_mut().zip(src).for_each(|(v, s)| *v += w * s);
                }
            }
        });
}

/// One axis (`y` or `z`: the `x` pass is fused with the update of the fine level) of the
/// trilinear interpolation: `out` (dims `d`) from `inp` (dims `d` with `d[axis]` halved,
/// rounded up), weights ¾ on the parent and ¼ on the neighbour beside it.
fn prolong_axis(inp: &[f64], d: [usize; 3], axis: usize, out: &mut [f64]) {
    debug_assert!(axis == 1 || axis == 2);
    let mut id = d;
    id[axis] = d[axis].div_ceil(2);
    let nx = d[0];
    out.par_chunks_mut(d[0] * d[1])
        .enumerate()
        .for_each(|(k, slab)| match axis {
            1 => {
                for j in 0..d[1] {
                    let dst = &mut slab[nx * j..][..nx];
                    dst.iter_mut().for_each(|v| *v = 0.0);
                    for (t, w) in axis_weights(j, id[1]) {
                        if let Some(t) = t {
                            let src = &inp[nx * (t + id[1] * k)..][..nx];
                            dst.iter_mut().zip(src).for_each(|(v, s)| *v += w * s);
                        }
                    }
                }
            }
            _ => {
                slab.iter_mut().for_each(|v| *v = 0.0);
                let plane = d[0] * d[1];
                for (t, w) in axis_weights(k, id[2]) {
                    if let Some(t) = t {
                        let src = &inp[plane * t..][..plane];
                        slab.iter_mut().zip(src).for_each(|(v, s)| *v += w * s);
                    }
                }
            }
        });
}

/// Scratch of the separable transfers: the two intermediate grids between a level and the
/// next coarser one.
struct TransferWork {
    a: Vec<f64>,
    b: Vec<f64>,
}

/// `x_f += (P x_c)_f` on the fine unknowns: the tensor trilinear interpolation (coarse
/// values off the unknowns are 0, so air counts as 0), plus the folded Neumann weights.
fn prolong_add(fine: &Level, coarse: &Level, xc: &[f64], xf: &mut [f64], t: &mut TransferWork) {
    let fd = fine.dims;
    let cd = coarse.dims;
    // z, then y: coarse → (cx, cy, fz) → (cx, fy, fz); the x pass adds into the fine lines.
    let d1 = [cd[0], cd[1], fd[2]];
    let d2 = [cd[0], fd[1], fd[2]];
    t.a.resize(d1.iter().product(), 0.0);
    prolong_axis(xc, d1, 2, &mut t.a);
    t.b.resize(d2.iter().product(), 0.0);
    prolong_axis(&t.a, d2, 1, &mut t.b);
    let (nx, ny, cx) = (fd[0], fd[1], cd[0]);
    let src_all = &t.b;
    fine.for_each_line_padded(xf, cx, |[j, k], lo, hi, line, sp| {
        let start = nx * (j + ny * k);
        sp[1..=cx].copy_from_slice(&src_all[cx * (j + ny * k)..][..cx]);
        // Coarse p is sp[p + 1]; fine 2p takes ¾ of p and ¼ of p − 1, fine 2p + 1 ¾ of p and
        // ¼ of p + 1 (0 beyond the grid).
        for i in lo..hi {
            if fine.is_unknown(start + i) {
                let p = i / 2;
                let other = if i.is_multiple_of(2) { p } else { p + 2 };
                line[i] += 0.75 * sp[p + 1] + 0.25 * sp[other];
            }
        }
    });
    for &(f, parent, w) in &fine.fold {
        xf[f as usize] += w * xc[parent as usize];
    }
}

/// `b_c = (Pᵀ (b_f − A x_f))_c` on the coarse unknowns (0 elsewhere), the exact transpose of
/// [`prolong_add`] applied to the fine residual, which is formed line by line and gathered
/// along `x` at once (it is never stored whole).
fn restrict_residual(
    fine: &Level,
    coarse: &Level,
    b: &[f64],
    x: &[f64],
    bc: &mut [f64],
    t: &mut TransferWork,
) {
    let fd = fine.dims;
    let cd = coarse.dims;
    let (nx, ny, cx) = (fd[0], fd[1], cd[0]);
    // x (fused with the residual), then y, then z: fine → (cx, fy, fz) → (cx, cy, fz) → coarse.
    let d1 = [cd[0], fd[1], fd[2]];
    let d2 = [cd[0], cd[1], fd[2]];
    t.a.resize(d1.iter().product(), 0.0);
    let plane = nx * ny;
    let s = fine.standard;
    let six_s = 1.0 / wide(fine.coef_regular());
    t.a.par_chunks_mut(cx * ny)
        .enumerate()
        .for_each(|(k, slab)| {
            // The residual of one line at r[1 ..= nx], zero-padded on both sides.
            let mut rp = vec![0.0; 2 * cx + 4];
            for j in 0..ny {
                let dst = &mut slab[cx * j..][..cx];
                let (lo, hi) = fine.lines[j + ny * k];
                let (lo, hi) = (lo as usize, hi as usize);
                if lo >= hi {
                    dst.iter_mut().for_each(|v| *v = 0.0);
                    continue;
                }
                let start = nx * (j + ny * k);
                let inner = fine.inner_line(j, k);
                rp.iter_mut().for_each(|v| *v = 0.0);
                let r = &mut rp[1..=nx];
                for i in lo..hi {
                    let c = start + i;
                    if fine.kind[c] == REGULAR {
                        let sum = x[c + 1]
                            + x[c - 1]
                            + x[c + nx]
                            + x[c - nx]
                            + x[c + plane]
                            + x[c - plane];
                        r[i] = b[c] - x[c] * six_s + s * sum;
                        continue;
                    }
                    let [inv, ox, oy, oz] = fine.coef[c];
                    if inv > 0.0 {
                        let rest = fine.off_sum(|q| x[q], c, [i, j, k], inner, [ox, oy, oz]);
                        r[i] = b[c] - x[c] / wide(inv) - rest;
                    }
                }
                // Fine 2p − 1 … 2p + 2 are rp[2p] … rp[2p + 3].
                for (p, v) in dst.iter_mut().enumerate() {
                    let q = &rp[2 * p..2 * p + 4];
                    *v = 0.25 * (q[0] + q[3]) + 0.75 * (q[1] + q[2]);
                }
            }
        });
    t.b.resize(d2.iter().product(), 0.0);
    restrict_axis(&t.a, d1, 1, &mut t.b);
    restrict_axis(&t.b, d2, 2, bc);
    for &(f, parent, w) in &fine.fold {
        let f = f as usize;
        let idx = [f % nx, (f / nx) % ny, f / (nx * ny)];
        bc[parent as usize] += w * fine.residual_at(b, x, f, idx);
    }
    bc.par_iter_mut()
        .zip(coarse.kind.par_iter())
        .for_each(|(v, k)| {
            if !unknown(*k) {
                *v = 0.0;
            }
        });
}

/// The relative diagonal shift of a singular coarsest level (see [`Coarsest::new`]). On a
/// closed box full of liquid at 32³–128³, CG needed 12–13 iterations at 1e-1, 8 at 1e-2, 7–8
/// at 1e-3 and at 1e-6 (`docs/performance/multigrid.md`): any small shift serves; a larger one
/// weakens the coarse correction.
const SINGULAR_SHIFT: f64 = 1e-3;

/// The coarsest level's exact solve.
struct Coarsest {
    /// Row of each unknown cell of the coarsest level.
    cells: Vec<usize>,
    factor: DirectCholesky,
}

impl Coarsest {
    fn new(level: &Level) -> Result<Self, SolveError> {
        let cells: Vec<usize> = (0..level.cells())
            .filter(|&c| level.is_unknown(c))
            .collect();
        let mut row = vec![usize::MAX; level.cells()];
        for (r, &c) in cells.iter().enumerate() {
            row[c] = r;
        }
        let s = level.strides();
        let mut trip = Vec::with_capacity(cells.len() * 7);
        for (r, &c) in cells.iter().enumerate() {
            // A row with no coupling and no Dirichlet term (an isolated, closed piece) keeps a
            // unit diagonal: its constant mode is left to CG.
            let d = level.diag(c);
            trip.push((r, r, if d > 0.0 { d } else { 1.0 }));
            for (a, &sa) in s.iter().enumerate() {
                let v = wide(level.coef[c][a + 1]);
                if v != 0.0 && c + sa < level.cells() && row[c + sa] != usize::MAX {
                    trip.push((r, row[c + sa], v));
                    trip.push((row[c + sa], r, v));
                }
            }
        }
        let mut a = CsrMatrix::from_triplets(cells.len(), cells.len(), &trip)?;
        let mut factor = DirectCholesky::default();
        if factor.setup(&a).is_err() {
            // Singular: a liquid region closed by solids with no air, whose pressure is
            // defined up to a constant. The coarsest level then solves the matrix shifted by
            // `SINGULAR_SHIFT` of its diagonal (still SPD, so the V-cycle is), and CG, whose
            // right-hand side is consistent, converges on the fine system.
            for r in 0..a.nrows() {
                let (lo, hi) = (a.indptr[r], a.indptr[r + 1]);
                if let Some(k) = (lo..hi).find(|&k| a.indices[k] as usize == r) {
                    a.values[k] *= 1.0 + SINGULAR_SHIFT;
                }
            }
            factor.setup(&a)?;
        }
        Ok(Self { cells, factor })
    }

    fn solve(&self, b: &[f64], x: &mut [f64], work: &mut Vec<f64>) {
        work.clear();
        work.extend(self.cells.iter().map(|&c| b[c]));
        self.factor.solve_in_place(work);
        for (&c, v) in self.cells.iter().zip(work.iter()) {
            x[c] = *v;
        }
    }
}

/// Per-level vectors of one V-cycle.
struct Work {
    x: Vec<Vec<f64>>,
    b: Vec<Vec<f64>>,
    coarse: Vec<f64>,
    transfer: TransferWork,
}

/// The V-cycle preconditioner of [`MgPcg`] (see the module docs).
pub struct Multigrid {
    levels: Vec<Level>,
    coarsest: Coarsest,
    /// Cell of each matrix row on the finest level.
    cell_of_row: Vec<u32>,
    sweeps: usize,
    work: Mutex<Work>,
}

impl Multigrid {
    /// Build the hierarchy for the matrix `a` over the unknowns of `cells`.
    ///
    /// # Errors
    /// [`SolveError::Grid`] when `a` is not a symmetric 7-point stencil over `cells`'
    /// unknowns (in storage order); as [`DirectCholesky`] for the coarsest level.
    pub fn new(
        a: &CsrMatrix,
        cells: &GridCells,
        options: &MultigridOptions,
    ) -> Result<Self, SolveError> {
        let (finest, cell_of_row) = finest_level(a, cells)?;
        let outside = kind_code(cells.outside);
        let mut levels = vec![finest];
        loop {
            let last = levels.last_mut().expect("one level at least");
            let small = last.unknowns() <= options.coarsest_rows.max(1);
            if small || last.dims.iter().all(|&n| n <= 2) {
                break;
            }
            let coarse = coarsen(last, outside);
            levels.push(coarse);
        }
        let coarsest = Coarsest::new(levels.last().expect("one level at least"))?;
        let work = Work {
            x: levels.iter().map(|l| vec![0.0; l.cells()]).collect(),
            b: levels.iter().map(|l| vec![0.0; l.cells()]).collect(),
            coarse: Vec::new(),
            transfer: TransferWork {
                a: Vec::new(),
                b: Vec::new(),
            },
        };
        Ok(Self {
            levels,
            coarsest,
            cell_of_row,
            sweeps: options.sweeps,
            work: Mutex::new(work),
        })
    }

    /// Number of levels, the finest included.
    pub fn depth(&self) -> usize {
        self.levels.len()
    }

    /// Unknowns per level, finest first.
    pub fn level_unknowns(&self) -> Vec<usize> {
        self.levels.iter().map(Level::unknowns).collect()
    }

    fn vcycle(&self, l: usize, w: &mut Work) {
        let level = &self.levels[l];
        let x = &mut w.x[l];
        x.par_iter_mut().for_each(|v| *v = 0.0);
        if l + 1 == self.levels.len() {
            self.coarsest.solve(&w.b[l], x, &mut w.coarse);
            return;
        }
        for _ in 0..self.sweeps {
            level.sweep_pair(&w.b[l], x, 0);
        }
        let coarse = &self.levels[l + 1];
        {
            let (bf, bc) = w.b.split_at_mut(l + 1);
            restrict_residual(level, coarse, &bf[l], &w.x[l], &mut bc[0], &mut w.transfer);
        }
        self.vcycle(l + 1, w);
        let (xf, xc) = w.x.split_at_mut(l + 1);
        prolong_add(level, coarse, &xc[0], &mut xf[l], &mut w.transfer);
        let x = &mut w.x[l];
        for _ in 0..self.sweeps {
            level.sweep_pair(&w.b[l], x, 1);
        }
    }
}

/// The finest level from `a`: its stencil coefficients per cell, checked to be 7-point and
/// symmetric over `cells`' unknowns, on the unknowns' bounding box ([`crop_to_unknowns`]).
fn finest_level(a: &CsrMatrix, cells: &GridCells) -> Result<(Level, Vec<u32>), SolveError> {
    let unknowns = cells.unknowns();
    if unknowns != a.nrows() || a.nrows() != a.ncols() {
        return Err(SolveError::Grid(format!(
            "the grid has {unknowns} unknown cells but the matrix is {}×{}",
            a.nrows(),
            a.ncols()
        )));
    }
    let (dims, kind, cell_of_row) = crop_to_unknowns(cells);
    let coef = stencils_of(a, dims, &cell_of_row)?;
    let standard = coef
        .iter()
        .flat_map(|c| c[1..].iter().map(|v| -wide(*v)))
        .fold(0.0, f64::max);
    Ok((Level::new(dims, kind, coef, standard), cell_of_row))
}

/// The unknowns' bounding box with a margin of two cells (so the coarse neighbours' kinds are
/// known), not the whole grid: a dam break's column fills a third of its box, and every dense
/// pass is over the box. Returns its dims, its cells' kinds and the box cell of each row.
fn crop_to_unknowns(cells: &GridCells) -> ([usize; 3], Vec<u8>, Vec<u32>) {
    let full = cells.dims;
    let idx_of = |c: usize| {
        [
            c % full[0],
            (c / full[0]) % full[1],
            c / (full[0] * full[1]),
        ]
    };
    let unknown_cells: Vec<usize> = (0..cells.kind.len())
        .filter(|&c| cells.kind[c] == GridCell::Unknown)
        .collect();
    let (mut lo, mut hi) = (full, [0; 3]);
    for &c in &unknown_cells {
        let q = idx_of(c);
        for ax in 0..3 {
            lo[ax] = lo[ax].min(q[ax]);
            hi[ax] = hi[ax].max(q[ax] + 1);
        }
    }
    if unknown_cells.is_empty() {
        (lo, hi) = ([0; 3], [1; 3]);
    }
    let lo = [0, 1, 2].map(|ax| lo[ax].saturating_sub(2));
    let hi = [0, 1, 2].map(|ax| (hi[ax] + 2).min(full[ax]));
    let dims = [0, 1, 2].map(|ax| hi[ax] - lo[ax]);
    let mut kind = vec![0u8; dims.iter().product()];
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let c = (lo[0] + i) + full[0] * ((lo[1] + j) + full[1] * (lo[2] + k));
                kind[i + dims[0] * (j + dims[1] * k)] = kind_code(cells.kind[c]);
            }
        }
    }
    let cell_of_row = unknown_cells
        .iter()
        .map(|&c| {
            let q = idx_of(c);
            ((q[0] - lo[0]) + dims[0] * ((q[1] - lo[1]) + dims[1] * (q[2] - lo[2]))) as u32
        })
        .collect();
    (dims, kind, cell_of_row)
}

/// Each cell's `[1/a_cc, a_{c,c+x}, a_{c,c+y}, a_{c,c+z}]` from the rows of `a`, whose row `r`
/// is the box cell `cell_of_row[r]`.
///
/// # Errors
/// [`SolveError::Grid`] when a row couples cells that are not grid neighbours or the matrix
/// is not symmetric (in values to 1e-6, or in structure).
fn stencils_of(
    a: &CsrMatrix,
    dims: [usize; 3],
    cell_of_row: &[u32],
) -> Result<Vec<[f32; 4]>, SolveError> {
    let strides = [1, dims[0], dims[0] * dims[1]];
    let mut coef = vec![[0.0f32; 4]; dims.iter().product()];
    let (mut upper, mut lower) = (0usize, 0usize);
    for (r, &c) in cell_of_row.iter().enumerate() {
        let c = c as usize;
        let (cols, vals) = a.row(r);
        for (&s, &v) in cols.iter().zip(vals) {
            let d = cell_of_row[s as usize] as usize;
            if d == c {
                coef[c][0] = inverse(v);
                continue;
            }
            let idx = [c % dims[0], (c / dims[0]) % dims[1], c / strides[2]];
            let axis = (0..3).find(|&ax| {
                (d == c + strides[ax] && idx[ax] + 1 < dims[ax])
                    || (c >= strides[ax] && d == c - strides[ax] && idx[ax] > 0)
            });
            match axis {
                Some(ax) if d > c => {
                    coef[c][ax + 1] = v as f32;
                    upper += 1;
                }
                Some(ax) => {
                    let mirror = wide(coef[d][ax + 1]);
                    lower += 1;
                    if (mirror - v).abs() > 1e-6 * (mirror.abs() + v.abs()) {
                        return Err(SolveError::Grid(format!(
                            "the matrix is not symmetric at rows {r} and {s} ({v:e} against {mirror:e})"
                        )));
                    }
                }
                None => {
                    return Err(SolveError::Grid(format!(
                        "row {r} couples cells {c} and {d}, which are not grid neighbours; \
                         multigrid needs a 7-point stencil (use cg-mic0 otherwise)"
                    )))
                }
            }
        }
    }
    if upper != lower {
        return Err(SolveError::Grid(format!(
            "the matrix is not structurally symmetric ({upper} couplings above the diagonal, \
             {lower} below); multigrid needs a symmetric 7-point stencil"
        )));
    }
    Ok(coef)
}

impl Preconditioner for Multigrid {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        let mut guard = self.work.lock().unwrap_or_else(|e| e.into_inner());
        let w = &mut *guard;
        let b = &mut w.b[0];
        for (&c, &v) in self.cell_of_row.iter().zip(r) {
            b[c as usize] = v;
        }
        self.vcycle(0, w);
        for (zi, &c) in z.iter_mut().zip(&self.cell_of_row) {
            *zi = w.x[0][c as usize];
        }
    }
    fn name(&self) -> &'static str {
        "mg"
    }
    fn refactor(&mut self, _a: &CsrMatrix) -> Result<bool, SolveError> {
        // The hierarchy follows the grid's cells, which change with the matrix: rebuild.
        Ok(false)
    }
}

/// CG preconditioned by a geometric multigrid V-cycle (`cg-mg`): for the free-surface
/// projection, whose unknowns are grid cells. It needs the grid ([`LinearSolver::set_grid`];
/// the projection gives it), and refuses a matrix without one.
pub struct MgPcg {
    /// Iteration parameters.
    pub params: Params,
    /// V-cycle settings.
    pub options: MultigridOptions,
    cells: Option<Arc<GridCells>>,
    precond: Option<Multigrid>,
    reuse: ReuseStats,
}

impl MgPcg {
    /// With the given parameters and V-cycle settings.
    pub fn new(params: Params, options: MultigridOptions) -> Self {
        Self {
            params,
            options,
            cells: None,
            precond: None,
            reuse: ReuseStats::default(),
        }
    }

    /// The hierarchy of the last set-up, if any.
    pub fn multigrid(&self) -> Option<&Multigrid> {
        self.precond.as_ref()
    }
}

impl Default for MgPcg {
    fn default() -> Self {
        Self::new(Params::default(), MultigridOptions::default())
    }
}

impl LinearSolver for MgPcg {
    fn name(&self) -> String {
        "cg-mg".into()
    }
    fn set_grid(&mut self, cells: Option<Arc<GridCells>>) {
        self.cells = cells;
    }
    fn uses_grid(&self) -> bool {
        true
    }
    fn setup(&mut self, a: &CsrMatrix) -> Result<(), SolveError> {
        let cells = self.cells.as_ref().ok_or_else(|| {
            SolveError::Grid(
                "cg-mg needs the grid of the unknowns (the projection gives it; `codim solve` \
                 takes --grid NX,NY,NZ); for a matrix without a grid use cg-mic0"
                    .into(),
            )
        })?;
        // Drop the old hierarchy before building the new one: the peak holds one, not two.
        self.precond = None;
        self.precond = Some(Multigrid::new(a, cells, &self.options)?);
        self.reuse.record(false);
        Ok(())
    }
    fn solve_prepared(
        &mut self,
        a: &CsrMatrix,
        b: &[f64],
        x: &mut [f64],
    ) -> Result<SolveInfo, SolveError> {
        super::check_dims(a, b, x)?;
        if self.precond.is_none() {
            self.setup(a)?;
        }
        let m = self.precond.as_ref().expect("set up above");
        cg(a, m, b, x, &self.params, "cg-mg")
    }
    fn reuse(&self) -> ReuseStats {
        self.reuse
    }
    fn fresh(&self) -> Box<dyn LinearSolver> {
        Box::new(Self::new(self.params, self.options))
    }
}
