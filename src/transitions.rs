//! Codimension transitions between a volume and its skin (paper §8 and Fig. 13):
//! the two rules that keep a volume's codim-1 skin on its surface.
//!
//! Two opposite spherical cones of radius `h` at a particle, along `±b3` of its weighted-PCA
//! frame (paper App. A; for a particle on a surface `b3` is the normal):
//! - **0 → 1**, cones of half-angle π/3: exactly one cone holds codim-0 or codim-1 particles
//!   (rule (a)): the particle is exposed, e.g. where the skin has opened, and becomes skin;
//! - **1 → 0**, cones of half-angle π/4: both cones hold codim-0 particles: the skin particle
//!   is buried, e.g. where two droplets have merged, and becomes volume.
//!
//! - **2 → 3** ([`filament_transitions`]): a filament particle with no other filament particle
//!   within `h` is a droplet (paper §8); fixed particles (a ring's) stay. Nothing turns a
//!   droplet back (the paper has no 3 → 2 rule), so it cannot flicker.
//!
//! - **1 → 2** ([`sheet_edge_transitions`]), cones of half-angle π/6 along `±b2` of the
//!   frame fitted to a film particle's codim-1/2 neighbours (on a sheet `b3` is its normal and
//!   `b2` the in-plane axis of least spread, across an edge): exactly one cone holds codim-1 or
//!   codim-2 particles (or enters a solid): the particle is on the sheet's free edge and becomes
//!   a rim particle, with its mass, velocity and position kept, its tangent `b1` along the edge
//!   and the radius `r_p = √(m / (ρ π l_p))` of a tube holding its mass over the length
//!   `l_p = √(m / (ρ τ))` of the film patch it carried (App. D: a filament particle's mass is
//!   `ρ π r_p² l_p`).
//!
//! Decided where the paper is silent: only **films** (codim-1 particles with a thickness) are
//! tested for 1 → 2. A volume's skin (thickness 0) bounds liquid; an opening in it is a hole
//! that rule (a) closes from the volume beneath, and where it ends on a solid (a contact line)
//! the solid fills its cone. A film particle with a fixed particle (a ring) within `h` is held
//! by its frame and stays film: a catenoid's film ends on its rings in the same plane as
//! them, beside its outward cone rather than in it, and without this its two end circles
//! turned into rim at the first step. A rim particle does not turn back into film (the paper has no
//! 2 → 1 rule either): a rim that the film closes over stays a filament particle, so no
//! particle can flicker between the two.
//!
//! - **A balled-up filament piece** ([`filament_pieces_to_droplets`]) becomes one droplet.
//! - **A droplet that touches the volume or a sheet** merges into it ([`droplet_merging`]).
//! - **Two free films that meet** coalesce into one ([`film_merging`]).
//! - **Rim accretion** ([`rim_accretion`]): a free rim takes up the film it reaches and its
//!   side-by-side rows close into one tube, the inelastic merge behind the Taylor–Culick speed.
//! - **Rule (b) of 0 → 1** ([`thin_volume_transitions`]): a volume particle between two skins
//!   closer than a threshold lies in a thin sheet of liquid; it and those skins become film.
//! - **A skin without volume becomes free film** ([`skin_release`]): the sheet that leaves a
//!   volume moves on with its own velocity instead of the grid's extrapolated one.
//!
//! **A covered volume particle is not exposed** (a rule of ours; the paper is silent): with a
//! cover distance `c > 0` a volume particle that has a skin particle closer than `c` stays
//! volume whatever its cones hold. Rule (a) looks for particles inside a cone of half-angle
//! π/3 and radius `h`; a volume particle that has come up into the skin layer between skin
//! particles (measured on an oscillating drop at 24 cells across, `h = 3 s`: the volume
//! particles turned into skin sat 0.5 s below the skin with the nearest skin particle at
//! 0.17–0.40 h and 15–24 skin particles within `h`) sees its neighbours beside it, not inside
//! the cone, and became a second skin layer under the first. A hole in the skin, the case
//! rule (a) is for, leaves the volume particles under it farther than `c` from any skin.
//!
//! **Merging a crowded skin** (a rule of ours; the paper is silent): where the flow compresses
//! a skin, its particles crowd, and neither rule gives any back to the volume (a skin particle
//! on a compressed surface has volume on one side only), while wherever the flow stretches it
//! rule (a) turns the volume particles under the opened gap into skin. Over an oscillation the
//! skin only grows, a second layer forms under the first and its MLS fit turns noisy (measured
//! on an oscillating drop at 24 cells across: 3,854 → 5,675 skin particles in three periods and
//! the total energy +17%). With a merge distance `δ > 0` a skin particle with a skin neighbour
//! of lower index closer than `δ`, and codim-0 particles in one of its cones of half-angle π/3,
//! becomes volume (the lower index keeps the skin, so of a close pair exactly one goes), and a
//! volume particle with a skin particle closer than `δ` is not turned into skin, so the merged
//! particle does not come back on the next step. It is the removal of paper §9 (the closest
//! neighbour below `0.1h–0.2h`) for a skin that bounds a volume: the particle and its mass stay
//! in the liquid instead of being redistributed.
//!
//! A solid counts as filled: a cone whose axis enters a solid (the solid distance `φ < 0` at
//! `h/2` or `h` along it) holds codim-0 "particles". Without this a volume resting on a wall
//! grows a skin against the wall (measured: a droplet landing on a plane at 16 cells across
//! turned 850 volume particles per step into skin, and the coupled solve of the skin squeezed
//! between volume and wall fell back to the direct LU for 14 s in one step). The domain's
//! closed faces are solid walls and count the same way (the step passes them in `φ`); an
//! outflow face does not. The paper is silent on solids here (paper §8).
//!
//! **An exposed particle needs volume beneath it** (a rule of ours; the paper is silent): rule
//! (a) looks at the state before any particle changes, so liquid two particles thick (a
//! splash, a lamella) has both faces exposed at once and would turn into skin entirely, which
//! the grid, seeing codim-0 particles only, takes for air. A volume particle that rule (a)
//! exposes becomes skin only if a volume particle that is not itself exposed, or a solid, lies
//! in its filled cone; otherwise it stays volume. (Liquid one particle thick on a solid still
//! becomes skin, as before: left as volume, a droplet's lamella on a plane felt no tension and
//! crept to the domain's edge, 70.6 mm against 64.9 mm at 32 cells.) Measured on a dam break of water (32 × 16 × 32 cells,
//! σ = 0.072 N/m, Bond number about 10⁴, 2 s), together with the walls above: skin 73.6% of
//! the liquid at the end and a kinetic-energy peak 82 times the volume-only run's before, 10.3%
//! and +8.8% after (docs/accuracy/surface-tension.md).
//!
//! Masses need no change: a volume particle and a skin particle both carry `ρ s³`
//! (paper App. E–F). Only codim-0 particles next to a cell without liquid (codim-0 or skin
//! particles: the surface band) are tested for 0 → 1, so the cost follows the surface, not the
//! volume, and a gap inside liquid that a skin fills is not taken for an opening to air.
//! Of those, a volume particle with volume or skin neighbours in every direction (the 26
//! direction bins of `surrounded`, which imply both cones filled along any axis) stays as it
//! is without its frame being fitted: on the 64³ droplet collision that is every one of the
//! surface band's 58–67k volume particles over the first steps and 75–90% of them later on
//! (counted to step 40).

mod film_merge;

pub use film_merge::{film_merging, FILM_MERGE};

