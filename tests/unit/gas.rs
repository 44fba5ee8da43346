//! Enclosed gas: a closed film holds an isothermal gas, so a bubble keeps its size instead of
//! collapsing under its own tension; an open one holds none.

use codim::particles::Codim;
use codim::scene;
use codim::sim::Simulation;
use codim::step::enclosed_gas::{closed_films, implicit_pressure};
use nalgebra::Vector3;

/// A soap bubble (sphere film, R = 6 mm, τ = 0.1 mm, σ = 0.03 N/m, `hole` its hole's radius)
/// in a 24 mm box of 1 mm cells, sampling 2, Δt = 0.5 ms, with `effects`.
fn bubble(effects: &str, hole: f64) -> Simulation {
    bubble_of(effects, hole, 0.006)
}

/// [`bubble`] of radius `radius` (m).
fn bubble_of(effects: &str, hole: f64, radius: f64) -> Simulation {
    let text = bubble_text(effects, hole, radius, 0.03);
    Simulation::new(scene::parse(&text, "bubble").expect("scene")).expect("simulation")
}

/// The scene of [`bubble_of`] at surface tension `sigma` (N/m).
fn bubble_text(effects: &str, hole: f64, radius: f64, sigma: f64) -> String {
    format!(
        r#"name = "bubble"
effects = [{effects}]
[domain]
min = [-0.012, -0.012, -0.012]
max = [0.012, 0.012, 0.012]
cell_size = 0.001
[time]
dt = 5e-4
duration = 0.01
[fluid]
surface_tension = {sigma}
[numerics]
sampling = 2
[[emitter]]
kind = "sphere-membrane"
center = [0.0, 0.0, 0.0]
radius = {radius}
thickness = 1e-4
hole_radius = {hole}
"#
    )
}

/// The largest particle speed (m/s).
fn fastest(s: &Simulation) -> f64 {
    s.state
        .particles
        .u
        .iter()
        .map(|u| u.norm())
        .fold(0.0, f64::max)
}

/// The film's mean distance from its centroid (m).
fn mean_radius(s: &Simulation) -> f64 {
    let p = &s.state.particles;
    let film = p.indices_of(Codim::Sheet);
    let c: Vector3<f64> = film.iter().map(|&i| p.x[i]).sum::<Vector3<f64>>() / film.len() as f64;
    film.iter().map(|&i| (p.x[i] - c).norm()).sum::<f64>() / film.len() as f64
}

