//! Particle advection through the grid velocity (paper Alg. 1 step 1): RK2 (midpoint) in
//! CFL-limited substeps, clamped to half a cell inside the grid and pushed out of solids;
//! and trilinear sampling of face fields at a point.

use super::mac::MacGrid;
use super::projection::SolidPhi;
use nalgebra::Vector3;
use rayon::prelude::*;

/// Substeps for particles of largest speed `umax` (m/s) over `dt` (s) at CFL number
/// `max_cfl` on cells of edge `dx` (m): `⌈umax Δt / (CFL Δx)⌉`, at least 1.
pub fn substeps(umax: f64, dt: f64, max_cfl: f64, dx: f64) -> usize {
    ((umax * dt / (max_cfl * dx)).ceil() as usize).max(1)
}

/// RK2 (midpoint) advection of `x` (m) through the grid velocity over `dt` (s) in `substeps`
/// equal substeps, clamped to half a cell inside the grid and pushed out of solids.
pub fn advect(
    grid: &MacGrid,
    x: &mut [Vector3<f64>],
    dt: f64,
    substeps: usize,
    solid_phi: Option<SolidPhi<'_>>,
) {
    let h = dt / substeps.max(1) as f64;
    let lo = grid.origin + Vector3::repeat(0.5 * grid.dx);
    let hi = grid.lattice().upper() - Vector3::repeat(0.5 * grid.dx);
    // Each particle moves on its own: parallel, and the same for any thread count.
    x.par_iter_mut().for_each(|xp| {
        for _ in 0..substeps.max(1) {
            let v1 = velocity_at(grid, xp);
            let mid = *xp + 0.5 * h * v1;
            let v2 = velocity_at(grid, &mid);
            *xp = (*xp + h * v2).sup(&lo).inf(&hi);
            if let Some(phi) = solid_phi {
                push_out_of_solid(phi, xp, grid.dx);
            }
        }
    });
}

/// Move a particle that ended inside a solid (`φ < 0`) back along `∇φ` (central differences)
/// to `φ = Δx/4`.
fn push_out_of_solid(phi: SolidPhi<'_>, x: &mut Vector3<f64>, dx: f64) {
    let d = phi(x);
    if d >= 0.0 {
        return;
    }
    if let Some(n) = solid_normal(phi, x, dx) {
        *x += n * (0.25 * dx - d);
    }
}

/// The solids' outward unit normal `∇φ/|∇φ|` at `x` by central differences over `10⁻³ Δx`
/// (`None` where the gradient vanishes).
pub fn solid_normal(phi: SolidPhi<'_>, x: &Vector3<f64>, dx: f64) -> Option<Vector3<f64>> {
    let e = 1e-3 * dx;
    let grad = Vector3::from_fn(|a, _| {
        let (mut p, mut q) = (*x, *x);
        p[a] += e;
        q[a] -= e;
        (phi(&p) - phi(&q)) / (2.0 * e)
    });
    let gn = grad.norm();
    (gn > 0.0).then(|| grad / gn)
}

/// Trilinear grid velocity at `x` (0 outside).
pub fn velocity_at(grid: &MacGrid, x: &Vector3<f64>) -> Vector3<f64> {
    field_at(grid, &grid.u, x)
}

/// Trilinear interpolation of a face field shaped like `grid.u` at `x` (0 outside the grid).
pub fn field_at(grid: &MacGrid, field: &[Vec<f64>; 3], x: &Vector3<f64>) -> Vector3<f64> {
    Vector3::from_fn(|a, _| {
        grid.weights(a, x).map_or(0.0, |st| {
            (0..8).map(|s| st.w[s] * field[a][st.idx[s]]).sum()
        })
    })
}
