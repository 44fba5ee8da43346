//! Dripping water (paper Fig. 10, the dripping water scene): a jet of radius `a` leaves a pipe
//! downwards at `U₀`, falls, accelerates and thins, and breaks into drops by the
//! Rayleigh–Plateau instability, whose fastest wave on a column of radius `R` is
//! `λ ≈ 9.01 R` (`k R = 0.697`, Rayleigh 1878): a drop holds one wave of the jet, `πR²λ`.
//!
//! The scene: the `jet` emitter with its pipe a cell below the top of a narrow box, water,
//! gravity, effects `surface-tension`, `transitions`, `reseeding` (the paper's scene's), the
//! skin's release at `2h`, the floor and the four sides open. Measured after every step: the
//! liquid is cut into **pieces** (particles joined by links shorter than `h`); the **jet** is
//! the pieces that reach within `3Δx` of the nozzle, every other piece has left it.
//!
//! - The **breakup depth**: the jet's lowest point below the nozzle, its mean over the steps
//!   from the first drop's count on (steps in which the jet reaches the floor unbroken are
//!   left out and counted).
//! - The **local jet** at a depth: the jet's mean downward speed `U` there (mass-weighted,
//!   averaged over the steps in which the jet reaches that slice, slices `Δx` thick), and its
//!   radius from the flux, `R = √(Q/(πU))`, `Q = πa²U₀` (the jet carries the flux unchanged
//!   down its length); the radius of the jet's mean cross-section `⟨Σm/ρ⟩/Δx` in the slice is
//!   reported beside it.
//! - The **drops**: every free piece of at least [`DROP_CELLS`] cells `Δx³` whose centre
//!   crosses a plane [`COUNT_CELLS`] cells above the floor in a step (its centre one step
//!   earlier taken as its centre less its mean velocity times `Δt`, so no piece needs a name
//!   across steps), with its volume `V = Σ m/ρ`; the smaller pieces that cross (satellites,
//!   spray) are summed apart. The first drop is the jet's starting head (the liquid gathered
//!   while the jet first fell, not one wave).
//! - The **spacing** of a drop: the length of local jet at the breakup depth that its volume
//!   filled, `λ = V/(πR²)`, against `9.01 R`, averaged over the drops after the first (up to
//!   [`FIRST_DROPS`] of them). Drops that meet on the way down are counted as one.
//! - The **pinch-offs**, measured where they happen, before drops can merge on their way
//!   down: a step in which the jet's tip rises by at least [`PINCH_CELLS`] cells is a
//!   pinch-off; the largest free piece between the new tip and the old one is its drop, the
//!   others its satellites. Its spacing is `λ = V/(πR²)` with `R` the local jet's at the new
//!   tip (where the neck broke). **The check**: the mean `λ/R` of the pinch-offs after the
//!   first (the starting head), up to [`FIRST_DROPS`] of them, against `9.01`.
//! - The **varicose wave** on the jet, measured apart from the drops: the jet's volume per
//!   slice over the [`WAVE_CELLS`] slices above its tip, in each step from the first drop on;
//!   the autocorrelation of its deviation from its mean, summed over the steps; the wave's
//!   length is the lag of that autocorrelation's peak past its first zero ([`peak_lag`]),
//!   against `9.01 R` at the windows' mean middle depth. It needs no piece to be cut off, so a
//!   drop's volume split with a satellite does not shift it.

use crate::neighbors::CellGrid;
use crate::particles::Particles;
use crate::scene;
use crate::sim::{RunError, Simulation, StepStats};
use nalgebra::Vector3;
use serde::Serialize;

/// Rayleigh's fastest wave on a liquid column, `λ/R` (`k R = 0.697`).
pub const RAYLEIGH_SPACING: f64 = 9.01;

