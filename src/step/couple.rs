//! The solve of paper Alg. 1 step 7: with codim-1/2 forces the coupling (eq. 24, or another
//! [`crate::coupling::Coupling`]), otherwise the plain free-surface projection; then the
//! velocity is extrapolated beyond the liquid.

use super::{SolverStats, Stage, StageId, StepContext, StepError};
use crate::coupling::{CouplingInput, CouplingSolvers};
use crate::grid::FluidBackend;
use crate::particles::Codim;
use crate::scene::format::FreeSurface;
use crate::solver::SolveInfo;
use nalgebra::Vector3;

/// The solve stage.
#[derive(Debug, Clone, Copy, Default)]
pub struct Couple;

fn record(
    ctx: &mut StepContext<'_>,
    info: Option<&SolveInfo>,
    solves: &[SolveInfo],
    iterations: usize,
    residual: f64,
) {
    ctx.stats.pressure = SolverStats {
        iterations,
        residual,
        solver: info.map(|i| i.solver.clone()).unwrap_or_default(),
        fallback: info.is_some_and(|i| i.fallback),
        fallback_reason: info.and_then(|i| i.fallback_reason.clone()),
        setup_seconds: solves.iter().map(|i| i.setup_seconds).sum(),
        solve_seconds: solves.iter().map(|i| i.solve_seconds).sum(),
    };
}

/// A free film keeps only the normal part of the solve's change of its velocity:
/// `u ← u** + n (n · (u − u**))` for every free film row `(k, n, u**)` not held by a ring
/// ([`held_films`]).
///
/// With a uniform σ the capillary force on a sheet is `σ κ n` (the exact `∇²x = κ n`): it has
/// no part in the sheet's plane, and what the MLS `∇²x` has there is the error of the fit,
/// largest where a neighbourhood is irregular or one-sided. Next to a rim it was not small: on
/// a retracting disc film (τ = 0.1 mm, σ = 0.03 N/m, Δx = 1 mm) the film ahead of the rim
/// moved inwards at 0.2–0.3 m/s before the rim reached it, the rim gathered film that was
/// already moving, and the rim ran 26% above the Taylor–Culick speed with 86% of the
/// released surface energy in motion (Culick: 50%); with the projection it ran at +1.3% when
/// this was measured (docs/validation.md has the current figure). A volume's skin (thickness
/// 0) is not touched: it follows the grid.
fn keep_normal_change(
    u: &mut [Vector3<f64>],
    films: &[(usize, Vector3<f64>, Vector3<f64>)],
    held: &[bool],
) {
    for (&(k, n, before), _) in films.iter().zip(held).filter(|(_, &h)| !h) {
        if n.norm_squared() > 0.5 {
            let du = u[k] - before;
            u[k] = before + n * n.dot(&du);
        }
    }
}

/// Which of the free film rows `(k, ·, ·)` belong to a film held by a boundary: a piece of
/// film (its particles joined by links shorter than `h`) with a fixed particle (a ring's)
/// within `h` of one of its particles. Such a film keeps the solve's whole change
/// ([`keep_normal_change`] is for the others); none is held without fixed particles or `h`.
///
/// The change's part in the film's plane is the implicit tension's `L̄` acting on the
/// tangential velocity, which diffuses it (a viscosity `2σΔt/(ρτ)`): on a free film next to
/// a rim it made the rim 26% too fast, but on a film drawn out between two rings it is what
/// carries the rings' motion into the film, as a soap film's elasticity does. Without it the
/// middle of a drawn catenoid (R = 10 mm, τ = 0.1 mm, σ = 0.015 N/m) stayed where it was, all
/// the new area was inserted beside the rings out of their rows' mass (particles down to a
/// sixth of their mass, a seventh of the thickness, at 0.74 R of separation), and the film tore
/// before the fold at every ring speed but one of 2.5, 5, 7.5 and 10 mm/s; with it the
/// collapse is within 1–2.6% of the fold at all four (docs/validation.md).
fn held_films(
    films: &[(usize, Vector3<f64>, Vector3<f64>)],
    rows: &[usize],
    p: &crate::particles::Particles,
    rings: Option<&Rings>,
) -> Vec<bool> {
    let mut held = vec![false; films.len()];
    let Some(rings) = rings.filter(|_| !films.is_empty()) else {
        return held;
    };
    let h = rings.h;
    let xs: Vec<Vector3<f64>> = films.iter().map(|&(k, _, _)| p.x[rows[k]]).collect();
    let mut nb = Vec::new();
    for piece in crate::neighbors::CellGrid::new(&xs, h).pieces(&xs, h) {
        let touches = piece.iter().any(|&f| {
            crate::neighbors::NeighborSearch::within(&rings.search, &xs[f], h, &mut nb);
            !nb.is_empty()
        });
        if touches {
            for f in piece {
                held[f] = true;
            }
        }
    }
    held
}

