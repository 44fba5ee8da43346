//! Semi-implicit surface tension and implicit MLS viscosity on codim-1/2 particles
//! (SPEC §6; paper eqs. 13–17 and App. D).
//!
//! With the joint MLS Laplacian `L` over the codim-1/2 particles (SPEC §4, §3.2.4), control
//! areas `S` ([`super::area`]) and masses `M`:
//! - surface tension (eq. 14) `f = σ S ∇²x`, semi-implicit (eq. 15–17):
//!   `(M − L̄) uⁿ⁺¹ = Δt f̄ + M u**` with `f̄ = σ S L xⁿ` (N) and `L̄ = σ Δt² S L` (kg);
//! - explicit rim tension on codim-2 particles at a sheet's edge, `σ S_r / r_p = 2σ l_p` (N)
//!   along `b2` into the sheet, and bud tension at a filament's end, `σ S_b / r_p = σ π r_p`
//!   (N) along the tangent into the filament, both added to `f̄(2)`;
//! - viscosity (eq. 13): `(M − μ Δt V L) u** = M u*` with `V = m/ρ` (m³).
//!
//! `L` acts on every velocity component alike, so one scalar matrix serves all three.
//! The operator is built on the codim-1/2 particles alone (a volume's codim-0 particles never
//! enter a codim-1/2 stencil: their cross factor is 0), so a [`SurfaceSystem`] is indexed by
//! position in that subset, `rows[i]` giving the global particle index.
//!
//! Cross factors (SPEC §4): in the surface-tension operator codim-2 neighbours count fully in a
//! codim-1 fit (`w12 = 1`) and codim-1 neighbours not at all in a codim-2 fit (`w21 = 0`, rim
//! tension already accounts for the sheet); in the viscosity operator `w21 = 0.25`, the
//! paper's value for diffusion.

use super::area::{bud_area, control_areas, Areas};
use crate::mls::{
    BasisKind, Cloud, Cubic, JointOperator, Linear, LocalOperatorExt, MlsError, OperatorConfig,
    Quadratic, Quartic, StencilSet,
};
use crate::neighbors::SearchKind;
use crate::particles::{Codim, Particles};
use crate::solver::{CsrMatrix, SolveError, SolveInfo};
use nalgebra::Vector3;

/// Why a surface step cannot be taken.
#[derive(Debug, thiserror::Error)]
pub enum SurfaceError {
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

/// Options of the codim-1/2 forces.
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
    /// Add bud tension on filament ends.
    pub bud_tension: bool,
    /// Add the line tension `σ l_p` on a volume skin's open edge at a solid (a contact line;
    /// [`skin_edges`], through [`build_with_solid`]).
    pub skin_edge_tension: bool,
}

/// The codim-1/2 part of one step: `L̄`, `f̄` and masses over the codim-1/2 subset.
#[derive(Debug, Clone)]
pub struct SurfaceSystem {
    /// Global particle index of each subset entry (ascending).
    pub rows: Vec<usize>,
    /// `L̄ = σ Δt² S L` (kg), square over the subset; rows of fixed particles are empty.
    pub lbar: CsrMatrix,
    /// `f̄ = σ S L x` plus rim and bud tension (N), per subset entry (0 for fixed ones).
    pub fbar: Vec<Vector3<f64>>,
    /// Masses (kg).
    pub mass: Vec<f64>,
    /// Fixed (boundary) particles: their velocity is kept.
    pub fixed: Vec<bool>,
    /// Control areas.
    pub areas: Vec<Areas>,
    /// Mean-curvature vectors `L x` (1/m).
    pub curvature: Vec<Vector3<f64>>,
    /// Fitted unit normals (codim 1) or tangents (codim 2), sign as the MLS frame's.
    pub directions: Vec<Vector3<f64>>,
    /// Particles whose Laplacian row has a non-negative centre weight (no diffusion
    /// stencil): they get no `σ S L x` and an empty `L̄` row this step.
    pub non_diffusive: usize,
    /// Skin particles on a contact line that got the edge tension `σ l_p` ([`skin_edges`]).
    pub skin_edges: usize,
}

