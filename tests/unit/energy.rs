//! The energy budget in `stats.jsonl`: each term against an independent computation.

use codim::particles::{Codim, ParticleInit, Particles};
use codim::scene;
use codim::sim::Simulation;
use codim::step::Energy;
use codim::validate::droplet::DropletParams;
use nalgebra::Vector3;

#[test]
fn kinetic_and_gravitational_terms_are_exact_on_a_hand_made_state() {
    let mut p = Particles::new();
    let cases = [
        (Codim::Volume, 2.0, [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        (Codim::Sheet, 0.5, [0.0, 2.0, 0.0], [0.0, 1.0, 3.0]),
        (Codim::Filament, 0.25, [0.0, 0.0, 4.0], [1.0, 1.0, -2.0]),
        (Codim::Droplet, 1.0, [3.0, 4.0, 0.0], [0.0, 0.0, 0.5]),
    ];
    for (c, m, u, x) in cases {
        let mut init = ParticleInit::at(Vector3::from(x), c);
        init.m = m;
        init.u = Vector3::from(u);
        p.push(init);
    }
    let g = Vector3::new(0.0, 0.0, -9.81);
    let e = Energy::of(&p, 0.25, Some(g));
    // ½ m |u|²: 1, 1, 2, 12.5 J; −m g·x = 9.81 Σ m z = 9.81 (2 + 1.5 − 0.5 + 0.5).
    assert_eq!(e.kinetic, [1.0, 1.0, 2.0, 12.5]);
    assert!((e.gravity - 9.81 * 3.5).abs() < 1e-12, "{e:?}");
    assert_eq!(e.surface, 0.0);
    assert!((e.total - (16.5 + 9.81 * 3.5)).abs() < 1e-12, "{e:?}");
    assert_eq!(e.time, 0.25);
    assert_eq!(Energy::of(&p, 0.0, None).gravity, 0.0);
}

#[test]
fn a_resting_drop_stores_sigma_times_its_sphere_area_and_keeps_its_energy() {
    // A sphere (ε = 0), 16 cells across (R = 4 cells), 20 steps of 3 ms: the surface term is
    // σ 4π r̄² with r̄ the skin's mean radius (the outermost shell sits half a spacing inside
    // R; the control areas tile it), and the total never grows; it falls as the sampling
    // relaxes (measured 0.21% in 20 steps, the surface term shrinking while spurious
    // currents of ~7e-8 J come and go), bounded here by 0.5%.
    let p = DropletParams {
        resolution: 16,
        epsilon: 0.0,
        duration: 0.06,
        ..DropletParams::default()
    };
    let mut sim = p.simulation().expect("droplet");
    let c = Vector3::repeat(2.0 * p.radius);
    let skin = sim.state.particles.indices_of(Codim::Sheet);
    let rbar = skin
        .iter()
        .map(|&i| (sim.state.particles.x[i] - c).norm())
        .sum::<f64>()
        / skin.len() as f64;
    let exact = p.sigma * 4.0 * std::f64::consts::PI * rbar * rbar;
    let mut budget = Vec::new();
    for _ in 0..20 {
        budget.push(sim.step().expect("step").energy);
    }
    let e0 = budget[0];
    let last = budget[budget.len() - 1];
    println!(
        "sphere: surface energy {:.6e} J against σ4πr̄² = {exact:.6e} J; total {:.6e} → {:.6e} J, \
         largest kinetic {:.3e} J",
        e0.surface,
        e0.total,
        last.total,
        budget
            .iter()
            .map(|e| e.kinetic.iter().sum::<f64>())
            .fold(0.0, f64::max)
    );
    assert!((e0.surface - exact).abs() < 0.02 * exact, "{e0:?}");
    assert_eq!(e0.kinetic, [0.0; 4]);
    for e in &budget {
        assert!(e.total <= e0.total * (1.0 + 1e-4), "energy grew: {e:?}");
        assert!(e.total >= e0.total * (1.0 - 5e-3), "energy fell: {e:?}");
    }
}

#[test]
fn viscous_work_is_the_kinetic_energy_the_grid_viscosity_removes() {
    // A box full of liquid in a Taylor–Green vortex u = U (sin kx cos ky, −cos kx sin ky, 0),
    // k = π/L (divergence-free and tangential at every wall), with viscosity only: the
    // kinetic energy the viscosity stage takes out, summed over the steps, is the kinetic
    // energy the particles lose (the projection does no work on a divergence-free field; the
    // transfer adds its own loss, bounded here by 10%).
    let text = r#"name = "shear"
effects = ["viscosity"]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.1]
resolution = 16
[time]
dt = 0.005
duration = 0.1
frame_rate = 200
[fluid]
viscosity = 1.0
[numerics]
transfer = "flip"
flip_pic_ratio = 0.0
[[emitter]]
kind = "box"
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.1]
velocity = [0.0, 0.0, 0.0]
"#;
    let s = scene::parse(text, "shear").expect("scene");
    let mut sim = Simulation::new(s).expect("simulation");
    for (x, u) in sim
        .state
        .particles
        .x
        .iter()
        .zip(sim.state.particles.u.iter_mut())
    {
        let k = std::f64::consts::PI / 0.1;
        *u = 0.1
            * Vector3::new(
                (k * x.x).sin() * (k * x.y).cos(),
                -(k * x.x).cos() * (k * x.y).sin(),
                0.0,
            );
    }
    let k0: f64 = Energy::of(&sim.state.particles, 0.0, None)
        .kinetic
        .iter()
        .sum();
    let mut work = 0.0;
    for _ in 0..10 {
        work += sim.step().expect("step").energy.viscous_work;
    }
    let k1: f64 = Energy::of(&sim.state.particles, 0.0, None)
        .kinetic
        .iter()
        .sum();
    println!(
        "shear: kinetic {k0:.4e} → {k1:.4e} J, viscous work {work:.4e} J (loss {:.4e} J)",
        k1 - k0
    );
    assert!(work < 0.0 && k1 < k0);
    assert!(
        (work - (k1 - k0)).abs() < 0.1 * (k0 - k1),
        "viscous work {work:e} J against a kinetic change {:e} J",
        k1 - k0
    );
}

