//! One time step as a pipeline of stages (paper Alg. 1), each a [`Stage`] over one
//! [`StepContext`].
//!
//! The built-in order, with the paper's step numbers:
//!
//! | stage | module | Alg. 1 | runs when |
//! |---|---|---|---|
//! | [`StageId::Emit`] | [`emit`] | (sources) | the scene has jets |
//! | [`StageId::Transitions`] | [`transitions`] | 2 | `transitions` with codim-1/2 forces |
//! | [`StageId::Reseeding`] | [`reseed`] | 3 | `reseeding` with codim-1/2 forces |
//! | [`StageId::BodyForces`] | [`body_forces`] | 4 | codim-1/2 forces are on |
//! | [`StageId::ToGrid`] | [`to_grid`] | 4–5 | always (skipped while no particle is on the grid) |
//! | [`StageId::Viscosity`] | [`viscosity`] | 6 | `viscosity` |
//! | [`StageId::Forces`] | [`forces`] | 7 (`f̄`, `L̄`) | codim-1/2 forces are on |
//! | [`StageId::Couple`] | [`couple`] | 7 | always |
//! | [`StageId::ToParticles`] | [`advect`] | 8 | always |
//! | [`StageId::Advect`] | [`advect`] | 1 (of the next step) | always |
//!
//! Before the stages run, the simulation checks the free films' capillary limit
//! ([`capillary`]) and, above it, runs the whole pipeline `k` times at `Δt / k`.
//!
//! Data flows one way: particles → operators (MLS stencils, areas) → assembly (`f̄`, `L̄`,
//! the coupled system) → solver → particles. A stage reads what earlier stages left in the
//! context and writes only its own outputs; the particles are written by the stages that own
//! a velocity or position update (body forces, viscosity, advection) and by transitions. A
//! disabled effect's stage is not in the pipeline, so it builds nothing and costs nothing.
//!
//! Error contract: a stage returns a [`StepError`] before it leaves a half-done update; the
//! simulation restores the particles and the transfer state it saved before the step, so a
//! failed step leaves everything as it was (no gravity applied twice).

pub mod advect;
pub mod body_forces;
pub mod capillary;
pub mod couple;
pub mod emit;
pub mod enclosed_gas;
pub mod energy;
pub mod filament;
pub mod forces;
pub mod outflow;
pub mod reseed;
pub mod skin_hold;
pub mod stats;
pub mod to_grid;
pub mod transitions;
pub mod viscosity;

pub use crate::transitions::{CodimChange, REVERSAL_STEPS};
pub use energy::Energy;
pub use stats::{EffectStats, SolverReuse, SolverStats, StepStats, Wall};

use crate::coupling::{Coupling, CouplingError, CouplingReport};
use crate::forces::{Force, ForceError, SurfaceSystem};
use crate::grid::backend::remap_transfer_state_edited;
use crate::grid::projection::SolidPhi;
use crate::grid::FluidBackend;
use crate::mls::BasisKind;
use crate::particles::{Codim, EditError, EditReport, Insertion, Particles, Removal};
use crate::scene::format::FreeSurface;
use crate::solver::{LinearSolver, SolveError};
use nalgebra::Vector3;

