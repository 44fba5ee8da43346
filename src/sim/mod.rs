//! Running a scene (paper Alg. 1 for the step, §10 for the scenes): a [`Simulation`] is built
//! from a validated [`Scene`] with only the effects it enables ([`Simulation::builder`] takes
//! the parts a user supplies), steps the particles through the stage pipeline of
//! [`crate::step`], and writes frames ([`output`]), `stats.jsonl` lines and checkpoints
//! ([`checkpoint`]).
//!
//! A scene that needs physics not built yet is refused with [`SceneError::NotRunnable`] naming
//! what it needs.

pub mod bench;
pub mod builder;
pub mod checkpoint;
pub mod output;

pub use crate::step::{EffectStats, SolverReuse, SolverStats, State, StepStats, Wall};
pub use builder::SimulationBuilder;

use crate::coupling::{Coupling, SystemDump};
use crate::forces::Force;
use crate::grid::projection::SolidPhi;
use crate::grid::volume::volume_estimate;
use crate::grid::{FluidBackend, Lattice};
use crate::particles::Particles;
use crate::scene::{emit, Scene, SceneError};
use crate::step::capillary::{film_courant, film_substeps};
use crate::step::{
    emit::Emit, Energy, Pipeline, Solvers, StepConfig, StepContext, StepError, SurfaceState,
};

/// Why a run stopped.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scene is invalid or cannot run yet.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A step failed; it is not taken (the state is as before it) and the last frame and
    /// checkpoint stand.
    #[error("step {step} (t = {time:.4} s) failed")]
    Step {
        /// Step index (1-based).
        step: u64,
        /// Simulated time at its end (s).
        time: f64,
        /// What failed.
        source: StepError,
    },
    /// Output could not be written.
    #[error("cannot write {path}")]
    Io {
        /// The file or folder.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A frame's surface could not be meshed (`output.mesh`).
    #[error("frame {frame}: meshing failed")]
    Mesh {
        /// The frame.
        frame: u64,
        /// The cause.
        source: crate::mesh::MeshError,
    },
    /// A checkpoint could not be used.
    #[error("checkpoint {path}: {msg}")]
    Checkpoint {
        /// The file.
        path: String,
        /// What is wrong.
        msg: String,
    },
    /// A benchmark was asked for what it cannot measure.
    #[error("bench: {0}")]
    Bench(String),
}

/// What a failed step restores.
#[derive(Debug, Default)]
struct Undo {
    particles: Particles,
    emitted: Vec<u64>,
    transfer: Vec<f64>,
}

/// A scene being simulated.
pub struct Simulation {
    /// The scene, as stepped: with `numerics.capillary_step = "substep"` its `time.dt` is the
    /// file's divided by [`Simulation::capillary_substeps`].
    pub scene: Scene,
    /// Steps taken per step of the scene file (1 unless the file's `Δt` was above the
    /// capillary check and `capillary_step = "substep"`).
    pub capillary_substeps: usize,
    /// Particle spacing `s = Δx / sampling` (m).
    pub spacing: f64,
    /// Steps taken, frames written, particles.
    pub state: State,
    /// Write the codim-1/2 system of this step (1-based) into `dump_dir` (`--dump-system`).
    pub dump_step: Option<u64>,
    /// Where `dump_step`'s system goes.
    pub dump_dir: std::path::PathBuf,
    /// Pressure per cell (Pa) of the last coupled solve (empty without one).
    pub last_pressure: Vec<f64>,
    backend: Box<dyn FluidBackend>,
    pipeline: Pipeline,
    solvers: Solvers,
    forces: Vec<Box<dyn Force>>,
    coupling: Box<dyn Coupling>,
    config: StepConfig,
    emit: Emit,
    /// The jets' nozzles, whose pipes are solids of the grid.
    pipes: Vec<crate::step::transitions::Nozzle>,
    undo: Undo,
}

impl Simulation {
    /// Build a simulation from `scene` with every part the scene names.
    ///
    /// # Errors
    /// [`SceneError::NotRunnable`] when the scene needs physics not built yet.
    pub fn new(scene: Scene) -> Result<Self, SceneError> {
        SimulationBuilder::new(scene).build()
    }

    /// Start building a simulation of `scene` with parts of one's own.
    pub fn builder(scene: Scene) -> SimulationBuilder {
        SimulationBuilder::new(scene)
    }

    /// Simulated time after `state.step` steps (s), `step · Δt` (no accumulated round-off).
    pub fn time(&self) -> f64 {
        self.state.step as f64 * self.scene.time.dt
    }

    /// Does the grid carry the skin as part of the volume ([`StepConfig::skin_on_grid`]: the
    /// explicit coupling, which assembles no coupled system)?
    pub fn skin_on_grid(&self) -> bool {
        self.config.skin_on_grid
    }

