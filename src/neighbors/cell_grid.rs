//! Uniform hashed cell grid: points are bucketed into cubic cells of edge `cell`, sorted by
//! cell key; a query visits the `(2k+1)³` cells around the centre with `k = ⌈radius/cell⌉`.

use super::NeighborSearch;
use nalgebra::Vector3;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Hashed uniform grid of cubic cells.
pub struct CellGrid {
    cell: f64,
    /// Point indices sorted by cell key (ascending within a cell).
    order: Vec<usize>,
    /// The points in the order of `order`, so a cell's points are contiguous in memory.
    sorted: Vec<Vector3<f64>>,
    /// Cell key → range into `order`.
    cells: HashMap<[i64; 3], (usize, usize), BuildHasherDefault<CellHasher>>,
    len: usize,
}

/// A multiply–rotate hash of the three cell coordinates (the keys are small integers from
/// this process, so the default hasher's resistance to chosen keys buys nothing here and
/// cost a tenth of a step's neighbour queries).
#[derive(Default, Clone, Copy)]
struct CellHasher(u64);

impl Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        // `[i64; 3]` hashes as its 24 bytes in one call: three words.
        for c in bytes.chunks(8) {
            let mut w = [0u8; 8];
            w[..c.len()].copy_from_slice(c);
            self.write_u64(u64::from_le_bytes(w));
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
    fn write_i64(&mut self, v: i64) {
        self.write_u64(v as u64);
    }
    fn write_usize(&mut self, v: usize) {
        self.write_u64(v as u64);
    }
}

impl CellGrid {
    /// The connected pieces of `points` (the points this grid was built from) with links
    /// shorter than `link` (m): lists of indices, each ascending, in the order of their lowest
    /// index.
    pub fn pieces(&self, points: &[Vector3<f64>], link: f64) -> Vec<Vec<usize>> {
        let mut piece = vec![usize::MAX; points.len()];
        let mut out = Vec::new();
        let (mut stack, mut nb) = (Vec::new(), Vec::new());
        for start in 0..points.len() {
            if piece[start] != usize::MAX {
                continue;
            }
            let id = out.len();
            let mut members = vec![start];
            piece[start] = id;
            stack.push(start);
            while let Some(a) = stack.pop() {
                self.within_any_order(&points[a], link, &mut nb);
                for &b in &nb {
                    if piece[b] == usize::MAX {
                        piece[b] = id;
                        members.push(b);
                        stack.push(b);
                    }
                }
            }
            members.sort_unstable();
            out.push(members);
        }
        out
    }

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
        let mut cells = HashMap::with_capacity_and_hasher(keyed.len() / 4 + 1, Default::default());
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
            sorted: keyed.iter().map(|&(_, i)| points[i]).collect(),
            order: keyed.into_iter().map(|(_, i)| i).collect(),
            cells,
            len: points.len(),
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

impl CellGrid {
    /// [`NeighborSearch::within`] without the final sort: the same indices in cell order
    /// (deterministic, but not ascending). For callers that only sum or test over the
    /// neighbours: at 64 particles a cell and `radius` = the cell, the sort of the ~270
    /// indices costs about as much as the search.
    pub fn within_any_order(&self, center: &Vector3<f64>, radius: f64, out: &mut Vec<usize>) {
        out.clear();
        self.scan(center, radius, false, |q, _| {
            out.push(q);
            false
        });
    }

    /// Visit the points within `radius` of `center` (index and position) until `visit`
    /// returns true; returns whether it did. When `radius` is at most the cell, the cells
    /// are visited nearest first (the centre, its 6 faces, 12 edges, 8 corners): for a test
    /// that most points pass early (e.g. "are there neighbours in every direction?"), which
    /// then need not scan the whole neighbourhood.
    pub fn any_within(
        &self,
        center: &Vector3<f64>,
        radius: f64,
        visit: impl FnMut(usize, &Vector3<f64>) -> bool,
    ) -> bool {
        self.scan(center, radius, true, visit)
    }

    /// The scan behind [`Self::within_any_order`] (cells in `(i, j, l)` order) and
    /// [`Self::any_within`] (`nearest_first`). A cell whose box is farther than `radius` holds
    /// no neighbour and is skipped (about a quarter of the 27 cells at `radius` = the cell).
    fn scan(
        &self,
        center: &Vector3<f64>,
        radius: f64,
        nearest_first: bool,
        mut visit: impl FnMut(usize, &Vector3<f64>) -> bool,
    ) -> bool {
        if !(radius > 0.0) || !center.iter().all(|v| v.is_finite()) {
            return false;
        }
        let r2 = radius * radius;
        let k = (radius / self.cell).ceil() as i64;
        // The centre in cell units, and its cell.
        let s = center / self.cell;
        let c = [s.x.floor() as i64, s.y.floor() as i64, s.z.floor() as i64];
        // The slack keeps a cell whose gap equals the radius to rounding, so the answer is
        // exactly the unpruned one.
        let reach2 = (radius / self.cell).powi(2) * (1.0 + 1e-9);
        let mut cell = |o: [i64; 3]| -> bool {
            let g2 = slab_gap2(&s, &c, 0, o[0]) + slab_gap2(&s, &c, 1, o[1]);
            if g2 > reach2 || g2 + slab_gap2(&s, &c, 2, o[2]) > reach2 {
                return false;
            }
            let Some(&(b, e)) = self.cells.get(&[c[0] + o[0], c[1] + o[1], c[2] + o[2]]) else {
                return false;
            };
            self.sorted[b..e]
                .iter()
                .zip(&self.order[b..e])
                .any(|(x, &q)| (x - center).norm_squared() < r2 && visit(q, x))
        };
        if nearest_first && k <= 1 {
            return BY_RING.iter().any(|&o| cell(o));
        }
        for i in -k..=k {
            if slab_gap2(&s, &c, 0, i) > reach2 {
                continue;
            }
            for j in -k..=k {
                for l in -k..=k {
                    if cell([i, j, l]) {
                        return true;
                    }
                }
            }
        }
        false
    }
}

/// Squared gap (cell units²) from the centre `s` (cell units, in cell `c`) to the slab of
/// cells `c_a + o` along axis `a`: 0 in its own slab.
fn slab_gap2(s: &Vector3<f64>, c: &[i64; 3], a: usize, o: i64) -> f64 {
    let g = match o.cmp(&0) {
        std::cmp::Ordering::Equal => 0.0,
        std::cmp::Ordering::Greater => (c[a] + o) as f64 - s[a],
        std::cmp::Ordering::Less => s[a] - (c[a] + o + 1) as f64,
    };
    g * g
}

/// The 27 cell offsets of a query of one cell's reach, nearest first: the centre, its 6
/// faces, 12 edges and 8 corners.
const BY_RING: [[i64; 3]; 27] = {
    let mut out = [[0i64; 3]; 27];
    let mut n = 0;
    let mut ring = 0;
    while ring <= 3 {
        let mut a = 0;
        while a < 27 {
            let o = [a as i64 / 9 - 1, (a as i64 / 3) % 3 - 1, a as i64 % 3 - 1];
            if o[0].abs() + o[1].abs() + o[2].abs() == ring {
                out[n] = o;
                n += 1;
            }
            a += 1;
        }
        ring += 1;
    }
    out
};

impl NeighborSearch for CellGrid {
    fn within(&self, center: &Vector3<f64>, radius: f64, out: &mut Vec<usize>) {
        self.within_any_order(center, radius, out);
        out.sort_unstable();
    }

    fn len(&self) -> usize {
        self.len
    }
}
