//! The fluid polygon (paper §10.2, App. E, Fig. 16): the sheet of two colliding jets whose
//! tension is multiplied by a saw-tooth of the yaw angle `θ` about the jets' axis,
//! `k(θ) = 1 + A (2 frac(Nθ/2π) − 1)`, takes an outline of `N` corners.
//!
//! The sheet is the Savart sheet of [`super::water_bell`] (two equal opposed jets, no
//! gravity). The paper modulates the tension of its rim particles; this sheet ends in volume
//! a cell or two thick (docs/validation.md), with no rim particle, so the scene modulates the
//! surface tension of every skin, sheet and filament particle as well
//! (`fluid.rim_modulation.surface = true`; [`crate::forces::SurfaceTension`]). The flat sheet
//! feels none of it (`L x = 0` there): what the modulation changes is the pull of the edge.
//! Where the edge holds still, Culick's speed `√(2σk/(ρt))` of the sheet's thickness
//! `t = a²/r` equals the sheet's speed `U`, so each direction's edge lies at its own Savart
//! radius `R/k(θ)`, `R = ρa²U²/(2σ)`: between `R/(1 + A)` just before a jump of the saw-tooth
//! and `R/(1 − A)` just after it, an outline of `N` teeth. That local radius is the reference
//! drawn beside the measured outline; neighbouring directions share the sheet, so the measured
//! teeth are rounder than it.
//!
//! Measured every step: the outline, the 99th percentile of the distance from the axis of the
//! volume, sheet and rim particles within `2Δx` of the mid-plane in each of `bins` equal
//! sectors of `θ` (the measure of the water bell's edge, per sector); averaged per sector over
//! the last fifth of the run. Its corners ([`analyse`]) are the local maxima of the outline
//! with a topographic prominence of at least 15% of its range and at least `Δx/2`; its harmonic
//! is the Fourier mode `m ≥ 1` of largest amplitude. The check: `N` corners and harmonic `N`.

use super::water_bell;
use crate::forces::Modulation;
use crate::particles::Codim;
use crate::scene;
use crate::sim::{RunError, Simulation, StepStats};
use nalgebra::Vector3;
use serde::Serialize;

/// Parameters; defaults: the Savart sheet of [`water_bell::Params::default`] (`R` = 16.7 mm)
/// with 6 corners at amplitude 0.5 (the paper scene file's), outline in 72 sectors of 5°.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Params {
    /// The jets and their sheet.
    pub sheet: water_bell::Params,
    /// The saw-tooth's periods over a turn `N` (≥ 2).
    pub corners: usize,
    /// Its amplitude `A`, in [0, 1).
    pub amplitude: f64,
    /// Sectors of the outline (at least `4N`).
    pub bins: usize,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            sheet: water_bell::Params::default(),
            corners: 6,
            amplitude: 0.5,
            bins: 72,
        }
    }
}

impl Params {
    /// The saw-tooth about the jets' axis (the `y` axis through the origin).
    pub fn modulation(&self) -> Modulation {
        Modulation::new(self.corners, self.amplitude, Vector3::zeros(), Vector3::y())
    }

    /// The edge's local Savart radius `R/k(θ)` (m) in the direction of `x` (module docs).
    pub fn local_radius(&self, x: &Vector3<f64>) -> f64 {
        self.sheet.savart_radius() / self.modulation().factor(x)
    }

    /// The sector of yaw angle `θ ∈ (−π, π]`, in `0..bins`.
    pub fn sector(&self, theta: f64) -> usize {
        let u = (theta + std::f64::consts::PI) / std::f64::consts::TAU;
        ((u * self.bins as f64) as usize).min(self.bins - 1)
    }

    /// A point at unit distance in the middle of sector `b`, in the mid-plane.
    pub fn sector_direction(&self, b: usize) -> Vector3<f64> {
        let theta =
            -std::f64::consts::PI + std::f64::consts::TAU * (b as f64 + 0.5) / self.bins as f64;
        // `Modulation::yaw` measures θ from e1 = axis × x̂ = −ẑ towards e2 = axis × e1 = −x̂.
        Vector3::new(-theta.sin(), 0.0, -theta.cos())
    }