/// A drum: a disc film of radius `a` held by a fixed ring, its centre given the velocity
/// profile of the fundamental mode `u_z = U J₀(j₀₁ r/a)`; returns the centre's mean height
/// over time (s, m) and the exact period `2π a/(j₀₁ c)`, `c = √(2σ/(ρτ))`.
fn drum(damping: f64, dt: f64, periods: f64) -> (Vec<(f64, f64)>, f64) {
    let (a, sigma, tau): (f64, f64, f64) = (0.01, 0.03, 1e-4);
    let j01 = 2.404_825_557_695_773;
    let c = (2.0 * sigma / (1000.0 * tau)).sqrt();
    let period = std::f64::consts::TAU * a / (j01 * c);
    let text = format!(
        r#"name = "drum"
effects = ["surface-tension"]
[domain]
min = [-0.012, -0.012, -0.012]
max = [0.012, 0.012, 0.012]
cell_size = 0.001
[time]
dt = {dt}
duration = {dur}
[fluid]
surface_tension = {sigma}
[numerics]
sampling = 2
tension_damping = {damping}
# The drum measures the tension's own step at Δt, however many spacings a wave crosses.
max_film_courant = inf
[[emitter]]
kind = "disc-membrane"
center = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
radius = {a}
thickness = {tau}
[[emitter]]
kind = "ring"
center = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
radius = {ring}
"#,
        dur = periods * period,
        ring = a + 0.0005,
    );
    let s = scene::parse(&text, "drum").expect("scene");
    let steps = s.total_steps();
    let mut sim = Simulation::new(s).expect("simulation");
    let film: Vec<usize> = sim.state.particles.indices_of(Codim::Sheet);
    let centre: Vec<usize> = film
        .iter()
        .copied()
        .filter(|&i| sim.state.particles.x[i].xy().norm() < 0.3 * a)
        .collect();
    // J₀ by its series (|x| ≤ j₀₁: 12 terms are exact to 1e-12).
    let j0 = |x: f64| {
        let (mut term, mut sum) = (1.0, 1.0);
        for k in 1..12 {
            term *= -(x * x) / (4.0 * (k * k) as f64);
            sum += term;
        }
        sum
    };
    for &i in &film {
        let r = sim.state.particles.x[i].xy().norm();
        sim.state.particles.u[i].z = 0.01 * j0(j01 * (r / a).min(1.0));
    }
    let height = |sim: &Simulation| {
        centre
            .iter()
            .map(|&i| sim.state.particles.x[i].z)
            .sum::<f64>()
            / centre.len() as f64
    };
    let mut signal = vec![(0.0, height(&sim))];
    for _ in 0..steps {
        sim.step().expect("step");
        signal.push((sim.time(), height(&sim)));
    }
    (signal, period)
}

