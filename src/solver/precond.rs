//! Preconditioners `z = M⁻¹ r`: identity, Jacobi, ILU(0), and IC(0)/MIC(0) for CG.
//!
//! ILU(0) (Saad §10.3.2) keeps the sparsity pattern of `A`: `A ≈ L U`, `L` unit lower, `U`
//! upper. For a symmetric `A` it yields `U = D Lᵀ`, i.e. the IC(0) factor `L D Lᵀ`, so
//! [`Ic0`] is ILU(0) with a positive-pivot check (SPD), and MIC(0) adds the dropped fill to
//! the diagonal (factor ω = 0.99, which cut CG iterations on 96³ Poisson from 51 at Bridson's 0.97 to 44, while ω = 1 needed 69; Bridson, *Fluid Simulation for Computer Graphics*, §5.2),
//! with the safeguard that a pivot below ¼ of `a_ii` falls back to `a_ii`.
//!
//! The triangular solves are level-scheduled (Saad §11.6.1): rows whose dependencies are
//! done form a level and are solved in parallel; each row is computed the same way whatever
//! the thread count, so results are bit-identical for 1 and 2 threads.

use super::csr::CsrMatrix;
use super::scalar::{Precision, Scalar};
use super::trisolve::{FactorView, LevelLu, LevelSolve, LevelTri};
use super::vector::SyncPtr;
use super::SolveError;
use rayon::prelude::*;
use serde::Serialize;
use std::sync::Arc;

/// `z = M⁻¹ r`.
pub trait Preconditioner: Send + Sync {
    /// The same preconditioner acting in a permuted numbering (`r' = P r`), where applying it
    /// streams through memory; a solver then iterates on `P A Pᵀ`. `None` if there is none.
    fn permuted(&self) -> Option<PermutedPreconditioner> {
        None
    }
    /// Apply the preconditioner.
    fn apply(&self, r: &[f64], z: &mut [f64]);
    /// Short name.
    fn name(&self) -> &'static str;
    /// Refresh the numeric values for a matrix with the same pattern; returns false if the
    /// pattern differs (the caller then builds a new one).
    fn refactor(&mut self, a: &CsrMatrix) -> Result<bool, SolveError>;
}

/// A preconditioner that a solver builds from a matrix: the type parameter of the Krylov
/// solvers ([`super::Bicgstab`]`<P>`, [`super::Gmres`]`<P>`, [`super::Cg`]`<P>`). A solver kept
/// across steps calls [`Factor::factor`] once and [`Preconditioner::refactor`] afterwards, so
/// the pattern analysis (level schedules, fused factor layout) is reused while the matrix
/// pattern holds.
pub trait Factor: Preconditioner + Sized + 'static {
    /// Options of the factorisation (`()` for most; the run-time kind for
    /// [`AnyPreconditioner`]).
    type Options: Clone + std::fmt::Debug + Default + Send + Sync + 'static;
    /// Suffix in solver names (`-ilu0`; empty for the identity).
    fn suffix(options: &Self::Options) -> &'static str;
    /// Build the preconditioner for `a`.
    ///
    /// # Errors
    /// [`SolveError::Singular`] for a zero pivot; [`SolveError::NotSpd`] for a non-positive
    /// IC pivot or a non-symmetric matrix given to IC.
    fn factor(a: &CsrMatrix, options: &Self::Options) -> Result<Self, SolveError>;
    /// Build it for `a` with its factor stored as `precision` asks
    /// ([`Precision::f32_factor`]); a preconditioner whose type fixes its storage (all but
    /// [`AnyPreconditioner`]) ignores `precision`.
    ///
    /// # Errors
    /// As [`Factor::factor`].
    fn factor_with(
        a: &CsrMatrix,
        options: &Self::Options,
        precision: Precision,
    ) -> Result<Self, SolveError> {
        let _ = precision;
        Self::factor(a, options)
    }
    /// Does [`Factor::factor_with`] store an f32 factor for [`Precision::Mixed`]? Only a
    /// run-time incomplete factorisation does; a solver names itself `+mixed` only then.
    fn follows_precision(options: &Self::Options) -> bool {
        let _ = options;
        false
    }
    /// Is it ILU(0), which a Krylov solver can build and apply in a
    /// [`super::ReplicatedSystem`]'s block form ([`super::ReplicatedIlu0`])?
    fn replicates(options: &Self::Options) -> bool {
        let _ = options;
        false
    }
}