use crate::grid::projection::SolidPhi;
use crate::grid::Lattice;
use crate::mls::frame::pca_frame;
use crate::neighbors::{CellGrid, NeighborSearch};
use crate::particles::{Codim, Particles};
use nalgebra::Vector3;
use rayon::prelude::*;
use std::f64::consts::{FRAC_PI_3, FRAC_PI_4, FRAC_PI_6, PI};

/// The narrowest open angle (rad) that a film particle's neighbours must leave around it in
/// its tangent plane for the 1 → 2 rule to call it an edge, besides the paper's one-sided
/// cones ([`sheet_edge_transitions`]; the default of `numerics.edge_open_angle`, 120°). The
/// cones lie along the least-spread axis of the neighbourhood, which in an irregular film
/// points anywhere: a catenoid drawn out between rings turned particles inside its film into
/// rim and tore (docs/validation.md). An edge leaves about π open.
pub const EDGE_OPEN_ANGLE: f64 = 2.0 * FRAC_PI_3;

/// What [`volume_transitions`] changed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct TransitionReport {
    /// Codim-0 particles that became skin.
    pub to_sheet: usize,
    /// Skin particles that became volume (buried, or merged: see [`TransitionReport::merged`]).
    pub to_volume: usize,
    /// Of [`TransitionReport::to_volume`], the skin particles merged into the volume because a
    /// skin neighbour was closer than the merge distance.
    pub merged: usize,
    /// Film particles at a sheet's edge that became rim (filament) particles (1 → 2).
    pub to_filament: usize,
    /// Filament particles with no filament neighbour within `h` that became droplets (2 → 3).
    pub to_droplet: usize,
    /// Film particles a rim reached and absorbed ([`rim_accretion`]).
    pub accreted: usize,
    /// Filament particles merged into a droplet with their piece
    /// ([`filament_pieces_to_droplets`]; the droplets made are in `to_droplet`).
    pub balled: usize,
    /// Droplets that touched the volume or a sheet and merged into it ([`droplet_merging`]).
    pub drops_merged: usize,
    /// Free film particles that met a particle of another film and merged into it
    /// ([`film_merging`]).
    pub films_merged: usize,
    /// Volume and skin particles of liquid thinner than the threshold that became film (rule
    /// (b) of 0 → 1, [`thin_volume_transitions`]).
    pub to_film: usize,
    /// Skin particles with no volume left within reach that became free film
    /// ([`skin_release`]).
    pub released: usize,
    /// Free film particles that met the volume and became its skin ([`film_capture`]).
    pub captured: usize,
    /// Skin particles with liquid in every cell around theirs that became volume, where the
    /// grid carries the skin ([`bury_deep_skin`]; included in `to_volume`).
    pub buried: usize,
    /// Particles that changed back to the codimension they had left at most
    /// [`REVERSAL_STEPS`] steps before (flicker).
    pub reversals: usize,
}

impl std::ops::AddAssign for TransitionReport {
    fn add_assign(&mut self, o: Self) {
        self.to_sheet += o.to_sheet;
        self.to_volume += o.to_volume;
        self.merged += o.merged;
        self.to_filament += o.to_filament;
        self.to_droplet += o.to_droplet;
        self.accreted += o.accreted;
        self.balled += o.balled;
        self.reversals += o.reversals;
        self.drops_merged += o.drops_merged;
        self.films_merged += o.films_merged;
        self.to_film += o.to_film;
        self.released += o.released;
        self.captured += o.captured;
        self.buried += o.buried;
    }
}

/// Do the cones of half-angle `angle` along `±axis` at `x_p` hold a particle passing `keep`
/// (or enter a solid, `solid`: `φ < 0` at `h/2` or `h` along the axis)? Returns (along +axis,
/// along −axis).
#[allow(clippy::too_many_arguments)]
fn cones(
    p: &Particles,
    i: usize,
    nb: &[usize],
    axis: &Vector3<f64>,
    angle: f64,
    keep: impl Fn(Codim) -> bool,
    solid: Option<SolidPhi<'_>>,
    h: f64,
) -> (bool, bool) {
    let c = angle.cos();
    let inside = |s: f64| {
        solid.is_some_and(|phi| {
            phi(&(p.x[i] + axis * (0.5 * s * h))) < 0.0 || phi(&(p.x[i] + axis * (s * h))) < 0.0
        })
    };
    let (mut up, mut down) = (inside(1.0), inside(-1.0));
    for &j in nb {
        if j == i || !keep(p.codim[j]) {
            continue;
        }
        match cone_side(p, i, j, axis, c) {
            Some(true) => up = true,
            Some(false) => down = true,
            None => {}
        }
        if up && down {
            break;
        }
    }
    (up, down)
}

/// The threshold of [`surrounded`]'s direction bins: a direction `u` (unit) falls in the bin
/// `(s_x, s_y, s_z)`, `s_a = sign(u_a)` where `|u_a| > BIN_T` and 0 elsewhere.
const BIN_T: f64 = 0.42;

/// Are both cones of half-angle π/3 at a volume particle at `x` filled by the points of
/// `search` (the volume and skin particles) within `h` along **every** axis? Then rule (a) cannot expose it, whatever its
/// PCA frame, and neither the frame nor the full neighbour list is needed (most of the
/// surface band: the volume beneath and beside it, the skin above). The search visits the
/// nearest cells first and stops once the answer is yes.
///
/// The directions to the neighbours are sorted into the 26 bins of [`BIN_T`]; with every bin
/// holding a neighbour the answer is yes. Why: for every unit axis `b` some bin lies wholly
/// within 53° of `b` (measured over a dense sampling of axes and of the bins, 0.3° and
/// 0.45° apart; the worst axis, near (0.95, 0.30, 0.10), has its nearest whole bin within
/// 52.8°), so every cone of half-angle 60° holds a whole bin and with it a neighbour. The
/// test is sufficient, not necessary: a particle that fails it is tested by the frame as
/// before, so the rule's answer is unchanged.
fn surrounded(search: &CellGrid, x: &Vector3<f64>, h: f64) -> bool {
    const ALL: u32 = ((1 << 27) - 1) & !(1 << 13);
    let mut bins = 0u32;
    search.any_within(x, h, |_, y| {
        let d = y - x;
        let t = BIN_T * d.norm();
        if !(t > 0.0) {
            return false;
        }
        // 2 above `t`, 0 below `−t`, 1 between, without a branch (the signs are coin tosses
        // to the predictor).
        let digit = |v: f64| -> u32 { u32::from(v > t) + u32::from(v >= -t) };
        bins |= 1 << (digit(d.x) * 9 + digit(d.y) * 3 + digit(d.z));
        bins == ALL
    })
}

/// Is particle `j` in the cone along `+axis` (`Some(true)`) or `−axis` (`Some(false)`) at
/// particle `i`, of half-angle `acos(c)`, or in neither (also when it coincides with `i`)?
fn cone_side(p: &Particles, i: usize, j: usize, axis: &Vector3<f64>, c: f64) -> Option<bool> {
    let d = p.x[j] - p.x[i];
    let n = d.norm();
    if !(n > 0.0) {
        return None;
    }
    let cosang = d.dot(axis) / n;
    if cosang >= c {
        Some(true)
    } else if cosang <= -c {
        Some(false)
    } else {
        None
    }
}

