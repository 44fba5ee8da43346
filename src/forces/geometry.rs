//! What the codim-1/2 forces of one step share: the subset of codim-1/2 particles, the joint
//! MLS operators over it (paper §3.2.4), control areas (App. D), and the rim and bud directions
//! (§6). Built lazily by [`super::ForceContext`], once per step, only when a force asks.
//!
//! Cross factors (paper §3.2.4): in the surface-tension operator codim-2 neighbours count fully
//! in a codim-1 fit (`w12 = 1`) and codim-1 neighbours not at all in a codim-2 fit (`w21 = 0`,
//! rim tension already accounts for the sheet); in the diffusion (viscosity) operator
//! `w21 = 0.25`, the paper's value for diffusion.
//!
//! A Laplacian row whose centre weight is not negative, or whose neighbour weights cancel each
//! other at many times its size ([`MAX_WEIGHT_SPREAD`]), is no diffusion stencil (a degenerate
//! fit: two skins meeting where droplets merge, a sharp corner, a near-planar neighbourhood). Its implicit row would make
//! `M − L̄` indefinite, so such a particle gets no `σ S L x` tension and no viscosity that step
//! ([`StencilGeometry::diffusive`]). Measured on the droplet collision's step 25 at 64³ (86,726
//! unknowns): 62 such particles of 25,792 made BiCGSTAB-ILU(0) stagnate (relative residual 1.3
//! after 1,528 iterations; the LU fallback took 150 s); without their rows it converged in 90
//! iterations (5 s).

use super::area::{control_areas_with, Areas};
use crate::mls::{
    BasisKind, Cloud, Cubic, JointOperator, Linear, LocalOperatorExt, MlsError, OperatorConfig,
    Quadratic, Quartic, StencilSet,
};
use crate::neighbors::{CellGrid, NeighborLists, NeighborSearch, SearchKind};
use crate::particles::{Codim, Particles};
use crate::solver::{CsrMatrix, SolveError};
use nalgebra::Vector3;
use rayon::prelude::*;

/// The codim-1/2 particles of a step, copied out of [`Particles`] in ascending global order.
#[derive(Debug, Clone, Default)]
pub struct Subset {
    /// Global index of each entry (ascending).
    pub rows: Vec<usize>,
    /// Positions `xⁿ` (m).
    pub x: Vec<Vector3<f64>>,
    /// Codimensions (1 or 2).
    pub codim: Vec<Codim>,
    /// Fixed (boundary) particles.
    pub fixed: Vec<bool>,
    /// Masses (kg).
    pub mass: Vec<f64>,
    /// The outward normal a volume's skin keeps from step to step (zero for the others): the
    /// seeds of the MLS frames' orientation.
    pub outward: Vec<Vector3<f64>>,
}

impl Subset {
    /// The codim-1/2 particles of `p`.
    pub fn of(p: &Particles) -> Self {
        let rows = p.surface_indices();
        Self {
            x: rows.iter().map(|&i| p.x[i]).collect(),
            codim: rows.iter().map(|&i| p.codim[i]).collect(),
            fixed: rows.iter().map(|&i| p.fixed[i]).collect(),
            mass: rows.iter().map(|&i| p.m[i]).collect(),
            outward: rows
                .iter()
                .map(|&i| {
                    if p.is_volume_skin(i) {
                        p.normal[i]
                    } else {
                        Vector3::zeros()
                    }
                })
                .collect(),
            rows,
        }
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// True without codim-1/2 particles.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }
}

/// A joint operator's stencils over the subset, and which rows are diffusion stencils.
#[derive(Debug, Clone)]
pub struct StencilGeometry {
    /// One stencil per subset entry (columns are subset indices).
    pub stencils: StencilSet,
    /// Is the row a diffusion stencil (centre weight negative, neighbour weights within
    /// [`MAX_WEIGHT_SPREAD`] of it)?
    pub diffusive: Vec<bool>,
}

impl StencilGeometry {
    fn build(s: &Subset, h: f64, basis: BasisKind, w12: f64, w21: f64) -> Result<Self, MlsError> {
        Ok(Self::build_listing(s, h, basis, w12, w21)?.0)
    }

    /// [`StencilGeometry::build`], with the neighbour lists within `h` it searched (one row
    /// per subset entry, ascending).
    fn build_listing(
        s: &Subset,
        h: f64,
        basis: BasisKind,
        w12: f64,
        w21: f64,
    ) -> Result<(Self, NeighborLists), MlsError> {
        let (stencils, lists) = joint_stencils(s, h, basis, w12, w21)?;
        let diffusive = diffusive_rows(&stencils);
        Ok((
            Self {
                stencils,
                diffusive,
            },
            lists,
        ))
    }

