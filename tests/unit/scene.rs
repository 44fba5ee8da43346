//! Scene files: every built-in scene, validation errors with their location, emitter sampling.

use codim::particles::Codim;
use codim::scene::{self, emit, Emitter, SceneError};
use codim::sim::Simulation;
use nalgebra::Vector3;

/// A small valid scene to break one field at a time.
pub const SMALL: &str = r#"name = "small"
effects = ["gravity"]

[domain]
min = [0.0, 0.0, 0.0]
max = [1.0, 0.5, 1.0]
resolution = 12

[time]
dt = 0.02
duration = 0.4
frame_rate = 25

[fluid]
density = 1000.0

[numerics]
transfer = "flip"
sampling = 2

[[emitter]]
kind = "box"
min = [0.0, 0.0, 0.0]
max = [0.4, 0.5, 0.5]
"#;

fn invalid(text: &str) -> (usize, usize, String, String) {
    match scene::parse(text, "t.toml") {
        Err(SceneError::Invalid {
            file,
            line,
            column,
            field,
            msg,
        }) => {
            assert_eq!(file, "t.toml");
            (line, column, field, msg)
        }
        other => panic!("expected an Invalid error, got {other:?}"),
    }
}

/// 1-based line of the first line of `text` containing `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

#[test]
fn every_builtin_scene_parses_and_says_whether_it_can_run() {
    // Every built-in scene runs; a jet scene sampled at 2 per cell waits for a sheet that is
    // resolved across (its sheet tears into rim at 3–4 particle layers).
    for (file, text) in scene::BUILTIN {
        let s = scene::parse(text, file).unwrap_or_else(|e| panic!("{file}: {e}"));
        let missing = s.missing_physics();
        assert!(missing.is_empty(), "{file} should run: {missing:?}");
        let jets = s.emitters.iter().any(|e| matches!(e, Emitter::Jet { .. }));
        if !jets || !s.effects.contains(&codim::scene::Effect::Transitions) {
            continue;
        }
        let coarse = text.replace(
            "sampling = 3",
            &format!("sampling = {}", codim::scene::MIN_JET_SAMPLING - 1),
        );
        let c = scene::parse(&coarse, file).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(!c.missing_physics().is_empty(), "{file} at sampling 2 runs");
        match Simulation::new(c) {
            Err(SceneError::NotRunnable { needs, .. }) => {
                assert!(needs.contains("sampling ≥ 3"), "{file}: {needs}")
            }
            Ok(_) => panic!("{file} must not run at sampling 2"),
            Err(e) => panic!("{file}: {e}"),
        }
    }
    // The files on disk are the built-in ones.
    for (file, text) in scene::BUILTIN {
        let disk = std::fs::read_to_string(format!("scenes/{file}")).unwrap();
        assert_eq!(disk, text, "{file}");
    }
}

#[test]
fn paper_scenes_carry_the_papers_parameters() {
    // paper App. E–F: Δt, σ and the grid of three scenes, as a check that the files were not
    // typed wrong.
    let get = |f: &str| {
        let (_, t) = scene::BUILTIN.iter().find(|(n, _)| *n == f).unwrap();
        scene::parse(t, f).unwrap()
    };
    let s = get("droplet-collision.toml");
    assert_eq!((s.time.dt, s.fluid.surface_tension), (0.005, Some(0.03)));
    assert_eq!(scene::grid_of(&s.domain).n, [64, 64, 64]);
    assert_eq!(s.numerics.sampling, 4);
    let s = get("waterbell.toml");
    assert_eq!((s.time.dt, s.fluid.surface_tension), (0.002, Some(0.0075)));
    assert_eq!(scene::grid_of(&s.domain).n, [192, 192, 192]);
    let s = get("fluid-chain.toml");
    assert_eq!(scene::grid_of(&s.domain).n, [96, 256, 96]);
    assert_eq!(s.numerics.sampling, 3);
}

