//! The paper's numerical validations (paper §10.1), runnable as `codim validate NAME`.

pub mod bursting_bubble;
pub mod catenoid;
pub mod dripping;
pub mod droplet;
pub mod filament_breakup;
pub mod fluid_chain;
pub mod shear_mode;
pub mod sphere_deformation;
pub mod sphere_diffusion;
pub mod taylor_culick;
pub mod viscous_drop;
pub mod water_bell;

/// Least-squares slope of `(t, y)`; `None` with fewer than three points.
pub(crate) fn slope(pts: &[(f64, f64)]) -> Option<f64> {
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let (mt, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let num: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1 - my)).sum();
    let den: f64 = pts.iter().map(|p| (p.0 - mt) * (p.0 - mt)).sum();
    (den > 0.0).then(|| num / den)
}
