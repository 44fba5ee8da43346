//! A bursting bubble (paper §10.2, Fig. 9; the check of the bursting-bubble scene): a spherical
//! film of radius `R₀` and thickness `τ` with a hole about its +z pole opens, its edge turning
//! into rim (the 1 → 2 rule) that the rim tension `σ S_r / r_p` pulls over the sphere. A rim
//! that gathers film at rest moves at Culick's speed `V = √(2σ/(ρτ))` relative to the film
//! (Taylor 1959, Culick 1960), whatever the film's curvature: the momentum balance
//! `d(M V)/dt = 2σ` per length of rim holds along the surface.
//!
//! **The gas.** Without the gas inside, nothing balances the film's own tension: the sphere
//! collapses with the inward acceleration `4σ/(ρτR₀) = 2V²/R₀`, by `R₀` in the time `R₀/V` the
//! rim needs to travel `R₀`, so the film the rim runs into is not at rest and thickens as it
//! goes (measured: at the defaults the film's mean radius halves while the rim travels 0.35 R₀
//! of arc). In a real bubble the gas holds the film over the burst. The check therefore holds
//! the bubble at its radius ([`Gas::Held`], the default): after each solve every free film
//! particle takes the same radial velocity change `δ n̂_p`, `n̂_p` pointing away from the
//! bubble's centre `c`, with `δ` chosen so that the films' mass-weighted mean distance from
//! `c` returns to `R₀` within the step: a stiff gas (`p_a ≫ 4σ/R₀`, as the enclosed-gas
//! effect's isothermal gas) whose escape through the hole is neglected over the burst. The
//! mean over mass of the change is taken back, so momentum is exact. The pressure it stands
//! for, `Δp = δ M / (A Δt)` (`M`, `A` the films' mass and one-sided area), is reported against
//! the intact bubble's `4σ/R₀`. [`Gas::None`] runs the collapse, as the paper's scene does.
//!
//! **Measured** every step: the rim's mass-weighted mean polar angle `θ_r` about `c` from +z
//! and its arc length `s = R₀ θ_r`. The **rim speed** is the least-squares slope of `s` over
//! the window in which the rim has travelled from `2h` to `R₀/3` of arc past the hole's edge
//! (after the transient of the first rim). Beside it: the mean thickness of the film within
//! `2h` of arc ahead of the rim (what the rim runs into) and Culick's speed at that thickness.
//!
//! **Why the window ends at `R₀/3`.** A rim that follows the sphere turns at `V²/R₀`, and only
//! the film can supply that force, by meeting the rim at an angle `α` off the sphere:
//! `2σ sin α = M_r V²/R₀`, with `M_r = ρτR₀(cos θ₀ − cos θ_r)/sin θ_r` the film swept per
//! length of rim (θ₀ the hole's angle), so `sin α = (cos θ₀ − cos θ_r)/sin θ_r` whatever `σ`
//! and `τ`. Only `2σ cos α` is left to pull the rim along the sphere: the rim slows as it goes
//! and cannot pass the equator, where `sin α → cos θ₀` (measured: it stalls there, and the
//! film beyond is torn off the sphere). At the window's end `cos α ≥ 0.97` at the defaults. The
//! rim's own tension works against an opening hole as well (its tube, radius `r`, lies on a
//! circle of radius `R₀ sin θ_r` and is pulled towards the axis, `πσr cos θ_r/(R₀ sin θ_r)`
//! per length against the film's `2σ`): the film is thin beside the bubble (`τ/R₀ ≈ 1e-3`,
//! as in the paper's scene) so that this stays a few per cent.

use super::taylor_culick::culick;
use crate::particles::{Codim, Particles};
use crate::scene;
use crate::sim::{RunError, Simulation, StepStats};
use crate::step::{Stage, StageId, StepContext, StepError};
use nalgebra::Vector3;
use serde::Serialize;

/// What holds the bubble up while it bursts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Gas {
    /// A stiff gas holds the films' mean radius at `R₀` (module docs).
    Held,
    /// No gas: the film collapses under its own tension as it opens.
    None,
}

