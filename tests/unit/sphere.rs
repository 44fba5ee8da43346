//! Convergence on the sphere and the paper's sphere-diffusion validation (paper §10.1).

use codim::integrate::{IntegrateError, Integrator};
use codim::mls::{build_dyn, BasisKind, Cloud, MetricTerms, OperatorConfig, WeightKind};
use codim::neighbors::SearchKind;
use codim::particles::{Codim, Particles};
use codim::sampling::{fibonacci_sphere, sphere_h_for_neighbours};
use codim::validate::sphere_diffusion::{self, Error, Params};
use nalgebra::Vector3;

/// Max over particles of |∇²x + (2/R) n_out| / (2/R).
fn curvature_error(n: usize, r: f64, basis: BasisKind) -> f64 {
    let x = fibonacci_sphere(n, r, Vector3::zeros());
    let p = Particles::from_positions(&x, Codim::Sheet);
    let h = sphere_h_for_neighbours(n, r, 40.0);
    let cloud = Cloud::new(&p, h, SearchKind::CellGrid).unwrap();
    let set = build_dyn(
        &cloud,
        1,
        basis,
        WeightKind::Paper,
        OperatorConfig::default(),
    )
    .unwrap();
    let k = set.mean_curvature_vectors(&x);
    k.iter()
        .zip(&x)
        .map(|(k, x)| (k + 2.0 / r * x.normalize()).norm() / (2.0 / r))
        .fold(0.0, f64::max)
}

#[test]
fn laplacian_of_coordinates_converges_to_minus_two_over_r_normal() {
    for basis in [BasisKind::Quadratic, BasisKind::Quartic] {
        let e: Vec<f64> = [2_000, 8_000, 32_000]
            .iter()
            .map(|&n| curvature_error(n, 0.7, basis))
            .collect();
        println!("{basis:?}: relative max error of ∇²x vs −2/R n: {e:?}");
        assert!(
            e[1] < e[0] && e[2] < e[1],
            "{basis:?} does not converge: {e:?}"
        );
        // Fixed neighbour count: h ∝ N^{-1/2}, so a second-order error falls 4× per step.
        assert!(
            e[2] < e[0] / 8.0,
            "{basis:?} converges slower than O(h^1.5): {e:?}"
        );
        assert!(e[2] < 5e-3, "{basis:?}: {e:?}");
    }
}

#[test]
fn paper_setting_quadratic_is_reported_honestly() {
    let r = sphere_diffusion::run(&Params::default()).unwrap();
    println!("{}", serde_json::to_string(&r).unwrap());
    // The paper reports ~1e-4; a plain quadratic MLS measures ~7e-4 spatially, and forward
    // Euler at dt = 1e-3 alone errs by ~3.7e-4.
    assert!(
        r.spatial.max > 1e-4 && r.spatial.max < 1.5e-3,
        "{:?}",
        r.spatial
    );
    let fe = (1.0f64 - 2e-3).powi(500) - (-1.0f64).exp();
    assert!((r.temporal.max - fe.abs()).abs() < 1e-12);
    assert!((r.temporal.max - 3.68e-4).abs() < 1e-5);
}

/// The sphere diffusion over 0.1 s (100 RK4 steps; `codim validate sphere-diffusion` runs the
/// paper's 0.5 s).
#[test]
fn best_basis_meets_1e_4_spatially_and_rk4_in_total() {
    let p = Params {
        basis: BasisKind::Quartic,
        metric: MetricTerms::Full,
        integrator: Integrator::Rk4,
        t_end: 0.1,
        ..Params::default()
    };
    let r = sphere_diffusion::run(&p).unwrap();
    assert!(r.spatial.max <= 1e-4, "{:?}", r.spatial);
    assert!(r.total.max <= 1e-4, "{:?}", r.total);
}

/// Crank–Nicolson at five times the step over 0.1 s (20 steps) on 15k particles: measured
/// total error 1.03e-6 (1.01e-6 on 30k), well inside 1e-4; forward Euler with this operator
/// is unstable already at a fifth of the step (the test below).
#[test]
fn crank_nicolson_with_quartic_wendland_meets_1e_4_at_five_times_the_step() {
    let p = Params {
        particles: 15_000,
        basis: BasisKind::Quartic,
        weight: WeightKind::Wendland,
        metric: MetricTerms::Full,
        integrator: Integrator::CrankNicolson,
        dt: 5e-3,
        t_end: 0.1,
        ..Params::default()
    };
    let r = sphere_diffusion::run(&p).unwrap();
    assert!(r.total.max <= 1e-4, "{:?}", r.total);
    assert!(r.solver_iterations > 0);
}