/// The tension damping δ on a film drum: at δ = 1 (the paper's backward step) the mode loses
/// about `1 − (1 + ω²Δt²)^{−N/2}` of its amplitude per period (N = T/Δt steps); at δ = 0.1
/// the loss falls with δ, as the update's determinant `(1 + (1 − δ)ω²Δt²)/(1 + ω²Δt²)`
/// says, and the period is unchanged.
#[test]
fn tension_damping_sets_a_film_drums_amplitude_loss() {
    let dt = 1e-3;
    let mut out = Vec::new();
    for damping in [1.0, 0.1] {
        let (signal, exact) = drum(damping, dt, 3.0);
        let (period, loss) = codim::validate::droplet::analyse(&signal);
        let (period, loss) = (period.expect("a period"), loss.expect("a loss"));
        let w = std::f64::consts::TAU / period;
        let n = period / dt;
        let det = (1.0 + (1.0 - damping) * (w * dt).powi(2)) / (1.0 + (w * dt).powi(2));
        let predicted = 1.0 - det.powf(0.5 * n);
        println!(
            "δ = {damping}: period {period:.5} s (membrane theory {exact:.5} s), loss per period \
             {:.1}% (predicted from the determinant {:.1}%)",
            100.0 * loss,
            100.0 * predicted
        );
        // Measured 6% above the continuum membrane's period (the MLS drum's discrete spectrum).
        assert!(
            (period - exact).abs() < 0.1 * exact,
            "period {period} vs {exact}"
        );
        out.push((period, loss, predicted));
    }
    let (backward, relaxed) = (out[0], out[1]);
    assert!(
        (backward.1 - backward.2).abs() < 0.25 * backward.2,
        "δ = 1: loss {} against {}",
        backward.1,
        backward.2
    );
    assert!(
        (relaxed.1 - relaxed.2).abs() < 0.25 * relaxed.2,
        "δ = 0.1: loss {} against {}",
        relaxed.1,
        relaxed.2
    );
    assert!(
        relaxed.1 < 0.3 * backward.1,
        "δ = 0.1 lost {} per period, δ = 1 {}",
        relaxed.1,
        backward.1
    );
    assert!((relaxed.0 - backward.0).abs() < 0.03 * backward.0);
}

/// δ = 0 is undamped and still stable at a large step: the film drum at Δt = 10 ms (ωΔt ≈ 1.9,
/// past the explicit limit ωΔt = 2 for the drum's higher modes) over ten periods keeps its
/// centre's excursion within 20% of the first period's and finite.
#[test]
fn an_undamped_tension_step_stays_bounded_at_a_large_step() {
    let (signal, period) = drum(0.0, 0.01, 10.0);
    let first = signal
        .iter()
        .filter(|(t, _)| *t <= period)
        .map(|s| s.1.abs())
        .fold(0.0, f64::max);
    let all = signal.iter().map(|s| s.1.abs()).fold(0.0, f64::max);
    println!("δ = 0, Δt = 10 ms: largest excursion {all:.3e} m, first period {first:.3e} m");
    assert!(signal.iter().all(|s| s.1.is_finite()));
    assert!(
        first > 0.0 && all <= 1.2 * first,
        "{all:e} against {first:e}"
    );
}

