//! `codim validate NAME`.

use anyhow::Result;
use clap::{Args, Subcommand};
use codim::integrate::Integrator;
use codim::mls::{BasisKind, MetricTerms, WeightKind};
use codim::validate::{
    bursting_bubble, catenoid, dripping, droplet, filament_breakup, fluid_chain,
    sphere_deformation, sphere_diffusion, taylor_culick, water_bell,
};

#[derive(Args)]
pub struct ValidateArgs {
    #[command(subcommand)]
    which: Which,
}

#[derive(Subcommand)]
enum Which {
    /// Diffusion of cos φ on the unit sphere (paper §10.1), against e^{−2t} cos φ.
    SphereDiffusion(SphereArgs),
    /// A sphere of sheet particles through LeVeque's deformation field and back (paper §10.1,
    /// Fig. 15), reseeded every step: particle counts, shape error, spacing and holes.
    SphereDeformation(DeformationArgs),
    /// A free circular film retracting from its edge: the rim's speed against Culick's
    /// √(2σ/(ρτ)) (paper §8, App. D).
    TaylorCulick(CulickArgs),
    /// A spherical film with a hole bursts: the rim's speed over the sphere against Culick's
    /// √(2σ/(ρτ)), the bubble held at its radius by its gas (or, with --no-gas, collapsing).
    BurstingBubble(BurstArgs),
    /// A film between two rings drawn apart: its neck against the catenoid a cosh(d/2a) = R,
    /// and the separation at collapse against 1.3255 R.
    Catenoid(CatenoidArgs),
    /// A free liquid filament: the Rayleigh–Plateau growth rate of varicose waves against
    /// Rayleigh's, then a randomly perturbed filament breaking into droplets.
    FilamentBreakup(BreakupArgs),
    /// A droplet at rest in zero gravity: interior pressure against 2σ/R, spurious speed.
    YoungLaplace(DropletArgs),
    /// A droplet with an l = 2 perturbation: oscillation period against Rayleigh's.
    RayleighOscillation(DropletArgs),
    /// The paper's droplet-collision scene: mass, merging, final shape against a sphere.
    DropletCollision(CollisionArgs),
    /// The paper's droplet-on-plane scene at one or more viscosities: height and spread.
    DropletOnPlane(PlaneArgs),
    /// Two opposed jets without gravity spread a flat (Savart) sheet: its radius against
    /// ρQU/(4πσ) (Clanet & Villermaux 2002), the water bell's sheet.
    WaterBell(BellArgs),
    /// One jet falls on a disc and, with gravity, its sheet closes into a bell: the bell's
    /// widest radius and its closing depth against the steady sheet's meridian (Clanet 2001).
    WaterBellGravity(super::validate_bell::BellGravityArgs),
    /// Two jets at 90°: the sheet between them lies in the plane normal to theirs (the fluid
    /// chain's first link, Bush & Hasha 2004).
    FluidChain(ChainArgs),
    /// A Savart sheet whose tension is a saw-tooth of the yaw angle takes an outline of as many
    /// corners as the saw-tooth's periods (the fluid polygon, paper §10.2).
    FluidPolygon(super::validate_polygon::PolygonArgs),
    /// A jet falls from a pipe, thins and drips: the spacing of its pinch-offs against
    /// Rayleigh–Plateau's fastest wave 9.01 R at the local jet radius.
    Dripping(DripArgs),
    /// A dam break of water with surface tension and transitions against its volume alone:
    /// kinetic peak, volume, skin and cost (weak tension must change nothing).
    WeakTension(super::validate_weak::WeakArgs),
}

#[derive(Args)]
struct CulickArgs {
    /// Film thickness τ (m).
    #[arg(long, default_value_t = 1e-4)]
    thickness: f64,
    /// Surface tension σ (N/m).
    #[arg(long, default_value_t = 0.03)]
    sigma: f64,
    /// Film radius R (m).
    #[arg(long, default_value_t = 0.01)]
    radius: f64,
    /// Grid cell Δx (m), also the MLS support h.
    #[arg(long, default_value_t = 1e-3)]
    cell: f64,
    /// Particles per cell edge.
    #[arg(long, default_value_t = 2)]
    sampling: usize,
    /// Time step (s).
    #[arg(long, default_value_t = 5e-4)]
    dt: f64,
    /// Share of a film particle's spacing within which the rim takes it up
    /// (numerics.rim_reach).
    #[arg(long, default_value_t = codim::transitions::REACH)]
    reach: f64,
    /// The most film spacings per step at Culick's speed (numerics.max_film_courant; `inf`
    /// measures any step).
    #[arg(long, default_value_t = 1.0)]
    max_courant: f64,
    /// Stop at a step above --max-courant (numerics.film_step = "refuse") instead of taking
    /// it in equal substeps.
    #[arg(long)]
    refuse: bool,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
    /// Write every step's statistics (as `codim run`'s stats.jsonl) into this file.
    #[arg(long)]
    stats: Option<std::path::PathBuf>,
    /// Also draw the rim's radius against Culick's line into this PNG.
    #[arg(long)]
    plot: Option<std::path::PathBuf>,
}

#[derive(Args)]
struct BurstArgs {
    /// Film thickness τ (m).
    #[arg(long, default_value_t = 2.5e-5)]
    thickness: f64,
    /// Surface tension σ (N/m).
    #[arg(long, default_value_t = 0.03)]
    sigma: f64,
    /// Bubble radius R₀ (m).
    #[arg(long, default_value_t = 0.02)]
    radius: f64,
    /// Radius of the hole about the +z pole (m).
    #[arg(long, default_value_t = 0.003)]
    hole: f64,
    /// Grid cell Δx (m), also the MLS support h.
    #[arg(long, default_value_t = 1e-3)]
    cell: f64,
    /// Particles per cell edge.
    #[arg(long, default_value_t = 2)]
    sampling: usize,
    /// Time step (s).
    #[arg(long, default_value_t = 2.5e-4)]
    dt: f64,
    /// The most film spacings per step at Culick's speed (numerics.max_film_courant; steps
    /// above it are divided).
    #[arg(long, default_value_t = 1.0)]
    max_courant: f64,
    /// No gas inside: the film collapses under its own tension while it opens (as in the
    /// paper's scene) instead of being held at its radius.
    #[arg(long)]
    no_gas: bool,
    /// Stop once the rim has travelled this many R₀ of arc past the hole's edge (the
    /// measured window ends at 1/3; beyond it the plot shows the rim slowing).
    #[arg(long, default_value_t = 1.0)]
    travel: f64,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
    /// Write every step's statistics (as `codim run`'s stats.jsonl) into this file.
    #[arg(long)]
    stats: Option<std::path::PathBuf>,
    /// Also draw the rim's speed along the sphere over Culick's against the arc travelled,
    /// beside what a quasi-steady balance of the film's bending and the rim's own tension
    /// leaves of it, into this PNG.
    #[arg(long)]
    plot: Option<std::path::PathBuf>,
}

