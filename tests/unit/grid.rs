//! The MAC-grid backend: transfers (conservation laws, exactness), projection, viscosity,
//! volume correction and the volume-only step.

use codim::grid::{Apic, Flip, GridTransfer, MacGrid, Pic};
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

fn grid() -> MacGrid {
    MacGrid::new([12, 10, 8], 0.1, Vector3::new(-0.6, -0.5, -0.4))
}

/// Particles strictly inside the region where every component's stencil exists.
fn particles() -> impl Strategy<Value = (Vec<Vector3<f64>>, Vec<Vector3<f64>>, Vec<f64>)> {
    prop::collection::vec(
        (
            (-0.45f64..0.45, -0.35f64..0.35, -0.25f64..0.25),
            (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0),
            0.1f64..2.0,
        ),
        1..200,
    )
    .prop_map(|v| {
        let x = v
            .iter()
            .map(|(p, _, _)| Vector3::new(p.0, p.1, p.2))
            .collect();
        let u = v
            .iter()
            .map(|(_, q, _)| Vector3::new(q.0, q.1, q.2))
            .collect();
        let m = v.iter().map(|t| t.2).collect();
        (x, u, m)
    })
}

fn momentum(u: &[Vector3<f64>], m: &[f64]) -> Vector3<f64> {
    u.iter().zip(m).map(|(u, m)| u * *m).sum()
}

proptest! {
    /// `weights` gives exactly `stencil`'s faces and weights, anywhere in (and just outside)
    /// the box, the half cells at the walls included.
    #[test]
    fn weights_are_the_stencils_faces_and_weights(x in -0.65f64..0.65, y in -0.55f64..0.55, z in -0.45f64..0.45) {
        let g = grid();
        let p = Vector3::new(x, y, z);
        for a in 0..3 {
            match (g.stencil(a, &p), g.weights(a, &p)) {
                (Some(s), Some(w)) => {
                    prop_assert_eq!(s.idx, w.idx);
                    prop_assert!(s.w.iter().zip(&w.w).all(|(a, b)| a.to_bits() == b.to_bits()));
                }
                (None, None) => {}
                (s, w) => prop_assert!(false, "stencil {:?} but weights {:?}", s.is_some(), w.is_some()),
            }
        }
    }

    #[test]
    fn transfers_conserve_linear_momentum((x, u, m) in particles()) {
        let p0 = momentum(&u, &m);
        let backends: Vec<Box<dyn GridTransfer>> = vec![Box::new(Pic), Box::new(Flip { pic_ratio: 0.05 }), Box::new(Apic::default())];
        for mut b in backends {
            let mut g = grid();
            let mut v = u.clone();
            b.p2g(&mut g, &x, &v, &m);
            let pg = g.momentum();
            b.g2p(&g, &x, &mut v);
            let p1 = momentum(&v, &m);
            let scale = 1.0 + p0.norm();
            prop_assert!((pg - p0).norm() < 1e-12 * scale, "{}: P2G {:?} vs {:?}", b.name(), pg, p0);
            prop_assert!((p1 - p0).norm() < 1e-12 * scale, "{}: G2P {:?} vs {:?}", b.name(), p1, p0);
        }
    }

    #[test]
    fn apic_conserves_angular_momentum_both_ways((x, u, m) in particles(), cs in prop::collection::vec(prop::array::uniform9(-2.0f64..2.0), 200)) {
        let mut apic = Apic { c: cs.iter().take(x.len()).map(|c| Matrix3::from_row_slice(c)).collect() };
        let mut g = grid();
        let l0 = apic.angular_momentum(&g, &x, &u, &m);
        apic.p2g(&mut g, &x, &u, &m);
        let lg = g.angular_momentum();
        let mut v = u.clone();
        apic.g2p(&g, &x, &mut v);
        let l1 = apic.angular_momentum(&g, &x, &v, &m);
        let scale = 1.0 + l0.norm();
        prop_assert!((lg - l0).norm() < 1e-11 * scale, "P2G: {lg:?} vs {l0:?}");
        prop_assert!((l1 - l0).norm() < 1e-11 * scale, "G2P: {l1:?} vs {l0:?}");
    }

    #[test]
    fn apic_reproduces_affine_velocity_fields((x, _, m) in particles(), a in prop::array::uniform9(-2.0f64..2.0), b in prop::array::uniform3(-1.0f64..1.0)) {
        let a = Matrix3::from_row_slice(&a);
        let b = Vector3::from(b);
        let u: Vec<Vector3<f64>> = x.iter().map(|x| a * x + b).collect();
        let mut apic = Apic { c: vec![a; x.len()] };
        let mut g = grid();
        apic.p2g(&mut g, &x, &u, &m);
        let mut v = vec![Vector3::zeros(); x.len()];
        apic.g2p(&g, &x, &mut v);
        for p in 0..x.len() {
            prop_assert!((v[p] - u[p]).norm() < 1e-12 * (1.0 + u[p].norm()));
            prop_assert!((apic.c[p] - a).norm() < 1e-10 * (1.0 + a.norm()));
        }
    }
}

