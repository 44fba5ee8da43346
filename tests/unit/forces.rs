//! Every codim-1/2 force's implicit part is its linearisation (paper eqs. 15–17:
//! `L̄ = Δt² ∂f/∂x + Δt ∂f/∂u` at fixed geometry), checked by central differences of the force
//! itself on random clouds; and internal forces carry no net momentum where they must.

use codim::forces::{
    BudTension, ContactLine, Force, ForceContext, MlsViscosity, RimTension, Subset, SurfaceTension,
};
use codim::mls::BasisKind;
use codim::proptest::{surface_cloud, Rng, SurfaceCloud, CLOUD_SPACING};
use codim::solver::{CsrMatrix, LinearOperator};
use nalgebra::Vector3;
use proptest::prelude::*;

const DT: f64 = 2e-3;

/// A wall at `x = 9` spacings (normal −x): the open disc's edge lies within `h` of it, so a
/// skin (thickness 0) has a contact line there.
fn wall(x: &Vector3<f64>) -> f64 {
    9.0 * CLOUD_SPACING - x.x
}

fn built_in() -> Vec<Box<dyn Force>> {
    vec![
        Box::new(SurfaceTension::new(0.03)),
        Box::new(SurfaceTension {
            sigma: 0.03,
            modulation: Some(codim::forces::Modulation::new(
                5,
                0.4,
                Vector3::new(0.0, 0.0, 0.0),
                Vector3::new(0.2, 1.0, 0.1),
            )),
        }),
        Box::new(RimTension {
            sigma: 0.03,
            modulation: None,
        }),
        Box::new(ContactLine::new(0.03)),
        Box::new(BudTension { sigma: 0.03 }),
        Box::new(MlsViscosity {
            mu: 1e-3,
            density: 1000.0,
        }),
    ]
}

fn evaluate(
    f: &dyn Force,
    ctx: &ForceContext<'_>,
    x: &[Vector3<f64>],
    u: &[Vector3<f64>],
) -> Vec<Vector3<f64>> {
    let mut out = vec![Vector3::zeros(); x.len()];
    f.add_force(ctx, x, u, &mut out).expect("force");
    out
}

fn norm(v: &[Vector3<f64>]) -> f64 {
    v.iter().map(|w| w.norm_squared()).sum::<f64>().sqrt()
}

