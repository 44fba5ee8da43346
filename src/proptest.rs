//! Proptest strategies for the crate's parts, for property tests of one's own operators,
//! solvers, forces and couplings (behind the `proptest` feature, as nalgebra-sparse exports
//! its own).
//!
//! - [`sparse_system`]: a random sparse, well-posed linear system (non-symmetric and
//!   diagonally dominant, or symmetric positive definite);
//! - [`replicated_system`]: a random system `[I₃ ⊗ K, B; C, R]` as the coupled solve builds
//!   ([`crate::solver::ReplicatedSystem`]); [`replicated_system_of`] makes one of a given
//!   size from a seed;
//! - [`surface_cloud`]: a random codim-1 point cloud — a closed ellipsoid or an open wavy
//!   disc, optionally with a codim-2 rim — jittered, at a support radius `h`;
//! - [`droplet_state`]: a random small droplet (a volume with its skin, or the skin alone) on
//!   a MAC grid, with a smooth random velocity.

use crate::grid::MacGrid;
use crate::particles::{Codim, ParticleInit, Particles};
use crate::solver::{CsrMatrix, ReplicatedSystem};
use crate::validate::droplet::DropletParams;
use ::proptest::prelude::*;
use nalgebra::{Matrix3, Vector3};

/// A tiny deterministic generator (xorshift64) seeded by proptest, so a failing case shrinks
/// to a seed.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// Seeded (any seed; 0 is mapped to 1).
    pub fn new(seed: u64) -> Self {
        Self(seed | 1)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    /// A vector with components uniform in [−a, a).
    pub fn vector(&mut self, a: f64) -> Vector3<f64> {
        Vector3::new(self.range(-a, a), self.range(-a, a), self.range(-a, a))
    }
}

/// A random sparse diagonally dominant matrix with 5–150 rows and 1–5 off-diagonal entries
/// per row (non-symmetric, or symmetric positive definite when `spd`) and a right-hand side.
pub fn sparse_system(spd: bool) -> impl Strategy<Value = (CsrMatrix, Vec<f64>)> {
    (5usize..150, 1usize..6, any::<u64>()).prop_map(move |(n, per_row, seed)| {
        let mut rnd = Rng::new(seed);
        let mut t = Vec::new();
        let mut rowsum = vec![0.0; n];
        for i in 0..n {
            for _ in 0..per_row {
                let j = (rnd.unit() * n as f64) as usize % n;
                if j == i {
                    continue;
                }
                let v = rnd.range(-1.0, 1.0);
                t.push((i, j, v));
                rowsum[i] += v.abs();
                if spd {
                    t.push((j, i, v));
                    rowsum[j] += v.abs();
                }
            }
        }
        for (i, rs) in rowsum.iter().enumerate() {
            t.push((i, i, rs + 0.5 + rnd.unit()));
        }
        let a = CsrMatrix::from_triplets(n, n, &t).expect("valid triplets");
        let b = (0..n).map(|_| rnd.range(-1.0, 1.0)).collect();
        (a, b)
    })
}

/// A random [`ReplicatedSystem`] of 1–40 particles and 0–30 other unknowns, with a
/// right-hand side (see [`replicated_system_of`]).
pub fn replicated_system() -> impl Strategy<Value = (ReplicatedSystem, Vec<f64>)> {
    (1usize..40, 0usize..30, any::<bool>(), any::<u64>())
        .prop_map(|(ns, nr, sym, seed)| replicated_system_of(ns, nr, 4, sym, seed))
}

