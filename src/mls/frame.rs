//! Local frames by weighted PCA (paper App. A) and the rule that orients them.
//!
//! For particle `p` with neighbours `N_p`: `Φ_pq = 1 − (|x_p − x_q|/h)³`,
//! `x̄ = Σ Φ x_q / Σ Φ`, `C_p = Σ Φ (x_q − x̄)(x_q − x̄)ᵀ / Σ Φ = R Σ Rᵀ`, axes `b1, b2, b3`
//! by descending eigenvalue. Codim 1: `b1, b2` tangent, `b3` normal. Codim 2: `b1` tangent,
//! `b2` normal, `b3` binormal. Frames are right-handed (`b3 = b1 × b2`).
//!
//! # Orientation rule (the paper is silent; this is ours)
//! PCA fixes each axis only up to sign. [`orient_frames`] makes the signs consistent:
//! 1. **Skins** (codim-1 particles with codim-0 neighbours): `b3` points away from the
//!    `Φ`-weighted centroid of the codim-0 neighbours, i.e. out of the volume.
//! 2. **Films** (no volume nearby): orientation is propagated over the neighbour graph
//!    (Hoppe et al. 1992): a maximum-spanning-tree walk in order of `|b3_p · b3_q|`, flipping
//!    `q` so that `b3_p · b3_q > 0`. Each connected component is seeded at its particle
//!    farthest from the component's centroid, whose normal is set to point away from that
//!    centroid, so a closed film (a bubble) gets outward normals.
//!    Skin particles are seeds too, so orientation flows from the volume into attached films.
//! 3. **Filaments**: the tangent `b1` is propagated the same way; `b2`, `b3` follow to keep
//!    the frame right-handed.

use super::weight::pca_weight;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// An orthonormal local frame at a particle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Columns `b1, b2, b3` (world coordinates).
    pub axes: Matrix3<f64>,
    /// PCA eigenvalues, descending (m²).
    pub eigenvalues: Vector3<f64>,
}

impl Default for Frame {
    fn default() -> Self {
        Self::identity()
    }
}

impl Frame {
    /// The identity frame (used where PCA has nothing to work with).
    pub fn identity() -> Self {
        Self {
            axes: Matrix3::identity(),
            eigenvalues: Vector3::zeros(),
        }
    }

    /// Axis `b_{i+1}` (0-based `i`).
    pub fn axis(&self, i: usize) -> Vector3<f64> {
        self.axes.column(i).into_owned()
    }

    /// The axes `[b1, b2, b3]`.
    pub fn basis(&self) -> [Vector3<f64>; 3] {
        [self.axis(0), self.axis(1), self.axis(2)]
    }

    /// Local coordinates `ξ = Rᵀ (x − origin)`.
    pub fn to_local(&self, x: &Vector3<f64>, origin: &Vector3<f64>) -> Vector3<f64> {
        self.axes.tr_mul(&(x - origin))
    }

    /// Flip axis `i` together with one other axis (`b2` for `b3`, else `b3`) so the frame
    /// stays right-handed.
    pub fn flip(&mut self, i: usize) {
        let j = if i == 2 { 1 } else { 2 };
        for k in [i, j] {
            let c = -self.axes.column(k);
            self.axes.set_column(k, &c);
        }
    }

    /// Build a frame whose axis `b3` is `n` (unit), completing it right-handedly around
    /// the current `b1` where possible.
    pub fn with_normal(&self, n: &Vector3<f64>) -> Self {
        let b1 = self.axis(0);
        let mut t1 = b1 - n * n.dot(&b1);
        if t1.norm() < 1e-12 {
            t1 = self.axis(1) - n * n.dot(&self.axis(1));
        }
        let t1 = t1.normalize();
        let t2 = n.cross(&t1);
        Self {
            axes: Matrix3::from_columns(&[t1, t2, *n]),
            eigenvalues: self.eigenvalues,
        }
    }

