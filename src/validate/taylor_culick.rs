//! Taylor–Culick retraction (paper §8, App. D): a free circular film of thickness `τ`, at rest
//! and without gravity, opens from its edge. The edge turns into rim (the 1 → 2 rule), the rim
//! tension `σ S_r / r_p = 2σ l_p` pulls it into the film and the rim gathers the film it
//! reaches; a rim that takes up film at rest moves at Culick's speed `V = √(2σ/(ρτ))`
//! (Taylor 1959, Culick 1960: the momentum balance `d(M V)/dt = 2σ` per length with `M` the
//! film mass swept, `dM/dt = ρτV`), whatever its shape.
//!
//! The film is the scene emitter `disc-membrane` of radius `R` in the plane `z = 0`, centred
//! at the origin, on a grid of cell `Δx` sampled `sampling` particles per cell edge, solved
//! film-only (no volume), effects `surface-tension`, `rim-tension`, `transitions`. Measured
//! every step: the rim's mass-weighted mean distance from the axis `R_r(t)` and mean radial
//! velocity. The **rim speed** is the least-squares slope of `R_r` over the window in which
//! it goes from `0.8 R` to `0.3 R` (after the transient of the first rim, before the rim meets
//! itself at the centre); the rim particles' own mean radial speed over the same window is
//! reported beside it.

use crate::particles::{Codim, Particles};
use crate::scene;
use crate::sim::{RunError, Simulation, StepStats};
use serde::Serialize;

/// Parameters; defaults: water, τ = 0.1 mm, σ = 0.03 N/m (V = 0.775 m/s), R = 10 mm.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Params {
    /// Film thickness `τ` (m).
    pub thickness: f64,
    /// Surface tension `σ` (N/m).
    pub sigma: f64,
    /// Film radius `R` (m).
    pub radius: f64,
    /// Grid cell `Δx` (m); the support is `h = Δx`.
    pub cell: f64,
    /// Particles per cell edge.
    pub sampling: usize,
    /// Time step (s).
    pub dt: f64,
    /// Density `ρ` (kg/m³).
    pub density: f64,
    /// `numerics.rim_reach`: the share of a film particle's spacing within which the rim
    /// takes it up.
    pub reach: f64,
    /// `numerics.max_film_courant`: the most film spacings per step at Culick's speed.
    pub max_courant: f64,
    /// `numerics.film_step = "substep"`: steps above `max_courant` are divided (otherwise
    /// the run stops there).
    pub substep: bool,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            thickness: 1e-4,
            sigma: 0.03,
            radius: 0.01,
            cell: 1e-3,
            sampling: 2,
            dt: 5e-4,
            density: 1000.0,
            reach: crate::transitions::REACH,
            max_courant: 1.0,
            substep: true,
        }
    }
}

impl Params {
    /// Culick's speed `√(2σ/(ρτ))` (m/s).
    pub fn culick(&self) -> f64 {
        culick(self.sigma, self.density, self.thickness)
    }

    /// The scene: the disc film in a box a cell wider than it, run until the rim would have
    /// crossed the radius once at Culick's speed.
    ///
    /// # Errors
    /// [`scene::SceneError`] for parameters the scene refuses (e.g. a step above the
    /// capillary limit, which it names).
    pub fn scene(&self) -> Result<scene::Scene, scene::SceneError> {
        let half = self.radius + 2.0 * self.cell;
        let duration = self.radius / self.culick();
        let text = format!(
            r#"name = "taylor-culick"
effects = ["surface-tension", "rim-tension", "transitions"]
[domain]
min = [{lo}, {lo}, {lo}]
max = [{half}, {half}, {half}]
cell_size = {cell}
[time]
dt = {dt}
duration = {duration}
[fluid]
density = {rho}
surface_tension = {sigma}
[numerics]
sampling = {sampling}
rim_reach = {reach}
max_film_courant = {courant}
film_step = "{policy}"
[[emitter]]
kind = "disc-membrane"
center = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
radius = {radius}
thickness = {tau}
"#,
            lo = -half,
            cell = self.cell,
            dt = self.dt,
            rho = self.density,
            sigma = self.sigma,
            sampling = self.sampling,
            radius = self.radius,
            tau = self.thickness,
            reach = self.reach,
            courant = self.max_courant,
            policy = if self.substep { "substep" } else { "refuse" },
        );
        scene::parse(&text, "taylor-culick")
    }
}

/// Culick's speed `√(2σ/(ρτ))` (m/s) of a rim gathering film of thickness `τ` (m) at rest,
/// for `σ` in N/m and `ρ` in kg/m³.
pub fn culick(sigma: f64, density: f64, thickness: f64) -> f64 {
    (2.0 * sigma / (density * thickness)).sqrt()
}

/// One step's rim.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// Rim's mass-weighted mean distance from the axis (m); 0 before there is a rim.
    pub rim_radius: f64,
    /// Rim's mass-weighted mean radial velocity (m/s, negative inwards).
    pub rim_velocity: f64,
    /// Share of the mass in the rim.
    pub rim_mass_share: f64,
    /// Film, rim and droplet particles.
    pub counts: [usize; 3],
}

