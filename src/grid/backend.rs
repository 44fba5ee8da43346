//! The volume half of a step behind one trait (paper Alg. 1 steps 5–8 for codim 0, and the
//! advection of step 1): particles → grid, body forces on the grid, cell labels, implicit
//! viscosity, the volume-correction target, the free-surface projection, extrapolation,
//! grid → particles, advection.
//!
//! [`FluidBackend`] is what the step pipeline calls; [`MacBackend`] is the built-in
//! implementation: a MAC grid with cut-cell solids and a swappable [`GridTransfer`] (PIC, FLIP,
//! APIC or a user's own). A coupling that needs the MAC grid itself (the monolithic solve of
//! paper eq. 24) asks for it through [`FluidBackend::mac`]; a backend that is not a MAC grid
//! answers `None` and such a coupling reports that it cannot run.

use super::advect;
use super::extrapolate::{extrapolate, velocity_change};
use super::mac::{Lattice, MacGrid};
use super::projection::{project_with_target, Domain, SolidGeometry, SolidPhi, SolidVelocity};
use super::transfer::GridTransfer;
use super::viscosity::ViscosityForm;
use super::volume::{cell_fill, volume_target};
use crate::particles::Origin;
use crate::solver::{LinearSolver, SolveError, SolveInfo};
use nalgebra::Vector3;

/// Particle masses that count towards the volume correction's fill, beside the particles
/// transferred to the grid (a volume's skin is part of its volume).
#[derive(Debug, Clone, Copy)]
pub struct VolumeSources<'a> {
    /// Positions (m).
    pub x: &'a [Vector3<f64>],
    /// Masses (kg).
    pub m: &'a [f64],
}

/// The MAC-grid state a coupling works on: the grid (its face velocities are `v**` on entry
/// and `vⁿ⁺¹` on faces next to the fluid after the solve), this step's labels and face
/// fractions, and the volume correction's divergence target per cell (1/s).
pub struct MacState<'a> {
    /// The grid.
    pub grid: &'a mut MacGrid,
    /// Labels and fractions of this step.
    pub domain: &'a Domain,
    /// Divergence target per cell (`None` = 0).
    pub target: Option<&'a [f64]>,
}