#[derive(Args)]
struct BreakupArgs {
    /// Filament radius r₀ (m).
    #[arg(long, default_value_t = 1e-3)]
    radius: f64,
    /// Surface tension σ (N/m).
    #[arg(long, default_value_t = 0.03)]
    sigma: f64,
    /// Grid cell Δx (m), also the MLS support h.
    #[arg(long, default_value_t = 1e-3)]
    cell: f64,
    /// Particles per cell edge (spacing Δx / sampling along the filament).
    #[arg(long, default_value_t = 2)]
    sampling: usize,
    /// Time step (s).
    #[arg(long, default_value_t = 2e-4)]
    dt: f64,
    /// Relative amplitude ε of the initial perturbation.
    #[arg(long, default_value_t = 0.01)]
    amplitude: f64,
    /// The waves x = k r₀ whose growth is measured (comma-separated; `--waves` alone: none).
    #[arg(long, value_delimiter = ',', num_args = 0.., default_values_t = vec![0.3, 0.5, 0.7, 0.9])]
    waves: Vec<f64>,
    /// Length of the breakup run's filament (m; 0: skip it).
    #[arg(long, default_value_t = 0.1)]
    length: f64,
    /// Seed of the breakup run's perturbation.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// End of the breakup run, in capillary times √(ρr₀³/σ).
    #[arg(long, default_value_t = 40.0)]
    t_max: f64,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
    /// Write every step's statistics (as `codim run`'s stats.jsonl) into this file.
    #[arg(long)]
    stats: Option<std::path::PathBuf>,
    /// Also draw the measured growth rates against Rayleigh's curve into this PNG.
    #[arg(long)]
    plot: Option<std::path::PathBuf>,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Reversal {
    Step,
    Cosine,
}

#[derive(Args)]
struct DeformationArgs {
    /// Particles at the start (the paper's about 50k).
    #[arg(long, default_value_t = 50_000)]
    particles: usize,
    /// Sphere radius R (m; LeVeque's 0.15 in the unit cube).
    #[arg(long, default_value_t = 0.15)]
    radius: f64,
    /// Period T (s) of the field's reversal cos(πt/T); the run ends at T (the paper's 1.22).
    #[arg(long, default_value_t = 1.22)]
    period: f64,
    /// How the field turns back at T/2: `step` (g = ±1, the paper's "inverse flow field") or
    /// `cosine` (LeVeque's g = cos(πt/T)).
    #[arg(long, value_enum, default_value_t = Reversal::Step)]
    reversal: Reversal,
    /// Time step (s; the paper's 0.01).
    #[arg(long, default_value_t = 0.01)]
    dt: f64,
    /// Support radius h as a multiple of the starting spacing √(4πR²/N).
    #[arg(long, default_value_t = 3.0)]
    h_factor: f64,
    /// Removal distance δ as a share of h (the paper's 0.1–0.2).
    #[arg(long, default_value_t = 0.15)]
    remove: f64,
    /// Advect without reseeding, for comparison.
    #[arg(long)]
    no_reseeding: bool,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
    /// Also draw the particle count over time into this PNG.
    #[arg(long)]
    plot: Option<std::path::PathBuf>,
}

#[derive(Args)]
struct PlaneArgs {
    /// Dynamic viscosities μ (Pa·s); the paper's are 1e-5, 5e-5, 2.5e-4.
    #[arg(long, value_delimiter = ',', default_values_t = [1e-5, 5e-5, 2.5e-4])]
    viscosity: Vec<f64>,
    /// Cells across the domain (the paper's 64).
    #[arg(long, default_value_t = 24)]
    resolution: usize,
    /// Simulated time (s).
    #[arg(long, default_value_t = 0.3)]
    duration: f64,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
    /// Write every step's statistics (as `codim run`'s stats.jsonl) into this file.
    #[arg(long)]
    stats: Option<std::path::PathBuf>,
    /// Also draw each viscosity's contact spread and height over time, beside the reference
    /// maximal spread, into this PNG.
    #[arg(long)]
    plot: Option<std::path::PathBuf>,
}

#[derive(Args)]
struct CollisionArgs {
    /// Cells across the domain (the paper's 64).
    #[arg(long, default_value_t = 32)]
    resolution: usize,
    /// Simulated time (s). Default 6: at 32³ the merged drop's skin stays within 2% rms of a
    /// sphere from about 4.5 s on (docs/validation.md); at 2 s it is still 5.7%.
    #[arg(long, default_value_t = 6.0)]
    duration: f64,
    /// Relative tolerance of every linear solve (numerics.tolerance; default the scene's).
    #[arg(long)]
    tolerance: Option<f64>,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
    /// Write every step's statistics (as `codim run`'s stats.jsonl) into this file.
    #[arg(long)]
    stats: Option<std::path::PathBuf>,
}

#[derive(Args)]
struct DropletArgs {
    /// Droplet radius R (m).
    #[arg(long, default_value_t = 0.0128)]
    radius: f64,
    /// Surface tension σ (N/m).
    #[arg(long, default_value_t = 0.03)]
    sigma: f64,
    /// Cells across the domain (edge 4R).
    #[arg(long, default_value_t = 32)]
    resolution: usize,
    /// Particles per cell edge (2, 3 or 4).
    #[arg(long, default_value_t = 3)]
    sampling: usize,
    /// Time step (s).
    #[arg(long, default_value_t = 0.003)]
    dt: f64,
    /// Simulated time (s); default 0.15 for young-laplace, 1.8 (three exact periods) for rayleigh-oscillation.
    #[arg(long)]
    duration: Option<f64>,
    /// l = 2 perturbation amplitude ε (rayleigh-oscillation).
    #[arg(long, default_value_t = 0.05)]
    epsilon: f64,
    /// Relative tolerance of the coupled solve.
    #[arg(long, default_value_t = 1e-9)]
    tolerance: f64,
    /// Particle-grid transfer.
    #[arg(long, value_enum, default_value_t = codim::scene::Transfer::Flip)]
    transfer: codim::scene::Transfer,
    /// Volume-correction stiffness κ (0 = off).
    #[arg(long, default_value_t = 1.0)]
    volume_correction: f64,
    /// Put the free surface at the first air cell's centre instead of at the skin.
    #[arg(long)]
    cell_free_surface: bool,
    /// How surface tension meets incompressibility (numerics.coupling).
    #[arg(long, value_enum, default_value_t = codim::scene::CouplingKind::Monolithic)]
    coupling: codim::scene::CouplingKind,
    /// PIC share of the skin's velocity update with FLIP (numerics.skin_pic_ratio).
    #[arg(long, default_value_t = 1.0)]
    skin_pic_ratio: f64,
    /// Share of a skin particle's mass in the coupled rows (numerics.skin_inertia; default
    /// the scene format's).
    #[arg(long)]
    skin_inertia: Option<f64>,
    /// Damping δ of the semi-implicit tension (numerics.tension_damping; default the scene
    /// format's).
    #[arg(long)]
    tension_damping: Option<f64>,
    /// Dynamic viscosity μ (Pa·s) of the drop; 0 = inviscid (rayleigh-oscillation compares
    /// the damping with Lamb's rate and with the exact mode of the linear theory).
    #[arg(long, default_value_t = 0.0)]
    viscosity: f64,
    /// Largest Δt as a multiple of the explicit capillary limit (numerics.max_capillary_ratio;
    /// default the scene format's; `inf` turns the check off).
    #[arg(long)]
    max_capillary_ratio: Option<f64>,
    /// What a Δt above that check does (numerics.capillary_step): refuse the run, or take
    /// each step in as many equal substeps as pass it.
    #[arg(long, value_enum)]
    capillary_step: Option<codim::scene::CapillaryStep>,
    /// The grid's viscous term with `--viscosity` (numerics.grid_viscosity; default the scene
    /// format's).
    #[arg(long, value_enum)]
    grid_viscosity: Option<codim::grid::viscosity::ViscosityForm>,
    /// Tangential redistribution of an immersed skin (numerics.skin_shift, share of h per
    /// step; default the scene format's).
    #[arg(long)]
    skin_shift: Option<f64>,
    /// Share of the Newton step that holds an immersed skin on its volume's boundary
    /// (numerics.skin_hold; default the scene format's).
    #[arg(long)]
    skin_hold: Option<f64>,
    /// Merge distance of a crowded skin (numerics.skin_merge, share of h; default the scene
    /// format's).
    #[arg(long)]
    skin_merge: Option<f64>,
    /// Cover distance of a skin (numerics.skin_cover, share of h; default the scene format's).
    #[arg(long)]
    skin_cover: Option<f64>,
    /// Leave the `transitions` effect off (no codim changes during the run).
    #[arg(long)]
    no_transitions: bool,
    /// Turn the `reseeding` effect on (paper §9: sheet particles inserted and removed).
    #[arg(long)]
    reseeding: bool,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
    /// Write every step's statistics (as `codim run`'s stats.jsonl) into this file.
    #[arg(long)]
    stats: Option<std::path::PathBuf>,
    /// Also draw the deformation signal beside the exact period into this PNG
    /// (rayleigh-oscillation).
    #[arg(long)]
    plot: Option<std::path::PathBuf>,
}

impl DropletArgs {
    fn params(&self, default_duration: f64) -> droplet::DropletParams {
        let base = droplet::DropletParams::default();
        droplet::DropletParams {
            radius: self.radius,
            sigma: self.sigma,
            resolution: self.resolution,
            sampling: self.sampling,
            dt: self.dt,
            duration: self.duration.unwrap_or(default_duration),
            epsilon: self.epsilon,
            tolerance: self.tolerance,
            transfer: self.transfer,
            volume_correction: self.volume_correction,
            ghost_fluid: !self.cell_free_surface,
            skin_pic_ratio: self.skin_pic_ratio,
            coupling: self.coupling,
            skin_inertia: self.skin_inertia.unwrap_or(base.skin_inertia),
            tension_damping: self.tension_damping.unwrap_or(base.tension_damping),
            viscosity: self.viscosity,
            max_capillary_ratio: self.max_capillary_ratio.unwrap_or(base.max_capillary_ratio),
            capillary_step: self.capillary_step.unwrap_or(base.capillary_step),
            transitions: !self.no_transitions,
            reseeding: self.reseeding,
            grid_viscosity: self.grid_viscosity.unwrap_or(base.grid_viscosity),
            skin_shift: self.skin_shift.unwrap_or(base.skin_shift),
            skin_hold: self.skin_hold.unwrap_or(base.skin_hold),
            skin_merge: self.skin_merge.unwrap_or(base.skin_merge),
            skin_cover: self.skin_cover.unwrap_or(base.skin_cover),
        }
    }
}

#[derive(Args)]
struct SphereArgs {
    /// Number of particles on the unit sphere.
    #[arg(long, default_value_t = 30_000)]
    particles: usize,
    /// MLS support radius h (on the unit sphere).
    #[arg(long, default_value_t = 0.1)]
    h: f64,
    /// Time step (s).
    #[arg(long, default_value_t = 1e-3)]
    dt: f64,
    /// End time (s).
    #[arg(long, default_value_t = 0.5)]
    t_end: f64,
    /// Polynomial basis.
    #[arg(long, value_enum, default_value_t = BasisKind::Quadratic)]
    basis: BasisKind,
    /// MLS weight.
    #[arg(long, value_enum, default_value_t = WeightKind::Paper)]
    weight: WeightKind,
    /// Metric terms of the Laplace–Beltrami (paper: dropped).
    #[arg(long, value_enum, default_value_t = MetricTerms::Dropped)]
    metric: MetricTerms,
    /// Frame refinements (0 = the paper's PCA frame).
    #[arg(long, default_value_t = 0)]
    refine: usize,
    /// Time integrator.
    #[arg(long, value_enum, default_value_t = Integrator::ForwardEuler)]
    integrator: Integrator,
    /// Skip the a-priori stability estimate (blow-up is still detected while stepping).
    #[arg(long)]
    skip_stability_check: bool,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// Per-step observer of a validation run: a progress bar on a terminal, and each step's
/// statistics appended to `stats` (one JSON object per line) when given.
/// A progress bar of steps on a terminal's stderr; none when stderr is not a terminal.
fn bar() -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(0);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40.cyan/blue} {pos}/{len} steps  {msg}  [{elapsed_precise} < {eta_precise}]",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    })
}

