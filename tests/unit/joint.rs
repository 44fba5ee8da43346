//! The joint codim-1/2 operator (paper §3.2.4) and its blocks.

use codim::mls::{laplacian_block, Cloud, JointOperator, LocalOperatorExt, OperatorConfig};
use codim::neighbors::SearchKind;
use codim::particles::{Codim, ParticleInit, Particles};
use nalgebra::Vector3;

/// A flat disc film (codim 1) of radius 1 with a rim (codim 2) on its edge.
fn disc_with_rim() -> Particles {
    let mut p = Particles::new();
    let dx = 0.04;
    let n = (1.0 / dx) as i64;
    for i in -n..=n {
        for j in -n..=n {
            let (a, b) = (i as f64 * dx, j as f64 * dx);
            if a * a + b * b < 0.97 * 0.97 {
                p.push(ParticleInit::at(Vector3::new(a, b, 0.0), Codim::Sheet));
            }
        }
    }
    let m = (2.0 * std::f64::consts::PI / dx) as usize;
    for k in 0..m {
        let t = 2.0 * std::f64::consts::PI * k as f64 / m as f64;
        p.push(ParticleInit::at(
            Vector3::new(t.cos(), t.sin(), 0.0),
            Codim::Filament,
        ));
    }
    p
}

#[test]
fn blocks_follow_the_cross_weights() {
    let p = disc_with_rim();
    let cloud = Cloud::new(&p, 0.15, SearchKind::CellGrid).unwrap();
    for (w12, w21) in [(0.0, 0.0), (0.5, 0.25)] {
        let op: JointOperator = JointOperator::new(OperatorConfig::default(), w12, w21);
        let set = op.build(&cloud).unwrap();
        let l = set.laplacian_matrix();
        let b12 = laplacian_block(&l, &set.rows, &p.codim, Codim::Sheet, Codim::Filament);
        let b21 = laplacian_block(&l, &set.rows, &p.codim, Codim::Filament, Codim::Sheet);
        let b11 = laplacian_block(&l, &set.rows, &p.codim, Codim::Sheet, Codim::Sheet);
        let n = p.count_by_codim();
        assert_eq!(b11.shape(), (n[1], n[1]));
        assert_eq!(b12.shape(), (n[1], n[2]));
        assert_eq!(b21.shape(), (n[2], n[1]));
        let mag = |m: &sprs::CsMat<f64>| m.data().iter().map(|v| v.abs()).sum::<f64>();
        if w12 == 0.0 {
            assert_eq!(mag(&b12), 0.0);
            assert_eq!(mag(&b21), 0.0);
        } else {
            assert!(mag(&b12) > 0.0 && mag(&b21) > 0.0);
        }
        // Constants and linear fields have zero Laplace–Beltrami on the flat disc and the
        // straight-ish rim tangentially: row sums vanish.
        let ones = vec![1.0; p.len()];
        for v in set.laplacian(&ones) {
            assert!(v.abs() < 1e-8, "row sum {v}");
        }
        let lin: Vec<f64> = p.x.iter().map(|x| 2.0 * x.x - 3.0 * x.y).collect();
        let lap = set.laplacian(&lin);
        for (k, &i) in set.rows.iter().enumerate() {
            if p.codim[i] == Codim::Sheet {
                assert!(
                    lap[k].abs() < 1e-6,
                    "linear field on the flat film: {}",
                    lap[k]
                );
            }
        }
    }
}

#[test]
fn rim_curvature_points_to_the_centre() {
    let p = disc_with_rim();
    let cloud = Cloud::new(&p, 0.15, SearchKind::CellGrid).unwrap();
    let op: JointOperator = JointOperator::new(OperatorConfig::default(), 0.0, 0.0);
    let set = op.build(&cloud).unwrap();
    let k = set.mean_curvature_vectors(&p.x);
    for (r, &i) in set.rows.iter().enumerate() {
        if p.codim[i] == Codim::Filament {
            // Circle of radius 1: ∇²x = −x / R².
            assert!((k[r] + p.x[i]).norm() < 0.02, "{:?}", k[r]);
        }
    }
}
