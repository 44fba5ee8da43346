//! Codimension transitions (paper Alg. 1 step 2, §8): the volume↔skin rules, keeping the
//! transfer's per-particle state with its particles, then a film's edge turning into rim
//! (1 → 2), the rim gathering the film it reaches (its mass and momentum, through
//! [`StepContext::edit_particles`]), a lone filament particle into a droplet (2 → 3), droplets
//! that touch liquid and films that meet merging.

use super::{Stage, StageId, StepContext, StepError};
use crate::grid::backend::remap_transfer_state;
use crate::grid::projection::SolidPhi;
use crate::particles::{Codim, Origin, Removal};
use nalgebra::Vector3;

/// A jet's nozzle while it emits: the liquid behind its disc, which the transitions count
/// as filled (like a solid), so the face a jet leaves its nozzle by is not a free surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nozzle {
    /// Centre of the nozzle disc (m).
    pub center: Vector3<f64>,
    /// Unit flow direction.
    pub direction: Vector3<f64>,
    /// Radius (m).
    pub radius: f64,
    /// Emission starts and stops (s).
    pub active: (f64, f64),
    /// Exit speed (m/s).
    pub speed: f64,
    /// A pipe runs back from the disc (the jet's `pipe`).
    pub pipe: bool,
}

impl Nozzle {
    /// Does it emit at time `t` (s)?
    pub fn emits(&self, t: f64) -> bool {
        self.active.0 <= t && t < self.active.1
    }

    /// A signed distance (m, < 0 inside) to its pipe, the cylinder of its radius behind the
    /// disc without end: exact inside and on the faces, a lower bound outside; `+∞` without
    /// a pipe.
    pub fn pipe_phi(&self, x: &Vector3<f64>) -> f64 {
        if !self.pipe {
            return f64::INFINITY;
        }
        let d = x - self.center;
        let a = d.dot(&self.direction);
        let radial = (d - a * self.direction).norm();
        a.max(radial - self.radius)
    }

    /// The pipe's velocity at time `t` (m/s): `speed · direction` while it emits, else 0.
    pub fn pipe_velocity(&self, t: f64) -> Vector3<f64> {
        if self.emits(t) {
            self.speed * self.direction
        } else {
            Vector3::zeros()
        }
    }

    /// A signed distance (m, < 0 inside) to the cylinder of the nozzle's radius reaching
    /// `depth` behind its disc: exact inside and on the faces, a lower bound outside (the
    /// cone tests read only its sign).
    pub fn phi(&self, x: &Vector3<f64>, depth: f64) -> f64 {
        let d = x - self.center;
        let a = d.dot(&self.direction);
        let radial = (d - a * self.direction).norm();
        a.max(-depth - a).max(radial - self.radius)
    }
}

/// The volume↔skin transitions at support `h` (m).
#[derive(Debug, Clone)]
pub struct Transitions {
    /// MLS support radius `h` (m).
    pub h: f64,
    /// Distance below which a crowded skin particle merges into the volume (m; 0 = off):
    /// see [`crate::transitions`].
    pub merge: f64,
    /// Distance within which a skin particle covers a volume particle (m; 0 = off).
    pub cover: f64,
    /// Rule (b) of 0 → 1: liquid thinner than this becomes film (m; 0 = off).
    pub thin: f64,
    /// A skin particle with no volume particle this close becomes free film (m; 0 = off):
    /// [`crate::transitions::skin_release`].
    pub release: f64,
    /// Share of a film particle's patch length within which a rim takes it up.
    pub reach: f64,
    /// Liquid density ρ (kg/m³), for the radius of a film particle that becomes a rim.
    pub density: f64,
    /// The scene's jets: each counts as filled behind its disc while it emits.
    pub nozzles: Vec<Nozzle>,
    /// The open angle (rad) a film's edge must leave besides its one-sided cones
    /// ([`crate::transitions::sheet_edge_transitions_open`]).
    pub edge_open: f64,
    /// Two free films closer than this merge (m; 0 = off): [`crate::transitions::film_merging`].
    pub film_merge: f64,
    /// The domain's closed faces, `[axis][upper]`: solid walls that fill a cone like a solid
    /// does, so liquid against a wall is not exposed to air there.
    pub closed: [[bool; 2]; 3],
}