    /// The grid's cells.
    pub fn lattice(&self) -> Lattice {
        self.backend.lattice()
    }

    /// The stages of a step, in order.
    pub fn stages(&self) -> Vec<&'static str> {
        self.pipeline.names()
    }

    /// The volume backend.
    pub fn backend(&self) -> &dyn FluidBackend {
        self.backend.as_ref()
    }

    /// The stages' settings.
    pub fn config(&self) -> &StepConfig {
        &self.config
    }

    /// Emit what is due at the current time (used before the first frame; each step's emit
    /// stage does the same).
    pub fn emit_due(&mut self) {
        let t = self.time();
        let st = &mut self.state;
        self.emit.jets(&mut st.particles, &mut st.emitted_layers, t);
    }

    fn save_undo(&mut self) {
        let u = &mut self.undo;
        u.particles.copy_from(&self.state.particles);
        u.emitted.clone_from(&self.state.emitted_layers);
        u.transfer = self.backend.transfer_state();
    }

    fn restore_undo(&mut self) {
        let u = &mut self.undo;
        self.state.particles.copy_from(&u.particles);
        self.state.emitted_layers.clone_from(&u.emitted);
        // The state saved was the backend's own, so it fits.
        let _ = self.backend.set_transfer_state(&u.transfer);
    }

    /// Take one step: the free films' capillary limit is checked first
    /// ([`crate::step::capillary`]), and a step above it is run as `k` equal passes of the
    /// pipeline (`numerics.film_step = "substep"`), its statistics folded into one line.
    ///
    /// # Errors
    /// [`RunError::Step`] when the films' limit refuses the step
    /// ([`StepError::FilmCourant`]), a stage fails or the state becomes non-finite: the step is
    /// not taken, and particles, emitted layers and transfer state are exactly as before it.
    /// [`RunError::Io`] when `--dump-system`'s files cannot be written (the step stands).
    pub fn step(&mut self) -> Result<StepStats, RunError> {
        let clock = std::time::Instant::now();
        let builds0 = crate::mls::builds_on_this_thread();
        let reuse0 = self.solvers.reuse();
        let step = self.state.step + 1;
        let dt = self.scene.time.dt;
        let time = step as f64 * dt;
        let (k, courant) = self
            .capillary_division(dt)
            .map_err(|source| RunError::Step { step, time, source })?;
        self.save_undo();
        let t0 = self.state.step as f64 * dt;
        let mut taken: Option<(StepStats, Option<SurfaceState>, Option<SystemDump>)> = None;
        for j in 0..k {
            self.config.dt = dt / k as f64;
            let r = self.run_pipeline(t0 + j as f64 * dt / k as f64, j);
            self.config.dt = dt;
            match (r, taken.as_mut()) {
                (Err(source), _) => {
                    self.restore_undo();
                    return Err(RunError::Step { step, time, source });
                }
                (Ok(r), None) => taken = Some(r),
                (Ok((s, surface, dump)), Some(t)) => {
                    t.0.absorb(s);
                    t.1 = surface;
                    t.2 = dump;
                }
            }
        }
        let Some((mut stats, surface, dump)) = taken else {
            unreachable!("a step runs its pipeline at least once")
        };
        if let Some(d) = dump {
            self.write_dump(&d, surface.as_ref())?;
        }
        self.state.step = step;
        let p = &self.state.particles;
        stats.step = step;
        stats.time = self.time();
        stats.film_courant = courant;
        stats.film_substeps = k;
        stats.particles = p.count_by_codim();
        stats.mass = p.m.iter().sum();
        stats.kinetic_energy =
            p.u.iter()
                .zip(&p.m)
                .map(|(u, m)| 0.5 * m * u.norm_squared())
                .sum();
        stats.volume =
            volume_estimate(&self.lattice(), &p.x, &p.m, self.scene.fluid.density).half_full;
        stats.surface_tension.seconds = if self.config.surface.is_some() {
            stats.wall.surface + stats.wall.projection
        } else {
            0.0
        };
        stats.mls_builds = crate::mls::builds_on_this_thread() - builds0;
        stats.solver_reuse = self.solvers.reuse().since(&reuse0);
        stats.wall.total = clock.elapsed().as_secs_f64();
        Ok(stats)
    }

    /// How many equal steps the next step of `dt` (s) is taken in for its free films and
    /// filaments ([`crate::step::capillary`]): the larger of the two divisions, and the
    /// films' Courant number (0 unchecked or without free film).
    fn capillary_division(&self, dt: f64) -> Result<(usize, f64), StepError> {
        let Some(l) = self.config.film_limit else {
            return Ok((1, 0.0));
        };
        let p = &self.state.particles;
        let (films, courant) = if l.max_courant.is_finite() {
            let c = film_courant(p, l.sigma, dt);
            (
                film_substeps(c, l.max_courant, dt, l.substep)?,
                c.map_or(0.0, |c| c.courant),
            )
        } else {
            (1, 0.0)
        };
        let filaments = match l.filament {
            Some(f) => crate::step::capillary::filament_substeps(
                crate::step::capillary::filament_wave(p, f.h, l.sigma, f.density, dt),
                f.max,
                dt,
                l.substep,
            )?,
            None => 1,
        };
        Ok((films.max(filaments), courant))
    }

    /// Run the stages on the state; on success the state holds the step's result.
    #[allow(clippy::type_complexity)]
    fn run_pipeline(
        &mut self,
        time: f64,
        substep: usize,
    ) -> Result<(StepStats, Option<SurfaceState>, Option<SystemDump>), StepError> {
        let solids = builder::solids_enabled(&self.scene).then_some(&self.scene.solids[..]);
        let pipes = &self.pipes;
        let phi_fn = |x: &nalgebra::Vector3<f64>| {
            let s = solids.map_or(f64::INFINITY, |s| emit::solid_distance(s, x));
            pipes.iter().map(|n| n.pipe_phi(x)).fold(s, f64::min)
        };
        let phi: Option<SolidPhi<'_>> = (solids.is_some() || !pipes.is_empty()).then_some(&phi_fn);
        // A point takes the velocity of the pipe it is in or nearest to (the faces that ask
        // are those a solid closes, at most half a cell from it).
        let dx = self.backend.lattice().dx;
        let pipe_u = move |x: &nalgebra::Vector3<f64>| {
            pipes
                .iter()
                .map(|n| (n.pipe_phi(x), n.pipe_velocity(time)))
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .filter(|(d, _)| *d <= dx)
                .map_or(nalgebra::Vector3::zeros(), |(_, v)| v)
        };
        let moving = pipes.iter().any(|n| n.emits(time));
        let solid_velocity: Option<crate::grid::projection::SolidVelocity<'_>> =
            moving.then_some(&pipe_u);
        let keep_system = self.dump_step == Some(self.state.step + 1);
        let stats = StepStats {
            energy: Energy::of(&self.state.particles, time, self.config.gravity),
            ..StepStats::default()
        };
        let mut ctx = StepContext {
            config: &self.config,
            time,
            substep,
            state: &mut self.state,
            backend: self.backend.as_mut(),
            solvers: &mut self.solvers,
            forces: &self.forces,
            coupling: self.coupling.as_mut(),
            solid: phi,
            solid_velocity,
            keep_system,
            grid: Default::default(),
            surface: None,
            coupled: None,
            stats,
        };
        self.pipeline.run(&mut ctx)?;
        ctx.stats.energy.sum();
        let p = &ctx.state.particles;
        if !p
            .x
            .iter()
            .chain(p.u.iter())
            .all(|v| v.iter().all(|c| c.is_finite()))
        {
            return Err(StepError::NonFinite);
        }
        let mut dump = None;
        if let Some(r) = ctx.coupled.as_mut() {
            if !r.pressure.is_empty() {
                self.last_pressure = std::mem::take(&mut r.pressure);
            }
            dump = r.system.take();
        }
        Ok((ctx.stats, ctx.surface, dump))
    }

    fn write_dump(&self, d: &SystemDump, s: Option<&SurfaceState>) -> Result<(), RunError> {
        let io = |e| RunError::Io {
            path: self.dump_dir.display().to_string(),
            source: e,
        };
        let solver = self.solvers.coupled.name();
        match (d, s) {
            (SystemDump::Coupled(c), _) => c.write(&self.dump_dir, &solver).map_err(io),
            (SystemDump::Film { u_star, u_new }, Some(s)) => s
                .system
                .write_film(&self.dump_dir, u_star, u_new, self.scene.time.dt, &solver)
                .map_err(io),
            (SystemDump::Film { .. }, None) => Ok(()),
        }
    }

    /// Capture the state for a checkpoint.
    pub fn snapshot(&self) -> State {
        let mut s = self.state.clone();
        s.transfer_state = self.backend.transfer_state();
        s
    }

    /// Restore a checkpointed state.
    ///
    /// # Errors
    /// A message when the transfer state does not fit.
    pub fn restore(&mut self, s: State) -> Result<(), String> {
        if s.emitted_layers.len() != self.scene.emitters.len() {
            return Err(format!(
                "checkpoint has {} emitters, the scene {}",
                s.emitted_layers.len(),
                self.scene.emitters.len()
            ));
        }
        self.backend.set_transfer_state(&s.transfer_state)?;
        self.state = s;
        self.state.transfer_state.clear();
        Ok(())
    }
}
