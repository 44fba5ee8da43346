//! Forces on codim-1 and codim-2 particles (paper §5–6, eqs. 13–17, App. D) behind one trait.
//!
//! Each step the codim-1/2 velocities solve `(M − L̄) uⁿ⁺¹ = Δt f̄ + M u**` (eq. 17), where a
//! [`Force`] contributes to the explicit `f̄` (N) and to the implicit `L̄` (kg) of every
//! particle of the codim-1/2 subset. For a force `f(x, u)` linearised about `(xⁿ, 0)` with
//! `xⁿ⁺¹ ≈ xⁿ + Δt uⁿ⁺¹`:
//! ```text
//! f̄ = f(xⁿ, 0),        L̄ = Δt² ∂f/∂x + Δt ∂f/∂u,
//! ```
//! with this step's geometry (stencils, areas, directions) held fixed. `L̄` is scalar: it acts
//! on the three velocity components alike, as the paper's `σΔt² S L` does.
//!
//! Built-in forces: [`SurfaceTension`] (`f = σ S L x`, eq. 14–17), [`RimTension`] and
//! [`BudTension`] (§6, App. D), [`ContactLine`] (a skin's edge on a solid), and
//! [`MlsViscosity`] (`f = μ V L u`, eq. 13), which runs in its own implicit solve before the
//! coupling ([`ForceStage::Viscous`]), as the paper's Algorithm 1 orders it, and [`Wind`]
//! (the stagnation pressure of the air across a free film, ours).
//!
//! [`ForceContext`] gives a force what it needs and builds each shared part (the subset, the
//! tension or diffusion operator, the areas) only when a force first asks for it.

pub mod area;
mod contact_line;
pub mod filament;
pub mod geometry;
mod rim;
pub mod system;
mod tension;
mod viscosity;
mod wind;

pub use contact_line::ContactLine;
pub use geometry::{
    is_diffusion_stencil, StencilGeometry, Subset, TensionGeometry, MAX_WEIGHT_SPREAD,
};
pub use rim::{BudTension, Modulation, RimTension};
pub use system::SurfaceSystem;
pub use tension::{max_curvature, SurfaceTension};
pub use viscosity::MlsViscosity;
pub use wind::Wind;

use crate::grid::projection::SolidPhi;
use crate::mls::{BasisKind, MlsError};
use crate::particles::Particles;
use crate::solver::{LinearSolver, SolveError};
use nalgebra::Vector3;
use std::cell::OnceCell;

/// Why the codim-1/2 forces cannot be built or solved.
#[derive(Debug, thiserror::Error)]
pub enum ForceError {
    /// The MLS operator could not be built.
    #[error("MLS operator on the codim-1/2 particles: {0}")]
    Mls(#[from] MlsError),
    /// A linear solve failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// A parameter is out of range.
    #[error("{0}")]
    Invalid(String),
}

/// Which implicit solve a force belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ForceStage {
    /// The viscosity solve before the coupling (paper eq. 13: `u* → u**`).
    Viscous,
    /// The coupled solve with incompressibility (eq. 17 inside eq. 24: `u** → uⁿ⁺¹`).
    Coupled,
}

/// A force on the codim-1/2 particles.
///
/// # Requirements
/// - [`Force::add_force`] adds `f(x, u)` (N) for every subset entry, with the step's geometry
///   held fixed, for any `x`, `u` (the property tests differentiate it); fixed particles get
///   nothing.
/// - [`Force::add_implicit`] adds the triplets `(i, j, v)` of its `L̄ = Δt² ∂f/∂x + Δt ∂f/∂u`
///   (kg, subset indices); a purely explicit force adds none.
pub trait Force: Send + Sync {
    /// Short name (reports, stats).
    fn name(&self) -> &'static str;
    /// The solve it enters. Default [`ForceStage::Coupled`].
    fn stage(&self) -> ForceStage {
        ForceStage::Coupled
    }
    /// Add `f(x, u)` (N) into `f` (subset order).
    ///
    /// # Errors
    /// [`ForceError`] when its geometry cannot be built or a parameter is out of range.
    fn add_force(
        &self,
        ctx: &ForceContext<'_>,
        x: &[Vector3<f64>],
        u: &[Vector3<f64>],
        f: &mut [Vector3<f64>],
    ) -> Result<(), ForceError>;
    /// Add the triplets of `L̄` (kg). Default: none (an explicit force).
    ///
    /// # Errors
    /// As [`Force::add_force`].
    fn add_implicit(
        &self,
        _ctx: &ForceContext<'_>,
        _lbar: &mut Vec<(usize, usize, f64)>,
    ) -> Result<(), ForceError> {
        Ok(())
    }
    /// The potential energy (J) the force stores in the subset's configuration, for the energy
    /// budget in `stats.jsonl` (surface tension: `σ Σ S`). Default: none. A force whose
    /// energy another force already counts (rim and bud tension pull back an edge whose area
    /// the surface tension counts) reports none.
    ///
    /// # Errors
    /// As [`Force::add_force`].
    fn energy(&self, _ctx: &ForceContext<'_>) -> Result<Option<f64>, ForceError> {
        Ok(None)
    }
    /// How many particles this force acted on specially this step (contact-line edges, …),
    /// reported in `stats.jsonl`; `None` when it has nothing to count.
    fn count(&self, _ctx: &ForceContext<'_>) -> Option<usize> {
        None
    }
}

