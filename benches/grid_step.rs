//! One volume step at 64³ with about 200k codim-0 particles (criterion): a dam-break column
//! under gravity with APIC and viscosity on, the stage split printed once.
//!
//! `cargo bench --bench grid_step`.

use codim::grid::step::{step, FluidParams};
use codim::grid::{Apic, MacGrid};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;

/// Grid, positions, velocities, masses.
type Setup = (MacGrid, Vec<Vector3<f64>>, Vec<Vector3<f64>>, Vec<f64>);

fn setup() -> Setup {
    let n = 64;
    let dx = 1.0 / n as f64;
    let h = dx / 2.0;
    let mut x = Vec::new();
    // 2×2×2 per cell in x < 0.2, z < 0.5: 204,800 particles.
    for k in 0..((0.5 / h) as usize) {
        for j in 0..2 * n {
            for i in 0..((0.2 / h) as usize) {
                x.push(Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * h);
            }
        }
    }
    let u = vec![Vector3::zeros(); x.len()];
    let m = vec![1000.0 * (dx / 2.0).powi(3); x.len()];
    (MacGrid::new([n, n, n], dx, Vector3::zeros()), x, u, m)
}

fn bench(c: &mut Criterion) {
    let params = FluidParams {
        viscosity: Some(1e-6),
        ..FluidParams::default()
    };
    let (mut g, mut x, mut u, m) = setup();
    let mut apic = Apic::default();
    let r = step(
        &mut g,
        &mut apic,
        &mut x,
        &mut u,
        &m,
        1.0 / 60.0,
        &params,
        None,
    )
    .expect("step");
    eprintln!(
        "64³, {} particles: transfer {:.3} s, projection {:.3} s ({} CG iterations), viscosity {:.3} s, advection {:.3} s",
        x.len(), r.transfer_seconds, r.projection_seconds, r.solver_iterations, r.viscosity_seconds, r.advection_seconds
    );
    let mut grp = c.benchmark_group("grid_step");
    grp.sample_size(10);
    grp.bench_function("apic_viscous_64cubed_200k", |b| {
        b.iter(|| {
            step(
                &mut g,
                &mut apic,
                &mut x,
                &mut u,
                &m,
                1.0 / 60.0,
                &params,
                None,
            )
            .expect("step")
        })
    });
    grp.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
