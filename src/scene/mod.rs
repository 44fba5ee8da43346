//! Scenes as data (paper App. E–F): the TOML format ([`mod@format`]), its validation with errors that
//! name the file, line, column, field and allowed range, the built-in scenes, and the
//! emitters' sampling ([`emit`], paper App. E–F).

pub mod emit;
pub mod format;

pub use format::{
    BoxFace, CapillaryStep, CouplingKind, Domain, Effect, Emitter, Fluid, Numerics, Output,
    RimModulation, Scene, Solid, Time, Transfer,
};

use nalgebra::Vector3;
use std::path::Path;

/// Why a scene cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file cannot be read.
    #[error("cannot read scene file {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Not valid TOML, an unknown field, or a value of the wrong type.
    #[error("{file}:{line}:{column}: {msg}")]
    Syntax {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser says.
        msg: String,
    },
    /// A value outside its allowed range, or fields that contradict each other.
    #[error("{file}:{line}:{column}: `{field}` {msg}")]
    Invalid {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Dotted path of the field (`emitter[1].radius`).
        field: String,
        /// What is wrong and the allowed range.
        msg: String,
    },
    /// The scene needs physics that does not exist yet.
    #[error("scene `{scene}` cannot run yet: it needs {needs}")]
    NotRunnable {
        /// Scene name.
        scene: String,
        /// What it waits for.
        needs: String,
    },
    /// The time step is too far above the explicit capillary limit to stay stable.
    #[error("scene `{scene}`: time.dt = {dt} s is {ratio:.2}× the explicit capillary limit √(ρh³/(2πσ)) = {limit:.3e} s of its tension (h the cell, or the skin's spacing with the immersed coupling), above the {allowed}× allowed (drops blew up at 1.65–2×). Use time.dt ≤ {largest:.3e} s or a coarser grid, set numerics.capillary_step = \"substep\" to take each step in smaller ones, or raise numerics.max_capillary_ratio if you have measured that the scene stays stable", ratio = dt / limit)]
    CapillaryStep {
        /// Scene name.
        scene: String,
        /// The scene's Δt (s).
        dt: f64,
        /// `Δt_c = √(ρ Δx³ / (2π σ))` (s).
        limit: f64,
        /// `numerics.max_capillary_ratio`.
        allowed: f64,
        /// The largest Δt that passes (s).
        largest: f64,
    },
    /// A filament emitter's spacing wave is too fast for the explicit filament pressure.
    #[error("scene `{scene}`: emitter {emitter} (filament of radius {radius} m at spacing {spacing} m) has a spacing wave of ω = {omega:.4e} rad/s under the filament pressure, ω Δt = {ratio:.2} with time.dt = {dt} s (Δt per step taken), above the 2 the explicit force allows (measured: at 2.4 the energy grew 5%, at 4.8 by 121%). Use time.dt ≤ {largest:.3e} s, a coarser spacing (numerics.sampling) or a thinner filament", ratio = dt * omega)]
    FilamentStep {
        /// Scene name.
        scene: String,
        /// Emitter index.
        emitter: usize,
        /// Its radius (m).
        radius: f64,
        /// Particle spacing (m).
        spacing: f64,
        /// The spacing wave's `ω` (rad/s).
        omega: f64,
        /// The Δt of a step taken (s).
        dt: f64,
        /// `2/ω` (s).
        largest: f64,
    },
    /// `capillary_step = "substep"` would need more steps per step than a run can take.
    #[error("scene `{scene}`: time.dt = {dt} s would take {substeps} capillary substeps of at most {largest:.3e} s each (more than {MAX_CAPILLARY_SUBSTEPS}); the tension is too stiff for this grid: lower time.dt, coarsen the grid, or check fluid.surface_tension")]
    TooManySubsteps {
        /// Scene name.
        scene: String,
        /// The scene's Δt (s).
        dt: f64,
        /// Substeps it would need.
        substeps: f64,
        /// `max_capillary_ratio · Δt_c` (s).
        largest: f64,
    },
}

/// The default scene of `codim run` with no file: a small dam break that finishes in well
/// under a minute.
pub const DEFAULT_SCENE: &str = include_str!("../../scenes/default.toml");

/// Every built-in scene: `(file name, TOML text)`.
pub const BUILTIN: [(&str, &str); 13] = [
    ("default.toml", DEFAULT_SCENE),
    (
        "dam-break.toml",
        include_str!("../../scenes/dam-break.toml"),
    ),
    (
        "viscous-drop.toml",
        include_str!("../../scenes/viscous-drop.toml"),
    ),
    (
        "blowing-bubble.toml",
        include_str!("../../scenes/blowing-bubble.toml"),
    ),
    (
        "filament-breakup.toml",
        include_str!("../../scenes/filament-breakup.toml"),
    ),
    (
        "film-catenoid.toml",
        include_str!("../../scenes/film-catenoid.toml"),
    ),
    (
        "bursting-bubble.toml",
        include_str!("../../scenes/bursting-bubble.toml"),
    ),
    (
        "droplet-on-plane.toml",
        include_str!("../../scenes/droplet-on-plane.toml"),
    ),
    (
        "droplet-collision.toml",
        include_str!("../../scenes/droplet-collision.toml"),
    ),
    (
        "dripping-water.toml",
        include_str!("../../scenes/dripping-water.toml"),
    ),
    (
        "fluid-chain.toml",
        include_str!("../../scenes/fluid-chain.toml"),
    ),
    (
        "waterbell.toml",
        include_str!("../../scenes/waterbell.toml"),
    ),
    (
        "fluid-polygon.toml",
        include_str!("../../scenes/fluid-polygon.toml"),
    ),
];

