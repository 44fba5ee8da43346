//! What a run writes into its output folder, and the driver loop that writes it.
//!
//! - `frame_NNNNN.vtu` (ParaView) and `frame_NNNNN.ply` (binary little-endian; Houdini,
//!   Blender) per frame, with `position`, `velocity`, `codim`, `mass`, `radius`, and where the
//!   scene has codim-1/2 particles `area`, `normal` and `thickness` (0 where undefined);
//! - `frame_NNNNN.geo` (Houdini's JSON geometry) where `output.geo` asks for it, with
//!   Houdini's names: `P`, `v`, `codim`, `mass`, `pscale`, `area`, `N`, `thickness`;
//! - `mesh_NNNNN.ply` where `output.mesh` asks for it: the frame's surfaces ([`crate::mesh`]);
//! - `frames.pvd`, the collection ParaView opens to play the frames at their times;
//! - `stats.jsonl`, one [`super::StepStats`] per line;
//! - `checkpoint_NNNNN.bin` every `output.checkpoint_every` frames;
//! - `scene.toml`, the scene as run (every default filled in).
//!
//! Every frame, checkpoint and `.pvd` is written atomically (temporary file, then rename), so a
//! killed run leaves no truncated one; `stats.jsonl` gets the steps since the last frame
//! appended at each frame and when a step fails, so at worst its last line is cut short
//! (skipped on resume and by `codim plot`).

use super::{checkpoint, RunError, Simulation};
use crate::io::ply::PointCloud;
use crate::io::vtu::{self, VtuArray};
use crate::particles::Codim;
use std::path::{Path, PathBuf};

/// Options of a run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Stop after this many frames (after frame 0); default: the scene's duration.
    pub frames: Option<u64>,
    /// Continue from the newest checkpoint in the output folder.
    pub resume: bool,
    /// Print nothing (tests).
    pub quiet: bool,
}

/// What a finished run did.
#[derive(Debug, Clone)]
pub struct RunSummary {
    /// Steps taken in this invocation.
    pub steps: u64,
    /// Index of the last frame written.
    pub last_frame: u64,
    /// Step the run resumed from (None: from the start).
    pub resumed_from: Option<u64>,
    /// Wall seconds.
    pub seconds: f64,
    /// Particles at the end, per codim.
    pub particles: [usize; 4],
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |e| RunError::Io {
        path: path.display().to_string(),
        source: e,
    }
}

/// The scene's fingerprint for checkpoints: FNV-1a of its canonical TOML.
pub fn fingerprint(sim: &Simulation) -> u64 {
    checkpoint::fnv1a(toml::to_string(&sim.scene).unwrap_or_default().as_bytes())
}

/// Which optional per-particle attributes a frame carries: `area` and `normal` where the
/// scene has codim-1/2 particles with an area, `thickness` where it has films.
#[derive(Clone, Copy)]
struct FrameAttributes {
    surface: bool,
    films: bool,
}

impl FrameAttributes {
    fn of(p: &crate::particles::Particles) -> Self {
        let films = p
            .codim
            .iter()
            .any(|c| matches!(c, Codim::Sheet | Codim::Filament))
            && p.thickness.iter().any(|t| *t > 0.0);
        Self {
            surface: films || p.area.iter().any(|a| *a > 0.0),
            films,
        }
    }
}

