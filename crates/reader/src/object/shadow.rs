//! The object's shadow on the room, pooled over neighbouring pixels of one surface.
//!
//! Each pixel estimates, at its first camera samples on the room, the irradiance its surface
//! point receives without the object and the change the object makes to it
//! (`Shader::room_shadow_pair`). The shadow is `1 + change / irradiance`. Both vary slowly
//! over a few pixels (at 480 × 360 a pixel of the sample's view is about 3 mm of floor), so
//! each pixel takes them from its neighbours on the same surface: the sun's change (its
//! shadow sharp but for a penumbra of 1 cm a metre from the object) and the sun's irradiance
//! (exact, sharp at the sun patch's edge) from [`SHARE_RADIUS`]; the rest of the change (the
//! lamp's, the sky's and the indirect light's, their penumbrae as wide as the point is far
//! from the object) from a radius that grows with that distance, in object radii, up to
//! [`INDIRECT_RADIUS`]; the rest of the irradiance (a few light samples and one indirect ray
//! a sample, smooth) from [`INDIRECT_RADIUS`]. With each pixel's own rays alone, a wall pixel
//! the object barely changes took a ±30 % shadow when one of them happened to meet it; with
//! the lamp's and the sky's irradiance pooled only 3 × 3, a shadow's ratio was speckled by
//! their noise.

use glam::Vec3;

/// Pixels each side of a pixel whose sun shadow and sun irradiance it shares: 1, a 3 × 3
/// neighbourhood (the shadow blurred by at most a pixel; nine times the pairs); also the
/// least radius of the soft change, next to the object.
pub const SHARE_RADIUS: i64 = 1;

/// Pixels each side of a pixel whose irradiance but the sun's (without the object) it shares, and
/// the most for its soft change: 4, a 9 × 9 neighbourhood, 81 times the pairs (3 cm of the
/// sample's floor at 480 × 360, where the room's indirect light changes by a few per cent at
/// most). The soft change pools this wide from 4 object radii off the object's bounding
/// sphere, where its penumbrae are wider still.
pub const INDIRECT_RADIUS: i64 = 4;

/// Neighbours on the same surface: normals within about 18° (cos ≥ 0.95) ...
const SAME_NORMAL: f32 = 0.95;
/// ... and the neighbour's point off the pixel's tangent plane by less than this share of
/// the pixel's distance from the camera (2 %: a floor and a table top 0.7 m above it never
/// pool; neighbours on one plane are 0 off it but for f32 rounding).
const SAME_PLANE: f32 = 0.02;

/// What one pixel knows of the object's shadow, summed over its shadow samples: how many
/// samples, and how many pairs were computed at them (0 where no ray of its samples met the
/// object: then it changes nothing there, its change is exactly 0 and the pixel keeps its
/// plate to the bit), the change the object makes to the irradiance (the sun's, and the
/// rest's), the irradiance without the object (the sun's, the rest of the direct light's,
/// the indirect light's), and the first shadow sample's room point and normal (`None` where
/// no camera sample met a room surface that takes a shadow).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct ShadowSums {
    pub(super) samples: u32,
    pub(super) pairs: u32,
    pub(super) sun_change: Vec3,
    pub(super) change: Vec3,
    pub(super) sun: Vec3,
    pub(super) direct: Vec3,
    pub(super) indirect: Vec3,
    pub(super) surface: Option<(Vec3, Vec3)>,
}

impl ShadowSums {
    /// Adds another pixel's or pair's sums (the surface stays this one's).
    pub(super) fn add(&mut self, other: &ShadowSums) {
        self.samples += other.samples;
        self.pairs += other.pairs;
        self.sun_change += other.sun_change;
        self.change += other.change;
        self.sun += other.sun;
        self.direct += other.direct;
        self.indirect += other.indirect;
    }
}

