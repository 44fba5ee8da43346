//! Block systems whose leading block acts alike on the three components of a vector field,
//! stored and factored in that form.
//!
//! The coupled system of paper eq. 24 numbers the codim-1/2 velocities first, three per
//! particle (`3p + a`), then the rest `r` (constraint impulses, immersed faces, pressures).
//! Its particle block is `I₃ ⊗ K`: `L̄` and the mass act on each component alike, so every
//! entry of `K` is stored three times in the assembled matrix (on the 64³ droplet collision
//! the particle block is 86% of its 5.8M non-zeros). A Krylov iteration is bound by how many
//! bytes its products and sweeps read, so [`ReplicatedSystem`] keeps `K` once and applies it
//! to the three components in one pass:
//!
//! ```text
//!     ⎡ I₃ ⊗ K   B ⎤   B: particle rows × rest columns (the −(M_f/m) Jᵀ of eq. 24)
//! A = ⎣    C     R ⎦   C, R: the rest's rows (constraint, immersed-face and cell rows)
//! ```
//!
//! [`ReplicatedIlu0`] is the ILU(0) of the assembled `A` (Saad §10.3) computed block by
//! block. With the particles first, eliminating a particle row meets only particle rows of
//! its own component, so the factor is
//!
//! ```text
//!     ⎡ I₃ ⊗ L_K   0  ⎤       ⎡ I₃ ⊗ U_K  U_B ⎤
//! L = ⎣   L_C     L_R ⎦,  U = ⎣    0      U_R ⎦
//! ```
//!
//! with `L_K U_K` the ILU(0) of `K`; `U_B` in `B`'s pattern, `u_kj = b_kj − Σ_k' l_kk' u_k'j`;
//! `L_C` and the rest rows' updated entries `R'` from eliminating each rest row's particle
//! columns against `U_K` and `U_B`; and `L_R U_R` the ILU(0) of `R'`. It is the assembled
//! matrix's ILU(0) to rounding (the order of a few sums differs), so a Krylov method takes
//! the same iterations, each reading about half the bytes. Sweeps over `K`'s factor run
//! level-scheduled on all threads with the three components together
//! ([`super::trisolve`]); results do not depend on the thread count.

use super::csr::CsrMatrix;
use super::precond::{Ilu0, IluParts};
use super::scalar::Scalar;
use super::{LinearOperator, Preconditioner, SolveError};
use rayon::prelude::*;
use std::sync::Mutex;

/// Particles per parallel chunk of the products.
const CHUNK: usize = 512;

/// A square system `[I₃ ⊗ K, B; C, R]` over `3 n_s + n_r` unknowns (module docs): `K` is
/// `n_s × n_s`, `b` holds the particle rows' entries in the rest's columns (`3 n_s × n_r`,
/// column `j` is unknown `3 n_s + j`), `rest` the rest's rows over all columns
/// (`n_r × (3 n_s + n_r)`).
#[derive(Debug, Clone)]
pub struct ReplicatedSystem {
    k: CsrMatrix,
    b: CsrMatrix,
    rest: CsrMatrix,
}

impl ReplicatedSystem {
    /// From its blocks.
    ///
    /// # Errors
    /// [`SolveError::Dimension`] when the blocks' shapes do not fit together.
    pub fn new(k: CsrMatrix, b: CsrMatrix, rest: CsrMatrix) -> Result<Self, SolveError> {
        let ns = k.nrows();
        let nr = rest.nrows();
        if k.ncols() != ns || b.nrows() != 3 * ns || b.ncols() != nr || rest.ncols() != 3 * ns + nr
        {
            return Err(SolveError::Dimension {
                rows: 3 * ns + nr,
                cols: rest.ncols(),
                rhs: b.nrows(),
                x: b.ncols(),
            });
        }
        Ok(Self { k, b, rest })
    }