/// Why a step failed. The step is not taken: the simulation restores the state it had.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    /// A linear solve of the volume (projection, grid viscosity) failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// The codim-1/2 forces could not be built or their viscosity solve failed.
    #[error("the codim-1/2 forces: {0}")]
    Force(#[from] ForceError),
    /// The coupled solve failed.
    #[error("the coupled solve: {0}")]
    Coupling(#[from] CouplingError),
    /// The state became non-finite.
    #[error("the state became non-finite; try a smaller time.dt or numerics.max_cfl")]
    NonFinite,
    /// A free film's capillary Courant number `Δt √(2σ/m_p)` is above
    /// `numerics.max_film_courant` ([`capillary`]).
    #[error("free film particle {particle} (mass {mass:.3e} kg) would cross {courant:.2} film spacings per step at Culick's speed (Δt √(2σ/m) above numerics.max_film_courant = {allowed}; its rim runs 6–11% slow at 1.1–1.55). {}", capillary::advice(*substeps, *largest))]
    FilmCourant {
        /// The particle (index at the step's start).
        particle: usize,
        /// Its mass (kg).
        mass: f64,
        /// Its capillary Courant number.
        courant: f64,
        /// `numerics.max_film_courant`.
        allowed: f64,
        /// The largest Δt within it (s).
        largest: f64,
        /// The substeps it would need, when substepping was asked for.
        substeps: Option<f64>,
    },
    /// A free filament particle's spacing wave `ω Δt` is above `numerics.max_filament_wave`
    /// ([`capillary`]).
    #[error("free filament particle {particle} (mass {mass:.3e} kg) has a spacing wave of ω Δt = {omega_dt:.2}, above numerics.max_filament_wave = {allowed}. {}", capillary::advice(*substeps, *largest).replace("numerics.max_film_courant", "numerics.max_filament_wave").replace("the film is too thin (or its particles too light)", "the filament is too thin or finely spaced").replace("the film stays", "the filament stays"))]
    FilamentWave {
        /// The particle (index at the step's start).
        particle: usize,
        /// Its mass (kg).
        mass: f64,
        /// Its `ω Δt`.
        omega_dt: f64,
        /// `numerics.max_filament_wave`.
        allowed: f64,
        /// The largest Δt within it (s).
        largest: f64,
        /// The substeps it would need, when substepping was asked for.
        substeps: Option<f64>,
    },
    /// A stage of the user's failed.
    #[error("stage {stage}: {message}")]
    Stage {
        /// The stage.
        stage: &'static str,
        /// What happened.
        message: String,
    },
}

/// The codim-1/2 side's settings (present when codim-1/2 forces are on).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceConfig {
    /// MLS support radius `h` (m; the scenes use `h = Δx`).
    pub h: f64,
    /// MLS basis.
    pub basis: BasisKind,
}

/// What the stages read of the scene, typed.
#[derive(Debug, Clone, PartialEq)]
pub struct StepConfig {
    /// Time step Δt (s).
    pub dt: f64,
    /// Rest density ρ (kg/m³).
    pub density: f64,
    /// Gravity (m/s²), when enabled.
    pub gravity: Option<Vector3<f64>>,
    /// Largest CFL number per advection substep.
    pub max_cfl: f64,
    /// Volume correction stiffness κ, when on.
    pub volume_correction: Option<f64>,
    /// Kinematic viscosity ν (m²/s) of the grid, when viscosity is enabled.
    pub grid_viscosity: Option<f64>,
    /// Codim-1/2 forces, when on. Then the grid carries the codim-0 particles only, and the
    /// codim-1/2 particles move with their own solved velocity (or, for a volume's skin, the
    /// grid's); without, the grid carries every particle.
    pub surface: Option<SurfaceConfig>,
    /// Where the coupled solve puts a volume's free surface.
    pub free_surface: FreeSurface,
    /// PIC share of a volume skin's velocity update (1 = PIC; below 1 blends in the grid's
    /// change through the solve, FLIP style).
    pub skin_pic_ratio: f64,
    /// Share of a volume skin particle's mass in the coupled rows, in (0, 1]
    /// (`numerics.skin_inertia`).
    pub skin_inertia: f64,
    /// Damping δ of the semi-implicit tension, in [0, 1] (`numerics.tension_damping`): the
    /// coupled forces are taken at `xⁿ + Δt (uⁿ⁺¹ − (1 − δ) u**)`.
    pub tension_damping: f64,
    /// Tangential redistribution of an immersed skin per step, as a share β of the support
    /// `h` (`numerics.skin_shift`; 0 = off): see [`advect::tangential_shift`].
    pub skin_shift: f64,
    /// Share κ of the Newton step that holds an immersed skin on its volume's boundary
    /// (`numerics.skin_hold`; 0 = off): see [`skin_hold`].
    pub skin_hold: f64,
    /// Sample spacing `s = Δx / sampling` (m): the hold's largest move is `s/4`
    /// ([`skin_hold`]).
    pub spacing: f64,
    /// The fill of its volume at which the hold keeps an immersed skin ([`skin_hold`]): the
    /// seeded skin's, else a flat surface's `c(s/(2h))`.
    pub skin_fill: f64,
    /// A free filament's own pressure along it (effect `filament-pressure`,
    /// [`crate::forces::filament`]): the solve keeps only its change across the filament.
    pub filament_pressure: bool,
    /// The grid carries a volume's skin as part of the volume (particles → grid, labels,
    /// grid → particles, advection), as the [`crate::coupling::Explicit`] coupling takes it;
    /// otherwise only codim 0 is on the grid when codim-1/2 forces are on.
    pub skin_on_grid: bool,
    /// The free films' capillary limit, checked before each step ([`capillary`]), when the
    /// scene has surface tension.
    pub film_limit: Option<FilmLimit>,
}