/// The seeded bubble is one closed film, whose volume is the sphere's within 2% (the sampled
/// shells sit half a spacing inside the radius at most); with a hole a quarter of its radius
/// across, once its edge has turned into rim, it is not closed.
#[test]
fn a_closed_film_is_found_with_its_volume_and_an_open_one_is_not() {
    let mut s = bubble(r#""surface-tension", "transitions", "enclosed-gas""#, 0.0);
    s.step().expect("step");
    let p = &s.state.particles;
    let found = closed_films(p, 0.001);
    assert_eq!(found.len(), 1);
    let exact = 4.0 / 3.0 * std::f64::consts::PI * 0.006f64.powi(3);
    let v = found[0].volume;
    assert!(
        (v / exact - 1.0).abs() < 0.02,
        "volume {v:e} against {exact:e} m³"
    );
    assert_eq!(found[0].members.len(), p.indices_of(Codim::Sheet).len());
    let mut open = bubble(
        r#""surface-tension", "transitions", "enclosed-gas""#,
        0.0015,
    );
    open.step().expect("step");
    let p = &open.state.particles;
    assert!(
        !p.indices_of(Codim::Filament).is_empty(),
        "the hole's edge is rim"
    );
    assert!(closed_films(p, 0.001).is_empty());
}

/// Without gas a bubble collapses under its tension (`4σ/R` = 20 Pa on 0.1 kg/m² of film):
/// its radius falls by more than a tenth in 10 ms (measured: 6 → 0.78 mm). With
/// `enclosed-gas` its enclosed volume stays within 1e-4 of the start every step (measured:
/// 9e-7), its radius within 1%, it stays at rest (every particle under 5 mm/s; measured
/// 0.38 mm/s) and its gas's excess pressure is the Laplace pressure `4σ/R` of its two faces
/// within 1% (measured 19.93 against 20 Pa: the discrete film's own balance).
#[test]
fn a_bubble_with_enclosed_gas_keeps_its_size_and_without_it_collapses() {
    let mut free = bubble(r#""surface-tension", "transitions""#, 0.0);
    let r0 = mean_radius(&free);
    for _ in 0..20 {
        free.step().expect("step");
    }
    let r_free = mean_radius(&free);
    assert!(r_free < 0.9 * r0, "without gas: {r0:e} → {r_free:e} m");

    let mut held = bubble(r#""surface-tension", "transitions", "enclosed-gas""#, 0.0);
    let mut v0 = None;
    for k in 0..20 {
        let st = held.step().expect("step");
        assert_eq!(st.bubbles.len(), 1, "step {k}: one bubble");
        let b = st.bubbles[0];
        let v0 = *v0.get_or_insert(b.volume);
        assert!(
            (b.volume / v0 - 1.0).abs() < 1e-4,
            "step {k}: volume {:e} against {v0:e}",
            b.volume
        );
        let laplace = 4.0 * 0.03 / r0;
        assert!(
            (b.pressure / laplace - 1.0).abs() < 0.01,
            "step {k}: Δp {} against {laplace} Pa",
            b.pressure
        );
    }
    let r = mean_radius(&held);
    assert!((r / r0 - 1.0).abs() < 0.01, "with gas: {r0:e} → {r:e} m");
    let fastest = fastest(&held);
    assert!(fastest < 5e-3, "fastest particle {fastest} m/s");
}

/// The implicit pressure solves `(p_a + Δp)(W + k Δp) = pV`, explicitly `pV/W − p_a` at
/// `k = 0`, and stays positive as the volume the films would reach without it goes to zero
/// or below.
#[test]
fn the_implicit_gas_pressure_solves_its_equation() {
    let pa = 101_325.0;
    for &(w, k, pv) in &[
        (1e-6, 1e-12, 0.1013),
        (1e-6, 0.0, 0.1014),
        (1e-9, 1e-10, 0.1013),
        (-1e-7, 1e-11, 0.1013),
    ] {
        let dp = implicit_pressure(pa, w, k, pv).expect("a root");
        let lhs = (pa + dp) * (w + k * dp);
        assert!(
            (lhs / pv - 1.0).abs() < 1e-9,
            "w {w} k {k}: {lhs} against {pv}"
        );
        assert!(pa + dp > 0.0);
    }
    assert!(implicit_pressure(pa, -1e-6, 0.0, 0.1).is_none());
}

/// A bubble of a few hundred particles (R = 2.5 mm at 1 mm cells, sampling 2: 320 film
/// particles, 2.5 supports per radius) with its gas, over 120 steps of 0.5 ms: every state
/// finite, mass exact, one bubble whose volume stays within 1e-4 and no particle faster than
/// 5 mm/s (measured: 1.3 mm/s at the end; with the pressure taken per particle's own
/// thickness instead of the film's mean it broke into droplets at step 80).
#[test]
fn a_bubble_of_a_few_hundred_particles_stays_whole_with_its_gas() {
    let mut s = bubble_of(
        r#""surface-tension", "transitions", "enclosed-gas""#,
        0.0,
        0.0025,
    );
    let n = s.state.particles.len();
    assert!((250..400).contains(&n), "{n} particles");
    let m0: f64 = s.state.particles.m.iter().sum();
    let mut v0 = None;
    for k in 0..120 {
        let st = s.step().expect("step");
        let p = &s.state.particles;
        assert!(p
            .x
            .iter()
            .chain(p.u.iter())
            .all(|v| v.iter().all(|c| c.is_finite())));
        let m: f64 = p.m.iter().sum();
        assert!((m / m0 - 1.0).abs() < 1e-12, "step {k}: mass");
        assert_eq!(st.bubbles.len(), 1, "step {k}: one bubble");
        let v = st.bubbles[0].volume;
        let v0 = *v0.get_or_insert(v);
        assert!(
            (v / v0 - 1.0).abs() < 1e-4,
            "step {k}: volume {v:e} against {v0:e}"
        );
    }
    let fastest = fastest(&s);
    assert!(fastest < 5e-3, "fastest particle {fastest} m/s");
}

/// Degenerate bubbles: a particle with no normal makes the piece no bubble (nothing is
/// pushed by a volume it cannot measure); one at a non-finite position is left out and the
/// rest is still the bubble, its volume finite and within 2% of the sphere's; a hundredfold
/// tension (3 N/m, the film's steps divided by its capillary limit) keeps the volume within
/// 1% over 5 steps, every state finite.
#[test]
fn degenerate_bubbles_are_refused_or_measured_finitely() {
    let mut s = bubble(r#""surface-tension", "transitions", "enclosed-gas""#, 0.0);
    s.step().expect("step");
    let exact = 4.0 / 3.0 * std::f64::consts::PI * 0.006f64.powi(3);
    let mut p = s.state.particles.clone();
    p.normal[0] = Vector3::zeros();
    assert!(closed_films(&p, 0.001).is_empty());
    let mut p = s.state.particles.clone();
    p.x[0] = Vector3::new(f64::NAN, 0.0, 0.0);
    let found = closed_films(&p, 0.001);
    assert_eq!(found.len(), 1);
    assert!((found[0].volume / exact - 1.0).abs() < 0.02);

    let text = bubble_text(
        r#""surface-tension", "transitions", "enclosed-gas""#,
        0.0,
        0.006,
        3.0,
    );
    let mut strong = Simulation::new(scene::parse(&text, "strong").expect("scene")).expect("sim");
    let mut v0 = None;
    for k in 0..5 {
        let st = strong.step().expect("step");
        let p = &strong.state.particles;
        assert!(p
            .x
            .iter()
            .chain(p.u.iter())
            .all(|v| v.iter().all(|c| c.is_finite())));
        let v = st.bubbles[0].volume;
        let v0 = *v0.get_or_insert(v);
        assert!(
            (v / v0 - 1.0).abs() < 0.01,
            "step {k}: volume {v:e} against {v0:e}"
        );
    }
}
