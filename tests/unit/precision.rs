//! The solver layer's precision knob: f32 storage of matrices and factors, the f32-factor
//! (`mixed`) and iterative-refinement (`refined`) paths against pure f64, and the refinement's
//! refusal where f32 cannot hold the matrix.

use super::solvers::rel_diff;
use codim::solver::{
    by_name, gallery, relative_residual, Bicgstab, Cg, CsrMatrix, DirectLu, Ilu0, LinearOperator,
    LinearSolverExt, Mic0, Params, Precision, Preconditioner, SolveError,
};
use proptest::prelude::*;

fn params(tol: f64, precision: Precision) -> Params {
    Params {
        tol,
        precision,
        ..Params::default()
    }
}

/// f32 unit round-off.
const U32: f64 = f32::EPSILON as f64 / 2.0;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Every iterative solver meets the same tolerance in every precision and agrees with the
    /// direct LU (the systems are diagonally dominant, so the error is a few × tol).
    #[test]
    fn every_precision_meets_tol_and_agrees_with_direct(
        (a, b) in codim::proptest::sparse_system(false),
        tol in prop::sample::select(vec![1e-6, 1e-10]),
    ) {
        let (xd, _) = DirectLu::default().solve(&a, &b).unwrap();
        for precision in [Precision::F64, Precision::Mixed, Precision::Refined] {
            for name in ["bicgstab-ilu0", "gmres-ilu0", "bicgstab-jacobi"] {
                let mut s = by_name(name, params(tol, precision)).unwrap();
                let (x, info) = s.solve(&a, &b).unwrap();
                let res = relative_residual(&a, &b, &x);
                prop_assert!(res <= tol, "{} {precision}: residual {res:e} > {tol:e}", info.solver);
                prop_assert!(rel_diff(&x, &xd) <= 100.0 * tol, "{} {precision}: {:e}", info.solver, rel_diff(&x, &xd));
            }
        }
    }

    /// The same for the SPD solvers.
    #[test]
    fn spd_precisions_agree((a, b) in codim::proptest::sparse_system(true)) {
        let (xd, _) = DirectLu::default().solve(&a, &b).unwrap();
        for precision in [Precision::Mixed, Precision::Refined] {
            for name in ["cg-mic0", "cg-ic0"] {
                let (x, _) = by_name(name, params(1e-10, precision)).unwrap().solve(&a, &b).unwrap();
                prop_assert!(relative_residual(&a, &b, &x) <= 1e-10, "{name} {precision}");
                prop_assert!(rel_diff(&x, &xd) <= 1e-8, "{name} {precision}");
            }
        }
    }

    /// An f32 matrix's product is the f64 one up to the values' rounding: `|Δy_i| ≤
    /// u Σ_j |a_ij x_j|` (f64 accumulation adds nothing at this scale).
    #[test]
    fn f32_spmv_is_f64_up_to_rounding((a, b) in codim::proptest::sparse_system(false)) {
        let lo: CsrMatrix<f32> = a.cast();
        let (mut y, mut z) = (vec![0.0; b.len()], vec![0.0; b.len()]);
        a.apply(&b, &mut y);
        lo.apply(&b, &mut z);
        for i in 0..b.len() {
            let (c, v) = a.row(i);
            let bound: f64 = c.iter().zip(v).map(|(&j, &x)| (x * b[j as usize]).abs()).sum();
            prop_assert!((y[i] - z[i]).abs() <= 1.01 * U32 * bound + 1e-300, "row {i}");
        }
        prop_assert_eq!(lo.cast::<f64>().indices, a.indices.clone());
    }
}

/// An f32 ILU(0) factor applies as the f64 one to about the f32 round-off times the
/// factor's growth (a well-conditioned convection–diffusion factor: below 1e-5), on both the
/// serial and the level-ordered path.
#[test]
fn f32_factors_apply_like_f64_ones() {
    for n in [8, 40] {
        // n = 40 has levels wide enough for the level-ordered parallel sweep.
        let a = gallery::convection_diffusion3d(n, 1.0);
        let r: Vec<f64> = (0..a.nrows())
            .map(|i| ((i * 31) % 17) as f64 - 8.0)
            .collect();
        let (mut z64, mut z32) = (vec![0.0; r.len()], vec![0.0; r.len()]);
        Ilu0::<f64>::new(&a).unwrap().apply(&r, &mut z64);
        Ilu0::<f32>::new(&a).unwrap().apply(&r, &mut z32);
        let d = rel_diff(&z32, &z64);
        assert!(d > 0.0 && d < 1e-5, "ILU(0) at {n}³: f32 differs by {d:e}");
        let p = gallery::poisson3d(n);
        Mic0::<f64>::new(&p).unwrap().apply(&r, &mut z64);
        Mic0::<f32>::new(&p).unwrap().apply(&r, &mut z32);
        let d = rel_diff(&z32, &z64);
        assert!(d > 0.0 && d < 1e-5, "MIC(0) at {n}³: f32 differs by {d:e}");
    }
}

/// A preconditioner fixed at compile time in f32 and the run-time `mixed` one are the same
/// solver: same iterations, same answer to the bit.
#[test]
fn typed_f32_factor_equals_mixed_precision() {
    let p = gallery::poisson3d(20);
    let b = vec![1.0; p.nrows()];
    let (x1, i1) = Cg::<Mic0<f32>>::with_params(params(1e-10, Precision::F64))
        .solve(&p, &b)
        .unwrap();
    let (x2, i2) = by_name("cg-mic0", params(1e-10, Precision::Mixed))
        .unwrap()
        .solve(&p, &b)
        .unwrap();
    assert_eq!(i1.iterations, i2.iterations);
    assert_eq!(x1, x2);
    assert_eq!(i2.solver, "cg-mic0+mixed");
}

