//! How the codim-1/2 forces meet incompressibility (paper §7): the coupling trait and three
//! implementations that can be checked against each other.
//!
//! - [`Monolithic`]: the paper's single system for pressure, codim-1/2 velocities and one
//!   impulse per constraint face (eq. 24); with no volume, the codim-1/2 rows alone.
//! - [`Immersed`]: the same system with a volume's skin as massless markers of the grid (its
//!   velocity interpolated from the faces, its forces spread to them), so the liquid's mass is
//!   counted once and no tension impulse is lost; films and filaments keep the paper's rows.
//! - [`FilmOnly`]: the codim-1/2 rows alone, `(M − L̄) uⁿ⁺¹ = Δt f̄ + M u**` (eq. 17), for
//!   scenes without a volume; it refuses a state that has one.
//! - [`Explicit`]: for tension far inside its explicit limit (a dam break of water): the
//!   tension as a pressure jump `σ κ` at the free surface of the volume's own projection, the
//!   skin carried by the grid as part of the volume, films and filaments by their own rows
//!   (eq. 17); as σ → 0 it is the volume-only step. A scene's `coupling = "auto"` (the
//!   default) takes it where `Δt` is below [`DEFAULT_EXPLICIT_RATIO`] of the explicit limit
//!   and the cell's Bond number above [`DEFAULT_EXPLICIT_BOND`], [`Monolithic`] elsewhere.
//! - [`Split`]: tension first, then projection: the film solve gives `u*`, then the coupled
//!   projection of eq. 24 without `f̄` and `L̄` makes grid and skin agree. A first-order
//!   splitting of the monolithic system, so the two agree as Δt → 0 (tested).
//!
//! A coupling gets the codim-1/2 system ([`SurfaceSystem`]), the subset's positions and
//! velocities `u**`, and the volume backend when there are grid particles (after
//! particles → grid, body forces, labels, viscosity and the volume target); it leaves `uⁿ⁺¹`
//! in the subset velocities and `vⁿ⁺¹` on the grid. Extrapolation and grid → particles are the
//! pipeline's next stages.

mod explicit;
pub mod film_only;
mod ghost;
pub mod immersed;
pub mod monolithic;
pub mod split;

pub use explicit::{capillary_jumps, Explicit, DEFAULT_EXPLICIT_BOND, DEFAULT_EXPLICIT_RATIO};
pub use film_only::FilmOnly;
pub use immersed::Immersed;
pub use monolithic::{CoupledSystem, Monolithic, SkinRows};
pub use split::Split;

use crate::forces::SurfaceSystem;
use crate::grid::FluidBackend;
use crate::solver::{LinearSolver, SolveError, SolveInfo};
use nalgebra::Vector3;

/// Why a coupling cannot be solved.
#[derive(Debug, thiserror::Error)]
pub enum CouplingError {
    /// A linear solve failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// The coupling assembles on a MAC grid and the volume backend has none.
    #[error("the {coupling} coupling assembles on a MAC grid; this volume backend has none (use the split coupling, or a MacBackend)")]
    NeedsMacGrid {
        /// The coupling.
        coupling: &'static str,
    },
    /// The coupling has no volume and the state has volume particles.
    #[error("the {coupling} coupling has no volume, but the state has {particles} codim-0 particles (use the monolithic or split coupling)")]
    VolumeNotSupported {
        /// The coupling.
        coupling: &'static str,
        /// Codim-0 particles.
        particles: usize,
    },
}

/// The codim-1/2 side of a coupled solve.
pub struct CouplingInput<'a> {
    /// `L̄`, `f̄`, masses over the codim-1/2 subset.
    pub surface: &'a SurfaceSystem,
    /// Subset positions `xⁿ` (m), for `J`.
    pub x: &'a [Vector3<f64>],
    /// Subset velocities: `u**` on entry, `uⁿ⁺¹` after the solve (m/s).
    pub u: &'a mut [Vector3<f64>],
    /// Outward unit normals of a volume's skin (subset order; zero for others), given with a
    /// volume.
    pub skin_normals: Option<&'a [Vector3<f64>]>,
    /// With [`skin_normals`](Self::skin_normals): faces between a fluid and an air cell place
    /// the free surface where the skin is (ghost fluid, Gibou et al. 2002): their pressure
    /// gradient is `1/θ` times steeper and their mass `θ ρ Δx³`, `θ = φ_c / (φ_c − φ_a)`
    /// from the skin's signed distance `φ` (clamped to [0.1, 1]). Otherwise the surface is at
    /// the first air cell's centre.
    pub ghost_fluid: bool,
    /// Which subset particles are a volume's skin (codim 1, no film thickness, not fixed), for
    /// couplings that treat it apart from films ([`Immersed`]); `None`: none are.
    pub volume_skin: Option<&'a [bool]>,
    /// Rest density ρ (kg/m³).
    pub density: f64,
    /// Time step Δt (s).
    pub dt: f64,
    /// Volume particles in the state (for couplings that cannot take any).
    pub volume_particles: usize,
    /// Keep the assembled system (`codim run --dump-system`).
    pub keep_system: bool,
}

