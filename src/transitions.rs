//! Codimension transitions between a volume and its skin (paper §8 and Fig. 13):
//! the two rules that keep a volume's codim-1 skin on its surface.
//!
//! Two opposite spherical cones of radius `h` at a particle, along `±b3` of its weighted-PCA
//! frame (paper App. A; for a particle on a surface `b3` is the normal):
//! - **0 → 1**, cones of half-angle π/3: exactly one cone holds codim-0 or codim-1 particles
//!   (rule (a)): the particle is exposed, e.g. where the skin has opened, and becomes skin;
//! - **1 → 0**, cones of half-angle π/4: both cones hold codim-0 particles: the skin particle
//!   is buried, e.g. where two droplets have merged, and becomes volume.
//!
//! Rule (b) of 0 → 1 (two skins closer than a threshold: a thin volume) and the sheet-edge
//! and filament rules 1 → 2 and 2 → 3 are not here yet.
//!
//! A solid counts as filled: a cone whose axis enters a solid (the solid distance `φ < 0` at
//! `h/2` or `h` along it) holds codim-0 "particles". Without this a volume resting on a wall
//! grows a skin against the wall (measured: a droplet landing on a plane at 16 cells across
//! turned 850 volume particles per step into skin, and the coupled solve of the skin squeezed
//! between volume and wall fell back to the direct LU for 14 s in one step). The paper is
//! silent on solids here (paper §8).
//!
//! Masses need no change: a volume particle and a skin particle both carry `ρ s³`
//! (paper App. E–F). Only codim-0 particles next to a cell without codim-0 particles (the surface
//! band) are tested for 0 → 1, so the cost follows the surface, not the volume.

use crate::grid::projection::SolidPhi;
use crate::grid::Lattice;
use crate::mls::frame::pca_frame;
use crate::neighbors::{CellGrid, NeighborSearch};
use crate::particles::{Codim, Particles};
use nalgebra::Vector3;
use rayon::prelude::*;

/// What [`volume_transitions`] changed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct TransitionReport {
    /// Codim-0 particles that became skin.
    pub to_sheet: usize,
    /// Skin particles that became volume.
    pub to_volume: usize,
}

/// Do the cones of half-angle `angle` along `±axis` at `x_p` hold a particle passing `keep`
/// (or enter a solid, `solid`: `φ < 0` at `h/2` or `h` along the axis)? Returns (along +axis,
/// along −axis).
#[allow(clippy::too_many_arguments)]
fn cones(
    p: &Particles,
    i: usize,
    nb: &[usize],
    axis: &Vector3<f64>,
    angle: f64,
    keep: impl Fn(Codim) -> bool,
    solid: Option<SolidPhi<'_>>,
    h: f64,
) -> (bool, bool) {
    let c = angle.cos();
    let inside = |s: f64| {
        solid.is_some_and(|phi| {
            phi(&(p.x[i] + axis * (0.5 * s * h))) < 0.0 || phi(&(p.x[i] + axis * (s * h))) < 0.0
        })
    };
    let (mut up, mut down) = (inside(1.0), inside(-1.0));
    for &j in nb {
        if j == i || !keep(p.codim[j]) {
            continue;
        }
        let d = p.x[j] - p.x[i];
        let n = d.norm();
        if !(n > 0.0) {
            continue;
        }
        let cosang = d.dot(axis) / n;
        up |= cosang >= c;
        down |= cosang <= -c;
        if up && down {
            break;
        }
    }
    (up, down)
}

