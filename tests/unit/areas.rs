//! Control areas (App. D): exact on regular lattices, the sphere's area, a filament's tube.

use codim::forces::area::{control_areas, voronoi_cell_area};
use codim::particles::{Codim, ParticleInit, Particles};
use codim::sampling::fibonacci_sphere;
use nalgebra::{Vector2, Vector3};
use proptest::prelude::*;

fn sheet(points: &[Vector3<f64>], r: f64, thickness: f64) -> Particles {
    let mut p = Particles::new();
    for &x in points {
        let i = p.push(ParticleInit {
            r,
            ..ParticleInit::at(x, Codim::Sheet)
        });
        p.thickness[i] = thickness;
    }
    p
}

#[test]
fn square_and_hexagonal_lattices_give_their_exact_cell_areas() {
    let s = 0.01;
    // A tilted plane, so the tangent frame is not the world's.
    let (e1, e2) = (
        Vector3::new(1.0, 0.0, 0.3).normalize(),
        Vector3::new(0.0, 1.0, -0.2).normalize(),
    );
    let e2 = (e2 - e1 * e1.dot(&e2)).normalize();
    let mut sq = Vec::new();
    let mut hex = Vec::new();
    for j in -10i32..=10 {
        for i in -10i32..=10 {
            sq.push((e1 * i as f64 + e2 * j as f64) * s);
            let x = i as f64 + if j % 2 == 0 { 0.0 } else { 0.5 };
            hex.push((e1 * x + e2 * (j as f64 * 3f64.sqrt() / 2.0)) * s);
        }
    }
    let centre = 10 * 21 + 10;
    for (pts, want) in [(sq, s * s), (hex, 3f64.sqrt() / 2.0 * s * s)] {
        let p = sheet(&pts, 0.5 * s, 0.0);
        let a = control_areas(&p, 2.5 * s, &vec![false; p.len()]);
        assert!(
            (a[centre].surface - want).abs() < 1e-12 * want.max(1.0),
            "{} vs {want}",
            a[centre].surface
        );
        // A free film counts both sides.
        let f = sheet(&pts, 0.5 * s, 1e-4);
        let af = control_areas(&f, 2.5 * s, &vec![false; f.len()]);
        assert!((af[centre].surface - 2.0 * a[centre].surface).abs() < 1e-15);
    }
}

#[test]
fn the_areas_of_a_sampled_sphere_add_up_to_its_surface() {
    let r = 0.05;
    let x = fibonacci_sphere(8000, r, Vector3::zeros());
    let spacing = (4.0 * std::f64::consts::PI * r * r / 8000.0).sqrt();
    let p = sheet(&x, 0.5 * spacing, 0.0);
    let a = control_areas(&p, 3.0 * spacing, &vec![false; p.len()]);
    let total: f64 = a.iter().map(|a| a.surface).sum();
    let exact = 4.0 * std::f64::consts::PI * r * r;
    println!("sphere: Σ S = {total:.6e}, 4πR² = {exact:.6e}");
    assert!((total / exact - 1.0).abs() < 0.02, "{total} vs {exact}");
    assert!(a.iter().all(|a| a.surface.is_finite() && a.surface > 0.0));
}

#[test]
fn a_filament_ring_is_a_tube_and_rims_split_it() {
    let (big_r, n, rp) = (0.05, 400, 0.001);
    let mut p = Particles::new();
    for k in 0..n {
        let t = std::f64::consts::TAU * k as f64 / n as f64;
        p.push(ParticleInit {
            r: rp,
            ..ParticleInit::at(Vector3::new(t.cos(), t.sin(), 0.0) * big_r, Codim::Filament)
        });
    }
    let chord = 2.0 * big_r * (std::f64::consts::PI / n as f64).sin();
    let a = control_areas(&p, 3.0 * chord, &vec![false; n]);
    for ai in &a {
        assert!((ai.length - chord).abs() < 1e-12);
    }
    let total: f64 = a.iter().map(|a| a.surface).sum();
    let exact = 2.0 * std::f64::consts::PI * rp * std::f64::consts::TAU * big_r;
    assert!((total / exact - 1.0).abs() < 1e-4, "{total} vs {exact}");
    // Rim particles: S_r + S_f is the whole tube, S_r = 2 r l.
    let ar = control_areas(&p, 3.0 * chord, &vec![true; n]);
    for (r, t) in ar.iter().zip(&a) {
        assert!((r.rim + r.surface - t.surface).abs() < 1e-15);
        assert!((r.rim - 2.0 * rp * chord).abs() < 1e-15);
    }
}