pub(super) struct Progress {
    bar: Option<indicatif::ProgressBar>,
    out: Option<std::io::BufWriter<std::fs::File>>,
    path: Option<std::path::PathBuf>,
    error: Option<std::io::Error>,
}

impl Progress {
    pub(super) fn new(stats: Option<&std::path::Path>) -> Result<Self> {
        let out = match stats {
            Some(p) => Some(std::io::BufWriter::new(std::fs::File::create(p).map_err(
                |e| anyhow::anyhow!("cannot create the stats file {}: {e}", p.display()),
            )?)),
            None => None,
        };
        let bar = bar();
        Ok(Self {
            bar,
            out,
            path: stats.map(|p| p.to_path_buf()),
            error: None,
        })
    }

    pub(super) fn step(&mut self, st: &codim::sim::StepStats, steps: u64) {
        if let Some(b) = &self.bar {
            b.set_length(steps);
            b.set_position(st.step);
            b.set_message(format!("{:.2} s/step", st.wall.total));
        }
        if let (Some(w), None) = (&mut self.out, &self.error) {
            use std::io::Write;
            let line = serde_json::to_string(st).map_err(std::io::Error::other);
            // Flushed every step, so a long or interrupted run can be watched and kept.
            if let Err(e) = line.and_then(|l| writeln!(w, "{l}").and_then(|_| w.flush())) {
                self.error = Some(e);
            }
        }
    }

    pub(super) fn finish(mut self) -> Result<()> {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
        if let Some(w) = &mut self.out {
            use std::io::Write;
            if let Err(e) = w.flush() {
                self.error.get_or_insert(e);
            }
        }
        match (self.error, &self.path) {
            (Some(e), Some(p)) => Err(anyhow::anyhow!("writing {}: {e}", p.display())),
            _ => Ok(()),
        }
    }
}

/// One panel, a validation's measured series (red) beside its exact answer (blue), into `png`.
pub(super) fn measured_and_exact(
    png: &std::path::Path,
    title: &str,
    (xlabel, ylabel): (&str, &str),
    (measured_name, measured): (&str, Vec<(f64, f64)>),
    (exact_name, exact): (&str, Vec<(f64, f64)>),
) -> Result<()> {
    use codim::viz::plot::RGBColor;
    codim::viz::plot::plot_lines(
        png,
        title,
        xlabel,
        ylabel,
        &[
            (measured_name, measured, RGBColor(200, 60, 40)),
            (exact_name, exact, RGBColor(40, 90, 200)),
        ],
    )
    .map_err(|e| anyhow::anyhow!("{}: {e}", png.display()))
}

/// Spread and height (mm) over time for each viscosity, beside the reference maximal spread.
fn plot_on_plane(png: &std::path::Path, all: &[droplet::OnPlane]) -> Result<()> {
    use codim::viz::plot::RGBColor;
    let palette = [
        RGBColor(200, 60, 40),
        RGBColor(40, 90, 200),
        RGBColor(40, 150, 60),
        RGBColor(150, 60, 170),
    ];
    let names: Vec<(String, String)> = all
        .iter()
        .map(|r| {
            let mu = 1e3 * r.viscosity;
            (
                format!("spread, μ = {mu} mPa·s"),
                format!("height, μ = {mu} mPa·s"),
            )
        })
        .collect();
    let mut lines = Vec::new();
    for (k, r) in all.iter().enumerate() {
        let c = palette[k % palette.len()];
        let spread = r.history.iter().map(|h| (h.0, 1e3 * h.2)).collect();
        let height = r.history.iter().map(|h| (h.0, 1e3 * h.1)).collect();
        lines.push((names[k].0.as_str(), spread, c));
        let light = RGBColor(c.0 / 2 + 127, c.1 / 2 + 127, c.2 / 2 + 127);
        lines.push((names[k].1.as_str(), height, light));
    }
    if let Some(r) = all.first() {
        let t1 = r.history.last().map_or(r.duration, |h| h.0);
        let s = 1e3 * r.spread_reference;
        lines.push((
            "0.9 We^1/4 R (largest spread, Clanet et al. 2004)",
            vec![(0.0, s), (t1, s)],
            RGBColor(0, 0, 0),
        ));
        let h = 1e3 * r.puddle_height;
        lines.push((
            "√(2σ/ρg) (90° puddle height)",
            vec![(0.0, h), (t1, h)],
            RGBColor(120, 120, 120),
        ));
    }
    let res = all.first().map_or(0, |r| r.resolution);
    codim::viz::plot::plot_lines(
        png,
        &format!("Droplet on plane, {res} cells across"),
        "time (s)",
        "mm",
        &lines,
    )
    .map_err(|e| anyhow::anyhow!("{}: {e}", png.display()))
}

pub fn run(a: ValidateArgs) -> Result<()> {
    match a.which {
        Which::DropletOnPlane(a) => on_plane(a),
        Which::DropletCollision(c) => collision(c),
        Which::YoungLaplace(d) => young_laplace(d),
        Which::RayleighOscillation(d) => rayleigh(d),
        Which::SphereDiffusion(s) => sphere(s),
        Which::SphereDeformation(d) => deformation(d),
        Which::TaylorCulick(c) => culick(c),
        Which::BurstingBubble(b) => burst(b),
        Which::FilamentBreakup(b) => filament(b),
        Which::Catenoid(c) => catenoid_run(c),
        Which::WaterBell(b) => bell(b),
        Which::WaterBellGravity(b) => super::validate_bell::run(b),
        Which::FluidChain(c) => chain(c),
        Which::FluidPolygon(p) => super::validate_polygon::run(p),
        Which::Dripping(d) => drip(d),
        Which::WeakTension(w) => super::validate_weak::run(w),
    }
}

#[derive(Args)]
struct DripArgs {
    /// Nozzle radius a (m).
    #[arg(long, default_value_t = 0.004)]
    jet_radius: f64,
    /// Exit speed U₀ (m/s).
    #[arg(long, default_value_t = 0.07)]
    speed: f64,
    /// The nozzle's height above the open floor (m).
    #[arg(long, default_value_t = 0.1)]
    fall: f64,
    /// Surface tension σ (N/m).
    #[arg(long, default_value_t = 0.03)]
    sigma: f64,
    /// Gravity g (m/s²), downwards.
    #[arg(long, default_value_t = 9.81)]
    gravity: f64,
    /// Grid cell Δx (m), also the MLS support h.
    #[arg(long, default_value_t = 1e-3)]
    cell: f64,
    /// Particles per cell edge.
    #[arg(long, default_value_t = 3)]
    sampling: usize,
    /// Time step (s).
    #[arg(long, default_value_t = 2.5e-3)]
    dt: f64,
    /// Simulated time (s).
    #[arg(long, default_value_t = 0.8)]
    duration: f64,
    /// numerics.max_film_courant (inf: unchecked). The free films here are spray thrown off
    /// the jet; unchecked, the run blew up in its 17th step.
    #[arg(long, default_value_t = 1.0)]
    max_film_courant: f64,
    #[command(flatten)]
    release: SkinRelease,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
    /// Write every step's statistics (as `codim run`'s stats.jsonl) into this file.
    #[arg(long)]
    stats: Option<std::path::PathBuf>,
    /// Also draw each pinch-off's spacing against 9.01 R down the jet into this PNG.
    #[arg(long)]
    plot: Option<std::path::PathBuf>,
}

fn drip(a: DripArgs) -> Result<()> {
    let p = dripping::Params {
        jet_radius: a.jet_radius,
        speed: a.speed,
        fall: a.fall,
        sigma: a.sigma,
        cell: a.cell,
        sampling: a.sampling,
        dt: a.dt,
        duration: a.duration,
        gravity: a.gravity,
        max_film_courant: a.max_film_courant,
        skin_release: a.release.skin_release,
    };
    if let Some(why) = p.invalid() {
        anyhow::bail!(why);
    }
    let mut pr = Progress::new(a.stats.as_deref())?;
    let r = dripping::run(&p, &mut |st, n| pr.step(st, n))?;
    pr.finish()?;
    if let Some(png) = &a.plot {
        plot_drip(png, &r)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        print_drip(&p, &r);
    }
    Ok(())
}

