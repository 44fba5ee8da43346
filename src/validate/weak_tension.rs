//! Weak tension changes nothing: a dam break of water (a column 0.4 × 0.5 × 0.6 m in a closed
//! 1 × 0.5 × 1 m box, σ = 0.072 N/m, a cell Bond number `ρ g Δx²/σ` of 133 at 32 cells) with
//! `surface-tension` and `transitions`, against the same dam break with its volume alone. The
//! reference is that run: as σ → 0 the coupled step and the transitions must reduce to the
//! volume-only step (docs/accuracy/surface-tension.md).
//!
//! Each run reports its kinetic-energy peak, the largest total energy against the start, the
//! mean of the half-full volume estimate, the skin at the end (and the share of it within two
//! cells of a cell that holds no particle), the codim reversals and the seconds a step. The
//! checks: peak within 5%, mean volume within 2%, total energy never above its start by more
//! than 0.5%, the skin at most 40% of the particles with 80% of it near air, and the step at
//! most 3 times the volume-only step's cost (the two runs one after the other: compare on an
//! otherwise idle machine).

use crate::particles::{Codim, Particles};
use crate::scene::{self, CouplingKind, Scene, SceneError, Transfer};
use crate::sim::{RunError, Simulation, StepStats};
use serde::Serialize;

/// Called after every step with that step's statistics and the number of steps of the run.
pub type Observer<'a> = &'a mut dyn FnMut(&StepStats, u64);

/// Parameters of the weak-tension dam break.
#[derive(Debug, Clone, Serialize)]
pub struct Params {
    /// Cells along the box's 1 m sides (half as many along its 0.5 m depth). Default 32.
    pub resolution: usize,
    /// σ (N/m). Default 0.072 (water).
    pub sigma: f64,
    /// Transfer. Default FLIP (with 5% PIC).
    pub transfer: Transfer,
    /// Δt (s). Default 0.01.
    pub dt: f64,
    /// Simulated time (s). Default 2.
    pub duration: f64,
    /// The tension run's coupling. Default `auto` (explicit here).
    pub coupling: CouplingKind,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            resolution: 32,
            sigma: 0.072,
            transfer: Transfer::Flip,
            dt: 0.01,
            duration: 2.0,
            coupling: CouplingKind::Auto,
        }
    }
}

impl Params {
    /// The dam break's scene, with `surface-tension` and `transitions` when `tension`.
    ///
    /// # Errors
    /// [`SceneError`] when a parameter is out of the scene format's range.
    pub fn scene(&self, tension: bool) -> Result<Scene, SceneError> {
        let effects = if tension {
            r#"["gravity", "surface-tension", "transitions"]"#
        } else {
            r#"["gravity"]"#
        };
        let text = format!(
            r#"
name = "weak-tension"
description = "a dam break of water with its surface tension (or without)"
source = "codim validate weak-tension"
effects = {effects}
[domain]
min = [0.0, 0.0, 0.0]
max = [1.0, 0.5, 1.0]
resolution = {res}
[time]
dt = {dt}
duration = {dur}
frame_rate = 25
[fluid]
surface_tension = {sigma}
[numerics]
transfer = "{transfer}"
flip_pic_ratio = 0.05
sampling = 2
coupling = "{coupling}"
[[emitter]]
kind = "box"
min = [0.0, 0.0, 0.0]
max = [0.4, 0.5, 0.6]
"#,
            res = self.resolution,
            dt = self.dt,
            dur = self.duration,
            sigma = self.sigma,
            transfer = self.transfer.name(),
            coupling = self.coupling.name(),
        );
        scene::parse(&text, "weak-tension")
    }
}

/// What one run showed.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    /// The coupling of its last step (empty without tension).
    pub coupling: String,
    /// Total energy at the first step and its largest value (J).
    pub energy_start: f64,
    /// See [`Outcome::energy_start`].
    pub energy_largest: f64,
    /// Largest kinetic energy (J) and its step.
    pub kinetic_peak: f64,
    /// See [`Outcome::kinetic_peak`].
    pub peak_step: u64,
    /// Mean of the half-full volume estimate over the steps (m³).
    pub volume_mean: f64,
    /// Particles at the end, of them skin, and the skin within two cells of a cell that holds
    /// no particle.
    pub particles: usize,
    /// See [`Outcome::particles`].
    pub skin: usize,
    /// See [`Outcome::particles`].
    pub skin_near_air: usize,
    /// Codim reversals per step (mean).
    pub reversals_per_step: f64,
    /// Wall seconds per step (mean).
    pub seconds_per_step: f64,
    /// `(t, kinetic energy)` (s, J) after every step.
    pub kinetic: Vec<(f64, f64)>,
}

/// Both runs and the checks.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The parameters.
    pub params: Params,
    /// The volume-only run.
    pub volume: Outcome,
    /// The run with tension and transitions.
    pub tension: Outcome,
    /// `tension.kinetic_peak / volume.kinetic_peak − 1`.
    pub peak_error: f64,
    /// `tension.volume_mean / volume.volume_mean − 1`.
    pub volume_error: f64,
    /// `tension.seconds_per_step / volume.seconds_per_step`.
    pub cost_ratio: f64,
    /// Every check held (module docs).
    pub passed: bool,
    /// The checks that did not hold, each as a sentence with its numbers.
    pub failed: Vec<String>,
}