/// The particles the rules test: skin particles, and volume particles in the surface band
/// (next to a cell without codim-0 particles, or at the grid's edge).
fn candidates(p: &Particles, grid: &Lattice) -> Vec<usize> {
    let n = grid.n;
    let mut occupied = vec![false; grid.cells()];
    for (x, c) in p.x.iter().zip(&p.codim) {
        if *c == Codim::Volume {
            if let Some(q) = grid.cell_of(x) {
                occupied[grid.cell_index(q[0], q[1], q[2])] = true;
            }
        }
    }
    let near_empty = |x: &Vector3<f64>| -> bool {
        let Some(q) = grid.cell_of(x) else {
            return true;
        };
        for dk in -1i64..=1 {
            for dj in -1i64..=1 {
                for di in -1i64..=1 {
                    let r = [q[0] as i64 + di, q[1] as i64 + dj, q[2] as i64 + dk];
                    if (0..3).any(|a| r[a] < 0 || r[a] >= n[a] as i64) {
                        return true;
                    }
                    if !occupied[grid.cell_index(r[0] as usize, r[1] as usize, r[2] as usize)] {
                        return true;
                    }
                }
            }
        }
        false
    };
    let member = |i: usize| {
        !p.fixed[i] && p.thickness[i] == 0.0 && matches!(p.codim[i], Codim::Volume | Codim::Sheet)
    };
    (0..p.len())
        .filter(|&i| member(i) && (p.codim[i] == Codim::Sheet || near_empty(&p.x[i])))
        .collect()
}

/// The rule for particle `i` with volume/skin neighbours `nb` within `h`: its new codim and
/// normal, or `None` if it stays.
fn rule(
    p: &Particles,
    i: usize,
    nb: &[usize],
    h: f64,
    solid: Option<SolidPhi<'_>>,
) -> Option<(usize, Codim, Vector3<f64>)> {
    let frame = pca_frame(&p.x[i], &p.x, nb, h);
    let b3: Vector3<f64> = frame.axes.column(2).into();
    match p.codim[i] {
        Codim::Volume => {
            let (up, down) = cones(
                p,
                i,
                nb,
                &b3,
                std::f64::consts::FRAC_PI_3,
                |c| matches!(c, Codim::Volume | Codim::Sheet),
                solid,
                h,
            );
            (up != down).then(|| (i, Codim::Sheet, if up { -b3 } else { b3 }))
        }
        _ => {
            let (up, down) = cones(
                p,
                i,
                nb,
                &b3,
                std::f64::consts::FRAC_PI_4,
                |c| c == Codim::Volume,
                solid,
                h,
            );
            (up && down).then(|| (i, Codim::Volume, Vector3::zeros()))
        }
    }
}

/// Apply the 0 → 1 and 1 → 0 rules at support `h` (m; the scenes use `h = Δx`) to the
/// volume and skin particles of `p` (films, `thickness > 0`, and fixed particles are left
/// alone). Both rules look at the state before either is applied. `grid` gives the cells for
/// the surface-band test; `solid` the solids' signed distance (m, > 0 outside), which count as
/// filled. New skin particles get the outward normal; buried ones lose theirs.
pub fn volume_transitions(
    p: &mut Particles,
    h: f64,
    grid: &Lattice,
    solid: Option<SolidPhi<'_>>,
) -> TransitionReport {
    let candidates = candidates(p, grid);
    if candidates.is_empty() {
        return TransitionReport::default();
    }
    let search = CellGrid::new(&p.x, h);
    let pr: &Particles = p;
    let changes: Vec<(usize, Codim, Vector3<f64>)> = candidates
        .par_iter()
        .map_init(Vec::new, |nb: &mut Vec<usize>, &i| {
            nb.clear();
            search.within(&pr.x[i], h, nb);
            nb.retain(|&j| matches!(pr.codim[j], Codim::Volume | Codim::Sheet));
            rule(pr, i, nb, h, solid)
        })
        .flatten()
        .collect();
    let mut r = TransitionReport::default();
    for (i, c, normal) in changes {
        p.codim[i] = c;
        p.normal[i] = normal;
        if c == Codim::Sheet {
            r.to_sheet += 1;
        } else {
            p.area[i] = 0.0;
            r.to_volume += 1;
        }
    }
    r
}
