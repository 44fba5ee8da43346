//! Hard cases of films and filaments: a film thinning to nothing, two films meeting, a
//! filament of one particle, a step that reseeds a large share of a sheet, a sheet hitting a
//! wall at speed. Each run keeps its mass exactly and every position and velocity finite, or
//! stops with a typed error (and then leaves the state as it was).

use super::energy::disc_film;
use codim::particles::{Codim, Particles};
use codim::scene;
use codim::sim::{RunError, Simulation};
use nalgebra::Vector3;

fn finite(p: &Particles) -> bool {
    (0..p.len()).all(|i| {
        p.x[i].iter().chain(p.u[i].iter()).all(|c| c.is_finite())
            && p.m[i].is_finite()
            && p.r[i].is_finite()
            && p.thickness[i].is_finite()
    })
}

/// Run `steps` steps; every step either succeeds with mass exact and a finite state, or
/// fails with a typed error that leaves the state as it was. Returns the steps taken.
fn run_checked(sim: &mut Simulation, steps: usize) -> usize {
    let m0: f64 = sim.state.particles.m.iter().sum();
    for k in 0..steps {
        let before = sim.state.particles.clone();
        match sim.step() {
            Ok(_) => {
                let p = &sim.state.particles;
                assert!(finite(p), "step {k}: a non-finite particle");
                let m: f64 = p.m.iter().sum();
                assert!(
                    (m - m0).abs() <= 1e-12 * m0,
                    "step {k}: mass {m0:e} → {m:e} kg"
                );
            }
            Err(RunError::Step { source, .. }) => {
                assert!(!source.to_string().is_empty());
                eprintln!("step {k} stopped: {source}");
                assert_eq!(
                    sim.state.particles.x, before.x,
                    "a failed step changed the state"
                );
                return k;
            }
            Err(e) => panic!("step {k}: {e}"),
        }
    }
    steps
}

fn sim(text: &str) -> Simulation {
    Simulation::new(scene::parse(text, "hard").expect("scene")).expect("simulation")
}

#[test]
fn a_film_thinning_to_nothing_stays_finite_with_mass_exact() {
    // τ = 1 nm, and stretched tenfold in its plane before the first step: 10 pm.
    let text = disc_film(
        r#""surface-tension", "rim-tension", "transitions""#,
        5e-4,
        0.005,
        "",
    )
    .replace("thickness = 1e-4", "thickness = 1e-9")
    // Its films would cross some 400 spacings a step: stability is what is tested here.
    .replace("[numerics]\n", "[numerics]\nmax_film_courant = inf\n");
    let mut s = sim(&text);
    for x in &mut s.state.particles.x {
        x.x *= 0.1;
        x.y *= 0.1;
    }
    // Compress first (a crowd), then the same particles spread tenfold.
    assert_eq!(run_checked(&mut s, 1), 1);
    for x in &mut s.state.particles.x {
        x.x *= 10.0;
        x.y *= 10.0;
    }
    assert_eq!(run_checked(&mut s, 6), 6);
    let p = &s.state.particles;
    let films: Vec<usize> = (0..p.len())
        .filter(|&i| p.codim[i] == Codim::Sheet && p.thickness[i] > 0.0)
        .collect();
    assert!(films
        .iter()
        .all(|&i| p.thickness[i] > 0.0 && p.thickness[i] < 1e-6));
}

#[test]
fn two_films_meeting_stay_finite_with_mass_exact_and_merge() {
    // A second disc film 2.3 mm above the first, both flying at each other at 1 m/s: they
    // would cross in the second step (h = 1 mm) and merge instead. With `film_merge = 0`
    // they pass through each other: after the eight steps 301 of the upper disc's 755 film
    // particles still fly down (measured).
    let second = r#"[[emitter]]
kind = "disc-membrane"
center = [0.0, 0.0, 0.0023]
normal = [0.0, 0.0, 1.0]
radius = 0.008
thickness = 1e-4
"#;
    let text = disc_film(
        r#""surface-tension", "rim-tension", "transitions", "reseeding""#,
        5e-4,
        0.005,
        second,
    );
    let mut s = sim(&text);
    let p = &mut s.state.particles;
    for i in 0..p.len() {
        p.u[i] = Vector3::new(0.0, 0.0, if p.x[i].z > 0.001 { -1.0 } else { 1.0 });
    }
    assert_eq!(run_checked(&mut s, 8), 8);
    // The upper disc met the lower one: none of its film flies on down past it (the lower
    // disc's annulus beyond the upper one's radius flies on up; rims move as their tension
    // pulls them).
    let p = &s.state.particles;
    let down = (0..p.len())
        .filter(|&i| p.codim[i] == Codim::Sheet && p.u[i].z < -0.5)
        .count();
    assert_eq!(down, 0, "{down} film particles still fly down");
}

