//! Droplet validations of surface tension with the monolithic coupling (paper §6–7):
//!
//! - **Young–Laplace**: a droplet of radius `R` at rest in zero gravity; the pressure inside
//!   is `Δp = 2σ/R` (Pa). We report the mean pressure over the fluid cells within `R/2` of the
//!   centre, its relative error, and the largest spurious speed (m/s) over the run.
//! - **Rayleigh oscillation**: the same droplet with a small `l = 2` perturbation (the
//!   sphere's samples stretched into an ellipsoid of semi-axes `R(1 + ε)` along x and
//!   `R(1 − ε/2)` across, volume-preserving to first order; [`DropletParams::simulation`]) oscillates with period `T = 2π / √(l(l−1)(l+2) σ/(ρR³)) = 2π/√(8σ/(ρR³))`
//!   (Rayleigh 1879; 0.587 s for `R = 0.0128 m`, `σ = 0.03 N/m`, `ρ = 1000 kg/m³`). The
//!   deformation signal is `d(t) = ⟨x²⟩ − (⟨y²⟩ + ⟨z²⟩)/2` over all particles about their
//!   centre of mass; the period is the mean spacing of its up-crossings of its mean, times
//!   one (an `l = 2` mode's second moment oscillates at the mode's own frequency), and the
//!   amplitude lost per period comes from successive maxima.
//!
//! Both build a scene file (so they exercise exactly what `codim run` runs) with a cubic
//! domain of edge `4R` (the droplet two radii from each wall).

use crate::scene::{self, CouplingKind, Scene, SceneError, Transfer};
use crate::sim::{RunError, Simulation, StepStats};
use crate::step::Energy;
use nalgebra::Vector3;
use serde::Serialize;

/// Called after every step of a validation run with that step's statistics and the number of
/// steps the run takes (for a progress bar or a `stats.jsonl`).
pub type Observer<'a> = &'a mut dyn FnMut(&StepStats, u64);

/// Parameters of a droplet validation.
#[derive(Debug, Clone, Serialize)]
pub struct DropletParams {
    /// Droplet radius `R` (m). Default 0.0128 (the paper's droplet).
    pub radius: f64,
    /// σ (N/m). Default 0.03.
    pub sigma: f64,
    /// Cells across the domain (edge `4R`). Default 32 (`R` = 8 cells).
    pub resolution: usize,
    /// Particles per cell edge (2, 3, 4). Default 3.
    pub sampling: usize,
    /// Δt (s). Default 0.003 (the droplet-on-plane scene's).
    pub dt: f64,
    /// Simulated time (s). Default 1.8 (three exact periods of the default droplet: over 1.5
    /// periods the fitted period was up to 3.5 points off the three-period fit).
    pub duration: f64,
    /// `l = 2` perturbation ε (0 = a sphere). Default 0.05.
    pub epsilon: f64,
    /// Relative tolerance of the coupled solve. Default 1e-9.
    pub tolerance: f64,
    /// Transfer. Default FLIP.
    pub transfer: Transfer,
    /// Volume-correction stiffness κ (0 = off). Default 1.
    pub volume_correction: f64,
    /// Free surface at the skin (ghost fluid, default) or at the first air cell (`false`).
    pub ghost_fluid: bool,
    /// PIC share of the skin's velocity update with FLIP (`numerics.skin_pic_ratio`).
    /// Default 1.
    pub skin_pic_ratio: f64,
    /// The coupling (`numerics.coupling`). Default monolithic.
    pub coupling: CouplingKind,
    /// Share of a skin particle's mass in the coupled rows (`numerics.skin_inertia`).
    /// Default: the scene format's.
    pub skin_inertia: f64,
    /// Damping δ of the semi-implicit tension (`numerics.tension_damping`). Default: the
    /// scene format's.
    pub tension_damping: f64,
    /// Dynamic viscosity μ (Pa·s); 0 (the default) leaves the `viscosity` effect off.
    pub viscosity: f64,
    /// `numerics.max_capillary_ratio` (∞ turns the check off). Default: the scene format's.
    pub max_capillary_ratio: f64,
    /// `numerics.capillary_step`: refuse a `Δt` above the check, or take it in substeps.
    /// Default: the scene format's (refuse).
    pub capillary_step: crate::scene::CapillaryStep,
    /// Enable the `transitions` effect (codim changes, paper §8). Default: on.
    pub transitions: bool,
    /// Enable the `reseeding` effect (paper §9). Default: off.
    pub reseeding: bool,
    /// The grid's viscous term (`numerics.grid_viscosity`). Default: the scene format's.
    pub grid_viscosity: crate::grid::viscosity::ViscosityForm,
    /// `numerics.skin_shift` (immersed coupling). Default: the scene format's.
    pub skin_shift: f64,
    /// `numerics.skin_hold` (immersed coupling). Default: the scene format's.
    pub skin_hold: f64,
    /// `numerics.skin_merge` (share of `h`). Default: the scene format's.
    pub skin_merge: f64,
    /// `numerics.skin_cover` (share of `h`). Default: the scene format's.
    pub skin_cover: f64,
}

