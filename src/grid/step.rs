//! One time step of a volume alone on the MAC grid (paper Alg. 1 steps 4, 5, 6, 7, 8 and 1
//! without codim-1/2 particles): particles → grid, gravity, grid viscosity, free-surface
//! projection, velocity extrapolation, grid → particles, then RK2 advection through the grid
//! velocity in CFL-limited substeps. A convenience over [`super::MacBackend`]'s pieces for
//! studies and tests; a scene's step is the pipeline of `crate::step`.

use super::backend::{FluidBackend, MacBackend, VolumeTarget};
use super::mac::MacGrid;
use super::projection::SolidPhi;
use super::transfer::GridTransfer;
use crate::solver::{LinearSolver, Params, SolveError, SolverSpec};
use nalgebra::Vector3;

/// Parameters of a volume step.
#[derive(Debug, Clone)]
pub struct FluidParams {
    /// Gravity (m/s²); `None` when the scene does not enable it.
    pub gravity: Option<Vector3<f64>>,
    /// Largest CFL number `|u|max Δt / Δx` per advection substep. Default 1.
    pub max_cfl: f64,
    /// Pressure (and grid-viscosity) solver. Default `cg-mic0`; with `cg-mg` the viscosity
    /// keeps `cg-mic0` ([`SolverSpec::for_faces`]).
    pub solver: SolverSpec,
    /// Pressure solve relative tolerance. Default 1e-9.
    pub tol: f64,
    /// Kinematic viscosity ν (m²/s); `None` when the scene does not enable viscosity (then
    /// no viscosity matrix is built). Default `None`.
    pub viscosity: Option<f64>,
    /// Rest density ρ (kg/m³), for the volume correction: a particle's volume is `m/ρ`.
    /// Default 1000.
    pub density: f64,
    /// Volume correction stiffness κ ∈ (0, 1]: cells holding more particle volume than they
    /// can (`r_c > 1`, see [`super::volume::cell_fill`]) are projected towards
    /// `div u = κ (r_c − 1)/Δt`, so compressed fluid re-expands over about `1/κ` steps.
    /// Interior fluid cells with `r_c < 1` are pulled together at the same rate. `None` = off.
    /// Default `Some(1.0)` (see docs/accuracy/grid.md for the measured choice).
    pub volume_correction: Option<f64>,
    /// The viscous term's discretisation. Default the decoupled one.
    pub viscosity_form: super::viscosity::ViscosityForm,
}

impl Default for FluidParams {
    fn default() -> Self {
        Self {
            gravity: Some(Vector3::new(0.0, 0.0, -9.81)),
            max_cfl: 1.0,
            solver: SolverSpec::CG_MIC0,
            tol: 1e-9,
            viscosity: None,
            density: 1000.0,
            volume_correction: Some(1.0),
            viscosity_form: super::viscosity::ViscosityForm::default(),
        }
    }
}

/// What a step did.
#[derive(Debug, Clone, Default)]
pub struct StepReport {
    /// Pressure-solve iterations.
    pub solver_iterations: usize,
    /// Final relative residual of the pressure solve (0 when there was nothing to solve).
    pub solver_residual: f64,
    /// The solver that answered ([`crate::solver::SolveInfo::solver`]).
    pub solver_name: String,
    /// Viscosity solves run (3 per step when enabled, 0 otherwise).
    pub viscosity_solves: usize,
    /// Viscosity solver iterations, all components.
    pub viscosity_iterations: usize,
    /// Advection substeps.
    pub substeps: usize,
    /// Largest particle speed after the step (m/s).
    pub max_speed: f64,
    /// Seconds in particle↔grid transfers (both directions).
    pub transfer_seconds: f64,
    /// Seconds in labelling, projection and extrapolation.
    pub projection_seconds: f64,
    /// Seconds in viscosity (0 when disabled).
    pub viscosity_seconds: f64,
    /// Seconds in advection.
    pub advection_seconds: f64,
}

/// Advance codim-0 particles (`x` m, `u` m/s, `m` kg) by `dt` (s) through `transfer`.
///
/// # Errors
/// [`SolveError`] from the viscosity or pressure solve. Both come before grid→particle and
/// advection, so on an error `x` and `u` are unchanged (the grid is not).
#[allow(clippy::too_many_arguments)]
pub fn step<T: GridTransfer + ?Sized>(
    grid: &mut MacGrid,
    transfer: &mut T,
    x: &mut [Vector3<f64>],
    u: &mut [Vector3<f64>],
    m: &[f64],
    dt: f64,
    params: &FluidParams,
    solid_phi: Option<SolidPhi<'_>>,
) -> Result<StepReport, SolveError> {
    // The backend owns its grid: lend it this one for the step (a one-cell placeholder stands
    // in meanwhile).
    let placeholder = MacGrid::new([1, 1, 1], 1.0, Vector3::zeros());
    let mut backend = MacBackend::new(std::mem::replace(grid, placeholder), transfer);
    backend.viscosity_form = params.viscosity_form;
    let r = volume_step(&mut backend, x, u, m, dt, params, solid_phi);
    *grid = backend.grid;
    r
}

fn volume_step<T: GridTransfer + ?Sized>(
    b: &mut MacBackend<&mut T>,
    x: &mut [Vector3<f64>],
    u: &mut [Vector3<f64>],
    m: &[f64],
    dt: f64,
    params: &FluidParams,
    solid_phi: Option<SolidPhi<'_>>,
) -> Result<StepReport, SolveError> {
    let sp = Params {
        tol: params.tol,
        ..Params::default()
    };
    let clock = std::time::Instant::now();
    b.to_grid(x, u, m);
    let mut transfer_seconds = clock.elapsed().as_secs_f64();
    if let Some(g) = params.gravity {
        b.add_acceleration(g, dt);
    }
    let clock = std::time::Instant::now();
    b.classify(x, solid_phi);
    let mut viscosity_seconds = 0.0;
    let (mut viscosity_solves, mut viscosity_iterations) = (0, 0);
    if let Some(nu) = params.viscosity {
        let cv = std::time::Instant::now();
        let mut solvers: [Box<dyn LinearSolver>; 3] =
            std::array::from_fn(|_| params.solver.for_faces().build(sp));
        viscosity_iterations = b.viscosity(nu, dt, &mut solvers)?.1;
        viscosity_solves = 3;
        viscosity_seconds = cv.elapsed().as_secs_f64();
    }
    b.set_volume_target(params.volume_correction.map(|kappa| VolumeTarget {
        x,
        m,
        sources: None,
        density: params.density,
        kappa,
        dt,
    }));
    let info = b.project(params.solver.build(sp).as_mut())?;
    b.extrapolate();
    let projection_seconds = clock.elapsed().as_secs_f64() - viscosity_seconds;
    let clock = std::time::Instant::now();
    b.to_particles(x, u);
    transfer_seconds += clock.elapsed().as_secs_f64();
    let clock = std::time::Instant::now();
    // RK2 (midpoint) advection through the grid velocity, CFL-limited.
    let umax = u.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let substeps = super::advect::substeps(umax, dt, params.max_cfl, b.grid.dx);
    b.advect(x, dt, substeps, solid_phi);
    let advection_seconds = clock.elapsed().as_secs_f64();
    Ok(StepReport {
        solver_iterations: info.iterations,
        solver_residual: info.residual,
        solver_name: info.solver.clone(),
        viscosity_solves,
        viscosity_iterations,
        substeps,
        max_speed: u.iter().map(|v| v.norm()).fold(0.0, f64::max),
        transfer_seconds,
        projection_seconds,
        viscosity_seconds,
        advection_seconds,
    })
}
