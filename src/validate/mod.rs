//! The paper's numerical validations (paper §10.1), runnable as `codim validate NAME`.

pub mod bursting_bubble;
pub mod catenoid;
pub mod dripping;
pub mod droplet;
pub mod filament_breakup;
pub mod fluid_chain;
pub mod fluid_polygon;
pub mod shear_mode;
pub mod sphere_deformation;
pub mod sphere_diffusion;
pub mod taylor_culick;
pub mod viscous_drop;
pub mod water_bell;
pub mod water_bell_gravity;
pub mod weak_tension;

/// `numerics.skin_release` of the jet validations and scene files (units of `h`): at 1 a
/// falling jet's leading face outruns its liquid and is shed as free film, whose capillary
/// limit then divides every later step; at 2 it stays skin (docs/accuracy/transitions.md, the
/// skin's release, has both reaches measured on every jet validation).
pub const JET_SKIN_RELEASE: f64 = 2.0;

/// The first of `flags` (a flag's name and its value) that is not a finite number above 0, as
/// a sentence naming it; `None` when all are.
pub fn not_positive(flags: &[(&str, f64)]) -> Option<String> {
    flags
        .iter()
        .find(|(_, v)| !(v.is_finite() && *v > 0.0))
        .map(|(flag, v)| format!("{flag} is {v}; it must be a finite number > 0"))
}

/// `len` (m, the value of `flag`) under `cells` grid cells of `cell` (m, `--cell`), as a
/// sentence naming both and what cannot be measured (`what`); `None` when it is not.
pub fn under_cells(flag: &str, len: f64, cell: f64, cells: f64, what: &str) -> Option<String> {
    (len < cells * cell).then(|| {
        format!(
            "{flag} {len} m is under {cells} × --cell ({cell} m): {what}; use a larger {flag} or a finer --cell"
        )
    })
}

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
