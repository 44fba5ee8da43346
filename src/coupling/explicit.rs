//! Explicit tension on a volume's own projection: the skin's capillary pressure `σ κ` as the
//! free surface's pressure (Kang, Fedkiw & Liu 2000, "A boundary condition capturing method
//! for multiphase incompressible flow"), the skin carried by the grid as part of the volume.
//!
//! Where the tension is weak against the step — `Δt` far below the explicit capillary limit
//! `Δt_c = √(ρ Δx³ / (2π σ))` (Brackbill, Kothe & Zemach 1992; `Δt_c/√2` with a free
//! surface), a dam break of water has `Δt = 0.04 Δt_c` — the paper's system of eq. 24 spends
//! three velocity unknowns per skin particle, its MLS rows and a non-symmetric Krylov solve on
//! a force that moves the liquid by a part in 10⁴, and a skin off the grid changes the
//! volume's step even as σ → 0 (the grid no longer sees the skin's liquid). Here the grid
//! carries the skin like its other particles (particles → grid, labels, grid → particles,
//! advection: [`crate::step::StepConfig::skin_on_grid`]), and the volume's symmetric
//! projection (paper Alg. 1 step 7 without the coupling) holds the air cells next to the
//! liquid at the pressure jump the skin carries,
//! ```text
//! [p]_p = −f̄_p · n_p / S_p   (Pa; f̄ = σ S L x, so [p] = −σ (L x) · n = σ κ)
//! ```
//! averaged over the skin particles within `1.5 Δx` of the air cell's centre (weights
//! `S_p (1 − r²/R²)²`), with the surface at the air cell's centre as in the volume-only step:
//! as σ → 0 the jump vanishes and the step is the volume's own. Not the ghost fluid (Gibou et
//! al. 2002), whatever `free_surface` says: its `1/θ` gradient on the surface faces is an
//! orthogonal projection only in the norm of the faces' masses `θ ρ Δx³`, and the particles
//! that take those faces' velocities carry their whole mass — on the dam break at σ → 0 the
//! kinetic energy at step 110 was 579 J against the volume-only run's 83 J.
//!
//! Free films and filaments have no grid to follow: they take their own rows alone,
//! `(M − L̄) uⁿ⁺¹ = Δt f̄ + M u**` (eq. 17), without the volume's impulses — for weak tension
//! the exchange of momentum between a film and the liquid through eq. 24 is what is given up.
//! The skin's entries of `u` are left as they came: its velocity is the grid's.

use super::{film_only, Coupling, CouplingError, CouplingInput, CouplingReport, CouplingSolvers};
use crate::forces::SurfaceSystem;
use crate::grid::projection::{project_with_surface, CellLabel, Domain, SurfacePressure};
use crate::grid::{FluidBackend, MacGrid};
use crate::neighbors::CellGrid;
use nalgebra::Vector3;
use rayon::prelude::*;

pub use crate::scene::format::{DEFAULT_EXPLICIT_BOND, DEFAULT_EXPLICIT_RATIO};

/// The explicit coupling (module docs).
#[derive(Debug, Clone, Copy, Default)]
pub struct Explicit;

/// The capillary pressure jump `[p]_k = −f̄_k · n_k / S_k` (Pa) of every subset entry `k`
/// that is a volume's skin with an outward normal `n_k` and a control area `S_k > 0`
/// (0 for the others, and for all when the system has no tension geometry).
pub fn capillary_jumps(
    surface: &SurfaceSystem,
    normals: &[Vector3<f64>],
    skin: &[bool],
) -> Vec<f64> {
    (0..surface.rows.len())
        .map(|k| {
            let s = surface.areas.get(k).map_or(0.0, |a| a.surface);
            let n = normals.get(k).copied().unwrap_or_else(Vector3::zeros);
            if !skin.get(k).copied().unwrap_or(false) || surface.fixed[k] || s <= 0.0 {
                return 0.0;
            }
            let j = -surface.fbar[k].dot(&n) / s;
            if j.is_finite() {
                j
            } else {
                0.0
            }
        })
        .collect()
}

