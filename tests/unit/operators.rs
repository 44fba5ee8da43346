//! Exactness of the MLS fit and operators on quadratics (paper §3.2 and App. B).

use codim::mls::fit::{fit_rows, row_dot, DerivativeRows, FitInput, FitParams, FitWorkspace};
use codim::mls::frame::Frame;
use codim::mls::stencil::{
    compute_stencil, MetricTerms, Neighborhood, Stencil, StencilParams, StencilWorkspace,
};
use codim::mls::Monomials;
use codim::mls::{PaperWeight, Weight, Wendland};
use nalgebra::{Matrix3, Rotation3, Vector3};
use proptest::prelude::*;

/// Sample points `(ξ1, ξ2)` in a disc of radius `h`, deterministically jittered.
fn disc_samples(h: f64, n_ring: usize, seed: u64) -> Vec<[f64; 2]> {
    let mut s = seed.wrapping_add(1);
    let mut rnd = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut v = vec![[0.0, 0.0]];
    for ring in 1..=n_ring {
        let r = h * ring as f64 / (n_ring as f64 + 0.5);
        let m = 6 * ring;
        for k in 0..m {
            let t = 2.0 * std::f64::consts::PI * (k as f64 + 0.3 * rnd()) / m as f64;
            let rr = r * (1.0 + 0.1 * (rnd() - 0.5));
            v.push([rr * t.cos(), rr * t.sin()]);
        }
    }
    v
}

fn quad2(c: &[f64; 6], a: f64, b: f64) -> f64 {
    c[0] + c[1] * a + c[2] * b + c[3] * a * a + c[4] * a * b + c[5] * b * b
}

/// Weights by tangent distance (the height may carry any offset).
fn weights<W: Weight>(w: W, coords: &[[f64; 3]], h: f64) -> Vec<f64> {
    let n = coords.len();
    coords
        .iter()
        .enumerate()
        .map(|(i, c)| w.weight((c[0] * c[0] + c[1] * c[1]).sqrt(), h, n, i == 0))
        .collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1.0)
}

