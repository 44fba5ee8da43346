//! Sphere deformation (paper §10.1, Fig. 15): a sphere of codim-1 particles advected through
//! LeVeque's (1996) three-dimensional deformation field and back, with reseeding (paper §9)
//! filling the gaps that stretching opens and thinning the crowds that compression makes.
//!
//! The field, on the unit cube, is
//!
//! ```text
//! u = 2 sin²(πx) sin(2πy) sin(2πz) g(t)
//! v =  −sin(2πx) sin²(πy) sin(2πz) g(t)
//! w =  −sin(2πx) sin(2πy) sin²(πz) g(t),   g(t) = cos(πt/T),
//! ```
//!
//! divergence-free, so the exact surface at `t = T` is the starting sphere (radius 0.15 m,
//! centre (0.35, 0.35, 0.35) m); the sphere is stretched the most at `T/2`. The paper's run
//! ends at 1.22 s with the most stretched state at 0.61 s, so `T = 1.22 s` by default. The
//! particles are advected by the midpoint rule, `x ← x + Δt u(x + Δt/2 u(x, t), t + Δt/2)`, with
//! the paper's `Δt = 0.01 s`, and reseeded after every step ([`crate::reseed`]).
//!
//! Measured, in units of the support radius `h`:
//! - the **shape error** at the end, the largest `|‖x − c‖ − R|` over particles;
//! - the **smallest spacing**, the least distance between two particles;
//! - the **largest hole**, the radius of the largest empty disc on the exact sphere,
//!   estimated as the largest distance from a probe point (a Fibonacci sampling of the sphere
//!   four times as dense as the start) to its nearest particle.
//!
//! The support `h` is `h_factor` times the starting spacing `√(4πR²/N)` (a volume's skin has
//! `h = 3s`); the removal distance `δ` is `remove · h` (the paper's `[0.1h, 0.2h]`).

use crate::neighbors::{CellGrid, NeighborSearch};
use crate::particles::{Codim, ParticleInit, Particles};
use crate::reseed::{plan_insertions, plan_removals};
use crate::sampling::fibonacci_sphere;
use nalgebra::Vector3;
use serde::Serialize;
use std::f64::consts::PI;
use std::time::Instant;
use thiserror::Error;

/// Parameters; defaults are the paper's setting.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Params {
    /// Particles at the start (Fibonacci sphere).
    pub particles: usize,
    /// Sphere radius `R` (m).
    pub radius: f64,
    /// Period `T` (s) of the field's reversal `cos(πt/T)`; the run ends at `T`.
    pub period: f64,
    /// How the field turns back.
    pub reversal: Reversal,
    /// Time step `Δt` (s; rounded so that `T/2` is a whole number of steps).
    pub dt: f64,
    /// Support radius `h` as a multiple of the starting spacing `√(4πR²/N)`.
    pub h_factor: f64,
    /// Removal distance `δ` as a share of `h` (the paper's 0.1–0.2).
    pub remove: f64,
    /// Reseed at all (off: the same advection without insertion or removal, for comparison).
    pub reseeding: bool,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            particles: 50_000,
            radius: 0.15,
            period: 1.22,
            reversal: Reversal::Step,
            dt: 0.01,
            h_factor: 3.0,
            remove: 0.15,
            reseeding: true,
        }
    }
}

/// Bad parameters.
#[derive(Debug, Error, PartialEq)]
pub enum DeformationError {
    /// A parameter out of its range.
    #[error("sphere deformation: {name} = {value} is out of range ({why})")]
    BadParameter {
        /// Which.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        why: &'static str,
    },
    /// A particle left the field's domain or became NaN.
    #[error("sphere deformation: a particle left the unit cube or became NaN at t = {t} s; take a smaller --dt")]
    Escaped {
        /// Time (s).
        t: f64,
    },
}

/// One sample of the run.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// Particles.
    pub particles: usize,
    /// Inserted in the step that ended at `t`.
    pub inserted: usize,
    /// Removed in the step that ended at `t`.
    pub removed: usize,
    /// Area of the exact (tracked) surface over its starting area.
    pub area_ratio: f64,
}