/// Parameters; defaults: water at σ = 0.03 N/m (the paper scene's) from a pipe of radius 4 mm at
/// 0.07 m/s (the scene's 8 mm halved: Bond number `ρga²/σ` = 5.2, Weber number `ρU₀²a/σ` =
/// 0.65), 0.1 m of fall, Δx = 1 mm at the paper's sampling 3, Δt = 2.5 ms (the paper's 5 ms in
/// the two capillary substeps it takes), 0.8 s.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Params {
    /// Nozzle radius `a` (m).
    pub jet_radius: f64,
    /// Exit speed `U₀` (m/s).
    pub speed: f64,
    /// The nozzle's height above the open floor (m).
    pub fall: f64,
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
    /// Gravity's magnitude `g` (m/s²), along `−y`.
    pub gravity: f64,
    /// `numerics.max_film_courant`: the free film's capillary limit (`inf`: unchecked).
    pub max_film_courant: f64,
    /// `numerics.skin_release`: the reach, in units of `h`, beyond which a skin with no
    /// volume particle becomes free film ([`super::JET_SKIN_RELEASE`] by default).
    pub skin_release: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            jet_radius: 0.004,
            speed: 0.07,
            fall: 0.1,
            sigma: 0.03,
            cell: 1e-3,
            sampling: 3,
            dt: 2.5e-3,
            duration: 0.8,
            gravity: 9.81,
            max_film_courant: 1.0,
            skin_release: super::JET_SKIN_RELEASE,
        }
    }
}

/// Water's density (kg/m³), the scene's.
const RHO: f64 = 1000.0;

impl Params {
    /// The jet's flow rate `Q = πa²U₀` (m³/s).
    pub fn flow_rate(&self) -> f64 {
        std::f64::consts::PI * self.jet_radius.powi(2) * self.speed
    }

    /// The local jet's radius where it falls at `speed` (m/s): `√(Q/(πU))` (m).
    pub fn flux_radius(&self, speed: f64) -> f64 {
        (self.flow_rate() / (std::f64::consts::PI * speed)).sqrt()
    }

    /// The free-fall jet's radius at `depth` below the nozzle (m):
    /// `a (1 + 2g·depth/U₀²)^{−1/4}` (the flux and Bernoulli, no tension).
    pub fn free_fall_radius(&self, depth: f64) -> f64 {
        self.jet_radius
            * (1.0 + 2.0 * self.gravity * depth.max(0.0) / self.speed.powi(2)).powf(-0.25)
    }

    /// What is wrong with the parameters, as a sentence naming the flag and what to do;
    /// `None` when the run can measure something: every length, speed and time finite and
    /// positive (σ and `g` may be 0), the nozzle at least a cell wide and the fall at least
    /// [`MIN_FALL_CELLS`] cells (the counting plane sits [`COUNT_CELLS`] above the floor).
    pub fn invalid(&self) -> Option<String> {
        super::not_positive(&[
            ("--jet-radius", self.jet_radius),
            ("--speed", self.speed),
            ("--fall", self.fall),
            ("--cell", self.cell),
            ("--dt", self.dt),
            ("--duration", self.duration),
        ])
        .or_else(|| {
            [("--sigma", self.sigma), ("--gravity", self.gravity)]
                .iter()
                .find(|(_, v)| !(v.is_finite() && *v >= 0.0))
                .map(|(flag, v)| format!("{flag} is {v}; it must be a finite number ≥ 0"))
        })
        .or_else(|| {
            super::under_cells(
                "--jet-radius",
                self.jet_radius,
                self.cell,
                1.0,
                "the jet would not be seeded",
            )
        })
        .or_else(|| {
            super::under_cells(
                "--fall",
                self.fall,
                self.cell,
                MIN_FALL_CELLS,
                "no room for the jet to break above the counting plane",
            )
        })
    }

    /// The box's half-width: the nozzle and its pipe's wall with four cells to spare.
    fn half_width(&self) -> f64 {
        ((self.jet_radius + 4.0 * self.cell) / self.cell).ceil() * self.cell
    }

    /// The nozzle's height (m): the floor is at `y = 0`.
    fn nozzle_y(&self) -> f64 {
        (self.fall / self.cell).round() * self.cell
    }

