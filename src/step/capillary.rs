//! The capillary time-step limit of free films, checked before every step.
//!
//! A free film (paper §7, codim 1 moving with its own velocity) carries waves and a retracting
//! rim at Culick's speed `V = √(2σ/(ρτ))` (the thin sheet's sinuous wave speed, Taylor 1959).
//! A film particle is a patch of one-sided area `s² = m/(ρτ)` (App. D), so the number of
//! spacings such a wave crosses per step, the film's capillary Courant number, is
//!
//! `C_p = V Δt / s = Δt √(2σ / m_p)`,
//!
//! the particle's own frequency under tension: it depends on its mass alone. Stretching a film
//! thins it and widens its spacing alike and leaves `C_p` as it was; splitting its mass
//! (reseeding's insertions, a finer sampling) raises it.
//!
//! The implicit tension keeps the film stable far above `C = 1` (a film at `C = 7.7` stays
//! finite), but the Taylor–Culick rim runs 6–11% slow at 1.1–1.55: it passes film it gathers a step
//! late (docs/validation.md). So a step whose largest `C_p` is above
//! `numerics.max_film_courant` (default 1) is taken in `k = ⌈C / max_film_courant⌉` equal
//! steps (`numerics.film_step = "substep"`, the default: the rim is then as accurate as at
//! the smaller step), or refused with [`StepError::FilmCourant`] (`film_step = "refuse"`).

use super::StepError;
use crate::particles::{Codim, Particles};

/// The largest capillary Courant number of a free film, and where.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilmCourant {
    /// The particle (index).
    pub particle: usize,
    /// Its mass (kg).
    pub mass: f64,
    /// `C_p = Δt √(2σ/m_p)`.
    pub courant: f64,
}

/// Is particle `i` a free film (a sheet with its own thickness, not fixed, with mass)?
fn free_film(p: &Particles, i: usize) -> bool {
    p.codim[i] == Codim::Sheet && p.thickness[i] > 0.0 && !p.fixed[i] && p.m[i] > 0.0
}

/// The largest `C_p = Δt √(2σ/m_p)` over the free film particles of `p` at tension `σ` (N/m)
/// and step `Δt` (s) (module docs); `None` without free film or tension.
pub fn film_courant(p: &Particles, sigma: f64, dt: f64) -> Option<FilmCourant> {
    if !(sigma > 0.0) {
        return None;
    }
    (0..p.len())
        .filter(|&i| free_film(p, i))
        .map(|i| FilmCourant {
            particle: i,
            mass: p.m[i],
            courant: dt * (2.0 * sigma / p.m[i]).sqrt(),
        })
        .max_by(|a, b| a.courant.total_cmp(&b.courant))
}

/// The most equal steps a step is divided into for its films.
pub const MAX_FILM_SUBSTEPS: usize = 100;

/// How many equal steps keep every free film within `max` (`numerics.max_film_courant`):
/// 1 when `c` is within it; `⌈C / max⌉` when `substep`; otherwise, or when that exceeds
/// [`MAX_FILM_SUBSTEPS`], [`StepError::FilmCourant`] naming the particle, its number and the
/// largest `Δt` that passes.
///
/// # Errors
/// [`StepError::FilmCourant`] as above.
pub fn film_substeps(
    c: Option<FilmCourant>,
    max: f64,
    dt: f64,
    substep: bool,
) -> Result<usize, StepError> {
    let Some(c) = c.filter(|c| c.courant > max) else {
        return Ok(1);
    };
    let k = (c.courant / max).ceil();
    if substep && k <= MAX_FILM_SUBSTEPS as f64 {
        return Ok(k as usize);
    }
    Err(StepError::FilmCourant {
        particle: c.particle,
        mass: c.mass,
        courant: c.courant,
        allowed: max,
        largest: dt * max / c.courant,
        substeps: substep.then_some(k),
    })
}

/// What a refused film step tells its user: with `substeps` (the division asked for and too
/// many), that the film is too thin or light for the step; otherwise the ways out.
pub fn advice(substeps: Option<f64>, largest: f64) -> String {
    match substeps {
        Some(k) => format!(
            "It would take {k} substeps, more than {MAX_FILM_SUBSTEPS}: the film is too thin (or its particles too light) for this step. Use time.dt ≤ {:.3e} s, or raise numerics.max_film_courant (the film stays stable, less accurate)",
            largest * MAX_FILM_SUBSTEPS as f64
        ),
        None => format!(
            "Use time.dt ≤ {largest:.3e} s, numerics.film_step = \"substep\", or raise numerics.max_film_courant (the film stays stable, less accurate)"
        ),
    }
}