/// Write frame `frame` of `sim` into `dir`: each format the scene's `[output]` asks for.
///
/// # Errors
/// [`RunError::Io`]; [`RunError::Mesh`] when the surfaces cannot be meshed.
pub fn write_frame(sim: &Simulation, dir: &Path, frame: u64) -> Result<(), RunError> {
    let p = &sim.state.particles;
    let points: Vec<[f64; 3]> = p.x.iter().map(|v| [v.x, v.y, v.z]).collect();
    let attrs = FrameAttributes::of(p);
    if sim.scene.output.vtu {
        let path = dir.join(format!("frame_{frame:05}.vtu"));
        vtu::write(&path, &points, &vtu_arrays(p, attrs), sim.time()).map_err(io_err(&path))?;
    }
    if sim.scene.output.mesh {
        let m = crate::mesh::mesh_frame(
            p,
            sim.scene.fluid.density,
            sim.spacing,
            &crate::mesh::MeshOptions::default(),
        )
        .map_err(|source| RunError::Mesh { frame, source })?;
        let path = dir.join(format!("mesh_{frame:05}.ply"));
        crate::mesh::write::write(&path, &m.joined()).map_err(io_err(&path))?;
    }
    if sim.scene.output.geo {
        let path = dir.join(format!("frame_{frame:05}.geo"));
        crate::io::geo::write(&path, &points, &geo_attributes(p)).map_err(io_err(&path))?;
    }
    if sim.scene.output.ply {
        let path = dir.join(format!("frame_{frame:05}.ply"));
        let cloud = PointCloud {
            positions: points,
            scalars: ply_scalars(p, attrs),
        };
        crate::io::ply::write(&path, &cloud).map_err(|e| RunError::Io {
            path: path.display().to_string(),
            source: std::io::Error::other(e.to_string()),
        })?;
    }
    Ok(())
}

fn vec3(v: &[nalgebra::Vector3<f64>]) -> Vec<f64> {
    v.iter().flat_map(|x| [x.x, x.y, x.z]).collect()
}

/// The VTU point arrays: `velocity`, `codim`, `mass`, `radius`, and the optional ones.
fn vtu_arrays(p: &crate::particles::Particles, attrs: FrameAttributes) -> Vec<VtuArray> {
    let scalar = |name: &str, values: &[f64]| VtuArray::F64 {
        name: name.into(),
        components: 1,
        values: values.to_vec(),
    };
    let mut arrays = vec![
        VtuArray::F64 {
            name: "velocity".into(),
            components: 3,
            values: vec3(&p.u),
        },
        VtuArray::U8 {
            name: "codim".into(),
            values: p.codim.iter().map(|c| *c as u8).collect(),
        },
        scalar("mass", &p.m),
        scalar("radius", &p.r),
    ];
    if attrs.surface {
        arrays.push(scalar("area", &p.area));
        arrays.push(VtuArray::F64 {
            name: "normal".into(),
            components: 3,
            values: vec3(&p.normal),
        });
    }
    if attrs.films {
        arrays.push(scalar("thickness", &p.thickness));
    }
    arrays
}

/// The PLY vertex scalars: `vx vy vz`, `codim`, `mass`, `radius`, and the optional ones
/// (`nx ny nz` for the normal).
fn ply_scalars(p: &crate::particles::Particles, attrs: FrameAttributes) -> Vec<(String, Vec<f64>)> {
    let comp = |v: &[nalgebra::Vector3<f64>], a: usize| v.iter().map(|x| x[a]).collect();
    let mut scalars = vec![
        ("vx".to_string(), comp(&p.u, 0)),
        ("vy".to_string(), comp(&p.u, 1)),
        ("vz".to_string(), comp(&p.u, 2)),
        (
            "codim".to_string(),
            p.codim.iter().map(|c| *c as u8 as f64).collect(),
        ),
        ("mass".to_string(), p.m.clone()),
        ("radius".to_string(), p.r.clone()),
    ];
    if attrs.surface {
        scalars.push(("area".to_string(), p.area.clone()));
        scalars.push(("nx".to_string(), comp(&p.normal, 0)));
        scalars.push(("ny".to_string(), comp(&p.normal, 1)));
        scalars.push(("nz".to_string(), comp(&p.normal, 2)));
    }
    if attrs.films {
        scalars.push(("thickness".to_string(), p.thickness.clone()));
    }
    debug_assert!(scalars.iter().all(|(_, v)| v.len() == p.len()));
    scalars
}