#[test]
fn repeated_transfers_keep_far_more_rotation_with_apic_than_pic() {
    // A rigid rotation sampled by a jittered lattice of particles: repeated P→G→P with no
    // forces. PIC smears the rotation (loses angular momentum each round), APIC keeps it.
    let mut x = Vec::new();
    let mut k = 0u64;
    for i in 0..16 {
        for j in 0..16 {
            for l in 0..8 {
                k = k
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let jit = ((k >> 33) as f64 / (1u64 << 31) as f64) * 0.02;
                x.push(Vector3::new(
                    -0.4 + i as f64 * 0.05 + jit,
                    -0.3 + j as f64 * 0.04 + jit,
                    -0.2 + l as f64 * 0.05 + jit,
                ));
            }
        }
    }
    let omega = Vector3::new(0.0, 0.0, 2.0);
    let u0: Vec<Vector3<f64>> = x.iter().map(|p| omega.cross(p)).collect();
    let m = vec![1.0; x.len()];
    let lz = |u: &[Vector3<f64>]| -> f64 { x.iter().zip(u).map(|(p, v)| p.cross(v).z).sum() };
    let run = |b: &mut dyn GridTransfer| {
        let mut u = u0.clone();
        let mut g = grid();
        for _ in 0..20 {
            g = grid();
            b.p2g(&mut g, &x, &u, &m);
            b.g2p(&g, &x, &mut u);
        }
        (u, g)
    };
    let l0 = lz(&u0);
    let (u_pic, _) = run(&mut Pic);
    let mut apic = Apic::default();
    let (u_apic, g) = run(&mut apic);
    let (pic, apic_particles) = (lz(&u_pic), lz(&u_apic));
    // APIC's conserved total includes the affine part; it must be unchanged.
    let apic_total = apic.angular_momentum(&g, &x, &u_apic, &m).z;
    println!("angular momentum after 20 transfers: start {l0:.5}, PIC {pic:.5}, APIC particles {apic_particles:.5} (total with affine part {apic_total:.5})");
    assert!(
        (apic_total - l0).abs() < 1e-9 * l0.abs(),
        "APIC total {apic_total} vs {l0}"
    );
    assert!(
        apic_particles > 0.9 * l0,
        "APIC kept {apic_particles} of {l0}"
    );
    assert!(
        l0 - pic > 5.0 * (l0 - apic_particles),
        "PIC {pic} should lose far more than APIC {apic_particles}"
    );
}

fn random_velocities(g: &mut MacGrid, seed: u64) {
    let mut s = seed | 1;
    for a in 0..3 {
        for v in g.u[a].iter_mut() {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            *v = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        }
    }
}

fn max_fluid_div(g: &MacGrid, dom: &codim::grid::projection::Domain) -> f64 {
    use codim::grid::projection::{divergence, CellLabel};
    divergence(g, dom)
        .iter()
        .zip(&dom.label)
        .filter(|(_, l)| **l == CellLabel::Fluid)
        .map(|(d, _)| d.abs())
        .fold(0.0, f64::max)
}

#[test]
fn projection_makes_fluid_cells_divergence_free() {
    use codim::grid::projection::{project, Domain};
    let mut g = MacGrid::new([12, 12, 12], 0.1, Vector3::zeros());
    // Fluid in the lower half (one particle per cell centre), air above.
    let mut parts = Vec::new();
    for k in 0..6 {
        for j in 0..12 {
            for i in 0..12 {
                parts.push(Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * 0.1);
            }
        }
    }
    // A sloped solid wall: φ > 0 above the plane x + z = 0.35.
    let slope = |x: &Vector3<f64>| (x.x + x.z - 0.35) / 2f64.sqrt();
    for (name, phi) in [
        ("box", None),
        (
            "sloped wall",
            Some(&slope as &(dyn Fn(&Vector3<f64>) -> f64 + Sync)),
        ),
    ] {
        let dom = Domain::new(&g, &parts, phi);
        random_velocities(&mut g, 42);
        let before = max_fluid_div(&g, &dom);
        let info = project(&mut g, &dom, &mut cg_mic0(1e-13)).unwrap();
        let after = max_fluid_div(&g, &dom);
        println!(
            "{name}: max |div| {before:.3e} → {after:.3e} in {} iterations",
            info.iterations
        );
        assert!(after < 1e-8 * before, "{name}: {after:e} vs {before:e}");
    }
}