proptest! {
    /// The codim-1 fit recovers the coefficients of a random quadratic exactly.
    #[test]
    fn codim1_fit_recovers_quadratic_coefficients(
        hc in prop::array::uniform6(-2.0f64..2.0),
        sc in prop::array::uniform6(-3.0f64..3.0),
        seed in 0u64..1000,
        degree in 2usize..=4,
    ) {
        let h = 0.1;
        let xy = disc_samples(h, 4, seed);
        let coords: Vec<[f64; 3]> = xy.iter().map(|p| [p[0], p[1], quad2(&hc, p[0], p[1])]).collect();
        let w = weights(PaperWeight, &coords, h);
        let mut rows = DerivativeRows::default();
        let input = FitInput { dim: 2, coords: &coords, w: &w, h, basis: &Monomials(degree) };
        let got = fit_rows(&input, &FitParams::default(), &mut FitWorkspace::default(), &mut rows);
        prop_assert_eq!(got, Some(degree));
        let s: Vec<f64> = xy.iter().map(|p| quad2(&sc, p[0], p[1])).collect();
        let height: Vec<f64> = coords.iter().map(|c| c[2]).collect();
        for (f, c) in [(&s, &sc), (&height, &hc)] {
            prop_assert!(rel(row_dot(&rows.value, f), c[0]) < 1e-9);
            prop_assert!(rel(row_dot(&rows.d1[0], f), c[1]) < 1e-9);
            prop_assert!(rel(row_dot(&rows.d1[1], f), c[2]) < 1e-9);
            prop_assert!(rel(row_dot(&rows.d2[0], f), 2.0 * c[3]) < 1e-9);
            prop_assert!(rel(row_dot(&rows.d2[1], f), c[4]) < 1e-9);
            prop_assert!(rel(row_dot(&rows.d2[2], f), 2.0 * c[5]) < 1e-9);
        }
    }

    /// Where the metric terms vanish (∇h = 0 at the centre), gradient and Laplace–Beltrami of
    /// a quadratic field are exact for both metric treatments, in any world orientation.
    #[test]
    fn codim1_gradient_and_laplacian_exact_where_metric_vanishes(
        hc in prop::array::uniform3(-3.0f64..3.0),
        sc in prop::array::uniform6(-3.0f64..3.0),
        axis in prop::array::uniform3(-1.0f64..1.0),
        angle in 0.0f64..3.0,
        seed in 0u64..1000,
    ) {
        let h = 0.1;
        let hq = [0.0, 0.0, 0.0, hc[0], hc[1], hc[2]];
        let rot = Rotation3::new(Vector3::from(axis).normalize() * angle);
        let axes: Matrix3<f64> = *rot.matrix();
        let frame = Frame { axes, eigenvalues: Vector3::zeros() };
        let origin = Vector3::new(0.3, -0.2, 0.5);
        let xy = disc_samples(h, 4, seed);
        let x: Vec<Vector3<f64>> = xy.iter()
            .map(|p| origin + axes * Vector3::new(p[0], p[1], quad2(&hq, p[0], p[1])))
            .collect();
        let s: Vec<f64> = xy.iter().map(|p| quad2(&sc, p[0], p[1])).collect();
        let nb: Vec<usize> = (0..x.len()).collect();
        let w: Vec<f64> = x.iter().enumerate().map(|(i, p)| Wendland.weight((p - origin).norm(), h * 1.01, x.len(), i == 0)).collect();
        for metric in [MetricTerms::Dropped, MetricTerms::Full] {
            let params = StencilParams { codim: 1, h: h * 1.01, basis: &Monomials(2), metric, refine: 0, fit: FitParams::default() };
            let mut st = Stencil::default();
            compute_stencil(&params, &Neighborhood { x: &x, center: 0, neighbors: &nb, w: &w, frame }, &mut StencilWorkspace::default(), &mut st);
            let lap = st.laplacian(&s);
            prop_assert!(rel(lap, 2.0 * sc[3] + 2.0 * sc[5]) < 1e-8, "lap {} vs {}", lap, 2.0 * sc[3] + 2.0 * sc[5]);
            let g = st.gradient(&s);
            let expect = axes * Vector3::new(sc[1], sc[2], 0.0);
            prop_assert!((g - expect).norm() < 1e-8 * expect.norm().max(1.0));
        }
    }

    /// With the full metric terms the Laplace–Beltrami is exact at the centre even for tilted
    /// quadratic surfaces (∇h ≠ 0), checked against an independent finite-difference
    /// evaluation of `g^{-1/2} ∂_k (√g g^kl ∂_l s)` on the Monge patch.
    #[test]
    fn codim1_full_metric_matches_divergence_form(
        hc in prop::array::uniform6(-1.5f64..1.5),
        sc in prop::array::uniform6(-3.0f64..3.0),
        seed in 0u64..1000,
    ) {
        let h = 0.1;
        let xy = disc_samples(h, 4, seed);
        let x: Vec<Vector3<f64>> = xy.iter().map(|p| Vector3::new(p[0], p[1], quad2(&hc, p[0], p[1]) - hc[0])).collect();
        let s: Vec<f64> = xy.iter().map(|p| quad2(&sc, p[0], p[1])).collect();
        let nb: Vec<usize> = (0..x.len()).collect();
        let w: Vec<f64> = x.iter().enumerate().map(|(i, p)| PaperWeight.weight(p.norm(), h * 1.5, x.len(), i == 0)).collect();
        let params = StencilParams { codim: 1, h: h * 1.5, basis: &Monomials(2), metric: MetricTerms::Full, refine: 0, fit: FitParams::default() };
        let mut st = Stencil::default();
        compute_stencil(&params, &Neighborhood { x: &x, center: 0, neighbors: &nb, w: &w, frame: Frame::identity() }, &mut StencilWorkspace::default(), &mut st);
        let exact = lb_divergence_form(&hc, &sc);
        prop_assert!(rel(st.laplacian(&s), exact) < 1e-5, "{} vs {}", st.laplacian(&s), exact);
    }

    /// Codim 2: on random quadratic space curves with quadratic fields, the fit is exact and
    /// `∇²s = s''` where the metric terms vanish.
    #[test]
    fn codim2_exact_on_quadratic_curves(
        y2 in -3.0f64..3.0, z2 in -3.0f64..3.0,
        sc in prop::array::uniform3(-3.0f64..3.0),
        seed in 0u64..100,
        degree in 2usize..=4,
    ) {
        let h = 0.1;
        let mut t: Vec<f64> = vec![0.0];
        for k in 1..=8 {
            let j = ((seed * 7 + k) % 10) as f64 * 0.003;
            t.push(h * (k as f64 / 9.0) + j * 0.1 * h);
            t.push(-h * (k as f64 / 9.0) + j * 0.1 * h);
        }
        let x: Vec<Vector3<f64>> = t.iter().map(|&u| Vector3::new(u, y2 * u * u, z2 * u * u)).collect();
        let s: Vec<f64> = t.iter().map(|&u| sc[0] + sc[1] * u + sc[2] * u * u).collect();
        let nb: Vec<usize> = (0..x.len()).collect();
        let w: Vec<f64> = x.iter().enumerate().map(|(i, p)| PaperWeight.weight(p.norm(), 2.0 * h, x.len(), i == 0)).collect();
        for metric in [MetricTerms::Dropped, MetricTerms::Full] {
            let params = StencilParams { codim: 2, h: 2.0 * h, basis: &Monomials(degree), metric, refine: 0, fit: FitParams::default() };
            let mut st = Stencil::default();
            compute_stencil(&params, &Neighborhood { x: &x, center: 0, neighbors: &nb, w: &w, frame: Frame::identity() }, &mut StencilWorkspace::default(), &mut st);
            prop_assert_eq!(st.status.degree(), degree);
            prop_assert!(rel(st.laplacian(&s), 2.0 * sc[2]) < 1e-8);
            prop_assert!((st.gradient(&s) - Vector3::new(sc[1], 0.0, 0.0)).norm() < 1e-8);
            // Curvature vector of the curve at t = 0: (0, 2 y2, 2 z2).
            let k = st.mean_curvature_vector(&x, 0);
            prop_assert!((k - Vector3::new(0.0, 2.0 * y2, 2.0 * z2)).norm() < 1e-7 * (1.0 + y2.abs() + z2.abs()));
        }
    }
}

