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
