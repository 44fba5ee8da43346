//! Point samplings of analytic shapes used by validations, studies and tests.

use nalgebra::Vector3;

/// `n` near-uniform points on the sphere of radius `r` (m) centred at `c`: the Fibonacci
/// (golden-angle) spiral. Deterministic; point `i` has `z = c.z + r (1 − 2(i + ½)/n)`.
pub fn fibonacci_sphere(n: usize, r: f64, c: Vector3<f64>) -> Vec<Vector3<f64>> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let rho = (1.0 - z * z).max(0.0).sqrt();
            let th = golden * i as f64;
            c + r * Vector3::new(rho * th.cos(), rho * th.sin(), z)
        })
        .collect()
}

/// `n` points on the circle of radius `r` in the plane `z = c.z`, equally spaced.
pub fn circle(n: usize, r: f64, c: Vector3<f64>) -> Vec<Vector3<f64>> {
    (0..n)
        .map(|i| {
            let t = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
            c + r * Vector3::new(t.cos(), t.sin(), 0.0)
        })
        .collect()
}

/// Support radius giving about `k` neighbours on a sphere of radius `r` with `n` points:
/// `π h² ≈ k · 4π r² / n`.
pub fn sphere_h_for_neighbours(n: usize, r: f64, k: f64) -> f64 {
    (k * 4.0 * r * r / n as f64).sqrt()
}
