//! One time step for codim-0 particles on the MAC grid (SPEC §5 steps 4, 5, 7, 8 and 1 for
//! the volume alone): particles→grid, gravity, free-surface projection, velocity extrapolation,
//! grid→particles, then RK2 advection through the grid velocity in CFL-limited substeps.
//! Grid viscosity runs between gravity and projection; with codim-1/2 particles the
//! projection is the monolithic coupled solve ([`step_coupled`]).

use super::mac::MacGrid;
use super::projection::{cell_fill, faces, project_with_target, CellLabel, Domain, SolidPhi};
use super::transfer::FluidBackend;
use crate::solver::SolveError;
use nalgebra::Vector3;
use rayon::prelude::*;

/// Parameters of a volume step.
#[derive(Debug, Clone)]
pub struct FluidParams {
    /// Gravity (m/s²); `None` when the scene does not enable it.
    pub gravity: Option<Vector3<f64>>,
    /// Largest CFL number `|u|max Δt / Δx` per advection substep. Default 1.
    pub max_cfl: f64,
    /// Pressure solver name (see `solver::by_name`). Default `cg-mic0`.
    pub solver: String,
    /// Pressure solve relative tolerance. Default 1e-9.
    pub tol: f64,
    /// Kinematic viscosity ν (m²/s); `None` when the scene does not enable viscosity (then
    /// no viscosity matrix is built). Default `None`.
    pub viscosity: Option<f64>,
    /// Rest density ρ (kg/m³), for the volume correction: a particle's volume is `m/ρ`.
    /// Default 1000.
    pub density: f64,
    /// Volume correction stiffness κ ∈ (0, 1]: cells holding more particle volume than they
    /// can (`r_c > 1`, see [`super::projection::cell_fill`]) are projected towards
    /// `div u = κ (r_c − 1)/Δt`, so compressed fluid re-expands over about `1/κ` steps.
    /// Interior fluid cells with `r_c < 1` are pulled together at the same rate. `None` = off.
    /// Default `Some(1.0)` (see docs/accuracy/grid.md for the measured choice).
    pub volume_correction: Option<f64>,
}

