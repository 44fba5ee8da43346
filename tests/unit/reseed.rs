//! Codim-1 reseeding (`codim::reseed`, paper §9): a hole in a sheet gets one particle, on the
//! sheet's surface, with mass and momentum exact; a uniform sheet gets none; a crowded pair
//! loses one member to the other.

use codim::particles::{Codim, ParticleInit, Particles};
use codim::reseed::{plan_insertions, plan_light_removals, plan_removals, LIGHT};
use nalgebra::Vector3;
use proptest::prelude::*;

const H: f64 = 0.01;

fn totals(p: &Particles) -> (f64, Vector3<f64>) {
    let m: f64 = p.m.iter().sum();
    (m, p.m.iter().zip(&p.u).map(|(m, u)| u * *m).sum())
}

/// A square `n × n` sheet of spacing `s` on the height field `z(x, y)`, centred at the origin,
/// without the particles `holes` (lattice indices), velocities varying across it.
fn sheet(n: i32, s: f64, z: impl Fn(f64, f64) -> f64, holes: &[(i32, i32)]) -> Particles {
    let mut p = Particles::new();
    for i in 0..n {
        for j in 0..n {
            if holes.contains(&(i, j)) {
                continue;
            }
            let (x, y) = ((i - n / 2) as f64 * s, (j - n / 2) as f64 * s);
            let k = p.push(ParticleInit {
                x: Vector3::new(x, y, z(x, y)),
                u: Vector3::new(1.0 + x / s, 0.5 * y / s, -0.2),
                m: 1e-6 * (1.0 + 0.01 * (i + j) as f64),
                r: 0.0,
                codim: Codim::Sheet,
            });
            p.normal[k] = Vector3::z();
        }
    }
    p
}

#[test]
fn a_uniform_skin_is_left_alone() {
    for s in [H / 3.0, 0.4 * H] {
        let p = sheet(15, s, |_, _| 0.0, &[]);
        assert!(plan_insertions(&p, H).is_empty(), "spacing {s}: inserted");
        assert!(
            plan_removals(&p, 0.15 * H).is_empty(),
            "spacing {s}: removed"
        );
    }
}

#[test]
fn a_hole_in_a_flat_sheet_gets_one_particle_with_mass_and_momentum_kept() {
    let s = H / 3.0;
    let mut p = sheet(15, s, |_, _| 0.0, &[(7, 7)]);
    let (m0, q0) = totals(&p);
    let ins = plan_insertions(&p, H);
    assert_eq!(ins.len(), 1, "{} insertions", ins.len());
    let x = ins[0].particle.x;
    assert!(x.z.abs() < 1e-12, "off the plane: {x}");
    assert!(
        x.xy().norm() < 0.25 * s,
        "far from the hole at the origin: {x}"
    );
    assert!((ins[0].normal.z.abs() - 1.0).abs() < 1e-9 && ins[0].normal.z > 0.0);
    let r = p.edit(&ins, &[]).expect("edit");
    let (m1, q1) = totals(&p);
    assert_eq!(r.inserted, 1);
    assert!((m1 - m0).abs() <= 1e-15 * m0 && (q1 - q0).norm() <= 1e-14 * q0.norm());
    // The new particle takes a share like its ring's: between the lightest and heaviest.
    let k = p.len() - 1;
    assert!(p.m[k] > 0.8e-6 && p.m[k] < 1.2e-6, "mass {}", p.m[k]);
    // Filled: a second pass inserts nothing.
    assert!(plan_insertions(&p, H).is_empty());
}

/// On a paraboloid of radius of curvature 3h the new particle lies on the surface (the
/// tangent plane through a neighbour would miss it by about 0.03h).
#[test]
fn an_inserted_particle_is_lifted_onto_a_curved_sheet() {
    let s = H / 3.0;
    let z = |x: f64, y: f64| (x * x + y * y) / (2.0 * 3.0 * H);
    let p = sheet(15, s, z, &[(8, 7)]);
    let ins = plan_insertions(&p, H);
    assert_eq!(ins.len(), 1);
    let x = ins[0].particle.x;
    let off = (x.z - z(x.x, x.y)).abs();
    println!("inserted {off:e} m off the surface");
    assert!(off < 3e-3 * H, "{off} m off the paraboloid");
    assert!((x.xy() - Vector3::new(s, 0.0, 0.0).xy()).norm() < 0.3 * s);
}