#[test]
fn malformed_toml_is_a_syntax_error_with_its_line() {
    let text = SMALL.replace("dt = 0.02", "dt = = 0.02");
    match scene::parse(&text, "t.toml") {
        Err(SceneError::Syntax { line, .. }) => assert_eq!(line, line_of(&text, "dt = =")),
        other => panic!("{other:?}"),
    }
}

#[test]
fn an_unknown_field_is_rejected_with_its_name_and_line() {
    let text = SMALL.replace("density = 1000.0", "density = 1000.0\nviscosty = 0.1");
    match scene::parse(&text, "t.toml") {
        Err(e @ SceneError::Syntax { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("viscosty"), "{msg}");
            assert!(
                msg.starts_with(&format!("t.toml:{}:", line_of(&text, "viscosty"))),
                "{msg}"
            );
        }
        other => panic!("{other:?}"),
    }
    // Also inside an emitter.
    let text = SMALL.replace("kind = \"box\"", "kind = \"box\"\nradius = 0.1");
    assert!(matches!(
        scene::parse(&text, "t.toml"),
        Err(SceneError::Syntax { .. })
    ));
}

#[test]
fn zero_or_negative_time_step_is_rejected_at_its_line() {
    for bad in ["dt = 0.0", "dt = -0.01"] {
        let text = SMALL.replace("dt = 0.02", bad);
        let (line, _, field, msg) = invalid(&text);
        assert_eq!(field, "time.dt");
        assert_eq!(line, line_of(&text, bad));
        assert!(msg.contains("> 0"), "{msg}");
    }
}

#[test]
fn zero_or_negative_density_surface_tension_and_cell_size_are_rejected() {
    let cases = [
        ("density = 1000.0", "density = 0.0", "fluid.density"),
        ("density = 1000.0", "density = -5.0", "fluid.density"),
        (
            "density = 1000.0",
            "density = 1000.0\nsurface_tension = 0.0",
            "fluid.surface_tension",
        ),
        (
            "density = 1000.0",
            "density = 1000.0\nsurface_tension = -0.03",
            "fluid.surface_tension",
        ),
        ("resolution = 12", "cell_size = 0.0", "domain.cell_size"),
        ("resolution = 12", "cell_size = -0.1", "domain.cell_size"),
    ];
    for (from, to, field) in cases {
        let text = SMALL.replace(from, to);
        let (line, _, f, msg) = invalid(&text);
        assert_eq!(f, field, "{to}: {msg}");
        let last = to.lines().last().unwrap();
        assert_eq!(line, line_of(&text, last), "{to}");
    }
}

#[test]
fn an_emitter_outside_the_domain_is_rejected_at_its_table() {
    let text = SMALL.replace("max = [0.4, 0.5, 0.5]", "max = [0.4, 0.5, 1.5]");
    let (line, _, field, msg) = invalid(&text);
    assert_eq!(field, "emitter[0]");
    assert_eq!(line, line_of(&text, "[[emitter]]"));
    assert!(msg.contains("outside the domain"), "{msg}");
}

#[test]
fn an_empty_scene_is_rejected() {
    let cut = SMALL.find("[[emitter]]").unwrap();
    let (_, _, field, msg) = invalid(&SMALL[..cut]);
    assert_eq!(field, "emitter");
    assert!(msg.contains("empty"), "{msg}");
}

#[test]
fn contradictory_settings_are_rejected() {
    // Viscosity enabled without a value; solids without the effect; both grid sizes.
    let text = SMALL.replace(
        "effects = [\"gravity\"]",
        "effects = [\"gravity\", \"viscosity\"]",
    );
    assert_eq!(invalid(&text).2, "fluid.viscosity");
    let text = format!(
        "{SMALL}\n[[solid]]\nkind = \"plane\"\npoint = [0.0, 0.0, 0.1]\nnormal = [0.0, 0.0, 1.0]\n"
    );
    assert_eq!(invalid(&text).2, "effects");
    let text = SMALL.replace("resolution = 12", "resolution = 12\ncell_size = 0.1");
    assert_eq!(invalid(&text).2, "domain");
    let text = SMALL.replace("sampling = 2", "sampling = 5");
    let (_, _, f, msg) = invalid(&text);
    assert_eq!(f, "numerics.sampling");
    assert!(msg.contains("2, 3 or 4"));
}