#[test]
fn lonely_and_coincident_particles_get_finite_positive_areas() {
    let r = 0.002;
    let mut x = vec![Vector3::new(0.5, 0.5, 0.5)];
    // Two coincident particles in a small patch.
    for i in 0..5 {
        for j in 0..5 {
            x.push(Vector3::new(i as f64, j as f64, 0.0) * 0.004);
        }
    }
    x.push(x[7]);
    let p = sheet(&x, r, 0.0);
    let a = control_areas(&p, 0.01, &vec![false; p.len()]);
    assert!((a[0].surface - std::f64::consts::PI * r * r).abs() < 1e-18);
    assert!(a.iter().all(|a| a.surface.is_finite() && a.surface > 0.0));
}

proptest! {
    #[test]
    fn voronoi_cells_match_a_nearest_point_count(
        // Out to 2.5 h: bisectors that miss the cell, skipped, among those that cut it.
        pts in prop::collection::vec((-2.5f64..2.5, -2.5f64..2.5), 1..24)
    ) {
        let q: Vec<Vector2<f64>> = pts.iter().map(|&(a, b)| Vector2::new(a, b))
            .filter(|v| v.norm() > 0.05).collect();
        let h = 1.0;
        let got = voronoi_cell_area(&q, h);
        // Independent estimate: the fraction of a fine grid over [−h, h]² closer to the origin
        // than to every point.
        let m = 300;
        let mut inside = 0usize;
        for i in 0..m {
            for j in 0..m {
                let y = Vector2::new(-h + (i as f64 + 0.5) * 2.0 * h / m as f64,
                                     -h + (j as f64 + 0.5) * 2.0 * h / m as f64);
                if q.iter().all(|p| y.norm_squared() <= (y - p).norm_squared()) {
                    inside += 1;
                }
            }
        }
        let est = inside as f64 * (2.0 * h / m as f64).powi(2);
        prop_assert!((got - est).abs() < 0.03, "clipped {} vs counted {}", got, est);
    }
}

#[test]
fn an_open_edge_keeps_a_cell_the_size_of_its_neighbours() {
    // A half-plane of a square lattice (spacing s) with h = 4 s, as a skin ending on a wall
    // sees it: cut only by a square of side 2h, the edge particle's Voronoi cell would reach
    // out to h on the open side, (0.5 + 4) s² = 4.5 s². Bounded at the mean distance of its
    // four nearest neighbours ((3 + √2)/4 s), it is (0.5 + 1.10) s² = 1.60 s².
    let s = 0.01;
    let mut pts = Vec::new();
    for j in -10i32..=10 {
        for i in 0i32..=10 {
            pts.push(Vector3::new(i as f64, j as f64, 0.0) * s);
        }
    }
    let p = sheet(&pts, 0.5 * s, 0.0);
    let a = control_areas(&p, 4.0 * s, &vec![false; p.len()]);
    let at = |i: i32, j: i32| a[((j + 10) * 11 + i) as usize].surface;
    let d = (3.0 + 2f64.sqrt()) / 4.0;
    let edge = at(0, 0);
    assert!(
        (edge - (0.5 + d) * s * s).abs() < 1e-12,
        "edge cell {edge:.4e}, expected {:.4e}",
        (0.5 + d) * s * s
    );
    // One row in, the cell is the lattice's again.
    assert!((at(1, 0) - s * s).abs() < 1e-12, "{}", at(1, 0));
    assert!((at(5, 3) - s * s).abs() < 1e-12, "{}", at(5, 3));
}

/// A rim two particles thick (two rows of spacing `s` along x, offset by `s/2` along the rows
/// and 0.3 s across, tangents along x) shares its length: every particle's `l_p` is `s/2`, so
/// the lengths add up to the rim's once, not once per row (the distance to the two closest
/// neighbours gives each row the whole length, 0.6 s across being closer than s along).
#[test]
fn a_rim_two_particles_thick_counts_its_length_once() {
    let s = 1e-3;
    let mut p = Particles::new();
    for row in 0..2 {
        for k in 0..40 {
            let x = Vector3::new((k as f64 + 0.5 * row as f64) * s, 0.6 * s * row as f64, 0.0);
            let i = p.push(ParticleInit {
                r: 1e-4,
                ..ParticleInit::at(x, Codim::Filament)
            });
            p.normal[i] = Vector3::x();
        }
    }
    let a = control_areas(&p, 2.0 * s, &vec![true; p.len()]);
    // Away from the two ends.
    for (i, ai) in a.iter().enumerate() {
        let k = i % 40;
        if (2..38).contains(&k) {
            assert!(
                (ai.length - 0.5 * s).abs() < 1e-9 * s,
                "particle {i}: l = {}",
                ai.length
            );
        }
    }
    let total: f64 = a.iter().map(|ai| ai.length).sum();
    println!(
        "summed length {:.3} s for a rim of {:.1} s",
        total / s,
        39.5
    );
    assert!((total / s - 40.0).abs() < 1.0);
}
