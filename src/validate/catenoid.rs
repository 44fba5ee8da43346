//! A soap-film catenoid (paper Fig. 6, the film catenoid scene): a cylindrical film between
//! two coaxial rings of radius `R`, drawn out as the rings move apart. A film of uniform
//! tension between two rings at separation `d` takes the minimal surface of revolution, the
//! catenoid `r(z) = a cosh(z/a)`, whose neck radius `a` solves `a cosh(d/(2a)) = R`. The
//! stable (larger) root exists up to `d* = 1.3255 R`, where it meets the unstable one at
//! `a* = 0.5524 R` (Plateau; e.g. Isenberg, *The Science of Soap Films and Soap Bubbles*); past
//! it the neck collapses and the film pinches.
//!
//! The scene: the cylinder film (`cylinder-membrane`, radius `R`, length `0.6 R`) between two
//! rings moving apart at `speed` each, film-only, effects `surface-tension`, `reseeding`,
//! `transitions`, no gravity (with [`Params::inset`] the film's rows end a spacing inside the
//! rings, as in the paper's scene file). Measured every step: the separation `d` of the rings and the
//! neck, the distance from the axis at the mid-plane of the film particles within `h` of it
//! (a least-squares `r = c₀ + c₂ ζ²` in the height `ζ` above it). Reported: the neck against the stable catenoid from `d = 0.8 R` (the cylinder has
//! relaxed) to `1.25 R` and `1.3 R`, the separation
//! at which the neck falls below `a*` (it has left the stable family: the collapse) and the one
//! at which no film is left at the mid-plane or the neck is within `h` of the axis (the pinch).
//!
//! The films' capillary limit is off here (`max_film_courant = inf`): the film is drawn out of
//! the rows the rings hold, reseeding's insertions take half their mass each time, and their
//! particles grow light enough for `Δt √(2σ/m)` to pass 100 (a shape without a rim does not
//! need it; docs/validation.md).

use crate::particles::Codim;
use crate::scene;
use crate::sim::{RunError, Simulation, StepStats};
use serde::Serialize;

/// The fold of the catenoid family: the largest `d / R` with a catenoid.
pub const FOLD_SEPARATION: f64 = 1.325_486_838_698_363;
/// The neck `a / R` at the fold.
pub const FOLD_NECK: f64 = 0.552_434_124_530_883;

/// Parameters; defaults: R = 10 mm, rings apart at 5 mm/s each, τ = 0.1 mm, σ = 0.015 N/m.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Params {
    /// Ring radius `R` (m).
    pub ring_radius: f64,
    /// Each ring's speed along the axis (m/s).
    pub speed: f64,
    /// Initial separation over `R`.
    pub start: f64,
    /// Film thickness `τ` (m).
    pub thickness: f64,
    /// Surface tension `σ` (N/m).
    pub sigma: f64,
    /// Grid cell `Δx` (m), also the support `h`.
    pub cell: f64,
    /// Particles per cell edge.
    pub sampling: usize,
    /// Time step (s).
    pub dt: f64,
    /// End the film's own rows a spacing `Δx/sampling` inside each ring, as the paper's scene
    /// file does (`scenes/film-catenoid.toml`), instead of on the rings: at the paper's scale a
    /// film row on the ring makes the film solve fall back to the direct LU from the first
    /// row reseeding draws out beside it (measured from step 33: BiCGSTAB-ILU(0) stagnated
    /// after 1,696 iterations, 20–37 s a step against 1–2 s).
    pub inset: bool,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            ring_radius: 0.01,
            speed: 0.005,
            start: 0.6,
            thickness: 1e-4,
            sigma: 0.015,
            cell: 1e-3,
            sampling: 2,
            dt: 1e-3,
            inset: false,
        }
    }
}

/// The fewest cells across the ring's radius the validation runs with.
pub const MIN_RADIUS_CELLS: f64 = 4.0;

impl Params {
    /// What is wrong with the parameters, as a sentence naming the flag and what to do; `None`
    /// when the run can measure a neck: a finite ring radius, ring speed and cell above 0, the
    /// ring at least [`MIN_RADIUS_CELLS`] cells in radius (the other fields the scene checks).
    pub fn invalid(&self) -> Option<String> {
        super::not_positive(&[
            ("--ring-radius", self.ring_radius),
            ("--speed", self.speed),
            ("--cell", self.cell),
        ])
        .or_else(|| {
            super::under_cells(
                "--ring-radius",
                self.ring_radius,
                self.cell,
                MIN_RADIUS_CELLS,
                "no film at the mid-plane to measure",
            )
        })
    }

