//! The first link of a fluid chain (paper Fig. 3, the fluid chain scene): two equal jets in
//! the `x–y` plane, each at 45° from the vertical, meet at the origin. Their momenta along `x`
//! cancel, so the liquid leaves the meeting point in a sheet **normal to the jets' plane**,
//! the `y–z` plane through their bisector, bounded by two rims that close it below into the
//! chain's first link; the next link turns by 90° (Bush & Hasha 2004, J. Fluid Mech. 511).
//!
//! The scene: the two jets (`jet` emitters with their pipes) `gap` from the meeting point, water,
//! gravity, effects `surface-tension`, `rim-tension`, `transitions`, `reseeding`, the skin's
//! release at `2h`, the floor and sides open. Measured every step: the **sheet**, the volume,
//! sheet and rim particles below the meeting point and farther than `1.5 a` from both jets'
//! axes; its plane is the principal-component fit of their positions, and the reported angle
//! is that between the fitted normal and `x` (0 when the sheet is normal to the jets' plane,
//! 90° when it lies in it).
//!
//! **The links.** Over the last fifth of the run, the liquid (all but droplets) below `y = −a`
//! is cut into horizontal slices `3Δx` thick; each slice's spread in `x–z` (its second moment
//! about its centre, summed over the steps) has a major axis at an angle `φ` from `x` and an
//! aspect `√(λ₁/λ₂)`. A **link** is a run of consecutive slices of aspect at least
//! [`LINK_ASPECT`] whose major axes lie within 30° of the run's first; its orientation is the
//! major axis of its slices' summed moment. Where a link's rims meet, the slices turn round
//! (aspect near 1), and the next link spreads the other way: the **turn** is the angle between
//! the first two links' orientations, 90° for Bush & Hasha's chain. The box must reach below
//! the first node for a second link to be seen (`depth`; about 5 cm at the defaults).

use crate::mls::frame::frame_from_covariance;
use crate::particles::Codim;
use crate::scene;
use crate::sim::{RunError, Simulation, StepStats};
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

/// Parameters; defaults: water jets of radius 3 mm at 0.33 m/s, 6 mm from the meeting point,
/// σ = 0.045 N/m (the paper's), so the jets' Weber number `ρU²a/σ` = 7.3 is about the paper's
/// chain's 7.1 (r = 8 mm at 0.2 m/s), Δx = 1 mm at the paper's sampling 3, Δt = 1 ms.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Params {
    /// Jet radius `a` (m).
    pub jet_radius: f64,
    /// Jet speed `U` (m/s).
    pub speed: f64,
    /// Distance of each nozzle from the meeting point (m).
    pub gap: f64,
    /// Surface tension `σ` (N/m).
    pub sigma: f64,
    /// Grid cell `Δx` (m), also the MLS support `h`.
    pub cell: f64,
    /// Particles per cell edge.
    pub sampling: usize,
    /// Time step (s).
    pub dt: f64,
    /// Simulated time (s).
    pub duration: f64,
    /// How far the box reaches below the meeting point (m); `None`: `2.5 gap + 4a`, enough
    /// for the first link.
    pub depth: Option<f64>,
    /// `numerics.skin_release`: the reach, in units of `h`, beyond which a skin with no
    /// volume particle becomes free film ([`super::JET_SKIN_RELEASE`] by default).
    pub skin_release: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            jet_radius: 0.003,
            speed: 0.33,
            gap: 0.006,
            sigma: 0.045,
            cell: 1e-3,
            sampling: 3,
            dt: 1e-3,
            duration: 0.08,
            depth: None,
            skin_release: super::JET_SKIN_RELEASE,
        }
    }
}

/// The jets' directions: `(±sin 45°, −cos 45°, 0)` from nozzles at `∓gap` along them.
fn jets(p: &Params) -> [(Vector3<f64>, Vector3<f64>); 2] {
    let s = std::f64::consts::FRAC_1_SQRT_2;
    [-1.0, 1.0].map(|side| {
        let dir = Vector3::new(-side * s, -s, 0.0);
        (-dir * p.gap, dir)
    })
}