/// The open disc is a volume's skin (thickness 0) in half the cases, so the contact line acts.
fn prepare(cloud: &SurfaceCloud) -> codim::Particles {
    let mut p = cloud.particles.clone();
    if !cloud.closed {
        p.thickness.iter_mut().for_each(|t| *t = 0.0);
    }
    p
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn every_forces_implicit_part_is_its_linearisation(cloud in surface_cloud(), seed in any::<u64>()) {
        let p = prepare(&cloud);
        let subset = Subset::of(&p);
        let n = subset.len();
        let ctx = ForceContext::new(&p, &subset, cloud.h, BasisKind::Quadratic, DT)
            .expect("context")
            .with_solid(Some(&wall));
        let mut rnd = Rng::new(seed);
        let u0: Vec<Vector3<f64>> = (0..n).map(|_| rnd.vector(0.1)).collect();
        let v: Vec<Vector3<f64>> = (0..n).map(|_| rnd.vector(1.0)).collect();
        let eps = 1e-3 * CLOUD_SPACING;
        for force in built_in() {
            let f = force.as_ref();
            let shift = |base: &[Vector3<f64>], s: f64| -> Vec<Vector3<f64>> {
                base.iter().zip(&v).map(|(b, d)| b + s * d).collect()
            };
            let (xp, xm) = (shift(&subset.x, eps), shift(&subset.x, -eps));
            let dfx: Vec<Vector3<f64>> = evaluate(f, &ctx, &xp, &u0)
                .iter()
                .zip(evaluate(f, &ctx, &xm, &u0))
                .map(|(a, b)| (a - b) / (2.0 * eps))
                .collect();
            let (up, um) = (shift(&u0, 1e-4), shift(&u0, -1e-4));
            let dfu: Vec<Vector3<f64>> = evaluate(f, &ctx, &subset.x, &up)
                .iter()
                .zip(evaluate(f, &ctx, &subset.x, &um))
                .map(|(a, b)| (a - b) / 2e-4)
                .collect();
            let predicted: Vec<Vector3<f64>> = dfx
                .iter()
                .zip(&dfu)
                .map(|(a, b)| DT * DT * a + DT * b)
                .collect();
            let mut trip = Vec::new();
            f.add_implicit(&ctx, &mut trip).expect("implicit");
            let lbar = CsrMatrix::from_triplets(n, n, &trip).expect("assembles");
            let mut actual = vec![Vector3::zeros(); n];
            for c in 0..3 {
                let vc: Vec<f64> = v.iter().map(|w| w[c]).collect();
                let mut y = vec![0.0; n];
                lbar.apply(&vc, &mut y);
                for (a, yi) in actual.iter_mut().zip(y) {
                    a[c] = yi;
                }
            }
            let diff: Vec<Vector3<f64>> = predicted.iter().zip(&actual).map(|(a, b)| a - b).collect();
            let scale = norm(&predicted) + norm(&actual);
            prop_assert!(
                norm(&diff) <= 1e-6 * scale + 1e-14,
                "{}: ‖Δt²∂f/∂x v + Δt∂f/∂u v − L̄v‖ = {:e} against {:e}",
                f.name(), norm(&diff), scale
            );
            // Fixed particles get nothing, and every force is finite.
            let f0 = evaluate(f, &ctx, &subset.x, &u0);
            prop_assert!(f0.iter().all(|w| w.iter().all(|c| c.is_finite())));
        }
        // The tension's linearisation is not trivially zero, and the contact line acts on a skin.
        let mut trip = Vec::new();
        SurfaceTension::new(0.03).add_implicit(&ctx, &mut trip).expect("implicit");
        prop_assert!(trip.len() > n);
        // (A rim closes the disc's edge: no contact line then.)
        if !cloud.closed && !p.codim.contains(&codim::Codim::Filament) {
            let cl = ContactLine::new(0.03);
            let f = evaluate(&cl, &ctx, &subset.x, &u0);
            prop_assert!(f.iter().any(|w| w.norm() > 0.0), "no contact line on the skin's edge");
        }
    }

    #[test]
    fn internal_forces_carry_no_net_momentum(cloud in surface_cloud()) {
        let p = cloud.particles.clone();
        let subset = Subset::of(&p);
        let n = subset.len();
        let ctx = ForceContext::new(&p, &subset, cloud.h, BasisKind::Quadratic, DT).expect("context");
        // Viscosity of a uniform motion is exactly zero: the fit reproduces constants.
        let visc = MlsViscosity { mu: 1e-3, density: 1000.0 };
        let uniform = vec![Vector3::new(0.3, -0.2, 0.1); n];
        let f = evaluate(&visc, &ctx, &subset.x, &uniform);
        // The force scale of one particle: μ V |u| / h².
        let vmax = subset.mass.iter().cloned().fold(0.0, f64::max) / visc.density;
        let per = visc.mu * vmax * uniform[0].norm() / (cloud.h * cloud.h);
        prop_assert!(norm(&f) <= 1e-8 * per * (n as f64).sqrt(), "‖f‖ = {:e} against {:e}", norm(&f), per);
        // Surface tension on a closed surface: σ∮κn dA = 0, to the discretisation's error.
        if cloud.closed {
            let t = evaluate(&SurfaceTension::new(0.03), &ctx, &subset.x, &uniform);
            let net: Vector3<f64> = t.iter().sum();
            let total: f64 = t.iter().map(|w| w.norm()).sum();
            // Measured at most 4.2e-4 of the total over 12 random ellipsoids.
            prop_assert!(net.norm() <= 2e-3 * total, "net {:e} of {:e}", net.norm(), total);
        }
        // Rim tension on a full circular rim pulls inwards all round: it sums to zero.
        let rim: f64 = p.codim.iter().filter(|c| **c == codim::Codim::Filament).count() as f64;
        if rim > 0.0 {
            let r = evaluate(&RimTension {
            sigma: 0.03,
            modulation: None,
        }, &ctx, &subset.x, &uniform);
            let net: Vector3<f64> = r.iter().sum();
            let total: f64 = r.iter().map(|w| w.norm()).sum();
            prop_assert!(total > 0.0, "the rim is found");
            // Measured at most 1.9e-3 of the total (a jittered ring).
            prop_assert!(net.norm() <= 1e-2 * total, "net {:e} of {:e}", net.norm(), total);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(8))]

    /// The tension's saw-tooth scales each particle's force, its row of `L̄` and its energy by
    /// the factor at its position, and nothing else.
    #[test]
    fn a_modulated_tension_is_the_uniform_one_times_its_factor_per_particle(cloud in surface_cloud()) {
        use codim::forces::Modulation;
        let p = prepare(&cloud);
        let subset = Subset::of(&p);
        let n = subset.len();
        let ctx = ForceContext::new(&p, &subset, cloud.h, BasisKind::Quadratic, DT).expect("context");
        let m = Modulation::new(6, 0.5, Vector3::new(0.001, 0.0, -0.002), Vector3::y());
        let uniform = SurfaceTension::new(0.03);
        let modulated = SurfaceTension { sigma: 0.03, modulation: Some(m) };
        let zero = vec![Vector3::zeros(); n];
        let (f1, fk) = (
            evaluate(&uniform, &ctx, &subset.x, &zero),
            evaluate(&modulated, &ctx, &subset.x, &zero),
        );
        let k: Vec<f64> = subset.x.iter().map(|x| m.factor(x)).collect();
        prop_assert!(k.iter().any(|&v| (v - 1.0).abs() > 0.1), "the cloud spans the saw-tooth");
        for i in 0..n {
            prop_assert!((fk[i] - k[i] * f1[i]).norm() <= 1e-12 * (f1[i].norm() + 1e-30), "particle {}", i);
        }
        let rows = |f: &SurfaceTension| {
            let mut t = Vec::new();
            f.add_implicit(&ctx, &mut t).expect("implicit");
            CsrMatrix::from_triplets(n, n, &t).expect("assembles")
        };
        let (l1, lk) = (rows(&uniform), rows(&modulated));
        // Row scaling: (L̄_k v)_i = k_i (L̄ v)_i for any v.
        let v: Vec<f64> = (0..n).map(|i| ((i * 7919) % 13) as f64 - 6.0).collect();
        let (mut y1, mut yk) = (vec![0.0; n], vec![0.0; n]);
        l1.apply(&v, &mut y1);
        lk.apply(&v, &mut yk);
        let scale = y1.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        prop_assert!(scale > 0.0);
        for i in 0..n {
            prop_assert!((yk[i] - k[i] * y1[i]).abs() <= 1e-12 * scale, "row {}", i);
        }
        let (e1, ek) = (
            uniform.energy(&ctx).expect("energy").expect("some"),
            modulated.energy(&ctx).expect("energy").expect("some"),
        );
        let g = ctx.tension().expect("geometry");
        let want: f64 = (0..n).map(|i| 0.03 * k[i] * g.areas[i].surface).sum();
        prop_assert!((ek - want).abs() <= 1e-12 * e1, "energy {} against {}", ek, want);
    }
}

