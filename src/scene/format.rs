//! The scene file format (TOML, every table closed to unknown fields). Units are SI: m, s,
//! kg, N/m, Pa·s. `docs/scene-format.md` documents every field; the defaults live here, in
//! the `default_*` functions, and nowhere else.

use crate::grid::viscosity::ViscosityForm;
use crate::mls::BasisKind;
use crate::solver::SolverSpec;
use serde::{Deserialize, Serialize};

/// A whole scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Short name (used in logs and output metadata).
    pub name: String,
    /// One line on what the scene shows.
    #[serde(default)]
    pub description: String,
    /// Where the scene comes from (e.g. "paper Table 1, App. E").
    #[serde(default)]
    pub source: String,
    /// The simulation box and its grid.
    pub domain: Domain,
    /// Time stepping and output rate.
    pub time: Time,
    /// Material constants.
    #[serde(default)]
    pub fluid: Fluid,
    /// The physics this scene enables; everything else is neither built nor run.
    #[serde(default)]
    pub effects: Vec<Effect>,
    /// Numerical choices.
    #[serde(default)]
    pub numerics: Numerics,
    /// Output options.
    #[serde(default)]
    pub output: Output,
    /// Where liquid comes from.
    #[serde(default, rename = "emitter")]
    pub emitters: Vec<Emitter>,
    /// Static solids inside the domain (the domain's own walls are always solid).
    #[serde(default, rename = "solid")]
    pub solids: Vec<Solid>,
}

/// The simulation box. Give exactly one of `cell_size` and `resolution`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Lower corner (m).
    pub min: [f64; 3],
    /// Upper corner (m).
    pub max: [f64; 3],
    /// Grid cell edge Δx (m); the box is rounded up to whole cells.
    pub cell_size: Option<f64>,
    /// Cells along the longest axis (Δx = longest edge / resolution).
    pub resolution: Option<usize>,
    /// Faces of the box that liquid may leave by (`"x-"`, `"x+"`, `"y-"`, …): a particle in
    /// the grid's last cell layer at such a face is removed, its mass counted in
    /// `stats.jsonl` (`outflow`). Default: none (the box is closed).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outflow: Vec<BoxFace>,
}

impl Domain {
    /// Which faces of the box are closed walls, `[axis][upper]` (every face not listed in
    /// `outflow`).
    pub fn closed_faces(&self) -> [[bool; 2]; 3] {
        let mut closed = [[true; 2]; 3];
        for f in &self.outflow {
            let (a, upper) = f.axis();
            closed[a][usize::from(upper)] = false;
        }
        closed
    }
}

/// A face of the simulation box.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub enum BoxFace {
    /// The face at `min.x`.
    #[serde(rename = "x-")]
    XMin,
    /// The face at `max.x`.
    #[serde(rename = "x+")]
    XMax,
    /// The face at `min.y`.
    #[serde(rename = "y-")]
    YMin,
    /// The face at `max.y`.
    #[serde(rename = "y+")]
    YMax,
    /// The face at `min.z`.
    #[serde(rename = "z-")]
    ZMin,
    /// The face at `max.z`.
    #[serde(rename = "z+")]
    ZMax,
}

impl BoxFace {
    /// Its axis (0, 1, 2) and whether it is the upper face.
    pub fn axis(self) -> (usize, bool) {
        match self {
            BoxFace::XMin => (0, false),
            BoxFace::XMax => (0, true),
            BoxFace::YMin => (1, false),
            BoxFace::YMax => (1, true),
            BoxFace::ZMin => (2, false),
            BoxFace::ZMax => (2, true),
        }
    }
}

/// Time stepping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Time {
    /// Time step Δt (s).
    pub dt: f64,
    /// Simulated duration (s).
    pub duration: f64,
    /// Output frames per simulated second; a frame is written every
    /// `round(1 / (frame_rate Δt))` steps (at least 1).
    #[serde(default = "default_frame_rate")]
    pub frame_rate: f64,
}

/// Material constants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fluid {
    /// Density ρ (kg/m³).
    #[serde(default = "default_density")]
    pub density: f64,
    /// Surface tension σ (N/m); required when `surface-tension` is enabled.
    pub surface_tension: Option<f64>,
    /// Dynamic viscosity μ (Pa·s); required when `viscosity` is enabled.
    pub viscosity: Option<f64>,
    /// Gravity (m/s²), used when `gravity` is enabled. Written out only where it is not the
    /// default, so a scene without `gravity` reads back as it was written (a scene that sets
    /// this field without listing the effect is refused).
    #[serde(
        default = "default_gravity",
        skip_serializing_if = "is_default_gravity"
    )]
    pub gravity: [f64; 3],
    /// Wind velocity (m/s), used when `wind` is enabled.
    pub wind: Option<[f64; 3]>,
    /// Ambient (outside) pressure `p_a` (Pa) for `enclosed-gas`. Default 101,325.
    #[serde(default = "default_ambient_pressure")]
    pub ambient_pressure: f64,
    /// Air density (kg/m³) for the wind's pressure on films. Default 1.2.
    #[serde(default = "default_air_density")]
    pub air_density: f64,
    /// A saw-tooth of the yaw angle on the rim tension (the fluid polygon), with
    /// `rim-tension`. Default none.
    #[serde(default)]
    pub rim_modulation: Option<RimModulation>,
}