#[test]
fn quartic_with_forward_euler_is_detected_as_unstable() {
    let p = Params {
        basis: BasisKind::Quartic,
        metric: MetricTerms::Full,
        ..Params::default()
    };
    match sphere_diffusion::run(&p) {
        Err(Error::Integrate(IntegrateError::Unstable { growth, .. })) => assert!(growth > 1.0),
        other => panic!("expected an instability error, got {other:?}"),
    }
    // Without the a-priori check the blow-up is caught while stepping, never printed.
    let p = Params {
        skip_stability_check: true,
        ..p
    };
    assert!(matches!(
        sphere_diffusion::run(&p),
        Err(Error::Integrate(IntegrateError::BlewUp { .. }))
    ));
}

#[test]
fn bad_parameters_are_rejected() {
    for p in [
        Params {
            h: -1.0,
            ..Params::default()
        },
        Params {
            dt: 0.0,
            ..Params::default()
        },
        Params {
            particles: 3,
            ..Params::default()
        },
    ] {
        assert!(matches!(
            sphere_diffusion::run(&p),
            Err(Error::Param(_)) | Err(Error::Mls(_))
        ));
    }
}

#[test]
fn surface_divergence_of_position_is_two_and_of_a_rotation_is_zero() {
    // On the unit sphere: ∇_s · x = tr(P) = 2 (P the tangent projector), ∇_s · (ω × x) = 0,
    // and the surface gradient of z is e_z − (e_z · n) n.
    let x = fibonacci_sphere(20_000, 1.0, Vector3::zeros());
    let p = Particles::from_positions(&x, Codim::Sheet);
    let cloud = Cloud::new(&p, 0.08, SearchKind::CellGrid).unwrap();
    let set = build_dyn(
        &cloud,
        1,
        BasisKind::Quadratic,
        WeightKind::Wendland,
        OperatorConfig::default(),
    )
    .unwrap();
    let omega = Vector3::new(0.3, -1.0, 0.5);
    let rot: Vec<Vector3<f64>> = x.iter().map(|v| omega.cross(v)).collect();
    let z: Vec<f64> = x.iter().map(|v| v.z).collect();
    let (dx, dr, gz) = (set.divergence(&x), set.divergence(&rot), set.gradient(&z));
    for i in 0..x.len() {
        assert!((dx[i] - 2.0).abs() < 1e-2, "div x = {}", dx[i]);
        assert!(dr[i].abs() < 1e-2, "div (ω × x) = {}", dr[i]);
        let n = x[i].normalize();
        let exact = Vector3::z() - n * n.z;
        assert!(
            (gz[i] - exact).norm() < 1e-2,
            "grad z at {i}: {:?} vs {exact:?}",
            gz[i]
        );
    }
}

/// The paper's sphere deformation (§10.1, Fig. 15) at 2,500 particles: through LeVeque's field
/// and back, reseeding keeps the stretched sphere covered (largest hole below 0.45h at T/2,
/// where the same particles without reseeding leave holes over h), grows the count with
/// the surface (at least half the count a constant density would need), keeps the mass
/// exactly, and the returned sphere's particles within 0.02h rms of it.
#[test]
fn reseeding_keeps_a_deformed_sphere_covered() {
    use codim::validate::sphere_deformation::{run, Params};
    let base = Params {
        particles: 2500,
        ..Params::default()
    };
    let on = run(&base, &mut |_, _| {}).expect("reseeded run");
    let off = run(
        &Params {
            reseeding: false,
            ..base
        },
        &mut |_, _| {},
    )
    .expect("plain run");
    println!(
        "counts {} → {} → {} (constant density {:.0}); hole at T/2 {:.3}h (without reseeding {:.3}h); end rms {:.4}h, max {:.3}h",
        on.start,
        on.stretched,
        on.end,
        on.start as f64 * on.stretch,
        on.stretched_hole,
        off.stretched_hole,
        on.shape_rms,
        on.shape_error
    );
    assert!(
        on.stretch > 1.5,
        "the field barely stretches: ×{}",
        on.stretch
    );
    assert!(off.stretched_hole > 1.0 && on.stretched_hole < 0.45);
    assert!(on.stretched as f64 > 0.5 * on.start as f64 * on.stretch);
    assert!(on.end < on.stretched, "compression removed nothing");
    assert!((on.mass.1 - on.mass.0).abs() <= 1e-12 * on.mass.0);
    assert!(on.shape_rms < 0.02 && on.largest_hole < 0.45);
}
