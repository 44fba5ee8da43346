//! One particle's differential stencil: frame, fit and metric → operator weights
//! (paper §3.2, eqs. 1, 2, 6–8, 35).
//!
//! With tangent coordinates `k, l ∈ 1..D` and heights `h^j(ξ)` of the normal coordinates
//! `j ∈ D+1..3` fitted by MLS, the tangents are `t_k = R (e_k + Σ_j ∂_k h^j e_j)`, the metric
//! is `g_kl = δ_kl + Σ_j ∂_k h^j ∂_l h^j` (eq. 6) with inverse `g^kl`, and at the centre
//! - gradient  `∇s = Σ g^kl ∂_l s t_k`;
//! - divergence of an ambient field `∇·v = Σ g^kl t_k · ∂_l v` (the paper's `γ2 + δ3` when
//!   `g = I`);
//! - Laplace–Beltrami `∇²s = Σ g^kl (∂_k∂_l s − Γ^m_kl ∂_m s)` with the Monge-patch
//!   Christoffel symbols `Γ^m_kl = g^mn Σ_j ∂_n h^j ∂_k∂_l h^j`.
//!
//! [`MetricTerms::Dropped`] drops `Γ` as the paper does (`∇²s = 2g^11β4 + (g^12+g^21)β5 +
//! 2g^22β6`, eq. 7); [`MetricTerms::Full`] keeps it, which makes the operator exact for
//! quadratic surfaces and fields at the centre even when the PCA normal is tilted.

use super::basis::BasisTerms;
use super::fit::{fit_rows, DerivativeRows, FitInput, FitParams, FitStatus, FitWorkspace};
use super::frame::Frame;
use nalgebra::{Matrix2, Vector3};
use serde::{Deserialize, Serialize};

/// Whether the Laplace–Beltrami keeps the metric-derivative (Christoffel) term.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum MetricTerms {
    /// Drop derivatives of the metric, as the paper does (eq. 7–8).
    Dropped,
    /// Keep the Christoffel term `−g^kl Γ^m_kl ∂_m s` (exact for quadratics).
    #[default]
    Full,
}

/// The operator weights of one particle.
#[derive(Debug, Clone, Default)]
pub struct Stencil {
    /// Global indices of the neighbours (the centre included), ascending.
    pub neighbors: Vec<usize>,
    /// Laplace–Beltrami weights `∇²s_p = Σ_q lap[q] s_q` (1/m²).
    pub lap: Vec<f64>,
    /// Gradient weights (world vectors) `∇s_p = Σ_q grad[q] s_q` (1/m); also the divergence
    /// weights `∇·v_p = Σ_q grad[q] · v_q`.
    pub grad: Vec<Vector3<f64>>,
    /// Value weights `ŝ_p = Σ_q value[q] s_q` (the MLS-smoothed value).
    pub value: Vec<f64>,
    /// Frame used for the fit (after refinement).
    pub frame: Frame,
    /// Fitted unit normal (codim 1) or unit tangent (codim 2), oriented like the frame.
    pub direction: Vector3<f64>,
    /// Status of the fit.
    pub status: FitStatus,
}

impl Stencil {
    /// `Σ_q w[q] s_q` for a field given over all particles (global indexing).
    pub fn apply_scalar(&self, w: &[f64], field: &[f64]) -> f64 {
        self.neighbors
            .iter()
            .zip(w)
            .map(|(&q, &wq)| wq * field[q])
            .sum()
    }

    /// Laplace–Beltrami of a global scalar field at the centre (1/m² × field units).
    pub fn laplacian(&self, field: &[f64]) -> f64 {
        self.apply_scalar(&self.lap, field)
    }

    /// Gradient of a global scalar field at the centre.
    pub fn gradient(&self, field: &[f64]) -> Vector3<f64> {
        self.neighbors
            .iter()
            .zip(&self.grad)
            .map(|(&q, g)| g * field[q])
            .sum()
    }

    /// Surface divergence of a global vector field at the centre.
    pub fn divergence(&self, field: &[Vector3<f64>]) -> f64 {
        self.neighbors
            .iter()
            .zip(&self.grad)
            .map(|(&q, g)| g.dot(&field[q]))
            .sum()
    }

    /// Laplace–Beltrami of the coordinates, `∇²x = κ n` (1/m), evaluated on differences
    /// `x_q − x_center` for round-off.
    pub fn mean_curvature_vector(&self, x: &[Vector3<f64>], center: usize) -> Vector3<f64> {
        self.neighbors
            .iter()
            .zip(&self.lap)
            .map(|(&q, &w)| w * (x[q] - x[center]))
            .sum()
    }
}

