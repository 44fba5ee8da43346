//! Level-scheduled triangular solves with the factor stored in level order.
//!
//! A sweep `w_k = s_k (rhs_{σ(k)} − Σ_j v_kj w_{c_kj})` visits rows by dependency level
//! (Saad §11.6.1). Storing the rows *permuted into level order* makes each level a contiguous
//! stretch of memory, and the dependencies (earlier levels) recent and nearby, so the sweep
//! streams instead of jumping. All threads of the current rayon pool run the whole sweep
//! together (`rayon::broadcast`), each taking an equal slice of every level, with a spinning
//! barrier between levels. Each row's arithmetic (the order of its sum included) does not
//! depend on the number of threads, so results are bit-identical for any thread count.
//! Coefficients are stored as any [`Scalar`]; sums are taken in f64.

use super::scalar::Scalar;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// One triangular factor in level order.
#[derive(Debug)]
pub(crate) struct LevelTri<T: Scalar> {
    /// Original row of permuted position `k`.
    order: Vec<u32>,
    /// Level boundaries into positions.
    bounds: Vec<usize>,
    /// Row pointers (permuted rows).
    ptr: Vec<usize>,
    /// Dependencies as permuted positions.
    col: Vec<u32>,
    /// Coefficients.
    val: Vec<T>,
    /// Per-row scale (`1/u_kk` for `U`, absent for unit `L`).
    scale: Option<Vec<f64>>,
    /// Scratch in permuted order.
    work: Mutex<Vec<f64>>,
}

/// A rows-of-entries description of a triangular factor in original numbering: for row `i`,
/// `entries(i)` yields `(j, v)` dependencies (`j` in an earlier level), in summation order.
impl<T: Scalar> LevelTri<T> {
    /// Build from level order (`order`, `bounds`), entries per original row, and optional
    /// per-row scale (original numbering).
    pub(crate) fn new<'a, F, I>(
        order: Vec<u32>,
        bounds: Vec<usize>,
        entries: F,
        scale: Option<&[f64]>,
    ) -> Self
    where
        F: Fn(usize) -> I,
        I: Iterator<Item = (usize, T)> + 'a,
    {
        let n = order.len();
        let mut pos = vec![0u32; n];
        for (k, &i) in order.iter().enumerate() {
            pos[i as usize] = k as u32;
        }
        let mut ptr = Vec::with_capacity(n + 1);
        ptr.push(0);
        let mut col = Vec::new();
        let mut val = Vec::new();
        for &i in &order {
            for (j, v) in entries(i as usize) {
                col.push(pos[j]);
                val.push(v);
            }
            ptr.push(col.len());
        }
        let scale = scale.map(|s| order.iter().map(|&i| s[i as usize]).collect());
        Self {
            order,
            bounds,
            ptr,
            col,
            val,
            scale,
            work: Mutex::new(vec![0.0; n]),
        }
    }

    /// Replace the coefficients (same pattern), taking them in the same order as `new`.
    pub(crate) fn refill<'a, F, I>(&mut self, entries: F, scale: Option<&[f64]>)
    where
        F: Fn(usize) -> I,
        I: Iterator<Item = (usize, T)> + 'a,
    {
        let mut p = 0;
        for &i in &self.order {
            for (_, v) in entries(i as usize) {
                self.val[p] = v;
                p += 1;
            }
        }
        if let (Some(dst), Some(src)) = (self.scale.as_mut(), scale) {
            for (k, &i) in self.order.iter().enumerate() {
                dst[k] = src[i as usize];
            }
        }
    }

    /// `out_{σ(k)} = w_k` for the sweep on `rhs` (both in original numbering).
    pub(crate) fn solve(&self, rhs: &[f64], out: &mut [f64]) {
        let mut guard = self.work.lock().unwrap_or_else(|e| e.into_inner());
        let w = SendPtr(guard.as_mut_ptr());
        let o = SendPtr(out.as_mut_ptr());
        let row = |k: usize| {
            let mut acc = rhs[self.order[k] as usize];
            for p in self.ptr[k]..self.ptr[k + 1] {
                // SAFETY: dependencies lie in earlier levels, finished before the barrier;
                // position k is written by this thread only.
                acc -= self.val[p].widen() * unsafe { *w.get().add(self.col[p] as usize) };
            }
            if let Some(sc) = &self.scale {
                acc *= sc[k];
            }
            unsafe {
                *w.get().add(k) = acc;
                *o.get().add(self.order[k] as usize) = acc;
            }
        };
        run_sweeps(&self.bounds, &[false], |_, k| row(k));
    }
}

