//! Composing a simulation from parts of one's own: a particle↔grid transfer, a linear solver
//! and a codim-1/2 force, each defined in this file, plugged into the built-in droplet scene
//! next to the crate's own parts. Prints what every step did.
//!
//! ```sh
//! cargo run --release --example compose            # 24³ droplet, 40 steps
//! cargo run --release --example compose -- --short # 12³, 6 steps (CI)
//! ```

use codim::forces::{Force, ForceContext, ForceError};
use codim::grid::{GridTransfer, MacGrid};
use codim::scene::Effect;
use codim::sim::Simulation;
use codim::solver::{CsrMatrix, LinearOperator, LinearSolver, SolveError, SolveInfo, WithFallback};
use nalgebra::Vector3;

/// A PIC transfer written from the grid's trilinear stencils: particles → grid as the
/// mass-weighted mean velocity on each face, grid → particles as the interpolated velocity.
#[derive(Debug, Default)]
struct StencilPic;

impl GridTransfer for StencilPic {
    fn p2g(&mut self, grid: &mut MacGrid, x: &[Vector3<f64>], u: &[Vector3<f64>], m: &[f64]) {
        for a in 0..3 {
            grid.u[a].iter_mut().for_each(|v| *v = 0.0);
            grid.mass[a].iter_mut().for_each(|v| *v = 0.0);
            for ((xp, up), mp) in x.iter().zip(u).zip(m) {
                let Some(st) = grid.stencil(a, xp) else {
                    continue;
                };
                for s in 0..8 {
                    grid.mass[a][st.idx[s]] += st.w[s] * mp;
                    grid.u[a][st.idx[s]] += st.w[s] * mp * up[a];
                }
            }
            for (v, &mf) in grid.u[a].iter_mut().zip(&grid.mass[a]) {
                *v = if mf > 0.0 { *v / mf } else { 0.0 };
            }
            grid.u_saved[a].clone_from(&grid.u[a]);
        }
    }
    fn g2p(&mut self, grid: &MacGrid, x: &[Vector3<f64>], u: &mut [Vector3<f64>]) {
        for (xp, up) in x.iter().zip(u.iter_mut()) {
            for a in 0..3 {
                if let Some(st) = grid.stencil(a, xp) {
                    up[a] = (0..8).map(|s| st.w[s] * grid.u[a][st.idx[s]]).sum();
                }
            }
        }
    }
    fn name(&self) -> &'static str {
        "stencil-pic"
    }
}

/// BiCGSTAB with a Jacobi preconditioner, written out (van der Vorst 1992, right
/// preconditioned): the coupled system of surface tension and incompressibility is not
/// symmetric. No restart on breakdown: the crate's `WithFallback` puts the direct LU behind it.
#[derive(Debug, Clone)]
struct JacobiBicgstab {
    tol: f64,
    max_iter: usize,
    inv_diag: Vec<f64>,
}

