//! MLS operators over a particle set: the core trait, the typed codim-`C` operator, the joint
//! codim-1/2 operator (paper §3.2.4), and the assembled Laplacian (eq. 35).
//!
//! The flow is one-way: particles → neighbourhoods ([`Cloud`]) → frames (PCA, oriented) →
//! fits (one `H` per particle) → per-particle [`Stencil`]s → assembled sparse matrices.
//!
//! Traits come in a pair (as faer's `SolveCore`/`Solve`): [`LocalOperator`] is the small core
//! a new operator implements (which particles are rows, and one stencil); [`LocalOperatorExt`]
//! is blanket-implemented on top of it (build all stencils, assemble `L`, apply).

use super::basis::{BasisTerms, PolyBasis, Quadratic};
use super::fit::{FitParams, FitStatus};
use super::frame::{orient_frames, pca_frame, Frame, OrientAxis};
use super::stencil::{
    compute_stencil, MetricTerms, Neighborhood, Stencil, StencilParams, StencilWorkspace,
};
use super::weight::{PaperWeight, Weight};
use super::MlsError;
use crate::neighbors::{build_search, NeighborLists, SearchKind};
use crate::particles::{Codim, Particles};
use nalgebra::Vector3;
use rayon::prelude::*;
use sprs::CsMat;
use std::collections::BTreeMap;

/// Positions, codimensions and neighbour lists of a particle set at support radius `h`.
pub struct Cloud<'a> {
    /// Positions (m).
    pub x: &'a [Vector3<f64>],
    /// Codimension per particle.
    pub codim: &'a [Codim],
    /// Static boundary particles: neighbours only, zero rows.
    pub fixed: &'a [bool],
    /// Support radius `h` (m).
    pub h: f64,
    /// `N_p = {q : |x_p − x_q| < h}` for every particle.
    pub neighbors: NeighborLists,
    /// A known outward normal per particle (zero where none is known), e.g. the one a
    /// volume's skin keeps from step to step; where given it orients the particle's frame
    /// instead of its codim-0 neighbours (empty: none).
    pub outward: &'a [Vector3<f64>],
}

impl<'a> Cloud<'a> {
    /// Index `particles` at radius `h` with the given search.
    ///
    /// # Errors
    /// [`MlsError::InvalidSupport`] if `h` is not finite and positive;
    /// [`MlsError::NonFinitePosition`] for a NaN or infinite coordinate.
    pub fn new(particles: &'a Particles, h: f64, search: SearchKind) -> Result<Self, MlsError> {
        Self::from_parts(&particles.x, &particles.codim, &particles.fixed, h, search)
    }

    /// As [`Cloud::new`] on bare arrays.
    pub fn from_parts(
        x: &'a [Vector3<f64>],
        codim: &'a [Codim],
        fixed: &'a [bool],
        h: f64,
        search: SearchKind,
    ) -> Result<Self, MlsError> {
        super::count_build();
        if !(h.is_finite() && h > 0.0) {
            return Err(MlsError::InvalidSupport { h });
        }
        if codim.len() != x.len() || fixed.len() != x.len() {
            return Err(MlsError::LengthMismatch {
                expected: x.len(),
                got: codim.len().min(fixed.len()),
            });
        }
        if let Some(i) = x.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
            return Err(MlsError::NonFinitePosition { index: i });
        }
        let s = build_search(search, x, h);
        let neighbors = NeighborLists::build(s.as_ref(), x, h);
        Ok(Self {
            x,
            codim,
            fixed,
            h,
            neighbors,
            outward: &[],
        })
    }

    /// The same cloud with known outward normals ([`Cloud::outward`]; one per particle, zero
    /// where none is known).
    pub fn with_outward(mut self, outward: &'a [Vector3<f64>]) -> Self {
        self.outward = outward;
        self
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
}

/// Options shared by the MLS operators.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatorConfig {
    /// Metric-term treatment (default: [`MetricTerms::Full`]; the paper's is `Dropped`).
    pub metric: MetricTerms,
    /// Frame refinements (default 0, the paper's).
    pub refine: usize,
    /// Fit tolerances.
    pub fit: FitParams,
    /// `cross[a][b]`: factor on the MLS weight of a codim-`b` neighbour in the stencil of a
    /// codim-`a` particle. Default: 1 for the same codim, 0 otherwise.
    pub cross: [[f64; 4]; 4],
    /// Orient frames consistently (needed for normals; the Laplacian does not depend on it).
    pub orient: bool,
}

