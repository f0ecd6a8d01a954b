//! Linear HDR images held in memory.

/// Linear HDR RGB image, row-major, row 0 at the top.
///
/// Pixel (i, j) is column `i`, row `j` (conventions.md §3); the value is linear radiance.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct HdrImage {
    /// Width in pixels (number of columns).
    pub width: u32,
    /// Height in pixels (number of rows).
    pub height: u32,
    /// `width * height` RGB values, row-major from the top-left.
    pub pixels: Vec<[f32; 3]>,
}

impl HdrImage {
    /// A black (all zeros) image of the given size.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            pixels: vec![[0.0; 3]; width as usize * height as usize],
        }
    }

    /// Index into `pixels` of column `i`, row `j`, or `None` outside the image (or when
    /// `pixels` is shorter than `width * height`).
    pub fn index(&self, i: u32, j: u32) -> Option<usize> {
        if i < self.width && j < self.height {
            let k = j as usize * self.width as usize + i as usize;
            (k < self.pixels.len()).then_some(k)
        } else {
            None
        }
    }

    /// The pixel at column `i`, row `j`; black outside the image (a documented fallback,
    /// never a panic).
    pub fn get(&self, i: u32, j: u32) -> [f32; 3] {
        self.index(i, j).map_or([0.0; 3], |k| self.pixels[k])
    }

    /// Mean of the (up to 8) neighbours of pixel (i, j) inside the image for which `keep`
    /// holds, skipping non-finite or negative values; `None` when none is left.
    pub fn neighbour_mean(
        &self,
        i: u32,
        j: u32,
        keep: impl Fn(u32, u32) -> bool,
    ) -> Option<[f32; 3]> {
        self.ring_mean(i, j, 1, keep)
    }

    /// The mean of the pixels at Chebyshev distance exactly `r` from `(i, j)` inside the image
    /// (no wrap) for which `keep(column, row)` holds and whose values are finite and
    /// non-negative; `None` when there is none (or `r` is 0).
    pub fn ring_mean(
        &self,
        i: u32,
        j: u32,
        r: u32,
        keep: impl Fn(u32, u32) -> bool,
    ) -> Option<[f32; 3]> {
        let r = i64::from(r);
        let mut sum = [0.0f32; 3];
        let mut n = 0u32;
        for dj in -r..=r {
            for di in -r..=r {
                let (x, y) = (i64::from(i) + di, i64::from(j) + dj);
                if r == 0
                    || di.abs().max(dj.abs()) != r
                    || x < 0
                    || y < 0
                    || x > i64::from(u32::MAX)
                    || y > i64::from(u32::MAX)
                {
                    continue;
                }
                let (x, y) = (x as u32, y as u32);
                let Some(k) = self.index(x, y) else {
                    continue;
                };
                let v = self.pixels[k];
                if keep(x, y) && v.iter().all(|c| c.is_finite() && *c >= 0.0) {
                    (0..3).for_each(|c| sum[c] += v[c]);
                    n += 1;
                }
            }
        }
        (n > 0).then(|| sum.map(|s| s / n as f32))
    }

    /// Sets the pixel at column `i`, row `j`; writes outside the image are ignored.
    pub fn set(&mut self, i: u32, j: u32, rgb: [f32; 3]) {
        if let Some(k) = self.index(i, j) {
            self.pixels[k] = rgb;
        }
    }
}

/// Rec. 709 relative luminance of a linear RGB value, the brightness used for light extraction.
pub fn luminance(rgb: [f32; 3]) -> f32 {
    0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]
}

/// The pixels of a `w` × `h` mask that are set or beside a set one (one of their 8 neighbours
/// set): a 3 × 3 dilation, where a pixel's samples can meet what the mask marks.
pub fn mask_dilate(mask: &[bool], w: u32, h: u32) -> Vec<bool> {
    mask_3x3(mask, w, h, false)
}