/// The wind presses on a film with the stagnation pressure of the air across it: a flat disc
/// film (R = 10 mm at spacing 0.5 mm, h = 1 mm) at rest in a wind of 2 m/s along its normal
/// feels `Σ F = ½ ρ_air w² Σ A_p` along the wind, each particle `½ ρ_air w² A_p`, with the
/// one-sided area `A_p` of an inner particle its lattice cell `s²` within 1% (the edge's
/// patches reach out to `h` and the disc's sum is 9% over `πR²`); tilted by 60° it feels `cos² 60°` of that
/// along its normal; air along the film, a film carried with the wind, a volume's skin and a
/// fixed particle feel nothing.
#[test]
fn the_wind_presses_on_a_film_with_the_stagnation_pressure_across_it() {
    use codim::forces::Wind;
    use codim::particles::{Codim, ParticleInit, Particles};
    let (s, r, h, rho_air, w): (f64, f64, f64, f64, f64) = (0.0005, 0.01, 0.001, 1.2, 2.0);
    let film = |normal: Vector3<f64>, u: Vector3<f64>| {
        let n = normal.normalize();
        let a = if n.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let (t1, t2) = (n.cross(&a).normalize(), n.cross(&n.cross(&a)).normalize());
        let mut p = Particles::default();
        let m = (r / s).ceil() as i64;
        for i in -m..=m {
            for j in -m..=m {
                let (x, y) = (i as f64 * s, j as f64 * s);
                if x.hypot(y) <= r {
                    let k = p.push(ParticleInit {
                        u,
                        m: 1000.0 * 1e-4 * s * s,
                        ..ParticleInit::at(x * t1 + y * t2, Codim::Sheet)
                    });
                    p.thickness[k] = 1e-4;
                    p.normal[k] = n;
                }
            }
        }
        p
    };
    let wind = Wind {
        velocity: Vector3::new(0.0, 0.0, w),
        air_density: rho_air,
    };
    let push = |p: &Particles| {
        let subset = Subset::of(p);
        let ctx = ForceContext::new(p, &subset, h, BasisKind::Quadratic, DT).expect("context");
        let u: Vec<Vector3<f64>> = subset.rows.iter().map(|&i| p.u[i]).collect();
        let f = evaluate(&wind, &ctx, &subset.x, &u);
        let g = ctx.tension().expect("geometry");
        let area: f64 = g.areas.iter().map(|a| 0.5 * a.surface).sum();
        let inner = (0..f.len())
            .filter(|&k| subset.x[k].norm() < r - h)
            .map(|k| (0.5 * g.areas[k].surface / (s * s) - 1.0).abs())
            .fold(0.0, f64::max);
        let each = (0..f.len())
            .map(|k| {
                let want = 0.5 * rho_air * w * w * 0.5 * g.areas[k].surface;
                (f[k].norm() - want).abs() / want
            })
            .fold(0.0, f64::max);
        (f.iter().sum::<Vector3<f64>>(), area, each, inner)
    };
    let q = 0.5 * rho_air * w * w;
    let (total, area, each, inner) = push(&film(Vector3::z(), Vector3::zeros()));
    println!(
        "facing: Σ F = {total:?}, ½ρw²ΣA = {:e}, ΣA / πR² = {:.4}",
        q * area,
        area / (std::f64::consts::PI * r * r)
    );
    assert!((total.z - q * area).abs() < 1e-12 * q * area && total.xy().norm() < 1e-12 * total.z);
    assert!(each < 1e-12, "{each}");
    assert!(inner < 0.01, "inner areas off by {inner}");
    // Tilted by 60°: the velocity across it is w cos 60°, the force along its normal.
    let n = Vector3::new(60f64.to_radians().sin(), 0.0, 60f64.to_radians().cos());
    let (tilted, area_t, _, _) = push(&film(n, Vector3::zeros()));
    let want = q * 0.25 * area_t;
    assert!((tilted.dot(&n) - want).abs() < 1e-9 * want, "{tilted:?}");
    assert!((tilted - tilted.dot(&n) * n).norm() < 1e-9 * want);
    let (along, _, _, _) = push(&film(Vector3::x(), Vector3::zeros()));
    assert!(along.norm() < 1e-12 * q * area, "{along:?}");
    let (carried, _, _, _) = push(&film(Vector3::z(), Vector3::new(0.0, 0.0, w)));
    assert!(carried.norm() < 1e-12 * q * area, "{carried:?}");
    let mut skin = film(Vector3::z(), Vector3::zeros());
    skin.thickness.iter_mut().for_each(|t| *t = 0.0);
    assert_eq!(push(&skin).0, Vector3::zeros());
    let mut held = film(Vector3::z(), Vector3::zeros());
    held.fixed.iter_mut().for_each(|f| *f = true);
    assert_eq!(push(&held).0, Vector3::zeros());
}

