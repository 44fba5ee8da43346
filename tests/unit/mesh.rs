//! Surfaces for rendering: each codimension's mesh against the shape it samples.

use codim::mesh::{mesh_frame, MeshOptions, Part};
use codim::particles::Codim;
use codim::scene;
use codim::sim::Simulation;

/// A scene of one emitter on a 1 mm grid at sampling 2 (spacing 0.5 mm), no effects.
fn particles_of(emitter: &str) -> (codim::particles::Particles, f64) {
    let text = format!(
        "name = \"m\"\neffects = []\n[domain]\nmin = [-0.02, -0.02, -0.02]\nmax = [0.02, 0.02, 0.02]\n\
         cell_size = 0.001\n[time]\ndt = 0.001\nduration = 0.001\n[numerics]\nsampling = 2\n\
         [[emitter]]\n{emitter}\n"
    );
    let sim = Simulation::new(scene::parse(&text, "m.toml").unwrap()).unwrap();
    (sim.state.particles.clone(), 0.0005)
}

#[test]
fn a_resting_droplets_mesh_is_closed_and_holds_its_volume() {
    let (p, s) = particles_of("kind = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 0.006");
    let liquid: f64 = p.m.iter().sum::<f64>() / 1000.0;
    let m = mesh_frame(&p, 1000.0, s, &MeshOptions::default()).unwrap();
    assert!(m.films.triangles.is_empty() && m.filaments.triangles.is_empty());
    let v = &m.volume;
    assert!(
        v.is_closed_manifold(),
        "closed, every edge shared by two triangles"
    );
    assert_eq!(v.components(), 1);
    let err = v.volume() / liquid - 1.0;
    assert!(
        err.abs() < 0.03,
        "volume {:.4e} vs {liquid:.4e} ({:+.2}%)",
        v.volume(),
        100.0 * err
    );
    assert!(v.part.iter().all(|p| *p == Part::Volume));
}

#[test]
fn a_flat_circular_films_mesh_has_no_holes_and_its_area() {
    let r = 0.01;
    let (p, s) = particles_of(&format!(
        "kind = \"disc-membrane\"\ncenter = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.6, 0.8]\nradius = {r}\nthickness = 1e-4"
    ));
    assert!(p.codim.iter().all(|c| *c == Codim::Sheet));
    let m = mesh_frame(&p, 1000.0, s, &MeshOptions::default()).unwrap();
    let f = &m.films;
    assert!(m.volume.triangles.is_empty(), "a film is no volume");
    assert_eq!(f.vertices.len(), p.len(), "one vertex per film particle");
    assert_eq!(f.non_manifold_edges(), 0);
    assert_eq!(f.boundary_loops(), 1, "one outline, no holes");
    assert_eq!(f.components(), 1);
    let exact = std::f64::consts::PI * r * r;
    let err = f.area() / exact - 1.0;
    assert!(err.abs() < 0.03, "area {:+.2}% of πR²", 100.0 * err);
    assert!(
        f.thickness.iter().all(|t| *t == 1e-4),
        "the mesh carries the thickness"
    );
}

#[test]
fn a_tube_of_film_is_one_piece_with_two_boundary_loops() {
    let (p, s) = particles_of(
        "kind = \"cylinder-membrane\"\ncenter = [0.0, 0.0, 0.0]\naxis = [0.0, 0.0, 1.0]\nradius = 0.008\nlength = 0.012\nthickness = 1e-4",
    );
    let m = mesh_frame(&p, 1000.0, s, &MeshOptions::default()).unwrap();
    let f = &m.films;
    assert_eq!(f.components(), 1);
    assert_eq!(f.boundary_loops(), 2);
    assert_eq!(f.non_manifold_edges(), 0);
    let exact = std::f64::consts::TAU * 0.008 * 0.012;
    let err = f.area() / exact - 1.0;
    assert!(err.abs() < 0.05, "area {:+.2}% of 2πRL", 100.0 * err);
}

