//! Building a [`Simulation`] from a scene, with parts the user supplies: the volume backend (or
//! only its transfer), the linear solver of each system, extra codim-1/2 forces, the
//! coupling, and extra stages. Whatever is not given comes from the scene.
//!
//! ```no_run
//! use codim::coupling::Split;
//! use codim::solver::{Bicgstab, Ilu0, Params};
//! let scene = codim::scene::load(std::path::Path::new("scenes/droplet-collision.toml"))?;
//! let sim = codim::sim::Simulation::builder(scene)
//!     .coupled_solver(Bicgstab::<Ilu0>::with_params(Params { tol: 1e-8, ..Params::default() }))
//!     .coupling(Split::default())
//!     .build()?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use super::Simulation;
use crate::coupling::{Coupling, Explicit, FilmOnly, Immersed, Monolithic, Split};
use crate::forces::{Force, MlsViscosity, SurfaceParams, Wind};
use crate::grid::{FluidBackend, GridTransfer, MacBackend, MacGrid, TransferKind};
use crate::scene::{emit, grid_of, CouplingKind, Effect, Emitter, Scene, SceneError, Transfer};
use crate::solver::{LinearSolver, Params, WithFallback};
use crate::step::{
    advect::{Advect, ToParticles},
    body_forces::BodyForces,
    couple::Couple,
    emit::Emit,
    filament::FilamentPressure,
    forces::Forces,
    outflow::Outflow,
    reseed::Reseeding,
    to_grid::ToGrid,
    transitions::{Nozzle, Transitions},
    viscosity::Viscosity,
    FilamentLimit, FilmLimit, Pipeline, Solvers, Stage, StageId, State, StepConfig, SurfaceConfig,
};
use nalgebra::Vector3;

/// Parts for a [`Simulation`]; see the module docs.
pub struct SimulationBuilder {
    scene: Scene,
    backend: Option<Box<dyn FluidBackend>>,
    transfer: Option<Box<dyn GridTransfer>>,
    pressure: Option<Box<dyn LinearSolver>>,
    coupled: Option<Box<dyn LinearSolver>>,
    viscosity: Option<Box<dyn LinearSolver>>,
    mls_viscosity: Option<Box<dyn LinearSolver>>,
    forces: Vec<Box<dyn Force>>,
    coupling: Option<Box<dyn Coupling>>,
    stages: Vec<(StageId, Box<dyn Stage>)>,
    experimental: bool,
}

impl SimulationBuilder {
    /// Start from `scene`; every part defaults to what the scene names.
    pub fn new(scene: Scene) -> Self {
        Self {
            scene,
            backend: None,
            transfer: None,
            pressure: None,
            coupled: None,
            viscosity: None,
            mls_viscosity: None,
            forces: Vec::new(),
            coupling: None,
            stages: Vec::new(),
            experimental: false,
        }
    }

    /// The volume backend (its grid must be the scene's: `codim::scene::grid_of`). Default: a
    /// [`MacBackend`] with the scene's transfer.
    pub fn backend(mut self, b: impl FluidBackend + 'static) -> Self {
        self.backend = Some(Box::new(b));
        self
    }

    /// The particle↔grid transfer of the default MAC backend (ignored with [`Self::backend`]).
    pub fn transfer(mut self, t: impl GridTransfer + 'static) -> Self {
        self.transfer = Some(Box::new(t));
        self
    }

    /// The projection's solver (SPD). Default: `numerics.solver` at `numerics.tolerance`.
    pub fn pressure_solver(mut self, s: impl LinearSolver + 'static) -> Self {
        self.pressure = Some(Box::new(s));
        self
    }

    /// The coupled and film systems' solver (non-symmetric), used as given. Default:
    /// `numerics.coupled_solver` with the direct LU behind it ([`WithFallback`]).
    pub fn coupled_solver(mut self, s: impl LinearSolver + 'static) -> Self {
        self.coupled = Some(Box::new(s));
        self
    }

    /// The grid viscosity's solver (SPD; one [`LinearSolver::fresh`] copy per velocity
    /// component). Default: `numerics.solver`.
    pub fn viscosity_solver(mut self, s: impl LinearSolver + 'static) -> Self {
        self.viscosity = Some(Box::new(s));
        self
    }

    /// The MLS viscosity's solver (non-symmetric). Default: as the coupled solver's default.
    pub fn mls_viscosity_solver(mut self, s: impl LinearSolver + 'static) -> Self {
        self.mls_viscosity = Some(Box::new(s));
        self
    }