impl Default for DropletParams {
    fn default() -> Self {
        let numerics = crate::scene::format::Numerics::default();
        Self {
            radius: 0.0128,
            sigma: 0.03,
            resolution: 32,
            sampling: 3,
            dt: 0.003,
            duration: 1.8,
            epsilon: 0.05,
            tolerance: 1e-9,
            transfer: Transfer::Flip,
            volume_correction: 1.0,
            ghost_fluid: true,
            skin_pic_ratio: 1.0,
            coupling: CouplingKind::Monolithic,
            skin_inertia: numerics.skin_inertia,
            tension_damping: numerics.tension_damping,
            viscosity: 0.0,
            max_capillary_ratio: numerics.max_capillary_ratio,
            capillary_step: numerics.capillary_step,
            transitions: true,
            reseeding: false,
            grid_viscosity: numerics.grid_viscosity,
            skin_shift: numerics.skin_shift,
            skin_hold: numerics.skin_hold,
            skin_merge: numerics.skin_merge,
            skin_cover: numerics.skin_cover,
        }
    }
}

impl DropletParams {
    /// The scene these parameters describe.
    ///
    /// # Errors
    /// [`SceneError`] when a parameter is out of the scene format's range.
    pub fn scene(&self) -> Result<Scene, SceneError> {
        let r = self.radius;
        let l = 4.0 * r;
        let c = 2.0 * r;
        let mut effects = vec!["\"surface-tension\""];
        if self.transitions {
            effects.push("\"transitions\"");
        }
        if self.reseeding {
            effects.push("\"reseeding\"");
        }
        let viscosity = if self.viscosity > 0.0 {
            effects.push("\"viscosity\"");
            format!("viscosity = {}\n", self.viscosity)
        } else {
            String::new()
        };
        let effects = effects.join(", ");
        let text = format!(
            r#"name = "droplet-validation"
effects = [{effects}]
[domain]
min = [0.0, 0.0, 0.0]
max = [{l}, {l}, {l}]
resolution = {res}
[time]
dt = {dt}
duration = {dur}
frame_rate = {fr}
[fluid]
surface_tension = {sigma}
{viscosity}[numerics]
sampling = {smp}
tolerance = {tol}
transfer = "{tr}"
volume_correction = {vc}
free_surface = "{fs}"
skin_pic_ratio = {spr}
skin_inertia = {si}
tension_damping = {td}
coupling = "{cp}"
max_capillary_ratio = {mcr}
capillary_step = "{cs}"
grid_viscosity = "{gv}"
skin_shift = {ss}
skin_hold = {sh}
skin_merge = {sm}
skin_cover = {sc}
[[emitter]]
kind = "sphere"
center = [{c}, {c}, {c}]
radius = {r}
"#,
            res = self.resolution,
            dt = self.dt,
            dur = self.duration,
            fr = 1.0 / self.dt,
            sigma = self.sigma,
            smp = self.sampling,
            tol = self.tolerance,
            tr = self.transfer.name(),
            vc = self.volume_correction,
            spr = self.skin_pic_ratio,
            si = self.skin_inertia,
            td = self.tension_damping,
            cp = self.coupling.name(),
            gv = self.grid_viscosity.name(),
            ss = self.skin_shift,
            sh = self.skin_hold,
            sm = self.skin_merge,
            sc = self.skin_cover,
            mcr = if self.max_capillary_ratio.is_finite() {
                self.max_capillary_ratio.to_string()
            } else {
                "inf".to_string()
            },
            cs = self.capillary_step.name(),
            fs = if self.ghost_fluid {
                "ghost-fluid"
            } else {
                "cell"
            },
        );
        scene::parse(&text, "droplet-validation")
    }

    /// A simulation of the scene with the `l = 2` perturbation applied: the sphere's
    /// particles (concentric shells, so the skin is smooth) mapped by
    /// `x ↦ c + diag(1 + ε, 1 − ε/2, 1 − ε/2)(x − c)`, an ellipsoid of semi-axes `R(1 + ε)`,
    /// `R(1 − ε/2)`, `R(1 − ε/2)` (volume `(1 + ε)(1 − ε/2)²` of the sphere's: −0.19% at
    /// ε = 0.05). A lattice-sampled ellipsoid would have a staircase skin instead.
    ///
    /// # Errors
    /// As [`DropletParams::scene`] and [`Simulation::new`].
    pub fn simulation(&self) -> Result<Simulation, RunError> {
        let mut sim = Simulation::new(self.scene()?)?;
        let c = Vector3::repeat(2.0 * self.radius);
        let stretch = Vector3::new(
            1.0 + self.epsilon,
            1.0 - 0.5 * self.epsilon,
            1.0 - 0.5 * self.epsilon,
        );
        let p = &mut sim.state.particles;
        for (x, n) in p.x.iter_mut().zip(p.normal.iter_mut()) {
            *x = c + (*x - c).component_mul(&stretch);
            if n.norm() > 0.0 {
                *n = n.component_div(&stretch).normalize();
            }
        }
        Ok(sim)
    }