/// The dripping summary: the run, the local jet at the break, the drops at the plane, the
/// pinch-offs (the check) and the wave.
fn print_drip(p: &dripping::Params, r: &dripping::Report) {
    println!(
        "dripping: a jet of radius {} m at {} m/s from {} m up, σ = {} N/m, g = {} m/s², Δx = {} m, sampling {}, Δt = {} s, {} s",
        p.jet_radius, p.speed, p.fall, p.sigma, p.gravity, p.cell, p.sampling, p.dt, p.duration
    );
    match r.breakup {
        Some(b) => println!(
            "  the jet breaks {:.1} mm below the nozzle (± {:.1} mm over the steps), where it falls at {:.3} m/s: R = √(Q/(πU)) = {:.2} mm (its mean section {:.2} mm, a free fall {:.2} mm)",
            1e3 * b.depth,
            1e3 * b.spread,
            b.speed,
            1e3 * b.radius,
            1e3 * b.area_radius,
            1e3 * b.free_fall_radius
        ),
        None => println!("  no drop reached the counting plane: the jet did not break in the box (a longer run, or a taller box with --fall)"),
    }
    print_drops(r);
    print_pinches(r);
    print_wave(p, r);
    println!(
        "  smaller pieces (satellites, spray) that crossed the plane: {}, {:.2} mm³",
        r.small_pieces,
        1e9 * r.small_volume
    );
    if r.floor_steps > 0 {
        println!(
            "  the jet reached the floor unbroken in {} steps (no pinch counted there)",
            r.floor_steps
        );
    }
    println!(
        "  particles at the end (volume, sheet, rim, droplet) {:?}; {:.3} s per step",
        r.particles, r.seconds_per_step
    );
}

/// Each drop that crossed the plane and their mean `λ/R`.
fn print_drops(r: &dripping::Report) {
    for (k, (d, l)) in r.drops.iter().zip(&r.spacings).enumerate() {
        println!(
            "  drop {}: t = {:.4} s, {:.2} mm³ at {:.3} m/s: λ = V/(πR²) = {:.2} mm{}",
            k + 1,
            d.t,
            1e9 * d.volume,
            d.speed,
            1e3 * l,
            r.breakup
                .map(|b| format!(" = {:.2} R", l / b.radius))
                .unwrap_or_default()
        );
    }
    match (r.ratio, r.error) {
        (Some(x), Some(e)) => println!(
            "  λ/R over the drops at the plane 2–{}: {x:.2} against Rayleigh's {} ({:+.1}%)",
            r.drops.len().min(dripping::FIRST_DROPS + 1),
            dripping::RAYLEIGH_SPACING,
            100.0 * e
        ),
        _ => println!("  {} drop(s): no spacing measured", r.drops.len()),
    }
}

/// Each pinch-off and the check, their mean `λ/R`.
fn print_pinches(r: &dripping::Report) {
    for (k, (q, x)) in r.pinches.iter().zip(&r.pinch_ratio).enumerate() {
        println!(
            "  pinch-off {}: t = {:.4} s, {:.1} mm below the nozzle, {:.2} mm³ (+ {:.2} mm³ of satellites){}",
            k + 1,
            q.t,
            1e3 * q.depth,
            1e9 * q.volume,
            1e9 * q.satellites,
            x.map(|x| format!(": λ = V/(πR²) = {x:.2} R")).unwrap_or_default()
        );
    }
    match (r.pinch_mean, r.pinch_error) {
        (Some(x), Some(e)) => println!(
            "  λ/R over pinch-offs 2–{}: {x:.2} against Rayleigh's {} ({:+.1}%): the check",
            r.pinches.len().min(dripping::FIRST_DROPS + 1),
            dripping::RAYLEIGH_SPACING,
            100.0 * e
        ),
        _ => println!("  {} pinch-off(s): no spacing measured", r.pinches.len()),
    }
}

/// The varicose wave above the tip.
fn print_wave(p: &dripping::Params, r: &dripping::Report) {
    match (r.wave, r.wave_error) {
        (Some(w), Some(e)) => println!(
            "  the varicose wave on the {} mm of jet above its tip (mean middle {:.1} mm down, R = {:.2} mm, {} steps): λ = {:.2} mm = {:.2} R ({:+.1}% against {})",
            dripping::WAVE_CELLS as f64 * 1e3 * p.cell,
            1e3 * w.depth,
            1e3 * w.radius,
            w.steps,
            1e3 * w.wavelength,
            w.ratio(),
            100.0 * e,
            dripping::RAYLEIGH_SPACING
        ),
        _ => println!("  no varicose wave measured on the jet (too short above its tip, or no peak in its autocorrelation)"),
    }
}

/// The jet's radius down its length (from the flux at its measured speed, and of a free fall)
/// beside each drop's `λ/9.01` at the breakup depth: a drop of Rayleigh's wave lies on the
/// first curve there.
fn plot_drip(png: &std::path::Path, r: &dripping::Report) -> Result<()> {
    use codim::viz::plot::RGBColor;
    let p = &r.params;
    let measured: Vec<(f64, f64)> = r
        .profile
        .iter()
        .filter(|s| s.speed > 0.0)
        .map(|s| (1e3 * s.depth, 1e3 * p.flux_radius(s.speed)))
        .collect();
    let free: Vec<(f64, f64)> = measured
        .iter()
        .map(|&(d, _)| (d, 1e3 * p.free_fall_radius(1e-3 * d)))
        .collect();
    let mut lines = vec![
        (
            "R = √(Q/(πU)), U the jet's measured speed",
            measured,
            RGBColor(40, 90, 200),
        ),
        ("R of a free fall", free, RGBColor(150, 150, 150)),
    ];
    // Each pinch-off after the first as a short tick at its depth: its λ/9.01.
    for q in r.pinches.iter().skip(1) {
        let Some(rq) = dripping::local_radius(p, &r.profile, q.depth) else {
            continue;
        };
        let l = q.volume / (std::f64::consts::PI * rq * rq);
        let (d, y) = (1e3 * q.depth, 1e3 * l / dripping::RAYLEIGH_SPACING);
        lines.push(("", vec![(d - 0.6, y), (d + 0.6, y)], RGBColor(200, 60, 40)));
    }
    if let Some(w) = r.wave {
        let (d, y) = (
            1e3 * w.depth,
            1e3 * w.wavelength / dripping::RAYLEIGH_SPACING,
        );
        lines.push(("", vec![(d - 1.5, y), (d + 1.5, y)], RGBColor(40, 160, 60)));
    }
    codim::viz::plot::plot_lines(
        png,
        &format!(
            "Dripping jet, a = {} mm, Δx = {} mm; red: pinch-offs' λ/9.01{}",
            1e3 * p.jet_radius,
            1e3 * p.cell,
            if r.wave.is_some() {
                ", green: the wave's"
            } else {
                ""
            }
        ),
        "depth below the nozzle (mm)",
        "radius (mm)",
        &lines,
    )
    .map_err(|e| anyhow::anyhow!("{}: {e}", png.display()))
}

#[derive(Args)]
struct ChainArgs {
    /// Jet radius a (m).
    #[arg(long, default_value_t = 0.003)]
    jet_radius: f64,
    /// Jet speed U (m/s).
    #[arg(long, default_value_t = 0.33)]
    speed: f64,
    /// Distance of each nozzle from the meeting point (m).
    #[arg(long, default_value_t = 0.006)]
    gap: f64,
    /// Surface tension σ (N/m).
    #[arg(long, default_value_t = 0.045)]
    sigma: f64,
    /// Grid cell Δx (m), also the MLS support h.
    #[arg(long, default_value_t = 1e-3)]
    cell: f64,
    /// Particles per cell edge.
    #[arg(long, default_value_t = 3)]
    sampling: usize,
    /// Time step (s).
    #[arg(long, default_value_t = 1e-3)]
    dt: f64,
    /// Simulated time (s).
    #[arg(long, default_value_t = 0.08)]
    duration: f64,
    /// How far the box reaches below the meeting point (m); default 2.5 gap + 4a, enough for
    /// the first link. The next link needs about 0.05 (and --duration 0.2).
    #[arg(long)]
    depth: Option<f64>,
    #[command(flatten)]
    release: SkinRelease,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
    /// Write every step's statistics (as `codim run`'s stats.jsonl) into this file.
    #[arg(long)]
    stats: Option<std::path::PathBuf>,
    /// Also draw the chain's spread along x and along z down its length into this PNG.
    #[arg(long)]
    plot: Option<std::path::PathBuf>,
}

/// `--skin-release`, shared by the jet validations.
#[derive(Args)]
pub(super) struct SkinRelease {
    /// numerics.skin_release: a skin with no volume particle within this many h becomes free
    /// film (at 1 a falling jet sheds its leading face; see codim::validate::JET_SKIN_RELEASE).
    #[arg(long, default_value_t = codim::validate::JET_SKIN_RELEASE)]
    pub(super) skin_release: f64,
}

/// Refuse parameters a validation cannot measure with: the first of `flags` that is not a
/// finite number above 0, or the length `(flag, len, cell, cells, what)` under `cells` cells.
pub(super) fn refuse(
    flags: &[(&str, f64)],
    (flag, len, cell, cells, what): (&str, f64, f64, f64, &str),
) -> Result<()> {
    match codim::validate::not_positive(flags)
        .or_else(|| codim::validate::under_cells(flag, len, cell, cells, what))
    {
        Some(why) => anyhow::bail!(why),
        None => Ok(()),
    }
}

