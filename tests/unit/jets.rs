//! A jet's pipe: the liquid leaves the nozzle at the jet's speed and nothing flows back.

use codim::particles::Codim;
use codim::scene;
use codim::sim::Simulation;

/// One jet down the y axis, r = 4 mm at 0.2 m/s from y = 20 mm, Δx 1 mm, sampling 2, with
/// surface tension, for 30 steps of 1 ms.
fn jet(pipe: bool) -> Simulation {
    let text = format!(
        r#"
name = "jet"
effects = ["surface-tension"]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.024, 0.024, 0.024]
resolution = 24
[time]
dt = 0.001
duration = 0.03
[fluid]
surface_tension = 0.03
[numerics]
sampling = 2
[[emitter]]
kind = "jet"
center = [0.012, 0.02, 0.012]
direction = [0.0, -1.0, 0.0]
radius = 0.004
speed = 0.2
pipe = {pipe}
"#
    );
    let s = scene::parse(&text, "jet").expect("scene");
    let mut sim = Simulation::new(s).expect("simulation");
    for _ in 0..30 {
        sim.step().expect("step");
    }
    sim
}

/// With its pipe the jet is a column: no liquid behind the nozzle's disc or, within 3 mm of
/// it, wider than the nozzle by more than a spacing, and its volume moves at about the jet's
/// speed (measured +11%: at We = 11 the tension narrows the column, which speeds it up; the
/// bound is −10%…+20%). The
/// bare disc (`pipe = false`) lets the liquid flow back around it and slows the jet, which
/// shows that the checks can fail.
#[test]
fn a_jet_leaves_its_pipe_at_its_speed_and_nothing_flows_back() {
    let (y0, c, u, r) = (0.02, [0.012, 0.012], 0.2, 0.004);
    let report = |pipe: bool| {
        let sim = jet(pipe);
        let p = &sim.state.particles;
        let s = sim.spacing;
        let behind = (0..p.len()).filter(|&i| p.x[i].y > y0 + s).count();
        // Within 3 mm of the disc (the head beyond widens as it slows).
        let wide = (0..p.len())
            .filter(|&i| p.x[i].y > y0 - 0.003 && (p.x[i].x - c[0]).hypot(p.x[i].z - c[1]) > r + s)
            .count();
        let vol: Vec<usize> = (0..p.len())
            .filter(|&i| p.codim[i] == Codim::Volume)
            .collect();
        let vy = vol.iter().map(|&i| p.u[i].y).sum::<f64>() / vol.len() as f64;
        println!(
            "pipe {pipe}: {} particles, {behind} behind the disc, {wide} wider than the nozzle, volume speed {:.3} m/s",
            p.len(),
            -vy
        );
        (behind, wide, -vy)
    };
    let (behind, wide, speed) = report(true);
    assert_eq!(behind, 0);
    assert_eq!(wide, 0);
    assert!(speed > 0.9 * u && speed < 1.2 * u, "{speed}");
    let (behind, _, speed) = report(false);
    assert!(behind > 0 && speed < 0.9 * u, "{behind}, {speed}");
}

/// The box's open faces: a dam break (APIC, gravity along −z) in a box open at `x+` loses the
/// liquid that reaches that face, and what is left plus what `stats.outflow` counted is the
/// start's mass to round-off; the same box closed keeps every particle.
#[test]
fn liquid_leaves_by_an_open_face_with_its_mass_counted() {
    let run = |outflow: &str| {
        let text = format!(
            r#"
name = "open"
effects = ["gravity"]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.4, 0.2, 0.2]
resolution = 16
{outflow}
[time]
dt = 0.01
duration = 1.0
[numerics]
transfer = "apic"
[[emitter]]
kind = "box"
min = [0.0, 0.0, 0.0]
max = [0.15, 0.2, 0.15]
"#
        );
        let s = scene::parse(&text, "open").expect("scene");
        let mut sim = Simulation::new(s).expect("simulation");
        let m0: f64 = sim.state.particles.m.iter().sum();
        let n0 = sim.state.particles.len();
        let (mut gone, mut left) = (0.0, 0);
        for _ in 0..60 {
            let st = sim.step().expect("step");
            gone += st.outflow.mass;
            left += st.outflow.particles;
        }
        let m1: f64 = sim.state.particles.m.iter().sum();
        println!(
            "{outflow:?}: {n0} → {} particles, {left} left with {gone:.4e} kg of {m0:.4e}",
            sim.state.particles.len()
        );
        assert!((m1 + gone - m0).abs() <= 1e-12 * m0);
        assert_eq!(sim.state.particles.len() + left, n0);
        left
    };
    assert!(run("outflow = [\"x+\"]") > 100);
    assert_eq!(run(""), 0);
}

