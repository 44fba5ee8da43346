//! `codim plot DIR --out stats.png`: kinetic energy, volume and counts per codim over time.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct PlotArgs {
    /// A run's output folder (with stats.jsonl).
    dir: PathBuf,
    /// PNG to write.
    #[arg(long, default_value = "stats.png")]
    out: PathBuf,
}

pub fn run(a: PlotArgs) -> Result<()> {
    let p = a.dir.join("stats.jsonl");
    let text = std::fs::read_to_string(&p)
        .with_context(|| format!("cannot read {} (run `codim run` first)", p.display()))?;
    let series = codim::viz::plot::parse_stats(&text)
        .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
    codim::viz::plot::plot(&series, &a.out, &format!("codim run: {}", a.dir.display()))
        .map_err(|e| anyhow::anyhow!("cannot draw {}: {e}", a.out.display()))?;
    eprintln!("wrote {} ({} steps)", a.out.display(), series.time.len());
    Ok(())
}
