//! MatrixMarket files (NIST 1996): `coordinate real|integer|pattern general|symmetric`
//! matrices and `array real general` or `coordinate` vectors.

use sprs::{CsMat, TriMat};
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use thiserror::Error;

/// Errors reading or writing MatrixMarket.
#[derive(Debug, Error)]
pub enum MtxError {
    /// Underlying I/O failure.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        #[source]
        source: std::io::Error,
    },
    /// The file is malformed or of an unsupported kind.
    #[error("{path}: line {line}: {msg}")]
    Parse {
        /// File.
        path: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        msg: String,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Symmetry {
    General,
    Symmetric,
    SkewSymmetric,
}

/// What a MatrixMarket file held.
#[derive(Debug, Clone)]
pub enum MtxData {
    /// A sparse matrix (CSR).
    Sparse(CsMat<f64>),
    /// A dense column-major `rows × cols` array.
    Dense {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
        /// Column-major values.
        values: Vec<f64>,
    },
}

/// Read a MatrixMarket file.
///
/// # Errors
/// [`MtxError`] with the file and line.
pub fn read(path: &Path) -> Result<MtxData, MtxError> {
    let p = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|e| MtxError::Io {
        path: p.clone(),
        source: e,
    })?;
    read_from(BufReader::new(f), &p)
}

/// What the banner line says.
struct Banner {
    coordinate: bool,
    pattern: bool,
    sym: Symmetry,
}

/// Parse `%%MatrixMarket matrix FORMAT FIELD [SYMMETRY]`.
fn banner(line: &str) -> Result<Banner, String> {
    let toks: Vec<String> = line
        .split_whitespace()
        .map(|t| t.to_ascii_lowercase())
        .collect();
    if toks.len() < 4 || toks[0] != "%%matrixmarket" || toks[1] != "matrix" {
        return Err(
            "not a MatrixMarket file: the first line must start with `%%MatrixMarket matrix`"
                .into(),
        );
    }
    let coordinate = match toks[2].as_str() {
        "coordinate" => true,
        "array" => false,
        f => {
            return Err(format!(
                "unsupported format `{f}` (use coordinate or array)"
            ))
        }
    };
    let field = toks[3].as_str();
    if !matches!(field, "real" | "integer" | "pattern" | "double") {
        return Err(format!(
            "unsupported field `{field}` (real, integer or pattern)"
        ));
    }
    let sym = match toks.get(4).map(String::as_str).unwrap_or("general") {
        "general" => Symmetry::General,
        "symmetric" => Symmetry::Symmetric,
        "skew-symmetric" => Symmetry::SkewSymmetric,
        s => return Err(format!("unsupported symmetry `{s}`")),
    };
    Ok(Banner {
        coordinate,
        pattern: field == "pattern",
        sym,
    })
}

/// The non-comment, non-empty lines after the banner, with their 1-based numbers.
struct Lines<'a> {
    body: Box<dyn Iterator<Item = std::io::Result<(usize, String)>> + 'a>,
    name: &'a str,
}

impl Lines<'_> {
    fn next(&mut self) -> Result<Option<(usize, String)>, MtxError> {
        self.body.next().transpose().map_err(|e| MtxError::Io {
            path: self.name.to_string(),
            source: e,
        })
    }
    fn err(&self, line: usize, msg: String) -> MtxError {
        MtxError::Parse {
            path: self.name.to_string(),
            line,
            msg,
        }
    }
}

