//! `codim mls`: placeholder replaced below.
use anyhow::Result;
use clap::Args;
#[derive(Args)]
pub struct MlsArgs {}
pub fn run(_a: MlsArgs) -> Result<()> {
    Ok(())
}
