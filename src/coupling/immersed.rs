//! A volume's skin as massless markers of the grid (an immersed-boundary form of paper eq. 24):
//! the skin carries the surface tension but no inertia of its own, so the liquid's mass is
//! counted once (on the faces, `θ ρ Δx³`) and the tension's whole impulse reaches the grid.
//!
//! In the paper's system a skin particle of mass `m_p` has its own velocity unknowns, tied to
//! the grid only through one weighted mean per constraint face. Two things follow, both measured
//! on an inviscid oscillating drop (docs/accuracy/surface-tension.md): the skin's mass sits on
//! top of the faces' mass that already covers it (the drop's capillary motion is damped), and
//! the part of the skin's momentum the faces do not fix is thrown away when the skin takes the
//! grid velocity afterwards. Here a volume's skin particle `p` instead moves with the grid,
//! `u_p = Σ_f w̃_pf v_f` over the open faces next to fluid cells in its trilinear stencil (the
//! weights `w̃` renormalised to sum 1 per particle and component), and the forces on it are
//! spread to those faces with the same weights (Peskin's immersed boundary; the transpose of
//! the interpolation, so momentum is exact):
//! ```text
//! M_f ν_f = Σ_p w̃_pf (Δt f̄_p + (L̄ u)_p),   v = v** − G q + μ + ν
//! ```
//! with `M_f = θ_f ρ Δx³` (the ghost-fluid face mass) and `ν` one unknown per face that a skin
//! particle reaches. As σ → 0 (`f̄`, `L̄` → 0) `ν` vanishes and the solve is the plain
//! projection: the skin changes nothing. Films, filaments and a skin particle with no such
//! face (one that has left the volume) keep the paper's rows with their own mass.

use super::monolithic::SkinRows;
use super::{Coupling, CouplingError, CouplingInput, CouplingReport, CouplingSolvers};
use crate::grid::projection::Domain;
use crate::grid::{FluidBackend, MacGrid};
use nalgebra::Vector3;

/// Which particles are immersed and the faces they reach. The default immerses nothing and
/// allocates nothing (the paper's rows for every particle).
#[derive(Debug, Clone, Default)]
pub(super) struct Immersion {
    /// Per subset particle: moves with the grid (every component reaches a face); empty when
    /// none does.
    pub immersed: Vec<bool>,
    /// Unknown per face, per component (`usize::MAX` where no immersed particle reaches);
    /// empty when none does.
    face_unknown: [Vec<usize>; 3],
    /// The reached faces `(component, flat face)`, in unknown order.
    pub faces: Vec<(usize, usize)>,
    /// Per `3 p + a`: `(reached face, w̃)` with `Σ w̃ = 1` (empty for particles not immersed).
    spread: Vec<Vec<(usize, f64)>>,
}

impl Immersion {
    /// The immersion of the particles at `x` that `skin` marks (a volume's skin, not fixed):
    /// each component's stencil faces that are open (`θ > 0`) and next to a fluid cell.
    pub fn new(grid: &MacGrid, dom: &Domain, x: &[Vector3<f64>], skin: &[bool]) -> Self {
        let mut face_unknown: [Vec<usize>; 3] = [
            vec![usize::MAX; grid.u[0].len()],
            vec![usize::MAX; grid.u[1].len()],
            vec![usize::MAX; grid.u[2].len()],
        ];
        let mut faces = Vec::new();
        let mut immersed = vec![false; x.len()];
        let mut spread = vec![Vec::new(); 3 * x.len()];
        for (p, xp) in x.iter().enumerate() {
            if !skin.get(p).copied().unwrap_or(false) {
                continue;
            }
            let reach: [Vec<(usize, f64)>; 3] = std::array::from_fn(|a| {
                grid.weights(a, xp).map_or_else(Vec::new, |s| {
                    (0..8)
                        .filter(|&k| {
                            let f = s.idx[k];
                            s.w[k] > 0.0
                                && dom.theta[a][f] > 0.0
                                && dom.touches_fluid(grid, a, grid.face_ijk(a, f))
                        })
                        .map(|k| (s.idx[k], s.w[k]))
                        .collect()
                })
            });
            if reach.iter().any(Vec::is_empty) {
                continue;
            }
            immersed[p] = true;
            for (a, r) in reach.into_iter().enumerate() {
                let sum: f64 = r.iter().map(|e| e.1).sum();
                for (f, w) in r {
                    if face_unknown[a][f] == usize::MAX {
                        face_unknown[a][f] = faces.len();
                        faces.push((a, f));
                    }
                    spread[3 * p + a].push((face_unknown[a][f], w / sum));
                }
            }
        }
        Self {
            immersed,
            face_unknown,
            faces,
            spread,
        }
    }

    /// Does subset particle `p` move with the grid?
    pub fn is_immersed(&self, p: usize) -> bool {
        self.immersed.get(p).copied().unwrap_or(false)
    }

    /// The unknown of face `f` of component `a`, if an immersed particle reaches it.
    pub fn unknown(&self, a: usize, f: usize) -> Option<usize> {
        self.face_unknown[a]
            .get(f)
            .copied()
            .filter(|&l| l != usize::MAX)
    }

    /// `(reached face, w̃)` of component `a` of particle `p` (empty if it is not immersed).
    pub fn spread(&self, p: usize, a: usize) -> &[(usize, f64)] {
        self.spread.get(3 * p + a).map_or(&[], Vec::as_slice)
    }
}

/// The monolithic solve of eq. 24 with a volume's skin immersed in the grid (module docs);
/// films and filaments keep the paper's rows. With no volume it is the film-only solve.
#[derive(Debug, Clone, Copy, Default)]
pub struct Immersed;

impl Coupling for Immersed {
    fn name(&self) -> &'static str {
        "immersed"
    }
    fn solve(
        &mut self,
        input: CouplingInput<'_>,
        volume: Option<&mut dyn FluidBackend>,
        solvers: CouplingSolvers<'_>,
    ) -> Result<CouplingReport, CouplingError> {
        super::monolithic::solve_with(self.name(), SkinRows::Immersed, input, volume, solvers)
    }
}
