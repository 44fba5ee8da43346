//! Weak tension changes nothing: a dam break of water (σ = 0.072 N/m at Δx = 1/16 m, a Bond
//! number of about 10⁴) with `surface-tension` and `transitions` must behave like the same
//! dam break with its volume alone: its energy does not grow, its kinetic-energy peak and its
//! volume are the volume-only run's, and its skin stays a skin on the surface instead of
//! taking over the liquid (before walls counted as filled and exposures needed volume
//! beneath, the skin took 65% of the liquid, and the kinetic-energy peak was 3.4 times the
//! volume-only run's).

use codim::particles::Codim;
use codim::scene;
use codim::sim::Simulation;

/// The small dam break (16 × 8 × 16 cells, Δt = 0.01 s), with `extra` effects and numerics.
fn dam_break(effects: &str, numerics: &str) -> String {
    format!(
        r#"
name = "weak-tension"
description = "a dam break of water"
source = "test"
effects = ["gravity"{effects}]
[domain]
min = [0.0, 0.0, 0.0]
max = [1.0, 0.5, 1.0]
resolution = 16
[time]
dt = 0.01
duration = 0.6
frame_rate = 25
[fluid]
surface_tension = 0.072
[numerics]
transfer = "flip"
flip_pic_ratio = 0.05
sampling = 2
{numerics}
[[emitter]]
kind = "box"
min = [0.0, 0.0, 0.0]
max = [0.4, 0.5, 0.6]
"#
    )
}

/// What a run of `steps` steps shows.
struct Run {
    /// The coupling of the last step.
    coupling: &'static str,
    /// Total energy at the start and its largest value (J).
    start: f64,
    largest: f64,
    /// Largest kinetic energy (J).
    peak: f64,
    /// Mean of the half-full volume estimate over the steps (m³).
    volume: f64,
    /// Skin particles at the end, all particles, and the skin within two cells of a cell
    /// that holds no liquid.
    skin: usize,
    all: usize,
    near_air: usize,
}

fn run(text: &str, steps: usize) -> Run {
    let mut sim = Simulation::new(scene::parse(text, "weak").expect("scene")).expect("simulation");
    let (mut start, mut largest, mut peak, mut volume) = (f64::NAN, 0.0f64, 0.0f64, 0.0);
    let mut coupling = "";
    for k in 0..steps {
        let s = sim.step().expect("step");
        coupling = s.coupling;
        if k == 0 {
            start = s.energy.total;
        }
        largest = largest.max(s.energy.total);
        peak = peak.max(s.kinetic_energy);
        volume += s.volume / steps as f64;
    }
    let p = &sim.state.particles;
    let skin = p.codim.iter().filter(|c| **c == Codim::Sheet).count();
    let near_air = codim::validate::weak_tension::skin_near_air(p, [16, 8, 16], 1.0 / 16.0);
    Run {
        coupling,
        start,
        largest,
        peak,
        volume,
        skin,
        all: p.len(),
        near_air,
    }
}