#[test]
fn a_filament_is_a_chain_of_closed_tubes_of_its_radius() {
    let (p, s) = particles_of(
        "kind = \"filament\"\ncenter = [0.0, 0.0, 0.0]\ndirection = [1.0, 1.0, 0.0]\nlength = 0.01\nradius = 0.0004",
    );
    let n = p.len();
    assert!(n > 5);
    let links = codim::mesh::tube::filament_links(&p, 2.0 * s);
    assert_eq!(
        links.len(),
        n - 1,
        "a straight filament links each particle to the next"
    );
    let m = mesh_frame(&p, 1000.0, s, &MeshOptions::default()).unwrap();
    let t = &m.filaments;
    assert!(t.is_closed_manifold());
    assert_eq!(t.components(), n - 1);
    // Each tube's ring vertices lie at the particles' radius from the axis through them.
    let axis = nalgebra::Vector3::new(1.0, 1.0, 0.0).normalize();
    let c = p.x[0];
    let on_axis = |v: &nalgebra::Vector3<f64>| {
        let d = v - c;
        (d - axis * d.dot(&axis)).norm()
    };
    let ring_max = t.vertices.iter().map(on_axis).fold(0.0, f64::max);
    assert!(
        (ring_max - p.r[0]).abs() < 1e-12,
        "{ring_max} vs {}",
        p.r[0]
    );
}

#[test]
fn a_closed_bubbles_film_mesh_is_closed_and_outward() {
    let (p, s) = particles_of(
        "kind = \"sphere-membrane\"\ncenter = [0.0, 0.0, 0.0]\nradius = 0.008\nthickness = 1e-4",
    );
    let m = mesh_frame(&p, 1000.0, s, &MeshOptions::default()).unwrap();
    let f = &m.films;
    assert!(
        f.is_closed_manifold(),
        "every edge shared by exactly two triangles"
    );
    assert_eq!(f.components(), 1);
    // A closed surface of genus 0: V − E + F = 2, i.e. F = 2V − 4.
    assert_eq!(f.triangles.len(), 2 * p.len() - 4);
    // Its enclosed volume is the sphere's to the sampling's chord error.
    let sphere = 4.0 / 3.0 * std::f64::consts::PI * 0.008f64.powi(3);
    assert!(
        (f.volume() / sphere - 1.0).abs() < 0.01,
        "outward and closed"
    );
}

/// `output.mesh` writes each frame's surfaces; `codim mesh` on the PLY frames afterwards
/// reads the same particles back and makes the same mesh.
#[test]
fn a_runs_meshes_equal_the_meshes_of_its_frames() {
    use codim::sim::output::{run, RunOptions};
    let dir = tempfile::tempdir().unwrap();
    let text = format!("{}\n[output]\nmesh = true\n", super::scene::SMALL);
    let mut sim = Simulation::new(scene::parse(&text, "small").unwrap()).unwrap();
    let opts = RunOptions {
        quiet: true,
        frames: Some(1),
        ..RunOptions::default()
    };
    run(&mut sim, dir.path(), &opts, |_, _, _| {}).unwrap();
    let cloud = codim::io::ply::read(&dir.path().join("frame_00001.ply")).unwrap();
    let p = codim::mesh::particles_of_frame(&cloud).unwrap();
    assert_eq!(p.codim, sim.state.particles.codim);
    assert_eq!(p.m, sim.state.particles.m);
    let m = mesh_frame(&p, 1000.0, sim.spacing, &MeshOptions::default()).unwrap();
    let joined = m.joined();
    assert!(
        joined.is_closed_manifold(),
        "the dam's block is one closed surface"
    );
    // splashsurf's parallel stages order the triangles as the threads finish, so the files
    // are compared by what they hold: counts in the header, and every vertex's part.
    let written = std::fs::read(dir.path().join("mesh_00001.ply")).unwrap();
    let head = String::from_utf8_lossy(&written[..400.min(written.len())]).into_owned();
    assert!(head.contains(&format!("element vertex {}\n", joined.vertices.len())));
    assert!(head.contains(&format!("element face {}\n", joined.triangles.len())));
    let back = codim::io::ply::read(&dir.path().join("mesh_00001.ply")).unwrap();
    let part = &back.scalars.iter().find(|(n, _)| n == "part").unwrap().1;
    assert!(part.iter().all(|v| *v == 0.0), "a volume only");
}

