//! The linear theory of a viscous drop's shape oscillation: the exact decay rate and frequency
//! of a normal mode `l` of a free drop (no outer fluid), the reference against which
//! `codim validate rayleigh-oscillation --viscosity μ` is read.
//!
//! Lamb's rate `β = (l − 1)(2l + 1) μ/(ρR²)` (Lamb 1932, §355) is the dissipation of the
//! inviscid mode's irrotational flow, the first term in `ν/(ω₀R²)`. The vortical layer at the
//! traction-free surface changes it at the next order, `O(√(ν/(ω₀R²)))`: at the validation's
//! drop (R = 12.8 mm, σ = 0.03 N/m, ρ = 1000 kg/m³) and μ = 0.05 Pa·s the exact rate is
//! 1.273 1/s against Lamb's 1.526 (−16.6%), at μ = 0.01 it is 0.285 against 0.305 (−6.7%).
//!
//! The normal mode (Reid 1960; Chandrasekhar 1961, §98): perturbations `∝ e^{st} Y_l`, inside
//! the drop `u = ∇(A r^l Y_l) + ∇×∇×(r B j_l(k r) Y_l)` with `k² = −s/ν` (the first term
//! irrotational with pressure `p = −ρ s A r^l Y_l`, the second vortical with no pressure), the
//! surface `r = R + ζ Y_l`. At `r = R`:
//! - kinematics: `s ζ = l A R^{l−1} + l(l + 1) B j_l(kR)/R`;
//! - no tangential stress: `2(l − 1) A R^{l−2} + B [f'' + (l − 1)(l + 2) f/R²] = 0`,
//!   `f = j_l(kr)`;
//! - normal stress against the tension:
//!   `−ρ s A R^l − 2μ [l(l − 1) A R^{l−2} + l(l + 1) B (R f' − f)/R²] = σ (l − 1)(l + 2) ζ/R²`.
//!
//! The determinant of this 3 × 3 system in `(A, B, ζ)` vanishes at the mode's `s = −γ + iω`.
//! Checked (tests/unit/viscous_drop.rs) against its two limits: Lamb's rate and Rayleigh's
//! frequency as `μ → 0`, and for `l = 2` the relaxation of a very viscous drop,
//! `γ = 20σ/(19μR)` (Taylor's relaxation time `(2λ + 3)(19λ + 16) μ_o R/(40(λ + 1)σ)` of a
//! drop of viscosity ratio `λ`, as `λ → ∞`).

use nalgebra::{Complex, Matrix3};

type C = Complex<f64>;

/// A normal mode's decay rate `γ` (1/s) and angular frequency `ω` (rad/s): the amplitude goes as
/// `e^{−γt} cos(ωt)`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Mode {
    /// Amplitude decay rate `γ` (1/s).
    pub rate: f64,
    /// Angular frequency `ω` (rad/s); 0 for an aperiodic mode.
    pub omega: f64,
}

/// Rayleigh's inviscid frequency `ω₀ = √(l(l − 1)(l + 2) σ/(ρR³))` (rad/s).
pub fn rayleigh_omega(l: usize, radius: f64, sigma: f64, density: f64) -> f64 {
    let l = l as f64;
    (l * (l - 1.0) * (l + 2.0) * sigma / (density * radius.powi(3))).sqrt()
}

/// Lamb's decay rate `(l − 1)(2l + 1) μ/(ρR²)` (1/s), the small-viscosity limit.
pub fn lamb_rate(l: usize, radius: f64, density: f64, viscosity: f64) -> f64 {
    let l = l as f64;
    (l - 1.0) * (2.0 * l + 1.0) * viscosity / (density * radius * radius)
}

/// The mode `l ≥ 2` of a free drop of radius `radius` (m), tension `sigma` (N/m), density
/// `density` (kg/m³) and dynamic viscosity `viscosity` (Pa·s), found by Newton's method from
/// Lamb's rate and Rayleigh's frequency. `None` when it does not converge (an overdamped drop,
/// where no oscillating root lies near that start: use [`mode_near`] with a real guess) or the
/// arguments are not positive.
pub fn viscous_mode(
    l: usize,
    radius: f64,
    sigma: f64,
    density: f64,
    viscosity: f64,
) -> Option<Mode> {
    let w0 = rayleigh_omega(l, radius, sigma, density);
    let guess = Complex::new(-lamb_rate(l, radius, density, viscosity), w0);
    mode_near(l, radius, sigma, density, viscosity, guess)
}

