//! Cameras: probe panoramas (any model projection, optional missing cone), perspective
//! pinholes (object views) and light-slab cameras (Levoy–Hanrahan uv → st).

use glam::{Mat3, Vec3};
use sslf_model::Pose;
use sslf_model::projection::{Projection, in_missing_cone};

use crate::render::Camera;

/// A light probe: a panorama at `pose` in `projection` (conventions.md §2–4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbeCamera {
    /// Position and world-from-probe rotation.
    pub pose: Pose,
    /// Image projection.
    pub projection: Projection,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Missing-cone half-angle around probe −Z (radians, 0 = none).
    pub missing_cone: f32,
}

impl Camera for ProbeCamera {
    fn width(&self) -> u32 {
        self.width
    }
    fn height(&self) -> u32 {
        self.height
    }
    fn ray(&self, px: f32, py: f32) -> Option<(Vec3, Vec3)> {
        let d = self
            .projection
            .image_to_dir(px, py, self.width, self.height)?;
        if in_missing_cone(d, self.missing_cone) {
            return None;
        }
        Some((self.pose.position, self.pose.dir_to_world(d).normalize()))
    }
    fn origin(&self) -> Vec3 {
        self.pose.position
    }
    fn pixel_of(&self, d: Vec3) -> Option<(f32, f32)> {
        let dp = self.pose.dir_to_probe(d);
        if in_missing_cone(dp, self.missing_cone) {
            return None;
        }
        let p = self.projection.dir_to_image(dp, self.width, self.height)?;
        Some((p.x, p.y))
    }
    fn pixel_solid_angle(&self, i: u32, j: u32) -> f32 {
        self.projection
            .pixel_solid_angle(i, j, self.width, self.height)
    }
}

/// The perspective camera of object views: the model's pinhole, shared with the reader.
pub use sslf_model::camera::Pinhole as PinholeCamera;

impl Camera for PinholeCamera {
    fn width(&self) -> u32 {
        self.width
    }
    fn height(&self) -> u32 {
        self.height
    }
    fn ray(&self, px: f32, py: f32) -> Option<(Vec3, Vec3)> {
        Some((self.position, self.ray_dir(px, py)))
    }
    fn origin(&self) -> Vec3 {
        self.position
    }
    fn pixel_of(&self, d: Vec3) -> Option<(f32, f32)> {
        let c = self.rotation.transpose() * d;
        if c.z >= 0.0 {
            return None;
        }
        let th = (0.5 * self.vfov).tan();
        let aspect = self.width as f32 / self.height as f32;
        let x = c.x / -c.z / (th * aspect);
        let y = c.y / -c.z / th;
        Some((
            0.5 * (x + 1.0) * self.width as f32,
            0.5 * (1.0 - y) * self.height as f32,
        ))
    }
    fn pixel_solid_angle(&self, i: u32, j: u32) -> f32 {
        // Image plane at distance 1: pixel area × cos³ of the angle off the axis.
        let th = (0.5 * self.vfov).tan();
        let aspect = self.width as f32 / self.height as f32;
        let (dx, dy) = (
            2.0 * th * aspect / self.width as f32,
            2.0 * th / self.height as f32,
        );
        let x = (2.0 * (i as f32 + 0.5) / self.width as f32 - 1.0) * th * aspect;
        let y = (1.0 - 2.0 * (j as f32 + 0.5) / self.height as f32) * th;
        let cos = 1.0 / (1.0 + x * x + y * y).sqrt();
        dx * dy * cos * cos * cos
    }
}

/// A light-slab camera: the ray from `uv` through the point `st_origin + s·st_s + t·st_t`
/// of the st rectangle, with `s = px/width`, `t = 1 − py/height` (row 0 at the top).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlabCamera {
    /// The camera's point on the uv plane.
    pub uv: Vec3,
    /// Corner of the st rectangle.
    pub st_origin: Vec3,
    /// Edge along s.
    pub st_s: Vec3,
    /// Edge along t.
    pub st_t: Vec3,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl SlabCamera {
    /// World-from-camera rotation for the sidecar: columns right (s), up (t, orthogonalised),
    /// backward (from the st centre towards uv).
    pub fn rotation(&self) -> Mat3 {
        let centre = self.st_origin + 0.5 * (self.st_s + self.st_t);
        let back = (self.uv - centre).normalize_or(Vec3::Z);
        let right = self.st_s.reject_from(back).normalize_or(Vec3::X);
        Mat3::from_cols(right, back.cross(right), back)
    }
}

impl Camera for SlabCamera {
    fn width(&self) -> u32 {
        self.width
    }
    fn height(&self) -> u32 {
        self.height
    }
    fn ray(&self, px: f32, py: f32) -> Option<(Vec3, Vec3)> {
        let s = px / self.width as f32;
        let t = 1.0 - py / self.height as f32;
        let q = self.st_origin + self.st_s * s + self.st_t * t;
        Some((self.uv, (q - self.uv).try_normalize()?))
    }
    fn origin(&self) -> Vec3 {
        self.uv
    }
    fn pixel_of(&self, d: Vec3) -> Option<(f32, f32)> {
        let n = self.st_s.cross(self.st_t);
        let denom = n.dot(d);
        if denom == 0.0 {
            return None;
        }
        let t = n.dot(self.st_origin - self.uv) / denom;
        if t.is_nan() || t <= 0.0 {
            return None;
        }
        let r = self.uv + d * t - self.st_origin;
        // Solve r = s·st_s + t·st_t on the plane (2 × 2 normal equations).
        let (a, b, c) = (
            self.st_s.dot(self.st_s),
            self.st_s.dot(self.st_t),
            self.st_t.dot(self.st_t),
        );
        let det = a * c - b * b;
        if det == 0.0 {
            return None;
        }
        let (rs, rt) = (r.dot(self.st_s), r.dot(self.st_t));
        let s = (c * rs - b * rt) / det;
        let tt = (a * rt - b * rs) / det;
        Some((s * self.width as f32, (1.0 - tt) * self.height as f32))
    }
    fn pixel_solid_angle(&self, i: u32, j: u32) -> f32 {
        let s = (i as f32 + 0.5) / self.width as f32;
        let t = 1.0 - (j as f32 + 0.5) / self.height as f32;
        let q = self.st_origin + self.st_s * s + self.st_t * t;
        let n = self.st_s.cross(self.st_t);
        let area = n.length() / (self.width as f32 * self.height as f32);
        let v = q - self.uv;
        let dist2 = v.length_squared();
        if dist2 == 0.0 {
            return 0.0;
        }
        let cos = n.normalize_or_zero().dot(v).abs() / dist2.sqrt();
        area * cos / dist2
    }
}