/// Houdini's names for the particles' state: `v` (m/s), `codim`, `mass` (kg), `pscale` (the
/// radius, m), `area` (m², one side), `N` (unit normal) and `thickness` (m; 0 where
/// undefined). Every attribute is written in every frame, so a Houdini network sees the same
/// attributes whatever the frame holds.
fn geo_attributes(p: &crate::particles::Particles) -> Vec<crate::io::geo::GeoAttr> {
    use crate::io::geo::GeoAttr;
    let scalar = |name: &str, values: &[f64]| GeoAttr::Float {
        name: name.into(),
        size: 1,
        type_info: None,
        values: values.to_vec(),
    };
    vec![
        GeoAttr::Float {
            name: "v".into(),
            size: 3,
            type_info: Some("vector"),
            values: vec3(&p.u),
        },
        GeoAttr::Int {
            name: "codim".into(),
            values: p.codim.iter().map(|c| i32::from(*c as u8)).collect(),
        },
        scalar("mass", &p.m),
        scalar("pscale", &p.r),
        scalar("area", &p.area),
        GeoAttr::Float {
            name: "N".into(),
            size: 3,
            type_info: Some("normal"),
            values: vec3(&p.normal),
        },
        scalar("thickness", &p.thickness),
    ]
}

/// Append `lines` to `path` and sync, then clear them. Appending keeps each frame's cost
/// independent of the run's length; a kill mid-append can leave only a partial last line,
/// which `--resume` and `codim plot` skip.
fn append(path: &Path, lines: &mut String) -> Result<(), RunError> {
    use std::io::Write;
    if lines.is_empty() {
        return Ok(());
    }
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(path)
        .map_err(io_err(path))?;
    f.write_all(lines.as_bytes()).map_err(io_err(path))?;
    f.sync_data().map_err(io_err(path))?;
    lines.clear();
    Ok(())
}

/// The numbers of the `frame_NNNNN.ply` in `dir`, ascending (empty if none or no folder).
pub fn ply_frames(dir: &Path) -> Vec<u64> {
    let mut v: Vec<u64> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            n.strip_prefix("frame_")?.strip_suffix(".ply")?.parse().ok()
        })
        .collect();
    v.sort_unstable();
    v
}

/// The newest checkpoint in `dir` (highest frame number), if any.
pub fn newest_checkpoint(dir: &Path) -> Option<PathBuf> {
    let mut best: Option<(u64, PathBuf)> = None;
    for e in std::fs::read_dir(dir).ok()?.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(num) = name
            .strip_prefix("checkpoint_")
            .and_then(|s| s.strip_suffix(".bin"))
            .and_then(|s| s.parse::<u64>().ok())
        else {
            continue;
        };
        if best.as_ref().is_none_or(|(b, _)| num > *b) {
            best = Some((num, e.path()));
        }
    }
    best.map(|(_, p)| p)
}

/// Check that `dir` can be created and written, before anything is simulated.
///
/// # Errors
/// [`RunError::Io`] naming the folder.
pub fn prepare_dir(dir: &Path) -> Result<(), RunError> {
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let probe = dir.join(".codim-write-probe");
    std::fs::write(&probe, b"probe").map_err(io_err(dir))?;
    std::fs::remove_file(&probe).map_err(io_err(dir))?;
    Ok(())
}

/// Restore the newest checkpoint in `dir` (if any) into `sim`; returns the step it resumed
/// from and the `stats.jsonl` lines up to that step (later lines are redone; a line cut short
/// by a kill does not parse and is dropped too).
fn resume(
    sim: &mut Simulation,
    dir: &Path,
    fp: u64,
    stats_path: &Path,
) -> Result<(Option<u64>, String), RunError> {
    let Some(ck) = newest_checkpoint(dir) else {
        return Ok((None, String::new()));
    };
    let bytes = std::fs::read(&ck).map_err(io_err(&ck))?;
    let state = checkpoint::decode(&bytes, fp).map_err(|msg| RunError::Checkpoint {
        path: ck.display().to_string(),
        msg,
    })?;
    sim.restore(state).map_err(|msg| RunError::Checkpoint {
        path: ck.display().to_string(),
        msg,
    })?;
    let mut kept = String::new();
    if let Ok(text) = std::fs::read_to_string(stats_path) {
        for l in text.lines().filter(|l| {
            serde_json::from_str::<serde_json::Value>(l)
                .ok()
                .and_then(|v| v.get("step").and_then(|s| s.as_u64()))
                .is_some_and(|s| s <= sim.state.step)
        }) {
            kept.push_str(l);
            kept.push('\n');
        }
    }
    Ok((Some(sim.state.step), kept))
}

