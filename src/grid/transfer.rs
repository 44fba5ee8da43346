//! Particle↔grid transfers on the MAC grid (paper Alg. 1 steps 5 and 8): PIC, FLIP with a PIC
//! blend, and APIC (Jiang et al. 2015) with one affine vector per velocity component.
//!
//! Particle→grid: `m_f = Σ_p w_fp m_p`, `m_f u_f = Σ_p w_fp m_p (u_{p,a} + c_{p,a}·(x_f − x_p))`
//! (`c = 0` for PIC/FLIP). Grid→particle: PIC `u_{p,a} = Σ_f w_fp u_f`; FLIP adds the grid
//! change `Σ_f w_fp (u_f − u_f^saved)` to the old particle velocity and blends with PIC by
//! `pic_ratio`; APIC takes the PIC velocity and `c_{p,a} = Σ_f u_f ∇w_fp`.
//!
//! For trilinear weights `Σ_f w_fp (x_f − x_p) = 0` and `∇w_fp = D_{p,a}⁻¹ w_fp (x_f − x_p)`
//! with `D_{p,a} = Σ_f w_fp (x_f − x_p)(x_f − x_p)ᵀ` (diagonal), so APIC conserves linear
//! momentum and the angular momentum `Σ_p m_p (x_p × u_p + Σ_a (D_{p,a} c_{p,a}) × e_a)` in
//! both directions; [`Apic::angular_momentum`] computes it.

use super::mac::MacGrid;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Which transfer (scene setting).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TransferKind {
    /// Particle-in-cell.
    Pic,
    /// FLIP blended with PIC by the ratio (0 = pure FLIP).
    Flip {
        /// PIC fraction in [0, 1].
        pic_ratio: f64,
    },
    /// Affine particle-in-cell.
    Apic,
}

impl TransferKind {
    /// The transfer this setting names (APIC starts with zero affine vectors).
    pub fn transfer(&self) -> Box<dyn GridTransfer> {
        match *self {
            Self::Pic => Box::new(Pic),
            Self::Flip { pic_ratio } => Box::new(Flip { pic_ratio }),
            Self::Apic => Box::new(Apic::default()),
        }
    }
}

/// Particle↔grid velocity transfers for codim-0 particles (paper Alg. 1 steps 5 and 8): the
/// part of the volume backend a user swaps to try another transfer ([`super::MacBackend`] is
/// generic over it).
pub trait GridTransfer: Send {
    /// Rasterise particle velocities `u` (m/s) with masses `m` (kg) at `x` (m) onto the faces;
    /// faces with no mass get velocity 0. Particles outside the grid's interior are skipped.
    fn p2g(&mut self, grid: &mut MacGrid, x: &[Vector3<f64>], u: &[Vector3<f64>], m: &[f64]);
    /// Interpolate face velocities back to the particles, updating `u` (and any per-particle
    /// transfer state).
    fn g2p(&mut self, grid: &MacGrid, x: &[Vector3<f64>], u: &mut [Vector3<f64>]);
    /// Short name.
    fn name(&self) -> &'static str;
    /// Per-particle transfer state that must survive a checkpoint, flattened (APIC: the
    /// nine entries of each `C_p`, row-major); empty for stateless transfers.
    fn state(&self) -> Vec<f64> {
        Vec::new()
    }
    /// Restore what [`GridTransfer::state`] returned.
    ///
    /// # Errors
    /// A message when `s` does not fit this transfer.
    fn set_state(&mut self, s: &[f64]) -> Result<(), String> {
        if s.is_empty() {
            Ok(())
        } else {
            Err(format!(
                "{} keeps no state, got {} values",
                self.name(),
                s.len()
            ))
        }
    }
}

