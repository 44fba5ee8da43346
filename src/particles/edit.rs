//! Particles that come and go (paper §9, reseeding; outflow): removal and insertion with mass
//! and momentum conserved exactly, and where each particle of the result came from, so that
//! state kept elsewhere per particle (a transfer's APIC matrices) follows its particle.
//!
//! - A **removal** hands the particle's mass `m_p` and momentum `m_p u_p` to its heirs `j` in
//!   the shares `w_j` (normalised to sum 1): `m_j ← m_j + w_j m_p`,
//!   `u_j ← (m_j u_j + w_j m_p u_p)/(m_j + w_j m_p)`. Without heirs (a particle leaving the
//!   domain) the mass and momentum leave with it and are reported.
//! - An **insertion** takes its mass `m` from donors `k` in the shares `w_k` (each donor keeps
//!   its velocity and gives `w_k m` of its mass), so its velocity is `Σ w_k u_k`: the momentum
//!   it carries is exactly what the donors gave. Without donors (an emitter) its mass and
//!   momentum are new and reported.
//!
//! Insertions are applied before removals and both read the particles as they were: a donor or
//! heir must be a particle that stays. The survivors keep their order; insertions follow them.

use super::{Codim, ParticleInit, Particles};
use nalgebra::Vector3;

/// One particle to remove and who inherits it.
#[derive(Debug, Clone, PartialEq)]
pub struct Removal {
    /// Index of the particle (before the edit).
    pub index: usize,
    /// `(particle, share)`: who receives its mass and momentum (indices before the edit,
    /// shares > 0, normalised); empty: they leave the simulation.
    pub heirs: Vec<(usize, f64)>,
}

/// One particle to insert and whose mass it takes.
#[derive(Debug, Clone, PartialEq)]
pub struct Insertion {
    /// Position, mass, radius and codimension (the velocity is the donors' when there are
    /// donors).
    pub particle: ParticleInit,
    /// Unit normal (codim 1) or tangent (codim 2).
    pub normal: Vector3<f64>,
    /// Film thickness (m; 0 for a volume's skin).
    pub thickness: f64,
    /// Control area (m²).
    pub area: f64,
    /// `(particle, share)`: whose mass it takes (indices before the edit, shares > 0,
    /// normalised); empty: new mass (an emitter).
    pub donors: Vec<(usize, f64)>,
}

/// Where a particle after an edit came from.
#[derive(Debug, Clone, PartialEq)]
pub enum Origin {
    /// It is the particle of this index before the edit.
    Kept(usize),
    /// It was inserted from these donors (indices before the edit) in these shares (sum 1).
    Mixed(Vec<(usize, f64)>),
    /// It was inserted without donors.
    Fresh,
}

/// What [`Particles::edit`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct EditReport {
    /// One entry per particle after the edit.
    pub origin: Vec<Origin>,
    /// Particles removed.
    pub removed: usize,
    /// Particles inserted.
    pub inserted: usize,
    /// Mass that left with removals without heirs minus mass that came with insertions
    /// without donors (kg).
    pub mass_out: f64,
    /// The same for momentum (kg·m/s).
    pub momentum_out: Vector3<f64>,
}

/// Why an edit was refused (the particles are then unchanged).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EditError {
    /// An index is not a particle.
    #[error("particle {index} does not exist ({len} particles)")]
    NoSuchParticle {
        /// The index.
        index: usize,
        /// Particles before the edit.
        len: usize,
    },
    /// A particle is removed twice, or a donor or heir is removed by the same edit.
    #[error(
        "particle {0} is removed by this edit, so it cannot be removed again, donate or inherit"
    )]
    Removed(usize),
    /// A share is not finite and positive.
    #[error("share {share} for particle {index}: shares must be finite and positive")]
    BadShare {
        /// The particle.
        index: usize,
        /// The share.
        share: f64,
    },
    /// Donors would give more mass than they hold.
    #[error(
        "particle {index} would give {asked:e} kg of its {has:e} kg: take less or from more donors"
    )]
    DonorTooLight {
        /// The donor.
        index: usize,
        /// Mass asked of it (kg).
        asked: f64,
        /// Its mass (kg).
        has: f64,
    },
    /// An inserted particle's mass is not finite and positive.
    #[error("an inserted particle's mass {0:e} kg must be finite and positive")]
    BadMass(f64),
}

/// Shares normalised to sum 1, checked.
fn normalised(
    list: &[(usize, f64)],
    len: usize,
    gone: &[bool],
) -> Result<Vec<(usize, f64)>, EditError> {
    let mut total = 0.0;
    for &(index, share) in list {
        if index >= len {
            return Err(EditError::NoSuchParticle { index, len });
        }
        if gone[index] {
            return Err(EditError::Removed(index));
        }
        if !(share.is_finite() && share > 0.0) {
            return Err(EditError::BadShare { index, share });
        }
        total += share;
    }
    Ok(list.iter().map(|&(i, w)| (i, w / total)).collect())
}