    /// The exact Rayleigh period `2π/√(8σ/(ρR³))` (s) at ρ = 1000 kg/m³.
    pub fn rayleigh_period(&self) -> f64 {
        rayleigh_period(DENSITY, self.sigma, self.radius)
    }
}

/// The validation drops' density (kg/m³): water, the scene default.
const DENSITY: f64 = 1000.0;

/// Rayleigh's `l = 2` period `2π √(ρR³/(8σ))` (s) of a drop of density `rho` (kg/m³),
/// tension `sigma` (N/m) and radius `r` (m).
pub fn rayleigh_period(rho: f64, sigma: f64, r: f64) -> f64 {
    std::f64::consts::TAU * (rho * r.powi(3) / (8.0 * sigma.max(f64::MIN_POSITIVE))).sqrt()
}

/// Young–Laplace result.
#[derive(Debug, Clone, Serialize)]
pub struct YoungLaplace {
    /// Parameters used.
    pub params: DropletParams,
    /// `2σ/R` (Pa).
    pub expected_pa: f64,
    /// Mean pressure of the fluid cells within `R/2` of the centre at the last step (Pa).
    pub measured_pa: f64,
    /// `(measured − expected)/expected`.
    pub relative_error: f64,
    /// Largest particle speed over the run (m/s): spurious currents, with the start-up
    /// transient.
    pub max_spurious_speed: f64,
    /// Largest particle speed at the last step (m/s).
    pub final_max_speed: f64,
    /// Particles (all codims).
    pub particles: usize,
    /// Steps taken.
    pub steps: u64,
    /// Mean wall seconds per step.
    pub seconds_per_step: f64,
}

/// Rayleigh-oscillation result.
#[derive(Debug, Clone, Serialize)]
pub struct Rayleigh {
    /// Parameters used.
    pub params: DropletParams,
    /// `2π/√(8σ/(ρR³))` (s).
    pub expected_period: f64,
    /// Measured period (s), `None` if fewer than two up-crossings were seen.
    pub measured_period: Option<f64>,
    /// `(measured − expected)/expected`.
    pub relative_error: Option<f64>,
    /// Fraction of the amplitude lost per period (from successive maxima of `d`).
    pub amplitude_loss_per_period: Option<f64>,
    /// Amplitude decay rate `γ` of the fit (1/s): `−ln(1 − loss)/T`.
    pub damping_rate: Option<f64>,
    /// Lamb's viscous decay rate of the `l = 2` mode, `(l − 1)(2l + 1) μ/(ρR²) = 5μ/(ρR²)`
    /// (1/s); `None` for an inviscid drop.
    pub lamb_rate: Option<f64>,
    /// The viscous drop's exact `l = 2` normal mode of the linear theory
    /// ([`super::viscous_drop`]): Lamb's rate with the correction of the vortical surface layer
    /// (−16.6% at μ = 0.05 Pa·s here); `None` for an inviscid drop.
    pub viscous_mode: Option<super::viscous_drop::Mode>,
    /// Relative volume change at the end (half-full estimate: whole cells, so at 12–24 cells
    /// across it moves by a percent as the surface crosses cell centres).
    pub volume_drift: f64,
    /// Relative change at the end of the volume the skin encloses ([`enclosed_volume`]): the
    /// drop's own surface, not the cells it fills.
    pub enclosed_volume_drift: f64,
    /// `(t, d(t))` samples (s, m²).
    pub signal: Vec<(f64, f64)>,
    /// The energy budget at the start of every step ([`Energy`]).
    pub energy: Vec<Energy>,
    /// Drift of the total energy per exact period (J), from a least-squares line through
    /// [`Rayleigh::energy`]'s totals; `None` with fewer than two steps.
    pub energy_drift_per_period: Option<f64>,
    /// Skin particles at the start and at the end.
    pub skin_particles: [usize; 2],
    /// Skin particles after every step.
    pub skin_history: Vec<usize>,
    /// Transitions summed over the run.
    pub transitions: crate::transitions::TransitionReport,
    /// Reseeding summed over the run (zero when off).
    pub reseeding: crate::reseed::ReseedReport,
    /// Particles.
    pub particles: usize,
    /// Mean wall seconds per step.
    pub seconds_per_step: f64,
}

/// `⟨x²⟩ − (⟨y²⟩ + ⟨z²⟩)/2` about the centre of mass (m²).
pub fn deformation(x: &[Vector3<f64>], m: &[f64]) -> f64 {
    let mt: f64 = m.iter().sum();
    let c = x.iter().zip(m).map(|(p, w)| p * *w).sum::<Vector3<f64>>() / mt;
    let mut s = Vector3::zeros();
    for (p, w) in x.iter().zip(m) {
        let d = p - c;
        s += d.component_mul(&d) * *w;
    }
    s /= mt;
    s.x - 0.5 * (s.y + s.z)
}