    /// Add a codim-1/2 force after the scene's own (it turns the codim-1/2 path on even
    /// where the scene enables no surface tension).
    pub fn force(mut self, f: impl Force + 'static) -> Self {
        self.forces.push(Box::new(f));
        self
    }

    /// The coupling. Default: the scene's `numerics.coupling` (`auto`: [`Explicit`] for weak
    /// tension, [`Monolithic`], paper eq. 24, otherwise).
    pub fn coupling(mut self, c: impl Coupling + 'static) -> Self {
        self.coupling = Some(Box::new(c));
        self
    }

    /// Run `stage` right after the built-in stage `after` each step (a stage of the user's
    /// that adds or removes particles goes before [`StageId::ToGrid`], e.g. after
    /// [`StageId::Transitions`], and edits them through
    /// [`crate::step::StepContext::edit_particles`]).
    pub fn stage_after(mut self, after: StageId, stage: impl Stage + 'static) -> Self {
        self.stages.push((after, Box::new(stage)));
        self
    }

    /// Build even a scene that needs physics not built yet (the refusal of
    /// [`Scene::missing_physics`] lifted): what it lacks is then simulated the way the
    /// documentation of each missing piece says it fails, for studying it, not for results.
    pub fn experimental(mut self, yes: bool) -> Self {
        self.experimental = yes;
        self
    }

    /// Build the simulation: the grid, the enabled effects only, and the particles the
    /// emitters place at time 0 (outside solids).
    ///
    /// # Errors
    /// [`SceneError::NotRunnable`] when the scene needs physics not built yet;
    /// [`SceneError::CapillaryStep`] when its Δt is too far above the capillary limit (with
    /// `numerics.capillary_step = "substep"` the step is divided instead, see
    /// [`Simulation::capillary_substeps`]); [`SceneError::TooManySubsteps`] when that would
    /// take more than [`crate::scene::MAX_CAPILLARY_SUBSTEPS`] steps per step.
    pub fn build(self) -> Result<Simulation, SceneError> {
        let mut scene = self.scene;
        let missing = scene.missing_physics();
        if !missing.is_empty() && !self.experimental {
            return Err(SceneError::NotRunnable {
                scene: scene.name.clone(),
                needs: missing.join("; "),
            });
        }
        let capillary_substeps = crate::scene::capillary_substeps(&scene)?;
        crate::scene::check_filament_step(&scene, capillary_substeps)?;
        scene.time.dt /= capillary_substeps as f64;
        let g = grid_of(&scene.domain);
        let spacing = crate::scene::spacing_of(&scene);
        let mut config = step_config(&scene, g.dx, !self.forces.is_empty());
        let coupling = self.coupling.unwrap_or_else(|| scene_coupling(&scene));
        config.skin_on_grid = config.surface.is_some() && coupling.carries_skin();
        let solvers = default_solvers(
            &scene,
            self.pressure,
            self.coupled,
            self.viscosity,
            self.mls_viscosity,
        );
        let mut forces = scene_forces(&scene, &config, g.dx);
        forces.extend(self.forces);
        let backend = self.backend.unwrap_or_else(|| {
            let transfer = self
                .transfer
                .unwrap_or_else(|| transfer_kind(&scene).transfer());
            let mut mac = MacBackend::new(MacGrid::new(g.n, g.dx, g.origin), transfer);
            mac.viscosity_form = scene.numerics.grid_viscosity;
            Box::new(mac)
        });
        let emit = Emit {
            emitters: scene.emitters.clone(),
            spacing,
            density: scene.fluid.density,
            solids: solids_enabled(&scene).then(|| scene.solids.clone()),
        };
        let mut pipeline = pipeline(&scene, &config, emit.clone());
        for (after, s) in self.stages {
            pipeline.insert_after(after, s);
        }
        let mut sim = Simulation {
            dump_step: None,
            dump_dir: std::path::PathBuf::from("system"),
            last_pressure: Vec::new(),
            backend,
            pipeline,
            solvers,
            forces,
            coupling,
            config,
            emit,
            pipes: nozzles(&scene).into_iter().filter(|n| n.pipe).collect(),
            undo: Default::default(),
            state: State {
                emitted_layers: vec![0; scene.emitters.len()],
                ..State::default()
            },
            spacing,
            capillary_substeps,
            scene,
        };
        sim.place_initial_particles();
        if sim.config.skin_hold > 0.0 {
            let h = sim.config.surface.map_or(g.dx, |c| c.h);
            let seeded = crate::step::skin_hold::seeded_fill(
                &sim.state.particles,
                h,
                sim.scene.fluid.density,
            );
            if let Some(f) = seeded {
                sim.config.skin_fill = f;
            }
        }
        Ok(sim)
    }
}

