//! Uniform cell grid: points are bucketed into cubic cells of edge `cell`, sorted by cell key;
//! a query visits the `(2k+1)³` cells around the centre with `k = ⌈radius/cell⌉`.
//!
//! A query reads each row of cells along the third axis as one contiguous run of points (the
//! sorted order keeps a row's cells adjacent). Where the points' bounding box spans few cells
//! (at most [`DENSE_CELLS_PER_POINT`] per point: a simulation's liquid) a row's run is found in
//! a dense array of offsets; elsewhere (a few droplets far apart) through a hash map of the
//! occupied cells. Both give the same points in the same order.

use super::NeighborSearch;
use nalgebra::Vector3;
use rayon::prelude::*;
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
    cells: CellIndex,
    len: usize,
}

/// A dense index may hold up to this many cells per point (and at least [`DENSE_MIN_CELLS`]).
const DENSE_CELLS_PER_POINT: usize = 8;
/// The dense index's allowance for small clouds (cells).
const DENSE_MIN_CELLS: usize = 1 << 12;

/// Where a cell's points lie in `order`.
enum CellIndex {
    /// Cells of the box `lo .. lo + dims` (cell coordinates), numbered with the third axis
    /// fastest (the order of the sorted keys): cell `c` holds `start[c] .. start[c + 1]`.
    Dense {
        lo: [i64; 3],
        dims: [i64; 3],
        start: Vec<u32>,
    },
    /// Occupied cell → range.
    Hashed(HashMap<[i64; 3], (usize, usize), BuildHasherDefault<CellHasher>>),
}

impl CellIndex {
    /// The dense index of the sorted `keyed` points, when their box is small enough.
    fn dense(keyed: &[([i64; 3], usize)]) -> Option<Self> {
        if keyed.len() >= u32::MAX as usize {
            return None;
        }
        let mut lo = [i64::MAX; 3];
        let mut hi = [i64::MIN; 3];
        for (k, _) in keyed {
            for a in 0..3 {
                lo[a] = lo[a].min(k[a]);
                hi[a] = hi[a].max(k[a]);
            }
        }
        let limit = (DENSE_CELLS_PER_POINT * keyed.len()).max(DENSE_MIN_CELLS) as i64;
        let mut dims = [0i64; 3];
        let mut total = 1i64;
        for a in 0..3 {
            dims[a] = hi[a].checked_sub(lo[a])?.checked_add(1)?;
            total = total.checked_mul(dims[a])?;
            if total > limit {
                return None;
            }
        }
        let mut start = vec![0u32; total as usize + 1];
        for (k, _) in keyed {
            let c = ((k[0] - lo[0]) * dims[1] + (k[1] - lo[1])) * dims[2] + (k[2] - lo[2]);
            start[c as usize + 1] += 1;
        }
        for c in 0..total as usize {
            start[c + 1] += start[c];
        }
        Some(Self::Dense { lo, dims, start })
    }

    /// The hashed index of the sorted `keyed` points.
    fn hashed(keyed: &[([i64; 3], usize)]) -> Self {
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
        Self::Hashed(cells)
    }

    /// The points of cell `k`.
    #[inline]
    fn cell(&self, k: [i64; 3]) -> Option<(usize, usize)> {
        self.run(k, k[2], k[2])
    }