fn chain(a: ChainArgs) -> Result<()> {
    let p = fluid_chain::Params {
        jet_radius: a.jet_radius,
        speed: a.speed,
        gap: a.gap,
        sigma: a.sigma,
        cell: a.cell,
        sampling: a.sampling,
        dt: a.dt,
        duration: a.duration,
        depth: a.depth,
        skin_release: a.release.skin_release,
    };
    refuse(
        &[
            ("--jet-radius", p.jet_radius),
            ("--speed", p.speed),
            ("--gap", p.gap),
            ("--sigma", p.sigma),
            ("--cell", p.cell),
            ("--dt", p.dt),
            ("--duration", p.duration),
            ("--depth", p.depth.unwrap_or(1.0)),
        ],
        (
            "--jet-radius",
            p.jet_radius,
            p.cell,
            1.0,
            "the jets would not be seeded",
        ),
    )?;
    let mut pr = Progress::new(a.stats.as_deref())?;
    let r = fluid_chain::run(&p, &mut |st, n| pr.step(st, n))?;
    pr.finish()?;
    if let Some(png) = &a.plot {
        plot_chain(png, &p, &r.slices)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    println!(
        "fluid-chain link: jets a = {} m at {} m/s at 90° (We = ρU²a/σ = {:.1}), {} m from the meeting point, σ = {} N/m, Δx = {} m, sampling {}, Δt = {} s, {} s",
        p.jet_radius, p.speed, p.weber(), p.gap, p.sigma, p.cell, p.sampling, p.dt, p.duration
    );
    match (r.tilt, r.largest_tilt, r.aspect) {
        (Some(t), Some(m), Some(asp)) => println!(
            "  the sheet's fitted normal is {t:.1}° from x (0°: the sheet lies in the plane normal to the jets' plane), at most {m:.1}° over the last half; its spread along z over that along x {asp:.2}"
        ),
        _ => println!("  no sheet formed"),
    }
    for (k, l) in r.links.iter().enumerate() {
        println!(
            "  link {}: y = {:.1} … {:.1} mm, spread along {:.1}° from x, aspect up to {:.2}",
            k + 1,
            1e3 * l.top,
            1e3 * l.bottom,
            l.orientation,
            l.peak_aspect
        );
    }
    match r.turn {
        Some(t) => println!("  the second link is turned {t:.1}° from the first (Bush & Hasha: 90°)"),
        None => println!(
            "  {} link(s) over the last fifth of the run: no turn measured (a deeper box, --depth, and a longer run show the next)",
            r.links.len()
        ),
    }
    println!(
        "  particles at the end (volume, sheet, rim, droplet) {:?}; {:.3} s per step",
        r.particles, r.seconds_per_step
    );
    Ok(())
}

/// The root-mean-square spread along `x` and along `z` (mm) of each slice, against depth below
/// the meeting point (mm): the curves cross at each node.
fn plot_chain(
    png: &std::path::Path,
    p: &fluid_chain::Params,
    slices: &[fluid_chain::Slice],
) -> Result<()> {
    use codim::viz::plot::RGBColor;
    let spread = |k: usize| -> Vec<(f64, f64)> {
        slices
            .iter()
            .filter(|s| s.particles > 0)
            .map(|s| (-1e3 * s.y, 1e3 * (s.moment[k] / s.particles as f64).sqrt()))
            .collect()
    };
    codim::viz::plot::plot_lines(
        png,
        &format!(
            "Fluid chain: jets a = {} m at {} m/s at 90°, σ = {} N/m, Δx = {} m, sampling {}, last fifth of {} s",
            p.jet_radius, p.speed, p.sigma, p.cell, p.sampling, p.duration
        ),
        "depth below the meeting point (mm)",
        "rms spread (mm)",
        &[
            ("along x (in the jets' plane)", spread(0), RGBColor(200, 60, 40)),
            ("along z (across it)", spread(1), RGBColor(40, 90, 200)),
        ],
    )
    .map_err(|e| anyhow::anyhow!("{}: {e}", png.display()))
}

#[derive(Args)]
struct BellArgs {
    /// Jet radius a (m).
    #[arg(long, default_value_t = 0.005)]
    jet_radius: f64,
    /// Jet speed U (m/s).
    #[arg(long, default_value_t = 0.2)]
    speed: f64,
    /// Distance of each nozzle from the mid-plane (m).
    #[arg(long, default_value_t = 0.007)]
    gap: f64,
    /// Surface tension σ (N/m).
    #[arg(long, default_value_t = 0.03)]
    sigma: f64,
    /// Grid cell Δx (m), also the MLS support h.
    #[arg(long, default_value_t = 1e-3)]
    cell: f64,
    /// Particles per cell edge.
    #[arg(long, default_value_t = 3)]
    sampling: usize,
    /// Time step (s).
    #[arg(long, default_value_t = 1e-3)]
    dt: f64,
    /// Simulated time (s).
    #[arg(long, default_value_t = 0.3)]
    duration: f64,
    /// numerics.max_film_courant (inf: unchecked).
    #[arg(long, default_value_t = 1.0)]
    max_film_courant: f64,
    /// numerics.thin_volume: rule (b) of 0 → 1, a volume thinner than this share of h becomes
    /// film (0: off).
    #[arg(long, default_value_t = 0.0)]
    thin_volume: f64,
    #[command(flatten)]
    release: SkinRelease,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
    /// Write every step's statistics (as `codim run`'s stats.jsonl) into this file.
    #[arg(long)]
    stats: Option<std::path::PathBuf>,
    /// Also draw the sheet's edge over time against ρQU/(4πσ) into this PNG.
    #[arg(long)]
    plot: Option<std::path::PathBuf>,
}

fn bell(a: BellArgs) -> Result<()> {
    let p = water_bell::Params {
        jet_radius: a.jet_radius,
        speed: a.speed,
        gap: a.gap,
        sigma: a.sigma,
        cell: a.cell,
        sampling: a.sampling,
        dt: a.dt,
        duration: a.duration,
        max_film_courant: a.max_film_courant,
        thin_volume: a.thin_volume,
        skin_release: a.release.skin_release,
        ..water_bell::Params::default()
    };
    let mut pr = Progress::new(a.stats.as_deref())?;
    let r = water_bell::run(&p, &mut |st, n| pr.step(st, n))?;
    pr.finish()?;
    if let Some(png) = &a.plot {
        let edge: Vec<(f64, f64)> = r
            .samples
            .iter()
            .filter_map(|s| Some((s.t, 1e3 * s.edge?)))
            .collect();
        let flat = vec![
            (0.0, 1e3 * r.savart_radius),
            (p.duration, 1e3 * r.savart_radius),
        ];
        measured_and_exact(
            png,
            &format!(
                "Savart sheet: jets a = {} m at {} m/s, σ = {} N/m, Δx = {} m, sampling {}, Δt = {} s",
                p.jet_radius, p.speed, p.sigma, p.cell, p.sampling, p.dt
            ),
            ("time (s)", "sheet's edge (mm)"),
            ("99th percentile of the sheet's radius", edge),
            ("ρQU/(4πσ)", flat),
        )?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    let last = r.samples.last().map_or([0; 4], |s| s.particles);
    println!(
        "water-bell sheet: jets a = {} m at {} m/s, {} m from the mid-plane, σ = {} N/m, Δx = {} m, sampling {}, Δt = {} s, {} s",
        p.jet_radius, p.speed, p.gap, p.sigma, p.cell, p.sampling, p.dt, p.duration
    );
    match (r.edge, r.edge_error, r.edge_speed) {
        (Some(e), Some(err), Some(v)) => println!(
            "  sheet's edge over the last fifth {:.2} mm against ρQU/(4πσ) = {:.2} mm ({:+.1}%), still moving at {:.4} m/s",
            1e3 * e,
            1e3 * r.savart_radius,
            100.0 * err,
            v
        ),
        _ => println!("  the jets did not spread a sheet"),
    }
    if let Some(e) = r.final_edge {
        println!(
            "  at the end {:.2} mm ({:+.1}%)",
            1e3 * e,
            100.0 * (e / r.savart_radius - 1.0)
        );
    }
    println!(
        "  flux {:+.2}% of ρQt ({:.3e} kg left by the open faces); peak kinetic energy {:.3e} J",
        100.0 * r.flux_error,
        r.outflow,
        r.peak_kinetic_energy
    );
    println!(
        "  over the run: {} became film, {} captured, {} became rim, {} reversals; at most {} film substeps",
        r.transitions[0], r.transitions[1], r.transitions[2], r.transitions[3], r.most_film_substeps
    );
    println!(
        "  particles at the end (volume, sheet, rim, droplet) {:?}; {:.3} s per step",
        last, r.seconds_per_step
    );
    Ok(())
}

#[derive(Args)]
struct CatenoidArgs {
    /// Ring radius R (m).
    #[arg(long, default_value_t = 0.01)]
    ring_radius: f64,
    /// Each ring's speed along the axis (m/s).
    #[arg(long, default_value_t = 0.005)]
    speed: f64,
    /// Surface tension σ (N/m).
    #[arg(long, default_value_t = 0.015)]
    sigma: f64,
    /// Film thickness τ (m).
    #[arg(long, default_value_t = 1e-4)]
    thickness: f64,
    /// Grid cell Δx (m), also the MLS support h.
    #[arg(long, default_value_t = 1e-3)]
    cell: f64,
    /// Particles per cell edge.
    #[arg(long, default_value_t = 2)]
    sampling: usize,
    /// Time step (s).
    #[arg(long, default_value_t = 1e-3)]
    dt: f64,
    /// Print JSON instead of a summary.
    /// The rings' separation at the start, over R (the paper's scene: 0.75).
    #[arg(long, default_value_t = 0.6)]
    start: f64,
    /// End the film's rows a spacing inside the rings, as the paper's scene file does (at the
    /// paper's scale a row on the ring makes the film solve fall back to LU).
    #[arg(long)]
    inset: bool,
    #[arg(long)]
    json: bool,
    /// Write every step's statistics (as `codim run`'s stats.jsonl) into this file.
    #[arg(long)]
    stats: Option<std::path::PathBuf>,
    /// Also draw the neck against the catenoid into this PNG.
    #[arg(long)]
    plot: Option<std::path::PathBuf>,
}

fn catenoid_run(a: CatenoidArgs) -> Result<()> {
    if !(a.start > 0.0 && a.start < 1.3) {
        anyhow::bail!(
            "--start is {}; it must be a separation over R in (0, 1.3): the run draws the rings to 1.6 R and the catenoid folds at 1.3255 R",
            a.start
        );
    }
    let p = catenoid::Params {
        ring_radius: a.ring_radius,
        speed: a.speed,
        sigma: a.sigma,
        thickness: a.thickness,
        cell: a.cell,
        sampling: a.sampling,
        dt: a.dt,
        start: a.start,
        inset: a.inset,
    };
    if let Some(why) = p.invalid() {
        anyhow::bail!(why);
    }
    let mut pr = Progress::new(a.stats.as_deref())?;
    let r = catenoid::run(&p, &mut |st, n| pr.step(st, n))?;
    pr.finish()?;
    let rr = p.ring_radius;
    if let Some(png) = &a.plot {
        let neck: Vec<(f64, f64)> = r
            .samples
            .iter()
            .filter_map(|s| Some((s.separation / rr, s.neck? / rr)))
            .collect();
        let mut exact: Vec<(f64, f64)> = (0..200)
            .filter_map(|k| {
                let d = p.start + (catenoid::FOLD_SEPARATION - p.start) * k as f64 / 200.0;
                Some((d, catenoid::catenoid_neck(d * rr, rr)? / rr))
            })
            .collect();
        exact.push((catenoid::FOLD_SEPARATION, catenoid::FOLD_NECK));
        measured_and_exact(
            png,
            &format!(
                "catenoid: R = {} m, rings at ±{} m/s, Δx = {} m, sampling {}, Δt = {} s",
                rr, p.speed, p.cell, p.sampling, p.dt
            ),
            ("separation d / R", "neck a / R"),
            ("film's neck", neck),
            ("a cosh(d/2a) = R", exact),
        )?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    println!(
        "catenoid: R = {} m, rings at ±{} m/s, σ = {} N/m, τ = {} m, Δx = {} m, sampling {}, Δt = {} s, {} particles",
        rr, p.speed, p.sigma, p.thickness, p.cell, p.sampling, p.dt, r.particles
    );
    println!(
        "  neck against the catenoid: within {:.2}% from d = {:.2} R to 1.25 R, {:.2}% to 1.3 R",
        100.0 * r.neck_error.0,
        p.start + 0.2,
        100.0 * r.neck_error.1
    );
    match (r.collapse, r.collapse_error) {
        (Some(c), Some(e)) => println!(
            "  collapse (neck below a* = {:.4} R) at d = {c:.4} R against {:.4} R ({:+.2}%)",
            catenoid::FOLD_NECK,
            catenoid::FOLD_SEPARATION,
            100.0 * e
        ),
        _ => println!("  no collapse before d = 1.6 R"),
    }
    if let Some(pinch) = r.pinch {
        println!("  pinched (the neck within h of the axis, or no film at the mid-plane) at d = {pinch:.4} R");
    }
    println!(
        "  mass {:.6e} → {:.6e} kg; {:.3} s per step",
        r.mass.0, r.mass.1, r.seconds_per_step
    );
    Ok(())
}

fn on_plane(a: PlaneArgs) -> Result<()> {
    let mut all = Vec::new();
    let mut pr = Progress::new(a.stats.as_deref())?;
    for &mu in &a.viscosity {
        all.push(droplet::on_plane_observed(
            mu,
            a.resolution,
            a.duration,
            &mut |st, n| pr.step(st, n),
        )?);
    }
    pr.finish()?;
    if let Some(png) = &a.plot {
        plot_on_plane(png, &all)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&all)?);
    } else {
        for r in &all {
            let last = r.history.last().copied().unwrap_or_default();
            println!(
                "droplet-on-plane μ = {:.1e} Pa·s: {} cells across, {} particles, {:.3} s/step; at {:.3} s height {:.2} mm, contact spread {:.2} mm; mass change {:.1e}",
                r.viscosity, r.resolution, r.particles, r.seconds_per_step, last.0, 1e3 * last.1, 1e3 * last.2, r.mass_change
            );
            println!(
                "  impact {:.3} m/s (We {:.0}, Re {:.1e}); largest spread {:.1} mm against 0.9 We^1/4 R = {:.1} mm (Clanet et al. 2004); 90° puddle height {:.2} mm; {} volume + {} skin particles at the end",
                r.impact_speed, r.weber, r.reynolds, 1e3 * r.max_spread, 1e3 * r.spread_reference, 1e3 * r.puddle_height, r.volume_and_skin_end[0], r.volume_and_skin_end[1]
            );
        }
    }
    Ok(())
}

fn collision(c: CollisionArgs) -> Result<()> {
    let mut pr = Progress::new(c.stats.as_deref())?;
    let r = droplet::collision_observed(c.resolution, c.duration, c.tolerance, &mut |st, n| {
        pr.step(st, n)
    })?;
    pr.finish()?;
    if c.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "droplet-collision: {} cells across, {} s, {} particles, {:.3} s per step",
            r.resolution, r.duration, r.particles, r.seconds_per_step
        );
        println!("  mass change {:.3e} (relative)", r.mass_change);
        println!("  pieces at the end: {}", r.pieces);
        println!(
            "  end shape: second-moment anisotropy {:.2}%, skin radius spread {:.2}%",
            100.0 * r.anisotropy,
            100.0 * r.skin_radius_spread
        );
        println!(
            "  within 2% of a sphere (skin radius spread ≤ 2%): {}",
            if r.skin_radius_spread <= 0.02 {
                "yes"
            } else {
                "no"
            }
        );
        match r.mean_anisotropy_last_period {
            Some(a) => println!(
                "  anisotropy of the second moment averaged over the last {:.3} s (the merged drop's Rayleigh period): {:.2}%",
                r.merged_period,
                100.0 * a
            ),
            None => println!(
                "  (run shorter than the merged drop's Rayleigh period {:.3} s: no averaged shape)",
                r.merged_period
            ),
        }
        for (t, a, s) in &r.history {
            println!(
                "    t {t:.3} s: anisotropy {:.2}%, skin spread {:.2}%",
                100.0 * a,
                100.0 * s
            );
        }
    }
    Ok(())
}

