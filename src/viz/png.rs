//! PNG files for the pictures (`codim render`, the plots of `stats.jsonl`): 8-bit RGB, written
//! and read through the `png` crate alone (the plots draw into a pixel buffer, so no image
//! library is needed for either).

use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::Path;

/// Why a PNG could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum PngError {
    /// The file could not be created or opened.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The pixel buffer does not hold `width × height` RGB pixels.
    #[error("a {width}×{height} RGB image needs {expected} bytes, got {got}")]
    Size {
        /// Width (pixels).
        width: u32,
        /// Height (pixels).
        height: u32,
        /// `3 width height`.
        expected: usize,
        /// The buffer's length.
        got: usize,
    },
    /// The encoder failed (e.g. the disk filled up).
    #[error("{path}: cannot encode the PNG: {source}")]
    Encode {
        /// The file.
        path: String,
        /// The cause.
        source: png::EncodingError,
    },
    /// The file is not a PNG this reader handles (8-bit RGB or RGBA).
    #[error("{path}: {message}")]
    Decode {
        /// The file.
        path: String,
        /// What was wrong.
        message: String,
    },
}

/// Write `pixels` (row-major RGB, 3 bytes a pixel, top row first) as an 8-bit RGB PNG.
///
/// # Errors
/// [`PngError`] when the buffer's size is wrong or the file cannot be written.
pub fn write_rgb(path: &Path, width: u32, height: u32, pixels: &[u8]) -> Result<(), PngError> {
    let expected = 3 * width as usize * height as usize;
    if pixels.len() != expected {
        return Err(PngError::Size {
            width,
            height,
            expected,
            got: pixels.len(),
        });
    }
    let name = || path.display().to_string();
    let file = File::create(path).map_err(|source| PngError::Io {
        path: name(),
        source,
    })?;
    let mut enc = png::Encoder::new(BufWriter::new(file), width, height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let encode = |source| PngError::Encode {
        path: name(),
        source,
    };
    let mut w = enc.write_header().map_err(encode)?;
    w.write_image_data(pixels).map_err(encode)?;
    w.finish().map_err(encode)
}

/// Read an 8-bit RGB or RGBA PNG as `(width, height, RGB pixels)` (alpha dropped).
///
/// # Errors
/// [`PngError`] when the file cannot be opened or is not such a PNG.
pub fn read_rgb(path: &Path) -> Result<(u32, u32, Vec<u8>), PngError> {
    let name = || path.display().to_string();
    let file = File::open(path).map_err(|source| PngError::Io {
        path: name(),
        source,
    })?;
    let decode = |e: png::DecodingError| PngError::Decode {
        path: name(),
        message: e.to_string(),
    };
    let mut reader = png::Decoder::new(BufReader::new(file))
        .read_info()
        .map_err(decode)?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| PngError::Decode {
            path: name(),
            message: "the image is too large to hold in memory".into(),
        })?;
    let mut buf = vec![0; size];
    let info = reader.next_frame(&mut buf).map_err(decode)?;
    buf.truncate(info.buffer_size());
    if info.bit_depth != png::BitDepth::Eight {
        return Err(PngError::Decode {
            path: name(),
            message: format!("bit depth {:?}, not 8", info.bit_depth),
        });
    }
    let rgb = match info.color_type {
        png::ColorType::Rgb => buf,
        png::ColorType::Rgba => buf
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect(),
        c => {
            return Err(PngError::Decode {
                path: name(),
                message: format!("colour type {c:?}, not RGB or RGBA"),
            })
        }
    };
    Ok((info.width, info.height, rgb))
}
