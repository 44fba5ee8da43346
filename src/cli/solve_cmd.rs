//! `codim solve`: solve a MatrixMarket system with a named solver.

use anyhow::{ensure, Result};
use clap::Args;
use codim::io::mtx;
use codim::solver::{
    by_name, CsrMatrix, GridCells, LinearSolverExt, Params, Precision, ReplicatedSystem,
    SOLVER_NAMES,
};
use std::path::PathBuf;
use std::sync::Arc;

fn parse_dims(s: &str) -> Result<[usize; 3], String> {
    let v: Vec<usize> = s
        .split(',')
        .map(|t| t.trim().parse::<usize>().map_err(|e| format!("`{t}`: {e}")))
        .collect::<Result<_, _>>()?;
    match v[..] {
        [x, y, z] if x > 0 && y > 0 && z > 0 => Ok([x, y, z]),
        _ => Err(format!("`{s}`: give three positive cell counts, NX,NY,NZ")),
    }
}

#[derive(Args)]
pub struct SolveArgs {
    /// Matrix (MatrixMarket coordinate real general or symmetric).
    #[arg(long)]
    matrix: PathBuf,
    /// Right-hand side (MatrixMarket array, or n×1 coordinate); default: all ones.
    #[arg(long)]
    rhs: Option<PathBuf>,
    /// Solver: bicgstab-ilu0, gmres-ilu0, cg-ic0, cg-mic0, direct, … (see --help).
    #[arg(long, default_value = "bicgstab-ilu0", help = format!("Solver, one of: {}", SOLVER_NAMES.join(", ")))]
    solver: String,
    /// Relative residual tolerance ‖b − Ax‖/‖b‖.
    #[arg(long, default_value_t = 1e-9)]
    tol: f64,
    /// Maximum iterations.
    #[arg(long, default_value_t = 10_000)]
    max_iter: usize,
    /// GMRES restart length.
    #[arg(long, default_value_t = 50)]
    restart: usize,
    /// What the iterative solver stores in f32: f64 (nothing), mixed (the ILU/IC factor),
    /// refined (matrix and factor inside f64 iterative refinement).
    #[arg(long, default_value = "f64")]
    precision: Precision,
    /// The rows are the cells of an NX,NY,NZ grid in storage order (`x` fastest), Dirichlet
    /// beyond it, as `codim gallery poisson` writes them; needed by `cg-mg`.
    #[arg(long, value_parser = parse_dims)]
    grid: Option<[usize; 3]>,
    /// The first 3·N unknowns are the velocities of N particles, whose block is the same for
    /// each component (a coupled system from `codim run --dump-system`: N is layout.json's
    /// velocity block / 3): solve it as the simulation does, storing that block once
    /// (bicgstab/gmres with ilu0; other solvers get the assembled matrix).
    #[arg(long, value_name = "N")]
    replicated: Option<usize>,
    /// Write the solution as MatrixMarket array.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print JSON (with the residual history).
    #[arg(long)]
    json: bool,
}

pub fn run(a: SolveArgs) -> Result<()> {
    ensure!(
        a.tol > 0.0 && a.tol < 1.0,
        "--tol {} must be in (0, 1)",
        a.tol
    );
    let t_read = std::time::Instant::now();
    let m = mtx::read_matrix(&a.matrix)?;
    let b = match &a.rhs {
        Some(p) => mtx::read_vector(p)?,
        None => vec![1.0; m.rows()],
    };
    ensure!(
        m.rows() == m.cols(),
        "{}: the matrix is {}×{}, not square",
        a.matrix.display(),
        m.rows(),
        m.cols()
    );
    ensure!(
        b.len() == m.rows(),
        "right-hand side has {} entries for a {}-row matrix",
        b.len(),
        m.rows()
    );
    let params = Params {
        tol: a.tol,
        max_iter: a.max_iter,
        restart: a.restart,
        precision: a.precision,
        ..Params::default()
    };
    let mut solver = by_name(&a.solver, params)?;
    if let Some(dims) = a.grid {
        solver.set_grid(Some(Arc::new(GridCells::full_box(dims)?)));
    }
    // Reading = parsing the files and converting to the solver's CSR storage; not timed as
    // setup or solve.
    let csr = CsrMatrix::from_sprs(&m)?;
    drop(m);
    let read_seconds = t_read.elapsed().as_secs_f64();
    // A solver without a replicated form answers `None` and gets the assembled matrix.
    let mut x = vec![0.0; b.len()];
    let replicated = match a.replicated {
        Some(ns) => solver.solve_replicated(&ReplicatedSystem::from_csr(&csr, ns)?, &b, &mut x),
        None => None,
    };
    let (x, info) = match replicated {
        Some(answer) => (x, answer?),
        None => solver.solve(&csr, &b)?,
    };
    if let Some(p) = &a.out {
        mtx::write_vector(p, &x)?;
    }
    if a.json {
        let mut v = serde_json::to_value(&info)?;
        v["read_seconds"] = serde_json::json!(read_seconds);
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("solver          {}", info.solver);
        println!("rows, nnz       {}, {}", csr.nrows(), csr.nnz());
        println!("iterations      {}", info.iterations);
        println!("rel. residual   {:.3e}", info.residual);
        println!("setup seconds   {:.4}", info.setup_seconds);
        println!("solve seconds   {:.4}", info.solve_seconds);
        println!(
            "(read seconds   {read_seconds:.4}, files and conversion to CSR, not included above)"
        );
    }
    Ok(())
}
