//! The step as a pipeline of swappable parts: the error contract (a failed step leaves the
//! state exactly as it was), determinism across thread counts, the stages a scene builds,
//! user stages in the reseeding slot, and solver reuse across steps.

use codim::scene::{self, Effect, Transfer};
use codim::sim::{RunError, Simulation};
use codim::solver::{
    CsrMatrix, LinearSolver, Params, ReuseStats, SolveError, SolveInfo, WithFallback,
};
use codim::step::{Stage, StageId, StepContext, StepError};
use codim::validate::droplet::DropletParams;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// A small coupled droplet (12 cells across, R = 3 cells) with APIC, so the transfer keeps
/// per-particle state, and gravity, so a step applied twice would show.
fn droplet_scene() -> scene::Scene {
    let p = DropletParams {
        resolution: 12,
        duration: 0.03,
        transfer: Transfer::Apic,
        ..DropletParams::default()
    };
    let mut s = p.scene().expect("scene");
    s.effects.push(Effect::Gravity);
    s
}

/// The coupled solver of the scenes that fails (a non-numerical error, so no fallback
/// answers) on the calls whose number is in `fail`.
struct FailOn {
    inner: Box<dyn LinearSolver>,
    calls: Arc<AtomicUsize>,
    fail: Vec<usize>,
}

impl FailOn {
    /// Count a solve; on a failing call leave a half-written answer behind, as a failing
    /// solver may, and say why.
    fn injected(&self, x: &mut [f64]) -> Option<SolveError> {
        let k = self.calls.fetch_add(1, Ordering::SeqCst) + 1;
        self.fail.contains(&k).then(|| {
            x.iter_mut().for_each(|v| *v = 1e30);
            SolveError::Singular {
                detail: format!("injected failure on call {k}"),
            }
        })
    }
}

impl LinearSolver for FailOn {
    fn name(&self) -> String {
        "fail-on".into()
    }
    fn setup(&mut self, a: &CsrMatrix) -> Result<(), SolveError> {
        self.inner.setup(a)
    }
    fn solve_prepared(
        &mut self,
        a: &CsrMatrix,
        b: &[f64],
        x: &mut [f64],
    ) -> Result<SolveInfo, SolveError> {
        if let Some(e) = self.injected(x) {
            return Err(e);
        }
        self.inner.solve_prepared(a, b, x)
    }
    fn solve_replicated(
        &mut self,
        sys: &codim::solver::ReplicatedSystem,
        b: &[f64],
        x: &mut [f64],
    ) -> Option<Result<SolveInfo, SolveError>> {
        if let Some(e) = self.injected(x) {
            return Some(Err(e));
        }
        self.inner.solve_replicated(sys, b, x)
    }
    fn reuse(&self) -> ReuseStats {
        self.inner.reuse()
    }
    fn fresh(&self) -> Box<dyn LinearSolver> {
        Box::new(FailOn {
            inner: self.inner.fresh(),
            calls: Arc::new(AtomicUsize::new(0)),
            fail: self.fail.clone(),
        })
    }
}

fn scene_solver() -> Box<dyn LinearSolver> {
    let n = droplet_scene().numerics;
    Box::new(WithFallback::new(n.coupled_solver.build(Params {
        tol: n.tolerance,
        precision: n.coupled_precision,
        ..Params::default()
    })))
}

fn same_bits(a: &codim::Particles, b: &codim::Particles) -> bool {
    let v = |x: &[nalgebra::Vector3<f64>], y: &[nalgebra::Vector3<f64>]| {
        x.len() == y.len()
            && x.iter().zip(y).all(|(p, q)| {
                p.iter()
                    .zip(q.iter())
                    .all(|(s, t)| s.to_bits() == t.to_bits())
            })
    };
    v(&a.x, &b.x)
        && v(&a.u, &b.u)
        && v(&a.normal, &b.normal)
        && a.codim == b.codim
        && a.m
            .iter()
            .zip(&b.m)
            .all(|(s, t)| s.to_bits() == t.to_bits())
        && a.area
            .iter()
            .zip(&b.area)
            .all(|(s, t)| s.to_bits() == t.to_bits())
}

/// A coupled solve that fails on the second step: the step is refused with a typed error,
/// the particles and the APIC state are bit for bit what they were, and retrying the step
/// (the solver works again) gives exactly the step an undisturbed run takes: gravity and the
/// body forces were not applied twice.
#[test]
fn a_failed_coupled_solve_leaves_particles_and_transfer_state_as_before() {
    let calls = Arc::new(AtomicUsize::new(0));
    let mut a = Simulation::builder(droplet_scene())
        .coupled_solver(FailOn {
            inner: scene_solver(),
            calls: calls.clone(),
            fail: vec![2],
        })
        .build()
        .expect("runnable");
    let mut b = Simulation::new(droplet_scene()).expect("runnable");
    a.step().expect("first step");
    b.step().expect("first step");
    let before = a.snapshot();
    assert!(!before.transfer_state.is_empty(), "APIC keeps a state");
    let err = a.step().expect_err("the injected failure");
    assert!(
        matches!(
            err,
            RunError::Step {
                step: 2,
                source: StepError::Coupling(_),
                ..
            }
        ),
        "{err:?}"
    );
    let after = a.snapshot();
    assert!(same_bits(&before.particles, &after.particles));
    assert_eq!(before.step, after.step);
    assert!(before
        .transfer_state
        .iter()
        .zip(&after.transfer_state)
        .all(|(s, t)| s.to_bits() == t.to_bits()));
    assert_eq!(before.transfer_state.len(), after.transfer_state.len());
    a.step().expect("the retried step");
    b.step().expect("second step");
    assert!(same_bits(&a.state.particles, &b.state.particles));
    assert_eq!(calls.load(Ordering::SeqCst), 3);
}