/// Run one level-scheduled sweep per entry of `reverse` (levels in reverse order where it is
/// true), calling `row(sweep, position)`; generic, so the row body is inlined. All threads of the current rayon pool take part in one
/// `rayon::broadcast`, each taking an equal slice of every level, with a barrier between
/// levels; one thread runs everything in order.
fn run_sweeps<F: Fn(usize, usize) + Sync>(bounds: &[usize], reverse: &[bool], row: F) {
    run_sweeps_on(bounds, reverse, |_, sweep, k| row(sweep, k));
}

/// [`run_sweeps`] telling `row(thread, sweep, position)` which of the pool's threads runs it
/// (`0..rayon::current_num_threads()`), for rows that need scratch space of their own.
pub(super) fn run_sweeps_on<F: Fn(usize, usize, usize) + Sync>(
    bounds: &[usize],
    reverse: &[bool],
    row: F,
) {
    let nl = bounds.len() - 1;
    let threads = rayon::current_num_threads();
    let barrier = SpinBarrier::new(threads);
    let run = |t: usize, nt: usize| {
        for (sweep, &rev) in reverse.iter().enumerate() {
            for step in 0..nl {
                let lv = if rev { nl - 1 - step } else { step };
                let (lo, hi) = (bounds[lv], bounds[lv + 1]);
                let len = hi - lo;
                for k in lo + len * t / nt..lo + len * (t + 1) / nt {
                    row(t, sweep, k);
                }
                if nt > 1 {
                    barrier.wait();
                }
            }
        }
    };
    if threads == 1 {
        run(0, 1);
    } else {
        rayon::broadcast(|ctx| run(ctx.index(), ctx.num_threads()));
    }
}

#[derive(Clone, Copy)]
struct SendU32(*mut u32);
// SAFETY: as SendPtr.
unsafe impl Send for SendU32 {}
unsafe impl Sync for SendU32 {}
impl SendU32 {
    #[inline]
    fn get(self) -> *mut u32 {
        self.0
    }
}

struct SendPtr<T>(*mut T);
impl<T> Clone for SendPtr<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for SendPtr<T> {}
// SAFETY: writes go to disjoint positions, reads only to positions finished before a barrier.
unsafe impl<T> Send for SendPtr<T> {}
unsafe impl<T> Sync for SendPtr<T> {}
impl<T> SendPtr<T> {
    #[inline]
    fn get(self) -> *mut T {
        self.0
    }
}

/// A generation-counting spin barrier (microseconds matter: a sweep has hundreds of levels).
/// After 256 spins a waiter yields its core, so a thread descheduled by another process (a
/// busy machine) is not starved by its partner's spinning.
struct SpinBarrier {
    n: usize,
    count: AtomicUsize,
    generation: AtomicUsize,
}

impl SpinBarrier {
    fn new(n: usize) -> Self {
        Self {
            n,
            count: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
        }
    }
    fn wait(&self) {
        let gen = self.generation.load(Ordering::Acquire);
        if self.count.fetch_add(1, Ordering::AcqRel) + 1 == self.n {
            self.count.store(0, Ordering::Relaxed);
            self.generation.fetch_add(1, Ordering::Release);
        } else {
            let mut spins = 0u32;
            while self.generation.load(Ordering::Acquire) == gen {
                spins += 1;
                if spins < 1 << 8 {
                    std::hint::spin_loop();
                } else {
                    std::thread::yield_now();
                }
            }
        }
    }
}

/// Both ILU factors in one level order, for a structurally symmetric pattern: the reverse
/// of `L`'s level order is then a valid order for `U` (if `u_ij ≠ 0` then `l_ji ≠ 0`, so `j`
/// sits in a later `L` level than `i`), so one gather, one in-place pair of sweeps and one
/// scatter serve the whole `z = U⁻¹ L⁻¹ r`.
#[derive(Debug)]
pub(crate) struct LevelLu<T: Scalar> {
    order: Vec<u32>,
    bounds: Vec<usize>,
    l_ptr: Vec<usize>,
    l_col: Vec<u32>,
    l_val: Vec<T>,
    u_ptr: Vec<usize>,
    u_col: Vec<u32>,
    u_val: Vec<T>,
    inv_diag: Vec<f64>,
    work: Mutex<Vec<f64>>,
}

/// How [`LevelLu::build`] reads the factor: for original row `i`, the `L` and `U` entries in
/// summation order, and `1/u_ii`.
pub(crate) struct FactorView<'a, T> {
    pub(crate) indptr: &'a [usize],
    pub(crate) indices: &'a [u32],
    pub(crate) lu: &'a [T],
    pub(crate) diag: &'a [usize],
    pub(crate) inv_diag: &'a [f64],
}