    /// The scene (module docs).
    ///
    /// # Errors
    /// [`scene::SceneError`] for parameters the scene refuses.
    pub fn scene(&self) -> Result<scene::Scene, scene::SceneError> {
        let w = self.half_width();
        let y0 = self.nozzle_y();
        let text = format!(
            r#"name = "dripping-jet"
effects = ["gravity", "surface-tension", "transitions", "reseeding"]
[domain]
min = [{nw}, 0.0, {nw}]
max = [{w}, {top}, {w}]
cell_size = {cell}
outflow = ["x-", "x+", "z-", "z+", "y-"]
[time]
dt = {dt}
duration = {duration}
[fluid]
surface_tension = {sigma}
gravity = [0.0, {g}, 0.0]
[numerics]
sampling = {sampling}
skin_release = {release}
capillary_step = "substep"
max_film_courant = {courant}
[[emitter]]
kind = "jet"
center = [0.0, {y0}, 0.0]
direction = [0.0, -1.0, 0.0]
radius = {a}
speed = {u}
"#,
            nw = -w,
            top = y0 + self.cell,
            cell = self.cell,
            dt = self.dt,
            duration = self.duration,
            sigma = self.sigma,
            g = -self.gravity,
            sampling = self.sampling,
            a = self.jet_radius,
            u = self.speed,
            release = self.skin_release,
            courant = if self.max_film_courant.is_finite() {
                self.max_film_courant.to_string()
            } else {
                "inf".into()
            },
        );
        scene::parse(&text, "dripping-jet")
    }
}

/// One drop that crossed the counting plane.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Drop {
    /// Time (s).
    pub t: f64,
    /// Its volume `Σ m/ρ` (m³).
    pub volume: f64,
    /// Its downward speed (m/s).
    pub speed: f64,
}

/// One pinch-off: the piece that left the jet's tip in a step.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Pinch {
    /// Time (s).
    pub t: f64,
    /// The depth of the jet's new tip below the nozzle, where the neck broke (m).
    pub depth: f64,
    /// The largest piece's volume `Σ m/ρ` (m³).
    pub volume: f64,
    /// The volume of the other pieces that left the tip in the same step (satellites, m³).
    pub satellites: f64,
}

/// One slice of the jet's time-mean profile.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Slice {
    /// Depth of its middle below the nozzle (m).
    pub depth: f64,
    /// Steps in which the jet reached it.
    pub steps: usize,
    /// The jet's mean downward speed in it (m/s); 0 where the jet never reached.
    pub speed: f64,
    /// The radius of the jet's mean cross-section in it (m).
    pub area_radius: f64,
    #[serde(skip)]
    mass: f64,
    #[serde(skip)]
    momentum: f64,
}

/// The local jet at the breakup depth.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Breakup {
    /// The jet's mean lowest point below the nozzle (m).
    pub depth: f64,
    /// The standard deviation of that lowest point over the steps (m).
    pub spread: f64,
    /// The local jet's mean downward speed there (m/s).
    pub speed: f64,
    /// The local jet's radius from the flux, `√(Q/(πU))` (m).
    pub radius: f64,
    /// The radius of the jet's mean cross-section there (m).
    pub area_radius: f64,
    /// The free-fall jet's radius there ([`Params::free_fall_radius`], m).
    pub free_fall_radius: f64,
}

/// What the run measured.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The parameters.
    pub params: Params,
    /// Every drop counted, in order.
    pub drops: Vec<Drop>,
    /// Each drop's spacing `λ = V/(πR²)` at the breakup (m).
    pub spacings: Vec<f64>,
    /// The local jet where it breaks; `None` before a drop is counted.
    pub breakup: Option<Breakup>,
    /// The mean `λ/R` of the drops after the first (up to [`FIRST_DROPS`] of them); `None` with
    /// fewer than two drops.
    pub ratio: Option<f64>,
    /// Its error against Rayleigh's 9.01.
    pub error: Option<f64>,
    /// Every pinch-off at the jet's tip, in order.
    pub pinches: Vec<Pinch>,
    /// Each pinch-off's `λ/R = V/(πR³)` at its depth.
    pub pinch_ratio: Vec<Option<f64>>,
    /// Their mean over the pinch-offs after the first (up to [`FIRST_DROPS`]); the check.
    pub pinch_mean: Option<f64>,
    /// Its error against Rayleigh's 9.01.
    pub pinch_error: Option<f64>,
    /// The varicose wave on the jet above its tip; `None` if none was measured.
    pub wave: Option<Wave>,
    /// Its `λ/R` error against Rayleigh's 9.01.
    pub wave_error: Option<f64>,
    /// The volume of the smaller pieces that crossed the plane (m³).
    pub small_volume: f64,
    /// How many smaller pieces crossed it.
    pub small_pieces: usize,
    /// The jet's time-mean profile, nozzle down.
    pub profile: Vec<Slice>,
    /// Steps in which the jet reached the floor unbroken.
    pub floor_steps: usize,
    /// Particles at the end per codim (volume, sheet, rim, droplet).
    pub particles: [usize; 4],
    /// Mean wall seconds per step.
    pub seconds_per_step: f64,
}