/// The fluid polygon's saw-tooth on the rim tension: over a turn about its axis the factor
/// jumps down `corners` times, stays within `[1 − a, 1 + a]`, repeats after `2π/corners`, and
/// does not depend on the distance from the axis or the height along it.
#[test]
fn the_rim_tensions_saw_tooth_has_as_many_teeth_as_corners() {
    use codim::forces::Modulation;
    for (corners, a, axis) in [
        (6, 0.5, Vector3::new(0.0, 1.0, 0.0)),
        (8, 0.3, Vector3::new(1.0, 1.0, 0.0)),
    ] {
        let c = Vector3::new(0.01, 0.02, -0.03);
        let m = Modulation::new(corners, a, c, axis);
        let n = axis.normalize();
        let e1 = n.cross(&Vector3::z()).normalize();
        let e2 = n.cross(&e1);
        let at = |theta: f64, r: f64, along: f64| {
            c + (e1 * theta.cos() + e2 * theta.sin()) * r + n * along
        };
        let samples = 3600;
        let f: Vec<f64> = (0..samples)
            .map(|k| {
                m.factor(&at(
                    std::f64::consts::TAU * k as f64 / samples as f64,
                    0.01,
                    0.0,
                ))
            })
            .collect();
        let drops = (0..samples)
            .filter(|&k| f[(k + 1) % samples] < f[k] - a)
            .count();
        assert_eq!(drops, corners, "teeth");
        assert!(f.iter().all(|&v| v >= 1.0 - a - 1e-12 && v < 1.0 + a));
        for k in [7, 100, 1234] {
            let t = std::f64::consts::TAU * k as f64 / samples as f64 + 1e-4;
            let period = std::f64::consts::TAU / corners as f64;
            let (x, y) = (
                m.factor(&at(t, 0.01, 0.0)),
                m.factor(&at(t + period, 0.03, 0.005)),
            );
            assert!((x - y).abs() < 1e-9, "{x} against {y} one period on");
        }
    }
}