/// The rim tension multiplied by a periodic saw-tooth of the yaw angle `θ` of a rim
/// particle's position about an axis (paper §10.2, the fluid polygon):
/// `1 + amplitude · (2 frac(corners θ / 2π) − 1)`, so the rim retracts fastest just before
/// each of the `corners` jumps and the sheet's outline takes that many corners.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RimModulation {
    /// Periods over a turn: the polygon's corners (≥ 2).
    pub corners: usize,
    /// Relative amplitude, in [0, 1) (the tension stays positive).
    pub amplitude: f64,
    /// A point on the axis (m).
    pub center: [f64; 3],
    /// The axis the yaw is measured about (≠ 0). Default +y.
    #[serde(default = "default_modulation_axis")]
    pub axis: [f64; 3],
    /// Modulate the surface tension `σ S L x` of the skins, sheets and filaments by the same
    /// saw-tooth as well: a sheet whose edge is volume (a Savart sheet a few cells thick at
    /// its edge) has no rim particle for the rim tension to act on. Default false.
    #[serde(default)]
    pub surface: bool,
}

fn default_modulation_axis() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}

impl Default for Fluid {
    fn default() -> Self {
        Self {
            density: default_density(),
            surface_tension: None,
            viscosity: None,
            gravity: default_gravity(),
            wind: None,
            ambient_pressure: default_ambient_pressure(),
            air_density: default_air_density(),
            rim_modulation: None,
        }
    }
}

/// A piece of physics a scene can enable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Effect {
    /// Body force `fluid.gravity`.
    Gravity,
    /// Viscosity `fluid.viscosity`: on the grid, and MLS viscosity on codim-1/2 particles
    /// when surface tension is on (paper §5, eq. 13).
    Viscosity,
    /// Semi-implicit surface tension on codim-1/2 particles (paper §6).
    SurfaceTension,
    /// Explicit rim tension on sheet boundaries (paper §6).
    RimTension,
    /// Explicit bud tension on filament ends (paper §6).
    BudTension,
    /// A free filament's capillary pressure along it and its radius from its mass and length
    /// (ours: [`crate::forces::filament`]), so a straight filament pinches (Rayleigh–Plateau)
    /// and its ends retract; replaces the bud tension.
    FilamentPressure,
    /// Codimension transitions (paper §8).
    Transitions,
    /// Particle reseeding (paper §9).
    Reseeding,
    /// The `[[solid]]` obstacles.
    Solids,
    /// The gas a closed film encloses, isothermal (`fluid.ambient_pressure`; ours, the paper
    /// has none: [`crate::step::enclosed_gas`]).
    EnclosedGas,
    /// The wind's pressure on free films (`fluid.wind`, `fluid.air_density`;
    /// `codim::forces::Wind`).
    Wind,
}

impl Effect {
    /// All effects, in documentation order.
    pub const ALL: [Effect; 11] = [
        Effect::Gravity,
        Effect::Viscosity,
        Effect::SurfaceTension,
        Effect::RimTension,
        Effect::BudTension,
        Effect::FilamentPressure,
        Effect::Transitions,
        Effect::Reseeding,
        Effect::Solids,
        Effect::EnclosedGas,
        Effect::Wind,
    ];

    /// The scene-file spelling.
    pub fn name(self) -> &'static str {
        match self {
            Effect::Gravity => "gravity",
            Effect::Viscosity => "viscosity",
            Effect::SurfaceTension => "surface-tension",
            Effect::RimTension => "rim-tension",
            Effect::BudTension => "bud-tension",
            Effect::FilamentPressure => "filament-pressure",
            Effect::Transitions => "transitions",
            Effect::Reseeding => "reseeding",
            Effect::Solids => "solids",
            Effect::EnclosedGas => "enclosed-gas",
            Effect::Wind => "wind",
        }
    }

    /// `None` when the physics exists; otherwise what it waits for.
    pub fn missing(self) -> Option<&'static str> {
        match self {
            Effect::Gravity
            | Effect::Viscosity
            | Effect::Solids
            | Effect::SurfaceTension
            | Effect::RimTension
            | Effect::BudTension
            | Effect::FilamentPressure
            | Effect::Transitions
            | Effect::Reseeding
            | Effect::EnclosedGas
            | Effect::Wind => None,
        }
    }
}

