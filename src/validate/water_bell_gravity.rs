//! The water bell with gravity (paper Fig. 5; Clanet 2001, J. Fluid Mech. 430): a jet of radius
//! `a` and speed `U` falls a height `H` onto a disc of radius `R_d` and leaves its edge as a
//! horizontal sheet, which gravity bends down and its tension closes into a bell below the
//! disc. One jet on a disc, as in Clanet's experiments: two opposed jets cannot meet under
//! gravity at the Savart sheet's speeds (the lower one rises only `U²/2g`, 4.6 mm at 0.3 m/s).
//!
//! **Reference: the steady sheet's meridian** (Taylor 1959; Clanet 2001 §2), integrated along
//! its arc length `l` from the disc's edge (`r = R_d`, horizontal, at the speed
//! `s₀ = √(U² + 2gH)` the jet strikes with), `α` the angle of the meridian below the horizontal,
//! `e = Q/(2πrs)` the thickness (mass flux `Q = πa²U`), `s² = s₀² + 2gz` (Bernoulli, `z` the
//! depth below the disc's top face):
//!
//! `dr/dl = cos α`, `dz/dl = sin α`, `dα/dl = (ρ e g cos α + 2σ sin α / r) / (ρ e s² − 2σ)`,
//!
//! the balance normal to the sheet of its momentum flux `ρ e s²` turning, gravity's share
//! `ρ e g cos α` and the tension `2σ (dα/dl + sin α / r)` of its two faces (meridional and
//! hoop curvatures), with no pressure difference across it (the method has no air: an open
//! bell). The bell closes where `r` returns to the axis; where `ρ e s²` falls to `2σ` (the
//! Taylor–Culick speed reaching the sheet's) the sheet ends in a rim instead (a Savart sheet).
//!
//! **Measured**: over the last fifth of the run, the liquid below the disc (all but droplets)
//! in slices one cell deep, each slice's median distance from the jet's axis (a slice cuts the
//! bell in a ring, or, past its closing, the column it falls in): the bell's widest radius and
//! its depth, and the depth at which the slices' radius first falls to `2Δx` below the widest
//! (the bell's closing), each against the meridian's.

use crate::particles::Codim;
use crate::scene;
use crate::sim::{RunError, Simulation, StepStats};
use serde::Serialize;

/// Parameters; defaults: a water jet of 4 mm at 0.3 m/s, 10 mm above a disc of 6 mm, σ = 0.03
/// N/m, g = 9.81 m/s² (the meridian: widest 16.6 mm at 8.6 mm below the disc, closing 30 mm
/// below it), Δx = 1 mm at the paper's sampling 3, Δt = 1 ms, 0.2 s.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Params {
    /// Jet radius `a` at the nozzle (m).
    pub jet_radius: f64,
    /// Jet speed `U` at the nozzle (m/s).
    pub speed: f64,
    /// Height `H` of the nozzle above the disc's top face (m).
    pub height: f64,
    /// Disc radius `R_d` (m).
    pub disc_radius: f64,
    /// Disc thickness (m).
    pub disc_thickness: f64,
    /// Surface tension `σ` (N/m).
    pub sigma: f64,
    /// Density `ρ` (kg/m³).
    pub density: f64,
    /// Gravity `g` (m/s², downward).
    pub gravity: f64,
    /// Grid cell `Δx` (m), also the MLS support `h`.
    pub cell: f64,
    /// Particles per cell edge.
    pub sampling: usize,
    /// Time step (s).
    pub dt: f64,
    /// Simulated time (s).
    pub duration: f64,
    /// Effect `reseeding`.
    pub reseeding: bool,
    /// `numerics.max_film_courant` (`inf`: unchecked).
    pub max_film_courant: f64,
    /// `numerics.skin_release`: the reach, in units of `h`, beyond which a skin with no
    /// volume particle becomes free film ([`super::JET_SKIN_RELEASE`] by default).
    pub skin_release: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            jet_radius: 0.004,
            speed: 0.3,
            height: 0.01,
            disc_radius: 0.006,
            disc_thickness: 0.002,
            sigma: 0.03,
            density: 1000.0,
            gravity: 9.81,
            cell: 1e-3,
            sampling: 3,
            dt: 1e-3,
            duration: 0.2,
            reseeding: true,
            max_film_courant: 1.0,
            skin_release: super::JET_SKIN_RELEASE,
        }
    }
}

/// Where and how a sheet starts its meridian.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Launch {
    /// Distance from the axis (m).
    pub r: f64,
    /// Depth below the disc's top face (m).
    pub z: f64,
    /// Speed (m/s).
    pub speed: f64,
    /// Angle below the horizontal (rad).
    pub angle: f64,
}

