//! The codim-1/2 part of one step's linear system (paper eq. 17): `L̄`, `f̄` and masses over
//! the codim-1/2 subset, summed from a list of [`Force`]s, and its film-only solve
//! `(M − L̄) uⁿ⁺¹ = Δt f̄ + M u**` (the paper's reduced form without a volume, §7).
//!
//! `L̄` acts on every velocity component alike, so one scalar matrix serves all three, and the
//! film-only solve factors it once for the three right-hand sides.

use super::area::Areas;
use super::{Force, ForceContext, ForceError, ForceStage};
use crate::solver::{CsrMatrix, LinearSolver, LinearSolverExt, SolveError, SolveInfo};
use nalgebra::Vector3;

/// The codim-1/2 part of one step: `L̄`, `f̄` and masses over the codim-1/2 subset.
#[derive(Debug, Clone)]
pub struct SurfaceSystem {
    /// Global particle index of each subset entry (ascending).
    pub rows: Vec<usize>,
    /// `L̄` (kg), square over the subset; rows of fixed particles are empty.
    pub lbar: CsrMatrix,
    /// `f̄` (N), per subset entry (0 for fixed ones).
    pub fbar: Vec<Vector3<f64>>,
    /// Masses (kg).
    pub mass: Vec<f64>,
    /// Fixed (boundary) particles: their velocity is kept.
    pub fixed: Vec<bool>,
    /// Control areas (empty when no force built the tension geometry).
    pub areas: Vec<Areas>,
    /// Mean-curvature vectors `L x` (1/m; empty as `areas`).
    pub curvature: Vec<Vector3<f64>>,
    /// Fitted unit normals (codim 1) or tangents (codim 2), sign as the MLS frame's (empty as
    /// `areas`).
    pub directions: Vec<Vector3<f64>>,
    /// Particles whose Laplacian row has a non-negative centre weight (no diffusion
    /// stencil): they get no `σ S L x` and an empty `L̄` row this step.
    pub non_diffusive: usize,
    /// Per force that counts something ([`Force::count`]): its name and count.
    pub counts: Vec<(&'static str, usize)>,
    /// Potential energy of the forces that report one ([`Force::energy`]), J.
    pub energy: f64,
}

impl SurfaceSystem {
    /// The system of no particles.
    pub fn empty() -> Self {
        Self {
            rows: Vec::new(),
            lbar: CsrMatrix::from_triplets(0, 0, &[]).expect("an empty matrix assembles"),
            fbar: Vec::new(),
            mass: Vec::new(),
            fixed: Vec::new(),
            areas: Vec::new(),
            curvature: Vec::new(),
            directions: Vec::new(),
            non_diffusive: 0,
            counts: Vec::new(),
            energy: 0.0,
        }
    }

    /// Sum the `stage` forces of `forces` over the subset of `ctx`: `f̄ = Σ f(xⁿ, 0)` in the
    /// order of `forces`, `L̄ = Σ L̄_force`.
    ///
    /// # Errors
    /// The first force's [`ForceError`].
    pub fn assemble(
        ctx: &ForceContext<'_>,
        forces: &[Box<dyn Force>],
        stage: ForceStage,
    ) -> Result<Self, ForceError> {
        Self::assemble_with(ctx, forces, stage, true)
    }

    /// [`assemble`](Self::assemble), with `L̄` summed only when `implicit` (else it is empty:
    /// for a coupling that takes the forces explicitly).
    ///
    /// # Errors
    /// The first force's [`ForceError`].
    pub fn assemble_with(
        ctx: &ForceContext<'_>,
        forces: &[Box<dyn Force>],
        stage: ForceStage,
        implicit: bool,
    ) -> Result<Self, ForceError> {
        let s = ctx.subset;
        if s.is_empty() {
            // Nothing carries surface tension (e.g. every skin particle became volume).
            return Ok(Self::empty());
        }
        let n = s.len();
        let zero = vec![Vector3::zeros(); n];
        let mut fbar = vec![Vector3::zeros(); n];
        let mut trip = Vec::new();
        let mut counts = Vec::new();
        let mut energy = 0.0;
        for f in forces.iter().filter(|f| f.stage() == stage) {
            f.add_force(ctx, &s.x, &zero, &mut fbar)?;
            if implicit {
                f.add_implicit(ctx, &mut trip)?;
            }
            energy += f.energy(ctx)?.unwrap_or(0.0);
            if let Some(c) = f.count(ctx) {
                counts.push((f.name(), c));
            }
        }
        let lbar = CsrMatrix::from_triplets(n, n, &trip)?;
        let g = ctx.built_tension();
        Ok(Self {
            rows: s.rows.clone(),
            lbar,
            fbar,
            mass: s.mass.clone(),
            fixed: s.fixed.clone(),
            areas: g.map(|g| g.areas.clone()).unwrap_or_default(),
            curvature: g.map(|g| g.curvature.clone()).unwrap_or_default(),
            directions: g.map(|g| g.directions.clone()).unwrap_or_default(),
            non_diffusive: g.map_or(0, |g| g.operator.non_diffusive(&s.fixed)),
            counts,
            energy,
        })
    }

