//! Filament breakup (paper §8, App. D; the filament pressure of [`crate::forces::filament`]):
//! a free straight liquid filament of radius `r₀`, at rest and without gravity, is unstable to
//! varicose waves longer than its circumference (Plateau 1873, Rayleigh 1879) and breaks into
//! droplets about one fastest wavelength apart, while its ends retract.
//!
//! Two measurements, both on the scene emitter `filament` along x, solved film-only with the
//! effects `surface-tension`, `filament-pressure`, `transitions` and `reseeding` (its removal
//! of crowded particles merges the pile-up at a retracting end, which without it jitters at
//! the radius cap and gains up to 4% of the energy at Δt = 0.1 ms):
//!
//! - **growth**: a filament of 8 wavelengths `λ = 2π r₀ / x` with the wave
//!   `r = r₀(1 + ε cos kz)` in its radius. The wave's amplitude `A(t)` is the Fourier
//!   coefficient at `k` of `r_p/r̄ − 1` over the particles of the middle 4 wavelengths (away
//!   from the retracting ends); from rest a growing mode is `A₀ cosh(ωt)`, so the growth rate is
//!   the least-squares slope of `acosh(A/A₀)` against `t` while `A/A₀ ≤ 20` and `A ≤ 0.1`. It is
//!   compared with Rayleigh's inviscid `ω² = σ/(ρr₀³) · x I₁(x)/I₀(x) (1 − x²)` and with the
//!   slender-jet `ω² = σ/(2ρr₀³) · x²(1 − x²)`, the model's own long-wave limit. The total
//!   energy ([`total_energy`]) may fall (merging) but must not grow.
//! - **breakup**: a filament of `length` with a random perturbation of relative size `ε` in
//!   each particle's mass (seeded), run until no filament particle is left or `t_max`; mass
//!   exact; the droplets counted (a droplet holding less than a tenth of the fastest
//!   wavelength's volume `π r₀² λ*` is a satellite) against `length / λ*`, with Rayleigh's
//!   fastest wavelength `λ* = 2π r₀ / 0.697 = 9.02 r₀`.

use crate::forces::filament::{filament_pressure, free_filaments};
use crate::particles::{Codim, Particles};
use crate::scene;
use crate::sim::{RunError, Simulation, StepStats};
use serde::Serialize;

/// Parameters; defaults: water, σ = 0.03 N/m, r₀ = 1 mm, spacing 0.5 mm.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Params {
    /// Filament radius `r₀` (m).
    pub radius: f64,
    /// Surface tension `σ` (N/m).
    pub sigma: f64,
    /// Grid cell `Δx` (m); the support is `h = Δx`.
    pub cell: f64,
    /// Particles per cell edge (spacing `Δx / sampling` along the filament).
    pub sampling: usize,
    /// Time step (s).
    pub dt: f64,
    /// Density `ρ` (kg/m³).
    pub density: f64,
    /// Relative amplitude `ε` of the initial perturbation.
    pub amplitude: f64,
    /// Length of the breakup run's filament (m).
    pub length: f64,
    /// Seed of the breakup run's perturbation.
    pub seed: u64,
    /// End of the breakup run, in capillary times `√(ρr₀³/σ)`.
    pub t_max: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            radius: 1e-3,
            sigma: 0.03,
            cell: 1e-3,
            sampling: 2,
            dt: 2e-4,
            density: 1000.0,
            amplitude: 0.01,
            length: 0.1,
            seed: 1,
            t_max: 40.0,
        }
    }
}

/// `I_n(x)`, the modified Bessel function of the first kind (power series, `|x| ≤ 10`).
fn bessel_i(n: u32, x: f64) -> f64 {
    let mut term = (0.5 * x).powi(n as i32) / (1..=n).map(f64::from).product::<f64>();
    let mut sum = term;
    for k in 1..60 {
        let k = f64::from(k);
        term *= 0.25 * x * x / (k * (k + f64::from(n)));
        sum += term;
        if term < 1e-17 * sum {
            break;
        }
    }
    sum
}

impl Params {
    /// The capillary time `√(ρ r₀³ / σ)` (s).
    pub fn capillary_time(&self) -> f64 {
        (self.density * self.radius.powi(3) / self.sigma).sqrt()
    }

