//! Running a scene (issue 5, SPEC §5 for what exists): a [`Simulation`] is built from a
//! validated [`Scene`] with only the effects it enables, steps the particles, and writes
//! frames ([`output`]), `stats.jsonl` lines and checkpoints ([`checkpoint`]).
//!
//! What runs now: volume scenes (codim 0 and the codim-1 skin of volumes, which moves with the
//! grid until surface tension lands) with gravity, grid viscosity and static solids. A scene
//! that needs anything else is refused with [`SceneError::NotRunnable`] naming what it needs.

pub mod checkpoint;
pub mod output;

use crate::grid::projection::{volume_estimate, SolidPhi};
use crate::grid::step::{step, FluidParams};
use crate::grid::{FluidBackend, MacGrid, TransferKind};
use crate::particles::Particles;
use crate::scene::{emit, grid_of, Effect, Emitter, Scene, SceneError, Transfer};
use nalgebra::Vector3;
use serde::Serialize;

/// Why a run stopped.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scene is invalid or cannot run yet.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A linear solve failed (the step is not taken; the last frame and checkpoint stand).
    #[error("step {step} (t = {time:.4} s) failed: {source}")]
    Solve {
        /// Step index.
        step: u64,
        /// Simulated time (s).
        time: f64,
        /// The solver's error.
        source: crate::solver::SolveError,
    },
    /// The state became non-finite (the step is not written).
    #[error("step {step} (t = {time:.4} s) produced a non-finite particle state; try a smaller time.dt or numerics.max_cfl")]
    NonFinite {
        /// Step index.
        step: u64,
        /// Simulated time (s).
        time: f64,
    },
    /// Output could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file or folder.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A checkpoint could not be used.
    #[error("checkpoint {path}: {msg}")]
    Checkpoint {
        /// The file.
        path: String,
        /// What is wrong.
        msg: String,
    },
}

/// What one step did, as written to `stats.jsonl`.
#[derive(Debug, Clone, Serialize)]
pub struct StepStats {
    /// Step index after the step (1-based).
    pub step: u64,
    /// Simulated time after the step (s).
    pub time: f64,
    /// Particles per codimension 0..=3.
    pub particles: [usize; 4],
    /// Total mass (kg).
    pub mass: f64,
    /// Kinetic energy `Σ ½ m |u|²` (J).
    pub kinetic_energy: f64,
    /// Volume estimate (m³): the half-full estimate of the volume particles
    /// ([`crate::grid::projection::VolumeEstimate::half_full`]).
    pub volume: f64,
    /// Wall seconds per stage.
    pub wall: Wall,
    /// Pressure solve.
    pub pressure: SolverStats,
    /// Viscosity solves (zero calls when the scene does not enable viscosity).
    pub viscosity: EffectStats,
    /// Surface tension (zero until issue 6; never built when not enabled).
    pub surface_tension: EffectStats,
    /// MLS point clouds built this step (zero when no MLS effect is enabled).
    pub mls_builds: u64,
    /// Advection substeps.
    pub substeps: usize,
}

/// Wall-clock seconds of one step, by stage.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Wall {
    /// Emitting new particles.
    pub emit: f64,
    /// Particle↔grid transfers.
    pub transfer: f64,
    /// Labels, projection, extrapolation.
    pub projection: f64,
    /// Viscosity.
    pub viscosity: f64,
    /// Advection.
    pub advection: f64,
    /// The whole step.
    pub total: f64,
}

/// A linear solve's outcome.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SolverStats {
    /// Iterations.
    pub iterations: usize,
    /// Final relative residual.
    pub residual: f64,
}

/// Calls and time of one optional effect.
#[derive(Debug, Clone, Default, Serialize)]
pub struct EffectStats {
    /// Solves or builds this step.
    pub calls: usize,
    /// Iterations over those calls.
    pub iterations: usize,
    /// Wall seconds.
    pub seconds: f64,
}

