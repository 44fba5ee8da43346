//! What multigrid buys the free-surface projection: `cg-mg` (CG with a geometric multigrid
//! V-cycle) against `cg-mic0` on the projection's own systems — iterations, set-up and solve
//! seconds, and the true residual — for a sloshing tank (half full, tilted surface) and a
//! dam break (a column in a corner, a solid step on the floor: cut cells) at growing sizes,
//! and a closed box full of liquid (no air: a singular system).
//! Prints markdown.
//!
//! ```text
//! cargo run --release --example multigrid_study                 # 32³, 64³, 128³
//! cargo run --release --example multigrid_study -- --sizes 64,128,256
//! cargo run --release --example multigrid_study -- --short      # 16³, 24³ (CI)
//! ```

use codim::grid::projection::{grid_cells, number_fluid_cells, pressure_system, Domain, SolidPhi};
use codim::grid::MacGrid;
use codim::solver::{
    by_name, CsrMatrix, LinearSolver, LinearSolverExt, MgPcg, Multigrid, MultigridOptions, Params,
    SolveInfo,
};
use nalgebra::Vector3;
use std::f64::consts::PI;
use std::sync::Arc;

/// A projection's system: its matrix, right-hand side and grid cells.
struct System {
    a: CsrMatrix,
    b: Vec<f64>,
    cells: codim::solver::GridCells,
}

/// The scene on an `n³` grid over the unit box: liquid where `liquid(x)`, solids where
/// `phi(x) < 0`; the velocity is a sloshing mode plus one step of gravity (Δt = 1/60 s), so
/// the right-hand side is what a projection meets.
fn system(n: usize, liquid: impl Fn(&Vector3<f64>) -> bool, phi: Option<SolidPhi<'_>>) -> System {
    let dx = 1.0 / n as f64;
    let mut grid = MacGrid::new([n; 3], dx, Vector3::zeros());
    // One marker per liquid cell centre labels the cell.
    let mut centres = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let x = Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * dx;
                if liquid(&x) {
                    centres.push(x);
                }
            }
        }
    }
    let dom = Domain::new(&grid, &centres, phi);
    for a in 0..3 {
        let d = grid.face_dims(a);
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..d[0] {
                    let x = grid.face_position(a, i, j, k);
                    let f = grid.face_index(a, i, j, k);
                    grid.u[a][f] = match a {
                        0 => (PI * x.x).sin() * (PI * x.z).cos(),
                        1 => 0.3 * (2.0 * PI * x.y).sin(),
                        _ => -9.81 / 60.0 - (PI * x.x).cos() * (PI * x.z).sin(),
                    };
                }
            }
        }
    }
    let (unknown, count) = number_fluid_cells(&dom);
    let (a, b) = pressure_system(&grid, &dom, None, &unknown, count).expect("a valid system");
    let cells = grid_cells(&grid, &dom).expect("a grid under 2³² cells");
    System { a, b, cells }
}

/// A closed box full of liquid: no air, the pressure defined up to a constant (a singular,
/// consistent system).
fn closed(n: usize) -> System {
    system(n, |_| true, None)
}

fn tank(n: usize) -> System {
    system(n, |x| x.z < 0.5 + 0.2 * (x.x - 0.5), None)
}

fn dam(n: usize) -> System {
    let step = |x: &Vector3<f64>| {
        // A block [0.6, 0.8] × [0, 1] × [0, 0.15], signed distance (> 0 outside).
        let d = Vector3::new(
            (x.x - 0.7).abs() - 0.1,
            (x.y - 0.5).abs() - 0.5,
            (x.z - 0.075).abs() - 0.075,
        );
        let outside = Vector3::new(d.x.max(0.0), d.y.max(0.0), d.z.max(0.0)).norm();
        outside + d.x.max(d.y).max(d.z).min(0.0)
    };
    system(n, |x| x.x < 0.4 && x.z < 0.8, Some(&step))
}