/// Inputs of [`compute_stencil`] that do not change between particles.
#[derive(Debug, Clone, Copy)]
pub struct StencilParams<'a> {
    /// Codimension of the centre (1 or 2).
    pub codim: usize,
    /// Support radius `h` (m).
    pub h: f64,
    /// Requested basis ([`super::basis::Monomials`] for a built-in degree).
    pub basis: &'a dyn BasisTerms,
    /// Metric-term treatment.
    pub metric: MetricTerms,
    /// Number of frame refinements: rotate the frame onto the fitted normal (codim 1) or
    /// tangent (codim 2) and refit. 0 is the paper's method.
    pub refine: usize,
    /// Fit tolerances.
    pub fit: FitParams,
}

/// Scratch space for [`compute_stencil`].
#[derive(Debug, Clone, Default)]
pub struct StencilWorkspace {
    coords: Vec<[f64; 3]>,
    rows: DerivativeRows,
    fit: FitWorkspace,
}

/// One particle's neighbourhood, as [`compute_stencil`] needs it.
#[derive(Debug, Clone, Copy)]
pub struct Neighborhood<'a> {
    /// All positions (m), global indexing.
    pub x: &'a [Vector3<f64>],
    /// The centre particle.
    pub center: usize,
    /// Neighbours (global indices, the centre included).
    pub neighbors: &'a [usize],
    /// MLS weights `Ψ_q`, aligned with `neighbors`.
    pub w: &'a [f64],
    /// Initial (PCA, oriented) frame.
    pub frame: Frame,
}

/// Compute the stencil of `nb.center` into `out`.
pub fn compute_stencil(
    params: &StencilParams<'_>,
    nb: &Neighborhood<'_>,
    ws: &mut StencilWorkspace,
    out: &mut Stencil,
) {
    let Neighborhood {
        x,
        center,
        neighbors,
        w,
        frame,
    } = *nb;
    let xp = x[center];
    let dim0 = 3 - params.codim;
    let mut frame = frame;
    let mut status;
    let mut refinements = 0;
    loop {
        ws.coords.clear();
        ws.coords.extend(neighbors.iter().map(|&q| {
            let l = frame.to_local(&x[q], &xp);
            [l.x, l.y, l.z]
        }));
        let mut dim = dim0;
        let mut got = fit_rows(
            &FitInput {
                dim,
                coords: &ws.coords,
                w,
                h: params.h,
                basis: params.basis,
            },
            &params.fit,
            &mut ws.fit,
            &mut ws.rows,
        );
        status = match got {
            Some(d) if d == params.basis.degree() => FitStatus::Full { degree: d },
            Some(d) => FitStatus::Reduced { degree: d },
            None => FitStatus::Isolated,
        };
        if got.is_none() && dim == 2 {
            dim = 1;
            got = fit_rows(
                &FitInput {
                    dim: 1,
                    coords: &ws.coords,
                    w,
                    h: params.h,
                    basis: params.basis,
                },
                &params.fit,
                &mut ws.fit,
                &mut ws.rows,
            );
            if let Some(d) = got {
                status = FitStatus::Curve { degree: d };
            }
        }
        if got.is_none() {
            break;
        }
        let geo = Geometry::from_fit(dim, &ws.rows, &ws.coords, &frame);
        if refinements < params.refine && !status.is_fallback() {
            let d = geo.direction;
            if d.iter().all(|v| v.is_finite()) {
                frame = if dim == 2 {
                    frame.with_normal(&d)
                } else {
                    frame.with_tangent(&d)
                };
                refinements += 1;
                continue;
            }
        }
        fill_stencil(params, dim, &geo, &ws.rows, out);
        out.direction = geo.direction;
        break;
    }
    out.neighbors.clear();
    out.neighbors.extend_from_slice(neighbors);
    out.frame = frame;
    out.status = status;
    if status == FitStatus::Isolated {
        isolated(params, center, neighbors, &frame, out);
    }
}

/// The stencil of a particle with no usable neighbourhood: zero gradient and Laplacian, the
/// value row the identity on itself, the frame's axis as its direction.
fn isolated(
    params: &StencilParams<'_>,
    center: usize,
    neighbors: &[usize],
    frame: &Frame,
    out: &mut Stencil,
) {
    let n = neighbors.len();
    out.lap.clear();
    out.lap.resize(n, 0.0);
    out.grad.clear();
    out.grad.resize(n, Vector3::zeros());
    out.value.clear();
    out.value.extend(
        neighbors
            .iter()
            .map(|&q| if q == center { 1.0 } else { 0.0 }),
    );
    out.direction = if params.codim == 1 {
        frame.axis(2)
    } else {
        frame.axis(0)
    };
}