impl JacobiBicgstab {
    fn new(tol: f64) -> Self {
        Self {
            tol,
            max_iter: 5000,
            inv_diag: Vec::new(),
        }
    }
    fn precondition(&self, r: &[f64], z: &mut [f64]) {
        z.iter_mut()
            .zip(r)
            .zip(&self.inv_diag)
            .for_each(|((z, r), d)| *z = r * d);
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl LinearSolver for JacobiBicgstab {
    fn name(&self) -> String {
        "jacobi-bicgstab (example)".into()
    }
    fn setup(&mut self, a: &CsrMatrix) -> Result<(), SolveError> {
        self.inv_diag = a
            .diagonal()
            .iter()
            .map(|d| if *d != 0.0 { 1.0 / d } else { 1.0 })
            .collect();
        Ok(())
    }
    fn solve_prepared(
        &mut self,
        a: &CsrMatrix,
        b: &[f64],
        x: &mut [f64],
    ) -> Result<SolveInfo, SolveError> {
        let n = b.len();
        let bn = dot(b, b).sqrt();
        let done = |it: usize, res: f64| SolveInfo {
            solver: "jacobi-bicgstab (example)".into(),
            iterations: it,
            residual: res,
            ..SolveInfo::default()
        };
        if bn == 0.0 {
            x.iter_mut().for_each(|v| *v = 0.0);
            return Ok(done(0, 0.0));
        }
        let mut r = vec![0.0; n];
        a.apply(x, &mut r);
        r.iter_mut().zip(b).for_each(|(r, b)| *r = b - *r);
        let rhat = r.clone();
        let (mut p, mut v) = (vec![0.0; n], vec![0.0; n]);
        let (mut phat, mut s, mut shat, mut t) =
            (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let (mut rho, mut alpha, mut omega) = (1.0, 1.0, 1.0);
        for it in 1..=self.max_iter {
            let rho_new = dot(&rhat, &r);
            if rho_new == 0.0 || omega == 0.0 {
                break;
            }
            let beta = (rho_new / rho) * (alpha / omega);
            rho = rho_new;
            for i in 0..n {
                p[i] = r[i] + beta * (p[i] - omega * v[i]);
            }
            self.precondition(&p, &mut phat);
            a.apply(&phat, &mut v);
            alpha = rho / dot(&rhat, &v);
            for i in 0..n {
                s[i] = r[i] - alpha * v[i];
            }
            self.precondition(&s, &mut shat);
            a.apply(&shat, &mut t);
            omega = dot(&t, &s) / dot(&t, &t);
            for i in 0..n {
                x[i] += alpha * phat[i] + omega * shat[i];
                r[i] = s[i] - omega * t[i];
            }
            let res = dot(&r, &r).sqrt() / bn;
            if !res.is_finite() {
                return Err(SolveError::NonFinite(
                    "the example BiCGSTAB iteration".into(),
                ));
            }
            if res <= self.tol {
                return Ok(done(it, res));
            }
        }
        Err(SolveError::NotConverged {
            solver: self.name(),
            iterations: self.max_iter,
            residual: dot(&r, &r).sqrt() / bn,
            tol: self.tol,
        })
    }
    fn fresh(&self) -> Box<dyn LinearSolver> {
        Box::new(Self::new(self.tol))
    }
}

/// Air drag on codim-1/2 particles, `f = −c S u` (N) with the control area `S`: no explicit
/// part (`f̄ = f(x, 0) = 0`) and a diagonal implicit one, `L̄ = Δt ∂f/∂u = −c S Δt` (kg).
#[derive(Debug, Clone, Copy)]
struct AirDrag {
    /// Drag coefficient c (kg/(m²·s)).
    c: f64,
}

impl Force for AirDrag {
    fn name(&self) -> &'static str {
        "air-drag (example)"
    }
    fn add_force(
        &self,
        ctx: &ForceContext<'_>,
        _x: &[Vector3<f64>],
        u: &[Vector3<f64>],
        f: &mut [Vector3<f64>],
    ) -> Result<(), ForceError> {
        let areas = &ctx.tension()?.areas;
        for i in 0..f.len() {
            if !ctx.subset.fixed[i] {
                f[i] -= self.c * areas[i].surface * u[i];
            }
        }
        Ok(())
    }
    fn add_implicit(
        &self,
        ctx: &ForceContext<'_>,
        lbar: &mut Vec<(usize, usize, f64)>,
    ) -> Result<(), ForceError> {
        let areas = &ctx.tension()?.areas;
        for (i, (a, fixed)) in areas.iter().zip(&ctx.subset.fixed).enumerate() {
            if !fixed {
                lbar.push((i, i, -self.c * a.surface * ctx.dt));
            }
        }
        Ok(())
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let short = std::env::args().any(|a| a == "--short");
    let (resolution, steps) = if short { (12, 6) } else { (24, 40) };
    // The Rayleigh droplet of the validations (R = 12.8 mm, σ = 0.03 N/m, zero gravity), as a
    // scene file would give it.
    let params = codim::validate::droplet::DropletParams {
        resolution,
        ..Default::default()
    };
    let scene = params.scene()?;
    assert!(scene.has(Effect::SurfaceTension));
    let mut sim = Simulation::builder(scene)
        .transfer(StencilPic)
        .coupled_solver(WithFallback::new(Box::new(JacobiBicgstab::new(1e-9))))
        .force(AirDrag { c: 0.05 })
        .build()?;
    println!(
        "stages: {}\n{:>4} {:>10} {:>12} {:>10} {:>8} {:>8}  answered by",
        sim.stages().join(" → "),
        "step",
        "t (s)",
        "KE (J)",
        "skin",
        "iter",
        "reused"
    );
    for _ in 0..steps {
        let st = sim.step()?;
        println!(
            "{:>4} {:>10.4} {:>12.4e} {:>10} {:>8} {:>8}  {}",
            st.step,
            st.time,
            st.kinetic_energy,
            st.particles[1],
            st.pressure.iterations,
            st.solver_reuse.coupled.reused,
            st.pressure.solver
        );
    }
    Ok(())
}