/// Liquid above an open floor drains out completely: particles held half a cell inside the
/// side walls by the advection's clamp keep falling (they stopped there, their velocity
/// growing by gravity but their positions frozen, while the grid's stencil had no value in
/// the half cell at a wall).
#[test]
fn liquid_above_an_open_floor_drains_out_completely() {
    let text = r#"
name = "floor"
effects = ["gravity"]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.2, 0.2]
resolution = 8
outflow = ["z-"]
[time]
dt = 0.005
duration = 0.4
[numerics]
sampling = 3
[[emitter]]
kind = "box"
min = [0.0, 0.0, 0.05]
max = [0.2, 0.1, 0.15]
"#;
    let mut sim = Simulation::new(scene::parse(text, "floor").unwrap()).unwrap();
    let n0 = sim.state.particles.len();
    let mut steps = 0;
    while !sim.state.particles.is_empty() && steps < 80 {
        sim.step().expect("step");
        steps += 1;
    }
    // Free fall from 0.15 m takes 0.175 s (35 steps): allow 60.
    assert!(
        sim.state.particles.is_empty() && steps <= 60,
        "{} of {n0} particles left after {steps} steps",
        sim.state.particles.len()
    );
}

/// A hard case: two opposed jets at 0.4 m/s (twice the fluid chain's 0.2 m/s, the fastest of
/// the paper's jets), r = 3 mm, 4 mm from the mid-plane, at the paper's sampling 3, 40 steps of
/// 1 ms (they meet at step ~10 and spread a sheet). Every step succeeds without the direct
/// LU's fallback, the box holds the jets' flux `ρQt` (within 5%: whole layers), and the
/// kinetic energy stays below the `½ ρQt U²` the jets brought in.
#[test]
fn two_jets_at_twice_the_papers_speed_spread_a_sheet_without_blowing_up() {
    use codim::validate::water_bell::{run, Params};
    let p = Params {
        jet_radius: 0.003,
        speed: 0.4,
        gap: 0.004,
        duration: 0.04,
        ..Params::default()
    };
    let mut fallbacks = 0;
    let r = run(&p, &mut |st, _| {
        fallbacks += usize::from(st.pressure.fallback)
    })
    .expect("run");
    assert_eq!(fallbacks, 0, "steps that fell back to the direct LU");
    assert!(r.flux_error.abs() < 0.05, "flux {:+.3}", r.flux_error);
    let brought = 0.5 * p.density * p.flow_rate() * p.duration * p.speed * p.speed;
    assert!(
        r.peak_kinetic_energy.is_finite() && r.peak_kinetic_energy < brought,
        "peak kinetic energy {:e} J against {:e} J brought in",
        r.peak_kinetic_energy,
        brought
    );
    let spread = r.final_edge.expect("a sheet");
    assert!(
        spread > 2.0 * p.jet_radius,
        "the jets did not spread: {spread}"
    );
}