    /// Build a frame whose axis `b1` is `t` (unit), completing it right-handedly around the
    /// current `b2` where possible.
    pub fn with_tangent(&self, t: &Vector3<f64>) -> Self {
        let b2 = self.axis(1);
        let mut n = b2 - t * t.dot(&b2);
        if n.norm() < 1e-12 {
            n = self.axis(2) - t * t.dot(&self.axis(2));
        }
        let n = n.normalize();
        let b = t.cross(&n);
        Self {
            axes: Matrix3::from_columns(&[*t, n, b]),
            eigenvalues: self.eigenvalues,
        }
    }
}

/// Weighted-PCA frame of the neighbourhood `neighbors` (indices into `x`) of support `h`
/// centred at `center`. Coincident or isolated neighbourhoods give a degenerate covariance;
/// the frame is then whatever the eigen-solver returns (always orthonormal and finite), and
/// the caller can tell from [`Frame::eigenvalues`].
pub fn pca_frame(center: &Vector3<f64>, x: &[Vector3<f64>], neighbors: &[usize], h: f64) -> Frame {
    // One pass about `center` (offsets of order h, so the moments lose at most a few bits to
    // the subtraction): `C = Σ w d dᵀ / Σ w − m mᵀ`, `m = Σ w d / Σ w`, `d = x_q − center`.
    // The second moment's lower triangle only (`s[r][c] += (w d_r) d_c`, `r ≥ c`), mirrored
    // after the sum: the eigen-solver reads the lower triangle.
    let mut wsum = 0.0;
    let mut first = Vector3::<f64>::zeros();
    let mut s = [0.0f64; 6];
    for &q in neighbors {
        let d = x[q] - center;
        let w = pca_weight(d.norm(), h);
        wsum += w;
        let wd = w * d;
        first += wd;
        s[0] += wd.x * d.x;
        s[1] += wd.y * d.x;
        s[2] += wd.y * d.y;
        s[3] += wd.z * d.x;
        s[4] += wd.z * d.y;
        s[5] += wd.z * d.z;
    }
    if !(wsum > 0.0) {
        return Frame::identity();
    }
    #[rustfmt::skip]
    let second = Matrix3::new(
        s[0], s[1], s[3],
        s[1], s[2], s[4],
        s[3], s[4], s[5],
    );
    let m = first / wsum;
    let cov = second / wsum - m * m.transpose();
    frame_from_covariance(&cov)
}

/// Eigen-decomposition of a symmetric covariance into a right-handed frame, axes sorted by
/// descending eigenvalue.
pub fn frame_from_covariance(cov: &Matrix3<f64>) -> Frame {
    if !cov.iter().all(|v| v.is_finite()) {
        return Frame::identity();
    }
    let eig = SymmetricEigen::new(*cov);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| {
        eig.eigenvalues[b]
            .partial_cmp(&eig.eigenvalues[a])
            .unwrap_or(Ordering::Equal)
    });
    let b1 = eig.eigenvectors.column(idx[0]).normalize();
    let mut b2 = eig.eigenvectors.column(idx[1]).into_owned();
    b2 = (b2 - b1 * b1.dot(&b2)).normalize();
    let b3 = b1.cross(&b2);
    if !(b1
        .iter()
        .chain(b2.iter())
        .chain(b3.iter())
        .all(|v| v.is_finite()))
    {
        return Frame::identity();
    }
    Frame {
        axes: Matrix3::from_columns(&[b1, b2, b3]),
        eigenvalues: Vector3::new(
            eig.eigenvalues[idx[0]],
            eig.eigenvalues[idx[1]],
            eig.eigenvalues[idx[2]],
        ),
    }
}

/// Which axis carries the orientation: `b3` (normal) for codim 1, `b1` (tangent) for codim 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OrientAxis {
    /// Orient `b3` (sheets).
    Normal,
    /// Orient `b1` (filaments).
    Tangent,
}

impl OrientAxis {
    pub(crate) fn index(self) -> usize {
        match self {
            OrientAxis::Normal => 2,
            OrientAxis::Tangent => 0,
        }
    }
}

