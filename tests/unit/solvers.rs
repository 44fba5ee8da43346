//! The linear-solver layer: residuals checked independently, agreement between solvers,
//! typed errors, pattern reuse, thread independence.

use codim::solver::{
    by_name, gallery, relative_residual, Bicgstab, Cg, CsrMatrix, DirectCholesky, DirectLu, Gmres,
    Ilu0, LinearSolver, LinearSolverExt, Mic0, Params, PreconditionerKind, ReuseStats, SolveError,
    SolverSpec, WithFallback, SOLVER_NAMES,
};
use proptest::prelude::*;

/// The crate's exported strategy: a random sparse diagonally dominant system.
fn system(spd: bool) -> impl Strategy<Value = (CsrMatrix, Vec<f64>)> {
    codim::proptest::sparse_system(spd)
}

fn params(tol: f64) -> Params {
    Params {
        tol,
        ..Params::default()
    }
}

/// `‖a − b‖ / ‖b‖` (also used by the multigrid tests).
pub(super) fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    let n: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    d / n.max(1e-300)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn nonsymmetric_solvers_meet_tol_and_agree_with_direct((a, b) in system(false), tol in prop::sample::select(vec![1e-6, 1e-10])) {
        let (xd, _) = DirectLu::default().solve(&a, &b).unwrap();
        prop_assert!(relative_residual(&a, &b, &xd) < 1e-12);
        for name in ["bicgstab", "bicgstab-jacobi", "bicgstab-ilu0", "gmres", "gmres-jacobi", "gmres-ilu0"] {
            let mut s = by_name(name, params(tol)).unwrap();
            let (x, info) = s.solve(&a, &b).unwrap();
            let res = relative_residual(&a, &b, &x);
            prop_assert!(res <= tol, "{name}: residual {res:e} > {tol:e}");
            prop_assert!(info.iterations > 0 || res <= tol);
            // Diagonal dominance bounds the condition number, so the error is a few × tol.
            prop_assert!(rel_diff(&x, &xd) <= 100.0 * tol, "{name}: differs from direct by {:e}", rel_diff(&x, &xd));
        }
    }

    #[test]
    fn spd_solvers_agree_with_cholesky((a, b) in system(true)) {
        let (xc, _) = DirectCholesky::default().solve(&a, &b).unwrap();
        prop_assert!(relative_residual(&a, &b, &xc) < 1e-12);
        for name in ["cg", "cg-jacobi", "cg-ic0", "cg-mic0", "bicgstab-ilu0", "direct"] {
            let (x, _) = by_name(name, params(1e-10)).unwrap().solve(&a, &b).unwrap();
            prop_assert!(relative_residual(&a, &b, &x) <= 1e-10, "{name}");
            prop_assert!(rel_diff(&x, &xc) <= 1e-8, "{name}: {:e}", rel_diff(&x, &xc));
        }
    }

    #[test]
    fn zero_rhs_gives_zero((a, b) in system(false)) {
        let z = vec![0.0; b.len()];
        for name in ["bicgstab-ilu0", "gmres-ilu0", "cg-jacobi", "direct"] {
            let (x, info) = by_name(name, params(1e-9)).unwrap().solve(&a, &z).unwrap();
            prop_assert!(x.iter().all(|&v| v == 0.0), "{name}");
            prop_assert_eq!(info.iterations, 0);
        }
    }
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// A preconditioner fixed at compile time (`Bicgstab<Ilu0>`) and the same one chosen at
    /// run time give the same bits.
    #[test]
    fn typed_and_run_time_preconditioners_agree_bit_for_bit((a, b) in system(false), (s, c) in system(true)) {
        let (x1, i1) = Bicgstab::<Ilu0>::with_params(params(1e-10)).solve(&a, &b).unwrap();
        let (x2, i2) = Bicgstab::new(params(1e-10), PreconditionerKind::Ilu0).solve(&a, &b).unwrap();
        prop_assert_eq!(bits(&x1), bits(&x2));
        prop_assert_eq!(i1.solver, i2.solver);
        let (y1, _) = Gmres::<Ilu0>::with_params(params(1e-10)).solve(&a, &b).unwrap();
        let (y2, _) = Gmres::new(params(1e-10), PreconditionerKind::Ilu0).solve(&a, &b).unwrap();
        prop_assert_eq!(bits(&y1), bits(&y2));
        let (z1, _) = Cg::<Mic0>::with_params(params(1e-10)).solve(&s, &c).unwrap();
        let (z2, _) = Cg::new(params(1e-10), PreconditionerKind::Mic0).solve(&s, &c).unwrap();
        prop_assert_eq!(bits(&z1), bits(&z2));
    }

    /// A solver kept alive refactors in place while the pattern holds (counted), and answers
    /// exactly as a fresh one.
    #[test]
    fn a_kept_solver_reuses_the_pattern_and_answers_as_a_fresh_one((a, b) in system(false), scale in 0.5f64..2.0) {
        let mut a2 = a.clone();
        a2.values.iter_mut().enumerate().for_each(|(k, v)| *v *= if k % 3 == 0 { scale } else { 1.0 });
        for spec in ["bicgstab-ilu0", "gmres-ilu0", "direct"] {
            let spec: SolverSpec = spec.parse().unwrap();
            let mut kept = spec.build(params(1e-10));
            kept.solve(&a, &b).unwrap();
            let (x_kept, _) = kept.solve(&a2, &b).unwrap();
            let (x_fresh, _) = spec.build(params(1e-10)).solve(&a2, &b).unwrap();
            prop_assert_eq!(bits(&x_kept), bits(&x_fresh), "{}", spec);
            prop_assert_eq!(kept.reuse(), ReuseStats { setups: 2, reused: 1 }, "{}", spec);
            prop_assert_eq!(kept.fresh().reuse(), ReuseStats::default());
        }
    }

    /// The fallback is invisible while its primary converges, and answers when it cannot.
    #[test]
    fn with_fallback_answers_as_its_primary_or_marks_the_lu((a, b) in system(false)) {
        let spec = SolverSpec::BICGSTAB_ILU0;
        let mut f = WithFallback::new(spec.build(params(1e-10)));
        let (x1, i1) = f.solve(&a, &b).unwrap();
        let (x2, _) = spec.build(params(1e-10)).solve(&a, &b).unwrap();
        prop_assert_eq!(bits(&x1), bits(&x2));
        prop_assert!(!i1.fallback);
        // Below round-off the iteration seldom converges: then the LU answers, and says so.
        let mut g = WithFallback::new(spec.build(Params { tol: 1e-17, max_iter: 200, ..Params::default() }));
        let (x3, i3) = g.solve(&a, &b).unwrap();
        if i3.fallback {
            prop_assert!(i3.solver.ends_with("→ direct (fallback)"), "{}", i3.solver);
            prop_assert_eq!(g.fallbacks, 1);
        } else {
            prop_assert!(i3.residual <= 1e-17 && g.fallbacks == 0);
        }
        prop_assert!(relative_residual(&a, &b, &x3) < 1e-12);
    }
}

