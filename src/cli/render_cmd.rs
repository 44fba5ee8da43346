//! `codim render DIR [--frame N | --all] [--mesh] --out f.png`: particle splats coloured by
//! codim, or the frame's surfaces (`--mesh`) with films in their interference colours.

use anyhow::{bail, Context, Result};
use clap::Args;
use codim::viz::render::{render, render_mesh, Camera};
use nalgebra::Vector3;
use std::path::PathBuf;

#[derive(Args)]
pub struct RenderArgs {
    /// A run's output folder.
    dir: PathBuf,
    /// Frame to draw (default: the last one).
    #[arg(long, conflicts_with = "all")]
    frame: Option<u64>,
    /// Draw every frame: `--out` is then a folder, filled with `frame_NNNNN.png`.
    #[arg(long)]
    all: bool,
    /// Draw the frame's surfaces (as `codim mesh` makes them, with its defaults) instead of
    /// particle splats: shaded, films coloured by thickness.
    #[arg(long)]
    mesh: bool,
    /// PNG to write (a folder with `--all`).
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

/// A frame's particles: positions, radii and codims.
struct Splats {
    x: Vec<Vector3<f64>>,
    r: Vec<f64>,
    codim: Vec<u8>,
}

fn splats(cloud: &codim::io::ply::PointCloud) -> Splats {
    let get = |name: &str| {
        cloud
            .scalars
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v)
    };
    let n = cloud.positions.len();
    Splats {
        x: cloud.positions.iter().map(|p| Vector3::from(*p)).collect(),
        r: get("radius").cloned().unwrap_or_else(|| vec![0.005; n]),
        codim: get("codim").map_or(vec![0; n], |v| v.iter().map(|c| *c as u8).collect()),
    }
}

/// The camera: framing the run's domain (its scene.toml), else the particles' bounds, with
/// the user's overrides.
fn camera(a: &RenderArgs, scene: Option<&codim::scene::Scene>, first: &Splats) -> Result<Camera> {
    let (lo, hi, gravity) = match scene {
        Some(s) => (
            Vector3::from_column_slice(&s.domain.min),
            Vector3::from_column_slice(&s.domain.max),
            Vector3::from_column_slice(&s.fluid.gravity),
        ),
        None => {
            if first.x.is_empty() {
                bail!("the frame has no particles and the folder no scene.toml");
            }
            let lo = first
                .x
                .iter()
                .fold(Vector3::repeat(f64::INFINITY), |a, b| a.inf(b));
            let hi = first
                .x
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
    Ok(cam)
}

pub fn run(a: RenderArgs) -> Result<()> {
    let (w, h) = a
        .size
        .split_once('x')
        .and_then(|(w, h)| Some((w.parse::<usize>().ok()?, h.parse::<usize>().ok()?)))
        .filter(|(w, h)| (16..=8192).contains(w) && (16..=8192).contains(h))
        .with_context(|| format!("--size `{}`: write WIDTHxHEIGHT, 16…8192 each", a.size))?;
    let all = codim::sim::output::ply_frames(&a.dir);
    let todo: Vec<u64> = if a.all {
        all.clone()
    } else {
        match a.frame.or(all.last().copied()) {
            Some(f) => vec![f],
            None => Vec::new(),
        }
    };
    if todo.is_empty() {
        bail!(
            "no frame_NNNNN.ply in {} (run `codim run` first)",
            a.dir.display()
        );
    }
    let scene = std::fs::read_to_string(a.dir.join("scene.toml"))
        .ok()
        .and_then(|t| codim::scene::parse(&t, "scene.toml").ok());
    if a.mesh && scene.is_none() {
        bail!(
            "--mesh needs the run's scene.toml in {} (for the density and spacing)",
            a.dir.display()
        );
    }
    if a.all {
        std::fs::create_dir_all(&a.out)
            .with_context(|| format!("cannot create {}", a.out.display()))?;
    }
    let mut cam = None;
    for frame in todo {
        let path = a.dir.join(format!("frame_{frame:05}.ply"));
        let cloud = codim::io::ply::read(&path)?;
        let sp = splats(&cloud);
        if cam.is_none() {
            cam = Some(camera(&a, scene.as_ref(), &sp)?);
        }
        let Some(cam) = cam.as_ref() else { continue };
        let out = if a.all {
            a.out.join(format!("frame_{frame:05}.png"))
        } else {
            a.out.clone()
        };
        let (pixels, what) = match (&scene, a.mesh) {
            (Some(s), true) => {
                let p = codim::mesh::particles_of_frame(&cloud)
                    .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
                let spacing = codim::scene::spacing_of(s);
                let m = codim::mesh::mesh_frame(
                    &p,
                    s.fluid.density,
                    spacing,
                    &codim::mesh::MeshOptions::default(),
                )?
                .joined();
                let (px, seen) = render_mesh(&m, cam, w, h);
                (px, format!("{seen} of {} triangles", m.triangles.len()))
            }
            _ => {
                let (px, seen) = render(&sp.x, &sp.r, &sp.codim, cam, w, h);
                (px, format!("{seen} of {} particles", sp.x.len()))
            }
        };
        codim::viz::png::write_rgb(&out, w as u32, h as u32, &pixels)?;
        eprintln!(
            "wrote {} ({w}×{h}): frame {frame}, {what} in view",
            out.display()
        );
    }
    Ok(())
}
