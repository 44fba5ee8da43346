//! Krylov solvers over a [`LinearOperator`] and a [`Preconditioner`]: BiCGSTAB, restarted
//! GMRES(m) and CG, as free functions (operator form, for block systems applied without
//! assembly) and as [`LinearSolver`]s over an assembled [`CsrMatrix`].
//!
//! Departures from the textbook (documented as sprs does):
//! - **BiCGSTAB** (van der Vorst 1992; Saad Alg. 7.7), right-preconditioned. On a breakdown
//!   (`|ρ| ≤ 1e-30 ‖r̂‖‖r‖` or `ω = 0`) the shadow residual is reset to the current residual
//!   and the recursion restarts, at most 5 times, then [`SolveError::Breakdown`]. Vector
//!   updates are fused (one pass computes `s` and `‖s‖`, another `x`, `r`, `‖r‖`, `r̂·r`).
//! - **GMRES(m)** (Saad Alg. 6.11), right-preconditioned, modified Gram–Schmidt, Givens
//!   rotations; the true residual is recomputed at each restart.
//! - **CG** (Saad Alg. 9.1), preconditioned; `pᵀAp ≤ 0` is reported as
//!   [`SolveError::NotSpd`].
//! - Every solver recomputes `‖b − A x‖` before declaring convergence, returns
//!   [`SolveError::Stagnation`] when the best residual has not fallen by
//!   `Params::stagnation_factor` in `Params::stagnation_window` iterations, and never leaves a
//!   non-finite `x` (on a non-finite value `x` is restored to the initial guess).

use super::csr::CsrMatrix;
use super::precond::{
    AnyPreconditioner, Factor, PermutedPreconditioner, Preconditioner, PreconditionerKind,
};
use super::scalar::{Precision, REFINE_INNER_TOL, REFINE_MAX_STEPS};
use super::vector::{self, CHUNK};
use super::{
    LinearOperator, LinearSolver, Params, ReplicatedIlu0, ReplicatedSystem, ReuseStats, SolveError,
    SolveInfo,
};
use rayon::prelude::*;

struct Monitor<'a> {
    solver: &'a str,
    params: &'a Params,
    best: f64,
    best_at: usize,
    history: Vec<f64>,
}

impl<'a> Monitor<'a> {
    fn new(solver: &'a str, params: &'a Params) -> Self {
        Self {
            solver,
            params,
            best: f64::INFINITY,
            best_at: 0,
            history: Vec::new(),
        }
    }
    /// Record the residual of iteration `it`; error on stagnation or non-finite values.
    fn record(&mut self, it: usize, res: f64) -> Result<(), SolveError> {
        if !res.is_finite() {
            return Err(SolveError::NonFinite(format!(
                "the {} iteration",
                self.solver
            )));
        }
        if self.params.history {
            self.history.push(res);
        }
        if res < self.best * self.params.stagnation_factor {
            self.best = res;
            self.best_at = it;
        } else if it - self.best_at >= self.params.stagnation_window {
            return Err(SolveError::Stagnation {
                solver: self.solver.into(),
                iterations: it,
                residual: self.best,
            });
        }
        Ok(())
    }
    fn not_converged(&self, it: usize, res: f64) -> SolveError {
        SolveError::NotConverged {
            solver: self.solver.into(),
            iterations: it,
            residual: res,
            tol: self.params.tol,
        }
    }
}

/// Run a solve; if it fails and left a non-finite `x`, restore the initial guess.
fn keep_finite(
    x: &mut [f64],
    solve: impl FnOnce(&mut [f64]) -> Result<SolveInfo, SolveError>,
) -> Result<SolveInfo, SolveError> {
    let x0 = x.to_vec();
    let res = solve(x);
    if res.is_err() && !x.iter().all(|v| v.is_finite()) {
        x.copy_from_slice(&x0);
    }
    res
}

enum Start {
    /// `‖b‖` (finite, non-zero).
    Norm(f64),
    /// `b = 0`: the answer is `x = 0` (already written).
    Zero(SolveInfo),
}

/// `‖b‖`, or the finished zero solve for `b = 0`; a non-finite `b` is an error.
fn rhs_norm(b: &[f64], x: &mut [f64], name: &str) -> Result<Start, SolveError> {
    let bnorm = vector::norm(b);
    if !bnorm.is_finite() {
        return Err(SolveError::NonFinite("the right-hand side".into()));
    }
    if bnorm == 0.0 {
        x.iter_mut().for_each(|v| *v = 0.0);
        return Ok(Start::Zero(SolveInfo {
            solver: name.into(),
            ..SolveInfo::default()
        }));
    }
    Ok(Start::Norm(bnorm))
}

