//! Ghost-fluid fractions for the coupled solve (Gibou et al. 2002): faces between a fluid and
//! an air cell place the free surface where a volume's skin is, so their pressure gradient is
//! `1/θ` times steeper and their mass `θ ρ Δx³`.

use crate::grid::projection::{CellLabel, Domain};
use crate::grid::MacGrid;
use crate::neighbors::CellGrid;
use nalgebra::Vector3;
use rayon::prelude::*;

/// Ghost-fluid fractions `θ` of the faces between a fluid and an air cell, from the skin's
/// signed distance `φ(x) = (x − x_p)·n_p` to the nearest skin particle `p` within `1.5 Δx`
/// (m, > 0 outside the liquid). Faces without a skin particle near both cell centres keep 1.
pub(crate) fn ghost_fractions(
    grid: &MacGrid,
    dom: &Domain,
    xs: &[Vector3<f64>],
    normals: &[Vector3<f64>],
    ghost: &mut [Vec<f64>; 3],
) {
    let skin: Vec<usize> = (0..xs.len())
        .filter(|&i| normals[i] != Vector3::zeros())
        .collect();
    if skin.is_empty() {
        return;
    }
    let pts: Vec<Vector3<f64>> = skin.iter().map(|&i| xs[i]).collect();
    let search = CellGrid::new(&pts, grid.dx);
    let radius = 1.5 * grid.dx;
    let phi = |x: &Vector3<f64>, nb: &mut Vec<usize>| -> Option<f64> {
        // The nearest, the lowest index among equals: no need for the neighbours in order.
        search.within_any_order(x, radius, nb);
        let k = nb.iter().copied().min_by(|&a, &b| {
            (pts[a] - x)
                .norm_squared()
                .total_cmp(&(pts[b] - x).norm_squared())
                .then(a.cmp(&b))
        })?;
        Some((x - pts[k]).dot(&normals[skin[k]]))
    };
    let centre = |cell: usize| grid.cell_centre(cell);
    let touching = dom.faces_touching_fluid(grid);
    for (a, ga) in ghost.iter_mut().enumerate() {
        // A face between a fluid and an air cell touches the fluid: only those can change.
        let fractions: Vec<(usize, f64)> = touching[a]
            .par_iter()
            .map_init(Vec::new, |nb, &f| -> Option<(usize, f64)> {
                if dom.theta[a][f] == 0.0 {
                    return None;
                }
                let (lo, hi) = grid.face_cells(a, grid.face_ijk(a, f));
                let (lo, hi) = (lo?, hi?);
                let (liquid, air) = match (dom.label[lo], dom.label[hi]) {
                    (CellLabel::Fluid, CellLabel::Air) => (lo, hi),
                    (CellLabel::Air, CellLabel::Fluid) => (hi, lo),
                    _ => return None,
                };
                let (pl, pa) = (phi(&centre(liquid), nb)?, phi(&centre(air), nb)?);
                let t = if pl < 0.0 && pa > 0.0 {
                    pl / (pl - pa)
                } else if pl >= 0.0 {
                    0.0
                } else {
                    1.0
                };
                Some((f, t.clamp(0.1, 1.0)))
            })
            .flatten()
            .collect();
        for (f, t) in fractions {
            ga[f] = t;
        }
    }
}
