//! Assembly of the codim-1 MLS Laplacian on sphere points (criterion), at 1 and 2 threads.
//!
//! `cargo bench --bench laplacian`.

use codim::mls::{Cloud, CodimOperator, LocalOperatorExt, OperatorConfig, Quadratic, Quartic};
use codim::neighbors::SearchKind;
use codim::particles::{Codim, Particles};
use codim::sampling::{fibonacci_sphere, sphere_h_for_neighbours};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use nalgebra::Vector3;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("laplacian_assembly");
    g.sample_size(10);
    for &n in &[30_000usize, 100_000] {
        let x = fibonacci_sphere(n, 1.0, Vector3::zeros());
        let p = Particles::from_positions(&x, Codim::Sheet);
        // The paper's density: h = 0.1 at 30k points, ~75 neighbours.
        let h = sphere_h_for_neighbours(n, 1.0, 75.0);
        g.throughput(Throughput::Elements(n as u64));
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            let cfg = OperatorConfig {
                orient: false,
                ..OperatorConfig::default()
            };
            g.bench_with_input(
                BenchmarkId::new(format!("quadratic/{threads}t"), n),
                &n,
                |b, _| {
                    b.iter(|| {
                        pool.install(|| {
                            let cloud = Cloud::new(&p, h, SearchKind::CellGrid).expect("cloud");
                            CodimOperator::<1, Quadratic>::new(cfg)
                                .laplacian_matrix(&cloud)
                                .expect("L")
                        })
                    })
                },
            );
            if n == 100_000 {
                g.bench_with_input(
                    BenchmarkId::new(format!("quartic/{threads}t"), n),
                    &n,
                    |b, _| {
                        b.iter(|| {
                            pool.install(|| {
                                let cloud = Cloud::new(&p, h, SearchKind::CellGrid).expect("cloud");
                                CodimOperator::<1, Quartic>::new(cfg)
                                    .laplacian_matrix(&cloud)
                                    .expect("L")
                            })
                        })
                    },
                );
            }
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