    /// The scene, run until the separation is `1.6 R`.
    ///
    /// # Errors
    /// [`scene::SceneError`] for parameters the scene refuses.
    pub fn scene(&self) -> Result<scene::Scene, scene::SceneError> {
        let r = self.ring_radius;
        let half = 0.5 * self.start * r;
        let duration = 0.5 * (1.6 - self.start) * r / self.speed;
        let wide = r + 3.0 * self.cell;
        let tall = 0.8 * r + 3.0 * self.cell;
        let text = format!(
            r#"name = "catenoid"
effects = ["surface-tension", "reseeding", "transitions"]
[domain]
min = [{nw}, {nw}, {nt}]
max = [{wide}, {wide}, {tall}]
cell_size = {cell}
[time]
dt = {dt}
duration = {duration}
[fluid]
surface_tension = {sigma}
[numerics]
sampling = {sampling}
max_film_courant = inf
[[emitter]]
kind = "cylinder-membrane"
center = [0.0, 0.0, 0.0]
axis = [0.0, 0.0, 1.0]
radius = {r}
length = {length}
thickness = {tau}
[[emitter]]
kind = "ring"
center = [0.0, 0.0, {half}]
normal = [0.0, 0.0, 1.0]
radius = {r}
velocity = [0.0, 0.0, {v}]
[[emitter]]
kind = "ring"
center = [0.0, 0.0, {nhalf}]
normal = [0.0, 0.0, 1.0]
radius = {r}
velocity = [0.0, 0.0, {nv}]
"#,
            nw = -wide,
            nt = -tall,
            cell = self.cell,
            dt = self.dt,
            sigma = self.sigma,
            sampling = self.sampling,
            length = if self.inset {
                2.0 * (half - self.cell / self.sampling as f64)
            } else {
                2.0 * half
            },
            tau = self.thickness,
            nhalf = -half,
            v = self.speed,
            nv = -self.speed,
        );
        scene::parse(&text, "catenoid")
    }
}

/// The stable catenoid's neck `a` (m) between rings of radius `r` at separation `d`: the
/// larger root of `a cosh(d/(2a)) = r`; `None` past the fold.
pub fn catenoid_neck(d: f64, r: f64) -> Option<f64> {
    if !(d >= 0.0 && r > 0.0) || d > FOLD_SEPARATION * r {
        return None;
    }
    if d == 0.0 {
        return Some(r);
    }
    // f(a) = a cosh(d/(2a)) − r falls from f(r) > 0 to its minimum at the fold's neck
    // a = d / (2 · 1.19968) (x tanh x = 1 there); bisect on [a_fold, r].
    let f = |a: f64| a * (d / (2.0 * a)).cosh() - r;
    let (mut lo, mut hi) = (d / (2.0 * 1.199_678_640_257_734), r);
    if f(lo) > 0.0 {
        return None;
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// One step.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// The rings' separation (m).
    pub separation: f64,
    /// The film's neck (m); `None` when no film is at the mid-plane.
    pub neck: Option<f64>,
    /// The stable catenoid's neck at this separation (m), `None` past the fold.
    pub catenoid: Option<f64>,
}

/// What the run measured.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The parameters.
    pub params: Params,
    /// Largest `|neck / catenoid − 1|` from `d = start + 0.2 R` (once the cylinder has relaxed)
    /// to `d = 1.25 R` and to `1.3 R`.
    pub neck_error: (f64, f64),
    /// Separation over `R` where the neck first falls below `a* = 0.5524 R` (the collapse).
    pub collapse: Option<f64>,
    /// `collapse / 1.3255 − 1`.
    pub collapse_error: Option<f64>,
    /// Separation over `R` where no film is left at the mid-plane or its neck is within `h` of
    /// the axis (the pinch).
    pub pinch: Option<f64>,
    /// Total mass at the start and at the end (kg).
    pub mass: (f64, f64),
    /// Particles at the start.
    pub particles: usize,
    /// Mean wall seconds per step.
    pub seconds_per_step: f64,
    /// Every step.
    pub samples: Vec<Sample>,
}