/// `Factor` for a preconditioner without options, by its suffix and constructor (the
/// incomplete factorisations for either stored scalar).
macro_rules! plain_factor {
    ($([$($generics:tt)*] $ty:ty, $suffix:expr, $build:expr, $replicates:expr;)*) => {$(
        impl<$($generics)*> Factor for $ty {
            type Options = ();
            fn suffix(_: &()) -> &'static str {
                $suffix
            }
            fn factor(a: &CsrMatrix, _: &()) -> Result<Self, SolveError> {
                $build(a)
            }
            fn replicates(_: &()) -> bool {
                $replicates
            }
        }
    )*};
}

plain_factor! {
    [] Identity, "", |_a: &CsrMatrix| Ok(Identity), false;
    [] Jacobi, "-jacobi", Jacobi::new, false;
    [T: Scalar] Ilu0<T>, "-ilu0", Ilu0::new, true;
    [T: Scalar] Ic0<T>, "-ic0", |a: &CsrMatrix| Ic0::new(a, 0.0), false;
    [T: Scalar] Mic0<T>, "-mic0", Mic0::new, false;
}

/// Modified incomplete Cholesky MIC(0) with ω = 0.99 (the projection's default
/// preconditioner; see the module docs).
#[derive(Debug)]
pub struct Mic0<T: Scalar = f64>(Ic0<T>);

/// MIC(0)'s diagonal compensation ω (measured in the module docs).
pub const MIC_OMEGA: f64 = 0.99;

impl<T: Scalar> Mic0<T> {
    /// Factor `a` (SPD), stored as `T`.
    ///
    /// # Errors
    /// As [`Ic0::new`].
    pub fn new(a: &CsrMatrix) -> Result<Self, SolveError> {
        Ok(Self(Ic0::new(a, MIC_OMEGA)?))
    }
}

impl<T: Scalar> Preconditioner for Mic0<T> {
    fn permuted(&self) -> Option<PermutedPreconditioner> {
        self.0.permuted()
    }
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        self.0.apply(r, z);
    }
    fn name(&self) -> &'static str {
        self.0.name()
    }
    fn refactor(&mut self, a: &CsrMatrix) -> Result<bool, SolveError> {
        self.0.refactor(a)
    }
}

/// A built-in preconditioner chosen at run time (scene files, `codim solve`): the
/// [`Factor`] whose options are a [`PreconditionerKind`].
pub struct AnyPreconditioner(Box<dyn Preconditioner>);

impl Preconditioner for AnyPreconditioner {
    fn permuted(&self) -> Option<PermutedPreconditioner> {
        self.0.permuted()
    }
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        self.0.apply(r, z);
    }
    fn name(&self) -> &'static str {
        self.0.name()
    }
    fn refactor(&mut self, a: &CsrMatrix) -> Result<bool, SolveError> {
        self.0.refactor(a)
    }
}

impl Factor for AnyPreconditioner {
    type Options = PreconditionerKind;
    fn suffix(kind: &PreconditionerKind) -> &'static str {
        kind.suffix()
    }
    fn factor(a: &CsrMatrix, kind: &PreconditionerKind) -> Result<Self, SolveError> {
        Ok(Self(kind.build(a)?))
    }
    fn factor_with(
        a: &CsrMatrix,
        kind: &PreconditionerKind,
        precision: Precision,
    ) -> Result<Self, SolveError> {
        Ok(Self(kind.build_with(a, precision)?))
    }
    fn follows_precision(kind: &PreconditionerKind) -> bool {
        kind.has_factor()
    }
    fn replicates(kind: &PreconditionerKind) -> bool {
        *kind == PreconditionerKind::Ilu0
    }
}