/// Run the Young–Laplace check (ε is ignored: a sphere).
///
/// # Errors
/// [`RunError`] when the scene is invalid or a step fails.
pub fn young_laplace(p: &DropletParams) -> Result<YoungLaplace, RunError> {
    young_laplace_observed(p, &mut |_, _| {})
}

/// [`young_laplace`], calling `obs` after every step with its statistics and the step count.
///
/// # Errors
/// As [`young_laplace`].
pub fn young_laplace_observed(
    p: &DropletParams,
    obs: Observer<'_>,
) -> Result<YoungLaplace, RunError> {
    let mut q = p.clone();
    q.epsilon = 0.0;
    let mut sim = q.simulation()?;
    let steps = sim.scene.total_steps() as u64;
    let clock = std::time::Instant::now();
    let mut vmax: f64 = 0.0;
    let mut vlast = 0.0;
    for _ in 0..steps {
        let st = sim.step()?;
        obs(&st, steps);
        let v = sim
            .state
            .particles
            .u
            .iter()
            .map(|u| u.norm())
            .fold(0.0, f64::max);
        vmax = vmax.max(v);
        vlast = v;
    }
    let g = sim.lattice();
    let centre = Vector3::repeat(2.0 * q.radius);
    let (mut sum, mut count) = (0.0, 0usize);
    for k in 0..g.n[2] {
        for j in 0..g.n[1] {
            for i in 0..g.n[0] {
                let x =
                    g.origin + Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * g.dx;
                let c = g.cell_index(i, j, k);
                if (x - centre).norm() < 0.5 * q.radius
                    && sim.last_pressure.get(c).is_some_and(|v| *v != 0.0)
                {
                    sum += sim.last_pressure[c];
                    count += 1;
                }
            }
        }
    }
    let expected = 2.0 * q.sigma / q.radius;
    let measured = if count > 0 { sum / count as f64 } else { 0.0 };
    Ok(YoungLaplace {
        expected_pa: expected,
        measured_pa: measured,
        relative_error: (measured - expected) / expected,
        max_spurious_speed: vmax,
        final_max_speed: vlast,
        particles: sim.state.particles.len(),
        steps,
        seconds_per_step: clock.elapsed().as_secs_f64() / steps.max(1) as f64,
        params: q,
    })
}

/// Run the Rayleigh-oscillation check.
///
/// # Errors
/// [`RunError`] when the scene is invalid or a step fails.
pub fn rayleigh(p: &DropletParams) -> Result<Rayleigh, RunError> {
    rayleigh_observed(p, &mut |_, _| {})
}

/// [`rayleigh`], calling `obs` after every step with its statistics and the step count.
///
/// # Errors
/// As [`rayleigh`].
pub fn rayleigh_observed(p: &DropletParams, obs: Observer<'_>) -> Result<Rayleigh, RunError> {
    let mut sim = p.simulation()?;
    let steps = sim.scene.total_steps();
    let vol0 = volume(&sim);
    let h = sim.lattice().dx;
    let enclosed0 = enclosed_volume(&sim.state.particles, h);
    let clock = std::time::Instant::now();
    let mut signal = vec![(
        0.0,
        deformation(&sim.state.particles.x, &sim.state.particles.m),
    )];
    let skin0 = sim.state.particles.count_by_codim()[1];
    let mut energy = Vec::with_capacity(steps);
    let mut skin_history = Vec::with_capacity(steps);
    let mut transitions = crate::transitions::TransitionReport::default();
    let mut reseeding = crate::reseed::ReseedReport::default();
    for _ in 0..steps {
        let st = sim.step()?;
        obs(&st, steps as u64);
        energy.push(st.energy);
        transitions += st.transitions;
        reseeding.inserted += st.reseeding.inserted;
        reseeding.removed += st.reseeding.removed;
        skin_history.push(st.particles[1]);
        let s = &sim.state.particles;
        signal.push((sim.time(), deformation(&s.x, &s.m)));
    }
    let seconds_per_step = clock.elapsed().as_secs_f64() / steps.max(1) as f64;
    let (period, loss) = analyse(&signal);
    let expected = p.rayleigh_period();
    let energy_drift_per_period = drift_rate(&energy).map(|r| r * expected);
    let damping_rate = match (period, loss) {
        (Some(t), Some(l)) if l < 1.0 => Some(-(1.0 - l).ln() / t),
        _ => None,
    };
    let viscous = p.viscosity > 0.0;
    let lamb_rate =
        viscous.then(|| super::viscous_drop::lamb_rate(2, p.radius, DENSITY, p.viscosity));
    let viscous_mode = viscous
        .then(|| super::viscous_drop::viscous_mode(2, p.radius, p.sigma, DENSITY, p.viscosity))
        .flatten();
    Ok(Rayleigh {
        params: p.clone(),
        expected_period: expected,
        measured_period: period,
        relative_error: period.map(|t| (t - expected) / expected),
        amplitude_loss_per_period: loss,
        damping_rate,
        lamb_rate,
        viscous_mode,
        volume_drift: (volume(&sim) - vol0) / vol0,
        enclosed_volume_drift: (enclosed_volume(&sim.state.particles, h) - enclosed0) / enclosed0,
        signal,
        energy,
        energy_drift_per_period,
        skin_particles: [skin0, sim.state.particles.count_by_codim()[1]],
        skin_history,
        transitions,
        reseeding,
        particles: sim.state.particles.len(),
        seconds_per_step,
    })
}