/// Numerical choices.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Numerics {
    /// Particle↔grid transfer: `pic`, `flip` or `apic`.
    #[serde(default = "default_transfer")]
    pub transfer: Transfer,
    /// PIC share of the FLIP blend, in [0, 1] (used when `transfer = "flip"`).
    #[serde(default = "default_flip_pic_ratio")]
    pub flip_pic_ratio: f64,
    /// PIC share of a volume's skin velocity update, in [0, 1]: the skin moves with the grid
    /// and takes `r vⁿ⁺¹(x) + (1 − r)(u** + Δv(x))` (FLIP from the solve's change `Δv`) when
    /// `transfer = "flip"`; pure PIC (`r = 1`) otherwise. Default 1: at 0.05 a Rayleigh
    /// droplet's energy grew 35-fold in 60 steps (docs/accuracy/surface-tension.md).
    #[serde(default = "default_skin_pic_ratio")]
    pub skin_pic_ratio: f64,
    /// Share of a volume skin particle's mass that enters its rows of the coupled solve, in
    /// (0, 1]. The faces' masses `θ ρ Δx³` (ghost fluid) already hold the liquid up to the
    /// skin, so at 1 (the paper's) the skin's mass is counted twice, and every step the solve
    /// joins a skin particle and its faces in an inelastic collision that takes energy out of
    /// capillary motion. Default 1, the paper's, until a lighter skin also keeps the volume
    /// (docs/accuracy/surface-tension.md).
    #[serde(default = "default_skin_inertia")]
    pub skin_inertia: f64,
    /// Damping of the semi-implicit surface tension, δ in [0, 1]: the force of eq. 15 is
    /// taken at `xⁿ + Δt (uⁿ⁺¹ − (1 − δ) u**)` instead of `xⁿ + Δt uⁿ⁺¹`. At δ = 1 (the
    /// paper's backward step) a capillary mode of angular frequency ω loses about `π δ ω Δt`
    /// of its amplitude per period; at δ = 0 none (unconditionally stable, but the grid-scale
    /// noise is not damped either); modes far above `1/Δt` are damped by `√(1 − δ)` per step.
    /// Default 1, the paper's: at 0.1 a film drum loses 5.1% of its amplitude per period at
    /// Δt = 1 ms instead of 42.6%, but an ellipsoidal drop at 1.1× the explicit capillary
    /// limit blew up (kinetic energy 5e-2 J at 0.44 s) where δ = 1 stayed bounded (1e-6 J at
    /// 0.5 s) (docs/accuracy/surface-tension.md).
    #[serde(default = "default_tension_damping")]
    pub tension_damping: f64,
    /// The largest `Δt` a scene with a volume and surface tension may take, as a multiple of
    /// the explicit capillary limit `Δt_c = √(ρ h³ / (2π σ))` (Brackbill et al. 1992), `h = Δx`
    /// (the skin's spacing `Δx / sampling` with the immersed coupling). Above
    /// it the scene is refused with the limit and the largest `Δt` that passes. Default 1.5:
    /// an ellipsoidal drop (40³ over 4 cm, σ = 0.05) stayed bounded to 0.5 s at 1.1× and blew
    /// up at 2× (kinetic energy 300 times the deformation's by 0.22 s,
    /// docs/accuracy/surface-tension.md). `inf` turns the check off.
    #[serde(default = "default_max_capillary_ratio")]
    pub max_capillary_ratio: f64,
    /// What a `Δt` above `max_capillary_ratio · Δt_c` does: `refuse` (default) stops the
    /// scene at build with the limit and the largest `Δt` that passes; `substep` takes each
    /// step of the file in `k = ⌈Δt / (max_capillary_ratio · Δt_c)⌉` equal steps, so a scene
    /// written at the paper's step runs as written, at `k` times the cost (frames, duration
    /// and emission keep the file's times; `stats.jsonl` has a line per step taken).
    #[serde(default)]
    pub capillary_step: CapillaryStep,
    /// The most film spacings a free film's capillary wave (and its rim, at Culick's speed
    /// `√(2σ/(ρτ))`) may cross per step: each step, a free film particle of mass `m` must
    /// have `Δt √(2σ/m) ≤ max_film_courant` (`codim::step::capillary`); above it the step is
    /// divided or refused as `film_step` says. Default 1: the Taylor–Culick rim is within
    /// +2.3…+3.7% at 0.77–1.16 and 6–11% slow from 1.1 to 1.55 (87% slow at 3.1), and
    /// within +2.2…+3.9% at all of them when divided (docs/validation.md); the film stays
    /// stable at 7.7. `inf` turns the check off.
    #[serde(default = "default_max_film_courant")]
    pub max_film_courant: f64,
    /// What a step above `max_film_courant` does: `substep` (default) takes it in
    /// `k = ⌈C / max_film_courant⌉` equal steps (at most 100; `stats.jsonl` keeps one line per
    /// step with `film_substeps` = k), `refuse` stops the run with the particle, its number and
    /// the largest `Δt` that passes. The check runs before every step: reseeding's insertions
    /// split mass and raise `C` during a run.
    #[serde(default = "default_film_step")]
    pub film_step: CapillaryStep,
    /// With `filament-pressure`: the largest `ω Δt` a free filament particle's spacing wave
    /// may take per step (`codim::step::capillary`), checked before every step; above it the
    /// step is divided or refused as `film_step` says. Default `inf`: computed and reported
    /// (`filament_wave_step` in `stats.jsonl`), not enforced: a retracting end's crowd
    /// reaches 5–20 and stays bounded (docs/validation.md). The emitters are checked at
    /// build for `ω Δt ≤ 2` whatever this says.
    #[serde(default = "default_max_filament_wave")]
    pub max_filament_wave: f64,
    /// With `coupling = "immersed"`: each step, move every immersed skin particle along the
    /// surface by up to `skin_shift · h` away from its denser side, so the skin keeps its
    /// spacing where the flow stretches it (the immersed skin follows the grid along itself
    /// too, thins, and a volume particle under a thinned patch turns into skin inside the
    /// surface). In [0, 0.2]; default 0 (off). Measured in docs/accuracy/surface-tension.md.
    #[serde(default)]
    pub skin_shift: f64,
    /// With `coupling = "immersed"`: each step, move every immersed skin particle along its
    /// normal by `skin_hold` of the Newton step toward the fill of its volume particles at
    /// which a seeded skin sits (half a spacing inside the liquid's boundary;
    /// `codim::step::skin_hold`), so the skin cannot sink into its liquid. In [0, 1];
    /// default 0 (off). Measured in docs/accuracy/surface-tension.md.
    #[serde(default)]
    pub skin_hold: f64,
    /// With `transitions`: a skin particle closer than `skin_merge · h` to another skin
    /// particle, with volume beneath it, becomes volume, so a skin that the flow compresses
    /// gives its surplus back instead of growing a second layer (the removal of paper §9 for
    /// a skin that bounds a volume; see `codim::transitions`). In [0, 0.3]; 0 = off.
    /// Measured in docs/accuracy/surface-tension.md.
    #[serde(default)]
    pub skin_merge: f64,
    /// With `transitions`: a volume particle within `skin_cover · h` of a skin particle is
    /// covered, and rule (a) of 0 → 1 does not expose it (see `codim::transitions`). In
    /// [0, 1]; 0 = off. Measured in docs/accuracy/surface-tension.md.
    #[serde(default)]
    pub skin_cover: f64,
    /// With `transitions`: rule (b) of 0 → 1 (paper §8): a volume particle between two skins
    /// closer than `thin_volume · h` becomes film, with those skins (see
    /// `codim::transitions::thin_volume_transitions`). In [0, 1]; 0 = off (the default: the
    /// paper gives no threshold, and no scene has been measured with it yet).
    #[serde(default)]
    pub thin_volume: f64,
    /// With `transitions`: a volume's skin particle with no volume particle within
    /// `skin_release · h` becomes free film and moves with its own velocity (see
    /// `codim::transitions::skin_release`). In [0, 2]; 0 = off, the default: at 1 it never
    /// fires in the droplet scenes at 32³, but on two colliding jets it releases the jets'
    /// first layers (all skin: rule (a) exposes every particle of a front three layers deep),
    /// whose rims then drive the volume's kinetic energy up some hundredfold in 70 steps
    /// (docs/accuracy/transitions.md).
    #[serde(default)]
    pub skin_release: f64,
    /// With `transitions`: the open angle (degrees) that a film particle's neighbours must
    /// leave in its tangent plane for the 1 → 2 rule to make it rim, besides the paper's
    /// one-sided cones (`codim::transitions::sheet_edge_transitions_open`). In [0, 180]; 0 =
    /// the paper's cones alone. Default 120: a catenoid drawn between rings keeps its film
    /// until its neck pinches (at 90–108 it tore inside at 0.72–0.86 R), for a Taylor–Culick
    /// rim 1–3% faster (+2.3% at the default film, +5.8% at τ = 0.2 mm; docs/validation.md).
    #[serde(default = "default_edge_open_angle")]
    pub edge_open_angle: f64,
    /// With `transitions`: two free films closer than `film_merge · h` (or that would cross
    /// within the step), a particle of one across from a particle of the other, merge into one
    /// film pairwise, mass, momentum and centre of mass exact (see
    /// `codim::transitions::film_merging`). In [0, 2]; 0 = off, so films pass through each
    /// other as the paper's do. Default 0.5.
    #[serde(default = "default_film_merge")]
    pub film_merge: f64,
    /// With `transitions`: a free film particle closer to a free rim particle than
    /// `rim_reach` times its patch length `√(m/(ρτ))` goes into the rim (see
    /// `codim::transitions::rim_accretion`). In (0, 2]; default 0.75, measured in
    /// docs/accuracy/transitions.md.
    #[serde(default = "default_rim_reach")]
    pub rim_reach: f64,
    /// With `reseeding`: a sheet particle's closest sheet neighbour closer than
    /// `reseed_removal · h` is removed, its mass and momentum going to the particle (paper §9:
    /// a threshold in [0.1, 0.2]; see `codim::reseed`).
    #[serde(default = "default_reseed_removal")]
    pub reseed_removal: f64,
    /// Line tension `σ l_p` on a volume skin's open edge within `h` of a solid (a contact
    /// line, the rim of a drop's spreading lamella), along the skin's inward conormal: the
    /// boundary part of `∫ σ ∇²x dA` that a one-sided MLS fit cannot see (paper §6 gives it to
    /// codim-2 rims, `2σ l_p` for a two-sided film). Default on; off only to measure it.
    #[serde(default = "default_true")]
    pub skin_edge_tension: bool,
    /// Solver of the SPD grid systems (projection, grid viscosity), by name (see
    /// `codim solve --help`). Default `cg-mic0`. `cg-mg` (multigrid) applies to the
    /// projection; the grid viscosity then keeps `cg-mic0`.
    #[serde(default = "default_solver")]
    pub solver: SolverSpec,
    /// Relative tolerance of every linear solve, in (0, 0.1].
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// What `solver` (the grid systems) stores in f32: `f64` (default), `mixed` (the IC
    /// factor) or `refined` (matrix and factor inside f64 iterative refinement); every
    /// answer still meets `tolerance` (docs/performance/linear-solvers.md).
    #[serde(default)]
    pub solver_precision: crate::solver::Precision,
    /// Largest CFL number per advection substep, in (0, 10].
    #[serde(default = "default_max_cfl")]
    pub max_cfl: f64,
    /// Volume-correction stiffness κ in [0, 1] (0 = off).
    #[serde(default = "default_volume_correction")]
    pub volume_correction: f64,
    /// Particles per cell edge when sampling: 2, 3 or 4 (spacing Δx/2, Δx/3, Δx/4).
    #[serde(default = "default_sampling")]
    pub sampling: usize,
    /// MLS polynomial basis for codim-1/2 operators: `linear`, `quadratic`, `cubic`, `quartic`.
    #[serde(default)]
    pub mls_basis: BasisKind,
    /// Solver of the non-symmetric codim-1/2 systems (the monolithic coupling, the film-only
    /// surface-tension solve, MLS viscosity). Default `bicgstab-ilu0`, the paper's.
    #[serde(default = "default_coupled_solver")]
    pub coupled_solver: SolverSpec,
    /// What `coupled_solver` stores in f32 (as `solver_precision`). Default `mixed`: the
    /// ILU(0) factor in f32, which took the 32³ droplet collision from 0.87 to 0.58 s a step
    /// at the same iterations (docs/performance/linear-solvers.md).
    #[serde(default = "default_coupled_precision")]
    pub coupled_precision: crate::solver::Precision,
    /// Where the coupled solve puts a volume's free surface: `ghost-fluid` (at the skin,
    /// Gibou et al. 2002) or `cell` (at the first air cell's centre). Default `ghost-fluid`.
    #[serde(default)]
    pub free_surface: FreeSurface,
    /// How the codim-1/2 forces meet incompressibility (paper §7): `auto` (the default:
    /// `explicit` where the tension is weak, `Δt ≤ explicit_ratio · Δt_c` and the cell's Bond
    /// number at least `explicit_bond`, `monolithic` otherwise), `monolithic` (eq. 24, the paper's), `explicit`
    /// (the tension as a pressure jump `σ κ` at the volume's free surface, the skin following
    /// the grid: for weak tension), `split` (tension first, then the coupled projection:
    /// cheaper, first order in the splitting), `immersed` (eq. 24 with a volume's skin as
    /// massless markers of the grid) or `film-only` (no volume: films and filaments alone).
    #[serde(default)]
    pub coupling: CouplingKind,
    /// With `coupling = "auto"`: the share of the explicit capillary limit
    /// `Δt_c = √(ρ Δx³ / (2π σ))` up to which the tension may be applied explicitly (with
    /// `explicit_bond`). Default 0.1 (a dam break of water at Δx = 1/32 m, Δt = 0.01 s is at
    /// 0.04), docs/accuracy/surface-tension.md. 0 keeps eq. 24 always.
    #[serde(default = "default_explicit_ratio")]
    pub explicit_ratio: f64,
    /// With `coupling = "auto"`: the cell's Bond number `ρ |g| Δx² / σ` from which the
    /// tension counts as weak (with `explicit_ratio`, the explicit coupling is taken). Default
    /// 10: a dam break of water at Δx = 1/32 m has 133, the paper's scenes with gravity
    /// 0.05–0.33; without gravity the tension is never weak.
    #[serde(default = "default_explicit_bond")]
    pub explicit_bond: f64,
    /// The grid's viscous term (effect `viscosity`): `decoupled`, `(I − ν Δt ∇²)` per
    /// component (the paper's eq. 13), or `stress`, `∇·(2μ D)` with the components together
    /// and a traction-free surface (Batty & Bridson 2008), which leaves rigid rotation alone
    /// and damps a drop's surface mode closer to Lamb's rate (measured 51% below it at 4 cells
    /// per radius, 37% at 6, the decoupled form 65% at 4; iterating viscosity and pressure to
    /// the coupled step did not move it, docs/accuracy/surface-tension.md). Costs about
    /// 4× the decoupled solve (docs/accuracy/grid.md). Default `decoupled`.
    #[serde(default)]
    pub grid_viscosity: ViscosityForm,
}