impl Default for FluidParams {
    fn default() -> Self {
        Self {
            gravity: Some(Vector3::new(0.0, 0.0, -9.81)),
            max_cfl: 1.0,
            solver: "cg-mic0".into(),
            tol: 1e-9,
            viscosity: None,
            density: 1000.0,
            volume_correction: Some(1.0),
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

/// Advance codim-0 particles (`x` m, `u` m/s, `m` kg) by `dt` (s).
///
/// # Errors
/// [`SolveError`] from the viscosity or pressure solve. Both come before grid→particle and
/// advection, so on an error `x` and `u` are unchanged (the grid is not).
#[allow(clippy::too_many_arguments)]
pub fn step(
    grid: &mut MacGrid,
    backend: &mut dyn FluidBackend,
    x: &mut [Vector3<f64>],
    u: &mut [Vector3<f64>],
    m: &[f64],
    dt: f64,
    params: &FluidParams,
    solid_phi: Option<SolidPhi<'_>>,
) -> Result<StepReport, SolveError> {
    step_coupled(grid, backend, x, u, m, dt, params, solid_phi, None)
}

/// [`step`] with the codim-1/2 particles coupled in (SPEC §7): the projection becomes the
/// monolithic solve of [`crate::coupling::solve_coupled`] through `coupled_solver`, which also
/// sets `coupling.u` to `uⁿ⁺¹`. `x`, `u`, `m` are the codim-0 particles only; the codim-1/2
/// particles are advected by the caller. `None` is exactly [`step`].
///
/// # Errors
/// As [`step`]; both solves come before any particle moves.
#[allow(clippy::too_many_arguments)]
pub fn step_coupled(
    grid: &mut MacGrid,
    backend: &mut dyn FluidBackend,
    x: &mut [Vector3<f64>],
    u: &mut [Vector3<f64>],
    m: &[f64],
    dt: f64,
    params: &FluidParams,
    solid_phi: Option<SolidPhi<'_>>,
    coupling: Option<(&mut crate::coupling::Coupling<'_>, &str)>,
) -> Result<StepReport, SolveError> {
    let clock = std::time::Instant::now();
    backend.p2g(grid, x, u, m);
    let mut transfer_seconds = clock.elapsed().as_secs_f64();
    if let Some(g) = params.gravity {
        for a in 0..3 {
            // On every face: faces away from the fluid are overwritten by extrapolation, and a
            // face the pressure acts on must feel gravity too, or a hydrostatic state is not
            // at rest where a cut cell holds no particle.
            if g[a] != 0.0 {
                grid.u[a].iter_mut().for_each(|v| *v += g[a] * dt);
            }
        }
    }
    let clock = std::time::Instant::now();
    let dom = Domain::new(grid, x, solid_phi);
    let mut viscosity_seconds = 0.0;
    let (mut viscosity_solves, mut viscosity_iterations) = (0, 0);
    if let Some(nu) = params.viscosity {
        let cv = std::time::Instant::now();
        viscosity_iterations =
            super::viscosity::apply_viscosity(grid, &dom, nu, dt, &params.solver, params.tol)?;
        viscosity_solves = 3;
        viscosity_seconds = cv.elapsed().as_secs_f64();
    }
    let target = params.volume_correction.map(|kappa| {
        let mut fill = cell_fill(grid, x, m, params.density);
        if let Some((c, _)) = &coupling {
            // A volume's skin is part of its volume (films carry little mass).
            let skin = cell_fill(grid, c.x, &c.surface.mass, params.density);
            fill.iter_mut().zip(skin).for_each(|(f, s)| *f += s);
        }
        volume_target(grid, &dom, &fill, kappa, dt)
    });
    let info = match coupling {
        None => {
            let info =
                project_with_target(grid, &dom, target.as_deref(), &params.solver, params.tol)?;
            extrapolate(grid, &dom);
            info
        }
        Some((c, coupled_solver)) => {
            // Only a FLIP skin needs the change (`Coupling::want_grid_change`).
            let before = c.want_grid_change.then(|| grid.u.clone());
            let info = crate::coupling::solve_coupled(
                grid,
                &dom,
                target.as_deref(),
                c,
                params.density,
                dt,
                coupled_solver,
                params.tol,
            )?;
            extrapolate(grid, &dom);
            c.grid_change = before.map(|b| velocity_change(grid, &dom, &b));
            info
        }
    };
    let projection_seconds = clock.elapsed().as_secs_f64() - viscosity_seconds;
    let clock = std::time::Instant::now();
    backend.g2p(grid, x, u);
    transfer_seconds += clock.elapsed().as_secs_f64();
    let clock = std::time::Instant::now();
    // RK2 (midpoint) advection through the grid velocity, CFL-limited.
    let umax = u.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let substeps = ((umax * dt / (params.max_cfl * grid.dx)).ceil() as usize).max(1);
    advect(grid, x, dt, substeps, solid_phi);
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

/// RK2 (midpoint) advection of `x` (m) through the grid velocity over `dt` (s) in `substeps`
/// equal substeps, clamped to half a cell inside the grid and pushed out of solids.
pub fn advect(
    grid: &MacGrid,
    x: &mut [Vector3<f64>],
    dt: f64,
    substeps: usize,
    solid_phi: Option<SolidPhi<'_>>,
) {
    let h = dt / substeps.max(1) as f64;
    let lo = grid.origin + Vector3::repeat(0.5 * grid.dx);
    let hi = grid.origin
        + Vector3::new(grid.n[0] as f64, grid.n[1] as f64, grid.n[2] as f64) * grid.dx
        - Vector3::repeat(0.5 * grid.dx);
    // Each particle moves on its own: parallel, and the same for any thread count.
    x.par_iter_mut().for_each(|xp| {
        for _ in 0..substeps.max(1) {
            let v1 = velocity_at(grid, xp);
            let mid = *xp + 0.5 * h * v1;
            let v2 = velocity_at(grid, &mid);
            *xp = (*xp + h * v2).sup(&lo).inf(&hi);
            if let Some(phi) = solid_phi {
                push_out_of_solid(phi, xp, grid.dx);
            }
        }
    });
}

/// The volume correction's divergence target (1/s) per cell: `κ (r_c − 1)/Δt` where the
/// cell is over-full (`r_c > 1`), or under-full and interior; 0 elsewhere. Interior means that
/// the cell and its six face neighbours are fluid cells whose faces inside the grid are all
/// fully open (measured: counting diagonal neighbours too keeps fewer cells and lets the dam
/// break lose 5.3% instead of 3.7%). Surface and cut cells are partly empty by nature and are never pulled together; interior ones are,
/// so gaps that FLIP noise opens close again.
fn volume_target(grid: &MacGrid, dom: &Domain, fill: &[f64], kappa: f64, dt: f64) -> Vec<f64> {
    let n = grid.n;
    let mut clean = vec![false; fill.len()];
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let c = grid.cell_index(i, j, k);
                let idx = [i, j, k];
                clean[c] = dom.label[c] == CellLabel::Fluid
                    && faces(grid, i, j, k).iter().all(|&(a, lo, hi)| {
                        (idx[a] == 0 || dom.theta[a][lo] == 1.0)
                            && (idx[a] + 1 == n[a] || dom.theta[a][hi] == 1.0)
                    });
            }
        }
    }
    let mut t = vec![0.0; fill.len()];
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let c = grid.cell_index(i, j, k);
                if dom.label[c] != CellLabel::Fluid {
                    continue;
                }
                let r = fill[c];
                let interior = || {
                    let idx = [i, j, k];
                    clean[c]
                        && (0..3).all(|a| {
                            let mut ok = true;
                            for q in [idx[a].wrapping_sub(1), idx[a] + 1] {
                                if q < n[a] {
                                    let mut nb = idx;
                                    nb[a] = q;
                                    ok &= clean[grid.cell_index(nb[0], nb[1], nb[2])];
                                }
                            }
                            ok
                        })
                };
                if r > 1.0 || (r < 1.0 && interior()) {
                    t[c] = kappa * (r - 1.0) / dt;
                }
            }
        }
    }
    t
}

