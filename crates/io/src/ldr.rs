//! 8-bit images as binary Netpbm files: PPM (`P6`, RGB) and PGM (`P5`, grey).
//!
//! Exposure brackets are written in this form because it needs no image crate; every image
//! viewer and converter reads it. Rows are stored top first, as in conventions.md §3.

use std::io::Write;
use std::path::Path;

use crate::{IoError, Result, write_atomic};

/// An 8-bit RGB image: width, height and row-major pixels, row 0 at the top.
pub type Rgb8Pixels = (u32, u32, Vec<[u8; 3]>);

/// Writes an 8-bit RGB image as binary PPM (`P6`, maxval 255), atomically.
pub fn write_ppm(path: &Path, width: u32, height: u32, pixels: &[[u8; 3]]) -> Result<()> {
    if pixels.len() != width as usize * height as usize || pixels.is_empty() {
        return Err(IoError::invalid(
            path,
            "pixel count does not match the size",
        ));
    }
    let mut buf = format!("P6\n{width} {height}\n255\n").into_bytes();
    buf.extend(pixels.iter().flatten());
    write_atomic(path, |_, f| {
        f.write_all(&buf).map_err(|e| IoError::file(path, e))
    })
}

/// Writes an 8-bit grey image as binary PGM (`P5`, maxval 255), atomically.
pub fn write_pgm(path: &Path, width: u32, height: u32, pixels: &[u8]) -> Result<()> {
    if pixels.len() != width as usize * height as usize || pixels.is_empty() {
        return Err(IoError::invalid(
            path,
            "pixel count does not match the size",
        ));
    }
    let mut buf = format!("P5\n{width} {height}\n255\n").into_bytes();
    buf.extend_from_slice(pixels);
    write_atomic(path, |_, f| {
        f.write_all(&buf).map_err(|e| IoError::file(path, e))
    })
}

/// Reads a binary PPM (`P6`) with maxval 255, as written by [`write_ppm`]; header comments
/// (`#` to end of line) are allowed.
pub fn read_ppm(path: &Path) -> Result<Rgb8Pixels> {
    let data = std::fs::read(path).map_err(|e| IoError::file(path, e))?;
    let bad = |m: &str| IoError::invalid(path, format!("PPM: {m}"));
    let mut pos = 0usize;
    let mut fields = Vec::new();
    while fields.len() < 4 {
        while pos < data.len() && (data[pos].is_ascii_whitespace() || data[pos] == b'#') {
            if data[pos] == b'#' {
                while pos < data.len() && data[pos] != b'\n' {
                    pos += 1;
                }
            } else {
                pos += 1;
            }
        }
        let start = pos;
        while pos < data.len() && !data[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if start == pos {
            return Err(bad("truncated header"));
        }
        fields.push(String::from_utf8_lossy(&data[start..pos]).to_string());
    }
    pos += 1; // the single whitespace byte after maxval
    if fields[0] != "P6" || fields[3] != "255" {
        return Err(bad("only P6 with maxval 255 is supported"));
    }
    let w: u32 = fields[1].parse().map_err(|_| bad("bad width"))?;
    let h: u32 = fields[2].parse().map_err(|_| bad("bad height"))?;
    let n = w as usize * h as usize;
    let body = data
        .get(pos..pos + 3 * n)
        .ok_or_else(|| bad("truncated pixels"))?;
    let px = body.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    Ok((w, h, px))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ppm_roundtrip_and_pgm_header() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.ppm");
        let px: Vec<[u8; 3]> = (0..6u8).map(|k| [k, 255 - k, 7]).collect();
        write_ppm(&p, 3, 2, &px).unwrap();
        assert_eq!(read_ppm(&p).unwrap(), (3, 2, px));
        let g = dir.path().join("a.pgm");
        write_pgm(&g, 2, 1, &[0, 255]).unwrap();
        assert_eq!(std::fs::read(&g).unwrap(), b"P5\n2 1\n255\n\x00\xff");
        assert!(write_pgm(&g, 2, 2, &[0, 255]).is_err());
    }
}
