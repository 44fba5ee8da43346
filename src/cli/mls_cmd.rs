//! `codim mls`: normals, mean-curvature vectors and Laplace–Beltrami of every scalar
//! property of a PLY point cloud.

use anyhow::{bail, Context, Result};
use clap::Args;
use codim::io::ply;
use codim::mls::{build_dyn, BasisKind, Cloud, MetricTerms, OperatorConfig, WeightKind};
use codim::neighbors::SearchKind;
use codim::particles::Codim;
use nalgebra::Vector3;
use std::path::PathBuf;

#[derive(Args)]
pub struct MlsArgs {
    /// Input PLY (ASCII or binary): `x y z` plus any scalar vertex properties.
    #[arg(long)]
    input: PathBuf,
    /// Output PLY (binary little-endian).
    #[arg(long)]
    output: PathBuf,
    /// Codimension of the cloud: 1 (surface) or 2 (curve).
    #[arg(long, default_value_t = 1)]
    codim: usize,
    /// MLS support radius h, in the cloud's length units (aim for 20–80 neighbours).
    #[arg(long)]
    h: f64,
    /// Polynomial basis.
    #[arg(long, value_enum, default_value_t = BasisKind::Quadratic)]
    basis: BasisKind,
    /// MLS weight.
    #[arg(long, value_enum, default_value_t = WeightKind::Paper)]
    weight: WeightKind,
    /// Metric terms (full: exact for quadratics; dropped: the paper's).
    #[arg(long, value_enum, default_value_t = MetricTerms::Full)]
    metric: MetricTerms,
    /// Frame refinements.
    #[arg(long, default_value_t = 0)]
    refine: usize,
}

pub fn run(a: MlsArgs) -> Result<()> {
    if a.codim != 1 && a.codim != 2 {
        bail!(
            "--codim {} is not supported: use 1 (surface) or 2 (curve)",
            a.codim
        );
    }
    if !(a.h.is_finite() && a.h > 0.0) {
        bail!("--h {} must be a positive length", a.h);
    }
    let cloud_in = ply::read(&a.input)?;
    let x: Vec<Vector3<f64>> = cloud_in
        .positions
        .iter()
        .map(|p| Vector3::from(*p))
        .collect();
    let codim = vec![Codim::from_value(a.codim).context("codim")?; x.len()];
    let fixed = vec![false; x.len()];
    let cloud = Cloud::from_parts(&x, &codim, &fixed, a.h, SearchKind::CellGrid)?;
    let config = OperatorConfig {
        metric: a.metric,
        refine: a.refine,
        orient: true,
        ..OperatorConfig::default()
    };
    let set = build_dyn(&cloud, a.codim, a.basis, a.weight, config)?;
    let report = set.report();
    eprintln!(
        "codim mls: {} points, {:.1} neighbours/point at h = {}, fits {:?}",
        x.len(),
        cloud.neighbors.mean_count(),
        a.h,
        report.counts
    );
    let fallback: usize = report
        .counts
        .iter()
        .filter(|(k, _)| !k.starts_with("full"))
        .map(|(_, v)| v)
        .sum();
    if fallback > 0 {
        eprintln!("  warning: {fallback} points used a fallback fit (too few or degenerate neighbours); raise --h to cover them");
    }
    let k = set.mean_curvature_vectors(&x);
    let mut out = ply::PointCloud {
        positions: cloud_in.positions.clone(),
        scalars: cloud_in.scalars.clone(),
    };
    // Normal: the fitted normal for surfaces; for curves, the PCA normal b2 (the fitted
    // tangent goes to t*).
    let normals: Vec<Vector3<f64>> = if a.codim == 1 {
        set.directions()
    } else {
        set.stencils.iter().map(|s| s.frame.axis(1)).collect()
    };
    for (c, name) in ["nx", "ny", "nz"].iter().enumerate() {
        out.scalars
            .push((name.to_string(), normals.iter().map(|v| v[c]).collect()));
    }
    if a.codim == 2 {
        let t = set.directions();
        for (c, name) in ["tx", "ty", "tz"].iter().enumerate() {
            out.scalars
                .push((name.to_string(), t.iter().map(|v| v[c]).collect()));
        }
    }
    for (c, name) in ["kx", "ky", "kz"].iter().enumerate() {
        out.scalars
            .push((name.to_string(), k.iter().map(|v| v[c]).collect()));
    }
    for (name, vals) in &cloud_in.scalars {
        out.scalars
            .push((format!("lap_{name}"), set.laplacian(vals)));
    }
    ply::write(&a.output, &out)?;
    eprintln!("  wrote {}", a.output.display());
    Ok(())
}
