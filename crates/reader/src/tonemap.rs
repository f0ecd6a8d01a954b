//! Tone mapping of linear HDR images to 8-bit sRGB for people to look at.
//!
//! Reinhard's global operator: the exposure puts the log-average luminance of the image at
//! middle grey (0.18), luminance `L` is compressed to `L / (1 + L)` with the colour ratios
//! kept, and the result is sRGB-encoded. Deterministic; the exposure can be shared between
//! images (a render and its reference) so they compare by eye.

use sslf_model::HdrImage;
use sslf_model::image::luminance;

/// A global tone map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToneMap {
    /// Factor on linear radiance before compression.
    pub exposure: f32,
}

impl ToneMap {
    /// Exposure that maps the log-average luminance of the image's non-black pixels to 0.18
    /// (1 for an all-black image).
    pub fn auto(img: &HdrImage) -> Self {
        let (mut sum, mut n) = (0.0f64, 0usize);
        for p in &img.pixels {
            let y = luminance(*p);
            if y.is_finite() && y > 0.0 {
                sum += (y as f64).ln();
                n += 1;
            }
        }
        let exposure = if n == 0 {
            1.0
        } else {
            (0.18 / (sum / n as f64).exp()) as f32
        };
        ToneMap {
            exposure: if exposure.is_finite() && exposure > 0.0 {
                exposure
            } else {
                1.0
            },
        }
    }

    /// One pixel: exposure, Reinhard on luminance, sRGB, 8 bits.
    pub fn pixel(&self, rgb: [f32; 3]) -> [u8; 3] {
        let c = rgb.map(|v| if v.is_finite() { v.max(0.0) } else { 0.0 } * self.exposure);
        let y = luminance(c);
        let s = 1.0 / (1.0 + y);
        c.map(|v| srgb8(v * s))
    }

    /// The whole image, row-major.
    pub fn apply(&self, img: &HdrImage) -> Vec<[u8; 3]> {
        img.pixels.iter().map(|p| self.pixel(*p)).collect()
    }
}

/// sRGB encoding of a linear value in [0, 1] (clamped) to 8 bits.
pub fn srgb8(v: f32) -> u8 {
    let v = if v.is_finite() {
        v.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let e = if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (255.0 * e + 0.5).clamp(0.0, 255.0) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn middle_grey_and_limits() {
        let mut img = HdrImage::new(2, 1);
        img.pixels = vec![[2.0; 3], [2.0; 3]];
        let tm = ToneMap::auto(&img);
        // Log-average 2 → exposure 0.09; 0.18/1.18 = 0.15254 → sRGB 0.42695 → 255·0.42695 = 109.4 → 109.
        assert!((tm.exposure - 0.09).abs() < 1e-6);
        assert_eq!(tm.pixel([2.0; 3]), [109; 3]);
        assert_eq!(tm.pixel([0.0; 3]), [0; 3]);
        assert_eq!(tm.pixel([f32::NAN, -1.0, f32::INFINITY]), [0, 0, 0]);
        assert_eq!(srgb8(1.0), 255);
        assert_eq!(ToneMap::auto(&HdrImage::new(3, 3)).exposure, 1.0);
    }
}
