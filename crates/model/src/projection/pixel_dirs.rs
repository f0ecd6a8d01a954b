//! Every pixel centre's direction of one probe format, computed once and shared.

use glam::Vec3;

use super::{Projection, in_missing_cone};

/// The probe-frame direction through every pixel centre of one probe format — projection,
/// size and missing cone — row-major; `None` outside the projection's valid region or inside
/// the missing cone. A capture's probes mostly share one format, and each direction costs
/// trigonometry: light-source extraction reads it from here for every probe of the format
/// instead of computing it again per probe.
#[derive(Clone, Debug)]
pub struct PixelDirs {
    projection: Projection,
    width: u32,
    height: u32,
    missing_cone: f32,
    dirs: Vec<Option<Vec3>>,
}

impl PixelDirs {
    /// The directions of a `width × height` image in `projection` with a missing cone of
    /// half-angle `missing_cone` (0 for none): [`Projection::pixel_dir`], then
    /// [`in_missing_cone`].
    pub fn new(projection: Projection, width: u32, height: u32, missing_cone: f32) -> PixelDirs {
        let dirs = (0..height)
            .flat_map(|j| (0..width).map(move |i| (i, j)))
            .map(|(i, j)| {
                projection
                    .pixel_dir(i, j, width, height)
                    .filter(|d| !in_missing_cone(*d, missing_cone))
            })
            .collect();
        PixelDirs {
            projection,
            width,
            height,
            missing_cone,
            dirs,
        }
    }

    /// Whether these are the directions of that format (the missing cone compared bit for
    /// bit).
    pub fn is_for(
        &self,
        projection: Projection,
        width: u32,
        height: u32,
        missing_cone: f32,
    ) -> bool {
        self.projection == projection
            && self.width == width
            && self.height == height
            && self.missing_cone.to_bits() == missing_cone.to_bits()
    }

    /// The directions, row-major (`width × height` of them).
    pub fn dirs(&self) -> &[Option<Vec3>] {
        &self.dirs
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_direction_is_the_pixels_own_and_the_cone_is_left_out() {
        for projection in [
            Projection::AngularMap,
            Projection::LatLong,
            Projection::MirrorBall,
        ] {
            let (w, h) = (24, 12);
            for cone in [0.0f32, 0.6] {
                let t = PixelDirs::new(projection, w, h, cone);
                assert!(t.is_for(projection, w, h, cone));
                assert!(!t.is_for(projection, w, h + 1, cone));
                assert!(!t.is_for(projection, w, h, cone + 0.1));
                assert_eq!(t.dirs().len(), (w * h) as usize);
                let mut in_cone = 0;
                for j in 0..h {
                    for i in 0..w {
                        let want = projection.pixel_dir(i, j, w, h);
                        let got = t.dirs()[(j * w + i) as usize];
                        match (want, got) {
                            (Some(d), Some(g)) => assert_eq!(d, g, "{projection:?} {i},{j}"),
                            (Some(d), None) => {
                                // Left out only for the cone around −Z.
                                assert!(in_missing_cone(d, cone), "{projection:?} {i},{j}");
                                assert!(d.z < -0.8, "{d}");
                                in_cone += 1;
                            }
                            (None, got) => assert_eq!(got, None, "{projection:?} {i},{j}"),
                        }
                    }
                }
                assert_eq!(in_cone > 0, cone > 0.0, "{projection:?} cone {cone}");
            }
        }
    }
}