/// The fixed particles (the rings') and their search at the support `h`, built once a step
/// for [`held_films`] and [`follow_boundary`]; `None` without fixed particles or a support.
struct Rings {
    /// Their particle indices.
    index: Vec<usize>,
    /// Their positions (m).
    x: Vec<Vector3<f64>>,
    search: crate::neighbors::CellGrid,
    /// The support `h` (m).
    h: f64,
}

impl Rings {
    fn new(p: &crate::particles::Particles, h: Option<f64>) -> Option<Self> {
        let h = h.filter(|h| *h > 0.0)?;
        let index: Vec<usize> = (0..p.len()).filter(|&i| p.fixed[i]).collect();
        if index.is_empty() {
            return None;
        }
        let x: Vec<Vector3<f64>> = index.iter().map(|&i| p.x[i]).collect();
        let search = crate::neighbors::CellGrid::new(&x, h);
        Some(Self {
            index,
            x,
            search,
            h,
        })
    }
}

/// A free filament keeps only the part of the solve's change of its velocity across its
/// tangent: `u ← u − t (t · (u − u**))` for every free filament row `(k, t, u**)`, when the
/// filament pressure ([`crate::forces::filament`]) moves it along itself.
///
/// The paper's filament tension `σ κ n S` is normal to the filament, and `L̄` acts on the three
/// velocity components alike: along a filament it diffuses the velocity with a viscosity of
/// `2σΔt/(ρ r_p)` (m²/s; 6·10⁻⁶, six times water's, at σ = 0.03 N/m, Δt = 0.1 ms, r = 1 mm),
/// which would damp the flow along the filament that the filament pressure drives.
fn drop_tangential_change(
    u: &mut [Vector3<f64>],
    filaments: &[(usize, Vector3<f64>, Vector3<f64>)],
) {
    for &(k, t, before) in filaments {
        if t.norm_squared() > 0.5 {
            let du = u[k] - before;
            u[k] -= t * t.dot(&du);
        }
    }
}

/// The distance from a fixed particle, as a share of `h`, within which a film particle moves
/// with it wholly ([`follow_boundary`]).
pub const ATTACHED: f64 = 0.25;

/// A free film held by a boundary moves along its plane with it: a film row `(k, n, ·)` whose
/// particle has a fixed particle (a ring's) within `h` takes that nearest fixed particle's
/// velocity in its tangent plane and keeps its own along `n`:
/// `u ← n (n · u) + (I − n nᵀ) u_ring`.
///
/// [`keep_normal_change`] leaves a film no way to follow a ring that moves in the film's own
/// plane: on a cylinder film between two rings moved apart along the axis (R = 10 mm,
/// 5 mm/s each) the film's end rows stayed where they were while the rings left them (0.2 mm
/// behind after 40 steps), and the film tore from its rings as soon as they were `h` away.
/// Held, the film is pulled out of the ring the way a soap film is drawn from the wire's
/// meniscus, and reseeding fills the band it stretches.
///
/// A film particle closer than [`ATTACHED`]` · h` to the fixed particle is on the ring (the
/// rows a ring is seeded with) and takes its whole velocity: such a row's neighbourhood is the
/// film on one side and the ring's line through it, its normal can tilt far off the film's
/// (measured: 45°, with the particle thrown at 23 m/s in one step on a drawn catenoid), and a
/// film's edge on its wire moves with the wire.
fn follow_boundary(
    u: &mut [Vector3<f64>],
    films: &[(usize, Vector3<f64>, Vector3<f64>)],
    rows: &[usize],
    p: &crate::particles::Particles,
    rings: &Rings,
) {
    let mut nb = Vec::new();
    for &(k, n, _) in films {
        if n.norm_squared() < 0.5 {
            continue;
        }
        let x = p.x[rows[k]];
        crate::neighbors::NeighborSearch::within(&rings.search, &x, rings.h, &mut nb);
        let nearest = nb
            .iter()
            .copied()
            .min_by(|&a, &b| (rings.x[a] - x).norm().total_cmp(&(rings.x[b] - x).norm()));
        if let Some(j) = nearest {
            let ring = p.u[rings.index[j]];
            if (rings.x[j] - x).norm() < ATTACHED * rings.h {
                u[k] = ring;
            } else {
                u[k] = n * n.dot(&u[k]) + (ring - n * n.dot(&ring));
            }
        }
    }
}

