//! `codim gallery`: write test matrices as MatrixMarket.

use anyhow::{ensure, Result};
use clap::{Args, ValueEnum};
use codim::io::mtx;
use codim::solver::gallery;
use std::path::PathBuf;

#[derive(Clone, Copy, ValueEnum)]
enum Kind {
    /// 3-D 7-point Poisson (SPD), n³ rows.
    Poisson,
    /// 3-D convection–diffusion with central differences (non-symmetric), n³ rows.
    Convdiff,
}

#[derive(Args)]
pub struct GalleryArgs {
    /// Which matrix.
    #[arg(value_enum)]
    kind: Kind,
    /// Grid cells per side.
    #[arg(long)]
    n: usize,
    /// Convection coefficient c of `convdiff` (cell Péclet number c/2).
    #[arg(long, default_value_t = 1.0)]
    c: f64,
    /// Output .mtx file.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(a: GalleryArgs) -> Result<()> {
    ensure!(a.n >= 1 && a.n <= 1000, "--n {} must be in 1..=1000", a.n);
    let m = match a.kind {
        Kind::Poisson => gallery::poisson3d(a.n),
        Kind::Convdiff => gallery::convection_diffusion3d(a.n, a.c),
    };
    mtx::write_matrix(&a.out, &m.to_sprs())?;
    eprintln!(
        "wrote {} ({} rows, {} non-zeros)",
        a.out.display(),
        m.nrows(),
        m.nnz()
    );
    Ok(())
}