/// The coupling of a scene (see [`Numerics::coupling`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum CouplingKind {
    /// `explicit` where it applies (weak tension, a volume's skin only), else `monolithic`.
    #[default]
    Auto,
    /// One system for pressure, velocities and constraint impulses (paper eq. 24).
    Monolithic,
    /// The tension as a pressure jump at the volume's free surface; a volume's skin only.
    Explicit,
    /// The film solve, then the coupled projection without forces.
    Split,
    /// Eq. 24 with a volume's skin as massless markers of the grid (its mass counted once).
    Immersed,
    /// The codim-1/2 rows alone; refuses volume particles.
    FilmOnly,
}

/// What a scene does with a time step above the capillary limit (see
/// [`Numerics::capillary_step`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum CapillaryStep {
    /// Refuse the scene at build (a film's step when it comes), naming the limit and the
    /// largest `Δt` that passes.
    #[default]
    Refuse,
    /// Take each step in as many equal steps as keep `Δt ≤ max_capillary_ratio · Δt_c` (or,
    /// step by step, the free films within `max_film_courant`).
    Substep,
}

/// Free-surface treatment of the coupled pressure solve (see `docs/validation.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FreeSurface {
    /// The pressure's zero at the skin (fractional gradient on fluid–air faces).
    #[default]
    GhostFluid,
    /// The pressure's zero at the first air cell's centre.
    Cell,
}

