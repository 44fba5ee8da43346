//! A staggered (MAC) grid: `n = [nx, ny, nz]` cells of edge `dx` (m) from `origin`; velocity
//! component `a` lives on the faces normal to axis `a`, an `(n + e_a)`-sized array, at
//! `origin + dx (i, j + ½, k + ½)` for `a = x` (and likewise for y, z).

use nalgebra::Vector3;

/// The cells of a grid without its fields: `n` cells of edge `dx` (m) from `origin`. What a
/// particle-side stage needs to bin particles (the transitions' surface band, volume
/// estimates) whatever the volume backend.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lattice {
    /// Cells per axis.
    pub n: [usize; 3],
    /// Cell edge (m).
    pub dx: f64,
    /// Position of the lower corner (m).
    pub origin: Vector3<f64>,
}

impl Lattice {
    /// Flat index of cell `(i, j, k)`, `i + nx (j + ny k)`.
    pub fn cell_index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.n[0] * (j + self.n[1] * k)
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }

    /// The cell holding `x`, `None` outside the grid (or for a non-finite `x`).
    pub fn cell_of(&self, x: &Vector3<f64>) -> Option<[usize; 3]> {
        let s = (x - self.origin) / self.dx;
        let mut c = [0usize; 3];
        for a in 0..3 {
            if !(s[a] >= 0.0) || s[a] as usize >= self.n[a] {
                return None;
            }
            c[a] = s[a] as usize;
        }
        Some(c)
    }

    /// The upper corner (m).
    pub fn upper(&self) -> Vector3<f64> {
        self.origin + Vector3::new(self.n[0] as f64, self.n[1] as f64, self.n[2] as f64) * self.dx
    }

    /// Signed distance (m, > 0 inside the box) from `x` to the nearest of the box's closed
    /// faces, `closed[axis][upper]`; `+∞` when every face is open. The grid's walls are solid
    /// where they are closed, so this is the domain's part of the solid distance `φ`.
    pub fn wall_distance(&self, closed: &[[bool; 2]; 3], x: &Vector3<f64>) -> f64 {
        let hi = self.upper();
        let mut d = f64::INFINITY;
        for a in 0..3 {
            if closed[a][0] {
                d = d.min(x[a] - self.origin[a]);
            }
            if closed[a][1] {
                d = d.min(hi[a] - x[a]);
            }
        }
        d
    }
}

/// Face velocities and the masses transferred to them.
#[derive(Debug, Clone)]
pub struct MacGrid {
    /// Cells per axis.
    pub n: [usize; 3],
    /// Cell edge (m).
    pub dx: f64,
    /// Position of the grid's lower corner (m).
    pub origin: Vector3<f64>,
    /// Face velocity per component (m/s).
    pub u: [Vec<f64>; 3],
    /// Face mass per component from the last particle→grid transfer (kg).
    pub mass: [Vec<f64>; 3],
    /// Face velocity right after the last particle→grid transfer (for FLIP).
    pub u_saved: [Vec<f64>; 3],
}

/// The 8 faces of one component around a point, and their trilinear weights and weight
/// gradients (1/m).
#[derive(Debug, Clone, Copy)]
pub struct Stencil8 {
    /// Flat face indices.
    pub idx: [usize; 8],
    /// Weights `w_f` (sum 1).
    pub w: [f64; 8],
    /// Gradients `∇w_f`.
    pub grad: [Vector3<f64>; 8],
    /// Offsets `x_f − x` (m).
    pub d: [Vector3<f64>; 8],
}

/// The faces and weights of a trilinear stencil ([`MacGrid::weights`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights8 {
    /// Flat face indices.
    pub idx: [usize; 8],
    /// Weights `w_f` (sum 1).
    pub w: [f64; 8],
}

impl MacGrid {
    /// A grid of `n` cells of edge `dx` at `origin`, all velocities zero.
    ///
    /// # Panics
    /// If a dimension is zero or `dx` is not positive (a contract violation: scene validation
    /// rejects such input first).
    pub fn new(n: [usize; 3], dx: f64, origin: Vector3<f64>) -> Self {
        assert!(
            n.iter().all(|&v| v > 0) && dx > 0.0,
            "MacGrid needs cells and dx > 0"
        );
        let sizes: Vec<usize> = (0..3)
            .map(|a| Self::face_dims_of(n, a).iter().product())
            .collect();
        let z = |a: usize| vec![0.0; sizes[a]];
        Self {
            n,
            dx,
            origin,
            u: [z(0), z(1), z(2)],
            mass: [z(0), z(1), z(2)],
            u_saved: [z(0), z(1), z(2)],
        }
    }