/// The codim-1/2 subset of `p`: global indices, ascending.
pub fn surface_indices(p: &Particles) -> Vec<usize> {
    (0..p.len())
        .filter(|&i| matches!(p.codim[i], Codim::Sheet | Codim::Filament))
        .collect()
}

/// Subset copy of the fields an operator needs.
struct Subset {
    x: Vec<Vector3<f64>>,
    codim: Vec<Codim>,
    fixed: Vec<bool>,
}

fn subset(p: &Particles, rows: &[usize]) -> Subset {
    Subset {
        x: rows.iter().map(|&i| p.x[i]).collect(),
        codim: rows.iter().map(|&i| p.codim[i]).collect(),
        fixed: rows.iter().map(|&i| p.fixed[i]).collect(),
    }
}

/// Build the joint operator's stencils over a subset with cross factors `w12`, `w21`.
fn joint_stencils(
    s: &Subset,
    h: f64,
    basis: BasisKind,
    w12: f64,
    w21: f64,
) -> Result<StencilSet, MlsError> {
    let cloud = Cloud::from_parts(&s.x, &s.codim, &s.fixed, h, SearchKind::CellGrid)?;
    let cfg = OperatorConfig::paper();
    match basis {
        BasisKind::Linear => JointOperator::<Linear>::new(cfg, w12, w21).build(&cloud),
        BasisKind::Quadratic => JointOperator::<Quadratic>::new(cfg, w12, w21).build(&cloud),
        BasisKind::Cubic => JointOperator::<Cubic>::new(cfg, w12, w21).build(&cloud),
        BasisKind::Quartic => JointOperator::<Quartic>::new(cfg, w12, w21).build(&cloud),
    }
}

/// `diag(scale) · L` as a CSR matrix over the subset.
/// Per stencil: is the Laplacian's centre weight negative (a diffusion stencil)?
fn diffusive_rows(st: &StencilSet) -> Vec<bool> {
    st.stencils
        .iter()
        .enumerate()
        .map(|(i, sc)| {
            sc.neighbors
                .iter()
                .zip(&sc.lap)
                .find(|(&j, _)| j == i)
                .is_some_and(|(_, &w)| w < 0.0)
        })
        .collect()
}

fn scaled_laplacian(st: &StencilSet, scale: &[f64]) -> Result<CsrMatrix, SolveError> {
    let mut trip = Vec::new();
    for (i, s) in st.stencils.iter().enumerate() {
        for (&j, &w) in s.neighbors.iter().zip(&s.lap) {
            let v = scale[i] * w;
            if v != 0.0 {
                trip.push((i, j, v));
            }
        }
    }
    CsrMatrix::from_triplets(st.rows.len(), st.rows.len(), &trip)
}

/// Build `L̄`, `f̄`, areas and masses for the codim-1/2 particles of `p` at positions `xⁿ`.
/// Updates nothing in `p` (the caller stores areas and normals if it wants them).
///
/// # Errors
/// [`SurfaceError::Invalid`] for σ < 0, non-finite or non-positive `h` or Δt;
/// [`SurfaceError::Mls`] when the operator cannot be built (e.g. a non-finite position).
pub fn build(p: &Particles, params: &SurfaceParams) -> Result<SurfaceSystem, SurfaceError> {
    build_with_solid(p, params, None)
}