/// The free films' capillary limit of a scene ([`capillary`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilmLimit {
    /// Surface tension σ (N/m).
    pub sigma: f64,
    /// `numerics.max_film_courant`.
    pub max_courant: f64,
    /// `numerics.film_step = "substep"`: divide the step instead of refusing it.
    pub substep: bool,
    /// The free filaments' limit, with the filament pressure and a finite
    /// `numerics.max_filament_wave`.
    pub filament: Option<FilamentLimit>,
}

/// The free filaments' spacing-wave limit ([`capillary::filament_wave`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilamentLimit {
    /// Support `h` (m).
    pub h: f64,
    /// Density ρ (kg/m³).
    pub density: f64,
    /// `numerics.max_filament_wave`: the largest `ω Δt`.
    pub max: f64,
}

/// The linear solvers of a simulation, kept across steps so each reuses its set-up.
pub struct Solvers {
    /// The free-surface projection (SPD). Default: the scene's `numerics.solver`.
    pub pressure: Box<dyn LinearSolver>,
    /// The coupled and film-only systems (non-symmetric). Default: the scene's
    /// `numerics.coupled_solver` with the direct LU behind it.
    pub coupled: Box<dyn LinearSolver>,
    /// Grid viscosity, one per velocity component (SPD). Default: `numerics.solver`.
    pub grid_viscosity: [Box<dyn LinearSolver>; 3],
    /// MLS viscosity of the codim-1/2 particles (non-symmetric). Default: as `coupled`.
    pub mls_viscosity: Box<dyn LinearSolver>,
}

impl Solvers {
    /// Set-ups and reuses so far, per system.
    pub fn reuse(&self) -> SolverReuse {
        let mut visc = self.grid_viscosity[0].reuse();
        for s in &self.grid_viscosity[1..] {
            let r = s.reuse();
            visc.setups += r.setups;
            visc.reused += r.reused;
        }
        let m = self.mls_viscosity.reuse();
        visc.setups += m.setups;
        visc.reused += m.reused;
        SolverReuse {
            pressure: self.pressure.reuse(),
            coupled: self.coupled.reuse(),
            viscosity: visc,
        }
    }
}

/// Mutable state of a run: everything a checkpoint must hold for a bit-identical resume.
#[derive(Debug, Clone, Default)]
pub struct State {
    /// Steps taken.
    pub step: u64,
    /// Frames written so far (the next frame's index).
    pub frame: u64,
    /// All particles.
    pub particles: Particles,
    /// Disc layers each emitter has emitted (jets; 0 for the others).
    pub emitted_layers: Vec<u64>,
    /// Transfer state ([`FluidBackend::transfer_state`]); filled only in snapshots.
    pub transfer_state: Vec<f64>,
    /// Each particle's last codimension change, by index (shorter than the particles: the rest
    /// never changed), kept with its particle through every [`StepContext::edit_particles`];
    /// the transitions count a change back within [`REVERSAL_STEPS`] as a reversal. Not in
    /// checkpoints: a resumed run counts from its first step.
    pub codim_changes: Vec<Option<CodimChange>>,
}

/// Which particles of `p` the grid carries (the rule of [`to_grid::ToGrid`]): every particle
/// without codim-1/2 forces; with them codim 0, and a volume's skin where
/// [`StepConfig::skin_on_grid`].
pub fn carried_by_grid(p: &Particles, cfg: &StepConfig) -> Vec<bool> {
    (0..p.len()).map(|i| is_carried(p, i, cfg)).collect()
}

