//! Otsu's thresholds of Sec. 3.1.1: on a histogram of any values, and on each probe's log
//! luminance (the bright pixels that are cast onto the mesh).
//!
//! **Why log luminance.** Otsu picks the threshold that best separates two classes of a
//! histogram. HDR radiance spans many decades (a lamp can be 10⁴–10⁶ times a dark wall): on a
//! linear histogram nearly every pixel falls in the first bin and the split lands inside the
//! lamp's own distribution or at an outlier. On `ln(luminance)` each decade gets equal room, so
//! the dark room and the lights form two separable modes, which is the paper's "intensity much
//! higher than other areas" criterion. Luminance is Rec. 709 `Y` of the linear RGB.

use crate::image::{HdrImage, luminance};

/// Histogram bins used by [`otsu_threshold`].
pub const OTSU_BINS: usize = 256;

/// Otsu's threshold of finite `values`: the value `t` maximizing the between-class variance
/// of `{v ≤ t}` and `{v > t}` on a [`OTSU_BINS`]-bin histogram over `[min, max]`.
///
/// Non-finite values are ignored. `None` when fewer than two distinct finite values exist (a
/// constant image has no split). When several splits tie (e.g. a two-valued image, where every
/// split between the two values is optimal) the middle of the tied range is returned.
pub fn otsu_threshold(values: impl IntoIterator<Item = f32>) -> Option<f32> {
    let vals: Vec<f64> = values
        .into_iter()
        .filter(|v| v.is_finite())
        .map(|v| v as f64)
        .collect();
    let (mn, mx) = vals
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if vals.is_empty() || mx <= mn {
        return None;
    }
    let width = (mx - mn) / OTSU_BINS as f64;
    let bin = |v: f64| (((v - mn) / width) as usize).min(OTSU_BINS - 1);
    let mut hist = [0u64; OTSU_BINS];
    for &v in &vals {
        hist[bin(v)] += 1;
    }
    let total = vals.len() as f64;
    let centre = |b: usize| mn + (b as f64 + 0.5) * width;
    let sum_all: f64 = (0..OTSU_BINS).map(|b| hist[b] as f64 * centre(b)).sum();
    let (mut w0, mut s0) = (0.0f64, 0.0f64);
    let mut var = [f64::NEG_INFINITY; OTSU_BINS];
    for b in 0..OTSU_BINS - 1 {
        w0 += hist[b] as f64;
        s0 += hist[b] as f64 * centre(b);
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let m0 = s0 / w0;
        let m1 = (sum_all - s0) / w1;
        var[b] = w0 * w1 * (m0 - m1) * (m0 - m1);
    }
    let best = var.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !best.is_finite() {
        return None;
    }
    let tie = best * (1.0 - 1e-12);
    let first = var.iter().position(|&v| v >= tie)?;
    let last = var.iter().rposition(|&v| v >= tie)?;
    // Split after bin k means the threshold is bin k's upper edge; take the middle of ties.
    let edge = |k: usize| mn + (k as f64 + 1.0) * width;
    Some(((edge(first) + edge(last)) / 2.0) as f32)
}

/// The bright-pixel luminance threshold of an HDR image: `exp` of Otsu's threshold on
/// `ln(Y)` (see the module doc for why log). A pixel is bright when `Y > threshold`.
///
/// Only pixels that carry light take part: NaN, ±∞, zero and negative luminance are left out
/// of the histogram (+∞ still counts as bright in [`bright_mask`]). A probe that looks through
/// an opening into nothing has many exact zeros; counted as the darkest level they would make
/// Otsu split *black* from *everything lit*, and every lit wall would be "bright". `None` for
/// an image with fewer than two distinct positive levels.
pub fn log_luminance_threshold(img: &HdrImage) -> Option<f32> {
    luminance_threshold(img.pixels.iter().map(|p| luminance(*p)))
}

/// [`log_luminance_threshold`] over any set of luminance values (e.g. only a probe's valid
/// pixels).
pub fn luminance_threshold(lum: impl IntoIterator<Item = f32>) -> Option<f32> {
    luminance_thresholds(lum).map(|(bright, _)| bright)
}

/// Two levels of Otsu on log luminance: the bright threshold of [`luminance_threshold`], and
/// Otsu's threshold again over the pixels at or below it (the *candidate* threshold, equal to
/// the bright one when the dark class has no split). Pixels above the candidate threshold are
/// what the energy test ([`crate::emission`]) examines: a lamp dimmer than the brightest
/// lamp by 100 : 1 falls into Otsu's dark class but not below its second split.
pub fn luminance_thresholds(lum: impl IntoIterator<Item = f32>) -> Option<(f32, f32)> {
    let logs: Vec<f32> = lum
        .into_iter()
        .filter(|v| v.is_finite() && *v > 0.0)
        .map(f32::ln)
        .collect();
    let t = otsu_threshold(logs.iter().copied())?;
    let low = otsu_threshold(logs.iter().copied().filter(|v| *v <= t)).unwrap_or(t);
    Some(((t as f64).exp() as f32, (low as f64).exp() as f32))
}

/// Whether a luminance is bright against `threshold` (+∞ is, NaN is not).
pub(super) fn is_bright(y: f32, threshold: f32) -> bool {
    y == f32::INFINITY || (y.is_finite() && y > threshold)
}

