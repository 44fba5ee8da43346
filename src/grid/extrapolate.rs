//! Velocity extrapolation beyond the liquid (paper Alg. 1, between steps 7 and 8): faces that
//! no fluid cell touches take the mean of their known neighbours, layer by layer, so that
//! particles near the surface (and a volume's skin) interpolate a meaningful velocity.

use super::mac::MacGrid;
use super::projection::Domain;

/// The change of the face velocities made by the projection, `vⁿ⁺¹ − v**` (m/s), known on
/// the faces next to a fluid cell and extrapolated from there like the velocity itself, so
/// that a particle outside the fluid cells (a skin) can take a FLIP update from it.
pub fn velocity_change(grid: &mut MacGrid, dom: &Domain, before: &[Vec<f64>; 3]) -> [Vec<f64>; 3] {
    let mut delta: [Vec<f64>; 3] = std::array::from_fn(|a| {
        grid.u[a]
            .iter()
            .zip(&before[a])
            .map(|(n, o)| n - o)
            .collect()
    });
    std::mem::swap(&mut grid.u, &mut delta);
    extend(grid, dom, false);
    std::mem::swap(&mut grid.u, &mut delta);
    delta
}

/// Faces adjacent to a fluid cell are known; every other open face takes the mean of its
/// known face-neighbours (same component), layer by layer, 4 layers deep; the rest are 0,
/// and closed faces (`θ = 0`) carry the solid's velocity.
pub fn extrapolate(grid: &mut MacGrid, dom: &Domain) {
    extend(grid, dom, true);
}

/// [`extrapolate`]; closed faces take the solid's velocity with `solid`, else 0 (a change).
fn extend(grid: &mut MacGrid, dom: &Domain, solid: bool) {
    for (a, touching) in dom.faces_touching_fluid(grid).iter().enumerate() {
        let mut known = vec![false; grid.u[a].len()];
        for &f in touching {
            known[f] = true;
        }
        // The first layer's candidates are the unknown neighbours of every known face; each
        // later layer's those of the faces the layer before made known (the band grows from
        // the liquid, so the work is that of the band, not of the grid).
        let mut front = extend_layer(grid, a, &mut known, touching);
        for _layer in 1..4 {
            if front.is_empty() {
                break;
            }
            front = extend_layer(grid, a, &mut known, &front);
        }
        for (v, k) in grid.u[a].iter_mut().zip(&known) {
            if !k {
                *v = 0.0;
            }
        }
        for (f, (v, &t)) in grid.u[a].iter_mut().zip(&dom.theta[a]).enumerate() {
            if t == 0.0 {
                *v = if solid { dom.solid_velocity(a, f) } else { 0.0 };
            }
        }
    }
}

/// The face-neighbours (same component, within the grid) of face `f` of component `a`.
fn neighbours(grid: &MacGrid, a: usize, f: usize) -> impl Iterator<Item = usize> + '_ {
    let d = grid.face_dims(a);
    let idx = grid.face_ijk(a, f);
    (0..3).flat_map(move |b| {
        [-1isize, 1].into_iter().filter_map(move |off| {
            let mut q = idx;
            let v = q[b] as isize + off;
            (v >= 0 && (v as usize) < d[b]).then(|| {
                q[b] = v as usize;
                grid.face_index(a, q[0], q[1], q[2])
            })
        })
    })
}

/// One layer: every unknown face of component `a` next to a face of `front` (the faces made
/// known by the layer before) takes the mean of its known face-neighbours and becomes known;
/// returns the faces it made known, in ascending order.
fn extend_layer(grid: &mut MacGrid, a: usize, known: &mut [bool], front: &[usize]) -> Vec<usize> {
    let mut next: Vec<usize> = front
        .iter()
        .flat_map(|&f| neighbours(grid, a, f))
        .filter(|&g| !known[g])
        .collect();
    next.sort_unstable();
    next.dedup();
    let vals: Vec<f64> = next
        .iter()
        .map(|&f| {
            let (s, c) = neighbours(grid, a, f)
                .filter(|&g| known[g])
                .fold((0.0, 0usize), |(s, c), g| (s + grid.u[a][g], c + 1));
            s / c as f64
        })
        .collect();
    for (&f, v) in next.iter().zip(vals) {
        grid.u[a][f] = v;
        known[f] = true;
    }
    next
}
