//! `codim validate water-bell-gravity`: one jet on a disc, its sheet closed into a bell by
//! gravity and tension, against the steady sheet's meridian ([`water_bell_gravity`]).

use super::validate_cmd::{refuse, Progress, SkinRelease};
use anyhow::Result;
use clap::Args;
use codim::validate::water_bell_gravity::{self, Ending, Report};

#[derive(Args)]
pub(super) struct BellGravityArgs {
    /// Jet radius a at the nozzle (m).
    #[arg(long, default_value_t = 0.004)]
    jet_radius: f64,
    /// Jet speed U at the nozzle (m/s).
    #[arg(long, default_value_t = 0.3)]
    speed: f64,
    /// Height H of the nozzle above the disc's top face (m).
    #[arg(long, default_value_t = 0.01)]
    height: f64,
    /// Disc radius (m).
    #[arg(long, default_value_t = 0.006)]
    disc_radius: f64,
    /// Disc thickness (m).
    #[arg(long, default_value_t = 0.002)]
    disc_thickness: f64,
    /// Surface tension σ (N/m).
    #[arg(long, default_value_t = 0.03)]
    sigma: f64,
    /// Gravity g (m/s², downward).
    #[arg(long, default_value_t = 9.81)]
    gravity: f64,
    /// Grid cell Δx (m), also the MLS support h.
    #[arg(long, default_value_t = 1e-3)]
    cell: f64,
    /// Particles per cell edge.
    #[arg(long, default_value_t = 3)]
    sampling: usize,
    /// Time step (s).
    #[arg(long, default_value_t = 1e-3)]
    dt: f64,
    /// Simulated time (s).
    #[arg(long, default_value_t = 0.2)]
    duration: f64,
    /// Run without the effect `reseeding`.
    #[arg(long)]
    no_reseeding: bool,
    /// numerics.max_film_courant (inf: unchecked).
    #[arg(long, default_value_t = 1.0)]
    max_film_courant: f64,
    #[command(flatten)]
    release: SkinRelease,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
    /// Write every step's statistics (as `codim run`'s stats.jsonl) into this file.
    #[arg(long)]
    stats: Option<std::path::PathBuf>,
    /// Also draw the bell's measured profile against the meridian into this PNG.
    #[arg(long)]
    plot: Option<std::path::PathBuf>,
}

