//! How an object composited on a plate (differential rendering, [`crate::object`]) compares
//! with the ground truth of the room with the object in it (the simulator's `both.exr`),
//! region by region: the object itself, its shadow on the room, and the rest of the plate,
//! which the composite must leave as it is.

use sslf_model::HdrImage;
use sslf_model::image::luminance;

use crate::error::{ReaderError, Result};
use crate::metrics::{ObjectScore, SCORE_BLOCK, object_block_score, object_score};

/// A pixel off the object is in its shadow when the truth with the object differs from the
/// plate by more than this share of the plate's luminance (issue 14's definition).
pub const SHADOW_CHANGE: f32 = 0.05;

/// A composite's scores against the truth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompositeScore {
    /// Over the object's interior pixels (covered whole by it).
    pub object: ObjectScore,
    /// Over the object's shadow: pixels neither on the object nor beside it whose truth
    /// differs from the plate by more than [`SHADOW_CHANGE`].
    pub shadow: ObjectScore,
    /// [`Self::object`] over [`SCORE_BLOCK`]² blocks (the truth's noise a fifth).
    pub object_blocks: ObjectScore,
    /// [`Self::shadow`] over [`SCORE_BLOCK`]² blocks.
    pub shadow_blocks: ObjectScore,
    /// The other pixels neither on the object nor beside it.
    pub rest: usize,
    /// Of those, the ones the composite leaves exactly as the plate.
    pub rest_unchanged: usize,
    /// Of those, the largest change the composite makes to the plate, |ΔY| / Y of the plate
    /// (the truth changes them by up to [`SHADOW_CHANGE`]).
    pub rest_max_change: f32,
    /// The mean of that change over the rest.
    pub rest_mean_change: f32,
    /// The mean change the truth makes to the plate over the rest, |ΔY| / Y: what a
    /// composite that follows the truth would change them by (the object does take a share
    /// of every room point's light; and the truth's noise apart from the plate's).
    pub rest_truth_change: f32,
    /// The mean error of the composite over the rest, |Y − Y of the truth| / Y of the plate:
    /// to read against [`Self::rest_truth_change`], the error of the plate as it is.
    pub rest_mean_error: f32,
}

/// Scores `composite` against `truth` over the regions of [`CompositeScore`]; `mask` marks the
/// pixels whose centre ray meets the object, `interior` those covered whole (all `w × h`).
pub fn composite_score(
    composite: &HdrImage,
    truth: &HdrImage,
    plate: &HdrImage,
    mask: &[bool],
    interior: &[bool],
) -> Result<CompositeScore> {
    let (w, h) = (composite.width as usize, composite.height as usize);
    let n = w * h;
    let size = (composite.width, composite.height);
    let lengths = [
        composite.pixels.len(),
        truth.pixels.len(),
        plate.pixels.len(),
        mask.len(),
        interior.len(),
    ];
    if lengths.iter().any(|&l| l != n)
        || (truth.width, truth.height) != size
        || (plate.width, plate.height) != size
    {
        return Err(ReaderError::Invalid(format!(
            "composite {w}×{h}, truth {}×{}, plate {}×{}, masks of {} and {} pixels",
            truth.width,
            truth.height,
            plate.width,
            plate.height,
            mask.len(),
            interior.len()
        )));
    }
    // The object and the pixels beside it (its silhouette's partly covered pixels).
    let near_object = sslf_model::image::mask_dilate(mask, composite.width, composite.height);
    let mut shadow = vec![false; n];
    let (mut rest, mut rest_unchanged) = (0, 0);
    let (mut max_change, mut sum_change) = (0.0f32, 0.0f64);
    let (mut sum_truth, mut sum_error) = (0.0f64, 0.0f64);
    for (k, in_shadow) in shadow.iter_mut().enumerate() {
        if near_object[k] {
            continue;
        }
        let (t, p) = (luminance(truth.pixels[k]), luminance(plate.pixels[k]));
        if (t - p).abs() > SHADOW_CHANGE * p {
            *in_shadow = true;
        } else {
            rest += 1;
            rest_unchanged += (composite.pixels[k] == plate.pixels[k]) as usize;
            let c = luminance(composite.pixels[k]);
            let of_plate = |v: f32| if p > 0.0 { v.abs() / p } else { 0.0 };
            let change = of_plate(c - p);
            max_change = max_change.max(change);
            sum_change += f64::from(change);
            sum_truth += f64::from(of_plate(t - p));
            sum_error += f64::from(of_plate(c - t));
        }
    }
    Ok(CompositeScore {
        object: object_score(composite, truth, interior)?,
        shadow: object_score(composite, truth, &shadow)?,
        object_blocks: object_block_score(composite, truth, interior, SCORE_BLOCK)?,
        shadow_blocks: object_block_score(composite, truth, &shadow, SCORE_BLOCK)?,
        rest,
        rest_unchanged,
        rest_max_change: max_change,
        rest_mean_change: (sum_change / rest.max(1) as f64) as f32,
        rest_truth_change: (sum_truth / rest.max(1) as f64) as f32,
        rest_mean_error: (sum_error / rest.max(1) as f64) as f32,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_follow_the_truth_and_the_plate() {
        // 6 × 1: the object at pixel 0; pixel 1 beside it; pixel 2 in its shadow (truth 0.5
        // of the plate), rendered 0.6; pixels 3–5 unchanged in truth, the composite exact at
        // 3 and 4 and off at 5.
        let img = |v: [f32; 6]| HdrImage {
            width: 6,
            height: 1,
            pixels: v.iter().map(|&x| [x; 3]).collect(),
        };
        let plate = img([1.0; 6]);
        let truth = img([2.0, 1.0, 0.5, 1.0, 1.0, 1.0]);
        let composite = img([2.2, 1.0, 0.6, 1.0, 1.0, 1.01]);
        let mask = [true, false, false, false, false, false];
        let s = composite_score(&composite, &truth, &plate, &mask, &mask).unwrap();
        assert_eq!(s.object.pixels, 1);
        assert!((s.object.bias - 0.1).abs() < 1e-6, "{:?}", s.object);
        assert_eq!(s.shadow.pixels, 1);
        assert!((s.shadow.bias - 0.2).abs() < 1e-6, "{:?}", s.shadow);
        assert_eq!((s.rest, s.rest_unchanged), (3, 2));
        assert!((s.rest_max_change - 0.01).abs() < 1e-6, "{s:?}");
        assert!((s.rest_mean_change - 0.01 / 3.0).abs() < 1e-6, "{s:?}");
        // The truth changes none of the three; the composite is off by 0.01 at one.
        assert_eq!(s.rest_truth_change, 0.0);
        assert!((s.rest_mean_error - 0.01 / 3.0).abs() < 1e-6, "{s:?}");
    }
}