/// The volume half of the method.
///
/// Call order within a step: [`to_grid`](Self::to_grid) → [`add_acceleration`](Self::add_acceleration)
/// → [`classify`](Self::classify) → [`viscosity`](Self::viscosity) →
/// [`set_volume_target`](Self::set_volume_target) → [`project`](Self::project) (or a coupling
/// through [`mac`](Self::mac)) → [`extrapolate`](Self::extrapolate) →
/// [`to_particles`](Self::to_particles) → [`advect`](Self::advect).
pub trait FluidBackend: Send {
    /// Short name (for reports).
    fn name(&self) -> String;
    /// The cells particles are binned in.
    fn lattice(&self) -> Lattice;
    /// Rasterise velocities `u` (m/s) of particles of mass `m` (kg) at `x` (m).
    fn to_grid(&mut self, x: &[Vector3<f64>], u: &[Vector3<f64>], m: &[f64]);
    /// Add `g Δt` (m/s) to every grid velocity.
    fn add_acceleration(&mut self, g: Vector3<f64>, dt: f64);
    /// Label cells from the particles at `x` and the solids `solid` (m, > 0 outside). The
    /// solids are taken to stand still and keep their shape from call to call (a scene's
    /// solids and its jets' pipes do): a backend may keep what it derives from them (the MAC
    /// backend keeps its face fractions) until [`solids_changed`](Self::solids_changed).
    fn classify(&mut self, x: &[Vector3<f64>], solid: Option<SolidPhi<'_>>);
    /// The solids passed to [`classify`](Self::classify) have moved or changed shape: derive
    /// everything from them again at the next call.
    fn solids_changed(&mut self) {}
    /// After [`classify`](Self::classify): the solids move with velocity `v(x)` (m/s), which
    /// their closed faces carry into the projection (a jet's pipe). A backend without moving
    /// solids ignores it.
    fn set_solid_velocity(&mut self, _v: SolidVelocity<'_>) {}
    /// Implicit viscosity with kinematic viscosity `nu` (m²/s): `(I − ν Δt ∇²) u** = u*` with
    /// one solver per velocity component, or the stress form's one system on `solvers[0]`;
    /// returns `(solves, iterations)` over them.
    ///
    /// # Errors
    /// [`SolveError`] from a solve.
    fn viscosity(
        &mut self,
        nu: f64,
        dt: f64,
        solvers: &mut [Box<dyn LinearSolver>; 3],
    ) -> Result<(usize, usize), SolveError>;
    /// Set the volume correction's target from the grid particles `x`, `m` and the extra
    /// `sources`, at rest density `density` (kg/m³) and stiffness `kappa`; `None` clears it.
    fn set_volume_target(&mut self, target: Option<VolumeTarget<'_>>);
    /// The plain free-surface projection towards the volume target.
    ///
    /// # Errors
    /// [`SolveError`] from the pressure solve.
    fn project(&mut self, solver: &mut dyn LinearSolver) -> Result<SolveInfo, SolveError>;
    /// The MAC grid, for couplings that assemble on it; `None` for other backends.
    fn mac(&mut self) -> Option<MacState<'_>>;
    /// Keep a copy of the grid velocity, so that [`velocity_change_at`](Self::velocity_change_at)
    /// can report what the next solve changed (FLIP updates of particles outside the fluid).
    fn save_velocity(&mut self) {}
    /// Extend the velocity beyond the fluid (and the saved change, if any).
    fn extrapolate(&mut self);
    /// Grid → particles: update `u` (and the transfer's per-particle state).
    fn to_particles(&mut self, x: &[Vector3<f64>], u: &mut [Vector3<f64>]);
    /// The grid velocity at `x` (m/s; 0 outside).
    fn velocity_at(&self, x: &Vector3<f64>) -> Vector3<f64>;
    /// The change of the grid velocity through the last solve at `x`, when
    /// [`save_velocity`](Self::save_velocity) was called before it.
    fn velocity_change_at(&self, _x: &Vector3<f64>) -> Option<Vector3<f64>> {
        None
    }
    /// Move `x` through the grid velocity over `dt` (s) in `substeps` substeps.
    fn advect(&self, x: &mut [Vector3<f64>], dt: f64, substeps: usize, solid: Option<SolidPhi<'_>>);
    /// Kinetic energy on the grid `Σ_f ½ m_f v_f²` (J, face masses from the last
    /// particles → grid), for the energy budget; `None` for a backend that cannot say.
    fn kinetic_energy(&self) -> Option<f64> {
        None
    }
    /// Per-particle transfer state that must survive a checkpoint, flattened.
    fn transfer_state(&self) -> Vec<f64>;
    /// Restore what [`transfer_state`](Self::transfer_state) returned.
    ///
    /// # Errors
    /// A message when `s` does not fit the transfer.
    fn set_transfer_state(&mut self, s: &[f64]) -> Result<(), String>;
}

/// Inputs of [`FluidBackend::set_volume_target`].
#[derive(Debug, Clone, Copy)]
pub struct VolumeTarget<'a> {
    /// Positions of the particles transferred to the grid (m).
    pub x: &'a [Vector3<f64>],
    /// Their masses (kg).
    pub m: &'a [f64],
    /// More particles whose volume counts (a volume's skin).
    pub sources: Option<VolumeSources<'a>>,
    /// Rest density ρ (kg/m³).
    pub density: f64,
    /// Stiffness κ ∈ (0, 1].
    pub kappa: f64,
    /// Time step Δt (s).
    pub dt: f64,
}

/// The built-in volume backend: a MAC grid with cut-cell solids and the transfer `T`.
pub struct MacBackend<T: GridTransfer = Box<dyn GridTransfer>> {
    /// The grid.
    pub grid: MacGrid,
    /// The particle↔grid transfer.
    pub transfer: T,
    /// The viscous term's discretisation (default the decoupled one).
    pub viscosity_form: ViscosityForm,
    domain: Option<Domain>,
    solids: Option<SolidGeometry>,
    target: Option<Vec<f64>>,
    saved: Option<[Vec<f64>; 3]>,
    change: Option<[Vec<f64>; 3]>,
}

impl<T: GridTransfer> MacBackend<T> {
    /// A backend on `grid` with `transfer`.
    pub fn new(grid: MacGrid, transfer: T) -> Self {
        Self {
            grid,
            transfer,
            viscosity_form: ViscosityForm::default(),
            domain: None,
            solids: None,
            target: None,
            saved: None,
            change: None,
        }
    }

    /// This step's labels and fractions ([`FluidBackend::classify`] must have run).
    ///
    /// # Panics
    /// If [`FluidBackend::classify`] has not run (a contract of the call order).
    pub fn domain(&self) -> &Domain {
        self.domain
            .as_ref()
            .expect("MacBackend::classify runs before the solve")
    }
}

impl<T: GridTransfer> FluidBackend for MacBackend<T> {
    fn name(&self) -> String {
        format!("mac-{}", self.transfer.name())
    }
    fn lattice(&self) -> Lattice {
        self.grid.lattice()
    }
    fn to_grid(&mut self, x: &[Vector3<f64>], u: &[Vector3<f64>], m: &[f64]) {
        self.transfer.p2g(&mut self.grid, x, u, m);
    }
    fn add_acceleration(&mut self, g: Vector3<f64>, dt: f64) {
        for a in 0..3 {
            // On every face: faces away from the fluid are overwritten by extrapolation, and a
            // face the pressure acts on must feel gravity too, or a hydrostatic state is not
            // at rest where a cut cell holds no particle.
            if g[a] != 0.0 {
                self.grid.u[a].iter_mut().for_each(|v| *v += g[a] * dt);
            }
        }
    }
    fn classify(&mut self, x: &[Vector3<f64>], solid: Option<SolidPhi<'_>>) {
        let solids = match self.solids.take() {
            Some(g) if g.fits(&self.grid, solid.is_some()) => g,
            _ => SolidGeometry::new(&self.grid, solid),
        };
        self.domain = Some(Domain::with_solids(&self.grid, x, &solids));
        self.solids = Some(solids);
        self.target = None;
        self.saved = None;
        self.change = None;
    }
    fn solids_changed(&mut self) {
        self.solids = None;
    }
    fn set_solid_velocity(&mut self, v: SolidVelocity<'_>) {
        if let Some(d) = self.domain.as_mut() {
            d.set_solid_velocity(&self.grid, v);
        }
    }
    fn viscosity(
        &mut self,
        nu: f64,
        dt: f64,
        solvers: &mut [Box<dyn LinearSolver>; 3],
    ) -> Result<(usize, usize), SolveError> {
        let dom = self
            .domain
            .as_ref()
            .expect("MacBackend::classify runs before viscosity");
        match self.viscosity_form {
            ViscosityForm::Decoupled => {
                super::viscosity::apply_viscosity(&mut self.grid, dom, nu, dt, solvers)
                    .map(|it| (3, it))
            }
            ViscosityForm::Stress => super::stress_viscosity::apply_stress_viscosity(
                &mut self.grid,
                dom,
                nu,
                dt,
                solvers[0].as_mut(),
            )
            .map(|it| (1, it)),
        }
    }
    fn set_volume_target(&mut self, target: Option<VolumeTarget<'_>>) {
        self.target = target.map(|t| {
            let lat = self.grid.lattice();
            let mut fill = cell_fill(&lat, t.x, t.m, t.density);
            if let Some(s) = t.sources {
                let extra = cell_fill(&lat, s.x, s.m, t.density);
                fill.iter_mut().zip(extra).for_each(|(f, s)| *f += s);
            }
            volume_target(&self.grid, self.domain(), &fill, t.kappa, t.dt)
        });
    }
    fn project(&mut self, solver: &mut dyn LinearSolver) -> Result<SolveInfo, SolveError> {
        let dom = self
            .domain
            .as_ref()
            .expect("MacBackend::classify runs before the projection");
        project_with_target(&mut self.grid, dom, self.target.as_deref(), solver)
    }
    fn mac(&mut self) -> Option<MacState<'_>> {
        let domain = self.domain.as_ref()?;
        Some(MacState {
            grid: &mut self.grid,
            domain,
            target: self.target.as_deref(),
        })
    }
    fn save_velocity(&mut self) {
        self.saved = Some(self.grid.u.clone());
    }
    fn extrapolate(&mut self) {
        let dom = self
            .domain
            .as_ref()
            .expect("MacBackend::classify runs before extrapolation");
        extrapolate(&mut self.grid, dom);
        self.change = self
            .saved
            .take()
            .map(|before| velocity_change(&mut self.grid, dom, &before));
    }
    fn to_particles(&mut self, x: &[Vector3<f64>], u: &mut [Vector3<f64>]) {
        self.transfer.g2p(&self.grid, x, u);
    }
    fn velocity_at(&self, x: &Vector3<f64>) -> Vector3<f64> {
        advect::velocity_at(&self.grid, x)
    }
    fn velocity_change_at(&self, x: &Vector3<f64>) -> Option<Vector3<f64>> {
        self.change
            .as_ref()
            .map(|dv| advect::field_at(&self.grid, dv, x))
    }
    fn advect(
        &self,
        x: &mut [Vector3<f64>],
        dt: f64,
        substeps: usize,
        solid: Option<SolidPhi<'_>>,
    ) {
        advect::advect(&self.grid, x, dt, substeps, solid);
    }
    fn kinetic_energy(&self) -> Option<f64> {
        Some(self.grid.kinetic_energy())
    }
    fn transfer_state(&self) -> Vec<f64> {
        self.transfer.state()
    }
    fn set_transfer_state(&mut self, s: &[f64]) -> Result<(), String> {
        self.transfer.set_state(s)
    }
}

/// Keep a transfer's per-particle state (APIC's affine matrices, `k` values per grid particle
/// in order) with its particles when the set of grid particles changes: `was[i]` and `now[i]`
/// say whether particle `i` was and is transferred to the grid; a particle that joined starts
/// with zeros. A state whose length does not fit `was` (a stateless transfer) is left alone.
pub fn remap_transfer_state(backend: &mut dyn FluidBackend, was: &[bool], now: &[bool]) {
    let origin: Vec<Origin> = (0..now.len()).map(Origin::Kept).collect();
    remap_transfer_state_edited(backend, was, now, &origin);
}

/// [`remap_transfer_state`] across a [`Particles::edit`](crate::particles::Particles::edit):
/// `was` is over the particles before it, `now` and `origin` over those after. A kept grid
/// particle keeps its state; an inserted one gets its donors' states in their shares (for
/// APIC the donors' mean affine field, so an inserted particle carries the local velocity
/// gradient instead of none), counting a donor that was not on the grid as zeros; a fresh or
/// newly carried particle starts with zeros.
pub fn remap_transfer_state_edited(
    backend: &mut dyn FluidBackend,
    was: &[bool],
    now: &[bool],
    origin: &[Origin],
) {
    let st = backend.transfer_state();
    let before = was.iter().filter(|v| **v).count();
    if st.is_empty() || before == 0 || !st.len().is_multiple_of(before) {
        return;
    }
    let k = st.len() / before;
    let mut per = vec![None; was.len()];
    let mut j = 0;
    for (i, v) in was.iter().enumerate() {
        if *v {
            per[i] = Some(&st[j * k..(j + 1) * k]);
            j += 1;
        }
    }
    let mut next = Vec::with_capacity(st.len());
    for (n, o) in now.iter().zip(origin) {
        if !*n {
            continue;
        }
        let start = next.len();
        next.extend(std::iter::repeat_n(0.0, k));
        let mut add = |i: usize, w: f64| {
            if let Some(v) = per.get(i).copied().flatten() {
                next[start..]
                    .iter_mut()
                    .zip(v)
                    .for_each(|(a, b)| *a += w * b);
            }
        };
        match o {
            Origin::Kept(i) => add(*i, 1.0),
            Origin::Mixed(d) => d.iter().for_each(|&(i, w)| add(i, w)),
            Origin::Fresh => {}
        }
    }
    // A state of the right shape is always accepted; nothing to report otherwise.
    let _ = backend.set_transfer_state(&next);
}