/// Every solver name parses into a [`SolverSpec`] whose name parses back to it.
#[test]
fn solver_names_round_trip() {
    for name in SOLVER_NAMES {
        let s: SolverSpec = name.parse().unwrap();
        let again: SolverSpec = s.to_string().parse().unwrap();
        assert_eq!(s, again, "{name}");
        assert_eq!(s.build(Params::default()).name(), s.to_string(), "{name}");
    }
    for bad in ["cg-ilu0", "bicgstab-mic0", "direct-qr", "qr"] {
        assert!(matches!(
            bad.parse::<SolverSpec>(),
            Err(SolveError::UnknownSolver { .. })
        ));
    }
}

fn singular() -> (CsrMatrix, Vec<f64>) {
    // Rows 1 and 2 equal; b inconsistent with them.
    let t = [
        (0, 0, 2.0),
        (0, 1, 1.0),
        (1, 1, 1.0),
        (1, 2, 1.0),
        (2, 1, 1.0),
        (2, 2, 1.0),
        (3, 3, 1.0),
    ];
    (
        CsrMatrix::from_triplets(4, 4, &t).unwrap(),
        vec![1.0, 1.0, 2.0, 1.0],
    )
}

#[test]
fn singular_systems_give_typed_errors_and_finite_x() {
    let (a, b) = singular();
    assert!(matches!(
        DirectLu::default().solve(&a, &b),
        Err(SolveError::Singular { .. })
    ));
    assert!(matches!(
        by_name("bicgstab-ilu0", params(1e-9))
            .unwrap()
            .solve(&a, &b),
        Err(SolveError::Singular { .. })
    ));
    for name in ["bicgstab", "gmres", "bicgstab-jacobi"] {
        let mut s = by_name(
            name,
            Params {
                max_iter: 500,
                stagnation_window: 50,
                ..params(1e-9)
            },
        )
        .unwrap();
        let mut x = vec![0.0; 4];
        let e = s.solve_with_guess(&a, &b, &mut x).unwrap_err();
        assert!(
            matches!(
                e,
                SolveError::NotConverged { .. }
                    | SolveError::Stagnation { .. }
                    | SolveError::Breakdown { .. }
            ),
            "{name}: {e:?}"
        );
        assert!(
            x.iter().all(|v| v.is_finite()),
            "{name} left a non-finite x"
        );
    }
    // A zero diagonal: ILU(0) and Jacobi refuse.
    let z = CsrMatrix::from_triplets(2, 2, &[(0, 1, 1.0), (1, 0, 1.0), (1, 1, 1.0)]).unwrap();
    assert!(matches!(
        by_name("gmres-jacobi", params(1e-9))
            .unwrap()
            .solve(&z, &[1.0, 1.0]),
        Err(SolveError::Singular { .. })
    ));
}