/// Parameters; defaults: water, τ = 25 µm, σ = 0.03 N/m (V = 1.55 m/s), R₀ = 20 mm with a
/// hole of 3 mm, Δx = 1 mm, sampling 2, Δt = 0.25 ms (the rim's Courant number 0.77).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Params {
    /// Film thickness `τ` (m).
    pub thickness: f64,
    /// Surface tension `σ` (N/m).
    pub sigma: f64,
    /// Bubble radius `R₀` (m).
    pub radius: f64,
    /// Radius of the hole about the +z pole (m).
    pub hole: f64,
    /// Grid cell `Δx` (m); the support is `h = Δx`.
    pub cell: f64,
    /// Particles per cell edge.
    pub sampling: usize,
    /// Time step (s).
    pub dt: f64,
    /// Density `ρ` (kg/m³).
    pub density: f64,
    /// What holds the bubble up.
    pub gas: Gas,
    /// `numerics.max_film_courant`: the most film spacings per step at Culick's speed.
    pub max_courant: f64,
    /// The run stops once the rim has travelled this many `R₀` of arc past the hole's edge
    /// (the window ends at 1/3).
    pub travel: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            thickness: 2.5e-5,
            sigma: 0.03,
            radius: 0.02,
            hole: 0.003,
            cell: 1e-3,
            sampling: 2,
            dt: 2.5e-4,
            density: 1000.0,
            gas: Gas::Held,
            max_courant: 1.0,
            travel: 1.0,
        }
    }
}

impl Params {
    /// Culick's speed `√(2σ/(ρτ))` (m/s).
    pub fn culick(&self) -> f64 {
        culick(self.sigma, self.density, self.thickness)
    }

    /// The hole's polar angle `asin(hole / R₀)` (rad).
    pub fn hole_angle(&self) -> f64 {
        (self.hole / self.radius).clamp(0.0, 1.0).asin()
    }

    /// The scene: the holed sphere in a box two cells wider than it, run until a rim at
    /// Culick's speed would have travelled `1.2 travel · R₀` of arc from the hole (the run
    /// stops earlier once the rim has travelled `travel · R₀`).
    ///
    /// # Errors
    /// [`scene::SceneError`] for parameters the scene refuses (it names the field).
    pub fn scene(&self) -> Result<scene::Scene, scene::SceneError> {
        let half = self.radius + 2.0 * self.cell;
        let arc = 1.2 * self.travel * self.radius;
        let duration = arc / self.culick();
        let text = format!(
            r#"name = "bursting-bubble-check"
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
max_film_courant = {courant}
film_step = "substep"
[[emitter]]
kind = "sphere-membrane"
center = [0.0, 0.0, 0.0]
radius = {radius}
thickness = {tau}
hole_radius = {hole}
"#,
            lo = -half,
            cell = self.cell,
            dt = self.dt,
            rho = self.density,
            sigma = self.sigma,
            sampling = self.sampling,
            radius = self.radius,
            tau = self.thickness,
            hole = self.hole,
            courant = self.max_courant,
        );
        scene::parse(&text, "bursting-bubble")
    }
}

/// The stage that holds the free films' mean distance from `center` at `radius` (module
/// docs); it records the pressure it stood for.
#[derive(Debug, Clone)]
pub struct HeldBubble {
    /// The bubble's centre `c` (m).
    pub center: Vector3<f64>,
    /// The radius it is held at, `R₀` (m).
    pub radius: f64,
    /// The pressure `Δp` of each step (Pa), appended by the stage.
    pub pressures: std::sync::Arc<std::sync::Mutex<Vec<f64>>>,
}

impl Stage for HeldBubble {
    fn name(&self) -> &'static str {
        "held-bubble"
    }
    fn run(&mut self, ctx: &mut StepContext<'_>) -> Result<(), StepError> {
        let dt = ctx.config.dt;
        let row = ctx.subset_rows();
        let p = &ctx.state.particles;
        let films: Vec<usize> = (0..p.len())
            .filter(|&i| p.is_free_film(i) && p.m[i] > 0.0 && p.x[i] != self.center)
            .collect();
        if films.is_empty() || !(dt > 0.0) {
            return Ok(());
        }
        let u = |i: usize| match (ctx.surface.as_ref(), row[i]) {
            (Some(s), Some(k)) => s.u[k],
            _ => p.u[i],
        };
        let normal = |i: usize| (p.x[i] - self.center).normalize();
        let (mut mass, mut mr, mut mv, mut area) = (0.0, 0.0, 0.0, 0.0);
        for &i in &films {
            mass += p.m[i];
            mr += p.m[i] * (p.x[i] - self.center).norm();
            mv += p.m[i] * u(i).dot(&normal(i));
            area += 0.5 * p.area[i];
        }
        // The radial velocity that brings the mean radius back to R₀ within the step.
        let delta = (self.radius - mr / mass) / dt - mv / mass;
        let du: Vec<Vector3<f64>> = films.iter().map(|&i| delta * normal(i)).collect();
        let drift: Vector3<f64> = films
            .iter()
            .zip(&du)
            .map(|(&i, d)| p.m[i] * d)
            .sum::<Vector3<f64>>()
            / mass;
        let pressure = if area > 0.0 {
            delta * mass / (area * dt)
        } else {
            0.0
        };
        for (&i, d) in films.iter().zip(&du) {
            let d = d - drift;
            match (ctx.surface.as_mut(), row[i]) {
                (Some(s), Some(k)) => s.u[k] += d,
                _ => ctx.state.particles.u[i] += d,
            }
        }
        if let Ok(mut v) = self.pressures.lock() {
            v.push(pressure);
        }
        Ok(())
    }
}