#[test]
fn of_a_crowded_pair_one_goes_to_the_other() {
    let s = H / 3.0;
    let mut p = sheet(9, s, |_, _| 0.0, &[]);
    let k = p.push(ParticleInit {
        x: Vector3::new(0.05 * H, 0.0, 0.0),
        u: Vector3::new(3.0, 0.0, 0.0),
        m: 2e-6,
        r: 0.0,
        codim: Codim::Sheet,
    });
    let (m0, q0) = totals(&p);
    let rem = plan_removals(&p, 0.15 * H);
    assert_eq!(rem.len(), 1);
    let centre = (0..k)
        .find(|&i| p.x[i].norm() < 1e-12)
        .expect("centre particle");
    // The lower index (the lattice's centre) keeps, and inherits the newcomer.
    assert_eq!(
        (rem[0].index, rem[0].heirs.clone()),
        (k, vec![(centre, 1.0)])
    );
    p.edit(&[], &rem).expect("edit");
    let (m1, q1) = totals(&p);
    assert!((m1 - m0).abs() <= 1e-15 * m0 && (q1 - q0).norm() <= 1e-14 * q0.norm());
    assert!(plan_removals(&p, 0.15 * H).is_empty());
}

#[test]
fn fixed_and_volume_particles_are_not_reseeded() {
    let mut p = sheet(15, H / 3.0, |_, _| 0.0, &[(7, 7)]);
    p.codim.iter_mut().for_each(|c| *c = Codim::Volume);
    assert!(plan_insertions(&p, H).is_empty());
    let mut p = sheet(9, H / 3.0, |_, _| 0.0, &[]);
    let k = p.push(ParticleInit::at(
        Vector3::new(0.05 * H, 0.0, 0.0),
        Codim::Sheet,
    ));
    p.fixed[k] = true;
    assert!(plan_removals(&p, 0.15 * H).is_empty());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// A jittered sheet with random holes and crowds: both passes keep mass and momentum, and
    /// no inserted particle comes closer than 0.3h to another particle.
    #[test]
    fn reseeding_keeps_mass_and_momentum(seed in any::<u64>(), holes in 0usize..6) {
        let mut rng = seed;
        let mut next = || { rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); (rng >> 11) as f64 / (1u64 << 53) as f64 };
        let gone: Vec<(i32, i32)> = (0..holes).map(|_| (2 + (next() * 11.0) as i32, 2 + (next() * 11.0) as i32)).collect();
        let mut p = sheet(15, H / 3.0, |x, y| 0.2 * (x * x - y * y) / H, &gone);
        for i in 0..p.len() {
            let j = Vector3::new(next() - 0.5, next() - 0.5, next() - 0.5) * (0.1 * H / 3.0);
            p.x[i] += j;
        }
        let (m0, q0) = totals(&p);
        let n0 = p.len();
        let ins = plan_insertions(&p, H);
        let r1 = p.edit(&ins, &[]).expect("insertions");
        for a in n0..p.len() {
            for b in 0..p.len() {
                prop_assert!(a == b || (p.x[a] - p.x[b]).norm() >= 0.3 * H - 1e-12 || b >= n0 && b > a);
            }
        }
        let rem = plan_removals(&p, 0.15 * H);
        let r2 = p.edit(&[], &rem).expect("removals");
        let (m1, q1) = totals(&p);
        prop_assert_eq!(p.len(), n0 + r1.inserted - r2.removed);
        prop_assert!((m1 - m0).abs() <= 1e-13 * m0);
        prop_assert!((q1 - q0).norm() <= 1e-12 * q0.norm());
    }
}