impl Default for OperatorConfig {
    fn default() -> Self {
        let mut cross = [[0.0; 4]; 4];
        for (i, row) in cross.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        Self {
            metric: MetricTerms::Full,
            refine: 0,
            fit: FitParams::default(),
            cross,
            orient: true,
        }
    }
}

impl OperatorConfig {
    /// The paper's operator: metric derivatives dropped, no frame refinement.
    pub fn paper() -> Self {
        Self {
            metric: MetricTerms::Dropped,
            ..Self::default()
        }
    }
}

/// The small core trait of an MLS operator: which particles are its rows, and how one row's
/// stencil is computed.
pub trait LocalOperator: Sync {
    /// Is particle `p` a row of this operator (before the `fixed` check)?
    fn is_member(&self, cloud: &Cloud<'_>, p: usize) -> bool;
    /// Shared options.
    fn config(&self) -> &OperatorConfig;
    /// The polynomial basis of the fit.
    fn basis(&self) -> &dyn BasisTerms;
    /// MLS weight `Ψ` of neighbour at distance `d` in a stencil of `n` (before cross factors).
    fn weight(&self, d: f64, h: f64, n: usize, is_center: bool) -> f64;
}

/// All stencils of an operator over a [`Cloud`], kept so that any number of fields can be
/// differentiated without refitting.
#[derive(Debug, Clone, Default)]
pub struct StencilSet {
    /// Row particles (global indices, ascending).
    pub rows: Vec<usize>,
    /// One stencil per row (fixed rows have empty stencils).
    pub stencils: Vec<Stencil>,
    /// Number of particles in the cloud (columns).
    pub n_particles: usize,
}

impl Drop for StencilSet {
    /// A large set's stencils are freed on all threads: each holds four vectors, and freeing
    /// the 26k stencils of the 64³ droplet collision one by one took about 10 ms a step on one
    /// core while the other waited.
    fn drop(&mut self) {
        if self.stencils.len() >= 4096 {
            std::mem::take(&mut self.stencils)
                .into_par_iter()
                .with_min_len(1024)
                .for_each(drop);
        }
    }
}

/// Counts of each fit status, for reports.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct FitReport {
    /// Status → number of particles.
    pub counts: BTreeMap<String, usize>,
}

impl StencilSet {
    /// Laplacian `L` as a CSR matrix, rows = [`StencilSet::rows`] (in order), columns = all
    /// particles (global index). Fixed rows are empty.
    pub fn laplacian_matrix(&self) -> CsMat<f64> {
        let mut indptr = Vec::with_capacity(self.rows.len() + 1);
        indptr.push(0);
        let nnz: usize = self.stencils.iter().map(|s| s.neighbors.len()).sum();
        let mut indices = Vec::with_capacity(nnz);
        let mut data = Vec::with_capacity(nnz);
        for s in &self.stencils {
            indices.extend_from_slice(&s.neighbors);
            data.extend_from_slice(&s.lap);
            indptr.push(indices.len());
        }
        CsMat::new((self.rows.len(), self.n_particles), indptr, indices, data)
    }

    /// `∇²s` at every row for a field over all particles.
    pub fn laplacian(&self, field: &[f64]) -> Vec<f64> {
        self.stencils
            .par_iter()
            .map(|s| s.laplacian(field))
            .collect()
    }

    /// `∇s` at every row.
    pub fn gradient(&self, field: &[f64]) -> Vec<Vector3<f64>> {
        self.stencils
            .par_iter()
            .map(|s| s.gradient(field))
            .collect()
    }

    /// `∇·v` at every row.
    pub fn divergence(&self, field: &[Vector3<f64>]) -> Vec<f64> {
        self.stencils
            .par_iter()
            .map(|s| s.divergence(field))
            .collect()
    }

