//! The solver layer's compressed-sparse-row matrix: `u32` column indices (12 bytes per
//! non-zero in f64 instead of sprs's 16, 8 in f32; that is what bounds a memory-bound SpMV),
//! sorted columns, values of any [`Scalar`] (f64 by default), and a row-parallel SpMV that
//! accumulates in f64 and is bit-identical for any thread count.

use super::scalar::Scalar;
use super::{LinearOperator, SolveError};
use rayon::prelude::*;
use sprs::CsMat;

/// A square or rectangular CSR matrix with sorted, unique column indices per row, values
/// stored as `T` (f64 unless said otherwise; see [`super::scalar`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CsrMatrix<T: Scalar = f64> {
    nrows: usize,
    ncols: usize,
    /// Row starts, length `nrows + 1`.
    pub indptr: Vec<usize>,
    /// Column indices.
    pub indices: Vec<u32>,
    /// Values.
    pub values: Vec<T>,
    /// Row blocks of about equal non-zeros for parallel loops.
    blocks: Vec<usize>,
}

/// `buf` cut into the rows of `indptr` (row `i` is `indptr[i] .. indptr[i + 1]`), for filling
/// the rows of a matrix in parallel.
pub(crate) fn split_rows<'a, X>(buf: &'a mut [X], indptr: &[usize]) -> Vec<&'a mut [X]> {
    let mut rows = Vec::with_capacity(indptr.len().saturating_sub(1));
    let mut rest = buf;
    for w in indptr.windows(2) {
        let (row, tail) = std::mem::take(&mut rest).split_at_mut(w[1] - w[0]);
        rows.push(row);
        rest = tail;
    }
    rows
}

impl<T: Scalar> CsrMatrix<T> {
    /// From raw parts. Rows must have strictly increasing column indices.
    ///
    /// # Errors
    /// [`SolveError::Dimension`] on inconsistent parts; [`SolveError::NonFinite`] on NaN/inf.
    pub fn from_parts(
        nrows: usize,
        ncols: usize,
        indptr: Vec<usize>,
        indices: Vec<u32>,
        values: Vec<T>,
    ) -> Result<Self, SolveError> {
        let bad = || SolveError::Dimension {
            rows: nrows,
            cols: ncols,
            rhs: indptr.len(),
            x: indices.len(),
        };
        if indptr.len() != nrows + 1
            || indices.len() != values.len()
            || indptr[nrows] != indices.len()
            || indptr[0] != 0
        {
            return Err(bad());
        }
        if indptr.windows(2).any(|w| w[0] > w[1]) {
            return Err(bad());
        }
        let bad_row = (0..nrows).into_par_iter().with_min_len(1024).any(|i| {
            let r = &indices[indptr[i]..indptr[i + 1]];
            r.windows(2).any(|w| w[0] >= w[1]) || r.last().is_some_and(|&c| c as usize >= ncols)
        });
        if bad_row {
            return Err(bad());
        }
        if values.par_iter().with_min_len(4096).any(|v| !v.is_finite()) {
            return Err(SolveError::NonFinite("the matrix".into()));
        }
        let blocks = partition(&indptr, 256);
        Ok(Self {
            nrows,
            ncols,
            indptr,
            indices,
            values,
            blocks,
        })
    }

    /// The same matrix with its values rounded to `U` (or widened).
    pub fn cast<U: Scalar>(&self) -> CsrMatrix<U> {
        CsrMatrix {
            nrows: self.nrows,
            ncols: self.ncols,
            indptr: self.indptr.clone(),
            indices: self.indices.clone(),
            values: self
                .values
                .par_iter()
                .map(|v| U::narrow(v.widen()))
                .collect(),
            blocks: self.blocks.clone(),
        }
    }
}