/// One step's rim and film.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// The rim's mass-weighted mean polar angle about the centre, from +z (rad); 0 before
    /// there is a rim.
    pub rim_angle: f64,
    /// The free films' mass-weighted mean distance from the centre (m).
    pub film_radius: f64,
    /// Mean thickness of the film within `2h` of arc ahead of the rim (m); 0 if none.
    pub thickness_ahead: f64,
    /// Film, rim and droplet particles.
    pub counts: [usize; 3],
}

/// What the run measured.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The parameters.
    pub params: Params,
    /// Culick's speed at the initial thickness (m/s).
    pub culick: f64,
    /// The rim's Courant number `V Δt / s` (film spacings `s = Δx / sampling` per step).
    pub courant: f64,
    /// Least-squares slope of the rim's arc length `R₀ θ_r` over the window (m/s); `None`
    /// when the window holds fewer than three steps.
    pub rim_speed: Option<f64>,
    /// `rim_speed / culick − 1`.
    pub relative_error: Option<f64>,
    /// Mean thickness of the film ahead of the rim over the window (m).
    pub thickness_ahead: Option<f64>,
    /// Culick's speed at that thickness (m/s).
    pub culick_ahead: Option<f64>,
    /// The window `[t0, t1]` (s).
    pub window: Option<(f64, f64)>,
    /// The films' mean radius at the start and at the end of the window (m).
    pub film_radius: (f64, f64),
    /// The mean pressure the held gas stood for over the window (Pa), and the intact
    /// bubble's `4σ/R₀`; `None` without the held gas.
    pub gas_pressure: Option<(f64, f64)>,
    /// Total mass at the start and at the end (kg).
    pub mass: (f64, f64),
    /// Particles at the start.
    pub particles: usize,
    /// Mean wall seconds per step.
    pub seconds_per_step: f64,
    /// Every step.
    pub samples: Vec<Sample>,
}

impl Report {
    /// The rim's speed along the sphere step by step, over Culick's: `(s/R₀, v/V)` with `s`
    /// the arc travelled past the hole's edge and `v` the central difference of `R₀ θ_r` over
    /// two steps either side.
    pub fn local_speeds(&self) -> Vec<(f64, f64)> {
        let (r, th0) = (self.params.radius, self.params.hole_angle());
        let s = &self.samples;
        (2..s.len().saturating_sub(2))
            .filter(|&k| s[k - 2].counts[1] > 0 && s[k + 2].counts[1] > 0)
            .filter_map(|k| {
                let dt = s[k + 2].t - s[k - 2].t;
                (dt > 0.0).then(|| {
                    let v = r * (s[k + 2].rim_angle - s[k - 2].rim_angle) / dt;
                    (s[k].rim_angle - th0, v / self.culick)
                })
            })
            .collect()
    }

    /// What the quasi-steady balance of the module docs leaves of Culick's speed at
    /// `s/R₀ = x` past the hole's edge: `√(cos α − πr cos θ/(2R₀ sin θ))`, with
    /// `sin α = (cos θ₀ − cos θ)/sin θ`, `πr² = τR₀(cos θ₀ − cos θ)/sin θ` the rim's tube and
    /// `θ = θ₀ + x`; 0 where nothing balances the turn.
    pub fn quasi_steady_factor(&self, x: f64) -> f64 {
        let (r0, tau) = (self.params.radius, self.params.thickness);
        let th0 = self.params.hole_angle();
        let th = th0 + x;
        let swept = (th0.cos() - th.cos()) / th.sin();
        if !(0.0..1.0).contains(&swept) {
            return 0.0;
        }
        let tube = (tau * r0 * swept / std::f64::consts::PI).sqrt();
        let ring = std::f64::consts::PI * tube * th.cos() / (2.0 * r0 * th.sin());
        ((1.0 - swept * swept).sqrt() - ring).max(0.0).sqrt()
    }
}

fn polar(x: &Vector3<f64>) -> f64 {
    x.xy().norm().atan2(x.z)
}

