//! Grid → particles (paper Alg. 1 step 8) and advection (step 1 of the next step): the grid's
//! particles take the grid velocity through the transfer and move through it by RK2 in
//! CFL-limited substeps; a volume's skin moves with the grid too; films and filaments move
//! with their own solved velocity `uⁿ⁺¹`; codim-3 droplets are ballistic.
//!
//! Why a volume's skin moves with the grid (measured): a skin particle held by constraint
//! faces has more velocity unknowns than the constraint faces fix (each face fixes only a
//! weighted mean), so the solve leaves it a zero-mean jitter of the order of its free
//! acceleration (median 0.026 m/s after one step of a resting droplet). The surface tension it
//! carries has reached the grid through the constraint impulses. Moving every skin particle
//! with its own solved velocity let a droplet spread on a plane (32³) gain energy after it had
//! come to rest (1e-6 J → 70 J in 200 steps), and so did keeping it only for skin more than a
//! cell from any fluid cell (1e3 J by step 342). A skin fragment far from the volume therefore
//! moves with the extrapolated grid velocity, which is 0 four cells out: it stops rather than
//! flies off.

use super::{Stage, StageId, StepContext, StepError};
use crate::grid::advect::substeps;
use crate::particles::Codim;
use nalgebra::Vector3;

/// Grid → particles for the grid's particles.
#[derive(Debug, Clone, Copy, Default)]
pub struct ToParticles;

impl Stage for ToParticles {
    fn name(&self) -> &'static str {
        StageId::ToParticles.name()
    }
    fn run(&mut self, ctx: &mut StepContext<'_>) -> Result<(), StepError> {
        if !ctx.has_grid() {
            return Ok(());
        }
        let clock = std::time::Instant::now();
        let g = &mut ctx.grid;
        ctx.backend.to_particles(&g.x, &mut g.u);
        ctx.stats.wall.transfer += clock.elapsed().as_secs_f64();
        Ok(())
    }
}

/// Advection of every particle.
#[derive(Debug, Clone, Copy, Default)]
pub struct Advect;

impl Advect {
    /// The grid's particles: RK2 through the grid in substeps; returns the substep count.
    fn grid_particles(ctx: &mut StepContext<'_>) -> usize {
        let dt = ctx.config.dt;
        let g = &mut ctx.grid;
        let umax = g.u.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let n = substeps(umax, dt, ctx.config.max_cfl, ctx.backend.lattice().dx);
        ctx.backend.advect(&mut g.x, dt, n, ctx.solid);
        n
    }

    /// A volume's skin (codim 1, no film thickness, not fixed) takes the grid velocity (or,
    /// with `skin_pic_ratio < 1`, a blend with `u** + Δv`) and moves through the grid; returns
    /// which subset entries moved. A skin the grid carried ([`super::StepConfig::skin_on_grid`])
    /// has moved with its particles and takes their new velocity. A skin the coupling immersed in the grid already has the
    /// grid's velocity as its `uⁿ⁺¹` and moves by it, `xⁿ + Δt uⁿ⁺¹`, where the backward step
    /// of its tension put it (left to [`Advect::own_velocity`]).
    fn skin(ctx: &mut StepContext<'_>, n: usize) -> Vec<bool> {
        let Some(s) = ctx.surface.as_mut() else {
            return Vec::new();
        };
        let p = &mut ctx.state.particles;
        let rows = &s.system.rows;
        let mut moved = vec![false; rows.len()];
        if ctx.config.skin_on_grid {
            // The grid carried the skin: it has its velocity and position already.
            let mut at = vec![usize::MAX; p.len()];
            for (j, &i) in ctx.grid.index.iter().enumerate() {
                at[i] = j;
            }
            for (k, &i) in rows.iter().enumerate() {
                if let Some(&j) = at.get(i).filter(|&&j| j != usize::MAX) {
                    s.u[k] = ctx.grid.u[j];
                    moved[k] = true;
                }
            }
            return moved;
        }
        let immersed = ctx.coupled.as_ref().map_or(&[][..], |r| &r.immersed[..]);
        let skin: Vec<usize> = (0..rows.len())
            .filter(|&k| p.is_volume_skin(rows[k]) && !immersed.get(k).copied().unwrap_or(false))
            .collect();
        let r = ctx.config.skin_pic_ratio;
        let mut xk: Vec<Vector3<f64>> = skin.iter().map(|&k| s.x[k]).collect();
        for (j, &k) in skin.iter().enumerate() {
            let pic = ctx.backend.velocity_at(&xk[j]);
            s.u[k] = match ctx.backend.velocity_change_at(&xk[j]) {
                Some(dv) if r < 1.0 => r * pic + (1.0 - r) * (p.u[rows[k]] + dv),
                _ => pic,
            };
        }
        ctx.backend.advect(&mut xk, ctx.config.dt, n, ctx.solid);
        for (j, &k) in skin.iter().enumerate() {
            p.x[rows[k]] = xk[j];
            moved[k] = true;
        }
        moved
    }