/// The particles the rules test: skin particles, and volume particles in the surface band
/// (next to a cell without liquid, that is without codim-0 or skin particles, or at the
/// grid's edge). A cell that only skin fills is liquid too: the volume next to it is not at
/// the surface, and a gap between its particles is no opening to air.
fn candidates(p: &Particles, grid: &Lattice) -> Vec<usize> {
    let near_empty = surface_band(p, grid, 1);
    let member = |i: usize| {
        !p.fixed[i] && p.thickness[i] == 0.0 && matches!(p.codim[i], Codim::Volume | Codim::Sheet)
    };
    (0..p.len())
        .into_par_iter()
        .filter(|&i| member(i) && (p.codim[i] == Codim::Sheet || near_empty(&p.x[i])))
        .collect()
}

/// Is a point within `reach` cells of the surface: its cell, or one of the cells up to
/// `reach` away along each axis, holds no liquid (no codim-0 or skin particle), or lies beyond
/// the grid? (`reach` 1: the band the rules test.)
fn surface_band<'a>(
    p: &Particles,
    grid: &'a Lattice,
    reach: i64,
) -> impl Fn(&Vector3<f64>) -> bool + Sync + 'a {
    let n = grid.n;
    let mut occupied = vec![false; grid.cells()];
    for ((x, c), t) in p.x.iter().zip(&p.codim).zip(&p.thickness) {
        if *c == Codim::Volume || (*c == Codim::Sheet && *t == 0.0) {
            if let Some(q) = grid.cell_of(x) {
                occupied[grid.cell_index(q[0], q[1], q[2])] = true;
            }
        }
    }
    move |x: &Vector3<f64>| -> bool {
        let Some(q) = grid.cell_of(x) else {
            return true;
        };
        for dk in -reach..=reach {
            for dj in -reach..=reach {
                for di in -reach..=reach {
                    let r = [q[0] as i64 + di, q[1] as i64 + dj, q[2] as i64 + dk];
                    if (0..3).any(|a| r[a] < 0 || r[a] >= n[a] as i64) {
                        return true;
                    }
                    if !occupied[grid.cell_index(r[0] as usize, r[1] as usize, r[2] as usize)] {
                        return true;
                    }
                }
            }
        }
        false
    }
}

/// How deep in its liquid (cells along each axis with liquid all around) a skin the grid
/// carries is buried ([`bury_deep_skin`]): just outside the band the rules test. Measured on
/// the weak-tension dam break (FLIP, 32 cells, 2 s; docs/validation.md): at 1, 88% of the skin
/// within two cells of air at the end (73% without the rule) and 315 reversals a step (141
/// without), 89% and 217 when a skin that left the volume within [`REVERSAL_STEPS`] waits; at
/// 2, 77% and 187 — the band moves with the splash, and what it uncovers the rules expose again.
pub const BURIED_DEPTH: i64 = 1;

/// A volume's skin buried in its liquid becomes volume: every skin particle (codim 1, no
/// film thickness, not fixed) with liquid in its cell and every cell up to [`BURIED_DEPTH`]
/// away along each axis, none beyond the grid, becomes codim 0 (normal and area cleared), if
/// `settled(i)` (the stage passes: it did not leave the volume within [`REVERSAL_STEPS`]). Returns how
/// many. For a skin the grid carries as part of the volume
/// ([`crate::step::StepConfig::skin_on_grid`]), where the change moves no mass or momentum:
/// the rules of [`volume_transitions`] leave a skin under a skin as skin (their cones count
/// skin as liquid), and a splash that folds the skin into the liquid left it there — on the
/// weak-tension dam break with FLIP 27% of the skin more than two cells from air at the end.
/// Such a particle is no candidate of rule (a) (not in its band), so it does not flip back
/// until the liquid around it opens.
pub fn bury_deep_skin(
    p: &mut Particles,
    grid: &Lattice,
    settled: impl Fn(usize) -> bool + Sync,
) -> usize {
    let in_band = surface_band(p, grid, BURIED_DEPTH);
    let deep: Vec<usize> = (0..p.len())
        .into_par_iter()
        .filter(|&i| p.is_volume_skin(i) && settled(i) && !in_band(&p.x[i]))
        .collect();
    drop(in_band);
    for &i in &deep {
        p.codim[i] = Codim::Volume;
        p.normal[i] = Vector3::zeros();
        p.area[i] = 0.0;
    }
    deep.len()
}

/// The rule for particle `i` with volume/skin neighbours `nb` within `h`: its new codim and
/// normal, or `None` if it stays.
fn rule(
    p: &Particles,
    i: usize,
    nb: &[usize],
    h: f64,
    merge: f64,
    cover: f64,
    solid: Option<SolidPhi<'_>>,
) -> Option<Change> {
    // Is a skin particle (of index below `below`) closer than `d`?
    let near = |below: usize, d: f64| {
        d > 0.0
            && nb
                .iter()
                .any(|&j| j < below && p.codim[j] == Codim::Sheet && (p.x[j] - p.x[i]).norm() < d)
    };
    if p.codim[i] == Codim::Volume && near(usize::MAX, cover.max(merge)) {
        return None;
    }
    let frame = pca_frame(&p.x[i], &p.x, nb, h);
    let b3 = frame.axis(2);
    let volume_cones = |angle: f64| cones(p, i, nb, &b3, angle, |c| c == Codim::Volume, solid, h);
    match p.codim[i] {
        Codim::Volume => {
            let filled = |c| matches!(c, Codim::Volume | Codim::Sheet);
            let (up, down) = cones(p, i, nb, &b3, FRAC_PI_3, filled, solid, h);
            if up == down {
                return None;
            }
            // Only an exposed particle looks at what holds it up: a solid, or the volume
            // particles in its filled cone (kept for [`supported`]).
            let (wall_up, wall_down) = cones(p, i, &[], &b3, FRAC_PI_3, |_| false, solid, h);
            let on_solid = if up { wall_up } else { wall_down };
            let c = FRAC_PI_3.cos();
            let support = if on_solid {
                Vec::new()
            } else {
                nb.iter()
                    .copied()
                    .filter(|&j| {
                        p.codim[j] == Codim::Volume && cone_side(p, i, j, &b3, c) == Some(up)
                    })
                    .collect()
            };
            Some(Change {
                i,
                codim: Codim::Sheet,
                normal: if up { -b3 } else { b3 },
                merged: false,
                support,
                on_solid,
            })
        }
        _ => {
            let (up, down) = volume_cones(FRAC_PI_4);
            if up && down {
                return Some(Change::to_volume(i, false));
            }
            if near(i, merge) {
                let (up, down) = volume_cones(FRAC_PI_3);
                return (up || down).then(|| Change::to_volume(i, true));
            }
            None
        }
    }
}

/// One particle's new codim and normal.
struct Change {
    i: usize,
    codim: Codim,
    normal: Vector3<f64>,
    /// A skin particle merged into the volume by crowding.
    merged: bool,
    /// For a volume particle exposed by rule (a): the volume particles in its filled cone.
    support: Vec<usize>,
    /// For a volume particle exposed by rule (a): its filled cone enters a solid.
    on_solid: bool,
}

impl Change {
    fn to_volume(i: usize, merged: bool) -> Self {
        Self {
            i,
            codim: Codim::Volume,
            normal: Vector3::zeros(),
            merged,
            support: Vec::new(),
            on_solid: false,
        }
    }
}