#[test]
fn tank_at_rest_stays_at_rest_for_one_second() {
    use codim::grid::step::{step, FluidParams};
    let dx = 1.0 / 16.0;
    let mut g = MacGrid::new([16, 16, 16], dx, Vector3::zeros());
    // 2×2×2 particles per cell in the lower 8 layers, at rest.
    let mut x = Vec::new();
    for k in 0..16 {
        for j in 0..32 {
            for i in 0..32 {
                x.push(Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * (dx / 2.0));
            }
        }
    }
    let mut u = vec![Vector3::zeros(); x.len()];
    let m = vec![1000.0 * (dx / 2.0).powi(3); x.len()];
    let params = FluidParams {
        tol: 1e-12,
        ..FluidParams::default()
    };
    let mut apic = Apic::default();
    let dt = 1.0 / 60.0;
    let mut worst = 0.0f64;
    for _ in 0..60 {
        let r = step(&mut g, &mut apic, &mut x, &mut u, &m, dt, &params, None).unwrap();
        worst = worst.max(r.max_speed);
    }
    println!("largest speed over 1 s at rest: {worst:.3e} m/s");
    assert!(worst < 1e-4, "tank at rest moved: {worst:e} m/s");
}

fn dam_break_particles(dx: f64) -> Vec<Vector3<f64>> {
    // A column filling x < 0.4, z < 0.6 of a unit box, 2×2×2 particles per cell.
    let mut x = Vec::new();
    let h = dx / 2.0;
    for k in 0..((0.6 / h) as usize) {
        for j in 0..((1.0 / h) as usize) {
            for i in 0..((0.4 / h) as usize) {
                x.push(Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * h);
            }
        }
    }
    x
}

/// Runs the 16³ dam break for 2 s; returns the initial particle volume, the range of both
/// volume estimates and the largest compression excess `Σ_c max(r_c − 1, 0) Δx³` (m³; `r_c`
/// the cells' particle fill), sampled every 10 steps.
fn dam_break(volume_correction: Option<f64>) -> (usize, Vec<Vector3<f64>>, f64, [f64; 5]) {
    use codim::grid::step::{step, FluidParams};
    use codim::grid::volume::{cell_fill, volume_estimate};
    let dx = 1.0 / 16.0;
    let rho = 1000.0;
    let mut g = MacGrid::new([16, 16, 16], dx, Vector3::zeros());
    let mut x = dam_break_particles(dx);
    let n0 = x.len();
    let mut u = vec![Vector3::zeros(); n0];
    let m = vec![rho * (dx / 2.0).powi(3); n0];
    let v0 = m.iter().sum::<f64>() / rho;
    let params = FluidParams {
        volume_correction,
        density: rho,
        ..FluidParams::default()
    };
    let mut flip = Flip { pic_ratio: 0.05 };
    let dt = 1.0 / 60.0;
    let mut r = [f64::MAX, f64::MIN, f64::MAX, f64::MIN, 0.0];
    for s in 0..120 {
        step(&mut g, &mut flip, &mut x, &mut u, &m, dt, &params, None).unwrap();
        if s % 10 == 9 {
            let e = volume_estimate(&g.lattice(), &x, &m, rho);
            let fill = cell_fill(&g.lattice(), &x, &m, rho);
            let excess: f64 = fill.iter().map(|v| (v - 1.0).max(0.0)).sum::<f64>() * dx.powi(3);
            r = [
                r[0].min(e.filled),
                r[1].max(e.filled),
                r[2].min(e.half_full),
                r[3].max(e.half_full),
                r[4].max(excess),
            ];
        }
    }
    (n0, x, v0, r)
}

#[test]
fn dam_break_keeps_its_particles_and_its_volume_within_six_percent() {
    let (n0, x, v0, r) = dam_break(Some(1.0));
    let rel = |v: f64| v / v0 - 1.0;
    println!(
        "dam break 16³, FLIP 0.95, κ = 1: {n0} particles, volume {v0:.4} m³; over 2 s filled \
         {:+.1}%…{:+.1}%, half-full {:+.1}%…{:+.1}%",
        100.0 * rel(r[0]),
        100.0 * rel(r[1]),
        100.0 * rel(r[2]),
        100.0 * rel(r[3])
    );
    assert_eq!(x.len(), n0);
    assert!(x
        .iter()
        .all(|p| p.iter().all(|v| v.is_finite() && *v >= 0.0 && *v <= 1.0)));
    // 6%: the half-full dip is −5.3% since particles in the half cell at a wall take part in
    // the transfers and move along the wall (they stuck to it before, at −3.7%); without the
    // correction the same run loses 30% (the test below).
    for v in &r[..4] {
        assert!(
            rel(*v).abs() < 0.06,
            "volume drifted by {:.1}%",
            100.0 * rel(*v)
        );
    }
    // What the correction acts on, compression, stays small throughout (4.9% of the volume at
    // most here; without the correction it passes 20%, the test below); the half-full dips come
    // from liquid in cells under half full (the wave's sheet on the far wall:
    // docs/accuracy/grid.md).
    println!("largest compression excess {:.1}%", 100.0 * r[4] / v0);
    assert!(
        r[4] / v0 < 0.08,
        "compression excess {:.1}%",
        100.0 * r[4] / v0
    );
}