/// A stage of the user's that poisons a velocity after advection: the state check refuses the
/// step as non-finite and restores what was there before the step.
#[test]
fn a_non_finite_state_is_refused_and_rolled_back() {
    struct Poison;
    impl Stage for Poison {
        fn name(&self) -> &'static str {
            "poison"
        }
        fn run(&mut self, ctx: &mut StepContext<'_>) -> Result<(), StepError> {
            ctx.state.particles.u[0].x = f64::NAN;
            Ok(())
        }
    }
    let mut sim = Simulation::builder(droplet_scene())
        .stage_after(StageId::Advect, Poison)
        .build()
        .expect("runnable");
    let before = sim.snapshot();
    let err = sim.step().expect_err("non-finite");
    assert!(
        matches!(
            err,
            RunError::Step {
                source: StepError::NonFinite,
                ..
            }
        ),
        "{err:?}"
    );
    assert!(same_bits(&before.particles, &sim.state.particles));
    assert_eq!(sim.state.step, 0);
}

/// A coupled droplet gives bit-identical particles on 1 and 2 threads.
#[test]
fn a_coupled_droplet_is_bit_identical_on_one_and_two_threads() {
    let run = |threads: usize| {
        super::threads::on_threads(threads, || {
            let mut sim = Simulation::new(droplet_scene()).expect("runnable");
            for _ in 0..6 {
                sim.step().expect("step");
            }
            sim.snapshot()
        })
    };
    let (one, two) = (run(1), run(2));
    assert!(same_bits(&one.particles, &two.particles));
    assert_eq!(one.transfer_state.len(), two.transfer_state.len());
    assert!(one
        .transfer_state
        .iter()
        .zip(&two.transfer_state)
        .all(|(s, t)| s.to_bits() == t.to_bits()));
}

const POOL: &str = r#"name = "pool"
effects = ["gravity"]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.4, 0.4, 0.4]
resolution = 12
[time]
dt = 0.01
duration = 0.1
[numerics]
sampling = 2
transfer = "pic"
[[emitter]]
kind = "box"
min = [0.0, 0.0, 0.0]
max = [0.4, 0.4, 0.2]
"#;

/// Only the enabled effects' stages are built: a volume under gravity has no transitions,
/// body forces, viscosity or forces stage; the droplet has transitions, body forces and
/// forces, but no viscosity; a stage inserted after `transitions` (the reseeding slot) runs
/// right after it, once per step.
#[test]
fn a_scene_builds_only_its_stages_and_a_user_stage_slots_in_after_transitions() {
    let pool = Simulation::new(scene::parse(POOL, "pool").expect("scene")).expect("runnable");
    assert_eq!(
        pool.stages(),
        ["to-grid", "couple", "to-particles", "advect"]
    );
    struct Count(Arc<AtomicUsize>);
    impl Stage for Count {
        fn name(&self) -> &'static str {
            "reseed (counting)"
        }
        fn run(&mut self, _ctx: &mut StepContext<'_>) -> Result<(), StepError> {
            self.0.fetch_add(1, Ordering::SeqCst);
            Ok(())
        }
    }
    let n = Arc::new(AtomicUsize::new(0));
    let mut sim = Simulation::builder(droplet_scene())
        .stage_after(StageId::Transitions, Count(n.clone()))
        .build()
        .expect("runnable");
    assert_eq!(
        sim.stages(),
        [
            "transitions",
            "reseed (counting)",
            "body-forces",
            "to-grid",
            "forces",
            "couple",
            "to-particles",
            "advect"
        ]
    );
    sim.step().expect("step");
    sim.step().expect("step");
    assert_eq!(n.load(Ordering::SeqCst), 2);
}

/// Solvers live across steps: in a pool at rest the projection's pattern holds, so from the
/// second step on its MIC(0) factor is refreshed in place (`solver_reuse.pressure.reused`);
/// the coupled droplet sets its solver up once per step.
#[test]
fn solvers_kept_across_steps_reuse_their_pattern_analysis() {
    let mut pool = Simulation::new(scene::parse(POOL, "pool").expect("scene")).expect("runnable");
    let first = pool.step().expect("step");
    assert_eq!(first.solver_reuse.pressure.setups, 1);
    assert_eq!(first.solver_reuse.pressure.reused, 0);
    let mut reused = 0;
    for _ in 0..4 {
        let st = pool.step().expect("step");
        assert_eq!(st.solver_reuse.pressure.setups, 1);
        reused += st.solver_reuse.pressure.reused;
    }
    assert!(reused >= 3, "pattern reused in {reused} of 4 steps");
    let mut drop = Simulation::new(droplet_scene()).expect("runnable");
    let st = drop.step().expect("step");
    assert_eq!(st.solver_reuse.coupled.setups, 1);
    assert_eq!(st.solver_reuse.pressure.setups, 0, "no plain projection");
}