/// `p̄ = Δt [p] / ρ` (m²/s) in every air cell next to a fluid cell through an open face: the
/// weighted mean of the jumps of the skin particles within `1.5 Δx` of its centre (0 where
/// none is).
fn air_pressure(
    grid: &MacGrid,
    dom: &Domain,
    x: &[Vector3<f64>],
    jump: &[f64],
    areas: &[f64],
    scale: f64,
) -> Vec<f64> {
    let carriers: Vec<usize> = (0..x.len()).filter(|&k| areas[k] > 0.0).collect();
    let mut air = vec![0.0; dom.label.len()];
    if carriers.is_empty() {
        return air;
    }
    let pts: Vec<Vector3<f64>> = carriers.iter().map(|&k| x[k]).collect();
    let search = CellGrid::new(&pts, grid.dx);
    let radius = 1.5 * grid.dx;
    let next_to_fluid = |c: usize| {
        crate::grid::projection::cell_neighbours(grid, grid.cell_ijk(c))
            .iter()
            .any(|&(a, f, nb)| {
                dom.theta[a][f] > 0.0 && nb.is_some_and(|nb| dom.label[nb] == CellLabel::Fluid)
            })
    };
    air.par_iter_mut()
        .enumerate()
        .for_each_init(Vec::new, |nb, (c, out)| {
            if dom.label[c] != CellLabel::Air || !next_to_fluid(c) {
                return;
            }
            let centre = grid.cell_centre(c);
            search.within_any_order(&centre, radius, nb);
            let (mut sw, mut sj) = (0.0, 0.0);
            for &q in nb.iter() {
                let k = carriers[q];
                let r2 = (pts[q] - centre).norm_squared() / (radius * radius);
                let w = areas[k] * (1.0 - r2).max(0.0).powi(2);
                sw += w;
                sj += w * jump[k];
            }
            if sw > 0.0 {
                *out = scale * sj / sw;
            }
        });
    air
}

impl Coupling for Explicit {
    fn name(&self) -> &'static str {
        "explicit"
    }
    fn carries_skin(&self) -> bool {
        true
    }
    fn uses_implicit(&self, _dt: f64, skin_only: bool) -> bool {
        // Free films and filaments keep their implicit rows.
        !skin_only
    }
    fn solve(
        &mut self,
        input: CouplingInput<'_>,
        volume: Option<&mut dyn FluidBackend>,
        solvers: CouplingSolvers<'_>,
    ) -> Result<CouplingReport, CouplingError> {
        let Some(v) = volume else {
            // No volume to carry the skin: the films alone.
            return Ok(film_only::solve(input, solvers.coupled)?);
        };
        let s = input.surface;
        let skin = input.volume_skin.unwrap_or(&[]);
        let mut solves = Vec::new();
        let films =
            (0..s.rows.len()).any(|k| !s.fixed[k] && !skin.get(k).copied().unwrap_or(false));
        if films {
            // The skin's rows ride along (their velocity is the grid's).
            let mut u = input.u.to_vec();
            solves = s
                .solve_film(&mut u, input.dt, &mut *solvers.coupled)?
                .to_vec();
            for (k, uk) in u.into_iter().enumerate() {
                if !skin.get(k).copied().unwrap_or(false) {
                    input.u[k] = uk;
                }
            }
        }
        let mac = super::mac_of(v, self.name())?;
        let zeros = vec![Vector3::zeros(); s.rows.len()];
        let normals = input.skin_normals.unwrap_or(&zeros);
        let jump = capillary_jumps(s, normals, skin);
        let areas: Vec<f64> = (0..s.rows.len())
            .map(|k| {
                let carries = skin.get(k).copied().unwrap_or(false) && !s.fixed[k];
                s.areas
                    .get(k)
                    .filter(|_| carries)
                    .map_or(0.0, |a| a.surface)
            })
            .collect();
        let grid: &MacGrid = mac.grid;
        let air = air_pressure(
            grid,
            mac.domain,
            input.x,
            &jump,
            &areas,
            input.dt / input.density,
        );
        let surface = SurfacePressure { air };
        let solver = solvers.pressure.unwrap_or(solvers.coupled);
        let (info, q) = project_with_surface(mac.grid, mac.domain, mac.target, &surface, solver)?;
        let to_pa = input.density / input.dt;
        solves.insert(0, info);
        Ok(CouplingReport {
            solves,
            constraint_faces: 0,
            pressure: q.into_iter().map(|q| q * to_pa).collect(),
            system: None,
            immersed: Vec::new(),
        })
    }
}
