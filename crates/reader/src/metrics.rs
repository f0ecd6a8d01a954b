//! The scores `check` and the object view report: one rendered panorama against its
//! reference ([`score`]: relative RMSE and bias of luminance, inside and outside light
//! sources, the error in excess of the reference's noise floor, the same after a 4 × 4 box
//! filter; the definitions are in [`mod@crate::check`]'s documentation), and a rendered object
//! against its truth over a mask ([`object_score`]).

use sslf_model::HdrImage;
use sslf_model::image::luminance;

use crate::error::{ReaderError, Result};
use crate::panorama::RenderedPanorama;

/// The scores of one image.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageScore {
    /// The reference file (relative to the sidecar).
    pub file: String,
    /// Where it was taken.
    pub position: [f32; 3],
    /// Relative RMSE of luminance over valid pixels.
    pub rel_rmse: f32,
    /// Relative bias per channel.
    pub bias: [f32; 3],
    /// Relative RMSE of luminance inside light-source regions (NaN when there are none).
    pub rel_rmse_light: f32,
    /// Relative RMSE of luminance outside light-source regions.
    pub rel_rmse_other: f32,
    /// Valid pixels inside light-source regions (dilated by one pixel).
    pub light_pixels: usize,
    /// Valid pixels.
    pub valid_pixels: usize,
    /// The reference's noise floor relative to its mean luminance.
    pub noise_floor: f32,
    /// Relative RMSE in excess of the noise floor, `√max(0, rel² − floor²)`.
    pub excess: f32,
    /// Relative RMSE of luminance after a 4 × 4 box filter of render and reference.
    pub rel_rmse_box4: f32,
    /// [`Self::rel_rmse_box4`] in excess of the noise floor ÷ 4.
    pub excess_box4: f32,
    /// Valid pixels with a sample no probe could answer.
    pub uncovered: usize,
    /// Valid pixels with a sample looking out where no probe saw out
    /// ([`RenderedPanorama::gap_filled`]).
    pub gap_filled: usize,
    /// Pixels across a light's edge, rendered with the edge rays.
    pub edge_pixels: usize,
}

/// `√max(0, rel² − floor²)`: the error in excess of a noise floor (NaN in, NaN out).
pub fn excess_over(rel: f32, floor: f32) -> f32 {
    (rel * rel - floor * floor).max(0.0).sqrt()
}

/// Relative RMSE of luminance between the 4 × 4 block means of `a` and `b` over the blocks
/// whose 16 pixels are all `valid`, normalized by the mean of `b`'s block means (NaN when no
/// block is complete).
pub fn box4_rel_rmse(a: &HdrImage, b: &HdrImage, valid: &[bool]) -> f32 {
    let (w, h) = (a.width as usize, a.height as usize);
    let (mut se, mut yr, mut n) = (0.0f64, 0.0f64, 0usize);
    for bj in 0..h / 4 {
        for bi in 0..w / 4 {
            let (mut sa, mut sb, mut ok) = (0.0f64, 0.0f64, true);
            for j in bj * 4..bj * 4 + 4 {
                for i in bi * 4..bi * 4 + 4 {
                    let k = j * w + i;
                    ok &= valid.get(k).copied().unwrap_or(false);
                    sa += luminance(a.pixels[k]) as f64;
                    sb += luminance(b.pixels[k]) as f64;
                }
            }
            if ok {
                se += ((sa - sb) / 16.0).powi(2);
                yr += sb / 16.0;
                n += 1;
            }
        }
    }
    if n == 0 || yr <= 0.0 {
        f32::NAN
    } else {
        ((se / n as f64).sqrt() / (yr / n as f64)) as f32
    }
}

/// The mean of `v` (NaN when empty).
pub(crate) fn mean(v: impl Iterator<Item = f32>) -> f32 {
    let (s, n) = v.fold((0.0f64, 0usize), |(s, n), x| (s + x as f64, n + 1));
    if n == 0 {
        f32::NAN
    } else {
        (s / n as f64) as f32
    }
}

/// How a rendered virtual object compares with its ground truth over the object's pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectScore {
    /// Pixels compared (the object mask).
    pub pixels: usize,
    /// Mean luminance of the ground truth over those pixels.
    pub mean_truth: f32,
    /// Relative bias of the mean luminance: mean(ours) / mean(truth) − 1.
    pub bias: f32,
    /// RMS of the per-pixel luminance error, relative to the truth's mean.
    pub rel_rmse: f32,
}

