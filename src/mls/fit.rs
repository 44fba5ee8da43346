//! The per-particle MLS fit (paper eq. 5, 30–34, App. B) with its fallbacks.
//!
//! Local coordinates `ξ_q = Rᵀ (x_q − x_p)`; the fit is on the `D = 3 − C` tangent coordinates,
//! scaled by `1/h` so that `BᵀWB` is well conditioned for every degree. The normal equations
//! `(BᵀWB) β = BᵀW s` give `β = H s` with `H = (BᵀWB)⁻¹ BᵀW`. Only the rows of `H` that
//! evaluate the value, the first and the second derivatives at `ξ = 0` are formed
//! ([`DerivativeRows`]): one set per particle, reused for every field on that neighbourhood.
//!
//! # Fallbacks (the paper claims `BᵀWB` is never singular; it is, for < 6 or collinear
//! neighbours)
//! The normal matrix is factored by Cholesky; it is rank deficient when a pivot falls below
//! [`FitParams::rank_tol`] times the largest diagonal entry, or when there are fewer
//! neighbours than basis terms. Then, in order:
//! 1. the next lower degree is tried, down to 2 (the lowest that has a Laplacian), then 1;
//! 2. a codim-1 particle whose neighbours lie on a line is fitted as a curve (1-D fit along
//!    `b1`), with status [`FitStatus::Curve`];
//! 3. a particle with no usable neighbour ([`FitStatus::Isolated`]) gets all-zero derivative
//!    rows: its gradient and Laplacian are 0, its value row is the identity on itself.
//!
//! Nothing here can produce a NaN from finite input: non-finite positions are rejected by
//! the caller ([`super::MlsError::NonFinitePosition`]).

use super::basis::{BasisTerms, Derivative, Monomials, MAX_TERMS};

/// Status of one particle's fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub enum FitStatus {
    /// Fitted at the requested degree.
    Full {
        /// Degree used.
        degree: usize,
    },
    /// Fitted at a lower degree than requested (too few or degenerate neighbours).
    Reduced {
        /// Degree used.
        degree: usize,
    },
    /// A codim-1 particle fitted as a curve along `b1` (collinear neighbourhood).
    Curve {
        /// Degree used.
        degree: usize,
    },
    /// No usable neighbourhood: zero gradient and Laplacian.
    #[default]
    Isolated,
}

impl FitStatus {
    /// Degree of the fit (0 for isolated).
    pub fn degree(&self) -> usize {
        match *self {
            FitStatus::Full { degree }
            | FitStatus::Reduced { degree }
            | FitStatus::Curve { degree } => degree,
            FitStatus::Isolated => 0,
        }
    }
    /// True unless the fit is at the requested degree on the requested dimension.
    pub fn is_fallback(&self) -> bool {
        !matches!(self, FitStatus::Full { .. })
    }
}

/// Tunables of the fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitParams {
    /// Relative pivot tolerance of the Cholesky factor of the scaled `BᵀWB` (dimensionless).
    /// A pivot `L_ii² < rank_tol · max_i A_ii` marks the system rank deficient.
    pub rank_tol: f64,
}

impl Default for FitParams {
    fn default() -> Self {
        Self { rank_tol: 1e-10 }
    }
}

/// Evaluation rows of `H` at the stencil centre, in physical units:
/// `value[q]`, `d1[k][q] = ∂_k` (1/m) and `d2[(k,l)][q] = ∂_k∂_l` (1/m²) for `k ≤ l`.
#[derive(Debug, Clone, Default)]
pub struct DerivativeRows {
    /// Tangent dimension actually fitted (1 or 2; 0 if isolated).
    pub dim: usize,
    /// Row for the fitted value.
    pub value: Vec<f64>,
    /// Rows for `∂_1`, `∂_2` (only `dim` of them used).
    pub d1: [Vec<f64>; 2],
    /// Rows for `∂_11`, `∂_12`, `∂_22` (1-D: only `∂_11`).
    pub d2: [Vec<f64>; 3],
}

impl DerivativeRows {
    fn reset(&mut self, n: usize) {
        for v in std::iter::once(&mut self.value)
            .chain(self.d1.iter_mut())
            .chain(self.d2.iter_mut())
        {
            v.clear();
            v.resize(n, 0.0);
        }
    }

