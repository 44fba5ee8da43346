//! The free films' capillary time-step limit (`codim::step::capillary`): the Courant number
//! is Culick's speed over the film spacing, a step above the limit is refused with the largest
//! step that passes and the state kept, and a divided step is exactly the smaller steps.

use super::energy::disc_film;
use codim::particles::{Codim, ParticleInit, Particles};
use codim::scene;
use codim::sim::{RunError, Simulation};
use codim::step::capillary::film_courant;
use codim::step::StepError;
use nalgebra::Vector3;

fn sim(text: &str) -> Simulation {
    Simulation::new(scene::parse(text, "capillary").expect("scene")).expect("simulation")
}

/// A film of thickness τ sampled at spacing s holds `m = ρ τ s²` per particle, so its
/// Courant number `Δt √(2σ/m)` is Culick's `V Δt / s` with `V = √(2σ/(ρτ))`; a skin (no
/// thickness), a fixed particle and a filament have none.
#[test]
fn the_films_courant_number_is_culicks_speed_over_its_spacing() {
    let (rho, tau, s, sigma, dt) = (1000.0, 2e-4, 5e-4, 0.05, 4e-4);
    let mut p = Particles::new();
    for i in 0..6 {
        for j in 0..6 {
            let k = p.push(ParticleInit {
                x: Vector3::new(i as f64 * s, j as f64 * s, 0.0),
                u: Vector3::zeros(),
                m: rho * tau * s * s,
                r: 0.0,
                codim: Codim::Sheet,
            });
            p.thickness[k] = tau;
        }
    }
    let v = (2.0 * sigma / (rho * tau)).sqrt();
    let c = film_courant(&p, sigma, dt).expect("a free film");
    assert!(((c.courant - v * dt / s) / c.courant).abs() < 1e-12);
    // Lighter particles that are not free film do not count.
    for (k, codim) in [(0, Codim::Sheet), (1, Codim::Sheet), (2, Codim::Filament)] {
        p.m[k] = 1e-3 * rho * tau * s * s;
        p.codim[k] = codim;
    }
    p.thickness[0] = 0.0;
    p.fixed[1] = true;
    let c2 = film_courant(&p, sigma, dt).expect("a free film");
    assert_eq!(c2.courant, c.courant);
    assert!(film_courant(&p, 0.0, dt).is_none());
}

fn film(dt: f64, policy: &str) -> String {
    disc_film(
        r#""surface-tension", "rim-tension", "transitions""#,
        dt,
        0.01,
        "",
    )
    .replace(
        "[numerics]\n",
        &format!("[numerics]\nfilm_step = \"{policy}\"\n"),
    )
}

/// At Δt = 1 ms the disc film (τ = 0.1 mm, σ = 0.03 N/m, spacing 0.5 mm) crosses more than
/// one spacing a step: with `film_step = "refuse"` the step stops with the particle, its
/// number and the largest step that passes, and nothing changes; that step then passes.
#[test]
fn a_step_above_the_films_limit_is_refused_with_the_largest_step_that_passes() {
    let mut s = sim(&film(1e-3, "refuse"));
    let x0 = s.state.particles.x.clone();
    let largest = match s.step() {
        Err(RunError::Step {
            source:
                StepError::FilmCourant {
                    courant,
                    allowed,
                    largest,
                    ..
                },
            ..
        }) => {
            assert!(courant > 1.5 && allowed == 1.0, "C = {courant}");
            largest
        }
        other => panic!("expected a refused step, got {:?}", other.map(|st| st.step)),
    };
    assert_eq!(s.state.step, 0);
    assert_eq!(s.state.particles.x, x0);
    let mut ok = sim(&film(0.999 * largest, "refuse"));
    let st = ok.step().expect("a step within the limit");
    assert!(st.film_courant <= 1.0 && st.film_substeps == 1);
}