/// A filament of one particle (0.5 mm long, radius 0.3 mm) at `x` on the axis, with `effects`
/// and `velocity`, in a 20 mm box of 1 mm cells, Δt = 0.2 ms.
fn one_particle_filament(effects: &str, x: f64, velocity: [f64; 3]) -> String {
    format!(
        r#"name = "one"
effects = [{effects}]
[domain]
min = [-0.01, -0.01, -0.01]
max = [0.01, 0.01, 0.01]
cell_size = 0.001
[time]
dt = 0.0002
duration = 0.002
[fluid]
surface_tension = 0.03
[numerics]
sampling = 2
[[emitter]]
kind = "filament"
center = [{x}, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
length = 0.0005
radius = 0.0003
velocity = [{}, {}, {}]
"#,
        velocity[0], velocity[1], velocity[2]
    )
}

#[test]
fn a_filament_of_one_particle_becomes_a_droplet_and_flies_on() {
    let text = one_particle_filament(
        r#""surface-tension", "filament-pressure", "transitions", "reseeding""#,
        0.0,
        [0.1, 0.0, 0.0],
    );
    let mut s = sim(&text);
    assert_eq!(s.state.particles.len(), 1);
    assert_eq!(run_checked(&mut s, 10), 10);
    let p = &s.state.particles;
    assert_eq!(p.codim[0], Codim::Droplet);
    // Ballistic: 10 steps of 0.2 ms at 0.1 m/s.
    assert!((p.x[0].x - 0.1 * 0.002).abs() < 1e-9, "x = {}", p.x[0].x);
}

#[test]
fn a_step_that_reseeds_a_large_share_of_a_sheet_keeps_mass_and_momentum() {
    // The box widened to hold the stretched film (its faces stop what crosses them).
    let text = disc_film(r#""surface-tension", "reseeding""#, 5e-4, 0.005, "")
        .replace(
            "min = [-0.012, -0.012, -0.012]",
            "min = [-0.024, -0.012, -0.012]",
        )
        .replace("max = [0.012, 0.012, 0.012]", "max = [0.024, 0.012, 0.012]");
    let mut s = sim(&text);
    let p = &mut s.state.particles;
    // Stretched twice in x: every row gap is a missing row to fill (306 of 1,321 inserted;
    // at 1.5 none, a gap of 1.5 spacings is no hole; 1.8: 123, 2.2: 447, 2.5: 517).
    for i in 0..p.len() {
        p.x[i].x *= 2.0;
        p.u[i] = Vector3::new(0.02, -0.01, 0.03);
    }
    let n0 = p.len();
    let mom0: Vector3<f64> = (0..p.len()).map(|i| p.m[i] * p.u[i]).sum();
    let st = s.step().expect("a reseeding step");
    let p = &s.state.particles;
    assert!(finite(p));
    assert!(
        st.reseeding.inserted * 5 >= n0,
        "{} inserted into {n0}",
        st.reseeding.inserted
    );
    // Momentum: reseeding moves it exactly, tension changes it by Δt Σ f (zero sum for a free
    // film up to the fit's error): compare with a generous share of it.
    let mom1: Vector3<f64> = (0..p.len()).map(|i| p.m[i] * p.u[i]).sum();
    assert!(
        (mom1 - mom0).norm() < 0.05 * mom0.norm(),
        "momentum {mom0:?} → {mom1:?}"
    );
    assert_eq!(run_checked(&mut s, 3), 3);
}

#[test]
fn a_sheet_hitting_a_wall_at_speed_stays_out_of_it() {
    // A disc film 3 mm above a wall, flying at it at 5 m/s (ten cells in the 20 steps).
    let wall = r#"[[solid]]
kind = "plane"
point = [0.0, 0.0, -0.003]
normal = [0.0, 0.0, 1.0]
"#;
    let text = disc_film(
        r#""surface-tension", "rim-tension", "transitions", "solids""#,
        2e-4,
        0.004,
        wall,
    );
    let mut s = sim(&text);
    for u in &mut s.state.particles.u {
        *u = Vector3::new(0.0, 0.0, -5.0);
    }
    assert_eq!(run_checked(&mut s, 20), 20);
    let p = &s.state.particles;
    let lowest = p.x.iter().map(|x| x.z).fold(f64::INFINITY, f64::min);
    assert!(
        lowest >= -0.003 - 1e-9,
        "a particle went {:e} m into the wall",
        -0.003 - lowest
    );
}

#[test]
fn a_film_under_a_hundred_times_the_tension_stays_finite_with_mass_exact() {
    // σ = 3 N/m on τ = 0.1 mm: the rim would cross almost eight film spacings a step
    // (Courant 7.7) at Δt = 0.5 ms; the film is slow and wrong then, but it must not blow up.
    let text = disc_film(
        r#""surface-tension", "rim-tension", "transitions""#,
        5e-4,
        0.01,
        "",
    )
    .replace("surface_tension = 0.03", "surface_tension = 3.0");
    let mut s = sim(&text);
    assert_eq!(run_checked(&mut s, 20), 20);
    let p = &s.state.particles;
    let fastest = p.u.iter().map(|u| u.norm()).fold(0.0, f64::max);
    assert!(fastest < 100.0, "a particle at {fastest} m/s");
}

/// The box is a closed wall for particles with their own velocity: a droplet flying at 20 m/s
/// into the face `x = 0.01` stops on it (its velocity into the face removed, the rest kept),
/// so its kinetic energy does not stay in a particle stuck on the face.
#[test]
fn a_droplet_flying_out_of_the_box_stops_on_its_face() {
    let text = one_particle_filament(
        r#""surface-tension", "transitions""#,
        0.008,
        [20.0, 0.0, 0.5],
    );
    let mut s = sim(&text);
    assert_eq!(run_checked(&mut s, 5), 5);
    let p = &s.state.particles;
    assert_eq!(p.codim[0], Codim::Droplet);
    assert_eq!(p.x[0].x, 0.01);
    assert_eq!(p.u[0].x, 0.0);
    assert_eq!(p.u[0].z, 0.5);
}
