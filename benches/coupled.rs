//! The coupled surface-tension step at the droplet-collision scale (criterion): the paper's
//! scene (64³ grid, two cubes, 166k codim-0 and 27.5k skin particles, σ = 0.03 N/m,
//! Δt = 0.005 s): the MLS operator and control areas on the skin, then the monolithic system
//! of paper §7 (eq. 24) assembled and solved with BiCGSTAB-ILU(0). The stage split of the
//! measured steps is printed.
//!
//! `cargo bench --bench coupled`.

use codim::scene;
use codim::sim::Simulation;
use criterion::{criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let text = scene::BUILTIN
        .iter()
        .find(|(f, _)| *f == "droplet-collision.toml")
        .map(|(_, t)| *t)
        .expect("built-in droplet-collision scene");
    let sc = scene::parse(text, "droplet-collision").expect("scene");
    let mut sim = Simulation::new(sc).expect("runnable");
    eprintln!(
        "droplet collision: grid {:?}, particles per codim {:?}",
        sim.lattice().n,
        sim.state.particles.count_by_codim()
    );
    let report = |st: &codim::sim::StepStats| {
        let w = &st.wall;
        eprintln!(
            "step {}: total {:.3} s = surface operator + areas {:.3} s ({:.0}%), coupled assembly + solve {:.3} s ({:.0}%, {} BiCGSTAB iterations, residual {:.1e}), transfers {:.3} s ({:.0}%), advection {:.3} s ({:.0}%)",
            st.step,
            w.total,
            w.surface,
            100.0 * w.surface / w.total,
            w.projection,
            100.0 * w.projection / w.total,
            st.pressure.iterations,
            st.pressure.residual,
            w.transfer,
            100.0 * w.transfer / w.total,
            w.advection,
            100.0 * w.advection / w.total
        )
    };
    for _ in 0..2 {
        let st = sim.step().expect("step");
        report(&st);
    }
    let mut grp = c.benchmark_group("coupled");
    grp.sample_size(10);
    grp.bench_function("droplet_collision_step_64cubed", |b| {
        b.iter(|| {
            let st = sim.step().expect("step");
            report(&st);
            st
        })
    });
    grp.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