/// Mutable state of a run: everything a checkpoint must hold for a bit-identical resume.
#[derive(Debug, Clone)]
pub struct State {
    /// Steps taken.
    pub step: u64,
    /// Frames written so far (the next frame's index).
    pub frame: u64,
    /// All particles.
    pub particles: Particles,
    /// Disc layers each emitter has emitted (jets; 0 for the others).
    pub emitted_layers: Vec<u64>,
    /// Transfer state ([`FluidBackend::state`]).
    pub transfer_state: Vec<f64>,
}

/// A scene being simulated.
pub struct Simulation {
    /// The scene.
    pub scene: Scene,
    /// The grid.
    pub grid: MacGrid,
    /// Particle spacing `s = Δx / sampling` (m).
    pub spacing: f64,
    /// Steps taken, frames written, particles.
    pub state: State,
    backend: Box<dyn FluidBackend>,
    params: FluidParams,
}

impl Simulation {
    /// Build a simulation: the grid, the enabled effects only, and the particles the emitters
    /// place at time 0 (outside solids).
    ///
    /// # Errors
    /// [`SceneError::NotRunnable`] when the scene needs physics not built yet.
    pub fn new(scene: Scene) -> Result<Self, SceneError> {
        let missing = scene.missing_physics();
        if !missing.is_empty() {
            return Err(SceneError::NotRunnable {
                scene: scene.name.clone(),
                needs: missing.join("; "),
            });
        }
        let g = grid_of(&scene.domain);
        let grid = MacGrid::new(g.n, g.dx, g.origin);
        let spacing = g.dx / scene.numerics.sampling as f64;
        let n = &scene.numerics;
        let transfer = match n.transfer {
            Transfer::Pic => TransferKind::Pic,
            Transfer::Flip => TransferKind::Flip {
                pic_ratio: n.flip_pic_ratio,
            },
            Transfer::Apic => TransferKind::Apic,
        };
        let f = &scene.fluid;
        let params = FluidParams {
            gravity: scene
                .has(Effect::Gravity)
                .then(|| Vector3::from_column_slice(&f.gravity)),
            max_cfl: n.max_cfl,
            solver: n.solver.clone(),
            tol: n.tolerance,
            viscosity: if scene.has(Effect::Viscosity) {
                f.viscosity.map(|mu| mu / f.density)
            } else {
                None
            },
            density: f.density,
            volume_correction: (n.volume_correction > 0.0).then_some(n.volume_correction),
        };
        let mut sim = Self {
            backend: transfer.backend(),
            grid,
            spacing,
            state: State {
                step: 0,
                frame: 0,
                particles: Particles::new(),
                emitted_layers: vec![0; scene.emitters.len()],
                transfer_state: Vec::new(),
            },
            params,
            scene,
        };
        for i in 0..sim.scene.emitters.len() {
            let e = sim.scene.emitters[i].clone();
            let samples = emit::sample(&e, spacing, g.origin);
            let u = match &e {
                Emitter::Box { velocity, .. }
                | Emitter::Sphere { velocity, .. }
                | Emitter::Ellipsoid { velocity, .. } => Vector3::from_column_slice(velocity),
                _ => Vector3::zeros(),
            };
            sim.add(&samples, u);
        }
        Ok(sim)
    }

    /// Simulated time after `state.step` steps (s), `step · Δt` (no accumulated round-off).
    pub fn time(&self) -> f64 {
        self.state.step as f64 * self.scene.time.dt
    }

    fn solids_enabled(&self) -> bool {
        self.scene.has(Effect::Solids) && !self.scene.solids.is_empty()
    }

    fn add(&mut self, samples: &[emit::Sample], u: Vector3<f64>) {
        let solids = self.solids_enabled().then_some(&self.scene.solids);
        let kept: Vec<emit::Sample> = samples
            .iter()
            .filter(|s| solids.is_none_or(|so| emit::solid_distance(so, &s.x) > 0.0))
            .copied()
            .collect();
        emit::append(
            &mut self.state.particles,
            &kept,
            u,
            self.scene.fluid.density,
            self.spacing,
            None,
            false,
        );
    }