    /// The points of the cells `(k0, k1, l)` for `l` in `l0 ..= l1` (`k[2]` is ignored), one
    /// contiguous run in the sorted order; `None` when they hold none.
    #[inline]
    fn run(&self, k: [i64; 3], l0: i64, l1: i64) -> Option<(usize, usize)> {
        match self {
            Self::Dense { lo, dims, start } => {
                let (i, j) = (k[0] - lo[0], k[1] - lo[1]);
                if i < 0 || i >= dims[0] || j < 0 || j >= dims[1] {
                    return None;
                }
                let (a, b) = ((l0 - lo[2]).max(0), (l1 - lo[2]).min(dims[2] - 1));
                if a > b {
                    return None;
                }
                let row = (i * dims[1] + j) * dims[2];
                let (s, e) = (start[(row + a) as usize], start[(row + b + 1) as usize]);
                (s < e).then_some((s as usize, e as usize))
            }
            Self::Hashed(cells) => {
                // The occupied cells of the row are adjacent in the sorted order too: from
                // the first one's start to the last one's end.
                let first = (l0..=l1).find_map(|l| cells.get(&[k[0], k[1], l]))?;
                let last = (l0..=l1).rev().find_map(|l| cells.get(&[k[0], k[1], l]))?;
                Some((first.0, last.1))
            }
        }
    }

    #[cfg(test)]
    fn is_dense(&self) -> bool {
        matches!(self, Self::Dense { .. })
    }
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
        Self::build(points, cell, true)
    }

    /// [`CellGrid::new`], with the dense index only where `dense` allows it.
    fn build(points: &[Vector3<f64>], cell: f64, dense: bool) -> Self {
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
        // The pairs are distinct (their indices are), so the parallel sort's order is the
        // serial one's.
        let mut keyed: Vec<([i64; 3], usize)> = points
            .par_iter()
            .enumerate()
            .map(|(i, x)| (key(x), i))
            .collect();
        keyed.par_sort_unstable();
        let cells = dense
            .then(|| CellIndex::dense(&keyed))
            .flatten()
            .unwrap_or_else(|| CellIndex::hashed(&keyed));
        Self {
            cell,
            sorted: keyed.par_iter().map(|&(_, i)| points[i]).collect(),
            order: keyed.par_iter().map(|&(_, i)| i).collect(),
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
        let mut points = |r: (usize, usize)| self.visit_run(r, center, r2, &mut visit);
        if nearest_first && k <= 1 {
            return BY_RING.iter().any(|&o| {
                let g2 = slab_gap2(&s, &c, 0, o[0]) + slab_gap2(&s, &c, 1, o[1]);
                if g2 > reach2 || g2 + slab_gap2(&s, &c, 2, o[2]) > reach2 {
                    return false;
                }
                self.cells
                    .cell([c[0] + o[0], c[1] + o[1], c[2] + o[2]])
                    .is_some_and(&mut points)
            });
        }
        for i in -k..=k {
            let gi = slab_gap2(&s, &c, 0, i);
            if gi > reach2 {
                continue;
            }
            for j in -k..=k {
                let g2 = gi + slab_gap2(&s, &c, 1, j);
                if g2 > reach2 {
                    continue;
                }
                // The cells of this row within reach: an interval of offsets about 0.
                let Some(l0) = (-k..=k).find(|&l| g2 + slab_gap2(&s, &c, 2, l) <= reach2) else {
                    continue;
                };
                let l1 = (-k..=k)
                    .rev()
                    .find(|&l| g2 + slab_gap2(&s, &c, 2, l) <= reach2)
                    .unwrap_or(l0);
                let key = [c[0] + i, c[1] + j, 0];
                if let Some(r) = self.cells.run(key, c[2] + l0, c[2] + l1) {
                    if points(r) {
                        return true;
                    }
                }
            }
        }
        false
    }
}

