//! Linear HDR images on disk: OpenEXR (read and write) and Radiance RGBE `.hdr` (read).
//!
//! The in-memory form is plain: width, height and row-major RGB `f32` pixels, row 0 at the
//! top (conventions.md §3), the layout of `sslf_model::image::HdrImage`.

use std::io::Write;
use std::path::Path;

use sslf_model::HdrImage;

use crate::{IoError, Result, write_atomic};

/// Width, height and row-major RGB pixels of a decoded HDR image.
pub type RgbPixels = (u32, u32, Vec<[f32; 3]>);

/// Reads the first RGB(A) layer of an OpenEXR file as linear `f32` RGB (alpha is dropped;
/// a missing channel reads as 0). Any compression the `exr` crate supports is accepted.
pub fn read_exr(path: &Path) -> Result<RgbPixels> {
    let exr_err = |e: exr::error::Error| IoError::Exr {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let image = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |resolution, _| {
            let (w, h) = (resolution.width(), resolution.height());
            (w, h, vec![[0.0f32; 3]; w * h])
        },
        |(w, _, px): &mut (usize, usize, Vec<[f32; 3]>),
         pos,
         (r, g, b, _a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = [r, g, b];
        },
    )
    .map_err(exr_err)?;
    let (w, h, px) = image.layer_data.channel_data.pixels;
    let (w32, h32) = (u32::try_from(w), u32::try_from(h));
    match (w32, h32) {
        (Ok(w), Ok(h)) => Ok((w, h, px)),
        _ => Err(IoError::invalid(path, "image too large")),
    }
}

/// Writes linear RGB pixels as a 32-bit float OpenEXR file (ZIP compression), atomically.
/// `pixels` must hold `width * height` values; non-finite values are written as 0.
pub fn write_exr(path: &Path, width: u32, height: u32, pixels: &[[f32; 3]]) -> Result<()> {
    let (w, h) = (width as usize, height as usize);
    if pixels.len() != w * h || w == 0 || h == 0 {
        return Err(IoError::invalid(
            path,
            format!(
                "{} pixels given for a {width}x{height} image (must be non-empty and match)",
                pixels.len()
            ),
        ));
    }
    let clean = |v: f32| if v.is_finite() { v } else { 0.0 };
    write_atomic(path, |tmp, _| {
        use exr::prelude::*;
        let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
            let p = pixels[y * w + x];
            (clean(p[0]), clean(p[1]), clean(p[2]))
        });
        let mut layer = Layer::new(
            (w, h),
            LayerAttributes::default(),
            Encoding::SMALL_LOSSLESS,
            channels,
        );
        layer.encoding.compression = Compression::ZIP16;
        Image::from_layer(layer)
            .write()
            .to_file(tmp)
            .map_err(|e| IoError::Exr {
                path: path.to_path_buf(),
                message: e.to_string(),
            })
    })
}

/// Reads a Radiance RGBE (`.hdr`, `.pic`) file: `#?RADIANCE`/`#?RGBE` header, `32-bit_rle_rgbe`
/// format, `-Y h +X w` resolution line, flat or new-style run-length encoded scanlines.
/// The `EXPOSURE` header is not applied (values are returned as stored).
pub fn read_radiance_hdr(path: &Path) -> Result<RgbPixels> {
    let data = std::fs::read(path).map_err(|e| IoError::file(path, e))?;
    decode_radiance_hdr(&data).map_err(|m| IoError::invalid(path, format!("Radiance HDR: {m}")))
}

fn decode_radiance_hdr(data: &[u8]) -> std::result::Result<RgbPixels, String> {
    let mut pos = 0usize;
    let next_line = |pos: &mut usize| -> Option<String> {
        let start = *pos;
        let end = data[start..].iter().position(|&b| b == b'\n')? + start;
        *pos = end + 1;
        Some(
            String::from_utf8_lossy(&data[start..end])
                .trim()
                .to_string(),
        )
    };
    let magic = next_line(&mut pos).ok_or("empty file")?;
    if !magic.starts_with("#?") {
        return Err("missing #?RADIANCE signature".into());
    }
    loop {
        let line = next_line(&mut pos).ok_or("header not terminated")?;
        if line.is_empty() {
            break;
        }
        if let Some(fmt) = line.strip_prefix("FORMAT=")
            && fmt != "32-bit_rle_rgbe"
        {
            return Err(format!("unsupported FORMAT={fmt}"));
        }
    }
    let res = next_line(&mut pos).ok_or("missing resolution line")?;
    let parts: Vec<&str> = res.split_whitespace().collect();
    if parts.len() != 4 || parts[0] != "-Y" || parts[2] != "+X" {
        return Err(format!(
            "unsupported resolution line {res:?} (need -Y h +X w)"
        ));
    }
    let h: u32 = parts[1].parse().map_err(|_| "bad height")?;
    let w: u32 = parts[3].parse().map_err(|_| "bad width")?;
    if w == 0 || h == 0 || (w as u64) * (h as u64) > (1 << 28) {
        return Err(format!("unsupported size {w}x{h}"));
    }
    let (wu, hu) = (w as usize, h as usize);
    let mut out = Vec::with_capacity(wu * hu);
    let mut scan = vec![[0u8; 4]; wu];
    let byte = |p: usize| data.get(p).copied().ok_or_else(|| "truncated".to_string());
    for _ in 0..hu {
        let rle = (8..0x8000).contains(&wu)
            && byte(pos)? == 2
            && byte(pos + 1)? == 2
            && byte(pos + 2)? & 0x80 == 0;
        if rle {
            let len = ((byte(pos + 2)? as usize) << 8) | byte(pos + 3)? as usize;
            if len != wu {
                return Err("scanline width mismatch".into());
            }
            pos += 4;
            for c in 0..4 {
                let mut x = 0;
                while x < wu {
                    let count = byte(pos)? as usize;
                    pos += 1;
                    if count > 128 {
                        let n = count - 128;
                        let v = byte(pos)?;
                        pos += 1;
                        if x + n > wu {
                            return Err("run overflows scanline".into());
                        }
                        for px in &mut scan[x..x + n] {
                            px[c] = v;
                        }
                        x += n;
                    } else {
                        if count == 0 || x + count > wu {
                            return Err("bad literal run".into());
                        }
                        for px in &mut scan[x..x + count] {
                            px[c] = byte(pos)?;
                            pos += 1;
                        }
                        x += count;
                    }
                }
            }
        } else {
            for px in scan.iter_mut() {
                *px = [byte(pos)?, byte(pos + 1)?, byte(pos + 2)?, byte(pos + 3)?];
                pos += 4;
            }
        }
        out.extend(scan.iter().map(|&[r, g, b, e]| {
            if e == 0 {
                [0.0; 3]
            } else {
                let f = (2.0f32).powi(e as i32 - 136);
                [r as f32 * f, g as f32 * f, b as f32 * f]
            }
        }));
    }
    Ok((w, h, out))
}