fn young_laplace(d: DropletArgs) -> Result<()> {
    let mut pr = Progress::new(d.stats.as_deref())?;
    let r = droplet::young_laplace_observed(&d.params(0.15), &mut |st, n| pr.step(st, n))?;
    pr.finish()?;
    if d.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "young-laplace: R = {} m, σ = {} N/m, {} cells across, sampling {}, Δt = {} s, {} steps, {} particles",
            r.params.radius, r.params.sigma, r.params.resolution, r.params.sampling, r.params.dt, r.steps, r.particles
        );
        println!(
            "  pressure inside {:.4} Pa, 2σ/R = {:.4} Pa, error {:+.2}%",
            r.measured_pa,
            r.expected_pa,
            100.0 * r.relative_error
        );
        println!(
            "  largest spurious speed {:.3e} m/s over the run, {:.3e} m/s at the end",
            r.max_spurious_speed, r.final_max_speed
        );
        println!("  {:.3} s per step", r.seconds_per_step);
    }
    Ok(())
}

fn rayleigh(d: DropletArgs) -> Result<()> {
    let mut pr = Progress::new(d.stats.as_deref())?;
    let r = droplet::rayleigh_observed(&d.params(1.8), &mut |st, n| pr.step(st, n))?;
    pr.finish()?;
    if let Some(png) = &d.plot {
        let d0 = r.signal.first().map_or(0.0, |s| s.1);
        let w = std::f64::consts::TAU / r.expected_period;
        let exact: Vec<(f64, f64)> = r
            .signal
            .iter()
            .map(|&(t, _)| (t, d0 * (w * t).cos()))
            .collect();
        measured_and_exact(
            png,
            &format!(
                "Rayleigh l = 2 oscillation: {} cells across, sampling {}, dt {} s",
                r.params.resolution, r.params.sampling, r.params.dt
            ),
            ("time (s)", "d = <x²> − (<y²> + <z²>)/2 (m²)"),
            ("simulated", r.signal.clone()),
            ("undamped, exact period 2π/√(8σ/ρR³)", exact),
        )?;
    }
    if d.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        let p = &r.params;
        println!(
            "rayleigh-oscillation: R = {} m, σ = {} N/m, ε = {}, {} cells across, sampling {}, Δt = {} s, {} particles",
            p.radius, p.sigma, p.epsilon, p.resolution, p.sampling, p.dt, r.particles
        );
        match (r.measured_period, r.relative_error) {
            (Some(t), Some(e)) => println!(
                "  period {:.4} s, exact {:.4} s, error {:+.2}%",
                t,
                r.expected_period,
                100.0 * e
            ),
            _ => println!(
                "  no full period seen in {} s (exact period {:.4} s): run longer",
                p.duration, r.expected_period
            ),
        }
        if let Some(l) = r.amplitude_loss_per_period {
            println!("  amplitude lost per period {:.1}%", 100.0 * l);
        }
        if let (Some(g), Some(lamb)) = (r.damping_rate, r.lamb_rate) {
            println!(
                "  damping rate {g:.4} 1/s against Lamb's 5μ/(ρR²) = {lamb:.4} 1/s ({:+.1}%)",
                100.0 * (g - lamb) / lamb
            );
            if let Some(m) = r.viscous_mode {
                println!(
                    "  against the exact linear mode's {:.4} 1/s ({:+.1}%; period {:.4} s)",
                    m.rate,
                    100.0 * (g - m.rate) / m.rate,
                    std::f64::consts::TAU / m.omega
                );
            }
        }
        if let Some(d) = r.energy_drift_per_period {
            let e0 = r.energy.first().map_or(0.0, |e| e.total);
            println!(
                "  energy {e0:.6e} J at the start, drift {d:+.3e} J per period; skin particles {} → {}",
                r.skin_particles[0], r.skin_particles[1]
            );
        }
        println!(
            "  volume drift {:+.2}% (half-full cells), {:+.2}% (enclosed by the skin)",
            100.0 * r.volume_drift,
            100.0 * r.enclosed_volume_drift
        );
        println!("  {:.3} s per step", r.seconds_per_step);
    }
    Ok(())
}