/// The fluid chain's first link (Bush & Hasha 2004): two jets at 90° (r = 3 mm, at the paper's
/// Weber number ρU²a/σ ≈ 7) spread a sheet normal to their plane, the fitted normal within
/// 20° of the axis across the jets' plane and the sheet at least 1.5 times wider across than
/// thick. At We = 2.7 (0.2 m/s) they merge into a stream instead, no flatter across than along,
/// which shows the check can fail.
#[test]
fn two_jets_at_ninety_degrees_spread_a_sheet_normal_to_their_plane() {
    use codim::validate::fluid_chain::{run, Params};
    let link = |speed: f64| {
        let p = Params {
            speed,
            duration: 0.045,
            ..Params::default()
        };
        let r = run(&p, &mut |_, _| {}).expect("run");
        (r.tilt.expect("a sheet"), r.aspect.expect("a sheet"))
    };
    let (tilt, aspect) = link(0.33);
    assert!(
        tilt < 20.0 && aspect > 1.5,
        "tilt {tilt:.1}°, aspect {aspect:.2}"
    );
    let (tilt, aspect) = link(0.2);
    assert!(
        aspect < 1.5,
        "a sheet at We 2.7: tilt {tilt:.1}°, aspect {aspect:.2}"
    );
}

/// The second moment `[xx, zz, xz]` of an ellipse of axes `major`, `minor` whose major axis
/// lies at `phi` degrees from `x`.
fn ellipse(major: f64, minor: f64, phi: f64) -> [f64; 3] {
    let (s, c) = phi.to_radians().sin_cos();
    let (a, b) = (major * major, minor * minor);
    [
        a * c * c + b * s * s,
        a * s * s + b * c * c,
        (a - b) * s * c,
    ]
}

/// The links are found from slices' moments: a link spread along `z` (tilted 10°), a round
/// node, a link spread along `x` and a round tail give two links at their orientations, the
/// turn between them 90°, and a link whose axis swings by 60° without a node is two links.
#[test]
fn a_chains_links_are_runs_of_elongated_slices_split_at_round_nodes() {
    use codim::validate::fluid_chain::{links, Slice};
    let slices = |shapes: &[(f64, f64, f64)]| -> Vec<Slice> {
        shapes
            .iter()
            .enumerate()
            .map(|(k, &(major, minor, phi))| Slice {
                y: -0.001 * k as f64,
                particles: 100,
                moment: ellipse(major, minor, phi),
            })
            .collect()
    };
    let chain = slices(&[
        (2.0, 1.0, 100.0),
        (2.5, 1.0, 98.0),
        (2.0, 1.0, 102.0),
        (1.05, 1.0, 40.0),
        (1.0, 1.0, 0.0),
        (1.6, 1.0, 2.0),
        (1.8, 1.0, 178.0),
        (1.05, 1.0, 120.0),
    ]);
    let found = links(&chain);
    assert_eq!(found.len(), 2, "{found:?}");
    assert!((found[0].orientation - 100.0).abs() < 2.0, "{found:?}");
    assert!((found[0].peak_aspect - 2.5).abs() < 1e-9, "{found:?}");
    assert!((found[0].top - 0.0).abs() < 1e-12 && (found[0].bottom + 0.002).abs() < 1e-12);
    let o = found[1].orientation;
    assert!(o.min(180.0 - o) < 2.0, "{found:?}");
    let d = (found[0].orientation - o).rem_euclid(180.0);
    assert!((d.min(180.0 - d) - 90.0).abs() < 12.0, "{found:?}");
    let swing = slices(&[(2.0, 1.0, 0.0), (2.0, 1.0, 20.0), (2.0, 1.0, 60.0)]);
    assert_eq!(links(&swing).len(), 2, "{:?}", links(&swing));
}

/// A dripping jet's free piece of `volume` (m³) centred at height `y` (m), falling at 1 m/s.
fn free_piece(volume: f64, y: f64) -> codim::validate::dripping::Piece {
    codim::validate::dripping::Piece {
        volume,
        centre: nalgebra::Vector3::new(0.0, y, 0.0),
        velocity: nalgebra::Vector3::new(0.0, -1.0, 0.0),
    }
}

/// One step's pieces of a dripping jet: its tip at `tip` (m) and the `free` pieces.
fn tip_step(
    tip: f64,
    free: Vec<codim::validate::dripping::Piece>,
) -> codim::validate::dripping::Pieces {
    codim::validate::dripping::Pieces {
        tip: Some(tip),
        free,
        section: Vec::new(),
    }
}