#[test]
fn box_emitters_fill_their_cells_at_exactly_rest_density() {
    // The lattice is anchored at the domain corner: a box of whole cells holds sampling³
    // particles per cell, each of mass ρ s³, so its particle volume is the box volume.
    let s = 0.1 / 3.0;
    let e = Emitter::Box {
        min: [0.1, 0.2, 0.0],
        max: [0.5, 0.4, 0.3],
        velocity: [0.0; 3],
    };
    let pts = emit::sample(&e, s, Vector3::zeros());
    assert_eq!(pts.len(), 12 * 6 * 9);
    let vol = pts.len() as f64 * s.powi(3);
    assert!((vol - 0.4 * 0.2 * 0.3).abs() < 1e-12);
    // Outer layer codim 1, the rest codim 0.
    let skin = pts.iter().filter(|p| p.codim == Codim::Sheet).count();
    assert_eq!(skin, 12 * 6 * 9 - 10 * 4 * 7);
}

#[test]
fn sphere_emitters_are_shells_of_the_right_spacing_and_volume() {
    let (r, s) = (0.2, 0.01);
    let c = Vector3::new(0.5, 0.5, 0.5);
    let e = Emitter::Sphere {
        center: [0.5; 3],
        radius: r,
        velocity: [0.0; 3],
    };
    let pts = emit::sample(&e, s, Vector3::zeros());
    // Volume: N s³ against 4/3 π R³.
    let vol = pts.len() as f64 * s.powi(3);
    let exact = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    assert!((vol / exact - 1.0).abs() < 0.05, "{vol} vs {exact}");
    // The outer shell is codim 1 at radius R − s/2 with outward normals.
    for p in &pts {
        let d = (p.x - c).norm();
        if p.codim == Codim::Sheet {
            assert!((d - (r - 0.5 * s)).abs() < 1e-12);
            assert!((p.normal - (p.x - c) / d).norm() < 1e-12);
        } else {
            assert!(d < r - s);
        }
    }
    // Spacing: every particle's nearest neighbour is between 0.5 s and 1.5 s away (shells
    // along circles of latitude, not a lattice).
    use codim::neighbors::{NeighborSearch, RStarSearch};
    let x: Vec<Vector3<f64>> = pts.iter().map(|p| p.x).collect();
    let tree = RStarSearch::new(&x);
    let mut nb = Vec::new();
    for (i, p) in x.iter().enumerate() {
        nb.clear();
        tree.within(p, 1.5 * s, &mut nb);
        let near = nb
            .iter()
            .filter(|&&j| j != i)
            .map(|&j| (x[j] - p).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            near > 0.5 * s && near < 1.5 * s,
            "particle {i}: nearest {near}"
        );
    }
}

#[test]
fn jet_layers_have_a_codim_one_outline() {
    let s = 0.002;
    let layer = emit::jet_layer(&[0.0; 3], &[0.0, -1.0, 0.0], 0.008, s, 0.01);
    assert!(!layer.is_empty());
    for p in &layer {
        assert!((p.x.y + 0.01).abs() < 1e-12, "layer lies in its plane");
        let rho = (p.x.x * p.x.x + p.x.z * p.x.z).sqrt();
        assert!(rho < 0.008);
        assert_eq!(
            p.codim == Codim::Sheet,
            (rho - (0.008 - 0.5 * s)).abs() < 1e-12
        );
    }
    // Its area: N s² against π r².
    let area = layer.len() as f64 * s * s;
    let exact = std::f64::consts::PI * 0.008f64.powi(2);
    assert!((area / exact - 1.0).abs() < 0.1, "{area} vs {exact}");
}