impl<T: Scalar> LevelLu<T> {
    /// Build from `L`'s level order (in parallel: the gather by level order is
    /// latency-bound).
    pub(crate) fn build(order: Vec<u32>, bounds: Vec<usize>, f: &FactorView<'_, T>) -> Self {
        let n = order.len();
        let mut pos = vec![0u32; n];
        for (k, &i) in order.iter().enumerate() {
            pos[i as usize] = k as u32;
        }
        let lens: Vec<(usize, usize)> = order
            .par_iter()
            .map(|&i| {
                let i = i as usize;
                (f.diag[i] - f.indptr[i], f.indptr[i + 1] - f.diag[i] - 1)
            })
            .collect();
        let mut l_ptr = Vec::with_capacity(n + 1);
        let mut u_ptr = Vec::with_capacity(n + 1);
        l_ptr.push(0);
        u_ptr.push(0);
        for &(a, b) in &lens {
            l_ptr.push(l_ptr.last().copied().unwrap_or(0) + a);
            u_ptr.push(u_ptr.last().copied().unwrap_or(0) + b);
        }
        let (nl, nu) = (l_ptr[n], u_ptr[n]);
        let mut l_col = vec![0u32; nl];
        let mut l_val = vec![T::zero(); nl];
        let mut u_col = vec![0u32; nu];
        let mut u_val = vec![T::zero(); nu];
        let mut inv_diag = vec![0.0; n];
        let chunk = 4096;
        let lc = SendU32(l_col.as_mut_ptr());
        let lv = SendPtr(l_val.as_mut_ptr());
        let uc = SendU32(u_col.as_mut_ptr());
        let uv = SendPtr(u_val.as_mut_ptr());
        inv_diag
            .par_chunks_mut(chunk)
            .enumerate()
            .for_each(|(c, d)| {
                for (o, k) in (c * chunk..(c * chunk + d.len())).enumerate() {
                    let i = order[k] as usize;
                    // SAFETY: row k's slots [ptr[k], ptr[k+1]) are written by this chunk only.
                    for (t, p) in (f.indptr[i]..f.diag[i]).enumerate() {
                        unsafe {
                            *lc.get().add(l_ptr[k] + t) = pos[f.indices[p] as usize];
                            *lv.get().add(l_ptr[k] + t) = f.lu[p];
                        }
                    }
                    for (t, p) in (f.diag[i] + 1..f.indptr[i + 1]).enumerate() {
                        unsafe {
                            *uc.get().add(u_ptr[k] + t) = pos[f.indices[p] as usize];
                            *uv.get().add(u_ptr[k] + t) = f.lu[p];
                        }
                    }
                    d[o] = f.inv_diag[i];
                }
            });
        Self {
            order,
            bounds,
            l_ptr,
            l_col,
            l_val,
            u_ptr,
            u_col,
            u_val,
            inv_diag,
            work: Mutex::new(vec![0.0; n]),
        }
    }

    /// New values, same pattern.
    pub(crate) fn refill(&mut self, f: &FactorView<'_, T>) {
        let lv = SendPtr(self.l_val.as_mut_ptr());
        let uv = SendPtr(self.u_val.as_mut_ptr());
        let (order, l_ptr, u_ptr) = (&self.order, &self.l_ptr, &self.u_ptr);
        let chunk = 4096;
        self.inv_diag
            .par_chunks_mut(chunk)
            .enumerate()
            .for_each(|(c, d)| {
                for (o, k) in (c * chunk..(c * chunk + d.len())).enumerate() {
                    let i = order[k] as usize;
                    for (t, p) in (f.indptr[i]..f.diag[i]).enumerate() {
                        // SAFETY: row k's slots are written by this chunk only.
                        unsafe { *lv.get().add(l_ptr[k] + t) = f.lu[p] };
                    }
                    for (t, p) in (f.diag[i] + 1..f.indptr[i + 1]).enumerate() {
                        unsafe { *uv.get().add(u_ptr[k] + t) = f.lu[p] };
                    }
                    d[o] = f.inv_diag[i];
                }
            });
    }

    /// Original row of each level-ordered position.
    pub(crate) fn order(&self) -> &[u32] {
        &self.order
    }

    /// `z = U⁻¹ L⁻¹ r` with `r` and `z` both in the level-ordered numbering: no gather or
    /// scatter, every access streams.
    pub(crate) fn solve_permuted(&self, r: &[f64], z: &mut [f64]) {
        super::vector::copy(r, z);
        self.solve_in_place(z);
    }

    /// `z = U⁻¹ L⁻¹ r` (original numbering): gather into level order, solve, scatter back.
    pub(crate) fn solve(&self, r: &[f64], z: &mut [f64]) {
        let mut w = self.work.lock().unwrap_or_else(|e| e.into_inner());
        w.par_iter_mut()
            .zip(self.order.par_iter())
            .for_each(|(w, &i)| *w = r[i as usize]);
        self.solve_in_place(&mut w);
        for (k, &i) in self.order.iter().enumerate() {
            z[i as usize] = w[k];
        }
    }

