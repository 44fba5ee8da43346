//! Multigrid-preconditioned CG (`cg-mg`): it agrees with a direct solve on random cut-cell
//! Poisson problems with air and solids, its V-cycle is a symmetric positive definite
//! operator, its iteration count does not grow with the grid, it projects a velocity field as
//! `cg-mic0` does, and it refuses what it cannot precondition with a typed error.

use super::solvers::rel_diff;
use codim::grid::projection::{divergence, grid_cells, project, CellLabel, Domain};
use codim::grid::MacGrid;
use codim::solver::{
    by_name, gallery, CsrMatrix, DirectCholesky, GridCell, GridCells, LinearSolver,
    LinearSolverExt, MgPcg, Multigrid, MultigridOptions, Params, Preconditioner, SolveError,
};
use nalgebra::Vector3;
use proptest::prelude::*;
use std::sync::Arc;

fn params(tol: f64) -> Params {
    Params {
        tol,
        ..Params::default()
    }
}

/// A small xorshift generator (tests need no dependency for it).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The projection's matrix on `kind` (a `dims` grid, Neumann beyond it) with face fractions
/// from `theta(c, axis)` in (0, 1], built independently of the library's assembly:
/// `Σ_f θ_f (p_c − p_n)` over open faces, air neighbours on the diagonal only, and `shift`
/// added to every diagonal.
fn poisson_on(
    dims: [usize; 3],
    kind: &[GridCell],
    theta: impl Fn(usize, usize) -> f64,
    shift: f64,
) -> CsrMatrix {
    let strides = [1, dims[0], dims[0] * dims[1]];
    let mut row = vec![usize::MAX; kind.len()];
    let mut n = 0;
    for (c, k) in kind.iter().enumerate() {
        if *k == GridCell::Unknown {
            row[c] = n;
            n += 1;
        }
    }
    let mut trip = Vec::new();
    for (c, k) in kind.iter().enumerate() {
        if *k != GridCell::Unknown {
            continue;
        }
        let idx = [c % dims[0], (c / dims[0]) % dims[1], c / strides[2]];
        let mut diag = 0.0;
        for a in 0..3 {
            for up in [false, true] {
                let inside = if up { idx[a] + 1 < dims[a] } else { idx[a] > 0 };
                if !inside {
                    continue;
                }
                let nb = if up { c + strides[a] } else { c - strides[a] };
                let t = theta(c.min(nb), a);
                match kind[nb] {
                    GridCell::Unknown => {
                        diag += t;
                        trip.push((row[c], row[nb], -t));
                    }
                    GridCell::Dirichlet => diag += t,
                    GridCell::Neumann => {}
                }
            }
        }
        trip.push((row[c], row[c], diag + shift));
    }
    CsrMatrix::from_triplets(n, n, &trip).expect("a valid matrix")
}

/// A random grid of up to 9 cells per axis: unknowns, air and solid cells in proportions
/// drawn per case, face fractions in (0.05, 1].
fn random_problem() -> impl Strategy<Value = (GridCells, CsrMatrix, Vec<f64>)> {
    (
        1usize..10,
        1usize..10,
        1usize..10,
        0.3f64..0.95,
        0.0f64..0.5,
        any::<u64>(),
    )
        .prop_map(|(nx, ny, nz, fill, air, seed)| {
            let dims = [nx, ny, nz];
            let mut rng = Rng(seed | 1);
            let mut kind: Vec<GridCell> = (0..nx * ny * nz)
                .map(|_| {
                    let u = rng.next();
                    if u < fill {
                        GridCell::Unknown
                    } else if rng.next() < air {
                        GridCell::Dirichlet
                    } else {
                        GridCell::Neumann
                    }
                })
                .collect();
            kind[0] = GridCell::Unknown;
            let thetas: Vec<f64> = (0..3 * kind.len())
                .map(|_| 0.05 + 0.95 * rng.next())
                .collect();
            // Every unknown also sees a little air, so that a pocket closed by solids is still
            // well posed (a closed pocket's constant mode is not the multigrid's to solve).
            let a = poisson_on(dims, &kind, |c, ax| thetas[3 * c + ax], 0.05);
            let b: Vec<f64> = (0..a.nrows()).map(|_| rng.next() - 0.5).collect();
            let cells = GridCells::new(dims, kind, GridCell::Neumann).expect("a valid layout");
            (cells, a, b)
        })
}

