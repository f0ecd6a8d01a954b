//! The object's shadow on the room, pooled over neighbouring pixels of one surface.
//!
//! Each pixel estimates, at its first camera samples on the room, the irradiance its surface
//! point receives without the object and the change the object makes to it
//! (`Shader::room_shadow_pair`). The shadow is `1 + change / irradiance`. Both vary slowly
//! over a few pixels (at 480 × 360 a pixel of the sample's view is about 3 mm of floor; the
//! sun's penumbra is wider), so each pixel takes them from its neighbours on the same surface:
//! the change and the direct irradiance (sharp at the sun patch's edge, but well sampled)
//! from [`SHARE_RADIUS`], the indirect irradiance (one ray a sample, smooth) from the wider
//! [`INDIRECT_RADIUS`]. With the indirect part from its own ray alone, a wall pixel the object
//! barely changes took a ±30 % shadow when that ray happened to see a dark corner.

use glam::Vec3;

/// Pixels each side of a pixel whose shadow changes and direct irradiance it shares: 1, a
/// 3 × 3 neighbourhood (the shadow blurred by at most a pixel; nine times the pairs).
pub const SHARE_RADIUS: i64 = 1;

/// Pixels each side of a pixel whose indirect irradiance (without the object) it shares: 4, a
/// 9 × 9 neighbourhood, 81 times the one cosine ray of a pair (3 cm of the sample's floor at
/// 480 × 360, where the room's indirect light changes by a few per cent at most).
pub const INDIRECT_RADIUS: i64 = 4;

/// Neighbours on the same surface: normals within about 18° (cos ≥ 0.95) ...
const SAME_NORMAL: f32 = 0.95;
/// ... and the neighbour's point off the pixel's tangent plane by less than this share of
/// the pixel's distance from the camera (2 %: a floor and a table top 0.7 m above it never
/// pool; neighbours on one plane are 0 off it but for f32 rounding).
const SAME_PLANE: f32 = 0.02;

/// What one pixel knows of the object's shadow, summed over its shadow samples: how many
/// pairs (0 where no ray of its samples met the object: then it changes nothing there and
/// the pixel keeps its plate to the bit), the change the object makes to the irradiance,
/// the irradiance without the object in its direct and indirect parts, and the first shadow
/// sample's room point and normal (`None` where no camera sample met a room surface that
/// takes a shadow).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct ShadowSums {
    pub(super) pairs: u32,
    pub(super) change: Vec3,
    pub(super) direct: Vec3,
    pub(super) indirect: Vec3,
    pub(super) surface: Option<(Vec3, Vec3)>,
}

impl ShadowSums {
    /// Adds another pair's sums (the surface stays this one's).
    pub(super) fn add(&mut self, other: &ShadowSums) {
        self.pairs += other.pairs;
        self.change += other.change;
        self.direct += other.direct;
        self.indirect += other.indirect;
    }
}

/// Per pixel of a `w` × `h` view seen from `eye`, the object's shadow on the room: `1 +
/// change / (direct + indirect)`, each the mean over the pixel's neighbours on its own surface
/// (itself included; [`SHARE_RADIUS`], and [`INDIRECT_RADIUS`] for the indirect part). Exactly
/// 1 where the pixel's own rays never met the object, or where every pooled change is 0, so
/// those pixels keep their plate.
pub(super) fn shared_ratios(sums: &[ShadowSums], w: u32, h: u32, eye: Vec3) -> Vec<Vec3> {
    let (wi, hi) = (i64::from(w), i64::from(h));
    (0..hi)
        .flat_map(|j| (0..wi).map(move |i| (i, j)))
        .map(|(i, j)| {
            let me = &sums[(j * wi + i) as usize];
            let Some((x, n)) = me.surface.filter(|_| me.pairs > 0) else {
                return Vec3::ONE;
            };
            let tolerance = SAME_PLANE * (x - eye).length();
            let (mut near, mut wide) = (ShadowSums::default(), ShadowSums::default());
            for dj in -INDIRECT_RADIUS..=INDIRECT_RADIUS {
                for di in -INDIRECT_RADIUS..=INDIRECT_RADIUS {
                    let (ni, nj) = (i + di, j + dj);
                    if !(0..wi).contains(&ni) || !(0..hi).contains(&nj) {
                        continue;
                    }
                    let other = &sums[(nj * wi + ni) as usize];
                    let same = other.pairs > 0
                        && other.surface.is_some_and(|(y, m)| {
                            n.dot(m) >= SAME_NORMAL && (y - x).dot(n).abs() <= tolerance
                        });
                    if !same {
                        continue;
                    }
                    wide.add(other);
                    if di.abs() <= SHARE_RADIUS && dj.abs() <= SHARE_RADIUS {
                        near.add(other);
                    }
                }
            }
            let irradiance = near.direct / near.pairs as f32 + wide.indirect / wide.pairs as f32;
            ratio(near.change / near.pairs as f32, irradiance)
        })
        .collect()
}