impl Default for Numerics {
    fn default() -> Self {
        Self {
            transfer: default_transfer(),
            flip_pic_ratio: default_flip_pic_ratio(),
            skin_pic_ratio: default_skin_pic_ratio(),
            skin_edge_tension: true,
            skin_inertia: default_skin_inertia(),
            tension_damping: default_tension_damping(),
            max_capillary_ratio: default_max_capillary_ratio(),
            capillary_step: CapillaryStep::default(),
            max_film_courant: default_max_film_courant(),
            film_step: default_film_step(),
            max_filament_wave: default_max_filament_wave(),
            skin_shift: 0.0,
            skin_hold: 0.0,
            skin_merge: 0.0,
            skin_cover: 0.0,
            thin_volume: 0.0,
            skin_release: 0.0,
            edge_open_angle: default_edge_open_angle(),
            film_merge: default_film_merge(),
            rim_reach: default_rim_reach(),
            reseed_removal: default_reseed_removal(),
            solver: default_solver(),
            tolerance: default_tolerance(),
            solver_precision: crate::solver::Precision::F64,
            max_cfl: default_max_cfl(),
            volume_correction: default_volume_correction(),
            sampling: default_sampling(),
            mls_basis: BasisKind::default(),
            coupled_solver: default_coupled_solver(),
            coupled_precision: default_coupled_precision(),
            free_surface: FreeSurface::default(),
            coupling: CouplingKind::default(),
            explicit_ratio: default_explicit_ratio(),
            explicit_bond: default_explicit_bond(),
            grid_viscosity: ViscosityForm::default(),
        }
    }
}