fn scatter(
    grid: &mut MacGrid,
    x: &[Vector3<f64>],
    u: &[Vector3<f64>],
    m: &[f64],
    c: Option<&[Matrix3<f64>]>,
) {
    // The three components are independent: one task each, particles in storage order
    // within a component, so the sums are the same for any thread count.
    let mut vel = std::mem::take(&mut grid.u);
    let mut mass = std::mem::take(&mut grid.mass);
    let g: &MacGrid = grid;
    vel.par_iter_mut()
        .zip(mass.par_iter_mut())
        .enumerate()
        .for_each(|(a, (ua, ma))| {
            ua.iter_mut().for_each(|v| *v = 0.0);
            ma.iter_mut().for_each(|v| *v = 0.0);
            for p in 0..x.len() {
                let Some(c) = c else {
                    // PIC/FLIP: weights only.
                    let Some(st) = g.weights(a, &x[p]) else {
                        continue;
                    };
                    for s in 0..8 {
                        let wm = st.w[s] * m[p];
                        ma[st.idx[s]] += wm;
                        ua[st.idx[s]] += wm * u[p][a];
                    }
                    continue;
                };
                let Some(st) = g.stencil(a, &x[p]) else {
                    continue;
                };
                let ca = c[p].row(a).transpose();
                for s in 0..8 {
                    let wm = st.w[s] * m[p];
                    let affine = ca.dot(&st.d[s]);
                    ma[st.idx[s]] += wm;
                    ua[st.idx[s]] += wm * (u[p][a] + affine);
                }
            }
            for (v, &mf) in ua.iter_mut().zip(ma.iter()) {
                *v = if mf > 0.0 { *v / mf } else { 0.0 };
            }
        });
    grid.u = vel;
    grid.mass = mass;
    for a in 0..3 {
        grid.u_saved[a].clone_from(&grid.u[a]);
    }
}

fn gather(grid: &MacGrid, x: &Vector3<f64>, field: &[Vec<f64>; 3]) -> Option<Vector3<f64>> {
    let mut v = Vector3::zeros();
    for a in 0..3 {
        let st = grid.weights(a, x)?;
        v[a] = (0..8).map(|s| st.w[s] * field[a][st.idx[s]]).sum();
    }
    Some(v)
}

/// PIC: the particle velocity is the interpolated grid velocity (dissipative, stable).
#[derive(Debug, Clone, Copy, Default)]
pub struct Pic;

impl GridTransfer for Pic {
    fn p2g(&mut self, grid: &mut MacGrid, x: &[Vector3<f64>], u: &[Vector3<f64>], m: &[f64]) {
        scatter(grid, x, u, m, None);
    }
    fn g2p(&mut self, grid: &MacGrid, x: &[Vector3<f64>], u: &mut [Vector3<f64>]) {
        x.par_iter().zip(u.par_iter_mut()).for_each(|(xp, up)| {
            if let Some(v) = gather(grid, xp, &grid.u) {
                *up = v;
            }
        });
    }
    fn name(&self) -> &'static str {
        "pic"
    }
}

/// FLIP blended with PIC: `u_p ← (1 − r)(u_p + Δu_grid) + r u_PIC`.
#[derive(Debug, Clone, Copy)]
pub struct Flip {
    /// PIC fraction `r` in [0, 1] (0.05 is common: "FLIP 0.95").
    pub pic_ratio: f64,
}

impl GridTransfer for Flip {
    fn p2g(&mut self, grid: &mut MacGrid, x: &[Vector3<f64>], u: &[Vector3<f64>], m: &[f64]) {
        scatter(grid, x, u, m, None);
    }
    fn g2p(&mut self, grid: &MacGrid, x: &[Vector3<f64>], u: &mut [Vector3<f64>]) {
        let r = self.pic_ratio.clamp(0.0, 1.0);
        x.par_iter().zip(u.par_iter_mut()).for_each(|(xp, up)| {
            if let (Some(pic), Some(old)) =
                (gather(grid, xp, &grid.u), gather(grid, xp, &grid.u_saved))
            {
                *up = (1.0 - r) * (*up + pic - old) + r * pic;
            }
        });
    }
    fn name(&self) -> &'static str {
        "flip"
    }
}