/// The coupling a scene names; `auto` is [`Explicit`] where the tension is weak (the cell's
/// Bond number at least `numerics.explicit_bond`) and the step well inside its explicit limit
/// (`Δt` at most `numerics.explicit_ratio` of it), [`Monolithic`] otherwise.
fn scene_coupling(scene: &Scene) -> Box<dyn Coupling> {
    match resolved_coupling(scene) {
        CouplingKind::Explicit => Box::new(Explicit),
        CouplingKind::Split => Box::new(Split::default()),
        CouplingKind::Immersed => Box::new(Immersed),
        CouplingKind::FilmOnly => Box::new(FilmOnly),
        CouplingKind::Monolithic | CouplingKind::Auto => Box::new(Monolithic),
    }
}

/// The scene's coupling with `auto` decided (see [`scene_coupling`]).
pub fn resolved_coupling(scene: &Scene) -> CouplingKind {
    let n = &scene.numerics;
    match n.coupling {
        CouplingKind::Auto => {
            let stable = crate::scene::capillary_limit(scene)
                .is_some_and(|c| scene.time.dt <= n.explicit_ratio * c);
            let weak = crate::scene::cell_bond_number(scene).is_some_and(|b| b >= n.explicit_bond);
            if stable && weak {
                CouplingKind::Explicit
            } else {
                CouplingKind::Monolithic
            }
        }
        k => k,
    }
}

/// Do the scene's solids act?
pub(super) fn solids_enabled(scene: &Scene) -> bool {
    scene.has(Effect::Solids) && !scene.solids.is_empty()
}

fn transfer_kind(scene: &Scene) -> TransferKind {
    match scene.numerics.transfer {
        Transfer::Pic => TransferKind::Pic,
        Transfer::Flip => TransferKind::Flip {
            pic_ratio: scene.numerics.flip_pic_ratio,
        },
        Transfer::Apic => TransferKind::Apic,
    }
}

/// The stages' settings from the scene; `extra_forces` turns the codim-1/2 path on.
fn step_config(scene: &Scene, dx: f64, extra_forces: bool) -> StepConfig {
    let n = &scene.numerics;
    let f = &scene.fluid;
    let surface = (scene.has(Effect::SurfaceTension) || extra_forces).then_some(SurfaceConfig {
        h: dx,
        basis: n.mls_basis,
    });
    StepConfig {
        dt: scene.time.dt,
        density: f.density,
        gravity: scene
            .has(Effect::Gravity)
            .then(|| Vector3::from_column_slice(&f.gravity)),
        max_cfl: n.max_cfl,
        volume_correction: (n.volume_correction > 0.0).then_some(n.volume_correction),
        grid_viscosity: if scene.has(Effect::Viscosity) {
            f.viscosity.map(|mu| mu / f.density)
        } else {
            None
        },
        surface,
        free_surface: n.free_surface,
        skin_pic_ratio: match n.transfer {
            Transfer::Flip => n.skin_pic_ratio,
            _ => 1.0,
        },
        skin_inertia: n.skin_inertia,
        tension_damping: n.tension_damping,
        skin_shift: if n.coupling == CouplingKind::Immersed {
            n.skin_shift
        } else {
            0.0
        },
        skin_hold: if n.coupling == CouplingKind::Immersed {
            n.skin_hold
        } else {
            0.0
        },
        spacing: dx / n.sampling as f64,
        skin_fill: crate::step::skin_hold::boundary_fill(0.5 / n.sampling as f64),
        filament_pressure: scene.has(Effect::FilamentPressure),
        skin_on_grid: false,
        film_limit: film_limit(scene, surface.map_or(dx, |c| c.h)),
    }
}

/// The scene's solvers unless given.
fn default_solvers(
    scene: &Scene,
    pressure: Option<Box<dyn LinearSolver>>,
    coupled: Option<Box<dyn LinearSolver>>,
    viscosity: Option<Box<dyn LinearSolver>>,
    mls_viscosity: Option<Box<dyn LinearSolver>>,
) -> Solvers {
    let n = &scene.numerics;
    let params = Params {
        tol: n.tolerance,
        precision: n.solver_precision,
        ..Params::default()
    };
    let coupled_params = Params {
        precision: n.coupled_precision,
        ..params
    };
    let with_fallback = || -> Box<dyn LinearSolver> {
        Box::new(WithFallback::new(n.coupled_solver.build(coupled_params)))
    };
    let viscosity = viscosity.unwrap_or_else(|| n.solver.for_faces().build(params));
    Solvers {
        pressure: pressure.unwrap_or_else(|| n.solver.build(params)),
        coupled: coupled.unwrap_or_else(with_fallback),
        grid_viscosity: std::array::from_fn(|_| viscosity.fresh()),
        mls_viscosity: mls_viscosity.unwrap_or_else(with_fallback),
    }
}

