//! Houdini's JSON geometry (`.geo`, the format Houdini 12 and later write and read natively) for
//! particles: points with attributes, no primitives.
//!
//! A file is one JSON array of alternating keys and values (SideFX, "Houdini geometry file
//! format", `io/formats/geo`): `fileversion`, `hasindex`, `pointcount`, `vertexcount` (0),
//! `primitivecount` (0), `info`, `topology` (`pointref` with no `indices`: no vertices),
//! `attributes` and `primitives` (empty). Each point attribute is a pair of arrays: its
//! header (`scope`, `type` `"numeric"`, `name`, and `options` with the attribute's type
//! info — `point` for `P`, `vector` for `v`, `normal` for `N`, which Houdini transforms
//! accordingly) and its data (`size` components, `storage` `fpreal64` or `int32`, the
//! `defaults`, and `values` as one tuple per point).
//!
//! Values are written with Rust's shortest round-trip formatting, so a reader recovers the
//! simulation's `f64` exactly. JSON has no NaN or infinity; a non-finite value is refused
//! with an error naming the attribute and point rather than written as a file Houdini
//! cannot load. The binary `.bgeo` (the same structure in SideFX's binary JSON encoding) is
//! not written: its token encoding has no published description to test a writer against.

use std::fmt::Write as _;
use std::path::Path;

/// One named per-point attribute.
#[derive(Debug, Clone, PartialEq)]
pub enum GeoAttr {
    /// `f64` values, `size` per point, with Houdini's type info (`"point"`, `"vector"`,
    /// `"normal"`, or none for plain numbers).
    Float {
        /// Attribute name (`P`, `v`, `N`, `pscale`, …).
        name: String,
        /// Components per point (1 or 3).
        size: usize,
        /// Houdini's type info, which decides how a transform acts on the attribute.
        type_info: Option<&'static str>,
        /// `n · size` values.
        values: Vec<f64>,
    },
    /// One `i32` per point.
    Int {
        /// Attribute name.
        name: String,
        /// `n` values.
        values: Vec<i32>,
    },
}

impl GeoAttr {
    fn name(&self) -> &str {
        match self {
            GeoAttr::Float { name, .. } | GeoAttr::Int { name, .. } => name,
        }
    }
    fn size(&self) -> usize {
        match self {
            GeoAttr::Float { size, .. } => *size,
            GeoAttr::Int { .. } => 1,
        }
    }
    fn len(&self) -> usize {
        match self {
            GeoAttr::Float { values, .. } => values.len(),
            GeoAttr::Int { values, .. } => values.len(),
        }
    }
}

/// The Houdini version whose format this writer follows (any Houdini from 12 reads it).
pub const FILE_VERSION: &str = "18.5.0";

fn write_header(s: &mut String, name: &str, type_info: Option<&str>) {
    let _ = write!(
        s,
        "[[\"scope\",\"public\",\"type\",\"numeric\",\"name\",\"{name}\",\"options\",{{"
    );
    if let Some(t) = type_info {
        let _ = write!(s, "\"type\":{{\"type\":\"string\",\"value\":\"{t}\"}}");
    }
    s.push_str("}],");
}

/// Encode `n` points: `P` from `points` (m) followed by `attrs`.
///
/// # Errors
/// [`std::io::ErrorKind::InvalidData`] naming the attribute and point when a value is NaN or
/// infinite (JSON cannot hold it), or when an attribute's length does not match `n · size`.
pub fn encode(points: &[[f64; 3]], attrs: &[GeoAttr]) -> std::io::Result<Vec<u8>> {
    let n = points.len();
    let bad = |msg: String| std::io::Error::new(std::io::ErrorKind::InvalidData, msg);
    let p = GeoAttr::Float {
        name: "P".into(),
        size: 3,
        type_info: Some("point"),
        values: points.iter().flatten().copied().collect(),
    };
    let all: Vec<&GeoAttr> = std::iter::once(&p).chain(attrs.iter()).collect();
    let mut s = String::with_capacity(64 + n * 24 * all.iter().map(|a| a.size()).sum::<usize>());
    let _ = write!(
        s,
        "[\"fileversion\",\"{FILE_VERSION}\",\"hasindex\",false,\"pointcount\",{n},\
         \"vertexcount\",0,\"primitivecount\",0,\
         \"info\",{{\"software\":\"codim {}\"}},\
         \"topology\",[\"pointref\",[\"indices\",[]]],\
         \"attributes\",[\"pointattributes\",[",
        env!("CARGO_PKG_VERSION")
    );
    for (k, a) in all.iter().enumerate() {
        if a.len() != n * a.size() {
            return Err(bad(format!(
                "attribute {} has {} values for {n} points of size {}",
                a.name(),
                a.len(),
                a.size()
            )));
        }
        if k > 0 {
            s.push(',');
        }
        match a {
            GeoAttr::Float {
                name,
                size,
                type_info,
                values,
            } => {
                write_header(&mut s, name, *type_info);
                let _ = write!(
                    s,
                    "[\"size\",{size},\"storage\",\"fpreal64\",\
                     \"defaults\",[\"size\",1,\"storage\",\"fpreal64\",\"values\",[0]],\
                     \"values\",[\"size\",{size},\"storage\",\"fpreal64\",\"tuples\",["
                );
                for (i, t) in values.chunks_exact(*size).enumerate() {
                    if i > 0 {
                        s.push(',');
                    }
                    s.push('[');
                    for (c, v) in t.iter().enumerate() {
                        if !v.is_finite() {
                            return Err(bad(format!(
                                "attribute {name} of point {i} is {v}, which JSON cannot hold"
                            )));
                        }
                        if c > 0 {
                            s.push(',');
                        }
                        let _ = write!(s, "{v:?}");
                    }
                    s.push(']');
                }
                s.push_str("]]]]");
            }
            GeoAttr::Int { name, values } => {
                write_header(&mut s, name, None);
                s.push_str(
                    "[\"size\",1,\"storage\",\"int32\",\
                     \"defaults\",[\"size\",1,\"storage\",\"int32\",\"values\",[0]],\
                     \"values\",[\"size\",1,\"storage\",\"int32\",\"tuples\",[",
                );
                for (i, v) in values.iter().enumerate() {
                    if i > 0 {
                        s.push(',');
                    }
                    let _ = write!(s, "[{v}]");
                }
                s.push_str("]]]]");
            }
        }
    }
    s.push_str("]],\"primitives\",[]]\n");
    Ok(s.into_bytes())
}

/// Write a `.geo` atomically (temporary file, then rename).
///
/// # Errors
/// As [`encode`], and I/O errors.
pub fn write(path: &Path, points: &[[f64; 3]], attrs: &[GeoAttr]) -> std::io::Result<()> {
    super::atomic_write(path, &encode(points, attrs)?)
}
