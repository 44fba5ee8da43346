//! Volume ↔ skin transitions (paper §8) next to a solid: a wall counts as filled.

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
    let r_free = volume_transitions(&mut free, h, &grid.lattice(), None);
    let exposed = bottom
        .iter()
        .filter(|&&i| free.codim[i] == Codim::Sheet)
        .count();
    assert_eq!(exposed, bottom.len(), "{r_free:?}");
    // With the wall the bottom stays volume, while the top still becomes skin.
    let (mut wall, ..) = block_on_a_plane();
    let r_wall = volume_transitions(&mut wall, h, &grid.lattice(), Some(&plane));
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
    volume_transitions(&mut free, h, &grid.lattice(), None);
    assert!(bottom.iter().all(|&i| free.codim[i] == Codim::Sheet));
    volume_transitions(&mut p, h, &grid.lattice(), Some(&plane));
    assert!(bottom.iter().all(|&i| p.codim[i] == Codim::Volume));
}