/// Particle↔grid transfer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Transfer {
    /// Particle-in-cell.
    Pic,
    /// FLIP blended with PIC by `flip_pic_ratio`.
    Flip,
    /// Affine particle-in-cell.
    Apic,
}

impl CapillaryStep {
    /// The scene-file spelling.
    pub fn name(self) -> &'static str {
        match self {
            CapillaryStep::Refuse => "refuse",
            CapillaryStep::Substep => "substep",
        }
    }
}

impl CouplingKind {
    /// The scene-file spelling.
    pub fn name(self) -> &'static str {
        match self {
            CouplingKind::Auto => "auto",
            CouplingKind::Monolithic => "monolithic",
            CouplingKind::Explicit => "explicit",
            CouplingKind::Split => "split",
            CouplingKind::Immersed => "immersed",
            CouplingKind::FilmOnly => "film-only",
        }
    }
}

impl Transfer {
    /// The scene-file spelling.
    pub fn name(self) -> &'static str {
        match self {
            Transfer::Pic => "pic",
            Transfer::Flip => "flip",
            Transfer::Apic => "apic",
        }
    }
}

/// Output options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Write `frame_NNNNN.vtu` (ParaView).
    #[serde(default = "yes")]
    pub vtu: bool,
    /// Write `frame_NNNNN.ply` (binary little-endian; Houdini, Blender).
    #[serde(default = "yes")]
    pub ply: bool,
    /// Write `frame_NNNNN.geo`, Houdini's JSON geometry (points with `P`, `v`, `codim`,
    /// `mass`, `pscale`, `area`, `N`, `thickness`). Off by default: text, about 3× a PLY.
    #[serde(default)]
    pub geo: bool,
    /// Write `mesh_NNNNN.ply`, the frame's surfaces (the volume through splashsurf, films
    /// triangulated, filaments as tubes, droplets as spheres; `codim mesh`'s defaults).
    #[serde(default)]
    pub mesh: bool,
    /// Write a checkpoint every this many frames (0 = never).
    #[serde(default = "default_checkpoint_every")]
    pub checkpoint_every: usize,
}