fn mg_solve(cells: &GridCells, a: &CsrMatrix, b: &[f64], tol: f64) -> (Vec<f64>, usize) {
    let mut s = MgPcg::new(params(tol), MultigridOptions::default());
    s.set_grid(Some(Arc::new(cells.clone())));
    let (x, info) = s
        .solve(a, b)
        .expect("cg-mg converges on an SPD grid problem");
    assert!(info.residual <= tol, "residual {} > {tol}", info.residual);
    (x, info.iterations)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// On random cut-cell problems with air and solids (odd sizes, flat grids, one cell) the
    /// answer is the sparse Cholesky's.
    #[test]
    fn cg_mg_agrees_with_cholesky_on_random_grid_problems((cells, a, b) in random_problem()) {
        let (x, _) = mg_solve(&cells, &a, &b, 1e-11);
        let (xd, _) = DirectCholesky::default().solve(&a, &b).expect("SPD");
        prop_assert!(rel_diff(&x, &xd) < 1e-8, "differs from Cholesky by {:e}", rel_diff(&x, &xd));
    }

    /// The V-cycle is symmetric and positive: `(M⁻¹u)·v = u·(M⁻¹v)`, `u·M⁻¹u > 0`.
    #[test]
    fn the_v_cycle_is_symmetric_positive_definite((cells, a, _b) in random_problem(), seed in any::<u64>()) {
        let m = Multigrid::new(&a, &cells, &MultigridOptions { sweeps: 2, coarsest_rows: 4 })
            .expect("a hierarchy");
        let n = a.nrows();
        let mut rng = Rng(seed | 1);
        let u: Vec<f64> = (0..n).map(|_| rng.next() - 0.5).collect();
        let v: Vec<f64> = (0..n).map(|_| rng.next() - 0.5).collect();
        let (mut mu, mut mv) = (vec![0.0; n], vec![0.0; n]);
        m.apply(&u, &mut mu);
        m.apply(&v, &mut mv);
        let dot = |p: &[f64], q: &[f64]| p.iter().zip(q).map(|(x, y)| x * y).sum::<f64>();
        let (a1, a2) = (dot(&mu, &v), dot(&u, &mv));
        let scale = dot(&mu, &mu).sqrt() * dot(&v, &v).sqrt() + 1e-300;
        prop_assert!((a1 - a2).abs() <= 1e-12 * scale, "{a1:e} vs {a2:e}");
        prop_assert!(dot(&u, &mu) > 0.0);
    }
}

/// A tank half full under a tilted surface on an `n³` grid: its cells and the matrix.
fn tank(n: usize) -> (GridCells, CsrMatrix) {
    let mut kind = vec![GridCell::Dirichlet; n * n * n];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let (x, z) = ((i as f64 + 0.5) / n as f64, (k as f64 + 0.5) / n as f64);
                if z < 0.5 + 0.2 * (x - 0.5) {
                    kind[i + n * (j + n * k)] = GridCell::Unknown;
                }
            }
        }
    }
    let a = poisson_on([n; 3], &kind, |_, _| 1.0, 0.0);
    (
        GridCells::new([n; 3], kind, GridCell::Neumann).expect("valid"),
        a,
    )
}

/// Multigrid's iterations do not grow with the grid (within 1.5× from 24³ to 56³; below
/// about 16³ the coarsest level's exact factor is the whole problem) where MIC(0)'s do; both
/// meet the tolerance.
#[test]
fn cg_mg_iterations_do_not_grow_with_the_grid() {
    let mut mg = Vec::new();
    let mut mic = Vec::new();
    for n in [24, 40, 56] {
        let (cells, a) = tank(n);
        let b: Vec<f64> = (0..a.nrows())
            .map(|i| ((i * 7919) % 113) as f64 / 113.0 - 0.5)
            .collect();
        mg.push(mg_solve(&cells, &a, &b, 1e-8).1);
        let (_, info) = by_name("cg-mic0", params(1e-8))
            .unwrap()
            .solve(&a, &b)
            .unwrap();
        mic.push(info.iterations);
    }
    println!("tank 24³, 40³, 56³: cg-mg {mg:?} iterations, cg-mic0 {mic:?}");
    let (lo, hi) = (*mg.iter().min().unwrap(), *mg.iter().max().unwrap());
    assert!(hi as f64 <= 1.5 * lo as f64, "cg-mg iterations {mg:?}");
    assert!(hi <= 16, "cg-mg iterations {mg:?}");
    assert!(
        mic[2] as f64 > 1.4 * mic[0] as f64,
        "cg-mic0 iterations {mic:?}"
    );
    assert!(mic[2] > 3 * mg[2], "cg-mic0 {mic:?} against cg-mg {mg:?}");
}