/// Per pixel of a `w` × `h` view seen from `eye`, the object's shadow on the room: `1 +
/// change / irradiance`, each part the mean over the pixel's neighbours on its own surface
/// (itself included): [`SHARE_RADIUS`] for the sun's change and irradiance, one pixel more
/// for each radius of the object's bounding sphere `bound` (centre, radius) the point is off
/// it for the rest of the change, [`INDIRECT_RADIUS`] for the rest of the irradiance.
/// Exactly 1 where the pixel's own rays never met the object, or where every pooled change
/// is 0, so those pixels keep their plate.
pub(super) fn shared_ratios(
    sums: &[ShadowSums],
    w: u32,
    h: u32,
    eye: Vec3,
    bound: (Vec3, f32),
) -> Vec<Vec3> {
    let (wi, hi) = (i64::from(w), i64::from(h));
    (0..hi)
        .flat_map(|j| (0..wi).map(move |i| (i, j)))
        .map(|(i, j)| {
            let me = &sums[(j * wi + i) as usize];
            let Some((x, n)) = me.surface.filter(|_| me.pairs > 0) else {
                return Vec3::ONE;
            };
            let tolerance = SAME_PLANE * (x - eye).length();
            let soft = soft_radius(x, bound);
            let (mut near, mut mid, mut wide) = Default::default();
            for dj in -INDIRECT_RADIUS..=INDIRECT_RADIUS {
                for di in -INDIRECT_RADIUS..=INDIRECT_RADIUS {
                    let (ni, nj) = (i + di, j + dj);
                    if !(0..wi).contains(&ni) || !(0..hi).contains(&nj) {
                        continue;
                    }
                    let other = &sums[(nj * wi + ni) as usize];
                    let same = other.samples > 0
                        && other.surface.is_some_and(|(y, m)| {
                            n.dot(m) >= SAME_NORMAL && (y - x).dot(n).abs() <= tolerance
                        });
                    if !same {
                        continue;
                    }
                    let ring = di.abs().max(dj.abs());
                    ShadowSums::add(&mut wide, other);
                    if ring <= soft {
                        ShadowSums::add(&mut mid, other);
                    }
                    if ring <= SHARE_RADIUS {
                        ShadowSums::add(&mut near, other);
                    }
                }
            }
            // The changes over every sample (those whose rays never met the object changed
            // nothing: 0, counted), the irradiance over the pairs that estimated it.
            let per_sample = |s: &ShadowSums, v: Vec3| v / s.samples as f32;
            let per_pair = |s: &ShadowSums, v: Vec3| v / s.pairs as f32;
            let change = per_sample(&near, near.sun_change) + per_sample(&mid, mid.change);
            let irradiance =
                per_pair(&near, near.sun + near.direct) + per_pair(&wide, wide.indirect);
            ratio(change, irradiance)
        })
        .collect()
}

