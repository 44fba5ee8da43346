//! PLY point clouds (Turk 1994): read ASCII, binary little- and big-endian; write binary
//! little-endian, which ParaView, Houdini and Blender import.
//!
//! Hand-written rather than a crate: the maintained PLY crates either skip binary big-endian
//! or report malformed files without a line number; this reader is ~300 lines, reads every
//! scalar property of the `vertex` element as `f64`, skips other elements (lists included),
//! and says where a file is wrong.

use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use thiserror::Error;

/// Errors reading or writing PLY.
#[derive(Debug, Error)]
pub enum PlyError {
    /// Underlying I/O failure.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        #[source]
        source: std::io::Error,
    },
    /// The header is malformed.
    #[error("{path}: header line {line}: {msg}")]
    Header {
        /// File.
        path: String,
        /// 1-based header line.
        line: usize,
        /// What is wrong.
        msg: String,
    },
    /// The body is malformed or truncated.
    #[error("{path}: {msg}")]
    Body {
        /// File.
        path: String,
        /// What is wrong.
        msg: String,
    },
    /// The file has no vertices.
    #[error("{path}: the file has no vertices (element vertex 0 or missing); nothing to process")]
    Empty {
        /// File.
        path: String,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Ascii,
    BinaryLe,
    BinaryBe,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
    fn decode(self, b: &[u8], le: bool) -> f64 {
        macro_rules! rd {
            ($t:ty, $n:expr) => {{
                let mut a = [0u8; $n];
                a.copy_from_slice(&b[..$n]);
                (if le {
                    <$t>::from_le_bytes(a)
                } else {
                    <$t>::from_be_bytes(a)
                }) as f64
            }};
        }
        match self {
            Scalar::I8 => b[0] as i8 as f64,
            Scalar::U8 => b[0] as f64,
            Scalar::I16 => rd!(i16, 2),
            Scalar::U16 => rd!(u16, 2),
            Scalar::I32 => rd!(i32, 4),
            Scalar::U32 => rd!(u32, 4),
            Scalar::F32 => rd!(f32, 4),
            Scalar::F64 => rd!(f64, 8),
        }
    }
}

#[derive(Debug, Clone)]
enum Property {
    Scalar(Scalar, String),
    List(Scalar, Scalar, String),
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Property>,
}

/// A point cloud: positions and named per-point scalar properties.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointCloud {
    /// Positions.
    pub positions: Vec<[f64; 3]>,
    /// Scalar properties other than `x y z`, in file order: (name, values).
    pub scalars: Vec<(String, Vec<f64>)>,
}

/// Read a PLY file.
///
/// # Errors
/// [`PlyError`] naming the file and, for header problems, the line.
pub fn read(path: &Path) -> Result<PointCloud, PlyError> {
    let p = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|e| PlyError::Io {
        path: p.clone(),
        source: e,
    })?;
    read_from(BufReader::new(f), &p)
}

/// Read PLY from any buffered reader; `name` is used in messages.
///
/// # Errors
/// As [`read`].
pub fn read_from<R: BufRead>(mut r: R, name: &str) -> Result<PointCloud, PlyError> {
    let (format, elements, lineno) = read_header(&mut r, name)?;
    let herr = |line: usize, msg: String| PlyError::Header {
        path: name.to_string(),
        line,
        msg,
    };
    let vi = elements.iter().position(|e| e.name == "vertex");
    let Some(vi) = vi.filter(|&i| elements[i].count > 0) else {
        return Err(PlyError::Empty {
            path: name.to_string(),
        });
    };
    let vprops: Vec<(Scalar, String)> = elements[vi]
        .props
        .iter()
        .filter_map(|p| match p {
            Property::Scalar(t, n) => Some((*t, n.clone())),
            Property::List(..) => None,
        })
        .collect();
    let col = |n: &str| vprops.iter().position(|(_, m)| m == n);
    let (Some(ix), Some(iy), Some(iz)) = (col("x"), col("y"), col("z")) else {
        return Err(herr(
            lineno,
            "the vertex element needs properties x, y and z".into(),
        ));
    };
    let body = Body {
        elements: &elements,
        vertex: vi,
        name,
    };
    let mut columns = match format {
        Format::Ascii => body.ascii(&mut r, lineno, vprops.len())?,
        Format::BinaryLe | Format::BinaryBe => {
            body.binary(&mut r, format == Format::BinaryLe, vprops.len())?
        }
    };
    let n = elements[vi].count;
    let positions: Vec<[f64; 3]> = (0..n)
        .map(|i| [columns[ix][i], columns[iy][i], columns[iz][i]])
        .collect();
    if let Some(i) = positions
        .iter()
        .position(|p| !p.iter().all(|v| v.is_finite()))
    {
        return Err(body.err(format!("vertex {i} has a non-finite coordinate")));
    }
    let scalars = vprops
        .iter()
        .enumerate()
        .filter(|&(i, _)| i != ix && i != iy && i != iz)
        .map(|(i, (_, n))| (n.clone(), std::mem::take(&mut columns[i])))
        .collect();
    Ok(PointCloud { positions, scalars })
}