/// Of the changes proposed on one state, drop each exposure (0 → 1) that no volume particle
/// stays beneath: rule (a) exposes both faces of liquid two particles thick at once, and a
/// particle becomes skin only where a volume particle that is not itself exposed lies in its
/// filled cone (see the module docs).
fn supported(changes: Vec<Change>, n: usize) -> Vec<Change> {
    let mut exposed = vec![false; n];
    for c in changes.iter().filter(|c| c.codim == Codim::Sheet) {
        exposed[c.i] = true;
    }
    changes
        .into_iter()
        .filter(|c| c.codim != Codim::Sheet || c.on_solid || c.support.iter().any(|&j| !exposed[j]))
        .collect()
}

/// Apply the 0 → 1 and 1 → 0 rules at support `h` (m; the scenes use `h = Δx`) to the
/// volume and skin particles of `p` (films, `thickness > 0`, and fixed particles are left
/// alone), with the skin merged at distance `merge` and covering volume particles within
/// `cover` (m; 0 = off; see the module docs). The rules look at the state before any is
/// applied. `grid` gives the cells for
/// the surface-band test; `solid` the solids' signed distance (m, > 0 outside), which count as
/// filled. New skin particles get the outward normal; buried ones lose theirs.
pub fn volume_transitions(
    p: &mut Particles,
    h: f64,
    merge: f64,
    cover: f64,
    grid: &Lattice,
    solid: Option<SolidPhi<'_>>,
) -> TransitionReport {
    let candidates = candidates(p, grid);
    if candidates.is_empty() {
        return TransitionReport::default();
    }
    // Only volume and skin particles enter the rules: search those alone (`own` maps the
    // search's indices back; ascending, so a cell's neighbours keep their order).
    let own: Vec<usize> = (0..p.len())
        .filter(|&i| matches!(p.codim[i], Codim::Volume | Codim::Sheet))
        .collect();
    let xs: Vec<Vector3<f64>> = own.iter().map(|&i| p.x[i]).collect();
    let search = CellGrid::new(&xs, h);
    let pr: &Particles = p;
    let changes: Vec<Change> = candidates
        .par_iter()
        .map_init(Vec::new, |nb: &mut Vec<usize>, &i| {
            if pr.codim[i] == Codim::Volume && surrounded(&search, &pr.x[i], h) {
                // Both cones filled whatever the frame: the particle stays.
                return None;
            }
            // The rules only test and sum over the neighbours: any order will do.
            search.within_any_order(&pr.x[i], h, nb);
            nb.iter_mut().for_each(|j| *j = own[*j]);
            rule(pr, i, nb, h, merge, cover, solid)
        })
        .flatten()
        .collect();
    let changes = supported(changes, p.len());
    let mut r = TransitionReport::default();
    for c in changes {
        p.codim[c.i] = c.codim;
        p.normal[c.i] = c.normal;
        if c.codim == Codim::Sheet {
            r.to_sheet += 1;
        } else {
            p.area[c.i] = 0.0;
            r.to_volume += 1;
            r.merged += usize::from(c.merged);
        }
    }
    r
}

/// The 1 → 2 rule at support `h` (m) for liquid of density `rho` (kg/m³): every free film
/// particle (codim 1, `thickness > 0`, not fixed, no fixed particle within `h`) whose cones
/// of half-angle π/6 along `±b2` (the frame of its codim-1/2 neighbours within `h`) are
/// filled on one side only becomes a
/// rim particle (see the module docs); `solid` (signed distance, m, > 0 outside) counts as
/// filled. The rule looks at the state before any particle changes. Returns how many changed.
pub fn sheet_edge_transitions(
    p: &mut Particles,
    h: f64,
    rho: f64,
    solid: Option<SolidPhi<'_>>,
) -> usize {
    sheet_edge_transitions_open(p, h, rho, solid, EDGE_OPEN_ANGLE)
}

/// [`sheet_edge_transitions`] asking for an open angle of at least `open_angle` (rad) among
/// the particle's neighbours in its tangent plane besides the one-sided cones (0: the paper's
/// cones alone; `numerics.edge_open_angle`).
pub fn sheet_edge_transitions_open(
    p: &mut Particles,
    h: f64,
    rho: f64,
    solid: Option<SolidPhi<'_>>,
    open_angle: f64,
) -> usize {
    let films: Vec<usize> = (0..p.len()).filter(|&i| p.is_free_film(i)).collect();
    if films.is_empty() || !(h > 0.0) || !(rho > 0.0) {
        return 0;
    }
    let thin = |c: Codim| matches!(c, Codim::Sheet | Codim::Filament);
    // Only codim-1/2 particles enter the cones and the frame: search those alone.
    let own: Vec<usize> = (0..p.len()).filter(|&i| thin(p.codim[i])).collect();
    let xs: Vec<Vector3<f64>> = own.iter().map(|&i| p.x[i]).collect();
    let search = CellGrid::new(&xs, h);
    let pr: &Particles = p;
    let edges: Vec<(usize, Vector3<f64>)> = films
        .par_iter()
        .map_init(
            Default::default,
            |(nb, angles): &mut (Vec<usize>, Vec<f64>), &i| {
                nb.clear();
                search.within(&pr.x[i], h, nb);
                nb.iter_mut().for_each(|j| *j = own[*j]);
                // A lone particle has no edge to speak of (the 2 → 3 rule's business once a rim);
                // a film held by a ring (a fixed particle within `h`) ends on its frame, not free.
                if nb.len() < 3 || nb.iter().any(|&j| pr.fixed[j]) {
                    return None;
                }
                let frame = pca_frame(&pr.x[i], &pr.x, nb, h);
                let (fwd, back) = cones(pr, i, nb, &frame.axis(1), FRAC_PI_6, thin, solid, h);
                if fwd == back {
                    return None;
                }
                let (b1, b2) = (frame.axis(0), frame.axis(1));
                angles.clear();
                angles.extend(nb.iter().filter(|&&j| j != i).map(|&j| {
                    let d = pr.x[j] - pr.x[i];
                    d.dot(&b2).atan2(d.dot(&b1))
                }));
                (crate::reseed::widest_gap(angles) >= open_angle).then_some((i, b1))
            },
        )
        .flatten()
        .collect();
    for &(i, b1) in &edges {
        // `ρ π r_p² l_p = m` with `l_p = √(m/(ρτ))`: `r_p = √(τ l_p / π)` (0 for a massless
        // particle, never 0/0).
        let tau = p.thickness[i];
        let l = (p.m[i] / (rho * tau)).sqrt();
        p.codim[i] = Codim::Filament;
        p.normal[i] = b1;
        p.r[i] = (tau * l / PI).sqrt();
        p.thickness[i] = 0.0;
    }
    edges.len()
}

