//! Volume ↔ skin transitions (paper §8): a wall counts as filled; a crowded skin merges.

use codim::grid::MacGrid;
use codim::particles::{Codim, ParticleInit, Particles};
use codim::transitions::volume_transitions;
use nalgebra::Vector3;

/// A block of codim-0 particles on a lattice of spacing `s`, its lowest layer `s/2` above the
/// plane `z = 0`, and a grid of cell `h = 4 s` around it.
fn block_on_a_plane() -> (Particles, MacGrid, f64, f64) {
    let s = 0.001;
    let h = 4.0 * s;
    let mut p = Particles::new();
    for k in 0..12 {
        for j in 0..24 {
            for i in 0..24 {
                let x = Vector3::new(
                    0.008 + (i as f64 + 0.5) * s,
                    0.008 + (j as f64 + 0.5) * s,
                    (k as f64 + 0.5) * s,
                );
                p.push(ParticleInit {
                    m: 1000.0 * s * s * s,
                    r: 0.5 * s,
                    ..ParticleInit::at(x, Codim::Volume)
                });
            }
        }
    }
    // The grid starts below the plane, so the cells under the block are inside the solid.
    let grid = MacGrid::new([10, 10, 6], h, Vector3::new(0.0, 0.0, -h));
    (p, grid, s, h)
}

/// Bottom-layer particles away from the block's sides (more than `h` in), which only the
/// wall can expose.
fn bottom_inner(p: &Particles, s: f64, h: f64) -> Vec<usize> {
    (0..p.len())
        .filter(|&i| {
            let x = p.x[i];
            x.z < s
                && x.x > 0.008 + h + s
                && x.x < 0.008 + 0.024 - h - s
                && x.y > 0.008 + h + s
                && x.y < 0.008 + 0.024 - h - s
        })
        .collect()
}

#[test]
fn a_volume_resting_on_a_wall_grows_no_skin_against_it() {
    let plane = |x: &Vector3<f64>| x.z;
    let (mut free, grid, s, h) = block_on_a_plane();
    let bottom = bottom_inner(&free, s, h);
    assert!(bottom.len() > 50, "{} bottom particles", bottom.len());
    // Without the solid the bottom is an open surface: it becomes skin.
    let r_free = volume_transitions(&mut free, h, 0.0, 0.0, &grid.lattice(), None);
    let exposed = bottom
        .iter()
        .filter(|&&i| free.codim[i] == Codim::Sheet)
        .count();
    assert_eq!(exposed, bottom.len(), "{r_free:?}");
    // With the wall the bottom stays volume, while the top still becomes skin.
    let (mut wall, ..) = block_on_a_plane();
    let r_wall = volume_transitions(&mut wall, h, 0.0, 0.0, &grid.lattice(), Some(&plane));
    let exposed = bottom
        .iter()
        .filter(|&&i| wall.codim[i] == Codim::Sheet)
        .count();
    assert_eq!(exposed, 0, "{r_wall:?}");
    let top = (0..wall.len()).filter(|&i| wall.x[i].z > 11.0 * s).count();
    let top_skin = (0..wall.len())
        .filter(|&i| wall.x[i].z > 11.0 * s && wall.codim[i] == Codim::Sheet)
        .count();
    assert_eq!(top_skin, top, "{r_wall:?}");
}

#[test]
fn a_skin_pressed_between_volume_and_wall_becomes_volume() {
    let plane = |x: &Vector3<f64>| x.z;
    let (mut p, grid, s, h) = block_on_a_plane();
    let bottom = bottom_inner(&p, s, h);
    for &i in &bottom {
        p.codim[i] = Codim::Sheet;
        p.normal[i] = Vector3::new(0.0, 0.0, -1.0);
    }
    let mut free = p.clone();
    volume_transitions(&mut free, h, 0.0, 0.0, &grid.lattice(), None);
    assert!(bottom.iter().all(|&i| free.codim[i] == Codim::Sheet));
    volume_transitions(&mut p, h, 0.0, 0.0, &grid.lattice(), Some(&plane));
    assert!(bottom.iter().all(|&i| p.codim[i] == Codim::Volume));
}

#[test]
fn a_crowded_skin_gives_one_of_each_close_pair_to_the_volume_and_keeps_it_there() {
    let (mut p, grid, s, h) = block_on_a_plane();
    let plane = |x: &Vector3<f64>| x.z;
    volume_transitions(&mut p, h, 0.0, 0.0, &grid.lattice(), Some(&plane));
    // The top layer is skin now; crowd it: a second skin particle 0.2 s beside each of
    // some top particles away from the block's sides.
    let top: Vec<usize> = (0..p.len())
        .filter(|&i| {
            let x = p.x[i];
            x.z > 11.0 * s && (x.x - 0.02).abs() < 0.003 && (x.y - 0.02).abs() < 0.003
        })
        .collect();
    assert!(top.len() >= 16, "{} top particles", top.len());
    assert!(top.iter().all(|&i| p.codim[i] == Codim::Sheet));
    let first_new = p.len();
    for &i in &top {
        p.push(ParticleInit {
            m: p.m[i],
            r: p.r[i],
            ..ParticleInit::at(p.x[i] + Vector3::new(0.2 * s, 0.0, 0.0), Codim::Sheet)
        });
        let k = p.len() - 1;
        p.normal[k] = Vector3::z();
    }
    // And one coincident with a top particle (distance 0: a degenerate pair).
    p.push(ParticleInit {
        m: p.m[top[0]],
        r: p.r[top[0]],
        ..ParticleInit::at(p.x[top[0]], Codim::Sheet)
    });
    let k = p.len() - 1;
    p.normal[k] = Vector3::z();
    let added = p.len() - first_new;
    let skin = |p: &Particles| p.codim.iter().filter(|c| **c == Codim::Sheet).count();
    let before = skin(&p);
    let (mass, x) = (p.m.clone(), p.x.clone());
    // Without merging the pairs stay: neither rule sees them.
    let mut off = p.clone();
    let r_off = volume_transitions(&mut off, h, 0.0, 0.0, &grid.lattice(), Some(&plane));
    assert_eq!(skin(&off), before, "{r_off:?}");
    // Merging at 0.1 h = 0.4 s: the newer of each pair becomes volume (the coincident one
    // too), nothing else moves.
    let r = volume_transitions(&mut p, h, 0.1 * h, 0.0, &grid.lattice(), Some(&plane));
    assert_eq!(r.merged, added, "{r:?}");
    assert_eq!(r.to_sheet, 0, "{r:?}");
    assert!((first_new..p.len()).all(|i| p.codim[i] == Codim::Volume));
    assert!(top.iter().all(|&i| p.codim[i] == Codim::Sheet));
    assert_eq!(skin(&p), before - added);
    assert!(p.x.iter().all(|x| x.iter().all(|c| c.is_finite())));
    assert_eq!((p.m.clone(), p.x.clone()), (mass, x));
    // And the merged particles stay volume: the next call changes nothing.
    let again = volume_transitions(&mut p, h, 0.1 * h, 0.0, &grid.lattice(), Some(&plane));
    assert_eq!(again.to_sheet + again.to_volume, 0, "{again:?}");
}