/// A synthetic dripping jet: a column of particles hanging from the nozzle, a gap of `2Δx`
/// 40 mm below it and a drop below that. The pieces give the jet's tip at the gap, the drop as
/// one free piece with its volume, centre and velocity, the profile the jet's speed. The census
/// counts a drop whose centre crossed the plane in the step (once: not again one step later, not
/// a drop still above it), sums a fleck below `DROP_CELLS` apart, follows the tip from the
/// first drop on and counts the steps the jet touches the floor; the breakup's `R` is
/// `√(Q/(πU))` at the tips' mean depth.
#[test]
fn a_dripping_jets_drops_are_counted_once_at_the_plane_beside_its_local_radius() {
    use codim::particles::{ParticleInit, Particles};
    use codim::validate::dripping::{
        breakup, empty_profile, finish_profile, pieces, pinch_ratios, Census, Params, Pinch,
        COUNT_CELLS, DROP_CELLS,
    };
    use nalgebra::Vector3;
    let p = Params::default();
    let dx = p.cell;
    let top = 0.1; // the nozzle's height at the defaults (fall 0.1 m, Δx 1 mm)
    let (m, s) = (1e-6, dx / 3.0);
    let mut parts = Particles::new();
    let mut add = |y: f64, u: f64| {
        parts.push(ParticleInit {
            x: Vector3::new(0.0, y, 0.0),
            u: Vector3::new(0.0, -u, 0.0),
            m,
            r: 0.0,
            codim: Codim::Volume,
        });
    };
    // The jet: nozzle down to 40 mm below it at 0.5 m/s; the drop: 42–50 mm below at 0.9 m/s.
    for k in 0..=120 {
        add(top - k as f64 * s, 0.5);
    }
    let drop: Vec<f64> = (0..=24).map(|k| top - 0.042 - k as f64 * s).collect();
    for &y in &drop {
        add(y, 0.9);
    }
    let mut profile = empty_profile(&p);
    let seen = pieces(&parts, &p, &mut profile);
    let tip = seen.tip.expect("a jet hangs from the nozzle");
    assert!((tip - (top - 0.040)).abs() < 1e-12, "{seen:?}");
    assert_eq!(seen.free.len(), 1, "{seen:?}");
    let q = seen.free[0];
    let mean = drop.iter().sum::<f64>() / drop.len() as f64;
    assert!(
        (q.volume - drop.len() as f64 * m / 1000.0).abs() < 1e-15,
        "{q:?}"
    );
    assert!((q.centre.y - mean).abs() < 1e-12 && (q.velocity.y + 0.9).abs() < 1e-12);
    finish_profile(&p, &mut profile);
    assert!((profile[20].speed - 0.5).abs() < 1e-12, "{:?}", profile[20]);
    assert_eq!(profile[45].steps, 0, "the drop is not the jet");
    let b = breakup(&p, &profile, &[0.0395, 0.0395]).expect("the jet reaches 39.5 mm");
    let r = (p.flow_rate() / (std::f64::consts::PI * 0.5)).sqrt();
    assert!(
        (b.radius - r).abs() < 1e-12 && b.spread.abs() < 1e-12,
        "{b:?}"
    );
    assert!(
        breakup(&p, &profile, &[0.045]).is_none(),
        "the jet never reached 45 mm"
    );
    let v = 30.0 * dx.powi(3);
    let at = |depth: f64| Pinch {
        t: 0.0,
        depth,
        volume: v,
        satellites: 0.0,
    };
    let ratios = pinch_ratios(&p, &profile, &[at(0.02), at(0.045)]);
    assert!((ratios[0].expect("reached") - v / (std::f64::consts::PI * r.powi(3))).abs() < 1e-9);
    assert_eq!(ratios[1], None, "no speed where the jet never reached");

    let (plane, dt) = (COUNT_CELLS * dx, 0.0025);
    let big = DROP_CELLS * dx.powi(3) * 3.0;
    let mut c = Census::new(&p);
    c.observe(
        0.01,
        dt,
        &tip_step(0.06, vec![free_piece(big, plane + 0.001)]),
    ); // above the plane
    assert!(
        c.tips.is_empty(),
        "no tip is followed before the first drop"
    );
    c.observe(
        0.02,
        dt,
        &tip_step(0.06, vec![free_piece(big, plane - 0.001)]),
    ); // crossed it
    c.observe(
        0.03,
        dt,
        &tip_step(0.065, vec![free_piece(big, plane - 0.0035)]),
    ); // below: counted once
    c.observe(
        0.04,
        dt,
        &tip_step(0.001, vec![free_piece(0.5 * big / 3.0, plane - 0.002)]),
    ); // a fleck
    c.observe(
        0.05,
        dt,
        &tip_step(0.07, vec![free_piece(2.0 * big, plane - 0.0005)]),
    );
    assert_eq!(c.drops.len(), 2, "{:?}", c.drops);
    assert!(c.drops[0].t == 0.02 && c.drops[0].volume == big && c.drops[0].speed == 1.0);
    assert!(c.drops[1].t == 0.05 && c.drops[1].volume == 2.0 * big);
    assert_eq!(c.small.1, 1);
    assert_eq!(c.floor_steps, 1);
    let depths: Vec<f64> = c.tips.iter().map(|d| (d * 1e4).round() / 1e4).collect();
    assert_eq!(depths, vec![0.04, 0.035, 0.03], "{:?}", c.tips);
}