/// APIC: PIC velocity plus an affine velocity field per particle (rows `c_{p,a}` of `C_p`).
#[derive(Debug, Clone, Default)]
pub struct Apic {
    /// `C_p` per particle (1/s); row `a` is `c_{p,a}`. Resized to the particle count by
    /// [`GridTransfer::g2p`]; zero for new particles.
    pub c: Vec<Matrix3<f64>>,
}

impl Apic {
    /// `Σ_p m_p (x_p × u_p + Σ_a (D_{p,a} c_{p,a}) × e_a)`, the angular momentum APIC
    /// transfers conserve (kg·m²/s).
    pub fn angular_momentum(
        &self,
        grid: &MacGrid,
        x: &[Vector3<f64>],
        u: &[Vector3<f64>],
        m: &[f64],
    ) -> Vector3<f64> {
        let mut l = Vector3::zeros();
        for p in 0..x.len() {
            l += m[p] * x[p].cross(&u[p]);
            let Some(c) = self.c.get(p) else { continue };
            for a in 0..3 {
                let Some(st) = grid.stencil(a, &x[p]) else {
                    continue;
                };
                let ca = c.row(a).transpose();
                // D c = Σ_f w_f d_f (d_f · c).
                let dc: Vector3<f64> = (0..8).map(|s| st.d[s] * (st.w[s] * st.d[s].dot(&ca))).sum();
                let mut e = Vector3::zeros();
                e[a] = 1.0;
                l += m[p] * dc.cross(&e);
            }
        }
        l
    }
}

impl GridTransfer for Apic {
    fn p2g(&mut self, grid: &mut MacGrid, x: &[Vector3<f64>], u: &[Vector3<f64>], m: &[f64]) {
        self.c.resize(x.len(), Matrix3::zeros());
        scatter(grid, x, u, m, Some(&self.c));
    }
    fn g2p(&mut self, grid: &MacGrid, x: &[Vector3<f64>], u: &mut [Vector3<f64>]) {
        self.c.resize(x.len(), Matrix3::zeros());
        x.par_iter()
            .zip(u.par_iter_mut())
            .zip(self.c.par_iter_mut())
            .for_each(|((xp, up), cp)| {
                for a in 0..3 {
                    let Some(st) = grid.stencil(a, xp) else {
                        continue;
                    };
                    up[a] = (0..8).map(|s| st.w[s] * grid.u[a][st.idx[s]]).sum();
                    let g: Vector3<f64> = (0..8).map(|s| st.grad[s] * grid.u[a][st.idx[s]]).sum();
                    cp.set_row(a, &g.transpose());
                }
            });
    }
    fn name(&self) -> &'static str {
        "apic"
    }
    fn state(&self) -> Vec<f64> {
        self.c
            .iter()
            .flat_map(|c| (0..9).map(move |i| c[(i / 3, i % 3)]))
            .collect()
    }
    fn set_state(&mut self, s: &[f64]) -> Result<(), String> {
        if !s.len().is_multiple_of(9) {
            return Err(format!(
                "APIC state has {} values, not a multiple of 9",
                s.len()
            ));
        }
        self.c = s
            .chunks_exact(9)
            .map(|v| Matrix3::from_fn(|r, c| v[3 * r + c]))
            .collect();
        Ok(())
    }
}

/// A boxed or borrowed transfer is a transfer.
macro_rules! delegate_transfer {
    ($($ty:ty),*) => {$(
        impl<T: GridTransfer + ?Sized> GridTransfer for $ty {
            fn p2g(&mut self, grid: &mut MacGrid, x: &[Vector3<f64>], u: &[Vector3<f64>], m: &[f64]) {
                (**self).p2g(grid, x, u, m);
            }
            fn g2p(&mut self, grid: &MacGrid, x: &[Vector3<f64>], u: &mut [Vector3<f64>]) {
                (**self).g2p(grid, x, u);
            }
            fn name(&self) -> &'static str {
                (**self).name()
            }
            fn state(&self) -> Vec<f64> {
                (**self).state()
            }
            fn set_state(&mut self, s: &[f64]) -> Result<(), String> {
                (**self).set_state(s)
            }
        }
    )*};
}

delegate_transfer!(Box<T>, &mut T);