impl Default for Output {
    fn default() -> Self {
        Self {
            vtu: true,
            ply: true,
            geo: false,
            mesh: false,
            checkpoint_every: default_checkpoint_every(),
        }
    }
}

/// A source of liquid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Emitter {
    /// An axis-aligned box of liquid.
    Box {
        /// Lower corner (m).
        min: [f64; 3],
        /// Upper corner (m).
        max: [f64; 3],
        /// Initial velocity (m/s).
        #[serde(default)]
        velocity: [f64; 3],
    },
    /// A ball of liquid, sampled as concentric shells along circles of latitude.
    Sphere {
        /// Centre (m).
        center: [f64; 3],
        /// Radius (m).
        radius: f64,
        /// Initial velocity (m/s).
        #[serde(default)]
        velocity: [f64; 3],
    },
    /// An axis-aligned ellipsoid of liquid.
    Ellipsoid {
        /// Centre (m).
        center: [f64; 3],
        /// Semi-axes (m).
        radii: [f64; 3],
        /// Initial velocity (m/s).
        #[serde(default)]
        velocity: [f64; 3],
    },
    /// A cylindrical jet: discs of liquid leave a nozzle along `direction` at `speed`.
    Jet {
        /// Centre of the nozzle disc (m).
        center: [f64; 3],
        /// Flow direction (normalised on load).
        direction: [f64; 3],
        /// Nozzle radius (m).
        radius: f64,
        /// Exit speed (m/s).
        speed: f64,
        /// Emission starts (s).
        #[serde(default)]
        start: f64,
        /// Emission stops (s); default: never.
        stop: Option<f64>,
        /// The jet leaves a pipe of its radius that runs back from the disc out of the box: a
        /// solid that moves at `speed` along `direction` while the jet emits and pushes the
        /// liquid out (the grid's faces inside it carry that velocity), at rest otherwise.
        /// `false`: a bare disc in the air, whose liquid may flow back around it (measured in
        /// docs/accuracy/transitions.md). Default `true`.
        #[serde(default = "default_true")]
        pipe: bool,
    },
    /// A flat disc of film (codim 1).
    DiscMembrane {
        /// Centre (m).
        center: [f64; 3],
        /// Normal.
        normal: [f64; 3],
        /// Radius (m).
        radius: f64,
        /// Film thickness (m).
        thickness: f64,
    },
    /// A spherical film (codim 1), optionally with a circular hole about its top (+z) pole.
    SphereMembrane {
        /// Centre (m).
        center: [f64; 3],
        /// Radius (m).
        radius: f64,
        /// Film thickness (m).
        thickness: f64,
        /// Radius of the hole at the +z pole (m); 0 = closed.
        #[serde(default)]
        hole_radius: f64,
    },
    /// An open cylinder of film (codim 1).
    CylinderMembrane {
        /// Centre (m).
        center: [f64; 3],
        /// Axis.
        axis: [f64; 3],
        /// Radius (m).
        radius: f64,
        /// Length along the axis (m).
        length: f64,
        /// Film thickness (m).
        thickness: f64,
    },
    /// A free straight filament (codim 2) of radius `radius`, its particles `s` apart along
    /// `direction`, each the tube `ρ π r² s` of its length; `amplitude` > 0 makes its radius
    /// `r (1 + amplitude · cos(2π z / wavelength))` along it (`z` from `center`), through the
    /// particle masses.
    Filament {
        /// Centre (m).
        center: [f64; 3],
        /// Direction along the filament.
        direction: [f64; 3],
        /// Length (m).
        length: f64,
        /// Radius (m).
        radius: f64,
        /// Relative amplitude of a varicose wave of the radius (0 = a uniform filament).
        #[serde(default)]
        amplitude: f64,
        /// Its wavelength (m); needed when `amplitude` > 0.
        #[serde(default)]
        wavelength: f64,
        /// Initial velocity (m/s).
        #[serde(default)]
        velocity: [f64; 3],
    },
    /// A static boundary ring (fixed codim-2 particles a film is attached to), optionally
    /// moving at constant velocity.
    Ring {
        /// Centre (m).
        center: [f64; 3],
        /// Normal of the ring's plane.
        normal: [f64; 3],
        /// Radius (m).
        radius: f64,
        /// Velocity of the ring (m/s).
        #[serde(default)]
        velocity: [f64; 3],
    },
}

impl Emitter {
    /// Does it emit codim-0 liquid (a box, sphere, ellipsoid or jet)?
    pub fn is_volume(&self) -> bool {
        matches!(
            self,
            Emitter::Box { .. }
                | Emitter::Sphere { .. }
                | Emitter::Ellipsoid { .. }
                | Emitter::Jet { .. }
        )
    }