/// The census's varicose wave: a jet whose section varies as `1 + 0.2 cos(2π k/9.4)` down its
/// slices, on a section that thins by half over the window, gives, over the `WAVE_CELLS` slices
/// above its tip, an autocorrelation whose peak past its first zero lies at 9.4 slices (within
/// a tenth of one); the thinning alone, or a correlation that never turns up again, gives none.
#[test]
fn a_dripping_jets_varicose_wave_is_the_peak_of_its_sections_autocorrelation() {
    use codim::validate::dripping::{peak_lag, Census, Params, Piece, Pieces};
    use nalgebra::Vector3;
    let p = Params::default();
    let period = 9.4;
    let thin = |k: usize| 2.0 - k as f64 / 32.0;
    let wavy: Vec<f64> = (0..100)
        .map(|k| thin(k) + 0.2 * (2.0 * std::f64::consts::PI * k as f64 / period).cos())
        .collect();
    let drop = Piece {
        volume: 1e-7,
        centre: Vector3::new(0.0, 0.004, 0.0),
        velocity: Vector3::new(0.0, -1.0, 0.0),
    };
    let mut c = Census::new(&p);
    // The first drop crosses the plane: from then on the wave is measured, each step's window
    // a little further down.
    for (k, tip) in [0.060, 0.062, 0.065, 0.07].into_iter().enumerate() {
        let free = if k == 0 { vec![drop] } else { Vec::new() };
        c.observe(
            0.01 * k as f64,
            0.0025,
            &Pieces {
                tip: Some(p.fall - tip),
                free,
                section: wavy.clone(),
            },
        );
    }
    assert_eq!(c.wave_steps.0, 4, "{:?}", c.wave_steps);
    let lag = peak_lag(&c.correlation).expect("a wave");
    assert!((lag - period).abs() < 0.1, "{lag} against {period}");
    let mut trend = Census::new(&p);
    let thinning: Vec<f64> = (0..100).map(thin).collect();
    for (k, tip) in [0.060, 0.062].into_iter().enumerate() {
        let free = if k == 0 { vec![drop] } else { Vec::new() };
        let now = Pieces {
            tip: Some(p.fall - tip),
            free,
            section: thinning.clone(),
        };
        trend.observe(0.01 * k as f64, 0.0025, &now);
    }
    assert_eq!(
        trend.wave_steps.0, 0,
        "a straight thinning has nothing about its line"
    );
    let falling: Vec<f64> = (0..17).map(|j| 1.0 - j as f64 / 8.0).collect();
    assert_eq!(peak_lag(&falling), None, "past its zero it only falls");
}

