//! Holding an immersed skin on its volume's boundary (`numerics.skin_hold`; our addition to
//! the immersed coupling of paper eq. 24).
//!
//! An immersed skin particle moves with the grid's velocity interpolated over the faces next to
//! fluid cells, so it samples the flow a little inside itself, and nothing in the discrete
//! step ties its distance to the liquid: measured on a 24-cell drop (immersed, APIC, cover
//! and shift on), the skin's mean radius fell 1.3% over three periods while the volume
//! particles' r.m.s. radius stayed within 0.1%, so the skin sank into its liquid (volume
//! particles ended outside it), the volume it encloses fell 3.9% and the surface energy 2.5%
//! (23 times the `l = 2` mode's energy); a resting drop's skin sank 0.5% of its radius in
//! 0.45 s. In the continuum the surface is material and cannot drift; here it is held.
//!
//! The volume particles' fill (Zhu & Bridson 2005's kernel `W(r) = (1 − r²/h²)³`, normalised
//! so a uniformly filled neighbourhood reads 1),
//! ```text
//! F(x) = Σ_j V_j W(|x − x_j|) / (64π h³/315),   V_j = m_j/ρ,
//! ```
//! reads, at a point a distance `t h` outside a flat boundary of uniformly filled liquid,
//! ```text
//! c(t) = ½ − (315/256) (t − 4t³/3 + 6t⁵/5 − 4t⁷/7 + t⁹/9)
//! ```
//! (the share of the kernel's mass inside; `c(0) = ½`). A seeded skin is the outermost layer
//! of samples, a spacing `s` outside the outermost volume particles, whose own liquid ends
//! half a spacing outside them: the skin reads `c(s/(2h))` on a flat surface (0.302 at
//! `h = 3s`), less on a curved one (0.277 measured on the 24-cell drop's seeded skin, whose
//! volume boundary has radius `5.7 h`). The target `F*` is therefore the mean fill of the
//! seeded skin where the scene seeds one ([`seeded_fill`]), else the flat `c(s/(2h))`. Each
//! step every immersed skin particle moves along its outward normal `n` by the Newton step
//! `a = κ (F* − F)/(∇F·n)`, `κ = skin_hold` in (0, 1], `|a| ≤ s/4`; a particle with no volume
//! within `h` or a fill that does not fall outwards (`∇F·n ≥ 0`) is left alone. The position
//! is corrected, not the velocity: the liquid does not move.

use crate::neighbors::CellGrid;
use crate::particles::{Codim, Particles};
use nalgebra::Vector3;
use rayon::prelude::*;

/// `64π/315`: `∫ W dV / h³` of the kernel `(1 − r²/h²)³`.
const KERNEL_VOLUME: f64 = 64.0 * std::f64::consts::PI / 315.0;

/// The volume particles' fill `F` (module docs) at support `h`: their positions, volumes and
/// a cell grid over them, built once and read at every skin particle.
pub struct VolumeFill {
    xs: Vec<Vector3<f64>>,
    vs: Vec<f64>,
    search: CellGrid,
    h: f64,
}

impl VolumeFill {
    /// Over volume particles at `xs` (m) of volumes `vs` (m³), support `h` (m).
    pub fn new(xs: Vec<Vector3<f64>>, vs: Vec<f64>, h: f64) -> Self {
        let search = CellGrid::new(&xs, h);
        Self { xs, vs, search, h }
    }

    /// Over the codim-0 particles of `p` at density `rho` (kg/m³); `None` without any.
    pub fn of(p: &Particles, h: f64, rho: f64) -> Option<Self> {
        let vol = p.indices_of(Codim::Volume);
        if vol.is_empty() || !(h > 0.0) || !(rho > 0.0) {
            return None;
        }
        let xs = vol.iter().map(|&i| p.x[i]).collect();
        let vs = vol.iter().map(|&i| p.m[i] / rho).collect();
        Some(Self::new(xs, vs, h))
    }