fn culick(a: CulickArgs) -> Result<()> {
    let p = taylor_culick::Params {
        thickness: a.thickness,
        sigma: a.sigma,
        radius: a.radius,
        cell: a.cell,
        sampling: a.sampling,
        dt: a.dt,
        reach: a.reach,
        max_courant: a.max_courant,
        substep: !a.refuse,
        ..taylor_culick::Params::default()
    };
    refuse(
        &[
            ("--thickness", p.thickness),
            ("--sigma", p.sigma),
            ("--radius", p.radius),
            ("--cell", p.cell),
            ("--dt", p.dt),
        ],
        (
            "--radius",
            p.radius,
            p.cell,
            4.0,
            "no rim to follow across the film",
        ),
    )?;
    let mut pr = Progress::new(a.stats.as_deref())?;
    let r = taylor_culick::run(&p, &mut |st, n| pr.step(st, n))?;
    pr.finish()?;
    if let Some(png) = &a.plot {
        let rim: Vec<(f64, f64)> = r
            .samples
            .iter()
            .filter(|s| s.rim_radius > 0.0)
            .map(|s| (s.t, s.rim_radius))
            .collect();
        let line: Vec<(f64, f64)> = r
            .samples
            .iter()
            .map(|s| (s.t, p.radius - r.culick * s.t))
            .filter(|q| q.1 > 0.0)
            .collect();
        measured_and_exact(
            png,
            &format!(
                "Taylor–Culick: τ = {} m, σ = {} N/m, Δx = {} m, sampling {}, Δt = {} s",
                p.thickness, p.sigma, p.cell, p.sampling, p.dt
            ),
            ("time (s)", "distance from the axis (m)"),
            ("rim (mass-weighted mean)", rim),
            ("R − √(2σ/(ρτ)) t", line),
        )?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    println!(
        "taylor-culick: τ = {} m, σ = {} N/m, R = {} m, Δx = {} m, sampling {}, Δt = {} s, {} particles, rim Courant number V Δt / s = {:.2}",
        p.thickness, p.sigma, p.radius, p.cell, p.sampling, p.dt, r.particles, r.courant
    );
    match (r.rim_speed, r.relative_error, r.window) {
        (Some(v), Some(e), Some((t0, t1))) => println!(
            "  rim speed {v:.4} m/s against Culick's {:.4} m/s ({:+.2}%), from {t0:.4} s to {t1:.4} s; the rim particles' own {:.4} m/s",
            r.culick,
            100.0 * e,
            r.material_speed.unwrap_or(f64::NAN)
        ),
        _ => println!(
            "  no rim speed: the rim did not cross 0.8 R … 0.3 R in three steps or more (Culick's {:.4} m/s)",
            r.culick
        ),
    }
    println!(
        "  mass {:.6e} → {:.6e} kg; kinetic energy {:.2} of the surface energy released (Culick: 0.5); {:.3} s/step",
        r.mass.0, r.mass.1, r.kinetic_share, r.seconds_per_step
    );
    Ok(())
}

fn burst(a: BurstArgs) -> Result<()> {
    anyhow::ensure!(
        a.travel.is_finite() && a.travel > 0.0,
        "--travel is {}; it must be a finite number of R₀ > 0 (above 1/3 for a rim speed: the window ends there)",
        a.travel
    );
    let p = bursting_bubble::Params {
        thickness: a.thickness,
        sigma: a.sigma,
        radius: a.radius,
        hole: a.hole,
        cell: a.cell,
        sampling: a.sampling,
        dt: a.dt,
        max_courant: a.max_courant,
        travel: a.travel,
        gas: if a.no_gas {
            bursting_bubble::Gas::None
        } else {
            bursting_bubble::Gas::Held
        },
        ..bursting_bubble::Params::default()
    };
    refuse(
        &[
            ("--thickness", p.thickness),
            ("--sigma", p.sigma),
            ("--radius", p.radius),
            ("--hole", p.hole),
            ("--cell", p.cell),
            ("--dt", p.dt),
        ],
        (
            "--radius",
            p.radius,
            p.cell,
            4.0,
            "no sphere for the rim to run over",
        ),
    )?;
    let mut pr = Progress::new(a.stats.as_deref())?;
    let r = bursting_bubble::run(&p, &mut |st, n| pr.step(st, n))?;
    pr.finish()?;
    if let Some(png) = &a.plot {
        plot_burst(png, &p, &r)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        print_burst(&p, &r);
    }
    Ok(())
}

/// The rim's speed against the arc it travelled, beside the quasi-steady model.
fn plot_burst(
    png: &std::path::Path,
    p: &bursting_bubble::Params,
    r: &bursting_bubble::Report,
) -> Result<()> {
    let no_gas = p.gas == bursting_bubble::Gas::None;
    let rim = r.local_speeds();
    let last = rim.last().map_or(1.0, |q| q.0);
    let model: Vec<(f64, f64)> = (0..=100)
        .map(|k| k as f64 * last / 100.0)
        .map(|x| (x, r.quasi_steady_factor(x)))
        .collect();
    measured_and_exact(
        png,
        &format!(
            "Bursting bubble: R₀ = {} m, τ = {} m, σ = {} N/m, Δx = {} m, sampling {}, Δt = {} s{}",
            p.radius,
            p.thickness,
            p.sigma,
            p.cell,
            p.sampling,
            p.dt,
            if no_gas { ", no gas" } else { "" }
        ),
        (
            "arc travelled past the hole's edge, s / R₀",
            "rim speed over Culick's √(2σ/(ρτ))",
        ),
        ("rim (mass-weighted mean angle)", rim),
        (
            "quasi-steady: the film's bending and the rim's own tension",
            model,
        ),
    )
}

/// The bursting-bubble summary: the rim's speed against Culick's, the film, the gas, mass.
fn print_burst(p: &bursting_bubble::Params, r: &bursting_bubble::Report) {
    let no_gas = p.gas == bursting_bubble::Gas::None;
    println!(
        "bursting-bubble: R₀ = {} m, hole {} m, τ = {} m, σ = {} N/m, Δx = {} m, sampling {}, Δt = {} s, {} particles, rim Courant number {:.2}, gas {}",
        p.radius,
        p.hole,
        p.thickness,
        p.sigma,
        p.cell,
        p.sampling,
        p.dt,
        r.particles,
        r.courant,
        if no_gas { "none" } else { "held" }
    );
    match (r.rim_speed, r.relative_error, r.window) {
        (Some(v), Some(e), Some((t0, t1))) => println!(
            "  rim speed {v:.4} m/s over the sphere against Culick's {:.4} m/s ({:+.2}%), from {t0:.4} s to {t1:.4} s",
            r.culick,
            100.0 * e
        ),
        _ => println!(
            "  no rim speed: the rim did not travel from 2h to R₀/3 past the hole's edge in three steps or more (Culick's {:.4} m/s)",
            r.culick
        ),
    }
    if let (Some(t), Some(v)) = (r.thickness_ahead, r.culick_ahead) {
        println!("  film ahead of the rim {t:.4e} m thick (Culick's speed there {v:.4} m/s)");
    }
    println!(
        "  film's mean radius {:.4} → {:.4} mm over the window",
        1e3 * r.film_radius.0,
        1e3 * r.film_radius.1
    );
    if let Some((dp, laplace)) = r.gas_pressure {
        println!("  held gas: {dp:.3} Pa against the intact bubble's 4σ/R₀ = {laplace:.3} Pa");
    }
    println!(
        "  mass {:.6e} → {:.6e} kg; {:.3} s/step",
        r.mass.0, r.mass.1, r.seconds_per_step
    );
}

fn deformation(a: DeformationArgs) -> Result<()> {
    let p = sphere_deformation::Params {
        particles: a.particles,
        radius: a.radius,
        period: a.period,
        reversal: match a.reversal {
            Reversal::Step => sphere_deformation::Reversal::Step,
            Reversal::Cosine => sphere_deformation::Reversal::Cosine,
        },
        dt: a.dt,
        h_factor: a.h_factor,
        remove: a.remove,
        reseeding: !a.no_reseeding,
    };
    let bar = bar();
    let r = sphere_deformation::run(&p, &mut |s, n| {
        if let Some(b) = &bar {
            b.set_length(n as u64);
            b.inc(1);
            b.set_message(format!("{} particles", s.particles));
        }
    })?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    if let Some(png) = &a.plot {
        let counts: Vec<(f64, f64)> = r
            .samples
            .iter()
            .map(|s| (s.t, s.particles as f64))
            .collect();
        let dense: Vec<(f64, f64)> = r
            .samples
            .iter()
            .map(|s| (s.t, r.start as f64 * s.area_ratio))
            .collect();
        measured_and_exact(
            png,
            &format!(
                "sphere deformation: N = {}, h = {:.2}·spacing, δ = {}h, Δt = {} s, T = {} s",
                p.particles, p.h_factor, p.remove, p.dt, p.period
            ),
            ("time (s)", "particles"),
            ("particles", counts),
            ("start count × area of the exact surface / its start", dense),
        )?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "sphere deformation: R = {} m, T = {} s ({:?} reversal), Δt = {} s, h = {:.3e} m ({}·spacing), δ = {}h, reseeding {}",
            p.radius, p.period, p.reversal, p.dt, r.h, p.h_factor, p.remove, if p.reseeding { "on" } else { "off" }
        );
        println!(
            "  particles: {} at the start, {} at T/2, {} at the end (most {})",
            r.start, r.stretched, r.end, r.most
        );
        println!(
            "  at T/2: exact surface's area ×{:.3} (constant density: {:.0} particles); largest hole {:.3}h, smallest spacing {:.3}h",
            r.stretch, r.start as f64 * r.stretch, r.stretched_hole, r.stretched_min_spacing
        );
        println!(
            "  at the end, in units of h: shape error max {:.4}, rms {:.4}; smallest spacing {:.3} (start {:.3}); largest hole {:.3} (start {:.3})",
            r.shape_error, r.shape_rms, r.min_spacing, r.start_min_spacing, r.largest_hole, r.start_largest_hole
        );
        println!(
            "  mass {:.12} → {:.12}; wall time: advection {:.2} s, reseeding {:.2} s",
            r.mass.0, r.mass.1, r.advect_seconds, r.reseed_seconds
        );
    }
    Ok(())
}

