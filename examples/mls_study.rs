//! What MLS accuracy costs in time (DEVELOPERS.md demand 1): error against wall time over
//! particle count, basis degree, support radius and weight, for sphere diffusion and for the
//! sphere's mean curvature. Prints markdown tables and writes a PNG plot.
//!
//! ```text
//! cargo run --release --example mls_study                # full study → docs/accuracy/
//! cargo run --release --example mls_study -- --short     # CI smoke run → a temp folder
//! ```

use codim::integrate::{IntegrateError, Integrator};
use codim::mls::{build_dyn, BasisKind, Cloud, MetricTerms, OperatorConfig, WeightKind};
use codim::neighbors::SearchKind;
use codim::particles::{Codim, Particles};
use codim::sampling::{fibonacci_sphere, sphere_h_for_neighbours};
use codim::validate::sphere_diffusion::{self, Error, Params};
use nalgebra::Vector3;
use plotters::prelude::*;
use std::path::PathBuf;
use std::time::Instant;

struct Row {
    n: usize,
    k: f64,
    h: f64,
    basis: BasisKind,
    weight: WeightKind,
    integrator: Integrator,
    diff_err: f64,
    diff_time: f64,
    curv_err: f64,
    curv_time: f64,
}

fn curvature(n: usize, h: f64, basis: BasisKind, weight: WeightKind) -> (f64, f64) {
    let x = fibonacci_sphere(n, 1.0, Vector3::zeros());
    let p = Particles::from_positions(&x, Codim::Sheet);
    let t = Instant::now();
    let cloud = Cloud::new(&p, h, SearchKind::CellGrid).expect("valid h");
    let cfg = OperatorConfig {
        orient: false,
        ..OperatorConfig::default()
    };
    let set = build_dyn(&cloud, 1, basis, weight, cfg).expect("non-empty");
    let k = set.mean_curvature_vectors(&x);
    let secs = t.elapsed().as_secs_f64();
    let err = k
        .iter()
        .zip(&x)
        .map(|(k, x)| (k + 2.0 * x).norm() / 2.0)
        .fold(0.0, f64::max);
    (err, secs)
}

/// Spatial error and time with RK4, else Crank–Nicolson; NaN error where even Crank–Nicolson's
/// step map grows (the operator has eigenvalues with positive real part).
fn diffusion(n: usize, h: f64, basis: BasisKind, weight: WeightKind) -> (f64, f64, Integrator) {
    let mut last = Integrator::Rk4;
    for integrator in [Integrator::Rk4, Integrator::CrankNicolson] {
        last = integrator;
        let p = Params {
            particles: n,
            h,
            basis,
            weight,
            metric: MetricTerms::Full,
            integrator,
            ..Params::default()
        };
        match sphere_diffusion::run(&p) {
            Ok(r) => return (r.spatial.max, r.build_seconds + r.step_seconds, integrator),
            Err(Error::Integrate(IntegrateError::Unstable { growth, .. })) => {
                eprintln!("  {integrator:?} unstable for N {n} h {h:.4} {basis:?} {weight:?}: growth {growth:.5}");
                continue;
            }
            Err(e) => panic!("{e}"),
        }
    }
    (f64::NAN, f64::NAN, last)
}

fn order(rows: &[&Row], f: impl Fn(&Row) -> f64) -> f64 {
    // Least-squares slope of log(err) against log(h).
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| f(r).is_finite())
        .map(|r| (r.h.ln(), f(r).max(1e-16).ln()))
        .collect();
    if pts.len() < 2 {
        return f64::NAN;
    }
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

fn write_csv(path: &std::path::Path, rows: &[Row]) -> std::io::Result<()> {
    let mut s = String::from("n,neighbours,h,basis,weight,integrator,diffusion_err,diffusion_s,curvature_err,curvature_s\n");
    for r in rows {
        s += &format!(
            "{},{},{},{:?},{:?},{:?},{:e},{},{:e},{}\n",
            r.n,
            r.k,
            r.h,
            r.basis,
            r.weight,
            r.integrator,
            r.diff_err,
            r.diff_time,
            r.curv_err,
            r.curv_time
        );
    }
    std::fs::write(path, s)
}