/// Slope (J/s) of the least-squares line through the budget's totals; `None` with fewer than
/// two points or no time span.
pub fn drift_rate(e: &[Energy]) -> Option<f64> {
    if e.len() < 2 {
        return None;
    }
    let n = e.len() as f64;
    let tm = e.iter().map(|x| x.time).sum::<f64>() / n;
    let em = e.iter().map(|x| x.total).sum::<f64>() / n;
    let stt: f64 = e.iter().map(|x| (x.time - tm).powi(2)).sum();
    let ste: f64 = e.iter().map(|x| (x.time - tm) * (x.total - em)).sum();
    (stt > 0.0).then(|| ste / stt)
}

/// The volume (m³) that a volume's skin encloses, by the divergence theorem over its control
/// areas: `V = ⅓ Σ_p S_p (x_p − c)·n_p` over the skin particles (codim 1, thickness 0), `S_p`
/// the one-sided Voronoi area of paper §7 at support `h` (m), `n_p` the outward normal, `c`
/// their centroid. For a closed skin it is the volume inside the skin to the areas' accuracy
/// (a seeded ball: −0.43% of `4π r̄³/3`, `r̄` the skin's mean radius, at 12 cells across,
/// −0.10% at 24; the skin is the outermost layer of samples, half a spacing inside the drop's
/// `R`), and unlike the count of half-full cells it moves continuously with the surface.
pub fn enclosed_volume(p: &crate::particles::Particles, h: f64) -> f64 {
    use crate::particles::Codim;
    let skin: Vec<usize> = (0..p.len())
        .filter(|&i| p.codim[i] == Codim::Sheet && p.thickness[i] == 0.0)
        .collect();
    if skin.is_empty() {
        return 0.0;
    }
    let c = skin.iter().map(|&i| p.x[i]).sum::<Vector3<f64>>() / skin.len() as f64;
    // A sheet's area sees only its codim-1/2 neighbours: search those alone.
    let thin: Vec<usize> = (0..p.len())
        .filter(|&i| matches!(p.codim[i], Codim::Sheet | Codim::Filament))
        .collect();
    let areas = crate::forces::area::control_areas(&p.select(&thin), h, &vec![false; thin.len()]);
    let is_skin = |i: usize| p.thickness[i] == 0.0 && p.codim[i] == Codim::Sheet;
    thin.iter()
        .zip(&areas)
        .filter(|(&i, _)| is_skin(i))
        .map(|(&i, a)| a.surface * (p.x[i] - c).dot(&p.normal[i]))
        .sum::<f64>()
        / 3.0
}

fn volume(sim: &Simulation) -> f64 {
    let p = &sim.state.particles;
    crate::grid::volume::volume_estimate(&sim.lattice(), &p.x, &p.m, sim.scene.fluid.density)
        .half_full
}