/// A scene's `fluid.rim_modulation` as the forces' saw-tooth.
fn modulation(m: crate::scene::RimModulation) -> crate::forces::Modulation {
    crate::forces::Modulation::new(
        m.corners,
        m.amplitude,
        Vector3::from(m.center),
        Vector3::from(m.axis),
    )
}

/// The codim-1/2 forces the scene enables, in the order their `f̄` is summed.
fn scene_forces(scene: &Scene, config: &StepConfig, dx: f64) -> Vec<Box<dyn Force>> {
    if !scene.has(Effect::SurfaceTension) {
        return Vec::new();
    }
    let params = SurfaceParams {
        // Required by validation when enabled.
        sigma: scene.fluid.surface_tension.unwrap_or(0.0),
        h: dx,
        dt: scene.time.dt,
        basis: scene.numerics.mls_basis,
        rim_tension: scene.has(Effect::RimTension),
        rim_modulation: scene.fluid.rim_modulation.map(modulation),
        tension_modulation: scene
            .fluid
            .rim_modulation
            .filter(|m| m.surface)
            .map(modulation),
        bud_tension: scene.has(Effect::BudTension),
        skin_edge_tension: scene.numerics.skin_edge_tension,
    };
    let mut forces = params.forces(solids_enabled(scene));
    if let (true, Some(w)) = (scene.has(Effect::Wind), scene.fluid.wind) {
        forces.push(Box::new(Wind {
            velocity: Vector3::from_column_slice(&w),
            air_density: scene.fluid.air_density,
        }));
    }
    if let Some(nu) = config.grid_viscosity {
        // μ = ν ρ with the grid's ν, so both halves see the same viscosity to the last bit.
        let rho = scene.fluid.density;
        forces.push(Box::new(MlsViscosity {
            mu: nu * rho,
            density: rho,
        }));
    }
    forces
}

/// The films' (and, with the filament pressure, the filaments') capillary limit checked before
/// each step, at support `h` (m); `None` when neither is finite or there is no tension.
fn film_limit(scene: &Scene, h: f64) -> Option<FilmLimit> {
    let n = &scene.numerics;
    let filament = (scene.has(Effect::FilamentPressure) && n.max_filament_wave.is_finite())
        .then_some(FilamentLimit {
            h,
            density: scene.fluid.density,
            max: n.max_filament_wave,
        });
    scene
        .fluid
        .surface_tension
        .filter(|&sigma| {
            sigma > 0.0
                && scene.has(Effect::SurfaceTension)
                && (n.max_film_courant.is_finite() || filament.is_some())
        })
        .map(|sigma| FilmLimit {
            sigma,
            max_courant: n.max_film_courant,
            substep: n.film_step == crate::scene::CapillaryStep::Substep,
            filament,
        })
}

/// The scene's jets as nozzles the transitions count as filled.
pub(super) fn nozzles(scene: &Scene) -> Vec<Nozzle> {
    scene
        .emitters
        .iter()
        .filter_map(|e| match e {
            Emitter::Jet {
                center,
                direction,
                radius,
                speed,
                start,
                stop,
                pipe,
            } => Some(Nozzle {
                center: Vector3::from_column_slice(center),
                direction: Vector3::from_column_slice(direction).normalize(),
                radius: *radius,
                active: (*start, stop.unwrap_or(f64::INFINITY)),
                speed: *speed,
                pipe: *pipe,
            }),
            _ => None,
        })
        .collect()
}