/// [`build`] in a scene with solids (`solid`: the signed distance, m, negative inside): a
/// volume skin's open edge within `h` of a solid (a contact line) gets the edge tension
/// `σ l_p` when [`SurfaceParams::skin_edge_tension`] is set ([`skin_edges`]).
///
/// # Errors
/// As [`build`].
pub fn build_with_solid(
    p: &Particles,
    params: &SurfaceParams,
    solid: Option<crate::grid::projection::SolidPhi<'_>>,
) -> Result<SurfaceSystem, SurfaceError> {
    if !(params.sigma.is_finite() && params.sigma >= 0.0) {
        return Err(SurfaceError::Invalid(format!(
            "surface tension σ = {} N/m must be finite and ≥ 0",
            params.sigma
        )));
    }
    if !(params.dt.is_finite() && params.dt > 0.0) {
        return Err(SurfaceError::Invalid(format!(
            "time step Δt = {} s must be finite and > 0",
            params.dt
        )));
    }
    let rows = surface_indices(p);
    if rows.is_empty() {
        // Nothing carries surface tension (e.g. every skin particle became volume).
        return Ok(SurfaceSystem {
            rows,
            lbar: CsrMatrix::from_triplets(0, 0, &[])?,
            fbar: Vec::new(),
            mass: Vec::new(),
            fixed: Vec::new(),
            areas: Vec::new(),
            curvature: Vec::new(),
            directions: Vec::new(),
            non_diffusive: 0,
            skin_edges: 0,
        });
    }
    let s = subset(p, &rows);
    let st = joint_stencils(&s, params.h, params.basis, 1.0, 0.0)?;
    let n = rows.len();
    let curvature = st.mean_curvature_vectors(&s.x);
    // Rim: a codim-2 particle with a codim-1 neighbour within h.
    let mut rim = vec![false; n];
    let mut rim_dir = vec![Vector3::zeros(); n];
    let mut bud_dir = vec![Vector3::zeros(); n];
    // Rims and buds exist only where there are filaments: no second neighbour index otherwise
    // (a droplet's skin is all codim 1).
    if s.codim.contains(&Codim::Filament) {
        let cloud_nb = crate::neighbors::CellGrid::new(&s.x, params.h);
        use crate::neighbors::NeighborSearch;
        let mut nb = Vec::new();
        for i in 0..n {
            if s.codim[i] != Codim::Filament || s.fixed[i] {
                continue;
            }
            nb.clear();
            cloud_nb.within(&s.x[i], params.h, &mut nb);
            let t = st.stencils[i].direction;
            let sheet: Vec<usize> = nb
                .iter()
                .copied()
                .filter(|&j| s.codim[j] == Codim::Sheet)
                .collect();
            if !sheet.is_empty() {
                rim[i] = true;
                let c = sheet.iter().map(|&j| s.x[j]).sum::<Vector3<f64>>() / sheet.len() as f64;
                let d = c - s.x[i];
                let d = d - t * t.dot(&d);
                if d.norm() > 0.0 {
                    rim_dir[i] = d.normalize();
                }
            } else if t.norm() > 0.0 {
                // Bud: every codim-2 neighbour on one side along the tangent.
                let side: Vec<f64> = nb
                    .iter()
                    .filter(|&&j| j != i && s.codim[j] == Codim::Filament)
                    .map(|&j| (s.x[j] - s.x[i]).dot(&t))
                    .collect();
                if !side.is_empty()
                    && (side.iter().all(|v| *v > 0.0) || side.iter().all(|v| *v < 0.0))
                {
                    bud_dir[i] = if side[0] > 0.0 { t } else { -t };
                }
            }
        }
    }
    // Areas need only the codim-1/2 particles (a volume's codim-0 ones would crowd every
    // neighbourhood query: 27.5k skin among 221k particles in the droplet collision).
    let areas = control_areas(&p.select(&rows), params.h, &rim);
    let sigma = params.sigma;
    // A Laplacian row whose centre weight is not negative is no diffusion stencil (a
    // degenerate fit: two skins meeting where droplets merge, a sharp corner). Its implicit
    // row would make `M − L̄` indefinite; such a particle gets no σ S L x tension this step.
    // Measured on the droplet collision's step 25 at 64³ (86,726 unknowns): 62 such particles
    // of 25,792 made BiCGSTAB-ILU(0) stagnate (relative residual 1.3 after 1,528 iterations;
    // the LU fallback took 150 s); without their rows it converged in 90 iterations (5 s).
    let diffusive = diffusive_rows(&st);
    let edges = match solid {
        Some(phi) if params.skin_edge_tension => {
            skin_edges(p, &rows, &s, &st, sigma, phi, params.h)
        }
        _ => vec![None; n],
    };
    let non_diffusive = (0..n).filter(|&i| !s.fixed[i] && !diffusive[i]).count();
    let fbar: Vec<Vector3<f64>> = (0..n)
        .map(|i| {
            if s.fixed[i] {
                return Vector3::zeros();
            }
            let mut f = if diffusive[i] {
                sigma * areas[i].surface * curvature[i]
            } else {
                Vector3::zeros()
            };
            if params.rim_tension && areas[i].rim > 0.0 {
                f += sigma * areas[i].rim / p.r[rows[i]].max(f64::MIN_POSITIVE) * rim_dir[i];
            }
            if let Some(e) = edges[i] {
                f += e;
            }
            if params.bud_tension && bud_dir[i] != Vector3::zeros() {
                let r = p.r[rows[i]];
                f += sigma * bud_area(r) / r.max(f64::MIN_POSITIVE) * bud_dir[i];
            }
            f
        })
        .collect();
    let scale: Vec<f64> = (0..n)
        .map(|i| {
            if s.fixed[i] || !diffusive[i] {
                0.0
            } else {
                sigma * params.dt * params.dt * areas[i].surface
            }
        })
        .collect();
    let lbar = scaled_laplacian(&st, &scale)?;
    Ok(SurfaceSystem {
        mass: rows.iter().map(|&i| p.m[i]).collect(),
        fixed: s.fixed,
        rows,
        lbar,
        fbar,
        areas,
        curvature,
        directions: st.directions(),
        non_diffusive,
        skin_edges: edges.iter().filter(|e| e.is_some()).count(),
    })
}