/// Scores `ours` against `truth` (same size) over the pixels where `mask` is set.
pub fn object_score(ours: &HdrImage, truth: &HdrImage, mask: &[bool]) -> Result<ObjectScore> {
    if ours.pixels.len() != truth.pixels.len() || mask.len() != ours.pixels.len() {
        return Err(ReaderError::Invalid(format!(
            "object render of {} pixels, truth of {}, mask of {}",
            ours.pixels.len(),
            truth.pixels.len(),
            mask.len()
        )));
    }
    let mut tally = Tally::default();
    for ((o, t), _) in ours
        .pixels
        .iter()
        .zip(&truth.pixels)
        .zip(mask)
        .filter(|(_, m)| **m)
    {
        tally.add(f64::from(luminance(*o)), f64::from(luminance(*t)));
    }
    Ok(tally.score())
}

/// The sums an [`ObjectScore`] is made from: of ours, of the truth and of the squared error
/// over the values compared (pixels or blocks), and their count.
#[derive(Default)]
struct Tally {
    ours: f64,
    truth: f64,
    e2: f64,
    n: usize,
}

impl Tally {
    fn add(&mut self, ours: f64, truth: f64) {
        self.ours += ours;
        self.truth += truth;
        self.e2 += (ours - truth) * (ours - truth);
        self.n += 1;
    }

    fn score(&self) -> ObjectScore {
        let nf = self.n.max(1) as f64;
        ObjectScore {
            pixels: self.n,
            mean_truth: (self.truth / nf) as f32,
            bias: (self.ours / self.truth - 1.0) as f32,
            rel_rmse: ((self.e2 / nf).sqrt() / (self.truth / nf)) as f32,
        }
    }
}

/// Side of the blocks [`object_block_score`] averages over: 5 pixels, so a truth rendered
/// at N spp is scored as if at 25 N (its noise a fifth), at the cost of detail under 5 pixels.
pub const SCORE_BLOCK: u32 = 5;

/// [`object_score`] over `block` × `block` blocks instead of pixels: each block whose pixels
/// are at least half in `mask` counts once, with the means of `ours` and `truth` over its
/// pixels in `mask`; `pixels` is then the number of blocks. Where the truth's noise hides
/// the per-pixel error, this shows the error of what is left (shading, shadows) apart.
pub fn object_block_score(
    ours: &HdrImage,
    truth: &HdrImage,
    mask: &[bool],
    block: u32,
) -> Result<ObjectScore> {
    let (w, h) = (ours.width as usize, ours.height as usize);
    if ours.pixels.len() != w * h
        || (truth.width, truth.height) != (ours.width, ours.height)
        || truth.pixels.len() != w * h
        || mask.len() != w * h
        || block == 0
    {
        return Err(ReaderError::Invalid(format!(
            "object render {}×{}, truth {}×{}, mask of {} pixels, blocks of {block}",
            ours.width,
            ours.height,
            truth.width,
            truth.height,
            mask.len()
        )));
    }
    let b = block as usize;
    let mut tally = Tally::default();
    for by in (0..h).step_by(b) {
        for bx in (0..w).step_by(b) {
            let (mut so, mut st, mut count, mut all) = (0.0f64, 0.0f64, 0usize, 0usize);
            for y in by..(by + b).min(h) {
                for x in bx..(bx + b).min(w) {
                    all += 1;
                    let k = y * w + x;
                    if mask[k] {
                        so += f64::from(luminance(ours.pixels[k]));
                        st += f64::from(luminance(truth.pixels[k]));
                        count += 1;
                    }
                }
            }
            if count == 0 || 2 * count < all {
                continue;
            }
            tally.add(so / count as f64, st / count as f64);
        }
    }
    Ok(tally.score())
}