/// What the run measured.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The parameters.
    pub params: Params,
    /// Support radius `h` (m).
    pub h: f64,
    /// Particles at the start.
    pub start: usize,
    /// Particles at the most stretched time `T/2` (the step nearest it).
    pub stretched: usize,
    /// Particles at the end.
    pub end: usize,
    /// Area of the exact surface at `T/2` over its start: the count a sampling of constant
    /// density would have is `start · stretch`.
    pub stretch: f64,
    /// Largest hole at `T/2` in units of `h`: the largest distance from a vertex of the
    /// tracked surface to its nearest particle.
    pub stretched_hole: f64,
    /// Smallest spacing at `T/2`, in units of `h`.
    pub stretched_min_spacing: f64,
    /// Most particles at any step.
    pub most: usize,
    /// Total mass at the start and at the end (kg; each particle starts with `1/N`).
    pub mass: (f64, f64),
    /// Largest `|‖x − c‖ − R|` at the end, in units of `h`.
    pub shape_error: f64,
    /// Root mean square of `‖x − c‖ − R` at the end, in units of `h`.
    pub shape_rms: f64,
    /// Smallest distance between two particles at the end, in units of `h`.
    pub min_spacing: f64,
    /// Largest empty disc on the exact sphere at the end (its radius), in units of `h`.
    pub largest_hole: f64,
    /// The same three at the start, for scale.
    pub start_min_spacing: f64,
    /// Largest hole of the starting sampling, in units of `h`.
    pub start_largest_hole: f64,
    /// Wall time of the advection (s).
    pub advect_seconds: f64,
    /// Wall time of the reseeding (s).
    pub reseed_seconds: f64,
    /// Every step.
    pub samples: Vec<Sample>,
}

/// How the field turns back.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Reversal {
    /// LeVeque's `g(t) = cos(πt/T)`: slows to rest at `T/2` and returns.
    Cosine,
    /// `g = 1` until `T/2`, then `g = −1` (the paper's "inverse flow field"): the same
    /// stretching at full speed, undone by the field run backwards.
    Step,
}

/// The field's time profile: period `T` (s) and reversal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Field {
    /// Period `T` (s): the surface is back at `T`.
    pub period: f64,
    /// How the field turns back.
    pub reversal: Reversal,
}

impl Field {
    /// The factor `g(t)` of the field at time `t` (s).
    pub fn g(&self, t: f64) -> f64 {
        match self.reversal {
            Reversal::Cosine => (PI * t / self.period).cos(),
            Reversal::Step if t < 0.5 * self.period => 1.0,
            Reversal::Step => -1.0,
        }
    }
}

/// LeVeque's deformation field at `x` (m, unit cube) and time `t` (s).
pub fn velocity(x: &Vector3<f64>, t: f64, f: &Field) -> Vector3<f64> {
    let (sx, sy, sz) = ((PI * x.x).sin(), (PI * x.y).sin(), (PI * x.z).sin());
    let (s2x, s2y, s2z) = (
        (2.0 * PI * x.x).sin(),
        (2.0 * PI * x.y).sin(),
        (2.0 * PI * x.z).sin(),
    );
    let g = f.g(t);
    Vector3::new(
        2.0 * sx * sx * s2y * s2z,
        -s2x * sy * sy * s2z,
        -s2x * s2y * sz * sz,
    ) * g
}

/// The midpoint velocity of a step of `Δt` from `t` at `x`.
fn midpoint(x: &Vector3<f64>, t: f64, dt: f64, f: &Field) -> Vector3<f64> {
    let half = *x + velocity(x, t, f) * (0.5 * dt);
    velocity(&half, t + 0.5 * dt, f)
}

/// One midpoint step of `Δt` from `t` of every particle; velocities set to the field's.
fn advect(p: &mut Particles, t: f64, dt: f64, f: &Field) {
    use rayon::prelude::*;
    p.x.par_iter_mut()
        .zip(p.u.par_iter_mut())
        .for_each(|(x, u)| {
            *u = midpoint(x, t, dt, f);
            *x += *u * dt;
        });
}

/// The exact surface, as far as the same integrator tracks it: a latitude–longitude mesh of
/// the sphere whose vertices are advected with the particles, never reseeded, fine enough
/// (a third of the particles' spacing) to measure the surface's area and its holes.
struct Tracers {
    /// Rows (latitudes, poles included) and columns (longitudes, the seam repeated).
    rows: usize,
    cols: usize,
    x: Vec<Vector3<f64>>,
}

