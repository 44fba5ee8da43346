//! Triangle meshes as files: binary little-endian PLY and OBJ (Blender, Houdini) and VTK XML
//! unstructured grids of triangles (ParaView), each with the per-vertex `thickness` (m) and
//! `part` (0 volume, 1 film, 2 filament, 3 droplet) where the format holds attributes (OBJ
//! has none).

use super::TriMesh;
use std::fmt::Write as _;
use std::path::Path;

/// Encode as binary little-endian PLY: vertex `x y z thickness` (double) and `part` (uchar),
/// faces as `vertex_indices` lists.
pub fn encode_ply(m: &TriMesh) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat binary_little_endian 1.0\ncomment codim mesh (parts: 0 volume, 1 film, 2 filament, 3 droplet)\n\
         element vertex {}\nproperty double x\nproperty double y\nproperty double z\n\
         property double thickness\nproperty uchar part\n\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        m.vertices.len(),
        m.triangles.len()
    )
    .into_bytes();
    out.reserve(m.vertices.len() * 33 + m.triangles.len() * 13);
    for ((v, t), p) in m.vertices.iter().zip(&m.thickness).zip(&m.part) {
        for c in [v.x, v.y, v.z, *t] {
            out.extend_from_slice(&c.to_le_bytes());
        }
        out.push(*p as u8);
    }
    for t in &m.triangles {
        out.push(3);
        for v in t {
            out.extend_from_slice(&(*v as i32).to_le_bytes());
        }
    }
    out
}

/// Encode as Wavefront OBJ (positions and faces; OBJ holds no per-vertex attributes).
pub fn encode_obj(m: &TriMesh) -> Vec<u8> {
    let mut s = String::with_capacity(m.vertices.len() * 40 + m.triangles.len() * 24);
    s.push_str("# codim mesh\n");
    for v in &m.vertices {
        let _ = writeln!(s, "v {:?} {:?} {:?}", v.x, v.y, v.z);
    }
    for t in &m.triangles {
        let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s.into_bytes()
}

/// Encode as a `.vtu` of `VTK_TRIANGLE` cells with point arrays `thickness` and `part`.
pub fn encode_vtu(m: &TriMesh) -> Vec<u8> {
    let n = m.vertices.len();
    let c = m.triangles.len();
    let mut blob: Vec<u8> = Vec::new();
    let mut block = |bytes: Vec<u8>| {
        let off = blob.len();
        blob.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
        blob.extend_from_slice(&bytes);
        off
    };
    let f64s = |v: &mut dyn Iterator<Item = f64>| v.flat_map(f64::to_le_bytes).collect::<Vec<u8>>();
    let o_th = block(f64s(&mut m.thickness.iter().copied()));
    let o_part = block(m.part.iter().map(|p| *p as u8).collect());
    let o_pts = block(f64s(&mut m.vertices.iter().flat_map(|v| [v.x, v.y, v.z])));
    let o_conn = block(
        m.triangles
            .iter()
            .flatten()
            .flat_map(|v| i64::from(*v).to_le_bytes())
            .collect(),
    );
    let o_offs = block((1..=c as i64).flat_map(|k| (3 * k).to_le_bytes()).collect());
    let o_types = block(vec![5u8; c]); // VTK_TRIANGLE
    let xml = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<UnstructuredGrid>\n<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{c}\">\n<PointData>\n\
<DataArray type=\"Float64\" Name=\"thickness\" NumberOfComponents=\"1\" format=\"appended\" offset=\"{o_th}\"/>\n\
<DataArray type=\"UInt8\" Name=\"part\" NumberOfComponents=\"1\" format=\"appended\" offset=\"{o_part}\"/>\n</PointData>\n\
<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"appended\" offset=\"{o_pts}\"/></Points>\n<Cells>\n\
<DataArray type=\"Int64\" Name=\"connectivity\" format=\"appended\" offset=\"{o_conn}\"/>\n\
<DataArray type=\"Int64\" Name=\"offsets\" format=\"appended\" offset=\"{o_offs}\"/>\n\
<DataArray type=\"UInt8\" Name=\"types\" format=\"appended\" offset=\"{o_types}\"/>\n</Cells>\n</Piece>\n</UnstructuredGrid>\n<AppendedData encoding=\"raw\">\n_"
    );
    let mut out = xml.into_bytes();
    out.extend_from_slice(&blob);
    out.extend_from_slice(b"\n</AppendedData>\n</VTKFile>\n");
    out
}

/// Write `m` atomically in the format its extension names: `.ply`, `.obj` or `.vtu`.
///
/// # Errors
/// [`std::io::ErrorKind::InvalidInput`] for another extension; I/O errors.
pub fn write(path: &Path, m: &TriMesh) -> std::io::Result<()> {
    let bytes = match path.extension().and_then(|e| e.to_str()) {
        Some("ply") => encode_ply(m),
        Some("obj") => encode_obj(m),
        Some("vtu") => encode_vtu(m),
        other => {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!(
                    "{}: a mesh is written as .ply, .obj or .vtu, not {}",
                    path.display(),
                    other.map_or("a file without extension".to_string(), |e| format!(".{e}"))
                ),
            ))
        }
    };
    crate::io::atomic_write(path, &bytes)
}
