//! The pinhole camera shared by the simulator's ground-truth object views and the reader's
//! renders of them, so that both see exactly the same rays.

use glam::{Mat3, Vec3};

/// A pinhole camera with square pixels: world-from-camera rotation with columns right, up and
/// backward (it looks along −column 2), rows top first.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pinhole {
    /// Centre of projection.
    pub position: Vec3,
    /// World-from-camera rotation: columns right, up, backward.
    pub rotation: Mat3,
    /// Vertical field of view (radians).
    pub vfov: f32,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl Pinhole {
    /// A camera at `position` looking at `look_at` with `up` as the up hint; `None` when the
    /// view direction is zero or parallel to `up`.
    pub fn look_at(
        position: Vec3,
        look_at: Vec3,
        up: Vec3,
        vfov: f32,
        width: u32,
        height: u32,
    ) -> Option<Self> {
        let fwd = (look_at - position).try_normalize()?;
        let right = fwd.cross(up).try_normalize()?;
        let up = right.cross(fwd);
        Some(Pinhole {
            position,
            rotation: Mat3::from_cols(right, up, -fwd),
            vfov,
            width,
            height,
        })
    }

    /// Unit world direction through continuous pixel coordinates `(px, py)` (pixel (i, j)
    /// spans [i, i + 1) × [j, j + 1), conventions.md §3).
    pub fn ray_dir(&self, px: f32, py: f32) -> Vec3 {
        let th = (0.5 * self.vfov).tan();
        let aspect = self.width as f32 / self.height as f32;
        let x = (2.0 * px / self.width as f32 - 1.0) * th * aspect;
        let y = (1.0 - 2.0 * py / self.height as f32) * th;
        (self.rotation * Vec3::new(x, y, -1.0)).normalize()
    }

    /// The continuous pixel coordinates where world point `p` is seen (the inverse of
    /// [`Self::ray_dir`]), outside the image where it is outside the view; `None` for a
    /// point not in front of the camera.
    pub fn project(&self, p: Vec3) -> Option<(f32, f32)> {
        let c = self.rotation.transpose() * (p - self.position);
        if c.z >= 0.0 || c.z.is_nan() {
            return None;
        }
        let th = (0.5 * self.vfov).tan();
        let aspect = self.width as f32 / self.height as f32;
        let (x, y) = (-c.x / c.z, -c.y / c.z);
        Some((
            (x / (th * aspect) + 1.0) * 0.5 * self.width as f32,
            (1.0 - y / th) * 0.5 * self.height as f32,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn project_inverts_ray_dir() {
        let c = Pinhole::look_at(
            Vec3::new(0.6, 1.3, 1.1),
            Vec3::new(2.05, 2.35, 0.18),
            Vec3::Z,
            32f32.to_radians(),
            480,
            360,
        )
        .unwrap();
        for (px, py) in [(0.0, 0.0), (479.5, 12.25), (240.0, 180.0), (-30.0, 400.0)] {
            let p = c.position + 2.5 * c.ray_dir(px, py);
            let (x, y) = c.project(p).unwrap();
            assert!(
                (x - px).abs() < 1e-3 && (y - py).abs() < 1e-3,
                "{px},{py}: {x},{y}"
            );
        }
        assert_eq!(c.project(c.position - 2.0 * c.ray_dir(240.0, 180.0)), None);
    }

    #[test]
    fn the_centre_ray_looks_at_the_target_and_the_corners_span_the_field_of_view() {
        let c = Pinhole::look_at(
            Vec3::ZERO,
            Vec3::new(0.0, 2.0, 0.0),
            Vec3::Z,
            90f32.to_radians(),
            200,
            100,
        )
        .unwrap();
        assert!((c.ray_dir(100.0, 50.0) - Vec3::Y).length() < 1e-6);
        // Top edge at the centre column: 45° up (vfov 90°).
        let top = c.ray_dir(100.0, 0.0);
        assert!((top.angle_between(Vec3::Y) - 45f32.to_radians()).abs() < 1e-5);
        assert!(top.z > 0.0, "row 0 is at the top");
        // Right edge: tan(half hfov) = aspect · tan(45°) = 2; right of +Y looking from +Z is +X.
        let right = c.ray_dir(200.0, 50.0);
        assert!((right.x / right.y - 2.0).abs() < 1e-5);
        assert!(Pinhole::look_at(Vec3::ZERO, Vec3::Z, Vec3::Z, 1.0, 2, 2).is_none());
    }
}