/// A meridian with its widest point `(r, z)` and its closing depth (m), read as the measured
/// profile is ([`shape`]).
#[derive(Debug, Clone, Serialize)]
pub struct Bell {
    /// The meridian.
    pub meridian: Meridian,
    /// Its widest point `(r, z)`.
    pub widest: (f64, f64),
    /// The depth at which its radius, past the widest point, first falls to `2Δx`.
    pub closing: Option<f64>,
}

impl Bell {
    /// The bell of `meridian` on a grid of cell `cell` (m).
    pub fn new(meridian: Meridian, cell: f64) -> Self {
        let (widest, closing) = meridian.shape(cell);
        Self {
            meridian,
            widest,
            closing,
        }
    }
}

/// How the meridian ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Ending {
    /// It returned to the axis (within one cell): a closed bell.
    Closed,
    /// Its Taylor–Culick speed reached its own: a rim ends it (a Savart sheet).
    Rim,
    /// Neither within a metre of fall.
    Open,
}

/// The meridian of the module docs.
#[derive(Debug, Clone, Serialize)]
pub struct Meridian {
    /// `(r, z)` (m): radius and depth below the disc's top face, every `Δx/50` of arc.
    pub points: Vec<(f64, f64)>,
    /// How it ends.
    pub ending: Ending,
}

impl Meridian {
    /// Its widest point `(r, z)` and the depth at which its radius, past that point, first
    /// falls to `2 cell` (m): [`shape`] of its points as a profile.
    pub fn shape(&self, cell: f64) -> ((f64, f64), Option<f64>) {
        let profile: Vec<(f64, f64)> = self.points.iter().map(|&(r, z)| (z, r)).collect();
        let (widest, closing) = shape(&profile, cell);
        (widest.unwrap_or((0.0, 0.0)), closing)
    }
}

impl Params {
    /// The jet's mass flux over the density `Q = πa²U` (m³/s).
    pub fn flow_rate(&self) -> f64 {
        std::f64::consts::PI * self.jet_radius.powi(2) * self.speed
    }

    /// The speed the jet strikes the disc with, `s₀ = √(U² + 2gH)` (m/s).
    pub fn impact_speed(&self) -> f64 {
        (self.speed.powi(2) + 2.0 * self.gravity * self.height).sqrt()
    }

    /// Integrate the meridian (module docs) by RK4 in steps of `Δx/50` of arc, from the disc's
    /// edge until it closes (`r ≤ Δx`), meets its rim, or has fallen a metre.
    pub fn meridian(&self) -> Meridian {
        self.meridian_from(Launch {
            r: self.disc_radius,
            z: 0.0,
            speed: self.impact_speed(),
            angle: 0.0,
        })
    }