/// A pinch-off is a step in which the jet's tip rises by at least `PINCH_CELLS` cells: the
/// largest free piece between the new tip and the old one (less its fall in the step) is its
/// drop and the others its satellites; a drop further down, a tip that rises less, falls, or
/// rises off the floor makes none.
#[test]
fn a_dripping_jets_pinch_off_is_the_piece_that_leaves_its_rising_tip() {
    use codim::validate::dripping::{Census, Params, PINCH_CELLS};
    let p = Params::default();
    let (dx, dt) = (p.cell, 0.0025);
    let (big, small, old) = (4e-8, 2e-9, 3e-8);
    let mut c = Census::new(&p);
    c.observe(0.00, dt, &tip_step(0.060, vec![free_piece(old, 0.02)]));
    // The tip rises 5 mm: the piece just below it left, the one 40 mm down is older.
    c.observe(
        0.01,
        dt,
        &tip_step(
            0.065,
            vec![
                free_piece(big, 0.058),
                free_piece(small, 0.0635),
                free_piece(old, 0.018),
            ],
        ),
    );
    assert_eq!(c.pinches.len(), 1, "{:?}", c.pinches);
    let q = c.pinches[0];
    assert!(
        q.t == 0.01 && q.volume == big && q.satellites == small,
        "{q:?}"
    );
    assert!((q.depth - (0.1 - 0.065)).abs() < 1e-12, "{q:?}");
    c.observe(0.02, dt, &tip_step(0.065, vec![free_piece(big, 0.055)])); // the tip stays
    c.observe(0.03, dt, &tip_step(0.059, vec![free_piece(big, 0.052)])); // it falls
    let less = 0.059 + 0.9 * PINCH_CELLS * dx;
    c.observe(0.04, dt, &tip_step(less, vec![free_piece(big, 0.05)])); // rises less than PINCH_CELLS
    c.observe(0.05, dt, &tip_step(0.001, Vec::new())); // reaches the floor
    c.observe(0.06, dt, &tip_step(0.03, vec![free_piece(big, 0.02)])); // rises off the floor
    assert_eq!(c.pinches.len(), 1, "{:?}", c.pinches);
}

/// The dripping validation's parameters: the defaults pass; a non-positive or non-finite
/// length, speed or time, a negative tension, a nozzle under a cell and a fall under
/// `MIN_FALL_CELLS` cells are each refused with a sentence naming the flag.
#[test]
fn a_dripping_jets_bad_parameters_are_refused_naming_their_flag() {
    use codim::validate::dripping::{Params, MIN_FALL_CELLS};
    let ok = Params::default();
    assert_eq!(ok.invalid(), None);
    let cases: [(Params, &str); 6] = [
        (
            Params {
                jet_radius: -0.004,
                ..ok
            },
            "--jet-radius",
        ),
        (Params { cell: 0.0, ..ok }, "--cell"),
        (Params { dt: f64::NAN, ..ok }, "--dt"),
        (Params { sigma: -1.0, ..ok }, "--sigma"),
        (
            Params {
                jet_radius: 0.5 * ok.cell,
                ..ok
            },
            "--jet-radius",
        ),
        (
            Params {
                fall: 0.5 * MIN_FALL_CELLS * ok.cell,
                ..ok
            },
            "--fall",
        ),
    ];
    for (p, flag) in cases {
        let why = p.invalid().unwrap_or_else(|| panic!("{p:?} passed"));
        assert!(why.starts_with(flag), "{why}");
    }
    assert_eq!(
        Params {
            sigma: 0.0,
            gravity: 0.0,
            ..ok
        }
        .invalid(),
        None
    );
}

