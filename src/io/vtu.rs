//! VTK XML unstructured grids (`.vtu`) of particles, which ParaView opens directly, and the
//! `.pvd` collection that gives ParaView each frame's simulated time.
//!
//! Each particle is one `VTK_VERTEX` cell. Arrays are stored raw in an `AppendedData` block
//! (little-endian, `header_type="UInt64"`: each array is preceded by its byte count), so a
//! frame of a million particles is written without text formatting.

use std::fmt::Write as _;
use std::path::Path;

/// One named per-point array.
#[derive(Debug, Clone, PartialEq)]
pub enum VtuArray {
    /// `f64` values with `components` per point.
    F64 {
        /// Array name.
        name: String,
        /// Components per point (1 or 3).
        components: usize,
        /// `n · components` values.
        values: Vec<f64>,
    },
    /// One `u8` per point.
    U8 {
        /// Array name.
        name: String,
        /// `n` values.
        values: Vec<u8>,
    },
}

/// Encode points (m) with per-point arrays and the simulated `time` (s) as a `.vtu` file.
///
/// # Panics
/// If an array's length does not match the point count (a programming error).
pub fn encode(points: &[[f64; 3]], arrays: &[VtuArray], time: f64) -> Vec<u8> {
    let n = points.len();
    let mut xml = String::new();
    let mut blob: Vec<u8> = Vec::new();
    let push_block = |bytes: &[u8], blob: &mut Vec<u8>| -> usize {
        let off = blob.len();
        blob.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
        blob.extend_from_slice(bytes);
        off
    };
    let f64s = |v: &[f64]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let _ = writeln!(xml, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        xml,
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
    );
    let _ = writeln!(xml, "<UnstructuredGrid>");
    let _ = writeln!(
        xml,
        "<FieldData><DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{time:e}</DataArray></FieldData>"
    );
    let _ = writeln!(xml, "<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">");
    let _ = writeln!(xml, "<PointData>");
    for a in arrays {
        match a {
            VtuArray::F64 {
                name,
                components,
                values,
            } => {
                assert_eq!(
                    values.len(),
                    n * components,
                    "array {name} has the wrong length"
                );
                let off = push_block(&f64s(values), &mut blob);
                let _ = writeln!(
                    xml,
                    "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"{components}\" format=\"appended\" offset=\"{off}\"/>"
                );
            }
            VtuArray::U8 { name, values } => {
                assert_eq!(values.len(), n, "array {name} has the wrong length");
                let off = push_block(values, &mut blob);
                let _ = writeln!(
                    xml,
                    "<DataArray type=\"UInt8\" Name=\"{name}\" NumberOfComponents=\"1\" format=\"appended\" offset=\"{off}\"/>"
                );
            }
        }
    }
    let _ = writeln!(xml, "</PointData>");
    let flat: Vec<f64> = points.iter().flatten().copied().collect();
    let off = push_block(&f64s(&flat), &mut blob);
    let _ = writeln!(
        xml,
        "<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"appended\" offset=\"{off}\"/></Points>"
    );
    let conn: Vec<u8> = (0..n as i64).flat_map(|i| i.to_le_bytes()).collect();
    let offs: Vec<u8> = (1..=n as i64).flat_map(|i| i.to_le_bytes()).collect();
    let types = vec![1u8; n]; // VTK_VERTEX
    let c0 = push_block(&conn, &mut blob);
    let c1 = push_block(&offs, &mut blob);
    let c2 = push_block(&types, &mut blob);
    let _ = writeln!(xml, "<Cells>");
    let _ = writeln!(
        xml,
        "<DataArray type=\"Int64\" Name=\"connectivity\" format=\"appended\" offset=\"{c0}\"/>"
    );
    let _ = writeln!(
        xml,
        "<DataArray type=\"Int64\" Name=\"offsets\" format=\"appended\" offset=\"{c1}\"/>"
    );
    let _ = writeln!(
        xml,
        "<DataArray type=\"UInt8\" Name=\"types\" format=\"appended\" offset=\"{c2}\"/>"
    );
    let _ = writeln!(xml, "</Cells>");
    let _ = writeln!(xml, "</Piece>");
    let _ = writeln!(xml, "</UnstructuredGrid>");
    let _ = write!(xml, "<AppendedData encoding=\"raw\">\n_");
    let mut out = xml.into_bytes();
    out.extend_from_slice(&blob);
    out.extend_from_slice(b"\n</AppendedData>\n</VTKFile>\n");
    out
}

/// Write a `.vtu` atomically (temporary file, then rename).
///
/// # Errors
/// I/O errors.
pub fn write(
    path: &Path,
    points: &[[f64; 3]],
    arrays: &[VtuArray],
    time: f64,
) -> std::io::Result<()> {
    super::atomic_write(path, &encode(points, arrays, time))
}

/// A `.pvd` collection of `(time s, file name)` frames, so ParaView plays them at their
/// simulated times.
pub fn encode_pvd(frames: &[(f64, String)]) -> Vec<u8> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n<Collection>\n",
    );
    for (t, f) in frames {
        let _ = writeln!(s, "<DataSet timestep=\"{t:e}\" part=\"0\" file=\"{f}\"/>");
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s.into_bytes()
}

/// Read back the `f64` array `name` (or the points, for `name = "Points"`) from a `.vtu` this
/// module wrote. For tests and tools; not a general VTK reader.
pub fn read_f64_array(bytes: &[u8], name: &str) -> Option<Vec<f64>> {
    let split = bytes.windows(2).position(|w| w == b"\n_")? + 2;
    let head = std::str::from_utf8(&bytes[..split]).ok()?;
    let tag = if name == "Points" {
        let p = head.find("<Points>")?;
        &head[p..]
    } else {
        let p = head.find(&format!("Name=\"{name}\""))?;
        &head[p..]
    };
    let o = tag.find("offset=\"")? + 8;
    let e = tag[o..].find('"')? + o;
    let off: usize = tag[o..e].parse().ok()?;
    let data = &bytes[split + off..];
    let len = u64::from_le_bytes(data.get(..8)?.try_into().ok()?) as usize;
    let body = data.get(8..8 + len)?;
    Some(
        body.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
            .collect(),
    )
}