/// The gallery's full-box Poisson (Dirichlet beyond the box) through `--grid`'s layout.
#[test]
fn cg_mg_solves_the_full_box_poisson_in_a_few_iterations() {
    let a = gallery::poisson3d(24);
    let b = vec![1.0; a.nrows()];
    let cells = GridCells::full_box([24; 3]).unwrap();
    let (x, it) = mg_solve(&cells, &a, &b, 1e-10);
    let (xd, _) = DirectCholesky::default().solve(&a, &b).unwrap();
    assert!(rel_diff(&x, &xd) < 1e-8);
    assert!(it <= 12, "{it} iterations");
}

/// Through the projection (cut cells of a sloped solid, air above): `cg-mg` leaves the fluid
/// cells divergence-free and the velocity equal to `cg-mic0`'s within the tolerance.
#[test]
fn projection_with_cg_mg_matches_cg_mic0() {
    let n = 14;
    let dx = 1.0 / n as f64;
    let mut parts = Vec::new();
    for k in 0..9 {
        for j in 0..n {
            for i in 0..n {
                parts.push(Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * dx);
            }
        }
    }
    let slope = |x: &Vector3<f64>| (x.x + x.z - 0.3) / 2f64.sqrt();
    let base = MacGrid::new([n; 3], dx, Vector3::zeros());
    let dom = Domain::new(&base, &parts, Some(&slope));
    let mut rng = Rng(7);
    let mut g0 = base.clone();
    for u in g0.u.iter_mut() {
        u.iter_mut().for_each(|v| *v = rng.next() - 0.5);
    }
    let run = |name: &str| {
        let mut g = g0.clone();
        let mut s = by_name(name, params(1e-12)).unwrap();
        let info = project(&mut g, &dom, s.as_mut()).unwrap();
        (g, info.iterations)
    };
    let (gm, itm) = run("cg-mg");
    let (gc, itc) = run("cg-mic0");
    let div = divergence(&gm, &dom);
    let before = divergence(&g0, &dom);
    let max = |d: &[f64]| {
        d.iter()
            .zip(&dom.label)
            .filter(|(_, l)| **l == CellLabel::Fluid)
            .map(|(v, _)| v.abs())
            .fold(0.0, f64::max)
    };
    println!(
        "projection: cg-mg {itm} iterations, cg-mic0 {itc}; max |div| {:.2e} → {:.2e}",
        max(&before),
        max(&div)
    );
    assert!(max(&div) < 1e-9 * max(&before));
    for a in 0..3 {
        assert!(rel_diff(&gm.u[a], &gc.u[a]) < 1e-9, "component {a}");
    }
    assert!(itm < itc, "cg-mg {itm} iterations against cg-mic0 {itc}");
    // The layout the projection hands over is the domain's.
    let cells = grid_cells(&base, &dom).unwrap();
    let fluid = dom.label.iter().filter(|l| **l == CellLabel::Fluid).count();
    assert_eq!(cells.unknowns(), fluid);
}

/// The answer does not depend on the number of threads, bit for bit.
#[test]
fn cg_mg_is_identical_for_one_and_two_threads() {
    let (cells, a) = tank(20);
    let b: Vec<f64> = (0..a.nrows())
        .map(|i| ((i * 31) % 17) as f64 - 8.0)
        .collect();
    let run = |t: usize| super::threads::on_threads(t, || mg_solve(&cells, &a, &b, 1e-10));
    let (x1, i1) = run(1);
    let (x2, i2) = run(2);
    assert_eq!(i1, i2);
    assert!(x1.iter().zip(&x2).all(|(p, q)| p.to_bits() == q.to_bits()));
}