/// Fit `d(t) ≈ e^{−γt}(a cos ωt + b sin ωt) + c + e t` (a damped oscillation over a linear
/// drift) by least squares: a grid search over `ω` (around the signal's own crossings, 0.2 … 5×
/// the rate of one cycle per duration) and `γ ≥ 0`, linear least squares for `a, b, c, e`, then
/// a golden-section refinement of `ω`. Returns the period `2π/ω` and the amplitude lost per
/// period `1 − e^{−2πγ/ω}`, or `None`s when the signal is too short or flat.
pub fn analyse(signal: &[(f64, f64)]) -> (Option<f64>, Option<f64>) {
    if signal.len() < 8 {
        return (None, None);
    }
    let t_end = signal[signal.len() - 1].0 - signal[0].0;
    if !(t_end > 0.0) {
        return (None, None);
    }
    let resid = |w: f64, g: f64| -> f64 {
        // Normal equations of the 4-parameter linear fit.
        let mut ata = nalgebra::Matrix4::<f64>::zeros();
        let mut atb = nalgebra::Vector4::<f64>::zeros();
        for &(t, d) in signal {
            let e = (-g * t).exp();
            let row = nalgebra::Vector4::new(e * (w * t).cos(), e * (w * t).sin(), 1.0, t / t_end);
            ata += row * row.transpose();
            atb += row * d;
        }
        let Some(coef) = ata.lu().solve(&atb) else {
            return f64::INFINITY;
        };
        signal
            .iter()
            .map(|&(t, d)| {
                let e = (-g * t).exp();
                let f = coef[0] * e * (w * t).cos()
                    + coef[1] * e * (w * t).sin()
                    + coef[2]
                    + coef[3] * t / t_end;
                (d - f) * (d - f)
            })
            .sum()
    };
    let w0 = std::f64::consts::TAU / t_end;
    let (mut best, mut bw, mut bg) = (f64::INFINITY, 0.0, 0.0);
    for i in 0..200 {
        let w = w0 * (0.2 + 4.8 * i as f64 / 199.0);
        for j in 0..40 {
            let g = w * 0.5 * j as f64 / 39.0;
            let r = resid(w, g);
            if r < best {
                (best, bw, bg) = (r, w, g);
            }
        }
    }
    if !best.is_finite() || bw == 0.0 {
        return (None, None);
    }
    // Refine ω and γ locally (coordinate golden sections).
    let step = w0 * 4.8 / 199.0;
    for _ in 0..3 {
        bw = golden(|w| resid(w, bg), bw - step, bw + step);
        bg = golden(|g| resid(bw, g), (bg - 0.02 * bw).max(0.0), bg + 0.02 * bw);
    }
    (
        Some(std::f64::consts::TAU / bw),
        Some(1.0 - (-std::f64::consts::TAU * bg / bw).exp()),
    )
}

fn golden(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let r = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..40 {
        let c = b - r * (b - a);
        let d = a + r * (b - a);
        if f(c) < f(d) {
            b = d;
        } else {
            a = c;
        }
    }
    0.5 * (a + b)
}

/// Droplet-collision result (the paper's scene, possibly at a coarser grid).
#[derive(Debug, Clone, Serialize)]
pub struct Collision {
    /// Cells across the domain.
    pub resolution: usize,
    /// Simulated time (s).
    pub duration: f64,
    /// Relative tolerance of every linear solve (`numerics.tolerance`).
    pub tolerance: f64,
    /// Particles.
    pub particles: usize,
    /// `(Σm_end − Σm_start)/Σm_start` (no particle is created or removed: 0 exactly).
    pub mass_change: f64,
    /// Number of connected pieces at the end (particles closer than `2s` joined): 1 when the
    /// cubes merged.
    pub pieces: usize,
    /// Anisotropy of the end shape: `max_i |λ_i / mean(λ) − 1|` over the eigenvalues of the
    /// second-moment tensor of all particles (0 for a ball; 0.2 for the initial pair of cubes
    /// is typical).
    pub anisotropy: f64,
    /// Spread of the skin's distance from the centre of mass at the end, std/mean (0 for a
    /// sphere).
    pub skin_radius_spread: f64,
    /// `(anisotropy, skin spread)` samples over time `(t, a, s)`.
    pub history: Vec<(f64, f64, f64)>,
    /// Rayleigh `l = 2` period of the merged drop, `2π √(ρR³/(8σ))` (s), `R` from its mass.
    pub merged_period: f64,
    /// Anisotropy of the second-moment tensor averaged over every step of the last
    /// [`Collision::merged_period`]: the shape the drop oscillates about (0 for a sphere,
    /// whatever the amplitude of a linear oscillation about it); `None` when the run is
    /// shorter than one period. With μ = 0 nothing damps the oscillation physically, so this
    /// is the measure of where the drop settles; `anisotropy` is the instantaneous one.
    pub mean_anisotropy_last_period: Option<f64>,
    /// Mean wall seconds per step.
    pub seconds_per_step: f64,
}

/// Centre of mass of all particles (m).
fn centre_of_mass(p: &crate::particles::Particles) -> Vector3<f64> {
    let mt: f64 = p.m.iter().sum();
    p.x.iter()
        .zip(&p.m)
        .map(|(x, m)| x * *m)
        .sum::<Vector3<f64>>()
        / mt
}

/// Mass-weighted second-moment tensor of all particles about their centre of mass (kg·m²).
fn second_moment(p: &crate::particles::Particles) -> nalgebra::Matrix3<f64> {
    let c = centre_of_mass(p);
    let mut t = nalgebra::Matrix3::zeros();
    for (x, m) in p.x.iter().zip(&p.m) {
        let d = x - c;
        t += *m * d * d.transpose();
    }
    t
}

/// `max_i |λ_i / mean(λ) − 1|` over a symmetric tensor's eigenvalues.
fn tensor_anisotropy(t: &nalgebra::Matrix3<f64>) -> f64 {
    let ev = t.symmetric_eigenvalues();
    let mean = ev.mean();
    ev.iter()
        .map(|l| (l / mean - 1.0).abs())
        .fold(0.0, f64::max)
}

