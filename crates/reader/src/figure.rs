//! Pictures for people to judge a render by: the truth, our render and a signed error map
//! side by side, each titled, the map with its colour bar.

use font8x8::UnicodeFonts;
use sslf_model::HdrImage;
use sslf_model::image::luminance;

use crate::error::{ReaderError, Result};
use crate::tonemap::ToneMap;

/// The error map's full scale: a pixel whose luminance is this share of the truth's mean
/// above the truth is full red, below it full blue (white: no error). ±25 %: the issue's
/// bounds (5 % over the object, 10 % over its shadow) sit in the pale middle, an error a
/// person would notice stands out.
pub const ERROR_RANGE: f32 = 0.25;

/// An 8-bit RGB picture, rows top first.
#[derive(Clone, Debug, PartialEq)]
pub struct Picture {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major pixels.
    pub pixels: Vec<[u8; 3]>,
}

const BACKGROUND: [u8; 3] = [40, 40, 40];
const TEXT: [u8; 3] = [230, 230, 230];
/// Gap between and around the panels.
const GAP: u32 = 8;
/// Text is the 8 × 8 font drawn at this scale.
const TEXT_SCALE: u32 = 2;
/// Height of the colour bar.
const BAR: u32 = 12;
/// Panels are at least this tall (small views are enlarged by a whole factor).
const MIN_PANEL_HEIGHT: u32 = 240;

impl Picture {
    fn new(width: u32, height: u32) -> Self {
        Picture {
            width,
            height,
            pixels: vec![BACKGROUND; width as usize * height as usize],
        }
    }

    fn set(&mut self, x: u32, y: u32, c: [u8; 3]) {
        if x < self.width && y < self.height {
            self.pixels[(y * self.width + x) as usize] = c;
        }
    }

    /// `text` (ASCII; anything else drawn as `?`) with its top-left corner at `(x, y)`.
    fn text(&mut self, x: u32, y: u32, text: &str) {
        for (k, ch) in text.chars().enumerate() {
            let glyph = font8x8::BASIC_FONTS
                .get(ch)
                .or_else(|| font8x8::BASIC_FONTS.get('?'))
                .unwrap_or([0; 8]);
            let x0 = x + k as u32 * 8 * TEXT_SCALE;
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8u32 {
                    if bits >> col & 1 == 1 {
                        for dy in 0..TEXT_SCALE {
                            for dx in 0..TEXT_SCALE {
                                let (px, py) =
                                    (x0 + col * TEXT_SCALE + dx, y + row as u32 * TEXT_SCALE + dy);
                                self.set(px, py, TEXT);
                            }
                        }
                    }
                }
            }
        }
    }

    /// `w × h` pixels `src`, each drawn as an `s × s` block, at `(x, y)`.
    fn blit(&mut self, x: u32, y: u32, w: u32, h: u32, s: u32, src: &[[u8; 3]]) {
        for j in 0..h * s {
            for i in 0..w * s {
                self.set(x + i, y + j, src[((j / s) * w + i / s) as usize]);
            }
        }
    }
}