/// A rim gathers the film it reaches and closes into one tube (paper App. D: the rim is the
/// film's edge; the Taylor–Culick speed `√(2σ/(ρτ))` is the momentum balance of a rim that
/// takes up the film it sweeps, an inelastic merge). Two rules, one edit:
///
/// - **across the rim**: the 1 → 2 rule turns a band of the edge into rim together (a few
///   particles across), and a band is no tube: each of its rows would carry the rim's whole
///   tension. Of two free rim particles closer than `h/2` whose offset makes an angle of more
///   than π/3 with the tangent of the heavier (side by side rather than along the rim), the
///   lighter goes into the heavier (ties: into the lower index), heaviest first, each particle
///   gathering or gathered once per call;
/// - **film into rim**: every free film particle (codim 1, `thickness > 0`, not fixed) closer
///   to a free rim particle than `reach` (default [`REACH`]) times its own patch length
///   `l_p = √(m/(ρτ))` (its spacing in the film) goes into the nearest one (or into whatever
///   that one goes into).
///
/// Each gathering rim particle keeps its position (a move to the centre of mass shifts the
/// rim's front by the gathered offset at every step, a speed no particle has:
/// docs/validation.md) and its radius grows as `√m` at its own length (`ρ π r_p² l_p = m`).
/// The returned removals hand the gathered particles' mass and momentum to their rim particle
/// ([`Particles::edit`] sums them, so mass and momentum are exact; the centre of mass moves by
/// at most the reach); the caller applies them.
///
/// Without this the rim's particles, pulled by the rim tension `2σ l_p` alone, overtake the
/// film instead of gathering it (measured on a disc film, τ = 0.1 mm, σ = 0.03 N/m: rim at 1.7
/// times the Culick speed, docs/validation.md).
pub fn rim_accretion(
    p: &mut Particles,
    h: f64,
    rho: f64,
    reach: f64,
) -> Vec<crate::particles::Removal> {
    let rims: Vec<usize> = (0..p.len())
        .filter(|&i| p.codim[i] == Codim::Filament && !p.fixed[i])
        .collect();
    if rims.is_empty() || !(rho > 0.0) || !(h > 0.0) {
        return Vec::new();
    }
    let xs: Vec<Vector3<f64>> = rims.iter().map(|&i| p.x[i]).collect();
    let search = CellGrid::new(&xs, h);
    let into = close_rim(p, &rims, &xs, &search, 0.5 * h);
    let mut taken: Vec<(usize, usize)> = into.iter().map(|(&i, &j)| (i, j)).collect();
    taken.extend(
        gather_film(p, &rims, &xs, &search, rho, reach)
            .into_iter()
            .map(|(i, j)| (i, *into.get(&j).unwrap_or(&j))),
    );
    // Each rim particle's gathering: mass, first moment.
    let mut gathered: std::collections::BTreeMap<usize, (f64, Vector3<f64>)> = Default::default();
    for &(i, j) in &taken {
        let e = gathered.entry(j).or_insert((0.0, Vector3::zeros()));
        e.0 += p.m[i];
        e.1 += p.x[i] * p.m[i];
    }
    for (&j, &(dm, dx)) in &gathered {
        let m = p.m[j];
        if !(m > 0.0) || !(dm > 0.0) {
            continue;
        }
        let _ = dx;
        p.r[j] *= ((m + dm) / m).sqrt();
    }
    taken.sort_unstable();
    taken
        .into_iter()
        .map(|(index, j)| crate::particles::Removal {
            index,
            heirs: vec![(j, 1.0)],
        })
        .collect()
}

/// The share of a film particle's patch length `l_p` within which a rim takes it up, by
/// default (`numerics.rim_reach`; its cost and accuracy: docs/accuracy/transitions.md).
pub const REACH: f64 = 0.75;

/// The rule across the rim of [`rim_accretion`]: `gathered → gatherer` (particle indices).
fn close_rim(
    p: &Particles,
    rims: &[usize],
    xs: &[Vector3<f64>],
    search: &CellGrid,
    reach: f64,
) -> std::collections::BTreeMap<usize, usize> {
    let mut order: Vec<usize> = (0..rims.len()).collect();
    order.sort_by(|&a, &b| p.m[rims[b]].total_cmp(&p.m[rims[a]]).then(a.cmp(&b)));
    let mut done = vec![false; rims.len()];
    let mut into = std::collections::BTreeMap::new();
    let mut nb = Vec::new();
    for &k in &order {
        if done[k] {
            continue;
        }
        done[k] = true;
        let t = p.normal[rims[k]];
        search.within(&xs[k], reach, &mut nb);
        for &j in &nb {
            let d = xs[j] - xs[k];
            let across = d.dot(&t).abs() < 0.5 * d.norm();
            if !done[j] && across {
                done[j] = true;
                into.insert(rims[j], rims[k]);
            }
        }
    }
    into
}

/// The film rule of [`rim_accretion`]: `(film particle, nearest rim particle)`.
fn gather_film(
    p: &Particles,
    rims: &[usize],
    xs: &[Vector3<f64>],
    search: &CellGrid,
    rho: f64,
    share: f64,
) -> Vec<(usize, usize)> {
    let reach = |i: usize| share * (p.m[i] / (rho * p.thickness[i])).sqrt();
    let films: Vec<usize> = (0..p.len())
        .filter(|&i| p.is_free_film(i))
        .filter(|&i| reach(i).is_finite() && reach(i) > 0.0)
        .collect();
    films
        .par_iter()
        .map_init(Vec::new, |nb: &mut Vec<usize>, &i| {
            search.within(&p.x[i], reach(i), nb);
            nb.iter()
                .copied()
                .min_by(|&a, &b| {
                    let (da, db) = ((xs[a] - p.x[i]).norm(), (xs[b] - p.x[i]).norm());
                    da.total_cmp(&db).then(a.cmp(&b))
                })
                .map(|k| (i, rims[k]))
        })
        .flatten()
        .collect()
}

/// The 2 → 3 rule at support `h` (m): every free filament particle with no other filament
/// particle (fixed ones included) closer than `h` becomes a droplet, losing its tangent and
/// area (its mass, radius and velocity stay). Returns how many changed.
pub fn filament_transitions(p: &mut Particles, h: f64) -> usize {
    let fil: Vec<usize> = p.indices_of(Codim::Filament);
    if fil.is_empty() || !(h > 0.0) {
        return 0;
    }
    let xs: Vec<Vector3<f64>> = fil.iter().map(|&i| p.x[i]).collect();
    let search = CellGrid::new(&xs, h);
    let lonely: Vec<usize> = (0..fil.len())
        .into_par_iter()
        .map_init(Vec::new, |nb: &mut Vec<usize>, k| {
            search.within(&xs[k], h, nb);
            (!p.fixed[fil[k]] && nb.iter().all(|&j| j == k)).then_some(fil[k])
        })
        .flatten()
        .collect();
    for &i in &lonely {
        p.codim[i] = Codim::Droplet;
        p.normal[i] = Vector3::zeros();
        p.area[i] = 0.0;
    }
    lonely.len()
}

