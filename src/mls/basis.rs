//! Polynomial bases for the MLS fit (paper eq. 30).
//!
//! A basis of degree `k` on `D` tangent coordinates (`D = 3 − C`: 2 for sheets, 1 for
//! filaments) holds every monomial of total degree ≤ k, ordered by degree and then
//! lexicographically, so the first terms of every basis agree with the paper's
//! `P = [1, ξ1, ξ2, ξ1², ξ1ξ2, ξ2²]` (codim 1) and `P = [1, ξ1, ξ1²]` (codim 2):
//! the value sits at index 0, `∂_k` at index `1 + k`, and the second derivatives at fixed
//! indices (see [`second_derivative_index`]) whatever the degree.

use serde::{Deserialize, Serialize};
use std::fmt::Debug;

/// Largest supported degree.
pub const MAX_DEGREE: usize = 4;
/// Largest number of terms (quartic in 2-D: 15).
pub const MAX_TERMS: usize = 15;

/// A derivative at the stencil centre that the fit reads off the fitted polynomial.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Derivative {
    /// The value `s(0)`.
    Value,
    /// `∂_k s(0)`, `k < dim`.
    First(usize),
    /// `∂_k ∂_l s(0)`, `k ≤ l < dim`.
    Second(usize, usize),
}

/// The terms of a polynomial basis, object-safe: what the fit (paper eq. 5, 30–34) needs.
///
/// # Requirements
/// `terms(dim) ≤ MAX_TERMS`; term 0 is what a constant field projects on (the fit reproduces
/// constants); for `dim` 1 and 2 the terms span every polynomial of total degree ≤ `degree()`
/// (so that the fit reproduces them exactly), and [`BasisTerms::at_origin`] is exact for them.
/// Every [`PolyBasis`] implements it.
pub trait BasisTerms: Send + Sync + Debug {
    /// Total degree `k`.
    fn degree(&self) -> usize;
    /// Number of terms on `dim` (1 or 2) tangent coordinates.
    fn terms(&self, dim: usize) -> usize;
    /// Evaluate the terms at `xi` (length `dim`, coordinates scaled by `1/h`) into
    /// `out[..terms(dim)]`.
    fn eval(&self, dim: usize, xi: &[f64], out: &mut [f64]);
    /// `out[i] = D P_i(0)` for the derivative `d` of every term at the origin (scaled
    /// coordinates), `out[..terms(dim)]`.
    fn at_origin(&self, dim: usize, d: Derivative, out: &mut [f64]);
}

/// A polynomial basis, generic over the tangent dimension `D` at run time (1 or 2), as a type
/// parameter of the MLS operators. The defaults are the monomials of total degree ≤ `DEGREE`
/// ordered as in the module docs; a basis of one's own overrides [`PolyBasis::eval`] and
/// [`PolyBasis::at_origin`] (e.g. Legendre polynomials, or another order).
pub trait PolyBasis: Copy + Send + Sync + Debug + Default + 'static {
    /// Total degree `k` of the basis.
    const DEGREE: usize;
    /// A short name for tables and CLIs.
    const NAME: &'static str;
    /// Number of terms on `dim` tangent coordinates.
    fn terms(dim: usize) -> usize {
        term_count(dim, Self::DEGREE)
    }
    /// Evaluate the terms at `xi` into `out[..terms(dim)]` ([`BasisTerms::eval`]).
    fn eval(dim: usize, xi: &[f64], out: &mut [f64]) {
        eval_monomials(dim, Self::DEGREE, xi, out);
    }
    /// Derivatives of the terms at the origin ([`BasisTerms::at_origin`]).
    fn at_origin(dim: usize, d: Derivative, out: &mut [f64]) {
        monomials_at_origin(dim, Self::DEGREE, d, out);
    }
}

impl<B: PolyBasis> BasisTerms for B {
    fn degree(&self) -> usize {
        B::DEGREE
    }
    fn terms(&self, dim: usize) -> usize {
        B::terms(dim)
    }
    fn eval(&self, dim: usize, xi: &[f64], out: &mut [f64]) {
        B::eval(dim, xi, out);
    }
    fn at_origin(&self, dim: usize, d: Derivative, out: &mut [f64]) {
        B::at_origin(dim, d, out);
    }
}

/// The monomials of total degree ≤ `.0` (the built-in bases, chosen at run time; the fit
/// falls back to lower degrees through it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Monomials(pub usize);

impl BasisTerms for Monomials {
    fn degree(&self) -> usize {
        self.0
    }
    fn terms(&self, dim: usize) -> usize {
        term_count(dim, self.0)
    }
    fn eval(&self, dim: usize, xi: &[f64], out: &mut [f64]) {
        eval_monomials(dim, self.0, xi, out);
    }
    fn at_origin(&self, dim: usize, d: Derivative, out: &mut [f64]) {
        monomials_at_origin(dim, self.0, d, out);
    }
}