impl CsrMatrix<f64> {
    /// Convert an sprs matrix (CSR or CSC), summing duplicates.
    ///
    /// # Errors
    /// As [`CsrMatrix::from_parts`]; a matrix with more than 2³² columns is rejected.
    pub fn from_sprs(a: &CsMat<f64>) -> Result<Self, SolveError> {
        let a = if a.is_csr() { a.clone() } else { a.to_csr() };
        let (nrows, ncols) = a.shape();
        if ncols > u32::MAX as usize {
            return Err(SolveError::Dimension {
                rows: nrows,
                cols: ncols,
                rhs: 0,
                x: 0,
            });
        }
        let sorted = a
            .outer_iterator()
            .all(|r| r.indices().windows(2).all(|w| w[0] < w[1]));
        if sorted {
            let ip = a.indptr();
            let base = ip.raw_storage()[0];
            let indptr: Vec<usize> = ip.raw_storage().iter().map(|&p| p - base).collect();
            let nnz = indptr[nrows];
            let indices = a.indices()[..nnz].iter().map(|&j| j as u32).collect();
            let values = a.data()[..nnz].to_vec();
            return Self::from_parts(nrows, ncols, indptr, indices, values);
        }
        let mut indptr = Vec::with_capacity(nrows + 1);
        let mut indices = Vec::with_capacity(a.nnz());
        let mut values = Vec::with_capacity(a.nnz());
        indptr.push(0);
        for row in a.outer_iterator() {
            let mut entries: Vec<(usize, f64)> = row.iter().map(|(j, &v)| (j, v)).collect();
            entries.sort_by_key(|e| e.0);
            for (j, v) in entries {
                if indices.len() > *indptr.last().unwrap_or(&0)
                    && indices.last() == Some(&(j as u32))
                {
                    *values.last_mut().expect("non-empty") += v;
                } else {
                    indices.push(j as u32);
                    values.push(v);
                }
            }
            indptr.push(indices.len());
        }
        Self::from_parts(nrows, ncols, indptr, indices, values)
    }

    /// Back to sprs (usize indices).
    pub fn to_sprs(&self) -> CsMat<f64> {
        CsMat::new(
            (self.nrows, self.ncols),
            self.indptr.clone(),
            self.indices.iter().map(|&c| c as usize).collect(),
            self.values.clone(),
        )
    }
}

/// Triplets below this many are bucketed on one thread (the counts' set-up would cost more).
const PAR_TRIPLETS: usize = 1 << 16;

/// The counting sort of [`CsrMatrix::from_triplets`]: each row's `(column, value)` entries in
/// the order the triplets give them, rows one after the other, and where each row starts
/// (`nrows + 1` offsets). The triplets are split into one contiguous chunk per thread: each
/// chunk counts its rows, a row's entries from chunk `c` go after those of the chunks before
/// it, and the chunks then scatter in parallel, so the order within a row is the given one
/// whatever the threads.
fn bucket_by_row<T: Scalar>(nrows: usize, t: &[(usize, usize, T)]) -> (Vec<usize>, Vec<(u32, T)>) {
    let chunks = if t.len() >= PAR_TRIPLETS {
        rayon::current_num_threads().max(1)
    } else {
        1
    };
    let bounds: Vec<usize> = (0..=chunks).map(|c| t.len() * c / chunks).collect();
    let mut counts: Vec<Vec<usize>> = (0..chunks)
        .into_par_iter()
        .map(|c| {
            let mut n = vec![0usize; nrows];
            for &(i, _, _) in &t[bounds[c]..bounds[c + 1]] {
                n[i] += 1;
            }
            n
        })
        .collect();
    // `counts[c][i]` becomes where chunk `c`'s first entry of row `i` goes.
    let mut start = vec![0usize; nrows + 1];
    for i in 0..nrows {
        let mut at = start[i];
        for n in counts.iter_mut() {
            let here = n[i];
            n[i] = at;
            at += here;
        }
        start[i + 1] = at;
    }
    let mut bucket = vec![(0u32, T::zero()); t.len()];
    let out = BucketPtr(bucket.as_mut_ptr());
    counts.par_iter_mut().enumerate().for_each(|(c, next)| {
        for &(i, j, v) in &t[bounds[c]..bounds[c + 1]] {
            // SAFETY: the offsets of different chunks and rows are disjoint ranges of
            // `bucket` (the prefix sums above), each written by its chunk alone.
            unsafe { *out.get().add(next[i]) = (j as u32, v) };
            next[i] += 1;
        }
    });
    (start, bucket)
}

/// `bucket`'s storage shared by the chunks of [`bucket_by_row`], which write disjoint entries.
struct BucketPtr<T>(*mut (u32, T));
// SAFETY: used only for writes to disjoint entries from parallel chunks.
unsafe impl<T> Send for BucketPtr<T> {}
unsafe impl<T> Sync for BucketPtr<T> {}
impl<T> BucketPtr<T> {
    /// The raw pointer (a method, so closures capture the whole `Sync` wrapper).
    fn get(&self) -> *mut (u32, T) {
        self.0
    }
}