#[test]
fn a_covered_volume_particle_stays_volume_while_a_hole_in_the_skin_is_still_exposed() {
    let (block, grid, s, h) = block_on_a_plane();
    let plane = |x: &Vector3<f64>| x.z;
    let centre = Vector3::new(0.02, 0.02, 0.0);
    let lateral = |x: &Vector3<f64>| (x - centre).xy().norm();
    let hole = 1.5 * h;
    // The top layer is skin, with a hole of radius 1.5 h in it.
    let mut p = Particles::new();
    for i in 0..block.len() {
        let x = block.x[i];
        let top = x.z > 11.0 * s;
        if top && lateral(&x) < hole {
            continue;
        }
        p.push(ParticleInit {
            m: block.m[i],
            r: block.r[i],
            ..ParticleInit::at(x, if top { Codim::Sheet } else { Codim::Volume })
        });
        if top {
            let k = p.len() - 1;
            p.normal[k] = Vector3::z();
        }
    }
    // A volume particle inside the skin layer, in the middle of a square of skin particles
    // 0.71 s away, far from the hole: its outward cone is empty, yet it is not exposed.
    let inside = p.len();
    let x = Vector3::new(0.008 + 4.0 * s, 0.008 + 4.0 * s, 11.5 * s);
    p.push(ParticleInit {
        m: p.m[0],
        r: p.r[0],
        ..ParticleInit::at(x, Codim::Volume)
    });
    let under_hole: Vec<usize> = (0..p.len())
        .filter(|&i| (p.x[i].z - 10.5 * s).abs() < 0.1 * s && lateral(&p.x[i]) < 4.0 * s)
        .collect();
    let far: Vec<usize> = (0..p.len())
        .filter(|&i| (p.x[i].z - 10.5 * s).abs() < 0.1 * s && lateral(&p.x[i]) > 8.0 * s)
        .collect();
    assert!(under_hole.len() >= 40 && far.len() > 100);
    let mut bare = p.clone();
    volume_transitions(&mut bare, h, 0.0, 0.0, &grid.lattice(), Some(&plane));
    assert_eq!(
        bare.codim[inside],
        Codim::Sheet,
        "without a cover distance it is exposed"
    );
    let r = volume_transitions(&mut p, h, 0.0, 0.4 * h, &grid.lattice(), Some(&plane));
    assert_eq!(p.codim[inside], Codim::Volume, "{r:?}");
    assert!(
        under_hole.iter().all(|&i| p.codim[i] == Codim::Sheet),
        "{r:?}"
    );
    assert!(far.iter().all(|&i| p.codim[i] == Codim::Volume), "{r:?}");
}

/// 2 → 3 (paper §8): a filament particle with no filament neighbour within `h` becomes a
/// droplet (tangent and area dropped, mass and velocity kept); a filament at spacing `h/3`
/// keeps every particle, and a fixed (ring) particle stays whatever its neighbours.
#[test]
fn a_lonely_filament_particle_becomes_a_droplet() {
    use codim::transitions::filament_transitions;
    let h = 0.01;
    let mut p = Particles::new();
    for i in 0..10 {
        let k = p.push(ParticleInit::at(
            Vector3::new(i as f64 * h / 3.0, 0.0, 0.0),
            Codim::Filament,
        ));
        p.normal[k] = Vector3::x();
        p.area[k] = 1e-6;
    }
    // Two lonely ones: 1.5 h and 3 h beyond the filament's end; a lonely fixed one.
    for (x, fixed) in [
        (3.0 * h + 1.5 * h, false),
        (3.0 * h + 3.0 * h, false),
        (-2.0 * h, true),
    ] {
        let k = p.push(ParticleInit {
            x: Vector3::new(x, 0.0, 0.0),
            u: Vector3::new(0.0, 1.0, 0.0),
            m: 2e-7,
            r: 1e-4,
            codim: Codim::Filament,
        });
        p.normal[k] = Vector3::x();
        p.area[k] = 1e-6;
        p.fixed[k] = fixed;
    }
    let n = filament_transitions(&mut p, h);
    assert_eq!(n, 2);
    assert!(p.codim[..10].iter().all(|c| *c == Codim::Filament));
    assert_eq!(
        &p.codim[10..],
        &[Codim::Droplet, Codim::Droplet, Codim::Filament]
    );
    for i in 10..12 {
        assert_eq!(
            (p.normal[i], p.area[i], p.m[i], p.r[i]),
            (Vector3::zeros(), 0.0, 2e-7, 1e-4)
        );
        assert_eq!(p.u[i], Vector3::new(0.0, 1.0, 0.0));
    }
    // Droplets do not come back.
    assert_eq!(filament_transitions(&mut p, h), 0);
}

/// A flat film of thickness `tau` (m) sampled on a square lattice of spacing `s` (m), in the
/// plane spanned by `e1, e2`, at the points `(i s, j s)` that `keep` accepts; mass `ρ τ s²`.
fn lattice_film(
    s: f64,
    tau: f64,
    n: i32,
    e1: Vector3<f64>,
    e2: Vector3<f64>,
    keep: impl Fn(f64, f64) -> bool,
) -> Particles {
    let mut p = Particles::new();
    for i in -n..=n {
        for j in -n..=n {
            let (a, b) = (i as f64 * s, j as f64 * s);
            if !keep(a, b) {
                continue;
            }
            let k = p.push(ParticleInit {
                x: a * e1 + b * e2,
                u: Vector3::new(0.1, -0.2, 0.3),
                m: 1000.0 * tau * s * s,
                r: 0.5 * s,
                codim: Codim::Sheet,
            });
            p.thickness[k] = tau;
            p.normal[k] = e1.cross(&e2);
            p.area[k] = s * s;
        }
    }
    p
}

/// 1 → 2 on a tilted disc film (radius 12 s, `h = 3 s`): every particle within 0.4 s of the
/// edge (no lattice point fits in its outward cone) becomes rim and none farther in than 1.5 s
/// does; a rim particle keeps its position, velocity and mass, its tangent lies along the edge
/// and in the plane, and its tube `ρ π r_p² l_p` holds exactly its mass. Nothing changes on a
/// second pass, and a filament particle inside the film stays one (no 2 → 1).
#[test]
fn a_films_edge_becomes_rim_and_its_inside_stays_film() {
    use codim::transitions::sheet_edge_transitions;
    let (s, tau) = (1e-3, 1e-4);
    let h = 3.0 * s;
    let big = 12.0 * s;
    let e1 = Vector3::new(1.0, 0.2, -0.1).normalize();
    let e2 = e1.cross(&Vector3::new(0.3, 1.0, 0.5)).normalize();
    let normal = e1.cross(&e2);
    let mut p = lattice_film(s, tau, 12, e1, e2, |a, b| a.hypot(b) <= big + 1e-12);
    let centre = p.len() / 2;
    p.codim[centre] = Codim::Filament;
    let before = p.clone();
    let n = sheet_edge_transitions(&mut p, h, 1000.0, None);
    let mut rims = 0;
    for i in 0..p.len() {
        let d = p.x[i];
        let radial = big - d.norm();
        if i == centre {
            assert_eq!(p.codim[i], Codim::Filament, "no 2 → 1");
            continue;
        }
        match p.codim[i] {
            Codim::Filament => {
                rims += 1;
                assert!(radial < 1.5 * s, "rim {:.2} s inside the edge", radial / s);
                assert_eq!(
                    (p.x[i], p.u[i], p.m[i]),
                    (before.x[i], before.u[i], before.m[i])
                );
                let l = (p.m[i] / (1000.0 * tau)).sqrt();
                let tube = 1000.0 * std::f64::consts::PI * p.r[i] * p.r[i] * l;
                assert!(
                    (tube / p.m[i] - 1.0).abs() < 1e-12,
                    "tube {tube} vs {}",
                    p.m[i]
                );
                assert_eq!(p.thickness[i], 0.0);
                let t = p.normal[i];
                assert!((t.norm() - 1.0).abs() < 1e-9);
                assert!(t.dot(&normal).abs() < 0.05, "tangent off the plane: {t}");
                assert!(
                    t.dot(&d.normalize()).abs() < 0.35,
                    "tangent across the edge: {t}"
                );
            }
            Codim::Sheet => assert!(
                radial > 0.4 * s,
                "edge particle {:.2} s in stayed film",
                radial / s
            ),
            c => panic!("{c:?}"),
        }
    }
    assert_eq!(n, rims);
    // About the perimeter over the spacing (2π · 12 = 75), not a second layer.
    assert!((60..=150).contains(&rims), "{rims} rim particles");
    assert_eq!(sheet_edge_transitions(&mut p, h, 1000.0, None), 0);
}

