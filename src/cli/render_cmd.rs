//! `codim render DIR [--frame N] --out f.png`: particle splats coloured by codim.

use anyhow::{bail, Context, Result};
use clap::Args;
use codim::viz::render::{render, Camera};
use nalgebra::Vector3;
use std::path::PathBuf;

#[derive(Args)]
pub struct RenderArgs {
    /// A run's output folder.
    dir: PathBuf,
    /// Frame to draw (default: the last one).
    #[arg(long)]
    frame: Option<u64>,
    /// PNG to write.
    #[arg(long, default_value = "frame.png")]
    out: PathBuf,
    /// Image size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "960x720")]
    size: String,
    /// Camera position x,y,z (m); default: framing the domain.
    #[arg(long, value_parser = parse_vec, allow_hyphen_values = true)]
    eye: Option<Vector3<f64>>,
    /// Point the camera looks at x,y,z (m); default: the domain's centre.
    #[arg(long, value_parser = parse_vec, allow_hyphen_values = true)]
    target: Option<Vector3<f64>>,
    /// Up direction x,y,z; default: against gravity.
    #[arg(long, value_parser = parse_vec, allow_hyphen_values = true)]
    up: Option<Vector3<f64>>,
    /// Vertical field of view (degrees).
    #[arg(long)]
    fov: Option<f64>,
}

fn parse_vec(s: &str) -> Result<Vector3<f64>, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("`{s}`: {e}; write x,y,z"))?;
    if v.len() != 3 || v.iter().any(|c| !c.is_finite()) {
        return Err(format!("`{s}`: write three finite numbers x,y,z"));
    }
    Ok(Vector3::new(v[0], v[1], v[2]))
}

fn last_frame(dir: &std::path::Path) -> Option<u64> {
    std::fs::read_dir(dir)
        .ok()?
        .flatten()
        .filter_map(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            n.strip_prefix("frame_")?.strip_suffix(".ply")?.parse().ok()
        })
        .max()
}

pub fn run(a: RenderArgs) -> Result<()> {
    let (w, h) = a
        .size
        .split_once('x')
        .and_then(|(w, h)| Some((w.parse::<usize>().ok()?, h.parse::<usize>().ok()?)))
        .filter(|(w, h)| (16..=8192).contains(w) && (16..=8192).contains(h))
        .with_context(|| format!("--size `{}`: write WIDTHxHEIGHT, 16…8192 each", a.size))?;
    let frame = match a.frame {
        Some(f) => f,
        None => last_frame(&a.dir).with_context(|| {
            format!(
                "no frame_NNNNN.ply in {} (run `codim run` first)",
                a.dir.display()
            )
        })?,
    };
    let path = a.dir.join(format!("frame_{frame:05}.ply"));
    let cloud = codim::io::ply::read(&path)?;
    let get = |name: &str| {
        cloud
            .scalars
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v)
    };
    let n = cloud.positions.len();
    let x: Vec<Vector3<f64>> = cloud
        .positions
        .iter()
        .map(|p| Vector3::new(p[0], p[1], p[2]))
        .collect();
    let r: Vec<f64> = get("radius").cloned().unwrap_or_else(|| vec![0.005; n]);
    let codim: Vec<u8> = get("codim").map_or(vec![0; n], |v| v.iter().map(|c| *c as u8).collect());
    // Frame the domain from the run's scene.toml, else the particles' bounds.
    let (lo, hi, gravity) = match std::fs::read_to_string(a.dir.join("scene.toml"))
        .ok()
        .and_then(|t| codim::scene::parse(&t, "scene.toml").ok())
    {
        Some(s) => (
            Vector3::from_column_slice(&s.domain.min),
            Vector3::from_column_slice(&s.domain.max),
            Vector3::from_column_slice(&s.fluid.gravity),
        ),
        None => {
            if n == 0 {
                bail!(
                    "{} has no particles and the folder no scene.toml",
                    path.display()
                );
            }
            let lo = x
                .iter()
                .fold(Vector3::repeat(f64::INFINITY), |a, b| a.inf(b));
            let hi = x
                .iter()
                .fold(Vector3::repeat(f64::NEG_INFINITY), |a, b| a.sup(b));
            (lo, hi, Vector3::new(0.0, 0.0, -1.0))
        }
    };
    let up = a.up.unwrap_or_else(|| {
        if gravity.norm() > 0.0 {
            -gravity.normalize()
        } else {
            Vector3::z()
        }
    });
    let mut cam = Camera::framing(lo, hi, up);
    if let Some(e) = a.eye {
        cam.eye = e;
    }
    if let Some(t) = a.target {
        cam.target = t;
    }
    if let Some(f) = a.fov {
        if !(f > 1.0 && f < 170.0) {
            bail!("--fov {f}: allowed range (1, 170) degrees");
        }
        cam.fov_deg = f;
    }
    let (pixels, seen) = render(&x, &r, &codim, &cam, w, h);
    codim::viz::png::write_rgb(&a.out, w as u32, h as u32, &pixels)?;
    eprintln!(
        "wrote {} ({w}×{h}): frame {frame}, {seen} of {n} particles in view",
        a.out.display()
    );
    Ok(())
}