/// A free filament piece that has drawn itself into a ball becomes one droplet (2 → 3; a rule
/// of ours, the paper is silent). Pieces: the free filament particles
/// ([`crate::forces::filament::free_filaments`]) joined by links shorter than `h` (m). A piece
/// of `n ≥ 2` particles of total mass `M` whose tubes all lie within the radius
/// `R = (3M/(4πρ))^(1/3)` of a ball of its mass (ρ in kg/m³) around its centre of mass
/// (`|x_p − c| + l_p/2 ≤ R`, `l_p` as in [`crate::forces::filament`]) is a drop, not a tube
/// (two particles of a straight rim one spacing apart are not: their tubes reach past it): its heaviest particle (the lowest index of equals) moves to the centre
/// of mass, takes the radius `R` and becomes a droplet, and the returned removals hand it the
/// others' mass and momentum (mass, momentum and the centre of mass exact). Without this a
/// pinched-off piece stays a cluster of codim-2 particles at a spacing far below the
/// support, which no 2 → 3 rule (no filament neighbour within `h`) ever turns into a droplet.
pub fn filament_pieces_to_droplets(
    p: &mut Particles,
    h: f64,
    rho: f64,
) -> Vec<crate::particles::Removal> {
    let free = crate::forces::filament::free_filaments(p, h);
    if free.len() < 2 || !(rho > 0.0) {
        return Vec::new();
    }
    let xs: Vec<Vector3<f64>> = free.iter().map(|&i| p.x[i]).collect();
    let length = crate::forces::filament::tube_lengths(p, &free, h);
    let search = CellGrid::new(&xs, h);
    // Union–find over links shorter than h.
    let mut parent: Vec<usize> = (0..free.len()).collect();
    fn root(parent: &mut [usize], mut a: usize) -> usize {
        while parent[a] != a {
            parent[a] = parent[parent[a]];
            a = parent[a];
        }
        a
    }
    let mut nb = Vec::new();
    for a in 0..free.len() {
        nb.clear();
        search.within(&xs[a], h, &mut nb);
        for &b in &nb {
            let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
            if ra != rb {
                parent[ra.max(rb)] = ra.min(rb);
            }
        }
    }
    let mut pieces: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for a in 0..free.len() {
        let r = root(&mut parent, a);
        pieces.entry(r).or_default().push(a);
    }
    let mut out = Vec::new();
    for piece in pieces.values().filter(|v| v.len() >= 2) {
        let mass: f64 = piece.iter().map(|&a| p.m[free[a]]).sum();
        if !(mass > 0.0) {
            continue;
        }
        let c = piece
            .iter()
            .map(|&a| p.m[free[a]] * xs[a])
            .sum::<Vector3<f64>>()
            / mass;
        let ball = (3.0 * mass / (4.0 * std::f64::consts::PI * rho)).cbrt();
        if piece
            .iter()
            .any(|&a| (xs[a] - c).norm() + 0.5 * length[a] > ball)
        {
            continue;
        }
        let heir = piece
            .iter()
            .map(|&a| free[a])
            .max_by(|&i, &j| p.m[i].total_cmp(&p.m[j]).then(j.cmp(&i)))
            .unwrap_or(free[piece[0]]);
        p.x[heir] = c;
        p.r[heir] = ball;
        p.codim[heir] = Codim::Droplet;
        p.normal[heir] = Vector3::zeros();
        p.area[heir] = 0.0;
        out.extend(
            piece
                .iter()
                .map(|&a| free[a])
                .filter(|&i| i != heir)
                .map(|index| crate::particles::Removal {
                    index,
                    heirs: vec![(heir, 1.0)],
                }),
        );
    }
    out.sort_unstable_by_key(|r| r.index);
    out
}

/// A particle's last codimension change.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CodimChange {
    /// The codimension it left.
    pub from: Codim,
    /// The step it changed in.
    pub step: u64,
}

/// A particle that changes back to the codimension it left at most this many steps before is
/// a reversal (`transitions.reversals` in `stats.jsonl`): a flicker, unless something physical
/// happened in between.
pub const REVERSAL_STEPS: u64 = 10;

/// Record this step's codimension changes (`start[i]` → `now[i]`, step `step`) in `changes`
/// (one entry per particle, grown with `None` for new ones) and return the reversals: the
/// particles that went back to the codimension they had left at most [`REVERSAL_STEPS`]
/// steps before.
///
/// # Panics
/// If `start` and `now` differ in length (a programming error).
pub fn record_codim_changes(
    changes: &mut Vec<Option<CodimChange>>,
    start: &[Codim],
    now: &[Codim],
    step: u64,
) -> usize {
    assert_eq!(start.len(), now.len(), "one start codim per particle");
    changes.resize(now.len(), None);
    let mut reversals = 0;
    for (i, (&from, &to)) in start.iter().zip(now).enumerate() {
        if from == to {
            continue;
        }
        if let Some(last) = changes[i] {
            if last.from == to && step.saturating_sub(last.step) <= REVERSAL_STEPS {
                reversals += 1;
            }
        }
        changes[i] = Some(CodimChange { from, step });
    }
    reversals
}

/// A droplet that touches the volume or a sheet merges back into it (3 → 0/1; the paper has
/// droplets fly ballistically, its §8 has no rule back). A free droplet (codim 3, not fixed)
/// whose distance to a codim-0 or codim-1 particle is at most the sum of their radii goes
/// into the nearest such particle: its mass and momentum through the returned removals (mass
/// and momentum exact); a film heir's thickness grows with its mass at its area
/// (`τ ← τ (m + m_d)/m`), so its patch holds the liquid it took. Droplets do not merge with
/// filaments or with each other here: a drop balled up from a filament piece lies closer than
/// the sum of radii to its neighbouring pieces (radius capped at `2h` against a support `h`)
/// and would be pulled back at once. `h` (m) bounds the search (at least `2h` is searched).
pub fn droplet_merging(p: &mut Particles, h: f64) -> Vec<crate::particles::Removal> {
    let drops: Vec<usize> = p
        .indices_of(Codim::Droplet)
        .into_iter()
        .filter(|&i| !p.fixed[i])
        .collect();
    if drops.is_empty() || !(h > 0.0) {
        return Vec::new();
    }
    let targets: Vec<usize> = (0..p.len())
        .filter(|&i| matches!(p.codim[i], Codim::Volume | Codim::Sheet) && p.m[i] > 0.0)
        .collect();
    if targets.is_empty() {
        return Vec::new();
    }
    let xs: Vec<Vector3<f64>> = targets.iter().map(|&i| p.x[i]).collect();
    let r_max = targets.iter().map(|&i| p.r[i]).fold(0.0, f64::max);
    let search = CellGrid::new(&xs, h);
    let mut out = Vec::new();
    let mut nb = Vec::new();
    let mut gained: std::collections::BTreeMap<usize, f64> = Default::default();
    for &d in &drops {
        let reach = (p.r[d] + r_max).max(2.0 * h);
        nb.clear();
        search.within(&p.x[d], reach, &mut nb);
        let hit = nb
            .iter()
            .map(|&k| (targets[k], (xs[k] - p.x[d]).norm()))
            .filter(|&(j, dist)| dist <= p.r[d] + p.r[j])
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        if let Some((j, _)) = hit {
            *gained.entry(j).or_default() += p.m[d];
            out.push(crate::particles::Removal {
                index: d,
                heirs: vec![(j, 1.0)],
            });
        }
    }
    for (&j, &dm) in &gained {
        if p.codim[j] == Codim::Sheet && p.thickness[j] > 0.0 {
            p.thickness[j] *= (p.m[j] + dm) / p.m[j];
        }
    }
    out
}

/// A skin that no volume is left under becomes free film (a rule of ours; the paper gives
/// every sheet particle its own velocity and needs no hand-over): a volume skin particle
/// (codim 1, thickness 0, not fixed) with no codim-0 particle within `reach` (m) bounds no
/// liquid it could follow; from now on it moves with its own solved velocity and carries its
/// tension as a film. Its mass, velocity and position stay (mass and momentum exact); its
/// thickness becomes `m / (ρ S)` of its one-sided area `S` (or `(m/ρ)^{1/3}` without one),
/// which the forces stage then keeps as `τ = 2m/(ρS)` of its doubled area. Nothing turns a
/// film back into skin here, so the release cannot flicker. Returns how many were released.
///
/// `source`, where given, is liquid that is not yet particles (a jet's nozzle while it
/// emits, `φ < 0` inside): a skin within `reach` of it is not released (a jet's first layer
/// has only its nozzle behind it and would otherwise leave as a film disc).
///
/// Measured at `reach = h` (docs/accuracy/transitions.md): it releases nothing in the droplet
/// collision (300 steps) and the droplet on a plane (100 steps) at 32³, while the sheet of two
/// colliding jets leaves a fifth of its skin farther than `h` from any volume particle.
pub fn skin_release(
    p: &mut Particles,
    reach: f64,
    density: f64,
    source: Option<SolidPhi<'_>>,
) -> usize {
    if !(reach > 0.0) {
        return 0;
    }
    let skins: Vec<usize> = (0..p.len())
        .filter(|&i| p.is_volume_skin(i) && source.is_none_or(|f| f(&p.x[i]) >= reach))
        .collect();
    if skins.is_empty() {
        return 0;
    }
    let free = by_volume_within(p, skins, reach, false);
    for &i in &free {
        let m = p.m[i].max(0.0);
        let tau = if p.area[i] > 0.0 {
            m / (density * p.area[i])
        } else {
            (m / density).cbrt()
        };
        // A massless skin keeps a token thickness: it must read as film.
        p.thickness[i] = if tau > 0.0 && tau.is_finite() {
            tau
        } else {
            f64::MIN_POSITIVE
        };
    }
    free.len()
}

