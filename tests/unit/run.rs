//! `codim run` end to end: outputs, resume, effects that cost nothing when disabled, bad input.

use super::scene::SMALL;
use codim::scene;
use codim::sim::output::{run, RunOptions};
use codim::sim::{checkpoint, Simulation};
use std::path::Path;
use std::process::Command;

fn codim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_codim"))
}

fn quiet() -> RunOptions {
    RunOptions {
        quiet: true,
        ..RunOptions::default()
    }
}

fn stats(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("stats.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn a_run_writes_frames_that_paraview_and_houdini_read_and_one_stats_line_per_step() {
    let dir = tempfile::tempdir().unwrap();
    let s = scene::parse(SMALL, "small").unwrap();
    let mut sim = Simulation::new(s).unwrap();
    let n = sim.state.particles.len();
    let m0: f64 = sim.state.particles.m.iter().sum();
    let summary = run(&mut sim, dir.path(), &quiet(), |_, _, _| {}).unwrap();
    // 0.4 s at Δt 0.02 = 20 steps; 25 frames/s → a frame every 2 steps → frames 0…10.
    assert_eq!(summary.steps, 20);
    assert_eq!(summary.last_frame, 10);
    let lines = stats(dir.path());
    assert_eq!(lines.len(), 20);
    for (i, l) in lines.iter().enumerate() {
        assert_eq!(l["step"].as_u64(), Some(i as u64 + 1));
        // Mass is carried by particles: conserved exactly.
        assert_eq!(l["mass"].as_f64(), Some(m0));
        let c: Vec<u64> = l["particles"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        assert_eq!(c.iter().sum::<u64>(), n as u64);
        assert!(l["wall"]["total"].as_f64().unwrap() > 0.0);
        assert!(l["pressure"]["residual"].as_f64().unwrap() < 1e-6);
    }
    // The VTU and the PLY of a frame hold the same particles (two writers, two readers).
    let ply = codim::io::ply::read(&dir.path().join("frame_00010.ply")).unwrap();
    let vtu = std::fs::read(dir.path().join("frame_00010.vtu")).unwrap();
    let pts = codim::io::vtu::read_f64_array(&vtu, "Points").unwrap();
    let vel = codim::io::vtu::read_f64_array(&vtu, "velocity").unwrap();
    assert_eq!(ply.positions.len(), n);
    assert_eq!(pts.len(), 3 * n);
    let col = |name: &str| &ply.scalars.iter().find(|(m, _)| m == name).unwrap().1;
    for i in 0..n {
        for a in 0..3 {
            assert_eq!(pts[3 * i + a], ply.positions[i][a]);
        }
        assert_eq!(vel[3 * i], col("vx")[i]);
        assert_eq!(vel[3 * i + 2], col("vz")[i]);
    }
    // The particles moved (gravity is on) and stayed in the box.
    let p0 = codim::io::ply::read(&dir.path().join("frame_00000.ply")).unwrap();
    assert!(p0.positions != ply.positions);
    assert!(ply
        .positions
        .iter()
        .all(|p| p[0] >= 0.0 && p[0] <= 1.0 && p[2] >= 0.0 && p[2] <= 1.0));
    // The .pvd lists every frame with its time; no temporary file is left behind.
    let pvd = std::fs::read_to_string(dir.path().join("frames.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 11);
    assert!(pvd.contains("timestep=\"4e-1\""), "{pvd}");
    for e in std::fs::read_dir(dir.path()).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.contains(".tmp"), "left behind: {name}");
    }
}

#[test]
fn a_stopped_and_resumed_run_writes_frames_bit_identical_to_an_uninterrupted_one() {
    let text = SMALL
        .replace("transfer = \"flip\"", "transfer = \"apic\"")
        .replace(
            "sampling = 2",
            "sampling = 2\n\n[output]\ncheckpoint_every = 3",
        );
    resumes_bit_identical(&text, None);
    // Weak tension: the explicit coupling carries the skin on the grid, so the checkpoint's
    // APIC state covers the skin too, and the transitions move particles on and off it.
    let weak = text
        .replace(
            "effects = [\"gravity\"]",
            "effects = [\"gravity\", \"surface-tension\", \"transitions\"]",
        )
        .replace(
            "density = 1000.0",
            "density = 1000.0\nsurface_tension = 0.072",
        );
    resumes_bit_identical(&weak, Some("explicit"));
}

/// Run `text` whole and stopped after 7 frames then resumed; the frames must match byte for
/// byte (and, when given, every step took the coupling `coupling`).
fn resumes_bit_identical(text: &str, coupling: Option<&str>) {
    let text = text.to_string();
    let whole = tempfile::tempdir().unwrap();
    let parts = tempfile::tempdir().unwrap();
    let mut sim = Simulation::new(scene::parse(&text, "t").unwrap()).unwrap();
    run(&mut sim, whole.path(), &quiet(), |_, _, _| {}).unwrap();
    // Stop after 7 frames (the newest checkpoint is frame 6), then resume in a new process
    // state.
    let mut sim = Simulation::new(scene::parse(&text, "t").unwrap()).unwrap();
    let first = RunOptions {
        frames: Some(7),
        ..quiet()
    };
    run(&mut sim, parts.path(), &first, |_, _, _| {}).unwrap();
    assert!(!parts.path().join("frame_00008.ply").exists());
    let mut sim = Simulation::new(scene::parse(&text, "t").unwrap()).unwrap();
    let again = RunOptions {
        resume: true,
        ..quiet()
    };
    let s = run(&mut sim, parts.path(), &again, |_, _, _| {}).unwrap();
    assert_eq!(s.resumed_from, Some(12), "frame 6 × 2 steps per frame");
    for f in 0..=10 {
        for ext in ["ply", "vtu"] {
            let name = format!("frame_{f:05}.{ext}");
            let a = std::fs::read(whole.path().join(&name)).unwrap();
            let b = std::fs::read(parts.path().join(&name)).unwrap();
            assert!(a == b, "{name} differs after resume");
        }
    }
    // stats.jsonl has each step once.
    let steps: Vec<u64> = stats(parts.path())
        .iter()
        .map(|l| l["step"].as_u64().unwrap())
        .collect();
    assert_eq!(steps, (1..=20).collect::<Vec<u64>>());
    if let Some(c) = coupling {
        let lines = stats(parts.path());
        for l in &lines {
            assert_eq!(l["coupling"].as_str(), Some(c), "{l}");
        }
        let skin = lines
            .iter()
            .map(|l| l["particles"][1].as_u64().unwrap())
            .max();
        assert!(skin > Some(0), "no skin on the grid to checkpoint");
    }
}

#[test]
fn a_damaged_or_foreign_checkpoint_is_refused() {
    let mut sim = Simulation::new(scene::parse(SMALL, "t").unwrap()).unwrap();
    let fp = codim::sim::output::fingerprint(&sim);
    sim.step().unwrap();
    let bytes = checkpoint::encode(&sim.snapshot(), fp);
    let back = checkpoint::decode(&bytes, fp).unwrap();
    assert_eq!(back.step, 1);
    assert_eq!(back.particles.x, sim.state.particles.x);
    let mut bad = bytes.clone();
    bad[40] ^= 1;
    assert!(checkpoint::decode(&bad, fp)
        .unwrap_err()
        .contains("damaged"));
    assert!(checkpoint::decode(&bytes[..bytes.len() - 9], fp).is_err());
    assert!(checkpoint::decode(&bytes, fp ^ 1)
        .unwrap_err()
        .contains("different scene"));
}

#[test]
fn a_scene_without_viscosity_or_surface_tension_never_builds_them() {
    let dir = tempfile::tempdir().unwrap();
    let mut sim = Simulation::new(scene::parse(SMALL, "t").unwrap()).unwrap();
    run(&mut sim, dir.path(), &quiet(), |_, _, _| {}).unwrap();
    for l in stats(dir.path()) {
        assert_eq!(l["viscosity"]["calls"].as_u64(), Some(0));
        assert_eq!(l["viscosity"]["seconds"].as_f64(), Some(0.0));
        assert_eq!(l["wall"]["viscosity"].as_f64(), Some(0.0));
        assert_eq!(l["surface_tension"]["calls"].as_u64(), Some(0));
        assert_eq!(l["mls_builds"].as_u64(), Some(0));
    }
    // The same scene with viscosity enabled does build it: the counters above can fail.
    let text = SMALL
        .replace(
            "effects = [\"gravity\"]",
            "effects = [\"gravity\", \"viscosity\"]",
        )
        .replace("density = 1000.0", "density = 1000.0\nviscosity = 1.0");
    let dir = tempfile::tempdir().unwrap();
    let mut sim = Simulation::new(scene::parse(&text, "t").unwrap()).unwrap();
    run(&mut sim, dir.path(), &quiet(), |_, _, _| {}).unwrap();
    let l = stats(dir.path());
    assert!(l
        .iter()
        .all(|l| l["viscosity"]["calls"].as_u64() == Some(3)));
    assert!(l
        .iter()
        .any(|l| l["viscosity"]["seconds"].as_f64().unwrap() > 0.0));
}

#[test]
fn bad_scene_files_exit_non_zero_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("malformed", SMALL.replace("[time]", "[time")),
        (
            "unknown",
            SMALL.replace("dt = 0.02", "dt = 0.02\nsteps = 3"),
        ),
        ("dt", SMALL.replace("dt = 0.02", "dt = -1.0")),
        (
            "empty",
            SMALL[..SMALL.find("[[emitter]]").unwrap()].to_string(),
        ),
    ];
    for (name, text) in cases {
        let f = dir.path().join(format!("{name}.toml"));
        std::fs::write(&f, text).unwrap();
        let out = dir.path().join(format!("out-{name}"));
        let o = codim()
            .args(["run", f.to_str().unwrap(), "--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{name}");
        assert!(err.contains(&format!("{name}.toml:")), "{name}: {err}");
        assert!(!out.exists(), "{name}: output folder was created");
    }
    // A scene that needs physics not built yet names it: the water bell sampled at 2.
    let coarse = dir.path().join("coarse-bell.toml");
    let bell = std::fs::read_to_string("scenes/waterbell.toml").unwrap();
    std::fs::write(&coarse, bell.replace("sampling = 3", "sampling = 2")).unwrap();
    let o = codim()
        .args(["run", coarse.to_str().unwrap(), "--out"])
        .arg(dir.path().join("out-dc"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("sampling ≥ 3"));
    assert!(!dir.path().join("out-dc").exists());
    // A missing file.
    let o = codim()
        .args(["run", "no/such/scene.toml"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no/such/scene.toml"));
}

#[test]
fn an_unwritable_output_folder_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    // A regular file where the folder should be: nothing can be created under it, as root too.
    let blocker = dir.path().join("blocker");
    std::fs::write(&blocker, b"x").unwrap();
    let scene_file = dir.path().join("s.toml");
    std::fs::write(&scene_file, SMALL).unwrap();
    let o = codim()
        .args(["run", scene_file.to_str().unwrap(), "--out"])
        .arg(blocker.join("out"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("cannot write") && err.contains("blocker"),
        "{err}"
    );
    assert_eq!(std::fs::read(&blocker).unwrap(), b"x");
}

#[test]
fn render_and_plot_draw_a_run() {
    let dir = tempfile::tempdir().unwrap();
    let s = scene::parse(SMALL, "small").unwrap();
    let mut sim = Simulation::new(s).unwrap();
    run(&mut sim, dir.path(), &quiet(), |_, _, _| {}).unwrap();
    let png = dir.path().join("f.png");
    let o = codim()
        .arg("render")
        .arg(dir.path())
        .args(["--frame", "3", "--size", "320x240", "--out"])
        .arg(&png)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (w, h, img) = codim::viz::png::read_rgb(&png).unwrap();
    assert_eq!((w, h), (320, 240));
    // Some pixels are the codim-0 blue or codim-1 orange family (shaded), not background.
    let coloured = img
        .chunks_exact(3)
        .filter(|p| (p[2] as i32 - p[0] as i32).abs() > 40)
        .count();
    assert!(coloured > 500, "only {coloured} particle pixels");
    let plot = dir.path().join("stats.png");
    let o = codim()
        .arg("plot")
        .arg(dir.path())
        .arg("--out")
        .arg(&plot)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(codim::viz::png::read_rgb(&plot).unwrap().0, 1000);
}

#[test]
fn a_stats_line_cut_short_by_a_kill_is_skipped_on_resume_and_by_plot() {
    let dir = tempfile::tempdir().unwrap();
    let text = SMALL.replace(
        "sampling = 2",
        "sampling = 2\n\n[output]\ncheckpoint_every = 2",
    );
    let mut sim = Simulation::new(scene::parse(&text, "t").unwrap()).unwrap();
    let first = RunOptions {
        frames: Some(5),
        ..quiet()
    };
    run(&mut sim, dir.path(), &first, |_, _, _| {}).unwrap();
    // A kill during the next append leaves half a line.
    let path = dir.path().join("stats.jsonl");
    let mut body = std::fs::read_to_string(&path).unwrap();
    body.push_str("{\"step\":11,\"time\":0.2");
    std::fs::write(&path, &body).unwrap();
    let series = codim::viz::plot::parse_stats(&body).unwrap();
    assert_eq!(series.time.len(), 10);
    // A bad line in the middle is still an error.
    assert!(codim::viz::plot::parse_stats(&format!("{{\"bad\n{body}")).is_err());
    let mut sim = Simulation::new(scene::parse(&text, "t").unwrap()).unwrap();
    let again = RunOptions {
        resume: true,
        ..quiet()
    };
    run(&mut sim, dir.path(), &again, |_, _, _| {}).unwrap();
    let steps: Vec<u64> = stats(dir.path())
        .iter()
        .map(|l| l["step"].as_u64().unwrap())
        .collect();
    assert_eq!(steps, (1..=20).collect::<Vec<u64>>());
}