/// A film's edge on a solid is a contact line, not a rim: a square film whose `+e1` edge lies
/// 0.3 s short of a wall keeps that edge film, while its three free edges turn to rim; held
/// there by a ring instead, it keeps it too; a volume's skin (no thickness) with the same free
/// edges stays skin.
#[test]
fn a_film_edge_on_a_solid_and_a_skins_edge_stay_sheet() {
    use codim::transitions::sheet_edge_transitions;
    let (s, tau) = (1e-3, 1e-4);
    let h = 3.0 * s;
    let (e1, e2) = (Vector3::x(), Vector3::y());
    let square = |_: f64, _: f64| true;
    let wall = |x: &Vector3<f64>| 10.3 * s - x.x;
    let mut p = lattice_film(s, tau, 10, e1, e2, square);
    let n = sheet_edge_transitions(&mut p, h, 1000.0, Some(&wall));
    assert!(n > 0, "the free edges turn");
    for i in 0..p.len() {
        let x = p.x[i];
        let inner_y = x.y.abs() < 10.0 * s - 3.0 * s - 1e-9;
        if x.x > 9.5 * s && inner_y {
            assert_eq!(p.codim[i], Codim::Sheet, "contact line at {x}");
        }
        if x.x < -9.5 * s || (x.y.abs() > 9.5 * s && x.x < 7.0 * s) {
            assert_eq!(p.codim[i], Codim::Filament, "free edge at {x}");
        }
    }
    // The same film held along its +e1 edge by a ring's fixed particles in its plane, beside
    // the edge particles (half a spacing along the edge), not in their outward cones.
    let mut held = lattice_film(s, tau, 10, e1, e2, square);
    for j in -10..10 {
        let k = held.push(ParticleInit::at(
            Vector3::new(10.0 * s, (j as f64 + 0.5) * s, 0.0),
            Codim::Filament,
        ));
        held.fixed[k] = true;
    }
    sheet_edge_transitions(&mut held, h, 1000.0, None);
    for i in 0..held.len() {
        let x = held.x[i];
        if !held.fixed[i] && x.x > 9.5 * s && x.y.abs() < 7.0 * s {
            assert_eq!(held.codim[i], Codim::Sheet, "held edge at {x}");
        }
    }
    let mut skin = lattice_film(s, tau, 10, e1, e2, square);
    skin.thickness.iter_mut().for_each(|t| *t = 0.0);
    assert_eq!(sheet_edge_transitions(&mut skin, h, 1000.0, None), 0);
}