/// The stages the scene enables, in order.
fn pipeline(scene: &Scene, config: &StepConfig, emit: Emit) -> Pipeline {
    let mut p = Pipeline::default();
    if !scene.domain.outflow.is_empty() {
        p.push(
            StageId::Outflow,
            Box::new(Outflow {
                faces: scene.domain.outflow.clone(),
            }),
        );
    }
    if emit.has_jets() {
        p.push(StageId::Emit, Box::new(emit));
    }
    if let Some(sc) = config.surface {
        if scene.has(Effect::Transitions) {
            p.push(
                StageId::Transitions,
                Box::new(Transitions {
                    h: sc.h,
                    merge: scene.numerics.skin_merge * sc.h,
                    cover: scene.numerics.skin_cover * sc.h,
                    thin: scene.numerics.thin_volume * sc.h,
                    release: scene.numerics.skin_release * sc.h,
                    reach: scene.numerics.rim_reach,
                    density: scene.fluid.density,
                    nozzles: nozzles(scene),
                    edge_open: scene.numerics.edge_open_angle.to_radians(),
                    film_merge: scene.numerics.film_merge * sc.h,
                    closed: scene.domain.closed_faces(),
                }),
            );
        }
        if scene.has(Effect::Reseeding) {
            p.push(
                StageId::Reseeding,
                Box::new(Reseeding {
                    h: sc.h,
                    delta: scene.numerics.reseed_removal * sc.h,
                    spacing: crate::scene::spacing_of(scene),
                }),
            );
        }
        p.push(
            StageId::BodyForces,
            Box::new(BodyForces {
                gravity: config.gravity,
            }),
        );
    }
    p.push(StageId::ToGrid, Box::new(ToGrid));
    if config.grid_viscosity.is_some() {
        p.push(
            StageId::Viscosity,
            Box::new(Viscosity {
                grid: config.grid_viscosity,
                surface: config.surface,
            }),
        );
    }
    if let Some(sc) = config.surface {
        p.push(StageId::Forces, Box::new(Forces { surface: sc }));
    }
    p.push(StageId::Couple, Box::new(Couple));
    if let (Some(sc), true) = (config.surface, config.filament_pressure) {
        p.push(
            StageId::FilamentPressure,
            Box::new(FilamentPressure {
                h: sc.h,
                // Required by validation when enabled.
                sigma: scene.fluid.surface_tension.unwrap_or(0.0),
                density: scene.fluid.density,
            }),
        );
    }
    if let (Some(sc), true) = (config.surface, scene.has(Effect::EnclosedGas)) {
        p.push(
            StageId::EnclosedGas,
            Box::new(crate::step::enclosed_gas::EnclosedGas::new(
                sc.h,
                scene.fluid.surface_tension.unwrap_or(0.0),
                scene.fluid.ambient_pressure,
            )),
        );
    }
    p.push(StageId::ToParticles, Box::new(ToParticles));
    p.push(StageId::Advect, Box::new(Advect));
    p
}

impl Simulation {
    /// Particles the emitters place at time 0 (jets emit during the run).
    fn place_initial_particles(&mut self) {
        let lattice = self.lattice();
        let closed = self.scene.domain.closed_faces();
        let solids = solids_enabled(&self.scene).then_some(&self.scene.solids[..]);
        let wall = |x: &Vector3<f64>| {
            let s = solids.map_or(f64::INFINITY, |s| emit::solid_distance(s, x));
            s.min(lattice.wall_distance(&closed, x))
        };
        for e in &self.scene.emitters {
            let mut samples = emit::sample(e, self.spacing, lattice.origin);
            let u = match e {
                Emitter::Box { velocity, .. }
                | Emitter::Sphere { velocity, .. }
                | Emitter::Ellipsoid { velocity, .. }
                | Emitter::Ring { velocity, .. }
                | Emitter::Filament { velocity, .. } => Vector3::from_column_slice(velocity),
                _ => Vector3::zeros(),
            };
            let (thickness, fixed) = match e {
                Emitter::DiscMembrane { thickness, .. }
                | Emitter::SphereMembrane { thickness, .. }
                | Emitter::CylinderMembrane { thickness, .. } => (Some(*thickness), false),
                Emitter::Ring { .. } => (None, true),
                _ => (None, false),
            };
            if thickness.is_none() && !fixed {
                if self.config.surface.is_some() {
                    emit::free_surface_only(&mut samples, self.spacing, wall);
                } else {
                    // No codim-1 stage moves or uses a skin: the whole liquid is volume.
                    emit::all_volume(&mut samples);
                }
            }
            let first = self.state.particles.len();
            self.emit
                .add(&mut self.state.particles, &samples, u, thickness, fixed);
            let p = &mut self.state.particles;
            for i in first..p.len() {
                if let Some((m, r)) =
                    emit::filament_particle(e, &p.x[i], self.spacing, self.scene.fluid.density)
                {
                    (p.m[i], p.r[i]) = (m, r);
                }
            }
        }
    }
}