/// Does the grid carry particle `i` of `p` ([`carried_by_grid`])?
pub fn is_carried(p: &Particles, i: usize, cfg: &StepConfig) -> bool {
    cfg.surface.is_none()
        || p.codim[i] == Codim::Volume
        || (cfg.skin_on_grid && p.is_volume_skin(i))
}

/// The particles the grid carries this step, copied out in index order (ToGrid → Advect).
#[derive(Debug, Clone, Default)]
pub struct GridParticles {
    /// Global indices.
    pub index: Vec<usize>,
    /// Positions (m).
    pub x: Vec<Vector3<f64>>,
    /// Velocities (m/s).
    pub u: Vec<Vector3<f64>>,
    /// Masses (kg).
    pub m: Vec<f64>,
}

/// The codim-1/2 side between the forces and advection.
#[derive(Debug, Clone)]
pub struct SurfaceState {
    /// `f̄`, `L̄`, masses over the subset.
    pub system: SurfaceSystem,
    /// Subset positions `xⁿ` (m).
    pub x: Vec<Vector3<f64>>,
    /// Subset velocities: `u**` before the coupling, `uⁿ⁺¹` after (m/s).
    pub u: Vec<Vector3<f64>>,
}

/// What one step's stages share.
pub struct StepContext<'a> {
    /// Settings.
    pub config: &'a StepConfig,
    /// Simulated time at the start of the step (s).
    pub time: f64,
    /// Which of the step's equal substeps this is (0: the first, or an undivided step): a
    /// step divided for its free films' capillary limit runs the pipeline once per substep.
    pub substep: usize,
    /// Particles, emitted layers.
    pub state: &'a mut State,
    /// The volume backend.
    pub backend: &'a mut dyn FluidBackend,
    /// The linear solvers.
    pub solvers: &'a mut Solvers,
    /// Codim-1/2 forces.
    pub forces: &'a [Box<dyn Force>],
    /// The coupling.
    pub coupling: &'a mut dyn Coupling,
    /// The solids' signed distance (m, > 0 outside), when the scene has solids.
    pub solid: Option<SolidPhi<'a>>,
    /// The solids' velocity (m/s), when one moves (a jet's pipe while it emits).
    pub solid_velocity: Option<crate::grid::projection::SolidVelocity<'a>>,
    /// Keep the coupled system for `--dump-system`.
    pub keep_system: bool,
    /// The grid's particles (empty: no grid this step).
    pub grid: GridParticles,
    /// The codim-1/2 side, once the forces stage has run.
    pub surface: Option<SurfaceState>,
    /// The coupled solve's report.
    pub coupled: Option<CouplingReport>,
    /// Statistics being filled in.
    pub stats: StepStats,
}

impl StepContext<'_> {
    /// Each particle's row in the codim-1/2 subset the solve wrote (`None` outside it, or
    /// before the forces stage).
    pub fn subset_rows(&self) -> Vec<Option<usize>> {
        let mut row = vec![None; self.state.particles.len()];
        if let Some(s) = self.surface.as_ref() {
            for (k, &i) in s.system.rows.iter().enumerate() {
                row[i] = Some(k);
            }
        }
        row
    }

    /// Is the grid in use this step (some particle on it)?
    pub fn has_grid(&self) -> bool {
        !self.grid.index.is_empty()
    }

    /// Does the grid carry particle `i` of `p` ([`carried_by_grid`])?
    pub fn carried(&self, p: &Particles) -> Vec<bool> {
        carried_by_grid(p, self.config)
    }

    /// Insert and remove particles ([`Particles::edit`]: mass and momentum conserved), the
    /// transfer's per-particle state following its particles
    /// ([`remap_transfer_state_edited`]). For a stage before [`StageId::ToGrid`] (the grid's
    /// particles are copied out there).
    ///
    /// # Errors
    /// [`EditError`]; the particles are then unchanged.
    pub fn edit_particles(
        &mut self,
        insert: &[Insertion],
        remove: &[Removal],
    ) -> Result<EditReport, EditError> {
        let was = self.carried(&self.state.particles);
        let r = self.state.particles.edit(insert, remove)?;
        let now = self.carried(&self.state.particles);
        remap_transfer_state_edited(self.backend, &was, &now, &r.origin);
        let old = std::mem::take(&mut self.state.codim_changes);
        self.state.codim_changes = r
            .origin
            .iter()
            .map(|o| match o {
                crate::particles::Origin::Kept(j) => old.get(*j).copied().flatten(),
                _ => None,
            })
            .collect();
        Ok(r)
    }
}

