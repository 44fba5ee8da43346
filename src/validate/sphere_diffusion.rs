//! Sphere diffusion (paper §10.1): `∂s/∂t = ∇²s` on the unit sphere,
//! `s(0) = cos φ`, exact `s(t) = e^{−2t} cos φ`.
//!
//! The error is split into
//! - **spatial**: against the same integrator applied to the exact eigenvalue −2,
//!   `G(−2Δt)^n cos φ` (for forward Euler `(1 − 2Δt)^n cos φ`), which isolates the operator;
//! - **temporal**: `|G(−2Δt)^n − e^{−2t}| · max|cos φ|`, the integrator's own error;
//! - **total**: against `e^{−2t} cos φ`.
//!
//! L1 errors are means over particles of `|error|` (each particle stands for an equal area
//! `4π/N` on the Fibonacci sampling).

use crate::integrate::{IntegrateError, Integrator, LinearStepper};
use crate::mls::{build_dyn, BasisKind, Cloud, MetricTerms, MlsError, OperatorConfig, WeightKind};
use crate::neighbors::SearchKind;
use crate::particles::Codim;
use crate::sampling::fibonacci_sphere;
use nalgebra::Vector3;
use serde::Serialize;
use std::time::Instant;
use thiserror::Error;

/// Parameters; defaults are the paper's setting.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Params {
    /// Number of particles (Fibonacci sphere).
    pub particles: usize,
    /// Support radius `h` (m, on the unit sphere).
    pub h: f64,
    /// Time step (s).
    pub dt: f64,
    /// End time (s).
    pub t_end: f64,
    /// Basis.
    pub basis: BasisKind,
    /// Weight.
    pub weight: WeightKind,
    /// Metric terms.
    pub metric: MetricTerms,
    /// Frame refinements.
    pub refine: usize,
    /// Integrator.
    pub integrator: Integrator,
    /// Skip the a-priori stability check (the run is still watched for blow-up).
    pub skip_stability_check: bool,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            particles: 30_000,
            h: 0.1,
            dt: 1e-3,
            t_end: 0.5,
            basis: BasisKind::Quadratic,
            weight: WeightKind::Paper,
            metric: MetricTerms::Dropped,
            refine: 0,
            integrator: Integrator::ForwardEuler,
            skip_stability_check: false,
        }
    }
}

/// Errors of the validation.
#[derive(Debug, Error)]
pub enum Error {
    /// Bad parameters.
    #[error("invalid parameter: {0}")]
    Param(String),
    /// Operator construction failed.
    #[error(transparent)]
    Mls(#[from] MlsError),
    /// Stepping failed or would be unstable.
    #[error(transparent)]
    Integrate(#[from] IntegrateError),
}

/// Max and L1 errors.
#[derive(Debug, Clone, Copy, Serialize, Default)]
pub struct Errors {
    /// `max_p |e_p|`.
    pub max: f64,
    /// `mean_p |e_p|`.
    pub l1: f64,
}

/// Result of a run.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Parameters used.
    pub params: Params,
    /// Steps taken.
    pub steps: usize,
    /// Mean neighbours per particle.
    pub mean_neighbors: f64,
    /// Against `e^{−2t} cos φ`.
    pub total: Errors,
    /// Against `G(−2Δt)^n cos φ`.
    pub spatial: Errors,
    /// `|G(−2Δt)^n − e^{−2t}|` (max over the sphere; L1 = that × mean|cos φ|).
    pub temporal: Errors,
    /// Spectral estimate of the step map's growth factor (excluding the constant mode).
    pub growth: Option<f64>,
    /// Seconds: neighbour search + frames + fits + assembly.
    pub build_seconds: f64,
    /// Seconds: time stepping.
    pub step_seconds: f64,
    /// Fit status counts.
    pub fits: std::collections::BTreeMap<String, usize>,
    /// Implicit-solve iterations (0 for explicit integrators).
    pub solver_iterations: usize,
}

/// Run sphere diffusion.
///
/// # Errors
/// [`Error::Param`] for non-positive sizes; [`Error::Integrate`] with
/// [`IntegrateError::Unstable`] when the spectral estimate shows growth, or `BlewUp` during
/// stepping.
pub fn run(p: &Params) -> Result<Report, Error> {
    if p.particles < 10 {
        return Err(Error::Param(format!(
            "--particles {} must be at least 10",
            p.particles
        )));
    }
    for (name, v) in [("h", p.h), ("dt", p.dt), ("t-end", p.t_end)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(Error::Param(format!(
                "--{name} {v} must be positive and finite"
            )));
        }
    }
    let x = fibonacci_sphere(p.particles, 1.0, Vector3::zeros());
    let codim = vec![Codim::Sheet; x.len()];
    let fixed = vec![false; x.len()];
    let t0 = Instant::now();
    let cloud = Cloud::from_parts(&x, &codim, &fixed, p.h, SearchKind::CellGrid)?;
    let config = OperatorConfig {
        metric: p.metric,
        refine: p.refine,
        orient: false,
        ..OperatorConfig::default()
    };
    let set = build_dyn(&cloud, 1, p.basis, p.weight, config)?;
    let l = set.laplacian_matrix();
    let build_seconds = t0.elapsed().as_secs_f64();
    let steps = (p.t_end / p.dt).round() as usize;
    let t_final = steps as f64 * p.dt;

    let mut stepper = LinearStepper::new(&l, p.dt, p.integrator)?;
    let growth = if p.skip_stability_check {
        None
    } else {
        let g = stepper.growth_estimate(60)?;
        if g > 1.0 + 1e-3 {
            return Err(IntegrateError::Unstable {
                integrator: p.integrator,
                dt: p.dt,
                growth: g,
            }
            .into());
        }
        Some(g)
    };
    stepper.solver_iterations = 0;
    let s0: Vec<f64> = x.iter().map(|v| v.z).collect();
    let mut s = s0.clone();
    let t1 = Instant::now();
    for k in 0..steps {
        stepper.step(&mut s)?;
        let m = s.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if !m.is_finite() || m > 1.5 {
            return Err(IntegrateError::BlewUp {
                step: k + 1,
                max: m,
            }
            .into());
        }
    }
    let step_seconds = t1.elapsed().as_secs_f64();
    let g_int = p.integrator.amplification(-2.0 * p.dt).powi(steps as i32);
    let g_exact = (-2.0 * t_final).exp();
    let errs = |f: f64| {
        let e: Vec<f64> = s.iter().zip(&s0).map(|(a, z)| (a - f * z).abs()).collect();
        Errors {
            max: e.iter().fold(0.0, |a: f64, &b| a.max(b)),
            l1: e.iter().sum::<f64>() / e.len() as f64,
        }
    };
    let mean_abs_z = s0.iter().map(|z| z.abs()).sum::<f64>() / s0.len() as f64;
    let dt_err = (g_int - g_exact).abs();
    Ok(Report {
        params: *p,
        steps,
        mean_neighbors: cloud.neighbors.mean_count(),
        total: errs(g_exact),
        spatial: errs(g_int),
        temporal: Errors {
            max: dt_err,
            l1: dt_err * mean_abs_z,
        },
        growth,
        build_seconds,
        step_seconds,
        fits: set.report().counts,
        solver_iterations: stepper.solver_iterations,
    })
}