/// Which preconditioner.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub enum PreconditionerKind {
    /// `M = I`.
    #[default]
    Identity,
    /// `M = diag(A)`.
    Jacobi,
    /// Incomplete LU with zero fill.
    Ilu0,
    /// Incomplete Cholesky with zero fill (SPD).
    Ic0,
    /// Modified incomplete Cholesky (SPD, diagonal compensation ω = 0.99).
    Mic0,
}

impl PreconditionerKind {
    /// Suffix used in solver names.
    pub fn suffix(self) -> &'static str {
        match self {
            PreconditionerKind::Identity => "",
            PreconditionerKind::Jacobi => "-jacobi",
            PreconditionerKind::Ilu0 => "-ilu0",
            PreconditionerKind::Ic0 => "-ic0",
            PreconditionerKind::Mic0 => "-mic0",
        }
    }

    /// Build it for `a`.
    ///
    /// # Errors
    /// [`SolveError::Singular`] for a zero pivot; [`SolveError::NotSpd`] for a non-positive
    /// IC pivot.
    pub fn build(self, a: &CsrMatrix) -> Result<Box<dyn Preconditioner>, SolveError> {
        self.build_in::<f64>(a)
    }

    /// Is it an incomplete factorisation (whose factor [`Precision`] can store in f32)?
    pub fn has_factor(self) -> bool {
        matches!(
            self,
            PreconditionerKind::Ilu0 | PreconditionerKind::Ic0 | PreconditionerKind::Mic0
        )
    }

    /// Build it for `a`, an incomplete factor stored in f32 where `precision` says so
    /// (the identity and Jacobi store no factor worth rounding).
    ///
    /// # Errors
    /// As [`PreconditionerKind::build`].
    pub fn build_with(
        self,
        a: &CsrMatrix,
        precision: Precision,
    ) -> Result<Box<dyn Preconditioner>, SolveError> {
        if precision.f32_factor() && self.has_factor() {
            self.build_in::<f32>(a)
        } else {
            self.build_in::<f64>(a)
        }
    }

    fn build_in<T: Scalar>(self, a: &CsrMatrix) -> Result<Box<dyn Preconditioner>, SolveError> {
        Ok(match self {
            PreconditionerKind::Identity => Box::new(Identity),
            PreconditionerKind::Jacobi => Box::new(Jacobi::new(a)?),
            PreconditionerKind::Ilu0 => Box::new(Ilu0::<T>::new(a)?),
            PreconditionerKind::Ic0 => Box::new(Ic0::<T>::new(a, 0.0)?),
            PreconditionerKind::Mic0 => Box::new(Mic0::<T>::new(a)?),
        })
    }
}

/// `M = I`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Identity;

impl Preconditioner for Identity {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        super::vector::copy(r, z);
    }
    fn name(&self) -> &'static str {
        "identity"
    }
    fn refactor(&mut self, _a: &CsrMatrix) -> Result<bool, SolveError> {
        Ok(true)
    }
}

/// `M = diag(A)`.
#[derive(Debug, Clone)]
pub struct Jacobi {
    inv_diag: Vec<f64>,
}

impl Jacobi {
    /// # Errors
    /// [`SolveError::Singular`] for a zero diagonal entry.
    pub fn new(a: &CsrMatrix) -> Result<Self, SolveError> {
        let d = a.diagonal();
        if let Some(i) = d.iter().position(|&v| v == 0.0) {
            return Err(SolveError::Singular {
                detail: format!("zero diagonal entry in row {i} (Jacobi)"),
            });
        }
        Ok(Self {
            inv_diag: d.iter().map(|v| 1.0 / v).collect(),
        })
    }
}