impl Params {
    /// The jets' Weber number `ρU²a/σ` (water).
    pub fn weber(&self) -> f64 {
        1000.0 * self.speed * self.speed * self.jet_radius / self.sigma
    }

    /// The scene: a box from `depth` (default `2.5 gap + 4a`) below the meeting point to a
    /// cell above the nozzles, `2 gap` to either side, its floor and sides open.
    ///
    /// # Errors
    /// [`scene::SceneError`] for parameters the scene refuses.
    pub fn scene(&self) -> Result<scene::Scene, scene::SceneError> {
        let round = |v: f64| (v / self.cell).ceil() * self.cell;
        let wide = round(2.0 * self.gap + self.jet_radius);
        let top = round(self.gap + 2.0 * self.jet_radius);
        let bottom = round(self.depth.unwrap_or(2.5 * self.gap + 4.0 * self.jet_radius));
        let [(c0, d0), (c1, d1)] = jets(self);
        let text = format!(
            r#"name = "fluid-chain-link"
effects = ["gravity", "surface-tension", "rim-tension", "transitions", "reseeding"]
[domain]
min = [{nw}, {nb}, {nw}]
max = [{wide}, {top}, {wide}]
cell_size = {cell}
outflow = ["x-", "x+", "z-", "z+", "y-"]
[time]
dt = {dt}
duration = {duration}
[fluid]
surface_tension = {sigma}
gravity = [0.0, -9.81, 0.0]
[numerics]
sampling = {sampling}
skin_release = {release}
capillary_step = "substep"
[[emitter]]
kind = "jet"
center = [{x0}, {y0}, 0.0]
direction = [{dx0}, {dy0}, 0.0]
radius = {a}
speed = {u}
[[emitter]]
kind = "jet"
center = [{x1}, {y1}, 0.0]
direction = [{dx1}, {dy1}, 0.0]
radius = {a}
speed = {u}
"#,
            nw = -wide,
            nb = -bottom,
            cell = self.cell,
            dt = self.dt,
            duration = self.duration,
            sigma = self.sigma,
            sampling = self.sampling,
            x0 = c0.x,
            y0 = c0.y,
            dx0 = d0.x,
            dy0 = d0.y,
            x1 = c1.x,
            y1 = c1.y,
            dx1 = d1.x,
            dy1 = d1.y,
            a = self.jet_radius,
            u = self.speed,
            release = self.skin_release,
        );
        scene::parse(&text, "fluid-chain-link")
    }
}

/// One step.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// Particles in the sheet.
    pub sheet: usize,
    /// The angle (degrees) between the sheet's fitted normal and `x`; `None` with fewer than
    /// 100 sheet particles.
    pub tilt: Option<f64>,
    /// The sheet's extent along `z` over its extent along `x` (the fitted plane's two widths:
    /// above 1 for a sheet normal to the jets' plane).
    pub aspect: Option<f64>,
}

/// What the run measured.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The parameters.
    pub params: Params,
    /// The tilt at the end (degrees).
    pub tilt: Option<f64>,
    /// The largest tilt over the last half of the run (degrees).
    pub largest_tilt: Option<f64>,
    /// The aspect at the end.
    pub aspect: Option<f64>,
    /// The chain's links over the last fifth of the run, top down.
    pub links: Vec<Link>,
    /// The angle between the first two links' orientations (degrees, 0–90); `None` with
    /// fewer than two links.
    pub turn: Option<f64>,
    /// The slices the links were found in, top down.
    pub slices: Vec<Slice>,
    /// Particles at the end per codim (volume, sheet, rim, droplet).
    pub particles: [usize; 4],
    /// Mean wall seconds per step.
    pub seconds_per_step: f64,
    /// Every step.
    pub samples: Vec<Sample>,
}

/// The least aspect of a slice that is part of a link (a node's slices are rounder).
pub const LINK_ASPECT: f64 = 1.2;