/// The least volume of a drop, in cells `Δx³` (a sphere of radius 1.34 Δx).
pub const DROP_CELLS: f64 = 10.0;

/// The counting plane's height above the floor, in cells (the open floor removes what comes
/// within one cell of it).
pub const COUNT_CELLS: f64 = 5.0;

/// The least fall, in cells.
pub const MIN_FALL_CELLS: f64 = 20.0;

/// How many drops after the first the check averages.
pub const FIRST_DROPS: usize = 6;

/// A free piece: its volume (m³), centre (m) and mean velocity (m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Piece {
    /// `Σ m/ρ` (m³).
    pub volume: f64,
    /// Its centre of mass (m).
    pub centre: Vector3<f64>,
    /// Its mean velocity (m/s).
    pub velocity: Vector3<f64>,
}

/// What one step's pieces say.
#[derive(Debug, Clone, PartialEq)]
pub struct Pieces {
    /// The jet's lowest point (m); `None` when no liquid is near the nozzle.
    pub tip: Option<f64>,
    /// The pieces that have left the jet.
    pub free: Vec<Piece>,
    /// The jet's volume in each slice of the profile (m³).
    pub section: Vec<f64>,
}

/// Cut the liquid (the particles that are not fixed) into pieces joined by links shorter than
/// `Δx` (module docs); adds the jet's particles to `profile` (slices `Δx` thick from the
/// nozzle down).
pub fn pieces(parts: &Particles, p: &Params, profile: &mut [Slice]) -> Pieces {
    let live: Vec<usize> = (0..parts.len()).filter(|&i| !parts.fixed[i]).collect();
    let pts: Vec<Vector3<f64>> = live.iter().map(|&i| parts.x[i]).collect();
    let y0 = p.nozzle_y();
    let near = y0 - 3.0 * p.cell;
    let mut tip: Option<f64> = None;
    let mut free = Vec::new();
    let mut section = vec![0.0; profile.len()];
    for piece in CellGrid::new(&pts, p.cell).pieces(&pts, p.cell) {
        if piece.iter().any(|&k| pts[k].y > near) {
            for &k in &piece {
                let i = live[k];
                let (x, m) = (parts.x[i], parts.m[i]);
                tip = Some(tip.map_or(x.y, |t| t.min(x.y)));
                let slice = ((y0 - x.y) / p.cell).floor();
                if slice >= 0.0 {
                    if let Some(s) = profile.get_mut(slice as usize) {
                        s.mass += m;
                        s.momentum += -m * parts.u[i].y;
                        section[slice as usize] += m / RHO;
                    }
                }
            }
        } else {
            let (mut m, mut mx, mut mu) = (0.0, Vector3::zeros(), Vector3::zeros());
            for &k in &piece {
                let i = live[k];
                m += parts.m[i];
                mx += parts.m[i] * parts.x[i];
                mu += parts.m[i] * parts.u[i];
            }
            if m > 0.0 {
                free.push(Piece {
                    volume: m / RHO,
                    centre: mx / m,
                    velocity: mu / m,
                });
            }
        }
    }
    for (s, v) in profile.iter_mut().zip(&section) {
        s.steps += usize::from(*v > 0.0);
    }
    Pieces { tip, free, section }
}

/// Follows the jet step by step (module docs): its pinch-offs, the drops that cross the plane
/// above the floor, its tip, and the varicose wave above the tip.
#[derive(Debug, Clone)]
pub struct Census {
    nozzle: f64,
    plane: f64,
    least: f64,
    floor: f64,
    cell: f64,
    /// The drops counted.
    pub drops: Vec<Drop>,
    /// The smaller pieces' volume (m³) and number.
    pub small: (f64, usize),
    /// The tip's depth below the nozzle in each step from the first drop on, the jet off the
    /// floor (m).
    pub tips: Vec<f64>,
    /// Steps in which the jet reached the floor.
    pub floor_steps: usize,
    /// The autocorrelation of the jet's section over the [`WAVE_CELLS`] slices above its tip,
    /// at lags of 0 to [`WAVE_CELLS`]/2 slices, summed over the steps measured.
    pub correlation: Vec<f64>,
    /// The steps measured, and the sum of their windows' middle depths (m).
    pub wave_steps: (usize, f64),
    /// Every pinch-off, in order.
    pub pinches: Vec<Pinch>,
    /// The jet's tip in the step before (m).
    last_tip: Option<f64>,
}