/// Run `sim` to its end (or `opts.frames`), writing into `dir`; `progress(step, total,
/// stats)` is called after every step.
///
/// # Errors
/// [`RunError`]: output problems, a failed solve, a non-finite state, a bad checkpoint. What
/// was written before stays valid (frames and checkpoints are atomic).
pub fn run(
    sim: &mut Simulation,
    dir: &Path,
    opts: &RunOptions,
    mut progress: impl FnMut(u64, u64, &super::StepStats),
) -> Result<RunSummary, RunError> {
    let clock = std::time::Instant::now();
    prepare_dir(dir)?;
    let fp = fingerprint(sim);
    let spf = sim.scene.steps_per_frame() as u64;
    let total_steps = match opts.frames {
        Some(f) => f * spf,
        None => sim.scene.total_steps() as u64,
    };
    let stats_path = dir.join("stats.jsonl");
    // Lines kept from before a resume; a fresh run starts the file empty.
    let (resumed_from, kept) = if opts.resume {
        resume(sim, dir, fp, &stats_path)?
    } else {
        (None, String::new())
    };
    let mut pvd: Vec<(f64, String)> = Vec::new();
    crate::io::atomic_write(&stats_path, kept.as_bytes()).map_err(io_err(&stats_path))?;
    let mut pending = String::new();
    let scene_text = toml::to_string(&sim.scene).unwrap_or_default();
    let scene_path = dir.join("scene.toml");
    crate::io::atomic_write(&scene_path, scene_text.as_bytes()).map_err(io_err(&scene_path))?;
    let dt = sim.scene.time.dt;
    for f in 0..sim.state.frame {
        pvd.push(((f * spf) as f64 * dt, format!("frame_{f:05}.vtu")));
    }
    let start_step = sim.state.step;
    if resumed_from.is_none() {
        sim.emit_due();
        write_frame(sim, dir, 0)?;
        pvd.push((0.0, "frame_00000.vtu".into()));
        sim.state.frame = 1;
    }
    let write_pvd = |pvd: &[(f64, String)]| -> Result<(), RunError> {
        let p = dir.join("frames.pvd");
        crate::io::atomic_write(&p, &vtu::encode_pvd(pvd)).map_err(io_err(&p))
    };
    let vtu_on = sim.scene.output.vtu;
    let ck_every = sim.scene.output.checkpoint_every as u64;
    while sim.state.step < total_steps {
        let st = match sim.step() {
            Ok(st) => st,
            Err(e) => {
                // The steps since the last frame stay in stats.jsonl; the failed one is not taken.
                append(&stats_path, &mut pending)?;
                return Err(e);
            }
        };
        pending.push_str(&serde_json::to_string(&st).unwrap_or_default());
        pending.push('\n');
        progress(sim.state.step, total_steps, &st);
        if sim.state.step.is_multiple_of(spf) {
            let frame = sim.state.frame;
            write_frame(sim, dir, frame)?;
            pvd.push((sim.time(), format!("frame_{frame:05}.vtu")));
            sim.state.frame += 1;
            append(&stats_path, &mut pending)?;
            if vtu_on {
                write_pvd(&pvd)?;
            }
            if ck_every > 0 && frame.is_multiple_of(ck_every) {
                let path = dir.join(format!("checkpoint_{frame:05}.bin"));
                let bytes = checkpoint::encode(&sim.snapshot(), fp);
                crate::io::atomic_write(&path, &bytes).map_err(io_err(&path))?;
            }
        }
    }
    append(&stats_path, &mut pending)?;
    if vtu_on {
        write_pvd(&pvd)?;
    }
    Ok(RunSummary {
        steps: sim.state.step - start_step,
        last_frame: sim.state.frame.saturating_sub(1),
        resumed_from,
        seconds: clock.elapsed().as_secs_f64(),
        particles: sim.state.particles.count_by_codim(),
    })
}