impl Couple {
    /// Outward unit normals of a volume's skin, subset order (zero for films and filaments).
    fn skin_normals(ctx: &StepContext<'_>, rows: &[usize]) -> Vec<Vector3<f64>> {
        let p = &ctx.state.particles;
        rows.iter()
            .map(|&i| {
                if p.codim[i] == Codim::Sheet && p.thickness[i] == 0.0 {
                    p.normal[i]
                } else {
                    Vector3::zeros()
                }
            })
            .collect()
    }

    /// The free filament rows `(k, tangent, u**)` when the filament pressure is on (none
    /// otherwise: the bud tension along the tangent stays in the solve).
    fn free_filament_rows(
        ctx: &StepContext<'_>,
        surface: &super::SurfaceState,
    ) -> Vec<(usize, Vector3<f64>, Vector3<f64>)> {
        let Some(sc) = ctx.config.surface.filter(|_| ctx.config.filament_pressure) else {
            return Vec::new();
        };
        let p = &ctx.state.particles;
        let mut free = vec![false; p.len()];
        for i in crate::forces::filament::free_filaments(p, sc.h) {
            free[i] = true;
        }
        surface
            .system
            .rows
            .iter()
            .enumerate()
            .filter(|(_, &i)| free[i])
            .map(|(k, &i)| (k, p.normal[i], surface.u[k]))
            .collect()
    }

    fn coupled(ctx: &mut StepContext<'_>) -> Result<(), StepError> {
        let Some(mut surface) = ctx.surface.take() else {
            return Ok(());
        };
        let grid = ctx.has_grid();
        let normals = grid.then(|| Self::skin_normals(ctx, &surface.system.rows));
        let p = &ctx.state.particles;
        let volume_skin: Vec<bool> = surface
            .system
            .rows
            .iter()
            .map(|&i| p.is_volume_skin(i))
            .collect();
        // Only a FLIP skin needs the grid's change through the solve.
        if grid && ctx.config.skin_pic_ratio < 1.0 {
            ctx.backend.save_velocity();
        }
        // A free film's rows before the solve, for `keep_normal_change` after it.
        let films: Vec<(usize, Vector3<f64>, Vector3<f64>)> = surface
            .system
            .rows
            .iter()
            .enumerate()
            .filter(|&(_, &i)| p.is_free_film(i))
            .map(|(k, &i)| (k, p.normal[i], surface.u[k]))
            .collect();
        let filaments = Self::free_filament_rows(ctx, &surface);
        let input = CouplingInput {
            surface: &surface.system,
            x: &surface.x,
            u: &mut surface.u,
            skin_normals: normals.as_deref(),
            ghost_fluid: ctx.config.free_surface == FreeSurface::GhostFluid,
            volume_skin: Some(&volume_skin),
            density: ctx.config.density,
            dt: ctx.config.dt,
            volume_particles: ctx.grid.index.len(),
            keep_system: ctx.keep_system,
        };
        let volume: Option<&mut dyn FluidBackend> =
            if grid { Some(&mut *ctx.backend) } else { None };
        let report = ctx.coupling.solve(
            input,
            volume,
            CouplingSolvers {
                coupled: ctx.solvers.coupled.as_mut(),
                pressure: Some(ctx.solvers.pressure.as_mut()),
            },
        )?;
        let rings = Rings::new(p, ctx.config.surface.map(|sc| sc.h));
        let held = held_films(&films, &surface.system.rows, p, rings.as_ref());
        keep_normal_change(&mut surface.u, &films, &held);
        if let Some(rings) = &rings {
            follow_boundary(&mut surface.u, &films, &surface.system.rows, p, rings);
        }
        drop_tangential_change(&mut surface.u, &filaments);
        if grid {
            ctx.backend.extrapolate();
        }
        let (it, res) = (report.iterations(), report.residual());
        record(ctx, report.answered_by(), &report.solves, it, res);
        ctx.stats.surface_tension.iterations += it;
        ctx.stats.surface_tension.calls = 1;
        ctx.stats.coupling = ctx.coupling.name();
        ctx.surface = Some(surface);
        ctx.coupled = Some(report);
        Ok(())
    }
}

impl Stage for Couple {
    fn name(&self) -> &'static str {
        StageId::Couple.name()
    }
    fn run(&mut self, ctx: &mut StepContext<'_>) -> Result<(), StepError> {
        let clock = std::time::Instant::now();
        if ctx.config.surface.is_some() {
            Self::coupled(ctx)?;
        } else if ctx.has_grid() {
            let info = ctx.backend.project(ctx.solvers.pressure.as_mut())?;
            ctx.backend.extrapolate();
            let (it, res) = (info.iterations, info.residual);
            record(ctx, Some(&info), std::slice::from_ref(&info), it, res);
        }
        ctx.stats.wall.projection += clock.elapsed().as_secs_f64();
        Ok(())
    }
}