    /// `F(x)` and `∇F(x)` (1/m), with `nb` as scratch for the neighbours; `None` with no
    /// volume particle within `h` (or a non-finite `x`).
    pub fn at(&self, x: &Vector3<f64>, nb: &mut Vec<usize>) -> Option<(f64, Vector3<f64>)> {
        // Only sums over the neighbours: any order will do.
        self.search.within_any_order(x, self.h, nb);
        if nb.is_empty() {
            return None;
        }
        let h2 = self.h * self.h;
        let (mut f, mut g) = (0.0, Vector3::zeros());
        for &j in nb.iter() {
            let d = x - self.xs[j];
            let q = 1.0 - d.norm_squared() / h2;
            if q <= 0.0 {
                continue;
            }
            f += self.vs[j] * q * q * q;
            g -= self.vs[j] * 6.0 / h2 * q * q * d;
        }
        let norm = 1.0 / (KERNEL_VOLUME * h2 * self.h);
        Some((f * norm, g * norm))
    }
}

/// The fill `c(t)` at a distance `t h` outside a flat boundary of uniformly filled liquid
/// (negative `t`: inside), for `t` in [−1, 1] (module docs).
pub fn boundary_fill(t: f64) -> f64 {
    let t = t.clamp(-1.0, 1.0);
    let p =
        t - 4.0 * t.powi(3) / 3.0 + 6.0 * t.powi(5) / 5.0 - 4.0 * t.powi(7) / 7.0 + t.powi(9) / 9.0;
    0.5 - 315.0 / 256.0 * p
}

/// The mean fill (module docs) at the volume's skin particles of `p` (codim 1, thickness 0,
/// not fixed) at support `h` (m) and density `rho` (kg/m³), `None` without skin or volume.
pub fn seeded_fill(p: &Particles, h: f64, rho: f64) -> Option<f64> {
    let fill = VolumeFill::of(p, h, rho)?;
    let skin: Vec<usize> = (0..p.len())
        .filter(|&i| p.is_volume_skin(i) && !p.fixed[i])
        .collect();
    if skin.is_empty() {
        return None;
    }
    let mut nb = Vec::new();
    let sum: f64 = skin
        .iter()
        .filter_map(|&i| fill.at(&p.x[i], &mut nb).map(|(f, _)| f))
        .sum();
    let mean = sum / skin.len() as f64;
    (mean > 0.0 && mean < 1.0).then_some(mean)
}

