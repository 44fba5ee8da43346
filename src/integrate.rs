//! Time integrators for linear particle ODEs `ds/dt = L s` (diffusion on a surface), and a
//! spectral stability check of their step map.
//!
//! | integrator | step map `G(z)`, `z = λΔt` | stable for real `λ < 0` when |
//! |---|---|---|
//! | forward Euler | `1 + z` | `Δt·|λ| ≤ 2` |
//! | RK4 | `1 + z + z²/2 + z³/6 + z⁴/24` | `Δt·|λ| ≤ 2.785` |
//! | Crank–Nicolson | `(1 + z/2)/(1 − z/2)` | always (one BiCGSTAB-ILU(0) solve per step) |
//! | backward Euler | `1/(1 − z)` | always (one BiCGSTAB-ILU(0) solve per step) |
//!
//! "Always" holds only for operators whose eigenvalues have non-positive real part; the MLS
//! Laplacian with some weights has not (docs/accuracy/mls.md), which the growth estimate
//! catches.

use crate::solver::{
    Bicgstab, CsrMatrix, LinearOperator, LinearSolver, Params, PreconditionerKind, SolveError,
};
use serde::{Deserialize, Serialize};
use sprs::CsMat;
use thiserror::Error;

/// Choice of time integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// Explicit forward Euler (the paper's).
    #[default]
    ForwardEuler,
    /// Classical explicit 4th-order Runge–Kutta.
    Rk4,
    /// Implicit trapezoidal rule, 2nd order.
    CrankNicolson,
    /// Implicit backward Euler, 1st order.
    BackwardEuler,
}

impl Integrator {
    /// The scalar amplification factor `G(z)` of one step, `z = λΔt`.
    pub fn amplification(self, z: f64) -> f64 {
        match self {
            Integrator::ForwardEuler => 1.0 + z,
            Integrator::Rk4 => 1.0 + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0,
            Integrator::CrankNicolson => (1.0 + z / 2.0) / (1.0 - z / 2.0),
            Integrator::BackwardEuler => 1.0 / (1.0 - z),
        }
    }
}

/// Errors of time integration.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum IntegrateError {
    /// The step map amplifies some mode: explicit stepping would blow up.
    #[error("unstable time step: the {integrator:?} step map with dt = {dt:e} amplifies a mode by {growth:.6} per step (spectral estimate); use a smaller dt, an implicit integrator (crank-nicolson, backward-euler), or a lower basis degree")]
    Unstable {
        /// Integrator.
        integrator: Integrator,
        /// Time step (s).
        dt: f64,
        /// Estimated growth factor per step.
        growth: f64,
    },
    /// The solution left its bounds during stepping.
    #[error("solution blew up at step {step} (max |s| = {max:e}); the time step is beyond the stability limit")]
    BlewUp {
        /// Step index.
        step: usize,
        /// Max |s| seen.
        max: f64,
    },
    /// An implicit step's linear solve failed.
    #[error("implicit step linear solve failed: {0}")]
    Solve(#[from] SolveError),
}

/// Steps `ds/dt = L s` with reusable buffers and, for implicit integrators, the assembled
/// system matrix.
pub struct LinearStepper {
    l: CsrMatrix,
    dt: f64,
    integrator: Integrator,
    /// `I − θ Δt L` and its solver (BiCGSTAB with ILU(0), set up once) for implicit steps.
    system: Option<(CsrMatrix, Bicgstab)>,
    k: [Vec<f64>; 4],
    tmp: Vec<f64>,
    /// Total BiCGSTAB iterations spent so far.
    pub solver_iterations: usize,
}

