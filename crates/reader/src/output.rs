//! Output files: float EXR and 8-bit PNG, each written atomically (a temporary file renamed
//! over the target, so a failed write leaves nothing half-written).

use std::io::Write;
use std::path::{Path, PathBuf};

use sslf_model::HdrImage;

use crate::error::{ReaderError, Result};
use crate::tonemap::ToneMap;

/// Encodes 8-bit pixels as PNG bytes; `channels` is 1 (grey) or 3 (RGB).
fn encode_png(
    path: &Path,
    width: u32,
    height: u32,
    channels: usize,
    data: &[u8],
) -> Result<Vec<u8>> {
    let png_err = |e: png::EncodingError| ReaderError::Png {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    if width == 0 || height == 0 || data.len() != width as usize * height as usize * channels {
        return Err(ReaderError::Invalid(format!(
            "{}: {} bytes for a {width}×{height} image of {channels} channels",
            path.display(),
            data.len()
        )));
    }
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, width, height);
        enc.set_color(if channels == 1 {
            png::ColorType::Grayscale
        } else {
            png::ColorType::Rgb
        });
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(png_err)?;
        w.write_image_data(data).map_err(png_err)?;
        w.finish().map_err(png_err)?;
    }
    Ok(bytes)
}

fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    sslf_io::write_atomic(path, |_, f| {
        f.write_all(bytes).map_err(|source| sslf_io::IoError::File {
            path: path.to_path_buf(),
            source,
        })
    })?;
    Ok(())
}

/// Writes an RGB PNG, atomically.
pub fn write_png_rgb(path: &Path, width: u32, height: u32, pixels: &[[u8; 3]]) -> Result<()> {
    let data: Vec<u8> = pixels.iter().flatten().copied().collect();
    write_bytes(path, &encode_png(path, width, height, 3, &data)?)
}

/// Writes a greyscale PNG, atomically.
pub fn write_png_grey(path: &Path, width: u32, height: u32, pixels: &[u8]) -> Result<()> {
    write_bytes(path, &encode_png(path, width, height, 1, pixels)?)
}

/// Writes a float EXR, atomically.
pub fn write_exr(path: &Path, img: &HdrImage) -> Result<()> {
    Ok(sslf_io::hdr::write_exr_image(path, img)?)
}

/// Writes `<dir>/<stem>.exr` and `<dir>/<stem>.png` (tone-mapped with `tone`, or its own
/// automatic exposure); returns both paths.
pub fn write_image_pair(
    dir: &Path,
    stem: &str,
    img: &HdrImage,
    tone: Option<ToneMap>,
) -> Result<[PathBuf; 2]> {
    let exr = dir.join(format!("{stem}.exr"));
    let png = dir.join(format!("{stem}.png"));
    write_exr(&exr, img)?;
    let tm = tone.unwrap_or_else(|| ToneMap::auto(img));
    if let Err(e) = write_png_rgb(&png, img.width, img.height, &tm.apply(img)) {
        // Both or neither.
        let _ = std::fs::remove_file(&exr);
        return Err(e);
    }
    Ok([exr, png])
}

/// Creates `dir` and its parents.
pub fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|source| ReaderError::File {
        path: dir.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_files_appear_whole_or_not_at_all() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        write_png_rgb(&p, 2, 1, &[[255, 0, 0], [0, 255, 0]]).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let q = dir.path().join("b.png");
        assert!(write_png_grey(&q, 2, 2, &[0; 3]).is_err());
        assert!(!q.exists());
    }
}
