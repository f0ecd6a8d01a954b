//! Light probes: pose, projection, resolution, radiance scale and HDR image, streamed one probe at
//! a time so that writing never holds more than one image.

use std::borrow::Cow;
use std::io::Write;

use crate::error::{ContainerError, Result};
use crate::reader::Container;
use crate::section::{DType, kinds};
use crate::writer::{ChunkedSection, ContainerWriter, Storage};

use super::{check_offsets, count_mismatch};

/// Largest decoded chunk a probe image is cut into (larger images take several chunks).
pub const PROBE_CHUNK_BYTES: usize = 64 << 20;
/// Largest finite half float; half-float probes are rescaled to stay at or below it.
const F16_MAX: f32 = 65504.0;
/// The projection code whose probes carry a window (`probe.windows`).
const TWO_PLANE: u32 = 5;

/// Everything about a probe but its pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbeRecord {
    /// Position in the world.
    pub position: [f32; 3],
    /// World-from-probe rotation, row-major.
    pub rotation: [f32; 9],
    /// Projection code (conventions §4: 1 angular map, 2 Debevec angular map, 3 lat-long, 4 mirror
    /// ball, 5 two-plane).
    pub projection: u32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Radiance = scale × stored pixel value.
    pub scale: f32,
    /// Half-angle in radians of the missing cone around probe −Z (0 = none).
    pub missing_cone: f32,
    /// A two-plane probe's window: corner, s edge, t edge in the probe frame (conventions §4);
    /// zeros for every other projection.
    pub window: [f32; 9],
}

/// Streams probes into a container; see [`ContainerWriter::begin_probes`].
pub struct ProbeWriter<'a, W: Write> {
    pixels: ChunkedSection<'a, W>,
    records: Vec<ProbeRecord>,
    offsets: Vec<u64>,
    half: bool,
}

impl<W: Write> ContainerWriter<W> {
    /// Starts the probe sections. With `half`, pixels are stored as f16, each probe's `scale`
    /// raised where needed so that no stored value exceeds f16's range.
    pub fn begin_probes(&mut self, half: bool) -> Result<ProbeWriter<'_, W>> {
        let dtype = if half { DType::F16 } else { DType::F32 };
        Ok(ProbeWriter {
            pixels: self.begin_chunked(kinds::PROBE_PIXELS, dtype, 3)?,
            records: Vec::new(),
            offsets: vec![0],
            half,
        })
    }
}

impl<'a, W: Write> ProbeWriter<'a, W> {
    /// Writes one probe; `pixels` is its image, row-major, `width × height` RGB values that are
    /// finite and non-negative.
    pub fn push(&mut self, record: ProbeRecord, pixels: &[[f32; 3]]) -> Result<()> {
        let n = self.records.len();
        let expected = u64::from(record.width) * u64::from(record.height);
        if record.width == 0 || record.height == 0 || pixels.len() as u64 != expected {
            return Err(ContainerError::InvalidInput(format!(
                "probe {n}: {} pixels for a {}×{} image",
                pixels.len(),
                record.width,
                record.height
            )));
        }
        if record.window.iter().any(|v| !v.is_finite())
            || (record.projection != TWO_PLANE && record.window != [0.0; 9])
        {
            return Err(ContainerError::InvalidInput(format!(
                "probe {n}: window {:?} must be finite, and zero unless the projection is 5",
                record.window
            )));
        }
        if !(record.scale.is_finite() && record.scale > 0.0) {
            return Err(ContainerError::InvalidInput(format!(
                "probe {n}: scale {} must be finite and positive",
                record.scale
            )));
        }
        if let Some(p) = pixels
            .iter()
            .position(|p| p.iter().any(|v| !v.is_finite() || *v < 0.0))
        {
            return Err(ContainerError::InvalidInput(format!(
                "probe {n}: pixel {p} is {:?}; pixels must be finite and non-negative",
                pixels[p]
            )));
        }
        let mut record = record;
        let rows_per_chunk = (PROBE_CHUNK_BYTES / if self.half { 6 } else { 12 }).max(1);
        if self.half {
            let max = pixels.iter().flatten().fold(0.0f32, |m, &v| m.max(v));
            let factor = if max > F16_MAX { max / F16_MAX } else { 1.0 };
            record.scale *= factor;
            for part in pixels.chunks(rows_per_chunk) {
                let h: Vec<[u16; 3]> = part
                    .iter()
                    .map(|p| p.map(|v| half::f16::from_f32((v / factor).min(F16_MAX)).to_bits()))
                    .collect();
                self.pixels.push(&h)?;
            }
        } else {
            for part in pixels.chunks(rows_per_chunk) {
                self.pixels.push(part)?;
            }
        }
        self.offsets.push(self.pixels.rows());
        self.records.push(record);
        Ok(())
    }