impl Preconditioner for Jacobi {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        z.par_chunks_mut(super::vector::CHUNK)
            .zip(r.par_chunks(super::vector::CHUNK))
            .zip(self.inv_diag.par_chunks(super::vector::CHUNK))
            .for_each(|((z, r), d)| {
                for i in 0..z.len() {
                    z[i] = r[i] * d[i];
                }
            });
    }
    fn name(&self) -> &'static str {
        "jacobi"
    }
    fn refactor(&mut self, a: &CsrMatrix) -> Result<bool, SolveError> {
        *self = Self::new(a)?;
        Ok(true)
    }
}

/// The mean level width (rows per level) from which ILU/IC sweeps run level-ordered on all
/// threads instead of serially in natural order. Measured on the droplet collision's coupled
/// systems (docs/performance/linear-solvers.md): at 64³ (mean width 113) the level-ordered
/// BiCGSTAB-ILU(0) solve took 0.81 s against 2.2 s serial; at 32³ (width below 64) 0.18 s
/// against 0.15 s.
const LEVEL_WIDTH: f64 = 64.0;

/// The mean width of `L`'s levels from which the factor itself runs level by level on all
/// threads (each row's work is a few hundred to a few thousand products, against a barrier of
/// about a microsecond): the particle block of the 64³ droplet collision has 780 levels of 34
/// rows.
const FACTOR_WIDTH: f64 = 8.0;

/// Level schedule of a triangular sweep: rows grouped by dependency depth.
#[derive(Debug, Clone)]
struct Levels {
    /// Rows in level order.
    rows: Vec<u32>,
    /// Level boundaries into `rows`.
    bounds: Vec<usize>,
}

impl Levels {
    fn mean_width(&self) -> f64 {
        self.rows.len() as f64 / (self.bounds.len() - 1).max(1) as f64
    }
}

/// An [`Ilu0`]'s storage seen from outside: `A`'s pattern, `L` below and `U` above the
/// diagonal in `lu`, the diagonal's positions, `1/u_ii`, and the fused level-ordered copy when
/// there is one.
pub(super) struct IluParts<'a, T: Scalar> {
    pub(super) indptr: &'a [usize],
    pub(super) indices: &'a [u32],
    pub(super) lu: &'a [T],
    pub(super) diag: &'a [usize],
    pub(super) inv_diag: &'a [f64],
    pub(super) fused: Option<&'a LevelLu<T>>,
}

/// ILU(0) factors: `L` (strict lower, unit diagonal implied) and `U` (strict upper) in `A`'s
/// pattern, and `1/u_ii`; computed in f64, the off-diagonal factor stored as `T` (f64 by
/// default; `1/u_ii` stays f64).
#[derive(Debug)]
pub struct Ilu0<T: Scalar = f64> {
    n: usize,
    /// Pattern of `A` (to detect a pattern change).
    indptr: Vec<usize>,
    indices: Vec<u32>,
    /// Factor values in `A`'s pattern (L below the diagonal, U on and above).
    lu: Vec<T>,
    /// Position of the diagonal in each row.
    diag: Vec<usize>,
    inv_diag: Vec<f64>,
    lower: Levels,
    upper: Levels,
    /// Level-ordered copies of L and U for the parallel sweep (built when it pays).
    tri: Option<(LevelTri<T>, LevelTri<T>)>,
    /// Fused level-ordered factor for structurally symmetric patterns (shared with the
    /// [`PermutedPreconditioner`] a solver may hold).
    fused: Option<Arc<LevelLu<T>>>,
    /// Scratch for the intermediate `y = L⁻¹ r` of the parallel sweep.
    ybuf: std::sync::Mutex<Vec<f64>>,
    /// MIC ω (0 = plain ILU(0)/IC(0)).
    omega: f64,
    /// The mean level width from which the sweeps run level-ordered ([`LEVEL_WIDTH`]).
    min_width: f64,
    /// Applied three components at a time through [`Ilu0::parts`], which has only the fused
    /// level-ordered form: the separate L and U schedules of a non-symmetric pattern would
    /// go unused and are not built.
    three_wide: bool,
    spd: bool,
    structurally_symmetric: bool,
}

