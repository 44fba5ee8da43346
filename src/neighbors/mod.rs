//! Fixed-radius neighbour search behind one trait (paper App. A: `N_p = {q : |x_p − x_q| < h}`).
//!
//! Three implementations answer the same question:
//! - [`BruteForce`]: the naive O(n²) oracle the others are tested against;
//! - [`RStarSearch`]: an R*-tree (crate `rstar`), good for irregular, sparse clouds;
//! - [`CellGrid`]: a uniform hashed cell grid with cell size = search radius, good for the
//!   dense, near-uniform sampling of simulations.
//!
//! Queries return indices **including** the query particle itself when it is a member of the
//! set (distance 0), in ascending index order, so results are deterministic and independent of
//! the implementation and of the thread count.

mod brute;
mod cell_grid;
mod rstar_search;

pub use brute::BruteForce;
pub use cell_grid::CellGrid;
pub use rstar_search::RStarSearch;

use nalgebra::Vector3;
use rayon::prelude::*;

/// A spatial index over a fixed set of points answering radius queries.
pub trait NeighborSearch: Send + Sync {
    /// Append to `out` the indices `q` of all indexed points with `|x_q − center| < radius`,
    /// sorted ascending. `out` is cleared first.
    fn within(&self, center: &Vector3<f64>, radius: f64, out: &mut Vec<usize>);

    /// Number of indexed points.
    fn len(&self) -> usize;

    /// True if no points are indexed.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Which neighbour search to build (for CLIs and scene files).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SearchKind {
    /// Uniform hashed cell grid.
    #[default]
    CellGrid,
    /// R*-tree.
    RStar,
    /// O(n²) brute force (testing only).
    Brute,
}

/// Build the search structure of the given kind; `radius` is the query radius it is tuned for.
pub fn build_search(
    kind: SearchKind,
    points: &[Vector3<f64>],
    radius: f64,
) -> Box<dyn NeighborSearch> {
    match kind {
        SearchKind::CellGrid => Box::new(CellGrid::new(points, radius)),
        SearchKind::RStar => Box::new(RStarSearch::new(points)),
        SearchKind::Brute => Box::new(BruteForce::new(points)),
    }
}

/// Neighbour lists for a set of query points, in compressed-row form:
/// the neighbours of query `i` are `indices[offsets[i]..offsets[i + 1]]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NeighborLists {
    /// Row offsets, length `n + 1`.
    pub offsets: Vec<usize>,
    /// Concatenated neighbour indices.
    pub indices: Vec<usize>,
}

impl NeighborLists {
    /// Query `search` at every point of `queries` with radius `radius` (in parallel; the
    /// result does not depend on the thread count).
    pub fn build<S: NeighborSearch + ?Sized>(
        search: &S,
        queries: &[Vector3<f64>],
        radius: f64,
    ) -> Self {
        let rows: Vec<Vec<usize>> = queries
            .par_iter()
            .map_init(Vec::new, |buf, x| {
                search.within(x, radius, buf);
                buf.clone()
            })
            .collect();
        let mut offsets = Vec::with_capacity(rows.len() + 1);
        offsets.push(0);
        let total: usize = rows.iter().map(Vec::len).sum();
        let mut indices = Vec::with_capacity(total);
        for r in rows {
            indices.extend_from_slice(&r);
            offsets.push(indices.len());
        }
        Self { offsets, indices }
    }

    /// Number of query rows.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// True if there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Neighbours of query `i`.
    pub fn of(&self, i: usize) -> &[usize] {
        &self.indices[self.offsets[i]..self.offsets[i + 1]]
    }

    /// Mean number of neighbours per row.
    pub fn mean_count(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            self.indices.len() as f64 / self.len() as f64
        }
    }
}
