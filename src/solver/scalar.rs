//! The floating-point types the solver layer stores matrices and factors in, and the
//! precision knob of the iterative solvers.
//!
//! A sparse solve is bound by memory traffic, not arithmetic: an SpMV or a triangular sweep
//! streams 8 bytes of value and 4 of column index per stored non-zero in f64, 4 + 4 in f32.
//! [`CsrMatrix`](super::CsrMatrix), [`Ilu0`](super::Ilu0), [`Ic0`](super::Ic0) and
//! [`Mic0`](super::Mic0) are generic over the stored [`Scalar`]; every vector and every
//! reduction stays f64 (a Krylov method's recurrences lose their orthogonality in f32 long
//! before its matrix does), so the stored precision bounds only what is stored. Factorisations
//! are computed in f64 and rounded once when stored.
//!
//! [`Precision`] selects, per solver, what is stored in f32:
//! - `f64`: everything (the default);
//! - `mixed`: the preconditioner's factor, inside an f64 Krylov over the f64 matrix — the
//!   answer meets the same tolerance, a preconditioner only changes the iteration count;
//! - `refined`: matrix and factor both, in an inner Krylov solve of the correction, inside
//!   f64 iterative refinement (`r = b − A x` in f64, solve `Ã d = r` to [`REFINE_INNER_TOL`],
//!   `x += d`; Moler 1967, Higham *Accuracy and Stability of Numerical Algorithms* §12). Each
//!   refinement step reduces the residual by about `max(REFINE_INNER_TOL, u κ(A))`, `u` the
//!   f32 unit round-off 6e-8, so it needs `κ(A) ≪ 1.7e7`; it stops with
//!   [`SolveError::Refinement`](super::SolveError::Refinement) when a step does not halve
//!   the residual or an inner solve fails.

use serde::Serialize;
use std::fmt;
use std::str::FromStr;

/// A stored floating-point type (`f32` or `f64`).
pub trait Scalar: num_traits::Float + Send + Sync + fmt::Debug + Default + 'static {
    /// Round an f64 to this type.
    fn narrow(v: f64) -> Self;
    /// Widen to f64 (exact).
    fn widen(self) -> f64;
}

impl Scalar for f64 {
    #[inline(always)]
    fn narrow(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn widen(self) -> f64 {
        self
    }
}

impl Scalar for f32 {
    #[inline(always)]
    fn narrow(v: f64) -> Self {
        v as f32
    }
    #[inline(always)]
    fn widen(self) -> f64 {
        f64::from(self)
    }
}

/// What an iterative solver stores in f32 (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(into = "String")]
pub enum Precision {
    /// Everything in f64.
    #[default]
    F64,
    /// The preconditioner's factor in f32; matrix, vectors and Krylov in f64.
    Mixed,
    /// Matrix and factor in f32 inside f64 iterative refinement.
    Refined,
}

/// The relative tolerance of each inner solve of [`Precision::Refined`] (measured in
/// docs/performance/linear-solvers.md).
pub const REFINE_INNER_TOL: f64 = 1e-5;

/// The most refinement steps of [`Precision::Refined`] before it gives up.
pub const REFINE_MAX_STEPS: usize = 40;

impl Precision {
    /// Its name (`f64`, `mixed`, `refined`).
    pub fn name(self) -> &'static str {
        match self {
            Precision::F64 => "f64",
            Precision::Mixed => "mixed",
            Precision::Refined => "refined",
        }
    }
    /// The suffix of a solver's name (`""` for f64, `"+mixed"`, `"+refined"`).
    pub fn suffix(self) -> &'static str {
        match self {
            Precision::F64 => "",
            Precision::Mixed => "+mixed",
            Precision::Refined => "+refined",
        }
    }
    /// Is the preconditioner's factor stored in f32?
    pub fn f32_factor(self) -> bool {
        self != Precision::F64
    }
}

impl fmt::Display for Precision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl From<Precision> for String {
    fn from(p: Precision) -> String {
        p.name().to_string()
    }
}

/// An unknown precision name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown solver precision '{0}'; known: f64, mixed (f32 preconditioner), refined (f32 matrix and preconditioner inside f64 iterative refinement)")]
pub struct UnknownPrecision(pub String);

impl FromStr for Precision {
    type Err = UnknownPrecision;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "f64" | "double" => Ok(Precision::F64),
            "mixed" => Ok(Precision::Mixed),
            "refined" => Ok(Precision::Refined),
            _ => Err(UnknownPrecision(s.to_string())),
        }
    }
}

impl<'de> serde::Deserialize<'de> for Precision {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        name.parse().map_err(serde::de::Error::custom)
    }
}