impl<T: Scalar> Ilu0<T> {
    /// Factor `a` (square, with a stored non-zero diagonal).
    ///
    /// # Errors
    /// [`SolveError::Singular`] for a missing or zero pivot.
    pub fn new(a: &CsrMatrix) -> Result<Self, SolveError> {
        Self::with_options(a, 0.0, false)
    }

    /// ILU(0) of a block applied to three components at once ([`super::ReplicatedIlu0`]):
    /// a row's sweep does three rows' work, so its levels run in parallel from a third of
    /// the usual width.
    pub(super) fn for_three_components(a: &CsrMatrix) -> Result<Self, SolveError> {
        Self::with_width(a, 0.0, false, LEVEL_WIDTH / 3.0, true)
    }

    fn with_options(a: &CsrMatrix, omega: f64, spd: bool) -> Result<Self, SolveError> {
        Self::with_width(a, omega, spd, LEVEL_WIDTH, false)
    }

    fn with_width(
        a: &CsrMatrix,
        omega: f64,
        spd: bool,
        min_width: f64,
        three_wide: bool,
    ) -> Result<Self, SolveError> {
        let n = a.nrows();
        if a.ncols() != n {
            return Err(SolveError::Dimension {
                rows: n,
                cols: a.ncols(),
                rhs: 0,
                x: 0,
            });
        }
        let mut diag = Vec::with_capacity(n);
        for i in 0..n {
            let (c, _) = a.row(i);
            match c.binary_search(&(i as u32)) {
                Ok(k) => diag.push(a.indptr[i] + k),
                Err(_) => {
                    return Err(SolveError::Singular {
                        detail: format!("row {i} has no stored diagonal entry (ILU(0) needs one)"),
                    })
                }
            }
        }
        let lower = schedule(a, &diag, true);
        let structurally_symmetric = a.is_structurally_symmetric();
        // The fused parallel sweep reuses L's schedule for U on symmetric patterns.
        let upper = if structurally_symmetric || three_wide {
            Levels {
                rows: Vec::new(),
                bounds: vec![0, 0],
            }
        } else {
            schedule(a, &diag, false)
        };
        let mut me = Self {
            n,
            indptr: a.indptr.clone(),
            indices: a.indices.clone(),
            lu: Vec::new(),
            diag,
            inv_diag: vec![0.0; n],
            lower,
            upper,
            tri: None,
            fused: None,
            ybuf: std::sync::Mutex::new(Vec::new()),
            omega,
            spd,
            structurally_symmetric,
            min_width,
            three_wide,
        };
        me.factor(a)?;
        me.build_tri();
        Ok(me)
    }

    fn factor(&mut self, a: &CsrMatrix) -> Result<(), SolveError> {
        let n = self.n;
        // In f64 whatever is stored, rounded once at the end. Taking the last factor's
        // values reuses their allocation when `T` is f64 (the maps collect in place).
        let mut work = std::mem::take(&mut self.lu)
            .into_iter()
            .map(T::widen)
            .collect::<Vec<f64>>();
        work.clear();
        work.extend_from_slice(&a.values);
        let threads = rayon::current_num_threads();
        let lu = SyncPtr(work.as_mut_ptr());
        let inv = SyncPtr(self.inv_diag.as_mut_ptr());
        if threads > 1 && self.lower.mean_width() >= FACTOR_WIDTH {
            // Rows of one level of L's schedule depend only on rows of earlier levels: each
            // thread factors its share of a level, with a barrier between levels. Every row
            // takes the same operations in the same order as in the serial loop, so the
            // factor is the same bit for bit; of the rows that fail, the first is reported,
            // as the serial loop would.
            let scratch: Vec<std::sync::Mutex<Vec<usize>>> = (0..threads)
                .map(|_| std::sync::Mutex::new(vec![usize::MAX; n]))
                .collect();
            let failed = std::sync::Mutex::new(None::<(usize, SolveError)>);
            super::trisolve::run_sweeps_on(&self.lower.bounds, &[false], |t, _, k| {
                let i = self.lower.rows[k] as usize;
                let mut pos = scratch[t].lock().unwrap_or_else(|e| e.into_inner());
                // SAFETY: row `i` writes its own entries and `inv_diag[i]` alone, and reads
                // rows of earlier levels, finished before the last barrier.
                if let Err(e) = unsafe { self.factor_row(i, lu, inv, &mut pos) } {
                    let mut f = failed.lock().unwrap_or_else(|e| e.into_inner());
                    if f.as_ref().is_none_or(|(j, _)| i < *j) {
                        *f = Some((i, e));
                    }
                }
            });
            if let Some((_, e)) = failed.into_inner().unwrap_or_else(|e| e.into_inner()) {
                return Err(e);
            }
        } else {
            let mut pos = vec![usize::MAX; n];
            for i in 0..n {
                // SAFETY: one thread, rows in order.
                unsafe { self.factor_row(i, lu, inv, &mut pos)? };
            }
        }
        self.lu = work.into_iter().map(T::narrow).collect();
        Ok(())
    }

