//! A free filament's pressure along it: its energy gradient against finite differences, the
//! tension of a liquid cylinder, the Rayleigh–Plateau growth rate, breakup into droplets with
//! mass exact, and a balled-up piece turning into one droplet.

use codim::forces::filament::{filament_pressure, free_filaments};
use codim::particles::{Codim, ParticleInit, Particles};
use codim::transitions::filament_pieces_to_droplets;
use codim::validate::filament_breakup::{self, Params};
use nalgebra::Vector3;

const RHO: f64 = 1000.0;
const SIGMA: f64 = 0.03;

/// A straight filament along x of `n` particles `s` apart, radius `r(k)` through the masses.
fn filament(n: usize, s: f64, r: impl Fn(usize) -> f64) -> Particles {
    let mut p = Particles::default();
    for k in 0..n {
        let rk = r(k);
        p.push(ParticleInit {
            m: RHO * std::f64::consts::PI * rk * rk * s,
            r: rk,
            ..ParticleInit::at(Vector3::new(k as f64 * s, 0.0, 0.0), Codim::Filament)
        });
        p.normal[k] = Vector3::x();
    }
    p
}

/// `∂E/∂x` of particle `k` (J/m) by central differences of step `e` (m).
fn energy_slope(p: &Particles, idx: &[usize], h: f64, k: usize, e: f64) -> f64 {
    let mut q = p.clone();
    q.x[k].x += e;
    let plus = filament_pressure(&q, idx, h, SIGMA, RHO).energy;
    q.x[k].x -= 2.0 * e;
    let minus = filament_pressure(&q, idx, h, SIGMA, RHO).energy;
    (plus - minus) / (2.0 * e)
}

#[test]
fn the_force_is_minus_the_gradient_of_the_frusta_area() {
    let (s, h) = (0.5e-3, 1e-3);
    let mut p = filament(12, s, |k| 1e-3 * (1.0 + 0.1 * (0.9 * k as f64).sin()));
    // Uneven spacing, so every length and radius differs.
    for k in 0..12 {
        p.x[k].x += 0.08e-3 * (1.7 * k as f64).cos();
    }
    let idx = free_filaments(&p, h);
    assert_eq!(idx.len(), 12, "all free");
    let fp = filament_pressure(&p, &idx, h, SIGMA, RHO);
    for k in [0, 3, 6, 11] {
        let grad = energy_slope(&p, &idx, h, k, 1e-9);
        let f = fp.force[k].x;
        assert!(
            (f + grad).abs() <= 1e-5 * grad.abs().max(1e-9),
            "particle {k}: force {f:e} N against −∂E/∂x {:e} N",
            -grad
        );
    }
}

#[test]
fn a_uniform_filament_pulls_only_its_ends_with_the_tension_of_a_liquid_cylinder() {
    let (s, h, r) = (0.5e-3, 1e-3, 0.8e-3);
    let p = filament(20, s, |_| r);
    let fp = filament_pressure(&p, &free_filaments(&p, h), h, SIGMA, RHO);
    let t = SIGMA * std::f64::consts::PI * r;
    for k in 2..18 {
        assert!(
            fp.force[k].norm() < 1e-9 * t,
            "interior particle {k}: {:e} N",
            fp.force[k].norm()
        );
        assert!(
            (fp.radius[k] - r).abs() < 1e-12,
            "radius from mass and length"
        );
    }
    // The end particle's tube is one spacing long (its only link), its neighbour's too.
    let end = fp.force[0].x + fp.force[1].x;
    assert!(
        (end - t).abs() < 1e-9 * t,
        "the end is pulled in with {end:e} N, the cylinder's σπr = {t:e} N"
    );
    assert!(
        (fp.force[19].x + fp.force[18].x + end).abs() < 1e-12,
        "symmetric"
    );
}

#[test]
fn a_varicose_wave_grows_at_the_rayleigh_plateau_rate() {
    let params = Params::default();
    let g = filament_breakup::growth(&params, 0.7, &mut |_, _| {}).expect("growth run");
    let m = g.measured.expect("a growth window");
    // The particles follow the slender-jet model; Rayleigh's exact rate is 2.9% below it here.
    assert!(
        (m / g.slender - 1.0).abs() < 0.03,
        "growth {m:.2}/s against the slender jet's {:.2}/s (Rayleigh {:.2}/s)",
        g.slender,
        g.rayleigh
    );
    // Kinetic and surface energy traded, not made (merging at the retracting ends may lose
    // some): an explicit force that outran its step would show here first.
    assert!(g.energy_gain < 0.02, "energy gain {:.4}", g.energy_gain);
}