fn read_csv(path: &str) -> Vec<Row> {
    let text = std::fs::read_to_string(path).expect("read csv");
    let basis = |s: &str| match s {
        "Quadratic" => BasisKind::Quadratic,
        "Cubic" => BasisKind::Cubic,
        "Quartic" => BasisKind::Quartic,
        _ => BasisKind::Linear,
    };
    let integ = |s: &str| {
        if s == "Rk4" {
            Integrator::Rk4
        } else {
            Integrator::CrankNicolson
        }
    };
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let num = |i: usize| f[i].parse::<f64>().unwrap_or(f64::NAN);
            Row {
                n: f[0].parse().expect("n"),
                k: num(1),
                h: num(2),
                basis: basis(f[3]),
                weight: WeightKind::Paper,
                integrator: integ(f[5]),
                diff_err: num(6),
                diff_time: num(7),
                curv_err: num(8),
                curv_time: num(9),
            }
        })
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--plot-from") {
        // Redraw the plot from a saved table without rerunning the study.
        let rows = read_csv(&args[i + 1]);
        let mut ks: Vec<f64> = rows.iter().map(|r| r.k).collect();
        ks.dedup();
        ks.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
        ks.dedup();
        let bases = vec![BasisKind::Quadratic, BasisKind::Cubic, BasisKind::Quartic];
        plot(
            std::path::Path::new("docs/accuracy/mls.png"),
            &rows,
            &ks,
            &bases,
        )
        .expect("plot");
        return;
    }
    let short = args.iter().any(|a| a == "--short");
    let (ns, ks, bases): (Vec<usize>, Vec<f64>, Vec<BasisKind>) = if short {
        (
            vec![2_000, 8_000],
            vec![40.0],
            vec![BasisKind::Quadratic, BasisKind::Quartic],
        )
    } else {
        (
            vec![2_000, 8_000, 30_000, 120_000],
            vec![30.0, 75.0],
            vec![BasisKind::Quadratic, BasisKind::Cubic, BasisKind::Quartic],
        )
    };
    let out_dir = if short {
        std::env::temp_dir().join("codim-mls-study")
    } else {
        PathBuf::from("docs/accuracy")
    };
    std::fs::create_dir_all(&out_dir).expect("create output folder");
    let threads = rayon::current_num_threads();
    let mut rows = Vec::new();
    for &k in &ks {
        for &basis in &bases {
            for &n in &ns {
                let h = sphere_h_for_neighbours(n, 1.0, k);
                let weight = WeightKind::Paper;
                let (diff_err, diff_time, integrator) = diffusion(n, h, basis, weight);
                let (curv_err, curv_time) = curvature(n, h, basis, weight);
                eprintln!("N {n:>6} k {k:>3} h {h:.4} {basis:?}: diffusion {diff_err:.2e} ({diff_time:.2} s, {integrator:?}), curvature {curv_err:.2e} ({curv_time:.2} s)");
                rows.push(Row {
                    n,
                    k,
                    h,
                    basis,
                    weight,
                    integrator,
                    diff_err,
                    diff_time,
                    curv_err,
                    curv_time,
                });
            }
        }
    }
    // Weight × degree at the paper's setting.
    let mut wrows = Vec::new();
    let (wn, wh) = if short { (4_000, 0.2) } else { (30_000, 0.1) };
    for weight in [
        WeightKind::Paper,
        WeightKind::Wendland,
        WeightKind::Cubic,
        WeightKind::Gaussian,
    ] {
        for &basis in &bases {
            let (diff_err, diff_time, integrator) = diffusion(wn, wh, basis, weight);
            let (curv_err, curv_time) = curvature(wn, wh, basis, weight);
            wrows.push(Row {
                n: wn,
                k: 0.0,
                h: wh,
                basis,
                weight,
                integrator,
                diff_err,
                diff_time,
                curv_err,
                curv_time,
            });
        }
    }

    println!("Measured with `cargo run --release --example mls_study` on {threads} threads.\n");
    println!("### Error and wall time against particle count, support and degree (paper weight, full metric)\n");
    println!("Sphere diffusion: spatial max error at t = 0.5 (Δt = 1e-3; RK4, or Crank–Nicolson where RK4 is unstable); time = operator build + stepping.");
    println!("Curvature: max |∇²x + 2n| / 2 on the unit sphere; time = neighbour search + fits.\n");
    println!("| N | neighbours | h | basis | integrator | diffusion max err | diffusion s | curvature max rel err | curvature s |");
    println!("|---:|---:|---:|---|---|---:|---:|---:|---:|");
    for r in &rows {
        println!(
            "| {} | {:.0} | {:.4} | {:?} | {:?} | {:.2e} | {:.2} | {:.2e} | {:.3} |",
            r.n, r.k, r.h, r.basis, r.integrator, r.diff_err, r.diff_time, r.curv_err, r.curv_time
        );
    }
    println!("\n### Observed convergence orders (slope of log error against log h at fixed neighbour count)\n");
    println!("| neighbours | basis | diffusion order | curvature order |");
    println!("|---:|---|---:|---:|");
    for &k in &ks {
        for &basis in &bases {
            let sel: Vec<&Row> = rows
                .iter()
                .filter(|r| r.k == k && r.basis == basis)
                .collect();
            println!(
                "| {:.0} | {:?} | {:.2} | {:.2} |",
                k,
                basis,
                order(&sel, |r| r.diff_err),
                order(&sel, |r| r.curv_err)
            );
        }
    }
    println!("\n### Weight × basis at N = {wn}, h = {wh}\n");
    println!("| weight | basis | integrator | diffusion max err | diffusion s | curvature max rel err | curvature s |");
    println!("|---|---|---|---:|---:|---:|---:|");
    for r in &wrows {
        println!(
            "| {:?} | {:?} | {:?} | {:.2e} | {:.2} | {:.2e} | {:.3} |",
            r.weight, r.basis, r.integrator, r.diff_err, r.diff_time, r.curv_err, r.curv_time
        );
    }
    write_csv(&out_dir.join("mls.csv"), &rows).expect("write csv");
    let png = out_dir.join("mls.png");
    plot(&png, &rows, &ks, &bases).expect("plot");
    eprintln!("wrote {}", png.display());
}