    /// Row `i` of the ILU(0) (IKJ order, Saad Alg. 10.4), in place in `lu` (the pattern's
    /// values, rows before `i` in `L`'s dependencies already factored), with `1/u_ii` written
    /// to `inv_diag[i]`; `pos` is scratch of `n` entries, `usize::MAX` on entry and on return.
    ///
    /// # Safety
    /// `lu` and `inv_diag` point to this factor's values and `n` inverse pivots; no other
    /// thread writes row `i` or reads it while it is factored, nor writes the rows it reads.
    unsafe fn factor_row(
        &self,
        i: usize,
        lu: SyncPtr,
        inv_diag: SyncPtr,
        pos: &mut [usize],
    ) -> Result<(), SolveError> {
        let (ip, idx, diag) = (&self.indptr, &self.indices, &self.diag);
        let lu = lu.ptr();
        let (s, e) = (ip[i], ip[i + 1]);
        for p in s..e {
            pos[idx[p] as usize] = p;
        }
        let a_ii = *lu.add(diag[i]);
        let mut dropped = 0.0;
        for p in s..diag[i] {
            let k = idx[p] as usize;
            let lik = *lu.add(p) / *lu.add(diag[k]);
            *lu.add(p) = lik;
            for q in diag[k] + 1..ip[k + 1] {
                let j = idx[q] as usize;
                let upd = lik * *lu.add(q);
                match pos[j] {
                    usize::MAX => dropped += upd,
                    t => *lu.add(t) -= upd,
                }
            }
        }
        for p in s..e {
            pos[idx[p] as usize] = usize::MAX;
        }
        if self.omega != 0.0 {
            *lu.add(diag[i]) -= self.omega * dropped;
            if *lu.add(diag[i]) < 0.25 * a_ii {
                *lu.add(diag[i]) = a_ii;
            }
        }
        let d = *lu.add(diag[i]);
        if self.spd && !(d > 0.0) {
            return Err(SolveError::NotSpd {
                solver: "ic0".into(),
                detail: format!("pivot {d:e} ≤ 0 in row {i}"),
            });
        }
        if d == 0.0 || !d.is_finite() {
            return Err(SolveError::Singular {
                detail: format!("zero or non-finite ILU(0) pivot in row {i}"),
            });
        }
        *inv_diag.ptr().add(i) = 1.0 / d;
        Ok(())
    }