/// How far the jet's tip must rise in a step (cells) for a pinch-off.
pub const PINCH_CELLS: f64 = 2.0;

/// The jet's length above its tip in which the varicose wave is measured, in cells.
pub const WAVE_CELLS: usize = 32;

impl Census {
    /// A census for the scene of `p`.
    pub fn new(p: &Params) -> Self {
        Self {
            nozzle: p.nozzle_y(),
            plane: COUNT_CELLS * p.cell,
            least: DROP_CELLS * p.cell.powi(3),
            floor: 2.0 * p.cell,
            drops: Vec::new(),
            small: (0.0, 0),
            tips: Vec::new(),
            floor_steps: 0,
            correlation: vec![0.0; WAVE_CELLS / 2 + 1],
            wave_steps: (0, 0.0),
            pinches: Vec::new(),
            last_tip: None,
            cell: p.cell,
        }
    }

    /// Add the autocorrelation of the section's [`WAVE_CELLS`] slices above the slice of the
    /// tip at `depth` (m below the nozzle), about their least-squares line (the jet thins
    /// down its length; that trend alone would make the autocorrelation fall through zero to a
    /// trough a third of the window along, a wave that is not there).
    fn add_wave(&mut self, section: &[f64], depth: f64) {
        let end = ((depth / self.cell).floor() as usize).min(section.len());
        let Some(start) = end.checked_sub(WAVE_CELLS) else {
            return;
        };
        let w = &section[start..end];
        let n = w.len() as f64;
        let mean = w.iter().sum::<f64>() / n;
        let mid = 0.5 * (n - 1.0);
        let slope = w
            .iter()
            .enumerate()
            .map(|(k, v)| (k as f64 - mid) * (v - mean))
            .sum::<f64>()
            / w.iter()
                .enumerate()
                .map(|(k, _)| (k as f64 - mid).powi(2))
                .sum::<f64>();
        let a: Vec<f64> = w
            .iter()
            .enumerate()
            .map(|(k, v)| v - mean - slope * (k as f64 - mid))
            .collect();
        let c0: f64 = a.iter().map(|v| v * v).sum();
        // Nothing about the line but round-off: no wave to correlate.
        if !(c0 > 1e-20 * w.iter().map(|v| v * v).sum::<f64>()) {
            return;
        }
        for (j, c) in self.correlation.iter_mut().enumerate() {
            // Each lag's mean product over the pairs it has (unbiased: no taper toward long lags).
            let pairs = (a.len() - j) as f64;
            *c += a.iter().zip(&a[j..]).map(|(x, y)| x * y).sum::<f64>()
                / pairs
                / (c0 / a.len() as f64);
        }
        self.wave_steps.0 += 1;
        self.wave_steps.1 += (start + end) as f64 * 0.5 * self.cell;
    }

    /// A pinch-off in the step from the tip `old` (m) to `now`'s: the tip rose by at least
    /// [`PINCH_CELLS`] cells, off the floor, and free pieces lie between the new tip and the
    /// old one (less the distance a piece fell in the step and `3Δx`): the largest of them is
    /// the drop, the others its satellites.
    fn pinch(&mut self, t: f64, dt: f64, old: f64, now: &Pieces) {
        let Some(new) = now.tip else {
            return;
        };
        if old < self.floor || new < old + PINCH_CELLS * self.cell {
            return;
        }
        let left: Vec<&Piece> = now
            .free
            .iter()
            .filter(|q| {
                q.centre.y < new && q.centre.y > old - q.velocity.y.abs() * dt - 3.0 * self.cell
            })
            .collect();
        let Some(k) = (0..left.len()).max_by(|&a, &b| left[a].volume.total_cmp(&left[b].volume))
        else {
            return;
        };
        self.pinches.push(Pinch {
            t,
            depth: self.nozzle - new,
            volume: left[k].volume,
            satellites: (0..left.len())
                .filter(|&j| j != k)
                .map(|j| left[j].volume)
                .sum(),
        });
    }