/// Read MatrixMarket from a reader; `name` is used in messages.
///
/// # Errors
/// [`MtxError`].
pub fn read_from<R: BufRead>(r: R, name: &str) -> Result<MtxData, MtxError> {
    let perr = |line: usize, msg: String| MtxError::Parse {
        path: name.to_string(),
        line,
        msg,
    };
    let mut lines = r.lines().enumerate();
    let (_, first) = lines.next().ok_or_else(|| perr(1, "empty file".into()))?;
    let first = first.map_err(|e| MtxError::Io {
        path: name.to_string(),
        source: e,
    })?;
    let b = banner(&first).map_err(|m| perr(1, m))?;
    let mut body = Lines {
        body: Box::new(lines.filter_map(|(i, l)| match l {
            Ok(l) => {
                let t = l.trim().to_string();
                (!t.is_empty() && !t.starts_with('%')).then_some(Ok((i + 1, t)))
            }
            Err(e) => Some(Err(e)),
        })),
        name,
    };
    let (ln, size) = body
        .next()?
        .ok_or_else(|| perr(2, "missing size line".into()))?;
    let dims: Vec<usize> = size
        .split_whitespace()
        .map(|t| {
            t.parse()
                .map_err(|_| perr(ln, format!("`{t}` is not a size")))
        })
        .collect::<Result<_, _>>()?;
    if b.coordinate {
        let [rows, cols, nnz] = dims[..] else {
            return Err(perr(
                ln,
                "coordinate size line must be `rows cols nnz`".into(),
            ));
        };
        read_coordinate(&mut body, &b, ln, rows, cols, nnz)
    } else {
        let [rows, cols] = dims[..] else {
            return Err(perr(ln, "array size line must be `rows cols`".into()));
        };
        if b.sym != Symmetry::General {
            return Err(perr(1, "only general arrays are supported".into()));
        }
        read_array(&mut body, ln, rows, cols)
    }
}

/// The most rows or columns a file may declare (the solvers index columns with `u32`, and a
/// compressed matrix holds `rows + 1` offsets whatever the file's length).
pub const MAX_DIM: usize = 1 << 28;
/// The most entries reserved before they are read.
const RESERVE: usize = 1 << 20;

/// `nnz` entries `i j [v]` of a `rows × cols` coordinate matrix (mirrored when symmetric).
fn read_coordinate(
    body: &mut Lines<'_>,
    b: &Banner,
    size_line: usize,
    rows: usize,
    cols: usize,
    nnz: usize,
) -> Result<MtxData, MtxError> {
    if rows > MAX_DIM || cols > MAX_DIM {
        return Err(body.err(
            size_line,
            format!("{rows} × {cols} is beyond this reader's {MAX_DIM} rows or columns"),
        ));
    }
    if b.sym != Symmetry::General && rows != cols {
        return Err(body.err(
            size_line,
            format!(
                "a {} matrix must be square, this one is {rows} × {cols}",
                if b.sym == Symmetry::Symmetric {
                    "symmetric"
                } else {
                    "skew-symmetric"
                }
            ),
        ));
    }
    // Reserve for what the size line claims only up to a bound: the file may be truncated or
    // hostile (a claim of 10¹² entries is an error when the entries run out, not an
    // allocation of 24 TB).
    let claimed = if b.sym == Symmetry::General {
        nnz
    } else {
        nnz.saturating_mul(2)
    };
    let mut tri = TriMat::with_capacity((rows, cols), claimed.min(RESERVE));
    for k in 0..nnz {
        let (ln, l) = body
            .next()?
            .ok_or_else(|| body.err(size_line, format!("truncated: {k} of {nnz} entries")))?;
        let perr = |msg: String| body.err(ln, msg);
        let mut t = l.split_whitespace();
        let mut idx = |what: &str, max: usize| -> Result<usize, MtxError> {
            let s = t.next().ok_or_else(|| perr(format!("missing {what}")))?;
            let v: usize = s
                .parse()
                .map_err(|_| perr(format!("`{s}` is not an index")))?;
            if v == 0 || v > max {
                return Err(perr(format!("{what} {v} outside 1..={max}")));
            }
            Ok(v - 1)
        };
        let i = idx("row", rows)?;
        let j = idx("column", cols)?;
        let v = if b.pattern {
            1.0
        } else {
            let s = t.next().ok_or_else(|| perr("missing value".into()))?;
            s.parse::<f64>()
                .map_err(|_| perr(format!("`{s}` is not a number")))?
        };
        if !v.is_finite() {
            return Err(perr(format!("non-finite value {v}")));
        }
        tri.add_triplet(i, j, v);
        if i != j {
            match b.sym {
                Symmetry::Symmetric => tri.add_triplet(j, i, v),
                Symmetry::SkewSymmetric => tri.add_triplet(j, i, -v),
                Symmetry::General => {}
            }
        }
    }
    Ok(MtxData::Sparse(tri.to_csr()))
}