/// Local geometry at the centre from the height fits.
struct Geometry {
    dim: usize,
    /// `g^kl`.
    ginv: Matrix2<f64>,
    /// `Σ_kl g^kl Γ^m_kl` for m = 0, 1.
    contracted_gamma: [f64; 2],
    /// World tangents `t_k`.
    tangents: [Vector3<f64>; 2],
    /// Fitted normal (dim 2) or tangent (dim 1), unit.
    direction: Vector3<f64>,
}

impl Geometry {
    fn from_fit(dim: usize, rows: &DerivativeRows, coords: &[[f64; 3]], frame: &Frame) -> Self {
        // Heights h^j for normal coordinates j = dim..3.
        let mut dh = [[0.0; 2]; 3]; // dh[j][k] = ∂_k h^j
        let mut ddh = [[0.0; 3]; 3]; // ddh[j][kl] = ∂_k∂_l h^j
        let n2 = if dim == 2 { 3 } else { 1 };
        for j in dim..3 {
            for k in 0..dim {
                dh[j][k] = rows.d1[k].iter().zip(coords).map(|(w, c)| w * c[j]).sum();
            }
            for kl in 0..n2 {
                ddh[j][kl] = rows.d2[kl].iter().zip(coords).map(|(w, c)| w * c[j]).sum();
            }
        }
        let mut g = Matrix2::identity();
        for k in 0..dim {
            for l in 0..dim {
                for j in dim..3 {
                    g[(k, l)] += dh[j][k] * dh[j][l];
                }
            }
        }
        if dim == 1 {
            g[(1, 1)] = 1.0;
            g[(0, 1)] = 0.0;
            g[(1, 0)] = 0.0;
        }
        let ginv = g.try_inverse().unwrap_or_else(Matrix2::identity);
        // Σ_kl g^kl ∂_k∂_l h^j, then Γ contraction: Σ_kl g^kl Γ^m_kl = g^mn Σ_j ∂_n h^j (g^kl ∂_kl h^j).
        let mut trace_j = [0.0; 3];
        for j in dim..3 {
            for k in 0..dim {
                for l in 0..dim {
                    trace_j[j] += ginv[(k, l)] * ddh[j][DerivativeRows::d2_index(dim, k, l)];
                }
            }
        }
        let mut cg = [0.0; 2];
        for m in 0..dim {
            for nn in 0..dim {
                let s: f64 = (dim..3).map(|j| dh[j][nn] * trace_j[j]).sum();
                cg[m] += ginv[(m, nn)] * s;
            }
        }
        let mut tangents = [Vector3::zeros(); 2];
        for (k, t) in tangents.iter_mut().enumerate().take(dim) {
            let mut loc = Vector3::zeros();
            loc[k] = 1.0;
            for j in dim..3 {
                loc[j] = dh[j][k];
            }
            *t = frame.axes * loc;
        }
        let direction = if dim == 2 {
            tangents[0].cross(&tangents[1]).normalize()
        } else {
            tangents[0].normalize()
        };
        Self {
            dim,
            ginv,
            contracted_gamma: cg,
            tangents,
            direction,
        }
    }
}

fn fill_stencil(
    params: &StencilParams<'_>,
    dim: usize,
    geo: &Geometry,
    rows: &DerivativeRows,
    out: &mut Stencil,
) {
    let n = rows.value.len();
    debug_assert_eq!(dim, geo.dim);
    out.lap.clear();
    out.lap.resize(n, 0.0);
    out.grad.clear();
    out.grad.resize(n, Vector3::zeros());
    out.value.clear();
    out.value.extend_from_slice(&rows.value);
    let has_d2 = rows.d2[0].iter().any(|&v| v != 0.0);
    for q in 0..n {
        let mut lap = 0.0;
        if has_d2 {
            for k in 0..dim {
                for l in 0..dim {
                    lap += geo.ginv[(k, l)] * rows.d2[DerivativeRows::d2_index(dim, k, l)][q];
                }
            }
            if params.metric == MetricTerms::Full {
                for m in 0..dim {
                    lap -= geo.contracted_gamma[m] * rows.d1[m][q];
                }
            }
        }
        out.lap[q] = lap;
        let mut g = Vector3::zeros();
        for k in 0..dim {
            let mut c = 0.0;
            for l in 0..dim {
                c += geo.ginv[(k, l)] * rows.d1[l][q];
            }
            g += c * geo.tangents[k];
        }
        out.grad[q] = g;
    }
}