    /// Codim-1/2 particles take `uⁿ⁺¹` and, unless already moved with the grid,
    /// `x += Δt uⁿ⁺¹` (a fixed particle's `uⁿ⁺¹` is its prescribed velocity, a ring's
    /// `velocity`); codim 3 moves ballistically. All stay inside the grid's box.
    fn own_velocity(ctx: &mut StepContext<'_>, moved: &[bool]) {
        let dt = ctx.config.dt;
        let lat = ctx.backend.lattice();
        let (lo, hi) = (lat.origin, lat.upper());
        let p = &mut ctx.state.particles;
        if let Some(s) = ctx.surface.as_ref() {
            for (k, &i) in s.system.rows.iter().enumerate() {
                p.u[i] = s.u[k];
                if !moved.get(k).copied().unwrap_or(false) {
                    p.x[i] += dt * s.u[k];
                    if p.fixed[i] {
                        p.x[i] = p.x[i].sup(&lo).inf(&hi);
                    } else {
                        stay_in_box(&mut p.x[i], &mut p.u[i], &lo, &hi);
                    }
                }
            }
            let beta = ctx.config.skin_shift;
            if beta > 0.0 {
                let immersed = ctx.coupled.as_ref().map_or(&[][..], |r| &r.immersed[..]);
                let h = ctx.config.surface.map_or(lat.dx, |c| c.h);
                shift_immersed_skin(p, s, immersed, h, beta);
            }
            let kappa = ctx.config.skin_hold;
            if kappa > 0.0 {
                let immersed = ctx.coupled.as_ref().map_or(&[][..], |r| &r.immersed[..]);
                let h = ctx.config.surface.map_or(lat.dx, |c| c.h);
                hold_immersed_skin(p, s, immersed, h, ctx.config, kappa);
            }
            for i in 0..p.len() {
                if p.codim[i] == Codim::Droplet {
                    p.x[i] += dt * p.u[i];
                    stay_in_box(&mut p.x[i], &mut p.u[i], &lo, &hi);
                }
            }
            if let Some(phi) = ctx.solid {
                for (k, &i) in s.system.rows.iter().enumerate() {
                    if !moved.get(k).copied().unwrap_or(false) && !p.fixed[i] {
                        collide(phi, &mut p.x[i], &mut p.u[i], 0.25 * lat.dx, lat.dx);
                    }
                }
                for i in 0..p.len() {
                    if p.codim[i] == Codim::Droplet && !p.fixed[i] {
                        collide(phi, &mut p.x[i], &mut p.u[i], 0.25 * lat.dx, lat.dx);
                    }
                }
            }
        }
    }
}

/// The grid's box is a closed wall for a particle that moves with its own velocity: one that
/// left it goes back onto the face it crossed and loses its velocity into that face (without
/// this it sat on the face with its velocity, and its kinetic energy, kept forever).
pub fn stay_in_box(
    x: &mut Vector3<f64>,
    u: &mut Vector3<f64>,
    lo: &Vector3<f64>,
    hi: &Vector3<f64>,
) {
    for a in 0..3 {
        if x[a] < lo[a] {
            x[a] = lo[a];
            u[a] = u[a].max(0.0);
        } else if x[a] > hi[a] {
            x[a] = hi[a];
            u[a] = u[a].min(0.0);
        }
    }
}

/// A particle that moved on its own velocity into a solid (`φ(x) < 0`) goes back along the
/// outward normal `n = ∇φ/|∇φ|` (central differences over `10⁻³ Δx`) to `φ = offset` (m) and
/// loses the part of its velocity into the solid, `u ← u − n min(u·n, 0)`: no penetration,
/// and its velocity along the wall kept (no sticking). Outside a solid nothing changes.
fn collide(
    phi: crate::grid::projection::SolidPhi<'_>,
    x: &mut Vector3<f64>,
    u: &mut Vector3<f64>,
    offset: f64,
    dx: f64,
) {
    let d = phi(x);
    if !(d < 0.0) {
        return;
    }
    let Some(n) = crate::grid::advect::solid_normal(phi, x, dx) else {
        return;
    };
    *x += n * (offset - d);
    *u -= n * u.dot(&n).min(0.0);
}