/// With `film_step = "substep"` a step of 1 ms is taken as `k = ⌈C⌉` steps of `1/k` ms: the
/// particles end exactly where `k` steps of the smaller scene put them, mass exact.
#[test]
fn a_divided_step_is_exactly_its_smaller_steps() {
    let mut big = sim(&film(1e-3, "substep"));
    let m0: f64 = big.state.particles.m.iter().sum();
    let st = big.step().expect("a divided step");
    let k = st.film_substeps;
    assert_eq!(k as f64, st.film_courant.ceil());
    assert!(k >= 2, "k = {k}");
    let mut small = sim(&film(1e-3 / k as f64, "substep"));
    let mut iterations = 0;
    for _ in 0..k {
        let s1 = small.step().expect("a small step");
        assert_eq!(s1.film_substeps, 1);
        iterations += s1.pressure.iterations;
    }
    // The divided step reports its solves' iterations summed, as the small steps do.
    assert!(iterations > 0);
    assert_eq!(st.pressure.iterations, iterations);
    let (a, b) = (&big.state.particles, &small.state.particles);
    assert_eq!(a.len(), b.len());
    let dx = (0..a.len())
        .map(|i| (a.x[i] - b.x[i]).norm())
        .fold(0.0, f64::max);
    assert!(dx < 1e-15, "positions differ by {dx:e} m");
    let m1: f64 = a.m.iter().sum();
    assert!((m1 - m0).abs() <= 1e-12 * m0);
    assert!((big.time() - 1e-3).abs() < 1e-15);
}

/// A film thinned to τ = 1 nm would need some 400 steps per step: more than the 100 a step
/// may be divided into, so it is refused with the number of substeps, and nothing changes.
#[test]
fn a_film_too_thin_for_its_step_is_refused_even_when_substepping() {
    let text = film(5e-4, "substep").replace("thickness = 1e-4", "thickness = 1e-9");
    let mut s = sim(&text);
    let x0 = s.state.particles.x.clone();
    match s.step() {
        Err(RunError::Step {
            source: StepError::FilmCourant { substeps, .. },
            ..
        }) => assert!(substeps.is_some_and(|k| k > 100.0), "{substeps:?}"),
        other => panic!("expected a refused step, got {:?}", other.map(|st| st.step)),
    }
    assert_eq!(s.state.particles.x, x0);
}

/// A straight filament (r = 1 mm at spacing 0.5 mm, σ = 0.03 N/m, Δt = 0.2 ms) has the
/// spacing wave `ω Δt` of `spacing_wave_frequency` on every inner particle; with
/// `max_filament_wave = 0.5` a step is taken in `⌈ω Δt / 0.5⌉` equal steps, or refused with
/// `film_step = "refuse"` naming the particle and the largest step, which then passes. The
/// default (`inf`) divides nothing.
#[test]
fn a_step_above_the_filaments_wave_limit_is_divided_or_refused() {
    use codim::forces::filament::spacing_wave_frequency;
    let (r, s, sigma, dt) = (0.001, 0.0005, 0.03, 2e-4);
    let omega_dt = dt * spacing_wave_frequency(r, s, sigma, 1000.0);
    let text = |limit: &str, policy: &str, dt: f64| {
        format!(
            r#"
name = "filament"
effects = ["surface-tension", "filament-pressure"]
[domain]
min = [-0.01, -0.004, -0.004]
max = [0.01, 0.004, 0.004]
cell_size = 0.001
[time]
dt = {dt}
duration = 0.01
[fluid]
surface_tension = {sigma}
[numerics]
sampling = 2
{limit}
film_step = "{policy}"
[[emitter]]
kind = "filament"
center = [0.0, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
length = 0.012
radius = {r}
"#
        )
    };
    let st = sim(&text("", "substep", dt)).step().expect("a step");
    assert_eq!(st.film_substeps, 1);
    assert!((st.filament_wave_step - omega_dt).abs() < 1e-9 * omega_dt);
    let limit = "max_filament_wave = 0.5";
    let st = sim(&text(limit, "substep", dt))
        .step()
        .expect("a divided step");
    assert_eq!(
        st.film_substeps as f64,
        (omega_dt / 0.5).ceil(),
        "ω Δt = {omega_dt}"
    );
    assert!(st.film_substeps >= 2);
    let largest = match sim(&text(limit, "refuse", dt)).step() {
        Err(RunError::Step {
            source:
                StepError::FilamentWave {
                    omega_dt: w,
                    largest,
                    ..
                },
            ..
        }) => {
            assert!((w - omega_dt).abs() < 1e-9 * omega_dt, "{w} vs {omega_dt}");
            largest
        }
        other => panic!("expected a refused step, got {:?}", other.map(|st| st.step)),
    };
    assert!((largest - dt * 0.5 / omega_dt).abs() < 1e-12);
    let st = sim(&text(limit, "refuse", 0.999 * largest))
        .step()
        .expect("a step within the limit");
    assert_eq!(st.film_substeps, 1);
}

/// Pulls the free film apart along `x` (×2) in every substep after the first, so that each
/// of them has gaps a reseeding pass would fill; records the particle count it leaves.
struct Stretch(std::sync::Arc<std::sync::Mutex<Vec<(usize, usize)>>>);
impl codim::step::Stage for Stretch {
    fn name(&self) -> &'static str {
        "stretch"
    }
    fn run(&mut self, ctx: &mut codim::step::StepContext<'_>) -> Result<(), StepError> {
        let p = &mut ctx.state.particles;
        if ctx.substep > 0 {
            for x in p.x.iter_mut() {
                x.x *= 2.0;
            }
        }
        self.0.lock().unwrap().push((ctx.substep, p.len()));
        Ok(())
    }
}

