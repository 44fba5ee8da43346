//! Polynomial bases for the MLS fit (SPEC §3, paper eq. 30).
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

/// A polynomial basis, generic over the tangent dimension `D` at run time (1 or 2).
pub trait PolyBasis: Copy + Send + Sync + Debug + Default + 'static {
    /// Total degree `k` of the basis.
    const DEGREE: usize;
    /// A short name for tables and CLIs.
    const NAME: &'static str;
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
