//! `codim validate fluid-polygon`: a Savart sheet whose tension is modulated by a saw-tooth of
//! the yaw angle takes an outline of as many corners as the saw-tooth has periods
//! ([`fluid_polygon`]).

use super::validate_cmd::{refuse, Progress, SkinRelease};
use anyhow::Result;
use clap::Args;
use codim::validate::{fluid_polygon, water_bell};

#[derive(Args)]
pub(super) struct PolygonArgs {
    /// Periods of the saw-tooth over a turn: the corners asked for (≥ 2).
    #[arg(long, default_value_t = 6)]
    corners: usize,
    /// Amplitude of the saw-tooth, in [0, 1).
    #[arg(long, default_value_t = 0.5)]
    amplitude: f64,
    /// Sectors of the measured outline (at least 4 × --corners).
    #[arg(long, default_value_t = 72)]
    bins: usize,
    /// Jet radius a (m).
    #[arg(long, default_value_t = 0.005)]
    jet_radius: f64,
    /// Jet speed U (m/s).
    #[arg(long, default_value_t = 0.2)]
    speed: f64,
    /// Surface tension σ (N/m) before the modulation.
    #[arg(long, default_value_t = 0.03)]
    sigma: f64,
    /// Grid cell Δx (m), also the MLS support h.
    #[arg(long, default_value_t = 1e-3)]
    cell: f64,
    /// Time step (s).
    #[arg(long, default_value_t = 1e-3)]
    dt: f64,
    /// Simulated time (s).
    #[arg(long, default_value_t = 0.3)]
    duration: f64,
    #[command(flatten)]
    release: SkinRelease,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
    /// Write every step's statistics (as `codim run`'s stats.jsonl) into this file.
    #[arg(long)]
    stats: Option<std::path::PathBuf>,
    /// Also draw the measured outline beside the local Savart radius R/k(θ) into this PNG.
    #[arg(long)]
    plot: Option<std::path::PathBuf>,
}

pub(super) fn run(a: PolygonArgs) -> Result<()> {
    let p = fluid_polygon::Params {
        sheet: water_bell::Params {
            jet_radius: a.jet_radius,
            speed: a.speed,
            sigma: a.sigma,
            cell: a.cell,
            dt: a.dt,
            duration: a.duration,
            skin_release: a.release.skin_release,
            ..water_bell::Params::default()
        },
        corners: a.corners,
        amplitude: a.amplitude,
        bins: a.bins,
    };
    let s = &p.sheet;
    refuse(
        &[
            ("--jet-radius", s.jet_radius),
            ("--speed", s.speed),
            ("--sigma", s.sigma),
            ("--cell", s.cell),
            ("--dt", s.dt),
            ("--duration", s.duration),
        ],
        (
            "--jet-radius",
            s.jet_radius,
            s.cell,
            3.0,
            "the jets would not be resolved",
        ),
    )?;
    if a.corners < 2 || a.bins < 4 * a.corners {
        anyhow::bail!(
            "--corners {} and --bins {}: the saw-tooth needs at least 2 periods and the outline at least 4 sectors a period; raise --bins",
            a.corners,
            a.bins
        );
    }
    if !(0.0..1.0).contains(&a.amplitude) {
        anyhow::bail!(
            "--amplitude {} must be in [0, 1) so that the tension stays positive",
            a.amplitude
        );
    }
    let mut pr = Progress::new(a.stats.as_deref())?;
    let r = fluid_polygon::run(&p, &mut |st, n| pr.step(st, n))?;
    pr.finish()?;
    if let Some(png) = &a.plot {
        plot(png, &p, &r)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    print_report(&p, &r);
    Ok(())
}

fn print_report(p: &fluid_polygon::Params, r: &fluid_polygon::Report) {
    let s = &p.sheet;
    println!(
        "fluid polygon: Savart sheet of jets a = {} m at {} m/s, σ = {} N/m times a saw-tooth of {} periods at amplitude {}, Δx = {} m, Δt = {} s, {} s",
        s.jet_radius, s.speed, s.sigma, p.corners, p.amplitude, s.cell, s.dt, s.duration
    );
    match (&r.outline, &r.shape) {
        (Some(o), Some(sh)) => {
            let (lo, hi) = o
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            println!(
                "  outline over the last fifth: {:.2}–{:.2} mm (local Savart radius R/k: {:.2}–{:.2} mm; mean |r/(R/k) − 1| = {:.1}%)",
                1e3 * lo,
                1e3 * hi,
                1e3 * r.savart_radius / (1.0 + p.amplitude),
                1e3 * r.savart_radius / (1.0 - p.amplitude),
                100.0 * r.local_error.unwrap_or(f64::NAN)
            );
            let mean = o.iter().sum::<f64>() / o.len() as f64;
            println!(
                "  {} corners (asked {}); dominant harmonic {} at {:.2} mm ({:.1}% of the mean radius)",
                sh.corners.len(),
                p.corners,
                sh.dominant,
                1e3 * sh.harmonics[sh.dominant.max(1) - 1],
                100.0 * sh.harmonics[sh.dominant.max(1) - 1] / mean
            );
        }
        _ => println!("  the jets spread no sheet over the last fifth"),
    }
    let last = r.samples.last().map_or([0; 4], |s| s.particles);
    println!(
        "  {}; peak kinetic energy {:.3e} J; {:.3e} kg left by the open faces; particles at the end {:?}; {:.3} s per step",
        if r.passed { "passed" } else { "FAILED" },
        r.peak_kinetic_energy,
        r.outflow,
        last,
        r.seconds_per_step
    );
}

/// The outline and the local Savart radius in the sheet's plane (mm), seen along the axis.
fn plot(png: &std::path::Path, p: &fluid_polygon::Params, r: &fluid_polygon::Report) -> Result<()> {
    use codim::viz::plot::RGBColor;
    let closed = |radii: &[f64]| -> Vec<(f64, f64)> {
        (0..=radii.len())
            .map(|b| {
                let b = b % radii.len();
                let d = p.sector_direction(b) * (1e3 * radii[b]);
                (d.x, d.z)
            })
            .collect()
    };
    let mut lines = vec![(
        "local Savart radius R/k(θ)",
        closed(&r.local_radius),
        RGBColor(40, 90, 200),
    )];
    if let Some(o) = &r.outline {
        lines.push((
            "measured outline (99th percentile per 5° sector, last fifth)",
            closed(o),
            RGBColor(200, 60, 40),
        ));
    }
    codim::viz::plot::plot_lines(
        png,
        &format!(
            "Fluid polygon: {} periods at amplitude {}, jets a = {} m at {} m/s, σ = {} N/m, Δx = {} m",
            p.corners, p.amplitude, p.sheet.jet_radius, p.sheet.speed, p.sheet.sigma, p.sheet.cell
        ),
        "x (mm)",
        "z (mm)",
        &lines,
    )
    .map_err(|e| anyhow::anyhow!("{}: {e}", png.display()))
}