/// Of the particles `of`, those that have a codim-0 particle within `reach` (m) (`near`), or
/// those that have none (`!near`), in their order.
fn by_volume_within(p: &Particles, of: Vec<usize>, reach: f64, near: bool) -> Vec<usize> {
    let volume: Vec<Vector3<f64>> = (0..p.len())
        .filter(|&i| p.codim[i] == Codim::Volume)
        .map(|i| p.x[i])
        .collect();
    if volume.is_empty() {
        return if near { Vec::new() } else { of };
    }
    let search = CellGrid::new(&volume, reach);
    of.into_par_iter()
        .map_init(Vec::new, |nb: &mut Vec<usize>, i| {
            nb.clear();
            search.within(&p.x[i], reach, nb);
            (nb.is_empty() != near).then_some(i)
        })
        .flatten()
        .collect()
}

/// The share of the release's reach within which a free film meeting the volume becomes its
/// skin again ([`film_capture`]): half, so that a captured particle (a codim-0 particle closer
/// than `reach / 2`) is not released until the volume has moved twice as far away.
pub const CAPTURE_SHARE: f64 = 0.5;

/// A free film that meets a volume becomes its skin (the other side of [`skin_release`], a
/// rule of ours: the paper keeps every sheet particle's own velocity): a free film particle
/// (codim 1, thickness > 0, not fixed) with a codim-0 particle within `reach` (m) lies on the
/// volume's surface or inside it, so it bounds that liquid, follows the grid and takes the
/// volume's rules from now on; its thickness becomes 0, its mass, velocity and position stay
/// (mass and momentum exact). A sheet that falls back onto its volume, or a drop that lands
/// on a film, so joins the liquid instead of passing through it. With the release on, the
/// stage uses `reach = CAPTURE_SHARE ×` the release's, so nothing flickers between the two.
/// Returns how many were captured.
pub fn film_capture(p: &mut Particles, reach: f64) -> usize {
    if !(reach > 0.0) {
        return 0;
    }
    let films: Vec<usize> = (0..p.len()).filter(|&i| p.is_free_film(i)).collect();
    if films.is_empty() {
        return 0;
    }
    let met = by_volume_within(p, films, reach, true);
    for &i in &met {
        p.thickness[i] = 0.0;
    }
    met.len()
}