/// Contact lines of a volume's skin (codim 1, `thickness = 0`, not fixed, on an open edge
/// within `h` of a solid) and the line tension on them, per subset entry: `Some(f)` (N) with
/// `f = σ l_p ĉ` there, `None` elsewhere.
///
/// A surface's tension on a patch is `σ ∮ ν dl` over its boundary, which equals
/// `σ ∫ ∇²x dA` over the patch: inside a skin the MLS Laplacian carries all of it, but where
/// the liquid's surface ends (a skin ending on a wall: a drop's contact line, its spreading
/// lamella's rim) the boundary term, a line force `σ` per unit length pulling the edge back
/// into the skin, has no smooth part for a one-sided fit to see. SPEC §6 puts it on codim-2
/// rim particles (`2σ l_p`, two sides); a volume's skin has one side, so `σ l_p`. Only edges
/// near a solid get it: elsewhere a gap in a volume's skin is a sampling hole over liquid that
/// the 0 → 1 rule refills, not an end of the surface, and pulling its edge back would widen
/// it (measured: an oscillating droplet grew up to 32 such edges a step and its period moved
/// by 2.7 points). Measured on the droplet-on-plane scene: without it the lamella spread
/// faster and further (docs/validation.md).
///
/// The edge test is SPEC §8's 1 → 2 rule: cones of half-angle π/6 along `±b2`, an edge when
/// exactly one holds codim-1/2 neighbours (within `h`, the stencil's). `b2` is the tangent-plane
/// direction of the neighbours' mean offset `ĉ` (for a half-disc of neighbours the PCA `b2`,
/// with its sign: into the skin). A wall does not fill a cone here: a skin that ends on a wall
/// has an edge there. `l_p` is the mean distance to the two nearest codim-1/2 neighbours.
fn skin_edges(
    p: &Particles,
    rows: &[usize],
    s: &Subset,
    st: &StencilSet,
    sigma: f64,
    solid: crate::grid::projection::SolidPhi<'_>,
    h: f64,
) -> Vec<Option<Vector3<f64>>> {
    let cos_cone = (std::f64::consts::PI / 6.0).cos();
    (0..rows.len())
        .map(|i| {
            let g = rows[i];
            if s.codim[i] != Codim::Sheet
                || s.fixed[i]
                || p.thickness[g] != 0.0
                || !(solid(&s.x[i]) < h)
            {
                return None;
            }
            let n = st.stencils[i].direction;
            if !(n.norm() > 0.0) {
                return None;
            }
            // The subset holds codim-1/2 particles only, so every stencil neighbour counts.
            let offsets = || {
                st.stencils[i]
                    .neighbors
                    .iter()
                    .filter(move |&&j| j != i)
                    .map(|&j| s.x[j] - s.x[i])
                    .filter(|d| d.norm() > 0.0)
            };
            let (sum, count) =
                offsets().fold((Vector3::zeros(), 0usize), |(a, k), d| (a + d, k + 1));
            if count < 2 {
                return None;
            }
            let mean = sum / count as f64;
            let c = mean - n * n.dot(&mean);
            if !(c.norm() > 0.0) {
                return None;
            }
            let c = c.normalize();
            // One more pass: the two cones and the two nearest distances.
            let (mut inward, mut outward) = (false, false);
            let (mut d1, mut d2) = (f64::INFINITY, f64::INFINITY);
            for d in offsets() {
                let (along, len) = (d.dot(&c), d.norm());
                inward |= along >= cos_cone * len;
                outward |= -along >= cos_cone * len;
                if len < d1 {
                    (d1, d2) = (len, d1);
                } else if len < d2 {
                    d2 = len;
                }
            }
            if !inward || outward {
                return None;
            }
            let l = 0.5 * (d1 + d2);
            Some(sigma * l * c)
        })
        .collect()
}