    /// Rayleigh's inviscid growth rate (1/s) at `x = k r₀` (0 for `x ≥ 1`).
    pub fn rayleigh(&self, x: f64) -> f64 {
        let w2 = x * bessel_i(1, x) / bessel_i(0, x) * (1.0 - x * x);
        w2.max(0.0).sqrt() / self.capillary_time()
    }

    /// The slender-jet growth rate (1/s) at `x = k r₀` (0 for `x ≥ 1`).
    pub fn slender(&self, x: f64) -> f64 {
        (0.5 * x * x * (1.0 - x * x)).max(0.0).sqrt() / self.capillary_time()
    }

    /// Rayleigh's fastest wavelength `2π r₀ / 0.697` (m).
    pub fn fastest_wavelength(&self) -> f64 {
        std::f64::consts::TAU * self.radius / 0.697
    }

    /// The scene of a filament of `length` (m) along x with the wave `(amplitude, wavelength)`
    /// in its radius, run for `duration` (s).
    ///
    /// # Errors
    /// [`scene::SceneError`] for parameters the scene refuses.
    pub fn scene(
        &self,
        length: f64,
        wave: (f64, f64),
        duration: f64,
    ) -> Result<scene::Scene, scene::SceneError> {
        let hx = 0.5 * length + 2.0 * self.cell;
        let hy = 4.0 * self.radius.max(self.cell);
        let text = format!(
            r#"name = "filament-breakup"
effects = ["surface-tension", "filament-pressure", "transitions", "reseeding"]
[domain]
min = [{mx}, {my}, {my}]
max = [{hx}, {hy}, {hy}]
cell_size = {cell}
[time]
dt = {dt}
duration = {duration}
[fluid]
density = {rho}
surface_tension = {sigma}
[numerics]
sampling = {sampling}
[[emitter]]
kind = "filament"
center = [0.0, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
length = {length}
radius = {radius}
amplitude = {amp}
wavelength = {wl}
"#,
            mx = -hx,
            my = -hy,
            cell = self.cell,
            dt = self.dt,
            rho = self.density,
            sigma = self.sigma,
            sampling = self.sampling,
            radius = self.radius,
            amp = wave.0,
            wl = wave.1,
        );
        scene::parse(&text, "filament-breakup")
    }
}

/// The amplitude of the wave `k` (1/m) in `r_p / r̄ − 1` over the free filament particles with
/// `|x| ≤ half` (m), their radii from their tubes (the filament pressure's `r_p`).
fn wave_amplitude(p: &Particles, params: &Params, k: f64, half: f64) -> f64 {
    let h = params.cell;
    let free = free_filaments(p, h);
    let fp = filament_pressure(p, &free, h, params.sigma, params.density);
    let mid: Vec<(f64, f64)> = fp
        .idx
        .iter()
        .zip(&fp.radius)
        .filter(|(&i, _)| p.x[i].x.abs() <= half)
        .map(|(&i, &r)| (p.x[i].x, r))
        .collect();
    if mid.is_empty() {
        return 0.0;
    }
    let mean = mid.iter().map(|q| q.1).sum::<f64>() / mid.len() as f64;
    let (c, s) = mid.iter().fold((0.0, 0.0), |(c, s), &(z, r)| {
        let d = r / mean - 1.0;
        (c + d * (k * z).cos(), s + d * (k * z).sin())
    });
    2.0 / mid.len() as f64 * (c * c + s * s).sqrt()
}

/// The energy the filament pressure conserves (J): kinetic `Σ ½ m |u|²`, the filament's frusta
/// area times σ ([`filament_pressure`]'s `E`) and each droplet's sphere `4π r_p² σ`.
pub fn total_energy(p: &Particles, params: &Params) -> f64 {
    let h = params.cell;
    let free = free_filaments(p, h);
    let surface = filament_pressure(p, &free, h, params.sigma, params.density).energy;
    let drops: f64 = (0..p.len())
        .filter(|&i| p.codim[i] == Codim::Droplet)
        .map(|i| 4.0 * std::f64::consts::PI * p.r[i] * p.r[i] * params.sigma)
        .sum();
    let kinetic: f64 = (0..p.len())
        .map(|i| 0.5 * p.m[i] * p.u[i].norm_squared())
        .sum();
    kinetic + surface + drops
}

/// One growth-rate measurement.
#[derive(Debug, Clone, Serialize)]
pub struct Growth {
    /// `x = k r₀`.
    pub x: f64,
    /// Measured rate (1/s); `None` when the window holds fewer than three samples.
    pub measured: Option<f64>,
    /// Rayleigh's inviscid rate (1/s).
    pub rayleigh: f64,
    /// The slender-jet rate (1/s).
    pub slender: f64,
    /// `measured / rayleigh − 1`.
    pub error_rayleigh: Option<f64>,
    /// `measured / slender − 1`.
    pub error_slender: Option<f64>,
    /// `(t, A)` every step.
    pub amplitude: Vec<(f64, f64)>,
    /// Particles.
    pub particles: usize,
    /// The largest gain `E/E₀ − 1` of the total energy ([`total_energy`]) over the run (the
    /// explicit force making energy; merging at the retracting ends loses some, as a
    /// Taylor–Culick retraction does).
    pub energy_gain: f64,
    /// `(t, E, droplets)` every step (J).
    pub energy: Vec<(f64, f64, usize)>,
}

/// Measure the growth rate of the wave `x = k r₀`; `obs` sees every step.
///
/// # Errors
/// [`RunError`] for a scene the parameters make invalid or a failed step.
pub fn growth(
    params: &Params,
    x: f64,
    obs: &mut dyn FnMut(&StepStats, u64),
) -> Result<Growth, RunError> {
    let lambda = std::f64::consts::TAU * params.radius / x;
    let k = std::f64::consts::TAU / lambda;
    let rate = params.slender(x).max(params.rayleigh(x));
    // Long enough for 20 times the amplitude (acosh 20 = 3.7), at most 200 capillary times;
    // a stable wave for 5 (most of a period, before the retracting ends reach the middle).
    let duration = if rate > 0.0 {
        (4.0 / rate).min(200.0 * params.capillary_time())
    } else {
        5.0 * params.capillary_time()
    };
    let mut sim =
        Simulation::new(params.scene(8.0 * lambda, (params.amplitude, lambda), duration)?)?;
    let particles = sim.state.particles.len();
    let half = 2.0 * lambda;
    let a0 = wave_amplitude(&sim.state.particles, params, k, half);
    let mut amplitude = vec![(0.0, a0)];
    let steps = sim.scene.total_steps();
    let (mut e0, mut energy_gain, mut energy) = (None, 0.0_f64, Vec::new());
    for _ in 0..steps {
        let st = sim.step()?;
        obs(&st, steps as u64);
        let e = total_energy(&sim.state.particles, params);
        let e0 = *e0.get_or_insert(e);
        if e0 > 0.0 {
            energy_gain = energy_gain.max(e / e0 - 1.0);
        }
        energy.push((sim.time(), e, sim.state.particles.count_by_codim()[3]));
        let a = wave_amplitude(&sim.state.particles, params, k, half);
        amplitude.push((sim.time(), a));
        if a > 0.1 || a > 20.0 * a0 {
            break;
        }
    }
    // Least squares through the origin of acosh(A/A₀) against t.
    let pts: Vec<(f64, f64)> = amplitude
        .iter()
        .filter(|q| q.0 > 0.0 && q.1 >= a0 && q.1 <= 20.0 * a0 && q.1 <= 0.1)
        .map(|&(t, a)| (t, (a / a0).acosh()))
        .collect();
    let measured = (pts.len() >= 3 && a0 > 0.0).then(|| {
        pts.iter().map(|q| q.0 * q.1).sum::<f64>() / pts.iter().map(|q| q.0 * q.0).sum::<f64>()
    });
    let (rayleigh, slender) = (params.rayleigh(x), params.slender(x));
    Ok(Growth {
        x,
        measured,
        rayleigh,
        slender,
        error_rayleigh: measured
            .filter(|_| rayleigh > 0.0)
            .map(|m| m / rayleigh - 1.0),
        error_slender: measured
            .filter(|_| slender > 0.0)
            .map(|m| m / slender - 1.0),
        amplitude,
        particles,
        energy_gain,
        energy,
    })
}

/// What the breakup run measured.
#[derive(Debug, Clone, Serialize)]
pub struct Breakup {
    /// Particles at the start.
    pub particles: usize,
    /// Total mass at the start and at the end (kg).
    pub mass: (f64, f64),
    /// Time of the first pinch: the first step with more than one filament piece or a
    /// droplet away from the ends (s).
    pub first_pinch: Option<f64>,
    /// Simulated time at the end (s).
    pub end: f64,
    /// Droplets at the end holding at least a tenth of `π r₀² λ*`.
    pub drops: usize,
    /// Smaller droplets (satellites).
    pub satellites: usize,
    /// Filament particles left at the end.
    pub filament_left: usize,
    /// `length / λ*`.
    pub expected_drops: f64,
    /// Mean distance between neighbouring drops along x, over `λ*`.
    pub spacing_ratio: Option<f64>,
    /// Drop count and filament count every step: `(t, drops, filament particles)`.
    pub history: Vec<(f64, usize, usize)>,
    /// Total energy ([`total_energy`], J) after the first step, the largest, at the end
    /// (merging into drops dissipates; it never grows).
    pub energy: (f64, f64, f64),
    /// Mean wall seconds per step.
    pub seconds_per_step: f64,
}

/// A small deterministic generator (SplitMix64) for the perturbation, in `[-1, 1]`.
fn noise(seed: u64, i: u64) -> f64 {
    let mut z = seed
        .wrapping_add(i.wrapping_mul(0x9E37_79B9_7F4A_7C15))
        .wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

/// Run the breakup; `obs` sees every step.
///
/// # Errors
/// [`RunError`] for a scene the parameters make invalid or a failed step.
pub fn breakup(params: &Params, obs: &mut dyn FnMut(&StepStats, u64)) -> Result<Breakup, RunError> {
    let duration = params.t_max * params.capillary_time();
    let mut sim = Simulation::new(params.scene(params.length, (0.0, 0.0), duration)?)?;
    {
        let p = &mut sim.state.particles;
        for i in 0..p.len() {
            let f = 1.0 + params.amplitude * noise(params.seed, i as u64);
            p.m[i] *= f * f;
            p.r[i] *= f;
        }
    }
    let particles = sim.state.particles.len();
    let m0: f64 = sim.state.particles.m.iter().sum();
    let lambda = params.fastest_wavelength();
    let big = 0.1 * params.density * std::f64::consts::PI * params.radius.powi(2) * lambda;
    let steps = sim.scene.total_steps();
    let clock = std::time::Instant::now();
    let mut history = Vec::new();
    let mut first_pinch = None;
    let mut energy = (f64::NAN, f64::NEG_INFINITY, f64::NAN);
    for _ in 0..steps {
        let st = sim.step()?;
        obs(&st, steps as u64);
        let e = total_energy(&sim.state.particles, params);
        if energy.0.is_nan() {
            energy.0 = e;
        }
        energy.1 = energy.1.max(e);
        energy.2 = e;
        let p = &sim.state.particles;
        let c = p.count_by_codim();
        let drops = (0..p.len())
            .filter(|&i| p.codim[i] == Codim::Droplet && p.m[i] >= big)
            .count();
        history.push((sim.time(), drops, c[2]));
        if first_pinch.is_none() && pieces(p, params.cell) > 1 {
            first_pinch = Some(sim.time());
        }
        if c[2] == 0 {
            break;
        }
    }
    let p = &sim.state.particles;
    let mut xs: Vec<f64> = (0..p.len())
        .filter(|&i| p.codim[i] == Codim::Droplet && p.m[i] >= big)
        .map(|i| p.x[i].x)
        .collect();
    xs.sort_by(f64::total_cmp);
    let spacing_ratio =
        (xs.len() >= 2).then(|| (xs[xs.len() - 1] - xs[0]) / (xs.len() - 1) as f64 / lambda);
    let c = p.count_by_codim();
    let drops = xs.len();
    Ok(Breakup {
        particles,
        mass: (m0, p.m.iter().sum()),
        first_pinch,
        end: sim.time(),
        drops,
        satellites: c[3] - drops,
        filament_left: c[2],
        expected_drops: params.length / lambda,
        spacing_ratio,
        history,
        energy,
        seconds_per_step: clock.elapsed().as_secs_f64() / steps.max(1) as f64,
    })
}

/// Pieces of the free filament: runs of particles along x with gaps below `h` (m), counting
/// the droplets between them as pieces too.
fn pieces(p: &Particles, h: f64) -> usize {
    let mut xs: Vec<f64> = (0..p.len())
        .filter(|&i| matches!(p.codim[i], Codim::Filament | Codim::Droplet))
        .map(|i| p.x[i].x)
        .collect();
    xs.sort_by(f64::total_cmp);
    if xs.is_empty() {
        return 0;
    }
    1 + xs.windows(2).filter(|w| w[1] - w[0] > h).count()
}