fn sample(p: &Particles, t: f64, radius: f64, h: f64) -> Sample {
    let (mut m, mut mth) = (0.0, 0.0);
    for i in 0..p.len() {
        if p.codim[i] == Codim::Filament && !p.fixed[i] {
            m += p.m[i];
            mth += p.m[i] * polar(&p.x[i]);
        }
    }
    let rim_angle = if m > 0.0 { mth / m } else { 0.0 };
    let (mut fm, mut fr, mut ahead, mut n_ahead) = (0.0, 0.0, 0.0, 0usize);
    let reach = 2.0 * h / radius;
    for i in 0..p.len() {
        if !p.is_free_film(i) {
            continue;
        }
        fm += p.m[i];
        fr += p.m[i] * p.x[i].norm();
        let th = polar(&p.x[i]);
        if m > 0.0 && th >= rim_angle && th <= rim_angle + reach {
            ahead += p.thickness[i];
            n_ahead += 1;
        }
    }
    let c = p.count_by_codim();
    Sample {
        t,
        rim_angle,
        film_radius: if fm > 0.0 { fr / fm } else { 0.0 },
        thickness_ahead: if n_ahead > 0 {
            ahead / n_ahead as f64
        } else {
            0.0
        },
        counts: [c[1], c[2], c[3]],
    }
}

/// Run the burst; `obs` sees every step.
///
/// # Errors
/// [`RunError`] for a scene the parameters make invalid or a failed step.
pub fn run(params: &Params, obs: &mut dyn FnMut(&StepStats, u64)) -> Result<Report, RunError> {
    let pressures = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let mut builder = Simulation::builder(params.scene()?);
    if params.gas == Gas::Held {
        builder = builder.stage_after(
            StageId::Couple,
            HeldBubble {
                center: Vector3::zeros(),
                radius: params.radius,
                pressures: pressures.clone(),
            },
        );
    }
    let mut sim = builder.build()?;
    let steps = sim.scene.total_steps();
    let h = params.cell;
    let p0 = &sim.state.particles;
    let m0: f64 = p0.m.iter().sum();
    let particles = p0.len();
    let clock = std::time::Instant::now();
    let mut samples = vec![sample(p0, 0.0, params.radius, h)];
    for _ in 0..steps {
        let st = sim.step()?;
        obs(&st, steps as u64);

        let s = sample(&sim.state.particles, sim.time(), params.radius, h);
        samples.push(s);
        if s.rim_angle > params.hole_angle() + params.travel || s.counts[0] == 0 {
            break;
        }
    }
    let seconds_per_step = clock.elapsed().as_secs_f64() / (samples.len() - 1).max(1) as f64;
    let from = params.hole_angle() + 2.0 * h / params.radius;
    let to = params.hole_angle() + 1.0 / 3.0;
    let inside: Vec<(usize, &Sample)> = samples
        .iter()
        .enumerate()
        .filter(|(_, s)| s.rim_angle >= from && s.rim_angle <= to && s.counts[1] > 0)
        .collect();
    let pts: Vec<(f64, f64)> = inside
        .iter()
        .map(|(_, s)| (s.t, params.radius * s.rim_angle))
        .collect();
    let rim_speed = super::slope(&pts);
    let thickness_ahead = (!inside.is_empty()).then(|| {
        let v: Vec<f64> = inside
            .iter()
            .map(|(_, s)| s.thickness_ahead)
            .filter(|t| *t > 0.0)
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    });
    let window = (inside.len() >= 2).then(|| (inside[0].1.t, inside[inside.len() - 1].1.t));
    let film_radius = match (inside.first(), inside.last()) {
        (Some(a), Some(b)) => (a.1.film_radius, b.1.film_radius),
        _ => (
            samples[0].film_radius,
            samples[samples.len() - 1].film_radius,
        ),
    };
    let gas_pressure = (params.gas == Gas::Held).then(|| {
        let v = pressures.lock().map(|v| v.clone()).unwrap_or_default();
        // Sample k (k ≥ 1) follows step k, whose pressure is the k-th recorded (substeps
        // record more than one: their mean over the window is what is reported).
        let per_step = v.len() as f64 / (samples.len() - 1).max(1) as f64;
        let picked: Vec<f64> = inside
            .iter()
            .filter_map(|(k, _)| {
                let a = ((*k as f64 - 1.0) * per_step).round().max(0.0) as usize;
                let b = ((*k as f64) * per_step).round() as usize;
                (b > a && b <= v.len()).then(|| v[a..b].iter().sum::<f64>() / (b - a) as f64)
            })
            .collect();
        (
            picked.iter().sum::<f64>() / picked.len().max(1) as f64,
            4.0 * params.sigma / params.radius,
        )
    });
    Ok(Report {
        params: *params,
        culick: params.culick(),
        courant: params.culick() * params.dt * params.sampling as f64 / params.cell,
        rim_speed,
        relative_error: rim_speed.map(|v| v / params.culick() - 1.0),
        thickness_ahead,
        culick_ahead: thickness_ahead
            .filter(|t| *t > 0.0)
            .map(|t| culick(params.sigma, params.density, t)),
        window,
        film_radius,
        gas_pressure,
        mass: (m0, sim.state.particles.m.iter().sum()),
        particles,
        seconds_per_step,
        samples,
    })
}