impl Tracers {
    fn sphere(radius: f64, centre: Vector3<f64>, spacing: f64) -> Self {
        let rows = ((PI * radius / spacing).ceil() as usize).max(8) + 1;
        let cols = 2 * (rows - 1) + 1;
        let mut x = Vec::with_capacity(rows * cols);
        for i in 0..rows {
            let th = PI * i as f64 / (rows - 1) as f64;
            for j in 0..cols {
                let ph = 2.0 * PI * j as f64 / (cols - 1) as f64;
                x.push(
                    centre
                        + Vector3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()) * radius,
                );
            }
        }
        Self { rows, cols, x }
    }

    fn advect(&mut self, t: f64, dt: f64, f: &Field) {
        use rayon::prelude::*;
        self.x
            .par_iter_mut()
            .for_each(|x| *x += midpoint(x, t, dt, f) * dt);
    }

    /// Area (m²) of the mesh: each quad as half the norm of its diagonals' cross product.
    fn area(&self) -> f64 {
        let at = |i: usize, j: usize| self.x[i * self.cols + j];
        let mut a = 0.0;
        for i in 0..self.rows - 1 {
            for j in 0..self.cols - 1 {
                let d1 = at(i + 1, j + 1) - at(i, j);
                let d2 = at(i + 1, j) - at(i, j + 1);
                a += 0.5 * d1.cross(&d2).norm();
            }
        }
        a
    }
}

fn check(p: &Params) -> Result<(), DeformationError> {
    let bad = |name, value, why| Err(DeformationError::BadParameter { name, value, why });
    if p.particles < 100 {
        return bad("particles", p.particles as f64, "at least 100");
    }
    if !(p.radius > 0.0 && p.radius < 0.35) {
        return bad(
            "radius",
            p.radius,
            "in (0, 0.35) m: the sphere must fit the unit cube",
        );
    }
    if !(p.period > 0.0 && p.period.is_finite()) {
        return bad("period", p.period, "positive");
    }
    if !(p.dt > 0.0 && p.dt <= p.period) {
        return bad("dt", p.dt, "positive and at most the period");
    }
    if !(p.h_factor >= 1.5 && p.h_factor <= 10.0) {
        return bad("h_factor", p.h_factor, "in [1.5, 10]");
    }
    if !(p.remove > 0.0 && p.remove < 0.3) {
        return bad(
            "remove",
            p.remove,
            "in (0, 0.3): below the insertion's hole distance",
        );
    }
    Ok(())
}

/// The starting sphere: `N` codim-1 particles of mass `1/N`, radial normals, equal areas.
fn sphere(p: &Params, centre: Vector3<f64>) -> Particles {
    let n = p.particles;
    let area = 4.0 * PI * p.radius * p.radius / n as f64;
    let mut out = Particles::with_capacity(n);
    for x in fibonacci_sphere(n, p.radius, centre) {
        let i = out.push(ParticleInit {
            m: 1.0 / n as f64,
            ..ParticleInit::at(x, Codim::Sheet)
        });
        out.normal[i] = (x - centre).normalize();
        out.area[i] = area;
    }
    out
}

/// Smallest distance between two of `xs` (m), searching within `reach` (m; `reach` when none
/// is closer).
fn min_spacing(xs: &[Vector3<f64>], reach: f64) -> f64 {
    use rayon::prelude::*;
    let grid = CellGrid::new(xs, reach);
    (0..xs.len())
        .into_par_iter()
        .map_init(Vec::new, |nb, i| {
            grid.within(&xs[i], reach, nb);
            nb.iter()
                .filter(|&&j| j != i)
                .map(|&j| (xs[j] - xs[i]).norm())
                .fold(reach, f64::min)
        })
        .reduce(|| reach, f64::min)
}

/// Largest distance from a probe of `probes` to its nearest point of `xs` (m), searching within
/// `reach` (m) and then within growing radii.
fn largest_hole(xs: &[Vector3<f64>], probes: &[Vector3<f64>], reach: f64) -> f64 {
    use rayon::prelude::*;
    let grid = CellGrid::new(xs, reach);
    probes
        .par_iter()
        .map_init(Vec::new, |nb, q| {
            let mut r = reach;
            loop {
                grid.within(q, r, nb);
                if let Some(d) = nb.iter().map(|&j| (xs[j] - q).norm()).reduce(f64::min) {
                    return d;
                }
                r *= 2.0;
                if r > 2.0 {
                    return r;
                }
            }
        })
        .reduce(|| 0.0, f64::max)
}