/// Read and validate a scene file.
///
/// # Errors
/// [`SceneError`] naming the file, and for content problems the line, column and field.
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|e| SceneError::Io {
        path: path.display().to_string(),
        source: e,
    })?;
    parse(&text, &path.display().to_string())
}

/// Parse and validate scene text; `file` names it in messages.
///
/// # Errors
/// As [`load`].
pub fn parse(text: &str, file: &str) -> Result<Scene, SceneError> {
    let scene: Scene = toml::from_str(text).map_err(|e| {
        let (line, column) = e.span().map_or((1, 1), |s| line_column(text, s.start));
        SceneError::Syntax {
            file: file.to_string(),
            line,
            column,
            msg: e.message().trim().to_string(),
        }
    })?;
    if let Err((path, msg)) = validate(&scene).and_then(|()| gravity_without_effect(text, &scene)) {
        let (line, column) = locate(text, &path);
        return Err(SceneError::Invalid {
            file: file.to_string(),
            line,
            column,
            field: path_string(&path),
            msg,
        });
    }
    Ok(scene)
}

/// A scene changed after [`parse`] (a built-in with its grid, duration or tolerance replaced)
/// checked again by the same rules, on its TOML form; `file` names it in messages.
///
/// # Errors
/// As [`parse`]: [`SceneError::Invalid`] naming the field that left its range.
pub fn revalidated(scene: &Scene, file: &str) -> Result<Scene, SceneError> {
    let text = toml::to_string(scene).map_err(|e| SceneError::Syntax {
        file: file.to_string(),
        line: 1,
        column: 1,
        msg: e.to_string(),
    })?;
    parse(&text, file)
}

/// `fluid.gravity` written in a scene that does not list `gravity`: it would be ignored
/// without a word (the field has a default, so only the text tells that it was set; a scene
/// serialised writes it only where it is not the default, so [`revalidated`] sees it as
/// [`parse`] does).
fn gravity_without_effect(text: &str, s: &Scene) -> Result<(), Invalid> {
    if s.has(Effect::Gravity) {
        return Ok(());
    }
    let set = text
        .parse::<toml::Table>()
        .ok()
        .and_then(|t| t.get("fluid").and_then(|f| f.get("gravity")).cloned())
        .is_some();
    if set {
        return Err(bad(
            vec![Seg::Key("fluid"), Seg::Key("gravity")],
            "is set, but `effects` does not list `gravity`, so it would be ignored: add `gravity` to `effects` (or remove the field)",
        ));
    }
    Ok(())
}