    /// Split an assembled matrix whose first `3 ns` rows and columns are the block `I₃ ⊗ K`
    /// (as a coupled system dumped by `codim run --dump-system` is, its `layout.json` naming
    /// the velocity block).
    ///
    /// # Errors
    /// [`SolveError::NotReplicated`] naming the first row where the particle block is not
    /// `I₃ ⊗ K` (a component coupled to another, or the components' rows differing);
    /// [`SolveError::Dimension`] if `3 ns` exceeds the matrix.
    pub fn from_csr(a: &CsrMatrix, ns: usize) -> Result<Self, SolveError> {
        let (n, n3) = (a.nrows(), 3 * ns);
        if n3 > n || a.ncols() != n {
            return Err(SolveError::Dimension {
                rows: n,
                cols: a.ncols(),
                rhs: n3,
                x: 0,
            });
        }
        let split = |i: usize| {
            let (c, v) = a.row(i);
            let np = c.partition_point(|&j| (j as usize) < n3);
            (&c[..np], &v[..np], &c[np..], &v[np..])
        };
        let (mut kp, mut ki, mut kv) = (vec![0], Vec::new(), Vec::new());
        let (mut bp, mut bi, mut bv) = (vec![0], Vec::new(), Vec::new());
        for p in 0..ns {
            let (c0, v0, _, _) = split(3 * p);
            for a in 0..3 {
                let (c, v, rc, rv) = split(3 * p + a);
                let same = c.len() == c0.len()
                    && c.iter().zip(c0).all(|(&j, &j0)| j == j0 + a as u32)
                    && v == v0
                    && c0.iter().all(|&j| j % 3 == 0);
                if !same {
                    return Err(SolveError::NotReplicated { row: 3 * p + a });
                }
                bi.extend(rc.iter().map(|&j| j - n3 as u32));
                bv.extend_from_slice(rv);
                bp.push(bi.len());
            }
            ki.extend(c0.iter().map(|&j| j / 3));
            kv.extend_from_slice(v0);
            kp.push(ki.len());
        }
        let rest = CsrMatrix::from_parts(
            n - n3,
            n,
            a.indptr[n3..].iter().map(|&q| q - a.indptr[n3]).collect(),
            a.indices[a.indptr[n3]..].to_vec(),
            a.values[a.indptr[n3]..].to_vec(),
        )?;
        Self::new(
            CsrMatrix::from_parts(ns, ns, kp, ki, kv)?,
            CsrMatrix::from_parts(n3, n - n3, bp, bi, bv)?,
            rest,
        )
    }

    /// Particles `n_s` (the velocity unknowns are `3 n_s`).
    pub fn particles(&self) -> usize {
        self.k.nrows()
    }

    /// The per-component particle block `K`.
    pub fn k(&self) -> &CsrMatrix {
        &self.k
    }

    /// Non-zeros of the assembled matrix.
    pub fn assembled_nnz(&self) -> usize {
        3 * self.k.nnz() + self.b.nnz() + self.rest.nnz()
    }

    /// Non-zeros stored here.
    pub fn stored_nnz(&self) -> usize {
        self.k.nnz() + self.b.nnz() + self.rest.nnz()
    }

    /// The assembled matrix (for a solver without a replicated form, a fallback or a dump).
    ///
    /// # Errors
    /// As [`CsrMatrix::from_parts`].
    pub fn to_csr(&self) -> Result<CsrMatrix, SolveError> {
        let ns = self.particles();
        let n3 = 3 * ns;
        let n = self.dim();
        let mut indptr = Vec::with_capacity(n + 1);
        let mut indices = Vec::with_capacity(self.assembled_nnz());
        let mut values = Vec::with_capacity(self.assembled_nnz());
        indptr.push(0);
        for p in 0..ns {
            let (kc, kv) = self.k.row(p);
            for a in 0..3 {
                for (&q, &v) in kc.iter().zip(kv) {
                    indices.push(3 * q + a as u32);
                    values.push(v);
                }
                let (bc, bv) = self.b.row(3 * p + a);
                for (&j, &v) in bc.iter().zip(bv) {
                    indices.push(n3 as u32 + j);
                    values.push(v);
                }
                indptr.push(indices.len());
            }
        }
        for i in 0..self.rest.nrows() {
            let (c, v) = self.rest.row(i);
            indices.extend_from_slice(c);
            values.extend_from_slice(v);
            indptr.push(indices.len());
        }
        CsrMatrix::from_parts(n, n, indptr, indices, values)
    }
}