#[test]
fn without_the_volume_correction_the_dam_break_loses_volume() {
    // The check that the test above measures something: the same run without the
    // correction compresses (FLIP's known volume loss).
    let (_, _, v0, r) = dam_break(None);
    println!(
        "dam break without correction: half-full volume down to {:+.1}%",
        100.0 * (r[2] / v0 - 1.0)
    );
    assert!(r[2] / v0 - 1.0 < -0.10);
    // ... by compression: over-full cells hold a fifth of the volume and more.
    assert!(
        r[4] / v0 > 0.2,
        "compression excess {:.1}%",
        100.0 * r[4] / v0
    );
}

#[test]
fn a_volume_step_is_identical_for_one_and_two_threads() {
    use codim::grid::step::{step, FluidParams};
    let run = |t: usize| {
        super::threads::on_threads(t, || {
            let dx = 1.0 / 16.0;
            let mut g = MacGrid::new([16, 16, 16], dx, Vector3::zeros());
            let mut x = dam_break_particles(dx);
            let mut u = vec![Vector3::zeros(); x.len()];
            let m = vec![1000.0 * (dx / 2.0).powi(3); x.len()];
            let mut apic = Apic::default();
            for _ in 0..5 {
                step(
                    &mut g,
                    &mut apic,
                    &mut x,
                    &mut u,
                    &m,
                    1.0 / 60.0,
                    &FluidParams::default(),
                    None,
                )
                .unwrap();
            }
            (x, u)
        })
    };
    let (x1, u1) = run(1);
    let (x2, u2) = run(2);
    assert!(x1.iter().zip(&x2).all(|(a, b)| a
        .iter()
        .zip(b.iter())
        .all(|(p, q)| p.to_bits() == q.to_bits())));
    assert!(u1.iter().zip(&u2).all(|(a, b)| a
        .iter()
        .zip(b.iter())
        .all(|(p, q)| p.to_bits() == q.to_bits())));
}

#[test]
fn a_freely_rotating_blob_keeps_far_more_angular_momentum_with_apic_than_pic() {
    use codim::grid::step::{step, FluidParams};
    // A ball of radius 0.25 m at the box centre, spinning at 2 rad/s about z, zero gravity.
    let dx = 1.0 / 16.0;
    let c = Vector3::repeat(0.5);
    let h = dx / 2.0;
    let mut x0 = Vec::new();
    for k in 0..32 {
        for j in 0..32 {
            for i in 0..32 {
                let p = Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * h;
                if (p - c).norm() < 0.25 {
                    x0.push(p);
                }
            }
        }
    }
    let omega = Vector3::new(0.0, 0.0, 2.0);
    let m = vec![1000.0 * (dx / 2.0).powi(3); x0.len()];
    let lz = |x: &[Vector3<f64>], u: &[Vector3<f64>]| -> f64 {
        x.iter()
            .zip(u)
            .zip(&m)
            .map(|((p, v), m)| m * (p - c).cross(v).z)
            .sum()
    };
    let params = FluidParams {
        gravity: None,
        ..FluidParams::default()
    };
    let run = |b: &mut dyn GridTransfer| {
        let mut g = MacGrid::new([16, 16, 16], dx, Vector3::zeros());
        let mut x = x0.clone();
        let mut u: Vec<Vector3<f64>> = x.iter().map(|p| omega.cross(&(p - c))).collect();
        for _ in 0..60 {
            step(&mut g, b, &mut x, &mut u, &m, 1.0 / 60.0, &params, None).unwrap();
        }
        lz(&x, &u)
    };
    let u0: Vec<Vector3<f64>> = x0.iter().map(|p| omega.cross(&(p - c))).collect();
    let l0 = lz(&x0, &u0);
    let pic = run(&mut Pic);
    let apic = run(&mut Apic::default());
    println!(
        "rotating blob, 1 s: L_z start {l0:.4e}, PIC {pic:.4e} ({:.1}%), APIC {apic:.4e} ({:.1}%)",
        100.0 * pic / l0,
        100.0 * apic / l0
    );
    assert!(
        apic > pic,
        "APIC should keep more angular momentum than PIC"
    );
    assert!(
        l0 - pic > 3.0 * (l0 - apic),
        "APIC loss {} should be far below PIC loss {}",
        l0 - apic,
        l0 - pic
    );
}