fn sample(sim: &Simulation, params: &Params) -> Sample {
    let p = &sim.state.particles;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in (0..p.len()).filter(|&i| p.fixed[i]) {
        lo = lo.min(p.x[i].z);
        hi = hi.max(p.x[i].z);
    }
    let separation = hi - lo;
    let mid = 0.5 * (hi + lo);
    let waist: Vec<(f64, f64)> = (0..p.len())
        .filter(|&i| {
            p.codim[i] == Codim::Sheet && !p.fixed[i] && (p.x[i].z - mid).abs() < params.cell
        })
        .map(|i| (p.x[i].z - mid, p.x[i].xy().norm()))
        .collect();
    Sample {
        t: sim.time(),
        separation,
        neck: neck_of(&waist),
        catenoid: catenoid_neck(separation, params.ring_radius),
    }
}

/// The neck from the film's `(ζ, r)` within `h` of the mid-plane (`ζ = z − mid`): the least
/// squares `r = c₀ + c₂ ζ²` (the catenoid's `a cosh(ζ/a)` to second order), `c₀`; the mean
/// radius where the particles lie at one height (the fit is singular there); `None` with no
/// film. A band `h` wide holds film rows however reseeding has placed them (one half a spacing
/// wide found none at the mid-plane once rows had been inserted and removed off-centre).
fn neck_of(waist: &[(f64, f64)]) -> Option<f64> {
    if waist.is_empty() {
        return None;
    }
    let n = waist.len() as f64;
    let (mut s2, mut s4, mut sr, mut sr2) = (0.0, 0.0, 0.0, 0.0);
    for &(z, r) in waist {
        let z2 = z * z;
        s2 += z2;
        s4 += z2 * z2;
        sr += r;
        sr2 += r * z2;
    }
    let det = n * s4 - s2 * s2;
    if det > 1e-9 * n * s4 {
        Some((s4 * sr - s2 * sr2) / det)
    } else {
        Some(sr / n)
    }
}

/// The film has pinched: no film is left at the mid-plane, or its neck is within `h` of the
/// axis (past that the torn film's pieces near the mid-plane are no neck: at the paper's scale
/// the fit read them as a neck growing past `R`).
pub fn pinched(s: &Sample, params: &Params) -> bool {
    s.neck.is_none_or(|n| n < params.cell)
}

/// Run the drawn catenoid until it has pinched (or the rings are `1.6 R` apart); `obs` sees
/// every step.
///
/// # Errors
/// [`RunError`] for a scene the parameters make invalid or a failed step.
pub fn run(params: &Params, obs: &mut dyn FnMut(&StepStats, u64)) -> Result<Report, RunError> {
    let mut sim = Simulation::new(params.scene()?)?;
    let steps = sim.scene.total_steps();
    let m0: f64 = sim.state.particles.m.iter().sum();
    let particles = sim.state.particles.len();
    let r = params.ring_radius;
    let clock = std::time::Instant::now();
    let mut samples = vec![sample(&sim, params)];
    for _ in 0..steps {
        let st = sim.step()?;
        obs(&st, steps as u64);
        let s = sample(&sim, params);
        samples.push(s);
        if pinched(&s, params) {
            break;
        }
    }
    let seconds_per_step = clock.elapsed().as_secs_f64() / (samples.len() - 1).max(1) as f64;
    // The cylinder relaxes to the catenoid in about R/√(2σ/(ρτ)) (18 ms at the defaults):
    // compare from 0.2 R of separation on.
    let from = (params.start + 0.2) * r;
    let error_to = |top: f64| {
        samples
            .iter()
            .filter(|s| s.separation >= from && s.separation <= top * r)
            .filter_map(|s| Some((s.neck? / s.catenoid? - 1.0).abs()))
            .fold(0.0, f64::max)
    };
    let collapse = samples
        .iter()
        .find(|s| s.neck.is_some_and(|n| n < FOLD_NECK * r))
        .map(|s| s.separation / r);
    let pinch = samples
        .iter()
        .find(|s| pinched(s, params))
        .map(|s| s.separation / r);
    Ok(Report {
        params: *params,
        neck_error: (error_to(1.25), error_to(1.3)),
        collapse,
        collapse_error: collapse.map(|c| c / FOLD_SEPARATION - 1.0),
        pinch,
        mass: (m0, sim.state.particles.m.iter().sum()),
        particles,
        seconds_per_step,
        samples,
    })
}
