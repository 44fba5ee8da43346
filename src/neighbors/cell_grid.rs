//! Uniform hashed cell grid: points are bucketed into cubic cells of edge `cell`, sorted by
//! cell key; a query visits the `(2k+1)³` cells around the centre with `k = ⌈radius/cell⌉`.

use super::NeighborSearch;
use nalgebra::Vector3;
use std::collections::HashMap;

/// Hashed uniform grid of cubic cells.
pub struct CellGrid {
    cell: f64,
    points: Vec<Vector3<f64>>,
    /// Point indices sorted by cell key.
    order: Vec<usize>,
    /// Cell key → range into `order`.
    cells: HashMap<[i64; 3], (usize, usize)>,
}

impl CellGrid {
    /// Bucket `points` into cells of edge `cell` (m). A non-finite or non-positive `cell` is
    /// replaced by the bounding-box diagonal (one cell), so the search stays correct.
    pub fn new(points: &[Vector3<f64>], cell: f64) -> Self {
        let cell = if cell.is_finite() && cell > 0.0 {
            cell
        } else {
            bbox_diagonal(points).max(1.0)
        };
        let key = |x: &Vector3<f64>| -> [i64; 3] {
            [
                (x.x / cell).floor() as i64,
                (x.y / cell).floor() as i64,
                (x.z / cell).floor() as i64,
            ]
        };
        let mut keyed: Vec<([i64; 3], usize)> = points
            .iter()
            .enumerate()
            .map(|(i, x)| (key(x), i))
            .collect();
        keyed.sort_unstable();
        let mut cells = HashMap::with_capacity(keyed.len() / 4 + 1);
        let mut start = 0;
        while start < keyed.len() {
            let k = keyed[start].0;
            let mut end = start + 1;
            while end < keyed.len() && keyed[end].0 == k {
                end += 1;
            }
            cells.insert(k, (start, end));
            start = end;
        }
        Self {
            cell,
            points: points.to_vec(),
            order: keyed.into_iter().map(|(_, i)| i).collect(),
            cells,
        }
    }
}

fn bbox_diagonal(points: &[Vector3<f64>]) -> f64 {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let d = (hi - lo).norm();
    if d.is_finite() {
        d
    } else {
        1.0
    }
}

impl NeighborSearch for CellGrid {
    fn within(&self, center: &Vector3<f64>, radius: f64, out: &mut Vec<usize>) {
        out.clear();
        if !(radius > 0.0) || !center.iter().all(|v| v.is_finite()) {
            return;
        }
        let r2 = radius * radius;
        let k = (radius / self.cell).ceil() as i64;
        let c = [
            (center.x / self.cell).floor() as i64,
            (center.y / self.cell).floor() as i64,
            (center.z / self.cell).floor() as i64,
        ];
        for i in -k..=k {
            for j in -k..=k {
                for l in -k..=k {
                    if let Some(&(s, e)) = self.cells.get(&[c[0] + i, c[1] + j, c[2] + l]) {
                        for &q in &self.order[s..e] {
                            if (self.points[q] - center).norm_squared() < r2 {
                                out.push(q);
                            }
                        }
                    }
                }
            }
        }
        out.sort_unstable();
    }

    fn len(&self) -> usize {
        self.points.len()
    }
}