/// The film-only solve (no volume, SPEC §7's reduced form): `(M − L̄) uⁿ⁺¹ = Δt f̄ + M u**`
/// for each component, through `solver` (a [`by_name`] name; `bicgstab-ilu0` is the paper's)
/// to relative tolerance `tol`. `u` holds `u**` on entry (subset order) and `uⁿ⁺¹` on
/// return; fixed particles keep theirs. Returns the three solves' infos.
///
/// # Errors
/// [`SolveError`] from a component solve (then `u` is unchanged).
pub fn solve_film(
    sys: &SurfaceSystem,
    u: &mut [Vector3<f64>],
    dt: f64,
    solver: &str,
    tol: f64,
) -> Result<[SolveInfo; 3], SolveError> {
    if sys.rows.is_empty() {
        return Ok(Default::default());
    }
    let a = film_matrix(sys)?;
    let n = sys.rows.len();
    let mut out: [Vec<f64>; 3] = Default::default();
    let mut infos: [SolveInfo; 3] = Default::default();
    for c in 0..3 {
        let b: Vec<f64> = (0..n)
            .map(|i| {
                if sys.fixed[i] {
                    u[i][c]
                } else {
                    dt * sys.fbar[i][c] + sys.mass[i] * u[i][c]
                }
            })
            .collect();
        // The current velocity is the initial guess; a stagnating iterative solve falls
        // back to the direct LU.
        let mut x: Vec<f64> = u.iter().map(|v| v[c]).collect();
        infos[c] = crate::solver::solve_with_fallback(solver, tol, &a, &b, &mut x)?;
        out[c] = x;
    }
    for (i, v) in u.iter_mut().enumerate() {
        *v = Vector3::new(out[0][i], out[1][i], out[2][i]);
    }
    Ok(infos)
}

/// `M − L̄` (kg) over the subset; a fixed particle's row is the identity.
pub fn film_matrix(sys: &SurfaceSystem) -> Result<CsrMatrix, SolveError> {
    let n = sys.rows.len();
    let mut trip = Vec::with_capacity(sys.lbar.nnz() + n);
    for i in 0..n {
        if sys.fixed[i] {
            trip.push((i, i, 1.0));
            continue;
        }
        trip.push((i, i, sys.mass[i]));
        let (cols, vals) = sys.lbar.row(i);
        for (&j, &v) in cols.iter().zip(vals) {
            trip.push((i, j as usize, -v));
        }
    }
    CsrMatrix::from_triplets(n, n, &trip)
}