/// The `rows × cols` values of a dense array, column-major.
fn read_array(
    body: &mut Lines<'_>,
    size_line: usize,
    rows: usize,
    cols: usize,
) -> Result<MtxData, MtxError> {
    let total = rows
        .checked_mul(cols)
        .filter(|_| rows <= MAX_DIM && cols <= MAX_DIM)
        .ok_or_else(|| {
            body.err(
                size_line,
                format!("{rows} × {cols} is beyond this reader's {MAX_DIM} rows or columns"),
            )
        })?;
    let mut values = Vec::with_capacity(total.min(RESERVE));
    for k in 0..total {
        let (ln, l) = body
            .next()?
            .ok_or_else(|| body.err(size_line, format!("truncated: {k} of {total} values")))?;
        let v: f64 = l
            .split_whitespace()
            .next()
            .unwrap_or("")
            .parse()
            .map_err(|_| body.err(ln, format!("`{l}` is not a number")))?;
        if !v.is_finite() {
            return Err(body.err(ln, format!("non-finite value {v}")));
        }
        values.push(v);
    }
    Ok(MtxData::Dense { rows, cols, values })
}

/// Read a matrix file as CSR.
///
/// # Errors
/// [`MtxError`], also when the file holds an array.
pub fn read_matrix(path: &Path) -> Result<CsMat<f64>, MtxError> {
    match read(path)? {
        MtxData::Sparse(m) => Ok(m),
        MtxData::Dense { .. } => Err(MtxError::Parse {
            path: path.display().to_string(),
            line: 1,
            msg: "expected a coordinate (sparse) matrix, found an array".into(),
        }),
    }
}

/// Read a vector: an `array` with one column, or an `n × 1` (or `1 × n`) coordinate matrix.
///
/// # Errors
/// [`MtxError`].
pub fn read_vector(path: &Path) -> Result<Vec<f64>, MtxError> {
    let bad = |msg: String| MtxError::Parse {
        path: path.display().to_string(),
        line: 2,
        msg,
    };
    match read(path)? {
        MtxData::Dense { rows, cols, values } => {
            if cols != 1 && rows != 1 {
                return Err(bad(format!(
                    "expected a vector, found a {rows}×{cols} array"
                )));
            }
            Ok(values)
        }
        MtxData::Sparse(m) => {
            let (r, c) = m.shape();
            if c != 1 && r != 1 {
                return Err(bad(format!("expected a vector, found a {r}×{c} matrix")));
            }
            let mut v = vec![0.0; r.max(c)];
            for (&x, (i, j)) in m.iter() {
                v[i.max(j)] += x;
            }
            Ok(v)
        }
    }
}

/// Write a sparse matrix as `coordinate real general`, atomically.
///
/// # Errors
/// I/O errors.
pub fn write_matrix(path: &Path, m: &CsMat<f64>) -> std::io::Result<()> {
    let mut b = Vec::new();
    writeln!(b, "%%MatrixMarket matrix coordinate real general")?;
    writeln!(b, "{} {} {}", m.rows(), m.cols(), m.nnz())?;
    for (&v, (i, j)) in m.iter() {
        writeln!(b, "{} {} {:e}", i + 1, j + 1, v)?;
    }
    super::atomic_write(path, &b)
}

/// Write a vector as `array real general`, atomically.
///
/// # Errors
/// I/O errors.
pub fn write_vector(path: &Path, v: &[f64]) -> std::io::Result<()> {
    let mut b = Vec::new();
    writeln!(b, "%%MatrixMarket matrix array real general")?;
    writeln!(b, "{} 1", v.len())?;
    for x in v {
        writeln!(b, "{x:e}")?;
    }
    super::atomic_write(path, &b)
}

/// Write a dense `rows × cols` array (`data` in column-major order, as MatrixMarket's
/// `array` format stores it), atomically.
///
/// # Errors
/// I/O errors; `InvalidInput` when `data` is not `rows · cols` long.
pub fn write_array(path: &Path, rows: usize, cols: usize, data: &[f64]) -> std::io::Result<()> {
    if data.len() != rows * cols {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{} values for a {rows} × {cols} array", data.len()),
        ));
    }
    let mut b = Vec::new();
    writeln!(b, "%%MatrixMarket matrix array real general")?;
    writeln!(b, "{rows} {cols}")?;
    for x in data {
        writeln!(b, "{x:e}")?;
    }
    super::atomic_write(path, &b)
}
