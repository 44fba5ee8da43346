//! What one step did, as written to `stats.jsonl`.

use super::energy::Energy;
use crate::solver::ReuseStats;
use crate::transitions::TransitionReport;
use serde::Serialize;

/// What one step did, as written to `stats.jsonl`.
#[derive(Debug, Clone, Default, Serialize)]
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
    /// The energy budget of the state at the start of the step ([`Energy`]).
    pub energy: Energy,
    /// Volume estimate (m³): the half-full estimate of all particles
    /// ([`crate::grid::volume::VolumeEstimate::half_full`]).
    pub volume: f64,
    /// Wall seconds per stage.
    pub wall: Wall,
    /// The projection, or the coupled solve when codim-1/2 forces are on.
    pub pressure: SolverStats,
    /// Grid viscosity solves (zero calls when the scene does not enable viscosity).
    pub viscosity: EffectStats,
    /// Codim-1/2 forces: MLS viscosity and the coupled or film solve (zero when off; never
    /// built when not enabled).
    pub surface_tension: EffectStats,
    /// The coupling that solved (empty without codim-1/2 forces).
    pub coupling: &'static str,
    /// Solver set-ups this step and how many reused the last pattern's analysis, per system.
    pub solver_reuse: SolverReuse,
    /// MLS point clouds built this step (zero when no MLS effect is enabled).
    pub mls_builds: u64,
    /// Codimension transitions this step (zero when transitions are off).
    pub transitions: TransitionReport,
    /// Codim-1 particles inserted and removed by reseeding this step (zero when off).
    pub reseeding: crate::reseed::ReseedReport,
    /// Codim-1/2 particles whose MLS Laplacian row had a non-negative centre weight this step
    /// (no diffusion stencil): they got no surface tension (see
    /// [`crate::forces::SurfaceSystem::non_diffusive`]). Zero without surface tension.
    pub non_diffusive: usize,
    /// Skin particles on a contact line (an open skin edge within `h` of a solid) that got the
    /// edge tension this step ([`crate::forces::ContactLine`]).
    pub skin_edges: usize,
    /// Per codim-1/2 force that counts something: name and count.
    pub force_counts: Vec<(&'static str, usize)>,
    /// Advection substeps.
    pub substeps: usize,
    /// The largest `ω Δt` of a free filament particle's spacing wave
    /// ([`crate::forces::filament::spacing_wave_frequency`]); 0 without the filament pressure.
    pub filament_wave_step: f64,
    /// The closed films and the gas they hold ([`super::enclosed_gas`]); empty without the
    /// `enclosed-gas` effect.
    pub bubbles: Vec<BubbleStats>,
    /// The largest capillary Courant number `Δt √(2σ/m)` of a free film particle at the
    /// step's start, with the file's `Δt` ([`super::capillary`]); 0 without free film.
    pub film_courant: f64,
    /// Equal steps this step was taken in for its films (1 unless `film_courant` was above
    /// `numerics.max_film_courant` with `film_step = "substep"`, the default).
    pub film_substeps: usize,
    /// What left through the box's open faces (`domain.outflow`).
    pub outflow: super::outflow::OutflowReport,
}