/// Implicit MLS viscosity on the codim-1/2 particles of `p` (eq. 13):
/// `(M − μ Δt V L) u** = M u*` per component, with dynamic viscosity `mu` (Pa·s), rest
/// density `density` (kg/m³, `V = m/ρ`), over `dt` (s), joint operator with `w21 = 0.25`.
/// Updates `p.u` of those particles in place; returns the three solves' iterations.
///
/// # Errors
/// [`SurfaceError`] when the operator or a solve fails (then `p.u` is unchanged).
#[allow(clippy::too_many_arguments)]
pub fn apply_viscosity(
    p: &mut Particles,
    mu: f64,
    density: f64,
    h: f64,
    basis: BasisKind,
    dt: f64,
    solver: &str,
    tol: f64,
) -> Result<usize, SurfaceError> {
    let rows = surface_indices(p);
    if rows.is_empty() || mu == 0.0 {
        return Ok(0);
    }
    let s = subset(p, &rows);
    let st = joint_stencils(&s, h, basis, 1.0, 0.25)?;
    // As for surface tension: a row that is no diffusion stencil gets no viscosity.
    let diffusive = diffusive_rows(&st);
    let scale: Vec<f64> = rows
        .iter()
        .zip(&s.fixed)
        .zip(&diffusive)
        .map(|((&i, &f), &d)| {
            if f || !d {
                0.0
            } else {
                mu * dt * p.m[i] / density
            }
        })
        .collect();
    let vl = scaled_laplacian(&st, &scale)?;
    let sys = SurfaceSystem {
        mass: rows.iter().map(|&i| p.m[i]).collect(),
        fixed: s.fixed,
        fbar: vec![Vector3::zeros(); rows.len()],
        areas: Vec::new(),
        curvature: Vec::new(),
        directions: Vec::new(),
        non_diffusive: 0,
        skin_edges: 0,
        lbar: vl,
        rows,
    };
    let mut u: Vec<Vector3<f64>> = sys.rows.iter().map(|&i| p.u[i]).collect();
    let infos = solve_film(&sys, &mut u, dt, solver, tol)?;
    for (k, &i) in sys.rows.iter().enumerate() {
        p.u[i] = u[k];
    }
    Ok(infos.iter().map(|i| i.iterations).sum())
}

/// Write the film-only system into `dir`: `matrix.mtx` (`M − L̄`, kg), `rhs.mtx` (n × 3 in
/// column order x, y, z: `Δt f̄ + M u**`, kg·m/s), `solution.mtx` (`uⁿ⁺¹`, same layout) and
/// `layout.json`.
///
/// # Errors
/// I/O errors, or a matrix that cannot be assembled.
pub fn write_film_system(
    dir: &std::path::Path,
    sys: &SurfaceSystem,
    u_star: &[Vector3<f64>],
    u_new: &[Vector3<f64>],
    dt: f64,
) -> std::io::Result<()> {
    let a = film_matrix(sys).map_err(std::io::Error::other)?;
    std::fs::create_dir_all(dir)?;
    crate::io::mtx::write_matrix(&dir.join("matrix.mtx"), &a.to_sprs())?;
    let n = sys.rows.len();
    let mut rhs = Vec::with_capacity(3 * n);
    let mut sol = Vec::with_capacity(3 * n);
    for c in 0..3 {
        for i in 0..n {
            rhs.push(if sys.fixed[i] {
                u_star[i][c]
            } else {
                dt * sys.fbar[i][c] + sys.mass[i] * u_star[i][c]
            });
            sol.push(u_new[i][c]);
        }
    }
    crate::io::mtx::write_array(&dir.join("rhs.mtx"), n, 3, &rhs)?;
    crate::io::mtx::write_array(&dir.join("solution.mtx"), n, 3, &sol)?;
    let layout = serde_json::json!({
        "rows": n,
        "right_hand_sides": "rhs.mtx and solution.mtx are n x 3 arrays, one column per velocity component (x, y, z); the same matrix serves all three",
        "symmetric": false,
        "solved_with": "numerics.coupled_solver (default bicgstab-ilu0)",
    });
    crate::io::write_json(&dir.join("layout.json"), &layout)
}