/// A free disc film (radius 10 mm, τ = 0.1 mm, σ = 0.03 N/m) retracts from its edge once the
/// edge has turned into rim: after 5 steps of 0.5 ms, the transient in which the rim starts
/// from rest, its edge (the outermost film or rim particle) has moved in by the Taylor–Culick
/// distance `√(2σ/(ρτ)) t` = 1.94 mm within 25% (measured 1.54 mm), mass exact, everything
/// finite. Without rim tension the edge moves a quarter of that at most (measured 0.12 mm).
#[test]
fn a_free_films_edge_retracts_at_about_the_taylor_culick_speed() {
    use codim::scene;
    use codim::sim::Simulation;
    let run = |effects: &str| {
        let text = super::energy::disc_film(effects, 0.0005, 0.0025, "");
        let s = scene::parse(&text, "culick").expect("scene");
        let steps = s.total_steps();
        let mut sim = Simulation::new(s).expect("simulation");
        let m0: f64 = sim.state.particles.m.iter().sum();
        for _ in 0..steps {
            sim.step().expect("step");
        }
        let p = &sim.state.particles;
        assert!(p
            .x
            .iter()
            .chain(&p.u)
            .all(|v| v.iter().all(|c| c.is_finite())));
        let m1: f64 = p.m.iter().sum();
        assert!((m1 - m0).abs() < 1e-12 * m0, "mass {m0} → {m1}");
        let edge = (0..p.len())
            .filter(|&i| matches!(p.codim[i], Codim::Sheet | Codim::Filament))
            .map(|i| p.x[i].xy().norm())
            .fold(0.0, f64::max);
        (0.01 - edge, sim.time(), p.count_by_codim())
    };
    let culick = (2.0 * 0.03 / (1000.0 * 1e-4_f64)).sqrt();
    let (moved, t, codims) = run(r#""surface-tension", "rim-tension", "transitions""#);
    println!(
        "edge moved {moved:.3e} m in {t} s, Taylor–Culick {:.3e} m; codims {codims:?}",
        culick * t
    );
    assert!(codims[2] > 0, "the edge turned into rim");
    assert!(
        (moved / (culick * t) - 1.0).abs() < 0.25,
        "edge moved {moved} m, Taylor–Culick {} m",
        culick * t
    );
    let (still, _, _) = run(r#""surface-tension", "transitions""#);
    println!("without rim tension the edge moved {still:.3e} m");
    assert!(
        still < 0.25 * moved,
        "without rim tension the edge moved {still} m"
    );
}

/// Degenerate neighbourhoods for 1 → 2: a film of two particles, five coincident film
/// particles and a film particle of zero mass on a film's edge. The first two change nothing
/// (no edge to speak of, no direction to a neighbour); the massless one becomes rim with
/// radius 0; every value stays finite.
#[test]
fn sheet_edges_of_degenerate_films_stay_finite() {
    use codim::transitions::sheet_edge_transitions;
    let (s, tau) = (1e-3, 1e-4);
    let h = 3.0 * s;
    let mut two = lattice_film(s, tau, 1, Vector3::x(), Vector3::y(), |a, b| {
        b == 0.0 && a >= 0.0
    });
    assert_eq!(two.len(), 2);
    assert_eq!(sheet_edge_transitions(&mut two, h, 1000.0, None), 0);
    let mut same = lattice_film(s, tau, 0, Vector3::x(), Vector3::y(), |_, _| true);
    for _ in 0..4 {
        let k = same.push(ParticleInit {
            x: same.x[0],
            u: same.u[0],
            m: same.m[0],
            r: same.r[0],
            codim: Codim::Sheet,
        });
        same.thickness[k] = tau;
    }
    assert_eq!(sheet_edge_transitions(&mut same, h, 1000.0, None), 0);
    let mut film = lattice_film(s, tau, 6, Vector3::x(), Vector3::y(), |_, _| true);
    let corner = (0..film.len())
        .max_by(|&i, &j| {
            film.x[i]
                .x
                .total_cmp(&film.x[j].x)
                .then(film.x[i].y.total_cmp(&film.x[j].y))
        })
        .unwrap();
    film.m[corner] = 0.0;
    assert!(sheet_edge_transitions(&mut film, h, 1000.0, None) > 0);
    assert_eq!(film.codim[corner], Codim::Filament);
    assert_eq!(film.r[corner], 0.0);
    for p in [&two, &same, &film] {
        assert!(p.r.iter().chain(&p.thickness).all(|v| v.is_finite()));
        assert!(p.normal.iter().all(|n| n.iter().all(|c| c.is_finite())));
    }
}

/// A rim gathers the film it reaches: a straight rim of 10 particles along x at y = 0 beside a
/// film of spacing `s` (τ = 0.1 mm, so `l_p = s`) at y = 0.5 s, s, 1.5 s, … Film particles
/// closer than 0.75 `l_p` to a rim particle go into the nearest one: the first film row
/// (0.5 s away) and no other; mass, momentum and the particle count add up exactly; a rim
/// particle's radius grows as the square root of its mass; nothing else moves.
#[test]
fn a_rim_takes_up_the_film_it_reaches_with_mass_and_momentum_exact() {
    use codim::transitions::rim_accretion;
    let (s, tau, rho) = (5e-4, 1e-4, 1000.0);
    let m = rho * tau * s * s;
    let mut p = Particles::new();
    for k in 0..10 {
        let i = p.push(ParticleInit {
            u: Vector3::new(0.0, 0.8, 0.0),
            m: 4.0 * m,
            r: 1e-4,
            ..ParticleInit::at(Vector3::new(k as f64 * s, 0.0, 0.0), Codim::Filament)
        });
        p.normal[i] = Vector3::x();
    }
    for row in 0..4 {
        for k in 0..10 {
            let x = Vector3::new(k as f64 * s, (0.5 + row as f64) * s, 0.0);
            let i = p.push(ParticleInit {
                u: Vector3::new(0.0, -0.1, 0.0),
                m,
                ..ParticleInit::at(x, Codim::Sheet)
            });
            p.thickness[i] = tau;
            p.normal[i] = Vector3::z();
        }
    }
    let (m0, q0) = (
        p.m.iter().sum::<f64>(),
        p.m.iter()
            .zip(&p.u)
            .map(|(m, u)| u * *m)
            .sum::<Vector3<f64>>(),
    );
    let before = p.clone();
    let gathered = rim_accretion(&mut p, 2.0 * s, rho, codim::transitions::REACH);
    assert_eq!(gathered.len(), 10, "one film row");
    assert!(gathered
        .iter()
        .all(|g| (before.x[g.index].y - 0.5 * s).abs() < 1e-12));
    for k in 0..10 {
        assert!(
            (p.r[k] - 1e-4 * (5.0f64 / 4.0).sqrt()).abs() < 1e-12,
            "radius {}",
            p.r[k]
        );
        assert_eq!(p.x[k], before.x[k], "a rim particle moved");
    }
    p.edit(&[], &gathered).expect("edit");
    let (m1, q1) = (
        p.m.iter().sum::<f64>(),
        p.m.iter()
            .zip(&p.u)
            .map(|(m, u)| u * *m)
            .sum::<Vector3<f64>>(),
    );
    assert_eq!(p.len(), 40);
    assert!((m1 - m0).abs() <= 1e-15 * m0 && (q1 - q0).norm() <= 1e-12 * q0.norm());
    // Each rim particle: (4 m · 0.8 − m · 0.1) / 5 m.
    assert!((p.u[0].y - (3.2 - 0.1) / 5.0).abs() < 1e-12, "{}", p.u[0].y);
}

/// The rim of a retracting free film (`codim validate taylor-culick`'s default: disc of 10 mm,
/// τ = 0.1 mm, σ = 0.03 N/m, Δx = 1 mm, sampling 2, Δt = 0.5 ms, and σ = 0.01 N/m) moves at
/// Culick's `√(2σ/(ρτ))` within 5% (6% at σ = 0.01 N/m) between 0.8 R and 0.3 R, the mass exactly kept, and about
/// half the released surface energy in motion (Culick's inelastic rim: half).
#[test]
fn a_free_films_rim_retracts_at_the_taylor_culick_speed() {
    use codim::validate::taylor_culick::{run, Params};
    for sigma in [0.03, 0.01] {
        let p = Params {
            sigma,
            ..Params::default()
        };
        let r = run(&p, &mut |_, _| {}).expect("retraction");
        let e = r.relative_error.expect("a rim speed");
        println!(
            "σ = {sigma}: rim {:.4} m/s, Culick {:.4} m/s ({:+.2}%), kinetic share {:.2}",
            r.rim_speed.unwrap_or(0.0),
            r.culick,
            100.0 * e,
            r.kinetic_share
        );
        // σ = 0.01 N/m ran at +4.3% until the rim's radius followed its mass and length
        // (`a_rims_radius_is_that_of_the_tube_of_its_mass_and_length`), now +5.2%: the
        // thicker, truer rim of a shrinking circle pulls itself in harder (docs/validation.md).
        let bound = if sigma == 0.03 { 0.05 } else { 0.06 };
        assert!(e.abs() < bound, "σ = {sigma}: {:+.2}%", 100.0 * e);
        assert!((r.mass.1 - r.mass.0).abs() <= 1e-12 * r.mass.0);
        assert!(r.kinetic_share > 0.35 && r.kinetic_share < 0.75);
    }
}

/// A bursting bubble (`codim validate bursting-bubble`'s default: R₀ = 20 mm, hole 3 mm,
/// τ = 25 µm, σ = 0.03 N/m, Δx = 1 mm, sampling 2, Δt = 0.25 ms), held at its radius by its
/// gas: the rim runs over the sphere at Culick's `√(2σ/(ρτ))` within 10% while it travels
/// from 2h to R₀/3 past the hole's edge; the gas that holds the film stands for the intact
/// bubble's `4σ/R₀` within 2% (a check of the film's curvature force), the mass is exact.
/// Without the gas the film falls inwards at `2V²/R₀` at first (`4σ/(ρτR₀)`), so its mean
/// radius has lost `V²t²/R₀` after a time `t`, within 15%.
#[test]
fn a_bursting_bubbles_rim_runs_over_the_sphere_at_the_taylor_culick_speed() {
    use codim::validate::bursting_bubble::{run, Gas, Params};
    let held = Params {
        travel: 0.4,
        ..Params::default()
    };
    let r = run(&held, &mut |_, _| {}).expect("burst");
    let e = r.relative_error.expect("a rim speed");
    let (dp, laplace) = r.gas_pressure.expect("the held gas");
    println!(
        "held: rim {:.4} m/s, Culick {:.4} m/s ({:+.2}%), gas {dp:.3} Pa against {laplace:.3} Pa, film radius {:?}",
        r.rim_speed.unwrap_or(0.0),
        r.culick,
        100.0 * e,
        r.film_radius
    );
    assert!(e.abs() < 0.10, "{:+.2}%", 100.0 * e);
    assert!((dp / laplace - 1.0).abs() < 0.02, "{dp} Pa");
    assert!((r.film_radius.1 / held.radius - 1.0).abs() < 1e-3);
    assert!((r.mass.1 - r.mass.0).abs() <= 1e-12 * r.mass.0);
    let free = Params {
        gas: Gas::None,
        travel: 0.2,
        ..Params::default()
    };
    let r = run(&free, &mut |_, _| {}).expect("collapse");
    let early: Vec<_> = r.samples.iter().filter(|s| s.t <= 0.0025).collect();
    let last = early.last().expect("samples");
    let fallen = free.radius - last.film_radius;
    let expected = r.culick * r.culick * last.t * last.t / free.radius;
    println!(
        "no gas: fallen {fallen:.4e} m in {} s against {expected:.4e} m",
        last.t
    );
    assert!(
        (fallen / expected - 1.0).abs() < 0.15,
        "{fallen} against {expected}"
    );
}

#[test]
fn a_change_back_within_ten_steps_is_a_reversal_and_a_later_one_is_not() {
    use codim::transitions::{record_codim_changes, REVERSAL_STEPS};
    let (v, s, f) = (Codim::Volume, Codim::Sheet, Codim::Filament);
    let mut changes = Vec::new();
    // Step 5: particle 0 volume → skin, particle 1 skin → rim.
    assert_eq!(
        record_codim_changes(&mut changes, &[v, s, v], &[s, f, v], 5),
        0
    );
    // Step 6: particle 0 back to volume (a flicker); particle 1 on to droplet (no reversal).
    assert_eq!(
        record_codim_changes(&mut changes, &[s, f, v], &[v, Codim::Droplet, v], 6),
        1
    );
    // Particle 0 back to skin, but REVERSAL_STEPS + 1 steps after it left it: not counted.
    let late = 6 + REVERSAL_STEPS + 1;
    assert_eq!(
        record_codim_changes(
            &mut changes,
            &[v, Codim::Droplet, v],
            &[s, Codim::Droplet, v],
            late
        ),
        0
    );
    // A new particle (appended) has no history.
    assert_eq!(
        record_codim_changes(
            &mut changes,
            &[s, Codim::Droplet, v, v],
            &[s, Codim::Droplet, v, s],
            late + 1
        ),
        0
    );
    assert_eq!(changes.len(), 4);
}

#[test]
fn a_droplet_that_touches_the_volume_or_a_film_merges_into_it_with_mass_and_momentum_exact() {
    use codim::transitions::droplet_merging;
    let (p0, _grid, s, h) = block_on_a_plane();
    let mut p = p0;
    let top = p.x.iter().map(|x| x.z).fold(f64::MIN, f64::max);
    // A particle of the top layer: the drops go straight above it.
    let mid =
        *p.x.iter()
            .filter(|x| x.z == top)
            .nth(3)
            .expect("a top layer");
    let drop = |p: &mut Particles, x: Vector3<f64>, r: f64| {
        p.push(ParticleInit {
            m: 1000.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r,
            r,
            u: Vector3::new(0.0, 0.0, -0.5),
            ..ParticleInit::at(x, Codim::Droplet)
        });
        p.len() - 1
    };
    // Touching: its centre 0.4 s + r above a top particle (radius s/2); the other farther.
    let r = 0.4 * s;
    let touching = drop(&mut p, Vector3::new(mid.x, mid.y, top + r + 0.4 * s), r);
    let far = drop(
        &mut p,
        Vector3::new(mid.x, mid.y, top + 3.0 * r + 2.0 * s),
        r,
    );
    // A film patch far from the block, and a drop touching it.
    p.push(ParticleInit {
        m: 1000.0 * 1e-4 * s * s,
        r: 0.5 * s,
        ..ParticleInit::at(Vector3::new(mid.x, mid.y, top + 10.0 * s), Codim::Sheet)
    });
    let film = p.len() - 1;
    p.thickness[film] = 1e-4;
    p.normal[film] = Vector3::z();
    let on_film = drop(
        &mut p,
        Vector3::new(mid.x + 0.5 * s, mid.y, top + 10.0 * s),
        r,
    );
    let m0: f64 = p.m.iter().sum();
    let mom0: Vector3<f64> = (0..p.len()).map(|i| p.m[i] * p.u[i]).sum();
    let (m_film, m_drop) = (p.m[film], p.m[on_film]);
    let removals = droplet_merging(&mut p, h);
    let gone: Vec<usize> = removals.iter().map(|r| r.index).collect();
    assert_eq!(
        gone,
        vec![touching, on_film],
        "the touching drops merge, the far one flies"
    );
    assert!(
        (p.thickness[film] / 1e-4 - (m_film + m_drop) / m_film).abs() < 1e-12,
        "the film patch thickens with the liquid it took"
    );
    p.edit(&[], &removals).expect("edit");
    assert_eq!(p.indices_of(Codim::Droplet).len(), 1);
    let _ = far;
    let m1: f64 = p.m.iter().sum();
    let mom1: Vector3<f64> = (0..p.len()).map(|i| p.m[i] * p.u[i]).sum();
    assert!((m1 - m0).abs() <= 1e-14 * m0, "mass {m0:e} → {m1:e}");
    assert!((mom1 - mom0).norm() <= 1e-12 * mom0.norm(), "momentum");
}

/// A slab of liquid `layers` volume layers thick between two skins, spacing `s`, 12 × 12
/// particles across.
fn slab(s: f64, layers: usize) -> Particles {
    let mut p = Particles::default();
    for k in 0..layers + 2 {
        let codim = if k == 0 || k == layers + 1 {
            Codim::Sheet
        } else {
            Codim::Volume
        };
        for a in 0..12 {
            for b in 0..12 {
                let x = Vector3::new(a as f64 * s, b as f64 * s, k as f64 * s);
                p.push(ParticleInit {
                    m: 1000.0 * s * s * s,
                    r: 0.5 * s,
                    ..ParticleInit::at(x, codim)
                });
                let i = p.len() - 1;
                if codim == Codim::Sheet {
                    p.normal[i] = Vector3::new(0.0, 0.0, if k == 0 { -1.0 } else { 1.0 });
                }
            }
        }
    }
    p
}

#[test]
fn liquid_thinner_than_the_threshold_becomes_film_and_thicker_liquid_stays_volume() {
    use codim::transitions::thin_volume_transitions;
    let (s, h) = (0.25e-3, 1e-3);
    // One volume layer between skins 2s = 0.5 mm apart, threshold 0.6 mm: all film, each
    // particle marked with the slab's thickness.
    let mut p = slab(s, 1);
    let m0: f64 = p.m.iter().sum();
    let x0 = p.x.clone();
    let n = thin_volume_transitions(&mut p, h, 0.6e-3);
    assert_eq!(n, p.len(), "the whole slab is film");
    assert!(p.codim.iter().all(|c| *c == Codim::Sheet));
    assert!(
        p.thickness.iter().all(|t| (t - 2.0 * s).abs() < 1e-12),
        "thickness {:?}",
        p.thickness
            .iter()
            .fold((f64::MAX, f64::MIN), |a, t| (a.0.min(*t), a.1.max(*t)))
    );
    assert_eq!(p.x, x0, "positions stay");
    assert_eq!(p.m.iter().sum::<f64>(), m0);
    // Skins 3s = 0.75 mm apart with the same threshold: nothing changes; with 0.8 mm it does.
    let mut p = slab(s, 2);
    assert_eq!(thin_volume_transitions(&mut p, h, 0.6e-3), 0);
    assert!(p.thickness.iter().all(|t| *t == 0.0));
    assert!(thin_volume_transitions(&mut p, h, 0.8e-3) > 0);
    // A slab thicker than the support (skins 1.5 mm apart): the cones never see both skins.
    let mut p = slab(s, 5);
    assert_eq!(thin_volume_transitions(&mut p, h, 1e-3), 0);
}

/// A volume block with a skin on top; the volume under the half `x > 0` is gone. Skin particles
/// farther than the reach `h` from every volume particle become free film (thickness from mass
/// and area, mass, velocity and position kept); those within it stay the volume's skin; a
/// second pass releases nothing more (nothing turns back), and a fixed particle stays.
#[test]
fn a_skin_left_without_volume_becomes_free_film_with_mass_and_momentum_kept() {
    let (s, h, rho) = (0.001, 0.002, 1000.0);
    let mut p = Particles::new();
    for i in -10..10 {
        for j in -4..4 {
            let x = (i as f64 + 0.5) * s;
            let y = (j as f64 + 0.5) * s;
            for k in 0..4 {
                if x < 0.0 {
                    p.push(ParticleInit {
                        m: rho * s * s * s,
                        ..ParticleInit::at(Vector3::new(x, y, (k as f64 + 0.5) * s), Codim::Volume)
                    });
                }
            }
            let k = p.push(ParticleInit {
                u: Vector3::new(0.1, 0.02 * j as f64, -0.3),
                m: rho * s * s * s,
                ..ParticleInit::at(Vector3::new(x, y, 4.5 * s), Codim::Sheet)
            });
            p.area[k] = s * s;
            p.normal[k] = Vector3::z();
        }
    }
    let fixed = p.push(ParticleInit::at(
        Vector3::new(0.009, 0.0, 4.5 * s),
        Codim::Sheet,
    ));
    p.fixed[fixed] = true;
    let before = p.clone();
    let n = codim::transitions::skin_release(&mut p, h, rho, None);
    // Distance from the nearest volume particle (x = −0.5 s, 4 layers below the top at 3.5 s).
    let far = |i: usize| {
        let dx = (before.x[i].x + 0.5 * s).max(0.0);
        (dx * dx + s * s).sqrt() >= h
    };
    let mut released = 0;
    for i in 0..p.len() {
        assert_eq!(
            (p.m[i], p.x[i], p.u[i]),
            (before.m[i], before.x[i], before.u[i])
        );
        assert_eq!(p.codim[i], before.codim[i]);
        if before.codim[i] != Codim::Sheet || i == fixed {
            assert_eq!(p.thickness[i], before.thickness[i]);
            continue;
        }
        if far(i) {
            released += 1;
            let tau = before.m[i] / (rho * before.area[i]);
            assert!(
                (p.thickness[i] - tau).abs() < 1e-12 * tau,
                "τ = {}",
                p.thickness[i]
            );
        } else {
            assert!(p.is_volume_skin(i), "skin {i} at x = {} released", p.x[i].x);
        }
    }
    assert_eq!(n, released);
    assert!(released >= 8 * 8, "{released} released");
    assert_eq!(codim::transitions::skin_release(&mut p, h, rho, None), 0);
}

/// A sampled drop (volume and skin, every sampling the scenes use) releases no skin at the
/// default reach `h`: its skin lies on its volume.
#[test]
fn a_drops_skin_is_not_released() {
    for sampling in [2, 3, 4] {
        let text = format!(
            r#"name = "drop"
effects = ["surface-tension", "transitions"]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.016, 0.016, 0.016]
cell_size = 0.001
[time]
dt = 0.001
duration = 0.001
[fluid]
surface_tension = 0.03
[numerics]
sampling = {sampling}
[[emitter]]
kind = "sphere"
center = [0.008, 0.008, 0.008]
radius = 0.005
"#
        );
        let sc = codim::scene::parse(&text, "drop").expect("scene");
        let sim = codim::sim::Simulation::new(sc).expect("simulation");
        let mut p = sim.state.particles.clone();
        let skins = (0..p.len()).filter(|&i| p.is_volume_skin(i)).count();
        assert!(skins > 100, "{skins} skin particles");
        assert_eq!(
            codim::transitions::skin_release(&mut p, 0.001, 1000.0, None),
            0
        );
    }
}

/// A jet's nozzle counts as filled while the jet emits: the block's bottom face, lying on a
/// nozzle disc at `z = 0` pointing up, stays volume over the disc (it is where the liquid comes
/// from, not a free surface), while the top becomes skin; beyond the disc's radius the bottom
/// is exposed as before.
#[test]
fn the_face_a_jet_leaves_its_nozzle_by_is_not_exposed() {
    use codim::step::transitions::Nozzle;
    let (mut p, grid, s, h) = block_on_a_plane();
    let bottom = bottom_inner(&p, s, h);
    let nozzle = Nozzle {
        center: Vector3::new(0.02, 0.02, 0.0),
        direction: Vector3::z(),
        radius: 0.004,
        active: (0.0, f64::INFINITY),
        speed: 0.1,
        pipe: false,
    };
    let phi = |x: &Vector3<f64>| nozzle.phi(x, h);
    let r = volume_transitions(&mut p, h, 0.0, 0.0, &grid.lattice(), Some(&phi));
    let over = |i: usize| (p.x[i].xy() - nozzle.center.xy()).norm() < nozzle.radius - 2.0 * s;
    let beyond = |i: usize| (p.x[i].xy() - nozzle.center.xy()).norm() > nozzle.radius + 2.0 * s;
    let (mut on, mut off) = (0, 0);
    for &i in &bottom {
        if over(i) {
            on += 1;
            assert_eq!(p.codim[i], Codim::Volume, "over the nozzle: {r:?}");
        } else if beyond(i) {
            off += 1;
            assert_eq!(p.codim[i], Codim::Sheet, "beside the nozzle: {r:?}");
        }
    }
    assert!(on >= 9 && off > 20, "{on} over, {off} beside");
    let top = (0..p.len()).filter(|&i| p.x[i].z > 11.0 * s);
    assert!(top.into_iter().all(|i| p.codim[i] == Codim::Sheet));
}

/// A one-particle hole inside a film is not an edge: on a lattice of 0.4h × 0.5h (so the
/// neighbourhood's least-spread axis `b2` is the 0.5h one) without the particle at (0, 0.5h),
/// the paper's cones along `±b2` find the `+b2` one empty (the neighbours at (±0.4h, 0.5h) lie
/// 39° off it, outside the π/6 cone) and turn the particle at the origin into rim; with the
/// open angle (default 120°) its neighbours, which leave no gap wider than 78°, keep it film.
#[test]
fn a_one_particle_hole_inside_a_film_is_no_edge() {
    use codim::transitions::{sheet_edge_transitions, sheet_edge_transitions_open};
    let (h, tau) = (0.001, 1e-4);
    let film = || {
        let mut p = Particles::new();
        for i in -6..=6 {
            for j in -6..=6 {
                if (i, j) == (0, 1) {
                    continue;
                }
                let k = p.push(ParticleInit {
                    x: Vector3::new(0.4 * h * i as f64, 0.5 * h * j as f64, 0.0),
                    u: Vector3::zeros(),
                    m: 1000.0 * tau * 0.2 * h * h,
                    r: 0.0,
                    codim: Codim::Sheet,
                });
                p.thickness[k] = tau;
                p.normal[k] = Vector3::z();
            }
        }
        p
    };
    let origin = |p: &Particles| {
        (0..p.len())
            .find(|&i| p.x[i].norm() < 1e-12)
            .expect("the origin")
    };
    let mut paper = film();
    sheet_edge_transitions_open(&mut paper, h, 1000.0, None, 0.0);
    assert_eq!(
        paper.codim[origin(&paper)],
        Codim::Filament,
        "the cones alone"
    );
    let mut ours = film();
    sheet_edge_transitions(&mut ours, h, 1000.0, None);
    assert_eq!(
        ours.codim[origin(&ours)],
        Codim::Sheet,
        "with the open angle"
    );
    // The lattice's outer edge is still an edge.
    let corner = (0..ours.len())
        .find(|&i| (ours.x[i] - Vector3::new(0.0, -3.0 * h, 0.0)).norm() < 1e-12)
        .expect("the bottom edge's middle");
    assert_eq!(ours.codim[corner], Codim::Filament);
}

/// A free film meeting the volume becomes its skin, and stays: a film layer a quarter of `h`
/// above a block's top layer of volume is captured (thickness 0, mass, momentum and position
/// kept), one at 0.8 h is not, a fixed film particle is not; the captured skins are then not
/// released at the release's reach `h` (they lie within `h / 2` of the volume), and what was
/// left free stays free.
#[test]
fn a_film_that_meets_the_volume_becomes_its_skin_and_is_not_released_again() {
    use codim::transitions::{film_capture, skin_release, CAPTURE_SHARE};
    let (s, h, rho) = (0.0005, 0.001, 1000.0);
    let mut p = Particles::default();
    for k in 0..4 {
        for j in 0..8 {
            for i in 0..8 {
                p.push(ParticleInit {
                    m: rho * s * s * s,
                    ..ParticleInit::at(
                        Vector3::new(i as f64 * s, j as f64 * s, k as f64 * s),
                        Codim::Volume,
                    )
                });
            }
        }
    }
    let top = 3.0 * s;
    let mut near = Vec::new();
    let mut far = Vec::new();
    for (z, list) in [(top + 0.25 * h, &mut near), (top + 0.8 * h, &mut far)] {
        for j in 0..8 {
            for i in 0..8 {
                let k = p.push(ParticleInit {
                    u: Vector3::new(0.0, 0.0, -0.5),
                    m: rho * s * s * 1e-4,
                    ..ParticleInit::at(Vector3::new(i as f64 * s, j as f64 * s, z), Codim::Sheet)
                });
                p.thickness[k] = 1e-4;
                p.normal[k] = Vector3::z();
                list.push(k);
            }
        }
    }
    p.fixed[near[0]] = true;
    let before = p.clone();
    let n = film_capture(&mut p, CAPTURE_SHARE * h);
    assert_eq!(n, near.len() - 1);
    for &i in &near[1..] {
        assert_eq!((p.codim[i], p.thickness[i]), (Codim::Sheet, 0.0));
    }
    assert!(p.thickness[near[0]] > 0.0, "a fixed particle stays film");
    for &i in &far {
        assert_eq!(p.thickness[i], 1e-4);
    }
    assert_eq!((&p.x, &p.u, &p.m), (&before.x, &before.u, &before.m));
    assert_eq!(skin_release(&mut p, h, rho, None), 0);
    assert_eq!(film_capture(&mut p, CAPTURE_SHARE * h), 0);
}

/// A square film patch of `n × n` particles of spacing `s` in the plane `z = z0`, each of
/// thickness `tau` and velocity `(0, 0, w)`, its lattice shifted by `shift` in x and y.
fn film_patch(p: &mut Particles, n: usize, s: f64, z0: f64, w: f64, shift: f64) {
    let tau = 1e-4;
    for j in 0..n {
        for i in 0..n {
            p.push(ParticleInit {
                m: 1000.0 * tau * s * s,
                r: 0.5 * s,
                u: Vector3::new(0.0, 0.0, w),
                ..ParticleInit::at(
                    Vector3::new((i as f64 + shift) * s, (j as f64 + shift) * s, z0),
                    Codim::Sheet,
                )
            });
            let k = p.len() - 1;
            p.thickness[k] = tau;
            p.normal[k] = if (i + j) % 2 == 0 {
                Vector3::z()
            } else {
                -Vector3::z()
            };
        }
    }
}

fn totals(p: &Particles) -> (f64, Vector3<f64>, Vector3<f64>) {
    let m: f64 = p.m.iter().sum();
    let mom: Vector3<f64> = (0..p.len()).map(|i| p.m[i] * p.u[i]).sum();
    let com: Vector3<f64> = (0..p.len()).map(|i| p.m[i] * p.x[i]).sum::<Vector3<f64>>() / m;
    (m, mom, com)
}

/// Two parallel film patches (spacing `s`, support `h = 2 s`) `0.4 h` apart merge pairwise
/// into one film on their mid-plane, twice as thick, with mass, momentum and centre of mass
/// exact; one patch alone, a flat or a curved one, merges nothing; normals of either sign.
#[test]
fn two_films_that_meet_merge_into_one_with_mass_momentum_and_centre_exact() {
    use codim::transitions::film_merging;
    let (s, h, dt) = (5e-4, 1e-3, 1e-4);
    let delta = 0.5 * h;
    let mut p = Particles::new();
    film_patch(&mut p, 8, s, 0.0, 0.3, 0.0);
    let alone = p.clone();
    film_patch(&mut p, 8, s, 0.4 * h, -0.1, 0.1);
    let (m0, mom0, com0) = totals(&p);
    let removals = film_merging(&mut p, delta, dt, h);
    assert_eq!(
        removals.len(),
        64,
        "every particle finds its partner across"
    );
    p.edit(&[], &removals).expect("edit");
    assert_eq!(p.len(), 64);
    let (m1, mom1, com1) = totals(&p);
    assert!((m1 - m0).abs() <= 1e-14 * m0, "mass {m0:e} → {m1:e}");
    assert!((mom1 - mom0).norm() <= 1e-12 * mom0.norm(), "momentum");
    assert!((com1 - com0).norm() <= 1e-15, "centre of mass");
    for i in 0..p.len() {
        assert!((p.x[i].z - 0.2 * h).abs() < 1e-15, "on the mid-plane");
        assert!(
            (p.thickness[i] / 2e-4 - 1.0).abs() < 1e-12,
            "twice as thick"
        );
        assert!((p.u[i].z - 0.1).abs() < 1e-12, "the pair's mean velocity");
    }
    // One patch alone (its neighbours beside it), and the same patch bent onto a cylinder of
    // radius 2h (neighbours off its tangent plane by s²/4h): nothing merges.
    let mut one = alone.clone();
    assert!(film_merging(&mut one, delta, dt, h).is_empty());
    let mut bent = alone;
    let r = 2.0 * h;
    for i in 0..bent.len() {
        let a = bent.x[i].x / r;
        bent.x[i] = Vector3::new(r * a.sin(), bent.x[i].y, r * (1.0 - a.cos()));
        bent.normal[i] = Vector3::new(-a.sin(), 0.0, a.cos());
    }
    assert!(film_merging(&mut bent, delta, dt, h).is_empty());
}

/// Films flying at each other faster than `δ/Δt` merge before they cross; the same films
/// farther than `δ` apart and slower, or separating within `δ`, do not merge; fixed
/// particles, films within `h` of a ring, a single particle off a sheet and `δ = 0` never do.
#[test]
fn films_merge_before_they_would_cross_and_not_while_they_separate() {
    use codim::transitions::film_merging;
    let (s, h) = (5e-4, 1e-3);
    let delta = 0.5 * h;
    let pair = |gap: f64, w: f64| {
        let mut p = Particles::new();
        film_patch(&mut p, 6, s, 0.0, w, 0.0);
        film_patch(&mut p, 6, s, gap, -w, 0.0);
        p
    };
    // 0.9 h apart at 1 m/s each: they would cross within a step of 0.5 ms (2 m/s × 0.5 ms
    // = h), not within one of 0.1 ms (0.2 h closer, still 0.7 h apart).
    assert_eq!(
        film_merging(&mut pair(0.9 * h, 1.0), delta, 5e-4, h).len(),
        36
    );
    assert!(film_merging(&mut pair(0.9 * h, 1.0), delta, 1e-4, h).is_empty());
    // 0.3 h apart but separating at 1 m/s each: left alone; at rest: merged.
    assert!(film_merging(&mut pair(0.3 * h, -1.0), delta, 1e-4, h).is_empty());
    assert_eq!(
        film_merging(&mut pair(0.3 * h, 0.0), delta, 1e-4, h).len(),
        36
    );
    assert!(film_merging(&mut pair(0.3 * h, 0.0), 0.0, 1e-4, h).is_empty());
    let mut held = pair(0.3 * h, 0.0);
    held.fixed.iter_mut().for_each(|f| *f = true);
    assert!(film_merging(&mut held, delta, 1e-4, h).is_empty());
    // Films a ring holds (a fixed particle within h) do not merge: the ring stands beside the
    // patches' corner, so the particles within h of it stay and the rest merge.
    let mut ringed = pair(0.3 * h, 0.0);
    ringed.push(ParticleInit::at(
        Vector3::new(-s, -s, 0.15 * h),
        Codim::Filament,
    ));
    let ring = ringed.len() - 1;
    ringed.fixed[ring] = true;
    let near_ring = (0..ring)
        .filter(|&i| (ringed.x[i] - ringed.x[ring]).norm() <= h)
        .count();
    assert!(near_ring >= 2);
    let merged = film_merging(&mut ringed, delta, 1e-4, h);
    assert!(!merged.is_empty() && merged.len() <= 36 - near_ring / 2);
    assert!(merged.iter().all(|r| {
        (ringed.x[r.index] - ringed.x[ring]).norm() > h
            && r.heirs
                .iter()
                .all(|&(j, _)| (ringed.x[j] - ringed.x[ring]).norm() > h)
    }));
    // One particle off a sheet, 0.3 h above its middle, is not another sheet.
    let mut spike = Particles::new();
    film_patch(&mut spike, 6, s, 0.0, 0.0, 0.0);
    film_patch(&mut spike, 1, s, 0.3 * h, 0.0, 2.0);
    assert!(film_merging(&mut spike, delta, 1e-4, h).is_empty());
}

/// `layers` layers of codim-0 particles (24 × 24 across, spacing `s`) in the middle of a grid
/// of cell `h = 2 s` with room above and below.
fn volume_slab(layers: usize) -> (Particles, MacGrid, f64, f64) {
    let s = 0.001;
    let h = 2.0 * s;
    let mut p = Particles::new();
    for k in 0..layers {
        for j in 0..24 {
            for i in 0..24 {
                let x = Vector3::new(
                    0.008 + (i as f64 + 0.5) * s,
                    0.008 + (j as f64 + 0.5) * s,
                    0.010 + (k as f64 + 0.5) * s,
                );
                p.push(ParticleInit {
                    m: 1000.0 * s * s * s,
                    r: 0.5 * s,
                    ..ParticleInit::at(x, Codim::Volume)
                });
            }
        }
    }
    (p, MacGrid::new([20, 20, 12], h, Vector3::zeros()), s, h)
}

/// Rule (a) exposes both faces of liquid two particles thick at once, which would leave no
/// volume in it (and the grid, which sees volume only, none of its liquid). A particle becomes
/// skin only over a volume particle that stays: two layers stay volume, four layers get a skin
/// on both faces over the volume between them.
#[test]
fn liquid_two_particles_thick_keeps_its_volume_and_thicker_liquid_gets_skins_on_both_faces() {
    let (mut p, grid, s, h) = volume_slab(2);
    let r = volume_transitions(&mut p, h, 0.0, 0.0, &grid.lattice(), None);
    assert_eq!(r.to_sheet, 0, "{r:?}");
    assert!(p.codim.iter().all(|c| *c == Codim::Volume));
    let (mut p, grid, ..) = volume_slab(4);
    let r = volume_transitions(&mut p, h, 0.0, 0.0, &grid.lattice(), None);
    // Away from the slab's sides (more than h in): the faces are skin, the inside volume.
    let inner = |x: &Vector3<f64>| {
        (x.x - 0.020).abs() < 0.012 - h - s && (x.y - 0.020).abs() < 0.012 - h - s
    };
    let (mut faces, mut inside) = (0, 0);
    for i in (0..p.len()).filter(|&i| inner(&p.x[i])) {
        let face = p.x[i].z < 0.010 + s || p.x[i].z > 0.010 + 3.0 * s;
        if face {
            assert_eq!(
                p.codim[i],
                Codim::Sheet,
                "face particle {i} at {:?}",
                p.x[i]
            );
            faces += 1;
        } else {
            assert_eq!(
                p.codim[i],
                Codim::Volume,
                "inner particle {i} at {:?}",
                p.x[i]
            );
            inside += 1;
        }
    }
    assert!(
        faces > 500 && inside > 500,
        "{faces} face, {inside} inner: {r:?}"
    );
}

/// A box of liquid in a corner of the domain has skin on its free faces only: the faces on
/// the closed walls are volume (the liquid meets the solid there, not air), and rule (a) does
/// not expose the liquid along a wall afterwards.
#[test]
fn a_box_against_the_walls_has_skin_on_its_free_faces_only() {
    let text = r#"
name = "walls"
description = "a box in the corner"
source = "test"
effects = ["surface-tension", "transitions"]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.016, 0.016, 0.016]
resolution = 8
[time]
dt = 0.001
duration = 0.002
frame_rate = 1000
[fluid]
surface_tension = 1e-6
[numerics]
sampling = 2
[[emitter]]
kind = "box"
min = [0.0, 0.004, 0.0]
max = [0.008, 0.012, 0.008]
"#;
    let mut sim = codim::sim::Simulation::new(codim::scene::parse(text, "walls").expect("scene"))
        .expect("simulation");
    let s = 0.001;
    // Skin particles within a spacing of the walls x = 0 and z = 0 that face them, and the
    // others.
    let count = |sim: &codim::sim::Simulation| {
        let p = &sim.state.particles;
        let skin = (0..p.len()).filter(|&i| p.codim[i] == Codim::Sheet);
        let facing = |i: usize| {
            (p.x[i].x < s && p.normal[i].x < -0.7) || (p.x[i].z < s && p.normal[i].z < -0.7)
        };
        let on_walls = skin.clone().filter(|&i| facing(i)).count();
        (on_walls, skin.count() - on_walls)
    };
    let (walls, free) = count(&sim);
    assert_eq!(walls, 0, "skin on the closed walls x-, z-");
    // The free faces x+, y-, y+, z+: 8 × 8 particles each, edges shared.
    assert!(free >= 4 * 7 * 7, "free {free}");
    let p = &sim.state.particles;
    let volume_on_walls = (0..p.len())
        .filter(|&i| p.codim[i] == Codim::Volume && (p.x[i].x < s || p.x[i].z < s))
        .count();
    assert!(
        volume_on_walls >= 2 * 6 * 6,
        "{volume_on_walls} volume particles on the walls"
    );
    for _ in 0..2 {
        sim.step().expect("step");
    }
    let p = &sim.state.particles;
    let exposed = (0..p.len())
        .filter(|&i| p.codim[i] == Codim::Sheet && (p.x[i].x < s || p.x[i].z < s))
        .filter(|&i| p.x[i].y > 0.004 + s && p.x[i].y < 0.012 - s)
        .filter(|&i| p.x[i].x < 0.008 - s && p.x[i].z < 0.008 - s)
        .count();
    assert_eq!(exposed, 0, "rule (a) exposed liquid along a wall");
}