/// The linear solvers a coupling may use; each kept across steps by the simulation.
pub struct CouplingSolvers<'a> {
    /// The non-symmetric codim-1/2 systems (coupled, film-only). Default `bicgstab-ilu0` with
    /// the direct LU behind it.
    pub coupled: &'a mut dyn LinearSolver,
    /// The volume's own symmetric projection (`numerics.solver`), for couplings that solve
    /// it alone ([`Explicit`]); `None`: they use [`coupled`](Self::coupled).
    pub pressure: Option<&'a mut dyn LinearSolver>,
}

/// A system kept for `--dump-system`.
#[derive(Debug, Clone)]
pub enum SystemDump {
    /// The coupled system of eq. 24.
    Coupled(CoupledSystem),
    /// The film-only system: the velocities before and after its solve.
    Film {
        /// `u**` (m/s, subset order).
        u_star: Vec<Vector3<f64>>,
        /// `uⁿ⁺¹` (m/s).
        u_new: Vec<Vector3<f64>>,
    },
}

/// What a coupled solve did.
#[derive(Debug, Clone, Default)]
pub struct CouplingReport {
    /// Every linear solve, in order.
    pub solves: Vec<SolveInfo>,
    /// Constraint faces of the coupled system (0 without a volume).
    pub constraint_faces: usize,
    /// Pressure `p = ρ q / Δt` (Pa) per grid cell (empty without a volume).
    pub pressure: Vec<f64>,
    /// The system, when [`CouplingInput::keep_system`] was set.
    pub system: Option<SystemDump>,
    /// Per subset particle: its `uⁿ⁺¹` is the grid's velocity interpolated ([`Immersed`]),
    /// so it moves with it as it is, `xⁿ⁺¹ = xⁿ + Δt uⁿ⁺¹` (empty: none).
    pub immersed: Vec<bool>,
}

impl CouplingReport {
    /// Iterations of all solves.
    pub fn iterations(&self) -> usize {
        self.solves.iter().map(|i| i.iterations).sum()
    }
    /// The largest final relative residual.
    pub fn residual(&self) -> f64 {
        self.solves.iter().map(|i| i.residual).fold(0.0, f64::max)
    }
    /// The solver that answered: the first that fell back, or the first.
    pub fn answered_by(&self) -> Option<&SolveInfo> {
        self.solves
            .iter()
            .find(|i| i.fallback)
            .or_else(|| self.solves.first())
    }
}

/// The MAC grid of `volume` for the coupling named `coupling`, or why there is none.
///
/// # Errors
/// [`CouplingError::NeedsMacGrid`] for a backend without a MAC grid.
pub fn mac_of<'a>(
    volume: &'a mut dyn FluidBackend,
    coupling: &'static str,
) -> Result<crate::grid::MacState<'a>, CouplingError> {
    volume.mac().ok_or(CouplingError::NeedsMacGrid { coupling })
}

/// A coupling of the codim-1/2 forces with the volume.
pub trait Coupling: Send {
    /// Short name (reports).
    fn name(&self) -> &'static str;
    /// Does the grid carry a volume's skin as part of the volume with this coupling
    /// ([`crate::step::StepConfig::skin_on_grid`])? Decided once for a run.
    fn carries_skin(&self) -> bool {
        false
    }
    /// Does the next solve, at step `dt` (s) over a subset that is a volume's skin only
    /// (`skin_only`) or not, use the implicit `L̄`? If not, the forces stage builds none.
    fn uses_implicit(&self, _dt: f64, _skin_only: bool) -> bool {
        true
    }
    /// Solve for `uⁿ⁺¹` (in `input.u`) and, with a `volume`, `vⁿ⁺¹` on its grid.
    ///
    /// # Errors
    /// [`CouplingError`]; on an error the particles are unchanged.
    fn solve(
        &mut self,
        input: CouplingInput<'_>,
        volume: Option<&mut dyn FluidBackend>,
        solvers: CouplingSolvers<'_>,
    ) -> Result<CouplingReport, CouplingError>;
}