/// The normal displacements (m) that hold the skin particles at `x` with outward normals
/// `normals` at the fill `target` of their volume `fill` (module docs), for those with `on`:
/// sample spacing `s` (m), share `kappa` of the Newton step.
pub fn hold(
    x: &[Vector3<f64>],
    normals: &[Vector3<f64>],
    on: &[bool],
    fill: &VolumeFill,
    s: f64,
    target: f64,
    kappa: f64,
) -> Vec<Vector3<f64>> {
    if !(s > 0.0) || !(kappa > 0.0) {
        return vec![Vector3::zeros(); x.len()];
    }
    (0..x.len())
        .into_par_iter()
        .map_init(Vec::new, |nb, k| {
            let n = normals.get(k).copied().unwrap_or_else(Vector3::zeros);
            if !on.get(k).copied().unwrap_or(false) || n == Vector3::zeros() {
                return Vector3::zeros();
            }
            let Some((f, g)) = fill.at(&x[k], nb) else {
                return Vector3::zeros();
            };
            let slope = g.dot(&n);
            if !(slope < 0.0) || !f.is_finite() {
                return Vector3::zeros();
            }
            (kappa * (target - f) / slope).clamp(-0.25 * s, 0.25 * s) * n
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `c` is the share of the kernel's mass inside a flat boundary: ½ on it, 1 and 0 a
    /// support deep and out, and equal to a numerical quadrature of `∫ (1 − x²)⁴` between.
    #[test]
    fn boundary_fill_is_the_kernels_share_inside() {
        assert!((boundary_fill(0.0) - 0.5).abs() < 1e-15);
        assert!((boundary_fill(-1.0) - 1.0).abs() < 1e-12);
        assert!(boundary_fill(1.0).abs() < 1e-12);
        for t in [-0.7, -0.2, 0.1, 0.4, 0.9] {
            let n = 20_000;
            let (a, b) = (t, 1.0);
            let dx = (b - a) / n as f64;
            let tail: f64 = (0..n)
                .map(|i| {
                    let x: f64 = a + (i as f64 + 0.5) * dx;
                    (1.0 - x * x).powi(4) * dx
                })
                .sum();
            let exact = tail / (256.0 / 315.0);
            assert!((boundary_fill(t) - exact).abs() < 1e-8, "t {t}");
        }
    }

    /// Volume particles on a cubic lattice of spacing `s` filling `z < 0` (top layer at
    /// `z = −s/2`, the liquid's boundary at 0), `h = 3s`: a skin one spacing above the top
    /// layer reads the flat `c(s/(2h))` (the analytic target puts it 0.019 s low on the lattice), and
    /// one sunk by 0.2 s or raised by 0.15 s is put back within 0.035 s of it by one full
    /// Newton step.
    #[test]
    fn a_skin_off_its_flat_boundary_goes_back_to_it() {
        let s = 1.0e-3;
        let h = 3.0 * s;
        let mut xs = Vec::new();
        for k in 0..8 {
            for j in -10..10 {
                for i in -10..10 {
                    xs.push(Vector3::new(
                        (i as f64 + 0.5) * s,
                        (j as f64 + 0.5) * s,
                        -(k as f64 + 0.5) * s,
                    ));
                }
            }
        }
        let vs = vec![s * s * s; xs.len()];
        let fill = VolumeFill::new(xs, vs, h);
        let target = boundary_fill(0.5 * s / h);
        let seeded = 0.5 * s;
        let n = Vector3::z();
        for (start, tol) in [
            (seeded, 0.025),
            (seeded - 0.2 * s, 0.035),
            (seeded + 0.15 * s, 0.035),
        ] {
            let x = vec![Vector3::new(0.2 * s, -0.1 * s, start)];
            let d = hold(&x, &[n], &[true], &fill, s, target, 1.0);
            let end = start + d[0].z;
            assert!(
                (end - seeded).abs() < tol * s,
                "from {:.3} s: ended {:.4} s from the seeded height",
                start / s,
                (end - seeded) / s
            );
            assert!(
                d[0].x == 0.0 && d[0].y == 0.0,
                "moves along its normal only"
            );
        }
        // Off: nothing moves; no volume within h: nothing moves.
        let x = vec![Vector3::new(0.0, 0.0, 0.3 * s)];
        assert_eq!(
            hold(&x, &[n], &[false], &fill, s, target, 1.0)[0],
            Vector3::zeros()
        );
        let far = vec![Vector3::new(0.0, 0.0, 5.0 * s)];
        assert_eq!(
            hold(&far, &[n], &[true], &fill, s, target, 1.0)[0],
            Vector3::zeros()
        );
    }

    /// Degenerate input moves nothing or moves finitely: a skin on top of a volume particle
    /// (and of a coincident pair), a non-finite position, a zero normal.
    #[test]
    fn a_degenerate_skin_stays_finite() {
        let s = 1.0e-3;
        let h = 3.0 * s;
        let xs = vec![
            Vector3::zeros(),
            Vector3::zeros(),
            Vector3::new(s, 0.0, 0.0),
        ];
        let fill = VolumeFill::new(xs, vec![s * s * s; 3], h);
        let n = Vector3::z();
        let target = boundary_fill(0.5 * s / h);
        let on = [true];
        let d = hold(&[Vector3::zeros()], &[n], &on, &fill, s, target, 1.0);
        assert!(d[0].iter().all(|v| v.is_finite()) && d[0].norm() <= 0.25 * s + 1e-15);
        let nan = Vector3::new(f64::NAN, 0.0, 0.0);
        let d = hold(&[nan], &[n], &on, &fill, s, target, 1.0);
        assert_eq!(d[0], Vector3::zeros());
        let d = hold(
            &[Vector3::new(0.0, 0.0, 0.5 * s)],
            &[Vector3::zeros()],
            &on,
            &fill,
            s,
            target,
            1.0,
        );
        assert_eq!(d[0], Vector3::zeros());
    }
}