/// A closed film collapsing under its tension compresses its particles; with `reseeding` the
/// crowd is thinned (removals counted in the step's statistics) and the film's mass is kept
/// exactly; without it none is removed.
#[test]
fn a_collapsing_film_is_thinned_and_keeps_its_mass() {
    let scene = |effects: &str| {
        format!(
            r#"name = "film"
effects = [{effects}]
[domain]
min = [-0.016, -0.016, -0.016]
max = [0.016, 0.016, 0.016]
cell_size = 0.002
[time]
dt = 0.002
duration = 0.1
[fluid]
surface_tension = 0.01
[numerics]
sampling = 3
[[emitter]]
kind = "sphere-membrane"
center = [0.0, 0.0, 0.0]
radius = 0.008
thickness = 1e-4
"#
        )
    };
    let mut counts = Vec::new();
    for effects in [r#""surface-tension""#, r#""surface-tension", "reseeding""#] {
        let sc = codim::scene::parse(&scene(effects), "film").expect("scene");
        let mut sim = codim::sim::Simulation::new(sc).expect("runnable");
        let (m0, n0) = (
            sim.state.particles.m.iter().sum::<f64>(),
            sim.state.particles.len(),
        );
        let (mut removed, mut inserted, mut steps) = (0, 0, 0);
        while sim.state.particles.x.iter().map(|x| x.norm()).sum::<f64>()
            / (sim.state.particles.len() as f64)
            > 0.0032
            && steps < 40
        {
            let st = sim.step().expect("step");
            removed += st.reseeding.removed;
            inserted += st.reseeding.inserted;
            steps += 1;
        }
        let p = &sim.state.particles;
        let m1: f64 = p.m.iter().sum();
        println!("{effects}: {steps} steps, {n0} → {} particles, {inserted} inserted, {removed} removed, mass {m0:e} → {m1:e}", p.len());
        assert!((m1 - m0).abs() <= 1e-12 * m0, "mass {m0} → {m1}");
        assert!(p.x.iter().all(|x| x.iter().all(|v| v.is_finite())));
        assert_eq!(p.len(), n0 + inserted - removed);
        counts.push(removed);
    }
    assert_eq!(counts[0], 0);
    assert!(counts[1] > 0, "nothing removed from the compressed film");
}

/// A filament along a curve `x(t)`, spacing `s` in `t`, without the particles `holes`.
fn filament(n: i32, s: f64, curve: impl Fn(f64) -> Vector3<f64>, holes: &[i32]) -> Particles {
    let mut p = Particles::new();
    for i in (0..n).filter(|i| !holes.contains(i)) {
        let t = (i - n / 2) as f64 * s;
        let k = p.push(ParticleInit {
            x: curve(t),
            u: Vector3::new(0.3, 1.0 + t / s, 0.0),
            m: 1e-7 * (1.0 + 0.02 * i as f64),
            r: 1e-4,
            codim: Codim::Filament,
        });
        p.normal[k] = (curve(t + 1e-6) - curve(t - 1e-6)).normalize();
    }
    p
}

#[test]
fn a_gap_in_a_filament_gets_one_particle_on_its_curve() {
    let s = H / 3.0;
    let straight = |t: f64| Vector3::new(t, 0.0, 0.0);
    assert!(plan_insertions(&filament(21, s, straight, &[]), H).is_empty());
    assert!(plan_removals(&filament(21, s, straight, &[]), 0.15 * H).is_empty());
    let mut p = filament(21, s, straight, &[10]);
    let (m0, q0) = totals(&p);
    let ins = plan_insertions(&p, H);
    assert_eq!(ins.len(), 1, "{} insertions", ins.len());
    assert!(
        ins[0].particle.x.norm() < 1e-12,
        "not at the gap: {}",
        ins[0].particle.x
    );
    assert_eq!(ins[0].particle.codim, Codim::Filament);
    assert!(
        (ins[0].normal - Vector3::x()).norm() < 1e-9,
        "tangent {}",
        ins[0].normal
    );
    p.edit(&ins, &[]).expect("edit");
    let (m1, q1) = totals(&p);
    assert!((m1 - m0).abs() <= 1e-15 * m0 && (q1 - q0).norm() <= 1e-14 * q0.norm());
    assert!(plan_insertions(&p, H).is_empty());
    // On a circle of radius 3h the new particle lies on the circle.
    let rr = 3.0 * H;
    let circle = |t: f64| Vector3::new(rr * (t / rr).sin(), rr * (1.0 - (t / rr).cos()), 0.0);
    let p = filament(21, s, circle, &[11]);
    let ins = plan_insertions(&p, H);
    assert_eq!(ins.len(), 1);
    let x = ins[0].particle.x;
    let off = ((x - Vector3::new(0.0, rr, 0.0)).norm() - rr).abs();
    println!("on the circle: {off:e} m off");
    assert!(off < 3e-3 * H, "{off} m off the circle");
}