#[test]
fn spd_solvers_reject_nonsymmetric_and_indefinite() {
    let ns = gallery::convection_diffusion3d(5, 1.0);
    let b = vec![1.0; ns.nrows()];
    assert!(matches!(
        by_name("cg-ic0", params(1e-9)).unwrap().solve(&ns, &b),
        Err(SolveError::NotSpd { .. })
    ));
    assert!(matches!(
        DirectCholesky::default().solve(&ns, &b),
        Err(SolveError::NotSpd { .. })
    ));
    let indef = CsrMatrix::from_triplets(2, 2, &[(0, 0, 1.0), (1, 1, -1.0)]).unwrap();
    assert!(matches!(
        by_name("cg", params(1e-9))
            .unwrap()
            .solve(&indef, &[1.0, 1.0]),
        Err(SolveError::NotSpd { .. })
    ));
}

#[test]
fn dimension_mismatch_and_nan_are_typed() {
    let a = gallery::poisson3d(3);
    assert!(matches!(
        by_name("cg", params(1e-9)).unwrap().solve(&a, &[1.0; 5]),
        Err(SolveError::Dimension { .. })
    ));
    let nan = CsrMatrix::from_triplets(1, 1, &[(0, 0, f64::NAN)]);
    assert!(matches!(nan, Err(SolveError::NonFinite(_))));
    let b = vec![f64::NAN; a.nrows()];
    let mut x = vec![0.0; a.nrows()];
    assert!(matches!(
        by_name("bicgstab-ilu0", params(1e-9))
            .unwrap()
            .solve_with_guess(&a, &b, &mut x),
        Err(SolveError::NonFinite(_))
    ));
    assert!(x.iter().all(|v| v.is_finite()));
    assert!(matches!(
        by_name("qr-magic", params(1e-9)),
        Err(SolveError::UnknownSolver { .. })
    ));
}

