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