    /// The count reported by the force named `name` (0 if it did not run).
    pub fn count(&self, name: &str) -> usize {
        self.counts
            .iter()
            .find(|(n, _)| *n == name)
            .map_or(0, |c| c.1)
    }

    /// Does any force act (a non-zero `f̄` or a stored `L̄` entry)?
    pub fn is_trivial(&self) -> bool {
        self.lbar.nnz() == 0 && self.fbar.iter().all(|f| *f == Vector3::zeros())
    }

    /// `M − L̄` (kg) over the subset; a fixed particle's row is the identity.
    ///
    /// # Errors
    /// [`SolveError`] if the triplets cannot be assembled.
    pub fn film_matrix(&self) -> Result<CsrMatrix, SolveError> {
        let n = self.rows.len();
        let mut trip = Vec::with_capacity(self.lbar.nnz() + n);
        for i in 0..n {
            if self.fixed[i] {
                trip.push((i, i, 1.0));
                continue;
            }
            trip.push((i, i, self.mass[i]));
            let (cols, vals) = self.lbar.row(i);
            for (&j, &v) in cols.iter().zip(vals) {
                trip.push((i, j as usize, -v));
            }
        }
        CsrMatrix::from_triplets(n, n, &trip)
    }

    /// Component `c` of the film right-hand side `Δt f̄ + M u**` (kg·m/s; `u**` for a fixed
    /// particle, whose row is the identity).
    pub fn film_rhs(&self, u: &[Vector3<f64>], dt: f64, c: usize) -> Vec<f64> {
        (0..self.rows.len())
            .map(|i| {
                if self.fixed[i] {
                    u[i][c]
                } else {
                    dt * self.fbar[i][c] + self.mass[i] * u[i][c]
                }
            })
            .collect()
    }

    /// The film-only solve `(M − L̄) uⁿ⁺¹ = Δt f̄ + M u**` for each component through `solver`
    /// (set up once for the three). `u` holds `u**` on entry (subset order) and `uⁿ⁺¹` on
    /// return; fixed particles keep theirs. Returns the three solves' infos.
    ///
    /// # Errors
    /// [`SolveError`] from a component solve (then `u` is unchanged).
    pub fn solve_film(
        &self,
        u: &mut [Vector3<f64>],
        dt: f64,
        solver: &mut dyn LinearSolver,
    ) -> Result<[SolveInfo; 3], SolveError> {
        if self.rows.is_empty() {
            return Ok(Default::default());
        }
        let a = self.film_matrix()?;
        let n = self.rows.len();
        let mut out: [Vec<f64>; 3] = Default::default();
        let mut infos: [SolveInfo; 3] = Default::default();
        let t0 = std::time::Instant::now();
        solver.setup(&a)?;
        let setup = t0.elapsed().as_secs_f64();
        for c in 0..3 {
            let b = self.film_rhs(u, dt, c);
            // The current velocity is the initial guess.
            let mut x: Vec<f64> = u.iter().map(|v| v[c]).collect();
            infos[c] = solver.solve_prepared_checked(&a, &b, &mut x)?;
            out[c] = x;
        }
        infos[0].setup_seconds = setup;
        debug_assert_eq!(out[0].len(), n);
        for (i, v) in u.iter_mut().enumerate() {
            *v = Vector3::new(out[0][i], out[1][i], out[2][i]);
        }
        Ok(infos)
    }

    /// Write the film-only system into `dir`: `matrix.mtx` (`M − L̄`, kg), `rhs.mtx` (n × 3 in
    /// column order x, y, z: `Δt f̄ + M u**`, kg·m/s), `solution.mtx` (`uⁿ⁺¹`, same layout)
    /// and `layout.json`; `solver` names the solver that answered.
    ///
    /// # Errors
    /// I/O errors, or a matrix that cannot be assembled.
    pub fn write_film(
        &self,
        dir: &std::path::Path,
        u_star: &[Vector3<f64>],
        u_new: &[Vector3<f64>],
        dt: f64,
        solver: &str,
    ) -> std::io::Result<()> {
        let a = self.film_matrix().map_err(std::io::Error::other)?;
        std::fs::create_dir_all(dir)?;
        crate::io::mtx::write_matrix(&dir.join("matrix.mtx"), &a.to_sprs())?;
        let n = self.rows.len();
        let mut rhs = Vec::with_capacity(3 * n);
        let mut sol = Vec::with_capacity(3 * n);
        for c in 0..3 {
            rhs.extend(self.film_rhs(u_star, dt, c));
            sol.extend(u_new.iter().map(|v| v[c]));
        }
        crate::io::mtx::write_array(&dir.join("rhs.mtx"), n, 3, &rhs)?;
        crate::io::mtx::write_array(&dir.join("solution.mtx"), n, 3, &sol)?;
        let layout = serde_json::json!({
            "rows": n,
            "right_hand_sides": "rhs.mtx and solution.mtx are n x 3 arrays, one column per velocity component (x, y, z); the same matrix serves all three",
            "symmetric": false,
            "solved_with": solver,
        });
        crate::io::write_json(&dir.join("layout.json"), &layout)
    }
}