#[test]
fn direct_solvers_reuse_the_symbolic_analysis_while_the_pattern_holds() {
    let a = gallery::poisson3d(6);
    let b = vec![1.0; a.nrows()];
    let mut lu = DirectLu::default();
    let mut ch = DirectCholesky::default();
    for scale in [1.0, 2.0, 5.0] {
        let mut s = a.clone();
        s.values.iter_mut().for_each(|v| *v *= scale);
        let (x, _) = lu.solve(&s, &b).unwrap();
        assert!(relative_residual(&s, &b, &x) < 1e-12);
        let (x, _) = ch.solve(&s, &b).unwrap();
        assert!(relative_residual(&s, &b, &x) < 1e-12);
    }
    assert_eq!(lu.symbolic_count, 1);
    assert_eq!(ch.symbolic_count, 1);
    let other = gallery::poisson3d(5);
    lu.setup(&other).unwrap();
    assert_eq!(lu.symbolic_count, 2);
}

#[test]
fn poisson_and_convection_diffusion_solve_to_tolerance() {
    let p = gallery::poisson3d(16);
    let b = vec![1.0; p.nrows()];
    for name in [
        "cg-mic0",
        "cg-ic0",
        "bicgstab-ilu0",
        "gmres-ilu0",
        "direct-cholesky",
    ] {
        let (x, info) = by_name(name, params(1e-9)).unwrap().solve(&p, &b).unwrap();
        assert!(relative_residual(&p, &b, &x) <= 1e-9, "{name}: {info:?}");
    }
    let c = gallery::convection_diffusion3d(16, 1.5);
    for name in ["bicgstab-ilu0", "gmres-ilu0", "direct"] {
        let (x, _) = by_name(name, params(1e-9)).unwrap().solve(&c, &b).unwrap();
        assert!(relative_residual(&c, &b, &x) <= 1e-9, "{name}");
    }
    // ILU(0) and MIC(0) must actually precondition (MIC's edge over IC grows with the grid:
    // equal at 16³, 27 against 38 iterations at 32³).
    let p = gallery::poisson3d(32);
    let b = vec![1.0; p.nrows()];
    let it = |n: &str| {
        by_name(n, params(1e-9))
            .unwrap()
            .solve(&p, &b)
            .unwrap()
            .1
            .iterations
    };
    assert!(it("cg-ic0") < it("cg"), "IC(0) should cut CG iterations");
    assert!(
        it("cg-mic0") < it("cg-ic0"),
        "MIC(0) should cut IC(0) iterations"
    );
    assert!(it("bicgstab-ilu0") < it("bicgstab"));
}

#[test]
fn results_are_identical_for_one_and_two_threads() {
    let a = gallery::convection_diffusion3d(24, 1.0);
    let b: Vec<f64> = (0..a.nrows())
        .map(|i| ((i * 7919) % 113) as f64 / 113.0 - 0.5)
        .collect();
    for name in ["bicgstab-ilu0", "gmres-ilu0", "cg-mic0"] {
        let a = if name.starts_with("cg") {
            gallery::poisson3d(24)
        } else {
            a.clone()
        };
        let run = |t: usize| {
            super::threads::on_threads(t, || {
                by_name(name, params(1e-10)).unwrap().solve(&a, &b).unwrap()
            })
        };
        let (x1, i1) = run(1);
        let (x2, i2) = run(2);
        assert_eq!(i1.iterations, i2.iterations, "{name}");
        assert!(
            x1.iter().zip(&x2).all(|(p, q)| p.to_bits() == q.to_bits()),
            "{name}: results differ between 1 and 2 threads"
        );
    }
}

/// A block operator `[[A, C], [0, B]]` applied without assembly: the free Krylov functions
/// solve it and agree with the assembled matrix solved directly.
struct Block<'a> {
    a: &'a CsrMatrix,
    b: &'a CsrMatrix,
    c: &'a CsrMatrix,
}