/// Rule (b) of 0 → 1 at support `h` (m), threshold `thin` (m; paper §8: "the volume becomes
/// sufficiently thin"): a volume particle whose two cones of half-angle π/3 and radius `h`
/// along `±b3` (the weighted-PCA frame of its codim-0/1 neighbours within `h`, whose `b3` is
/// across a slab) both hold skin particles, with a pair from the two sets closer than `thin`
/// whose outward normals are more than 2π/3 apart (two faces of one sheet of liquid: at a
/// volume's edge or corner `b3` can lie along the surface and both cones hold the same skin),
/// lies in liquid thinner than `thin`: it becomes film (codim 1) of thickness `d`, the
/// smallest distance between the two sets, normal `b3`, and so do the skin particles of both
/// cones (a volume's skin bounds liquid that is now a film; their thickness `d` marks them
/// film, and the forces stage then sets every film particle's `τ = 2m/(ρS)` from its mass and
/// area, so the layers' thicknesses add up to the slab's). Mass, momentum and positions stay.
/// Returns how many particles became film.
pub fn thin_volume_transitions(p: &mut Particles, h: f64, thin: f64) -> usize {
    if !(h > 0.0 && thin > 0.0) {
        return 0;
    }
    let vol: Vec<usize> = (0..p.len())
        .filter(|&i| p.codim[i] == Codim::Volume && !p.fixed[i])
        .collect();
    if vol.is_empty() {
        return 0;
    }
    let search = CellGrid::new(&p.x, h);
    let pr: &Particles = p;
    let cos = FRAC_PI_3.cos();
    let hits: Vec<(usize, f64, Vector3<f64>, Vec<usize>)> = vol
        .par_iter()
        .map_init(Vec::new, |nb: &mut Vec<usize>, &i| {
            nb.clear();
            search.within(&pr.x[i], h, nb);
            nb.retain(|&j| matches!(pr.codim[j], Codim::Volume | Codim::Sheet));
            if nb.len() < 4 {
                return None;
            }
            let b3 = pca_frame(&pr.x[i], &pr.x, nb, h).axis(2);
            let (mut up, mut down) = (Vec::new(), Vec::new());
            for &j in nb.iter().filter(|&&j| pr.codim[j] == Codim::Sheet) {
                match cone_side(pr, i, j, &b3, cos) {
                    Some(true) => up.push(j),
                    Some(false) => down.push(j),
                    None => {}
                }
            }
            // Two skins facing away from each other (outward normals more than 2π/3 apart):
            // at a volume's edge or corner both cones can hold the same skin.
            let d = up
                .iter()
                .flat_map(|&a| down.iter().map(move |&b| (a, b)))
                .filter(|&(a, b)| pr.normal[a].dot(&pr.normal[b]) < -0.5)
                .map(|(a, b)| (pr.x[a] - pr.x[b]).norm())
                .fold(f64::INFINITY, f64::min);
            (d < thin).then(|| {
                up.extend(down);
                (i, d, b3, up)
            })
        })
        .flatten()
        .collect();
    let mut changed = std::collections::BTreeSet::new();
    for (i, d, b3, skins) in &hits {
        for &j in std::iter::once(i).chain(skins) {
            if changed.insert(j) {
                p.codim[j] = Codim::Sheet;
                p.thickness[j] = *d;
                if p.normal[j].norm_squared() < 0.5 {
                    p.normal[j] = *b3;
                }
            } else {
                p.thickness[j] = p.thickness[j].min(*d);
            }
        }
    }
    changed.len()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Both cones of half-angle π/3 along `±b` hold one of the points `ys` (seen from 0)?
    fn both_cones(ys: &[Vector3<f64>], b: &Vector3<f64>) -> (bool, bool) {
        let c = FRAC_PI_3.cos();
        let side = |s: f64| {
            ys.iter()
                .any(|y| y.norm() > 0.0 && s * y.dot(b) / y.norm() >= c)
        };
        (side(1.0), side(-1.0))
    }

    fn unit(a: f64, b: f64) -> Vector3<f64> {
        let (z, phi) = (2.0 * a - 1.0, 2.0 * PI * b);
        let r = (1.0 - z * z).max(0.0).sqrt();
        Vector3::new(r * phi.cos(), r * phi.sin(), z)
    }

    /// The bin of [`surrounded`] a direction `u` falls in (-1, 0, 1 per axis).
    fn bin_of(u: &Vector3<f64>) -> [i32; 3] {
        let t = BIN_T * u.norm();
        [u.x, u.y, u.z].map(|v| i32::from(v > t) - i32::from(v < -t))
    }

    /// 20,000 directions spread evenly over the sphere (a Fibonacci lattice, about 1.4°
    /// apart), sorted into the 26 bins.
    fn bins_of_the_sphere() -> Vec<Vec<Vector3<f64>>> {
        let n = 20_000;
        let mut bins = vec![Vec::new(); 27];
        for i in 0..n {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let phi = PI * (3.0 - 5f64.sqrt()) * i as f64;
            let r = (1.0 - z * z).sqrt();
            let u = Vector3::new(r * phi.cos(), r * phi.sin(), z);
            let b = bin_of(&u);
            bins[((b[0] + 1) * 9 + (b[1] + 1) * 3 + b[2] + 1) as usize].push(u);
        }
        bins
    }

    /// The axes tried: `random` ones, the coordinate and diagonal axes, and the measured
    /// worst axis of the bins in all its symmetric placements.
    fn axes_to_try(random: &[(f64, f64)]) -> Vec<Vector3<f64>> {
        let mut tried: Vec<Vector3<f64>> = random.iter().map(|&(a, b)| unit(a, b)).collect();
        let w = [0.9494890566394594, 0.2984877996931523, 0.0968275];
        for s in 0..8 {
            let sg = |k: usize| if s >> k & 1 == 1 { -1.0 } else { 1.0 };
            for p in [
                [0, 1, 2],
                [0, 2, 1],
                [1, 0, 2],
                [1, 2, 0],
                [2, 0, 1],
                [2, 1, 0],
            ] {
                let b = Vector3::new(sg(0) * w[p[0]], sg(1) * w[p[1]], sg(2) * w[p[2]]);
                tried.push(b.normalize());
            }
            tried.push(Vector3::new(sg(0), sg(1), sg(2)).normalize());
        }
        tried.extend([Vector3::x(), Vector3::y(), Vector3::z()]);
        tried
    }

    /// The claim behind [`surrounded`], against the worst neighbourhood for each axis: for
    /// every axis tried, the neighbours placed one per bin each at the direction of its bin
    /// most nearly perpendicular to the axis (the hardest for both cones) are called
    /// surrounded and do fill both cones of half-angle π/3 along the axis; and neighbours
    /// kept out of the cone along the axis, as close to it as each bin allows, are not
    /// called surrounded.
    #[test]
    fn a_surrounded_particle_has_both_cones_filled_along_every_axis() {
        let bins = bins_of_the_sphere();
        let random: Vec<(f64, f64)> = (0..400)
            .map(|k| ((k as f64 * 0.618_034) % 1.0, (k as f64 * 0.414_214) % 1.0))
            .collect();
        let (h, x) = (0.01, Vector3::new(0.3, 0.2, 0.1));
        for b in axes_to_try(&random) {
            let mut ys = vec![Vector3::zeros()];
            for (k, bin) in bins.iter().enumerate() {
                if k == 13 {
                    continue;
                }
                let worst = bin
                    .iter()
                    .min_by(|u, v| u.dot(&b).abs().total_cmp(&v.dot(&b).abs()))
                    .expect("every bin holds directions");
                ys.push(worst * (0.5 * h));
            }
            let pts: Vec<Vector3<f64>> = ys.iter().map(|y| x + y).collect();
            assert!(surrounded(&CellGrid::new(&pts, h), &x, h), "axis {b:?}");
            assert_eq!(both_cones(&ys, &b), (true, true), "axis {b:?}");
            // The other way, an exposed particle: each bin's direction farthest from `b`,
            // kept only outside the cone along `b`. Some bin lies wholly inside the cone, so
            // it is empty, and the particle is not called surrounded.
            let mut ys = vec![Vector3::zeros()];
            for (k, bin) in bins.iter().enumerate() {
                let far = bin.iter().min_by(|u, v| u.dot(&b).total_cmp(&v.dot(&b)));
                if let Some(u) = far.filter(|u| k != 13 && u.dot(&b) < FRAC_PI_3.cos()) {
                    ys.push(u * (0.5 * h));
                }
            }
            let pts: Vec<Vector3<f64>> = ys.iter().map(|y| x + y).collect();
            assert!(
                !surrounded(&CellGrid::new(&pts, h), &x, h),
                "exposed along {b:?}"
            );
        }
    }

    proptest! {
        /// A neighbourhood with directions in every bin (drawn at random within each,
        /// at random distances, plus `extra` anywhere) is called surrounded; with the cap of
        /// half-angle π/3 about a random axis emptied (an exposed particle) it is not.
        #[test]
        fn a_particle_with_an_empty_cone_is_not_surrounded(
            picks in prop::collection::vec((any::<prop::sample::Index>(), 0.05f64..0.99), 26),
            extra in prop::collection::vec((0.0f64..1.0, 0.0f64..1.0, 0.05f64..0.99), 0..40),
            cap in (0.0f64..1.0, 0.0f64..1.0),
        ) {
            let bins = bins_of_the_sphere();
            let (h, x) = (0.01, Vector3::new(0.3, 0.2, 0.1));
            let mut ys = vec![Vector3::zeros()];
            let others = bins.iter().enumerate().filter(|(k, _)| *k != 13);
            for ((_, bin), (i, r)) in others.zip(&picks) {
                ys.push(*i.get(bin) * (r * h));
            }
            ys.extend(extra.iter().map(|&(a, b, r)| unit(a, b) * (r * h)));
            let pts: Vec<Vector3<f64>> = ys.iter().map(|y| x + y).collect();
            prop_assert!(surrounded(&CellGrid::new(&pts, h), &x, h));
            let n = unit(cap.0, cap.1);
            let pts: Vec<Vector3<f64>> = ys
                .iter()
                .filter(|y| y.norm() == 0.0 || y.dot(&n) / y.norm() < FRAC_PI_3.cos())
                .map(|y| x + y)
                .collect();
            prop_assert!(!surrounded(&CellGrid::new(&pts, h), &x, h));
        }
    }

    /// Neighbours in every direction, on a lattice about the particle (spacing h/4, as a
    /// volume at sampling 4): surrounded; the same with the layer above removed (a flat
    /// surface with no skin): not; nor a particle whose neighbours all coincide with it.
    #[test]
    fn a_lattice_interior_is_surrounded_and_its_top_is_not() {
        let h = 1.0;
        let mut pts = Vec::new();
        for i in -4i32..=4 {
            for j in -4i32..=4 {
                for k in -4i32..=4 {
                    pts.push(
                        Vector3::new(i as f64, j as f64, k as f64) * 0.25 + Vector3::repeat(10.05),
                    );
                }
            }
        }
        let x = Vector3::repeat(10.05);
        assert!(surrounded(&CellGrid::new(&pts, h), &x, h));
        let below: Vec<Vector3<f64>> = pts.iter().copied().filter(|p| p.z <= x.z).collect();
        assert!(!surrounded(&CellGrid::new(&below, h), &x, h));
        // Coincident neighbours carry no direction: not surrounded (the rule then decides).
        assert!(!surrounded(&CellGrid::new(&vec![x; 50], h), &x, h));
    }
}