    /// Build (or refill) the level-ordered factors when levels are wide enough to share.
    fn build_tri(&mut self) {
        if self.lower.mean_width() < self.min_width
            || (self.three_wide && !self.structurally_symmetric)
        {
            return;
        }
        if self.structurally_symmetric {
            let view = FactorView {
                indptr: &self.indptr,
                indices: &self.indices,
                lu: &self.lu,
                diag: &self.diag,
                inv_diag: &self.inv_diag,
            };
            match self.fused.as_mut().and_then(Arc::get_mut) {
                Some(f) => f.refill(&view),
                None => {
                    self.fused = Some(Arc::new(LevelLu::build(
                        self.lower.rows.clone(),
                        self.lower.bounds.clone(),
                        &view,
                    )))
                }
            }
            return;
        }
        let (ip, idx, lu, diag) = (&self.indptr, &self.indices, &self.lu, &self.diag);
        let lower = |i: usize| (ip[i]..diag[i]).map(move |p| (idx[p] as usize, lu[p]));
        let upper = |i: usize| (diag[i] + 1..ip[i + 1]).map(move |p| (idx[p] as usize, lu[p]));
        match self.tri.as_mut() {
            Some((l, u)) => {
                l.refill(lower, None);
                u.refill(upper, Some(&self.inv_diag));
            }
            None => {
                let l = LevelTri::new(
                    self.lower.rows.clone(),
                    self.lower.bounds.clone(),
                    lower,
                    None,
                );
                let u = LevelTri::new(
                    self.upper.rows.clone(),
                    self.upper.bounds.clone(),
                    upper,
                    Some(&self.inv_diag),
                );
                self.tri = Some((l, u));
            }
        }
    }

    /// The factor's storage, for a solver that applies it in another form
    /// ([`super::replicated`]).
    pub(super) fn parts(&self) -> IluParts<'_, T> {
        IluParts {
            indptr: &self.indptr,
            indices: &self.indices,
            lu: &self.lu,
            diag: &self.diag,
            inv_diag: &self.inv_diag,
            fused: self.fused.as_deref(),
        }
    }

    fn same_pattern(&self, a: &CsrMatrix) -> bool {
        a.nrows() == self.n && a.indptr == self.indptr && a.indices == self.indices
    }

    /// Forward then backward sweep.
    fn sweep(&self, r: &[f64], z: &mut [f64]) {
        if let Some(f) = self
            .fused
            .as_ref()
            .filter(|_| rayon::current_num_threads() > 1)
        {
            f.solve(r, z);
            return;
        }
        if let Some((l, u)) = self
            .tri
            .as_ref()
            .filter(|_| rayon::current_num_threads() > 1)
        {
            let mut y = self.ybuf.lock().unwrap_or_else(|e| e.into_inner());
            y.resize(r.len(), 0.0);
            l.solve(r, &mut y);
            u.solve(&y, z);
            return;
        }
        let ip = &self.indptr;
        let idx = &self.indices;
        let lu = &self.lu;
        let diag = &self.diag;
        let zp = SyncPtr(z.as_mut_ptr());
        // L y = r (unit diagonal), y stored in z.
        run_natural(self.n, true, |i| {
            let mut acc = r[i];
            for p in ip[i]..diag[i] {
                // SAFETY: z[j] for j < i in an earlier level is final; z[i] is written by
                // this row only.
                acc -= lu[p].widen() * unsafe { *zp.ptr().add(idx[p] as usize) };
            }
            unsafe { *zp.ptr().add(i) = acc };
        });
        // U z = y.
        run_natural(self.n, false, |i| {
            let mut acc = unsafe { *zp.ptr().add(i) };
            for p in diag[i] + 1..ip[i + 1] {
                acc -= lu[p].widen() * unsafe { *zp.ptr().add(idx[p] as usize) };
            }
            unsafe { *zp.ptr().add(i) = acc * self.inv_diag[i] };
        });
    }
}

/// Run `f(row)` serially in natural order (forward for `L`, backward for `U`), which streams
/// through memory. The parallel path is [`LevelTri`].
fn run_natural<F: Fn(usize)>(n: usize, forward: bool, f: F) {
    if forward {
        (0..n).for_each(f);
    } else {
        (0..n).rev().for_each(f);
    }
}