/// Typed numerics at the scene's edge: an unknown solver is a syntax error at its line; a
/// coupled solver that needs symmetry and a film-only coupling of a volume are refused with
/// the field named; a valid coupling round-trips through the scene as run; so do the solver
/// precisions, an unknown one refused at its line.
#[test]
fn numerics_names_are_checked_where_they_are_written() {
    let text = SMALL.replace("sampling = 2", "sampling = 2\nsolver = \"qr-magic\"");
    match scene::parse(&text, "t.toml") {
        Err(SceneError::Syntax { line, msg, .. }) => {
            assert_eq!(line, line_of(&text, "qr-magic"));
            assert!(msg.contains("unknown solver `qr-magic`"), "{msg}");
        }
        other => panic!("expected a syntax error, got {other:?}"),
    }
    let text = SMALL.replace("sampling = 2", "sampling = 2\ncoupled_solver = \"cg-mic0\"");
    let (line, _, field, msg) = invalid(&text);
    assert_eq!(field, "numerics.coupled_solver");
    assert_eq!(line, line_of(&text, "coupled_solver"));
    assert!(msg.contains("symmetric"), "{msg}");
    let text = SMALL.replace("sampling = 2", "sampling = 2\ncoupling = \"film-only\"");
    let (_, _, field, msg) = invalid(&text);
    assert_eq!(field, "numerics.coupling");
    assert!(msg.contains("volume"), "{msg}");
    let text = SMALL.replace("sampling = 2", "sampling = 2\ncoupling = \"split\"");
    let s = scene::parse(&text, "t.toml").expect("valid");
    assert_eq!(s.numerics.coupling, scene::CouplingKind::Split);
    let again = scene::parse(&toml::to_string(&s).expect("serialises"), "again").expect("valid");
    assert_eq!(again, s);
    // Solver precisions: an unknown one is a syntax error at its line naming the known ones;
    // the defaults are f64 for the grid systems and mixed for the coupled one.
    let text = SMALL.replace("sampling = 2", "sampling = 2\ncoupled_precision = \"half\"");
    match scene::parse(&text, "t.toml") {
        Err(SceneError::Syntax { line, msg, .. }) => {
            assert_eq!(line, line_of(&text, "half"));
            assert!(msg.contains("'half'") && msg.contains("refined"), "{msg}");
        }
        other => panic!("expected a syntax error, got {other:?}"),
    }
    let text = SMALL.replace(
        "sampling = 2",
        "sampling = 2\nsolver_precision = \"refined\"",
    );
    let s = scene::parse(&text, "t.toml").expect("valid");
    assert_eq!(
        s.numerics.solver_precision,
        codim::solver::Precision::Refined
    );
    assert_eq!(
        s.numerics.coupled_precision,
        codim::solver::Precision::Mixed
    );
    let again = scene::parse(&toml::to_string(&s).expect("serialises"), "again").expect("valid");
    assert_eq!(again, s);
}

/// [`SMALL`] with surface tension `sigma` (N/m), step `dt` (s) and `extra` lines in
/// `[numerics]`.
fn with_tension(sigma: &str, dt: &str, extra: &str) -> String {
    SMALL
        .replace(
            r#"effects = ["gravity"]"#,
            r#"effects = ["gravity", "surface-tension"]"#,
        )
        .replace(
            "density = 1000.0",
            &format!("density = 1000.0\nsurface_tension = {sigma}"),
        )
        .replace("dt = 0.02", &format!("dt = {dt}"))
        .replace("sampling = 2", &format!("sampling = 2\n{extra}"))
}