/// A fit that reports a bend tighter than the support resolves does not throw its particle.
/// The neighbourhood (offsets in units of `h` = 1 mm) of the skin particle with the largest
/// `|L x|` in a Savart sheet's thick edge (step 148 of `codim validate water-bell`, whose next
/// step threw 233 particles to 5–24 m/s): a stray particle 0.9 h off a patch of skin, with one
/// companion 0.16 h from it. Its stencil reports `|L x|` above `4/h` and its weights cancel
/// beyond `MAX_WEIGHT_SPREAD` (no diffusion row: no tension); the explicit tension on every
/// particle stays within `σ S (4/h)`. On a sphere of radius `2h`
/// (|L x| = 2/R = 1/h) nothing is held back.
#[test]
fn a_noisy_fit_gives_no_tension_beyond_the_tightest_bend_the_support_resolves() {
    use codim::forces::max_curvature;
    use codim::particles::{Codim, ParticleInit, Particles};
    let (h, sigma) = (0.001, 0.03);
    let s = h / 3.0;
    let skin = |p: &mut Particles, x: Vector3<f64>, n: Vector3<f64>| {
        let k = p.push(ParticleInit {
            m: 1000.0 * s * s * s,
            ..ParticleInit::at(x, Codim::Sheet)
        });
        p.normal[k] = n;
    };
    let mut p = Particles::default();
    for d in [
        [0.0, 0.0, 0.0],
        [0.0157, -0.0361, 0.1610],
        [0.2234, -0.9534, 0.1864],
        [0.2606, -0.9287, 0.0038],
        [0.2810, -0.8944, -0.1862],
        [0.2957, -0.8454, -0.3679],
        [-0.1976, -0.9423, 0.1253],
        [-0.1538, -0.9076, -0.0764],
        [-0.1282, -0.8550, -0.2666],
        [-0.1058, -0.7955, -0.4471],
    ] {
        skin(&mut p, Vector3::from(d) * h, Vector3::y());
    }
    let subset = Subset::of(&p);
    let ctx = ForceContext::new(&p, &subset, h, BasisKind::Quadratic, DT).expect("context");
    let g = ctx.tension().expect("geometry");
    // Its row's weights cancel beyond the spread a diffusion stencil may have, so it gets no
    // tension at all; the curvature bound holds the others.
    assert!(
        !g.operator.diffusive[0],
        "the stray particle's row is no diffusion stencil"
    );
    let worst = g.curvature[0].norm();
    assert!(worst > 2.0 * max_curvature(h), "|L x| = {worst:e} 1/m");
    let zero = vec![Vector3::zeros(); subset.len()];
    let f = evaluate(&SurfaceTension::new(sigma), &ctx, &subset.x, &zero);
    for (i, fi) in f.iter().enumerate() {
        let bound = sigma * g.areas[i].surface * max_curvature(h);
        assert!(
            fi.norm() <= bound * (1.0 + 1e-12),
            "particle {i}: {:e} > {bound:e}",
            fi.norm()
        );
    }
    // A sphere of radius 2h sampled at spacing about h/3: every force is the stencil's own.
    let r = 2.0 * h;
    let mut p = Particles::default();
    let rings = (std::f64::consts::PI * r / s).round() as usize;
    for a in 0..=rings {
        let theta = std::f64::consts::PI * a as f64 / rings as f64;
        let count = ((2.0 * std::f64::consts::PI * r * theta.sin() / s).round() as usize).max(1);
        for b in 0..count {
            let phi = 2.0 * std::f64::consts::PI * b as f64 / count as f64;
            let n = Vector3::new(
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            );
            skin(&mut p, r * n, n);
        }
    }
    let subset = Subset::of(&p);
    let ctx = ForceContext::new(&p, &subset, h, BasisKind::Quadratic, DT).expect("context");
    let g = ctx.tension().expect("geometry");
    let zero = vec![Vector3::zeros(); subset.len()];
    let f = evaluate(&SurfaceTension::new(sigma), &ctx, &subset.x, &zero);
    for (i, fi) in f.iter().enumerate() {
        if !g.operator.diffusive[i] {
            continue;
        }
        let own = sigma * g.areas[i].surface * g.curvature[i];
        assert!(
            (fi - own).norm() <= 1e-12 * own.norm(),
            "particle {i} held back on a sphere"
        );
        assert!(
            g.curvature[i].norm() < max_curvature(h),
            "{:e}",
            g.curvature[i].norm()
        );
    }
}