    /// In place: `z` holds `r` (level order) on entry and `U⁻¹ L⁻¹ r` on exit. Reading `z_k`
    /// before writing it, and dependencies only from finished levels, makes in-place safe.
    fn solve_in_place(&self, z: &mut [f64]) {
        let zp = SendPtr(z.as_mut_ptr());
        // SAFETY (both rows): dependencies are in earlier levels of the sweep, finished before
        // the barrier; position k is read and written by this thread only.
        let lower = |k: usize| {
            let mut acc = unsafe { *zp.get().add(k) };
            for p in self.l_ptr[k]..self.l_ptr[k + 1] {
                acc -= self.l_val[p].widen() * unsafe { *zp.get().add(self.l_col[p] as usize) };
            }
            unsafe { *zp.get().add(k) = acc };
        };
        let upper = |k: usize| {
            let mut acc = unsafe { *zp.get().add(k) };
            for p in self.u_ptr[k]..self.u_ptr[k + 1] {
                acc -= self.u_val[p].widen() * unsafe { *zp.get().add(self.u_col[p] as usize) };
            }
            unsafe { *zp.get().add(k) = acc * self.inv_diag[k] };
        };
        run_sweeps(&self.bounds, &[false, true], |sweep, k| {
            if sweep == 0 {
                lower(k)
            } else {
                upper(k)
            }
        });
    }
}

impl<T: Scalar> LevelLu<T> {
    /// `w[3k + a] = r[3 σ(k) + a]`: three interleaved components gathered into level order.
    pub(crate) fn gather3(&self, r: &[f64], w: &mut [f64]) {
        w.par_chunks_mut(3)
            .zip(self.order.par_iter())
            .for_each(|(w, &i)| w.copy_from_slice(&r[3 * i as usize..3 * i as usize + 3]));
    }

    /// The inverse of [`LevelLu::gather3`].
    pub(crate) fn scatter3(&self, w: &[f64], r: &mut [f64]) {
        for (k, &i) in self.order.iter().enumerate() {
            r[3 * i as usize..3 * i as usize + 3].copy_from_slice(&w[3 * k..3 * k + 3]);
        }
    }

    /// One sweep, `L` (`lower`) or `U` with its `1/u_kk`, on three interleaved right-hand
    /// sides at once, in place and in level order (`z[3k + a]`): the factor is read once for
    /// the three. Each component's arithmetic is that of the one-component sweep.
    pub(crate) fn sweep3_in_place(&self, z: &mut [f64], lower: bool) {
        let zp = SendPtr(z.as_mut_ptr());
        let (ptr, col, val) = if lower {
            (&self.l_ptr, &self.l_col, &self.l_val)
        } else {
            (&self.u_ptr, &self.u_col, &self.u_val)
        };
        // SAFETY: as in `solve_in_place`, with three slots per position.
        let row = |k: usize| {
            let mut acc = unsafe {
                [
                    *zp.get().add(3 * k),
                    *zp.get().add(3 * k + 1),
                    *zp.get().add(3 * k + 2),
                ]
            };
            for p in ptr[k]..ptr[k + 1] {
                let v = val[p].widen();
                let c = 3 * col[p] as usize;
                for (a, acc) in acc.iter_mut().enumerate() {
                    *acc -= v * unsafe { *zp.get().add(c + a) };
                }
            }
            let s = if lower { 1.0 } else { self.inv_diag[k] };
            for (a, acc) in acc.iter().enumerate() {
                unsafe { *zp.get().add(3 * k + a) = if lower { *acc } else { acc * s } };
            }
        };
        run_sweeps(&self.bounds, &[!lower], |_, k| row(k));
    }
}

/// A level-ordered factor applied in its own numbering, whatever scalar it stores (what a
/// [`super::PermutedPreconditioner`] holds).
pub(crate) trait LevelSolve: Send + Sync + std::fmt::Debug {
    /// Original row of each level-ordered position.
    fn order(&self) -> &[u32];
    /// `z = U⁻¹ L⁻¹ r`, both in the level-ordered numbering.
    fn solve_permuted(&self, r: &[f64], z: &mut [f64]);
}

impl<T: Scalar> LevelSolve for LevelLu<T> {
    fn order(&self) -> &[u32] {
        LevelLu::order(self)
    }
    fn solve_permuted(&self, r: &[f64], z: &mut [f64]) {
        LevelLu::solve_permuted(self, r, z);
    }
}
