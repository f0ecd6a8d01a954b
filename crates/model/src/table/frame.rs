//! A table's axis frame and the disk map of conventions.md §5 built on it.

use glam::{Vec2, Vec3};

use crate::error::ModelError;

/// The orthonormal frame of a table's axis (Duff et al., JCGT 2017), computed in `f32` exactly
/// as conventions.md §5 writes it, and the disk map built on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisFrame {
    /// The unit axis `a` (disk centre).
    pub axis: Vec3,
    /// First tangent `t` (disk +x).
    pub t: Vec3,
    /// Second tangent `bt` (disk +y).
    pub bt: Vec3,
}

impl AxisFrame {
    /// The frame of `axis`; an error for a zero or non-finite axis.
    ///
    /// An axis already unit to within a few ulps (a stored one) is used exactly as given, so a
    /// table rebuilt from its stored axis maps directions bit-identically; others are
    /// normalized first.
    pub fn new(axis: Vec3) -> Result<Self, ModelError> {
        if !axis.is_finite() {
            return Err(ModelError::NonFinite {
                what: "table axis",
                index: 0,
            });
        }
        let a = if (axis.length_squared() - 1.0).abs() <= 4.0 * f32::EPSILON {
            axis
        } else {
            axis.try_normalize().ok_or(ModelError::InvalidArgument {
                what: "table axis",
                reason: "zero vector".into(),
            })?
        };
        let s = if a.z >= 0.0 { 1.0f32 } else { -1.0 };
        let c = -1.0 / (s + a.z);
        let b = a.x * a.y * c;
        let t = Vec3::new(1.0 + s * a.x * a.x * c, s * b, -s * a.x);
        let bt = Vec3::new(b, s + a.y * a.y * c, -a.y);
        Ok(AxisFrame { axis: a, t, bt })
    }

    /// Disk coordinates `(θ/π)(cos φ, sin φ)` of a unit direction (§5 step 2).
    ///
    /// `θ = atan2(|(ω·t, ω·bt)|, ω·a)` (accurate near the axis, where `acos` of a dot product
    /// resolves only ~3e-4 rad in `f32`), `φ = atan2(ω·bt, ω·t)`. Non-unit input is normalized;
    /// a zero or non-finite direction maps to the centre (documented fallback).
    pub fn to_disk(&self, w: Vec3) -> Vec2 {
        let Some(w) = w.try_normalize() else {
            return Vec2::ZERO;
        };
        let (x, y) = (w.dot(self.t), w.dot(self.bt));
        let h = x.hypot(y);
        let r = h.atan2(w.dot(self.axis)) / std::f32::consts::PI;
        // (cos φ, sin φ) of φ = atan2(ω·bt, ω·t), without the atan2 and sin_cos round trip
        // (equal up to rounding); φ = atan2(0, 0) = 0 on the axis and at −a.
        if h == 0.0 {
            return Vec2::new(r, 0.0);
        }
        Vec2::new(r * (x / h), r * (y / h))
    }

    /// The unit direction of disk coordinates (the inverse map of §5).
    pub fn from_disk(&self, c: Vec2) -> Vec3 {
        let rho = c.length();
        if rho == 0.0 || !rho.is_finite() {
            return self.axis;
        }
        let (s, co) = (std::f32::consts::PI * rho).sin_cos();
        (co * self.axis + s * (c.x / rho * self.t + c.y / rho * self.bt)).normalize_or(self.axis)
    }
}