/// Sheets and filaments are reseeded apart: a filament's particles do not fill a sheet's hole.
#[test]
fn a_filament_does_not_fill_a_sheets_hole() {
    let mut p = sheet(15, H / 3.0, |_, _| 0.0, &[(7, 7)]);
    let k = p.push(ParticleInit::at(Vector3::zeros(), Codim::Filament));
    p.normal[k] = Vector3::x();
    let ins = plan_insertions(&p, H);
    assert_eq!(ins.len(), 1);
    assert_eq!(ins[0].particle.codim, Codim::Sheet);
}

/// A drop's skin as the scenes sample it (concentric shells, spacing `h/3`) is left alone at
/// every resolution the validations use: reseeding neither inserts into nor removes from it.
#[test]
fn a_drops_sampled_skin_is_left_alone() {
    use codim::validate::droplet::DropletParams;
    for (resolution, epsilon) in [(12, 0.0), (16, 0.05), (24, 0.0)] {
        let d = DropletParams {
            resolution,
            epsilon,
            ..DropletParams::default()
        };
        let sim = d.simulation().expect("drop");
        let h = sim.lattice().dx;
        let p = &sim.state.particles;
        let (ins, rem) = (plan_insertions(p, h), plan_removals(p, 0.15 * h));
        println!(
            "{resolution} cells, ε {epsilon}: {} skin, {} insertions, {} removals",
            p.count_by_codim()[1],
            ins.len(),
            rem.len()
        );
        assert!(ins.is_empty() && rem.is_empty());
    }
}

/// Hard case: a particle coincident with a sheet particle, and a hole ringed by coincident
/// pairs: the pair loses one member, nothing inserted is non-finite.
#[test]
fn coincident_sheet_particles_are_merged_and_stay_finite() {
    let mut p = sheet(15, H / 3.0, |_, _| 0.0, &[(7, 7)]);
    for i in 0..p.len() {
        if p.x[i].norm() < 0.4 * H {
            let mut q = ParticleInit::at(p.x[i], Codim::Sheet);
            q.m = p.m[i];
            p.push(q);
        }
    }
    let ins = plan_insertions(&p, H);
    assert!(ins
        .iter()
        .all(|s| s.particle.x.iter().all(|v| v.is_finite())
            && s.normal.iter().all(|v| v.is_finite())
            && s.particle.m > 0.0));
    p.edit(&ins, &[]).expect("insertions");
    let (m0, q0) = totals(&p);
    let rem = plan_removals(&p, 0.15 * H);
    assert!(!rem.is_empty());
    p.edit(&[], &rem).expect("removals");
    let (m1, q1) = totals(&p);
    assert!((m1 - m0).abs() <= 1e-15 * m0 && (q1 - q0).norm() <= 1e-14 * q0.norm());
    assert!(
        plan_removals(&p, 0.15 * H).is_empty(),
        "a coincident pair is left"
    );
}

/// A rectangular flat sheet with spacings `sx` along x and `sy` along y (`nx × ny` particles),
/// at height `z0`, centred at the origin.
fn stretched(nx: i32, ny: i32, sx: f64, sy: f64, z0: f64) -> Particles {
    let mut p = Particles::new();
    for i in 0..nx {
        for j in 0..ny {
            let x = Vector3::new((i - nx / 2) as f64 * sx, (j - ny / 2) as f64 * sy, z0);
            let k = p.push(ParticleInit {
                u: Vector3::new(0.1 * i as f64, 0.0, 0.0),
                m: 1e-6,
                ..ParticleInit::at(x, Codim::Sheet)
            });
            p.normal[k] = Vector3::z();
        }
    }
    p
}