    /// `∇²x = κ n` at every row (1/m).
    pub fn mean_curvature_vectors(&self, x: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        self.rows
            .par_iter()
            .zip(&self.stencils)
            .map(|(&p, s)| {
                if s.neighbors.is_empty() {
                    Vector3::zeros()
                } else {
                    s.mean_curvature_vector(x, p)
                }
            })
            .collect()
    }

    /// Fitted normals (codim 1) or tangents (codim 2) at every row.
    pub fn directions(&self) -> Vec<Vector3<f64>> {
        self.stencils.iter().map(|s| s.direction).collect()
    }

    /// How many rows fitted fully, reduced, as curves, or isolated.
    pub fn report(&self) -> FitReport {
        let mut counts = BTreeMap::new();
        for s in &self.stencils {
            let key = match s.status {
                FitStatus::Full { degree } => format!("full(deg {degree})"),
                FitStatus::Reduced { degree } => format!("reduced(deg {degree})"),
                FitStatus::Curve { degree } => format!("curve(deg {degree})"),
                FitStatus::Isolated => "isolated".to_string(),
            };
            *counts.entry(key).or_insert(0) += 1;
        }
        FitReport { counts }
    }
}

/// Extension methods for every [`LocalOperator`] (blanket impl).
pub trait LocalOperatorExt: LocalOperator {
    /// Rows of this operator in `cloud`, ascending.
    fn rows(&self, cloud: &Cloud<'_>) -> Vec<usize> {
        (0..cloud.len())
            .filter(|&p| self.is_member(cloud, p))
            .collect()
    }

    /// Oriented PCA frames of the rows (paper App. A; orientation rule in [`super::frame`]).
    fn frames(&self, cloud: &Cloud<'_>, rows: &[usize]) -> Vec<Frame> {
        let cfg = self.config();
        let mut frames: Vec<Frame> = rows
            .par_iter()
            .map_init(Vec::new, |nb: &mut Vec<usize>, &p| {
                stencil_neighbors(cfg, cloud, p, nb);
                pca_frame(&cloud.x[p], cloud.x, nb, cloud.h)
            })
            .collect();
        if cfg.orient {
            orient_rows(cloud, rows, &mut frames);
        }
        frames
    }

    /// Fit every row and keep the stencils.
    ///
    /// # Errors
    /// [`MlsError::EmptyCloud`] if the operator has no rows.
    fn build(&self, cloud: &Cloud<'_>) -> Result<StencilSet, MlsError> {
        let rows = self.rows(cloud);
        if rows.is_empty() {
            return Err(MlsError::EmptyCloud);
        }
        let frames = self.frames(cloud, &rows);
        let stencils = rows
            .par_iter()
            .zip(frames)
            .map_init(
                || (StencilWorkspace::default(), Vec::new(), Vec::new()),
                |(ws, nb, w), (&p, frame)| {
                    let mut st = Stencil::default();
                    if !cloud.fixed[p] {
                        row_stencil(self, cloud, p, frame, ws, nb, w, &mut st);
                    }
                    st
                },
            )
            .collect();
        Ok(StencilSet {
            rows,
            stencils,
            n_particles: cloud.len(),
        })
    }

    /// Assemble `L` directly (CSR, rows = [`LocalOperatorExt::rows`], columns = all
    /// particles) without keeping the stencils.
    ///
    /// # Errors
    /// [`MlsError::EmptyCloud`] if the operator has no rows.
    fn laplacian_matrix(&self, cloud: &Cloud<'_>) -> Result<CsMat<f64>, MlsError> {
        let rows = self.rows(cloud);
        if rows.is_empty() {
            return Err(MlsError::EmptyCloud);
        }
        let frames = self.frames(cloud, &rows);
        let row_data: Vec<(Vec<usize>, Vec<f64>)> = rows
            .par_iter()
            .zip(frames)
            .map_init(
                || {
                    (
                        StencilWorkspace::default(),
                        Vec::new(),
                        Vec::new(),
                        Stencil::default(),
                    )
                },
                |(ws, nb, w, st), (&p, frame)| {
                    if cloud.fixed[p] {
                        return (Vec::new(), Vec::new());
                    }
                    row_stencil(self, cloud, p, frame, ws, nb, w, st);
                    (st.neighbors.clone(), st.lap.clone())
                },
            )
            .collect();
        let mut indptr = Vec::with_capacity(rows.len() + 1);
        indptr.push(0);
        let nnz = row_data.iter().map(|r| r.0.len()).sum();
        let mut indices = Vec::with_capacity(nnz);
        let mut data = Vec::with_capacity(nnz);
        for (c, v) in row_data {
            indices.extend(c);
            data.extend(v);
            indptr.push(indices.len());
        }
        Ok(CsMat::new((rows.len(), cloud.len()), indptr, indices, data))
    }
}