impl StepStats {
    /// Fold in the statistics of the next substep of the same step: counts, calls and wall
    /// times add up, the energy at the step's start stays, a solve that fell back to the
    /// direct LU stays, and the rest is the later one's.
    pub fn absorb(&mut self, o: StepStats) {
        let w = &mut self.wall;
        w.emit += o.wall.emit;
        w.transfer += o.wall.transfer;
        w.projection += o.wall.projection;
        w.viscosity += o.wall.viscosity;
        w.advection += o.wall.advection;
        w.surface += o.wall.surface;
        w.transitions += o.wall.transitions;
        for (a, b) in [
            (&mut self.viscosity, &o.viscosity),
            (&mut self.surface_tension, &o.surface_tension),
        ] {
            a.calls += b.calls;
            a.iterations += b.iterations;
            a.seconds += b.seconds;
        }
        // A fallback in an earlier substep is kept: it is what a reader looks for. The
        // solver's iterations and seconds add up over the substeps.
        let iterations = self.pressure.iterations + o.pressure.iterations;
        let setup = self.pressure.setup_seconds + o.pressure.setup_seconds;
        let solve = self.pressure.solve_seconds + o.pressure.solve_seconds;
        if !self.pressure.fallback || o.pressure.fallback {
            self.pressure = o.pressure;
        }
        self.pressure.iterations = iterations;
        self.pressure.setup_seconds = setup;
        self.pressure.solve_seconds = solve;
        self.coupling = o.coupling;
        self.transitions += o.transitions;
        self.reseeding.inserted += o.reseeding.inserted;
        self.reseeding.removed += o.reseeding.removed;
        self.non_diffusive = self.non_diffusive.max(o.non_diffusive);
        self.skin_edges = o.skin_edges;
        self.force_counts = o.force_counts;
        self.substeps += o.substeps;
        self.filament_wave_step = self.filament_wave_step.max(o.filament_wave_step);
        self.outflow.particles += o.outflow.particles;
        self.outflow.mass += o.outflow.mass;
    }
}

/// Wall-clock seconds of one step, by stage.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Wall {
    /// Emitting new particles.
    pub emit: f64,
    /// Particle↔grid transfers.
    pub transfer: f64,
    /// Labels, projection or coupled solve, extrapolation.
    pub projection: f64,
    /// Grid viscosity.
    pub viscosity: f64,
    /// Advection.
    pub advection: f64,
    /// Codim-1/2 side before the solve: body forces, MLS viscosity, operators, control
    /// areas, `f̄` and `L̄`, reseeding (0 when off). The coupled solve itself is in
    /// `projection`.
    pub surface: f64,
    /// Codim transitions (paper §8; 0 when off).
    pub transitions: f64,
    /// The whole step.
    pub total: f64,
}

/// A linear solve's outcome.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SolverStats {
    /// Iterations, summed over the step's solves (a step divided for its films solves once a
    /// substep).
    pub iterations: usize,
    /// Final relative residual (of the step's last solve).
    pub residual: f64,
    /// The solver that answered: the configured one, or `"NAME → direct (fallback)"` when
    /// the iterative solve failed and the direct LU took over (empty when nothing was solved).
    pub solver: String,
    /// The direct LU answered after the configured solver failed.
    pub fallback: bool,
    /// Why the configured solver failed, when the direct LU answered.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fallback_reason: Option<String>,
    /// Wall seconds in the solver's set-up (preconditioner or factorisation), summed over the
    /// step's solves; the rest of `wall.projection` is the assembly and the update.
    pub setup_seconds: f64,
    /// Wall seconds in the iterations (or the direct solve), summed over the step's solves.
    pub solve_seconds: f64,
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

/// Solver set-up reuse per system ([`crate::solver::LinearSolver::reuse`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct SolverReuse {
    /// The projection.
    pub pressure: ReuseStats,
    /// The coupled and film systems.
    pub coupled: ReuseStats,
    /// Grid and MLS viscosity.
    pub viscosity: ReuseStats,
}

impl SolverReuse {
    /// The counts since `before`.
    pub fn since(&self, before: &SolverReuse) -> SolverReuse {
        SolverReuse {
            pressure: self.pressure.since(&before.pressure),
            coupled: self.coupled.since(&before.coupled),
            viscosity: self.viscosity.since(&before.viscosity),
        }
    }
}

/// One closed film's gas in a step ([`super::enclosed_gas`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct BubbleStats {
    /// Its film particles.
    pub particles: usize,
    /// The volume it encloses at the step's start (m³).
    pub volume: f64,
    /// The gas's excess pressure over the ambient at the step's end (Pa).
    pub pressure: f64,
}