/// The largest distance from a point of the square `[−l, l]²` (probed at `l/20`) to the
/// nearest of `p`'s particles, in the plane.
fn largest_gap(p: &Particles, l: f64) -> f64 {
    let mut worst = 0.0f64;
    for i in -20..=20 {
        for j in -20..=20 {
            let q = Vector3::new(i as f64 * l / 20.0, j as f64 * l / 20.0, 0.0);
            let d =
                p.x.iter()
                    .map(|x| (x.xy() - q.xy()).norm())
                    .fold(f64::INFINITY, f64::min);
            worst = worst.max(d);
        }
    }
    worst
}

/// A sheet stretched along one direction opens gaps between rows, not isolated holes: each
/// empty cell of a gap has empty cells beside it along the row, so "every neighbour cell
/// filled" never holds there. The rows' gaps are filled (largest gap from 0.35h down to
/// below 0.3h), mass and momentum exact, and the sheet's edges do not grow: every inserted
/// particle lies within the starting rectangle, on its plane.
#[test]
fn the_gaps_between_the_rows_of_a_stretched_sheet_are_filled() {
    let (sx, sy) = (H / 3.0, 0.7 * H);
    let mut p = stretched(21, 11, sx, sy, 0.0);
    let (lo, hi) = (
        Vector3::new(-10.0 * sx, -5.0 * sy, 0.0),
        Vector3::new(10.0 * sx, 5.0 * sy, 0.0),
    );
    let before = largest_gap(&p, 2.0 * H);
    let (m0, q0) = totals(&p);
    let mut inserted = 0;
    for _ in 0..4 {
        let ins = plan_insertions(&p, H);
        if ins.is_empty() {
            break;
        }
        inserted += ins.len();
        p.edit(&ins, &[]).expect("insertions");
    }
    let after = largest_gap(&p, 2.0 * H);
    let (m1, q1) = totals(&p);
    println!(
        "{inserted} inserted; largest gap {:.3}h → {:.3}h",
        before / H,
        after / H
    );
    assert!(
        before > 0.34 * H && after < 0.3 * H,
        "gap {before} → {after}"
    );
    assert!((m1 - m0).abs() <= 1e-14 * m0 && (q1 - q0).norm() <= 1e-13 * q0.norm());
    for x in &p.x {
        assert!(x.z.abs() < 1e-12, "off the plane: {x}");
        assert!(
            (0..2).all(|a| x[a] >= lo[a] - 1e-12 && x[a] <= hi[a] + 1e-12),
            "outside the sheet: {x}"
        );
    }
}

/// Two sparse sheets 0.5h apart (a fold, a film over a film): seen from one of them the
/// other's particles fill the tangent plane's cells, and a fit through both would put a new
/// particle between the sheets. Nothing is inserted off either sheet, while each sheet alone
/// does get its gaps filled.
#[test]
fn nothing_is_inserted_between_two_sheets_closer_than_h() {
    let s = 0.6 * H;
    let alone = plan_insertions(&stretched(9, 9, s, s, 0.0), H);
    assert!(
        !alone.is_empty(),
        "a sheet of spacing 0.6h alone gets no insertion"
    );
    let mut p = stretched(9, 9, s, s, 0.0);
    let upper = stretched(9, 9, s, s, 0.5 * H);
    for i in 0..upper.len() {
        let k = p.push(ParticleInit {
            x: upper.x[i] + Vector3::new(0.5 * s, 0.5 * s, 0.0),
            ..ParticleInit::at(upper.x[i], Codim::Sheet)
        });
        p.normal[k] = Vector3::z();
    }
    let ins = plan_insertions(&p, H);
    for i in &ins {
        let z = i.particle.x.z;
        assert!(
            z.abs() < 0.05 * H || (z - 0.5 * H).abs() < 0.05 * H,
            "inserted between the sheets at z = {:.3}h",
            z / H
        );
    }
}

