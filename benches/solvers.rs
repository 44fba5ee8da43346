//! Linear solvers on the 3-D 7-point Poisson matrix (64³, 96³) and a non-symmetric
//! convection–diffusion matrix (64³), tol 1e-9, rhs = ones (criterion).
//!
//! `cargo bench --bench solvers`. Setup (preconditioner/factorisation) is included in each
//! measured solve. `cg-mg` is told the Poisson matrices' grid (the full box); the projection's
//! own systems, with air and solids, are in `examples/multigrid_study.rs`.

use codim::solver::{
    by_name, gallery, CsrMatrix, GridCells, LinearOperator, LinearSolverExt, Params,
};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::sync::Arc;

fn solve(a: &CsrMatrix, b: &[f64], name: &str) -> usize {
    let params = Params {
        tol: 1e-9,
        history: false,
        ..Params::default()
    };
    let mut solver = by_name(name, params).expect("known");
    // The gallery's Poisson matrices are full n³ boxes (built only for a solver that uses
    // them, so the others' timings carry no layout).
    let n = (a.nrows() as f64).cbrt().round() as usize;
    if solver.uses_grid() && n * n * n == a.nrows() {
        solver.set_grid(Some(Arc::new(GridCells::full_box([n; 3]).expect("a box"))));
    }
    let (_, info) = solver.solve(a, b).expect("converges");
    info.iterations
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("solvers");
    g.sample_size(10);
    let cases: Vec<(&str, CsrMatrix, Vec<&str>)> = vec![
        (
            "poisson64",
            gallery::poisson3d(64),
            vec![
                "cg-mic0",
                "cg-mg",
                "cg-ic0",
                "cg-jacobi",
                "bicgstab-ilu0",
                "gmres-ilu0",
            ],
        ),
        (
            "poisson96",
            gallery::poisson3d(96),
            vec!["cg-mic0", "cg-mg", "cg-ic0", "bicgstab-ilu0"],
        ),
        (
            "convdiff64",
            gallery::convection_diffusion3d(64, 1.0),
            vec!["bicgstab-ilu0", "gmres-ilu0", "bicgstab-jacobi"],
        ),
    ];
    for (label, a, solvers) in &cases {
        let b = vec![1.0; a.nrows()];
        g.throughput(Throughput::Elements(a.nrows() as u64));
        let mut y = vec![0.0; a.nrows()];
        g.bench_function(BenchmarkId::new("spmv", label), |bch| {
            bch.iter(|| a.apply(&b, &mut y))
        });
        for s in solvers {
            g.bench_function(BenchmarkId::new(*s, label), |bch| {
                bch.iter(|| solve(a, &b, s))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