impl LinearOperator for ReplicatedSystem {
    fn dim(&self) -> usize {
        3 * self.k.nrows() + self.rest.nrows()
    }

    /// `y = A x`; every row sums in the assembled matrix's column order, so the product is
    /// bit-identical to the assembled one's.
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        assert_eq!(
            x.len(),
            self.dim(),
            "replicated spmv: x has the wrong length"
        );
        assert_eq!(
            y.len(),
            self.dim(),
            "replicated spmv: y has the wrong length"
        );
        let n3 = 3 * self.particles();
        let (yu, yr) = y.split_at_mut(n3);
        let (k, b) = (&self.k, &self.b);
        yu.par_chunks_mut(3 * CHUNK)
            .enumerate()
            .for_each(|(c, yc)| {
                for (o, p) in (c * CHUNK..c * CHUNK + yc.len() / 3).enumerate() {
                    let mut acc = [0.0; 3];
                    let (kc, kv) = k.row(p);
                    for (&q, &v) in kc.iter().zip(kv) {
                        let q = 3 * q as usize;
                        acc[0] += v * x[q];
                        acc[1] += v * x[q + 1];
                        acc[2] += v * x[q + 2];
                    }
                    for (a, acc) in acc.iter_mut().enumerate() {
                        let (bc, bv) = b.row(3 * p + a);
                        for (&j, &v) in bc.iter().zip(bv) {
                            *acc += v * x[n3 + j as usize];
                        }
                        yc[3 * o + a] = *acc;
                    }
                }
            });
        self.rest.apply(x, yr);
    }
}

/// The ILU(0) of a [`ReplicatedSystem`] in its block form (module docs), `K`'s and `R'`'s
/// factors stored as `T`.
#[derive(Debug)]
pub struct ReplicatedIlu0<T: Scalar = f64> {
    ns: usize,
    k: Ilu0<T>,
    /// `U_B`, in `B`'s pattern.
    ub: CsrMatrix,
    /// `L_C`: the rest's rows over the particle columns.
    lc: CsrMatrix,
    /// ILU(0) of `R'` (none without rest rows).
    r: Option<Ilu0<T>>,
    /// Scratch: three components in `K`'s level order; the rest's forward result.
    work: Mutex<(Vec<f64>, Vec<f64>)>,
}

impl<T: Scalar> ReplicatedIlu0<T> {
    /// Factor `sys`.
    ///
    /// # Errors
    /// [`SolveError::Singular`] for a zero pivot in `K` or `R'`.
    pub fn new(sys: &ReplicatedSystem) -> Result<Self, SolveError> {
        let ns = sys.particles();
        let k = Ilu0::<T>::for_three_components(&sys.k)?;
        let kp = k.parts();
        let ub = upper_coupling(&kp, &sys.b)?;
        let (lc, r_prime) = eliminate_rest(&kp, &ub, &sys.rest, ns)?;
        let r = if r_prime.nrows() > 0 {
            Some(Ilu0::<T>::new(&r_prime)?)
        } else {
            None
        };
        let nr = sys.rest.nrows();
        Ok(Self {
            ns,
            k,
            ub,
            lc,
            r,
            work: Mutex::new((vec![0.0; 3 * ns], vec![0.0; nr])),
        })
    }

