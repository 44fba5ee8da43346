//! `codim run [SCENE.toml] --out DIR [--frames N] [--resume]`, the main job.

use anyhow::{Context, Result};
use clap::Args;
use codim::scene::{self, Scene};
use codim::sim::output::{run, RunOptions, RunSummary};
use codim::sim::Simulation;
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(Args)]
pub struct RunArgs {
    /// Scene file (TOML). Without one, the built-in default scene runs (see `codim scenes`).
    scene: Option<PathBuf>,
    /// Output folder (created if needed).
    #[arg(long, default_value = "codim-out")]
    out: PathBuf,
    /// Stop after this many frames (default: the scene's duration).
    #[arg(long)]
    frames: Option<u64>,
    /// Continue from the newest checkpoint in the output folder.
    #[arg(long)]
    resume: bool,
    /// Write the codim-1/2 linear system of step STEP (1-based) as MatrixMarket into
    /// OUT/system-STEP/ (matrix.mtx, rhs.mtx, solution.mtx, layout.json): the coupled system
    /// of paper §7 eq. 24, or the film-only matrix with one right-hand side per component.
    #[arg(long, value_name = "STEP")]
    dump_system: Option<u64>,
    /// Run a scene that `codim scenes` lists as waiting for physics not built yet, for studying
    /// what goes wrong (a warning names what it lacks; the results are not validated).
    #[arg(long)]
    experimental: bool,
}

/// Load a scene from a file, or the built-in `name` when it matches one of `codim scenes`.
pub fn load_scene(path: Option<&PathBuf>) -> Result<Scene> {
    match path {
        None => Ok(scene::parse(
            scene::DEFAULT_SCENE,
            "<built-in default.toml>",
        )?),
        Some(p) if !p.exists() => {
            let name = p.to_string_lossy();
            let file = if name.ends_with(".toml") {
                name.to_string()
            } else {
                format!("{name}.toml")
            };
            match scene::BUILTIN.iter().find(|(f, _)| *f == file) {
                Some((f, text)) => Ok(scene::parse(text, &format!("<built-in {f}>"))?),
                None => Err(scene::load(p).map(|_| ()).unwrap_err().into()),
            }
        }
        Some(p) => Ok(scene::load(p)?),
    }
}

pub fn run_cmd(a: RunArgs) -> Result<()> {
    let scene = load_scene(a.scene.as_ref())?;
    let name = scene.name.clone();
    let missing = scene.missing_physics();
    if a.experimental && !missing.is_empty() {
        eprintln!(
            "warning: `{name}` needs physics not built yet, run anyway (--experimental): {}",
            missing.join("; ")
        );
    }
    let mut sim = Simulation::builder(scene)
        .experimental(a.experimental)
        .build()?;
    let spf = sim.scene.steps_per_frame();
    if let Some(k) = a.dump_system {
        ask_for_dump(&mut sim, &name, k, &a.out)?;
    }
    print_header(&sim, &name, spf, &a.out);
    let bar = std::io::stderr().is_terminal().then(progress_bar);
    let opts = RunOptions {
        frames: a.frames,
        resume: a.resume,
        quiet: false,
    };
    let (mut divided, mut most) = (0u64, 1usize);
    let summary = run(&mut sim, &a.out, &opts, |step, total, st| {
        if st.film_substeps > 1 {
            divided += 1;
            most = most.max(st.film_substeps);
        }
        if let Some(b) = &bar {
            b.set_length(total);
            b.set_position(step);
            b.set_message(format!("{:.3} s", st.time));
        } else if step % spf as u64 == 0 {
            eprintln!(
                "step {step}/{total}  t = {:.3} s  particles {}  KE {:.3e} J  volume {:.4e} m³  {:.3} s/step  pressure {} it",
                st.time,
                st.particles.iter().sum::<usize>(),
                st.kinetic_energy,
                st.volume,
                st.wall.total,
                st.pressure.iterations
            );
        }
    })
    .with_context(|| format!("running scene `{name}`"))?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    print_footer(&sim, &a, &summary, (divided, most));
    Ok(())
}

/// `--dump-system k`: check that the scene has a coupled system and a step `k`.
fn ask_for_dump(sim: &mut Simulation, name: &str, k: u64, out: &std::path::Path) -> Result<()> {
    if !sim.scene.has(codim::scene::Effect::SurfaceTension) {
        anyhow::bail!(
            "--dump-system: scene `{name}` does not enable surface-tension, so it has no coupled system (its pressure solve is the plain projection)"
        );
    }
    if sim.skin_on_grid() {
        anyhow::bail!(
            "--dump-system: scene `{name}` takes the explicit coupling (weak tension: numerics.coupling = \"auto\" or \"explicit\"), which solves the volume's plain projection and assembles no coupled system; set numerics.coupling = \"monolithic\" to dump eq. 24's"
        );
    }
    if k == 0 || k > sim.scene.total_steps() as u64 {
        anyhow::bail!(
            "--dump-system {k}: the scene has steps 1…{}",
            sim.scene.total_steps()
        );
    }
    sim.dump_step = Some(k);
    sim.dump_dir = out.join(format!("system-{k}"));
    Ok(())
}

/// The run's first line: scene, grid, particles, step, frames, output.
fn print_header(sim: &Simulation, name: &str, spf: usize, out: &std::path::Path) {
    let lat = sim.lattice();
    let g = lat.n;
    let substeps = match sim.capillary_substeps {
        1 => String::new(),
        k => format!(
            " (the file's {} s in {k} capillary substeps: numerics.capillary_step = \"substep\")",
            sim.scene.time.dt * k as f64
        ),
    };
    eprintln!(
        "codim run: scene `{name}`, grid {}×{}×{} (Δx = {:.4} m), {} particles, Δt = {} s{substeps}, a frame every {spf} steps, output {}",
        g[0],
        g[1],
        g[2],
        lat.dx,
        sim.state.particles.len(),
        sim.scene.time.dt,
        out.display()
    );
}

/// The terminal's progress bar.
fn progress_bar() -> indicatif::ProgressBar {
    let b = indicatif::ProgressBar::new(0);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40.cyan/blue} {pos}/{len} steps  t = {msg}  [{elapsed_precise} < {eta_precise}]",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    b
}

/// What the run did: the dumped system, a resume, the films' divided steps, the totals.
fn print_footer(
    sim: &Simulation,
    a: &RunArgs,
    summary: &RunSummary,
    (divided, most): (u64, usize),
) {
    if let Some(k) = a.dump_system {
        if sim.dump_dir.join("layout.json").exists() {
            eprintln!("step {k}'s system written to {}", sim.dump_dir.display());
        } else {
            eprintln!("warning: step {k} was not run (stopped earlier or resumed past it); no system written");
        }
    }
    if let Some(s) = summary.resumed_from {
        eprintln!("resumed from step {s}");
    }
    if divided > 0 {
        eprintln!(
            "{divided} steps were divided for their free films (up to {most} substeps: a film particle crossed more than numerics.max_film_courant = {} spacings a step; film_substeps in stats.jsonl)",
            sim.scene.numerics.max_film_courant
        );
    }
    eprintln!(
        "done: {} steps, frames 0…{} in {}, {:.1} s wall; particles per codim {:?}",
        summary.steps,
        summary.last_frame,
        a.out.display(),
        summary.seconds,
        summary.particles
    );
}
