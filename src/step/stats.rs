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
    /// Codim-1/2 side before the solve: transitions, body forces, MLS viscosity, operators,
    /// control areas, `f̄` and `L̄` (0 when off). The coupled solve itself is in `projection`.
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
    /// The direct LU answered after the configured solver failed.
    pub fallback: bool,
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