impl<T: Scalar> CsrMatrix<T> {
    /// From triplets `(row, col, value)`, duplicates summed in the order given (so the result
    /// is the same on every run and thread count).
    ///
    /// # Errors
    /// [`SolveError::Dimension`] for a row or column index out of range; as
    /// [`CsrMatrix::from_parts`].
    pub fn from_triplets(
        nrows: usize,
        ncols: usize,
        t: &[(usize, usize, T)],
    ) -> Result<Self, SolveError> {
        if ncols > u32::MAX as usize
            || t.par_iter()
                .with_min_len(4096)
                .any(|&(i, j, _)| i >= nrows || j >= ncols)
        {
            return Err(SolveError::Dimension {
                rows: nrows,
                cols: ncols,
                rhs: 0,
                x: t.len(),
            });
        }
        // Bucket by row (a counting sort), then order each row by column, summing duplicates
        // in the order they were given.
        let (start, mut bucket) = bucket_by_row(nrows, t);
        // Each row sorted (stably) and its duplicates summed in place, the rows in parallel:
        // a row's answer is the serial one's whatever the threads.
        let mut rows = split_rows(&mut bucket, &start);
        let kept: Vec<usize> = rows
            .par_iter_mut()
            .with_min_len(64)
            .map(|row| {
                row.sort_by_key(|e| e.0);
                let mut n = 0;
                for k in 0..row.len() {
                    if n > 0 && row[n - 1].0 == row[k].0 {
                        row[n - 1].1 = row[n - 1].1 + row[k].1;
                    } else {
                        row[n] = row[k];
                        n += 1;
                    }
                }
                n
            })
            .collect();
        let mut indptr = Vec::with_capacity(nrows + 1);
        indptr.push(0);
        for n in &kept {
            indptr.push(indptr[indptr.len() - 1] + n);
        }
        let nnz = indptr[nrows];
        let mut indices = vec![0u32; nnz];
        let mut values = vec![T::zero(); nnz];
        split_rows(&mut indices, &indptr)
            .into_par_iter()
            .zip(split_rows(&mut values, &indptr))
            .zip(&rows)
            .with_min_len(64)
            .for_each(|((ci, vi), row)| {
                for (k, e) in row[..ci.len()].iter().enumerate() {
                    ci[k] = e.0;
                    vi[k] = e.1;
                }
            });
        Self::from_parts(nrows, ncols, indptr, indices, values)
    }

    /// Rows.
    pub fn nrows(&self) -> usize {
        self.nrows
    }
    /// Columns.
    pub fn ncols(&self) -> usize {
        self.ncols
    }
    /// Stored non-zeros.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// Row `i` as (columns, values).
    pub fn row(&self, i: usize) -> (&[u32], &[T]) {
        let (s, e) = (self.indptr[i], self.indptr[i + 1]);
        (&self.indices[s..e], &self.values[s..e])
    }

