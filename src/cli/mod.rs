//! Command-line interface: argument parsing and dispatch.

mod bench_cmd;
mod gallery_cmd;
mod mesh_cmd;
mod mls_cmd;
mod plot_cmd;
mod render_cmd;
mod run_cmd;
mod scenes_cmd;
mod solve_cmd;
mod validate_bell;
mod validate_cmd;
mod validate_polygon;
mod validate_weak;

use anyhow::Result;
use clap::{Parser, Subcommand};

/// codim — codimensional surface-tension flow with MLS particles.
#[derive(Parser)]
#[command(name = "codim", version, about, long_about = None)]
struct Cli {
    /// Worker threads (default: all cores).
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene (the main job). Without a scene file, runs the built-in default scene
    /// into ./codim-out.
    Run(run_cmd::RunArgs),
    /// List the built-in scenes and whether each can run yet.
    Scenes,
    /// Draw a frame of a run as particle splats coloured by codimension (PNG).
    Render(render_cmd::RenderArgs),
    /// Surfaces of a run's frames for rendering: the volume through splashsurf, films
    /// triangulated, filaments as tubes, droplets as spheres (PLY, OBJ or VTU).
    Mesh(mesh_cmd::MeshArgs),
    /// Plot a run's stats.jsonl: kinetic energy, volume, particle counts (PNG).
    Plot(plot_cmd::PlotArgs),
    /// Run one of the paper's numerical validations.
    Validate(validate_cmd::ValidateArgs),
    /// Differential geometry of a PLY point cloud: normals, mean-curvature vectors, and the
    /// Laplace–Beltrami of every scalar property.
    Mls(mls_cmd::MlsArgs),
    /// Solve a MatrixMarket linear system with a named solver and report iterations,
    /// residual and timings (file reading excluded).
    Solve(solve_cmd::SolveArgs),
    /// Write a test matrix (3-D Poisson, convection–diffusion) as MatrixMarket.
    Gallery(gallery_cmd::GalleryArgs),
    /// Time a scene's steps: mean seconds per step and per stage over a window (default the
    /// 64³ droplet collision, steps 10–60), pressure iterations, peak memory.
    Bench(bench_cmd::BenchArgs),
}

/// Parse arguments and run.
pub fn run() -> Result<()> {
    let cli = Cli::parse();
    if let Some(t) = cli.threads {
        anyhow::ensure!(t >= 1, "--threads must be at least 1");
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()?;
    }
    match cli.command {
        Command::Run(a) => run_cmd::run_cmd(a),
        Command::Scenes => scenes_cmd::run(),
        Command::Render(a) => render_cmd::run(a),
        Command::Mesh(a) => mesh_cmd::run(a),
        Command::Plot(a) => plot_cmd::run(a),
        Command::Validate(a) => validate_cmd::run(a),
        Command::Mls(a) => mls_cmd::run(a),
        Command::Solve(a) => solve_cmd::run(a),
        Command::Gallery(a) => gallery_cmd::run(a),
        Command::Bench(a) => bench_cmd::run(a),
    }
}