#[test]
fn tank_with_a_sloped_wall_stays_nearly_at_rest() {
    use codim::grid::step::{step, FluidParams};
    let dx = 1.0 / 16.0;
    let mut g = MacGrid::new([16, 16, 16], dx, Vector3::zeros());
    // Solid below the plane z = 0.3 x + 0.1 (φ > 0 above it); water up to z = 0.55.
    let phi = |x: &Vector3<f64>| (x.z - 0.3 * x.x - 0.1) / (1.0f64 + 0.09).sqrt();
    let h = dx / 2.0;
    let mut x = Vec::new();
    for k in 0..32 {
        for j in 0..32 {
            for i in 0..32 {
                let p = Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * h;
                if p.z < 0.55 && phi(&p) > 0.0 {
                    x.push(p);
                }
            }
        }
    }
    let mut u = vec![Vector3::zeros(); x.len()];
    let m = vec![1000.0 * (dx / 2.0).powi(3); x.len()];
    let params = FluidParams {
        tol: 1e-12,
        ..FluidParams::default()
    };
    let mut apic = Apic::default();
    let mut worst = 0.0f64;
    for _ in 0..60 {
        let r = step(
            &mut g,
            &mut apic,
            &mut x,
            &mut u,
            &m,
            1.0 / 60.0,
            &params,
            Some(&phi),
        )
        .unwrap();
        worst = worst.max(r.max_speed);
    }
    println!("sloped tank at rest: largest speed over 1 s {worst:.3e} m/s");
    assert!(worst < 1e-2, "sloped tank moved: {worst:e} m/s");
}

#[test]
fn viscous_shear_mode_decays_at_the_exact_rate() {
    // u_x = sin πx sin πy sin πz in a full unit box with no-slip walls decays as
    // exp(−ν k² t), k² = 3π² (viscosity alone, backward Euler in time), 16³, t = 1 s: the
    // discrete Laplacian's eigenvalue is (πΔx)²/12 = 0.3% low and backward Euler's rate
    // ln(1 + ν k² Δt)/Δt 1.5% low, both well inside the 5% asserted.
    let r = codim::validate::shear_mode::run(
        16,
        0.05,
        0.02,
        50,
        codim::solver::SolverSpec::CG_MIC0,
        1e-12,
    )
    .unwrap();
    println!(
        "shear mode decay rate: measured {:.5} 1/s, exact ν k² = {:.5} 1/s",
        r.measured, r.exact
    );
    assert!((r.measured - r.exact).abs() < 0.05 * r.exact, "{r:?}");
    // The other components stay zero.
    assert!(r.cross_talk < 1e-14, "{r:?}");
}

#[test]
fn a_large_time_step_is_split_by_the_cfl_limit_and_stays_finite() {
    use codim::grid::step::{step, FluidParams};
    // A falling column with Δt = 0.2 s (12× the usual 1/60): advection must substep at CFL ≤ 1
    // and nothing may leave the box or turn NaN.
    let dx = 1.0 / 16.0;
    let mut g = MacGrid::new([16, 16, 16], dx, Vector3::zeros());
    let mut x = dam_break_particles(dx);
    let mut u = vec![Vector3::zeros(); x.len()];
    let m = vec![1000.0 * (dx / 2.0).powi(3); x.len()];
    let params = FluidParams::default();
    let mut apic = Apic::default();
    let mut most = 0;
    let mut worst: f64 = 0.0;
    for _ in 0..5 {
        let before = x.clone();
        let r = step(&mut g, &mut apic, &mut x, &mut u, &m, 0.2, &params, None).unwrap();
        // Measured on the particles themselves: no particle moves much more than max_cfl
        // cells per substep (the midpoint velocity may exceed the particles' largest speed).
        let moved = x
            .iter()
            .zip(&before)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        worst = worst.max(moved / (r.substeps as f64 * params.max_cfl * dx));
        most = most.max(r.substeps);
    }
    println!(
        "largest move per substep: {worst:.2} cells (CFL {})",
        params.max_cfl
    );
    assert!(worst <= 1.5, "{worst} cells per substep");
    assert!(most > 1, "a 0.2 s step under gravity must be substepped");
    assert!(x
        .iter()
        .all(|p| p.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v))));
    assert!(u.iter().all(|v| v.iter().all(|c| c.is_finite())));
}