/// The error colour of relative error `e` (ours − truth over the truth's mean): white at 0,
/// to red at `+ERROR_RANGE` and blue at `−ERROR_RANGE`.
pub fn error_colour(e: f32) -> [u8; 3] {
    let t = if e.is_finite() {
        (e / ERROR_RANGE).clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let fade = (255.0 * (1.0 - t.abs())).round() as u8;
    if t >= 0.0 {
        [255, fade, fade]
    } else {
        [fade, fade, 255]
    }
}

/// Truth | ours | error map (luminance, relative to the truth's mean over the picture), the
/// first two tone-mapped alike with `tone`, titled with `titles` (truth's, ours), a colour
/// bar with its scale under the map. An error for images of different sizes.
pub fn side_by_side(
    truth: &HdrImage,
    ours: &HdrImage,
    tone: ToneMap,
    titles: [&str; 2],
) -> Result<Picture> {
    let (w, h) = (truth.width, truth.height);
    if (ours.width, ours.height) != (w, h) || w == 0 || h == 0 {
        return Err(ReaderError::Invalid(format!(
            "side by side: truth {}×{}, ours {}×{}",
            w, h, ours.width, ours.height
        )));
    }
    let mean = truth
        .pixels
        .iter()
        .map(|p| luminance(*p) as f64)
        .sum::<f64>()
        / truth.pixels.len() as f64;
    let error: Vec<[u8; 3]> = truth
        .pixels
        .iter()
        .zip(&ours.pixels)
        .map(|(t, o)| {
            let e = (luminance(*o) - luminance(*t)) as f64 / mean.max(f64::MIN_POSITIVE);
            error_colour(e as f32)
        })
        .collect();
    let s = MIN_PANEL_HEIGHT.div_ceil(h).max(1);
    let (pw, ph) = (w * s, h * s);
    let line = 8 * TEXT_SCALE;
    let top = GAP + line + GAP;
    let width = 3 * pw + 4 * GAP;
    let height = top + ph + GAP + BAR + GAP / 2 + line + GAP;
    let mut pic = Picture::new(width, height);
    let xs = [GAP, 2 * GAP + pw, 3 * GAP + 2 * pw];
    pic.blit(xs[0], top, w, h, s, &tone.apply(truth));
    pic.blit(xs[1], top, w, h, s, &tone.apply(ours));
    pic.blit(xs[2], top, w, h, s, &error);
    pic.text(xs[0], GAP, titles[0]);
    pic.text(xs[1], GAP, titles[1]);
    pic.text(xs[2], GAP, "(ours - truth) / mean");
    // The colour bar under the map, −ERROR_RANGE to +ERROR_RANGE left to right.
    let y_bar = top + ph + GAP;
    for i in 0..pw {
        let e = ERROR_RANGE * (2.0 * (i as f32 + 0.5) / pw as f32 - 1.0);
        for j in 0..BAR {
            pic.set(xs[2] + i, y_bar + j, error_colour(e));
        }
    }
    let pct = (100.0 * ERROR_RANGE).round() as i32;
    let y_text = y_bar + BAR + GAP / 2;
    let label = |v: i32| {
        if v > 0 {
            format!("+{v}%")
        } else {
            format!("{v}%")
        }
    };
    pic.text(xs[2], y_text, &label(-pct));
    let zero_x = xs[2] + pw / 2 - 4 * TEXT_SCALE;
    pic.text(zero_x, y_text, "0");
    let right = label(pct);
    let right_x = xs[2] + pw - right.len() as u32 * 8 * TEXT_SCALE;
    pic.text(right_x, y_text, &right);
    Ok(pic)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_colours_run_blue_white_red() {
        assert_eq!(error_colour(0.0), [255, 255, 255]);
        assert_eq!(error_colour(ERROR_RANGE), [255, 0, 0]);
        assert_eq!(error_colour(-ERROR_RANGE), [0, 0, 255]);
        assert_eq!(error_colour(10.0), [255, 0, 0]);
        assert_eq!(error_colour(0.5 * ERROR_RANGE), [255, 128, 128]);
        assert_eq!(error_colour(f32::NAN), [255, 255, 255]);
    }

    #[test]
    fn panels_hold_the_images_and_the_map_their_errors() {
        // Truth 1 everywhere; ours 1.25 on the left half: full red there, white elsewhere.
        let (w, h) = (8, 6);
        let mut truth = HdrImage::new(w, h);
        truth.pixels = vec![[1.0; 3]; (w * h) as usize];
        let mut ours = truth.clone();
        for j in 0..h {
            for i in 0..w / 2 {
                ours.pixels[(j * w + i) as usize] = [1.25; 3];
            }
        }
        let tone = ToneMap { exposure: 1.0 };
        let pic = side_by_side(&truth, &ours, tone, ["truth", "ours"]).unwrap();
        let s = MIN_PANEL_HEIGHT.div_ceil(h);
        let top = GAP + 8 * TEXT_SCALE + GAP;
        let at = |x: u32, y: u32| pic.pixels[(y * pic.width + x) as usize];
        // The truth panel's first pixel is the truth tone-mapped; ours' its own.
        assert_eq!(at(GAP, top), tone.pixel([1.0; 3]));
        assert_eq!(at(2 * GAP + w * s, top), tone.pixel([1.25; 3]));
        // The map: left half red, right half white.
        let x_map = 3 * GAP + 2 * w * s;
        assert_eq!(at(x_map, top + 1), [255, 0, 0]);
        assert_eq!(at(x_map + w * s - 1, top + 1), [255, 255, 255]);
        // The bar runs from blue to red.
        let y_bar = top + h * s + GAP;
        assert_eq!(at(x_map, y_bar)[2], 255);
        assert_eq!(at(x_map + w * s - 1, y_bar)[0], 255);
        assert!(side_by_side(&truth, &HdrImage::new(w, h + 1), tone, ["a", "b"]).is_err());
    }
}