/// Options of the built-in codim-1/2 forces.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceParams {
    /// Surface tension coefficient σ (N/m).
    pub sigma: f64,
    /// MLS support radius `h` (m); the scenes use `h = Δx`.
    pub h: f64,
    /// Time step Δt (s).
    pub dt: f64,
    /// MLS basis (default quadratic, the paper's).
    pub basis: BasisKind,
    /// Add rim tension on codim-2 particles next to codim-1 ones.
    pub rim_tension: bool,
    /// The rim tension's saw-tooth of the yaw angle (the fluid polygon), or none.
    pub rim_modulation: Option<Modulation>,
    /// The same saw-tooth on the surface tension `σ S L x` of every codim-1/2 particle (a
    /// polygon whose sheet ends in volume, with no rim particle to modulate), or none.
    pub tension_modulation: Option<Modulation>,
    /// Add bud tension on filament ends.
    pub bud_tension: bool,
    /// Add the line tension `σ l_p` on a volume skin's open edge at a solid (a contact line;
    /// [`ContactLine`]).
    pub skin_edge_tension: bool,
}

impl SurfaceParams {
    /// The built-in forces these options enable, in the order their `f̄` is summed: surface
    /// tension, rim tension, the contact line (only where there is a solid), bud tension.
    pub fn forces(&self, has_solid: bool) -> Vec<Box<dyn Force>> {
        let mut v: Vec<Box<dyn Force>> = vec![Box::new(SurfaceTension {
            sigma: self.sigma,
            modulation: self.tension_modulation,
        })];
        if self.rim_tension {
            v.push(Box::new(RimTension {
                sigma: self.sigma,
                modulation: self.rim_modulation,
            }));
        }
        if self.skin_edge_tension && has_solid {
            v.push(Box::new(ContactLine::new(self.sigma)));
        }
        if self.bud_tension {
            v.push(Box::new(BudTension { sigma: self.sigma }));
        }
        v
    }
}

/// What a force sees of one step. Shared parts are built on first use and kept for the step.
pub struct ForceContext<'a> {
    /// All particles (radii, thickness, …), read only.
    pub particles: &'a Particles,
    /// The codim-1/2 subset.
    pub subset: &'a Subset,
    /// MLS support radius `h` (m).
    pub h: f64,
    /// MLS basis.
    pub basis: BasisKind,
    /// Time step Δt (s).
    pub dt: f64,
    /// The solids' signed distance (m, < 0 inside), if the scene has solids.
    pub solid: Option<SolidPhi<'a>>,
    tension: OnceCell<TensionGeometry>,
    diffusion: OnceCell<StencilGeometry>,
}

