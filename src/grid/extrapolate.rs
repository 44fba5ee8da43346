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
    for a in 0..3 {
        let mut known: Vec<bool> = grid
            .faces(a)
            .map(|(idx, _)| dom.touches_fluid(grid, a, idx))
            .collect();
        for _layer in 0..4 {
            known = extend_layer(grid, a, &known);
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

/// One layer: every unknown face of component `a` with a known face-neighbour takes their
/// mean and becomes known; returns the new known set.
fn extend_layer(grid: &mut MacGrid, a: usize, known: &[bool]) -> Vec<bool> {
    let d = grid.face_dims(a);
    let mut next = known.to_vec();
    let mut vals = grid.u[a].clone();
    for (idx, f) in grid.faces(a) {
        if known[f] {
            continue;
        }
        let (mut s, mut c) = (0.0, 0);
        let idx = [idx[0] as isize, idx[1] as isize, idx[2] as isize];
        for b in 0..3 {
            for off in [-1isize, 1] {
                let mut q = idx;
                q[b] += off;
                if q.iter()
                    .zip(&d)
                    .all(|(&v, &dim)| v >= 0 && (v as usize) < dim)
                {
                    let g = grid.face_index(a, q[0] as usize, q[1] as usize, q[2] as usize);
                    if known[g] {
                        s += grid.u[a][g];
                        c += 1;
                    }
                }
            }
        }
        if c > 0 {
            vals[f] = s / c as f64;
            next[f] = true;
        }
    }
    grid.u[a] = vals;
    next
}