impl Transitions {
    /// The rules that change particles' codims where they are (paper §8): 0 ↔ 1 at the
    /// volume's surface, thin volume to film, skin released as film and film captured as
    /// skin, and 1 → 2 at a sheet's edge; solids, the domain's closed faces and the emitting
    /// nozzles' liquid count as filled.
    fn in_place(
        &self,
        p: &mut crate::particles::Particles,
        lattice: &crate::grid::Lattice,
        solid: Option<SolidPhi<'_>>,
        t: f64,
    ) -> crate::transitions::TransitionReport {
        let open: Vec<Nozzle> = self
            .nozzles
            .iter()
            .filter(|n| n.emits(t))
            .copied()
            .collect();
        let h = self.h;
        // The emitting nozzles' liquid (φ < 0 inside), behind each disc to `h`.
        let nozzle_phi = |x: &Vector3<f64>| {
            open.iter()
                .map(|n| n.phi(x, h))
                .fold(f64::INFINITY, f64::min)
        };
        let closed = self.closed;
        let filled = |x: &Vector3<f64>| {
            solid
                .map_or(f64::INFINITY, |f| f(x))
                .min(nozzle_phi(x))
                .min(lattice.wall_distance(&closed, x))
        };
        let filled_phi: SolidPhi<'_> = &filled;
        let walls = Some(filled_phi);
        let mut r = crate::transitions::volume_transitions(
            p, self.h, self.merge, self.cover, lattice, walls,
        );
        if self.thin > 0.0 {
            r.to_film = crate::transitions::thin_volume_transitions(p, self.h, self.thin);
        }
        let source_phi: SolidPhi<'_> = &nozzle_phi;
        r.released = crate::transitions::skin_release(
            p,
            self.release,
            self.density,
            (!self.nozzles.is_empty()).then_some(source_phi),
        );
        // A film that met the volume is its skin.
        let capture = if self.release > 0.0 {
            self.release
        } else {
            self.h
        };
        r.captured =
            crate::transitions::film_capture(p, crate::transitions::CAPTURE_SHARE * capture);
        r.to_filament = crate::transitions::sheet_edge_transitions_open(
            p,
            self.h,
            self.density,
            walls,
            self.edge_open,
        );
        r
    }
}

/// Apply `removals` (particles merged into others) through [`StepContext::edit_particles`],
/// keeping `start` (each particle's codimension at the stage's start) with its particle.
fn hand_over(
    ctx: &mut StepContext<'_>,
    removals: &[Removal],
    start: &mut Vec<Codim>,
) -> Result<(), StepError> {
    if removals.is_empty() {
        return Ok(());
    }
    let r = ctx
        .edit_particles(&[], removals)
        .map_err(|e| StepError::Stage {
            stage: StageId::Transitions.name(),
            message: e.to_string(),
        })?;
    let p = &ctx.state.particles;
    *start = r
        .origin
        .iter()
        .enumerate()
        .map(|(i, o)| match o {
            Origin::Kept(j) => start[*j],
            _ => p.codim[i],
        })
        .collect();
    Ok(())
}

impl Stage for Transitions {
    fn name(&self) -> &'static str {
        StageId::Transitions.name()
    }
    fn run(&mut self, ctx: &mut StepContext<'_>) -> Result<(), StepError> {
        let c = std::time::Instant::now();
        let mut start = ctx.state.particles.codim.clone();
        // The rules that change codims in place, then one remap of the transfer state from the
        // particles the grid carried to those it carries now (a skin is on it where the
        // coupling carries it; films and filaments never are).
        let was = super::carried_by_grid(&ctx.state.particles, ctx.config);
        let lattice = ctx.backend.lattice();
        let mut r = self.in_place(&mut ctx.state.particles, &lattice, ctx.solid, ctx.time);
        if ctx.config.skin_on_grid {
            // Not a skin that left the volume within the reversal window: it would flicker.
            let st = &mut *ctx.state;
            let (p, changes, step) = (&mut st.particles, &st.codim_changes, st.step + 1);
            let settled = |i: usize| {
                changes.get(i).copied().flatten().is_none_or(|c| {
                    c.from != Codim::Volume
                        || step.saturating_sub(c.step) > crate::transitions::REVERSAL_STEPS
                })
            };
            r.buried = crate::transitions::bury_deep_skin(p, &lattice, settled);
            r.to_volume += r.buried;
        }
        let now = super::carried_by_grid(&ctx.state.particles, ctx.config);
        if now != was {
            remap_transfer_state(ctx.backend, &was, &now);
        }
        let p = &mut ctx.state.particles;
        let gathered = crate::transitions::rim_accretion(p, self.h, self.density, self.reach);
        hand_over(ctx, &gathered, &mut start)?;
        r.accreted = gathered.len();
        let p = &mut ctx.state.particles;
        let balled = crate::transitions::filament_pieces_to_droplets(p, self.h, self.density);
        let made: std::collections::BTreeSet<usize> = balled
            .iter()
            .flat_map(|b| b.heirs.iter().map(|h| h.0))
            .collect();
        hand_over(ctx, &balled, &mut start)?;
        r.balled = balled.len();
        let p = &mut ctx.state.particles;
        r.to_droplet = made.len() + crate::transitions::filament_transitions(p, self.h);
        let merged = crate::transitions::droplet_merging(p, self.h);
        hand_over(ctx, &merged, &mut start)?;
        r.drops_merged = merged.len();
        let p = &mut ctx.state.particles;
        let films = crate::transitions::film_merging(p, self.film_merge, ctx.config.dt, self.h);
        hand_over(ctx, &films, &mut start)?;
        r.films_merged = films.len();
        let st = &mut *ctx.state;
        r.reversals = crate::transitions::record_codim_changes(
            &mut st.codim_changes,
            &start,
            &st.particles.codim,
            st.step,
        );
        ctx.stats.transitions = r;
        ctx.stats.wall.transitions += c.elapsed().as_secs_f64();
        Ok(())
    }
}