/// How many of the skin particles of `p` lie within two cells (of size `dx`, in a box of
/// `n` cells from the origin) of a cell that holds no particle.
pub fn skin_near_air(p: &Particles, n: [i64; 3], dx: f64) -> usize {
    let cell = |x: &nalgebra::Vector3<f64>| [0, 1, 2].map(|a| (x[a] / dx).floor() as i64);
    let filled: std::collections::HashSet<[i64; 3]> = p.x.iter().map(cell).collect();
    (0..p.len())
        .filter(|&i| p.codim[i] == Codim::Sheet)
        .filter(|&i| {
            let c = cell(&p.x[i]);
            (0..125).any(|k| {
                let q = [c[0] + k % 5 - 2, c[1] + (k / 5) % 5 - 2, c[2] + k / 25 - 2];
                (0..3).all(|a| q[a] >= 0 && q[a] < n[a]) && !filled.contains(&q)
            })
        })
        .count()
}

/// Run `sim` to its end.
///
/// # Errors
/// [`RunError`] from a step.
fn measure(mut sim: Simulation, observe: Observer<'_>) -> Result<Outcome, RunError> {
    let steps = sim.scene.total_steps();
    let (mut start, mut largest, mut peak, mut peak_step) = (f64::NAN, 0.0f64, 0.0f64, 0);
    let (mut volume, mut reversals, mut wall) = (0.0, 0usize, 0.0);
    let mut coupling = "";
    let mut kinetic = Vec::with_capacity(steps);
    for k in 0..steps {
        let s = sim.step()?;
        observe(&s, steps as u64);
        kinetic.push((s.time, s.kinetic_energy));
        if k == 0 {
            start = s.energy.total;
        }
        largest = largest.max(s.energy.total);
        if s.kinetic_energy > peak {
            (peak, peak_step) = (s.kinetic_energy, s.step);
        }
        volume += s.volume;
        reversals += s.transitions.reversals;
        wall += s.wall.total;
        coupling = s.coupling;
    }
    let lat = sim.lattice();
    let n = lat.n.map(|v| v as i64);
    let p = &sim.state.particles;
    let per = 1.0 / steps.max(1) as f64;
    Ok(Outcome {
        coupling: coupling.to_string(),
        energy_start: start,
        energy_largest: largest,
        kinetic_peak: peak,
        peak_step,
        volume_mean: volume * per,
        particles: p.len(),
        skin: p.codim.iter().filter(|c| **c == Codim::Sheet).count(),
        skin_near_air: skin_near_air(p, n, lat.dx),
        reversals_per_step: reversals as f64 * per,
        seconds_per_step: wall * per,
        kinetic,
    })
}

/// The volume-only run, then the run with tension and transitions, and the checks.
///
/// # Errors
/// [`RunError`] from a scene or a step.
pub fn run(p: &Params, observe: Observer<'_>) -> Result<Report, RunError> {
    let volume = measure(Simulation::new(p.scene(false)?)?, observe)?;
    let tension = measure(Simulation::new(p.scene(true)?)?, observe)?;
    let peak_error = tension.kinetic_peak / volume.kinetic_peak - 1.0;
    let volume_error = tension.volume_mean / volume.volume_mean - 1.0;
    let cost_ratio = tension.seconds_per_step / volume.seconds_per_step;
    let (t, pct) = (&tension, |v: f64| 100.0 * v);
    let checks = [
        (
            peak_error.abs() <= 0.05,
            format!(
                "kinetic peak {:+.2}% of the volume-only run's (5% asked)",
                pct(peak_error)
            ),
        ),
        (
            volume_error.abs() <= 0.02,
            format!("mean volume {:+.2}% (2% asked)", pct(volume_error)),
        ),
        (
            t.energy_largest <= t.energy_start * 1.005,
            format!(
                "total energy up to {:.2}% above its start (0.5% allowed)",
                pct(t.energy_largest / t.energy_start - 1.0)
            ),
        ),
        (
            t.skin * 10 <= t.particles * 4,
            format!("skin {} of {} particles (40% allowed)", t.skin, t.particles),
        ),
        (
            t.skin_near_air * 10 >= t.skin * 8,
            format!(
                "{:.0}% of the skin within two cells of air (80% asked)",
                pct(t.skin_near_air as f64 / t.skin.max(1) as f64)
            ),
        ),
        (
            cost_ratio <= 3.0,
            format!("a step {cost_ratio:.2} times the volume-only step's (3× allowed)"),
        ),
    ];
    let failed: Vec<String> = checks
        .into_iter()
        .filter(|(ok, _)| !ok)
        .map(|(_, why)| why)
        .collect();
    let passed = failed.is_empty();
    Ok(Report {
        params: p.clone(),
        volume,
        tension,
        peak_error,
        volume_error,
        cost_ratio,
        passed,
        failed,
    })
}