/// The water bell's reference meridian in its two exact limits. Without gravity the sheet
/// stays flat and ends in its rim exactly where the Taylor–Culick speed of its thickness
/// `Q/(2πrU)` reaches `U`: at the Savart radius `ρQU/(4πσ)` of one jet. Without tension it is
/// ballistic: the parabola `z = g (r − R_d)²/(2 s₀²)` from the disc's edge, and it never
/// closes.
#[test]
fn the_water_bells_meridian_is_the_savart_sheet_without_gravity_and_a_parabola_without_tension() {
    use codim::validate::water_bell_gravity::{Ending, Params};
    let flat = Params {
        gravity: 0.0,
        ..Params::default()
    };
    let m = flat.meridian();
    assert_eq!(m.ending, Ending::Rim);
    let savart =
        flat.density * flat.flow_rate() * flat.speed / (4.0 * std::f64::consts::PI * flat.sigma);
    let (r, z) = *m.points.last().unwrap();
    assert!(
        (r / savart - 1.0).abs() < 1e-4,
        "rim at {r} m, Savart {savart} m"
    );
    assert!(m.points.iter().all(|p| p.1.abs() < 1e-12), "flat: z = {z}");
    let ballistic = Params {
        sigma: 0.0,
        ..Params::default()
    };
    let m = ballistic.meridian();
    assert_eq!(m.ending, Ending::Open);
    let (g, s0, rd) = (
        ballistic.gravity,
        ballistic.impact_speed(),
        ballistic.disc_radius,
    );
    let worst = m
        .points
        .iter()
        .filter(|p| p.1 < 0.1)
        .map(|&(r, z)| (z - g * (r - rd).powi(2) / (2.0 * s0 * s0)).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "off the parabola by {worst:e} m");
    // With both, the default bell is wider than its disc and closes below its widest point.
    let bell = Params::default().meridian();
    assert_eq!(bell.ending, Ending::Closed);
    let ((w, zw), close) = bell.shape(1e-3);
    let close = close.expect("closes");
    assert!(
        w > 2.0 * rd && close > zw,
        "widest {w} at {zw}, closing {close}"
    );
}

/// The bell's measure on a synthetic profile `(z, r)`: the widest slice, and the first slice
/// at `2Δx` or less below it (not the narrow neck above it, nor a slice below that).
#[test]
fn a_measured_bell_closes_at_its_first_narrow_slice_below_its_widest() {
    use codim::validate::water_bell_gravity::shape;
    let cell = 1e-3;
    let profile: Vec<(f64, f64)> = [1.0, 6.0, 12.0, 16.0, 14.0, 9.0, 3.0, 1.5, 1.0, 2.5]
        .iter()
        .enumerate()
        .map(|(k, &r)| (3e-3 + k as f64 * cell, r * 1e-3))
        .collect();
    let (widest, closing) = shape(&profile, cell);
    let (w, zw) = widest.expect("a widest slice");
    assert!(
        (w - 16e-3).abs() < 1e-12 && (zw - 6e-3).abs() < 1e-12,
        "{w} at {zw}"
    );
    let z = closing.expect("closes");
    assert!((z - 10e-3).abs() < 1e-12, "closes at {z}");
    let open: Vec<(f64, f64)> = profile.iter().map(|&(z, r)| (z, r.max(5e-3))).collect();
    assert_eq!(shape(&open, cell).1, None);
    assert_eq!(shape(&[], cell), (None, None));
}

/// The polygon's analysis on synthetic outlines of 72 sectors: the local Savart radius of a
/// saw-tooth of `N` periods has `N` corners and harmonic `N` (for N = 3, 6, 8, also smoothed
/// over three sectors and with noise of a tenth of a cell); a circle with that noise has no
/// corner; an ellipse has two and harmonic 2.
#[test]
fn a_polygons_outline_has_its_saw_tooths_corners_and_a_circle_none() {
    use codim::validate::fluid_polygon::{analyse, Params};
    let cell = 1e-3;
    let noise = |b: usize| 1e-4 * (((b * 7919 + 13) % 17) as f64 / 8.0 - 1.0);
    for corners in [3, 6, 8] {
        let p = Params {
            corners,
            ..Params::default()
        };
        let exact: Vec<f64> = (0..p.bins)
            .map(|b| p.local_radius(&p.sector_direction(b)) + noise(b))
            .collect();
        let smooth: Vec<f64> = (0..p.bins)
            .map(|b| (exact[(b + p.bins - 1) % p.bins] + exact[b] + exact[(b + 1) % p.bins]) / 3.0)
            .collect();
        for r in [&exact, &smooth] {
            let s = analyse(r, 0.5 * cell);
            assert_eq!(
                s.corners.len(),
                corners,
                "corners of {corners}: {:?}",
                s.corners
            );
            assert_eq!(s.dominant, corners);
        }
    }
    let circle: Vec<f64> = (0..72).map(|b| 0.0167 + noise(b)).collect();
    assert!(analyse(&circle, 0.5 * cell).corners.is_empty());
    let ellipse: Vec<f64> = (0..72)
        .map(|b| {
            let t = std::f64::consts::TAU * b as f64 / 72.0;
            0.0167 * (1.0 + 0.2 * (2.0 * t).cos())
        })
        .collect();
    let s = analyse(&ellipse, 0.5 * cell);
    assert_eq!((s.corners.len(), s.dominant), (2, 2));
}