/// The pooling radius of the soft change at room point `x`: [`SHARE_RADIUS`] plus the
/// point's distance from the object's bounding sphere `bound` in its radii, at most
/// [`INDIRECT_RADIUS`].
fn soft_radius(x: Vec3, (c, r): (Vec3, f32)) -> i64 {
    let off = ((x - c).length() - r) / r;
    if off.is_finite() {
        (SHARE_RADIUS + off.max(0.0) as i64).min(INDIRECT_RADIUS)
    } else {
        INDIRECT_RADIUS
    }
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
    /// An object whose bounding sphere holds the tests' points: the soft change pools over
    /// [`SHARE_RADIUS`] like the rest.
    const NEAR: (Vec3, f32) = (Vec3::ZERO, 10.0);

    /// Asserts every channel of `got` is `want` to 1e-6 (f32 rounding of a few sums).
    #[track_caller]
    fn assert_all(got: Vec3, want: f32) {
        assert!(
            (got - Vec3::splat(want)).abs().max_element() < 1e-6,
            "{got} against {want}"
        );
    }

    /// A pair on the floor (z = 0, normal +z) at `x` with its (soft) change, direct (not the
    /// sun's) and indirect irradiance (all channels alike).
    fn floor(x: f32, change: f32, direct: f32, indirect: f32) -> ShadowSums {
        ShadowSums {
            samples: 1,
            pairs: 1,
            sun_change: Vec3::ZERO,
            change: Vec3::splat(change),
            sun: Vec3::ZERO,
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
        let r = shared_ratios(&sums, 3, 1, EYE, NEAR);
        // Floor pixels: 1 + mean change (−2) / (mean direct 3 + mean indirect 2); the wall
        // alone: 1 − 6 / 8.
        assert_all(r[0], 0.6);
        assert_all(r[1], 0.6);
        assert_all(r[2], 0.25);
    }

    #[test]
    fn the_irradiance_but_the_suns_is_pooled_wider_than_the_change() {
        // A 7 × 1 strip of floor: only the middle pixel changes; the indirect irradiance of
        // the pixels 3 away reaches it, their change and the sun's irradiance do not.
        let mut sums = [floor(0.0, 0.0, 1.0, 0.0); 7];
        sums[3] = floor(0.0, -1.0, 1.0, 0.0);
        (sums[0].indirect, sums[6].indirect) = (Vec3::splat(7.0), Vec3::splat(7.0));
        (sums[0].sun, sums[6].sun) = (Vec3::splat(100.0), Vec3::splat(100.0));
        let r = shared_ratios(&sums, 7, 1, EYE, NEAR);
        // Middle: change −1/3 over direct 1 + indirect 14/7 = 3.
        assert_all(r[3], 1.0 - 1.0 / 9.0);
    }

    #[test]
    fn far_from_the_object_the_soft_change_pools_wider_than_the_suns() {
        // A 7 × 1 strip of floor: a soft change 3 pixels left of the middle, a sun change
        // beside it. Next to the object the middle sees only the sun's; 99 radii off it,
        // both (the soft one over all 7 pixels).
        let mut sums = [floor(0.0, 0.0, 4.0, 0.0); 7];
        sums[0].change = Vec3::splat(-7.0);
        sums[2].sun_change = Vec3::splat(-3.0);
        let near = shared_ratios(&sums, 7, 1, EYE, NEAR);
        assert_all(near[3], 0.75);
        let far = shared_ratios(&sums, 7, 1, EYE, (Vec3::new(100.0, 0.0, 0.0), 1.0));
        assert_all(far[3], 0.5);
        assert_eq!(soft_radius(Vec3::new(3.5, 0.0, 0.0), (Vec3::ZERO, 1.0)), 3);
        assert_eq!(soft_radius(Vec3::ZERO, (Vec3::ZERO, 1.0)), SHARE_RADIUS);
    }

    #[test]
    fn a_plane_above_the_floor_is_another_surface() {
        let mut table = floor(0.0, -4.0, 4.0, 0.0);
        table.surface = Some((Vec3::new(0.0, 0.0, 0.7), Vec3::Z));
        let r = shared_ratios(&[floor(0.0, 0.0, 4.0, 0.0), table], 2, 1, EYE, NEAR);
        assert_eq!(r, vec![Vec3::ONE, Vec3::ZERO]);
    }

    /// A floor pixel with one sample whose rays never met the object (no pair).
    fn no_pair() -> ShadowSums {
        ShadowSums {
            samples: 1,
            surface: Some((Vec3::ZERO, Vec3::Z)),
            ..ShadowSums::default()
        }
    }

    #[test]
    fn samples_that_never_met_the_object_count_as_no_change() {
        // Three floor pixels: one pair with change −3 (direct 4) between two samples whose
        // rays never met the object (no pair: change 0, irradiance unknown).
        let none = no_pair();
        let r = shared_ratios(&[none, floor(0.0, -3.0, 4.0, 0.0), none], 3, 1, EYE, NEAR);
        // The middle: 1 + (−3 / 3 samples) / 4; the others keep their plate.
        assert_eq!(r[0], Vec3::ONE);
        assert_all(r[1], 0.75);
        assert_eq!(r[2], Vec3::ONE);
    }

    #[test]
    fn no_change_and_no_pairs_give_exactly_one() {
        let none = no_pair();
        let sums = [
            floor(0.0, 0.0, 0.3, 0.1),
            none,
            floor(0.0, 0.0, 1.7, 0.2),
            ShadowSums::default(),
        ];
        let r = shared_ratios(&sums, 2, 2, EYE, NEAR);
        assert!(r.iter().all(|v| *v == Vec3::ONE), "{r:?}");
        // A pixel whose own rays never met the object keeps its plate, whatever its
        // neighbours found (and counts as no change in theirs: 1 − (4 / 2) / 4).
        let r = shared_ratios(&[none, floor(0.0, -4.0, 4.0, 0.0)], 2, 1, EYE, NEAR);
        assert_eq!(r, vec![Vec3::ONE, Vec3::splat(0.5)]);
    }
}
