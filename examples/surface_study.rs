//! What surface-tension accuracy costs: the
//! Rayleigh oscillation of a droplet (R = 0.0128 m, σ = 0.03 N/m, ε = 0.05, zero gravity;
//! exact period 0.587 s) against resolution, time step, solver tolerance and transfer —
//! period error, amplitude lost per period and volume drift beside wall time per step — and
//! the Young–Laplace pressure error against resolution. Prints markdown.
//!
//! ```text
//! cargo run --release --example surface_study
//! cargo run --release --example surface_study -- --short
//! ```

use codim::validate::droplet::{self, DropletParams};

fn pct(v: Option<f64>) -> String {
    v.map_or("–".into(), |e| format!("{:+.1}%", 100.0 * e))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let short = std::env::args().any(|a| a == "--short");
    let threads = rayon::current_num_threads();
    println!("Measured with `cargo run --release --example surface_study` on {threads} threads.\n");
    let base = DropletParams {
        duration: if short { 0.06 } else { 1.8 },
        ..DropletParams::default()
    };
    let res = if short { vec![8] } else { vec![16, 24, 32] };
    println!("## Young–Laplace (0.3 s at rest; pressure within R/2 of the centre)\n");
    println!("| cells across | R / Δx | free surface | particles | pressure error | final max speed (m/s) | s/step |");
    println!("|---|---|---|---|---|---|---|");
    for (&r, ghost) in res.iter().flat_map(|r| [(r, true), (r, false)]) {
        let p = DropletParams {
            resolution: r,
            epsilon: 0.0,
            duration: if short { 0.03 } else { 0.3 },
            ghost_fluid: ghost,
            ..base.clone()
        };
        let y = droplet::young_laplace(&p)?;
        println!(
            "| {r} | {:.0} | {} | {} | {:+.2}% | {:.2e} | {:.3} |",
            r as f64 / 4.0,
            if ghost { "ghost fluid" } else { "cell" },
            y.particles,
            100.0 * y.relative_error,
            y.final_max_speed,
            y.seconds_per_step
        );
    }
    println!(
        "\n## Rayleigh oscillation ({} s; exact period {:.4} s)\n",
        base.duration,
        base.rayleigh_period()
    );
    println!("| cells across | Δt (s) | tolerance | transfer | free surface | particles | period | period error | amplitude lost / period | volume drift | s/step |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    // 32 cells across costs 0.7 s/step here (600 steps): run it alone with
    // `codim validate rayleigh-oscillation --resolution 32`.
    let mut cases: Vec<DropletParams> = res
        .iter()
        .filter(|&&r| r <= 24)
        .map(|&r| DropletParams {
            resolution: r,
            ..base.clone()
        })
        .collect();
    let mid = if short { 8 } else { 24 };
    let at = |f: &dyn Fn(&mut DropletParams)| {
        let mut p = DropletParams {
            resolution: mid,
            ..base.clone()
        };
        f(&mut p);
        p
    };
    cases.push(at(&|p| p.dt = 0.0015));
    cases.push(at(&|p| p.dt = 0.006));
    cases.push(at(&|p| p.tolerance = 1e-6));
    cases.push(at(&|p| p.transfer = codim::scene::Transfer::Apic));
    cases.push(at(&|p| p.ghost_fluid = false));
    cases.push(at(&|p| p.skin_pic_ratio = 0.5));
    for p in &cases {
        let fs = if p.ghost_fluid { "ghost fluid" } else { "cell" };
        let transfer = if p.skin_pic_ratio < 1.0 {
            format!("{}, skin PIC {}", p.transfer.name(), p.skin_pic_ratio)
        } else {
            p.transfer.name().to_string()
        };
        let r = match droplet::rayleigh(p) {
            Ok(r) => r,
            Err(e) => {
                println!(
                    "| {} | {} | {:.0e} | {transfer} | {fs} | – | stopped: {e} | | | | |",
                    p.resolution, p.dt, p.tolerance
                );
                continue;
            }
        };
        println!(
            "| {} | {} | {:.0e} | {transfer} | {fs} | {} | {} | {} | {} | {:+.2}% | {:.3} |",
            p.resolution,
            p.dt,
            p.tolerance,
            r.particles,
            r.measured_period.map_or("–".into(), |t| format!("{t:.4}")),
            pct(r.relative_error),
            r.amplitude_loss_per_period
                .map_or("–".into(), |l| format!("{:.1}%", 100.0 * l)),
            100.0 * r.volume_drift,
            r.seconds_per_step
        );
    }
    Ok(())
}