/// A diagonally dominant `[I₃ ⊗ K, B; C, R]` of `ns` particles and `nr` other unknowns:
/// `K` with about `per_row` off-diagonal entries a row anywhere (its pattern
/// structurally symmetric when `symmetric`), each particle row reaching 0–3 of the others in
/// `B`, each other row 0–4 particle rows of one component in `C` and 0–2 others in `R`; and a
/// right-hand side. Same seed, same system.
pub fn replicated_system_of(
    ns: usize,
    nr: usize,
    per_row: usize,
    symmetric: bool,
    seed: u64,
) -> (ReplicatedSystem, Vec<f64>) {
    let mut rnd = Rng::new(seed);
    let n3 = 3 * ns;
    let pick = |rnd: &mut Rng, n: usize| (rnd.unit() * n as f64) as usize % n.max(1);
    let mut kt = Vec::new();
    let mut ksum = vec![0.0; ns];
    for p in 0..ns {
        for _ in 0..per_row {
            let q = pick(&mut rnd, ns);
            if q == p {
                continue;
            }
            let v = rnd.range(-1.0, 1.0);
            kt.push((p, q, v));
            ksum[p] += v.abs();
            if symmetric {
                let v = rnd.range(-1.0, 1.0);
                kt.push((q, p, v));
                ksum[q] += v.abs();
            }
        }
    }
    let mut bt = Vec::new();
    let mut bsum = vec![0.0; n3];
    if nr > 0 {
        for (r, s) in bsum.iter_mut().enumerate() {
            for _ in 0..pick(&mut rnd, 4) {
                let v = rnd.range(-1.0, 1.0);
                bt.push((r, pick(&mut rnd, nr), v));
                *s += v.abs();
            }
        }
    }
    for p in 0..ns {
        let most = (0..3).map(|a| bsum[3 * p + a]).fold(0.0, f64::max);
        let d = ksum[p] + most + 0.5 + rnd.unit();
        kt.push((p, p, if rnd.unit() < 0.5 { d } else { -d }));
    }
    let mut rt = Vec::new();
    for i in 0..nr {
        let mut sum = 0.0;
        let a = pick(&mut rnd, 3);
        if ns > 0 {
            for _ in 0..pick(&mut rnd, 5) {
                let v = rnd.range(-1.0, 1.0);
                rt.push((i, 3 * pick(&mut rnd, ns) + a, v));
                sum += v.abs();
            }
        }
        for _ in 0..pick(&mut rnd, 3) {
            let j = pick(&mut rnd, nr);
            if j != i {
                let v = rnd.range(-1.0, 1.0);
                rt.push((i, n3 + j, v));
                sum += v.abs();
            }
        }
        rt.push((i, n3 + i, sum + 0.5 + rnd.unit()));
    }
    let sys = ReplicatedSystem::new(
        CsrMatrix::from_triplets(ns, ns, &kt).expect("valid K"),
        CsrMatrix::from_triplets(n3, nr, &bt).expect("valid B"),
        CsrMatrix::from_triplets(nr, n3 + nr, &rt).expect("valid rest"),
    )
    .expect("blocks that fit");
    let b = (0..n3 + nr).map(|_| rnd.range(-1.0, 1.0)).collect();
    (sys, b)
}

/// A random surface cloud: its particles and the MLS support radius `h` (m).
#[derive(Debug, Clone)]
pub struct SurfaceCloud {
    /// The particles (codim 1, and codim 2 on the rim when there is one), masses `ρ s² τ`.
    pub particles: Particles,
    /// Support radius `h` (m), about 3 spacings.
    pub h: f64,
    /// Is the sheet closed (an ellipsoid) rather than an open disc?
    pub closed: bool,
}

/// Sheet spacing (m) of [`surface_cloud`]'s samples.
pub const CLOUD_SPACING: f64 = 1e-3;

fn push_sheet(p: &mut Particles, x: Vector3<f64>, n: Vector3<f64>, s: f64, codim: Codim) {
    let i = p.push(ParticleInit {
        x,
        u: Vector3::zeros(),
        m: 1000.0 * s * s * 1e-4,
        r: 0.5 * s,
        codim,
    });
    p.normal[i] = n;
    p.thickness[i] = 1e-4;
    p.area[i] = s * s;
}

