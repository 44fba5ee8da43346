//! Test matrices: the 3-D 7-point Poisson matrix and a 3-D convection–diffusion matrix
//! (used by tests, benches and `codim gallery`).

use super::csr::CsrMatrix;

/// The 7-point Laplacian `−∇²` on an `n × n × n` grid with Dirichlet walls, unit spacing
/// (diagonal 6, off-diagonals −1): SPD, `n³` rows, about `7n³` non-zeros.
pub fn poisson3d(n: usize) -> CsrMatrix {
    convection_diffusion3d(n, 0.0)
}

/// Central-difference `−∇²u + c·(∂x + ∂y + ∂z) u` on an `n³` grid, unit spacing, with cell
/// Péclet number `c/2` (non-symmetric for `c ≠ 0`; diagonally dominant for |c| ≤ 2).
pub fn convection_diffusion3d(n: usize, c: f64) -> CsrMatrix {
    let idx = |i: usize, j: usize, k: usize| (k * n + j) * n + i;
    let m = n * n * n;
    let mut indptr = Vec::with_capacity(m + 1);
    let mut indices = Vec::with_capacity(7 * m);
    let mut values = Vec::with_capacity(7 * m);
    indptr.push(0);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let mut push = |col: usize, v: f64| {
                    indices.push(col as u32);
                    values.push(v);
                };
                let (lo, hi) = (-1.0 - 0.5 * c, -1.0 + 0.5 * c);
                if k > 0 {
                    push(idx(i, j, k - 1), lo);
                }
                if j > 0 {
                    push(idx(i, j - 1, k), lo);
                }
                if i > 0 {
                    push(idx(i - 1, j, k), lo);
                }
                push(idx(i, j, k), 6.0);
                if i + 1 < n {
                    push(idx(i + 1, j, k), hi);
                }
                if j + 1 < n {
                    push(idx(i, j + 1, k), hi);
                }
                if k + 1 < n {
                    push(idx(i, j, k + 1), hi);
                }
                indptr.push(indices.len());
            }
        }
    }
    CsrMatrix::from_parts(m, m, indptr, indices, values).expect("a valid stencil matrix")
}
