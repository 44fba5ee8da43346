//! A polynomial basis defined outside the crate plugs into the MLS operators (paper eq. 30 is
//! one basis among many): Legendre polynomials span the same quadratics as the built-in
//! monomials, so the operators they give must be the same to round-off.

use codim::mls::{
    Cloud, CodimOperator, Derivative, LocalOperatorExt, PolyBasis, Quadratic, StencilSet,
};
use codim::neighbors::SearchKind;
use codim::particles::{Codim, Particles};
use codim::sampling::fibonacci_sphere;
use nalgebra::Vector3;

/// The quadratic Legendre basis `1, ξ1, ξ2, P2(ξ1), ξ1ξ2, P2(ξ2)` with `P2(t) = (3t² − 1)/2`
/// (and `1, ξ, P2(ξ)` on curves): another basis of the same space, in the test file only.
#[derive(Debug, Clone, Copy, Default)]
struct LegendreQuadratic;

fn p2(t: f64) -> f64 {
    0.5 * (3.0 * t * t - 1.0)
}

impl PolyBasis for LegendreQuadratic {
    const DEGREE: usize = 2;
    const NAME: &'static str = "legendre-quadratic";
    fn terms(dim: usize) -> usize {
        if dim == 1 {
            3
        } else {
            6
        }
    }
    fn eval(dim: usize, xi: &[f64], out: &mut [f64]) {
        if dim == 1 {
            out[..3].copy_from_slice(&[1.0, xi[0], p2(xi[0])]);
        } else {
            let (a, b) = (xi[0], xi[1]);
            out[..6].copy_from_slice(&[1.0, a, b, p2(a), a * b, p2(b)]);
        }
    }
    fn at_origin(dim: usize, d: Derivative, out: &mut [f64]) {
        let m = Self::terms(dim);
        out[..m].iter_mut().for_each(|v| *v = 0.0);
        match (dim, d) {
            (1, Derivative::Value) => {
                out[0] = 1.0;
                out[2] = -0.5;
            }
            (_, Derivative::Value) => {
                out[0] = 1.0;
                out[3] = -0.5;
                out[5] = -0.5;
            }
            (_, Derivative::First(k)) => out[1 + k] = 1.0,
            (1, Derivative::Second(..)) => out[2] = 3.0,
            (_, Derivative::Second(0, 0)) => out[3] = 3.0,
            (_, Derivative::Second(1, 1)) => out[5] = 3.0,
            (_, Derivative::Second(..)) => out[4] = 1.0,
        }
    }
}

/// Largest entry-wise difference of two stencil sets' Laplacian and gradient weights,
/// relative to the largest Laplacian weight.
fn worst_difference(a: &StencilSet, b: &StencilSet) -> f64 {
    let scale = a
        .stencils
        .iter()
        .flat_map(|s| s.lap.iter())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let mut worst = 0.0f64;
    for (sa, sb) in a.stencils.iter().zip(&b.stencils) {
        assert_eq!(sa.neighbors, sb.neighbors);
        assert_eq!(sa.status, sb.status);
        for (x, y) in sa.lap.iter().zip(&sb.lap) {
            worst = worst.max((x - y).abs() / scale);
        }
        for (x, y) in sa.grad.iter().zip(&sb.grad) {
            worst = worst.max((x - y).norm() * 0.1 / scale.sqrt());
        }
    }
    worst
}

#[test]
fn a_basis_written_outside_the_crate_reproduces_the_builtin_quadratic() {
    // A sheet: 3000 particles on the unit sphere at h = 0.15 (about 17 neighbours).
    let x = fibonacci_sphere(3000, 1.0, Vector3::zeros());
    let sheet = Particles::from_positions(&x, Codim::Sheet);
    let cloud = Cloud::new(&sheet, 0.15, SearchKind::CellGrid).expect("cloud");
    let builtin = CodimOperator::<1, Quadratic>::default()
        .build(&cloud)
        .expect("built-in");
    let legendre = CodimOperator::<1, LegendreQuadratic>::default()
        .build(&cloud)
        .expect("legendre");
    let d1 = worst_difference(&builtin, &legendre);
    // It is a real operator: ∇²x = −2/R n on the unit sphere, within the fit's error.
    let kappa = legendre.mean_curvature_vectors(&x);
    let worst_kappa = x
        .iter()
        .zip(&kappa)
        .map(|(p, k)| (k.dot(&p.normalize()) + 2.0).abs() / 2.0)
        .fold(0.0f64, f64::max);
    assert!(worst_kappa < 0.02, "curvature off by {worst_kappa}");
    // A filament: a helix of 400 particles.
    let helix: Vec<Vector3<f64>> = (0..400)
        .map(|k| {
            let t = k as f64 * 0.05;
            Vector3::new(t.cos(), t.sin(), 0.1 * t)
        })
        .collect();
    let curve = Particles::from_positions(&helix, Codim::Filament);
    let cloud = Cloud::new(&curve, 0.2, SearchKind::CellGrid).expect("cloud");
    let builtin = CodimOperator::<2, Quadratic>::default()
        .build(&cloud)
        .expect("built-in");
    let legendre = CodimOperator::<2, LegendreQuadratic>::default()
        .build(&cloud)
        .expect("legendre");
    let d2 = worst_difference(&builtin, &legendre);
    println!("largest relative difference: sheet {d1:.2e}, filament {d2:.2e}");
    assert!(d1 < 1e-12 && d2 < 1e-12, "sheet {d1:e}, filament {d2:e}");
}