    fn face_dims_of(n: [usize; 3], a: usize) -> [usize; 3] {
        let mut d = n;
        d[a] += 1;
        d
    }

    /// Face-array dimensions of component `a`.
    pub fn face_dims(&self, a: usize) -> [usize; 3] {
        Self::face_dims_of(self.n, a)
    }

    /// Every face of component `a` as `([i, j, k], flat index)`, in storage order (`i` fastest).
    pub fn faces(&self, a: usize) -> impl Iterator<Item = ([usize; 3], usize)> {
        let d = self.face_dims(a);
        (0..d[0] * d[1] * d[2]).map(move |f| ([f % d[0], (f / d[0]) % d[1], f / (d[0] * d[1])], f))
    }

    /// `(i, j, k)` of flat face `f` of component `a`.
    pub fn face_ijk(&self, a: usize, f: usize) -> [usize; 3] {
        let d = self.face_dims(a);
        [f % d[0], (f / d[0]) % d[1], f / (d[0] * d[1])]
    }

    /// Flat index of face `(i, j, k)` of component `a`.
    pub fn face_index(&self, a: usize, i: usize, j: usize, k: usize) -> usize {
        let d = self.face_dims(a);
        i + d[0] * (j + d[1] * k)
    }

    /// Flat index of cell `(i, j, k)`.
    pub fn cell_index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.n[0] * (j + self.n[1] * k)
    }

    /// `(i, j, k)` of flat cell index `c` (the inverse of [`MacGrid::cell_index`]).
    pub fn cell_ijk(&self, c: usize) -> [usize; 3] {
        let n = self.n;
        [c % n[0], (c / n[0]) % n[1], c / (n[0] * n[1])]
    }

    /// The centre (m) of flat cell `c`.
    pub fn cell_centre(&self, c: usize) -> Vector3<f64> {
        let [i, j, k] = self.cell_ijk(c);
        self.origin + Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * self.dx
    }

    /// The cells without the fields.
    pub fn lattice(&self) -> Lattice {
        Lattice {
            n: self.n,
            dx: self.dx,
            origin: self.origin,
        }
    }

    /// The cells on the low and the high side of face `idx` of component `a` (`None` beyond
    /// the grid).
    pub fn face_cells(&self, a: usize, idx: [usize; 3]) -> (Option<usize>, Option<usize>) {
        let hi = (idx[a] < self.n[a]).then(|| self.cell_index(idx[0], idx[1], idx[2]));
        let lo = (idx[a] > 0).then(|| {
            let mut q = idx;
            q[a] -= 1;
            self.cell_index(q[0], q[1], q[2])
        });
        (lo, hi)
    }

    /// World position of face `(i, j, k)` of component `a`.
    pub fn face_position(&self, a: usize, i: usize, j: usize, k: usize) -> Vector3<f64> {
        let mut c = Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5);
        c[a] -= 0.5;
        self.origin + c * self.dx
    }

    /// Trilinear stencil of component `a` at `x`; `None` if `x` is outside the grid's box (or
    /// the grid is one cell thin across a direction).
    ///
    /// Inside the box, between a wall and the first face samples of a direction where the
    /// component lives at cell centres (the half cell at the wall), the stencil takes the
    /// outermost samples' value: constant extension, as every sample at the wall itself lies
    /// on that plane. (It returned `None` there, so a particle in that half cell was left out
    /// of the particle → grid transfer, got no grid velocity back, and — held there by the
    /// advection's clamp half a cell inside the walls — stopped moving along the wall.)
    pub fn stencil(&self, a: usize, x: &Vector3<f64>) -> Option<Stencil8> {
        let (base, f) = self.locate(a, x)?;
        let mut st = Stencil8 {
            idx: [0; 8],
            w: [0.0; 8],
            grad: [Vector3::zeros(); 8],
            d: [Vector3::zeros(); 8],
        };
        for c in 0..8 {
            let o = [c & 1, (c >> 1) & 1, (c >> 2) & 1];
            let mut w1 = [0.0; 3];
            let mut dw = [0.0; 3];
            for b in 0..3 {
                w1[b] = if o[b] == 1 { f[b] } else { 1.0 - f[b] };
                dw[b] = if o[b] == 1 { 1.0 } else { -1.0 } / self.dx;
            }
            let (i, j, k) = (base[0] + o[0], base[1] + o[1], base[2] + o[2]);
            st.idx[c] = self.face_index(a, i, j, k);
            st.w[c] = w1[0] * w1[1] * w1[2];
            st.grad[c] = Vector3::new(
                dw[0] * w1[1] * w1[2],
                w1[0] * dw[1] * w1[2],
                w1[0] * w1[1] * dw[2],
            );
            st.d[c] = self.face_position(a, i, j, k) - x;
        }
        Some(st)
    }

    /// The faces and weights of [`MacGrid::stencil`] without its gradients and offsets, for
    /// the callers that only interpolate or spread (PIC/FLIP transfers, advection, the coupled
    /// system's rows): the same numbers, a quarter of the work.
    pub fn weights(&self, a: usize, x: &Vector3<f64>) -> Option<Weights8> {
        let (base, f) = self.locate(a, x)?;
        let mut st = Weights8 {
            idx: [0; 8],
            w: [0.0; 8],
        };
        for c in 0..8 {
            let o = [c & 1, (c >> 1) & 1, (c >> 2) & 1];
            let mut w1 = [0.0; 3];
            for b in 0..3 {
                w1[b] = if o[b] == 1 { f[b] } else { 1.0 - f[b] };
            }
            st.idx[c] = self.face_index(a, base[0] + o[0], base[1] + o[1], base[2] + o[2]);
            st.w[c] = w1[0] * w1[1] * w1[2];
        }
        Some(st)
    }

    /// The lower corner of `x`'s stencil among component `a`'s faces and the fractions
    /// across it (see [`MacGrid::stencil`] for the half cell at a wall).
    #[inline]
    fn locate(&self, a: usize, x: &Vector3<f64>) -> Option<([usize; 3], [f64; 3])> {
        let d = self.face_dims(a);
        let mut base = [0usize; 3];
        let mut f = [0.0; 3];
        for b in 0..3 {
            if d[b] < 2 {
                return None;
            }
            let top = (d[b] - 1) as f64;
            let off = if b == a { 0.0 } else { 0.5 };
            let mut s = (x[b] - self.origin[b]) / self.dx - off;
            if off > 0.0 && s >= -off && s <= top + off {
                s = s.clamp(0.0, top);
            }
            if !(s >= 0.0 && s <= top) {
                return None;
            }
            let fl = s.floor().min(top - 1.0);
            base[b] = fl as usize;
            f[b] = s - fl;
        }
        Some((base, f))
    }

    /// Total linear momentum on the faces, `Σ_a Σ_f m_f u_f e_a` (kg·m/s).
    pub fn momentum(&self) -> Vector3<f64> {
        Vector3::from_fn(|a, _| {
            self.u[a]
                .iter()
                .zip(&self.mass[a])
                .map(|(u, m)| u * m)
                .sum()
        })
    }

    /// Kinetic energy on the faces, `Σ_a Σ_f ½ m_f u_f²` (J).
    pub fn kinetic_energy(&self) -> f64 {
        (0..3)
            .map(|a| {
                self.u[a]
                    .iter()
                    .zip(&self.mass[a])
                    .map(|(u, m)| 0.5 * m * u * u)
                    .sum::<f64>()
            })
            .sum()
    }

    /// Total angular momentum about the origin of the world, `Σ_a Σ_f m_f u_f (x_f × e_a)`.
    pub fn angular_momentum(&self) -> Vector3<f64> {
        let mut l = Vector3::zeros();
        for a in 0..3 {
            let d = self.face_dims(a);
            let mut e = Vector3::zeros();
            e[a] = 1.0;
            for k in 0..d[2] {
                for j in 0..d[1] {
                    for i in 0..d[0] {
                        let f = self.face_index(a, i, j, k);
                        let mu = self.mass[a][f] * self.u[a][f];
                        if mu != 0.0 {
                            l += self.face_position(a, i, j, k).cross(&e) * mu;
                        }
                    }
                }
            }
        }
        l
    }
}
