//! MLS weight functions `Ψ(d)` (paper eq. 32) and the PCA weight `Φ` (paper App. A).
//!
//! A weight is a choice, not a constant: [`Weight`] is the trait the fit is generic over.
//! Every weight is 0 at and beyond the support radius `h`.

use serde::{Deserialize, Serialize};
use std::fmt::Debug;

/// An MLS weight `Ψ(d)` for a neighbour at distance `d` (m) from the stencil centre, within a
/// support of radius `h` (m), in a stencil of `n` neighbours (the centre included).
pub trait Weight: Copy + Send + Sync + Debug + Default + 'static {
    /// `Ψ` for the neighbour at distance `d`; `is_center` is true for the centre particle itself.
    fn weight(&self, d: f64, h: f64, n: usize, is_center: bool) -> f64;
    /// A short name for tables and CLIs.
    fn name(&self) -> &'static str;
}

/// The paper's weight (eq. 32): `Ψ = 1` at the centre, `1/n` for every other neighbour within
/// `h`, 0 beyond. Nearly uniform: it weights the far neighbours as much as the near ones.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PaperWeight;

impl Weight for PaperWeight {
    fn weight(&self, d: f64, h: f64, n: usize, is_center: bool) -> f64 {
        if is_center {
            1.0
        } else if d <= h {
            1.0 / n.max(1) as f64
        } else {
            0.0
        }
    }
    fn name(&self) -> &'static str {
        "paper"
    }
}

/// Wendland's C² kernel `Ψ = (1 − r)⁴ (4r + 1)`, `r = d/h`: smooth, compact, concentrates the
/// fit near the centre.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Wendland;

impl Weight for Wendland {
    fn weight(&self, d: f64, h: f64, _n: usize, _is_center: bool) -> f64 {
        let r = d / h;
        if r >= 1.0 {
            0.0
        } else {
            (1.0 - r).powi(4) * (4.0 * r + 1.0)
        }
    }
    fn name(&self) -> &'static str {
        "wendland"
    }
}

/// The cubic falloff `Ψ = 1 − (d/h)³` that paper App. A uses for PCA (`Φ`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CubicFalloff;

impl Weight for CubicFalloff {
    fn weight(&self, d: f64, h: f64, _n: usize, _is_center: bool) -> f64 {
        let r = d / h;
        if r >= 1.0 {
            0.0
        } else {
            1.0 - r * r * r
        }
    }
    fn name(&self) -> &'static str {
        "cubic"
    }
}

/// A Gaussian `exp(−(d/σ)²)` with `σ = h/2`, truncated at `h` and shifted to reach 0 there.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Gaussian;

impl Weight for Gaussian {
    fn weight(&self, d: f64, h: f64, _n: usize, _is_center: bool) -> f64 {
        let r = d / h;
        if r >= 1.0 {
            0.0
        } else {
            let e = |r: f64| (-(2.0 * r).powi(2)).exp();
            (e(r) - e(1.0)) / (1.0 - e(1.0))
        }
    }
    fn name(&self) -> &'static str {
        "gaussian"
    }
}

/// Runtime choice of weight (CLI, scene files); dispatch to the generic code happens once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum WeightKind {
    /// [`PaperWeight`] (eq. 32).
    #[default]
    Paper,
    /// [`Wendland`] C².
    Wendland,
    /// [`CubicFalloff`].
    Cubic,
    /// [`Gaussian`].
    Gaussian,
}

/// The PCA weight of paper App. A, `Φ = 1 − (d/h)³` inside `h`.
pub fn pca_weight(d: f64, h: f64) -> f64 {
    CubicFalloff.weight(d, h, 1, false)
}