/// A skin the grid carries, buried in its liquid, becomes volume: in a 6³-cell box filled
/// with volume particles (one per cell centre, two cells of liquid around the middle), a
/// skin particle at the middle cell goes back to volume, one at the box's corner cell (in
/// the band: the grid's edge is within a cell) stays skin.
#[test]
fn a_skin_buried_in_its_liquid_becomes_volume_and_one_in_the_band_stays() {
    let lat = codim::grid::Lattice {
        n: [6, 6, 6],
        dx: 1.0,
        origin: Vector3::zeros(),
    };
    let mut p = Particles::new();
    for k in 0..216 {
        let c = Vector3::new((k % 6) as f64, ((k / 6) % 6) as f64, (k / 36) as f64);
        p.push(ParticleInit::at(c + Vector3::repeat(0.5), Codim::Volume));
    }
    let deep = p.push(ParticleInit::at(Vector3::new(3.2, 3.2, 3.2), Codim::Sheet));
    let edge = p.push(ParticleInit::at(Vector3::new(0.3, 0.3, 0.3), Codim::Sheet));
    p.normal[deep] = Vector3::x();
    p.normal[edge] = -Vector3::x();
    let n = codim::transitions::bury_deep_skin(&mut p, &lat, |_| true);
    assert_eq!(n, 1);
    assert_eq!(p.codim[deep], Codim::Volume);
    assert_eq!(p.normal[deep], Vector3::zeros());
    assert_eq!(p.codim[edge], Codim::Sheet);
    assert_eq!(p.normal[edge], -Vector3::x());
}