#[test]
fn thin_film_colours_follow_airys_reflectance() {
    use codim::viz::render::thin_film_rgb;
    // A film far thinner than light reflects nothing (the black film before bursting).
    assert!(thin_film_rgb(1e-9).iter().all(|c| *c < 0.01));
    // A quarter wave of green (λ/4n = 550 nm / 5.32 ≈ 103 nm) reflects green most strongly of
    // its own band: the channels differ.
    let q = thin_film_rgb(103e-9);
    assert!(q[1] > 0.9, "{q:?}");
    assert!((q[0] - q[2]).abs() > 0.05 || (q[1] - q[2]).abs() > 0.05);
    // Thick films average to the same grey in every channel, the phase mean 2ρ²/(1 + ρ²)
    // over the largest reflectance 4ρ²/(1 + ρ²)², i.e. (1 + ρ²)/2.
    let rho: f64 = (1.0 - 1.33) / (1.0 + 1.33);
    let grey = (1.0 + rho * rho) / 2.0;
    for d in [1e-5, 1e-4, 1e-3] {
        let c = thin_film_rgb(d);
        assert!(c.iter().all(|v| (v - grey).abs() < 1e-12), "{d}: {c:?}");
    }
}

#[test]
fn a_rendered_mesh_fills_the_picture_where_it_is_and_nowhere_when_behind() {
    use codim::viz::render::{render_mesh, Camera};
    use nalgebra::Vector3;
    let (p, s) = particles_of("kind = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 0.006");
    let m = mesh_frame(&p, 1000.0, s, &MeshOptions::default())
        .unwrap()
        .joined();
    let cam = Camera {
        eye: Vector3::new(0.0, -0.05, 0.0),
        target: Vector3::zeros(),
        up: Vector3::z(),
        fov_deg: 30.0,
    };
    let (w, h) = (120, 120);
    let (px, seen) = render_mesh(&m, &cam, w, h);
    assert_eq!(seen, m.triangles.len());
    // The drop's disc: radius 6 mm at 50 mm with f = 60 / tan 15° = 224 px → about 27 px,
    // 2,300 px²; blue where it is, background elsewhere.
    let blue = px.chunks_exact(3).filter(|c| c[2] > c[0] + 40).count();
    let disc = std::f64::consts::PI * (224.0 * 0.006 / 0.05_f64).powi(2);
    assert!(
        (blue as f64 / disc - 1.0).abs() < 0.1,
        "{blue} px vs {disc:.0}"
    );
    let behind = Camera {
        target: Vector3::new(0.0, -0.1, 0.0),
        ..cam
    };
    let (_, seen) = render_mesh(&m, &behind, w, h);
    assert_eq!(seen, 0, "nothing behind the camera is drawn");
}