    /// Number of probes written so far.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// True when no probe has been written.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// Writes the per-probe sections after the pixels and gives the writer back.
    pub fn finish(self) -> Result<&'a mut ContainerWriter<W>> {
        let ProbeWriter {
            pixels,
            records,
            offsets,
            ..
        } = self;
        let w = pixels.finish()?;
        let pos: Vec<[f32; 3]> = records.iter().map(|r| r.position).collect();
        let rot: Vec<[f32; 9]> = records.iter().map(|r| r.rotation).collect();
        let layout: Vec<[u32; 4]> = records
            .iter()
            .map(|r| [r.projection, r.width, r.height, 0])
            .collect();
        let params: Vec<[f32; 2]> = records.iter().map(|r| [r.scale, r.missing_cone]).collect();
        if records.iter().any(|r| r.projection == TWO_PLANE) {
            let windows: Vec<[f32; 9]> = records.iter().map(|r| r.window).collect();
            w.write_section(kinds::PROBE_WINDOWS, DType::F32, 9, &windows, Storage::Raw)?;
        }
        w.write_section(kinds::PROBE_POSITIONS, DType::F32, 3, &pos, Storage::Raw)?;
        w.write_section(kinds::PROBE_ROTATIONS, DType::F32, 9, &rot, Storage::Raw)?;
        w.write_section(kinds::PROBE_LAYOUT, DType::U32, 4, &layout, Storage::Raw)?;
        w.write_section(kinds::PROBE_PARAMS, DType::F32, 2, &params, Storage::Raw)?;
        w.write_section(
            kinds::PROBE_PIXEL_OFFSETS,
            DType::U64,
            1,
            &offsets,
            Storage::Raw,
        )?;
        Ok(w)
    }
}

/// The probes of a container: records read at once, images on demand.
#[derive(Debug)]
pub struct ProbesView<'a> {
    container: &'a Container,
    /// Probe positions.
    pub positions: Cow<'a, [[f32; 3]]>,
    /// World-from-probe rotations, row-major.
    pub rotations: Cow<'a, [[f32; 9]]>,
    /// Projection code, width, height, reserved.
    pub layout: Cow<'a, [[u32; 4]]>,
    /// Scale and missing-cone half-angle.
    pub params: Cow<'a, [[f32; 2]]>,
    /// CSR offsets into the pixel array.
    pub pixel_offsets: Cow<'a, [u64]>,
    /// Two-plane windows, when some probe has projection code 5 (else empty).
    pub windows: Cow<'a, [[f32; 9]]>,
}

impl ProbesView<'_> {
    /// Number of probes.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when there are no probes.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Probe `i`'s record.
    pub fn record(&self, i: usize) -> ProbeRecord {
        let l = self.layout[i];
        ProbeRecord {
            position: self.positions[i],
            rotation: self.rotations[i],
            projection: l[0],
            width: l[1],
            height: l[2],
            scale: self.params[i][0],
            missing_cone: self.params[i][1],
            window: self.windows.get(i).copied().unwrap_or([0.0; 9]),
        }
    }

    /// Probe `i`'s image as radiance (scale applied), decoding only its chunks.
    pub fn image(&self, i: usize) -> Result<Vec<[f32; 3]>> {
        let mut px = Vec::new();
        self.image_into(i, &mut px)?;
        Ok(px)
    }

    /// [`Self::image`] into `out`, replacing what it held: decoding every probe in turn
    /// through one buffer spares each image fresh pages (a full-precision file's pixels are
    /// decoded straight into it). On an error `out` holds no image.
    pub fn image_into(&self, i: usize, out: &mut Vec<[f32; 3]>) -> Result<()> {
        if i >= self.len() {
            return Err(ContainerError::format(
                "probe",
                0,
                format!("no probe {i} of {}", self.len()),
            ));
        }
        let rows = self.pixel_offsets[i]..self.pixel_offsets[i + 1];
        let c = self.container;
        let f32_pixels = c
            .section(kinds::PROBE_PIXELS)
            .is_some_and(|e| e.dtype() == Some(crate::DType::F32));
        let scale = self.params[i][0];
        // Spec §6.3: radiance is finite and non-negative (a damaged file whose checksum
        // still holds, or a writer that broke the rule, is refused here, not rendered).
        let bad = if f32_pixels {
            // Scaled and checked block by block as decoded. A failed decode may have filled
            // part of `out`: nothing is left.
            match c.read_f32_rows_scaled_into(kinds::PROBE_PIXELS, rows, scale, out) {
                Ok(bad) => bad.then(|| first_bad(out)).flatten(),
                Err(e) => {
                    out.clear();
                    return Err(e);
                }
            }
        } else {
            out.clear();
            out.extend_from_slice(&c.read_f32_rows::<3>(kinds::PROBE_PIXELS, rows)?);
            scale_and_check(out, scale)
        };
        if let Some(k) = bad {
            let e = ContainerError::format(
                "probe.pixels",
                c.section(kinds::PROBE_PIXELS).map_or(0, |e| e.offset),
                format!(
                    "probe {i}: pixel {k} is {:?}, not finite and non-negative",
                    out[k]
                ),
            );
            out.clear();
            return Err(e);
        }
        Ok(())
    }
}