/// The header: format, elements with their properties, and the line it ends on.
fn read_header<R: BufRead>(
    r: &mut R,
    name: &str,
) -> Result<(Format, Vec<Element>, usize), PlyError> {
    let herr = |line: usize, msg: String| PlyError::Header {
        path: name.to_string(),
        line,
        msg,
    };
    let mut line = String::new();
    let mut lineno = 0;
    let mut next_line = |line: &mut String, lineno: &mut usize| -> Result<bool, PlyError> {
        line.clear();
        *lineno += 1;
        let n = r.read_line(line).map_err(|e| PlyError::Io {
            path: name.to_string(),
            source: e,
        })?;
        Ok(n > 0)
    };
    if !next_line(&mut line, &mut lineno)? || line.trim_end() != "ply" {
        return Err(herr(
            1,
            "not a PLY file: the first line must be `ply`".into(),
        ));
    }
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        if !next_line(&mut line, &mut lineno)? {
            return Err(herr(lineno, "header ends without `end_header`".into()));
        }
        let toks: Vec<&str> = line.split_whitespace().collect();
        match toks.as_slice() {
            [] => continue,
            ["end_header"] => break,
            ["comment", ..] | ["obj_info", ..] => continue,
            ["format", f, v] => {
                if *v != "1.0" {
                    return Err(herr(
                        lineno,
                        format!("unsupported PLY version {v}; only 1.0"),
                    ));
                }
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::BinaryLe,
                    "binary_big_endian" => Format::BinaryBe,
                    other => return Err(herr(lineno, format!("unknown format `{other}`"))),
                });
            }
            ["element", n, c] => {
                let count = c.parse().map_err(|_| {
                    herr(
                        lineno,
                        format!("element count `{c}` is not a non-negative integer"),
                    )
                })?;
                elements.push(Element {
                    name: n.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            ["property", rest @ ..] => {
                let e = elements
                    .last_mut()
                    .ok_or_else(|| herr(lineno, "property before any element".into()))?;
                e.props
                    .push(parse_property(rest).map_err(|m| herr(lineno, m))?);
            }
            _ => return Err(herr(lineno, format!("cannot read `{}`", line.trim_end()))),
        }
    }
    let format = format.ok_or_else(|| herr(lineno, "no `format` line in the header".into()))?;
    Ok((format, elements, lineno))
}

/// `property TYPE NAME` or `property list COUNT_TYPE ITEM_TYPE NAME` (after `property`).
fn parse_property(toks: &[&str]) -> Result<Property, String> {
    let ty = |t: &str| Scalar::parse(t).ok_or_else(|| format!("unknown type `{t}`"));
    match toks {
        ["list", ct, it, n] => Ok(Property::List(ty(ct)?, ty(it)?, n.to_string())),
        [t, n] => Ok(Property::Scalar(ty(t)?, n.to_string())),
        _ => Err(format!("cannot read `property {}`", toks.join(" "))),
    }
}

/// The body's layout: every element in order, the vertex element's scalar columns kept.
struct Body<'a> {
    elements: &'a [Element],
    vertex: usize,
    name: &'a str,
}

