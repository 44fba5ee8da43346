//! Sparse matrix–vector products on sprs CSR matrices, parallel over rows with rayon.
//! Each row is summed in a fixed order, so the result is independent of the thread count.

use rayon::prelude::*;
use sprs::CsMat;

/// `y = A x` for CSR `A`.
///
/// # Panics
/// If `A` is not CSR or the lengths disagree (a contract violation).
pub fn spmv_into(a: &CsMat<f64>, x: &[f64], y: &mut [f64]) {
    assert!(a.is_csr(), "spmv needs a CSR matrix");
    assert_eq!(a.cols(), x.len(), "spmv: x has the wrong length");
    assert_eq!(a.rows(), y.len(), "spmv: y has the wrong length");
    let indptr = a.indptr();
    let ip = indptr.raw_storage();
    let idx = a.indices();
    let val = a.data();
    y.par_iter_mut()
        .with_min_len(512)
        .enumerate()
        .for_each(|(i, yi)| {
            let (s, e) = (ip[i], ip[i + 1]);
            let mut acc = 0.0;
            for k in s..e {
                acc += val[k] * x[idx[k]];
            }
            *yi = acc;
        });
}

/// `A x` as a new vector.
pub fn spmv(a: &CsMat<f64>, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; a.rows()];
    spmv_into(a, x, &mut y);
    y
}