    /// The scene-file spelling of the kind.
    pub fn kind(&self) -> &'static str {
        match self {
            Emitter::Box { .. } => "box",
            Emitter::Sphere { .. } => "sphere",
            Emitter::Ellipsoid { .. } => "ellipsoid",
            Emitter::Jet { .. } => "jet",
            Emitter::DiscMembrane { .. } => "disc-membrane",
            Emitter::SphereMembrane { .. } => "sphere-membrane",
            Emitter::CylinderMembrane { .. } => "cylinder-membrane",
            Emitter::Ring { .. } => "ring",
            Emitter::Filament { .. } => "filament",
        }
    }

    /// `None` when this emitter's particles can be simulated now, otherwise what it needs.
    /// Every emitter's particles can be simulated now (films and rings by the film-only
    /// surface-tension solve); what the paper scenes still wait for (transitions, reseeding,
    /// wind) is named by their effects.
    pub fn missing(&self) -> Option<&'static str> {
        None
    }
}

/// A static solid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Solid {
    /// The half-space behind a plane: solid where `(x − point)·normal < 0`.
    Plane {
        /// A point on the plane (m).
        point: [f64; 3],
        /// Normal, pointing out of the solid into the liquid.
        normal: [f64; 3],
    },
    /// A solid axis-aligned box.
    Box {
        /// Lower corner (m).
        min: [f64; 3],
        /// Upper corner (m).
        max: [f64; 3],
    },
    /// A solid disc (a short cylinder): the impactor a jet strikes to spread a sheet or a water
    /// bell (Clanet 2001).
    Disc {
        /// The centre of the disc (m), halfway through its thickness.
        center: [f64; 3],
        /// Its axis (normalised on use).
        axis: [f64; 3],
        /// Radius (m).
        radius: f64,
        /// Thickness along the axis (m).
        thickness: f64,
    },
}

fn default_rim_reach() -> f64 {
    crate::transitions::REACH
}
fn default_reseed_removal() -> f64 {
    0.15
}
fn default_frame_rate() -> f64 {
    30.0
}
fn default_air_density() -> f64 {
    1.2
}
fn default_density() -> f64 {
    1000.0
}
fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}
fn is_default_gravity(g: &[f64; 3]) -> bool {
    *g == default_gravity()
}
fn default_transfer() -> Transfer {
    Transfer::Apic
}
fn default_flip_pic_ratio() -> f64 {
    0.05
}
fn default_skin_pic_ratio() -> f64 {
    1.0
}
fn default_skin_inertia() -> f64 {
    1.0
}
fn default_tension_damping() -> f64 {
    1.0
}
fn default_ambient_pressure() -> f64 {
    101_325.0
}
fn default_edge_open_angle() -> f64 {
    120.0
}
fn default_film_merge() -> f64 {
    crate::transitions::FILM_MERGE
}

fn default_film_step() -> CapillaryStep {
    CapillaryStep::Substep
}

fn default_max_filament_wave() -> f64 {
    f64::INFINITY
}
fn default_max_film_courant() -> f64 {
    1.0
}

/// The share of the explicit capillary limit `Δt_c` up to which a scene's `coupling = "auto"`
/// may take the [`crate::coupling::Explicit`] coupling (`numerics.explicit_ratio`): 7 times inside the free
/// surface's stable `Δt_c / √2`. A dam break of water at Δx = 1/32 m, Δt = 0.01 s is at
/// 0.04; the paper's droplets run at 0.4–0.8, its jets and films at 0.09–8.
pub const DEFAULT_EXPLICIT_RATIO: f64 = 0.1;

/// The cell Bond number `ρ |g| Δx² / σ` from which a scene's `coupling = "auto"` counts its
/// tension as weak (`numerics.explicit_bond`; [`crate::scene::cell_bond_number`]). The step
/// ratio alone does not tell: the paper's jet and film scenes take steps of 0.09 `Δt_c` for
/// their films' sake, where tension shapes everything; their cells' Bond numbers are
/// 0.05–0.33 (0 without gravity), a dam break of water's 133.
pub const DEFAULT_EXPLICIT_BOND: f64 = 10.0;

fn default_explicit_ratio() -> f64 {
    DEFAULT_EXPLICIT_RATIO
}
fn default_explicit_bond() -> f64 {
    DEFAULT_EXPLICIT_BOND
}
fn default_max_capillary_ratio() -> f64 {
    1.5
}
fn default_true() -> bool {
    true
}
fn default_solver() -> SolverSpec {
    SolverSpec::CG_MIC0
}
fn default_tolerance() -> f64 {
    1e-8
}
fn default_max_cfl() -> f64 {
    1.0
}
fn default_volume_correction() -> f64 {
    1.0
}
fn default_sampling() -> usize {
    3
}
fn default_coupled_precision() -> crate::solver::Precision {
    crate::solver::Precision::Mixed
}
fn default_coupled_solver() -> SolverSpec {
    SolverSpec::BICGSTAB_ILU0
}
fn default_checkpoint_every() -> usize {
    10
}
fn yes() -> bool {
    true
}