/// Level schedule of the lower (or upper) sweep of `a`'s pattern.
fn schedule(a: &CsrMatrix, diag: &[usize], lower: bool) -> Levels {
    let n = a.nrows();
    let mut level = vec![0u32; n];
    let mut max = 0;
    let order: Box<dyn Iterator<Item = usize>> = if lower {
        Box::new(0..n)
    } else {
        Box::new((0..n).rev())
    };
    for i in order {
        let range = if lower {
            a.indptr[i]..diag[i]
        } else {
            diag[i] + 1..a.indptr[i + 1]
        };
        let l = range
            .map(|p| level[a.indices[p] as usize] + 1)
            .max()
            .unwrap_or(0);
        level[i] = l;
        max = max.max(l);
    }
    let nl = max as usize + 1;
    let mut count = vec![0usize; nl + 1];
    for &l in &level {
        count[l as usize + 1] += 1;
    }
    for k in 0..nl {
        count[k + 1] += count[k];
    }
    let bounds = count.clone();
    let mut rows = vec![0u32; n];
    let mut fill = count;
    let order: Box<dyn Iterator<Item = usize>> = if lower {
        Box::new(0..n)
    } else {
        Box::new((0..n).rev())
    };
    for i in order {
        let l = level[i] as usize;
        rows[fill[l]] = i as u32;
        fill[l] += 1;
    }
    Levels { rows, bounds }
}

impl<T: Scalar> Preconditioner for Ilu0<T> {
    fn permuted(&self) -> Option<PermutedPreconditioner> {
        self.fused.as_ref().map(|f| PermutedPreconditioner {
            lu: Arc::clone(f) as Arc<dyn LevelSolve>,
            name: self.name(),
        })
    }
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        self.sweep(r, z);
    }
    fn name(&self) -> &'static str {
        if self.spd {
            if self.omega != 0.0 {
                "mic0"
            } else {
                "ic0"
            }
        } else {
            "ilu0"
        }
    }
    fn refactor(&mut self, a: &CsrMatrix) -> Result<bool, SolveError> {
        if !self.same_pattern(a) {
            return Ok(false);
        }
        self.factor(a)?;
        self.build_tri();
        Ok(true)
    }
}

/// An ILU(0)/IC(0) factor acting in its level-ordered numbering (see
/// [`Preconditioner::permuted`]).
pub struct PermutedPreconditioner {
    lu: Arc<dyn LevelSolve>,
    name: &'static str,
}

impl PermutedPreconditioner {
    /// `order[k]` is the original index of permuted position `k`.
    pub fn order(&self) -> &[u32] {
        self.lu.order()
    }
}

impl Preconditioner for PermutedPreconditioner {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        self.lu.solve_permuted(r, z);
    }
    fn name(&self) -> &'static str {
        self.name
    }
    fn refactor(&mut self, _a: &CsrMatrix) -> Result<bool, SolveError> {
        Ok(false)
    }
}

/// IC(0) / MIC(0): ILU(0) of a symmetric matrix (`L D Lᵀ`) with a positive-pivot check.
#[derive(Debug)]
pub struct Ic0<T: Scalar = f64>(Ilu0<T>);

impl<T: Scalar> Ic0<T> {
    /// `omega` = 0 for IC(0), 0.99 for MIC(0).
    ///
    /// # Errors
    /// [`SolveError::NotSpd`] for a non-positive pivot or a non-symmetric matrix.
    pub fn new(a: &CsrMatrix, omega: f64) -> Result<Self, SolveError> {
        if !a.is_symmetric(1e-12) {
            return Err(SolveError::NotSpd {
                solver: "ic0".into(),
                detail: "the matrix is not symmetric".into(),
            });
        }
        Ok(Self(Ilu0::with_options(a, omega, true)?))
    }
}

impl<T: Scalar> Preconditioner for Ic0<T> {
    fn permuted(&self) -> Option<PermutedPreconditioner> {
        self.0.permuted()
    }
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        self.0.sweep(r, z);
    }
    fn name(&self) -> &'static str {
        self.0.name()
    }
    fn refactor(&mut self, a: &CsrMatrix) -> Result<bool, SolveError> {
        self.0.refactor(a)
    }
}