/// Area of `{x ∈ [0,1]² : n·x < c}` by clipping the square to the half-plane and the
/// shoelace formula (independent of the four-triangle split under test).
fn clipped_area(n: (f64, f64), c: f64) -> f64 {
    let sq = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
    let f = |p: (f64, f64)| n.0 * p.0 + n.1 * p.1 - c;
    let mut poly = Vec::new();
    for e in 0..4 {
        let (p, q) = (sq[e], sq[(e + 1) % 4]);
        let (fp, fq) = (f(p), f(q));
        if fp < 0.0 {
            poly.push(p);
        }
        if (fp < 0.0) != (fq < 0.0) {
            let t = fp / (fp - fq);
            poly.push((p.0 + t * (q.0 - p.0), p.1 + t * (q.1 - p.1)));
        }
    }
    let mut a = 0.0;
    for e in 0..poly.len() {
        let (p, q) = (poly[e], poly[(e + 1) % poly.len()]);
        a += p.0 * q.1 - q.0 * p.1;
    }
    0.5 * a.abs()
}

proptest! {
    #[test]
    fn cut_face_fractions_are_exact_for_planar_solids(
        angle in 0.0f64..std::f64::consts::TAU,
        c in -1.6f64..1.6,
    ) {
        use codim::grid::projection::square_fraction_inside;
        let n = (angle.cos(), angle.sin());
        let phi = |x: f64, y: f64| n.0 * x + n.1 * y - c;
        let got = square_fraction_inside([phi(0.0, 0.0), phi(1.0, 0.0), phi(0.0, 1.0), phi(1.0, 1.0)]);
        let want = clipped_area(n, c);
        prop_assert!((got - want).abs() < 1e-12, "fraction {} vs clipped area {}", got, want);
    }
}

#[test]
fn a_failed_pressure_solve_leaves_the_particles_untouched() {
    use codim::grid::step::{step, FluidParams};
    // A tolerance no solver can meet: the solve stops (stagnation or the iteration cap) with
    // an error, and the particles must be as they were.
    let dx = 1.0 / 8.0;
    let mut g = MacGrid::new([8, 8, 8], dx, Vector3::zeros());
    let mut x = dam_break_particles(dx);
    let mut u: Vec<Vector3<f64>> = x.iter().map(|p| Vector3::new(p.z, 0.0, -p.x)).collect();
    let m = vec![1000.0 * (dx / 2.0).powi(3); x.len()];
    let (x0, u0) = (x.clone(), u.clone());
    let params = FluidParams {
        tol: 1e-300,
        ..FluidParams::default()
    };
    let r = step(
        &mut g,
        &mut Apic::default(),
        &mut x,
        &mut u,
        &m,
        1.0 / 60.0,
        &params,
        None,
    );
    assert!(r.is_err(), "a 1e-300 tolerance cannot be met");
    assert_eq!(x, x0);
    assert_eq!(u, u0);
}

/// CG with MIC(0) at relative tolerance `tol`.
fn cg_mic0(tol: f64) -> codim::solver::Cg<codim::solver::Mic0> {
    codim::solver::Cg::with_params(codim::solver::Params {
        tol,
        ..codim::solver::Params::default()
    })
}