#[test]
fn a_step_far_above_the_capillary_limit_is_refused_with_the_largest_that_passes() {
    // Δx = 1/12 m, σ = 1000 N/m: Δt_c = √(ρ Δx³ / (2π σ)) = 9.60e-3 s, computed here.
    let tension = |dt: &str, extra: &str| with_tension("1000.0", dt, extra);
    let limit = (1000.0 * (1.0f64 / 12.0).powi(3) / (2.0 * std::f64::consts::PI * 1000.0)).sqrt();
    let s = scene::parse(&tension("0.02", ""), "t.toml").expect("parses: the check is at build");
    match Simulation::new(s) {
        Err(e @ SceneError::CapillaryStep { .. }) => {
            let SceneError::CapillaryStep {
                limit: l, largest, ..
            } = &e
            else {
                unreachable!()
            };
            assert!((l - limit).abs() < 1e-12 * limit, "{l} vs {limit}");
            assert!((largest - 1.5 * limit).abs() < 1e-12, "{largest}");
            let msg = e.to_string();
            assert!(
                msg.contains("max_capillary_ratio") && msg.contains("2.08×"),
                "{msg}"
            );
        }
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("2.08× the capillary limit must be refused"),
    }
    // Just inside the default 1.5×, and with the check turned off, it builds.
    let s = scene::parse(&tension("0.0143", ""), "t.toml").unwrap();
    assert!(Simulation::new(s).is_ok());
    let s = scene::parse(&tension("0.02", "max_capillary_ratio = inf"), "t.toml").unwrap();
    assert!(Simulation::new(s).is_ok());
    // A ratio that allows no step at all is a field error.
    let bad = tension("0.02", "max_capillary_ratio = 0.0");
    let (_, _, field, _) = invalid(&bad);
    assert_eq!(field, "numerics.max_capillary_ratio");
}

/// `capillary_step = "substep"`: the same 2.08× step is taken in ⌈2.08 / 1.5⌉ = 2 steps of
/// half the file's Δt; the duration and the frames keep the file's times; a tension so stiff
/// that it would take more than a thousand substeps is refused, naming the count.
#[test]
fn a_step_above_the_capillary_check_is_substepped_when_the_scene_asks() {
    let tension = |sigma: &str| with_tension(sigma, "0.02", "capillary_step = \"substep\"");
    let file = scene::parse(&tension("1000.0"), "t.toml").expect("parses");
    assert_eq!(file.numerics.capillary_step, scene::CapillaryStep::Substep);
    let mut sim = Simulation::new(file.clone()).expect("substepped, not refused");
    assert_eq!(sim.capillary_substeps, 2);
    assert!(
        (sim.scene.time.dt - 0.01).abs() < 1e-15,
        "{}",
        sim.scene.time.dt
    );
    assert!(sim.scene.time.dt <= 1.5 * scene::capillary_limit(&file).unwrap());
    assert_eq!(sim.scene.time.duration, file.time.duration);
    assert_eq!(sim.scene.total_steps(), 2 * file.total_steps());
    assert_eq!(sim.scene.steps_per_frame(), 2 * file.steps_per_frame());
    let st = sim.step().expect("a substep");
    assert!((st.time - 0.01).abs() < 1e-15, "{}", st.time);
    // Within the check nothing is divided.
    let calm = scene::parse(&tension("100.0"), "t.toml").unwrap();
    let sim = Simulation::new(calm).unwrap();
    assert_eq!((sim.capillary_substeps, sim.scene.time.dt), (1, 0.02));
    // σ = 1e9 N/m: Δt_c = √(ρΔx³/(2πσ)) = 9.60e-6 s, so 0.02 s would take
    // ⌈0.02 / (1.5 Δt_c)⌉ = 1,390 substeps.
    let stiff = scene::parse(&tension("1e9"), "t.toml").unwrap();
    let limit = (1000.0 * (1.0f64 / 12.0).powi(3) / (2.0 * std::f64::consts::PI * 1e9)).sqrt();
    let k = (0.02 / (1.5 * limit)).ceil();
    assert_eq!(k, 1390.0);
    match Simulation::new(stiff) {
        Err(e @ SceneError::TooManySubsteps { .. }) => {
            assert!(e.to_string().contains("1390"), "{e}")
        }
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("a thousand substeps must be refused"),
    }
}

