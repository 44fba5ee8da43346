//! Results do not depend on the thread count.

use codim::mls::{build_dyn, BasisKind, Cloud, OperatorConfig, WeightKind};
use codim::neighbors::SearchKind;
use codim::particles::{Codim, Particles};
use codim::sampling::fibonacci_sphere;
use nalgebra::Vector3;

fn assemble() -> sprs::CsMat<f64> {
    let x = fibonacci_sphere(5000, 1.0, Vector3::zeros());
    let p = Particles::from_positions(&x, Codim::Sheet);
    let cloud = Cloud::new(&p, 0.15, SearchKind::CellGrid).unwrap();
    build_dyn(
        &cloud,
        1,
        BasisKind::Quadratic,
        WeightKind::Paper,
        OperatorConfig::default(),
    )
    .unwrap()
    .laplacian_matrix()
}

/// `f` run inside a rayon pool of `threads` threads (the tests that compare thread counts).
pub(super) fn on_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
        .install(f)
}

#[test]
fn laplacian_is_bit_identical_for_one_and_two_threads() {
    let one = on_threads(1, assemble);
    let two = on_threads(2, assemble);
    assert_eq!(one.indptr().raw_storage(), two.indptr().raw_storage());
    assert_eq!(one.indices(), two.indices());
    assert!(one
        .data()
        .iter()
        .zip(two.data())
        .all(|(a, b)| a.to_bits() == b.to_bits()));
}

/// `z = M⁻¹ r` of the ILU(0) of `a` built and applied in a pool of `threads` threads.
fn ilu_applied(a: &codim::solver::CsrMatrix, threads: usize) -> Result<Vec<f64>, String> {
    use codim::solver::{Ilu0, Preconditioner};
    on_threads(threads, || {
        let m = Ilu0::<f64>::new(a).map_err(|e| e.to_string())?;
        let r: Vec<f64> = (0..a.nrows())
            .map(|i| ((i * 7919) % 101) as f64 - 50.0)
            .collect();
        let mut z = vec![0.0; r.len()];
        m.apply(&r, &mut z);
        Ok(z)
    })
}

/// The ILU(0) factor runs level by level on several threads where its levels are wide (a
/// 20³ grid's 58 levels hold 138 rows on average): the factor, and so its application, is
/// the serial one to the bit, on a symmetric and a non-symmetric matrix.
#[test]
fn ilu0_is_bit_identical_for_one_and_two_threads() {
    use codim::solver::gallery;
    for a in [
        gallery::poisson3d(20),
        gallery::convection_diffusion3d(20, 0.7),
    ] {
        let one = ilu_applied(&a, 1).expect("a regular factor");
        let two = ilu_applied(&a, 2).expect("a regular factor");
        assert!(one.iter().all(|v| v.is_finite()));
        assert!(one
            .iter()
            .zip(&two)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}

/// A pivot that fails in the middle of a wide level stops the factor with the row the serial
/// loop names (the first that fails), on any thread count, though the rows after it depend on it.
#[test]
fn ilu0_names_the_first_failing_row_on_any_thread_count() {
    let mut a = codim::solver::gallery::poisson3d(20);
    let bad = 4321;
    let (c, _) = a.row(bad);
    let k = c.binary_search(&(bad as u32)).expect("a diagonal");
    let p = a.indptr[bad] + k;
    a.values[p] = f64::NAN;
    let one = ilu_applied(&a, 1).expect_err("a failed factor");
    let two = ilu_applied(&a, 2).expect_err("a failed factor");
    assert!(one.contains(&format!("row {bad}")), "{one}");
    assert_eq!(one, two);
}

/// Triplets enough to be bucketed on several threads (200,000, a third of them repeating a
/// position) give the same matrix on one and two threads, and each entry is its triplets'
/// values summed in the order given (a reference summed serially).
#[test]
fn triplets_bucketed_on_two_threads_sum_in_the_order_given() {
    use codim::solver::CsrMatrix;
    let (n, count) = (3000usize, 200_000usize);
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    let mut t: Vec<(usize, usize, f64)> = Vec::with_capacity(count);
    for k in 0..count {
        let (i, j) = if k % 3 == 2 {
            let (i, j, _) = t[(next() as usize) % t.len()];
            (i, j)
        } else {
            ((next() as usize) % n, (next() as usize) % n)
        };
        t.push((i, j, (next() % 2001) as f64 / 997.0 - 1.0));
    }
    let one = on_threads(1, || CsrMatrix::from_triplets(n, n, &t).expect("a matrix"));
    let two = on_threads(2, || CsrMatrix::from_triplets(n, n, &t).expect("a matrix"));
    assert_eq!(one.indptr, two.indptr);
    assert_eq!(one.indices, two.indices);
    assert!(one
        .values
        .iter()
        .zip(&two.values)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    let mut reference = std::collections::BTreeMap::<(usize, usize), f64>::new();
    for &(i, j, v) in &t {
        *reference.entry((i, j)).or_insert(0.0) += v;
    }
    assert_eq!(reference.len(), two.nnz());
    for (&(i, j), &v) in &reference {
        let (c, vals) = two.row(i);
        let k = c.binary_search(&(j as u32)).expect("the entry");
        assert_eq!(vals[k].to_bits(), v.to_bits(), "({i}, {j})");
    }
}