/// The pixels of a `w` × `h` mask whose 8 neighbours are set too (none off the image): a 3 × 3
/// erosion, the pixels covered whole by what the mask marks.
pub fn mask_erode(mask: &[bool], w: u32, h: u32) -> Vec<bool> {
    mask_3x3(mask, w, h, true)
}

/// A pixel's 3 × 3 neighbourhood: all set (`all`) or any set, pixels off the image unset.
fn mask_3x3(mask: &[bool], w: u32, h: u32, all: bool) -> Vec<bool> {
    let (w, h) = (i64::from(w), i64::from(h));
    let at = |i: i64, j: i64| {
        (0..w).contains(&i) && (0..h).contains(&j) && mask.get((j * w + i) as usize) == Some(&true)
    };
    (0..h)
        .flat_map(|j| (0..w).map(move |i| (i, j)))
        .map(|(i, j)| {
            let mut cells = (-1..=1).flat_map(|dj| (-1..=1).map(move |di| (di, dj)));
            if all {
                cells.all(|(di, dj)| at(i + di, j + dj))
            } else {
                cells.any(|(di, dj)| at(i + di, j + dj))
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_dilate_and_erode_over_3_by_3() {
        // 5 × 4: a 3 × 3 block at (1..4, 0..3).
        let mask: Vec<bool> = (0..20)
            .map(|k| (1..4).contains(&(k % 5)) && k / 5 < 3)
            .collect();
        let grown = mask_dilate(&mask, 5, 4);
        assert!(grown.iter().all(|&g| g), "every pixel is beside the block");
        let core = mask_erode(&mask, 5, 4);
        // Only (2, 1) has its 8 neighbours in the block; the top row's are off the image.
        assert_eq!(core.iter().filter(|&&c| c).count(), 1);
        assert!(core[5 + 2]);
        assert!(mask_dilate(&[false; 4], 2, 2).iter().all(|&g| !g));
    }

    #[test]
    fn ring_means_take_only_their_ring() {
        // 7 × 7, each pixel's value its Chebyshev distance from the centre (3, 3); the ring
        // at 2 has 16 pixels, 15 of them kept.
        let mut img = HdrImage::new(7, 7);
        for j in 0..7u32 {
            for i in 0..7u32 {
                let r = (i as i32 - 3).abs().max((j as i32 - 3).abs()) as f32;
                img.set(i, j, [r; 3]);
            }
        }
        for r in 1..=3 {
            assert_eq!(img.ring_mean(3, 3, r, |_, _| true), Some([r as f32; 3]));
        }
        assert_eq!(img.ring_mean(3, 3, 0, |_, _| true), None);
        assert_eq!(
            img.ring_mean(3, 3, 2, |x, y| (x, y) != (1, 1)),
            Some([2.0; 3])
        );
        // At a corner only the part inside counts: (2, 0), (2, 1), (2, 2), (1, 2), (0, 2), whose
        // values are 3, 2, 1, 2, 3. Nothing kept is None.
        assert_eq!(img.ring_mean(0, 0, 2, |_, _| true), Some([11.0 / 5.0; 3]));
        assert_eq!(img.ring_mean(3, 3, 1, |_, _| false), None);
        assert_eq!(img.neighbour_mean(3, 3, |_, _| true), Some([1.0; 3]));
    }

    #[test]
    fn new_get_set_roundtrip_and_bounds() {
        let mut img = HdrImage::new(3, 2);
        assert_eq!(img.pixels.len(), 6);
        img.set(2, 1, [1.0, 2.0, 3.0]);
        assert_eq!(img.get(2, 1), [1.0, 2.0, 3.0]);
        assert_eq!(img.pixels[5], [1.0, 2.0, 3.0]);
        img.set(3, 0, [9.0; 3]); // ignored
        assert_eq!(img.get(3, 0), [0.0; 3]);
        assert_eq!(img.get(0, 2), [0.0; 3]);
        assert!(img.pixels.iter().all(|p| p[0] != 9.0));
    }

    #[test]
    fn luminance_of_white_is_one() {
        assert!((luminance([1.0, 1.0, 1.0]) - 1.0).abs() < 1e-6);
    }
}