/// Run the deformation test; `on_step` sees each sample as it is taken.
///
/// # Errors
/// [`DeformationError`] for bad parameters or a particle that leaves the unit cube.
pub fn run(
    params: &Params,
    on_step: &mut dyn FnMut(&Sample, usize),
) -> Result<Report, DeformationError> {
    check(params)?;
    let c = Vector3::new(0.35, 0.35, 0.35);
    let spacing = (4.0 * PI * params.radius * params.radius / params.particles as f64).sqrt();
    let h = params.h_factor * spacing;
    let mut p = sphere(params, c);
    let probes = fibonacci_sphere(4 * params.particles, params.radius, c);
    let mut tracers = Tracers::sphere(params.radius, c, spacing / 3.0);
    let area0 = tracers.area();
    let (mut stretched_hole, mut stretched_min_spacing) = (0.0, 0.0);
    let start_min_spacing = min_spacing(&p.x, h) / h;
    let start_largest_hole = largest_hole(&p.x, &probes, h) / h;
    let mass0: f64 = p.m.iter().sum();
    let field = Field {
        period: params.period,
        reversal: params.reversal,
    };
    // An even number of steps, so that a step reversal falls between two steps.
    let steps = 2 * (0.5 * params.period / params.dt).round().max(1.0) as usize;
    let dt = params.period / steps as f64;
    let half = steps / 2;
    let (mut advect_seconds, mut reseed_seconds) = (0.0, 0.0);
    let mut samples = vec![Sample {
        t: 0.0,
        particles: p.len(),
        inserted: 0,
        removed: 0,
        area_ratio: 1.0,
    }];
    for n in 0..steps {
        let t = n as f64 * dt;
        let clock = Instant::now();
        advect(&mut p, t, dt, &field);
        tracers.advect(t, dt, &field);
        advect_seconds += clock.elapsed().as_secs_f64();
        let inside = |x: &Vector3<f64>| x.iter().all(|v| (0.0..=1.0).contains(v));
        if !p.x.iter().all(inside) {
            return Err(DeformationError::Escaped { t: t + dt });
        }
        let clock = Instant::now();
        let (mut inserted, mut removed) = (0, 0);
        if params.reseeding {
            // A plan is made against the particles as they are, so it cannot fail; a failure
            // would be a bug in the planner, reported as no edit rather than a panic.
            let ins = plan_insertions(&p, h);
            if !ins.is_empty() && p.edit(&ins, &[]).is_ok() {
                inserted = ins.len();
            }
            let rem = plan_removals(&p, params.remove * h);
            if !rem.is_empty() && p.edit(&[], &rem).is_ok() {
                removed = rem.len();
            }
        }
        reseed_seconds += clock.elapsed().as_secs_f64();
        let s = Sample {
            t: t + dt,
            particles: p.len(),
            inserted,
            removed,
            area_ratio: tracers.area() / area0,
        };
        if n + 1 == half {
            stretched_hole = largest_hole(&p.x, &tracers.x, h) / h;
            stretched_min_spacing = min_spacing(&p.x, h) / h;
        }
        on_step(&s, steps);
        samples.push(s);
    }
    let radial: Vec<f64> = p.x.iter().map(|x| (x - c).norm() - params.radius).collect();
    let shape_error = radial.iter().fold(0.0f64, |a, r| a.max(r.abs())) / h;
    let shape_rms = (radial.iter().map(|r| r * r).sum::<f64>() / radial.len() as f64).sqrt() / h;
    Ok(Report {
        params: *params,
        h,
        start: samples[0].particles,
        stretched: samples[half].particles,
        end: p.len(),
        stretch: samples[half].area_ratio,
        stretched_hole,
        stretched_min_spacing,
        most: samples.iter().map(|s| s.particles).max().unwrap_or(0),
        mass: (mass0, p.m.iter().sum()),
        shape_error,
        shape_rms,
        min_spacing: min_spacing(&p.x, h) / h,
        largest_hole: largest_hole(&p.x, &probes, h) / h,
        start_min_spacing,
        start_largest_hole,
        advect_seconds,
        reseed_seconds,
        samples,
    })
}