/// A ball of liquid (radius 0.3 in a unit box, 16³) moving rigidly, `u = U + ω × (x − c)`:
/// the stress-form viscosity has `D = 0` for it, so every face keeps its velocity to the
/// solver's tolerance even at `ν Δt / Δx² = 2.6`, and its kinetic energy with it; the
/// decoupled form slows the spin at the surface (it drops the air faces, a zero normal
/// derivative that a rotation does not have).
#[test]
fn stress_viscosity_leaves_a_rigidly_moving_ball_alone_and_the_decoupled_form_does_not() {
    use codim::grid::projection::Domain;
    use codim::grid::stress_viscosity::apply_stress_viscosity;
    use codim::grid::viscosity::apply_viscosity;
    use codim::solver::{LinearSolver, Params, SolverSpec};
    let n = 16;
    let dx = 1.0 / n as f64;
    let c = Vector3::new(0.5, 0.5, 0.5);
    let (vel, omega) = (Vector3::new(0.1, -0.05, 0.02), Vector3::new(0.3, -0.7, 1.1));
    let rigid = |x: Vector3<f64>| vel + omega.cross(&(x - c));
    let mut parts = Vec::new();
    for k in 0..2 * n {
        for j in 0..2 * n {
            for i in 0..2 * n {
                let x = Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * (dx / 2.0);
                if (x - c).norm() < 0.3 {
                    parts.push(x);
                }
            }
        }
    }
    let fresh = || {
        let mut g = MacGrid::new([n, n, n], dx, Vector3::zeros());
        for a in 0..3 {
            let faces: Vec<([usize; 3], usize)> = g.faces(a).collect();
            for (q, f) in faces {
                g.u[a][f] = rigid(g.face_position(a, q[0], q[1], q[2]))[a];
            }
        }
        g
    };
    let params = Params {
        tol: 1e-12,
        ..Params::default()
    };
    let (nu, dt) = (0.01, 1.0);
    let mut g = fresh();
    let dom = Domain::new(&g, &parts, None);
    let mut solver = SolverSpec::CG_MIC0.build(params);
    let it = apply_stress_viscosity(&mut g, &dom, nu, dt, solver.as_mut()).expect("SPD solve");
    let change = |g: &MacGrid| {
        let mut worst: f64 = 0.0;
        for a in 0..3 {
            for (idx, f) in g.faces(a) {
                if dom.touches_fluid(g, a, idx) {
                    let exact = rigid(g.face_position(a, idx[0], idx[1], idx[2]))[a];
                    worst = worst.max((g.u[a][f] - exact).abs());
                }
            }
        }
        worst
    };
    let speed = (vel.norm() + omega.norm() * 0.3).max(1e-12);
    let stress = change(&g) / speed;
    let mut g = fresh();
    let mut solvers: [Box<dyn LinearSolver>; 3] =
        std::array::from_fn(|_| SolverSpec::CG_MIC0.build(params));
    apply_viscosity(&mut g, &dom, nu, dt, &mut solvers).expect("SPD solve");
    let decoupled = change(&g) / speed;
    println!(
        "largest change / speed: stress {stress:.2e} ({it} iterations), decoupled {decoupled:.2e}"
    );
    assert!(
        stress < 1e-9,
        "stress form changed a rigid motion by {stress:e}"
    );
    assert!(
        decoupled > 1e-2,
        "decoupled form changed it by only {decoupled:e}"
    );
}

/// A piston (the solid `x < 0.3`) moving at `U` along x into liquid at rest that fills the
/// channel's cross-section up to a free surface: the only divergence-free flow is the
/// piston's, `u = U` on every x-face of the liquid and 0 across it, which the projection must
/// find from the closed faces' velocity and the flux `(1 − θ) u_s` of the cut ones. A piston
/// face half a cell into a cell (`θ = ½`) is cut on purpose.
#[test]
fn a_moving_solid_pushes_its_liquid_at_its_own_speed() {
    use codim::grid::projection::{project, CellLabel, Domain};
    let dx = 0.1;
    let u = 0.7;
    for wall in [0.3, 0.25] {
        let mut g = MacGrid::new([12, 6, 6], dx, Vector3::zeros());
        let mut parts = Vec::new();
        for k in 0..12 {
            for j in 0..12 {
                for i in 0..24 {
                    let x = Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * 0.05;
                    if x.x > wall && x.x < 0.9 {
                        parts.push(x);
                    }
                }
            }
        }
        let phi = move |x: &Vector3<f64>| x.x - wall;
        let v = move |_: &Vector3<f64>| Vector3::new(u, 0.0, 0.0);
        let mut dom = Domain::new(&g, &parts, Some(&phi));
        dom.set_solid_velocity(&g, &v);
        project(&mut g, &dom, &mut cg_mic0(1e-12)).expect("SPD solve");
        assert!(
            max_fluid_div(&g, &dom) < 1e-9,
            "{}",
            max_fluid_div(&g, &dom)
        );
        let mut worst: f64 = 0.0;
        for a in 0..3 {
            for (q, f) in g.faces(a) {
                if dom.touches_fluid(&g, a, q) && dom.theta[a][f] > 0.0 {
                    let want = if a == 0 { u } else { 0.0 };
                    worst = worst.max((g.u[a][f] - want).abs());
                }
            }
        }
        let fluid = dom.label.iter().filter(|l| **l == CellLabel::Fluid).count();
        println!("wall at {wall}: {fluid} fluid cells, largest |u − u_piston| {worst:.2e}");
        assert!(fluid > 100);
        assert!(worst < 1e-8 * u, "wall at {wall}: {worst:e}");
    }
}