fn shape(p: &crate::particles::Particles) -> (f64, f64) {
    let c = centre_of_mass(p);
    let aniso = tensor_anisotropy(&second_moment(p));
    let r: Vec<f64> = (0..p.len())
        .filter(|&i| p.codim[i] == crate::particles::Codim::Sheet)
        .map(|i| (p.x[i] - c).norm())
        .collect();
    let spread = if r.is_empty() {
        0.0
    } else {
        let m = r.iter().sum::<f64>() / r.len() as f64;
        (r.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / r.len() as f64).sqrt() / m
    };
    (aniso, spread)
}

/// Connected pieces of `x` with links shorter than `link` (m).
fn pieces(x: &[Vector3<f64>], link: f64) -> usize {
    crate::neighbors::CellGrid::new(x, link)
        .pieces(x, link)
        .len()
}

/// Run the built-in droplet-collision scene with `resolution` cells across (the paper's 64)
/// for `duration` seconds.
///
/// # Errors
/// [`RunError`] when the scene is invalid or a step fails.
pub fn collision(resolution: usize, duration: f64) -> Result<Collision, RunError> {
    collision_observed(resolution, duration, None, &mut |_, _| {})
}

/// [`collision`] with every linear solve to `tolerance` (relative; `None`: the scene's
/// `numerics.tolerance`), calling `obs` after every step with its statistics and the step
/// count.
///
/// # Errors
/// As [`collision`].
pub fn collision_observed(
    resolution: usize,
    duration: f64,
    tolerance: Option<f64>,
    obs: Observer<'_>,
) -> Result<Collision, RunError> {
    let sc = builtin_at("droplet-collision.toml", resolution, duration, |sc| {
        if let Some(t) = tolerance {
            sc.numerics.tolerance = t;
        }
    })?;
    let tolerance = sc.numerics.tolerance;
    let (rho, sigma) = (sc.fluid.density, sc.fluid.surface_tension.unwrap_or(0.0));
    let mut sim = Simulation::new(sc)?;
    let m0: f64 = sim.state.particles.m.iter().sum();
    let radius = (3.0 * m0 / (4.0 * std::f64::consts::PI * rho)).cbrt();
    let merged_period = rayleigh_period(rho, sigma, radius);
    let steps = sim.scene.total_steps();
    let t_end = steps as f64 * sim.scene.time.dt;
    let every = (steps / 40).max(1);
    let clock = std::time::Instant::now();
    let mut history = Vec::new();
    let (mut mean_t, mut mean_n) = (nalgebra::Matrix3::<f64>::zeros(), 0usize);
    for k in 0..steps {
        let st = sim.step()?;
        obs(&st, steps as u64);
        if k % every == 0 || k + 1 == steps {
            let (a, s) = shape(&sim.state.particles);
            history.push((sim.time(), a, s));
        }
        if t_end >= merged_period && sim.time() > t_end - merged_period + 1e-12 {
            mean_t += second_moment(&sim.state.particles);
            mean_n += 1;
        }
    }
    let p = &sim.state.particles;
    let (anisotropy, skin_radius_spread) = shape(p);
    Ok(Collision {
        resolution,
        duration,
        tolerance,
        particles: p.len(),
        mass_change: (p.m.iter().sum::<f64>() - m0) / m0,
        pieces: pieces(&p.x, 2.0 * sim.spacing),
        anisotropy,
        skin_radius_spread,
        history,
        merged_period,
        mean_anisotropy_last_period: (mean_n > 0)
            .then(|| tensor_anisotropy(&(mean_t / mean_n as f64))),
        seconds_per_step: clock.elapsed().as_secs_f64() / steps.max(1) as f64,
    })
}

/// The built-in scene `file` with `resolution` cells across, `duration` seconds and `edit`
/// applied, checked again as a scene file is.
fn builtin_at(
    file: &str,
    resolution: usize,
    duration: f64,
    edit: impl FnOnce(&mut Scene),
) -> Result<Scene, SceneError> {
    let text = scene::BUILTIN
        .iter()
        .find(|(f, _)| *f == file)
        .map(|(_, t)| *t)
        .ok_or_else(|| SceneError::Io {
            path: file.into(),
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "not built in"),
        })?;
    let mut sc = scene::parse(text, &format!("<built-in {file}>"))?;
    sc.domain.resolution = Some(resolution);
    sc.domain.cell_size = None;
    sc.time.duration = duration;
    edit(&mut sc);
    scene::revalidated(&sc, &format!("<built-in {file}, edited>"))
}

