//! How a step's cost grows with the particle count: a built-in scene run at growing grid
//! resolutions over the same domain (so the geometry scales and the particles grow with the
//! cube of the resolution), each size in a fresh process so that its peak memory is its own.
//! Prints a markdown table (particles per codim, seconds per step and per stage, pressure
//! iterations, peak resident memory and bytes per particle) and the fitted exponent of
//! seconds per step against particles; `--plot PNG` draws both on log–log axes.
//!
//! ```text
//! cargo run --release --example scaling_study -- --scene dam-break --sizes 32,48,64,96,128
//! cargo run --release --example scaling_study -- --scene dam-break --solver cg-mg
//! cargo run --release --example scaling_study -- --short     # 12³, 16³ (CI)
//! ```

use codim::scene::{parse, BUILTIN};
use codim::sim::bench::bench;
use codim::solver::SolverSpec;
use std::process::Command;

/// What one size measured, from `codim::sim::bench`'s report.
#[derive(Debug, Clone)]
struct Point {
    particles: [usize; 4],
    /// Means over the steps after the first (s).
    step: f64,
    transfer: f64,
    projection: f64,
    advection: f64,
    surface: f64,
    iterations: f64,
    /// Peak resident memory of the process (bytes, `VmHWM`).
    peak_bytes: u64,
}

impl Point {
    fn from_json(v: &serde_json::Value) -> Option<Self> {
        let w = |k: &str| v["wall"][k].as_f64();
        let p = v["particles"].as_array()?;
        let mut particles = [0; 4];
        for (c, n) in particles.iter_mut().zip(p) {
            *c = n.as_u64()? as usize;
        }
        Some(Self {
            particles,
            step: w("total")?,
            transfer: w("transfer")?,
            projection: w("projection")?,
            advection: w("advection")?,
            surface: w("surface")?,
            iterations: v["iterations"].as_f64()?,
            peak_bytes: v["peak_bytes"].as_u64()?,
        })
    }
}

/// Run the built-in `scene` at `resolution` for `steps` steps with `solver` for the
/// projection; the report as JSON.
fn one(scene: &str, resolution: usize, steps: usize, solver: &str) -> Result<String, String> {
    let file = format!("{scene}.toml");
    let text = BUILTIN
        .iter()
        .find(|(f, _)| *f == file)
        .map(|(_, t)| *t)
        .ok_or_else(|| format!("no built-in scene {scene}"))?;
    let mut s = parse(text, &file).map_err(|e| e.to_string())?;
    s.domain.resolution = Some(resolution);
    s.domain.cell_size = None;
    s.numerics.solver = solver.parse::<SolverSpec>().map_err(|e| e.to_string())?;
    // Step 1 builds the neighbour structures: time steps 2 to `steps`.
    let report = bench(s, 2.min(steps as u64), steps as u64).map_err(|e| e.to_string())?;
    serde_json::to_string(&report).map_err(|e| e.to_string())
}

/// Least-squares slope and intercept of `log y` against `log x`.
fn fit(points: &[(f64, f64)]) -> (f64, f64) {
    let n = points.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = points.iter().map(|(x, y)| (x.ln(), y.ln())).unzip();
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = lx.iter().map(|x| (x - mx) * (x - mx)).sum();
    let slope = if sxx > 0.0 { sxy / sxx } else { f64::NAN };
    (slope, my - slope * mx)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| args.windows(2).find(|w| w[0] == name).map(|w| w[1].clone());
    let short = args.iter().any(|a| a == "--short");
    let scene = arg("--scene").unwrap_or_else(|| "dam-break".into());
    let solver = arg("--solver").unwrap_or_else(|| "cg-mic0".into());
    let steps: usize = arg("--steps")
        .and_then(|s| s.parse().ok())
        .unwrap_or(if short { 2 } else { 6 });
    if let Some(res) = arg("--one") {
        println!("{}", one(&scene, res.parse()?, steps, &solver)?);
        return Ok(());
    }
    let sizes: Vec<usize> = match arg("--sizes") {
        Some(s) => s.split(',').filter_map(|t| t.parse().ok()).collect(),
        None if short => vec![12, 16],
        None => vec![32, 48, 64, 96],
    };
    let exe = std::env::current_exe()?;
    let threads = rayon::current_num_threads();
    println!(
        "Measured with `cargo run --release --example scaling_study -- --scene {scene} --solver {solver} --steps {steps} --sizes {}` on {threads} threads (means over steps 2–{steps}).\n",
        sizes.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(",")
    );
    println!("| grid | particles (codim 0/1/2/3) | s/step | transfer | projection | advection | surface | pressure iterations | peak memory | bytes/particle |");
    println!("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    let mut points = Vec::new();
    for &n in &sizes {
        let out = Command::new(&exe)
            .args([
                "--scene",
                &scene,
                "--solver",
                &solver,
                "--steps",
                &steps.to_string(),
            ])
            .args(["--one", &n.to_string()])
            .output()?;
        if !out.status.success() {
            return Err(format!(
                "{n}³ failed: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            )
            .into());
        }
        let v: serde_json::Value = serde_json::from_slice(&out.stdout)?;
        let p = Point::from_json(&v).ok_or("a bench report without its fields")?;
        let total: usize = p.particles.iter().sum();
        println!(
            "| {n}³ | {total} ({}) | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.1} | {:.0} MiB | {:.0} |",
            p.particles.map(|c| c.to_string()).join("/"),
            p.step,
            p.transfer,
            p.projection,
            p.advection,
            p.surface,
            p.iterations,
            p.peak_bytes as f64 / (1 << 20) as f64,
            p.peak_bytes as f64 / total.max(1) as f64,
        );
        points.push(p);
    }
    let xy = |f: &dyn Fn(&Point) -> f64| -> Vec<(f64, f64)> {
        points
            .iter()
            .map(|p| (p.particles.iter().sum::<usize>() as f64, f(p)))
            .collect()
    };
    let time = xy(&|p| p.step);
    let memory = xy(&|p| p.peak_bytes as f64);
    let (slope, _) = fit(&time);
    let (mslope, _) = fit(&memory);
    println!(
        "\nFitted exponent: seconds per step ∝ particles^{slope:.3}, peak memory ∝ particles^{mslope:.3}."
    );
    if let Some(png) = arg("--plot") {
        use codim::viz::plot::{plot_lines, RGBColor};
        let log = |v: &[(f64, f64)]| v.iter().map(|(x, y)| (x.log10(), y.log10())).collect();
        let first = time.first().copied().unwrap_or((1.0, 1.0));
        let linear: Vec<(f64, f64)> = time
            .iter()
            .map(|(x, _)| (*x, first.1 * x / first.0))
            .collect();
        let mem_gb: Vec<(f64, f64)> = memory.iter().map(|(x, y)| (*x, y / 1e9)).collect();
        plot_lines(
            std::path::Path::new(&png),
            &format!("{scene} ({solver}): cost against particles, log10 axes"),
            "log10 particles",
            "log10 s/step  |  log10 GB",
            &[
                ("seconds per step", log(&time), RGBColor(200, 60, 40)),
                (
                    "linear from the smallest",
                    log(&linear),
                    RGBColor(120, 120, 120),
                ),
                ("peak memory (GB)", log(&mem_gb), RGBColor(40, 90, 200)),
            ],
        )?;
        println!("wrote {png}");
    }
    Ok(())
}
