//! Codimensional moving-least-squares operators (paper §3 and App. A–B).
//!
//! - [`weight`]: MLS weights `Ψ` (paper eq. 32 and smoother alternatives);
//! - [`basis`]: polynomial bases of degree 1–4 on 1 or 2 tangent coordinates;
//! - [`frame`]: weighted-PCA local frames and their orientation rule;
//! - [`fit`]: the per-particle least-squares fit `β = H s` with its fallbacks;
//! - [`stencil`]: metric, gradient, divergence and Laplace–Beltrami weights of one particle;
//! - [`operator`]: operators over a particle set and the assembled sparse Laplacian.

pub mod basis;
pub mod fit;
pub mod frame;
pub mod operator;
pub mod stencil;
pub mod weight;

pub use basis::{
    BasisKind, BasisTerms, Cubic, Derivative, Linear, Monomials, PolyBasis, Quadratic, Quartic,
};
pub use fit::{FitParams, FitStatus};
pub use frame::Frame;
pub use operator::{
    laplacian_block, Cloud, CodimOperator, Codimension, FitReport, JointOperator, LocalOperator,
    LocalOperatorExt, OperatorConfig, StencilSet, SurfaceCodim,
};
pub use stencil::{MetricTerms, Stencil};
pub use weight::{CubicFalloff, Gaussian, PaperWeight, Weight, WeightKind, Wendland};

use thiserror::Error;

/// Errors of the MLS stage.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum MlsError {
    /// The support radius is not a positive finite number.
    #[error("support radius h = {h} must be a positive finite length in metres (try the sampling spacing × 3–5)")]
    InvalidSupport {
        /// The offending radius.
        h: f64,
    },
    /// A particle position is NaN or infinite.
    #[error("particle {index} has a non-finite position; remove it or fix the input")]
    NonFinitePosition {
        /// Particle index.
        index: usize,
    },
    /// Per-particle arrays have different lengths.
    #[error("per-particle arrays disagree in length: expected {expected}, got {got}")]
    LengthMismatch {
        /// Number of positions.
        expected: usize,
        /// Length found.
        got: usize,
    },
    /// The operator has no rows (no particle of the requested codimension).
    #[error("no particle of the requested codimension: nothing to build an operator on")]
    EmptyCloud,
    /// The requested basis degree is not supported.
    #[error("basis degree {degree} is not supported; use 1 (linear) to 4 (quartic)")]
    UnsupportedDegree {
        /// Requested degree.
        degree: usize,
    },
}

/// Build a [`StencilSet`] with a runtime choice of codim, basis and weight (for CLIs and
/// studies). Dispatches once to the typed [`CodimOperator`].
///
/// # Errors
/// As [`LocalOperatorExt::build`]; [`MlsError::UnsupportedDegree`] for codim ∉ {1, 2}.
pub fn build_dyn(
    cloud: &Cloud<'_>,
    codim: usize,
    basis: BasisKind,
    weight: WeightKind,
    config: OperatorConfig,
) -> Result<StencilSet, MlsError> {
    macro_rules! go {
        ($c:literal, $b:ty) => {
            match weight {
                WeightKind::Paper => CodimOperator::<$c, $b, PaperWeight>::new(config).build(cloud),
                WeightKind::Wendland => CodimOperator::<$c, $b, Wendland>::new(config).build(cloud),
                WeightKind::Cubic => {
                    CodimOperator::<$c, $b, CubicFalloff>::new(config).build(cloud)
                }
                WeightKind::Gaussian => CodimOperator::<$c, $b, Gaussian>::new(config).build(cloud),
            }
        };
    }
    macro_rules! by_basis {
        ($c:literal) => {
            match basis {
                BasisKind::Linear => go!($c, Linear),
                BasisKind::Quadratic => go!($c, Quadratic),
                BasisKind::Cubic => go!($c, Cubic),
                BasisKind::Quartic => go!($c, Quartic),
            }
        };
    }
    match codim {
        1 => by_basis!(1),
        2 => by_basis!(2),
        c => Err(MlsError::UnsupportedDegree { degree: c }),
    }
}

thread_local! {
    static BUILDS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

pub(crate) fn count_build() {
    BUILDS.with(|b| b.set(b.get() + 1));
}

/// How many MLS point clouds (the start of every operator build) this thread has built. The
/// scene runner reports the change per step, so a scene without MLS effects shows zero.
pub fn builds_on_this_thread() -> u64 {
    BUILDS.with(|b| b.get())
}