#[derive(PartialEq)]
struct Edge {
    score: f64,
    from: usize,
    to: usize,
}
impl Eq for Edge {}
impl PartialOrd for Edge {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Edge {
    fn cmp(&self, o: &Self) -> Ordering {
        self.score
            .partial_cmp(&o.score)
            .unwrap_or(Ordering::Equal)
            .then_with(|| o.to.cmp(&self.to))
            .then_with(|| o.from.cmp(&self.from))
    }
}

/// Orient the frames of a set of particles consistently (rule in the module docs).
///
/// `frames[i]` belongs to particle `members[i]` at `x[members[i]]`; `neighbors(i)` gives the
/// member-local indices of `i`'s neighbours. `outward_hint[i]`, where `Some(d)`, is a
/// direction the axis must agree with (e.g. away from the volume for skins); such members are
/// fixed first and seed the propagation.
pub fn orient_frames(
    frames: &mut [Frame],
    positions: &[Vector3<f64>],
    neighbors: &dyn Fn(usize) -> Vec<usize>,
    outward_hint: &[Option<Vector3<f64>>],
    axis: OrientAxis,
) {
    let n = frames.len();
    let a = axis.index();
    let mut done = vec![false; n];
    let mut heap = BinaryHeap::new();
    let push_edges = |i: usize, heap: &mut BinaryHeap<Edge>, frames: &[Frame], done: &[bool]| {
        for j in neighbors(i) {
            if j != i && !done[j] {
                let score = frames[i].axis(a).dot(&frames[j].axis(a)).abs();
                heap.push(Edge {
                    score,
                    from: i,
                    to: j,
                });
            }
        }
    };
    let walk = |heap: &mut BinaryHeap<Edge>, frames: &mut [Frame], done: &mut [bool]| {
        while let Some(e) = heap.pop() {
            if done[e.to] {
                continue;
            }
            if frames[e.from].axis(a).dot(&frames[e.to].axis(a)) < 0.0 {
                frames[e.to].flip(a);
            }
            done[e.to] = true;
            push_edges(e.to, heap, frames, done);
        }
    };
    // 1. Hinted members (skins) are fixed and seed the walk.
    for i in 0..n {
        if let Some(d) = outward_hint.get(i).copied().flatten() {
            if frames[i].axis(a).dot(&d) < 0.0 {
                frames[i].flip(a);
            }
            done[i] = true;
        }
    }
    if done.iter().all(|&d| d) {
        // Every member hinted (a volume's skin): nothing is left to propagate to.
        return;
    }
    for i in 0..n {
        if done[i] {
            push_edges(i, &mut heap, frames, &done);
        }
    }
    walk(&mut heap, frames, &mut done);
    // 2. Remaining components: seed at the member farthest from the component centroid.
    for start in 0..n {
        if done[start] {
            continue;
        }
        // Collect the component by BFS over the neighbour graph.
        let mut comp = vec![start];
        let mut seen = vec![start];
        let mut in_comp = std::collections::HashSet::from([start]);
        while let Some(i) = seen.pop() {
            for j in neighbors(i) {
                if !done[j] && in_comp.insert(j) {
                    comp.push(j);
                    seen.push(j);
                }
            }
        }
        let centroid = comp.iter().map(|&i| positions[i]).sum::<Vector3<f64>>() / comp.len() as f64;
        let seed = comp
            .iter()
            .copied()
            .max_by(|&p, &q| {
                (positions[p] - centroid)
                    .norm_squared()
                    .partial_cmp(&(positions[q] - centroid).norm_squared())
                    .unwrap_or(Ordering::Equal)
                    .then(q.cmp(&p))
            })
            .unwrap_or(start);
        let out = positions[seed] - centroid;
        if axis == OrientAxis::Normal && frames[seed].axis(a).dot(&out) < 0.0 {
            frames[seed].flip(a);
        }
        done[seed] = true;
        push_edges(seed, &mut heap, frames, &done);
        walk(&mut heap, frames, &mut done);
    }
}