#[test]
fn transitions_without_surface_tension_are_refused_rather_than_ignored() {
    let text = SMALL.replace(
        r#"effects = ["gravity"]"#,
        r#"effects = ["gravity", "transitions"]"#,
    );
    let (line, _, field, msg) = invalid(&text);
    assert_eq!(field, "effects");
    assert_eq!(line, line_of(&text, "effects ="));
    assert!(msg.contains("surface-tension"), "{msg}");
}

/// Gravity, viscosity or wind written into `[fluid]` of a scene whose `effects` leave it off
/// would be ignored without a word; the scene is refused at the field, and parses once the
/// effect is listed.
#[test]
fn a_fluid_field_for_an_effect_left_off_is_refused_rather_than_ignored() {
    let no_effects = SMALL.replace(r#"effects = ["gravity"]"#, "effects = []");
    for (field, line, effect) in [
        ("gravity", "gravity = [0.0, 0.0, -9.81]", "\"gravity\""),
        ("viscosity", "viscosity = 0.001", "\"viscosity\""),
        ("wind", "wind = [1.0, 0.0, 0.0]", "\"wind\""),
    ] {
        let text = no_effects.replace("density = 1000.0", &format!("density = 1000.0\n{line}"));
        let (at, _, got, msg) = invalid(&text);
        assert_eq!(got, format!("fluid.{field}"), "{msg}");
        assert_eq!(at, line_of(&text, line), "{msg}");
        assert!(msg.contains(&format!("`{field}`")), "{msg}");
        let listed = text.replace("effects = []", &format!("effects = [{effect}]"));
        let listed = if field == "wind" {
            // A wind acts on films: give the scene one, so that only the field is tested.
            listed
                .replace(
                    "effects = [\"wind\"]",
                    "effects = [\"wind\", \"surface-tension\"]",
                )
                .replace(
                    "density = 1000.0",
                    "density = 1000.0\nsurface_tension = 0.03",
                )
        } else {
            listed
        };
        if let Err(e) = scene::parse(&listed, "t.toml") {
            panic!("{field} with its effect listed: {e}");
        }
    }
    // Left to its default, gravity is no field of the text: the scene without it parses, and
    // so does the scene as a run writes it out (`scene.toml` of its output folder).
    let parsed = scene::parse(&no_effects, "t.toml").expect("no field, no effect");
    let written = toml::to_string(&parsed).expect("serialises");
    if let Err(e) = scene::parse(&written, "scene.toml") {
        panic!("the written scene reads back: {e}");
    }
}

#[test]
fn the_immersed_skin_takes_its_capillary_limit_at_the_particle_spacing() {
    // σ = 10 N/m, Δx = 1/12 m, sampling 2: Δt_c = 9.60e-2 s at Δx, 3.39e-2 s at Δx/2.
    let text = SMALL
        .replace(
            r#"effects = ["gravity"]"#,
            r#"effects = ["gravity", "surface-tension"]"#,
        )
        .replace(
            "density = 1000.0",
            "density = 1000.0\nsurface_tension = 10.0",
        )
        .replace("dt = 0.02", "dt = 0.06")
        .replace("duration = 0.4", "duration = 0.6");
    let cell = (1000.0 * (1.0f64 / 12.0).powi(3) / (2.0 * std::f64::consts::PI * 10.0)).sqrt();
    let s = scene::parse(&text, "t.toml").unwrap();
    let at_cell = scene::capillary_limit(&s).unwrap();
    assert!((at_cell - cell).abs() < 1e-12, "{at_cell} vs {cell}");
    assert!(Simulation::new(s).is_ok(), "0.6× the cell's limit");
    let imm = text.replace("sampling = 2", "sampling = 2\ncoupling = \"immersed\"");
    let s = scene::parse(&imm, "t.toml").unwrap();
    let spacing = scene::capillary_limit(&s).unwrap();
    assert!((spacing - cell / 8f64.sqrt()).abs() < 1e-12, "{spacing}");
    assert!(
        matches!(Simulation::new(s), Err(SceneError::CapillaryStep { .. })),
        "1.8× the spacing's"
    );
}

#[test]
fn the_grid_viscosity_form_and_the_skin_shift_are_read_and_wrong_ones_refused() {
    use codim::grid::viscosity::ViscosityForm;
    let s = scene::parse(SMALL, "t.toml").unwrap();
    assert_eq!(s.numerics.grid_viscosity, ViscosityForm::Decoupled);
    let stress = SMALL.replace("sampling = 2", "sampling = 2\ngrid_viscosity = \"stress\"");
    let s = scene::parse(&stress, "t.toml").unwrap();
    assert_eq!(s.numerics.grid_viscosity, ViscosityForm::Stress);
    let bad = SMALL.replace("sampling = 2", "sampling = 2\ngrid_viscosity = \"full\"");
    match scene::parse(&bad, "t.toml") {
        Err(SceneError::Syntax { line, msg, .. }) => {
            assert_eq!(line, line_of(&bad, "grid_viscosity ="));
            assert!(msg.contains("decoupled") && msg.contains("stress"), "{msg}");
        }
        other => panic!("expected a syntax error naming the choices, got {other:?}"),
    }
    let s = scene::parse(
        &SMALL.replace("sampling = 2", "sampling = 2\nskin_shift = 0.05"),
        "t.toml",
    )
    .unwrap();
    assert_eq!(s.numerics.skin_shift, 0.05);
    let bad = SMALL.replace("sampling = 2", "sampling = 2\nskin_shift = 0.5");
    let (_, _, field, _) = invalid(&bad);
    assert_eq!(field, "numerics.skin_shift");
}

#[test]
fn box_and_jet_skins_start_with_outward_normals() {
    // A box's outermost layer: each face's normal, a corner's along the diagonal.
    let e = Emitter::Box {
        min: [0.0, 0.0, 0.0],
        max: [0.004, 0.004, 0.002],
        velocity: [0.0; 3],
    };
    let samples = emit::sample(&e, 0.001, Vector3::zeros());
    let c = Vector3::new(0.002, 0.002, 0.001);
    let skin: Vec<_> = samples.iter().filter(|s| s.codim == Codim::Sheet).collect();
    assert!(!skin.is_empty());
    for s in &skin {
        assert!(
            (s.normal.norm() - 1.0).abs() < 1e-12,
            "unit normal at {:?}",
            s.x
        );
        assert!(s.normal.dot(&(s.x - c)) > 0.0, "outward at {:?}", s.x);
    }
    let corner = skin
        .iter()
        .find(|s| (s.x - Vector3::new(0.0005, 0.0005, 0.0005)).norm() < 1e-12)
        .expect("a corner point");
    assert!((corner.normal - Vector3::new(-1.0, -1.0, -1.0).normalize()).norm() < 1e-12);
    // A jet layer's outline: radial, across the jet.
    let layer = emit::jet_layer(&[0.0, 0.0, 0.0], &[0.0, 0.0, 1.0], 0.003, 0.001, 0.002);
    for s in layer.iter().filter(|s| s.codim == Codim::Sheet) {
        let radial = Vector3::new(s.x.x, s.x.y, 0.0).normalize();
        assert!(
            (s.normal - radial).norm() < 1e-12,
            "jet outline normal at {:?}",
            s.x
        );
    }
}

/// A bad `fluid.rim_modulation` is refused at the field that is wrong: without `rim-tension`,
/// fewer than two corners, an amplitude that would make the tension negative, a zero axis.
#[test]
fn a_bad_rim_modulation_names_its_field() {
    let with = |effects: &str, table: &str| {
        SMALL.replace(r#"effects = ["gravity"]"#, effects).replace(
            "density = 1000.0",
            &format!("density = 1000.0\nsurface_tension = 0.03\nrim_modulation = {table}"),
        )
    };
    let on = r#"effects = ["surface-tension", "rim-tension"]"#;
    let good = "{ corners = 6, amplitude = 0.5, center = [0.5, 0.2, 0.5] }";
    assert!(scene::parse(&with(on, good), "t.toml").is_ok());
    let cases = [
        (
            r#"effects = ["surface-tension"]"#,
            good,
            "fluid.rim_modulation",
        ),
        (
            on,
            "{ corners = 1, amplitude = 0.5, center = [0.5, 0.2, 0.5] }",
            "fluid.rim_modulation.corners",
        ),
        (
            on,
            "{ corners = 6, amplitude = 1.0, center = [0.5, 0.2, 0.5] }",
            "fluid.rim_modulation.amplitude",
        ),
        (
            on,
            "{ corners = 6, amplitude = 0.5, center = [0.5, 0.2, 0.5], axis = [0.0, 0.0, 0.0] }",
            "fluid.rim_modulation.axis",
        ),
    ];
    for (effects, table, field) in cases {
        let (_, _, f, msg) = invalid(&with(effects, table));
        assert_eq!(f, field, "{table}: {msg}");
    }
}

#[test]
fn a_disc_solids_distance_is_exact_on_its_faces_rim_and_edge_and_bad_discs_are_refused() {
    // A disc of radius 0.2 and thickness 0.1 about (0.5, 0.25, 0.5), its axis along y
    // (given unnormalised): the signed distance is exact above a face, beside the rim,
    // diagonally off the edge and inside.
    let disc = scene::Solid::Disc {
        center: [0.5, 0.25, 0.5],
        axis: [0.0, 3.0, 0.0],
        radius: 0.2,
        thickness: 0.1,
    };
    let d = |x: [f64; 3]| emit::solid_distance(std::slice::from_ref(&disc), &Vector3::from(x));
    assert!(
        (d([0.55, 0.45, 0.5]) - 0.15).abs() < 1e-12,
        "above the top face"
    );
    assert!(
        (d([0.5, 0.0, 0.45]) - 0.2).abs() < 1e-12,
        "below the bottom face"
    );
    assert!((d([0.5, 0.25, 0.9]) - 0.2).abs() < 1e-12, "beside the rim");
    // Off the edge: 0.3 out in radius and 0.4 above the face, distance 0.5.
    let r = 0.5 / std::f64::consts::SQRT_2;
    assert!(
        (d([0.5 + r, 0.7, 0.5 + r]) - 0.5).abs() < 1e-12,
        "off the edge"
    );
    assert!((d([0.5, 0.25, 0.5]) + 0.05).abs() < 1e-12, "at the centre");
    assert!(
        (d([0.5, 0.25, 0.69]) + 0.01).abs() < 1e-12,
        "inside, near the rim"
    );
    // The scene's checks name the field.
    let base = |radius: &str, axis: &str| {
        format!(
            "{}\n[[solid]]\nkind = \"disc\"\ncenter = [0.5, 0.25, 0.5]\naxis = {axis}\nradius = {radius}\nthickness = 0.05\n",
            SMALL.replace("effects = [\"gravity\"]", "effects = [\"gravity\", \"solids\"]")
        )
    };
    assert!(scene::parse(&base("0.1", "[0.0, 1.0, 0.0]"), "t.toml").is_ok());
    assert_eq!(
        invalid(&base("0.0", "[0.0, 1.0, 0.0]")).2,
        "solid[0].radius"
    );
    assert_eq!(invalid(&base("0.1", "[0.0, 0.0, 0.0]")).2, "solid[0].axis");
}