/// Per channel, `1 + change / irradiance` in [0, 2] (the object can also reflect light onto
/// the room); exactly 1 where the change is 0 or nothing was estimated.
fn ratio(change: Vec3, irradiance: Vec3) -> Vec3 {
    let r = |c: f32, e: f32| {
        let q = c / e;
        if c != 0.0 && e > 0.0 && q.is_finite() {
            (1.0 + q).clamp(0.0, 2.0)
        } else {
            1.0
        }
    };
    Vec3::new(
        r(change.x, irradiance.x),
        r(change.y, irradiance.y),
        r(change.z, irradiance.z),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const EYE: Vec3 = Vec3::new(0.0, 0.0, 2.0);

    /// A pair on the floor (z = 0, normal +z) at `x` with its change, direct and indirect
    /// irradiance (all channels alike).
    fn floor(x: f32, change: f32, direct: f32, indirect: f32) -> ShadowSums {
        ShadowSums {
            pairs: 1,
            change: Vec3::splat(change),
            direct: Vec3::splat(direct),
            indirect: Vec3::splat(indirect),
            surface: Some((Vec3::new(x, 0.0, 0.0), Vec3::Z)),
        }
    }

    #[test]
    fn pixels_pool_their_neighbours_on_the_same_surface_only() {
        // A 3 × 1 strip: two floor pixels, then a wall pixel (normal +x).
        let mut wall = floor(0.2, -6.0, 6.0, 2.0);
        wall.surface = Some((Vec3::new(0.2, 0.0, 0.0), Vec3::X));
        let sums = [floor(0.0, -1.0, 3.0, 1.0), floor(0.1, -3.0, 3.0, 3.0), wall];
        let r = shared_ratios(&sums, 3, 1, EYE);
        // Floor pixels: 1 + mean change (−2) / (mean direct 3 + mean indirect 2); the wall
        // alone: 1 − 6 / 8.
        assert!(
            (r[0] - Vec3::splat(0.6)).abs().max_element() < 1e-6,
            "{r:?}"
        );
        assert!(
            (r[1] - Vec3::splat(0.6)).abs().max_element() < 1e-6,
            "{r:?}"
        );
        assert!(
            (r[2] - Vec3::splat(0.25)).abs().max_element() < 1e-6,
            "{r:?}"
        );
    }

    #[test]
    fn the_indirect_part_is_pooled_wider_than_the_change() {
        // A 7 × 1 strip of floor: only the middle pixel changes; the indirect irradiance of
        // the pixels 3 away reaches it, their change and direct light do not.
        let mut sums = [floor(0.0, 0.0, 1.0, 0.0); 7];
        sums[3] = floor(0.0, -1.0, 1.0, 0.0);
        (sums[0].indirect, sums[6].indirect) = (Vec3::splat(7.0), Vec3::splat(7.0));
        let r = shared_ratios(&sums, 7, 1, EYE);
        // Middle: change −1/3 over direct 1 + indirect 14/7 = 3.
        assert!(
            (r[3] - Vec3::splat(1.0 - 1.0 / 9.0)).abs().max_element() < 1e-6,
            "{r:?}"
        );
    }

    #[test]
    fn a_plane_above_the_floor_is_another_surface() {
        let mut table = floor(0.0, -4.0, 4.0, 0.0);
        table.surface = Some((Vec3::new(0.0, 0.0, 0.7), Vec3::Z));
        let r = shared_ratios(&[floor(0.0, 0.0, 4.0, 0.0), table], 2, 1, EYE);
        assert_eq!(r, vec![Vec3::ONE, Vec3::ZERO]);
    }

    #[test]
    fn no_change_and_no_pairs_give_exactly_one() {
        let none = ShadowSums {
            surface: Some((Vec3::ZERO, Vec3::Z)),
            ..ShadowSums::default()
        };
        let sums = [
            floor(0.0, 0.0, 0.3, 0.1),
            none,
            floor(0.0, 0.0, 1.7, 0.2),
            ShadowSums::default(),
        ];
        let r = shared_ratios(&sums, 2, 2, EYE);
        assert!(r.iter().all(|v| *v == Vec3::ONE), "{r:?}");
        // A pixel whose own rays never met the object keeps its plate, whatever its
        // neighbours found.
        let r = shared_ratios(&[none, floor(0.0, -4.0, 4.0, 0.0)], 2, 1, EYE);
        assert_eq!(r, vec![Vec3::ONE, Vec3::ZERO]);
    }
}