/// Derivatives at the origin of the monomials of degree ≤ `degree` (ordered as in the module
/// docs): the value picks term 0, `∂_k` term `1 + k`, `∂_k∂_l` the term of `ξ_kξ_l` with
/// factor 2 for `k = l`.
pub fn monomials_at_origin(dim: usize, degree: usize, d: Derivative, out: &mut [f64]) {
    let m = term_count(dim, degree);
    out[..m].iter_mut().for_each(|v| *v = 0.0);
    match d {
        Derivative::Value => out[0] = 1.0,
        Derivative::First(k) => out[1 + k] = 1.0,
        Derivative::Second(k, l) => {
            let (idx, f) = second_derivative_index(dim, k, l);
            out[idx] = f;
        }
    }
}

macro_rules! basis {
    ($(#[$m:meta])* $name:ident, $deg:expr, $s:expr) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
        pub struct $name;
        impl PolyBasis for $name {
            const DEGREE: usize = $deg;
            const NAME: &'static str = $s;
        }
    };
}

basis!(
    /// Degree 1: value and gradient only (no Laplacian).
    Linear, 1, "linear");
basis!(
    /// Degree 2: the paper's basis (6 terms in 2-D, 3 in 1-D).
    Quadratic, 2, "quadratic");
basis!(
    /// Degree 3 (10 terms in 2-D, 4 in 1-D).
    Cubic, 3, "cubic");
basis!(
    /// Degree 4 (15 terms in 2-D, 5 in 1-D).
    Quartic, 4, "quartic");

/// Runtime choice of basis (CLI, scene files).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum BasisKind {
    /// [`Linear`].
    Linear,
    /// [`Quadratic`] (the paper's).
    #[default]
    Quadratic,
    /// [`Cubic`].
    Cubic,
    /// [`Quartic`].
    Quartic,
}

impl BasisKind {
    /// The degree of this basis.
    pub fn degree(self) -> usize {
        match self {
            BasisKind::Linear => 1,
            BasisKind::Quadratic => 2,
            BasisKind::Cubic => 3,
            BasisKind::Quartic => 4,
        }
    }
}

/// Number of monomials of total degree ≤ `degree` in `dim` variables.
pub fn term_count(dim: usize, degree: usize) -> usize {
    match dim {
        1 => degree + 1,
        2 => (degree + 1) * (degree + 2) / 2,
        _ => panic!("tangent dimension must be 1 or 2, got {dim}"),
    }
}

/// Evaluate the monomials of total degree ≤ `degree` at `xi` (length `dim` = 1 or 2) into
/// `out[..term_count(dim, degree)]`.
///
/// Order in 2-D: `1, ξ1, ξ2, ξ1², ξ1ξ2, ξ2², ξ1³, ξ1²ξ2, ξ1ξ2², ξ2³, ξ1⁴, …`.
#[inline]
pub fn eval_monomials(dim: usize, degree: usize, xi: &[f64], out: &mut [f64]) {
    match dim {
        1 => {
            let mut v = 1.0;
            for o in out.iter_mut().take(degree + 1) {
                *o = v;
                v *= xi[0];
            }
        }
        2 => {
            let (a, b) = (xi[0], xi[1]);
            let mut pa = [1.0; MAX_DEGREE + 1];
            let mut pb = [1.0; MAX_DEGREE + 1];
            for k in 1..=degree {
                pa[k] = pa[k - 1] * a;
                pb[k] = pb[k - 1] * b;
            }
            let mut idx = 0;
            for d in 0..=degree {
                for j in 0..=d {
                    out[idx] = pa[d - j] * pb[j];
                    idx += 1;
                }
            }
        }
        _ => panic!("tangent dimension must be 1 or 2, got {dim}"),
    }
}

/// Index of the coefficient of `ξ_k ξ_l` (0-based k ≤ l) in the ordering above, and the
/// factor that turns that coefficient into `∂_k ∂_l s` at the origin (2 for k = l, else 1).
pub fn second_derivative_index(dim: usize, k: usize, l: usize) -> (usize, f64) {
    let (k, l) = if k <= l { (k, l) } else { (l, k) };
    match dim {
        1 => (2, 2.0),
        2 => match (k, l) {
            (0, 0) => (3, 2.0),
            (0, 1) => (4, 1.0),
            _ => (5, 2.0),
        },
        _ => panic!("tangent dimension must be 1 or 2, got {dim}"),
    }
}