    /// Index into `d2` of `∂_k∂_l`.
    pub fn d2_index(dim: usize, k: usize, l: usize) -> usize {
        if dim == 1 {
            0
        } else {
            match (k.min(l), k.max(l)) {
                (0, 0) => 0,
                (0, 1) => 1,
                _ => 2,
            }
        }
    }

    /// Apply a row to neighbour values `s` (aligned with the neighbour list).
    pub fn apply(row: &[f64], s: impl Iterator<Item = f64>) -> f64 {
        row.iter().zip(s).map(|(w, v)| w * v).sum()
    }
}

/// Reusable scratch space for [`fit_rows`] (no allocation per particle in steady state).
#[derive(Debug, Clone, Default)]
pub struct FitWorkspace {
    basis: Vec<f64>,
}

/// One least-squares problem: local coordinates and weights of a neighbourhood.
#[derive(Debug, Clone, Copy)]
pub struct FitInput<'a> {
    /// Tangent dimension to fit on (1 or 2).
    pub dim: usize,
    /// Local coordinates `ξ_q` (m); the first `dim` are the fit's variables.
    pub coords: &'a [[f64; 3]],
    /// MLS weights `Ψ_q`, aligned with `coords`.
    pub w: &'a [f64],
    /// Support radius `h` (m), the coordinate scale.
    pub h: f64,
    /// Requested basis (the fit may fall back to monomials of lower degree).
    pub basis: &'a dyn BasisTerms,
}

/// Fit the derivative rows of `input`, writing into `out`. Returns the degree used, or
/// `None` if not even a linear fit is possible on `dim` coordinates. The requested basis is
/// tried first, then the monomials of each lower degree down to 1.
pub fn fit_rows(
    input: &FitInput<'_>,
    params: &FitParams,
    ws: &mut FitWorkspace,
    out: &mut DerivativeRows,
) -> Option<usize> {
    let requested = input.basis.degree();
    let usable = input.w.iter().filter(|&&v| v > 0.0).count();
    for deg in (1..=requested).rev() {
        let fallback = Monomials(deg);
        let basis: &dyn BasisTerms = if deg == requested {
            input.basis
        } else {
            &fallback
        };
        if usable < basis.terms(input.dim) {
            continue;
        }
        if fit_with(input, basis, params, ws, out) {
            return Some(deg);
        }
    }
    None
}

/// The normal matrix `A = Σ w_q P(u_q) P(u_q)ᵀ` on scaled coordinates `u = ξ/h` (lower
/// triangle, row-major `m × m`), with the basis values of every neighbour kept in `ws`.
fn normal_matrix(
    input: &FitInput<'_>,
    basis: &dyn BasisTerms,
    ws: &mut FitWorkspace,
) -> [f64; MAX_TERMS * MAX_TERMS] {
    let (dim, coords, w) = (input.dim, input.coords, input.w);
    let m = basis.terms(dim);
    let n = coords.len();
    let inv_h = 1.0 / input.h;
    ws.basis.clear();
    ws.basis.resize(n * m, 0.0);
    let mut a = [0.0f64; MAX_TERMS * MAX_TERMS];
    let mut p = [0.0; MAX_TERMS];
    for q in 0..n {
        let u = [coords[q][0] * inv_h, coords[q][1] * inv_h];
        basis.eval(dim, &u[..dim], &mut p[..m]);
        ws.basis[q * m..(q + 1) * m].copy_from_slice(&p[..m]);
        let wq = w[q];
        if wq == 0.0 {
            continue;
        }
        for i in 0..m {
            let wi = wq * p[i];
            for j in 0..=i {
                a[i * m + j] += wi * p[j];
            }
        }
    }
    a
}

