//! `codim bench`: a scene's mean seconds per step and per stage over a window of steps.

use super::run_cmd::load_scene;
use anyhow::{ensure, Result};
use clap::Args;
use codim::sim::bench::bench;
use codim::solver::SolverSpec;
use std::path::PathBuf;

#[derive(Args)]
pub struct BenchArgs {
    /// Scene file or built-in name (default: the paper's 64³ droplet collision).
    #[arg(default_value = "droplet-collision")]
    scene: PathBuf,
    /// Grid cells along the domain's longest side, replacing the scene's resolution (the
    /// particles grow with its cube).
    #[arg(long)]
    resolution: Option<usize>,
    /// Solver of the projection and grid systems, replacing `numerics.solver` (e.g. cg-mg).
    #[arg(long)]
    solver: Option<SolverSpec>,
    /// First step timed (1-based; earlier steps warm up).
    #[arg(long, default_value_t = 10)]
    from: u64,
    /// Last step timed.
    #[arg(long, default_value_t = 60)]
    to: u64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: BenchArgs) -> Result<()> {
    let mut scene = load_scene(Some(&a.scene))?;
    if let Some(n) = a.resolution {
        ensure!(
            (4..=1024).contains(&n),
            "--resolution {n}: give 4 to 1024 cells"
        );
        scene.domain.resolution = Some(n);
        scene.domain.cell_size = None;
    }
    if let Some(s) = a.solver {
        scene.numerics.solver = s;
    }
    let r = bench(scene, a.from, a.to)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    let w = &r.wall;
    let share = |v: f64| 100.0 * v / w.total.max(1e-300);
    println!(
        "{}: grid {}×{}×{}, particles {:?} (codim 0..3), steps {}..={}",
        r.scene, r.grid[0], r.grid[1], r.grid[2], r.particles, r.steps.0, r.steps.1
    );
    println!("seconds per step  {:.3}", w.total);
    for (name, v) in [
        ("surface", w.surface),
        ("transitions", w.transitions),
        ("projection", w.projection),
        ("transfer", w.transfer),
        ("advection", w.advection),
        ("viscosity", w.viscosity),
        ("emit", w.emit),
    ] {
        println!("  {name:<14} {v:.3} s ({:.0}%)", share(v));
    }
    println!("solve iterations  {:.1} ({})", r.iterations, r.solver);
    println!(
        "peak memory       {:.0} MiB",
        r.peak_bytes as f64 / (1u64 << 20) as f64
    );
    Ok(())
}