    /// The scene: the Savart sheet's, its box `1.3 R/(1 − A)` wide on each side of the axis
    /// (the longest teeth and a margin) and `R/2` higher above and below the nozzles, every
    /// face open, the tension modulated on the rim and the surface. (In the Savart sheet's box,
    /// a cell above the nozzles, the edge's rim of 8 corners at A = 0.5 grew 6 mm thick by
    /// 0.225 s and met the closed top face at 0.236 s, where one step took the kinetic energy
    /// from 3.0e-5 to 5.9e-4 J and threw liquid along the face at 2.5 m/s.)
    ///
    /// # Errors
    /// [`scene::SceneError`] for parameters the scene refuses (e.g. `corners` < 2, `A` ∉ [0, 1)).
    pub fn scene(&self) -> Result<scene::Scene, scene::SceneError> {
        let reach = 1.3 / (1.0 - self.amplitude.clamp(0.0, 0.9));
        let height = self.sheet.gap + 0.5 * self.sheet.savart_radius();
        self.sheet.scene_with(
            reach,
            height,
            &format!(
                "rim_modulation = {{ corners = {}, amplitude = {}, center = [0.0, 0.0, 0.0], axis = [0.0, 1.0, 0.0], surface = true }}",
                self.corners, self.amplitude
            ),
            true,
        )
    }
}

/// One step.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// The outline's mean over its sectors (m), `None` while a sector holds too few particles.
    pub mean_radius: Option<f64>,
    /// Particles per codim (volume, sheet, filament, droplet).
    pub particles: [usize; 4],
    /// Kinetic energy (J).
    pub kinetic_energy: f64,
    /// Wall seconds of the step.
    pub seconds: f64,
}

/// What [`analyse`] finds in an outline.
#[derive(Debug, Clone, Serialize)]
pub struct Shape {
    /// Sectors at the outline's corners (ascending).
    pub corners: Vec<usize>,
    /// Amplitude of Fourier mode `m` (m) at index `m − 1`, `m` = 1 … bins/2.
    pub harmonics: Vec<f64>,
    /// The mode `m ≥ 1` of largest amplitude.
    pub dominant: usize,
}

/// The corners and harmonics of a closed outline `r` (m, one radius per sector, in order of
/// θ), its corners at least `min_prominence` (m) prominent besides 15% of its range (module
/// docs). A local maximum's prominence: its height above the higher of the lowest points
/// between it and the nearest higher point on either side (the whole turn if none is higher).
pub fn analyse(r: &[f64], min_prominence: f64) -> Shape {
    let n = r.len();
    let at = |i: isize| r[i.rem_euclid(n as isize) as usize];
    let (lo, hi) = r
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let need = (0.15 * (hi - lo)).max(min_prominence);
    let mut corners = Vec::new();
    for i in 0..n as isize {
        let v = at(i);
        // A maximum; of a plateau, its first sector.
        if !(v > at(i - 1) && v >= at(i + 1)) {
            continue;
        }
        let side = |step: isize| {
            let mut low = v;
            for k in 1..n as isize {
                let w = at(i + step * k);
                if w > v {
                    break;
                }
                low = low.min(w);
            }
            low
        };
        if v - side(-1).max(side(1)) >= need {
            corners.push(i as usize);
        }
    }
    let harmonics: Vec<f64> = (1..=n / 2)
        .map(|m| {
            let (c, s) = r.iter().enumerate().fold((0.0, 0.0), |(c, s), (b, &v)| {
                let a = std::f64::consts::TAU * (m * b) as f64 / n as f64;
                (c + v * a.cos(), s + v * a.sin())
            });
            2.0 * c.hypot(s) / n as f64
        })
        .collect();
    let dominant = harmonics
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |(k, _)| k + 1);
    Shape {
        corners,
        harmonics,
        dominant,
    }
}