/// A solver calls itself `+mixed` only where `mixed` stores something in f32: a
/// preconditioner fixed at compile time keeps its own storage (same answer as f64, bit for
/// bit), and Jacobi has no factor to round.
#[test]
fn mixed_names_only_what_it_changes() {
    let p = gallery::poisson3d(12);
    let b = vec![1.0; p.nrows()];
    let (x64, i64) = Bicgstab::<Ilu0>::with_params(params(1e-10, Precision::F64))
        .solve(&p, &b)
        .unwrap();
    let (xm, im) = Bicgstab::<Ilu0>::with_params(params(1e-10, Precision::Mixed))
        .solve(&p, &b)
        .unwrap();
    assert_eq!(im.solver, "bicgstab-ilu0");
    assert_eq!((x64, i64.iterations), (xm, im.iterations));
    let (_, jac) = by_name("bicgstab-jacobi", params(1e-10, Precision::Mixed))
        .unwrap()
        .solve(&p, &b)
        .unwrap();
    assert_eq!(jac.solver, "bicgstab-jacobi");
    let (_, r) = by_name("bicgstab-jacobi", params(1e-10, Precision::Refined))
        .unwrap()
        .solve(&p, &b)
        .unwrap();
    assert_eq!(r.solver, "bicgstab-jacobi+refined");
}

/// Refinement keeps to the iteration budget in all: a 24³ Poisson to 1e-12 takes three
/// inner solves of about 20, 20 and 6 iterations; with a budget of 30 the second may use only
/// what the first left, and the solve stops at no more than 30.
#[test]
fn refinement_keeps_to_the_iteration_budget() {
    let p = gallery::poisson3d(24);
    let b = vec![1.0; p.nrows()];
    let ps = Params {
        max_iter: 30,
        ..params(1e-12, Precision::Refined)
    };
    match by_name("cg-ic0", ps).unwrap().solve(&p, &b) {
        Err(
            SolveError::NotConverged { iterations, .. } | SolveError::Refinement { iterations, .. },
        ) => {
            assert!(
                iterations <= 30,
                "{iterations} iterations for a budget of 30"
            )
        }
        other => panic!("expected the budget to stop it, got {other:?}"),
    }
}

/// Refinement reaches tolerances far below f32's round-off (1e-12 on a 24³ Poisson, whose
/// κ ≈ 240 lets each step gain about 1e-5), and its history is the true residual, falling
/// by at least half each step.
#[test]
fn refinement_reaches_below_f32_round_off() {
    let p = gallery::poisson3d(24);
    let b: Vec<f64> = (0..p.nrows()).map(|i| (i % 7) as f64 - 3.0).collect();
    let mut s = Bicgstab::<Ilu0<f32>>::with_params(params(1e-12, Precision::Refined));
    let (x, info) = s.solve(&p, &b).unwrap();
    assert!(relative_residual(&p, &b, &x) <= 1e-12, "{info:?}");
    let h = &info.history;
    assert!(h.len() >= 3, "refinement took {} steps", h.len());
    assert!(h.windows(2).all(|w| w[1] <= 0.5 * w[0]), "{h:?}");
}

/// Where f32 cannot hold the matrix the refinement stops with a typed error instead of
/// returning a wrong answer, while f64 and the f32 factor solve it: a 1-D Neumann Laplacian
/// (rows summing to zero) shifted by 1e-7, which f32 rounds away inside (κ ≈ 4e7; the ends
/// keep a shift of 1.2e-7, so the f32 matrix's smallest mode is 40 times softer).
#[test]
fn refinement_refuses_a_matrix_f32_cannot_hold() {
    let n = 100;
    let mut t = Vec::new();
    for i in 0..n {
        let deg = if i == 0 || i == n - 1 { 1.0 } else { 2.0 };
        t.push((i, i, deg + 1e-7));
        if i > 0 {
            t.push((i, i - 1, -1.0));
        }
        if i + 1 < n {
            t.push((i, i + 1, -1.0));
        }
    }
    let a = CsrMatrix::from_triplets(n, n, &t).unwrap();
    let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.1).sin()).collect();
    let p = |precision| Params {
        max_iter: 5_000,
        ..params(1e-6, precision)
    };
    for precision in [Precision::F64, Precision::Mixed] {
        let (x, _) = by_name("cg-ic0", p(precision))
            .unwrap()
            .solve(&a, &b)
            .unwrap();
        assert!(relative_residual(&a, &b, &x) <= 1e-6, "{precision}");
    }
    match by_name("cg-ic0", p(Precision::Refined))
        .unwrap()
        .solve(&a, &b)
    {
        Err(SolveError::Refinement {
            steps, residual, ..
        }) => {
            assert!(steps >= 1 && residual > 1e-6, "{steps} {residual:e}");
        }
        other => panic!("expected a refinement error, got {other:?}"),
    }
    let e = by_name("cg-ic0", p(Precision::Refined))
        .unwrap()
        .solve(&a, &b)
        .unwrap_err()
        .to_string();
    assert!(e.contains("f64 or mixed"), "{e}");
}

#[test]
fn precision_names_parse_and_unknown_ones_are_refused() {
    for (s, p) in [
        ("f64", Precision::F64),
        ("mixed", Precision::Mixed),
        ("refined", Precision::Refined),
    ] {
        assert_eq!(s.parse::<Precision>().unwrap(), p);
        assert_eq!(p.to_string(), s);
    }
    let e = "half".parse::<Precision>().unwrap_err().to_string();
    assert!(e.contains("half") && e.contains("refined"), "{e}");
}