/// Measured here (60 steps, 0.6 s): volume only, kinetic peak 147.6 J, mean volume
/// 0.1209 m³. With tension and transitions, the scene's default coupling (`auto`) takes the
/// explicit one (cell Bond number 532, Δt = 0.014 Δt_c) and its skin rides on the grid: as
/// σ → 0 that is the volume-only step, bounded here at 2% of its peak. The paper's system
/// (`monolithic`) with the ghost fluid placed the surface at the skin, half a spacing out, and
/// lost less energy to the coarse surface than the volume-only run's cell surface: 152.2 J
/// (+3.1%), bounded at 10%.
#[test]
fn a_dam_break_with_weak_tension_behaves_like_its_volume_alone() {
    let steps = 60;
    let volume = run(&dam_break("", ""), steps);
    assert_eq!(volume.skin, 0, "a scene without tension seeds no skin");
    let tension = r#", "surface-tension", "transitions""#;
    for (numerics, coupling, peak_tolerance) in [
        ("", "explicit", 0.02),
        ("coupling = \"monolithic\"", "monolithic", 0.10),
    ] {
        let r = run(&dam_break(tension, numerics), steps);
        let what = format!(
            "{coupling}: total energy {:.1} J at the start, at most {:.1}; kinetic peak {:.1} J \
             (volume only {:.1}); mean volume {:.4} m³ (volume only {:.4}); skin {} of {} \
             ({} within two cells of air)",
            r.start,
            r.largest,
            r.peak,
            volume.peak,
            r.volume,
            volume.volume,
            r.skin,
            r.all,
            r.near_air
        );
        println!("{what}");
        assert_eq!(r.coupling, coupling, "the coupling taken");
        assert!(r.largest <= r.start * 1.005, "energy grew: {what}");
        assert!(
            (r.peak / volume.peak - 1.0).abs() <= peak_tolerance,
            "kinetic peak: {what}"
        );
        assert!(
            (r.volume / volume.volume - 1.0).abs() <= 0.02,
            "volume: {what}"
        );
        assert!(
            r.skin * 10 <= r.all * 4,
            "the skin took over the liquid: {what}"
        );
        assert!(
            r.near_air * 10 >= r.skin * 8,
            "skin inside the liquid: {what}"
        );
    }
}

/// With the explicit coupling a free film has no grid to follow and takes its own rows
/// (eq. 17): a closed spherical film (R = 0.1 m, thickness 1 mm) beside the dam break's
/// column falls freely (its mean vertical velocity `−g t`) while its tension pulls it in
/// (`2 · 2σ/R / (ρ τ)` = 2.9 m/s², none without the film's solve), and the column's skin
/// rides on the grid.
#[test]
fn a_free_film_beside_weak_tension_moves_on_its_own_rows() {
    let (centre, radius) = (nalgebra::Vector3::new(0.75, 0.25, 0.75), 0.1);
    let film = format!(
        r#"
[[emitter]]
kind = "sphere-membrane"
center = [{}, {}, {}]
radius = {radius}
thickness = 0.001
"#,
        centre.x, centre.y, centre.z
    );
    let text = dam_break(r#", "surface-tension""#, "") + &film;
    let mut sim = Simulation::new(scene::parse(&text, "weak").expect("scene")).expect("simulation");
    let films = |sim: &Simulation| -> Vec<usize> {
        let p = &sim.state.particles;
        (0..p.len()).filter(|&i| p.is_free_film(i)).collect()
    };
    let n0 = films(&sim).len();
    assert!(n0 > 50, "the sphere has {n0} film particles");
    let steps = 10;
    let mut coupling = "";
    for _ in 0..steps {
        coupling = sim.step().expect("step").coupling;
    }
    assert_eq!(coupling, "explicit");
    let f = films(&sim);
    assert_eq!(f.len(), n0, "the film kept its particles");
    let p = &sim.state.particles;
    assert!(p
        .x
        .iter()
        .chain(&p.u)
        .all(|v| v.iter().all(|c| c.is_finite())));
    let t = 0.01 * steps as f64;
    let w = f.iter().map(|&i| p.u[i].z).sum::<f64>() / f.len() as f64;
    let free = -9.81 * t;
    // The radial velocity about the falling centre.
    let fall = nalgebra::Vector3::new(0.0, 0.0, 0.5 * free * t);
    let inward = f
        .iter()
        .map(|&i| {
            let d = p.x[i] - (centre + fall);
            -(p.u[i] - nalgebra::Vector3::new(0.0, 0.0, free)).dot(&d) / d.norm()
        })
        .sum::<f64>()
        / f.len() as f64;
    let laplace = 2.0 * 2.0 * 0.072 / radius / (1000.0 * 0.001) * t;
    println!(
        "film: mean vertical velocity {w:.4} m/s (free fall {free:.4}); inward {inward:.4} m/s \
         (2·2σ/R/(ρτ)·t = {laplace:.4})"
    );
    assert!(
        (w / free - 1.0).abs() < 0.02,
        "film {w} m/s, free fall {free} m/s"
    );
    assert!(
        (inward / laplace - 1.0).abs() < 0.05,
        "the film moved inwards at {inward} m/s, Laplace {laplace} m/s"
    );
}