/// Multiplies `px` by `scale` and returns the first pixel with a value that is not finite and
/// non-negative, if any (−0 is non-negative). One pass, without an early exit and on the
/// values' bits so that it vectorizes (crate::kernels); the pixel is looked for only when
/// there is one.
fn scale_and_check(px: &mut [[f32; 3]], scale: f32) -> Option<usize> {
    if crate::kernels::scale_and_find_bad(bytemuck::cast_slice_mut(px.as_flattened_mut()), scale) {
        first_bad(px)
    } else {
        None
    }
}

/// The first pixel with a value that is not finite and non-negative.
fn first_bad(px: &[[f32; 3]]) -> Option<usize> {
    px.iter()
        .position(|p| p.iter().any(|&v| crate::kernels::is_bad(v)))
}

impl Container {
    /// The probes, or `None` when the file has none. Counts, offsets and image sizes are checked.
    pub fn probes(&self) -> Result<Option<ProbesView<'_>>> {
        if self.section(kinds::PROBE_POSITIONS).is_none() {
            return Ok(None);
        }
        const W: &str = "probes";
        let positions: Cow<'_, [[f32; 3]]> = self.read_all(kinds::PROBE_POSITIONS)?;
        let rotations: Cow<'_, [[f32; 9]]> = self.read_all(kinds::PROBE_ROTATIONS)?;
        let layout: Cow<'_, [[u32; 4]]> = self.read_all(kinds::PROBE_LAYOUT)?;
        let params: Cow<'_, [[f32; 2]]> = self.read_all(kinds::PROBE_PARAMS)?;
        let pixel_offsets: Cow<'_, [u64]> = self.read_all(kinds::PROBE_PIXEL_OFFSETS)?;
        let windows: Cow<'_, [[f32; 9]]> = if self.section(kinds::PROBE_WINDOWS).is_some() {
            self.read_all(kinds::PROBE_WINDOWS)?
        } else {
            Cow::Borrowed(&[])
        };
        let n = positions.len() as u64;
        for (name, len) in [
            ("probe.rotations", rotations.len()),
            ("probe.layout", layout.len()),
            ("probe.params", params.len()),
        ] {
            if len as u64 != n {
                return Err(count_mismatch(W, name, len as u64, "probe.positions", n));
            }
        }
        if pixel_offsets.len() as u64 != n + 1 {
            return Err(count_mismatch(
                W,
                "probe.pixel_offsets",
                pixel_offsets.len() as u64,
                "probe.positions + 1",
                n + 1,
            ));
        }
        if self.section(kinds::PROBE_PIXELS).is_none() {
            return Err(ContainerError::MissingSection("probe.pixels"));
        }
        check_offsets(
            &pixel_offsets,
            self.rows(kinds::PROBE_PIXELS),
            "probe.pixel_offsets",
        )?;
        if !windows.is_empty() && windows.len() as u64 != n {
            return Err(count_mismatch(
                W,
                "probe.windows",
                windows.len() as u64,
                "probe.positions",
                n,
            ));
        }
        for (i, l) in layout.iter().enumerate() {
            let px = pixel_offsets[i + 1] - pixel_offsets[i];
            if l[0] == TWO_PLANE && windows.is_empty() {
                return Err(ContainerError::MissingSection("probe.windows"));
            }
            if !(1..=5).contains(&l[0])
                || l[1] == 0
                || l[2] == 0
                || u64::from(l[1]) * u64::from(l[2]) != px
                || l[3] != 0
            {
                return Err(ContainerError::format(
                    "probe.layout",
                    self.section(kinds::PROBE_LAYOUT).map_or(0, |e| e.offset) + i as u64 * 16,
                    format!(
                        "probe {i}: projection {} with {}×{} pixels does not describe its {px} stored pixels",
                        l[0], l[1], l[2]
                    ),
                ));
            }
        }
        Ok(Some(ProbesView {
            container: self,
            positions,
            rotations,
            layout,
            params,
            pixel_offsets,
            windows,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::scale_and_check;

    #[test]
    fn the_pixel_check_finds_the_first_bad_value_and_applies_the_scale() {
        let good = [[0.0, 1.0, 2.0], [-0.0, 3.5, f32::MAX]];
        for scale in [1.0, 0.5] {
            let mut px = good;
            assert_eq!(scale_and_check(&mut px, scale), None);
            assert_eq!(px[0][2], 2.0 * scale);
        }
        for bad in [-1e-30, f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let mut px = [[1.0; 3], [1.0; 3], [1.0, bad, 1.0], [bad; 3]];
            assert_eq!(scale_and_check(&mut px, 1.0), Some(2), "{bad}");
        }
        // A scale that overflows a finite value makes it infinite: refused.
        let mut px = [[1.0; 3], [f32::MAX, 0.0, 0.0]];
        assert_eq!(scale_and_check(&mut px, 2.0), Some(1));
    }
}
