//! Degenerate neighbourhoods: each gives a documented fallback or a typed error, never a NaN.

use codim::mls::{
    Cloud, CodimOperator, FitStatus, LocalOperatorExt, MlsError, OperatorConfig, Quadratic, Quartic,
};
use codim::neighbors::SearchKind;
use codim::particles::{Codim, Particles};
use nalgebra::Vector3;

fn all_finite(set: &codim::mls::StencilSet) -> bool {
    set.stencils.iter().all(|s| {
        s.lap.iter().all(|v| v.is_finite())
            && s.grad.iter().all(|g| g.iter().all(|v| v.is_finite()))
            && s.direction.iter().all(|v| v.is_finite())
    })
}

fn build<B: codim::mls::PolyBasis>(x: &[Vector3<f64>], h: f64) -> codim::mls::StencilSet {
    let p = Particles::from_positions(x, Codim::Sheet);
    let cloud = Cloud::new(&p, h, SearchKind::CellGrid).unwrap();
    CodimOperator::<1, B>::new(OperatorConfig::default())
        .build(&cloud)
        .unwrap()
}

#[test]
fn fewer_neighbours_than_basis_terms_lowers_the_degree() {
    // 8 points on a curved patch: enough for quadratic (6), not quartic (15) or cubic (10).
    let x: Vec<Vector3<f64>> = (0..8)
        .map(|k| {
            let t = k as f64 * 0.785;
            let r = if k == 0 {
                0.0
            } else {
                0.05 + 0.01 * (k % 3) as f64
            };
            Vector3::new(r * t.cos(), r * t.sin(), 0.3 * r * r)
        })
        .collect();
    let set = build::<Quartic>(&x, 0.1);
    assert!(all_finite(&set));
    assert_eq!(set.stencils[0].status, FitStatus::Reduced { degree: 2 });
}

#[test]
fn collinear_neighbourhood_of_a_sheet_is_fitted_as_a_curve() {
    let x: Vec<Vector3<f64>> = (0..20)
        .map(|k| Vector3::new(k as f64 * 0.01, 0.0, 0.0))
        .collect();
    let set = build::<Quadratic>(&x, 0.1);
    assert!(all_finite(&set));
    for s in &set.stencils {
        assert!(
            matches!(s.status, FitStatus::Curve { .. }),
            "{:?}",
            s.status
        );
    }
    // On a straight line the Laplacian of a linear field is 0 and of t² is 2.
    let f: Vec<f64> = x.iter().map(|p| p.x * p.x).collect();
    let lap = set.laplacian(&f);
    assert!((lap[10] - 2.0).abs() < 1e-8, "{}", lap[10]);
}

#[test]
fn coincident_particles_give_no_nan() {
    // Every particle at the same point: nothing to fit.
    let x = vec![Vector3::new(0.1, 0.2, 0.3); 12];
    let set = build::<Quadratic>(&x, 0.1);
    assert!(all_finite(&set));
    assert!(set.stencils.iter().all(|s| s.status == FitStatus::Isolated));
    let lap = set.laplacian(&[1.0; 12]);
    assert!(lap.iter().all(|&v| v == 0.0));
}

#[test]
fn coincident_pairs_inside_a_good_sampling_are_harmless() {
    let mut x = codim::sampling::fibonacci_sphere(2000, 1.0, Vector3::zeros());
    let dup: Vec<_> = x.iter().step_by(10).copied().collect();
    x.extend(dup);
    let set = build::<Quadratic>(&x, 0.2);
    assert!(all_finite(&set));
    let k = set.mean_curvature_vectors(&x);
    for (i, v) in k.iter().enumerate() {
        assert!((v + 2.0 * x[i]).norm() < 0.1, "κn at {i} = {v:?}");
    }
}

#[test]
fn isolated_particle_has_zero_rows_and_identity_value() {
    let x = vec![Vector3::zeros(), Vector3::new(5.0, 0.0, 0.0)];
    let set = build::<Quadratic>(&x, 0.1);
    assert!(all_finite(&set));
    for s in &set.stencils {
        assert_eq!(s.status, FitStatus::Isolated);
        assert_eq!(s.value, vec![1.0]);
    }
}

#[test]
fn invalid_input_gives_typed_errors() {
    let p = Particles::from_positions(&[Vector3::new(f64::NAN, 0.0, 0.0)], Codim::Sheet);
    assert!(matches!(
        Cloud::new(&p, 0.1, SearchKind::CellGrid),
        Err(MlsError::NonFinitePosition { index: 0 })
    ));
    let p = Particles::from_positions(&[Vector3::zeros()], Codim::Sheet);
    assert!(matches!(
        Cloud::new(&p, 0.0, SearchKind::CellGrid),
        Err(MlsError::InvalidSupport { .. })
    ));
    assert!(matches!(
        Cloud::new(&p, f64::NAN, SearchKind::CellGrid),
        Err(MlsError::InvalidSupport { .. })
    ));
    let cloud = Cloud::new(&p, 0.1, SearchKind::CellGrid).unwrap();
    let op = CodimOperator::<2>::new(OperatorConfig::default());
    assert!(matches!(op.build(&cloud), Err(MlsError::EmptyCloud)));
}
