//! `codim validate NAME`.

use anyhow::Result;
use clap::{Args, Subcommand};
use codim::integrate::Integrator;
use codim::mls::{BasisKind, MetricTerms, WeightKind};
use codim::validate::sphere_diffusion;

#[derive(Args)]
pub struct ValidateArgs {
    #[command(subcommand)]
    which: Which,
}

#[derive(Subcommand)]
enum Which {
    /// Diffusion of cos φ on the unit sphere (SPEC §11), against e^{−2t} cos φ.
    SphereDiffusion(SphereArgs),
}

#[derive(Args)]
struct SphereArgs {
    /// Number of particles on the unit sphere.
    #[arg(long, default_value_t = 30_000)]
    particles: usize,
    /// MLS support radius h (on the unit sphere).
    #[arg(long, default_value_t = 0.1)]
    h: f64,
    /// Time step (s).
    #[arg(long, default_value_t = 1e-3)]
    dt: f64,
    /// End time (s).
    #[arg(long, default_value_t = 0.5)]
    t_end: f64,
    /// Polynomial basis.
    #[arg(long, value_enum, default_value_t = BasisKind::Quadratic)]
    basis: BasisKind,
    /// MLS weight.
    #[arg(long, value_enum, default_value_t = WeightKind::Paper)]
    weight: WeightKind,
    /// Metric terms of the Laplace–Beltrami (paper: dropped).
    #[arg(long, value_enum, default_value_t = MetricTerms::Dropped)]
    metric: MetricTerms,
    /// Frame refinements (0 = the paper's PCA frame).
    #[arg(long, default_value_t = 0)]
    refine: usize,
    /// Time integrator.
    #[arg(long, value_enum, default_value_t = Integrator::ForwardEuler)]
    integrator: Integrator,
    /// Skip the a-priori stability estimate (blow-up is still detected while stepping).
    #[arg(long)]
    skip_stability_check: bool,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(a: ValidateArgs) -> Result<()> {
    match a.which {
        Which::SphereDiffusion(s) => {
            let p = sphere_diffusion::Params {
                particles: s.particles,
                h: s.h,
                dt: s.dt,
                t_end: s.t_end,
                basis: s.basis,
                weight: s.weight,
                metric: s.metric,
                refine: s.refine,
                integrator: s.integrator,
                skip_stability_check: s.skip_stability_check,
            };
            let r = sphere_diffusion::run(&p)?;
            if s.json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                println!("sphere diffusion: N = {}, h = {}, dt = {}, t = {}, {} steps, {:.1} neighbours/particle",
                    p.particles, p.h, p.dt, p.t_end, r.steps, r.mean_neighbors);
                println!(
                    "  basis {:?}, weight {:?}, metric {:?}, refine {}, integrator {:?}",
                    p.basis, p.weight, p.metric, p.refine, p.integrator
                );
                println!("  {:<10} {:>12} {:>12}", "error", "max", "L1 (mean)");
                for (n, e) in [
                    ("total", r.total),
                    ("spatial", r.spatial),
                    ("temporal", r.temporal),
                ] {
                    println!("  {:<10} {:>12.3e} {:>12.3e}", n, e.max, e.l1);
                }
                if let Some(g) = r.growth {
                    println!("  step-map growth estimate {g:.6} (stable if <= 1)");
                }
                println!("  fits: {:?}", r.fits);
                println!(
                    "  wall time: operator build {:.3} s, stepping {:.3} s",
                    r.build_seconds, r.step_seconds
                );
                if r.solver_iterations > 0 {
                    println!(
                        "  implicit solves: {} BiCGSTAB iterations in all",
                        r.solver_iterations
                    );
                }
            }
            Ok(())
        }
    }
}
