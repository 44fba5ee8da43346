//! The viscous drop's linear theory (`codim::validate::viscous_drop`) against its two limits,
//! which come from other derivations: Lamb's irrotational dissipation for a weakly viscous drop
//! and Taylor's relaxation of a very viscous one.

use codim::validate::viscous_drop::{lamb_rate, mode_near, rayleigh_omega, viscous_mode};
use nalgebra::Complex;
use proptest::prelude::*;

const R: f64 = 0.0128;
const SIGMA: f64 = 0.03;
const RHO: f64 = 1000.0;

/// As μ → 0 the decay rate is Lamb's `5μ/(ρR²)` and the frequency Rayleigh's; the correction
/// is the vortical layer's, `O(√(ν/(ω₀R²)))`, so it shrinks by about √10 per decade of μ.
#[test]
fn weak_viscosity_gives_lambs_rate_and_rayleighs_frequency() {
    let w0 = rayleigh_omega(2, R, SIGMA, RHO);
    let mut gaps = Vec::new();
    for mu in [1e-5, 1e-4, 1e-3] {
        let m = viscous_mode(2, R, SIGMA, RHO, mu).expect("an oscillating mode");
        let lamb = lamb_rate(2, R, RHO, mu);
        let gap = 1.0 - m.rate / lamb;
        println!(
            "μ {mu:e}: rate {:.6e} (Lamb {lamb:.6e}, gap {gap:.4}), ω {:.6} (ω₀ {w0:.6})",
            m.rate, m.omega
        );
        assert!(gap > 0.0 && gap < 0.03, "μ = {mu}: gap {gap}");
        assert!((m.omega / w0 - 1.0).abs() < 1e-3, "μ = {mu}: ω {}", m.omega);
        gaps.push(gap);
    }
    for w in gaps.windows(2) {
        let ratio = w[1] / w[0];
        assert!((2.8..3.6).contains(&ratio), "gap ratio per decade {ratio}");
    }
}

/// A very viscous drop relaxes without oscillating at `γ = 20σ/(19μR)` for `l = 2` (Taylor's
/// relaxation time of a drop of viscosity ratio λ, `(2λ + 3)(19λ + 16) μ_o R/(40(λ + 1)σ)`, as
/// λ → ∞), found from a guess a factor of two away.
#[test]
fn strong_viscosity_relaxes_at_taylors_rate() {
    for mu in [30.0, 100.0, 300.0] {
        let stokes = 20.0 * SIGMA / (19.0 * mu * R);
        let m = mode_near(2, R, SIGMA, RHO, mu, Complex::new(-0.5 * stokes, 0.0))
            .expect("a relaxing mode");
        println!(
            "μ {mu}: rate {:.6e}, Stokes {stokes:.6e}, ω {}",
            m.rate, m.omega
        );
        assert!((m.rate / stokes - 1.0).abs() < 1e-3, "rate {}", m.rate);
        assert!(m.omega.abs() < 1e-9 * stokes);
    }
}

#[test]
fn bad_arguments_give_none() {
    assert!(viscous_mode(1, R, SIGMA, RHO, 0.01).is_none());
    assert!(viscous_mode(2, R, SIGMA, RHO, 0.0).is_none());
    assert!(viscous_mode(2, -R, SIGMA, RHO, 0.01).is_none());
    assert!(viscous_mode(2, R, f64::NAN, RHO, 0.01).is_none());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// For any drop with `ν/(ω₀R²)` in [1e-6, 1e-3] and modes 2–4 the rate lies below Lamb's by
    /// less than 10% and the frequency within 1% of Rayleigh's.
    #[test]
    fn weakly_viscous_modes_lie_just_below_lamb(
        l in 2usize..5,
        radius in 1e-3f64..5e-2,
        sigma in 0.01f64..0.1,
        lognu in -6.0f64..-3.0,
    ) {
        let w0 = rayleigh_omega(l, radius, sigma, RHO);
        let mu = 10f64.powf(lognu) * w0 * radius * radius * RHO;
        let m = viscous_mode(l, radius, sigma, RHO, mu).expect("an oscillating mode");
        let lamb = lamb_rate(l, radius, RHO, mu);
        prop_assert!(m.rate < lamb && m.rate > 0.9 * lamb, "rate {} Lamb {}", m.rate, lamb);
        prop_assert!((m.omega / w0 - 1.0).abs() < 0.01, "ω {} ω₀ {}", m.omega, w0);
    }
}