pub(super) fn run(a: BellGravityArgs) -> Result<()> {
    let p = water_bell_gravity::Params {
        jet_radius: a.jet_radius,
        speed: a.speed,
        height: a.height,
        disc_radius: a.disc_radius,
        disc_thickness: a.disc_thickness,
        sigma: a.sigma,
        gravity: a.gravity,
        cell: a.cell,
        sampling: a.sampling,
        dt: a.dt,
        duration: a.duration,
        reseeding: !a.no_reseeding,
        max_film_courant: a.max_film_courant,
        skin_release: a.release.skin_release,
        ..water_bell_gravity::Params::default()
    };
    refuse(
        &[
            ("--jet-radius", p.jet_radius),
            ("--speed", p.speed),
            ("--height", p.height),
            ("--disc-thickness", p.disc_thickness),
            ("--sigma", p.sigma),
            ("--gravity", p.gravity),
            ("--cell", p.cell),
            ("--dt", p.dt),
            ("--duration", p.duration),
        ],
        (
            "--disc-radius",
            p.disc_radius,
            p.cell,
            3.0,
            "the sheet would leave a disc the grid does not resolve",
        ),
    )?;
    if p.disc_radius <= p.jet_radius {
        anyhow::bail!(
            "--disc-radius {} m is not wider than --jet-radius {} m: the jet would fall past the disc instead of spreading a sheet",
            p.disc_radius,
            p.jet_radius
        );
    }
    let mut pr = Progress::new(a.stats.as_deref())?;
    let r = water_bell_gravity::run(&p, &mut |st, n| pr.step(st, n))?;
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

fn print_report(p: &water_bell_gravity::Params, r: &Report) {
    println!(
        "water bell: jet a = {} m at {} m/s, {} m above a disc of {} m, σ = {} N/m, g = {} m/s², Δx = {} m, sampling {}, Δt = {} s, {} s{}",
        p.jet_radius,
        p.speed,
        p.height,
        p.disc_radius,
        p.sigma,
        p.gravity,
        p.cell,
        p.sampling,
        p.dt,
        p.duration,
        if p.reseeding { "" } else { ", no reseeding" }
    );
    let ((rr, rz), rc) = (r.reference.widest, r.reference.closing);
    let ending = match r.reference.meridian.ending {
        Ending::Closed => "closes",
        Ending::Rim => "ends in a rim (a Savart sheet, no bell)",
        Ending::Open => "neither closes nor ends within 1 m",
    };
    println!(
        "  meridian: widest {:.2} mm at {:.2} mm below the disc; {ending}{}",
        1e3 * rr,
        1e3 * rz,
        rc.map_or(String::new(), |z| format!(
            ", at {:.1} mm below it (r = 2Δx)",
            1e3 * z
        ))
    );
    match r.widest {
        Some((w, z)) => println!(
            "  measured: widest {:.2} mm ({:+.1}%) at {:.2} mm below the disc",
            1e3 * w,
            100.0 * (w / rr - 1.0),
            1e3 * z
        ),
        None => println!("  measured: no liquid below the disc over the last fifth"),
    }
    match (r.closing, rc) {
        (Some(z), Some(zr)) => println!(
            "  measured: closes at {:.1} mm below the disc ({:+.1}%)",
            1e3 * z,
            100.0 * (z / zr - 1.0)
        ),
        (Some(z), None) => println!("  measured: closes at {:.1} mm below the disc", 1e3 * z),
        (None, _) => println!("  measured: does not close within the box"),
    }
    if let (Some(l), Some(m)) = (r.launch, &r.launched) {
        let ((w, z), c) = (m.widest, m.closing);
        println!(
            "  launch: the sheet leaves at {:.2} mm from the axis at {:.3} m/s, {:.1}° below the horizontal (the meridian's: {:.2} mm, {:.3} m/s, 0°); from there the meridian is widest {:.2} mm at {:.2} mm and {}",
            1e3 * l.r,
            l.speed,
            l.angle.to_degrees(),
            1e3 * p.disc_radius,
            p.impact_speed(),
            1e3 * w,
            1e3 * z,
            c.map_or("does not close".to_string(), |c| format!("closes at {:.1} mm", 1e3 * c))
        );
    }
    let last = r.samples.last().map_or([0; 4], |s| s.particles);
    println!(
        "  {:.3e} kg left by the open faces; peak kinetic energy {:.3e} J; at most {} film substeps; particles at the end {:?}; {:.3} s per step",
        r.outflow, r.peak_kinetic_energy, r.most_film_substeps, last, r.seconds_per_step
    );
}

/// The measured profile, the meridian and the meridian from the measured launch, as the bell's
/// section (radius across, height up, mm).
fn plot(png: &std::path::Path, p: &water_bell_gravity::Params, r: &Report) -> Result<()> {
    use codim::viz::plot::RGBColor;
    let mm = |(rr, z): (f64, f64)| (1e3 * rr, -1e3 * z);
    let mut lines = vec![
        (
            "median radius of each slice, last fifth",
            r.profile
                .iter()
                .map(|&(z, rr)| mm((rr, z)))
                .collect::<Vec<_>>(),
            RGBColor(200, 60, 40),
        ),
        (
            "steady sheet's meridian from the disc's edge",
            r.reference
                .meridian
                .points
                .iter()
                .step_by(25)
                .map(|&q| mm(q))
                .collect(),
            RGBColor(40, 90, 200),
        ),
    ];
    if let Some(m) = &r.launched {
        lines.push((
            "meridian from the sheet's measured launch",
            m.meridian
                .points
                .iter()
                .step_by(25)
                .map(|&q| mm(q))
                .collect(),
            RGBColor(40, 150, 60),
        ));
    }
    codim::viz::plot::plot_lines(
        png,
        &format!(
            "Water bell: jet a = {} m at {} m/s on a disc of {} m, σ = {} N/m, g = {} m/s², Δx = {} m",
            p.jet_radius, p.speed, p.disc_radius, p.sigma, p.gravity, p.cell
        ),
        "distance from the axis (mm)",
        "height above the disc's top face (mm)",
        &lines,
    )
    .map_err(|e| anyhow::anyhow!("{}: {e}", png.display()))
}
