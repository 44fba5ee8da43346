//! The energy budget of one step, as written to `stats.jsonl` under `energy`.
//!
//! Every term is evaluated at the start of the step (time `tⁿ`, positions `xⁿ`, velocities
//! `uⁿ`), so one line's terms describe one state and the sum `kinetic + surface + gravity`
//! is that state's mechanical energy. An inviscid, unforced liquid keeps it; viscosity takes
//! `−viscous_work` out of it per step.
//!
//! - **Kinetic** `Σ_p ½ m_p |u_p|²` (J), per codimension 0–3: the particles' own velocities
//!   (FLIP/APIC keep the volume's, so this is the particles' energy, not the grid's).
//! - **Surface** `σ Σ_p S_p` (J) over codim-1/2 particles with their control areas `S_p`
//!   (paper App. D: a film's area is doubled for its two sides, a filament's is its tube),
//!   from the tension geometry the forces stage builds anyway; 0 without surface tension.
//! - **Gravity** `−Σ_p m_p g·x_p` (J, zero at the world origin); 0 without gravity.
//! - **Viscous work** (J, ≤ 0 for a dissipative viscosity): the change of kinetic energy
//!   through the viscosity stage of this step, the grid's (face masses `ρ`-weighted,
//!   `Σ_f ½ m_f v_f²`) and the codim-1/2 particles'.

use crate::particles::{Codim, Particles};
use nalgebra::Vector3;
use serde::Serialize;

/// The energy budget at the start of a step (J).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Energy {
    /// Simulated time of the state the terms describe, `tⁿ` (s).
    pub time: f64,
    /// Kinetic energy per codimension 0–3 (J).
    pub kinetic: [f64; 4],
    /// Surface energy `σ Σ S` (J).
    pub surface: f64,
    /// Gravitational energy `−Σ m g·x` (J).
    pub gravity: f64,
    /// Kinetic energy the viscosity stage changed this step (J; ≤ 0 when it dissipates).
    pub viscous_work: f64,
    /// `Σ kinetic + surface + gravity` (J).
    pub total: f64,
}

impl Energy {
    /// The kinetic and gravitational terms of `p` at time `t` (surface and viscous work 0).
    pub fn of(p: &Particles, t: f64, gravity: Option<Vector3<f64>>) -> Self {
        let mut kinetic = [0.0; 4];
        for i in 0..p.len() {
            kinetic[p.codim[i].value()] += 0.5 * p.m[i] * p.u[i].norm_squared();
        }
        let gravity = gravity.map_or(0.0, |g| {
            -p.x.iter().zip(&p.m).map(|(x, m)| m * g.dot(x)).sum::<f64>()
        });
        let mut e = Self {
            time: t,
            kinetic,
            gravity,
            ..Self::default()
        };
        e.sum();
        e
    }

    /// Recompute [`Energy::total`].
    pub fn sum(&mut self) {
        self.total = self.kinetic.iter().sum::<f64>() + self.surface + self.gravity;
    }
}

/// `Σ ½ m |u|²` (J) of the codim-1/2 particles of `p`.
pub fn surface_kinetic(p: &Particles) -> f64 {
    (0..p.len())
        .filter(|&i| matches!(p.codim[i], Codim::Sheet | Codim::Filament))
        .map(|i| 0.5 * p.m[i] * p.u[i].norm_squared())
        .sum()
}
