//! A Savart sheet (paper Fig. 5, the water bell without gravity): two equal opposed jets of
//! radius `a` at speed `U` collide and spread a flat sheet in their mid-plane. The sheet
//! carries the jets' flux `Q = 2πa²U` outward at `U` (inviscid, no gravity), so its thickness
//! at radius `r` is `t(r) = Q/(2πrU) = a²/r`; its edge stops where the Taylor–Culick speed of
//! that thickness, `√(2σ/(ρt))`, equals `U`:
//!
//! `R = ρQU/(4πσ) = ρa²U²/(2σ)` (Clanet & Villermaux 2002, J. Fluid Mech. 462, for one jet on
//! a disc; `D₀ We/8` for two equal jets with `D₀ = 2a`, `We = ρU²D₀/σ`).
//!
//! The scene: the two jets (`jet` emitters with their pipes) `gap` from the mid-plane `y = 0`
//! on either side, water, no gravity, effects `surface-tension`, `rim-tension`, `transitions`,
//! `reseeding`, the skin's release at `2h` (a sheet that leaves its volume moves with its own
//! velocity) and the four side faces open (what reaches them leaves). Measured every step:
//! the **sheet's edge**, the 99th percentile of the distance from the jets' axis of the
//! volume, sheet and rim particles within `2Δx` of the mid-plane (the sheet carries about the
//! same number of particles per unit radius from the jets to its edge, so this lies about
//! 1% of the sheet's width inside its last particle, and a few particles shed past the edge do
//! not move it). Reported: the edge averaged over the last fifth of the run against `R`, and
//! how fast it still moved there.

use crate::particles::Codim;
use crate::scene;
use crate::sim::{RunError, Simulation, StepStats};
use serde::Serialize;

/// Parameters; defaults: water jets of radius 5 mm at 0.2 m/s, 7 mm either side of the
/// mid-plane, σ = 0.03 N/m (`R` = 16.7 mm), Δx = 1 mm at the paper's sampling 3, Δt = 1 ms.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Params {
    /// Jet radius `a` (m).
    pub jet_radius: f64,
    /// Jet speed `U` (m/s).
    pub speed: f64,
    /// Distance of each nozzle from the mid-plane (m).
    pub gap: f64,
    /// Surface tension `σ` (N/m).
    pub sigma: f64,
    /// Density `ρ` (kg/m³).
    pub density: f64,
    /// Grid cell `Δx` (m), also the MLS support `h`.
    pub cell: f64,
    /// Particles per cell edge.
    pub sampling: usize,
    /// Time step (s).
    pub dt: f64,
    /// Simulated time (s).
    pub duration: f64,
    /// `numerics.max_film_courant` (`inf`: unchecked).
    pub max_film_courant: f64,
    /// `numerics.thin_volume`: rule (b) of 0 → 1 (0: off, the default).
    pub thin_volume: f64,
    /// `numerics.skin_release`: the reach, in units of `h`, beyond which a skin with no
    /// volume particle becomes free film ([`super::JET_SKIN_RELEASE`] by default).
    pub skin_release: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            jet_radius: 0.005,
            speed: 0.2,
            gap: 0.007,
            sigma: 0.03,
            density: 1000.0,
            cell: 1e-3,
            sampling: 3,
            dt: 1e-3,
            duration: 0.3,
            max_film_courant: 1.0,
            thin_volume: 0.0,
            skin_release: super::JET_SKIN_RELEASE,
        }
    }
}

impl Params {
    /// The total flow rate of the two jets `Q = 2πa²U` (m³/s).
    pub fn flow_rate(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.jet_radius.powi(2) * self.speed
    }

    /// The sheet's radius `R = ρQU/(4πσ)` (m) (module docs).
    pub fn savart_radius(&self) -> f64 {
        self.density * self.flow_rate() * self.speed / (4.0 * std::f64::consts::PI * self.sigma)
    }

    /// The scene: a box `1.4 R` (at least the jets and four cells) wide on each side of the
    /// axis, its side faces open, a cell taller than the nozzles.
    ///
    /// # Errors
    /// [`scene::SceneError`] for parameters the scene refuses.
    pub fn scene(&self) -> Result<scene::Scene, scene::SceneError> {
        self.scene_with(1.4, self.gap + self.cell, "", false)
    }

    /// The scene of [`Self::scene`] with the box `reach · R` wide on each side of the axis and
    /// `height` (m, at least the nozzles and a cell) above and below the mid-plane, `fluid`
    /// (TOML lines) added to its `[fluid]` table, and with `open_ends` the top and bottom faces
    /// open as well as the sides.
    ///
    /// # Errors
    /// [`scene::SceneError`] for parameters the scene refuses.
    pub fn scene_with(
        &self,
        reach: f64,
        height: f64,
        fluid: &str,
        open_ends: bool,
    ) -> Result<scene::Scene, scene::SceneError> {
        let wide = (reach * self.savart_radius()).max(self.jet_radius + 4.0 * self.cell);
        let wide = (wide / self.cell).ceil() * self.cell;
        let tall = (height.max(self.gap + self.cell) / self.cell).ceil() * self.cell;
        let outflow = if open_ends {
            r#""x-", "x+", "y-", "y+", "z-", "z+""#
        } else {
            r#""x-", "x+", "z-", "z+""#
        };
        let text = format!(
            r#"name = "savart-sheet"
effects = ["surface-tension", "rim-tension", "transitions", "reseeding"]
[domain]
min = [{nw}, {nt}, {nw}]
max = [{wide}, {tall}, {wide}]
cell_size = {cell}
outflow = [{outflow}]
[time]
dt = {dt}
duration = {duration}
[fluid]
density = {rho}
surface_tension = {sigma}
{fluid}
[numerics]
sampling = {sampling}
skin_release = {release}
max_film_courant = {courant}
thin_volume = {thin}
[[emitter]]
kind = "jet"
center = [0.0, {gap}, 0.0]
direction = [0.0, -1.0, 0.0]
radius = {a}
speed = {u}
[[emitter]]
kind = "jet"
center = [0.0, {ngap}, 0.0]
direction = [0.0, 1.0, 0.0]
radius = {a}
speed = {u}
"#,
            nw = -wide,
            nt = -tall,
            cell = self.cell,
            dt = self.dt,
            duration = self.duration,
            rho = self.density,
            sigma = self.sigma,
            sampling = self.sampling,
            courant = self.max_film_courant,
            thin = self.thin_volume,
            release = self.skin_release,
            gap = self.gap,
            ngap = -self.gap,
            a = self.jet_radius,
            u = self.speed,
        );
        scene::parse(&text, "savart-sheet")
    }
}