/// Degenerate frames mesh to something finite or to nothing, never a panic: no particles,
/// one volume particle, five coincident film particles, a one-particle filament (a sphere of
/// its radius), and settings out of range are errors naming the setting.
#[test]
fn degenerate_frames_mesh_without_panics() {
    use codim::particles::{ParticleInit, Particles};
    use nalgebra::Vector3;
    let opts = MeshOptions::default();
    let empty = mesh_frame(&Particles::default(), 1000.0, 1e-3, &opts).unwrap();
    assert!(empty.joined().triangles.is_empty());
    let mut p = Particles::default();
    p.push(ParticleInit {
        m: 1e-6,
        ..ParticleInit::at(Vector3::zeros(), Codim::Volume)
    });
    for _ in 0..5 {
        let k = p.push(ParticleInit {
            m: 1e-7,
            ..ParticleInit::at(Vector3::new(0.01, 0.0, 0.0), Codim::Sheet)
        });
        p.thickness[k] = 1e-4;
        p.normal[k] = Vector3::z();
    }
    p.push(ParticleInit {
        m: 1e-6,
        r: 2e-4,
        ..ParticleInit::at(Vector3::new(-0.01, 0.0, 0.0), Codim::Filament)
    });
    let m = mesh_frame(&p, 1000.0, 1e-3, &opts).unwrap();
    let all = m.joined();
    assert!(all.vertices.iter().all(|v| v.iter().all(|c| c.is_finite())));
    assert!(
        m.films.triangles.is_empty(),
        "coincident particles span no area"
    );
    assert!(
        m.filaments.is_closed_manifold(),
        "the lone filament particle is a sphere"
    );
    let r = m
        .filaments
        .vertices
        .iter()
        .map(|v| (v - Vector3::new(-0.01, 0.0, 0.0)).norm())
        .fold(0.0, f64::max);
    assert!((r - 2e-4).abs() < 1e-12);
    for bad in [
        MeshOptions {
            cube_size: 0.0,
            ..MeshOptions::default()
        },
        MeshOptions {
            iso: f64::NAN,
            ..MeshOptions::default()
        },
        MeshOptions {
            tube_sides: 2,
            ..MeshOptions::default()
        },
    ] {
        let e = mesh_frame(&p, 1000.0, 1e-3, &bad).unwrap_err();
        assert!(e.to_string().contains("must"), "{e}");
    }
}

/// A catenoid film, r(z) = a cosh(z / a) between two rings, sampled at spacing 0.5 mm: its
/// mesh is one piece with two boundary loops, and its area the catenoid's,
/// `A = π a (2H + a sinh(2H / a))` for z in [−H, H].
#[test]
fn a_catenoid_films_mesh_is_one_piece_with_two_boundary_loops() {
    use codim::particles::{ParticleInit, Particles};
    use nalgebra::Vector3;
    let (a, half, s) = (0.006_f64, 0.005_f64, 0.0005_f64);
    let mut p = Particles::default();
    let rows = (2.0 * half / s).round() as usize;
    for k in 0..=rows {
        let z = -half + 2.0 * half * k as f64 / rows as f64;
        let r = a * (z / a).cosh();
        let around = (std::f64::consts::TAU * r / s).round() as usize;
        for j in 0..around {
            // Alternate rows are offset half a step: a triangular sampling, as reseeding
            // leaves a drawn film.
            let t = std::f64::consts::TAU * (j as f64 + 0.5 * (k % 2) as f64) / around as f64;
            let x = Vector3::new(r * t.cos(), r * t.sin(), z);
            let i = p.push(ParticleInit {
                m: 1e-8,
                ..ParticleInit::at(x, Codim::Sheet)
            });
            p.thickness[i] = 1e-4;
            p.normal[i] = Vector3::new(t.cos(), t.sin(), -(z / a).sinh()) / (z / a).cosh();
        }
    }
    let m = mesh_frame(&p, 1000.0, s, &MeshOptions::default()).unwrap();
    let f = &m.films;
    assert_eq!(f.components(), 1, "one piece");
    assert_eq!(f.boundary_loops(), 2, "the two rings' edges");
    assert_eq!(f.non_manifold_edges(), 0);
    let exact = std::f64::consts::PI * a * (2.0 * half + a * (2.0 * half / a).sinh());
    let err = f.area() / exact - 1.0;
    assert!(
        err.abs() < 0.03,
        "area {:+.2}% of the catenoid's",
        100.0 * err
    );
}