/// One horizontal slice of the liquid.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Slice {
    /// Height of its middle (m).
    pub y: f64,
    /// Particles in it, summed over the steps measured.
    pub particles: usize,
    /// Its second moment in `x–z` about its centre, `[xx, zz, xz]` (m²), summed over the
    /// steps measured.
    pub moment: [f64; 3],
}

impl Slice {
    /// The major axis' angle from `x` (degrees, in [0, 180)) and the aspect `√(λ₁/λ₂)`.
    pub fn axis(&self) -> (f64, f64) {
        axis_of(self.moment)
    }
}

fn axis_of([xx, zz, xz]: [f64; 3]) -> (f64, f64) {
    let phi = 0.5 * (2.0 * xz).atan2(xx - zz).to_degrees();
    let half = 0.5 * (xx + zz);
    let r = (0.25 * (xx - zz).powi(2) + xz * xz).sqrt();
    let aspect = ((half + r) / (half - r).max(f64::MIN_POSITIVE)).sqrt();
    (phi.rem_euclid(180.0), aspect)
}

/// The angle between two axes (degrees, 0–90).
fn between(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(180.0);
    d.min(180.0 - d)
}

/// One link of the chain.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Link {
    /// Heights of its top and bottom slices' middles (m).
    pub top: f64,
    /// See `top`.
    pub bottom: f64,
    /// Its major axis' angle from `x` (degrees, in [0, 180)): 90 for a link spread along `z`.
    pub orientation: f64,
    /// Its most elongated slice's aspect.
    pub peak_aspect: f64,
}

/// The links in `slices` (top down; module docs).
pub fn links(slices: &[Slice]) -> Vec<Link> {
    let mut out = Vec::new();
    let mut run: Vec<&Slice> = Vec::new();
    let close = |run: &mut Vec<&Slice>, out: &mut Vec<Link>| {
        if let (Some(first), Some(last)) = (run.first(), run.last()) {
            let mut m = [0.0; 3];
            for s in run.iter() {
                for (a, b) in m.iter_mut().zip(s.moment) {
                    *a += b;
                }
            }
            out.push(Link {
                top: first.y,
                bottom: last.y,
                orientation: axis_of(m).0,
                peak_aspect: run.iter().map(|s| s.axis().1).fold(0.0, f64::max),
            });
        }
        run.clear();
    };
    for s in slices {
        let (phi, aspect) = s.axis();
        let fits =
            aspect >= LINK_ASPECT && run.first().is_none_or(|f| between(f.axis().0, phi) <= 30.0);
        if !fits {
            close(&mut run, &mut out);
        }
        if aspect >= LINK_ASPECT {
            run.push(s);
        }
    }
    close(&mut run, &mut out);
    out
}

/// The distance of `x` from the line through `c` along the unit `d`.
fn from_axis(x: &Vector3<f64>, c: &Vector3<f64>, d: &Vector3<f64>) -> f64 {
    let r = x - c;
    (r - d * r.dot(d)).norm()
}

fn sample(sim: &Simulation, params: &Params) -> Sample {
    let p = &sim.state.particles;
    let axes = jets(params);
    let far = 1.5 * params.jet_radius;
    let pts: Vec<Vector3<f64>> = (0..p.len())
        .filter(|&i| p.codim[i] != Codim::Droplet && p.x[i].y < -params.jet_radius)
        .filter(|&i| axes.iter().all(|(c, d)| from_axis(&p.x[i], c, d) > far))
        .map(|i| p.x[i])
        .collect();
    let (tilt, aspect) = if pts.len() >= 100 {
        let n = pts.len() as f64;
        let mean = pts.iter().sum::<Vector3<f64>>() / n;
        let cov = pts
            .iter()
            .map(|x| (x - mean) * (x - mean).transpose())
            .fold(Matrix3::zeros(), |a, b| a + b)
            / n;
        // The fitted plane's normal: the axis of least spread.
        let normal = frame_from_covariance(&cov).axis(2);
        let tilt = normal.x.abs().min(1.0).acos().to_degrees();
        let spread = |axis: Vector3<f64>| {
            (pts.iter()
                .map(|x| (x - mean).dot(&axis).powi(2))
                .sum::<f64>()
                / n)
                .sqrt()
        };
        (
            Some(tilt),
            Some(spread(Vector3::z()) / spread(Vector3::x()).max(f64::MIN_POSITIVE)),
        )
    } else {
        (None, None)
    };
    Sample {
        t: sim.time(),
        sheet: pts.len(),
        tilt,
        aspect,
    }
}