impl codim::solver::LinearOperator for Block<'_> {
    fn dim(&self) -> usize {
        self.a.nrows() + self.b.nrows()
    }
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        let n = self.a.nrows();
        let (x1, x2) = x.split_at(n);
        let (y1, y2) = y.split_at_mut(n);
        self.a.apply(x1, y1);
        let mut t = vec![0.0; n];
        self.c.apply(x2, &mut t);
        for (u, v) in y1.iter_mut().zip(t) {
            *u += v;
        }
        self.b.apply(x2, y2);
    }
}

#[test]
fn block_operator_without_assembly_matches_assembled_direct_solve() {
    use codim::solver::{bicgstab, gmres, Identity, LinearOperator};
    let a = gallery::convection_diffusion3d(6, 0.5);
    let b = gallery::poisson3d(6);
    let n = a.nrows();
    let c = CsrMatrix::from_triplets(n, n, &[(0, 5, 0.3), (7, 2, -0.2), (100, 150, 0.5)]).unwrap();
    let op = Block {
        a: &a,
        b: &b,
        c: &c,
    };
    // Assemble the same block matrix for the reference solve.
    let mut t = Vec::new();
    for (m, (ro, co)) in [(&a, (0, 0)), (&b, (n, n)), (&c, (0, n))] {
        for i in 0..m.nrows() {
            let (cols, vals) = m.row(i);
            for (&j, &v) in cols.iter().zip(vals) {
                t.push((i + ro, j as usize + co, v));
            }
        }
    }
    let full = CsrMatrix::from_triplets(2 * n, 2 * n, &t).unwrap();
    let rhs: Vec<f64> = (0..2 * n).map(|i| (i % 7) as f64 - 3.0).collect();
    let (xd, _) = DirectLu::default().solve(&full, &rhs).unwrap();
    let p = params(1e-11);
    for which in ["gmres", "bicgstab"] {
        let mut x = vec![0.0; 2 * n];
        let info = if which == "gmres" {
            gmres(&op, &Identity, &rhs, &mut x, &p, which).unwrap()
        } else {
            bicgstab(&op, &Identity, &rhs, &mut x, &p, which).unwrap()
        };
        assert!(info.residual <= 1e-11);
        assert!(relative_residual(&op, &rhs, &x) <= 1e-11);
        assert!(rel_diff(&x, &xd) < 1e-8, "{which}");
        assert_eq!(op.dim(), 2 * n);
    }
}

/// `z = M⁻¹ r` of a preconditioner.
fn precondition(m: &dyn codim::solver::Preconditioner, r: &[f64]) -> Vec<f64> {
    let mut z = vec![0.0; r.len()];
    m.apply(r, &mut z);
    z
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// A system stored as `[I₃ ⊗ K, B; C, R]` is its assembled matrix: the same product to
    /// the bit, the same ILU(0) to rounding, the same answer as the direct LU, and it splits
    /// back from the assembled matrix.
    #[test]
    fn a_replicated_system_is_its_assembled_matrix((sys, b) in codim::proptest::replicated_system()) {
        use codim::solver::{LinearOperator, ReplicatedIlu0, ReplicatedSystem};
        let a = sys.to_csr().unwrap();
        prop_assert_eq!(a.nnz(), sys.assembled_nnz());
        let (mut y, mut ya) = (vec![0.0; b.len()], vec![0.0; b.len()]);
        sys.apply(&b, &mut y);
        a.apply(&b, &mut ya);
        prop_assert_eq!(bits(&y), bits(&ya));
        let back = ReplicatedSystem::from_csr(&a, sys.particles()).unwrap();
        prop_assert_eq!(back.to_csr().unwrap(), a.clone());
        let z = precondition(&ReplicatedIlu0::<f64>::new(&sys).unwrap(), &b);
        let za = precondition(&Ilu0::<f64>::new(&a).unwrap(), &b);
        prop_assert!(rel_diff(&z, &za) < 1e-12, "ILU(0) differs: {}", rel_diff(&z, &za));
        let (xd, _) = DirectLu::default().solve(&a, &b).unwrap();
        for mut s in [by_name("bicgstab-ilu0", params(1e-11)).unwrap(), by_name("gmres-ilu0", params(1e-11)).unwrap()] {
            let mut x = vec![0.0; b.len()];
            let info = s.solve_replicated(&sys, &b, &mut x).expect("ILU(0) has a replicated form").unwrap();
            prop_assert!(info.residual <= 1e-11 && relative_residual(&a, &b, &x) <= 1e-11);
            prop_assert!(rel_diff(&x, &xd) < 1e-8);
        }
    }
}