/// The fastest of `repeat` solves from zero, each by a new solver (set-up included, none
/// reused: a simulation's fluid cells change every step; the machine is noisy).
fn solve(s: &System, new: &dyn Fn() -> Box<dyn LinearSolver>, repeat: usize) -> SolveInfo {
    let cells = Arc::new(s.cells.clone());
    let mut best: Option<SolveInfo> = None;
    for _ in 0..repeat.max(1) {
        let mut solver = new();
        solver.set_grid(Some(cells.clone()));
        let mut x = vec![0.0; s.b.len()];
        let info = match solver.solve_with_guess(&s.a, &s.b, &mut x) {
            Ok(info) => info,
            Err(e) => panic!("{} failed: {e}", solver.name()),
        };
        let total = |i: &SolveInfo| i.setup_seconds + i.solve_seconds;
        if best.as_ref().is_none_or(|b| total(&info) < total(b)) {
            best = Some(info);
        }
    }
    best.expect("one solve at least")
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let short = args.iter().any(|a| a == "--short");
    let arg = |name: &str| args.windows(2).find(|w| w[0] == name).map(|w| w[1].clone());
    let sizes: Vec<usize> = match arg("--sizes") {
        Some(s) => s.split(',').filter_map(|t| t.parse().ok()).collect(),
        None if short => vec![16, 24],
        None => vec![32, 64, 128],
    };
    let tol: f64 = arg("--tol").and_then(|t| t.parse().ok()).unwrap_or(1e-8);
    let repeat: usize = arg("--repeat")
        .and_then(|t| t.parse().ok())
        .unwrap_or(if short { 1 } else { 3 });
    let sweeps: Vec<usize> = match arg("--sweeps") {
        Some(s) => s.split(',').filter_map(|t| t.parse().ok()).collect(),
        None => vec![MultigridOptions::default().sweeps],
    };
    let coarsest: usize = arg("--coarsest")
        .and_then(|t| t.parse().ok())
        .unwrap_or(MultigridOptions::default().coarsest_rows);
    let threads = rayon::current_num_threads();
    println!(
        "Measured with `cargo run --release --example multigrid_study -- --sizes {}` on {threads} threads, tol {tol:e}; the fastest of {repeat} solves each (set-up included).\n",
        sizes.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(",")
    );
    println!("| scene | cells | unknowns | solver | iterations | set-up s | solve s | total s | true residual | speed-up |");
    println!("|---|---|---|---|---:|---:|---:|---:|---:|---:|");
    let params = Params {
        tol,
        history: false,
        ..Params::default()
    };
    let only = arg("--only");
    let scenes = [
        ("tank", tank as fn(usize) -> System),
        ("dam break", dam),
        ("closed box", closed),
    ];
    for (name, build) in scenes {
        if only.as_deref().is_some_and(|o| !name.starts_with(o)) {
            continue;
        }
        for &n in &sizes {
            let s = build(n);
            let base = solve(
                &s,
                &|| by_name("cg-mic0", params).expect("a known solver"),
                repeat,
            );
            let row = |label: String, i: &SolveInfo, speedup: Option<f64>| {
                println!(
                    "| {name} | {n}³ | {} | {label} | {} | {:.3} | {:.3} | {:.3} | {:.1e} | {} |",
                    s.b.len(),
                    i.iterations,
                    i.setup_seconds,
                    i.solve_seconds,
                    i.setup_seconds + i.solve_seconds,
                    i.residual,
                    speedup.map_or("1".into(), |v| format!("{v:.2}×")),
                );
            };
            row("cg-mic0".into(), &base, None);
            let base_total = base.setup_seconds + base.solve_seconds;
            for &nu in &sweeps {
                let options = MultigridOptions {
                    sweeps: nu,
                    coarsest_rows: coarsest,
                };
                let info = solve(&s, &|| Box::new(MgPcg::new(params, options)), repeat);
                let levels = Multigrid::new(&s.a, &s.cells, &options).map_or(0, |m| m.depth());
                let total = info.setup_seconds + info.solve_seconds;
                row(
                    format!("cg-mg (ν = {nu}, {levels} levels)"),
                    &info,
                    Some(base_total / total),
                );
            }
        }
    }
}