    /// The meridian of the same flux from another launch (the measured one, [`Report`]).
    pub fn meridian_from(&self, launch: Launch) -> Meridian {
        let (rho, sigma, g) = (self.density, self.sigma, self.gravity);
        let q = self.flow_rate();
        // Bernoulli from the launch: s² = s_l² + 2g(z − z_l) = s₀² + 2gz with s₀ below.
        let s0 = (launch.speed.powi(2) - 2.0 * g * launch.z).max(0.0).sqrt();
        // State (r, z, α); the speed follows from z.
        let rhs = |y: [f64; 3]| -> Option<[f64; 3]> {
            let s = (s0 * s0 + 2.0 * g * y[1]).sqrt();
            let e = q / (2.0 * std::f64::consts::PI * y[0] * s);
            let den = rho * e * s * s - 2.0 * sigma;
            (den > 0.0 && y[0] > 0.0).then(|| {
                let num = rho * e * g * y[2].cos() + 2.0 * sigma * y[2].sin() / y[0];
                [y[2].cos(), y[2].sin(), num / den]
            })
        };
        let dl = self.cell / 50.0;
        let mut y = [launch.r, launch.z, launch.angle];
        let mut points = vec![(y[0], y[1])];
        let add = |y: [f64; 3], k: [f64; 3], w: f64| [0, 1, 2].map(|i| y[i] + w * k[i]);
        let ending = loop {
            if y[0] <= self.cell {
                break Ending::Closed;
            }
            if y[1] > 1.0 {
                break Ending::Open;
            }
            let step = (|| {
                let k1 = rhs(y)?;
                let k2 = rhs(add(y, k1, 0.5 * dl))?;
                let k3 = rhs(add(y, k2, 0.5 * dl))?;
                let k4 = rhs(add(y, k3, dl))?;
                Some([0, 1, 2].map(|i| y[i] + dl / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])))
            })();
            match step {
                Some(next) => y = next,
                None => break Ending::Rim,
            }
            points.push((y[0], y[1]));
        };
        Meridian { points, ending }
    }

    /// The scene: the box `1.3 ×` the meridian's widest radius (at least the disc and four
    /// cells) on each side of the axis, from a cell above the nozzle to `1.25 ×` its closing
    /// depth below the disc (4 disc radii when it does not close), its floor and sides open.
    ///
    /// # Errors
    /// [`scene::SceneError`] for parameters the scene refuses.
    pub fn scene(&self) -> Result<scene::Scene, scene::SceneError> {
        let m = self.meridian();
        let ((widest, _), closing) = m.shape(self.cell);
        let cells = |x: f64| (x / self.cell).ceil() * self.cell;
        let wide = cells((1.3 * widest).max(self.disc_radius + 4.0 * self.cell));
        let deep = match closing {
            Some(z) if m.ending == Ending::Closed => 1.25 * z,
            _ => 4.0 * self.disc_radius,
        };
        let deep = cells(deep + self.disc_thickness + 3.0 * self.cell);
        let tall = cells(self.height + self.cell);
        let reseeding = if self.reseeding {
            r#", "reseeding""#
        } else {
            ""
        };
        let text = format!(
            r#"name = "water-bell-gravity"
effects = ["gravity", "surface-tension", "rim-tension", "transitions"{reseeding}, "solids"]
[domain]
min = [{nw}, {nd}, {nw}]
max = [{wide}, {tall}, {wide}]
cell_size = {cell}
outflow = ["x-", "x+", "z-", "z+", "y-"]
[time]
dt = {dt}
duration = {duration}
[fluid]
density = {rho}
surface_tension = {sigma}
gravity = [0.0, {ng}, 0.0]
[numerics]
sampling = {sampling}
skin_release = {release}
max_film_courant = {courant}
[[emitter]]
kind = "jet"
center = [0.0, {height}, 0.0]
direction = [0.0, -1.0, 0.0]
radius = {a}
speed = {u}
[[solid]]
kind = "disc"
center = [0.0, {dc}, 0.0]
axis = [0.0, 1.0, 0.0]
radius = {rd}
thickness = {dt_disc}
"#,
            nw = -wide,
            nd = -deep,
            cell = self.cell,
            dt = self.dt,
            duration = self.duration,
            rho = self.density,
            sigma = self.sigma,
            ng = -self.gravity,
            sampling = self.sampling,
            courant = self.max_film_courant,
            release = self.skin_release,
            height = self.height,
            a = self.jet_radius,
            u = self.speed,
            dc = -0.5 * self.disc_thickness,
            rd = self.disc_radius,
            dt_disc = self.disc_thickness,
        );
        scene::parse(&text, "water-bell-gravity")
    }
}

/// One step.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// Particles per codim (volume, sheet, filament, droplet).
    pub particles: [usize; 4],
    /// Kinetic energy (J).
    pub kinetic_energy: f64,
    /// Substeps the step was divided into for its films.
    pub film_substeps: usize,
    /// Wall seconds of the step.
    pub seconds: f64,
}

/// What the run measured (lengths in m, depths below the disc's top face).
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The parameters.
    pub params: Params,
    /// The slices' median radius `(z, r)` over the last fifth (slice centres; slices with
    /// fewer than 20 particle samples left out).
    pub profile: Vec<(f64, f64)>,
    /// The widest slice `(r, z)`.
    pub widest: Option<(f64, f64)>,
    /// The depth at which the slices' radius first falls to `2Δx` below the widest one.
    pub closing: Option<f64>,
    /// The reference: the meridian from the disc's edge.
    pub reference: Bell,
    /// The sheet as it leaves: in the first cell below the disc, outside the disc's radius, the
    /// median radius and the mean velocity over the last fifth.
    pub launch: Option<Launch>,
    /// The meridian from that launch: the bell the measured sheet would make if only its
    /// flight were the model's.
    pub launched: Option<Bell>,
    /// Mass that left by the open faces (kg).
    pub outflow: f64,
    /// The largest kinetic energy of the run (J).
    pub peak_kinetic_energy: f64,
    /// The most substeps a step took.
    pub most_film_substeps: usize,
    /// Mean wall seconds per step.
    pub seconds_per_step: f64,
    /// Every step.
    pub samples: Vec<Sample>,
}