    /// Non-fixed rows that are no diffusion stencil.
    pub fn non_diffusive(&self, fixed: &[bool]) -> usize {
        (0..fixed.len())
            .filter(|&i| !fixed[i] && !self.diffusive[i])
            .count()
    }

    /// `diag(scale) · L` as a CSR matrix over the subset (zero entries dropped).
    ///
    /// # Errors
    /// [`SolveError`] if the triplets cannot be assembled.
    pub fn scaled_laplacian(&self, scale: &[f64]) -> Result<CsrMatrix, SolveError> {
        let n = self.stencils.rows.len();
        CsrMatrix::from_triplets(n, n, &self.scaled_triplets(scale))
    }

    /// The triplets of [`StencilGeometry::scaled_laplacian`], row by row.
    pub fn scaled_triplets(&self, scale: &[f64]) -> Vec<(usize, usize, f64)> {
        self.stencils
            .stencils
            .par_iter()
            .enumerate()
            .flat_map_iter(|(i, s)| {
                s.neighbors
                    .iter()
                    .zip(&s.lap)
                    .map(move |(&j, &w)| (i, j, scale[i] * w))
                    .filter(|t| t.2 != 0.0)
            })
            .collect()
    }
}

/// The surface-tension operator with what the tension forces read off it.
#[derive(Debug, Clone)]
pub struct TensionGeometry {
    /// Stencils (`w12 = 1`, `w21 = 0`) and diffusion rows.
    pub operator: StencilGeometry,
    /// Mean-curvature vectors `L x = κ n` at `xⁿ` (1/m).
    pub curvature: Vec<Vector3<f64>>,
    /// Fitted unit normals (codim 1) or tangents (codim 2), sign as the MLS frame's.
    pub directions: Vec<Vector3<f64>>,
    /// Codim-2 particles with a codim-1 neighbour within `h` (a sheet's rim).
    pub rim: Vec<bool>,
    /// Rim particles: unit direction into the sheet, normal to the filament (0 elsewhere).
    pub rim_dir: Vec<Vector3<f64>>,
    /// Filament ends: unit tangent into the filament (0 elsewhere).
    pub bud_dir: Vec<Vector3<f64>>,
    /// Control areas.
    pub areas: Vec<Areas>,
}

impl TensionGeometry {
    /// Build on the subset of `p` at support `h` (m).
    ///
    /// # Errors
    /// [`MlsError`] when the operator cannot be built.
    pub fn build(p: &Particles, s: &Subset, h: f64, basis: BasisKind) -> Result<Self, MlsError> {
        let (operator, lists) = StencilGeometry::build_listing(s, h, basis, 1.0, 0.0)?;
        let curvature = operator.stencils.mean_curvature_vectors(&s.x);
        let (rim, rim_dir, bud_dir) = rims_and_buds(s, &operator.stencils, h);
        // Areas need only the codim-1/2 particles (a volume's codim-0 ones would crowd every
        // neighbourhood query: 27.5k skin among 221k particles in the droplet collision).
        // Over the operator's own neighbour lists: the same particles and radius.
        let areas = control_areas_with(&p.select(&s.rows), h, &rim, &lists);
        Ok(Self {
            directions: operator.stencils.directions(),
            operator,
            curvature,
            rim,
            rim_dir,
            bud_dir,
            areas,
        })
    }
}

/// The diffusion operator (`w12 = 1`, `w21 = 0.25`) of MLS viscosity.
///
/// # Errors
/// [`MlsError`] when the operator cannot be built.
pub fn diffusion_geometry(
    s: &Subset,
    h: f64,
    basis: BasisKind,
) -> Result<StencilGeometry, MlsError> {
    StencilGeometry::build(s, h, basis, 1.0, 0.25)
}

/// Rim flags and directions, bud directions (paper §6). Rims and buds exist only where there
/// are filaments: no second neighbour index otherwise (a droplet's skin is all codim 1).
#[allow(clippy::type_complexity)]
fn rims_and_buds(
    s: &Subset,
    st: &StencilSet,
    h: f64,
) -> (Vec<bool>, Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
    let n = s.len();
    let mut rim = vec![false; n];
    let mut rim_dir = vec![Vector3::zeros(); n];
    let mut bud_dir = vec![Vector3::zeros(); n];
    if !s.codim.contains(&Codim::Filament) {
        return (rim, rim_dir, bud_dir);
    }
    let cloud_nb = CellGrid::new(&s.x, h);
    let mut nb = Vec::new();
    for i in 0..n {
        if s.codim[i] != Codim::Filament || s.fixed[i] {
            continue;
        }
        nb.clear();
        cloud_nb.within(&s.x[i], h, &mut nb);
        let t = st.stencils[i].direction;
        let sheet: Vec<usize> = nb
            .iter()
            .copied()
            .filter(|&j| s.codim[j] == Codim::Sheet)
            .collect();
        if !sheet.is_empty() {
            // Rim: a codim-2 particle with a codim-1 neighbour within h.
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
            if !side.is_empty() && (side.iter().all(|v| *v > 0.0) || side.iter().all(|v| *v < 0.0))
            {
                bud_dir[i] = if side[0] > 0.0 { t } else { -t };
            }
        }
    }
    (rim, rim_dir, bud_dir)
}

/// Build the joint operator's stencils over a subset with cross factors `w12`, `w21`.
fn joint_stencils(
    s: &Subset,
    h: f64,
    basis: BasisKind,
    w12: f64,
    w21: f64,
) -> Result<(StencilSet, NeighborLists), MlsError> {
    let cloud = Cloud::from_parts(&s.x, &s.codim, &s.fixed, h, SearchKind::CellGrid)?
        .with_outward(&s.outward);
    let cfg = OperatorConfig::paper();
    let stencils = match basis {
        BasisKind::Linear => JointOperator::<Linear>::new(cfg, w12, w21).build(&cloud),
        BasisKind::Quadratic => JointOperator::<Quadratic>::new(cfg, w12, w21).build(&cloud),
        BasisKind::Cubic => JointOperator::<Cubic>::new(cfg, w12, w21).build(&cloud),
        BasisKind::Quartic => JointOperator::<Quartic>::new(cfg, w12, w21).build(&cloud),
    }?;
    Ok((stencils, cloud.neighbors))
}

/// The most that a diffusion stencil's neighbour weights may sum to in magnitude, as a
/// multiple of its centre weight's: `Σ_{j≠i} |L_ij| ≤ MAX_WEIGHT_SPREAD |L_ii|` (1 where every
/// neighbour weight is positive, as the Laplacian reproduces constants). Measured on the
/// coupled systems of a Savart sheet whose tension is modulated by yaw (the validation
/// `fluid-polygon`), in units of the particle's mass: at 8 corners, step 136 (16,588 codim-1
/// rows), median 1.19, 99th percentile 1.67, 99.9th 7.0, and rows at 28–47, 62, 125, 624 and
/// 1,433, the last (neighbour weights summing to 353 against a centre weight of 0.25) giving a
/// skin particle 1,780 m/s from a right-hand side of 0.2 m/s and the step 650 times its kinetic
/// energy; at 6 corners, step 108, the largest velocities (187 and 52 m/s, the step 10 times
/// its kinetic energy) at rows of spread 41.6 and 19.4 (neighbour sums 22.7 and 10.6). On the
/// random discs and spheres of the force tests closed surfaces stay below 1.8 and an open
/// disc's edge rows reach 7–14 (one at 2,864): the bound keeps those edges' tension.
pub const MAX_WEIGHT_SPREAD: f64 = 16.0;

/// Is the Laplacian row of particle `i`, weights `lap` (1/m²) on `neighbors` (`i` among
/// them), a diffusion stencil: its centre weight negative and its neighbour weights within
/// [`MAX_WEIGHT_SPREAD`] of it?
pub fn is_diffusion_stencil(i: usize, neighbors: &[usize], lap: &[f64]) -> bool {
    let (mut centre, mut spread) = (0.0, 0.0);
    for (&j, &w) in neighbors.iter().zip(lap) {
        if j == i {
            centre = w;
        } else {
            spread += w.abs();
        }
    }
    centre < 0.0 && spread <= MAX_WEIGHT_SPREAD * -centre
}

/// Per stencil: [`is_diffusion_stencil`].
fn diffusive_rows(st: &StencilSet) -> Vec<bool> {
    st.stencils
        .iter()
        .enumerate()
        .map(|(i, sc)| is_diffusion_stencil(i, &sc.neighbors, &sc.lap))
        .collect()
}