/// The lightest skin the format allows in practice (a thousandth of its mass in the coupled
/// rows) on a 12-cell drop: 20 steps stay finite and the total energy within 1% of its
/// start (the light skin's noise grows over hundreds of steps, see
/// docs/accuracy/surface-tension.md, but never blows up a step).
#[test]
fn a_thousandfold_lighter_skin_stays_finite() {
    let p = DropletParams {
        resolution: 12,
        duration: 0.06,
        skin_inertia: 1e-3,
        ..DropletParams::default()
    };
    let mut sim = p.simulation().expect("droplet");
    let mut budget = Vec::new();
    for _ in 0..20 {
        budget.push(sim.step().expect("step").energy);
    }
    let e0 = budget[0].total;
    let top = budget.iter().map(|e| e.total).fold(0.0, f64::max);
    println!("skin inertia 1e-3: total {e0:.6e} J, largest {top:.6e} J");
    let p = &sim.state.particles;
    assert!(p
        .x
        .iter()
        .chain(&p.u)
        .all(|v| v.iter().all(|c| c.is_finite())));
    assert!(top <= 1.01 * e0, "energy rose from {e0:e} to {top:e} J");
}

/// A free disc film of radius 10 mm and thickness 0.1 mm in the z = 0 plane (σ = 0.03 N/m,
/// Δx = 1 mm, sampling 2), with `effects` (their TOML list's items), step `dt` and `duration`
/// (s), and `extra` emitters.
pub fn disc_film(effects: &str, dt: f64, duration: f64, extra: &str) -> String {
    format!(
        r#"name = "disc-film"
effects = [{effects}]
[domain]
min = [-0.012, -0.012, -0.012]
max = [0.012, 0.012, 0.012]
cell_size = 0.001
[time]
dt = {dt}
duration = {duration}
[fluid]
surface_tension = 0.03
[numerics]
sampling = 2
[[emitter]]
kind = "disc-membrane"
center = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
radius = 0.01
thickness = 1e-4
{extra}"#
    )
}