    /// One step of `dt` (s) ending at `t` (s), and its pieces.
    pub fn observe(&mut self, t: f64, dt: f64, now: &Pieces) {
        if let Some(old) = self.last_tip {
            self.pinch(t, dt, old, now);
        }
        self.last_tip = now.tip;
        for q in &now.free {
            let (y, vy) = (q.centre.y, q.velocity.y);
            if !(y < self.plane && y - vy * dt >= self.plane) {
                continue;
            }
            if q.volume >= self.least {
                self.drops.push(Drop {
                    t,
                    volume: q.volume,
                    speed: -vy,
                });
            } else {
                self.small.0 += q.volume;
                self.small.1 += 1;
            }
        }
        match now.tip {
            Some(tip) if tip < self.floor => self.floor_steps += 1,
            Some(tip) if !self.drops.is_empty() => {
                self.tips.push(self.nozzle - tip);
                self.add_wave(&now.section, self.nozzle - tip);
            }
            _ => {}
        }
    }
}

/// The varicose wave on the jet above its tip.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Wave {
    /// Its wavelength: the lag of the mean autocorrelation's largest value past its first
    /// zero, refined by a parabola through it and its neighbours (m).
    pub wavelength: f64,
    /// The mean depth of the windows' middles (m below the nozzle).
    pub depth: f64,
    /// The local jet's radius there, `√(Q/(πU))` (m).
    pub radius: f64,
    /// Steps measured.
    pub steps: usize,
    /// The mean autocorrelation at lags of 0 to [`WAVE_CELLS`]/2 slices.
    pub correlation: [f64; WAVE_CELLS / 2 + 1],
}

impl Wave {
    /// `λ/R`, against Rayleigh's 9.01.
    pub fn ratio(&self) -> f64 {
        self.wavelength / self.radius
    }
}

/// The lag (in slices) of the largest local maximum of the autocorrelation `c` past its first
/// zero, refined by a parabola through it and its neighbours; `None` if `c` never falls below
/// zero or has no positive interior maximum after it (no wave: noise, or a trend).
pub fn peak_lag(c: &[f64]) -> Option<f64> {
    let zero = c.iter().position(|&v| v < 0.0)?;
    let j = (zero.max(1)..c.len().saturating_sub(1))
        .filter(|&j| c[j] > 0.0 && c[j] >= c[j - 1] && c[j] >= c[j + 1])
        .max_by(|&a, &b| c[a].total_cmp(&c[b]))?;
    let (l, m, r) = (c[j - 1], c[j], c[j + 1]);
    let curve = l - 2.0 * m + r;
    let shift = if curve < 0.0 {
        0.5 * (l - r) / curve
    } else {
        0.0
    };
    Some(j as f64 + shift.clamp(-0.5, 0.5))
}

/// The wave the census measured, against the finished `profile`.
pub fn wave(p: &Params, profile: &[Slice], census: &Census) -> Option<Wave> {
    let (steps, depths) = census.wave_steps;
    if steps == 0 {
        return None;
    }
    let lag = peak_lag(&census.correlation)?;
    let depth = depths / steps as f64;
    let s = reached(p, profile, depth)?;
    Some(Wave {
        wavelength: lag * p.cell,
        depth,
        radius: p.flux_radius(s.speed),
        steps,
        correlation: std::array::from_fn(|j| census.correlation[j] / steps as f64),
    })
}

/// The profile's slices, `Δx` thick from the nozzle to the floor, empty.
pub fn empty_profile(p: &Params) -> Vec<Slice> {
    let slices = (p.nozzle_y() / p.cell).floor() as usize;
    (0..slices)
        .map(|k| Slice {
            depth: (k as f64 + 0.5) * p.cell,
            ..Slice::default()
        })
        .collect()
}

/// The profile's means from what [`pieces`] added.
pub fn finish_profile(p: &Params, profile: &mut [Slice]) {
    for s in profile {
        if s.mass > 0.0 {
            s.speed = s.momentum / s.mass;
            let area = s.mass / (RHO * p.cell * s.steps.max(1) as f64);
            s.area_radius = (area / std::f64::consts::PI).sqrt();
        }
    }
}

/// The local jet's radius `√(Q/(πU))` at `depth` (m below the nozzle) of the finished
/// `profile` (m); `None` where the jet never reached.
pub fn local_radius(p: &Params, profile: &[Slice], depth: f64) -> Option<f64> {
    reached(p, profile, depth).map(|s| p.flux_radius(s.speed))
}