    /// The diagonal (0 where not stored).
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.nrows)
            .map(|i| {
                let (c, v) = self.row(i);
                c.binary_search(&(i as u32))
                    .map(|k| v[k].widen())
                    .unwrap_or(0.0)
            })
            .collect()
    }

    /// Is the matrix structurally and numerically symmetric to `rel_tol` (relative to the
    /// largest entry)?
    pub fn is_symmetric(&self, rel_tol: f64) -> bool {
        if self.nrows != self.ncols {
            return false;
        }
        let scale = self
            .values
            .iter()
            .fold(0.0f64, |a, v| a.max(v.widen().abs()));
        (0..self.nrows).into_par_iter().all(|i| {
            let (c, v) = self.row(i);
            c.iter().zip(v).all(|(&j, &a)| {
                let a = a.widen();
                let (cj, vj) = self.row(j as usize);
                match cj.binary_search(&(i as u32)) {
                    Ok(k) => (vj[k].widen() - a).abs() <= rel_tol * scale,
                    Err(_) => a.abs() <= rel_tol * scale,
                }
            })
        })
    }

    /// `P A Pᵀ` for the permutation `order` (`order[k]` = original index of new index `k`),
    /// rows sorted by new column. Built in parallel.
    pub fn permuted(&self, order: &[u32]) -> CsrMatrix<T> {
        let n = self.nrows;
        assert!(
            order.len() == n && self.ncols == n,
            "permuted: order must match a square matrix"
        );
        let mut pos = vec![0u32; n];
        for (k, &i) in order.iter().enumerate() {
            pos[i as usize] = k as u32;
        }
        let mut indptr = Vec::with_capacity(n + 1);
        indptr.push(0);
        for &i in order {
            let i = i as usize;
            indptr.push(indptr.last().copied().unwrap_or(0) + self.indptr[i + 1] - self.indptr[i]);
        }
        let nnz = indptr[n];
        let mut indices = vec![0u32; nnz];
        let mut values = vec![T::zero(); nnz];
        let chunk = 2048;
        // Split the output at row boundaries of each chunk of rows.
        let mut idx_parts: Vec<&mut [u32]> = Vec::new();
        let mut val_parts: Vec<&mut [T]> = Vec::new();
        let (mut ri, mut rv) = (&mut indices[..], &mut values[..]);
        let mut start = 0;
        while start < n {
            let end = (start + chunk).min(n);
            let len = indptr[end] - indptr[start];
            let (a, b) = ri.split_at_mut(len);
            let (c, d) = rv.split_at_mut(len);
            idx_parts.push(a);
            val_parts.push(c);
            ri = b;
            rv = d;
            start = end;
        }
        idx_parts
            .into_par_iter()
            .zip(val_parts)
            .enumerate()
            .for_each(|(c, (ci, cv))| {
                let base = indptr[c * chunk];
                for k in c * chunk..((c + 1) * chunk).min(n) {
                    let i = order[k] as usize;
                    let (s, e) = (indptr[k] - base, indptr[k + 1] - base);
                    let (cols, vals) = self.row(i);
                    let mut row: Vec<(u32, T)> = cols
                        .iter()
                        .zip(vals)
                        .map(|(&j, &v)| (pos[j as usize], v))
                        .collect();
                    row.sort_unstable_by_key(|e| e.0);
                    for (t, (j, v)) in row.into_iter().enumerate() {
                        ci[s + t] = j;
                        cv[s + t] = v;
                    }
                    let _ = e;
                }
            });
        let blocks = partition(&indptr, 256);
        CsrMatrix {
            nrows: n,
            ncols: n,
            indptr,
            indices,
            values,
            blocks,
        }
    }

    /// Does `(i, j)` stored imply `(j, i)` stored?
    pub fn is_structurally_symmetric(&self) -> bool {
        self.nrows == self.ncols
            && (0..self.nrows).into_par_iter().all(|i| {
                let (c, _) = self.row(i);
                c.iter()
                    .all(|&j| self.row(j as usize).0.binary_search(&(i as u32)).is_ok())
            })
    }

    /// Memory traffic of one SpMV `y = A x` in bytes, streaming every array once:
    /// values (8 B in f64, 4 B in f32) + column indices (4 B) per non-zero, row pointers (8 B)
    /// per row, and `x` read once and `y` written once (8 B per entry each). The lower bound
    /// on time is this divided by the memory bandwidth.
    pub fn spmv_bytes(&self) -> usize {
        self.nnz() * (std::mem::size_of::<T>() + 4)
            + (self.nrows + 1) * 8
            + self.ncols * 8
            + self.nrows * 8
    }

    /// `y[rows] = A[rows] x` for one block (serial).
    #[inline]
    pub(crate) fn spmv_rows(&self, rows: std::ops::Range<usize>, x: &[f64], y: &mut [f64]) {
        let ip = &self.indptr;
        let idx = &self.indices;
        let val = &self.values;
        for (k, i) in rows.enumerate() {
            let mut acc = 0.0;
            for p in ip[i]..ip[i + 1] {
                // SAFETY: column indices were checked < ncols = x.len() in from_parts and
                // apply() asserts x.len().
                acc += val[p].widen() * unsafe { *x.get_unchecked(*idx.get_unchecked(p) as usize) };
            }
            y[k] = acc;
        }
    }
}

/// Row boundaries splitting `indptr` into blocks of about `nnz / (parts)` non-zeros, with at
/// least `min_rows` rows, independent of the thread count.
fn partition(indptr: &[usize], min_rows: usize) -> Vec<usize> {
    let n = indptr.len() - 1;
    let nnz = indptr[n];
    let target = (nnz / 256).max(4096);
    let mut b = vec![0];
    let mut last = 0;
    for i in 1..n {
        if indptr[i] - indptr[last] >= target && i - last >= min_rows {
            b.push(i);
            last = i;
        }
    }
    b.push(n);
    b
}

impl<T: Scalar> LinearOperator for CsrMatrix<T> {
    fn dim(&self) -> usize {
        self.nrows
    }

    fn apply(&self, x: &[f64], y: &mut [f64]) {
        assert_eq!(x.len(), self.ncols, "spmv: x has the wrong length");
        assert_eq!(y.len(), self.nrows, "spmv: y has the wrong length");
        let blocks = &self.blocks;
        let mut parts: Vec<&mut [f64]> = Vec::with_capacity(blocks.len());
        let mut rest = y;
        for w in blocks.windows(2) {
            let (a, b) = rest.split_at_mut(w[1] - w[0]);
            parts.push(a);
            rest = b;
        }
        parts.into_par_iter().enumerate().for_each(|(k, yb)| {
            self.spmv_rows(blocks[k]..blocks[k + 1], x, yb);
        });
    }
}