/// The root of the dispersion relation nearest (by Newton's method, to a relative step of
/// 1e-10) to `guess = −γ + iω` (1/s); see [`viscous_mode`]. The determinant loses its precision
/// to cancellation for `ν/(ω₀R²)` beyond about 10⁴ (μ ≈ 2000 Pa·s for the validation's drop),
/// where Taylor's `20σ/(19μR)` is exact to 1e-6 anyway.
pub fn mode_near(
    l: usize,
    radius: f64,
    sigma: f64,
    density: f64,
    viscosity: f64,
    guess: Complex<f64>,
) -> Option<Mode> {
    let positive = [radius, sigma, density, viscosity]
        .iter()
        .all(|v| v.is_finite() && *v > 0.0);
    if l < 2 || !positive || !(guess.norm() > 0.0) {
        return None;
    }
    // Units: R = 1, ρ = 1, time 1/ω₀, so σ̂ = 1/(l(l − 1)(l + 2)) and μ̂ = ν/(ω₀R²).
    let w0 = rayleigh_omega(l, radius, sigma, density);
    let lf = l as f64;
    let sig = 1.0 / (lf * (lf - 1.0) * (lf + 2.0));
    let nu = viscosity / (density * w0 * radius * radius);
    // At s = 0 (k = 0) the vortical column is `l + 1` times the irrotational one: a trivial
    // root, divided out.
    let f = |s: C| determinant(l, s, sig, nu) / s;
    let mut s = guess / w0;
    for _ in 0..100 {
        let h = 1e-6 * s.norm();
        let fs = f(s);
        let df = (f(s + h) - f(s - h)) / (2.0 * h);
        if !(fs.norm().is_finite() && df.norm() > 0.0) {
            return None;
        }
        let step = fs / df;
        s -= step;
        if step.norm() <= 1e-10 * s.norm() {
            return Some(Mode {
                rate: -s.re * w0,
                omega: s.im.abs() * w0,
            });
        }
    }
    None
}

/// The dispersion relation's determinant at `s` in the units of [`mode_near`], with the
/// vortical column divided by `j_l(kR)` so that it stays finite for a thin layer (large `|kR|`).
fn determinant(l: usize, s: C, sig: f64, nu: f64) -> C {
    let lf = l as f64;
    let k = (-s / nu).sqrt();
    let (jm, j) = spherical_bessel(l, k);
    // j_l'/j_l and j_l''/j_l from the recurrence and the Bessel equation.
    let d1 = jm / j - (lf + 1.0) / k;
    let d2 = -d1 * 2.0 / k - (C::new(1.0, 0.0) - C::new(lf * (lf + 1.0), 0.0) / (k * k));
    let (fr, fp, fpp) = (C::new(1.0, 0.0), k * d1, k * k * d2);
    let two_mu = 2.0 * nu;
    let q = (lf - 1.0) * (lf + 2.0);
    Matrix3::new(
        C::new(lf, 0.0),
        fr * lf * (lf + 1.0),
        -s,
        C::new(2.0 * (lf - 1.0), 0.0),
        fpp + fr * q,
        C::new(0.0, 0.0),
        -s - two_mu * lf * (lf - 1.0),
        -(fp - fr) * two_mu * lf * (lf + 1.0),
        C::new(-sig * q, 0.0),
    )
    .determinant()
}

/// `(j_{l−1}(z), j_l(z))`, both scaled by the same positive factor (the ratio is what the
/// determinant uses): the power series for `|z| < l + 1`, else upward recurrence from
/// `j₀ = sin z/z`, `j₁ = sin z/z² − cos z/z` with `sin`, `cos` scaled by `e^{−|Im z|}` so a thin
/// vortical layer (large imaginary part) does not overflow.
fn spherical_bessel(l: usize, z: C) -> (C, C) {
    if z.norm() < l as f64 + 1.0 {
        return (series(l - 1, z), series(l, z));
    }
    let i = C::new(0.0, 1.0);
    let y = z.im.abs();
    let (ep, em) = ((i * z - y).exp(), (-i * z - y).exp());
    let (sin, cos) = ((ep - em) / (2.0 * i), (ep + em) / 2.0);
    let mut prev = sin / z;
    let mut cur = sin / (z * z) - cos / z;
    for n in 1..l {
        let next = cur * ((2 * n + 1) as f64) / z - prev;
        prev = cur;
        cur = next;
    }
    (prev, cur)
}

/// `j_n(z) = z^n/(2n + 1)!! Σ_k (−z²/2)^k / (k! (2n + 3)(2n + 5)⋯(2n + 2k + 1))`.
fn series(n: usize, z: C) -> C {
    let mut lead = C::new(1.0, 0.0);
    for m in 1..=n {
        lead *= z / (2 * m + 1) as f64;
    }
    let x = -z * z / 2.0;
    let (mut term, mut sum) = (C::new(1.0, 0.0), C::new(1.0, 0.0));
    for k in 1..60 {
        term *= x / (k as f64 * (2 * n + 2 * k + 1) as f64);
        sum += term;
        if term.norm() < 1e-17 * sum.norm() {
            break;
        }
    }
    lead * sum
}
