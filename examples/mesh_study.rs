//! What the surface meshes' settings cost (DEVELOPERS.md demand 1): a resting drop's mesh
//! volume against the drop's liquid volume, and a flat disc film's and a closed bubble's
//! mesh against πR² and a sphere, for resolution, marching-cubes cell, smoothing passes and
//! the films' neighbourhood — each beside the meshing's wall time. Prints markdown.
//!
//! ```text
//! cargo run --release --example mesh_study
//! cargo run --release --example mesh_study -- --short
//! ```

use codim::mesh::{mesh_frame, MeshOptions};
use codim::particles::Particles;
use codim::scene;
use codim::sim::Simulation;
use std::time::Instant;

/// The particles of one emitter at sampling 2 on a grid of cell `cell` (m), and their spacing.
fn particles_of(emitter: &str, cell: f64) -> (Particles, f64) {
    let text = format!(
        "name = \"m\"\neffects = []\n[domain]\nmin = [-0.02, -0.02, -0.02]\nmax = [0.02, 0.02, 0.02]\n\
         cell_size = {cell}\n[time]\ndt = 0.001\nduration = 0.001\n[numerics]\nsampling = 2\n\
         [[emitter]]\n{emitter}\n"
    );
    let sim = match scene::parse(&text, "study.toml").map(Simulation::new) {
        Ok(Ok(sim)) => sim,
        Ok(Err(e)) => panic!("study scene: {e}"),
        Err(e) => panic!("study scene: {e}"),
    };
    (sim.state.particles.clone(), cell / 2.0)
}

fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let t = Instant::now();
    let v = f();
    (v, t.elapsed().as_secs_f64())
}

fn drop_rows(short: bool) {
    println!("## A resting drop (R = 6 mm): the volume's mesh against the liquid's volume\n");
    println!("| R / spacing | particles | cube (r) | smoothing | triangles | closed | volume error | wall (s) |");
    println!("|---|---|---|---|---|---|---|---|");
    // The resolution at the defaults, then the cell and the smoothing at 1 mm (R/s = 12).
    let mut runs: Vec<(f64, f64, usize)> = vec![
        (0.004, 0.5, 0),
        (0.002, 0.5, 0),
        (0.001, 0.5, 0),
        (0.0005, 0.5, 0),
    ];
    runs.extend([
        (0.001, 1.0, 0),
        (0.001, 0.75, 0),
        (0.001, 0.35, 0),
        (0.001, 0.5, 5),
        (0.001, 0.5, 20),
    ]);
    if short {
        runs = vec![(0.002, 0.5, 0)];
    }
    for (cell, cube, sm) in runs {
        let (p, s) = particles_of(
            "kind = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 0.006",
            cell,
        );
        let liquid = p.m.iter().sum::<f64>() / 1000.0;
        let opts = MeshOptions {
            cube_size: cube,
            smoothing: sm,
            ..MeshOptions::default()
        };
        let (m, wall) = timed(|| mesh_frame(&p, 1000.0, s, &opts));
        let Ok(m) = m else {
            println!(
                "| {:.0} | {} | {cube} | {sm} | failed | | | {wall:.3} |",
                0.006 / s,
                p.len()
            );
            continue;
        };
        let v = &m.volume;
        println!(
            "| {:.0} | {} | {cube} | {sm} | {} | {} | {:+.2}% | {wall:.3} |",
            0.006 / s,
            p.len(),
            v.triangles.len(),
            if v.is_closed_manifold() { "yes" } else { "no" },
            100.0 * (v.volume() / liquid - 1.0)
        );
    }
    println!();
}

fn film_rows(short: bool) {
    println!("## Films: a flat disc (R = 10 mm) against πR², a closed bubble (R = 8 mm) against its sphere\n");
    println!("| film | R / spacing | particles | reach (s) | triangles | outlines | non-manifold edges | error | wall (s) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let cells: &[f64] = if short {
        &[0.002]
    } else {
        &[0.004, 0.002, 0.001]
    };
    let reaches: &[f64] = if short { &[2.5] } else { &[1.5, 2.0, 2.5, 4.0] };
    for &cell in cells {
        for (name, emitter, r) in [
            (
                "disc",
                "kind = \"disc-membrane\"\ncenter = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.6, 0.8]\nradius = 0.01\nthickness = 1e-4",
                0.01,
            ),
            (
                "bubble",
                "kind = \"sphere-membrane\"\ncenter = [0.0, 0.0, 0.0]\nradius = 0.008\nthickness = 1e-4",
                0.008,
            ),
            (
                "disc, rough (±0.3 s in 3-D)",
                "kind = \"disc-membrane\"\ncenter = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.6, 0.8]\nradius = 0.01\nthickness = 1e-4",
                0.01,
            ),
        ] {
            let (mut p, s) = particles_of(emitter, cell);
            if name.contains("rough") {
                jitter(&mut p, 0.3 * s);
            }
            for &reach in reaches {
                if cell != 0.002 && reach != 2.5 {
                    continue;
                }
                let opts = MeshOptions {
                    film_reach: reach,
                    ..MeshOptions::default()
                };
                let (m, wall) = timed(|| mesh_frame(&p, 1000.0, s, &opts));
                let Ok(m) = m else { continue };
                let f = &m.films;
                let pi = std::f64::consts::PI;
                let err = if name.starts_with("disc") {
                    f.area() / (pi * r * r) - 1.0
                } else {
                    f.volume() / (4.0 / 3.0 * pi * r * r * r) - 1.0
                };
                println!(
                    "| {name} | {:.0} | {} | {reach} | {} | {} | {} | {:+.2}% {} | {wall:.3} |",
                    r / s,
                    p.len(),
                    f.triangles.len(),
                    f.boundary_loops(),
                    f.non_manifold_edges(),
                    100.0 * err,
                    if name.starts_with("disc") { "area" } else { "volume" }
                );
            }
        }
    }
    println!();
}

/// Move every particle by a pseudo-random offset of up to `amp` (m) in each axis: a film as
/// disordered as a simulated one, not a lattice.
fn jitter(p: &mut Particles, amp: f64) {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for x in &mut p.x {
        *x += nalgebra::Vector3::new(next(), next(), next()) * amp;
    }
}

fn main() {
    let short = std::env::args().any(|a| a == "--short");
    println!(
        "Measured with `cargo run --release --example mesh_study` on {} threads.\n",
        rayon::current_num_threads()
    );
    drop_rows(short);
    film_rows(short);
}