/// Encodes pixels as a flat (uncompressed) Radiance RGBE file; used by tests and tools that
/// need a `.hdr` input. Written atomically.
pub fn write_radiance_hdr(path: &Path, width: u32, height: u32, pixels: &[[f32; 3]]) -> Result<()> {
    if pixels.len() != width as usize * height as usize || pixels.is_empty() {
        return Err(IoError::invalid(
            path,
            "pixel count does not match the size",
        ));
    }
    let mut buf =
        format!("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {height} +X {width}\n").into_bytes();
    for p in pixels {
        let m = p[0].max(p[1]).max(p[2]);
        if !(m.is_finite() && m > 1e-32) {
            buf.extend_from_slice(&[0, 0, 0, 0]);
            continue;
        }
        let e = m.log2().floor() as i32 + 1;
        let f = (2.0f32).powi(8 - e);
        let q = |v: f32| (v.max(0.0) * f).min(255.0) as u8;
        buf.extend_from_slice(&[q(p[0]), q(p[1]), q(p[2]), (e + 128) as u8]);
    }
    write_atomic(path, |_, f| {
        f.write_all(&buf).map_err(|e| IoError::file(path, e))
    })
}

/// Reads an HDR image as an [`HdrImage`]: OpenEXR for `.exr`, Radiance RGBE for `.hdr` and
/// `.pic` (by extension, case-insensitive).
pub fn read_hdr_image(path: &Path) -> Result<HdrImage> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let (width, height, pixels) = match ext.as_str() {
        "exr" => read_exr(path)?,
        "hdr" | "pic" => read_radiance_hdr(path)?,
        _ => {
            return Err(IoError::invalid(
                path,
                "unknown HDR image format (expected .exr or .hdr)",
            ));
        }
    };
    Ok(HdrImage {
        width,
        height,
        pixels,
    })
}

/// Writes an [`HdrImage`] as a 32-bit float OpenEXR file, atomically.
pub fn write_exr_image(path: &Path, image: &HdrImage) -> Result<()> {
    write_exr(path, image.width, image.height, &image.pixels)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_roundtrip_is_exact_for_f32() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.exr");
        let px: Vec<[f32; 3]> = (0..12).map(|k| [k as f32 * 0.5, 1e-3, 3e4]).collect();
        write_exr(&p, 4, 3, &px).unwrap();
        let (w, h, back) = read_exr(&p).unwrap();
        assert_eq!((w, h), (4, 3));
        assert_eq!(back, px);
    }

    #[test]
    fn exr_rejects_size_mismatch_and_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.exr");
        assert!(write_exr(&p, 4, 3, &[[0.0; 3]; 5]).is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn radiance_roundtrip_within_rgbe_precision() {
        // RGBE keeps 8 mantissa bits of the largest channel: relative error < 2^-7.
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.hdr");
        let px: Vec<[f32; 3]> = (0..20).map(|k| [0.1 + k as f32, 2.0, 0.0]).collect();
        write_radiance_hdr(&p, 5, 4, &px).unwrap();
        let (w, h, back) = read_radiance_hdr(&p).unwrap();
        assert_eq!((w, h), (5, 4));
        for (a, b) in px.iter().zip(&back) {
            let m = a[0].max(a[1]);
            for c in 0..3 {
                assert!((a[c] - b[c]).abs() <= m / 128.0, "{a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn radiance_rle_scanlines_decode() {
        // One 8-pixel scanline, new-style RLE: each channel one run of 8 equal bytes.
        let mut d = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 8\n".to_vec();
        d.extend_from_slice(&[2, 2, 0, 8]);
        for v in [128u8, 64, 0, 129] {
            d.extend_from_slice(&[128 + 8, v]);
        }
        let (w, h, px) = decode_radiance_hdr(&d).unwrap();
        assert_eq!((w, h), (8, 1));
        // mantissa 128 with exponent 129 → 128 · 2^(129−136) = 1.0.
        assert!(px.iter().all(|p| *p == [1.0, 0.5, 0.0]));
        assert!(decode_radiance_hdr(&d[..d.len() - 1]).is_err());
    }
}