/// At the spacing `h/2` (sampling 2 with `h = Δx`) the paper's cells of `0.4h` fall between a
/// curved uniform sheet's particles; laid out at `3 · spacing` the grid leaves uniform sheets
/// alone, flat or curved, and still fills a true hole, with mass and momentum exact.
#[test]
fn a_sheet_sampled_at_half_the_support_is_reseeded_at_three_spacings() {
    use codim::reseed::plan_insertions_spaced;
    let s = H / 2.0;
    // Turned by 0.3 rad in its plane, so the grid cannot line up with the lattice.
    let turn = |p: &mut Particles| {
        let (c, sn) = (0.3f64.cos(), 0.3f64.sin());
        for x in &mut p.x {
            *x = Vector3::new(c * x.x - sn * x.y, sn * x.x + c * x.y, x.z);
        }
    };
    let mut uniform = sheet(15, s, |_, _| 0.0, &[]);
    turn(&mut uniform);
    assert!(plan_insertions_spaced(&uniform, H, s).is_empty());
    let mut holed = sheet(15, s, |_, _| 0.0, &[(7, 7)]);
    turn(&mut holed);
    let (m0, q0) = totals(&holed);
    let ins = plan_insertions_spaced(&holed, H, s);
    assert_eq!(ins.len(), 1, "{} insertions", ins.len());
    assert!(
        ins[0].particle.x.norm() < 0.25 * s,
        "at {}",
        ins[0].particle.x
    );
    holed.edit(&ins, &[]).expect("edit");
    let (m1, q1) = totals(&holed);
    assert!((m1 - m0).abs() <= 1e-15 * m0 && (q1 - q0).norm() <= 1e-14 * q0.norm());
    // Curved (radius of curvature 10h, a paraboloid whose frame turns freely in its plane),
    // the paper's grid at `h` itself fills gaps that are not there; at three spacings not.
    let bowl = sheet(15, s, |x, y| (x * x + y * y) / (20.0 * H), &[]);
    assert!(plan_insertions(&bowl, H).len() > 20);
    assert!(plan_insertions_spaced(&bowl, H, s).is_empty());
}

/// A skin particle drained to 1e-9 of its mass goes into its nearest neighbour with its mass
/// and momentum (the heir's velocity the mass-weighted mean); a uniform skin, one only half as
/// heavy as its neighbours, a light skin whose only neighbours are films and a light film
/// lose nothing.
#[test]
fn a_light_particle_goes_into_its_nearest_neighbour_of_its_kind() {
    let s = H / 3.0;
    assert!(plan_light_removals(&sheet(9, s, |_, _| 0.0, &[]), H).is_empty());
    let light_at = |m: f64| {
        let mut p = sheet(9, s, |_, _| 0.0, &[]);
        let k = (0..p.len())
            .find(|&i| p.x[i].norm() < 1e-12)
            .expect("centre");
        p.m[k] = m;
        (p, k)
    };
    let (p, _) = light_at(0.5e-6);
    assert!(
        plan_light_removals(&p, H).is_empty(),
        "half as heavy is not light"
    );
    let (mut p, k) = light_at(1e-15);
    p.u[k] = Vector3::new(0.0, 0.0, 7.0);
    let (m0, q0) = totals(&p);
    let rem = plan_light_removals(&p, H);
    assert_eq!(rem.len(), 1, "{rem:?}");
    assert_eq!(rem[0].index, k);
    let (heir, share) = rem[0].heirs[0];
    assert_eq!(share, 1.0);
    let d = (p.x[heir] - p.x[k]).norm();
    assert!((d - s).abs() < 1e-12, "heir at {d}, not the nearest");
    p.edit(&[], &rem).expect("edit");
    let (m1, q1) = totals(&p);
    assert!((m1 - m0).abs() <= 1e-15 * m0 && (q1 - q0).norm() <= 1e-13 * q0.norm());
    assert!(plan_light_removals(&p, H).is_empty());
    // A light skin among films: films are not its kind.
    let (mut p, k) = light_at(LIGHT * 1e-3);
    for i in (0..p.len()).filter(|&i| i != k) {
        p.thickness[i] = 1e-4;
    }
    assert!(
        plan_light_removals(&p, H).is_empty(),
        "a skin merged into a film"
    );
    let (mut p, _) = light_at(LIGHT * 1e-3);
    p.thickness.iter_mut().for_each(|t| *t = 1e-4);
    assert!(
        plan_light_removals(&p, H).is_empty(),
        "a light film was removed"
    );
}