/// The polygon's scene modulates the tension of the skin as well as the rim: its sheet's
/// edge is volume. Its jets' skin, one step in, carries per particle the saw-tooth's factor
/// times what the same scene without `surface = true` gives it: checked through the surface
/// energy, which the modulation weighs per particle (the jets' skin spans every yaw angle,
/// so the factors average to about 1 and the energies agree within a few percent, not exactly).
#[test]
fn the_polygons_scene_modulates_the_skins_tension_by_yaw() {
    use codim::validate::fluid_polygon::Params;
    let p = Params {
        sheet: codim::validate::water_bell::Params {
            duration: 0.003,
            ..Default::default()
        },
        ..Params::default()
    };
    let scene = p.scene().expect("scene");
    let m = scene.fluid.rim_modulation.expect("modulated");
    assert!(m.surface && m.corners == 6 && m.amplitude == 0.5);
    let mut sim = Simulation::new(scene.clone()).expect("builds");
    let mut plain = scene;
    if let Some(m) = plain.fluid.rim_modulation.as_mut() {
        m.surface = false;
    }
    let mut flat = Simulation::new(plain).expect("builds");
    let (a, b) = (sim.step().expect("step"), flat.step().expect("step"));
    assert_eq!(a.particles, b.particles);
    let (ea, eb) = (a.energy.surface, b.energy.surface);
    assert!(ea > 0.0 && eb > 0.0);
    assert!(ea != eb, "the modulation changes the surface energy");
    assert!((ea / eb - 1.0).abs() < 0.05, "{ea} against {eb}");
}

/// A falling jet's leading face (the dripping validation's jet: a = 4 mm at 0.07 m/s,
/// Δx = 1 mm, Δt = 2.5 ms) runs ahead of its liquid. With the skin released at `h` the face is
/// shed as free film in the first 14 steps (32, 94 and 67 particles at steps 12–14 when
/// measured) and those light films divide the steps for their capillary limit; at the `2h`
/// the jet scenes use it stays skin and no step is divided.
#[test]
fn a_falling_jets_leading_face_stays_skin_at_the_scenes_release_reach() {
    use codim::validate::dripping::{run, Params};
    let shed = |release: f64| {
        let p = Params {
            duration: 0.035,
            skin_release: release,
            ..Params::default()
        };
        let (mut released, mut divided) = (0, 0);
        run(&p, &mut |st, _| {
            released += st.transitions.released;
            divided += usize::from(st.film_substeps > 1);
        })
        .expect("the jet runs");
        (released, divided)
    };
    let (at_h, divided_h) = shed(1.0);
    let (at_2h, divided_2h) = shed(2.0);
    println!("released at h {at_h} ({divided_h} steps divided), at 2h {at_2h} ({divided_2h})");
    assert!(
        at_h >= 30 && divided_h >= 1,
        "at h: {at_h} released, {divided_h} divided"
    );
    assert!(
        at_2h <= 8 && divided_2h == 0,
        "at 2h: {at_2h} released, {divided_2h} divided"
    );
    assert_eq!(Params::default().skin_release, 2.0);
}