#[test]
fn a_short_wave_oscillates_instead_of_growing() {
    // x = k r₀ = 1.4: surface tension restores it (ω² < 0). From rest A = A₀ |cos ωt|: the
    // first minimum at a quarter period, 9.4 ms for the slender jet, 10.4 ms for Rayleigh.
    let params = Params::default();
    let g = filament_breakup::growth(&params, 1.4, &mut |_, _| {}).expect("run");
    let a0 = g.amplitude[0].1;
    let first: Vec<(f64, f64)> = g
        .amplitude
        .iter()
        .copied()
        .filter(|a| a.0 <= 0.014)
        .collect();
    let max = first.iter().map(|a| a.1).fold(0.0, f64::max);
    assert!(
        max <= 1.01 * a0,
        "a stable wave grew from {a0:e} to {max:e}"
    );
    let (t, a) = first
        .iter()
        .copied()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("samples");
    assert!(
        a < 0.2 * a0,
        "the wave passes through zero: {a:e} of {a0:e}"
    );
    assert!(
        (0.0085..=0.0115).contains(&t),
        "first minimum at {t} s, quarter periods 0.0094 s (slender) to 0.0104 s (Rayleigh)"
    );
}

#[test]
fn a_filament_breaks_into_droplets_with_mass_exact() {
    // 11 fastest wavelengths: shorter filaments are mostly eaten by their retracting ends
    // (√(σ/ρr₀) = 0.17 m/s) before the middle pinches.
    let params = Params {
        length: 0.1,
        ..Params::default()
    };
    let b = filament_breakup::breakup(&params, &mut |_, _| {}).expect("breakup");
    assert!(
        (b.mass.1 - b.mass.0).abs() <= 1e-12 * b.mass.0,
        "mass {:e} → {:e} kg",
        b.mass.0,
        b.mass.1
    );
    assert_eq!(
        b.filament_left, 0,
        "the whole filament has turned into droplets"
    );
    assert!(b.drops >= 2, "{} drops", b.drops);
    assert!(
        b.energy.1 <= 1.01 * b.energy.0 && b.energy.2 < b.energy.0,
        "energy {:?} J: start, largest, end",
        b.energy
    );
    let t = b.first_pinch.expect("a pinch");
    // A 1% white perturbation of 200 particles puts about 0.1% into the fastest wave:
    // ln(1000)/ω* ≈ 20 capillary times.
    let tc = params.capillary_time();
    assert!(
        (10.0 * tc..30.0 * tc).contains(&t),
        "first pinch at {t} s, capillary time {tc} s"
    );
}

#[test]
fn a_balled_up_piece_becomes_one_droplet_with_mass_momentum_and_centre_exact() {
    let (s, h) = (0.2e-3, 1e-3);
    // Five particles within 0.8 mm: the ball of their mass has radius 0.91 mm.
    let mut p = filament(5, s, |_| 1e-3);
    for k in 0..5 {
        p.u[k] = Vector3::new(0.1 * k as f64, -0.2, 0.05);
    }
    // A long piece nearby (5 mm away) stays filament.
    let far = filament(30, 0.5e-3, |_| 0.3e-3);
    for k in 0..far.len() {
        p.push(ParticleInit {
            m: far.m[k],
            r: far.r[k],
            ..ParticleInit::at(far.x[k] + Vector3::new(0.0, 5e-3, 0.0), Codim::Filament)
        });
        let i = p.len() - 1;
        p.normal[i] = Vector3::x();
    }
    let m0: f64 = p.m.iter().sum();
    let mom0: Vector3<f64> = (0..p.len()).map(|i| p.m[i] * p.u[i]).sum();
    let c0: Vector3<f64> =
        (0..5).map(|i| p.m[i] * p.x[i]).sum::<Vector3<f64>>() / (0..5).map(|i| p.m[i]).sum::<f64>();
    let removals = filament_pieces_to_droplets(&mut p, h, RHO);
    assert_eq!(removals.len(), 4, "four go into the fifth");
    p.edit(&[], &removals).expect("edit");
    let drops: Vec<usize> = p.indices_of(Codim::Droplet);
    assert_eq!(drops.len(), 1);
    assert_eq!(p.indices_of(Codim::Filament).len(), 30);
    let d = drops[0];
    assert!((p.x[d] - c0).norm() < 1e-15, "at the centre of mass");
    let ball = (3.0 * p.m[d] / (4.0 * std::f64::consts::PI * RHO)).cbrt();
    assert!(
        (p.r[d] - ball).abs() < 1e-15,
        "radius of the ball of its mass"
    );
    let m1: f64 = p.m.iter().sum();
    let mom1: Vector3<f64> = (0..p.len()).map(|i| p.m[i] * p.u[i]).sum();
    assert!((m1 - m0).abs() <= 1e-15 * m0);
    assert!((mom1 - mom0).norm() <= 1e-12 * mom0.norm());
}