#[test]
fn solvers_without_a_replicated_form_say_so_and_a_mixed_block_is_refused() {
    use codim::solver::ReplicatedSystem;
    let (sys, b) = codim::proptest::replicated_system_of(20, 10, 3, false, 7);
    for name in ["bicgstab-jacobi", "gmres", "direct", "cg-ic0"] {
        let mut x = vec![0.0; b.len()];
        assert!(
            by_name(name, params(1e-9))
                .unwrap()
                .solve_replicated(&sys, &b, &mut x)
                .is_none(),
            "{name}"
        );
    }
    let refined = Params {
        precision: codim::solver::Precision::Refined,
        ..params(1e-9)
    };
    let mut x = vec![0.0; b.len()];
    assert!(by_name("bicgstab-ilu0", refined)
        .unwrap()
        .solve_replicated(&sys, &b, &mut x)
        .is_none());
    // Component 1 of particle 3 coupled to component 0 of particle 4: not I₃ ⊗ K.
    let a = sys.to_csr().unwrap();
    let mut t = Vec::new();
    for i in 0..a.nrows() {
        let (c, v) = a.row(i);
        t.extend(c.iter().zip(v).map(|(&j, &v)| (i, j as usize, v)));
    }
    t.push((10, 12, 0.25));
    let mixed = CsrMatrix::from_triplets(a.nrows(), a.ncols(), &t).unwrap();
    assert!(matches!(
        ReplicatedSystem::from_csr(&mixed, 20),
        Err(SolveError::NotReplicated { row: 10 })
    ));
}

/// At the size where the sweeps over `K` run level-scheduled on all threads (a random `K` of
/// 6,000 particles, its levels wide): the same factor as the assembled matrix's,
/// and the same bits with one thread and two.
#[test]
fn the_replicated_ilu0_sweeps_on_all_threads_as_on_one() {
    use codim::solver::ReplicatedIlu0;
    let (sys, b) = codim::proptest::replicated_system_of(6000, 900, 6, true, 11);
    let a = sys.to_csr().unwrap();
    let run = |t: usize| {
        super::threads::on_threads(t, || {
            let z = precondition(&ReplicatedIlu0::<f64>::new(&sys).unwrap(), &b);
            let za = precondition(&Ilu0::<f64>::new(&a).unwrap(), &b);
            let mut x = vec![0.0; b.len()];
            let mut s = by_name("bicgstab-ilu0", params(1e-10)).unwrap();
            let info = s.solve_replicated(&sys, &b, &mut x).unwrap().unwrap();
            (z, za, x, info.iterations)
        })
    };
    let (z1, za1, x1, it1) = run(1);
    let (z2, za2, x2, it2) = run(2);
    assert!(rel_diff(&z1, &za1) < 1e-12 && rel_diff(&z2, &za2) < 1e-12);
    assert_eq!(
        bits(&z1),
        bits(&z2),
        "the factor's sweeps depend on the thread count"
    );
    assert_eq!((bits(&x1), it1), (bits(&x2), it2));
    let assembled = by_name("bicgstab-ilu0", params(1e-10))
        .unwrap()
        .solve(&a, &b)
        .unwrap()
        .1;
    assert_eq!(
        assembled.iterations, it1,
        "the same factor takes the same iterations"
    );
}