/// An edit checked against the particles: shares normalised, what each donor gives.
struct Plan {
    gone: Vec<bool>,
    heirs: Vec<Vec<(usize, f64)>>,
    donors: Vec<Vec<(usize, f64)>>,
    asked: Vec<f64>,
}

/// Mass and momentum that left (positive) or arrived (negative) without heirs or donors.
#[derive(Default)]
struct Outflow {
    mass: f64,
    momentum: Vector3<f64>,
}

impl Particles {
    /// Insert and remove particles with mass and momentum conserved (module docs).
    ///
    /// # Errors
    /// [`EditError`] for a bad index, share or mass; nothing is changed then.
    pub fn edit(
        &mut self,
        insert: &[Insertion],
        remove: &[Removal],
    ) -> Result<EditReport, EditError> {
        let plan = self.plan(insert, remove)?;
        let mut out = Outflow::default();
        let fresh = self.take_for_insertions(insert, &plan, &mut out);
        self.hand_to_heirs(remove, &plan, &mut out);
        let mut origin = self.drop_removed(&plan.gone);
        for ((s, p), d) in insert.iter().zip(fresh).zip(plan.donors) {
            let i = self.push(p);
            self.normal[i] = s.normal;
            self.thickness[i] = s.thickness;
            self.area[i] = if p.codim == Codim::Volume {
                0.0
            } else {
                s.area
            };
            origin.push(if d.is_empty() {
                Origin::Fresh
            } else {
                Origin::Mixed(d)
            });
        }
        Ok(EditReport {
            origin,
            removed: remove.len(),
            inserted: insert.len(),
            mass_out: out.mass,
            momentum_out: out.momentum,
        })
    }

    /// Check the edit against the particles as they are.
    fn plan(&self, insert: &[Insertion], remove: &[Removal]) -> Result<Plan, EditError> {
        let len = self.len();
        let mut gone = vec![false; len];
        for r in remove {
            if r.index >= len {
                return Err(EditError::NoSuchParticle {
                    index: r.index,
                    len,
                });
            }
            if std::mem::replace(&mut gone[r.index], true) {
                return Err(EditError::Removed(r.index));
            }
        }
        let heirs = remove
            .iter()
            .map(|r| normalised(&r.heirs, len, &gone))
            .collect::<Result<Vec<_>, _>>()?;
        let donors = insert
            .iter()
            .map(|s| normalised(&s.donors, len, &gone))
            .collect::<Result<Vec<_>, _>>()?;
        let mut asked = vec![0.0; len];
        for (s, d) in insert.iter().zip(&donors) {
            let m = s.particle.m;
            if !(m.is_finite() && m > 0.0) {
                return Err(EditError::BadMass(m));
            }
            for &(k, w) in d {
                asked[k] += w * m;
            }
        }
        if let Some(k) = (0..len).find(|&k| asked[k] > 0.0 && asked[k] >= self.m[k]) {
            return Err(EditError::DonorTooLight {
                index: k,
                asked: asked[k],
                has: self.m[k],
            });
        }
        Ok(Plan {
            gone,
            heirs,
            donors,
            asked,
        })
    }

    /// The new particles, their velocity from the donors as they were; the donors give their
    /// mass.
    fn take_for_insertions(
        &mut self,
        insert: &[Insertion],
        plan: &Plan,
        out: &mut Outflow,
    ) -> Vec<ParticleInit> {
        let fresh = insert
            .iter()
            .zip(&plan.donors)
            .map(|(s, d)| {
                let mut p = s.particle;
                if d.is_empty() {
                    out.mass -= p.m;
                    out.momentum -= p.m * p.u;
                } else {
                    p.u = d.iter().map(|&(k, w)| self.u[k] * w).sum();
                }
                p
            })
            .collect();
        self.m
            .iter_mut()
            .zip(&plan.asked)
            .for_each(|(m, a)| *m -= a);
        fresh
    }

    /// Each removed particle's mass and momentum to its heirs (or out).
    fn hand_to_heirs(&mut self, remove: &[Removal], plan: &Plan, out: &mut Outflow) {
        for (r, h) in remove.iter().zip(&plan.heirs) {
            let (mp, up) = (self.m[r.index], self.u[r.index]);
            if h.is_empty() {
                out.mass += mp;
                out.momentum += mp * up;
            }
            for &(j, w) in h {
                let dm = w * mp;
                self.u[j] = (self.m[j] * self.u[j] + dm * up) / (self.m[j] + dm);
                self.m[j] += dm;
            }
        }
    }

    /// Drop the removed particles (no copy when there are none); where each survivor came from.
    fn drop_removed(&mut self, gone: &[bool]) -> Vec<Origin> {
        let keep: Vec<usize> = (0..gone.len()).filter(|&i| !gone[i]).collect();
        if keep.len() < gone.len() {
            *self = self.select(&keep);
        }
        keep.into_iter().map(Origin::Kept).collect()
    }
}