/// A random surface cloud (see [`SurfaceCloud`]): a closed ellipsoid of semi-axes 8–14
/// spacings, or an open disc of radius 10 spacings with a small wave and optionally a codim-2
/// rim one spacing outside it; every point jittered by up to 5% of the spacing.
pub fn surface_cloud() -> impl Strategy<Value = SurfaceCloud> {
    (any::<bool>(), any::<bool>(), any::<u64>()).prop_map(|(closed, rim, seed)| {
        let s = CLOUD_SPACING;
        let mut rnd = Rng::new(seed);
        let mut p = Particles::new();
        if closed {
            let radii = Vector3::new(
                rnd.range(8.0, 14.0) * s,
                rnd.range(8.0, 14.0) * s,
                rnd.range(8.0, 14.0) * s,
            );
            let area = 4.0 * std::f64::consts::PI * radii.x.max(radii.y).max(radii.z).powi(2);
            let n = (area / (s * s)) as usize;
            for k in 0..n {
                // Fibonacci sphere, stretched.
                let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
                let phi = k as f64 * std::f64::consts::PI * (3.0 - 5f64.sqrt());
                let r = (1.0 - z * z).sqrt();
                let unit = Vector3::new(r * phi.cos(), r * phi.sin(), z);
                let x = unit.component_mul(&radii) + rnd.vector(0.05 * s);
                let normal = unit.component_div(&radii).normalize();
                push_sheet(&mut p, x, normal, s, Codim::Sheet);
            }
        } else {
            let (a, k) = (rnd.range(0.0, 1.5) * s, rnd.range(0.1, 0.3) / s);
            let big = 10.0 * s;
            let m = (big / s) as i64;
            for j in -m..=m {
                for i in -m..=m {
                    let (x, y) = (i as f64 * s, j as f64 * s);
                    if x * x + y * y > big * big {
                        continue;
                    }
                    let z = a * (k * x).sin() * (k * y).cos();
                    let pos = Vector3::new(x, y, z) + rnd.vector(0.05 * s);
                    push_sheet(&mut p, pos, Vector3::z(), s, Codim::Sheet);
                }
            }
            if rim {
                let rr = big + s;
                let n = (std::f64::consts::TAU * rr / s) as usize;
                for q in 0..n {
                    let t = std::f64::consts::TAU * q as f64 / n as f64;
                    let x = Vector3::new(rr * t.cos(), rr * t.sin(), 0.0) + rnd.vector(0.05 * s);
                    push_sheet(
                        &mut p,
                        x,
                        Vector3::new(-t.sin(), t.cos(), 0.0),
                        s,
                        Codim::Filament,
                    );
                }
            }
        }
        SurfaceCloud {
            particles: p,
            h: 3.0 * s,
            closed,
        }
    })
}

/// A random small droplet: its particles on a MAC grid, at rest density 1000 kg/m³.
#[derive(Debug, Clone)]
pub struct DropletState {
    /// Volume particles and their skin (or the skin alone).
    pub particles: Particles,
    /// The grid (velocities hold the random field at the faces: `v**`).
    pub grid: MacGrid,
    /// Surface tension σ (N/m).
    pub sigma: f64,
    /// Does it have volume particles?
    pub with_volume: bool,
}

/// A random droplet (see [`droplet_with`]), with its volume or the skin alone.
pub fn droplet_state() -> impl Strategy<Value = DropletState> {
    any::<bool>().prop_flat_map(droplet_with)
}

/// A random droplet: radius 2.5–3.5 cells (4R across, 10–14 cells), σ in [0.01, 0.1], an
/// `l = 2` perturbation ε in [0, 0.1], and the smooth random velocity `a + B(x − c)` (|a|,
/// |B| up to 0.05 m/s and 2 /s) on the particles and the grid's faces; with the volume, or the
/// skin alone (a closed film).
pub fn droplet_with(with_volume: bool) -> impl Strategy<Value = DropletState> {
    (2.5f64..3.5, 0.01f64..0.1, 0.0f64..0.1, any::<u64>()).prop_map(
        move |(cells, sigma, epsilon, seed)| {
            let resolution = 10;
            let dx = 0.04 / resolution as f64;
            let radius = cells * dx;
            let params = DropletParams {
                radius,
                sigma,
                epsilon,
                resolution: (4.0 * radius / dx).round() as usize,
                sampling: 3,
                ..DropletParams::default()
            };
            let sim = params.simulation().expect("a valid droplet scene");
            let lat = sim.lattice();
            let mut particles = sim.state.particles.clone();
            if !with_volume {
                let skin: Vec<usize> = particles.surface_indices();
                particles = particles.select(&skin);
            }
            let mut rnd = Rng::new(seed);
            let a = rnd.vector(0.05);
            let b = Matrix3::from_fn(|_, _| rnd.range(-2.0, 2.0));
            let c = Vector3::repeat(2.0 * radius);
            let field = |x: &Vector3<f64>| a + b * (x - c);
            for (u, x) in particles.u.iter_mut().zip(&particles.x) {
                *u = field(x);
            }
            let mut grid = MacGrid::new(lat.n, lat.dx, lat.origin);
            for k in 0..3 {
                let d = grid.face_dims(k);
                for kk in 0..d[2] {
                    for j in 0..d[1] {
                        for i in 0..d[0] {
                            let f = grid.face_index(k, i, j, kk);
                            grid.u[k][f] = field(&grid.face_position(k, i, j, kk))[k];
                        }
                    }
                }
            }
            DropletState {
                particles,
                grid,
                sigma,
                with_volume,
            }
        },
    )
}