/// Where BiCGSTAB-ILU(0) on a replicated system fails, the direct LU answers it assembled,
/// and the answer says so.
#[test]
fn a_failed_replicated_solve_falls_back_to_the_direct_lu() {
    let (sys, b) = codim::proptest::replicated_system_of(30, 12, 4, false, 3);
    let a = sys.to_csr().unwrap();
    let (xd, _) = DirectLu::default().solve(&a, &b).unwrap();
    let starved = Params {
        max_iter: 1,
        ..params(1e-14)
    };
    let mut s = WithFallback::new(by_name("bicgstab-ilu0", starved).unwrap());
    let mut x = vec![0.0; b.len()];
    let info = s.solve_replicated(&sys, &b, &mut x).unwrap().unwrap();
    assert!(
        info.fallback && info.solver.ends_with("→ direct (fallback)"),
        "{info:?}"
    );
    assert!(info.fallback_reason.is_some() && s.fallbacks == 1);
    assert!(rel_diff(&x, &xd) < 1e-12 && info.residual < 1e-12);
}

/// A zero pivot in `K` (a particle row with nothing on its diagonal) is a typed error from
/// the replicated ILU(0), as from the assembled one, and the guess is left as it was.
#[test]
fn a_zero_pivot_in_the_particle_block_is_a_typed_error() {
    use codim::solver::ReplicatedSystem;
    let k = CsrMatrix::from_triplets(2, 2, &[(0, 0, 2.0), (0, 1, 1.0), (1, 1, 0.0)]).unwrap();
    let b = CsrMatrix::from_triplets(6, 1, &[(0, 0, 0.5)]).unwrap();
    let rest = CsrMatrix::from_triplets(1, 7, &[(0, 0, 0.5), (0, 6, 3.0)]).unwrap();
    let sys = ReplicatedSystem::new(k, b, rest).unwrap();
    let rhs = vec![1.0; 7];
    let mut x = vec![0.25; 7];
    let mut s = WithFallback::new(by_name("bicgstab-ilu0", params(1e-9)).unwrap());
    let r = s.solve_replicated(&sys, &rhs, &mut x).unwrap();
    assert!(matches!(r, Err(SolveError::Singular { .. })), "{r:?}");
    assert!(matches!(
        Ilu0::<f64>::new(&sys.to_csr().unwrap()),
        Err(SolveError::Singular { .. })
    ));
    assert!(x.iter().all(|&v| v == 0.25));
}

proptest! {
    /// `CsrMatrix::from_triplets` (rows bucketed, then sorted and summed in parallel) holds
    /// each entry as the sum of its triplets in the order given, whatever order the rows come
    /// in, and stores only the entries given.
    #[test]
    fn triplets_assemble_to_their_dense_sum(
        trip in prop::collection::vec((0usize..40, 0usize..30, -1.0f64..1.0), 0..600),
    ) {
        let a = CsrMatrix::from_triplets(40, 30, &trip).expect("in range");
        let mut dense = vec![vec![None::<f64>; 30]; 40];
        for &(i, j, v) in &trip {
            dense[i][j] = Some(dense[i][j].map_or(v, |s| s + v));
        }
        let mut stored = 0;
        for (i, row) in dense.iter().enumerate() {
            let (cols, vals) = a.row(i);
            let want: Vec<(u32, f64)> = row
                .iter()
                .enumerate()
                .filter_map(|(j, v)| v.map(|v| (j as u32, v)))
                .collect();
            let got: Vec<(u32, f64)> = cols.iter().copied().zip(vals.iter().copied()).collect();
            prop_assert_eq!(&got, &want, "row {}", i);
            stored += got.len();
        }
        prop_assert_eq!(a.nnz(), stored);
    }
}
