//! A film held by a ring in a steady wind takes the membrane's equilibrium under the wind's
//! pressure.

use codim::particles::Codim;
use codim::scene;
use codim::sim::Simulation;

/// The axisymmetric equilibrium of a film of tension `2σ` on a ring of radius `a` under the
/// pressure `p₀ cos² θ` that a wind along the axis puts on a face tilted by `θ`: along the arc
/// `s` from the centre, `r' = cos θ`, `z' = sin θ`, `2σ (θ' + sin θ / r) = p₀ cos² θ` (both
/// curvatures `p₀/(4σ)` at the centre); the centre's height above the ring (m).
fn held_cap(p0: f64, sigma: f64, a: f64) -> f64 {
    let ds = a * 1e-6;
    let (mut th, mut r, mut z) = (0.0f64, 0.0f64, 0.0f64);
    while r < a {
        let k2 = if r > 1e-3 * a {
            th.sin() / r
        } else {
            p0 / (4.0 * sigma)
        };
        th += (p0 * th.cos().powi(2) / (2.0 * sigma) - k2) * ds;
        r += th.cos() * ds;
        z += th.sin() * ds;
    }
    z
}

/// A disc film (a = 10 mm, τ = 0.1 mm, σ = 0.03 N/m, Δx = 1 mm, sampling 2, Δt = 0.5 ms,
/// reseeding and transitions on) held by its ring, in a wind of `w` (m/s) along its axis.
fn held_disc(w: f64, duration: f64) -> Simulation {
    let (sigma, a) = (0.03, 0.01);
    let text = format!(
        r#"
name = "wind-cap"
effects = ["surface-tension", "wind", "reseeding", "transitions"]
[domain]
min = [-0.012, -0.012, -0.006]
max = [0.012, 0.012, 0.01]
cell_size = 0.001
[time]
dt = 0.0005
duration = {duration}
[fluid]
surface_tension = {sigma}
wind = [0.0, 0.0, {w}]
[numerics]
sampling = 2
[[emitter]]
kind = "disc-membrane"
center = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
radius = {a}
thickness = 1e-4
[[emitter]]
kind = "ring"
center = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
radius = {a}
"#
    );
    Simulation::new(scene::parse(&text, "wind").expect("scene")).expect("sim")
}

/// A disc film (R = 10 mm, τ = 0.1 mm, σ = 0.03 N/m, Δx = 1 mm, sampling 2, Δt = 0.5 ms,
/// reseeding and transitions on) held by its ring in a wind of 2 m/s along its axis: started
/// flat and undamped it oscillates about the equilibrium, and its centre's mean height over
/// 50–150 ms is the equilibrium's (1.000 mm) within 4% (measured −0.02%; +1.0% before a
/// held film kept the solve's whole change); mass exact. Without reseeding the film crowded
/// beside its ring and blew out by 90 ms when held films kept only the normal change
/// (docs/validation.md).
#[test]
fn a_held_film_in_the_wind_bulges_to_the_membranes_equilibrium() {
    let (sigma, a, w) = (0.03, 0.01, 2.0);
    let mut sim = held_disc(w, 0.15);
    let m0: f64 = sim.state.particles.m.iter().sum();
    let (mut sum, mut n) = (0.0, 0);
    for step in 1..=300 {
        sim.step().expect("step");
        if step > 100 && step % 2 == 0 {
            let p = &sim.state.particles;
            let centre: Vec<f64> = (0..p.len())
                .filter(|&i| p.codim[i] == Codim::Sheet && p.x[i].xy().norm() < 0.0015)
                .map(|i| p.x[i].z)
                .collect();
            sum += centre.iter().sum::<f64>() / centre.len() as f64;
            n += 1;
        }
    }
    let mean = sum / n as f64;
    let exact = held_cap(0.5 * 1.2 * w * w, sigma, a);
    println!(
        "centre {:.4} mm against the equilibrium's {:.4} mm",
        mean * 1e3,
        exact * 1e3
    );
    assert!((exact - 1.0e-3).abs() < 2e-5, "{exact}");
    assert!((mean / exact - 1.0).abs() < 0.04, "{mean} vs {exact}");
    let m1: f64 = sim.state.particles.m.iter().sum();
    assert!((m1 - m0).abs() <= 1e-12 * m0);
}

/// A gale (50 m/s, 25 times the pressure `4σ/a` a held film can take) blows the film out:
/// it either runs on, no particle faster than the wind that drives it, or the films' capillary
/// limit stops the run with its typed error, the state as before that step; never a
/// non-finite state, mass exact throughout. (Measured: it ran 40 steps; it stopped at step 12
/// while a divided step reseeded in every substep and its light films fed the substeps.)
#[test]
fn a_gale_blows_the_held_film_out_without_a_blow_up() {
    use codim::sim::RunError;
    use codim::step::StepError;
    let mut sim = held_disc(50.0, 0.02);
    let m0: f64 = sim.state.particles.m.iter().sum();
    let (mut stopped, mut fastest) = (None, 0.0f64);
    for step in 1..=40 {
        match sim.step() {
            Ok(_) => {}
            Err(RunError::Step {
                source: StepError::FilmCourant { .. },
                ..
            }) => {
                stopped = Some(step);
                break;
            }
            Err(e) => panic!("step {step}: {e}"),
        }
        let p = &sim.state.particles;
        assert!(p
            .x
            .iter()
            .chain(&p.u)
            .all(|v| v.iter().all(|c| c.is_finite())));
        let m: f64 = p.m.iter().sum();
        assert!((m - m0).abs() <= 1e-12 * m0);
        fastest = p.u.iter().map(|u| u.norm()).fold(fastest, f64::max);
    }
    println!("stopped at step {stopped:?}; fastest particle {fastest} m/s");
    assert!(
        fastest <= 50.0,
        "a particle at {fastest} m/s, faster than the 50 m/s wind"
    );
}