impl<T: LocalOperator + ?Sized> LocalOperatorExt for T {}

/// Neighbours of `p` that carry a non-zero cross factor for `p`'s codim.
fn stencil_neighbors(cfg: &OperatorConfig, cloud: &Cloud<'_>, p: usize, out: &mut Vec<usize>) {
    let a = cloud.codim[p].value();
    out.clear();
    out.extend(
        cloud
            .neighbors
            .of(p)
            .iter()
            .copied()
            .filter(|&q| q == p || cfg.cross[a][cloud.codim[q].value()] > 0.0),
    );
}

#[allow(clippy::too_many_arguments)]
fn row_stencil<O: LocalOperator + ?Sized>(
    op: &O,
    cloud: &Cloud<'_>,
    p: usize,
    frame: Frame,
    ws: &mut StencilWorkspace,
    nb: &mut Vec<usize>,
    w: &mut Vec<f64>,
    out: &mut Stencil,
) {
    let cfg = op.config();
    stencil_neighbors(cfg, cloud, p, nb);
    let a = cloud.codim[p].value();
    let n = nb.len();
    w.clear();
    w.extend(nb.iter().map(|&q| {
        let d = (cloud.x[q] - cloud.x[p]).norm();
        let f = if q == p {
            1.0
        } else {
            cfg.cross[a][cloud.codim[q].value()]
        };
        f * op.weight(d, cloud.h, n, q == p)
    }));
    let params = StencilParams {
        codim: a.clamp(1, 2),
        h: cloud.h,
        basis: op.basis(),
        metric: cfg.metric,
        refine: cfg.refine,
        fit: cfg.fit,
    };
    compute_stencil(
        &params,
        &Neighborhood {
            x: cloud.x,
            center: p,
            neighbors: nb,
            w,
            frame,
        },
        ws,
        out,
    );
}

/// Orient the frames of `rows` (rule in [`super::frame`]): codim-1 rows by normal, with skins
/// pointing away from codim-0 neighbours (or, with none, along their known outward normal,
/// [`Cloud::outward`]); codim-2 rows by tangent. Uses each row's 8 nearest
/// same-codim neighbours as the graph.
fn orient_rows(cloud: &Cloud<'_>, rows: &[usize], frames: &mut [Frame]) {
    const NONE: usize = usize::MAX;
    for (codim, axis) in [
        (Codim::Sheet, OrientAxis::Normal),
        (Codim::Filament, OrientAxis::Tangent),
    ] {
        let members: Vec<usize> = (0..rows.len())
            .filter(|&i| cloud.codim[rows[i]] == codim)
            .collect();
        if members.is_empty() {
            continue;
        }
        let hints: Vec<Option<Vector3<f64>>> = members
            .par_iter()
            .map(|&i| {
                let p = rows[i];
                if axis != OrientAxis::Normal {
                    return None;
                }
                let mut c = Vector3::zeros();
                let mut n = 0usize;
                for &q in cloud.neighbors.of(p) {
                    if cloud.codim[q] == Codim::Volume {
                        c += cloud.x[q];
                        n += 1;
                    }
                }
                // Away from the codim-0 neighbours; else the normal the particle is known to have.
                let known = cloud.outward.get(p).copied().unwrap_or_else(Vector3::zeros);
                if n > 0 {
                    Some(cloud.x[p] - c / n as f64)
                } else {
                    (known != Vector3::zeros()).then_some(known)
                }
            })
            .collect();
        if hints.iter().all(Option::is_some) {
            // Every member hinted (a volume's skin): each frame follows its hint and no graph
            // is needed (what `orient_frames` does with such members).
            for (&i, d) in members.iter().zip(&hints) {
                if let Some(d) = d {
                    if frames[i].axis(axis.index()).dot(d) < 0.0 {
                        frames[i].flip(axis.index());
                    }
                }
            }
            continue;
        }
        // Particle → its place among `members` (NONE if not one): a dense table, as every
        // member looks up each of its ~100–300 neighbours.
        let mut member_of = vec![NONE; cloud.x.len()];
        for (k, &i) in members.iter().enumerate() {
            member_of[rows[i]] = k;
        }
        let member_of = &member_of;
        let graph: Vec<Vec<usize>> = members
            .par_iter()
            .map(|&i| {
                let p = rows[i];
                let mut nb: Vec<(f64, usize)> = cloud
                    .neighbors
                    .of(p)
                    .iter()
                    .filter(|&&q| q != p && member_of[q] != NONE)
                    .map(|&q| ((cloud.x[q] - cloud.x[p]).norm_squared(), member_of[q]))
                    .collect();
                // The 8 nearest, by distance and then place (a total order: the same 8 in
                // the same order as a full sort).
                let by = |a: &(f64, usize), b: &(f64, usize)| {
                    a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal)
                };
                if nb.len() > 8 {
                    nb.select_nth_unstable_by(8, by);
                    nb.truncate(8);
                }
                nb.sort_by(by);
                nb.into_iter().map(|(_, k)| k).collect()
            })
            .collect();
        let positions: Vec<Vector3<f64>> = members.iter().map(|&i| cloud.x[rows[i]]).collect();
        let mut sub: Vec<Frame> = members.iter().map(|&i| frames[i]).collect();
        let graph_ref = &graph;
        orient_frames(
            &mut sub,
            &positions,
            &|i| graph_ref[i].clone(),
            &hints,
            axis,
        );
        for (k, &i) in members.iter().enumerate() {
            frames[i] = sub[k];
        }
    }
}