/// What multigrid cannot precondition is a typed error that says what to use instead.
#[test]
fn cg_mg_refuses_a_matrix_it_cannot_precondition() {
    let a = gallery::poisson3d(6);
    let b = vec![1.0; a.nrows()];
    // No grid at all.
    let err = MgPcg::default().solve(&a, &b).unwrap_err();
    assert!(
        matches!(err, SolveError::Grid(ref m) if m.contains("cg-mic0")),
        "{err}"
    );
    // A grid of the wrong size.
    let mut s = MgPcg::default();
    s.set_grid(Some(Arc::new(GridCells::full_box([5, 6, 6]).unwrap())));
    assert!(matches!(s.solve(&a, &b), Err(SolveError::Grid(_))));
    // The right size but the wrong shape: rows that are not grid neighbours are coupled.
    s.set_grid(Some(Arc::new(GridCells::full_box([36, 6, 1]).unwrap())));
    assert!(matches!(s.solve(&a, &b), Err(SolveError::Grid(_))));
    // A non-symmetric 7-point matrix.
    let c = gallery::convection_diffusion3d(6, 1.0);
    s.set_grid(Some(Arc::new(GridCells::full_box([6; 3]).unwrap())));
    assert!(matches!(s.solve(&c, &b), Err(SolveError::Grid(ref m)) if m.contains("symmetric")));
    // Layouts that cannot be.
    assert!(GridCells::new([2, 2, 2], vec![GridCell::Unknown; 7], GridCell::Neumann).is_err());
    assert!(GridCells::new([2, 2, 2], vec![GridCell::Unknown; 8], GridCell::Unknown).is_err());
    assert!(GridCells::full_box([0, 2, 2]).is_err());
}

/// A scene may name `cg-mg`; its grid viscosity (face unknowns) keeps `cg-mic0`.
#[test]
fn cg_mg_is_a_scene_solver_and_faces_keep_mic0() {
    use codim::solver::SolverSpec;
    let s: SolverSpec = "cg-mg".parse().unwrap();
    assert_eq!(s, SolverSpec::MgPcg);
    assert_eq!(s.for_faces(), SolverSpec::CG_MIC0);
    assert_eq!(SolverSpec::CG_MIC0.for_faces(), SolverSpec::CG_MIC0);
    // Only a solver that uses the grid's cells makes the projection build them.
    let params = Params::default();
    assert!(s.build(params).uses_grid());
    assert!(!SolverSpec::CG_MIC0.build(params).uses_grid());
    let behind = codim::solver::WithFallback::new(s.build(params));
    assert!(behind.uses_grid());
}

/// A closed box full of liquid has no air: its pressure is defined up to a constant and the
/// matrix is singular (the coarsest level's Cholesky meets a zero pivot). The right-hand side
/// of a projection is consistent (the divergence sums to zero), and `cg-mg` — whose coarsest
/// level is then shifted by a thousandth of its diagonal — meets the tolerance and leaves the
/// box divergence-free.
#[test]
fn cg_mg_projects_a_closed_box_full_of_liquid() {
    let n = 10;
    let dx = 1.0 / n as f64;
    let mut parts = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                parts.push(Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * dx);
            }
        }
    }
    let mut g = MacGrid::new([n; 3], dx, Vector3::zeros());
    let dom = Domain::new(&g, &parts, None);
    let mut rng = Rng(11);
    for u in g.u.iter_mut() {
        u.iter_mut().for_each(|v| *v = rng.next() - 0.5);
    }
    let max = |d: &[f64]| d.iter().map(|v| v.abs()).fold(0.0, f64::max);
    let before = max(&divergence(&g, &dom));
    let mut s = by_name("cg-mg", params(1e-10)).unwrap();
    let info = project(&mut g, &dom, s.as_mut()).expect("a consistent singular system converges");
    let after = max(&divergence(&g, &dom));
    println!(
        "closed box: cg-mg {} iterations, max |div| {before:.2e} → {after:.2e}",
        info.iterations
    );
    assert!(after < 1e-8 * before, "{after:e} against {before:e}");
    assert!(info.iterations <= 20, "{} iterations", info.iterations);
    assert!(g.u.iter().all(|u| u.iter().all(|v| v.is_finite())));
}

/// A grid without unknowns (all air) is an empty system: nothing to solve, no error.
#[test]
fn cg_mg_on_a_grid_without_unknowns_returns_the_empty_answer() {
    let cells =
        GridCells::new([4, 4, 4], vec![GridCell::Dirichlet; 64], GridCell::Neumann).unwrap();
    let a = CsrMatrix::from_triplets(0, 0, &[]).unwrap();
    let mut s = MgPcg::default();
    s.set_grid(Some(Arc::new(cells)));
    let (x, info) = s.solve(&a, &[]).expect("an empty system");
    assert!(x.is_empty());
    assert_eq!(info.iterations, 0);
}