/// Move a particle that ended inside a solid (`φ < 0`) back along `∇φ` (central differences)
/// to `φ = Δx/4`.
fn push_out_of_solid(phi: SolidPhi<'_>, x: &mut Vector3<f64>, dx: f64) {
    let d = phi(x);
    if d >= 0.0 {
        return;
    }
    let e = 1e-3 * dx;
    let grad = Vector3::from_fn(|a, _| {
        let mut p = *x;
        let mut q = *x;
        p[a] += e;
        q[a] -= e;
        (phi(&p) - phi(&q)) / (2.0 * e)
    });
    let gn = grad.norm();
    if gn > 0.0 {
        *x += grad / gn * (0.25 * dx - d);
    }
}

/// Trilinear grid velocity at `x` (0 outside).
pub fn velocity_at(grid: &MacGrid, x: &Vector3<f64>) -> Vector3<f64> {
    field_at(grid, &grid.u, x)
}

/// Trilinear interpolation of a face field shaped like `grid.u` at `x` (0 outside the grid).
pub fn field_at(grid: &MacGrid, field: &[Vec<f64>; 3], x: &Vector3<f64>) -> Vector3<f64> {
    Vector3::from_fn(|a, _| {
        grid.stencil(a, x).map_or(0.0, |st| {
            (0..8).map(|s| st.w[s] * field[a][st.idx[s]]).sum()
        })
    })
}

/// The change of the face velocities made by the projection, `vⁿ⁺¹ − v**` (m/s), known on
/// the faces next to a fluid cell and extrapolated from there like the velocity itself, so
/// that a particle outside the fluid cells (a skin) can take a FLIP update from it.
fn velocity_change(grid: &mut MacGrid, dom: &Domain, before: &[Vec<f64>; 3]) -> [Vec<f64>; 3] {
    let mut delta: [Vec<f64>; 3] = std::array::from_fn(|a| {
        grid.u[a]
            .iter()
            .zip(&before[a])
            .map(|(n, o)| n - o)
            .collect()
    });
    std::mem::swap(&mut grid.u, &mut delta);
    extrapolate(grid, dom);
    std::mem::swap(&mut grid.u, &mut delta);
    delta
}

/// Faces adjacent to a fluid cell are known; every other open face takes the mean of its
/// known face-neighbours (same component), layer by layer, 4 layers deep; the rest are 0.
fn extrapolate(grid: &mut MacGrid, dom: &Domain) {
    for a in 0..3 {
        let d = grid.face_dims(a);
        let len = grid.u[a].len();
        let mut known = vec![false; len];
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..d[0] {
                    known[grid.face_index(a, i, j, k)] = dom.touches_fluid(grid, a, [i, j, k]);
                }
            }
        }
        for _layer in 0..4 {
            let mut next = known.clone();
            let mut vals = grid.u[a].clone();
            for k in 0..d[2] {
                for j in 0..d[1] {
                    for i in 0..d[0] {
                        let f = grid.face_index(a, i, j, k);
                        if known[f] {
                            continue;
                        }
                        let (mut s, mut c) = (0.0, 0);
                        let idx = [i as isize, j as isize, k as isize];
                        for b in 0..3 {
                            for off in [-1isize, 1] {
                                let mut q = idx;
                                q[b] += off;
                                if q.iter()
                                    .zip(&d)
                                    .all(|(&v, &dim)| v >= 0 && (v as usize) < dim)
                                {
                                    let g = grid.face_index(
                                        a,
                                        q[0] as usize,
                                        q[1] as usize,
                                        q[2] as usize,
                                    );
                                    if known[g] {
                                        s += grid.u[a][g];
                                        c += 1;
                                    }
                                }
                            }
                        }
                        if c > 0 {
                            vals[f] = s / c as f64;
                            next[f] = true;
                        }
                    }
                }
            }
            grid.u[a] = vals;
            known = next;
        }
        for (v, k) in grid.u[a].iter_mut().zip(&known) {
            if !k {
                *v = 0.0;
            }
        }
        for (v, &t) in grid.u[a].iter_mut().zip(&dom.theta[a]) {
            if t == 0.0 {
                *v = 0.0;
            }
        }
    }
}