/// One step of a field path.
#[derive(Debug, Clone, PartialEq)]
pub enum Seg {
    /// A key.
    Key(&'static str),
    /// An element of an array of tables.
    Index(usize),
}

type Invalid = (Vec<Seg>, String);

fn path_string(p: &[Seg]) -> String {
    let mut s = String::new();
    for seg in p {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// Line and column of the deepest part of `path` present in the document (the key of a
/// field, the header of a table); line 1 when even the first part is absent (a field left to
/// its default at top level).
fn locate(text: &str, path: &[Seg]) -> (usize, usize) {
    let Ok(doc) = toml_edit::Document::parse(text) else {
        return (1, 1);
    };
    let mut best: Option<std::ops::Range<usize>> = None;
    let mut item: Option<&toml_edit::Item> = None;
    let mut table: Option<&dyn toml_edit::TableLike> = Some(doc.as_table());
    for seg in path {
        match seg {
            Seg::Key(k) => {
                let Some(t) = table else { break };
                if let Some(span) = t.key(k).and_then(|k| k.span()) {
                    best = Some(span);
                }
                item = t.get(k);
                table = item.and_then(|i| i.as_table_like());
            }
            Seg::Index(i) => {
                let el = item
                    .and_then(|it| it.as_array_of_tables())
                    .and_then(|a| a.get(*i));
                let Some(el) = el else { break };
                if let Some(span) = el.span() {
                    best = Some(span);
                }
                table = Some(el);
                item = None;
            }
        }
    }
    best.map_or((1, 1), |s| line_column(text, s.start))
}

fn bad(path: Vec<Seg>, msg: impl Into<String>) -> Invalid {
    (path, msg.into())
}

fn finite3(v: &[f64; 3]) -> bool {
    v.iter().all(|c| c.is_finite())
}

fn check_positive(path: Vec<Seg>, v: f64, unit: &str) -> Result<(), Invalid> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(bad(
            path,
            format!("is {v}; it must be a finite number > 0 ({unit})"),
        ))
    }
}

fn check_range(path: Vec<Seg>, v: f64, lo: f64, hi: f64, open_lo: bool) -> Result<(), Invalid> {
    let ok = v.is_finite() && (if open_lo { v > lo } else { v >= lo }) && v <= hi;
    if ok {
        Ok(())
    } else {
        let l = if open_lo { "(" } else { "[" };
        Err(bad(path, format!("is {v}; allowed range {l}{lo}, {hi}]")))
    }
}

fn check_vector(path: Vec<Seg>, v: &[f64; 3]) -> Result<(), Invalid> {
    if finite3(v) && v.iter().any(|c| *c != 0.0) {
        Ok(())
    } else {
        Err(bad(path, "must be a finite, non-zero vector"))
    }
}

/// Largest number of grid cells a scene may ask for (about 2 GiB of grid arrays).
pub const MAX_CELLS: usize = 1 << 27;

/// Check every field; the first problem found is returned with its path.
fn validate(s: &Scene) -> Result<(), Invalid> {
    if s.name.trim().is_empty() {
        return Err(bad(vec![Seg::Key("name")], "must not be empty"));
    }
    validate_domain(&s.domain)?;
    validate_time(&s.time)?;
    validate_fluid(&s.fluid)?;
    validate_effects(s)?;
    validate_numerics(&s.numerics)?;
    if s.emitters.is_empty() {
        return Err(bad(
            vec![Seg::Key("emitter")],
            "the scene is empty: add at least one [[emitter]]",
        ));
    }
    for (i, e) in s.emitters.iter().enumerate() {
        validate_emitter(i, e, &s.domain)?;
    }
    for (i, so) in s.solids.iter().enumerate() {
        validate_solid(i, so)?;
    }
    if s.numerics.coupling == CouplingKind::FilmOnly && s.emitters.iter().any(Emitter::is_volume) {
        return Err(bad(
            vec![Seg::Key("numerics"), Seg::Key("coupling")],
            "is `film-only`, but the scene emits a volume (box, sphere, ellipsoid or jet); use `monolithic`, `immersed` or `split`",
        ));
    }
    Ok(())
}

/// The explicit capillary limit `Δt_c = √(ρ h³ / (2π σ))` (s) of a scene whose volume carries
/// surface tension (`None` otherwise), at the scale `h`: the cell `Δx` with the paper's skin
/// rows, the skin's spacing `Δx / sampling` with the immersed skin. The second is what the
/// immersed drops measured with the transitions on (growth at 1.65–2.2× of it, none at
/// 0.6–1.2×); with the transitions off a 24-cell drop was bounded at 2.2× of it, so the rule
/// is conservative there (docs/accuracy/surface-tension.md).
pub fn capillary_limit(s: &Scene) -> Option<f64> {
    let sigma = s.fluid.surface_tension?;
    let volume = s.has(Effect::SurfaceTension) && s.emitters.iter().any(Emitter::is_volume);
    let dx = grid_of(&s.domain).dx;
    let h = if s.numerics.coupling == CouplingKind::Immersed {
        dx / s.numerics.sampling as f64
    } else {
        dx
    };
    (volume && sigma > 0.0)
        .then(|| (s.fluid.density * h.powi(3) / (2.0 * std::f64::consts::PI * sigma)).sqrt())
}

/// The Bond number of a grid cell, `Bo = ρ |g| Δx² / σ`: gravity against the tension at the
/// smallest scale the grid resolves (`None` without gravity or surface tension). A dam break of
/// water at Δx = 1/32 m has 133; the paper's scenes with gravity (dripping water, the fluid
/// chain, the water bell, the polygon) 0.05–0.33.
pub fn cell_bond_number(s: &Scene) -> Option<f64> {
    let sigma = s.fluid.surface_tension.filter(|v| *v > 0.0)?;
    if !(s.has(Effect::SurfaceTension) && s.has(Effect::Gravity)) {
        return None;
    }
    let g = Vector3::from_column_slice(&s.fluid.gravity).norm();
    let dx = grid_of(&s.domain).dx;
    Some(s.fluid.density * g * dx * dx / sigma)
}

/// `ω Δt ≤ 2` for the spacing wave of every filament emitter when the filament pressure is
/// on (`ω` of [`crate::forces::filament::spacing_wave_frequency`] at the emitter's radius and
/// the particle spacing; `Δt` the file's step over `substeps`). The wave's `x = π r / s` grows
/// with a finer spacing, so a thick, finely sampled filament needs a small step. Checked at the
/// start only: in a run the compressed ends of a retracting filament reach 5–20 and stay
/// bounded (docs/validation.md).
///
/// # Errors
/// [`SceneError::FilamentStep`] naming the emitter, `ω` and the largest `Δt` that passes.
pub fn check_filament_step(s: &Scene, substeps: usize) -> Result<(), SceneError> {
    let Some(sigma) = s
        .fluid
        .surface_tension
        .filter(|_| s.has(Effect::FilamentPressure))
    else {
        return Ok(());
    };
    let spacing = spacing_of(s);
    let dt = s.time.dt / substeps.max(1) as f64;
    for (i, e) in s.emitters.iter().enumerate() {
        if let Emitter::Filament {
            radius, amplitude, ..
        } = e
        {
            // The thickest part of a seeded wave is the stiffest.
            let r = radius * (1.0 + amplitude);
            let omega =
                crate::forces::filament::spacing_wave_frequency(r, spacing, sigma, s.fluid.density);
            if dt * omega > 2.0 {
                return Err(SceneError::FilamentStep {
                    scene: s.name.clone(),
                    emitter: i,
                    radius: *radius,
                    spacing,
                    omega,
                    dt,
                    largest: 2.0 / omega,
                });
            }
        }
    }
    Ok(())
}

/// The most steps [`capillary_substeps`] divides a step into.
pub const MAX_CAPILLARY_SUBSTEPS: usize = 1000;

/// `Δt ≤ numerics.max_capillary_ratio · Δt_c` for a volume with surface tension.
///
/// # Errors
/// [`SceneError::CapillaryStep`] naming the limit and the largest `Δt` that passes.
pub fn check_capillary_step(s: &Scene) -> Result<(), SceneError> {
    let Some(limit) = capillary_limit(s) else {
        return Ok(());
    };
    let ratio = s.numerics.max_capillary_ratio;
    if s.time.dt <= ratio * limit {
        return Ok(());
    }
    Err(SceneError::CapillaryStep {
        scene: s.name.clone(),
        dt: s.time.dt,
        limit,
        allowed: ratio,
        largest: ratio * limit,
    })
}

/// How many equal steps each of the file's steps is taken in: 1 within the capillary check
/// (or without a volume carrying tension), `k = ⌈Δt / (max_capillary_ratio · Δt_c)⌉` above it
/// with `numerics.capillary_step = "substep"`.
///
/// # Errors
/// [`SceneError::CapillaryStep`] above the check with `capillary_step = "refuse"`;
/// [`SceneError::TooManySubsteps`] when `k` would exceed [`MAX_CAPILLARY_SUBSTEPS`].
pub fn capillary_substeps(s: &Scene) -> Result<usize, SceneError> {
    match (check_capillary_step(s), s.numerics.capillary_step) {
        (Ok(()), _) => Ok(1),
        (Err(SceneError::CapillaryStep { dt, largest, .. }), CapillaryStep::Substep) => {
            let k = (dt / largest).ceil();
            if k > MAX_CAPILLARY_SUBSTEPS as f64 {
                return Err(SceneError::TooManySubsteps {
                    scene: s.name.clone(),
                    dt,
                    substeps: k,
                    largest,
                });
            }
            Ok(k as usize)
        }
        (Err(e), _) => Err(e),
    }
}

/// `[domain]`: finite corners, exactly one of `cell_size` and `resolution`, a grid that fits.
fn validate_domain(d: &Domain) -> Result<(), Invalid> {
    use Seg::Key;
    for (k, v) in [("min", &d.min), ("max", &d.max)] {
        if !finite3(v) {
            return Err(bad(vec![Key("domain"), Key(k)], "must be finite"));
        }
    }
    if (0..3).any(|a| d.max[a] <= d.min[a]) {
        return Err(bad(
            vec![Key("domain"), Key("max")],
            format!(
                "{:?} must exceed `domain.min` {:?} on every axis",
                d.max, d.min
            ),
        ));
    }
    match (d.cell_size, d.resolution) {
        (Some(_), Some(_)) | (None, None) => {
            return Err(bad(
                vec![Key("domain")],
                "needs exactly one of `cell_size` (m) and `resolution` (cells on the longest axis)",
            ))
        }
        (Some(h), None) => check_positive(vec![Key("domain"), Key("cell_size")], h, "m")?,
        (None, Some(r)) => {
            if !(1..=4096).contains(&r) {
                return Err(bad(
                    vec![Key("domain"), Key("resolution")],
                    format!("is {r}; allowed range [1, 4096]"),
                ));
            }
        }
    }
    let g = grid_of(d);
    let cells: usize = g.n.iter().product();
    if cells > MAX_CELLS {
        return Err(bad(
            vec![Key("domain")],
            format!(
                "asks for {}×{}×{} = {cells} cells; at most {MAX_CELLS} are allowed (raise cell_size)",
                g.n[0], g.n[1], g.n[2]
            ),
        ));
    }
    Ok(())
}

/// `[time]`: positive step, duration and frame rate; a step no longer than the run.
fn validate_time(t: &Time) -> Result<(), Invalid> {
    use Seg::Key;
    check_positive(vec![Key("time"), Key("dt")], t.dt, "s")?;
    check_positive(vec![Key("time"), Key("duration")], t.duration, "s")?;
    check_positive(vec![Key("time"), Key("frame_rate")], t.frame_rate, "1/s")?;
    if t.dt > t.duration {
        return Err(bad(
            vec![Key("time"), Key("dt")],
            format!("{} s is longer than `time.duration` {} s", t.dt, t.duration),
        ));
    }
    Ok(())
}

/// `[fluid]`: positive constants where given, finite gravity.
fn validate_fluid(f: &Fluid) -> Result<(), Invalid> {
    use Seg::Key;
    check_positive(vec![Key("fluid"), Key("density")], f.density, "kg/m³")?;
    if let Some(v) = f.surface_tension {
        check_positive(vec![Key("fluid"), Key("surface_tension")], v, "N/m")?;
    }
    if let Some(v) = f.viscosity {
        check_positive(vec![Key("fluid"), Key("viscosity")], v, "Pa·s")?;
    }
    if !finite3(&f.gravity) {
        return Err(bad(vec![Key("fluid"), Key("gravity")], "must be finite"));
    }
    Ok(())
}

/// `fluid.rim_modulation`: with `rim-tension`, corners ≥ 2, amplitude in [0, 1), a finite
/// centre and a finite non-zero axis.
fn validate_rim_modulation(r: &RimModulation, rim_tension: bool) -> Result<(), Invalid> {
    use Seg::Key;
    let key = |k: &'static str| vec![Key("fluid"), Key("rim_modulation"), Key(k)];
    if !rim_tension {
        return Err(bad(
            vec![Key("fluid"), Key("rim_modulation")],
            "modulates the rim tension: list `rim-tension` in `effects` or remove it",
        ));
    }
    if r.corners < 2 {
        return Err(bad(
            key("corners"),
            format!("is {}; it must be ≥ 2", r.corners),
        ));
    }
    if !(r.amplitude >= 0.0 && r.amplitude < 1.0) {
        return Err(bad(
            key("amplitude"),
            format!(
                "is {}; it must be in [0, 1) so that the rim tension stays positive",
                r.amplitude
            ),
        ));
    }
    if !finite3(&r.center) {
        return Err(bad(key("center"), "must be finite (m)"));
    }
    if !(finite3(&r.axis) && r.axis.iter().any(|a| *a != 0.0)) {
        return Err(bad(key("axis"), "must be finite and non-zero"));
    }
    Ok(())
}

/// `effects`: no duplicates, and every constant an effect needs is given.
fn validate_effects(s: &Scene) -> Result<(), Invalid> {
    use Seg::Key;
    let f = &s.fluid;
    for (i, e) in s.effects.iter().enumerate() {
        if s.effects[..i].contains(e) {
            return Err(bad(
                vec![Key("effects")],
                format!("lists `{}` twice", e.name()),
            ));
        }
    }
    let has = |e: Effect| s.effects.contains(&e);
    let needs_sigma = [
        Effect::SurfaceTension,
        Effect::RimTension,
        Effect::BudTension,
        Effect::FilamentPressure,
        Effect::EnclosedGas,
    ];
    if needs_sigma.iter().any(|e| has(*e)) && f.surface_tension.is_none() {
        return Err(bad(
            vec![Key("fluid"), Key("surface_tension")],
            "is required (N/m, > 0) when surface, rim or bud tension is enabled",
        ));
    }
    if has(Effect::FilamentPressure) && !has(Effect::SurfaceTension) {
        return Err(bad(
            vec![Key("effects")],
            "lists `filament-pressure` without `surface-tension`: it acts on the velocities the tension's solve gives the filaments; add `surface-tension`",
        ));
    }
    if has(Effect::FilamentPressure) && has(Effect::BudTension) {
        return Err(bad(
            vec![Key("effects")],
            "lists both `filament-pressure` and `bud-tension`: the filament pressure already pulls a filament's end in with σπr, the bud tension's force; keep one",
        ));
    }
    if has(Effect::Transitions) && !has(Effect::SurfaceTension) {
        return Err(bad(
            vec![Key("effects")],
            "lists `transitions` without `surface-tension`: the volume↔skin rules run with the tension's geometry and would do nothing; add `surface-tension` or remove `transitions`",
        ));
    }
    if has(Effect::Viscosity) && f.viscosity.is_none() {
        return Err(bad(
            vec![Key("fluid"), Key("viscosity")],
            "is required (Pa·s, > 0) when `viscosity` is enabled",
        ));
    }
    if f.viscosity.is_some() && !has(Effect::Viscosity) {
        return Err(bad(
            vec![Key("fluid"), Key("viscosity")],
            "is set, but `effects` does not list `viscosity`, so it would be ignored: add `viscosity` to `effects` (or remove the field)",
        ));
    }
    if f.wind.is_some() && !has(Effect::Wind) {
        return Err(bad(
            vec![Key("fluid"), Key("wind")],
            "is set, but `effects` does not list `wind`, so it would be ignored: add `wind` to `effects` (or remove the field)",
        ));
    }
    if has(Effect::EnclosedGas) && !has(Effect::Transitions) {
        return Err(bad(
            vec![Key("effects")],
            "`enclosed-gas` needs `transitions`: a film's open edge must turn into rim for an open film to be told from a closed one",
        ));
    }
    if has(Effect::EnclosedGas) && !(f.ambient_pressure.is_finite() && f.ambient_pressure > 0.0) {
        return Err(bad(
            vec![Key("fluid"), Key("ambient_pressure")],
            "must be finite and > 0 (Pa) for enclosed-gas; the default is 101325",
        ));
    }
    if has(Effect::Wind) && !f.wind.as_ref().is_some_and(finite3) {
        return Err(bad(
            vec![Key("fluid"), Key("wind")],
            "is required (m/s, finite) when `wind` is enabled",
        ));
    }
    if has(Effect::Wind) && !(f.air_density.is_finite() && f.air_density >= 0.0) {
        return Err(bad(
            vec![Key("fluid"), Key("air_density")],
            format!("is {}; it must be finite and ≥ 0 (kg/m³)", f.air_density),
        ));
    }
    if let Some(r) = &f.rim_modulation {
        validate_rim_modulation(r, has(Effect::RimTension))?;
    }
    if !s.solids.is_empty() && !has(Effect::Solids) {
        return Err(bad(
            vec![Key("effects")],
            "must list `solids` when the scene has [[solid]] tables (or remove them)",
        ));
    }
    Ok(())
}

/// `[numerics]`: ratios in [0, 1], tolerance and CFL in range, sampling 2–4, and a coupled
/// solver that does not need symmetry (solver and basis names are checked when parsed).
fn validate_numerics(n: &Numerics) -> Result<(), Invalid> {
    use Seg::Key;
    let key = |k: &'static str| vec![Key("numerics"), Key(k)];
    check_range(key("flip_pic_ratio"), n.flip_pic_ratio, 0.0, 1.0, false)?;
    check_range(key("skin_pic_ratio"), n.skin_pic_ratio, 0.0, 1.0, false)?;
    check_range(key("skin_inertia"), n.skin_inertia, 0.0, 1.0, true)?;
    check_range(key("tension_damping"), n.tension_damping, 0.0, 1.0, false)?;
    check_range(key("skin_shift"), n.skin_shift, 0.0, 0.2, false)?;
    check_range(key("skin_hold"), n.skin_hold, 0.0, 1.0, false)?;
    check_range(key("skin_merge"), n.skin_merge, 0.0, 0.3, false)?;
    check_range(key("skin_cover"), n.skin_cover, 0.0, 1.0, false)?;
    check_range(key("thin_volume"), n.thin_volume, 0.0, 1.0, false)?;
    check_range(key("skin_release"), n.skin_release, 0.0, 2.0, false)?;
    check_range(key("edge_open_angle"), n.edge_open_angle, 0.0, 180.0, false)?;
    check_range(key("film_merge"), n.film_merge, 0.0, 2.0, false)?;
    if !(n.rim_reach > 0.0 && n.rim_reach <= 2.0) {
        return Err(bad(
            key("rim_reach"),
            format!(
                "is {}; allowed range (0, 2] (a share of a film particle's spacing)",
                n.rim_reach
            ),
        ));
    }
    check_range(key("reseed_removal"), n.reseed_removal, 0.1, 0.2, false)?;
    // The explicit coupling's bounds (auto): Brackbill's limit is `Δt_c/√2` with a free surface.
    check_range(key("explicit_ratio"), n.explicit_ratio, 0.0, 0.7, false)?;
    if !(n.explicit_bond >= 0.0) {
        return Err(bad(
            key("explicit_bond"),
            format!(
                "is {}; must be ≥ 0 (inf: the tension is never weak)",
                n.explicit_bond
            ),
        ));
    }
    if !(n.max_capillary_ratio > 0.0) {
        return Err(bad(
            key("max_capillary_ratio"),
            format!("is {}; must be > 0 (inf: no check)", n.max_capillary_ratio),
        ));
    }
    if !(n.max_filament_wave > 0.0) {
        return Err(bad(
            key("max_filament_wave"),
            format!("is {}; must be > 0 (inf: no check)", n.max_filament_wave),
        ));
    }
    if !(n.max_film_courant > 0.0) {
        return Err(bad(
            key("max_film_courant"),
            format!("is {}; must be > 0 (inf: no check)", n.max_film_courant),
        ));
    }
    check_range(key("tolerance"), n.tolerance, 0.0, 0.1, true)?;
    check_range(key("max_cfl"), n.max_cfl, 0.0, 10.0, true)?;
    check_range(
        key("volume_correction"),
        n.volume_correction,
        0.0,
        1.0,
        false,
    )?;
    if !(2..=4).contains(&n.sampling) {
        return Err(bad(
            key("sampling"),
            format!(
                "is {}; allowed 2, 3 or 4 particles per cell edge",
                n.sampling
            ),
        ));
    }
    let symmetric_only = matches!(
        n.coupled_solver,
        crate::solver::SolverSpec::DirectCholesky
            | crate::solver::SolverSpec::MgPcg
            | crate::solver::SolverSpec::Krylov {
                method: crate::solver::Krylov::Cg,
                ..
            }
    );
    if symmetric_only {
        return Err(bad(
            key("coupled_solver"),
            format!(
                "`{}` needs a symmetric matrix and the coupled system is not symmetric; choose a bicgstab-*, gmres-* or direct one",
                n.coupled_solver
            ),
        ));
    }
    Ok(())
}

/// One `[[emitter]]`: its own fields, and its extent inside the domain.
fn validate_emitter(i: usize, e: &Emitter, d: &Domain) -> Result<(), Invalid> {
    use Seg::{Index, Key};
    let p = |k: &'static str| vec![Key("emitter"), Index(i), Key(k)];
    match e {
        Emitter::Box { .. } | Emitter::Sphere { .. } | Emitter::Ellipsoid { .. } => {
            validate_volume_emitter(e, &p)?
        }
        Emitter::Jet { .. } => validate_jet(e, &p)?,
        _ => validate_film_emitter(e, &p)?,
    }
    let (lo, hi) = emit::bounds(e);
    if !(0..3).all(|a| lo[a] >= d.min[a] && hi[a] <= d.max[a]) {
        return Err(bad(
            vec![Key("emitter"), Index(i)],
            format!(
                "({}) reaches from {:?} to {:?}, outside the domain {:?}…{:?}",
                e.kind(),
                lo.as_slice(),
                hi.as_slice(),
                d.min,
                d.max
            ),
        ));
    }
    Ok(())
}

/// `v` must be finite, reported at `p(k)`.
fn finite_at(
    p: &dyn Fn(&'static str) -> Vec<Seg>,
    k: &'static str,
    v: &[f64; 3],
) -> Result<(), Invalid> {
    if finite3(v) {
        Ok(())
    } else {
        Err(bad(p(k), "must be finite"))
    }
}

/// Box, sphere, ellipsoid: a finite shape of positive size and a finite velocity.
fn validate_volume_emitter(
    e: &Emitter,
    p: &dyn Fn(&'static str) -> Vec<Seg>,
) -> Result<(), Invalid> {
    match e {
        Emitter::Box { min, max, velocity } => {
            if !finite3(min) || !finite3(max) || (0..3).any(|a| max[a] <= min[a]) {
                return Err(bad(
                    p("max"),
                    "must be finite and exceed `min` on every axis",
                ));
            }
            finite_at(p, "velocity", velocity)
        }
        Emitter::Sphere {
            center,
            radius,
            velocity,
        } => {
            finite_at(p, "center", center)?;
            check_positive(p("radius"), *radius, "m")?;
            finite_at(p, "velocity", velocity)
        }
        Emitter::Ellipsoid {
            center,
            radii,
            velocity,
        } => {
            finite_at(p, "center", center)?;
            if !radii.iter().all(|r| r.is_finite() && *r > 0.0) {
                return Err(bad(p("radii"), "must all be finite and > 0 (m)"));
            }
            finite_at(p, "velocity", velocity)
        }
        _ => Ok(()),
    }
}

/// A jet: nozzle, direction, radius, speed, and a start before its stop.
fn validate_jet(e: &Emitter, p: &dyn Fn(&'static str) -> Vec<Seg>) -> Result<(), Invalid> {
    let Emitter::Jet {
        center,
        direction,
        radius,
        speed,
        start,
        stop,
        ..
    } = e
    else {
        return Ok(());
    };
    finite_at(p, "center", center)?;
    check_vector(p("direction"), direction)?;
    check_positive(p("radius"), *radius, "m")?;
    check_positive(p("speed"), *speed, "m/s")?;
    if !(start.is_finite() && *start >= 0.0) {
        return Err(bad(p("start"), format!("is {start}; it must be ≥ 0 (s)")));
    }
    if let Some(stop) = stop {
        if !(stop.is_finite() && stop > start) {
            return Err(bad(
                p("stop"),
                format!("is {stop}; it must be finite and after `start` {start} s"),
            ));
        }
    }
    Ok(())
}

/// Membranes and rings: a finite centre, directions, sizes and thicknesses.
fn validate_film_emitter(e: &Emitter, p: &dyn Fn(&'static str) -> Vec<Seg>) -> Result<(), Invalid> {
    match e {
        Emitter::DiscMembrane {
            center,
            normal,
            radius,
            thickness,
        } => {
            finite_at(p, "center", center)?;
            check_vector(p("normal"), normal)?;
            check_positive(p("radius"), *radius, "m")?;
            check_positive(p("thickness"), *thickness, "m")
        }
        Emitter::SphereMembrane {
            center,
            radius,
            thickness,
            hole_radius,
        } => {
            finite_at(p, "center", center)?;
            check_positive(p("radius"), *radius, "m")?;
            check_positive(p("thickness"), *thickness, "m")?;
            if !(hole_radius.is_finite() && *hole_radius >= 0.0 && hole_radius < radius) {
                return Err(bad(
                    p("hole_radius"),
                    format!("is {hole_radius}; allowed range [0, radius {radius})"),
                ));
            }
            Ok(())
        }
        Emitter::CylinderMembrane {
            center,
            axis,
            radius,
            length,
            thickness,
        } => {
            finite_at(p, "center", center)?;
            check_vector(p("axis"), axis)?;
            check_positive(p("radius"), *radius, "m")?;
            check_positive(p("length"), *length, "m")?;
            check_positive(p("thickness"), *thickness, "m")
        }
        Emitter::Filament {
            center,
            direction,
            length,
            radius,
            amplitude,
            wavelength,
            velocity,
        } => {
            finite_at(p, "center", center)?;
            check_vector(p("direction"), direction)?;
            check_positive(p("length"), *length, "m")?;
            check_positive(p("radius"), *radius, "m")?;
            finite_at(p, "velocity", velocity)?;
            if !(amplitude.is_finite() && (0.0..1.0).contains(amplitude)) {
                return Err(bad(
                    p("amplitude"),
                    format!("is {amplitude}; allowed range [0, 1) (a share of the radius)"),
                ));
            }
            if *amplitude > 0.0 {
                check_positive(p("wavelength"), *wavelength, "m")?;
            }
            Ok(())
        }
        Emitter::Ring {
            center,
            normal,
            radius,
            velocity,
        } => {
            finite_at(p, "center", center)?;
            check_vector(p("normal"), normal)?;
            check_positive(p("radius"), *radius, "m")?;
            finite_at(p, "velocity", velocity)
        }
        _ => Ok(()),
    }
}

/// One `[[solid]]`.
fn validate_solid(i: usize, so: &Solid) -> Result<(), Invalid> {
    use Seg::{Index, Key};
    let p = |k: &'static str| vec![Key("solid"), Index(i), Key(k)];
    match so {
        Solid::Plane { point, normal } => {
            if !finite3(point) {
                return Err(bad(p("point"), "must be finite"));
            }
            check_vector(p("normal"), normal)?;
        }
        Solid::Box { min, max } => {
            if !finite3(min) || !finite3(max) || (0..3).any(|a| max[a] <= min[a]) {
                return Err(bad(
                    p("max"),
                    "must be finite and exceed `min` on every axis",
                ));
            }
        }
        Solid::Disc {
            center,
            axis,
            radius,
            thickness,
        } => {
            if !finite3(center) {
                return Err(bad(p("center"), "must be finite"));
            }
            check_vector(p("axis"), axis)?;
            if !(radius.is_finite() && *radius > 0.0) {
                return Err(bad(p("radius"), "must be a positive length (m)"));
            }
            if !(thickness.is_finite() && *thickness > 0.0) {
                return Err(bad(p("thickness"), "must be a positive length (m)"));
            }
        }
    }
    Ok(())
}

/// The grid a domain asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSpec {
    /// Cells per axis.
    pub n: [usize; 3],
    /// Cell edge (m).
    pub dx: f64,
    /// Lower corner (m).
    pub origin: Vector3<f64>,
}

/// The particle spacing `s = Δx / sampling` (m) of a scene.
pub fn spacing_of(s: &Scene) -> f64 {
    grid_of(&s.domain).dx / s.numerics.sampling as f64
}

/// Cells and Δx of a (validated) domain: `cell_size` as given, or the longest edge over
/// `resolution`; each axis is rounded up to whole cells (at least 1).
pub fn grid_of(d: &Domain) -> GridSpec {
    let ext = Vector3::from_fn(|a, _| d.max[a] - d.min[a]);
    let dx = match (d.cell_size, d.resolution) {
        (Some(h), _) => h,
        (None, Some(r)) => ext.max() / r as f64,
        (None, None) => ext.max(),
    };
    let n = [0, 1, 2].map(|a| ((ext[a] / dx - 1e-9).ceil().max(1.0)) as usize);
    GridSpec {
        n,
        dx,
        origin: Vector3::from_column_slice(&d.min),
    }
}

/// The least `numerics.sampling` at which a scene with jets and transitions runs
/// ([`Scene::missing_physics`]): a jet's sheet must be about five particles thick where it
/// reaches its rim to stay whole.
pub const MIN_JET_SAMPLING: usize = 3;

impl Scene {
    /// What physics this scene needs that is not built yet (empty: runnable).
    pub fn missing_physics(&self) -> Vec<&'static str> {
        let mut v: Vec<&'static str> = self
            .effects
            .iter()
            .filter_map(|e| e.missing())
            .chain(self.emitters.iter().filter_map(|e| e.missing()))
            .collect();
        // Of paper §8 the volume↔skin rules (0 → 1 (a) and (b), 1 → 0), a film's edge (1 → 2)
        // and the filament's 2 → 3 exist: films and rings run. A jet's sheet leaves the grid's
        // velocity for its own (`numerics.skin_release`, with the pipes it runs) and must be
        // resolved across: on colliding jets at sampling 2 (3–4 particle layers) its surface
        // tears into rim everywhere, at sampling 3 it stays whole and spreads to Clanet and
        // Villermaux's radius (docs/accuracy/transitions.md, `codim validate water-bell`).
        let jets = self
            .emitters
            .iter()
            .any(|e| matches!(e, Emitter::Jet { .. }));
        if self.has(Effect::Transitions) && jets && self.numerics.sampling < MIN_JET_SAMPLING {
            v.push("a jet's sheet resolved at numerics.sampling ≥ 3 (paper §10: the jet scenes sample Δx/3): at sampling 2 the sheet of two colliding jets is 3–4 particles thick, tears into rim all over its surface and reseeding multiplies the rims until a step takes 30 s, where at 3 it stays whole (docs/accuracy/transitions.md); `codim run --experimental` runs it anyway");
        }
        v.sort_unstable();
        v.dedup();
        v
    }

    /// Steps in the whole run: `round(duration / Δt)`, at least 1.
    pub fn total_steps(&self) -> usize {
        ((self.time.duration / self.time.dt).round() as usize).max(1)
    }

    /// Steps between frames: `round(1 / (frame_rate Δt))`, at least 1.
    pub fn steps_per_frame(&self) -> usize {
        ((1.0 / (self.time.frame_rate * self.time.dt)).round() as usize).max(1)
    }

    /// Is effect `e` enabled?
    pub fn has(&self, e: Effect) -> bool {
        self.effects.contains(&e)
    }
}
