//! The `codim` binary end to end: exit codes and outputs.

use codim::io::ply::{self, PointCloud};
use codim::sampling::fibonacci_sphere;
use nalgebra::Vector3;
use std::process::Command;

fn codim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_codim"))
}

#[test]
fn mls_on_a_sphere_writes_normals_curvature_and_laplacians() {
    let dir = tempfile::tempdir().unwrap();
    let r = 2.0;
    let x = fibonacci_sphere(4000, r, Vector3::zeros());
    let cloud = PointCloud {
        positions: x.iter().map(|v| [v.x, v.y, v.z]).collect(),
        scalars: vec![("s".into(), x.iter().map(|v| v.z).collect())],
    };
    let input = dir.path().join("in.ply");
    let mut f = std::fs::File::create(&input).unwrap();
    ply::write_ascii(&mut f, &cloud).unwrap();
    let output = dir.path().join("out.ply");
    let st = codim()
        .args([
            "mls",
            "--input",
            input.to_str().unwrap(),
            "--codim",
            "1",
            "--h",
            "0.4",
        ])
        .args(["--output", output.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(st.success());
    let out = ply::read(&output).unwrap();
    let col = |n: &str| &out.scalars.iter().find(|(m, _)| m == n).unwrap().1;
    for i in (0..4000).step_by(97) {
        let n = Vector3::new(col("nx")[i], col("ny")[i], col("nz")[i]);
        let k = Vector3::new(col("kx")[i], col("ky")[i], col("kz")[i]);
        let out_n = x[i].normalize();
        assert!(n.dot(&out_n) > 0.999);
        assert!((k + 2.0 / r * out_n).norm() < 0.02 * (2.0 / r));
        // ∇² z on a sphere of radius R is −2 z / R².
        assert!((col("lap_s")[i] + 2.0 * x[i].z / (r * r)).abs() < 0.02);
    }
}

#[test]
fn mls_on_a_helix_as_a_curve() {
    let dir = tempfile::tempdir().unwrap();
    // Helix (a cos t, a sin t, b t): curvature a/(a²+b²), towards the axis.
    let (a, b) = (1.0, 0.3);
    let pts: Vec<[f64; 3]> = (0..2000)
        .map(|k| {
            let t = k as f64 * 0.005;
            [a * t.cos(), a * t.sin(), b * t]
        })
        .collect();
    let cloud = PointCloud {
        positions: pts.clone(),
        scalars: vec![],
    };
    let input = dir.path().join("helix.ply");
    ply::write(&input, &cloud).unwrap();
    let output = dir.path().join("out.ply");
    let st = codim()
        .args([
            "mls",
            "--input",
            input.to_str().unwrap(),
            "--codim",
            "2",
            "--h",
            "0.05",
        ])
        .args(["--output", output.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(st.success());
    let out = ply::read(&output).unwrap();
    let col = |n: &str| &out.scalars.iter().find(|(m, _)| m == n).unwrap().1;
    let kappa = a / (a * a + b * b);
    for i in (100..1900).step_by(50) {
        let k = Vector3::new(col("kx")[i], col("ky")[i], col("kz")[i]);
        let towards_axis = -Vector3::new(pts[i][0], pts[i][1], 0.0).normalize();
        assert!((k - kappa * towards_axis).norm() < 1e-2 * kappa, "{k:?}");
    }
}

#[test]
fn mls_rejects_missing_empty_and_malformed_files() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty.ply");
    std::fs::write(&empty, b"").unwrap();
    let junk = dir.path().join("junk.ply");
    std::fs::write(
        &junk,
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n2\n3\n",
    )
    .unwrap();
    let out = dir.path().join("o.ply");
    for input in [dir.path().join("nope.ply"), empty, junk] {
        let o = codim()
            .args([
                "mls",
                "--input",
                input.to_str().unwrap(),
                "--h",
                "0.1",
                "--output",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(!o.status.success());
        let msg = String::from_utf8_lossy(&o.stderr);
        assert!(
            msg.contains("error:") && msg.contains(input.file_name().unwrap().to_str().unwrap()),
            "{msg}"
        );
        assert!(!out.exists(), "nothing half-written");
    }
}

#[test]
fn validate_prints_json_with_the_error_split() {
    let o = codim()
        .args([
            "validate",
            "sphere-diffusion",
            "--particles",
            "3000",
            "--h",
            "0.3",
            "--t-end",
            "0.05",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // 50 forward-Euler steps of 1e-3 s; measured total max error 1.74e-3 (spatial 1.65e-3,
    // temporal 9.1e-5) at this coarse setting; the split must add up.
    assert_eq!(v["steps"].as_u64(), Some(50));
    let err = |k: &str| v[k]["max"].as_f64().unwrap();
    assert!(err("total") < 3e-3, "total {}", err("total"));
    assert!(err("temporal") < 0.2 * err("spatial"));
    assert!((err("total") - err("spatial")).abs() <= err("temporal") * 1.01);
    let o = codim()
        .args([
            "validate",
            "sphere-diffusion",
            "--basis",
            "quartic",
            "--metric",
            "full",
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unstable"));
}

#[test]
fn mls_on_a_torus_matches_its_mean_curvature() {
    // Torus x = ((R + r cos v) cos u, (R + r cos v) sin u, r sin v), sampled with density
    // ∝ area by rejection on a low-discrepancy sequence. ∇²x = −2H n_out with
    // H = (R + 2 r cos v) / (2 r (R + r cos v)).
    let (big, small) = (1.0, 0.4);
    let mut pts = Vec::new();
    let mut uv = Vec::new();
    let (a1, a2) = (0.754_877_666_246_692_7, 0.569_840_290_998_053_3); // R2 sequence
    let mut i = 0u64;
    while pts.len() < 20_000 {
        i += 1;
        let (s, t, acc) = (
            (i as f64 * a1).fract(),
            (i as f64 * a2).fract(),
            ((i as f64) * 0.618_033_988_749_894_9).fract(),
        );
        let (u, v) = (
            2.0 * std::f64::consts::PI * s,
            2.0 * std::f64::consts::PI * t,
        );
        if acc > (big + small * v.cos()) / (big + small) {
            continue;
        }
        let rho = big + small * v.cos();
        pts.push([rho * u.cos(), rho * u.sin(), small * v.sin()]);
        uv.push((u, v));
    }
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("torus.ply");
    ply::write(
        &input,
        &PointCloud {
            positions: pts.clone(),
            scalars: vec![],
        },
    )
    .unwrap();
    let output = dir.path().join("out.ply");
    let st = codim()
        .args([
            "mls",
            "--input",
            input.to_str().unwrap(),
            "--h",
            "0.12",
            "--basis",
            "quartic",
        ])
        .args(["--output", output.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(st.success());
    let out = ply::read(&output).unwrap();
    let col = |n: &str| &out.scalars.iter().find(|(m, _)| m == n).unwrap().1;
    let mut worst = 0.0f64;
    for (k, &(u, v)) in uv.iter().enumerate() {
        let n_out = Vector3::new(v.cos() * u.cos(), v.cos() * u.sin(), v.sin());
        let h = (big + 2.0 * small * v.cos()) / (2.0 * small * (big + small * v.cos()));
        let kn = Vector3::new(col("kx")[k], col("ky")[k], col("kz")[k]);
        let n = Vector3::new(col("nx")[k], col("ny")[k], col("nz")[k]);
        assert!(n.dot(&n_out) > 0.99, "normal {k} not outward");
        worst = worst.max((kn + 2.0 * h * n_out).norm() / (2.0 * h.abs()).max(1.0));
    }
    assert!(worst < 0.05, "worst relative curvature error {worst}");
}

#[test]
fn validate_filament_breakup_prints_json_and_refuses_a_step_too_long() {
    let o = codim()
        .args([
            "validate",
            "filament-breakup",
            "--waves",
            "0.5",
            "--length",
            "0",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let g = &v["growth"][0];
    // Measured −1.0% against the slender jet at x = 0.5 with the defaults.
    let e = g["error_slender"].as_f64().unwrap();
    assert!(e.abs() < 0.03, "growth error {e}");
    assert!(v["breakup"].is_null(), "--length 0 skips the breakup");
    // ω Δt = 4.8 for the spacing wave: a typed refusal naming the largest step, exit ≠ 0.
    let o = codim()
        .args([
            "validate",
            "filament-breakup",
            "--waves",
            "0.5",
            "--length",
            "0",
            "--dt",
            "1e-3",
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("spacing wave") && err.contains("time.dt ≤"),
        "{err}"
    );
}

/// `codim solve --solver cg-mg` needs `--grid` (the rows' grid) and then meets the tolerance
/// in fewer iterations than `cg-mic0`; without it, or with a malformed one, it fails naming
/// what to give.
#[test]
fn solve_with_multigrid_takes_the_grid_of_the_rows() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.mtx");
    let o = codim()
        .args([
            "gallery",
            "poisson",
            "--n",
            "20",
            "--out",
            a.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success());
    let solve = |extra: &[&str]| {
        let mut c = codim();
        c.args([
            "solve",
            "--matrix",
            a.to_str().unwrap(),
            "--tol",
            "1e-9",
            "--json",
        ]);
        c.args(extra).output().unwrap()
    };
    let iterations = |o: &std::process::Output| {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(v["residual"].as_f64().unwrap() <= 1e-9);
        v["iterations"].as_u64().unwrap()
    };
    let mg = iterations(&solve(&["--solver", "cg-mg", "--grid", "20,20,20"]));
    let mic = iterations(&solve(&["--solver", "cg-mic0"]));
    assert!(mg < mic, "cg-mg {mg} against cg-mic0 {mic}");
    let none = solve(&["--solver", "cg-mg"]);
    assert!(!none.status.success());
    assert!(String::from_utf8_lossy(&none.stderr).contains("--grid"));
    let bad = solve(&["--solver", "cg-mg", "--grid", "20,20"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("NX,NY,NZ"));
}

/// `codim bench` times a scene's steps: its JSON has the window, the stages summing to no more
/// than the step, the grid it was asked for; a window that cannot be is refused.
#[test]
fn bench_times_a_scene_and_refuses_an_empty_window() {
    let o = codim()
        .args([
            "bench",
            "dam-break",
            "--resolution",
            "12",
            "--from",
            "2",
            "--to",
            "4",
        ])
        .arg("--json")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["grid"][0].as_u64(), Some(12));
    assert_eq!(v["steps"][0].as_u64(), Some(2));
    assert_eq!(v["steps"][1].as_u64(), Some(4));
    let w = &v["wall"];
    let total = w["total"].as_f64().unwrap();
    let parts: f64 = [
        "emit",
        "transfer",
        "projection",
        "viscosity",
        "advection",
        "surface",
        "transitions",
    ]
    .iter()
    .map(|k| w[*k].as_f64().unwrap())
    .sum();
    assert!(
        total > 0.0 && parts <= total * (1.0 + 1e-9),
        "{parts} > {total}"
    );
    assert!(v["iterations"].as_f64().unwrap() > 0.0);
    assert_eq!(v["solver"].as_str(), Some("cg-mic0"));
    let bad = codim()
        .args([
            "bench",
            "dam-break",
            "--resolution",
            "12",
            "--from",
            "5",
            "--to",
            "4",
        ])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("first ≤ last"));
}

/// `codim validate droplet-collision --tolerance` runs every solve to the tolerance given and
/// reports it; one outside (0, 0.1] is refused naming the range, and so is a grid of 0 cells
/// (the edited built-in is checked as a scene file is).
#[test]
fn validate_droplet_collision_takes_a_tolerance_in_range() {
    let o = codim()
        .args([
            "validate",
            "droplet-collision",
            "--resolution",
            "12",
            "--duration",
            "0.02",
            "--tolerance",
            "1e-6",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["tolerance"].as_f64(), Some(1e-6));
    assert_eq!(v["mass_change"].as_f64(), Some(0.0));
    for bad in ["3", "0", "-1e-6"] {
        let o = codim()
            .args([
                "validate",
                "droplet-collision",
                &format!("--tolerance={bad}"),
            ])
            .output()
            .unwrap();
        assert!(!o.status.success(), "--tolerance {bad} ran");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("(0, 0.1]"), "{err}");
    }
    // The built-in's other replaced fields go through the same checks.
    let o = codim()
        .args(["validate", "droplet-collision", "--resolution", "0"])
        .output()
        .unwrap();
    assert!(!o.status.success(), "--resolution 0 ran");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("domain.resolution"), "{err}");
}

/// The jet and film validations refuse parameters they cannot measure with, before any step:
/// a non-positive value or a length under the cells it needs, with a non-zero exit and a
/// message naming the flag.
#[test]
fn validations_refuse_unmeasurable_parameters_naming_the_flag() {
    for (args, flag) in [
        (&["fluid-chain", "--speed", "0"][..], "--speed"),
        (&["fluid-chain", "--cell", "0.01"][..], "--jet-radius"),
        (&["bursting-bubble", "--radius", "0"][..], "--radius"),
        (&["bursting-bubble", "--cell", "0.05"][..], "--radius"),
        (&["taylor-culick", "--thickness", "0"][..], "--thickness"),
        (&["dripping", "--fall", "0.0005"][..], "--fall"),
        (&["catenoid", "--cell", "0.02"][..], "--ring-radius"),
        (&["water-bell-gravity", "--duration", "0"][..], "--duration"),
        (
            &["water-bell-gravity", "--cell", "0.004"][..],
            "--disc-radius",
        ),
        (
            &["water-bell-gravity", "--disc-radius", "0.003"][..],
            "--disc-radius",
        ),
    ] {
        let out = codim().arg("validate").args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} ran");
        assert!(err.contains(&format!("error: {flag}")), "{args:?}: {err}");
    }
}

#[test]
fn validate_weak_tension_prints_json_and_refuses_a_grid_too_coarse() {
    let o = codim()
        .args([
            "validate",
            "weak-tension",
            "--resolution",
            "8",
            "--duration",
            "0.2",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["tension"]["coupling"], "explicit");
    assert_eq!(v["volume"]["kinetic"].as_array().map(Vec::len), Some(20));
    // The tension rides on the volume's own step: the peaks agree.
    let e = v["peak_error"].as_f64().unwrap();
    assert!(e.abs() < 0.05, "peak error {e}");
    assert_eq!(
        v["passed"].as_bool(),
        Some(v["failed"].as_array().unwrap().is_empty())
    );
    let o = codim()
        .args(["validate", "weak-tension", "--resolution", "4"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--resolution 4"), "{err}");
}

/// `--dump-system` on a scene that takes the explicit coupling (weak tension) is refused with
/// the reason and what to set, instead of running and writing nothing.
#[test]
fn dump_system_is_refused_where_the_explicit_coupling_has_no_coupled_system() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("weak.toml");
    let text = super::scene::SMALL
        .replace(
            "effects = [\"gravity\"]",
            "effects = [\"gravity\", \"surface-tension\"]",
        )
        .replace(
            "density = 1000.0",
            "density = 1000.0\nsurface_tension = 0.072",
        );
    std::fs::write(&scene, text).unwrap();
    let o = codim()
        .args(["run", scene.to_str().unwrap(), "--out"])
        .arg(dir.path().join("out"))
        .args(["--dump-system", "2"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("explicit coupling") && err.contains("monolithic"),
        "{err}"
    );
}