/// Laplace–Beltrami at the origin of the Monge patch `z = h(u)` for quadratic `h` and `s`, by
/// central finite differences of the flux `F_k = √g g^kl ∂_l s` (independent of the operator).
fn lb_divergence_form(hc: &[f64; 6], sc: &[f64; 6]) -> f64 {
    let grad = |c: &[f64; 6], a: f64, b: f64| {
        [
            c[1] + 2.0 * c[3] * a + c[4] * b,
            c[2] + c[4] * a + 2.0 * c[5] * b,
        ]
    };
    let flux = |a: f64, b: f64| {
        let hg = grad(hc, a, b);
        let sg = grad(sc, a, b);
        let g = [
            [1.0 + hg[0] * hg[0], hg[0] * hg[1]],
            [hg[0] * hg[1], 1.0 + hg[1] * hg[1]],
        ];
        let det = g[0][0] * g[1][1] - g[0][1] * g[1][0];
        let gi = [
            [g[1][1] / det, -g[0][1] / det],
            [-g[1][0] / det, g[0][0] / det],
        ];
        let sq = det.sqrt();
        (
            [
                sq * (gi[0][0] * sg[0] + gi[0][1] * sg[1]),
                sq * (gi[1][0] * sg[0] + gi[1][1] * sg[1]),
            ],
            sq,
        )
    };
    let e = 1e-5;
    let d0 = (flux(e, 0.0).0[0] - flux(-e, 0.0).0[0]) / (2.0 * e);
    let d1 = (flux(0.0, e).0[1] - flux(0.0, -e).0[1]) / (2.0 * e);
    (d0 + d1) / flux(0.0, 0.0).1
}