    /// Jets: emit every disc layer due by time `t` (s) — layer `k` leaves the nozzle when the
    /// jet has run `k s`, and is placed where it has travelled since.
    fn emit_jets(&mut self, t: f64) {
        let s = self.spacing;
        for i in 0..self.scene.emitters.len() {
            let Emitter::Jet {
                center,
                direction,
                radius,
                speed,
                start,
                stop,
            } = self.scene.emitters[i]
            else {
                continue;
            };
            let until = stop.map_or(t, |st| t.min(st));
            if until < start {
                continue;
            }
            let run = speed * (until - start);
            let due = (run / s).floor() as u64 + 1;
            let dir = Vector3::from_column_slice(&direction).normalize();
            while self.state.emitted_layers[i] < due {
                let k = self.state.emitted_layers[i];
                let travelled = speed * (t - start) - k as f64 * s;
                let layer = emit::jet_layer(&center, &direction, radius, s, travelled.max(0.0));
                self.add(&layer, dir * speed);
                self.state.emitted_layers[i] += 1;
            }
        }
    }

    /// Emit what is due at the current time (used before the first frame and each step).
    pub fn emit_due(&mut self) {
        self.emit_jets(self.time());
    }

    /// Take one step.
    ///
    /// # Errors
    /// [`RunError::Solve`]: the grid step fails before it moves a particle, so the state is
    /// unchanged. [`RunError::NonFinite`]: the step is not counted or written, but the
    /// particles keep the non-finite values (keeping a copy to roll back would cost two full
    /// particle arrays every step); the last frame and checkpoint stand.
    pub fn step(&mut self) -> Result<StepStats, RunError> {
        let clock = std::time::Instant::now();
        let dt = self.scene.time.dt;
        let builds0 = crate::mls::builds_on_this_thread();
        let c = std::time::Instant::now();
        self.emit_due();
        let emit_seconds = c.elapsed().as_secs_f64();
        let solids = &self.scene.solids;
        let phi_fn = |x: &Vector3<f64>| emit::solid_distance(solids, x);
        let phi: Option<SolidPhi<'_>> = self.solids_enabled().then_some(&phi_fn);
        let p = &mut self.state.particles;
        let report = step(
            &mut self.grid,
            self.backend.as_mut(),
            &mut p.x,
            &mut p.u,
            &p.m,
            dt,
            &self.params,
            phi,
        )
        .map_err(|e| RunError::Solve {
            step: self.state.step + 1,
            time: (self.state.step + 1) as f64 * dt,
            source: e,
        })?;
        if !p
            .x
            .iter()
            .chain(p.u.iter())
            .all(|v| v.iter().all(|c| c.is_finite()))
        {
            return Err(RunError::NonFinite {
                step: self.state.step + 1,
                time: (self.state.step + 1) as f64 * dt,
            });
        }
        self.state.step += 1;
        let p = &self.state.particles;
        let stats = StepStats {
            step: self.state.step,
            time: self.time(),
            particles: p.count_by_codim(),
            mass: p.m.iter().sum(),
            kinetic_energy: p
                .u
                .iter()
                .zip(&p.m)
                .map(|(u, m)| 0.5 * m * u.norm_squared())
                .sum(),
            volume: volume_estimate(&self.grid, &p.x, &p.m, self.scene.fluid.density).half_full,
            wall: Wall {
                emit: emit_seconds,
                transfer: report.transfer_seconds,
                projection: report.projection_seconds,
                viscosity: report.viscosity_seconds,
                advection: report.advection_seconds,
                total: clock.elapsed().as_secs_f64(),
            },
            pressure: SolverStats {
                iterations: report.solver_iterations,
                residual: report.solver_residual,
            },
            viscosity: EffectStats {
                calls: report.viscosity_solves,
                iterations: report.viscosity_iterations,
                seconds: report.viscosity_seconds,
            },
            surface_tension: EffectStats::default(),
            mls_builds: crate::mls::builds_on_this_thread() - builds0,
            substeps: report.substeps,
        };
        Ok(stats)
    }

    /// Capture the state for a checkpoint.
    pub fn snapshot(&self) -> State {
        let mut s = self.state.clone();
        s.transfer_state = self.backend.state();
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
        self.backend.set_state(&s.transfer_state)?;
        self.state = s;
        self.state.transfer_state.clear();
        Ok(())
    }
}
