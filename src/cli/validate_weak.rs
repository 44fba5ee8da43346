//! `codim validate weak-tension`: a dam break of water with its surface tension and
//! transitions, against the same dam break with its volume alone ([`weak_tension`]).

use super::validate_cmd::Progress;
use anyhow::Result;
use clap::Args;
use codim::scene::{CouplingKind, Transfer};
use codim::validate::weak_tension::{self, Outcome};

#[derive(Args)]
pub(super) struct WeakArgs {
    /// Cells along the box's 1 m sides (half as many along its depth).
    #[arg(long, default_value_t = 32)]
    resolution: usize,
    /// Surface tension σ (N/m).
    #[arg(long, default_value_t = 0.072)]
    sigma: f64,
    /// Particle-grid transfer.
    #[arg(long, value_enum, default_value_t = Transfer::Flip)]
    transfer: Transfer,
    /// Time step (s).
    #[arg(long, default_value_t = 0.01)]
    dt: f64,
    /// Simulated time (s).
    #[arg(long, default_value_t = 2.0)]
    duration: f64,
    /// The tension run's coupling (numerics.coupling).
    #[arg(long, value_enum, default_value_t = CouplingKind::Auto)]
    coupling: CouplingKind,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
    /// Write every step's statistics of both runs (as `codim run`'s stats.jsonl) into this file.
    #[arg(long)]
    stats: Option<std::path::PathBuf>,
    /// Also draw both runs' kinetic energy against time into this PNG.
    #[arg(long)]
    plot: Option<std::path::PathBuf>,
}

pub(super) fn run(a: WeakArgs) -> Result<()> {
    let p = weak_tension::Params {
        resolution: a.resolution,
        sigma: a.sigma,
        transfer: a.transfer,
        dt: a.dt,
        duration: a.duration,
        coupling: a.coupling,
    };
    if let Some(why) = codim::validate::not_positive(&[
        ("--sigma", p.sigma),
        ("--dt", p.dt),
        ("--duration", p.duration),
    ]) {
        anyhow::bail!(why);
    }
    if p.resolution < 8 {
        anyhow::bail!(
            "--resolution {} leaves the column under 4 cells wide; use 8 or more",
            p.resolution
        );
    }
    let mut pr = Progress::new(a.stats.as_deref())?;
    let r = weak_tension::run(&p, &mut |st, n| pr.step(st, n))?;
    pr.finish()?;
    if let Some(png) = &a.plot {
        use codim::viz::plot::RGBColor;
        let tension = format!("with tension and transitions ({})", r.tension.coupling);
        codim::viz::plot::plot_lines(
            png,
            &format!(
                "Weak tension: dam break at {} cells, σ = {} N/m, {}, Δt = {} s",
                p.resolution,
                p.sigma,
                p.transfer.name(),
                p.dt
            ),
            "time (s)",
            "kinetic energy (J)",
            &[
                (
                    "volume only",
                    r.volume.kinetic.clone(),
                    RGBColor(40, 90, 200),
                ),
                (&tension, r.tension.kinetic.clone(), RGBColor(200, 60, 40)),
            ],
        )
        .map_err(|e| anyhow::anyhow!("{}: {e}", png.display()))?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    println!(
        "weak tension: dam break at {} cells, σ = {} N/m, {}, Δt = {} s, {} s; tension run's coupling {}",
        p.resolution,
        p.sigma,
        p.transfer.name(),
        p.dt,
        p.duration,
        r.tension.coupling
    );
    let line = |name: &str, o: &Outcome| {
        println!(
            "  {name}: kinetic peak {:.2} J (step {}), total energy {:.1} → at most {:.1} J, mean volume {:.5} m³, skin {} of {} ({} near air), {:.1} reversals a step, {:.4} s a step",
            o.kinetic_peak,
            o.peak_step,
            o.energy_start,
            o.energy_largest,
            o.volume_mean,
            o.skin,
            o.particles,
            o.skin_near_air,
            o.reversals_per_step,
            o.seconds_per_step
        );
    };
    line("volume only ", &r.volume);
    line("with tension", &r.tension);
    println!(
        "  peak {:+.2}% (5% asked), volume {:+.2}% (2%), cost {:.2}× (3×): {}",
        100.0 * r.peak_error,
        100.0 * r.volume_error,
        r.cost_ratio,
        if r.passed { "passed" } else { "FAILED" }
    );
    for why in &r.failed {
        println!("  not met: {why}");
    }
    Ok(())
}