/// The codimension `C` as a type, for compile-time checks: [`CodimOperator`] exists only for
/// `Codimension<1>` (sheets) and `Codimension<2>` (filaments), the codims an MLS surface
/// operator is defined for.
#[derive(Debug, Clone, Copy, Default)]
pub struct Codimension<const C: usize>;

/// Implemented for the codimensions of surfaces and curves only (sealed: 1 and 2).
pub trait SurfaceCodim: sealed::Sealed {
    /// Tangent dimension `D = 3 − C`.
    const TANGENT_DIM: usize;
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for super::Codimension<1> {}
    impl Sealed for super::Codimension<2> {}
}

impl SurfaceCodim for Codimension<1> {
    const TANGENT_DIM: usize = 2;
}

impl SurfaceCodim for Codimension<2> {
    const TANGENT_DIM: usize = 1;
}

/// The MLS operator on codim-`C` particles (C = 1 sheets, C = 2 filaments), generic over the
/// polynomial basis `B` and the weight `W` (defaults: the paper's quadratic basis and
/// eq. 32 weight). Rows are the codim-`C` particles; neighbours of other codims enter with the
/// factors of [`OperatorConfig::cross`]. Any other `C` does not compile:
///
/// ```compile_fail
/// use codim::mls::{CodimOperator, OperatorConfig};
/// let volume = CodimOperator::<0>::new(OperatorConfig::default());
/// ```
/// ```compile_fail
/// use codim::mls::{CodimOperator, OperatorConfig};
/// let droplet = CodimOperator::<3>::new(OperatorConfig::default());
/// ```
///
/// Reference: paper §3.2, eqs. 7–8, 35.
#[derive(Debug, Clone, Copy)]
pub struct CodimOperator<const C: usize, B: PolyBasis = Quadratic, W: Weight = PaperWeight>
where
    Codimension<C>: SurfaceCodim,
{
    /// Options.
    pub config: OperatorConfig,
    /// Weight function.
    pub weight: W,
    /// Polynomial basis.
    pub basis: B,
}

impl<const C: usize, B: PolyBasis, W: Weight> Default for CodimOperator<C, B, W>
where
    Codimension<C>: SurfaceCodim,
{
    fn default() -> Self {
        Self::new(OperatorConfig::default())
    }
}

impl<const C: usize, B: PolyBasis, W: Weight> CodimOperator<C, B, W>
where
    Codimension<C>: SurfaceCodim,
{
    /// With the given options and the default weight and basis.
    pub fn new(config: OperatorConfig) -> Self {
        Self {
            config,
            weight: W::default(),
            basis: B::default(),
        }
    }
}