/// A diffusion stencil's neighbour weights do not cancel at many times its centre weight:
/// the 5- and 7-point Laplacians (spread 1) and a mildly mixed row pass; the near-degenerate
/// row of a modulated Savart sheet (in units of its particle's mass: centre −0.25, neighbours
/// 134.4, −68.0, −64.2, −44.3, 36.6, 5.6, summing to the centre's 0.25 as constants demand)
/// and a row with a positive centre do not. On random surface clouds the spread drops at most
/// 1% of the rows beyond those whose centre weight is not negative.
#[test]
fn a_stencil_whose_weights_cancel_at_many_times_its_centre_is_no_diffusion_stencil() {
    use codim::forces::{is_diffusion_stencil, MAX_WEIGHT_SPREAD};
    let five = [-4.0, 1.0, 1.0, 1.0, 1.0];
    assert!(is_diffusion_stencil(0, &[0, 1, 2, 3, 4], &five));
    let seven = [-6.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
    assert!(is_diffusion_stencil(3, &[3, 0, 1, 2, 4, 5, 6], &seven));
    let mixed = [-2.0, 1.5, 1.5, -0.5, -0.5];
    assert!(is_diffusion_stencil(7, &[7, 1, 2, 3, 4], &mixed));
    let mut w = vec![134.4, -68.0, -64.2, -44.3, 36.6, 5.6];
    let centre = -w.iter().sum::<f64>();
    assert!(centre < 0.0);
    w.push(centre);
    assert!(!is_diffusion_stencil(6, &[0, 1, 2, 3, 4, 5, 6], &w));
    assert!(!is_diffusion_stencil(0, &[0, 1, 2], &[0.5, -0.25, -0.25]));
    // At the bound it passes, beyond it not.
    let a = (MAX_WEIGHT_SPREAD + 1.0) / 2.0;
    let edge = [-1.0, a, 1.0 - a];
    assert!(is_diffusion_stencil(0, &[0, 1, 2], &edge));
    let over = [-1.0, a + 0.01, 0.99 - a];
    assert!(!is_diffusion_stencil(0, &[0, 1, 2], &over));
    // Random clouds keep their rows.
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    for _ in 0..8 {
        let cloud = surface_cloud()
            .new_tree(&mut runner)
            .expect("cloud")
            .current();
        let p = prepare(&cloud);
        let subset = Subset::of(&p);
        let ctx =
            ForceContext::new(&p, &subset, cloud.h, BasisKind::Quadratic, DT).expect("context");
        let g = ctx.tension().expect("geometry");
        let lost = g.operator.non_diffusive(&subset.fixed);
        let st = &g.operator.stencils.stencils;
        let by_centre = (0..st.len())
            .filter(|&i| {
                !subset.fixed[i]
                    && !st[i]
                        .neighbors
                        .iter()
                        .zip(&st[i].lap)
                        .any(|(&j, &w)| j == i && w < 0.0)
            })
            .count();
        assert!(
            lost - by_centre <= subset.len() / 100,
            "the spread drops {} of {} rows beyond the {by_centre} whose centre weight is not negative",
            lost - by_centre,
            subset.len()
        );
    }
}