/// A step divided for its films reseeds once, in its first substep: each pass may take a
/// donor down to half its mass, and light films are what divide steps, so a pass in every
/// substep fed itself (at a water bell's torn edge the lightest film went to 1e-11 of its
/// mass in three steps and the step was refused). The disc film, stretched ×2 before the
/// step and again inside each later substep: the first substep inserts, the later ones,
/// each with the same gaps to fill, insert nothing, and the step's report counts the first.
#[test]
fn a_divided_step_reseeds_once_in_its_first_substep() {
    use codim::step::StageId;
    let text = film(1e-3, "substep")
        .replace(r#""transitions""#, r#""transitions", "reseeding""#)
        .replace(
            "min = [-0.012, -0.012, -0.012]",
            "min = [-0.1, -0.012, -0.012]",
        )
        .replace("max = [0.012, 0.012, 0.012]", "max = [0.1, 0.012, 0.012]");
    let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let after = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let mut s = Simulation::builder(scene::parse(&text, "capillary").expect("scene"))
        .stage_after(StageId::Transitions, Stretch(seen.clone()))
        .stage_after(StageId::Reseeding, Count(after.clone()))
        .build()
        .expect("simulation");
    for x in s.state.particles.x.iter_mut() {
        x.x *= 2.0;
    }
    let st = s.step().expect("a divided step");
    let k = st.film_substeps;
    assert!(k >= 2, "k = {k}");
    let (before, after) = (seen.lock().unwrap().clone(), after.lock().unwrap().clone());
    assert_eq!(before.len(), k);
    assert_eq!(after.len(), k);
    assert!(after[0].1 > before[0].1, "the first substep fills the gaps");
    assert_eq!(st.reseeding.inserted, after[0].1 - before[0].1);
    for j in 1..k {
        assert_eq!(after[j].1, before[j].1, "substep {j} reseeded");
    }
}

/// Records the substep and the particle count after the stage it follows.
struct Count(std::sync::Arc<std::sync::Mutex<Vec<(usize, usize)>>>);
impl codim::step::Stage for Count {
    fn name(&self) -> &'static str {
        "count"
    }
    fn run(&mut self, ctx: &mut codim::step::StepContext<'_>) -> Result<(), StepError> {
        let n = ctx.state.particles.len();
        self.0.lock().unwrap().push((ctx.substep, n));
        Ok(())
    }
}