impl<const C: usize, B: PolyBasis, W: Weight> LocalOperator for CodimOperator<C, B, W>
where
    Codimension<C>: SurfaceCodim,
{
    fn is_member(&self, cloud: &Cloud<'_>, p: usize) -> bool {
        cloud.codim[p].value() == C
    }
    fn config(&self) -> &OperatorConfig {
        &self.config
    }
    fn basis(&self) -> &dyn BasisTerms {
        &self.basis
    }
    fn weight(&self, d: f64, h: f64, n: usize, is_center: bool) -> f64 {
        self.weight.weight(d, h, n, is_center)
    }
}

/// The joint codim-1/2 operator (paper §3.2.4): rows are all codim-1 and codim-2 particles,
/// each fitted in its own codim, with the other codim's neighbours weighted by
/// `w12` (codim-2 neighbours in a codim-1 fit) and `w21` (codim-1 neighbours in a codim-2
/// fit; the paper uses 0.25 for diffusion and 0 for the surface-tension solve on rims).
#[derive(Debug, Clone, Copy)]
pub struct JointOperator<B: PolyBasis = Quadratic, W: Weight = PaperWeight> {
    /// Options (its `cross` is set from `w12`, `w21`).
    pub config: OperatorConfig,
    /// Weight function.
    pub weight: W,
    /// Polynomial basis.
    pub basis: B,
}

impl<B: PolyBasis, W: Weight> JointOperator<B, W> {
    /// Joint operator with cross factors `w12` and `w21` (both in [0, 1]).
    pub fn new(mut config: OperatorConfig, w12: f64, w21: f64) -> Self {
        config.cross[1][2] = w12;
        config.cross[2][1] = w21;
        Self {
            config,
            weight: W::default(),
            basis: B::default(),
        }
    }
}

impl<B: PolyBasis, W: Weight> LocalOperator for JointOperator<B, W> {
    fn is_member(&self, cloud: &Cloud<'_>, p: usize) -> bool {
        matches!(cloud.codim[p], Codim::Sheet | Codim::Filament)
    }
    fn config(&self) -> &OperatorConfig {
        &self.config
    }
    fn basis(&self) -> &dyn BasisTerms {
        &self.basis
    }
    fn weight(&self, d: f64, h: f64, n: usize, is_center: bool) -> f64 {
        self.weight.weight(d, h, n, is_center)
    }
}

/// The blocks `L(a)(b)` of an assembled joint Laplacian: rows of codim `a`, columns of
/// codim `b`, both in ascending global order.
pub fn laplacian_block(
    l: &CsMat<f64>,
    rows: &[usize],
    codim: &[Codim],
    a: Codim,
    b: Codim,
) -> CsMat<f64> {
    let row_sel: Vec<usize> = (0..rows.len()).filter(|&i| codim[rows[i]] == a).collect();
    let mut col_map = vec![usize::MAX; codim.len()];
    let mut nc = 0;
    for (j, c) in codim.iter().enumerate() {
        if *c == b {
            col_map[j] = nc;
            nc += 1;
        }
    }
    let mut tri = sprs::TriMat::new((row_sel.len(), nc));
    for (ri, &i) in row_sel.iter().enumerate() {
        if let Some(row) = l.outer_view(i) {
            for (j, &v) in row.iter() {
                if col_map[j] != usize::MAX {
                    tri.add_triplet(ri, col_map[j], v);
                }
            }
        }
    }
    tri.to_csr()
}

/// The same as `op.build` but with a runtime degree (for CLIs): dispatches to the typed basis.
pub fn degree_check(degree: usize) -> Result<(), MlsError> {
    if (1..=super::basis::MAX_DEGREE).contains(&degree) {
        Ok(())
    } else {
        Err(MlsError::UnsupportedDegree { degree })
    }
}

/// Particle indices by codim, for reports.
pub fn counts(codim: &[Codim]) -> [usize; 4] {
    let mut c = [0; 4];
    for k in codim {
        c[k.value()] += 1;
    }
    c
}

/// Mean squared relative deviation helper used by studies: `‖a − b‖∞`.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