/// What the run measured.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The parameters.
    pub params: Params,
    /// `R = ρQU/(4πσ)` (m), the unmodulated sheet's.
    pub savart_radius: f64,
    /// The outline over the last fifth of the run (m, one per sector), `None` if the jets
    /// spread no sheet by then.
    pub outline: Option<Vec<f64>>,
    /// The local Savart radius `R/k(θ)` at each sector's middle (m).
    pub local_radius: Vec<f64>,
    /// The outline's corners and harmonics.
    pub shape: Option<Shape>,
    /// The outline's mean relative difference from the local radius, `⟨|r/(R/k) − 1|⟩`.
    pub local_error: Option<f64>,
    /// The check: as many corners as the saw-tooth has periods, and that harmonic dominant.
    pub passed: bool,
    /// The largest kinetic energy of the run (J).
    pub peak_kinetic_energy: f64,
    /// Mass that left by the open faces (kg).
    pub outflow: f64,
    /// Mean wall seconds per step.
    pub seconds_per_step: f64,
    /// Every step.
    pub samples: Vec<Sample>,
}

/// Each sector's 99th percentile of the distance from the axis of the volume, sheet and rim
/// particles within `2Δx` of the mid-plane; `None` while a sector holds fewer than 20.
fn outline(sim: &Simulation, p: &Params) -> Option<Vec<f64>> {
    let m = p.modulation();
    let cell = p.sheet.cell;
    let ps = &sim.state.particles;
    let mut by: Vec<Vec<f64>> = vec![Vec::new(); p.bins];
    for i in 0..ps.len() {
        if ps.codim[i] != Codim::Droplet && ps.x[i].y.abs() < 2.0 * cell {
            by[p.sector(m.yaw(&ps.x[i]))].push(ps.x[i].x.hypot(ps.x[i].z));
        }
    }
    by.into_iter()
        .map(|mut r| {
            if r.len() < 20 {
                return None;
            }
            let k = (0.99 * (r.len() - 1) as f64).round() as usize;
            let (_, v, _) = r.select_nth_unstable_by(k, f64::total_cmp);
            Some(*v)
        })
        .collect()
}

/// Run the modulated sheet for the duration; `obs` sees every step.
///
/// # Errors
/// [`RunError`] for a scene the parameters make invalid or a failed step.
pub fn run(params: &Params, obs: &mut dyn FnMut(&StepStats, u64)) -> Result<Report, RunError> {
    let mut sim = Simulation::new(params.scene()?)?;
    let steps = sim.scene.total_steps();
    let tail_from = steps - steps.div_ceil(5);
    let clock = std::time::Instant::now();
    let mut outflow = 0.0;
    let mut sum = vec![0.0; params.bins];
    let mut counted = 0usize;
    let mut samples = Vec::with_capacity(steps);
    for k in 0..steps {
        let st = sim.step()?;
        obs(&st, steps as u64);
        outflow += st.outflow.mass;
        let o = outline(&sim, params);
        if let (true, Some(o)) = (k >= tail_from, &o) {
            sum.iter_mut().zip(o).for_each(|(s, v)| *s += v);
            counted += 1;
        }
        samples.push(Sample {
            t: sim.time(),
            mean_radius: o.map(|o| o.iter().sum::<f64>() / o.len() as f64),
            particles: st.particles,
            kinetic_energy: st.kinetic_energy,
            seconds: st.wall.total,
        });
    }
    let outline = (counted > 0).then(|| sum.iter().map(|s| s / counted as f64).collect::<Vec<_>>());
    let local_radius: Vec<f64> = (0..params.bins)
        .map(|b| params.local_radius(&params.sector_direction(b)))
        .collect();
    let shape = outline
        .as_deref()
        .map(|o| analyse(o, 0.5 * params.sheet.cell));
    let local_error = outline.as_ref().map(|o| {
        o.iter()
            .zip(&local_radius)
            .map(|(r, l)| (r / l - 1.0).abs())
            .sum::<f64>()
            / o.len() as f64
    });
    let passed = shape
        .as_ref()
        .is_some_and(|s| s.corners.len() == params.corners && s.dominant == params.corners);
    Ok(Report {
        params: *params,
        savart_radius: params.sheet.savart_radius(),
        outline,
        local_radius,
        shape,
        local_error,
        passed,
        peak_kinetic_energy: samples.iter().map(|s| s.kinetic_energy).fold(0.0, f64::max),
        outflow,
        seconds_per_step: clock.elapsed().as_secs_f64() / steps.max(1) as f64,
        samples,
    })
}