/// Add the slices of the liquid below `y = −a` to `slices` (from `y = −a` down, `3Δx` thick).
fn add_slices(sim: &Simulation, params: &Params, slices: &mut [Slice]) {
    let p = &sim.state.particles;
    let dy = 3.0 * params.cell;
    // Per slice: n, Σx, Σz, Σx², Σz², Σxz.
    let mut sums = vec![[0.0f64; 6]; slices.len()];
    for i in 0..p.len() {
        let x = p.x[i];
        if p.codim[i] == Codim::Droplet || x.y >= -params.jet_radius {
            continue;
        }
        let k = ((-params.jet_radius - x.y) / dy) as usize;
        if let Some(s) = sums.get_mut(k) {
            let terms = [1.0, x.x, x.z, x.x * x.x, x.z * x.z, x.x * x.z];
            for (a, b) in s.iter_mut().zip(terms) {
                *a += b;
            }
        }
    }
    for (s, [n, sx, sz, sxx, szz, sxz]) in slices.iter_mut().zip(sums) {
        if n > 0.0 {
            let (cx, cz) = (sx / n, sz / n);
            s.particles += n as usize;
            s.moment[0] += sxx - n * cx * cx;
            s.moment[1] += szz - n * cz * cz;
            s.moment[2] += sxz - n * cx * cz;
        }
    }
}

/// Run the two jets for the duration; `obs` sees every step.
///
/// # Errors
/// [`RunError`] for a scene the parameters make invalid or a failed step.
pub fn run(params: &Params, obs: &mut dyn FnMut(&StepStats, u64)) -> Result<Report, RunError> {
    let mut sim = Simulation::new(params.scene()?)?;
    let steps = sim.scene.total_steps();
    let clock = std::time::Instant::now();
    let mut samples = Vec::with_capacity(steps);
    let mut particles = [0; 4];
    // Slices from y = −a down to two cells above the open floor.
    let dy = 3.0 * params.cell;
    let floor = sim.scene.domain.min[1] + 2.0 * params.cell;
    let count = ((-params.jet_radius - floor) / dy).floor().max(0.0) as usize;
    let mut slices: Vec<Slice> = (0..count)
        .map(|k| Slice {
            y: -params.jet_radius - (k as f64 + 0.5) * dy,
            particles: 0,
            moment: [0.0; 3],
        })
        .collect();
    let from = steps - steps / 5;
    for step in 0..steps {
        let st = sim.step()?;
        obs(&st, steps as u64);
        particles = st.particles;
        samples.push(sample(&sim, params));
        if step >= from {
            add_slices(&sim, params, &mut slices);
        }
    }
    let found = links(&slices);
    let turn = (found.len() >= 2).then(|| between(found[0].orientation, found[1].orientation));
    let seconds_per_step = clock.elapsed().as_secs_f64() / steps.max(1) as f64;
    let last = samples.last().copied();
    let largest_tilt = samples[samples.len() / 2..]
        .iter()
        .filter_map(|s| s.tilt)
        .fold(None, |m: Option<f64>, t| Some(m.map_or(t, |m| m.max(t))));
    Ok(Report {
        params: *params,
        tilt: last.and_then(|s| s.tilt),
        largest_tilt,
        aspect: last.and_then(|s| s.aspect),
        links: found,
        turn,
        slices,
        particles,
        seconds_per_step,
        samples,
    })
}
