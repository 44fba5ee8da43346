//! Vector kernels, parallel with rayon and deterministic: reductions sum fixed chunks of
//! [`CHUNK`] entries, then the chunk sums in order, whatever the thread count.

use rayon::prelude::*;

/// Chunk length of parallel loops (entries).
pub const CHUNK: usize = 8192;

/// `Σ a_i b_i`.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let parts: Vec<f64> = a
        .par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum())
        .collect();
    parts.iter().sum()
}

/// `‖a‖₂`.
pub fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// `y ← y + α x`.
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    y.par_chunks_mut(CHUNK)
        .zip(x.par_chunks(CHUNK))
        .for_each(|(y, x)| {
            for (yi, xi) in y.iter_mut().zip(x) {
                *yi += alpha * xi;
            }
        });
}

/// `y ← x + β y`.
pub fn xpby(x: &[f64], beta: f64, y: &mut [f64]) {
    y.par_chunks_mut(CHUNK)
        .zip(x.par_chunks(CHUNK))
        .for_each(|(y, x)| {
            for (yi, xi) in y.iter_mut().zip(x) {
                *yi = xi + beta * *yi;
            }
        });
}

/// `y ← x` (parallel copy).
pub fn copy(x: &[f64], y: &mut [f64]) {
    y.par_chunks_mut(CHUNK)
        .zip(x.par_chunks(CHUNK))
        .for_each(|(y, x)| y.copy_from_slice(x));
}

/// Apply `f(i_chunk_start, chunk_of_a, chunk_of_b, …)` style fused loops: `out_i = f(i)` over
/// chunks, returning the chunk-ordered sum of the per-entry values `g_i` that `f` reports.
pub fn fused_sum<F>(n: usize, f: F) -> f64
where
    F: Fn(std::ops::Range<usize>) -> f64 + Sync,
{
    let nchunks = n.div_ceil(CHUNK);
    let parts: Vec<f64> = (0..nchunks)
        .into_par_iter()
        .map(|c| f(c * CHUNK..((c + 1) * CHUNK).min(n)))
        .collect();
    parts.iter().sum()
}

/// A raw pointer wrapper for disjoint parallel writes in fused kernels.
#[derive(Clone, Copy)]
pub(crate) struct SyncPtr(pub *mut f64);
// SAFETY: used only for writes to disjoint index ranges from parallel chunks.
unsafe impl Send for SyncPtr {}
unsafe impl Sync for SyncPtr {}

impl SyncPtr {
    /// The raw pointer (a method, so closures capture the whole `Sync` wrapper).
    #[inline]
    pub(crate) fn ptr(self) -> *mut f64 {
        self.0
    }
}