#[test]
fn a_scene_cannot_pull_a_filaments_end_twice() {
    let text = r#"name = "twice"
effects = ["surface-tension", "filament-pressure", "bud-tension"]
[domain]
min = [-0.01, -0.01, -0.01]
max = [0.01, 0.01, 0.01]
cell_size = 0.001
[time]
dt = 0.0001
duration = 0.001
[fluid]
density = 1000.0
surface_tension = 0.03
[[emitter]]
kind = "filament"
center = [0.0, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
length = 0.01
radius = 0.0005
"#;
    let e = codim::scene::parse(text, "twice").expect_err("refused");
    assert!(e.to_string().contains("bud-tension"), "{e}");
}

#[test]
fn a_filament_seeded_at_the_fastest_wave_pinches_into_one_drop_per_wavelength() {
    // scenes/filament-breakup.toml: ten wavelengths of 9.02 r₀ with a 5% wave in the radius.
    let text = include_str!("../../scenes/filament-breakup.toml");
    let mut sim = codim::sim::Simulation::new(codim::scene::parse(text, "fb").expect("scene"))
        .expect("simulation");
    let m0: f64 = sim.state.particles.m.iter().sum();
    for _ in 0..sim.scene.total_steps() {
        sim.step().expect("step");
    }
    let p = &sim.state.particles;
    assert_eq!(p.indices_of(Codim::Filament).len(), 0, "no filament left");
    let m1: f64 = p.m.iter().sum();
    assert!((m1 - m0).abs() <= 1e-12 * m0, "mass {m0:e} → {m1:e} kg");
    // A wavelength's liquid: ρ π r₀² λ = 2.83e-5 kg. Drops above a tenth of it, along x.
    let one = RHO * std::f64::consts::PI * 1e-6 * 0.00902;
    let mut drops: Vec<usize> = p
        .indices_of(Codim::Droplet)
        .into_iter()
        .filter(|&i| p.m[i] > 0.1 * one)
        .collect();
    drops.sort_by(|&a, &b| p.x[a].x.total_cmp(&p.x[b].x));
    // The retracting ends gather about 1.5 wavelengths each before the middle pinches; every
    // wave between them becomes one drop of its own liquid.
    assert_eq!(drops.len(), 9, "two end drops and seven inner ones");
    for &i in &drops[1..8] {
        assert!(
            (p.m[i] / one - 1.0).abs() < 0.05,
            "an inner drop of {:e} kg against a wavelength's {one:e} kg",
            p.m[i]
        );
    }
}

#[test]
fn a_step_too_long_for_the_filaments_spacing_wave_is_refused_with_the_largest_that_passes() {
    use codim::scene::SceneError;
    let params = Params::default();
    // r₀ = 1 mm at spacing 0.5 mm: ω = 4.8e3 rad/s; 1 ms is ω Δt = 4.8 (measured: unstable).
    let s = params.scene(0.02, (0.0, 0.0), 0.01).expect("scene");
    let mut long = s.clone();
    long.time.dt = 1e-3;
    match codim::sim::Simulation::new(long) {
        Err(SceneError::FilamentStep { largest, omega, .. }) => {
            let x = std::f64::consts::PI * 1e-3 / 0.5e-3;
            let want = (SIGMA / (2.0 * RHO * 1e-9)).sqrt() * x * (x * x - 1.0).sqrt();
            assert!(
                (omega / want - 1.0).abs() < 1e-12,
                "ω {omega} against {want}"
            );
            assert!((largest - 2.0 / want).abs() < 1e-15);
        }
        Err(e) => panic!("refused for another reason: {e}"),
        Ok(_) => panic!("a step of ω Δt = 4.8 must be refused"),
    }
    // The default 0.2 ms (ω Δt = 0.96) runs.
    assert!(codim::sim::Simulation::new(s).is_ok());
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
    /// On any straight filament (random spacings 0.3–0.7 mm, radii 0.3–1.5 mm, all links
    /// within h): the forces are internal, Σ F = 0 to round-off, and each is −∂E/∂x by
    /// central differences.
    #[test]
    fn the_filament_pressure_is_internal_and_the_energy_gradient(
        gaps in proptest::collection::vec(0.3e-3f64..0.7e-3, 3..14),
        radii in proptest::collection::vec(0.3e-3f64..1.5e-3, 15),
        probe in 0usize..14,
    ) {
        let h = 1e-3;
        let n = gaps.len() + 1;
        let mut p = filament(n, 1.0, |k| radii[k]);
        let mut x = 0.0;
        for k in 0..n {
            p.x[k] = Vector3::new(x, 0.0, 0.0);
            p.m[k] = RHO * std::f64::consts::PI * radii[k] * radii[k] * 0.5e-3;
            if k + 1 < n {
                x += gaps[k];
            }
        }
        let idx = free_filaments(&p, h);
        let fp = filament_pressure(&p, &idx, h, SIGMA, RHO);
        let sum: f64 = fp.force.iter().map(|f| f.x).sum();
        let scale: f64 = fp.force.iter().map(|f| f.x.abs()).sum::<f64>().max(1e-30);
        proptest::prop_assert!(sum.abs() <= 1e-9 * scale, "Σ F = {sum:e} N of {scale:e}");
        let k = probe % n;
        let grad = energy_slope(&p, &idx, h, k, 1e-10);
        proptest::prop_assert!(
            (fp.force[k].x + grad).abs() <= 1e-4 * scale,
            "particle {k}: F = {:e} N, −∂E/∂x = {:e} N", fp.force[k].x, -grad
        );
    }
}

#[test]
fn coincident_and_lone_filament_particles_give_finite_pressure() {
    let h = 1e-3;
    // Two particles on top of each other inside a filament, one far from all others, and a
    // massless one: finite lengths, radii and forces, none NaN.
    let mut p = filament(8, 0.5e-3, |_| 0.5e-3);
    p.x[4] = p.x[3];
    p.x[7].x += 5e-3;
    p.m[5] = 0.0;
    let idx = free_filaments(&p, h);
    let fp = filament_pressure(&p, &idx, h, SIGMA, RHO);
    for a in 0..idx.len() {
        assert!(
            fp.length[a].is_finite() && fp.length[a] >= 0.0,
            "length {a}"
        );
        assert!(
            fp.radius[a].is_finite() && fp.radius[a] >= 0.0,
            "radius {a}"
        );
        assert!(fp.force[a].iter().all(|c| c.is_finite()), "force {a}");
    }
    assert!(fp.energy.is_finite());
    // The lone particle has no link and feels nothing.
    let lone = idx.iter().position(|&i| i == 7).expect("free");
    assert_eq!(fp.force[lone], Vector3::zeros());
}

/// A rim's radius follows its mass and length (App. D, `m = ρ π r² l`): a ring of 40 particles
/// of radius R = 5 mm holding mass `M` gets the tube of its chord `c`, `r = √(m / (ρ π c))`,
/// to round-off, within the chord's 0.5% of the ring's `√(M / (2π R ρ π))`, whatever radius the particles carried (here 12 mm, as rim accretion left a crowded rim),
/// and the same mass on half the particles (each twice as heavy, twice as far apart) gives the
/// same tube. A fixed particle keeps its radius; a massless one its own.
#[test]
fn a_rims_radius_is_that_of_the_tube_of_its_mass_and_length() {
    use codim::forces::filament::update_tube_radii;
    let (big_r, total) = (0.005, 2.0e-6);
    let exact = (total / (2.0 * std::f64::consts::PI * big_r * RHO * std::f64::consts::PI)).sqrt();
    for n in [40usize, 20] {
        let mut p = Particles::default();
        for k in 0..n {
            let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
            p.push(ParticleInit {
                m: total / n as f64,
                r: 0.012,
                ..ParticleInit::at(
                    Vector3::new(big_r * a.cos(), big_r * a.sin(), 0.0),
                    Codim::Filament,
                )
            });
            p.normal[k] = Vector3::new(-a.sin(), a.cos(), 0.0);
        }
        p.fixed[0] = true;
        p.m[1] = 0.0;
        let h = 2.0 * big_r * (std::f64::consts::PI / n as f64).sin() * 1.5;
        let changed = update_tube_radii(&mut p, h, RHO);
        assert_eq!(changed, n - 2);
        assert_eq!((p.r[0], p.r[1]), (0.012, 0.012));
        let chord = 2.0 * big_r * (std::f64::consts::PI / n as f64).sin();
        let tube = (total / n as f64 / (RHO * std::f64::consts::PI * chord)).sqrt();
        for i in 2..n {
            assert!(
                (p.r[i] - tube).abs() < 1e-9 * tube,
                "{n}: r = {:e}, {tube:e}",
                p.r[i]
            );
            assert!((p.r[i] - exact).abs() < 5e-3 * exact, "{n}: ring {exact:e}");
        }
    }
}