    /// `z_u ← (I₃ ⊗ L_K)⁻¹ z_u` (`lower`) or `(I₃ ⊗ U_K)⁻¹ z_u`, in place.
    fn particle_sweep(&self, z: &mut [f64], scratch: &mut [f64], lower: bool) {
        let kp = self.k.parts();
        if let Some(f) = kp.fused.filter(|_| rayon::current_num_threads() > 1) {
            f.gather3(z, scratch);
            f.sweep3_in_place(scratch, lower);
            f.scatter3(scratch, z);
            return;
        }
        let sweep = |p: usize, z: &mut [f64]| {
            let range = if lower {
                kp.indptr[p]..kp.diag[p]
            } else {
                kp.diag[p] + 1..kp.indptr[p + 1]
            };
            let mut acc = [z[3 * p], z[3 * p + 1], z[3 * p + 2]];
            for t in range {
                let v = kp.lu[t].widen();
                let q = 3 * kp.indices[t] as usize;
                for (a, acc) in acc.iter_mut().enumerate() {
                    *acc -= v * z[q + a];
                }
            }
            let s = if lower { 1.0 } else { kp.inv_diag[p] };
            for (a, acc) in acc.iter().enumerate() {
                z[3 * p + a] = if lower { *acc } else { acc * s };
            }
        };
        if lower {
            (0..self.ns).for_each(|p| sweep(p, z));
        } else {
            (0..self.ns).rev().for_each(|p| sweep(p, z));
        }
    }
}

/// `U_B`: row `3p + a` of `B` minus `Σ l_pp' u_(3p'+a)j` over `L_K`'s row `p`, kept to `B`'s
/// pattern (rows in order: each uses earlier rows' finished values).
fn upper_coupling<T: Scalar>(kp: &IluParts<'_, T>, b: &CsrMatrix) -> Result<CsrMatrix, SolveError> {
    let ns = kp.diag.len();
    // The three components' rows depend on their own component's rows alone: one task each,
    // on a compact copy of its rows' values (`off[p]` starts particle `p`'s row).
    let parts: Vec<(Vec<usize>, Vec<f64>)> = (0..3)
        .into_par_iter()
        .map(|a| {
            let mut off = Vec::with_capacity(ns + 1);
            let mut w = Vec::new();
            off.push(0);
            for p in 0..ns {
                let r = 3 * p + a;
                w.extend_from_slice(&b.values[b.indptr[r]..b.indptr[r + 1]]);
                off.push(w.len());
            }
            for p in 0..ns {
                let row = 3 * p + a;
                let (lo, hi) = (b.indptr[row], b.indptr[row + 1]);
                if lo == hi {
                    continue;
                }
                for t in kp.indptr[p]..kp.diag[p] {
                    let l = kp.lu[t].widen();
                    let q = kp.indices[t] as usize;
                    let prev = 3 * q + a;
                    for s in b.indptr[prev]..b.indptr[prev + 1] {
                        if let Ok(o) = b.indices[lo..hi].binary_search(&b.indices[s]) {
                            w[off[p] + o] -= l * w[off[q] + s - b.indptr[prev]];
                        }
                    }
                }
            }
            (off, w)
        })
        .collect();
    let mut v = b.values.clone();
    for (a, (off, w)) in parts.iter().enumerate() {
        for p in 0..ns {
            let r = 3 * p + a;
            v[b.indptr[r]..b.indptr[r + 1]].copy_from_slice(&w[off[p]..off[p + 1]]);
        }
    }
    CsrMatrix::from_parts(b.nrows(), b.ncols(), b.indptr.clone(), b.indices.clone(), v)
}