/// A ring moves with its `velocity` and drags its film: a disc film (radius 10 mm, σ = 0.03,
/// τ = 0.1 mm) on a ring moving at 0.05 m/s along the normal for 20 steps of 1 ms. The ring's
/// particles are exactly `t v` from where they started; the film, whose capillary waves cross
/// it in `a / √(2σ/(ρτ))` = 13 ms, has followed: its mean displacement along the normal is
/// positive and of the ring's order, and nothing has moved across the normal.
#[test]
fn a_moving_ring_carries_its_film() {
    let ring = r#"[[emitter]]
kind = "ring"
center = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
radius = 0.0105
velocity = [0.0, 0.0, 0.05]
"#;
    let text = disc_film(r#""surface-tension", "transitions""#, 0.001, 0.02, ring);
    let s = scene::parse(&text, "moving-ring").expect("scene");
    let steps = s.total_steps();
    let mut sim = Simulation::new(s).expect("simulation");
    let p0 = sim.state.particles.clone();
    let ring: Vec<usize> = (0..p0.len()).filter(|&i| p0.fixed[i]).collect();
    let film = p0.indices_of(Codim::Sheet);
    assert!(!ring.is_empty() && !film.is_empty());
    for _ in 0..steps {
        sim.step().expect("step");
    }
    let p = &sim.state.particles;
    let t = sim.time();
    for &i in &ring {
        let d = p.x[i] - p0.x[i];
        assert!(
            (d - Vector3::new(0.0, 0.0, 0.05 * t)).norm() < 1e-12,
            "ring particle moved by {d}"
        );
    }
    let mean =
        |f: &dyn Fn(usize) -> f64| film.iter().map(|&i| f(i)).sum::<f64>() / film.len() as f64;
    let dz = mean(&|i| p.x[i].z - p0.x[i].z);
    let dxy = mean(&|i| (p.x[i] - p0.x[i]).xy().norm());
    println!(
        "ring moved {:.3e} m; film mean {dz:.3e} m along the normal, {dxy:.3e} m across; codims {:?}",
        0.05 * t,
        p.count_by_codim()
    );
    assert!(
        dz > 0.2 * 0.05 * t && dz < 2.0 * 0.05 * t,
        "film moved {dz} m with the ring's {} m",
        0.05 * t
    );
    assert!(dxy < 0.1 * dz, "film slid {dxy} m across the normal");
    assert_eq!(
        p.count_by_codim()[2],
        ring.len(),
        "the film's edge on the ring is no rim"
    );
}

/// A film's thickness follows from its mass and area: a disc film stretched in its plane by
/// 1.2 before a step has, after it, the thickness `τ₀/1.44` of the same mass on 1.44 times the
/// area (inner particles, against their local Voronoi areas; mass exact), and an unstretched
/// one keeps `τ₀`.
#[test]
fn a_stretched_film_thins_with_its_area() {
    for stretch in [1.0, 1.2] {
        let text = disc_film(r#""surface-tension""#, 1e-4, 1e-4, "");
        let s = scene::parse(&text, "stretch").expect("scene");
        let mut sim = Simulation::new(s).expect("simulation");
        for x in &mut sim.state.particles.x {
            x.x *= stretch;
            x.y *= stretch;
        }
        let m0: f64 = sim.state.particles.m.iter().sum();
        sim.step().expect("step");
        let p = &sim.state.particles;
        let want = 1e-4 / (stretch * stretch);
        let inner: Vec<usize> = (0..p.len())
            .filter(|&i| p.x[i].xy().norm() < 0.6 * 0.01 * stretch)
            .collect();
        assert!(inner.len() > 100);
        // The local Voronoi areas scatter (the centre particle's first ring is a hexagon,
        // area √3/2 s²): the mean to 1%, nine in ten to 4%, all to 20%.
        let ratios: Vec<f64> = inner.iter().map(|&i| p.thickness[i] / want).collect();
        let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
        assert!((mean - 1.0).abs() < 0.01, "stretch {stretch}: mean {mean}");
        let close = ratios.iter().filter(|r| (*r - 1.0).abs() < 0.04).count();
        assert!(
            close * 10 >= ratios.len() * 9,
            "stretch {stretch}: {close} of {} within 4%",
            ratios.len()
        );
        assert!(
            ratios.iter().all(|r| (r - 1.0).abs() < 0.2),
            "stretch {stretch}: {:?}",
            ratios
                .iter()
                .fold((f64::MAX, f64::MIN), |a, r| (a.0.min(*r), a.1.max(*r)))
        );
        let m1: f64 = p.m.iter().sum();
        assert!((m1 - m0).abs() <= 1e-15 * m0);
    }
}

/// Rings that move in the film's own plane draw it along: a cylinder film (R = 10 mm, 6 mm
/// long, τ = 0.1 mm, σ = 0.015 N/m) between two rings moving apart along the axis at 5 mm/s
/// each. After 20 steps of 1 ms the rings are 0.1 mm farther out, and the film's end rows
/// (the film particles within a spacing of each ring's plane at the start) have followed them
/// along the axis to within a fifth of that.
#[test]
fn rings_moving_in_the_films_plane_draw_the_film_along() {
    let text = r#"name = "draw"
effects = ["surface-tension", "reseeding", "transitions"]
[domain]
min = [-0.013, -0.013, -0.012]
max = [0.013, 0.013, 0.012]
cell_size = 0.001
[time]
dt = 0.001
duration = 0.02
[fluid]
surface_tension = 0.015
[numerics]
sampling = 2
[[emitter]]
kind = "cylinder-membrane"
center = [0.0, 0.0, 0.0]
axis = [0.0, 0.0, 1.0]
radius = 0.01
length = 0.006
thickness = 1e-4
[[emitter]]
kind = "ring"
center = [0.0, 0.0, 0.003]
normal = [0.0, 0.0, 1.0]
radius = 0.01
velocity = [0.0, 0.0, 0.005]
[[emitter]]
kind = "ring"
center = [0.0, 0.0, -0.003]
normal = [0.0, 0.0, 1.0]
radius = 0.01
velocity = [0.0, 0.0, -0.005]
"#;
    let s = scene::parse(text, "draw").expect("scene");
    let steps = s.total_steps();
    let mut sim = Simulation::new(s).expect("simulation");
    let p0 = sim.state.particles.clone();
    let ends: Vec<usize> = (0..p0.len())
        .filter(|&i| !p0.fixed[i] && p0.codim[i] == Codim::Sheet && p0.x[i].z.abs() > 0.00275)
        .collect();
    assert!(ends.len() >= 200, "{} end-row particles", ends.len());
    for _ in 0..steps {
        sim.step().expect("step");
    }
    let p = &sim.state.particles;
    // No particle is inserted or removed in 20 steps here, so indices still match.
    assert_eq!(p.len(), p0.len());
    let moved = 0.005 * sim.time();
    let lag: f64 = ends
        .iter()
        .map(|&i| p0.x[i].z.abs() + moved - p.x[i].z.abs())
        .sum::<f64>()
        / ends.len() as f64;
    // Left to the film's normal motion they stayed where they were (lag = moved).
    assert!(
        lag.abs() < 0.2 * moved,
        "end rows {lag:e} m behind rings that moved {moved:e} m"
    );
}

/// A film drawn slowly between rings stays whole: the catenoid validation's film (R = 10 mm,
/// τ = 0.1 mm, σ = 0.015 N/m, Δx = 1 mm, sampling 2, Δt = 1 ms) between rings moving apart at
/// 2.5 mm/s each, 80 steps (to d = 0.64 R): no film particle turns rim or droplet, and after the
/// cylinder's first relaxation (20 steps) the kinetic energy stays below that relaxation's
/// peak. When a held film kept only the normal part of the solve's change, the film beside
/// the rings grew 1.2–2.4× a step from step 27, to 2.5 times that peak by step 36, and tore
/// into 15 rim and 7 droplet particles at step 37.
#[test]
fn a_film_drawn_slowly_between_rings_stays_whole() {
    use codim::validate::catenoid::Params;
    let params = Params {
        speed: 0.0025,
        ..Params::default()
    };
    let mut sim = Simulation::new(params.scene().expect("scene")).expect("simulation");
    let mut first_peak: f64 = 0.0;
    let mut later: f64 = 0.0;
    for step in 1..=80 {
        let st = sim.step().expect("step");
        let ke = st.kinetic_energy;
        if step <= 20 {
            first_peak = first_peak.max(ke);
        } else {
            later = later.max(ke);
        }
    }
    let p = &sim.state.particles;
    let torn = (0..p.len())
        .filter(|&i| !p.fixed[i] && matches!(p.codim[i], Codim::Filament | Codim::Droplet))
        .count();
    assert_eq!(torn, 0, "{torn} rim or droplet particles");
    assert!(
        later < first_peak,
        "kinetic energy {later:e} J after the relaxation's peak {first_peak:e} J"
    );
}

/// The catenoid's neck (`codim::validate::catenoid`): `a cosh(d/(2a)) = R` on the stable
/// branch, `R` at `d = 0`, falling with `d` to the fold `a* = 0.5524 R` at `d* = 1.3255 R`,
/// none beyond; the fold is where the two roots meet (`x tanh x = 1`, `x = d/(2a)`).
#[test]
fn the_catenoids_neck_solves_its_equation_up_to_the_fold() {
    use codim::validate::catenoid::{catenoid_neck, FOLD_NECK, FOLD_SEPARATION};
    let r = 0.01;
    assert_eq!(catenoid_neck(0.0, r), Some(r));
    let mut last = r;
    for k in 1..=100 {
        let d = FOLD_SEPARATION * r * k as f64 / 100.0 * (1.0 - 1e-9);
        let a = catenoid_neck(d, r).expect("a catenoid below the fold");
        assert!((a * (d / (2.0 * a)).cosh() - r).abs() < 1e-12, "d = {d}");
        assert!(a < last, "the neck grows at d = {d}");
        // The larger root: x tanh x < 1 (the unstable one has x tanh x > 1).
        let x = d / (2.0 * a);
        assert!(x * x.tanh() <= 1.0 + 1e-6, "unstable root at d = {d}");
        last = a;
    }
    assert!(
        (last / r - FOLD_NECK).abs() < 1e-4,
        "fold neck {}",
        last / r
    );
    let x = FOLD_SEPARATION / (2.0 * FOLD_NECK);
    assert!((x * x.tanh() - 1.0).abs() < 1e-5 && (FOLD_NECK * x.cosh() - 1.0).abs() < 1e-5);
    assert!(catenoid_neck(1.33 * r, r).is_none());
}

/// The drawn catenoid has pinched when no film is at its mid-plane or its neck is within `h`
/// of the axis; a neck of a cell and more, at or past the fold, has not.
#[test]
fn a_catenoid_has_pinched_when_its_neck_is_within_a_cell_of_the_axis() {
    use codim::validate::catenoid::{pinched, Params, Sample};
    let p = Params::default();
    let at = |neck: Option<f64>| Sample {
        t: 0.0,
        separation: 1.4 * p.ring_radius,
        neck,
        catenoid: None,
    };
    assert!(pinched(&at(None), &p));
    assert!(pinched(&at(Some(0.5 * p.cell)), &p));
    assert!(!pinched(&at(Some(1.5 * p.cell)), &p));
    assert!(!pinched(&at(Some(0.5 * p.ring_radius)), &p));
}

/// The catenoid validation refuses a ring speed or radius that is not positive and a cell too
/// coarse for the ring, naming the flag; the defaults pass.
#[test]
fn a_catenoids_bad_parameters_are_refused_naming_their_flag() {
    use codim::validate::catenoid::{Params, MIN_RADIUS_CELLS};
    let ok = Params::default();
    assert_eq!(ok.invalid(), None);
    for (p, flag) in [
        (Params { speed: 0.0, ..ok }, "--speed"),
        (
            Params {
                ring_radius: -0.01,
                ..ok
            },
            "--ring-radius",
        ),
        (Params { cell: 0.0, ..ok }, "--cell"),
        (
            Params {
                cell: 2.0 * ok.ring_radius / MIN_RADIUS_CELLS,
                ..ok
            },
            "--ring-radius",
        ),
    ] {
        let why = p.invalid().unwrap_or_else(|| panic!("{p:?} passed"));
        assert!(why.starts_with(flag), "{why}");
    }
}

/// An immersed skin held on its volume's boundary (`numerics.skin_hold`) keeps a resting drop's
/// surface: a 12-cell drop (immersed, APIC, cover 0.4 h, 100 steps of 3 ms) loses, after its
/// seeded skin's first 50 steps of settling, at most half the energy it loses without the
/// hold, whose skin sinks into the liquid (measured: 5.6e-8 J without, −9e-10 J with), and
/// at most 0.7 of its enclosed volume over the run (−1.71% without, −0.91% with).
#[test]
fn a_held_skin_does_not_sink_into_its_drop() {
    use codim::scene::{CouplingKind, Transfer};
    use codim::validate::droplet::rayleigh;
    let run = |hold: f64| {
        let p = DropletParams {
            resolution: 12,
            epsilon: 0.0,
            duration: 0.3,
            transfer: Transfer::Apic,
            coupling: CouplingKind::Immersed,
            skin_cover: 0.4,
            skin_hold: hold,
            max_capillary_ratio: f64::INFINITY,
            ..DropletParams::default()
        };
        let r = rayleigh(&p).expect("drop");
        let e = &r.energy;
        // After the seeded skin's first 50 steps of settling.
        let lost = e[50].total - e[e.len() - 1].total;
        println!(
            "hold {hold}: energy lost over steps 50-100 {lost:.3e} J of {:.4e} (from the start {:.3e}), enclosed volume {:+.3}%",
            e[0].total,
            e[0].total - e[e.len() - 1].total,
            100.0 * r.enclosed_volume_drift
        );
        (lost, r.enclosed_volume_drift)
    };
    let (lost_free, vol_free) = run(0.0);
    let (lost_held, vol_held) = run(0.5);
    assert!(
        lost_free > 0.0 && vol_free < 0.0,
        "the free skin sinks: {lost_free:e} J, {vol_free:+e}"
    );
    assert!(
        lost_held.abs() < 0.5 * lost_free,
        "held {lost_held:e} J against {lost_free:e}"
    );
    assert!(
        vol_held.abs() < 0.7 * vol_free.abs(),
        "held {vol_held:+e} against {vol_free:+e}"
    );
}
