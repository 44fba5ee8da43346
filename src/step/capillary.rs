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
//!
//! A free filament (codim 2 with the filament pressure, [`crate::forces::filament`]) has the
//! same kind of limit in the wave of its own spacing, `ω Δt` with `ω` of
//! [`crate::forces::filament::spacing_wave_frequency`] at each particle's radius and length:
//! checked against `numerics.max_filament_wave` before each step when that is finite, the
//! step divided or refused ([`StepError::FilamentWave`]) as `film_step` says. Its default is
//! `inf` (computed and reported each step as `filament_wave_step`, not enforced): a retracting
//! end's crowd reaches `ω Δt` 5–20 and stays bounded (docs/validation.md), and dividing every
//! step for it would cost 3–10×.

use super::StepError;
use crate::forces::filament::{free_filaments, spacing_wave_frequency, tube_lengths};
use crate::particles::Particles;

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
    p.is_free_film(i) && p.m[i] > 0.0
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

/// The largest `ω Δt` of a free filament particle's spacing wave at tension `σ` (N/m),
/// support `h` (m), density `ρ` (kg/m³), step `Δt` (s) (module docs), as
/// [`FilmCourant`] with `courant = ω Δt`; radii `√(m/(ρπl))` capped at `2h` are left out
/// (an unresolved lump, as the per-step report does). `None` without free filaments.
pub fn filament_wave(p: &Particles, h: f64, sigma: f64, rho: f64, dt: f64) -> Option<FilmCourant> {
    let idx = free_filaments(p, h);
    if idx.is_empty() || !(sigma > 0.0) {
        return None;
    }
    let lengths = tube_lengths(p, &idx, h);
    idx.iter()
        .zip(&lengths)
        .filter(|(&i, &l)| l > 0.0 && p.m[i] > 0.0)
        .filter_map(|(&i, &l)| {
            let r = (p.m[i] / (rho * std::f64::consts::PI * l)).sqrt();
            (r < 2.0 * h).then(|| FilmCourant {
                particle: i,
                mass: p.m[i],
                courant: dt * spacing_wave_frequency(r, l, sigma, rho),
            })
        })
        .max_by(|a, b| a.courant.total_cmp(&b.courant))
}

/// [`film_substeps`] for the filaments' `ω Δt` against `max` (`numerics.max_filament_wave`).
///
/// # Errors
/// [`StepError::FilamentWave`] naming the particle, its `ω Δt` and the largest `Δt`.
pub fn filament_substeps(
    c: Option<FilmCourant>,
    max: f64,
    dt: f64,
    substep: bool,
) -> Result<usize, StepError> {
    film_substeps(c, max, dt, substep).map_err(|e| match e {
        StepError::FilmCourant {
            particle,
            mass,
            courant,
            allowed,
            largest,
            substeps,
        } => StepError::FilamentWave {
            particle,
            mass,
            omega_dt: courant,
            allowed,
            largest,
            substeps,
        },
        other => other,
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