/// Which pixels of `img` are bright (luminance above [`log_luminance_threshold`]; +∞ counts as
/// bright, NaN never). All false when the image has no threshold (constant image).
pub fn bright_mask(img: &HdrImage) -> Vec<bool> {
    match log_luminance_threshold(img) {
        Some(t) => img
            .pixels
            .iter()
            .map(|p| is_bright(luminance(*p), t))
            .collect(),
        None => vec![false; img.pixels.len()],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn image_from(values: &[f32], width: u32) -> HdrImage {
        let height = values.len() as u32 / width;
        let mut img = HdrImage::new(width, height);
        for (k, v) in values.iter().enumerate() {
            img.pixels[k] = [*v; 3];
        }
        img
    }

    #[test]
    fn otsu_on_a_constant_image() {
        let img = image_from(&[0.7; 64], 8);
        assert_eq!(log_luminance_threshold(&img), None);
        assert!(bright_mask(&img).iter().all(|b| !b));
        assert_eq!(otsu_threshold([]), None);
        assert_eq!(otsu_threshold([3.0]), None);
    }

    #[test]
    fn otsu_on_a_two_valued_image() {
        // 60 pixels at 0.1, 4 at 1000: the threshold sits between (geometric middle in log).
        let mut v = vec![0.1f32; 60];
        v.extend([1000.0; 4]);
        let img = image_from(&v, 8);
        let t = log_luminance_threshold(&img).unwrap();
        assert!(t > 0.1 && t < 1000.0);
        // Middle of the tied range in log space: √(0.1·1000) = 10 (up to one bin).
        assert!((t.ln() - 10f32.ln()).abs() < 0.1, "{t}");
        let m = bright_mask(&img);
        assert_eq!(m.iter().filter(|b| **b).count(), 4);
        // Plain Otsu golden: values {0, 0, 1, 1} split at 0.5.
        let t = otsu_threshold([0.0, 0.0, 1.0, 1.0]).unwrap();
        assert!((t - 0.5).abs() < 1e-2, "{t}");
    }

    #[test]
    fn otsu_with_nan_inf_and_negative_pixels() {
        let mut v = vec![0.5f32; 50];
        v.extend([200.0; 6]);
        v.extend([
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -3.0,
            -1e-4,
            0.0,
            0.5,
            0.5,
        ]);
        let img = image_from(&v, 8);
        let t = log_luminance_threshold(&img).unwrap();
        assert!(t.is_finite() && t > 0.5 && t < 200.0, "{t}");
        let m = bright_mask(&img);
        // The six lamps and the +∞ pixel; never NaN, −∞, or the negatives.
        assert_eq!(m.iter().filter(|b| **b).count(), 7);
        assert!(!m[56] && m[57] && !m[58] && !m[59] && !m[60] && !m[61]);
        let all_bad = image_from(&[f32::NAN, -1.0, 0.0, f32::NEG_INFINITY], 2);
        assert_eq!(log_luminance_threshold(&all_bad), None);
    }

    #[test]
    fn otsu_radiance_from_1e_minus6_to_1e6() {
        // A dark room spread over 1e-6..1e-2 and lamps at 1e4..1e6, in one image.
        let mut v = Vec::new();
        for k in 0..240 {
            v.push(10f32.powf(-6.0 + 4.0 * k as f32 / 239.0));
        }
        for k in 0..16 {
            v.push(10f32.powf(4.0 + 2.0 * k as f32 / 15.0));
        }
        let img = image_from(&v, 16);
        let t = log_luminance_threshold(&img).unwrap();
        assert!(t > 1e-2 && t < 1e4, "{t}");
        assert_eq!(bright_mask(&img).iter().filter(|b| **b).count(), 16);
        // On a linear histogram the split would land among the lamps, not below them.
        let lin = otsu_threshold(v.iter().copied()).unwrap();
        assert!(lin > 1e4, "linear Otsu misses most lamps: {lin}");
    }

    /// The issue-10 case: a probe looking through an open side into nothing (exact zeros, 40 %
    /// of the image), lit walls spread over 0.05 … 0.5 and a lamp at 40. Zeros carry no light
    /// and take no part, so the split falls between the walls and the lamp; the candidate
    /// threshold splits the walls' own range.
    #[test]
    fn zeros_do_not_form_the_dark_class() {
        let mut v = vec![0.0f32; 400];
        for k in 0..560 {
            v.push(0.05 * 10f32.powf(k as f32 / 559.0));
        }
        v.extend([40.0; 40]);
        let img = image_from(&v, 10);
        let t = log_luminance_threshold(&img).unwrap();
        assert!(t > 0.5 && t < 40.0, "{t}");
        assert_eq!(bright_mask(&img).iter().filter(|b| **b).count(), 40);
        let (bright, low) = luminance_thresholds(v.iter().copied()).unwrap();
        assert_eq!(bright, t);
        // Otsu on a uniform log range splits it in the middle: √(0.05 · 0.5) ≈ 0.158.
        assert!((low.ln() - 0.158f32.ln()).abs() < 0.05, "{low}");
    }

    proptest! {
        #[test]
        fn prop_otsu_within_range(v in prop::collection::vec(prop_oneof![
            1e-6f32..1e6, Just(f32::NAN), Just(f32::INFINITY), Just(-1.0f32), Just(0.0f32)], 0..200)) {
            let img = image_from(&v, 1);
            if let Some(t) = log_luminance_threshold(&img) {
                prop_assert!(t.is_finite() && t > 0.0);
                let fin: Vec<f32> = v.iter().copied().filter(|x| x.is_finite() && *x > 0.0).collect();
                let lo = fin.iter().copied().fold(f32::INFINITY, f32::min);
                let hi = fin.iter().copied().fold(0.0, f32::max);
                prop_assert!(t >= lo * 0.999 && t <= hi * 1.001, "{} not in [{}, {}]", t, lo, hi);
            }
            let m = bright_mask(&img);
            prop_assert_eq!(m.len(), v.len());
        }
    }
}