impl Body<'_> {
    fn err(&self, msg: String) -> PlyError {
        PlyError::Body {
            path: self.name.to_string(),
            msg,
        }
    }

    /// The ASCII body after header line `lineno`: `columns` scalar columns of the vertices.
    fn ascii<R: BufRead>(
        &self,
        r: &mut R,
        lineno: usize,
        columns: usize,
    ) -> Result<Vec<Vec<f64>>, PlyError> {
        let mut out: Vec<Vec<f64>> = vec![Vec::new(); columns];
        let mut rest = String::new();
        r.read_to_string(&mut rest).map_err(|e| PlyError::Io {
            path: self.name.to_string(),
            source: e,
        })?;
        let mut lines = rest.lines().enumerate();
        for (ei, e) in self.elements.iter().enumerate() {
            // An element without properties has empty rows, which this reader skips anyway.
            if e.props.is_empty() {
                continue;
            }
            for k in 0..e.count {
                let (ln, text) = loop {
                    match lines.next() {
                        Some((_, l)) if l.trim().is_empty() => continue,
                        Some(x) => break x,
                        None => {
                            return Err(self.err(format!(
                                "truncated: element `{}` has {} of {} rows",
                                e.name, k, e.count
                            )))
                        }
                    }
                };
                let ln = ln + lineno + 1;
                let mut toks = text.split_whitespace();
                let mut num = |what: &str| -> Result<f64, PlyError> {
                    let t = toks.next().ok_or_else(|| {
                        self.err(format!(
                            "line {ln}: too few values in `{}` row {k} ({what})",
                            e.name
                        ))
                    })?;
                    t.parse::<f64>()
                        .map_err(|_| self.err(format!("line {ln}: `{t}` is not a number ({what})")))
                };
                let mut sc = 0;
                for p in &e.props {
                    match p {
                        Property::Scalar(_, n) => {
                            let v = num(n)?;
                            if ei == self.vertex {
                                out[sc].push(v);
                            }
                            sc += 1;
                        }
                        Property::List(_, _, n) => {
                            let c = num(n)?;
                            for _ in 0..(c as usize) {
                                num(n)?;
                            }
                        }
                    }
                }
            }
        }
        Ok(out)
    }

    /// The binary body (little- or big-endian).
    fn binary<R: BufRead>(
        &self,
        r: &mut R,
        le: bool,
        columns: usize,
    ) -> Result<Vec<Vec<f64>>, PlyError> {
        let mut out: Vec<Vec<f64>> = vec![Vec::new(); columns];
        let mut buf = [0u8; 8];
        for (ei, e) in self.elements.iter().enumerate() {
            // An element without properties holds no bytes, whatever its count claims (a
            // claim of 10¹⁸ such rows must not be counted through one by one).
            if e.props.is_empty() {
                continue;
            }
            for k in 0..e.count {
                let mut sc = 0;
                for p in &e.props {
                    let mut rd = |t: Scalar, r: &mut R| -> Result<f64, PlyError> {
                        r.read_exact(&mut buf[..t.size()]).map_err(|_| {
                            self.err(format!(
                                "truncated: element `{}` ends at row {k} of {}",
                                e.name, e.count
                            ))
                        })?;
                        Ok(t.decode(&buf, le))
                    };
                    match p {
                        Property::Scalar(t, _) => {
                            let v = rd(*t, r)?;
                            if ei == self.vertex {
                                out[sc].push(v);
                            }
                            sc += 1;
                        }
                        Property::List(ct, it, _) => {
                            let c = rd(*ct, r)?;
                            for _ in 0..(c as usize) {
                                rd(*it, r)?;
                            }
                        }
                    }
                }
            }
        }
        Ok(out)
    }
}

/// Write `cloud` as binary little-endian PLY with `float64` properties, atomically
/// (a temporary file beside `path`, then a rename), so a crash leaves no truncated file.
///
/// # Errors
/// [`PlyError::Io`].
pub fn write(path: &Path, cloud: &PointCloud) -> Result<(), PlyError> {
    let p = path.display().to_string();
    let io = |e| PlyError::Io {
        path: p.clone(),
        source: e,
    };
    let mut bytes = Vec::new();
    write_to(&mut bytes, cloud).map_err(io)?;
    crate::io::atomic_write(path, &bytes).map_err(io)
}

/// Write binary little-endian PLY to a writer.
///
/// # Errors
/// I/O errors of `w`.
pub fn write_to<W: Write>(w: &mut W, cloud: &PointCloud) -> std::io::Result<()> {
    let n = cloud.positions.len();
    writeln!(
        w,
        "ply\nformat binary_little_endian 1.0\ncomment written by codim"
    )?;
    writeln!(w, "element vertex {n}")?;
    for c in ["x", "y", "z"] {
        writeln!(w, "property double {c}")?;
    }
    for (name, v) in &cloud.scalars {
        assert_eq!(
            v.len(),
            n,
            "property {name} has {} values for {n} points",
            v.len()
        );
        writeln!(w, "property double {name}")?;
    }
    writeln!(w, "end_header")?;
    let mut buf = Vec::with_capacity(n * 8 * (3 + cloud.scalars.len()));
    for i in 0..n {
        for c in cloud.positions[i] {
            buf.extend_from_slice(&c.to_le_bytes());
        }
        for (_, v) in &cloud.scalars {
            buf.extend_from_slice(&v[i].to_le_bytes());
        }
    }
    w.write_all(&buf)
}

/// Write PLY as ASCII (for tests and small files).
///
/// # Errors
/// I/O errors of `w`.
pub fn write_ascii<W: Write>(w: &mut W, cloud: &PointCloud) -> std::io::Result<()> {
    let n = cloud.positions.len();
    writeln!(w, "ply\nformat ascii 1.0\nelement vertex {n}")?;
    for c in ["x", "y", "z"] {
        writeln!(w, "property double {c}")?;
    }
    for (name, _) in &cloud.scalars {
        writeln!(w, "property double {name}")?;
    }
    writeln!(w, "end_header")?;
    for i in 0..n {
        let p = cloud.positions[i];
        write!(w, "{:e} {:e} {:e}", p[0], p[1], p[2])?;
        for (_, v) in &cloud.scalars {
            write!(w, " {:e}", v[i])?;
        }
        writeln!(w)?;
    }
    Ok(())
}

/// Open a file for reading PLY and read it fully (convenience for callers with bytes).
pub fn read_bytes(bytes: &[u8], name: &str) -> Result<PointCloud, PlyError> {
    read_from(BufReader::new(bytes), name)
}