/// One stage of a step.
pub trait Stage: Send {
    /// Which stage (built-in ones) or a name of the user's.
    fn name(&self) -> &'static str;
    /// Run on the context.
    ///
    /// # Errors
    /// [`StepError`]: the step is abandoned and the state restored.
    fn run(&mut self, ctx: &mut StepContext<'_>) -> Result<(), StepError>;
    /// Run once a step, in its first substep only, when the step is divided for its free
    /// films' capillary limit ([`capillary`]); the default, `false`, runs in every substep
    /// with its share of `Δt`. For what does not scale with `Δt` and would compound if
    /// repeated (reseeding, [`reseed`]).
    fn once_per_step(&self) -> bool {
        false
    }
}

/// The built-in stages, in pipeline order (user stages are inserted after one of them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StageId {
    /// Particles leaving through the box's open faces.
    Outflow,
    /// New particles from jets.
    Emit,
    /// Codimension transitions.
    Transitions,
    /// Codim-1 reseeding.
    Reseeding,
    /// Body forces on the particles the grid does not carry.
    BodyForces,
    /// Particles → grid, gravity on the grid, labels, volume target.
    ToGrid,
    /// Grid and MLS viscosity.
    Viscosity,
    /// Codim-1/2 forces `f̄`, `L̄`.
    Forces,
    /// The coupled solve or the projection.
    Couple,
    /// A free filament's pressure along it.
    FilamentPressure,
    /// The gas that closed films enclose.
    EnclosedGas,
    /// Grid → particles.
    ToParticles,
    /// Advection.
    Advect,
}

impl StageId {
    /// The stage's name in reports.
    pub fn name(self) -> &'static str {
        match self {
            StageId::Outflow => "outflow",
            StageId::Emit => "emit",
            StageId::Transitions => "transitions",
            StageId::Reseeding => "reseeding",
            StageId::BodyForces => "body-forces",
            StageId::ToGrid => "to-grid",
            StageId::Viscosity => "viscosity",
            StageId::Forces => "forces",
            StageId::Couple => "couple",
            StageId::FilamentPressure => "filament-pressure",
            StageId::EnclosedGas => "enclosed-gas",
            StageId::ToParticles => "to-particles",
            StageId::Advect => "advect",
        }
    }
}

/// The ordered stages of a step.
#[derive(Default)]
pub struct Pipeline {
    stages: Vec<(Option<StageId>, Box<dyn Stage>)>,
}

impl Pipeline {
    /// Append a built-in stage.
    pub fn push(&mut self, id: StageId, stage: Box<dyn Stage>) {
        self.stages.push((Some(id), stage));
    }

    /// Insert `stage` right after the built-in stage `after` (after user stages already there);
    /// if `after` is not in this pipeline (its effect is off), after the last built-in stage
    /// that precedes it in [`StageId`] order, or first.
    pub fn insert_after(&mut self, after: StageId, stage: Box<dyn Stage>) {
        let order = |id: StageId| id as usize;
        let mut at = 0;
        for (k, (id, _)) in self.stages.iter().enumerate() {
            match id {
                Some(id) if order(*id) <= order(after) => at = k + 1,
                Some(_) => break,
                None if at == k => at = k + 1,
                None => {}
            }
        }
        self.stages.insert(at, (None, stage));
    }

    /// Names of the stages, in order.
    pub fn names(&self) -> Vec<&'static str> {
        self.stages.iter().map(|(_, s)| s.name()).collect()
    }

    /// Is the built-in stage `id` in the pipeline?
    pub fn contains(&self, id: StageId) -> bool {
        self.stages.iter().any(|(i, _)| *i == Some(id))
    }

    /// Run every stage in order.
    ///
    /// # Errors
    /// The first stage's [`StepError`].
    pub fn run(&mut self, ctx: &mut StepContext<'_>) -> Result<(), StepError> {
        for (_, s) in &mut self.stages {
            if ctx.substep == 0 || !s.once_per_step() {
                s.run(ctx)?;
            }
        }
        Ok(())
    }
}
