//! A scene's cost per step, measured as a user runs it: the mean wall time of each stage of
//! the step pipeline (paper Alg. 1) over a window of steps, the pressure or coupled solve's
//! iterations, the particle counts and the process's peak memory. `codim bench` prints it;
//! `examples/scaling_study.rs` repeats it over grid sizes.

use super::{RunError, Simulation};
use crate::scene::Scene;
use crate::step::{StepStats, Wall};
use serde::Serialize;

/// What [`bench()`] measured.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// Scene name.
    pub scene: String,
    /// Grid cells per axis.
    pub grid: [usize; 3],
    /// Particles per codim 0..=3 at the last measured step.
    pub particles: [usize; 4],
    /// First and last step of the window (1-based, inclusive).
    pub steps: (u64, u64),
    /// Mean seconds per step of each stage over the window.
    pub wall: Wall,
    /// Mean iterations a step of the pressure (or coupled) solve over the window (summed over
    /// a step's solves where it is divided for its films).
    pub iterations: f64,
    /// Its solver.
    pub solver: String,
    /// Seconds to build the simulation (emitters, neighbour structures).
    pub build_seconds: f64,
    /// Peak resident memory of the process so far (bytes; `VmHWM`, 0 where unknown).
    pub peak_bytes: u64,
    /// Kinetic energy at the last step (J): the same for two builds that compute the same.
    pub kinetic_energy: f64,
}

/// Build `scene` and step it to `last`, timing steps `first..=last` (1-based; steps before
/// `first` warm up). Returns the means over the window.
///
/// # Errors
/// [`RunError`] from building the scene or a step; `first` of 0 or after `last` is
/// [`RunError::Bench`].
pub fn bench(scene: Scene, first: u64, last: u64) -> Result<BenchReport, RunError> {
    if first == 0 || first > last {
        return Err(RunError::Bench(format!(
            "the steps to time are {first}..={last}; give 1 ≤ first ≤ last"
        )));
    }
    let name = scene.name.clone();
    let t0 = std::time::Instant::now();
    let mut sim = Simulation::builder(scene).build()?;
    let build_seconds = t0.elapsed().as_secs_f64();
    let grid = sim.lattice().n;
    let mut window: Vec<StepStats> = Vec::new();
    for s in 1..=last {
        let st = sim.step()?;
        if s >= first {
            window.push(st);
        }
    }
    let n = window.len() as f64;
    let mean = |f: fn(&Wall) -> f64| window.iter().map(|s| f(&s.wall)).sum::<f64>() / n;
    let last_row = window.last().expect("first ≤ last: one step at least");
    Ok(BenchReport {
        scene: name,
        grid,
        particles: last_row.particles,
        steps: (first, last),
        wall: Wall {
            emit: mean(|w| w.emit),
            transfer: mean(|w| w.transfer),
            projection: mean(|w| w.projection),
            viscosity: mean(|w| w.viscosity),
            advection: mean(|w| w.advection),
            surface: mean(|w| w.surface),
            transitions: mean(|w| w.transitions),
            total: mean(|w| w.total),
        },
        iterations: window
            .iter()
            .map(|s| s.pressure.iterations as f64)
            .sum::<f64>()
            / n,
        solver: last_row.pressure.solver.clone(),
        build_seconds,
        peak_bytes: peak_bytes(),
        kinetic_energy: last_row.kinetic_energy,
    })
}

/// The process's peak resident memory (bytes) from `/proc/self/status`; 0 where there is none.
pub fn peak_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}