/// The finished `profile`'s slice at `depth` (m below the nozzle), if the jet reached it.
fn reached<'a>(p: &Params, profile: &'a [Slice], depth: f64) -> Option<&'a Slice> {
    profile
        .get((depth.max(0.0) / p.cell).floor() as usize)
        .filter(|s| s.speed > 0.0)
}

/// Each pinch-off's `λ/R`: its drop's volume as a length of the local jet at its depth,
/// `V/(πR³)`; `None` where the jet's speed there is unknown.
pub fn pinch_ratios(p: &Params, profile: &[Slice], pinches: &[Pinch]) -> Vec<Option<f64>> {
    pinches
        .iter()
        .map(|q| {
            local_radius(p, profile, q.depth).map(|r| q.volume / (std::f64::consts::PI * r.powi(3)))
        })
        .collect()
}

/// The local jet at the mean of `tips` (m below the nozzle) from the finished `profile`;
/// `None` without tips or where the jet never reached.
pub fn breakup(p: &Params, profile: &[Slice], tips: &[f64]) -> Option<Breakup> {
    if tips.is_empty() {
        return None;
    }
    let n = tips.len() as f64;
    let depth = tips.iter().sum::<f64>() / n;
    let spread = (tips.iter().map(|d| (d - depth).powi(2)).sum::<f64>() / n).sqrt();
    let s = reached(p, profile, depth)?;
    Some(Breakup {
        depth,
        spread,
        speed: s.speed,
        radius: p.flux_radius(s.speed),
        area_radius: s.area_radius,
        free_fall_radius: p.free_fall_radius(depth),
    })
}

/// Run the jet for the duration; `obs` sees every step.
///
/// # Errors
/// [`RunError`] for a scene the parameters make invalid or a failed step.
pub fn run(params: &Params, obs: &mut dyn FnMut(&StepStats, u64)) -> Result<Report, RunError> {
    let mut sim = Simulation::new(params.scene()?)?;
    let steps = sim.scene.total_steps();
    let clock = std::time::Instant::now();
    let mut profile = empty_profile(params);
    let mut census = Census::new(params);
    let mut particles = [0; 4];
    for _ in 0..steps {
        let before = sim.time();
        let st = sim.step()?;
        obs(&st, steps as u64);
        particles = st.particles;
        let now = pieces(&sim.state.particles, params, &mut profile);
        census.observe(sim.time(), sim.time() - before, &now);
    }
    finish_profile(params, &mut profile);
    let at = breakup(params, &profile, &census.tips);
    let waved = wave(params, &profile, &census);
    let spacings: Vec<f64> = at
        .map(|b| {
            census
                .drops
                .iter()
                .map(|d| d.volume / (std::f64::consts::PI * b.radius * b.radius))
                .collect()
        })
        .unwrap_or_default();
    let next: Vec<f64> = match at {
        Some(b) => spacings
            .iter()
            .skip(1)
            .take(FIRST_DROPS)
            .map(|l| l / b.radius)
            .collect(),
        None => Vec::new(),
    };
    let ratio = (!next.is_empty()).then(|| next.iter().sum::<f64>() / next.len() as f64);
    let pinch_ratio = pinch_ratios(params, &profile, &census.pinches);
    let first: Vec<f64> = pinch_ratio
        .iter()
        .skip(1)
        .take(FIRST_DROPS)
        .flatten()
        .copied()
        .collect();
    let pinch_mean = (!first.is_empty()).then(|| first.iter().sum::<f64>() / first.len() as f64);
    Ok(Report {
        params: *params,
        drops: census.drops,
        spacings,
        breakup: at,
        ratio,
        error: ratio.map(|r| r / RAYLEIGH_SPACING - 1.0),
        pinches: census.pinches,
        pinch_ratio,
        pinch_mean,
        pinch_error: pinch_mean.map(|r| r / RAYLEIGH_SPACING - 1.0),
        wave: waved,
        wave_error: waved.map(|w| w.ratio() / RAYLEIGH_SPACING - 1.0),
        small_volume: census.small.0,
        small_pieces: census.small.1,
        profile,
        floor_steps: census.floor_steps,
        particles,
        seconds_per_step: clock.elapsed().as_secs_f64() / steps.max(1) as f64,
    })
}