/// The grid velocity has the outermost samples' value in the half cell between a wall and
/// the first cell centres (where the advection's clamp keeps particles), not zero; outside
/// the box it is zero.
#[test]
fn the_velocity_at_a_wall_half_cell_is_the_nearest_samples() {
    use codim::grid::advect::velocity_at;
    let mut g = MacGrid::new([4, 4, 4], 0.25, Vector3::zeros());
    for a in 0..3 {
        g.u[a].iter_mut().for_each(|v| *v = 1.0 + a as f64);
    }
    for x in [
        Vector3::new(0.125, 0.125, 0.125),
        Vector3::new(0.01, 0.5, 0.5),
        Vector3::new(0.5, 0.99, 0.5),
        Vector3::new(0.875, 0.875, 0.875),
        Vector3::new(1.0, 1.0, 1.0),
    ] {
        let v = velocity_at(&g, &x);
        assert_eq!(v, Vector3::new(1.0, 2.0, 3.0), "at {x:?}");
    }
    assert_eq!(
        velocity_at(&g, &Vector3::new(1.01, 0.5, 0.5)),
        Vector3::zeros()
    );
    assert_eq!(
        velocity_at(&g, &Vector3::new(0.5, -0.01, 0.5)),
        Vector3::zeros()
    );
}

/// The MAC backend works out what its solids make of the grid once: its labels and face
/// fractions equal [`Domain::new`]'s for the same particles and solid step after step (a
/// tilted plane cuts faces at every fraction), a solid that moved is ignored until the
/// backend is told (the documented contract), and after `solids_changed`, or without solids,
/// they follow again.
#[test]
fn the_backend_keeps_its_solids_fractions_until_told_that_they_changed() {
    use codim::grid::backend::{FluidBackend, MacBackend};
    use codim::grid::projection::Domain;
    let g = grid();
    let plane = |z0: f64| {
        move |x: &Vector3<f64>| (x.z + 0.3 * x.x - 0.2 * x.y - z0) / (1.0f64 + 0.09 + 0.04).sqrt()
    };
    let cloud = |shift: f64| -> Vec<Vector3<f64>> {
        (0..400)
            .map(|i| {
                let t = i as f64;
                Vector3::new(
                    0.5 * (0.37 * t + shift).sin(),
                    0.4 * (0.23 * t).cos(),
                    0.3 * (0.11 * t + 2.0 * shift).sin(),
                )
            })
            .collect()
    };
    let same = |b: &MacBackend<Pic>, d: &Domain, what: &str| {
        let got = b.domain();
        assert_eq!(got.label, d.label, "{what}: labels");
        assert_eq!(*got.theta, *d.theta, "{what}: fractions");
    };
    let low = plane(-0.1);
    let high = plane(0.05);
    let mut b = MacBackend::new(g.clone(), Pic);
    for (step, shift) in [0.0, 0.4, 0.9].into_iter().enumerate() {
        let x = cloud(shift);
        b.classify(&x, Some(&low));
        same(
            &b,
            &Domain::new(&g, &x, Some(&low)),
            &format!("step {step}"),
        );
    }
    let x = cloud(1.3);
    let cut = Domain::new(&g, &x, Some(&low));
    assert!(
        cut.theta.iter().flatten().any(|&t| t > 0.05 && t < 0.95),
        "the plane cuts faces"
    );
    b.classify(&x, Some(&high));
    assert_eq!(
        *b.domain().theta,
        *cut.theta,
        "a moved solid is not seen untold"
    );
    b.solids_changed();
    b.classify(&x, Some(&high));
    same(
        &b,
        &Domain::new(&g, &x, Some(&high)),
        "after solids_changed",
    );
    assert_ne!(*b.domain().theta, *cut.theta);
    b.classify(&x, None);
    same(&b, &Domain::new(&g, &x, None), "without solids");
}

proptest! {
    /// The faces next to a fluid cell, found from the fluid cells, are exactly the faces that
    /// `touches_fluid` picks out of every face, in the same (ascending) order, on grids of any
    /// shape and any labelling.
    #[test]
    fn the_faces_touching_fluid_are_those_the_brute_force_scan_finds(
        n in (1usize..7, 1usize..7, 1usize..7),
        labels in prop::collection::vec(0u8..3, 216),
    ) {
        use codim::grid::projection::{CellLabel, Domain};
        let g = MacGrid::new([n.0, n.1, n.2], 0.1, Vector3::zeros());
        let mut dom = Domain::new(&g, &[], None);
        for (c, l) in dom.label.iter_mut().enumerate() {
            *l = [CellLabel::Fluid, CellLabel::Air, CellLabel::Solid][labels[c] as usize];
        }
        let touching = dom.faces_touching_fluid(&g);
        for (a, got) in touching.iter().enumerate() {
            let want: Vec<usize> = g
                .faces(a)
                .filter(|&(idx, _)| dom.touches_fluid(&g, a, idx))
                .map(|(_, f)| f)
                .collect();
            prop_assert_eq!(got, &want, "component {}", a);
        }
    }
}