impl LinearStepper {
    /// Prepare stepping with square `L` (1/s) and step `dt` (s).
    ///
    /// # Errors
    /// [`IntegrateError::Solve`] when `L` is not square or the implicit system cannot be
    /// preconditioned.
    pub fn new(l: &CsMat<f64>, dt: f64, integrator: Integrator) -> Result<Self, IntegrateError> {
        let n = l.rows();
        let theta = match integrator {
            Integrator::CrankNicolson => Some(0.5),
            Integrator::BackwardEuler => Some(1.0),
            _ => None,
        };
        let system = match theta {
            Some(th) => {
                let a = CsrMatrix::from_sprs(&shifted_identity(l, -th * dt))?;
                let params = Params {
                    tol: 1e-12,
                    max_iter: 1000,
                    history: false,
                    ..Params::default()
                };
                let mut solver = Bicgstab::new(params, PreconditionerKind::Ilu0);
                solver.setup(&a)?;
                Some((a, solver))
            }
            None => None,
        };
        Ok(Self {
            l: CsrMatrix::from_sprs(l)?,
            dt,
            integrator,
            system,
            k: [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            tmp: vec![0.0; n],
            solver_iterations: 0,
        })
    }

    /// Advance `s` by one step in place.
    ///
    /// # Errors
    /// [`IntegrateError::Solve`] when an implicit solve fails.
    pub fn step(&mut self, s: &mut [f64]) -> Result<(), IntegrateError> {
        let n = s.len();
        let dt = self.dt;
        match self.integrator {
            Integrator::ForwardEuler => {
                self.l.apply(s, &mut self.k[0]);
                for i in 0..n {
                    s[i] += dt * self.k[0][i];
                }
            }
            Integrator::Rk4 => {
                self.l.apply(s, &mut self.k[0]);
                for (c, j) in [(0.5, 0usize), (0.5, 1), (1.0, 2)] {
                    for i in 0..n {
                        self.tmp[i] = s[i] + c * dt * self.k[j][i];
                    }
                    let (a, b) = self.k.split_at_mut(j + 1);
                    let _ = a;
                    self.l.apply(&self.tmp, &mut b[0]);
                }
                for i in 0..n {
                    s[i] += dt / 6.0
                        * (self.k[0][i] + 2.0 * self.k[1][i] + 2.0 * self.k[2][i] + self.k[3][i]);
                }
            }
            Integrator::CrankNicolson | Integrator::BackwardEuler => {
                let rhs = &mut self.k[0];
                if self.integrator == Integrator::CrankNicolson {
                    self.l.apply(s, rhs);
                    for i in 0..n {
                        rhs[i] = s[i] + 0.5 * dt * rhs[i];
                    }
                } else {
                    rhs.copy_from_slice(s);
                }
                let (a, solver) = self
                    .system
                    .as_mut()
                    .expect("implicit system assembled in new()");
                let info = solver.solve_prepared(a, rhs, s)?;
                self.solver_iterations += info.iterations;
            }
        }
        Ok(())
    }

    /// Estimate the spectral radius of the step map (excluding the constant mode) by
    /// `iters` power iterations from a fixed pseudo-random start. A value above 1 means some
    /// mode grows.
    ///
    /// # Errors
    /// As [`LinearStepper::step`].
    pub fn growth_estimate(&mut self, iters: usize) -> Result<f64, IntegrateError> {
        let n = self.l.nrows();
        let mut v: Vec<f64> = (0..n)
            .map(|i| {
                let mut z = (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
                z ^= z >> 29;
                z = z.wrapping_mul(0xBF58_476D_1CE4_E5B9);
                (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect();
        let mut log_growth = Vec::with_capacity(iters);
        for _ in 0..iters {
            let mean = v.iter().sum::<f64>() / n as f64;
            v.iter_mut().for_each(|x| *x -= mean);
            let before = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if before == 0.0 {
                return Ok(0.0);
            }
            v.iter_mut().for_each(|x| *x /= before);
            self.step(&mut v)?;
            let mean = v.iter().sum::<f64>() / n as f64;
            let after = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>().sqrt();
            log_growth.push(after.ln());
        }
        let tail = &log_growth[log_growth.len() / 2..];
        Ok((tail.iter().sum::<f64>() / tail.len().max(1) as f64).exp())
    }
}

/// `I + c L` for square CSR `L`.
pub fn shifted_identity(l: &CsMat<f64>, c: f64) -> CsMat<f64> {
    let n = l.rows();
    let mut tri = sprs::TriMat::with_capacity((n, n), l.nnz() + n);
    for (i, row) in l.outer_iterator().enumerate() {
        for (j, &v) in row.iter() {
            tri.add_triplet(i, j, c * v);
        }
        tri.add_triplet(i, i, 1.0);
    }
    tri.to_csr()
}