/// Eliminate every rest row's particle columns (in column order) against `U_K` and `U_B`,
/// dropping fill outside the row's pattern: returns `L_C` (the multipliers) and `R'` (the
/// rest's own columns after the updates).
fn eliminate_rest<T: Scalar>(
    kp: &IluParts<'_, T>,
    ub: &CsrMatrix,
    rest: &CsrMatrix,
    ns: usize,
) -> Result<(CsrMatrix, CsrMatrix), SolveError> {
    let n3 = 3 * ns;
    let nr = rest.nrows();
    let rows: Vec<(usize, Vec<f64>, Vec<f64>)> = (0..nr)
        .into_par_iter()
        .map_init(
            || (vec![usize::MAX; n3], vec![usize::MAX; nr]),
            |(mark_u, mark_r), i| {
                let (cols, vals) = rest.row(i);
                let np = cols.partition_point(|&c| (c as usize) < n3);
                let mut lu_u = vals[..np].to_vec();
                let mut lu_r = vals[np..].to_vec();
                for (t, &c) in cols[..np].iter().enumerate() {
                    mark_u[c as usize] = t;
                }
                for (t, &c) in cols[np..].iter().enumerate() {
                    mark_r[c as usize - n3] = t;
                }
                for t in 0..np {
                    let c = cols[t] as usize;
                    let (p, a) = (c / 3, c % 3);
                    let l = lu_u[t] / kp.lu[kp.diag[p]].widen();
                    lu_u[t] = l;
                    for s in kp.diag[p] + 1..kp.indptr[p + 1] {
                        let at = mark_u[3 * kp.indices[s] as usize + a];
                        if at != usize::MAX {
                            lu_u[at] -= l * kp.lu[s].widen();
                        }
                    }
                    let (uc, uv) = ub.row(c);
                    for (&j, &v) in uc.iter().zip(uv) {
                        let at = mark_r[j as usize];
                        if at != usize::MAX {
                            lu_r[at] -= l * v;
                        }
                    }
                }
                for &c in &cols[..np] {
                    mark_u[c as usize] = usize::MAX;
                }
                for &c in &cols[np..] {
                    mark_r[c as usize - n3] = usize::MAX;
                }
                (np, lu_u, lu_r)
            },
        )
        .collect();
    let mut l_ptr = vec![0];
    let mut l_idx = Vec::new();
    let mut l_val = Vec::new();
    let mut r_ptr = vec![0];
    let mut r_idx = Vec::new();
    let mut r_val = Vec::new();
    for (i, (np, lu_u, lu_r)) in rows.into_iter().enumerate() {
        let cols = rest.row(i).0;
        l_idx.extend_from_slice(&cols[..np]);
        l_val.extend(lu_u);
        l_ptr.push(l_idx.len());
        r_idx.extend(cols[np..].iter().map(|&c| c - n3 as u32));
        r_val.extend(lu_r);
        r_ptr.push(r_idx.len());
    }
    Ok((
        CsrMatrix::from_parts(nr, n3, l_ptr, l_idx, l_val)?,
        CsrMatrix::from_parts(nr, nr, r_ptr, r_idx, r_val)?,
    ))
}

impl<T: Scalar> Preconditioner for ReplicatedIlu0<T> {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        let n3 = 3 * self.ns;
        let mut guard = self.work.lock().unwrap_or_else(|e| e.into_inner());
        let (scratch, tmp) = &mut *guard;
        let (zu, zr) = z.split_at_mut(n3);
        zu.copy_from_slice(&r[..n3]);
        self.particle_sweep(zu, scratch, true);
        // The rest: t = r_r − L_C y_u, then z_r = (L_R U_R)⁻¹ t.
        let zu_ro: &[f64] = zu;
        let lc = &self.lc;
        tmp.par_iter_mut().enumerate().for_each(|(i, t)| {
            let (c, v) = lc.row(i);
            let mut acc = r[n3 + i];
            for (&c, &v) in c.iter().zip(v) {
                acc -= v * zu_ro[c as usize];
            }
            *t = acc;
        });
        if let Some(f) = &self.r {
            f.apply(tmp, zr);
        }
        // Back: z_u = (I₃ ⊗ U_K)⁻¹ (y_u − U_B z_r).
        let ub = &self.ub;
        let zr_ro: &[f64] = zr;
        zu.par_chunks_mut(3 * CHUNK)
            .enumerate()
            .for_each(|(c, zc)| {
                for (o, row) in (3 * c * CHUNK..3 * c * CHUNK + zc.len()).enumerate() {
                    let (bc, bv) = ub.row(row);
                    for (&j, &v) in bc.iter().zip(bv) {
                        zc[o] -= v * zr_ro[j as usize];
                    }
                }
            });
        self.particle_sweep(zu, scratch, false);
    }
    fn name(&self) -> &'static str {
        "ilu0"
    }
    fn refactor(&mut self, _a: &CsrMatrix) -> Result<bool, SolveError> {
        Ok(false)
    }
}
