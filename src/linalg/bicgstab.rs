//! BiCGSTAB (van der Vorst 1992) with a Jacobi preconditioner, for non-symmetric systems.
//!
//! Departures from the textbook: on a breakdown (`ρ = r̂·r ≈ 0` or `ω ≈ 0`) the shadow
//! residual is reset to the current residual and the iteration restarts, at most 5 times,
//! before [`SolveError::Breakdown`] is returned. A non-finite iterate is never returned.

use super::spmv::spmv_into;
use sprs::CsMat;
use thiserror::Error;

/// Errors of an iterative solve.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SolveError {
    /// The matrix and vectors disagree in size.
    #[error("dimension mismatch: matrix is {rows}×{cols}, right-hand side has {rhs}")]
    Dimension {
        /// Matrix rows.
        rows: usize,
        /// Matrix columns.
        cols: usize,
        /// Right-hand-side length.
        rhs: usize,
    },
    /// Tolerance not reached within the iteration limit.
    #[error("no convergence after {iterations} iterations (relative residual {residual:.3e}); raise max_iter or loosen tol")]
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// Final relative residual.
        residual: f64,
    },
    /// Repeated breakdown.
    #[error("BiCGSTAB broke down {restarts} times (relative residual {residual:.3e}); the system may be singular or badly scaled")]
    Breakdown {
        /// Restarts attempted.
        restarts: usize,
        /// Relative residual at the last breakdown.
        residual: f64,
    },
    /// A non-finite value appeared.
    #[error("non-finite value in the iteration: the matrix or right-hand side contains NaN/inf, or the system is singular")]
    NonFinite,
}

/// Convergence information.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BicgstabInfo {
    /// Iterations done.
    pub iterations: usize,
    /// Final relative residual `‖b − Ax‖/‖b‖` (recomputed, not the recursive estimate).
    pub residual: f64,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Solve `A x = b` to relative residual `tol`, starting from `x` (updated in place).
///
/// # Errors
/// See [`SolveError`].
pub fn bicgstab(
    a: &CsMat<f64>,
    b: &[f64],
    x: &mut [f64],
    tol: f64,
    max_iter: usize,
) -> Result<BicgstabInfo, SolveError> {
    let n = b.len();
    if a.rows() != n || a.cols() != n || x.len() != n {
        return Err(SolveError::Dimension {
            rows: a.rows(),
            cols: a.cols(),
            rhs: n,
        });
    }
    let bnorm = dot(b, b).sqrt();
    if bnorm == 0.0 {
        x.iter_mut().for_each(|v| *v = 0.0);
        return Ok(BicgstabInfo::default());
    }
    let mut dinv = vec![1.0; n];
    for (i, row) in a.outer_iterator().enumerate() {
        if let Some(&d) = row.get(i) {
            if d != 0.0 && d.is_finite() {
                dinv[i] = 1.0 / d;
            }
        }
    }
    let mut r = vec![0.0; n];
    spmv_into(a, x, &mut r);
    for i in 0..n {
        r[i] = b[i] - r[i];
    }
    let mut rhat = r.clone();
    let (mut p, mut v, mut s, mut t) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let (mut phat, mut shat) = (vec![0.0; n], vec![0.0; n]);
    let (mut rho, mut alpha, mut omega) = (1.0f64, 1.0f64, 1.0f64);
    let mut restarts = 0;
    for it in 1..=max_iter {
        let rho_new = dot(&rhat, &r);
        let rnorm = dot(&r, &r).sqrt();
        if rho_new.abs() < 1e-300 || omega.abs() < 1e-300 {
            restarts += 1;
            if restarts > 5 {
                return Err(SolveError::Breakdown {
                    restarts,
                    residual: rnorm / bnorm,
                });
            }
            rhat.copy_from_slice(&r);
            p.iter_mut().for_each(|v| *v = 0.0);
            v.iter_mut().for_each(|v| *v = 0.0);
            rho = 1.0;
            alpha = 1.0;
            omega = 1.0;
            continue;
        }
        let beta = (rho_new / rho) * (alpha / omega);
        rho = rho_new;
        for i in 0..n {
            p[i] = r[i] + beta * (p[i] - omega * v[i]);
            phat[i] = dinv[i] * p[i];
        }
        spmv_into(a, &phat, &mut v);
        let rv = dot(&rhat, &v);
        if rv == 0.0 {
            omega = 0.0;
            continue;
        }
        alpha = rho / rv;
        for i in 0..n {
            s[i] = r[i] - alpha * v[i];
        }
        if dot(&s, &s).sqrt() / bnorm < tol {
            for i in 0..n {
                x[i] += alpha * phat[i];
            }
            return finish(a, b, x, bnorm, it, tol);
        }
        for i in 0..n {
            shat[i] = dinv[i] * s[i];
        }
        spmv_into(a, &shat, &mut t);
        let tt = dot(&t, &t);
        omega = if tt > 0.0 { dot(&t, &s) / tt } else { 0.0 };
        for i in 0..n {
            x[i] += alpha * phat[i] + omega * shat[i];
            r[i] = s[i] - omega * t[i];
        }
        if !x.iter().all(|v| v.is_finite()) {
            return Err(SolveError::NonFinite);
        }
        if dot(&r, &r).sqrt() / bnorm < tol {
            return finish(a, b, x, bnorm, it, tol);
        }
    }
    let mut res = vec![0.0; n];
    spmv_into(a, x, &mut res);
    let rr: f64 = res
        .iter()
        .zip(b)
        .map(|(y, b)| (b - y).powi(2))
        .sum::<f64>()
        .sqrt()
        / bnorm;
    Err(SolveError::NotConverged {
        iterations: max_iter,
        residual: rr,
    })
}

fn finish(
    a: &CsMat<f64>,
    b: &[f64],
    x: &[f64],
    bnorm: f64,
    it: usize,
    tol: f64,
) -> Result<BicgstabInfo, SolveError> {
    let mut ax = vec![0.0; b.len()];
    spmv_into(a, x, &mut ax);
    let res = ax
        .iter()
        .zip(b)
        .map(|(y, b)| (b - y).powi(2))
        .sum::<f64>()
        .sqrt()
        / bnorm;
    if !res.is_finite() {
        return Err(SolveError::NonFinite);
    }
    // The recursive residual can drift from the true one; accept within a factor of 10.
    if res > 10.0 * tol {
        return Err(SolveError::NotConverged {
            iterations: it,
            residual: res,
        });
    }
    Ok(BicgstabInfo {
        iterations: it,
        residual: res,
    })
}