fn plot(
    path: &std::path::Path,
    rows: &[Row],
    ks: &[f64],
    bases: &[BasisKind],
) -> Result<(), Box<dyn std::error::Error>> {
    let (w, h) = (1400u32, 600u32);
    let mut buf = vec![0u8; 3 * (w * h) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let panels = root.split_evenly((1, 2));
        let colors = [RED, BLUE, GREEN, MAGENTA];
        for (pi, (panel, title)) in panels
            .iter()
            .zip([
                "sphere diffusion: spatial max error",
                "mean curvature: max relative error",
            ])
            .enumerate()
        {
            let get = |r: &Row| {
                if pi == 0 {
                    (r.diff_time, r.diff_err)
                } else {
                    (r.curv_time, r.curv_err)
                }
            };
            let ok = |r: &&Row| get(r).1.is_finite();
            let (tmin, tmax) = rows
                .iter()
                .filter(ok)
                .map(|r| get(r).0)
                .fold((f64::MAX, 0.0f64), |a, t| (a.0.min(t), a.1.max(t)));
            let (emin, emax) = rows
                .iter()
                .filter(ok)
                .map(|r| get(r).1)
                .fold((f64::MAX, 0.0f64), |a, e| (a.0.min(e), a.1.max(e)));
            let mut chart = ChartBuilder::on(panel)
                .caption(title, ("sans-serif", 22))
                .margin(15)
                .x_label_area_size(45)
                .y_label_area_size(70)
                .build_cartesian_2d(
                    (tmin * 0.7..tmax * 1.4).log_scale(),
                    (emin * 0.5..emax * 2.0).log_scale(),
                )?;
            chart
                .configure_mesh()
                .x_desc("wall time (s)")
                .y_desc("error")
                .x_label_formatter(&|v| format!("{v:.2}"))
                .y_label_formatter(&|v| format!("{v:.0e}"))
                .draw()?;
            for (bi, &basis) in bases.iter().enumerate() {
                for (ki, &k) in ks.iter().enumerate() {
                    let pts: Vec<(f64, f64)> = rows
                        .iter()
                        .filter(|r| r.basis == basis && r.k == k)
                        .filter(ok)
                        .map(get)
                        .collect();
                    let c = colors[bi % colors.len()];
                    let style = if ki == 0 {
                        c.stroke_width(2)
                    } else {
                        c.mix(0.5).stroke_width(2)
                    };
                    chart
                        .draw_series(LineSeries::new(pts.clone(), style))?
                        .label(format!("{basis:?}, {k:.0} neighbours"))
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                    if ki == 0 {
                        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))?;
                    } else {
                        chart.draw_series(
                            pts.iter()
                                .map(|&p| TriangleMarker::new(p, 5, c.mix(0.5).filled())),
                        )?;
                    }
                }
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()?;
        }
        root.present()?;
    }
    codim::viz::png::write_rgb(path, w, h, &buf)?;
    Ok(())
}