fn converged(name: &str, iterations: usize, residual: f64, history: Vec<f64>) -> SolveInfo {
    SolveInfo {
        solver: name.into(),
        iterations,
        residual,
        history,
        ..SolveInfo::default()
    }
}

/// `r = b − A x`.
fn residual_into<A: LinearOperator + ?Sized>(a: &A, b: &[f64], x: &[f64], r: &mut [f64]) {
    a.apply(x, r);
    r.par_chunks_mut(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .for_each(|(r, b)| {
            for i in 0..r.len() {
                r[i] = b[i] - r[i];
            }
        });
}

fn true_residual<A: LinearOperator + ?Sized>(a: &A, b: &[f64], x: &[f64], r: &mut [f64]) -> f64 {
    a.apply(x, r);
    vector::fused_sum(b.len(), |rg| {
        let mut s = 0.0;
        // SAFETY-free: index within bounds of the chunk range.
        for i in rg {
            s += (b[i] - r[i]) * (b[i] - r[i]);
        }
        s
    })
    .sqrt()
}

/// BiCGSTAB on `a x = b` with right preconditioner `m`; `x` holds the guess.
///
/// # Errors
/// See the module docs.
pub fn bicgstab<A: LinearOperator + ?Sized, P: Preconditioner + ?Sized>(
    a: &A,
    m: &P,
    b: &[f64],
    x: &mut [f64],
    params: &Params,
    name: &str,
) -> Result<SolveInfo, SolveError> {
    keep_finite(x, |x| bicgstab_inner(a, m, b, x, params, name, b.len()))
}

/// `p = r + β (p − ω v)`.
fn update_direction(p: &mut [f64], r: &[f64], v: &[f64], beta: f64, omega: f64) {
    p.par_chunks_mut(CHUNK)
        .zip(r.par_chunks(CHUNK))
        .zip(v.par_chunks(CHUNK))
        .for_each(|((p, r), v)| {
            for i in 0..p.len() {
                p[i] = r[i] + beta * (p[i] - omega * v[i]);
            }
        });
}

/// `s = r − α v`; returns `‖s‖²`.
fn half_step(s: &mut [f64], r: &[f64], v: &[f64], alpha: f64) -> f64 {
    s.par_chunks_mut(CHUNK)
        .zip(r.par_chunks(CHUNK))
        .zip(v.par_chunks(CHUNK))
        .map(|((s, r), v)| {
            let mut acc = 0.0;
            for i in 0..s.len() {
                s[i] = r[i] - alpha * v[i];
                acc += s[i] * s[i];
            }
            acc
        })
        .collect::<Vec<f64>>()
        .iter()
        .sum()
}

/// `(t·s, t·t)`.
fn stabiliser_dots(t: &[f64], s: &[f64]) -> (f64, f64) {
    t.par_chunks(CHUNK)
        .zip(s.par_chunks(CHUNK))
        .map(|(t, s)| {
            let (mut a1, mut a2) = (0.0, 0.0);
            for i in 0..t.len() {
                a1 += t[i] * s[i];
                a2 += t[i] * t[i];
            }
            (a1, a2)
        })
        .collect::<Vec<(f64, f64)>>()
        .iter()
        .fold((0.0, 0.0), |acc, v| (acc.0 + v.0, acc.1 + v.1))
}

/// The vectors and scalars of one BiCGSTAB run.
struct Bicg {
    r: Vec<f64>,
    rhat: Vec<f64>,
    p: Vec<f64>,
    v: Vec<f64>,
    s: Vec<f64>,
    t: Vec<f64>,
    phat: Vec<f64>,
    shat: Vec<f64>,
    rho: f64,
    alpha: f64,
    omega: f64,
    rho_new: f64,
    rnorm: f64,
    /// `‖r̂‖`, which changes only at a restart.
    rhn: f64,
}

impl Bicg {
    fn new(r: Vec<f64>, rnorm: f64) -> Self {
        let n = r.len();
        let rhat = r.clone();
        let rho_new = vector::dot(&rhat, &r);
        let rhn = vector::norm(&rhat);
        Self {
            r,
            rhat,
            p: vec![0.0; n],
            v: vec![0.0; n],
            s: vec![0.0; n],
            t: vec![0.0; n],
            phat: vec![0.0; n],
            shat: vec![0.0; n],
            rho: 1.0,
            alpha: 1.0,
            omega: 1.0,
            rho_new,
            rnorm,
            rhn,
        }
    }

    /// Has the recursion broken down (`ρ` or `ω` vanished)?
    fn broke_down(&self) -> bool {
        self.rho_new.abs() <= 1e-30 * self.rhn * self.rnorm || self.omega == 0.0
    }

    /// Reset the shadow residual to the current residual and restart the recursion.
    fn restart(&mut self) {
        vector::copy(&self.r, &mut self.rhat);
        self.rhn = vector::norm(&self.rhat);
        self.p.iter_mut().for_each(|v| *v = 0.0);
        self.v.iter_mut().for_each(|v| *v = 0.0);
        self.rho = 1.0;
        self.alpha = 1.0;
        self.omega = 1.0;
        self.rho_new = vector::dot(&self.rhat, &self.r);
    }

    /// `x += α p̂ + ω ŝ; r = s − ω t`; returns `(‖r‖², r̂·r)`.
    fn advance(&mut self, x: &mut [f64]) -> (f64, f64) {
        let (alpha, omega) = (self.alpha, self.omega);
        x.par_chunks_mut(CHUNK)
            .zip(self.r.par_chunks_mut(CHUNK))
            .zip(self.phat.par_chunks(CHUNK))
            .zip(self.shat.par_chunks(CHUNK))
            .zip(self.s.par_chunks(CHUNK))
            .zip(self.t.par_chunks(CHUNK))
            .zip(self.rhat.par_chunks(CHUNK))
            .map(|((((((x, r), ph), sh), s), t), rh)| {
                let (mut a1, mut a2) = (0.0, 0.0);
                for i in 0..x.len() {
                    x[i] += alpha * ph[i] + omega * sh[i];
                    r[i] = s[i] - omega * t[i];
                    a1 += r[i] * r[i];
                    a2 += rh[i] * r[i];
                }
                (a1, a2)
            })
            .collect::<Vec<(f64, f64)>>()
            .iter()
            .fold((0.0, 0.0), |acc, v| (acc.0 + v.0, acc.1 + v.1))
    }
}

#[allow(clippy::too_many_arguments)]
fn bicgstab_inner<A: LinearOperator + ?Sized, P: Preconditioner + ?Sized>(
    a: &A,
    m: &P,
    b: &[f64],
    x: &mut [f64],
    params: &Params,
    name: &str,
    n: usize,
) -> Result<SolveInfo, SolveError> {
    let mut mon = Monitor::new(name, params);
    let bnorm = match rhs_norm(b, x, name)? {
        Start::Norm(v) => v,
        Start::Zero(info) => return Ok(info),
    };
    let mut r = vec![0.0; n];
    residual_into(a, b, x, &mut r);
    let rn = vector::norm(&r);
    if rn / bnorm <= params.tol {
        return Ok(SolveInfo {
            solver: name.into(),
            residual: rn / bnorm,
            ..SolveInfo::default()
        });
    }
    let mut w = Bicg::new(r, rn);
    let mut restarts = 0;
    let mut it = 0;
    while it < params.max_iter {
        if w.broke_down() {
            restarts += 1;
            if restarts > 5 {
                return Err(SolveError::Breakdown {
                    solver: name.into(),
                    restarts,
                    residual: w.rnorm / bnorm,
                });
            }
            w.restart();
            continue;
        }
        it += 1;
        let beta = (w.rho_new / w.rho) * (w.alpha / w.omega);
        w.rho = w.rho_new;
        update_direction(&mut w.p, &w.r, &w.v, beta, w.omega);
        m.apply(&w.p, &mut w.phat);
        a.apply(&w.phat, &mut w.v);
        let rv = vector::dot(&w.rhat, &w.v);
        if rv == 0.0 || !rv.is_finite() {
            w.omega = 0.0;
            continue;
        }
        w.alpha = w.rho / rv;
        let ss = half_step(&mut w.s, &w.r, &w.v, w.alpha);
        if ss.sqrt() / bnorm <= params.tol {
            vector::axpy(w.alpha, &w.phat, x);
            let tr = true_residual(a, b, x, &mut w.t) / bnorm;
            if tr <= params.tol {
                mon.record(it, tr)?;
                return Ok(converged(name, it, tr, mon.history));
            }
            // The recursion drifted: restart from the true residual.
            vector::axpy(-w.alpha, &w.phat, x);
        }
        m.apply(&w.s, &mut w.shat);
        a.apply(&w.shat, &mut w.t);
        let (ts, tt) = stabiliser_dots(&w.t, &w.s);
        w.omega = if tt > 0.0 { ts / tt } else { 0.0 };
        if !w.omega.is_finite() || !w.alpha.is_finite() {
            return Err(SolveError::NonFinite(format!("the {name} iteration")));
        }
        let (rr, rhr) = w.advance(x);
        w.rnorm = rr.sqrt();
        w.rho_new = rhr;
        mon.record(it, w.rnorm / bnorm)?;
        if w.rnorm / bnorm <= params.tol {
            let tr = true_residual(a, b, x, &mut w.t) / bnorm;
            if tr <= params.tol {
                return Ok(converged(name, it, tr, mon.history));
            }
            // Replace the drifted recursive residual by the true one and go on.
            residual_into(a, b, x, &mut w.r);
            w.rnorm = vector::norm(&w.r);
            w.rho_new = vector::dot(&w.rhat, &w.r);
        }
    }
    let tr = true_residual(a, b, x, &mut w.t) / bnorm;
    Err(mon.not_converged(it, tr))
}

/// Preconditioned CG on SPD `a`; `x` holds the guess.
///
/// # Errors
/// See the module docs; [`SolveError::NotSpd`] when `pᵀAp ≤ 0`.
pub fn cg<A: LinearOperator + ?Sized, P: Preconditioner + ?Sized>(
    a: &A,
    m: &P,
    b: &[f64],
    x: &mut [f64],
    params: &Params,
    name: &str,
) -> Result<SolveInfo, SolveError> {
    keep_finite(x, |x| {
        let n = b.len();
        let mut mon = Monitor::new(name, params);
        let bnorm = match rhs_norm(b, x, name)? {
            Start::Norm(v) => v,
            Start::Zero(info) => return Ok(info),
        };
        let mut r = vec![0.0; n];
        residual_into(a, b, x, &mut r);
        let mut z = vec![0.0; n];
        let mut q = vec![0.0; n];
        m.apply(&r, &mut z);
        let mut p = z.clone();
        let mut rz = vector::dot(&r, &z);
        let mut it = 0;
        while it < params.max_iter {
            it += 1;
            a.apply(&p, &mut q);
            let pq = vector::dot(&p, &q);
            if !(pq > 0.0) {
                return Err(SolveError::NotSpd {
                    solver: name.into(),
                    detail: format!("pᵀAp = {pq:e} at iteration {it}"),
                });
            }
            let alpha = rz / pq;
            let rr: f64 = x
                .par_chunks_mut(CHUNK)
                .zip(r.par_chunks_mut(CHUNK))
                .zip(p.par_chunks(CHUNK))
                .zip(q.par_chunks(CHUNK))
                .map(|(((x, r), p), q)| {
                    let mut acc = 0.0;
                    for i in 0..x.len() {
                        x[i] += alpha * p[i];
                        r[i] -= alpha * q[i];
                        acc += r[i] * r[i];
                    }
                    acc
                })
                .collect::<Vec<f64>>()
                .iter()
                .sum();
            let res = rr.sqrt() / bnorm;
            mon.record(it, res)?;
            if res <= params.tol {
                let tr = true_residual(a, b, x, &mut q) / bnorm;
                if tr <= params.tol {
                    return Ok(converged(name, it, tr, mon.history));
                }
                residual_into(a, b, x, &mut r);
            }
            m.apply(&r, &mut z);
            let rz_new = vector::dot(&r, &z);
            let beta = rz_new / rz;
            rz = rz_new;
            vector::xpby(&z, beta, &mut p);
        }
        let tr = true_residual(a, b, x, &mut q) / bnorm;
        Err(mon.not_converged(it, tr))
    })
}

/// Restarted, right-preconditioned GMRES(m); `x` holds the guess.
///
/// # Errors
/// See the module docs.
pub fn gmres<A: LinearOperator + ?Sized, P: Preconditioner + ?Sized>(
    a: &A,
    m: &P,
    b: &[f64],
    x: &mut [f64],
    params: &Params,
    name: &str,
) -> Result<SolveInfo, SolveError> {
    keep_finite(x, |x| gmres_inner(a, m, b, x, params, name))
}

/// The Krylov basis, Hessenberg matrix and Givens rotations of one GMRES(m) cycle.
struct Arnoldi {
    basis: Vec<Vec<f64>>,
    h: Vec<Vec<f64>>,
    cs: Vec<f64>,
    sn: Vec<f64>,
    g: Vec<f64>,
    w: Vec<f64>,
    zt: Vec<f64>,
}

impl Arnoldi {
    fn new(n: usize, restart: usize) -> Self {
        Self {
            basis: (0..=restart).map(|_| vec![0.0; n]).collect(),
            h: vec![vec![0.0; restart]; restart + 1],
            cs: vec![0.0; restart],
            sn: vec![0.0; restart],
            g: vec![0.0; restart + 1],
            w: vec![0.0; n],
            zt: vec![0.0; n],
        }
    }

    /// `v_0 = r/‖r‖` for `r = b − A x`; returns `‖r‖`.
    fn start<A: LinearOperator + ?Sized>(&mut self, a: &A, b: &[f64], x: &[f64]) -> f64 {
        a.apply(x, &mut self.w);
        for i in 0..b.len() {
            self.basis[0][i] = b[i] - self.w[i];
        }
        vector::norm(&self.basis[0])
    }

    fn normalise_start(&mut self, beta: f64) {
        let inv = 1.0 / beta;
        self.basis[0].par_iter_mut().for_each(|v| *v *= inv);
        self.g.iter_mut().for_each(|v| *v = 0.0);
        self.g[0] = beta;
    }

    /// Column `k` of the Hessenberg matrix (modified Gram–Schmidt of `A M⁻¹ v_k`) and
    /// `v_{k+1}`; returns `h_{k+1,k}`.
    fn expand<A: LinearOperator + ?Sized, P: Preconditioner + ?Sized>(
        &mut self,
        a: &A,
        m: &P,
        k: usize,
    ) -> f64 {
        m.apply(&self.basis[k], &mut self.zt);
        a.apply(&self.zt, &mut self.w);
        for j in 0..=k {
            let hj = vector::dot(&self.w, &self.basis[j]);
            self.h[j][k] = hj;
            vector::axpy(-hj, &self.basis[j], &mut self.w);
        }
        let hn = vector::norm(&self.w);
        self.h[k + 1][k] = hn;
        if hn > 0.0 {
            let inv = 1.0 / hn;
            let (_, tail) = self.basis.split_at_mut(k + 1);
            tail[0]
                .par_iter_mut()
                .zip(self.w.par_iter())
                .for_each(|(v, w)| *v = w * inv);
        }
        hn
    }

    /// Apply the earlier rotations to column `k` and make the one that zeroes `h_{k+1,k}`;
    /// `None` on a breakdown (`h_kk = h_{k+1,k} = 0`).
    fn rotate(&mut self, k: usize) -> Option<()> {
        let h = &mut self.h;
        for j in 0..k {
            let t = self.cs[j] * h[j][k] + self.sn[j] * h[j + 1][k];
            h[j + 1][k] = -self.sn[j] * h[j][k] + self.cs[j] * h[j + 1][k];
            h[j][k] = t;
        }
        let d = (h[k][k] * h[k][k] + h[k + 1][k] * h[k + 1][k]).sqrt();
        if d == 0.0 {
            return None;
        }
        self.cs[k] = h[k][k] / d;
        self.sn[k] = h[k + 1][k] / d;
        h[k][k] = d;
        h[k + 1][k] = 0.0;
        self.g[k + 1] = -self.sn[k] * self.g[k];
        self.g[k] *= self.cs[k];
        Some(())
    }

    /// `y = H⁻¹ g` over the first `k` columns, then `x += M⁻¹ V y`.
    fn update<P: Preconditioner + ?Sized>(&mut self, m: &P, k: usize, x: &mut [f64]) {
        let mut y = vec![0.0; k];
        for i in (0..k).rev() {
            let mut s = self.g[i];
            for j in i + 1..k {
                s -= self.h[i][j] * y[j];
            }
            y[i] = s / self.h[i][i];
        }
        self.w.iter_mut().for_each(|v| *v = 0.0);
        for (j, yj) in y.iter().enumerate() {
            vector::axpy(*yj, &self.basis[j], &mut self.w);
        }
        m.apply(&self.w, &mut self.zt);
        vector::axpy(1.0, &self.zt, x);
    }
}

fn gmres_inner<A: LinearOperator + ?Sized, P: Preconditioner + ?Sized>(
    a: &A,
    m: &P,
    b: &[f64],
    x: &mut [f64],
    params: &Params,
    name: &str,
) -> Result<SolveInfo, SolveError> {
    let restart = params.restart.max(1);
    let mut mon = Monitor::new(name, params);
    let bnorm = match rhs_norm(b, x, name)? {
        Start::Norm(v) => v,
        Start::Zero(info) => return Ok(info),
    };
    let mut w = Arnoldi::new(b.len(), restart);
    let mut it = 0;
    loop {
        let beta = w.start(a, b, x);
        if beta / bnorm <= params.tol {
            return Ok(converged(name, it, beta / bnorm, mon.history));
        }
        if it >= params.max_iter {
            return Err(mon.not_converged(it, beta / bnorm));
        }
        w.normalise_start(beta);
        let mut k_used = 0;
        for k in 0..restart {
            if it >= params.max_iter {
                break;
            }
            it += 1;
            let hn = w.expand(a, m, k);
            if w.rotate(k).is_none() {
                return Err(SolveError::Breakdown {
                    solver: name.into(),
                    restarts: 0,
                    residual: w.g[k].abs() / bnorm,
                });
            }
            k_used = k + 1;
            let res = w.g[k + 1].abs() / bnorm;
            mon.record(it, res)?;
            if res <= params.tol || hn == 0.0 {
                break;
            }
        }
        w.update(m, k_used, x);
        if !x.iter().all(|v| v.is_finite()) {
            return Err(SolveError::NonFinite(format!("the {name} iteration")));
        }
    }
}

/// The inner solve of [`refine`]: `d ≈ Ã⁻¹ r` from `d = 0` to `params.tol`.
type InnerSolve<'a, Q> =
    dyn Fn(&CsrMatrix<f32>, &Q, &[f64], &mut [f64], &Params) -> Result<SolveInfo, SolveError> + 'a;

/// f64 iterative refinement around an f32 inner solve ([`Precision::Refined`]): `r = b − A x`
/// with the f64 `a` (original numbering), `low d = r` by `inner` (in the numbering of `low`
/// and `pc`: `order[k]` the original index of position `k`, or the original numbering), then
/// `x += d`, until `‖r‖ ≤ tol ‖b‖`; each inner solve reduces its residual by
/// [`REFINE_INNER_TOL`], or by less where that already reaches half the tolerance. Iterations are the inner solves' in all; the history is
/// the true residual before each step.
#[allow(clippy::too_many_arguments)]
fn refine<Q: Preconditioner + ?Sized>(
    a: &CsrMatrix,
    low: &CsrMatrix<f32>,
    pc: &Q,
    order: Option<&[u32]>,
    b: &[f64],
    x: &mut [f64],
    params: &Params,
    name: &str,
    inner: &InnerSolve<'_, Q>,
) -> Result<SolveInfo, SolveError> {
    let bnorm = match rhs_norm(b, x, name)? {
        Start::Zero(info) => return Ok(info),
        Start::Norm(n) => n,
    };
    let mut inner_params = Params {
        history: false,
        precision: Precision::F64,
        ..*params
    };
    let n = b.len();
    let (mut r, mut d) = (vec![0.0; n], vec![0.0; n]);
    let (mut rp, mut dp) = match order {
        Some(_) => (vec![0.0; n], vec![0.0; n]),
        None => (Vec::new(), Vec::new()),
    };
    let mut history = Vec::new();
    let (mut total, mut last) = (0, f64::INFINITY);
    for steps in 0..=REFINE_MAX_STEPS {
        residual_into(a, b, x, &mut r);
        let rel = vector::norm(&r) / bnorm;
        if !rel.is_finite() {
            return Err(SolveError::NonFinite(format!("the {name} refinement")));
        }
        if params.history {
            history.push(rel);
        }
        if rel <= params.tol {
            return Ok(converged(name, total, rel, history));
        }
        if rel > 0.5 * last {
            // The f32 matrix cannot resolve the correction (κ(A) too large for f32).
            return Err(SolveError::Refinement {
                solver: name.into(),
                steps,
                iterations: total,
                residual: last.min(rel),
            });
        }
        if total >= params.max_iter {
            return Err(SolveError::NotConverged {
                solver: name.into(),
                iterations: total,
                residual: rel,
                tol: params.tol,
            });
        }
        last = rel;
        // Reduce by REFINE_INNER_TOL, or only as far as the tolerance still asks, within
        // what is left of the iteration budget.
        inner_params.tol = REFINE_INNER_TOL.max(0.5 * params.tol / rel).min(0.5);
        inner_params.max_iter = params.max_iter - total;
        let info = match order {
            Some(order) => {
                rp.par_iter_mut()
                    .zip(order.par_iter())
                    .for_each(|(v, &i)| *v = r[i as usize]);
                dp.iter_mut().for_each(|v| *v = 0.0);
                let info = inner(low, pc, &rp, &mut dp, &inner_params)
                    .map_err(|e| inner_failed(e, name, steps, total, last))?;
                for (k, &i) in order.iter().enumerate() {
                    d[i as usize] = dp[k];
                }
                info
            }
            None => {
                d.iter_mut().for_each(|v| *v = 0.0);
                inner(low, pc, &r, &mut d, &inner_params)
                    .map_err(|e| inner_failed(e, name, steps, total, last))?
            }
        };
        total += info.iterations;
        vector::axpy(1.0, &d, x);
    }
    Err(SolveError::NotConverged {
        solver: name.into(),
        iterations: total,
        residual: last,
        tol: params.tol,
    })
}

/// An inner solve's failure as the refinement's (it stopped gaining).
fn inner_failed(e: SolveError, name: &str, steps: usize, total: usize, last: f64) -> SolveError {
    match e {
        SolveError::Stagnation { iterations, .. }
        | SolveError::NotConverged { iterations, .. }
        | SolveError::Breakdown {
            restarts: iterations,
            ..
        } => SolveError::Refinement {
            solver: name.into(),
            steps,
            iterations: total + iterations,
            residual: last,
        },
        e => e,
    }
}

macro_rules! krylov_solver {
    ($(#[$m:meta])* $name:ident, $f:ident, $base:expr) => {
        $(#[$m])*
        ///
        /// The preconditioner is a type parameter ([`Factor`]): `Bicgstab<Ilu0>` fixes it at
        /// compile time, the default [`AnyPreconditioner`] takes a [`PreconditionerKind`] at
        /// run time. Kept alive across solves, the solver refactors its preconditioner in place
        /// while the matrix pattern holds ([`LinearSolver::reuse`] counts both cases).
        pub struct $name<P: Factor = AnyPreconditioner> {
            /// Parameters.
            pub params: Params,
            /// Options of the preconditioner (its kind for [`AnyPreconditioner`]).
            pub options: P::Options,
            precond: Option<P>,
            /// Level-ordered system `P A Pᵀ` and preconditioner, when the preconditioner has
            /// one (ILU/IC on a structurally symmetric pattern with wide levels).
            permuted: Option<(CsrMatrix, PermutedPreconditioner)>,
            /// The matrix in f32, in the iteration's numbering ([`Precision::Refined`]).
            low: Option<CsrMatrix<f32>>,
            reuse: ReuseStats,
        }

        impl $name<AnyPreconditioner> {
            /// With the given parameters and a preconditioner chosen at run time.
            pub fn new(params: Params, kind: PreconditionerKind) -> Self {
                Self::with_options(params, kind)
            }
            /// The run-time preconditioner kind.
            pub fn kind(&self) -> PreconditionerKind {
                self.options
            }
        }

        impl<P: Factor> $name<P> {
            /// With the given parameters and preconditioner options.
            pub fn with_options(params: Params, options: P::Options) -> Self {
                Self { params, options, precond: None, permuted: None, low: None, reuse: ReuseStats::default() }
            }
            /// With the given parameters and the preconditioner's default options.
            pub fn with_params(params: Params) -> Self {
                Self::with_options(params, P::Options::default())
            }
        }

        impl<P: Factor> Default for $name<P> {
            fn default() -> Self {
                Self::with_params(Params::default())
            }
        }

        impl<P: Factor> LinearSolver for $name<P> {
            fn name(&self) -> String {
                let precision = match self.params.precision {
                    // A preconditioner that fixes its own storage ignores `mixed`.
                    Precision::Mixed if !P::follows_precision(&self.options) => "",
                    p => p.suffix(),
                };
                format!("{}{}{}", $base, P::suffix(&self.options), precision)
            }
            fn setup(&mut self, a: &CsrMatrix) -> Result<(), SolveError> {
                if a.nrows() != a.ncols() {
                    return Err(SolveError::Dimension { rows: a.nrows(), cols: a.ncols(), rhs: 0, x: 0 });
                }
                // Release the shared factor first so that it can be refactored in place.
                self.permuted = None;
                self.low = None;
                let reused = match self.precond.as_mut() {
                    Some(p) => p.refactor(a)?,
                    None => false,
                };
                if !reused {
                    self.precond = Some(P::factor_with(a, &self.options, self.params.precision)?);
                }
                self.reuse.record(reused);
                if let Some(pp) = self.precond.as_ref().and_then(|p| p.permuted()) {
                    let ap = a.permuted(pp.order());
                    self.permuted = Some((ap, pp));
                }
                if self.params.precision == Precision::Refined {
                    self.low = Some(match self.permuted.as_ref() {
                        Some((ap, _)) => ap.cast(),
                        None => a.cast(),
                    });
                }
                Ok(())
            }
            fn solve_prepared(&mut self, a: &CsrMatrix, b: &[f64], x: &mut [f64]) -> Result<SolveInfo, SolveError> {
                super::check_dims(a, b, x)?;
                if self.precond.is_none() {
                    self.setup(a)?;
                }
                let name = self.name();
                if let Some(low) = self.low.as_ref() {
                    if let Some((_, pp)) = self.permuted.as_ref() {
                        let inner = |m: &CsrMatrix<f32>, q: &PermutedPreconditioner, r: &[f64], d: &mut [f64], ps: &Params| $f(m, q, r, d, ps, &name);
                        return refine(a, low, pp, Some(pp.order()), b, x, &self.params, &name, &inner);
                    }
                    let p = self.precond.as_ref().expect("set up above");
                    let inner = |m: &CsrMatrix<f32>, q: &P, r: &[f64], d: &mut [f64], ps: &Params| $f(m, q, r, d, ps, &name);
                    return refine(a, low, p, None, b, x, &self.params, &name, &inner);
                }
                if let Some((ap, pp)) = self.permuted.as_ref() {
                    // Iterate on P A Pᵀ with P b and P x; norms are unchanged by P.
                    let order = pp.order();
                    let bp: Vec<f64> = order.par_iter().map(|&i| b[i as usize]).collect();
                    let mut xp: Vec<f64> = order.par_iter().map(|&i| x[i as usize]).collect();
                    let res = $f(ap, pp, &bp, &mut xp, &self.params, &name);
                    for (k, &i) in order.iter().enumerate() {
                        x[i as usize] = xp[k];
                    }
                    return res;
                }
                let p = self.precond.as_ref().expect("set up above");
                $f(a, p, b, x, &self.params, &name)
            }
            fn reuse(&self) -> ReuseStats {
                self.reuse
            }
            fn solve_replicated(&mut self, sys: &ReplicatedSystem, b: &[f64], x: &mut [f64]) -> Option<Result<SolveInfo, SolveError>> {
                // Iterative refinement keeps an f32 copy of the assembled matrix: not here.
                if !P::replicates(&self.options) || self.params.precision == Precision::Refined {
                    return None;
                }
                let n = sys.dim();
                if b.len() != n || x.len() != n {
                    return Some(Err(SolveError::Dimension { rows: n, cols: n, rhs: b.len(), x: x.len() }));
                }
                let name = self.name();
                let t0 = std::time::Instant::now();
                let pre: Result<Box<dyn Preconditioner>, SolveError> = if self.params.precision.f32_factor() {
                    ReplicatedIlu0::<f32>::new(sys).map(|p| Box::new(p) as Box<dyn Preconditioner>)
                } else {
                    ReplicatedIlu0::<f64>::new(sys).map(|p| Box::new(p) as Box<dyn Preconditioner>)
                };
                let pre = match pre {
                    Ok(p) => p,
                    Err(e) => return Some(Err(e)),
                };
                self.reuse.record(false);
                let setup = t0.elapsed().as_secs_f64();
                let t1 = std::time::Instant::now();
                Some($f(sys, &*pre, b, x, &self.params, &name).map(|mut info| {
                    info.setup_seconds = setup;
                    info.solve_seconds = t1.elapsed().as_secs_f64();
                    info.residual = super::relative_residual(sys, b, x);
                    info
                }))
            }
            fn fresh(&self) -> Box<dyn LinearSolver> {
                Box::new(Self::with_options(self.params, self.options.clone()))
            }
        }
    };
}

krylov_solver!(
    /// BiCGSTAB over an assembled matrix (non-symmetric systems).
    Bicgstab, bicgstab, "bicgstab");
krylov_solver!(
    /// Restarted GMRES(m) over an assembled matrix.
    Gmres, gmres, "gmres");
krylov_solver!(
    /// Preconditioned CG over an assembled SPD matrix.
    Cg, cg, "cg");
