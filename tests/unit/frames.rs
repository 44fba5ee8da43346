//! PCA frames and the orientation rule (paper App. A).

use codim::mls::frame::pca_frame;
use codim::mls::{Cloud, CodimOperator, LocalOperatorExt, OperatorConfig};
use codim::neighbors::SearchKind;
use codim::particles::{Codim, ParticleInit, Particles};
use codim::sampling::fibonacci_sphere;
use nalgebra::Vector3;

#[test]
fn pca_of_a_plane_gives_its_normal_and_right_handed_axes() {
    let n = Vector3::new(1.0, 2.0, 2.0).normalize();
    let t1 = n.cross(&Vector3::x()).normalize();
    let t2 = n.cross(&t1);
    let mut x = Vec::new();
    for i in -5..=5 {
        for j in -3..=3 {
            x.push(t1 * (i as f64 * 0.01) + t2 * (j as f64 * 0.01));
        }
    }
    let nb: Vec<usize> = (0..x.len()).collect();
    let f = pca_frame(&Vector3::zeros(), &x, &nb, 0.1);
    assert!(f.axis(2).cross(&n).norm() < 1e-12, "b3 is the plane normal");
    assert!(
        f.axis(0).cross(&t1).norm() < 1e-9,
        "b1 along the longer extent"
    );
    assert!(
        (f.axis(0).cross(&f.axis(1)) - f.axis(2)).norm() < 1e-12,
        "right-handed"
    );
    assert!(f.eigenvalues[0] >= f.eigenvalues[1] && f.eigenvalues[1] >= f.eigenvalues[2]);
}

#[test]
fn closed_film_normals_point_outward() {
    let x = fibonacci_sphere(4000, 1.0, Vector3::new(0.5, 0.0, -1.0));
    let p = Particles::from_positions(&x, Codim::Sheet);
    let cloud = Cloud::new(&p, 0.15, SearchKind::CellGrid).unwrap();
    let op = CodimOperator::<1>::new(OperatorConfig::default());
    let set = op.build(&cloud).unwrap();
    for (i, n) in set.directions().iter().enumerate() {
        let out = (x[i] - Vector3::new(0.5, 0.0, -1.0)).normalize();
        assert!(
            n.dot(&out) > 0.99,
            "particle {i}: normal {n:?} not outward {out:?}"
        );
    }
}

#[test]
fn open_film_normals_agree_between_neighbours() {
    // A wavy open sheet: z = 0.1 sin(3x) cos(2y); PCA signs are arbitrary, orientation fixes them.
    let mut x = Vec::new();
    for i in 0..60 {
        for j in 0..60 {
            let (a, b) = (i as f64 / 30.0 - 1.0, j as f64 / 30.0 - 1.0);
            x.push(Vector3::new(a, b, 0.1 * (3.0 * a).sin() * (2.0 * b).cos()));
        }
    }
    let p = Particles::from_positions(&x, Codim::Sheet);
    let cloud = Cloud::new(&p, 0.12, SearchKind::RStar).unwrap();
    let set = CodimOperator::<1>::new(OperatorConfig::default())
        .build(&cloud)
        .unwrap();
    let n = set.directions();
    let sign = n[0].z.signum();
    for (i, v) in n.iter().enumerate() {
        assert!(
            v.z * sign > 0.8,
            "particle {i}: normal {v:?} disagrees with the sheet's side"
        );
    }
}

#[test]
fn skin_normals_point_out_of_the_volume() {
    // A ball of volume particles inside a skin shell.
    let c = Vector3::new(0.0, 0.0, 0.0);
    let mut p = Particles::new();
    for x in fibonacci_sphere(3000, 1.0, c) {
        p.push(ParticleInit::at(x, Codim::Sheet));
    }
    for x in fibonacci_sphere(2000, 0.9, c) {
        p.push(ParticleInit::at(x, Codim::Volume));
    }
    let cloud = Cloud::new(&p, 0.2, SearchKind::CellGrid).unwrap();
    let set = CodimOperator::<1>::new(OperatorConfig::default())
        .build(&cloud)
        .unwrap();
    for (k, &i) in set.rows.iter().enumerate() {
        let d = set.stencils[k].direction;
        assert!(d.dot(&p.x[i].normalize()) > 0.99);
    }
}