impl<'a> ForceContext<'a> {
    /// A context over `subset` of `particles`.
    ///
    /// # Errors
    /// [`ForceError::Invalid`] for a non-finite or non-positive `h` or Δt.
    pub fn new(
        particles: &'a Particles,
        subset: &'a Subset,
        h: f64,
        basis: BasisKind,
        dt: f64,
    ) -> Result<Self, ForceError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ForceError::Invalid(format!(
                "time step Δt = {dt} s must be finite and > 0"
            )));
        }
        if !(h.is_finite() && h > 0.0) {
            return Err(ForceError::Mls(MlsError::InvalidSupport { h }));
        }
        Ok(Self {
            particles,
            subset,
            h,
            basis,
            dt,
            solid: None,
            tension: OnceCell::new(),
            diffusion: OnceCell::new(),
        })
    }

    /// With the solids' signed distance.
    pub fn with_solid(mut self, solid: Option<SolidPhi<'a>>) -> Self {
        self.solid = solid;
        self
    }

    /// The surface-tension operator, areas, rims and buds (built on first use).
    ///
    /// # Errors
    /// [`ForceError::Mls`] when the operator cannot be built.
    pub fn tension(&self) -> Result<&TensionGeometry, ForceError> {
        if let Some(g) = self.tension.get() {
            return Ok(g);
        }
        let g = TensionGeometry::build(self.particles, self.subset, self.h, self.basis)?;
        Ok(self.tension.get_or_init(|| g))
    }

    /// The diffusion operator of MLS viscosity (built on first use).
    ///
    /// # Errors
    /// [`ForceError::Mls`] when the operator cannot be built.
    pub fn diffusion(&self) -> Result<&StencilGeometry, ForceError> {
        if let Some(g) = self.diffusion.get() {
            return Ok(g);
        }
        let g = geometry::diffusion_geometry(self.subset, self.h, self.basis)?;
        Ok(self.diffusion.get_or_init(|| g))
    }

    /// The tension geometry if a force has built it.
    pub fn built_tension(&self) -> Option<&TensionGeometry> {
        self.tension.get()
    }
}

/// One implicit solve of the [`ForceStage::Viscous`] forces among `forces` on the codim-1/2
/// particles of `p` (paper eq. 13): `(M − L̄) u** = M u* + Δt f̄`, through `solver`, written
/// into `p.u`. Support `h` (m), basis, time step `dt` (s). Returns the solver iterations of the
/// three components (0 when no viscous force acts: then nothing is built or solved).
///
/// # Errors
/// [`ForceError`] when the operator or a solve fails (then `p.u` is unchanged).
pub fn solve_viscous(
    p: &mut Particles,
    forces: &[Box<dyn Force>],
    h: f64,
    basis: BasisKind,
    dt: f64,
    solid: Option<SolidPhi<'_>>,
    solver: &mut dyn LinearSolver,
) -> Result<usize, ForceError> {
    if !forces.iter().any(|f| f.stage() == ForceStage::Viscous) {
        return Ok(0);
    }
    let subset = Subset::of(p);
    if subset.is_empty() {
        return Ok(0);
    }
    let ctx = ForceContext::new(p, &subset, h, basis, dt)?.with_solid(solid);
    let sys = SurfaceSystem::assemble(&ctx, forces, ForceStage::Viscous)?;
    if sys.is_trivial() {
        return Ok(0);
    }
    let mut u: Vec<Vector3<f64>> = sys.rows.iter().map(|&i| p.u[i]).collect();
    let infos = sys.solve_film(&mut u, dt, solver)?;
    for (k, &i) in sys.rows.iter().enumerate() {
        p.u[i] = u[k];
    }
    Ok(infos.iter().map(|i| i.iterations).sum())
}

/// Build `L̄`, `f̄`, areas and masses for the codim-1/2 particles of `p` at positions `xⁿ` with
/// the built-in forces `params` enables. Updates nothing in `p`.
///
/// # Errors
/// [`ForceError::Invalid`] for σ < 0, non-finite or non-positive `h` or Δt;
/// [`ForceError::Mls`] when the operator cannot be built (e.g. a non-finite position).
pub fn build(p: &Particles, params: &SurfaceParams) -> Result<SurfaceSystem, ForceError> {
    build_with_solid(p, params, None)
}

/// [`build`] in a scene with solids (`solid`: the signed distance, m, negative inside): a
/// volume skin's open edge within `h` of a solid (a contact line) gets the edge tension
/// `σ l_p` when [`SurfaceParams::skin_edge_tension`] is set ([`ContactLine`]).
///
/// # Errors
/// As [`build`].
pub fn build_with_solid(
    p: &Particles,
    params: &SurfaceParams,
    solid: Option<SolidPhi<'_>>,
) -> Result<SurfaceSystem, ForceError> {
    let subset = Subset::of(p);
    let forces = params.forces(solid.is_some());
    let ctx = ForceContext::new(p, &subset, params.h, params.basis, params.dt)?.with_solid(solid);
    SurfaceSystem::assemble(&ctx, &forces, ForceStage::Coupled)
}