/// Scores `render` against `reference` (same size) with the reference's `noise_rms`; the
/// per-pixel absolute luminance error relative to mean(Y_ref) is returned as the error map.
pub fn score(
    render: &RenderedPanorama,
    reference: &HdrImage,
    noise_rms: f32,
) -> Result<(ImageScore, Vec<f32>)> {
    let img = &render.image;
    if img.width != reference.width
        || img.height != reference.height
        || reference.pixels.len() != img.pixels.len()
    {
        return Err(ReaderError::Invalid(format!(
            "render {}×{} vs reference {}×{}",
            img.width, img.height, reference.width, reference.height
        )));
    }
    let (w, h) = (img.width as usize, img.height as usize);
    let mut near_light = vec![false; img.pixels.len()];
    for j in 0..h {
        for i in 0..w {
            if !render.is_light(j * w + i) {
                continue;
            }
            for dj in -1i64..=1 {
                for di in -1i64..=1 {
                    let jj = j as i64 + dj;
                    // Columns wrap (lat-long seam; harmless for disk projections, whose
                    // border columns are outside the disk).
                    let ii = (i as i64 + di).rem_euclid(w as i64);
                    if (0..h as i64).contains(&jj) {
                        near_light[jj as usize * w + ii as usize] = true;
                    }
                }
            }
        }
    }
    let (mut n, mut nl) = (0usize, 0usize);
    let (mut y_ref, mut y_ref_l, mut y_ref_o) = (0.0f64, 0.0f64, 0.0f64);
    let (mut se, mut se_l, mut se_o) = (0.0f64, 0.0f64, 0.0f64);
    let mut diff = [0.0f64; 3];
    let mut cref = [0.0f64; 3];
    for (k, (&a, &b)) in img.pixels.iter().zip(&reference.pixels).enumerate() {
        if !render.valid[k] {
            continue;
        }
        let (ya, yb) = (luminance(a) as f64, luminance(b) as f64);
        let e2 = (ya - yb) * (ya - yb);
        n += 1;
        y_ref += yb;
        se += e2;
        for c in 0..3 {
            diff[c] += a[c] as f64 - b[c] as f64;
            cref[c] += b[c] as f64;
        }
        if near_light[k] {
            nl += 1;
            y_ref_l += yb;
            se_l += e2;
        } else {
            y_ref_o += yb;
            se_o += e2;
        }
    }
    let rel = |se: f64, yr: f64, n: usize| {
        if n == 0 || yr <= 0.0 {
            f32::NAN
        } else {
            ((se / n as f64).sqrt() / (yr / n as f64)) as f32
        }
    };
    let mean_ref = if n > 0 { y_ref / n as f64 } else { 0.0 };
    let noise_floor = if mean_ref > 0.0 {
        (noise_rms as f64 / mean_ref) as f32
    } else {
        f32::NAN
    };
    let rel_rmse = rel(se, y_ref, n);
    let rel_rmse_box4 = box4_rel_rmse(img, reference, &render.valid);
    let map = img
        .pixels
        .iter()
        .zip(&reference.pixels)
        .zip(&render.valid)
        .map(|((a, b), v)| {
            if *v && mean_ref > 0.0 {
                ((luminance(*a) - luminance(*b)).abs() as f64 / mean_ref) as f32
            } else {
                0.0
            }
        })
        .collect();
    Ok((
        ImageScore {
            file: String::new(),
            position: [0.0; 3],
            rel_rmse,
            bias: std::array::from_fn(|c| {
                if cref[c] > 0.0 {
                    (diff[c] / cref[c]) as f32
                } else {
                    f32::NAN
                }
            }),
            rel_rmse_light: rel(se_l, y_ref_l, nl),
            rel_rmse_other: rel(se_o, y_ref_o, n - nl),
            light_pixels: nl,
            valid_pixels: n,
            noise_floor,
            excess: excess_over(rel_rmse, noise_floor),
            rel_rmse_box4,
            excess_box4: excess_over(rel_rmse_box4, noise_floor / 4.0),
            uncovered: render.uncovered,
            gap_filled: render.gap_filled,
            edge_pixels: 0,
        },
        map,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::radiance::RaySource;
    use crate::scene::ReaderPlan;

    #[test]
    fn block_scores_average_away_zero_mean_noise() {
        // 4 × 2 in blocks of 2: truth 1 everywhere; ours 1 ± 0.5 alternating within each
        // block (per-pixel RMSE 0.5, block means exact) except the last block, 1.5 whole; the
        // first block only a quarter in the mask (left out).
        let truth = HdrImage {
            width: 4,
            height: 2,
            pixels: vec![[1.0; 3]; 8],
        };
        let v = [0.5, 1.5, 1.5, 1.5, 1.5, 0.5, 1.5, 1.5];
        let ours = HdrImage {
            width: 4,
            height: 2,
            pixels: v.iter().map(|&x| [x; 3]).collect(),
        };
        let mut mask = [true; 8];
        (mask[1], mask[4], mask[5]) = (false, false, false);
        let s = object_block_score(&ours, &truth, &mask, 2).unwrap();
        assert_eq!(s.pixels, 1);
        assert!(
            (s.bias - 0.5).abs() < 1e-6 && (s.rel_rmse - 0.5).abs() < 1e-6,
            "{s:?}"
        );
        let s = object_block_score(&ours, &truth, &[true; 8], 2).unwrap();
        // Blocks: (0.5 + 1.5 + 1.5 + 0.5) / 4 = 1 and 1.5: bias 0.25, RMSE sqrt(0.125).
        assert_eq!(s.pixels, 2);
        assert!((s.bias - 0.25).abs() < 1e-6, "{s:?}");
        assert!((s.rel_rmse - 0.125f32.sqrt()).abs() < 1e-6, "{s:?}");
        assert!(object_block_score(&ours, &truth, &[true; 8], 0).is_err());
    }

    fn pano(w: u32, h: u32, v: f32) -> RenderedPanorama {
        let mut image = HdrImage::new(w, h);
        image.pixels = vec![[v; 3]; (w * h) as usize];
        RenderedPanorama {
            image,
            valid: vec![true; (w * h) as usize],
            sources: vec![Some(RaySource::Probes); (w * h) as usize],
            uncovered: 0,
            gap_filled: 0,
            edge_pixels: 0,
            plan: ReaderPlan {
                light_sources: false,
                shadow_rays: false,
                probes: true,
                probe_visibility: false,
                distant_lights: false,
                reasons: vec![],
            },
        }
    }

    #[test]
    fn scores_by_hand() {
        // Reference 1 everywhere (Y = 1); render 1.1 everywhere: RMSE 0.1 → relative 0.1,
        // bias +0.1 per channel.
        let reference = pano(8, 4, 1.0).image;
        let r = pano(8, 4, 1.1);
        let (s, map) = score(&r, &reference, 0.05).unwrap();
        assert!((s.rel_rmse - 0.1).abs() < 1e-5, "{}", s.rel_rmse);
        assert!(s.bias.iter().all(|b| (b - 0.1).abs() < 1e-5));
        assert!((s.noise_floor - 0.05).abs() < 1e-6);
        // Excess: √(0.1² − 0.05²) = 0.0866; a uniform error survives the box filter whole,
        // against a floor of 0.05 / 4: √(0.1² − 0.0125²) = 0.0992.
        assert!((s.excess - 0.086_602_5).abs() < 1e-5, "{}", s.excess);
        assert!((s.rel_rmse_box4 - 0.1).abs() < 1e-5, "{}", s.rel_rmse_box4);
        assert!(
            (s.excess_box4 - 0.099_215_7).abs() < 1e-5,
            "{}",
            s.excess_box4
        );
        assert!(s.rel_rmse_light.is_nan() && s.light_pixels == 0);
        assert!(map.iter().all(|m| (m - 0.1).abs() < 1e-5));
        // One light pixel at column 0, row 1: its 3 × 3 neighbourhood (wrapping to column 7)
        // is the light region, 9 pixels; invalid pixels are left out.
        let mut r = pano(8, 4, 1.0);
        r.sources[8] = Some(RaySource::LightSource);
        r.image.pixels[8] = [3.0; 3];
        r.valid[31] = false;
        let (s, _) = score(&r, &reference, 0.0).unwrap();
        assert_eq!((s.light_pixels, s.valid_pixels), (9, 31));
        assert_eq!(s.rel_rmse_other, 0.0);
        // Light region: one error of 2 among 9 pixels of Y 1: √(4/9) = 0.6667.
        assert!((s.rel_rmse_light - 2.0 / 3.0).abs() < 1e-5);
        // The box filter: pixel 31 is invalid, so only the block of columns 0–3 counts; its
        // mean is (15 + 3) / 16 = 1.125 against 1.
        assert!(
            (s.rel_rmse_box4 - 0.125).abs() < 1e-5,
            "{}",
            s.rel_rmse_box4
        );
        // Zero-mean noise of ±0.2 in a checkerboard: 0.2 per pixel, nothing after the filter.
        let mut r = pano(8, 4, 1.0);
        for (k, p) in r.image.pixels.iter_mut().enumerate() {
            let v = if (k % 8 + k / 8) % 2 == 0 { 1.2 } else { 0.8 };
            *p = [v; 3];
        }
        let (s, _) = score(&r, &reference, 0.2).unwrap();
        assert!(
            (s.rel_rmse - 0.2).abs() < 1e-5 && s.excess.abs() < 1e-3,
            "{s:?}"
        );
        assert!(
            s.rel_rmse_box4.abs() < 1e-5 && s.excess_box4.abs() < 1e-5,
            "{s:?}"
        );
        assert!(score(&pano(4, 4, 1.0), &reference, 0.0).is_err());
    }
}