fn sphere(s: SphereArgs) -> Result<()> {
    let p = sphere_diffusion::Params {
        particles: s.particles,
        h: s.h,
        dt: s.dt,
        t_end: s.t_end,
        basis: s.basis,
        weight: s.weight,
        metric: s.metric,
        refine: s.refine,
        integrator: s.integrator,
        skip_stability_check: s.skip_stability_check,
    };
    let r = sphere_diffusion::run(&p)?;
    if s.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!("sphere diffusion: N = {}, h = {}, dt = {}, t = {}, {} steps, {:.1} neighbours/particle",
            p.particles, p.h, p.dt, p.t_end, r.steps, r.mean_neighbors);
        println!(
            "  basis {:?}, weight {:?}, metric {:?}, refine {}, integrator {:?}",
            p.basis, p.weight, p.metric, p.refine, p.integrator
        );
        println!("  {:<10} {:>12} {:>12}", "error", "max", "L1 (mean)");
        for (n, e) in [
            ("total", r.total),
            ("spatial", r.spatial),
            ("temporal", r.temporal),
        ] {
            println!("  {:<10} {:>12.3e} {:>12.3e}", n, e.max, e.l1);
        }
        if let Some(g) = r.growth {
            println!("  step-map growth estimate {g:.6} (stable if <= 1)");
        }
        println!("  fits: {:?}", r.fits);
        println!(
            "  wall time: operator build {:.3} s, stepping {:.3} s",
            r.build_seconds, r.step_seconds
        );
        if r.solver_iterations > 0 {
            println!(
                "  implicit solves: {} BiCGSTAB iterations in all",
                r.solver_iterations
            );
        }
    }
    Ok(())
}

fn filament(a: BreakupArgs) -> Result<()> {
    let p = filament_breakup::Params {
        radius: a.radius,
        sigma: a.sigma,
        cell: a.cell,
        sampling: a.sampling,
        dt: a.dt,
        amplitude: a.amplitude,
        length: a.length,
        seed: a.seed,
        t_max: a.t_max,
        ..filament_breakup::Params::default()
    };
    let mut pr = Progress::new(a.stats.as_deref())?;
    let mut growth = Vec::new();
    for &x in &a.waves {
        growth.push(filament_breakup::growth(&p, x, &mut |st, n| {
            pr.step(st, n)
        })?);
    }
    let breakup = if a.length > 0.0 {
        Some(filament_breakup::breakup(&p, &mut |st, n| pr.step(st, n))?)
    } else {
        None
    };
    pr.finish()?;
    if let (Some(png), false) = (&a.plot, growth.is_empty()) {
        plot_growth(png, &p, &growth)?;
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "params": p,
                "capillary_time": p.capillary_time(),
                "growth": growth,
                "breakup": breakup,
            }))?
        );
        return Ok(());
    }
    print_filament(&p, &growth, breakup.as_ref());
    Ok(())
}

/// The measured growth rates beside Rayleigh's and the slender jet's curves, into `png`.
fn plot_growth(
    png: &std::path::Path,
    p: &filament_breakup::Params,
    growth: &[filament_breakup::Growth],
) -> Result<()> {
    let tc = p.capillary_time();
    let curve = |f: &dyn Fn(f64) -> f64| -> Vec<(f64, f64)> {
        (1..100)
            .map(|k| 0.01 * f64::from(k))
            .map(|x| (x, f(x) * tc))
            .collect()
    };
    let measured: Vec<(f64, f64)> = growth
        .iter()
        .filter_map(|g| g.measured.map(|m| (g.x, m * tc)))
        .collect();
    use codim::viz::plot::RGBColor;
    codim::viz::plot::plot_lines(
        png,
        &format!(
            "Rayleigh–Plateau: r₀ = {} m, σ = {} N/m, spacing r₀/{:.1}, Δt = {} s",
            p.radius,
            p.sigma,
            p.radius * p.sampling as f64 / p.cell,
            p.dt
        ),
        "x = k r₀",
        "growth rate ω √(ρr₀³/σ)",
        &[
            (
                "particles (filament pressure)",
                measured,
                RGBColor(200, 60, 40),
            ),
            (
                "Rayleigh 1879 (inviscid)",
                curve(&|x| p.rayleigh(x)),
                RGBColor(40, 90, 200),
            ),
            (
                "slender jet",
                curve(&|x| p.slender(x)),
                RGBColor(120, 120, 120),
            ),
        ],
    )
    .map_err(|e| anyhow::anyhow!("{}: {e}", png.display()))
}

/// The summary of the growth runs and the breakup run.
fn print_filament(
    p: &filament_breakup::Params,
    growth: &[filament_breakup::Growth],
    breakup: Option<&filament_breakup::Breakup>,
) {
    println!(
        "filament-breakup: r₀ = {} m, σ = {} N/m, Δx = {} m, sampling {}, Δt = {} s, ε = {}, capillary time √(ρr₀³/σ) = {:.3e} s",
        p.radius, p.sigma, p.cell, p.sampling, p.dt, p.amplitude, p.capillary_time()
    );
    for g in growth {
        match (g.measured, g.error_rayleigh, g.error_slender) {
            (Some(m), er, es) => println!(
                "  x = {:.2}: growth {:.2}/s, Rayleigh {:.2}/s ({}), slender jet {:.2}/s ({}); {} particles, energy gain {:+.2}%",
                g.x,
                m,
                g.rayleigh,
                er.map_or("-".into(), |e| format!("{:+.1}%", 100.0 * e)),
                g.slender,
                es.map_or("-".into(), |e| format!("{:+.1}%", 100.0 * e)),
                g.particles,
                100.0 * g.energy_gain
            ),
            (None, ..) => println!("  x = {:.2}: no growth window (Rayleigh {:.2}/s)", g.x, g.rayleigh),
        }
    }
    if let Some(b) = breakup {
        println!(
            "  breakup of {} m ({} particles): first pinch at {}, end {:.4} s; {} drops ({:.1} expected at λ* = 9.02 r₀), {} satellites, {} filament particles left; drop spacing {} λ*",
            p.length,
            b.particles,
            b.first_pinch.map_or("never".into(), |t| format!("{t:.4} s")),
            b.end,
            b.drops,
            b.expected_drops,
            b.satellites,
            b.filament_left,
            b.spacing_ratio.map_or("-".into(), |r| format!("{r:.2}"))
        );
        println!(
            "  mass {:.6e} → {:.6e} kg; energy {:.4e} J at the start, at most {:.4e}, {:.4e} at the end; {:.4} s/step",
            b.mass.0, b.mass.1, b.energy.0, b.energy.1, b.energy.2, b.seconds_per_step
        );
    }
}