/// What the run measured.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The parameters.
    pub params: Params,
    /// Culick's speed (m/s).
    pub culick: f64,
    /// The rim's Courant number `V Δt / s`: how many film spacings `s = Δx / sampling` a rim at
    /// Culick's speed `V` crosses in a step (above about 0.8 the rim runs slow: it passes film
    /// it has not yet gathered; docs/validation.md).
    pub courant: f64,
    /// Least-squares slope of the rim's radius in the window, as a speed (m/s); `None` when
    /// the window holds fewer than three steps.
    pub rim_speed: Option<f64>,
    /// `rim_speed / culick − 1`.
    pub relative_error: Option<f64>,
    /// The rim particles' mean inward speed over the window (m/s).
    pub material_speed: Option<f64>,
    /// The window `[t0, t1]` (s).
    pub window: Option<(f64, f64)>,
    /// Total mass at the start and at the end (kg).
    pub mass: (f64, f64),
    /// Kinetic energy at the end over the surface energy released, `2σ` times the area lost
    /// (Culick's retraction turns half of it into motion, half is lost in the merging).
    pub kinetic_share: f64,
    /// Particles at the start.
    pub particles: usize,
    /// Mean wall seconds per step.
    pub seconds_per_step: f64,
    /// Every step.
    pub samples: Vec<Sample>,
}

fn sample(p: &Particles, t: f64) -> Sample {
    let (mut m, mut mr, mut mv, mut total) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..p.len() {
        total += p.m[i];
        if p.codim[i] != Codim::Filament || p.fixed[i] {
            continue;
        }
        let r = p.x[i].xy().norm();
        let radial = if r > 0.0 {
            p.u[i].xy().dot(&p.x[i].xy()) / r
        } else {
            0.0
        };
        m += p.m[i];
        mr += p.m[i] * r;
        mv += p.m[i] * radial;
    }
    let c = p.count_by_codim();
    let (rim_radius, rim_velocity) = if m > 0.0 {
        (mr / m, mv / m)
    } else {
        (0.0, 0.0)
    };
    Sample {
        t,
        rim_radius,
        rim_velocity,
        rim_mass_share: if total > 0.0 { m / total } else { 0.0 },
        counts: [c[1], c[2], c[3]],
    }
}

/// Run the retraction; `obs` sees every step.
///
/// # Errors
/// [`RunError`] for a scene the parameters make invalid or a failed step.
pub fn run(params: &Params, obs: &mut dyn FnMut(&StepStats, u64)) -> Result<Report, RunError> {
    let mut sim = Simulation::new(params.scene()?)?;
    let steps = sim.scene.total_steps();
    let m0: f64 = sim.state.particles.m.iter().sum();
    let particles = sim.state.particles.len();
    let area0 = std::f64::consts::PI * params.radius * params.radius;
    let clock = std::time::Instant::now();
    let mut samples = vec![sample(&sim.state.particles, 0.0)];
    let mut kinetic = 0.0;
    for _ in 0..steps {
        let st = sim.step()?;
        obs(&st, steps as u64);
        kinetic = st.kinetic_energy;
        let s = sample(&sim.state.particles, sim.time());
        samples.push(s);
        if s.rim_radius > 0.0 && s.rim_radius < 0.2 * params.radius {
            break;
        }
    }
    let seconds_per_step = clock.elapsed().as_secs_f64() / (samples.len() - 1).max(1) as f64;
    let inside: Vec<&Sample> = samples
        .iter()
        .filter(|s| s.rim_radius <= 0.8 * params.radius && s.rim_radius >= 0.3 * params.radius)
        .filter(|s| s.rim_radius > 0.0)
        .collect();
    let pts: Vec<(f64, f64)> = inside.iter().map(|s| (s.t, s.rim_radius)).collect();
    let rim_speed = super::slope(&pts).map(|v| -v);
    let material_speed = (!inside.is_empty())
        .then(|| -inside.iter().map(|s| s.rim_velocity).sum::<f64>() / inside.len() as f64);
    let window = (inside.len() >= 2).then(|| (inside[0].t, inside[inside.len() - 1].t));
    // The film's area left: the rim's radius, squared, times π (the film inside the rim).
    let last = samples.last().copied().unwrap_or(samples[0]);
    let lost = area0 - std::f64::consts::PI * last.rim_radius * last.rim_radius;
    let released = 2.0 * params.sigma * lost;
    Ok(Report {
        params: *params,
        culick: params.culick(),
        courant: params.culick() * params.dt * params.sampling as f64 / params.cell,
        rim_speed,
        relative_error: rim_speed.map(|v| v / params.culick() - 1.0),
        material_speed,
        window,
        mass: (m0, sim.state.particles.m.iter().sum()),
        kinetic_share: if released > 0.0 {
            kinetic / released
        } else {
            0.0
        },
        particles,
        seconds_per_step,
        samples,
    })
}