/// In-place Cholesky `A = L Lᵀ` of the `m × m` lower triangle with the relative pivot test;
/// false when rank deficient (or not finite).
fn cholesky(a: &mut [f64; MAX_TERMS * MAX_TERMS], m: usize, rank_tol: f64) -> bool {
    let max_diag = (0..m).map(|i| a[i * m + i]).fold(0.0, f64::max);
    if !(max_diag > 0.0) || !max_diag.is_finite() {
        return false;
    }
    for j in 0..m {
        let mut d = a[j * m + j];
        for k in 0..j {
            d -= a[j * m + k] * a[j * m + k];
        }
        if !(d > rank_tol * max_diag) {
            return false;
        }
        let ljj = d.sqrt();
        a[j * m + j] = ljj;
        for i in j + 1..m {
            let mut v = a[i * m + j];
            for k in 0..j {
                v -= a[i * m + k] * a[j * m + k];
            }
            a[i * m + j] = v / ljj;
        }
    }
    true
}

/// `c = A⁻¹ d` with the factor `L` of [`cholesky`]: forward (`L y = d`), then backward
/// (`Lᵀ c = y`).
fn cholesky_solve(
    a: &[f64; MAX_TERMS * MAX_TERMS],
    m: usize,
    d: &[f64; MAX_TERMS],
) -> [f64; MAX_TERMS] {
    let mut c = [0.0; MAX_TERMS];
    for i in 0..m {
        let mut v = d[i];
        for k in 0..i {
            v -= a[i * m + k] * c[k];
        }
        c[i] = v / a[i * m + i];
    }
    for i in (0..m).rev() {
        let mut v = c[i];
        for k in i + 1..m {
            v -= a[k * m + i] * c[k];
        }
        c[i] = v / a[i * m + i];
    }
    c
}

/// The derivatives to read off, with the slot they go to and their physical scale (`1/h` per
/// derivative order).
fn targets(dim: usize, degree: usize, inv_h: f64) -> ([(Derivative, f64, Slot); 6], usize) {
    let mut t = [(Derivative::Value, 1.0, Slot::Value); 6];
    let mut nt = 1;
    for k in 0..dim {
        t[nt] = (Derivative::First(k), inv_h, Slot::D1(k));
        nt += 1;
    }
    if degree >= 2 {
        for k in 0..dim {
            for l in k..dim {
                t[nt] = (
                    Derivative::Second(k, l),
                    inv_h * inv_h,
                    Slot::D2(DerivativeRows::d2_index(dim, k, l)),
                );
                nt += 1;
            }
        }
    }
    (t, nt)
}

/// Fit with one basis: the rows `scale · w_q · (A⁻¹ D P(0))ᵀ P(u_q)` of every derivative.
/// False when the normal matrix is rank deficient or a row is not finite.
fn fit_with(
    input: &FitInput<'_>,
    basis: &dyn BasisTerms,
    params: &FitParams,
    ws: &mut FitWorkspace,
    out: &mut DerivativeRows,
) -> bool {
    let (dim, w) = (input.dim, input.w);
    let n = input.coords.len();
    let m = basis.terms(dim);
    let inv_h = 1.0 / input.h;
    let mut a = normal_matrix(input, basis, ws);
    if !cholesky(&mut a, m, params.rank_tol) {
        return false;
    }
    let (targets, nt) = targets(dim, basis.degree(), inv_h);
    out.reset(n);
    out.dim = dim;
    let mut d = [0.0; MAX_TERMS];
    for &(deriv, scale, slot) in &targets[..nt] {
        basis.at_origin(dim, deriv, &mut d[..m]);
        let c = cholesky_solve(&a, m, &d);
        let row = match slot {
            Slot::Value => &mut out.value,
            Slot::D1(k) => &mut out.d1[k],
            Slot::D2(k) => &mut out.d2[k],
        };
        for q in 0..n {
            let pq = &ws.basis[q * m..(q + 1) * m];
            let dot: f64 = c[..m].iter().zip(pq).map(|(a, b)| a * b).sum();
            row[q] = scale * w[q] * dot;
        }
    }
    out.value
        .iter()
        .chain(out.d1.iter().flatten())
        .chain(out.d2.iter().flatten())
        .all(|v| v.is_finite())
}

#[derive(Clone, Copy)]
enum Slot {
    Value,
    D1(usize),
    D2(usize),
}

/// Sum a row against per-neighbour values (helper for tests and operators).
pub fn row_dot(row: &[f64], values: &[f64]) -> f64 {
    row.iter().zip(values).map(|(a, b)| a * b).sum()
}