/// Droplet-on-plane result (the paper's scene at a chosen grid, viscosity and duration).
#[derive(Debug, Clone, Serialize)]
pub struct OnPlane {
    /// Dynamic viscosity μ (Pa·s).
    pub viscosity: f64,
    /// Cells across the domain.
    pub resolution: usize,
    /// Simulated time (s).
    pub duration: f64,
    /// Particles.
    pub particles: usize,
    /// Codim-0 and codim-1 particles at the end (the volume left and its skin).
    pub volume_and_skin_end: [usize; 2],
    /// Relative mass change (0: no particle is created or removed).
    pub mass_change: f64,
    /// Free-fall impact speed `V = √(2 g H)` (m/s), `H` the gap between the drop's bottom and
    /// the plane at the start.
    pub impact_speed: f64,
    /// Impact Weber number `We = ρ V² D / σ` (`D = 2R`).
    pub weber: f64,
    /// Impact Reynolds number `Re = ρ V D / μ`.
    pub reynolds: f64,
    /// The largest contact spread seen (m).
    pub max_spread: f64,
    /// Reference maximal spread radius (m) of an inviscid drop, `0.9 We^{1/4} R` (Clanet et
    /// al. 2004, J. Fluid Mech. 517, valid for `We Re^{-4/5} < 1`): an empirical fit to
    /// experiments (scatter about 10%), not an exact answer.
    pub spread_reference: f64,
    /// Height (m) of a wide puddle at rest with a 90° contact angle, `√(2σ/(ρ g))`: the
    /// scale the drop settles towards under gravity (the method has no contact-angle model).
    pub puddle_height: f64,
    /// `(t, height, spread)` samples: the droplet's top above the plane and the largest
    /// horizontal distance from its axis of particles within `Δx` of the plane (m).
    pub history: Vec<(f64, f64, f64)>,
    /// Mean wall seconds per step.
    pub seconds_per_step: f64,
}

/// Run the built-in droplet-on-plane scene with viscosity `mu` (Pa·s), `resolution` cells
/// across (the paper's 64) for `duration` seconds.
///
/// # Errors
/// [`RunError`] when the scene is invalid or a step fails.
pub fn on_plane(mu: f64, resolution: usize, duration: f64) -> Result<OnPlane, RunError> {
    on_plane_observed(mu, resolution, duration, &mut |_, _| {})
}

/// [`on_plane`], calling `obs` after every step with its statistics and the step count.
///
/// # Errors
/// As [`on_plane`].
pub fn on_plane_observed(
    mu: f64,
    resolution: usize,
    duration: f64,
    obs: Observer<'_>,
) -> Result<OnPlane, RunError> {
    let mut sc = builtin_at("droplet-on-plane.toml", resolution, duration, |_| {})?;
    sc.fluid.viscosity = Some(mu);
    let plane_z = match sc.solids.first() {
        Some(crate::scene::Solid::Plane { point, .. }) => point[2],
        _ => 0.0,
    };
    let (axis, bottom, radius) = match sc.emitters.first() {
        Some(crate::scene::Emitter::Sphere { center, radius, .. }) => (
            Vector3::new(center[0], center[1], 0.0),
            center[2] - radius,
            *radius,
        ),
        _ => (Vector3::zeros(), plane_z, 0.0),
    };
    let (rho, sigma) = (sc.fluid.density, sc.fluid.surface_tension.unwrap_or(0.0));
    let g = Vector3::from(sc.fluid.gravity).norm();
    let speed = (2.0 * g * (bottom - plane_z).max(0.0)).sqrt();
    let weber = rho * speed * speed * 2.0 * radius / sigma.max(f64::MIN_POSITIVE);
    let mut sim = Simulation::new(sc)?;
    let m0: f64 = sim.state.particles.m.iter().sum();
    let steps = sim.scene.total_steps();
    let every = (steps / 100).max(1);
    let dx = sim.lattice().dx;
    let clock = std::time::Instant::now();
    let mut history = Vec::new();
    for k in 0..steps {
        let st = sim.step()?;
        obs(&st, steps as u64);
        if k % every == 0 || k + 1 == steps {
            let p = &sim.state.particles;
            let top = p.x.iter().map(|x| x.z).fold(f64::NEG_INFINITY, f64::max) - plane_z;
            let spread =
                p.x.iter()
                    .filter(|x| x.z - plane_z < dx)
                    .map(|x| (Vector3::new(x.x, x.y, 0.0) - axis).norm())
                    .fold(0.0, f64::max);
            history.push((sim.time(), top, spread));
        }
    }
    let p = &sim.state.particles;
    let count = |c: crate::particles::Codim| p.codim.iter().filter(|&&k| k == c).count();
    Ok(OnPlane {
        viscosity: mu,
        resolution,
        duration,
        particles: p.len(),
        volume_and_skin_end: [
            count(crate::particles::Codim::Volume),
            count(crate::particles::Codim::Sheet),
        ],
        mass_change: (p.m.iter().sum::<f64>() - m0) / m0,
        impact_speed: speed,
        weber,
        reynolds: rho * speed * 2.0 * radius / mu.max(f64::MIN_POSITIVE),
        max_spread: history.iter().map(|h| h.2).fold(0.0, f64::max),
        spread_reference: 0.9 * weber.powf(0.25) * radius,
        puddle_height: (2.0 * sigma / (rho * g.max(f64::MIN_POSITIVE))).sqrt(),
        history,
        seconds_per_step: clock.elapsed().as_secs_f64() / steps.max(1) as f64,
    })
}
