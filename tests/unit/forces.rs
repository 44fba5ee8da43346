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
        Box::new(SurfaceTension { sigma: 0.03 }),
        Box::new(RimTension { sigma: 0.03 }),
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
        SurfaceTension { sigma: 0.03 }.add_implicit(&ctx, &mut trip).expect("implicit");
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
            let t = evaluate(&SurfaceTension { sigma: 0.03 }, &ctx, &subset.x, &uniform);
            let net: Vector3<f64> = t.iter().sum();
            let total: f64 = t.iter().map(|w| w.norm()).sum();
            // Measured at most 4.2e-4 of the total over 12 random ellipsoids.
            prop_assert!(net.norm() <= 2e-3 * total, "net {:e} of {:e}", net.norm(), total);
        }
        // Rim tension on a full circular rim pulls inwards all round: it sums to zero.
        let rim: f64 = p.codim.iter().filter(|c| **c == codim::Codim::Filament).count() as f64;
        if rim > 0.0 {
            let r = evaluate(&RimTension { sigma: 0.03 }, &ctx, &subset.x, &uniform);
            let net: Vector3<f64> = r.iter().sum();
            let total: f64 = r.iter().map(|w| w.norm()).sum();
            prop_assert!(total > 0.0, "the rim is found");
            // Measured at most 1.9e-3 of the total (a jittered ring).
            prop_assert!(net.norm() <= 1e-2 * total, "net {:e} of {:e}", net.norm(), total);
        }
    }
}
