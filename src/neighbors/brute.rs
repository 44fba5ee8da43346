//! The naive O(n) per query neighbour search: the oracle for the fast ones.

use super::NeighborSearch;
use nalgebra::Vector3;

/// Brute-force search: tests every point.
#[derive(Debug, Clone)]
pub struct BruteForce {
    points: Vec<Vector3<f64>>,
}

impl BruteForce {
    /// Index a copy of `points`.
    pub fn new(points: &[Vector3<f64>]) -> Self {
        Self {
            points: points.to_vec(),
        }
    }
}

impl NeighborSearch for BruteForce {
    fn within(&self, center: &Vector3<f64>, radius: f64, out: &mut Vec<usize>) {
        out.clear();
        let r2 = radius * radius;
        out.extend(
            self.points
                .iter()
                .enumerate()
                .filter(|(_, x)| (*x - center).norm_squared() < r2)
                .map(|(i, _)| i),
        );
    }

    fn len(&self) -> usize {
        self.points.len()
    }
}
