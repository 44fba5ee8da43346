//! Plots of a run's `stats.jsonl`: kinetic energy, volume estimate, and particle counts per
//! codimension against simulated time.

use plotters::prelude::*;
pub use plotters::style::RGBColor;
use std::path::Path;

/// The series read from `stats.jsonl`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Time (s).
    pub time: Vec<f64>,
    /// Kinetic energy (J).
    pub kinetic_energy: Vec<f64>,
    /// Volume estimate (m³).
    pub volume: Vec<f64>,
    /// Particles per codim 0..=3.
    pub counts: [Vec<f64>; 4],
}

/// Parse `stats.jsonl` text; a bad line is reported by number, except a last line without
/// its newline (a run killed while appending), which is skipped.
///
/// # Errors
/// A message naming the first bad line.
pub fn parse_stats(text: &str) -> Result<Series, String> {
    let mut s = Series::default();
    let lines: Vec<&str> = text.lines().collect();
    let cut_short = !text.ends_with('\n');
    for (i, line) in lines.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let v: serde_json::Value = match serde_json::from_str(line) {
            Ok(v) => v,
            Err(_) if cut_short && i + 1 == lines.len() => break,
            Err(e) => return Err(format!("line {}: {e}", i + 1)),
        };
        let num = |k: &str| {
            v.get(k)
                .and_then(|x| x.as_f64())
                .ok_or_else(|| format!("line {}: no number `{k}`", i + 1))
        };
        s.time.push(num("time")?);
        s.kinetic_energy.push(num("kinetic_energy")?);
        s.volume.push(num("volume")?);
        let counts = v
            .get("particles")
            .and_then(|x| x.as_array())
            .ok_or_else(|| format!("line {}: no `particles` array", i + 1))?;
        for c in 0..4 {
            s.counts[c].push(counts.get(c).and_then(|x| x.as_f64()).unwrap_or(0.0));
        }
    }
    if s.time.is_empty() {
        return Err("no steps recorded".into());
    }
    Ok(s)
}

fn range(v: &[f64]) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !(hi > lo) {
        let pad = lo.abs().max(1e-12) * 0.05;
        (lo - pad, hi + pad)
    } else {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    }
}

/// Draw the three panels into a PNG at `out`.
///
/// # Errors
/// A message from the drawing backend.
pub fn plot(series: &Series, out: &Path, title: &str) -> Result<(), String> {
    to_png(out, (1000, 1000), |root| panels(series, title, root))
}

/// Draw into a `size` pixel buffer with `draw`, then write it as a PNG at `out`.
fn to_png(
    out: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Area<'_>) -> Result<(), String>,
) -> Result<(), String> {
    let mut buf = vec![0u8; 3 * size.0 as usize * size.1 as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        draw(&root)?;
        root.present().map_err(|e| e.to_string())?;
    }
    super::png::write_rgb(out, size.0, size.1, &buf).map_err(|e| e.to_string())
}

/// A drawing area of the pixel buffer.
type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// The three panels of [`plot`].
fn panels(series: &Series, title: &str, root: &Area<'_>) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let root = root
        .titled(title, ("sans-serif", 24))
        .map_err(|e| e.to_string())?;
    let panels = root.split_evenly((3, 1));
    let t = &series.time;
    let (t0, t1) = range(t);
    let draw = |area: &Area<'_>,
                caption: &str,
                ylabel: &str,
                lines: &[(&str, &Vec<f64>, RGBColor)]|
     -> Result<(), String> {
        let all: Vec<f64> = lines
            .iter()
            .flat_map(|(_, v, _)| v.iter().copied())
            .collect();
        let (y0, y1) = range(&all);
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(80)
            .build_cartesian_2d(t0..t1, y0..y1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(ylabel)
            .y_label_formatter(&|v| format!("{v:.3e}"))
            .draw()
            .map_err(|e| e.to_string())?;
        for (name, v, colour) in lines {
            let c = *colour;
            chart
                .draw_series(LineSeries::new(
                    t.iter().copied().zip(v.iter().copied()),
                    c.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?
                .label(*name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
        Ok(())
    };
    draw(
        &panels[0],
        "kinetic energy",
        "J",
        &[(
            "kinetic energy",
            &series.kinetic_energy,
            RGBColor(200, 60, 40),
        )],
    )?;
    draw(
        &panels[1],
        "volume estimate",
        "m³",
        &[("volume", &series.volume, RGBColor(40, 90, 200))],
    )?;
    let names = ["codim 0", "codim 1", "codim 2", "codim 3"];
    let colours = [
        RGBColor(60, 120, 220),
        RGBColor(245, 150, 40),
        RGBColor(220, 50, 50),
        RGBColor(70, 190, 90),
    ];
    let lines: Vec<(&str, &Vec<f64>, RGBColor)> = (0..4)
        .filter(|&c| series.counts[c].iter().any(|v| *v > 0.0))
        .map(|c| (names[c], &series.counts[c], colours[c]))
        .collect();
    draw(&panels[2], "particles per codimension", "count", &lines)
}

/// A line series for [`plot_lines`]: name, `(x, y)` points, colour.
pub type Line<'a> = (&'a str, Vec<(f64, f64)>, RGBColor);

/// One panel of line series (e.g. a validation's signal beside its exact answer) into a PNG.
///
/// # Errors
/// A message from the drawing backend, or no points.
pub fn plot_lines(
    out: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    lines: &[Line<'_>],
) -> Result<(), String> {
    let xs: Vec<f64> = lines.iter().flat_map(|l| l.1.iter().map(|p| p.0)).collect();
    let ys: Vec<f64> = lines.iter().flat_map(|l| l.1.iter().map(|p| p.1)).collect();
    if xs.is_empty() {
        return Err("nothing to plot".into());
    }
    let (x0, x1) = range(&xs);
    let (y0, y1) = range(&ys);
    to_png(out, (1000, 500), |root| {
        line_panel(root, title, xlabel, ylabel, lines, (x0, x1, y0, y1))
    })
}

/// The panel of [`plot_lines`] over the box `(x0, x1, y0, y1)`.
fn line_panel(
    root: &Area<'_>,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    lines: &[Line<'_>],
    (x0, x1, y0, y1): (f64, f64, f64, f64),
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(xlabel)
        .y_desc(ylabel)
        .y_label_formatter(&|v| {
            // Plain numbers where the axis spans ordinary magnitudes, with as many decimals
            // as tell ticks a tenth of the span apart; exponents otherwise.
            if (1e-2..1e4).contains(&y0.abs().max(y1.abs())) {
                let decimals = (-((y1 - y0) / 10.0).log10()).ceil().clamp(0.0, 4.0) as usize;
                format!("{v:.decimals$}")
            } else {
                format!("{v:.2e}")
            }
        })
        .draw()
        .map_err(|e| e.to_string())?;
    // A series without a name draws no legend entry (e.g. ticks beside a named curve).
    for (name, pts, colour) in lines {
        let c = *colour;
        let series = chart
            .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))
            .map_err(|e| e.to_string())?;
        if !name.is_empty() {
            series.label(*name).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
            });
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}
