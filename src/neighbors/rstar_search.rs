//! Neighbour search with an R*-tree (crate `rstar`), bulk-loaded once.

use super::NeighborSearch;
use nalgebra::Vector3;
use rstar::{primitives::GeomWithData, RTree};

type Entry = GeomWithData<[f64; 3], usize>;

/// R*-tree over the indexed points.
pub struct RStarSearch {
    tree: RTree<Entry>,
    len: usize,
}

impl RStarSearch {
    /// Bulk-load the tree from `points` (O(n log n)).
    pub fn new(points: &[Vector3<f64>]) -> Self {
        let entries: Vec<Entry> = points
            .iter()
            .enumerate()
            .map(|(i, x)| GeomWithData::new([x.x, x.y, x.z], i))
            .collect();
        Self {
            tree: RTree::bulk_load(entries),
            len: points.len(),
        }
    }
}

impl NeighborSearch for RStarSearch {
    fn within(&self, center: &Vector3<f64>, radius: f64, out: &mut Vec<usize>) {
        out.clear();
        let r2 = radius * radius;
        let c = [center.x, center.y, center.z];
        // `locate_within_distance` is inclusive (≤ r²); the paper's neighbourhood is strict.
        out.extend(
            self.tree
                .locate_within_distance(c, r2)
                .filter(|e| {
                    let g = e.geom();
                    let d2 = (g[0] - c[0]).powi(2) + (g[1] - c[1]).powi(2) + (g[2] - c[2]).powi(2);
                    d2 < r2
                })
                .map(|e| e.data),
        );
        out.sort_unstable();
    }

    fn len(&self) -> usize {
        self.len
    }
}