/// Add this step's liquid below the disc to the slices' radii, and the first slice's radial
/// and downward velocities to `launch` (sums and count).
fn gather(sim: &Simulation, params: &Params, slices: &mut Vec<Vec<f64>>, launch: &mut [f64; 3]) {
    let p = &sim.state.particles;
    for i in 0..p.len() {
        let z = -p.x[i].y - params.disc_thickness;
        if p.codim[i] == Codim::Droplet || z < 0.0 {
            continue;
        }
        let k = (z / params.cell) as usize;
        if slices.len() <= k {
            slices.resize_with(k + 1, Vec::new);
        }
        let r = p.x[i].x.hypot(p.x[i].z);
        slices[k].push(r);
        if k == 0 && r > 0.0 {
            launch[0] += (p.x[i].x * p.u[i].x + p.x[i].z * p.u[i].z) / r;
            launch[1] -= p.u[i].y;
            launch[2] += 1.0;
        }
    }
}

/// The measured launch (the first slice's median radius and mean velocity) and its meridian.
fn launched(
    params: &Params,
    profile: &[(f64, f64)],
    sums: [f64; 3],
) -> (Option<Launch>, Option<Bell>) {
    let first = profile
        .first()
        .filter(|p| p.0 < params.disc_thickness + params.cell);
    let Some(&(z, r)) = first.filter(|_| sums[2] > 0.0) else {
        return (None, None);
    };
    let (ur, down) = (sums[0] / sums[2], sums[1] / sums[2]);
    let launch = Launch {
        r,
        z,
        speed: ur.hypot(down),
        angle: down.atan2(ur),
    };
    let bell = Bell::new(params.meridian_from(launch), params.cell);
    (Some(launch), Some(bell))
}

/// Each slice's median radius `(z, r)` at its centre's depth below the top face.
fn medians(params: &Params, slices: &mut [Vec<f64>]) -> Vec<(f64, f64)> {
    slices
        .iter_mut()
        .enumerate()
        .filter(|(_, r)| r.len() >= 20)
        .map(|(k, r)| {
            let m = r.len() / 2;
            let (_, v, _) = r.select_nth_unstable_by(m, f64::total_cmp);
            let z = params.disc_thickness + (k as f64 + 0.5) * params.cell;
            (z, *v)
        })
        .collect()
}

/// The widest slice `(r, z)` and the depth of the first slice below it at `2Δx` or less.
pub fn shape(profile: &[(f64, f64)], cell: f64) -> (Option<(f64, f64)>, Option<f64>) {
    let Some(k) = (0..profile.len()).max_by(|&a, &b| profile[a].1.total_cmp(&profile[b].1)) else {
        return (None, None);
    };
    let closing = profile[k..].iter().find(|p| p.1 <= 2.0 * cell).map(|p| p.0);
    (Some((profile[k].1, profile[k].0)), closing)
}

/// Run the jet on its disc for the duration; `obs` sees every step.
///
/// # Errors
/// [`RunError`] for a scene the parameters make invalid or a failed step.
pub fn run(params: &Params, obs: &mut dyn FnMut(&StepStats, u64)) -> Result<Report, RunError> {
    let mut sim = Simulation::new(params.scene()?)?;
    let steps = sim.scene.total_steps();
    let tail = steps - steps.div_ceil(5);
    let clock = std::time::Instant::now();
    let (mut outflow, mut most) = (0.0, 1);
    let mut samples = Vec::with_capacity(steps);
    let mut slices = Vec::new();
    let mut sums = [0.0; 3];
    for n in 0..steps {
        let st = sim.step()?;
        obs(&st, steps as u64);
        outflow += st.outflow.mass;
        most = most.max(st.film_substeps);
        if n >= tail {
            gather(&sim, params, &mut slices, &mut sums);
        }
        samples.push(Sample {
            t: sim.time(),
            particles: st.particles,
            kinetic_energy: st.kinetic_energy,
            film_substeps: st.film_substeps,
            seconds: st.wall.total,
        });
    }
    let profile = medians(params, &mut slices);
    let (widest, closing) = shape(&profile, params.cell);
    let reference = Bell::new(params.meridian(), params.cell);
    let (launch, launched) = launched(params, &profile, sums);
    Ok(Report {
        launch,
        launched,
        params: *params,
        profile,
        widest,
        closing,
        reference,
        outflow,
        peak_kinetic_energy: samples.iter().map(|s| s.kinetic_energy).fold(0.0, f64::max),
        most_film_substeps: most,
        seconds_per_step: clock.elapsed().as_secs_f64() / steps.max(1) as f64,
        samples,
    })
}