impl CellGrid {
    /// Visit the points of the run `b .. e` of the sorted order within `√r2` of `center`.
    #[inline]
    fn visit_run(
        &self,
        (b, e): (usize, usize),
        center: &Vector3<f64>,
        r2: f64,
        visit: &mut impl FnMut(usize, &Vector3<f64>) -> bool,
    ) -> bool {
        // The distance tests first, without a branch, a bit per point (about half the
        // points of a run are within reach, so a branch on each is a coin toss the
        // predictor loses); then the visits in the same order as one pass would make them.
        let (xs, qs) = (&self.sorted[b..e], &self.order[b..e]);
        for (cx, cq) in xs.chunks(64).zip(qs.chunks(64)) {
            let mut mask = 0u64;
            for (k, x) in cx.iter().enumerate() {
                let d = x - center;
                mask |= u64::from(d.norm_squared() < r2) << k;
            }
            while mask != 0 {
                let k = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                if visit(cq[k], &cx[k]) {
                    return true;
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The dense and the hashed index give the same neighbours in the same order, for
        /// every query radius against the cell and for the nearest-first visit, and both
        /// are the brute-force answer.
        #[test]
        fn the_dense_and_the_hashed_index_agree_point_for_point(
            pts in prop::collection::vec((0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0), 1..300),
            queries in prop::collection::vec((-0.1f64..1.1, -0.1f64..1.1, -0.1f64..1.1), 1..20),
            cell in 0.1f64..0.4,
            reach in 0.3f64..2.5,
        ) {
            let x: Vec<Vector3<f64>> = pts.iter().map(|&(a, b, c)| Vector3::new(a, b, c)).collect();
            let dense = CellGrid::build(&x, cell, true);
            let hashed = CellGrid::build(&x, cell, false);
            prop_assert!(dense.cells.is_dense());
            prop_assert!(!hashed.cells.is_dense());
            let radius = reach * cell;
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for &(qa, qb, qc) in &queries {
                let q = Vector3::new(qa, qb, qc);
                dense.within_any_order(&q, radius, &mut a);
                hashed.within_any_order(&q, radius, &mut b);
                prop_assert_eq!(&a, &b);
                let mut truth: Vec<usize> =
                    (0..x.len()).filter(|&i| (x[i] - q).norm() < radius).collect();
                a.sort_unstable();
                truth.sort_unstable();
                prop_assert_eq!(&a, &truth);
                let (mut va, mut vb) = (Vec::new(), Vec::new());
                dense.any_within(&q, radius, |i, _| { va.push(i); false });
                hashed.any_within(&q, radius, |i, _| { vb.push(i); false });
                prop_assert_eq!(va, vb);
            }
        }
    }

    /// A cloud with a NaN and two infinite points (a blown-up particle) still indexes and
    /// answers: its finite points are found, a non-finite query finds nothing, and the
    /// box they would give the dense index overflows into the hashed one; coincident points
    /// (one cell) are all found.
    #[test]
    fn non_finite_and_coincident_points_do_not_break_the_index() {
        let mut x = vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(0.001, 0.0, 0.0),
            Vector3::new(f64::NAN, 0.0, 0.0),
            Vector3::new(f64::INFINITY, 0.0, 0.0),
            Vector3::new(0.0, f64::NEG_INFINITY, 0.0),
        ];
        let g = CellGrid::new(&x, 0.01);
        assert!(!g.cells.is_dense());
        let mut out = Vec::new();
        g.within(&x[0], 0.01, &mut out);
        assert_eq!(out, vec![0, 1]);
        g.within(&x[2], 0.01, &mut out);
        assert!(out.is_empty());
        x = vec![Vector3::new(0.3, 0.2, 0.1); 40];
        let g = CellGrid::new(&x, 0.01);
        assert!(g.cells.is_dense());
        g.within(&x[0], 0.01, &mut out);
        assert_eq!(out, (0..40).collect::<Vec<_>>());
    }

    /// Points far apart (two droplets a kilometre from each other) take the hashed index,
    /// and still find their neighbours.
    #[test]
    fn a_sparse_cloud_takes_the_hashed_index() {
        let x = vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(0.001, 0.0, 0.0),
            Vector3::new(1000.0, 0.0, 0.0),
        ];
        let g = CellGrid::new(&x, 0.01);
        assert!(!g.cells.is_dense());
        let mut out = Vec::new();
        g.within(&x[0], 0.01, &mut out);
        assert_eq!(out, vec![0, 1]);
    }
}