impl Stage for Advect {
    fn name(&self) -> &'static str {
        StageId::Advect.name()
    }
    fn run(&mut self, ctx: &mut StepContext<'_>) -> Result<(), StepError> {
        let clock = std::time::Instant::now();
        let mut moved = Vec::new();
        let mut n = 1;
        if ctx.has_grid() {
            n = Self::grid_particles(ctx);
            moved = Self::skin(ctx, n);
            let p = &mut ctx.state.particles;
            let g = &ctx.grid;
            for (k, &i) in g.index.iter().enumerate() {
                p.x[i] = g.x[k];
                p.u[i] = g.u[k];
            }
        }
        Self::own_velocity(ctx, &moved);
        ctx.stats.substeps = n;
        ctx.stats.wall.advection += clock.elapsed().as_secs_f64();
        Ok(())
    }
}

/// The tangential redistribution of a skin (`numerics.skin_shift`): the displacement of each
/// particle `k` with `on[k]`,
/// ```text
/// δx_k = (I − n_k n_kᵀ) β h Σ_q w_q ê_qk / Σ_q w_q,   w_q = (1 − r_kq/h)²,  ê_qk = (x_k − x_q)/r_kq
/// ```
/// over its neighbours `q` with `on[q]` closer than `h` (m): away from its denser side, into
/// a hole opening beside it, and 0 in a uniform patch; the normal part is removed, so the
/// surface's shape is kept to second order in `|δx|/R`. `|δx| ≤ β h`.
pub fn tangential_shift<I: IntoIterator<Item = usize>>(
    x: &[Vector3<f64>],
    normals: &[Vector3<f64>],
    on: &[bool],
    neighbours: impl Fn(usize) -> I,
    h: f64,
    beta: f64,
) -> Vec<Vector3<f64>> {
    let is_on = |k: usize| on.get(k).copied().unwrap_or(false);
    (0..x.len())
        .map(|k| {
            if !is_on(k) {
                return Vector3::zeros();
            }
            let (mut acc, mut norm) = (Vector3::zeros(), 0.0);
            for q in neighbours(k) {
                if q == k || !is_on(q) {
                    continue;
                }
                let d = x[k] - x[q];
                let r = d.norm();
                if r <= 0.0 || r >= h {
                    continue;
                }
                let w = (1.0 - r / h).powi(2);
                acc += w * d / r;
                norm += w;
            }
            if norm == 0.0 {
                return Vector3::zeros();
            }
            let delta = beta * h * acc / norm;
            let n = normals.get(k).copied().unwrap_or_else(Vector3::zeros);
            delta - n * n.dot(&delta)
        })
        .collect()
}

/// [`super::skin_hold::hold`] of the immersed, not fixed skin after it moved, on the volume
/// particles where the grid put them, along the skin's outward normals.
fn hold_immersed_skin(
    p: &mut crate::particles::Particles,
    s: &super::SurfaceState,
    immersed: &[bool],
    h: f64,
    cfg: &super::StepConfig,
    kappa: f64,
) {
    let rows = &s.system.rows;
    let on: Vec<bool> = (0..rows.len())
        .map(|k| immersed.get(k).copied().unwrap_or(false) && !p.fixed[rows[k]])
        .collect();
    if !on.iter().any(|&b| b) {
        return;
    }
    let Some(fill) = super::skin_hold::VolumeFill::of(p, h, cfg.density) else {
        return;
    };
    let x: Vec<Vector3<f64>> = rows.iter().map(|&i| p.x[i]).collect();
    let normals: Vec<Vector3<f64>> = rows.iter().map(|&i| p.normal[i]).collect();
    let d = super::skin_hold::hold(&x, &normals, &on, &fill, cfg.spacing, cfg.skin_fill, kappa);
    for (k, d) in d.into_iter().enumerate() {
        p.x[rows[k]] += d;
    }
}

/// [`tangential_shift`] of the immersed, not fixed skin after it moved, its neighbours those
/// of its `L̄` row and its normals the step's fitted ones.
fn shift_immersed_skin(
    p: &mut crate::particles::Particles,
    s: &super::SurfaceState,
    immersed: &[bool],
    h: f64,
    beta: f64,
) {
    let rows = &s.system.rows;
    let x: Vec<Vector3<f64>> = rows.iter().map(|&i| p.x[i]).collect();
    let on: Vec<bool> = (0..rows.len())
        .map(|k| immersed.get(k).copied().unwrap_or(false) && !p.fixed[rows[k]])
        .collect();
    let lbar = &s.system.lbar;
    let shift = tangential_shift(
        &x,
        &s.system.directions,
        &on,
        |k| lbar.row(k).0.iter().map(|&q| q as usize),
        h,
        beta,
    );
    for (k, d) in shift.into_iter().enumerate() {
        p.x[rows[k]] += d;
    }
}