/// One step.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// The sheet's edge (m), `None` before the jets meet.
    pub edge: Option<f64>,
    /// Particles per codim (volume, sheet, filament, droplet).
    pub particles: [usize; 4],
    /// Kinetic energy (J).
    pub kinetic_energy: f64,
    /// Wall seconds of the step.
    pub seconds: f64,
}

/// What the run measured.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The parameters.
    pub params: Params,
    /// `R = ρQU/(4πσ)` (m).
    pub savart_radius: f64,
    /// The edge averaged over the last fifth of the run (m).
    pub edge: Option<f64>,
    /// `edge / R − 1`.
    pub edge_error: Option<f64>,
    /// The edge's mean speed over the last fifth of the run (m/s): near 0 once it has stopped.
    pub edge_speed: Option<f64>,
    /// The edge at the end (m).
    pub final_edge: Option<f64>,
    /// The mass in the box and the mass that left against the jets' nominal `ρQt`, less 1:
    /// the flux the sheet is fed with (the jets emit whole layers, so it is within one layer).
    pub flux_error: f64,
    /// Mass that left by the open faces (kg).
    pub outflow: f64,
    /// The largest kinetic energy of the run (J).
    pub peak_kinetic_energy: f64,
    /// Transition counts over the run: became film (released or rule (b)), captured, became
    /// rim, reversals.
    pub transitions: [usize; 4],
    /// The largest number of film substeps a step took.
    pub most_film_substeps: usize,
    /// Mean wall seconds per step.
    pub seconds_per_step: f64,
    /// Every step.
    pub samples: Vec<Sample>,
}

/// The 99th percentile of the distance from the axis of the volume, sheet and rim particles
/// within `2Δx` of the mid-plane; `None` with fewer than 100 of them.
fn edge(sim: &Simulation, cell: f64) -> Option<f64> {
    let p = &sim.state.particles;
    let mut r: Vec<f64> = (0..p.len())
        .filter(|&i| p.codim[i] != Codim::Droplet && p.x[i].y.abs() < 2.0 * cell)
        .map(|i| p.x[i].x.hypot(p.x[i].z))
        .collect();
    if r.len() < 100 {
        return None;
    }
    let k = (0.99 * (r.len() - 1) as f64).round() as usize;
    let (_, v, _) = r.select_nth_unstable_by(k, f64::total_cmp);
    Some(*v)
}

/// Run the colliding jets for the duration; `obs` sees every step.
///
/// # Errors
/// [`RunError`] for a scene the parameters make invalid or a failed step.
pub fn run(params: &Params, obs: &mut dyn FnMut(&StepStats, u64)) -> Result<Report, RunError> {
    let mut sim = Simulation::new(params.scene()?)?;
    let steps = sim.scene.total_steps();
    let clock = std::time::Instant::now();
    let (mut outflow, mut transitions, mut most) = (0.0, [0usize; 4], 1);
    let mut samples = Vec::with_capacity(steps);
    for _ in 0..steps {
        let st = sim.step()?;
        obs(&st, steps as u64);
        outflow += st.outflow.mass;
        let t = &st.transitions;
        transitions[0] += t.released + t.to_film;
        transitions[1] += t.captured;
        transitions[2] += t.to_filament;
        transitions[3] += t.reversals;
        most = most.max(st.film_substeps);
        samples.push(Sample {
            t: sim.time(),
            edge: edge(&sim, params.cell),
            particles: st.particles,
            kinetic_energy: st.kinetic_energy,
            seconds: st.wall.total,
        });
    }
    let seconds_per_step = clock.elapsed().as_secs_f64() / steps.max(1) as f64;
    let tail: Vec<(f64, f64)> = samples[samples.len() - samples.len().div_ceil(5)..]
        .iter()
        .filter_map(|s| Some((s.t, s.edge?)))
        .collect();
    let edge =
        (!tail.is_empty()).then(|| tail.iter().map(|s| s.1).sum::<f64>() / tail.len() as f64);
    let edge_speed = super::slope(&tail);
    let savart = params.savart_radius();
    let in_box: f64 = sim.state.particles.m.iter().sum();
    let nominal = params.density * params.flow_rate() * sim.time();
    Ok(Report {
        params: *params,
        savart_radius: savart,
        edge,
        edge_error: edge.map(|e| e / savart - 1.0),
        edge_speed,
        final_edge: samples.last().and_then(|s| s.edge),
        flux_error: (in_box + outflow) / nominal - 1.0,
        outflow,
        peak_kinetic_energy: samples.iter().map(|s| s.kinetic_energy).fold(0.0, f64::max),
        transitions,
        most_film_substeps: most,
        seconds_per_step,
        samples,
    })
}
