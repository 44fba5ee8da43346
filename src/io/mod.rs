//! File formats: PLY point clouds (read ASCII and binary, write binary little-endian),
//! MatrixMarket, VTK XML unstructured grids for ParaView, and Houdini's JSON geometry.

pub mod geo;
pub mod mtx;
pub mod ply;
pub mod vtu;

use std::path::Path;

/// Write `bytes` to `path` atomically: a temporary file in the same folder, flushed and
/// synced, then renamed over `path`. A crash leaves either the old file or the new one.
///
/// # Errors
/// Any I/O error (the temporary file is removed on failure).
pub fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let res = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if res.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    res
}

/// Write `value` as pretty JSON to `path`, atomically (the `layout.json` of dumped systems).
///
/// # Errors
/// I/O errors.
pub fn write_json(path: &std::path::Path, value: &serde_json::Value) -> std::io::Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(std::io::Error::other)?;
    atomic_write(path, text.as_bytes())
}
