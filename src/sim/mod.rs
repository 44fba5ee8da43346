//! Running a scene (issue 5, SPEC §5 for what exists): a [`Simulation`] is built from a
//! validated [`Scene`] with only the effects it enables, steps the particles, and writes
//! frames ([`output`]), `stats.jsonl` lines and checkpoints ([`checkpoint`]).
//!
//! What runs now: volume scenes (codim 0 and the codim-1 skin of volumes, which moves with the
//! grid until surface tension lands) with gravity, grid viscosity and static solids. A scene
//! that needs anything else is refused with [`SceneError::NotRunnable`] naming what it needs.

pub mod checkpoint;
pub mod output;

use crate::coupling::Coupling;
use crate::forces::surface_tension::{self, SurfaceParams};
use crate::grid::projection::{volume_estimate, SolidPhi};
use crate::grid::step::{step, step_coupled, FluidParams};
use crate::grid::{FluidBackend, MacGrid, TransferKind};
use crate::mls::BasisKind;
use crate::particles::Codim;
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
    #[error("step {step} (t = {time:.4} s) failed")]
    Solve {
        /// Step index.
        step: u64,
        /// Simulated time (s).
        time: f64,
        /// The solver's error.
        source: crate::solver::SolveError,
    },
    /// The codim-1/2 forces could not be built or solved (the step is not taken).
    #[error("step {step} (t = {time:.4} s): the codim-1/2 forces")]
    Surface {
        /// Step index.
        step: u64,
        /// Simulated time (s).
        time: f64,
        /// The cause.
        source: surface_tension::SurfaceError,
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
    #[error("cannot write {path}")]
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

/// Keep a transfer's per-particle state (APIC's affine matrices, 9 values per codim-0
/// particle in order) with its particles when transitions change which are codim 0: a
/// particle that became volume starts with zeros.
fn remap_transfer_state(backend: &mut dyn FluidBackend, was_volume: &[bool], codim: &[Codim]) {
    let st = backend.state();
    let before = was_volume.iter().filter(|v| **v).count();
    if st.is_empty() || before == 0 || !st.len().is_multiple_of(before) {
        return;
    }
    let k = st.len() / before;
    let mut per = vec![None; codim.len()];
    let mut j = 0;
    for (i, v) in was_volume.iter().enumerate() {
        if *v {
            per[i] = Some(&st[j * k..(j + 1) * k]);
            j += 1;
        }
    }
    let mut next = Vec::with_capacity(st.len());
    for (i, c) in codim.iter().enumerate() {
        if *c == Codim::Volume {
            match per[i] {
                Some(v) => next.extend_from_slice(v),
                None => next.extend(std::iter::repeat_n(0.0, k)),
            }
        }
    }
    // A state of the right shape is always accepted; nothing to report otherwise.
    let _ = backend.set_state(&next);
}

fn surface_fail(step: u64, dt: f64, e: surface_tension::SurfaceError) -> RunError {
    RunError::Surface {
        step: step + 1,
        time: (step + 1) as f64 * dt,
        source: e,
    }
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
    /// Codimension transitions this step (zero when transitions are off).
    pub transitions: crate::transitions::TransitionReport,
    /// Codim-1/2 particles whose MLS Laplacian row had a non-negative centre weight this step
    /// (no diffusion stencil): they got no surface tension (see
    /// [`surface_tension::SurfaceSystem::non_diffusive`]). Zero without surface tension.
    pub non_diffusive: usize,
    /// Skin particles on a contact line (an open skin edge within `h` of a solid) that got the
    /// edge tension this step (see
    /// [`surface_tension::SurfaceSystem::skin_edges`]).
    pub skin_edges: usize,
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
    /// Codim-1/2 forces: MLS operators, control areas, MLS viscosity (0 when surface tension
    /// is off). The coupled solve itself is in `projection`.
    pub surface: f64,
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
    /// The solver that answered: the configured one, or `"NAME → direct (fallback)"` when
    /// the iterative solve failed and the direct LU took over (empty when nothing was solved).
    pub solver: String,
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
    /// Write the coupled system of this step (1-based) into `dump_dir` (`--dump-system`).
    pub dump_step: Option<u64>,
    /// Where `dump_step`'s system goes.
    pub dump_dir: std::path::PathBuf,
    /// Pressure per cell (Pa) of the last coupled solve (empty without surface tension).
    pub last_pressure: Vec<f64>,
    backend: Box<dyn FluidBackend>,
    params: FluidParams,
    surface: Option<SurfaceParams>,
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
        let basis = match n.mls_basis.as_str() {
            "linear" => BasisKind::Linear,
            "cubic" => BasisKind::Cubic,
            "quartic" => BasisKind::Quartic,
            _ => BasisKind::Quadratic,
        };
        let surface = scene.has(Effect::SurfaceTension).then(|| SurfaceParams {
            sigma: f.surface_tension.unwrap_or(0.0), // required by validation when enabled
            h: g.dx,
            dt: scene.time.dt,
            basis,
            rim_tension: scene.has(Effect::RimTension),
            bud_tension: scene.has(Effect::BudTension),
            skin_edge_tension: n.skin_edge_tension,
        });
        let mut sim = Self {
            dump_step: None,
            dump_dir: std::path::PathBuf::from("system"),
            last_pressure: Vec::new(),
            surface,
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
            let (thickness, fixed) = match &e {
                Emitter::DiscMembrane { thickness, .. }
                | Emitter::SphereMembrane { thickness, .. }
                | Emitter::CylinderMembrane { thickness, .. } => (Some(*thickness), false),
                Emitter::Ring { .. } => (None, true),
                _ => (None, false),
            };
            sim.add_with(&samples, u, thickness, fixed);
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
        self.add_with(samples, u, None, false);
    }

    fn add_with(
        &mut self,
        samples: &[emit::Sample],
        u: Vector3<f64>,
        thickness: Option<f64>,
        fixed: bool,
    ) {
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
            thickness,
            fixed,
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
        let mut surface_stats = EffectStats::default();
        let mut transitions = crate::transitions::TransitionReport::default();
        let mut surface_seconds = 0.0;
        let mut non_diffusive = 0;
        let mut skin_edges = 0;
        let fail = |step: u64, e| RunError::Solve {
            step: step + 1,
            time: (step + 1) as f64 * dt,
            source: e,
        };
        let report = if let Some(sp) = &self.surface {
            let cs = std::time::Instant::now();
            if self.scene.has(Effect::Transitions) {
                let was: Vec<bool> = p.codim.iter().map(|c| *c == Codim::Volume).collect();
                transitions = crate::transitions::volume_transitions(p, sp.h, &self.grid, phi);
                if transitions.to_sheet + transitions.to_volume > 0 {
                    remap_transfer_state(self.backend.as_mut(), &was, &p.codim);
                }
            }
            let n = &self.scene.numerics;
            let (solver, tol) = (n.coupled_solver.as_str(), n.tolerance);
            // Body forces on the particles the grid does not carry.
            if let Some(g) = self.params.gravity {
                for (u, c) in p.u.iter_mut().zip(&p.codim) {
                    if *c != Codim::Volume {
                        *u += g * dt;
                    }
                }
            }
            for (i, c) in p.codim.iter().enumerate() {
                if p.fixed[i] && *c != Codim::Volume {
                    p.u[i] = Vector3::zeros();
                }
            }
            if let Some(nu) = self.params.viscosity {
                let it = surface_tension::apply_viscosity(
                    p,
                    nu * self.params.density,
                    self.params.density,
                    sp.h,
                    sp.basis,
                    dt,
                    solver,
                    tol,
                )
                .map_err(|e| surface_fail(self.state.step, dt, e))?;
                surface_stats.iterations += it;
            }
            let sys = surface_tension::build_with_solid(p, sp, phi)
                .map_err(|e| surface_fail(self.state.step, dt, e))?;
            non_diffusive = sys.non_diffusive;
            skin_edges = sys.skin_edges;
            for (k, &i) in sys.rows.iter().enumerate() {
                p.area[i] = sys.areas[k].surface;
                // Keep the normal's sign (outward for a volume's skin), take the fit's line.
                let d = sys.directions[k];
                if d != Vector3::zeros() {
                    p.normal[i] = if d.dot(&p.normal[i]) < 0.0 { -d } else { d };
                }
            }
            let xs: Vec<Vector3<f64>> = sys.rows.iter().map(|&i| p.x[i]).collect();
            let mut us: Vec<Vector3<f64>> = sys.rows.iter().map(|&i| p.u[i]).collect();
            surface_seconds += cs.elapsed().as_secs_f64();
            let vol: Vec<usize> = (0..p.len())
                .filter(|&i| p.codim[i] == Codim::Volume)
                .collect();
            let mut moved = vec![false; sys.rows.len()];
            let report = if vol.is_empty() {
                let c = std::time::Instant::now();
                let u_star = (self.dump_step == Some(self.state.step + 1)).then(|| us.clone());
                let infos = surface_tension::solve_film(&sys, &mut us, dt, solver, tol)
                    .map_err(|e| fail(self.state.step, e))?;
                if let Some(u0) = u_star {
                    surface_tension::write_film_system(&self.dump_dir, &sys, &u0, &us, dt)
                        .map_err(|e| RunError::Io {
                            path: self.dump_dir.display().to_string(),
                            source: e,
                        })?;
                }
                let it: usize = infos.iter().map(|i| i.iterations).sum();
                surface_stats.iterations += it;
                crate::grid::step::StepReport {
                    solver_iterations: it,
                    solver_residual: infos.iter().map(|i| i.residual).fold(0.0, f64::max),
                    solver_name: infos
                        .iter()
                        .map(|i| i.solver.clone())
                        .find(|s| s.contains("fallback"))
                        .or_else(|| infos.first().map(|i| i.solver.clone()))
                        .unwrap_or_default(),
                    projection_seconds: c.elapsed().as_secs_f64(),
                    substeps: 1,
                    ..Default::default()
                }
            } else {
                let mut xv: Vec<Vector3<f64>> = vol.iter().map(|&i| p.x[i]).collect();
                let mut uv: Vec<Vector3<f64>> = vol.iter().map(|&i| p.u[i]).collect();
                let mv: Vec<f64> = vol.iter().map(|&i| p.m[i]).collect();
                let skin_normals: Vec<Vector3<f64>> = sys
                    .rows
                    .iter()
                    .map(|&i| {
                        if p.codim[i] == Codim::Sheet && p.thickness[i] == 0.0 {
                            p.normal[i]
                        } else {
                            Vector3::zeros()
                        }
                    })
                    .collect();
                let mut coupling = Coupling::new(&sys, &xs, &mut us);
                if self.scene.numerics.free_surface == crate::scene::format::FreeSurface::GhostFluid
                {
                    coupling.skin_normals = Some(&skin_normals);
                }
                coupling.keep_system = self.dump_step == Some(self.state.step + 1);
                coupling.want_grid_change = self.scene.numerics.transfer == Transfer::Flip
                    && self.scene.numerics.skin_pic_ratio < 1.0;
                let r = step_coupled(
                    &mut self.grid,
                    self.backend.as_mut(),
                    &mut xv,
                    &mut uv,
                    &mv,
                    dt,
                    &self.params,
                    phi,
                    Some((&mut coupling, solver)),
                )
                .map_err(|e| fail(self.state.step, e))?;
                if let Some(k) = coupling.kept.take() {
                    k.write(&self.dump_dir).map_err(|e| RunError::Io {
                        path: self.dump_dir.display().to_string(),
                        source: e,
                    })?;
                }
                self.last_pressure = std::mem::take(&mut coupling.pressure);
                // A volume's skin (codim 1 without film thickness) held by constraint faces
                // moves with the grid like the codim-0 particles: its own velocity unknowns
                // outnumber the constraint faces (each face fixes only a weighted mean), so
                // the solve leaves it a zero-mean jitter of the order of its free
                // acceleration (measured: median 0.026 m/s after one step of a resting
                // droplet). The surface tension it carries has reached the grid through λ.
                // So does every other skin particle, even one no constraint face holds this
                // step: moving those with their own solved velocity let a droplet spread on a
                // plane (32³) gain energy after it had come to rest (1e-6 J → 70 J in 200
                // steps), and so did keeping it only for skin more than a cell from any fluid
                // cell (1e3 J by step 342). A skin fragment far from the volume therefore
                // moves with the extrapolated grid velocity, which is 0 four cells out: it
                // stops rather than flies off (a skin-only droplet would need the 2 → 3 rule).
                let change = coupling.grid_change.take();
                drop(coupling);
                let skin: Vec<usize> = (0..sys.rows.len())
                    .filter(|&k| {
                        let i = sys.rows[k];
                        p.codim[i] == Codim::Sheet && p.thickness[i] == 0.0 && !p.fixed[i]
                    })
                    .collect();
                // Its velocity: PIC, or with FLIP `numerics.skin_pic_ratio` of PIC and the rest
                // `u** + Δv` (the grid's change through the solve); see that field's docs.
                let pic_ratio = match self.scene.numerics.transfer {
                    Transfer::Flip => self.scene.numerics.skin_pic_ratio,
                    _ => 1.0,
                };
                let mut xk: Vec<Vector3<f64>> = skin.iter().map(|&k| xs[k]).collect();
                for (j, &k) in skin.iter().enumerate() {
                    let pic = crate::grid::step::velocity_at(&self.grid, &xk[j]);
                    us[k] = match (&change, pic_ratio < 1.0) {
                        (Some(dv), true) => {
                            let flip = p.u[sys.rows[k]]
                                + crate::grid::step::field_at(&self.grid, dv, &xk[j]);
                            pic_ratio * pic + (1.0 - pic_ratio) * flip
                        }
                        _ => pic,
                    };
                }
                crate::grid::step::advect(&self.grid, &mut xk, dt, r.substeps, phi);
                for (j, &k) in skin.iter().enumerate() {
                    p.x[sys.rows[k]] = xk[j];
                    moved[k] = true;
                }
                surface_stats.iterations += r.solver_iterations;
                for (k, &i) in vol.iter().enumerate() {
                    p.x[i] = xv[k];
                    p.u[i] = uv[k];
                }
                r
            };
            surface_stats.calls = 1;
            // Advance the codim-1/2 particles with uⁿ⁺¹ (fixed ones stay), codim 3 ballistically.
            let lo = self.grid.origin;
            let hi = self.grid.origin
                + Vector3::new(
                    self.grid.n[0] as f64,
                    self.grid.n[1] as f64,
                    self.grid.n[2] as f64,
                ) * self.grid.dx;
            for (k, &i) in sys.rows.iter().enumerate() {
                p.u[i] = us[k];
                if !p.fixed[i] && !moved[k] {
                    p.x[i] = (p.x[i] + dt * us[k]).sup(&lo).inf(&hi);
                }
            }
            for i in 0..p.len() {
                if p.codim[i] == Codim::Droplet {
                    p.x[i] = (p.x[i] + dt * p.u[i]).sup(&lo).inf(&hi);
                }
            }
            surface_stats.seconds = surface_seconds + report.projection_seconds;
            report
        } else {
            step(
                &mut self.grid,
                self.backend.as_mut(),
                &mut p.x,
                &mut p.u,
                &p.m,
                dt,
                &self.params,
                phi,
            )
            .map_err(|e| fail(self.state.step, e))?
        };
        let p = &self.state.particles;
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
                surface: surface_seconds,
                total: clock.elapsed().as_secs_f64(),
            },
            pressure: SolverStats {
                iterations: report.solver_iterations,
                residual: report.solver_residual,
                solver: report.solver_name.clone(),
            },
            viscosity: EffectStats {
                calls: report.viscosity_solves,
                iterations: report.viscosity_iterations,
                seconds: report.viscosity_seconds,
            },
            surface_tension: surface_stats,
            transitions,
            non_diffusive,
            skin_edges,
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
