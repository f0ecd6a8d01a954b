//! Probe image projections: pixel ↔ direction (conventions.md §2–4, the paper's Eq. 1 and Eq. 5).
//!
//! All directions here are in the *probe frame* (+Z up, +X forward, +Y left); use
//! [`crate::pose::Pose`] to go to and from the world.

use std::f32::consts::{PI, TAU};

use glam::{Vec2, Vec3};

use crate::image::HdrImage;

mod pixel_dirs;
mod window;

pub use pixel_dirs::PixelDirs;
pub use window::{Window, WindowRows};

/// How a probe image maps pixels to directions (the `projection` code of a probe).
///
/// The serde names are the spec table's names (`angular-map`, `angular-map-debevec`,
/// `lat-long`, `mirror-ball`); a two-plane probe is `{"two-plane": {corner, s_edge, t_edge}}`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Projection {
    /// Code 1, the paper's Eq. 1: centre = probe +Z (up), rim (r = 1) = −Z, image +x = +X.
    AngularMap,
    /// Code 2, Debevec's angular map: centre = forward (+X), rim = backward, right = −Y, up = +Z.
    AngularMapDebevec,
    /// Code 3, latitude–longitude panorama: centre column looks forward, row 0 is straight up.
    LatLong,
    /// Code 4, orthographic photograph of a mirror ball seen along +X; blind spot at +X.
    MirrorBall,
    /// Code 5, a pinhole through a parallelogram window (a light slab's camera, any
    /// perspective camera): only the directions through the window are seen.
    TwoPlane(Window),
}

/// Maps an `atan2` result in (−π, π] to [0, 2π) (conventions.md `wrap`).
///
/// A tiny negative angle whose sum with 2π rounds to 2π in `f32` is returned as 0, so the
/// result is always strictly below 2π.
pub fn wrap_angle(phi: f32) -> f32 {
    if phi < 0.0 {
        let w = phi + TAU;
        if w >= TAU { 0.0 } else { w }
    } else {
        phi
    }
}

/// Spherical angles `(θ, φ)` of a direction (the paper's Eq. 5, conventions.md §2).
///
/// θ ∈ [0, π] is the polar angle from +Z, φ ∈ [0, 2π) the azimuth from +X towards +Y. `d` need
/// not be unit length (Eq. 5 divides by |v|). Eq. 5 writes φ with `arccos`, which only spans
/// [0, π]; the full azimuth is `wrap(atan2(y, x))`. The zero vector (or a non-finite one) gives
/// the documented fallback (0, 0).
pub fn spherical_angles(d: Vec3) -> (f32, f32) {
    if !d.is_finite() || d == Vec3::ZERO {
        return (0.0, 0.0);
    }
    let phi = wrap_angle(d.y.atan2(d.x));
    (polar_angle(d), phi)
}

/// θ of [`spherical_angles`] alone (one `atan2` fewer), for a finite non-zero `d`.
fn polar_angle(d: Vec3) -> f32 {
    // atan2 form of θ = acos(z/|d|): same value, accurate near the poles.
    d.x.hypot(d.y).atan2(d.z)
}

/// The unit direction of spherical angles `(θ, φ)`: `(sin θ cos φ, sin θ sin φ, cos θ)`.
pub fn from_spherical(theta: f32, phi: f32) -> Vec3 {
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    Vec3::new(st * cp, st * sp, ct)
}

/// A pixel's centre and four corners in pixel units: where a few rays tell whether a pixel
/// sees something at all, or nothing of it.
pub const PIXEL_SPOTS: [(f32, f32); 5] =
    [(0.5, 0.5), (0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)];

/// Whether a probe-frame direction falls in a probe's missing cone of half-angle `alpha`
/// around −Z (conventions.md §4: θ > π − α carries no light). `alpha <= 0` means no cone.
pub fn in_missing_cone(d: Vec3, alpha: f32) -> bool {
    if alpha <= 0.0 || alpha.is_nan() {
        return false;
    }
    // Most directions are far from a cone of the usual size, and need no `atan2` to say so:
    // for α ≤ π/2 nothing at or above the horizon is in it (θ ≤ π/2 ≤ π − α, in floats too:
    // π/2 is half of π exactly); for α ≤ 0.78, somewhat under π/4, nothing with x² + y² above
    // z² (θ below 3π/4 = 2.3562, where π − α ≥ 2.3616: a margin far beyond the rounding of
    // either side). The same answers as the angle comparison below, sooner.
    if alpha <= std::f32::consts::FRAC_PI_2 && d.z >= 0.0 {
        return false;
    }
    if alpha <= 0.78 && d.x * d.x + d.y * d.y > 1.0001 * (d.z * d.z) {
        return false;
    }
    let theta = if !d.is_finite() || d == Vec3::ZERO {
        0.0
    } else {
        polar_angle(d)
    };
    theta > PI - alpha
}

/// Normalized image coordinates (x, y) ∈ [−1, 1]², y up, of continuous pixel coordinates.
fn normalized(px: f32, py: f32, width: u32, height: u32) -> (f32, f32) {
    let u = px / width as f32;
    let v = py / height as f32;
    (2.0 * u - 1.0, 1.0 - 2.0 * v)
}

/// Continuous pixel coordinates of normalized image coordinates.
fn to_pixels(x: f32, y: f32, width: u32, height: u32) -> Vec2 {
    Vec2::new(
        (x + 1.0) * 0.5 * width as f32,
        (1.0 - y) * 0.5 * height as f32,
    )
}

/// `1 − c` for `c = cos` of an angle, computed from the sine part to avoid cancellation when
/// `c ≈ 1`: `1 − c = s² / (1 + c)` where `s² = 1 − c²`.
fn one_minus(c: f32, s2: f32) -> f32 {
    if c > 0.0 { s2 / (1.0 + c) } else { 1.0 - c }
}

impl Projection {
    /// The code of [`Projection::TwoPlane`], whose window is stored beside it.
    pub const TWO_PLANE_CODE: u32 = 5;

    /// The panoramic projections (all but the two-plane one, which needs its window), in
    /// code order.
    pub const ALL: [Projection; 4] = [
        Projection::AngularMap,
        Projection::AngularMapDebevec,
        Projection::LatLong,
        Projection::MirrorBall,
    ];

    /// The `projection` code stored in a file (conventions.md §4 table).
    pub fn code(self) -> u32 {
        match self {
            Projection::AngularMap => 1,
            Projection::AngularMapDebevec => 2,
            Projection::LatLong => 3,
            Projection::MirrorBall => 4,
            Projection::TwoPlane(_) => Self::TWO_PLANE_CODE,
        }
    }

    /// The projection of a stored code; `None` for an unknown code and for the two-plane
    /// code, which needs its window ([`Projection::from_stored`]).
    pub fn from_code(code: u32) -> Option<Self> {
        match code {
            1 => Some(Projection::AngularMap),
            2 => Some(Projection::AngularMapDebevec),
            3 => Some(Projection::LatLong),
            4 => Some(Projection::MirrorBall),
            _ => None,
        }
    }

    /// The spec table's name (`angular-map`, …), the same string serde uses.
    pub fn name(self) -> &'static str {
        match self {
            Projection::AngularMap => "angular-map",
            Projection::AngularMapDebevec => "angular-map-debevec",
            Projection::LatLong => "lat-long",
            Projection::MirrorBall => "mirror-ball",
            Projection::TwoPlane(_) => "two-plane",
        }
    }

    /// The projection of a stored code and window (nine numbers, read only for the two-plane
    /// code); `None` for an unknown code or a window that spans no solid angle.
    pub fn from_stored(code: u32, window: &[f32; 9]) -> Option<Self> {
        if code == Self::TWO_PLANE_CODE {
            Window::from_array(window).ok().map(Projection::TwoPlane)
        } else {
            Self::from_code(code)
        }
    }

    /// The window of a two-plane projection; `None` for the panoramic ones.
    pub fn window(self) -> Option<Window> {
        match self {
            Projection::TwoPlane(w) => Some(w),
            _ => None,
        }
    }

    /// The projection of a spec table name; `None` for an unknown name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Continuous pixel coordinates (px in 0..=width, py in 0..=height) → unit direction in
    /// the probe frame; `None` outside the valid region, outside the image, for non-finite
    /// coordinates or an empty image.
    pub fn image_to_dir(self, px: f32, py: f32, width: u32, height: u32) -> Option<Vec3> {
        if width == 0 || height == 0 || !px.is_finite() || !py.is_finite() {
            return None;
        }
        if px < 0.0 || py < 0.0 || px > width as f32 || py > height as f32 {
            return None;
        }
        let (x, y) = normalized(px, py, width, height);
        self.normalized_to_dir(x, y)
    }

    /// Normalized image coordinates (x, y) ∈ [−1, 1]² (y up) → probe-frame unit direction.
    pub fn normalized_to_dir(self, x: f32, y: f32) -> Option<Vec3> {
        if !x.is_finite() || !y.is_finite() {
            return None;
        }
        match self {
            Projection::LatLong => {
                let u = (x + 1.0) * 0.5;
                let v = (1.0 - y) * 0.5;
                if !(0.0..=1.0).contains(&u) || !(0.0..=1.0).contains(&v) {
                    return None;
                }
                let phi = wrap_angle(PI - TAU * u);
                Some(from_spherical(PI * v, phi))
            }
            Projection::TwoPlane(w) => w.dir((x + 1.0) * 0.5, (y + 1.0) * 0.5),
            _ => {
                let r = x.hypot(y);
                if r > 1.0 {
                    return None;
                }
                let d = match self {
                    Projection::AngularMap => {
                        if r == 0.0 {
                            Vec3::Z
                        } else {
                            let (s, c) = (PI * r).sin_cos();
                            Vec3::new(s * x / r, s * y / r, c)
                        }
                    }
                    Projection::AngularMapDebevec => {
                        if r == 0.0 {
                            Vec3::X
                        } else {
                            let (s, c) = (PI * r).sin_cos();
                            Vec3::new(c, -s * x / r, s * y / r)
                        }
                    }
                    _ => {
                        // Mirror ball.
                        let nz = (1.0 - r * r).max(0.0).sqrt();
                        let dcx = 2.0 * nz * x;
                        let dcy = 2.0 * nz * y;
                        let dcz = 2.0 * nz * nz - 1.0;
                        Vec3::new(-dcz, -dcx, dcy)
                    }
                };
                Some(d.normalize_or(Vec3::Z))
            }
        }
    }

    /// Probe-frame direction → normalized image coordinates (x, y) ∈ [−1, 1]², y up.
    ///
    /// `None` for a zero or non-finite direction, and for the mirror ball's blind spot (+X
    /// exactly, which the whole rim shows).
    pub fn dir_to_normalized(self, d: Vec3) -> Option<Vec2> {
        if !d.is_finite() {
            return None;
        }
        let d = d.try_normalize()?;
        match self {
            Projection::AngularMap => {
                let rho = d.x.hypot(d.y);
                let r = rho.atan2(d.z) / PI;
                if rho == 0.0 {
                    // +Z: centre; −Z: rim at φ = 0 (the rim is one direction).
                    return Some(Vec2::new(if d.z < 0.0 { 1.0 } else { 0.0 }, 0.0));
                }
                Some(Vec2::new(r * d.x / rho, r * d.y / rho))
            }
            Projection::AngularMapDebevec => {
                // d = (cos πr, −sin πr · x/r, sin πr · y/r).
                let s = d.y.hypot(d.z);
                let r = s.atan2(d.x) / PI;
                if s == 0.0 {
                    return Some(Vec2::new(if d.x < 0.0 { 1.0 } else { 0.0 }, 0.0));
                }
                Some(Vec2::new(r * -d.y / s, r * d.z / s))
            }
            Projection::LatLong => {
                let (theta, phi) = spherical_angles(d);
                let u = ((PI - phi) / TAU).rem_euclid(1.0);
                let u = if u >= 1.0 { 0.0 } else { u };
                let v = theta / PI;
                Some(Vec2::new(2.0 * u - 1.0, 1.0 - 2.0 * v))
            }
            Projection::MirrorBall => {
                // Camera-frame reflected direction and the view vector (0, 0, 1) towards the
                // camera: the sphere normal bisects them.
                let dc = Vec3::new(-d.y, d.z, -d.x);
                let s2 = d.y * d.y + d.z * d.z;
                let one_plus_dcz = one_minus(d.x, s2); // 1 + dc.z = 1 − d.x
                let len = (dc.x * dc.x + dc.y * dc.y + one_plus_dcz * one_plus_dcz).sqrt();
                if len <= 1e-30 || !len.is_finite() {
                    return None;
                }
                let p = Vec2::new(dc.x / len, dc.y / len);
                // Keep within the disk despite rounding.
                let r = p.length();
                Some(if r > 1.0 { p / r } else { p })
            }
            Projection::TwoPlane(w) => {
                let st = w.st(d)?;
                Some(Vec2::new(2.0 * st.x - 1.0, 2.0 * st.y - 1.0))
            }
        }
    }

    /// Probe-frame direction → continuous pixel coordinates; `None` where
    /// [`Self::dir_to_normalized`] is `None` or the image is empty.
    pub fn dir_to_image(self, d: Vec3, width: u32, height: u32) -> Option<Vec2> {
        if width == 0 || height == 0 {
            return None;
        }
        let n = self.dir_to_normalized(d)?;
        let p = to_pixels(n.x, n.y, width, height);
        // Clamp rounding spill at the image border.
        Some(Vec2::new(
            p.x.clamp(0.0, width as f32),
            p.y.clamp(0.0, height as f32),
        ))
    }

    /// The pixel (column, row) that probe-frame direction `d` falls in; `None` outside the
    /// valid region.
    pub fn dir_to_pixel(self, d: Vec3, width: u32, height: u32) -> Option<(u32, u32)> {
        let c = self.dir_to_image(d, width, height)?;
        Some((
            (c.x.floor().max(0.0) as u32).min(width - 1),
            (c.y.floor().max(0.0) as u32).min(height - 1),
        ))
    }

    /// The probe-frame directions of a `sub × sub` grid of rays through pixel (i, j), row by
    /// row, each through the centre of its sub-cell; those outside the valid region are left
    /// out. How a pixel's footprint is measured: the light share of its edge (the converter's
    /// tables, the reader's unmixing), whether it mixes lights in, what it sees out through.
    pub fn sub_pixel_dirs(
        self,
        i: u32,
        j: u32,
        width: u32,
        height: u32,
        sub: u32,
    ) -> impl Iterator<Item = Vec3> {
        let n = sub.max(1);
        (0..n * n).filter_map(move |k| {
            let x = i as f32 + ((k % n) as f32 + 0.5) / n as f32;
            let y = j as f32 + ((k / n) as f32 + 0.5) / n as f32;
            self.image_to_dir(x, y, width, height)
        })
    }

    /// Whether pixel (i, j)'s centre has a direction ([`Self::pixel_dir`] is `Some`), cheaply.
    pub fn pixel_is_valid(self, i: u32, j: u32, width: u32, height: u32) -> bool {
        match self {
            // Every pixel centre of a lat-long image has a direction: no trigonometry.
            Projection::LatLong => i < width && j < height,
            _ => self.pixel_dir(i, j, width, height).is_some(),
        }
    }

    /// The probe-frame direction through the centre of pixel (i, j); `None` outside the image
    /// or the valid region.
    pub fn pixel_dir(self, i: u32, j: u32, width: u32, height: u32) -> Option<Vec3> {
        if i >= width || j >= height {
            return None;
        }
        self.image_to_dir(i as f32 + 0.5, j as f32 + 0.5, width, height)
    }

    /// Solid angle (steradians) of pixel (i, j): the integral of the projection's Jacobian over
    /// the part of the pixel inside the valid region, so that integrals over a probe are right.
    ///
    /// Exact for lat-long and two-plane windows; the disk projections integrate their analytic
    /// Jacobian (angular map `π sin(πr)/r`, mirror ball a constant 4 per unit normalized area)
    /// by a midpoint rule on a sub-grid, finer on rim pixels. The sum over all pixels is 4π
    /// (the mirror ball's blind spot is a single direction), a window's own solid angle for
    /// two-plane probes. 0 outside the image.
    pub fn pixel_solid_angle(self, i: u32, j: u32, width: u32, height: u32) -> f32 {
        if i >= width || j >= height {
            return 0.0;
        }
        let (w, h) = (width as f64, height as f64);
        match self {
            Projection::LatLong => {
                let t0 = std::f64::consts::PI * j as f64 / h;
                let t1 = std::f64::consts::PI * (j as f64 + 1.0) / h;
                (std::f64::consts::TAU / w * (t0.cos() - t1.cos())) as f32
            }
            Projection::TwoPlane(win) => {
                let s0 = i as f32 / width as f32;
                let s1 = (i + 1) as f32 / width as f32;
                let t0 = 1.0 - (j + 1) as f32 / height as f32;
                let t1 = 1.0 - j as f32 / height as f32;
                win.solid_angle(s0, s1, t0, t1)
            }
            _ => {
                // Pixel corners in normalized coordinates.
                let x0 = 2.0 * i as f64 / w - 1.0;
                let x1 = 2.0 * (i as f64 + 1.0) / w - 1.0;
                let y0 = 1.0 - 2.0 * (j as f64 + 1.0) / h;
                let y1 = 1.0 - 2.0 * j as f64 / h;
                let r_min = {
                    let cx = 0.0f64.clamp(x0, x1);
                    let cy = 0.0f64.clamp(y0, y1);
                    cx.hypot(cy)
                };
                if r_min > 1.0 {
                    return 0.0;
                }
                let r_max = x0.abs().max(x1.abs()).hypot(y0.abs().max(y1.abs()));
                let n = if r_max <= 1.0 { 4 } else { 64 };
                let jac = |x: f64, y: f64| -> f64 {
                    let r = x.hypot(y);
                    if r > 1.0 {
                        0.0
                    } else if self == Projection::MirrorBall {
                        4.0
                    } else if r < 1e-12 {
                        std::f64::consts::PI * std::f64::consts::PI
                    } else {
                        std::f64::consts::PI * (std::f64::consts::PI * r).sin() / r
                    }
                };
                let (dx, dy) = ((x1 - x0) / n as f64, (y1 - y0) / n as f64);
                let mut sum = 0.0;
                for a in 0..n {
                    for b in 0..n {
                        sum += jac(x0 + (a as f64 + 0.5) * dx, y0 + (b as f64 + 0.5) * dy);
                    }
                }
                (sum * dx * dy) as f32
            }
        }
    }
}

/// Fetches pixel (i, j) with lat-long wrap-around: columns wrap at φ = 0/2π, rows beyond the
/// top or bottom continue across the pole (the same row, half a turn round).
fn fetch_latlong(img: &HdrImage, i: i64, j: i64) -> [f32; 3] {
    let (w, h) = (img.width as i64, img.height as i64);
    let (mut i, mut j) = (i, j);
    if j < 0 {
        j = -1 - j;
        i += w / 2;
    } else if j >= h {
        j = 2 * h - 1 - j;
        i += w / 2;
    }
    let j = j.clamp(0, h - 1);
    let i = i.rem_euclid(w);
    img.get(i as u32, j as u32)
}

/// Bilinear lookup of `img` (in projection `proj`) in probe-frame direction `d`, wrapping at
/// φ = 0/2π and across the poles for lat-long.
///
/// Interpolates between pixel centres. For the disk projections, neighbours whose centres
/// lie outside the valid disk are left out and the remaining weights renormalized (the nearest
/// pixel is used when none is left), so no black from outside the disk bleeds in. `None` for
/// an empty image, a `pixels` array of the wrong length, or a direction with no image point.
pub fn sample_bilinear(img: &HdrImage, proj: Projection, d: Vec3) -> Option<[f32; 3]> {
    let (w, h) = (img.width, img.height);
    if w == 0 || h == 0 || img.pixels.len() != w as usize * h as usize {
        return None;
    }
    let p = proj.dir_to_image(d, w, h)?;
    let fx = p.x - 0.5;
    let fy = p.y - 0.5;
    let i0 = fx.floor();
    let j0 = fy.floor();
    let tx = fx - i0;
    let ty = fy - j0;
    let (i0, j0) = (i0 as i64, j0 as i64);
    let weights = [
        (0, 0, (1.0 - tx) * (1.0 - ty)),
        (1, 0, tx * (1.0 - ty)),
        (0, 1, (1.0 - tx) * ty),
        (1, 1, tx * ty),
    ];
    let mut acc = [0.0f32; 3];
    if proj == Projection::LatLong {
        for (di, dj, wgt) in weights {
            let c = fetch_latlong(img, i0 + di, j0 + dj);
            for k in 0..3 {
                acc[k] += wgt * c[k];
            }
        }
        return Some(acc);
    }
    let mut wsum = 0.0f32;
    for (di, dj, wgt) in weights {
        let (i, j) = (i0 + di, j0 + dj);
        if i < 0 || j < 0 || i >= w as i64 || j >= h as i64 || wgt <= 0.0 {
            continue;
        }
        if proj.pixel_dir(i as u32, j as u32, w, h).is_none() {
            continue;
        }
        let c = img.get(i as u32, j as u32);
        for k in 0..3 {
            acc[k] += wgt * c[k];
        }
        wsum += wgt;
    }
    if wsum > 0.0 {
        Some(acc.map(|a| a / wsum))
    } else {
        let i = (p.x.floor() as i64).clamp(0, w as i64 - 1) as u32;
        let j = (p.y.floor() as i64).clamp(0, h as i64 - 1) as u32;
        Some(img.get(i, j))
    }
}

/// [`sample_bilinear`] in a *world* direction: turned into the probe frame by the probe's
/// pose (`d_probe = Rᵀ d_world`), and `None` inside the probe's missing cone (half-angle
/// `missing_cone` around probe −Z; 0 for none).
pub fn sample_world(
    img: &HdrImage,
    proj: Projection,
    pose: &crate::pose::Pose,
    missing_cone: f32,
    d_world: Vec3,
) -> Option<[f32; 3]> {
    let d = pose.dir_to_probe(d_world);
    if in_missing_cone(d, missing_cone) {
        return None;
    }
    sample_bilinear(img, proj, d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn world_lookup_through_the_pose_and_missing_cone() {
        // A lat-long image whose value is the column index; the probe is turned 90° about Z,
        // so world +Y is probe +X (column w/2, forward).
        let mut img = HdrImage::new(8, 4);
        for j in 0..4 {
            for i in 0..8 {
                img.set(i, j, [i as f32, 0.0, 0.0]);
            }
        }
        let pose = crate::pose::Pose {
            position: Vec3::ZERO,
            rotation: glam::Mat3::from_rotation_z(std::f32::consts::FRAC_PI_2),
        };
        let v = sample_world(&img, Projection::LatLong, &pose, 0.0, Vec3::Y).unwrap();
        assert!((v[0] - 3.5).abs() < 1e-4, "{v:?}"); // between columns 3 and 4
        assert!(in_missing_cone(-Vec3::Z, 0.3));
        assert!(!in_missing_cone(Vec3::new(1.0, 0.0, -1.0), 0.3));
        assert!(sample_world(&img, Projection::LatLong, &pose, 0.3, -Vec3::Z).is_none());
    }

    /// The cheap validity test agrees with computing the direction, for every projection,
    /// inside and outside the image; the cone test agrees with the full angles.
    #[test]
    fn cheap_tests_agree_with_the_full_ones() {
        let window = Window::new(Vec3::X, -Vec3::Y * 0.5, Vec3::Z * 0.5).unwrap();
        for p in [
            Projection::AngularMap,
            Projection::AngularMapDebevec,
            Projection::LatLong,
            Projection::MirrorBall,
            Projection::TwoPlane(window),
        ] {
            for (w, h) in [(16, 8), (7, 7), (1, 1)] {
                for j in 0..h + 2 {
                    for i in 0..w + 2 {
                        assert_eq!(
                            p.pixel_is_valid(i, j, w, h),
                            p.pixel_dir(i, j, w, h).is_some(),
                            "{p:?} {i} {j} {w}x{h}"
                        );
                    }
                }
            }
        }
        for k in 0..2000 {
            let d = from_spherical(k as f32 * 0.0016, k as f32 * 0.7) * (1.0 + k as f32);
            // Either side of the shortcuts' limits (π/2, 0.78) and the sample's 20°.
            for alpha in [
                0.0,
                0.3,
                0.349,
                0.7799,
                0.78,
                0.7801,
                0.8,
                0.85,
                1.2,
                std::f32::consts::FRAC_PI_2 - 1e-4,
                std::f32::consts::FRAC_PI_2,
                std::f32::consts::FRAC_PI_2 + 1e-4,
                1.65,
                3.0,
            ] {
                let (theta, _) = spherical_angles(d);
                assert_eq!(in_missing_cone(d, alpha), alpha > 0.0 && theta > PI - alpha);
            }
        }
    }

    fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
        (a - b).abs().max_element() <= tol
    }

    #[test]
    fn codes_names_and_serde() {
        for p in Projection::ALL {
            assert_eq!(Projection::from_code(p.code()), Some(p));
            assert_eq!(Projection::from_name(p.name()), Some(p));
        }
        assert_eq!(Projection::from_code(0), None);
        assert_eq!(Projection::from_code(5), None);
        assert_eq!(Projection::AngularMap.code(), 1);
        assert_eq!(Projection::MirrorBall.code(), 4);
    }

    /// Eq. 1 golden values, hand-computed: θ = π r, φ = atan2(y, x).
    #[test]
    fn golden_eq1_angular_map() {
        let p = Projection::AngularMap;
        // Centre: θ = 0 → +Z.
        assert!(close(p.normalized_to_dir(0.0, 0.0).unwrap(), Vec3::Z, 1e-6));
        // (0.5, 0): θ = π/2, φ = 0 → +X.
        assert!(close(p.normalized_to_dir(0.5, 0.0).unwrap(), Vec3::X, 1e-6));
        // (0, 0.5): θ = π/2, φ = π/2 → +Y.
        assert!(close(p.normalized_to_dir(0.0, 0.5).unwrap(), Vec3::Y, 1e-6));
        // Rim (−1, 0): θ = π → −Z.
        assert!(close(
            p.normalized_to_dir(-1.0, 0.0).unwrap(),
            -Vec3::Z,
            1e-6
        ));
        // (−0.25, −0.25): r = 0.3535534, θ = 1.1107207 rad, φ = 5π/4 = 3.9269908;
        // d = (sin θ cos φ, sin θ sin φ, cos θ) = (−0.6335811, −0.6335811, 0.4440158).
        let d = p.normalized_to_dir(-0.25, -0.25).unwrap();
        assert!(close(
            d,
            Vec3::new(-0.633_581_1, -0.633_581_1, 0.444_015_8),
            1e-5
        ));
        let (t, f) = spherical_angles(d);
        assert!((t - 1.110_720_7).abs() < 1e-5);
        assert!((f - 3.926_990_8).abs() < 1e-5);
        // Pixel coordinates: the centre of a 100×100 image is pixel (50, 50) continuous.
        let q = p.dir_to_image(Vec3::Z, 100, 100).unwrap();
        assert!((q - Vec2::new(50.0, 50.0)).length() < 1e-4);
        // +Y at y = 0.5 (up) → py = 25.
        let q = p.dir_to_image(Vec3::Y, 100, 100).unwrap();
        assert!((q - Vec2::new(50.0, 25.0)).length() < 1e-3);
        // Outside the disk: none.
        assert!(p.image_to_dir(0.0, 0.0, 100, 100).is_none());
    }

    /// Eq. 5 golden values: θ = acos(v·z/|v|), φ from +X towards +Y.
    #[test]
    fn golden_eq5_spherical_angles() {
        let (t, f) = spherical_angles(Vec3::new(1.0, 1.0, 0.0));
        assert!((t - PI / 2.0).abs() < 1e-6 && (f - PI / 4.0).abs() < 1e-6);
        // v = (−1, −1, √2)·k: θ = acos(√2/2) = π/4, φ = 5π/4.
        let (t, f) = spherical_angles(Vec3::new(-2.0, -2.0, 2.0 * 2f32.sqrt()));
        assert!((t - PI / 4.0).abs() < 1e-6, "{t}");
        assert!((f - 5.0 * PI / 4.0).abs() < 1e-6, "{f}");
        // (0, −1, 0): φ = 3π/2.
        let (_, f) = spherical_angles(-Vec3::Y);
        assert!((f - 1.5 * PI).abs() < 1e-6);
        // Just below the seam: φ stays < 2π.
        let (_, f) = spherical_angles(Vec3::new(1.0, -1e-9, 0.0));
        assert!((0.0..TAU).contains(&f));
        assert_eq!(spherical_angles(Vec3::ZERO), (0.0, 0.0));
        let d = from_spherical(1.0, 2.0);
        let (t, f) = spherical_angles(d);
        assert!((t - 1.0).abs() < 1e-6 && (f - 2.0).abs() < 1e-6);
    }

    #[test]
    fn debevec_and_mirror_ball_landmarks() {
        let p = Projection::AngularMapDebevec;
        assert!(close(p.normalized_to_dir(0.0, 0.0).unwrap(), Vec3::X, 1e-6));
        // Right (x = 0.5) = −Y, up (y = 0.5) = +Z, rim = −X.
        assert!(close(
            p.normalized_to_dir(0.5, 0.0).unwrap(),
            -Vec3::Y,
            1e-6
        ));
        assert!(close(p.normalized_to_dir(0.0, 0.5).unwrap(), Vec3::Z, 1e-6));
        assert!(close(
            p.normalized_to_dir(0.0, -1.0).unwrap(),
            -Vec3::X,
            1e-6
        ));
        let m = Projection::MirrorBall;
        assert!(close(
            m.normalized_to_dir(0.0, 0.0).unwrap(),
            -Vec3::X,
            1e-6
        ));
        assert!(close(m.normalized_to_dir(1.0, 0.0).unwrap(), Vec3::X, 1e-6));
        // r = sin(π/4): the normal is at 45°, the reflection at 90° from the view: sideways.
        let s = std::f32::consts::FRAC_1_SQRT_2;
        assert!(close(m.normalized_to_dir(s, 0.0).unwrap(), -Vec3::Y, 1e-5));
        assert!(close(m.normalized_to_dir(0.0, s).unwrap(), Vec3::Z, 1e-5));
        assert!(m.dir_to_normalized(Vec3::X).is_none(), "blind spot");
        // Lat-long: centre column forward, row 0 up, u = 0 backward, right turns right (−Y).
        let l = Projection::LatLong;
        assert!(close(
            l.image_to_dir(50.0, 25.0, 100, 50).unwrap(),
            Vec3::X,
            1e-6
        ));
        assert!(close(
            l.image_to_dir(50.0, 0.0, 100, 50).unwrap(),
            Vec3::Z,
            1e-6
        ));
        assert!(close(
            l.image_to_dir(0.0, 25.0, 100, 50).unwrap(),
            -Vec3::X,
            1e-6
        ));
        assert!(close(
            l.image_to_dir(75.0, 25.0, 100, 50).unwrap(),
            -Vec3::Y,
            1e-6
        ));
    }

    #[test]
    fn solid_angles_sum_to_four_pi() {
        for p in Projection::ALL {
            for (w, h) in [(64u32, 64u32), (33, 17), (128, 64)] {
                let mut sum = 0.0f64;
                for j in 0..h {
                    for i in 0..w {
                        let sa = p.pixel_solid_angle(i, j, w, h);
                        assert!(sa >= 0.0 && sa.is_finite());
                        sum += sa as f64;
                    }
                }
                let rel = (sum - 4.0 * std::f64::consts::PI).abs() / (4.0 * std::f64::consts::PI);
                assert!(rel < 3e-4, "{p:?} {w}x{h}: {sum}");
            }
        }
        assert_eq!(Projection::LatLong.pixel_solid_angle(10, 0, 4, 4), 0.0);
        // Golden: lat-long 4 × 2, top row: (2π/4)(cos 0 − cos π/2) = π/2 each.
        let sa = Projection::LatLong.pixel_solid_angle(1, 0, 4, 2);
        assert!((sa - PI / 2.0).abs() < 1e-6);
        // Mirror ball interior pixel: 4 sr per unit normalized area, (2/64)² of it.
        let sa = Projection::MirrorBall.pixel_solid_angle(32, 32, 64, 64);
        assert!((sa - 4.0 * (2.0f32 / 64.0).powi(2)).abs() < 1e-7);
        // Angular map at the centre: Jacobian π² per unit area.
        let sa = Projection::AngularMap.pixel_solid_angle(32, 32, 64, 64);
        assert!((sa / (2.0f32 / 64.0).powi(2) - PI * PI).abs() < 0.05);
    }

    #[test]
    fn pixel_dirs_roundtrip() {
        for p in Projection::ALL {
            let (w, h) = (48u32, 40u32);
            for j in 0..h {
                for i in 0..w {
                    if let Some(d) = p.pixel_dir(i, j, w, h) {
                        assert!((d.length() - 1.0).abs() < 1e-5);
                        let q = p.dir_to_image(d, w, h).unwrap();
                        let expect = Vec2::new(i as f32 + 0.5, j as f32 + 0.5);
                        assert!((q - expect).length() < 2e-3, "{p:?} {i} {j} {q}");
                    }
                }
            }
        }
    }

    fn gradient_latlong(w: u32, h: u32) -> HdrImage {
        let mut img = HdrImage::new(w, h);
        for j in 0..h {
            for i in 0..w {
                img.set(i, j, [i as f32, j as f32, 1.0]);
            }
        }
        img
    }

    #[test]
    fn bilinear_wraps_at_seam_and_poles() {
        let img = gradient_latlong(8, 4);
        let l = Projection::LatLong;
        // Backward direction (u = 0 = 1) sits on the seam between column 7 and column 0.
        let c = sample_bilinear(&img, l, -Vec3::X).unwrap();
        assert!((c[0] - 3.5).abs() < 1e-4, "{c:?}"); // (7 + 0) / 2
        assert!((c[1] - 1.5).abs() < 1e-4);
        // Straight up: all of row 0's neighbours across the pole average rows 0 and 0.
        let c = sample_bilinear(&img, l, Vec3::Z).unwrap();
        assert!((c[1] - 0.0).abs() < 1e-4, "{c:?}");
        // A pixel centre returns the pixel exactly.
        let d = l.pixel_dir(2, 1, 8, 4).unwrap();
        let c = sample_bilinear(&img, l, d).unwrap();
        assert!((c[0] - 2.0).abs() < 1e-4 && (c[1] - 1.0).abs() < 1e-4);
        // Disk projection: outside pixels are never mixed in (all valid pixels are 1).
        let mut disk = HdrImage::new(16, 16);
        for j in 0..16 {
            for i in 0..16 {
                if Projection::AngularMap.pixel_dir(i, j, 16, 16).is_some() {
                    disk.set(i, j, [1.0; 3]);
                }
            }
        }
        let c = sample_bilinear(&disk, Projection::AngularMap, Vec3::new(0.3, 0.2, -0.99)).unwrap();
        assert!((c[0] - 1.0).abs() < 1e-5, "{c:?}");
        assert!(sample_bilinear(&HdrImage::new(0, 0), l, Vec3::X).is_none());
    }

    proptest! {
        #[test]
        fn prop_dir_roundtrip(theta in 0.01f32..3.1, phi in 0.0f32..TAU) {
            let d = from_spherical(theta, phi);
            for p in Projection::ALL {
                if p == Projection::MirrorBall && d.x > 0.99 { continue; }
                let q = p.dir_to_normalized(d).unwrap();
                let back = p.normalized_to_dir(q.x, q.y).unwrap();
                prop_assert!((back - d).length() < 2e-3, "{:?} {} {}", p, d, back);
            }
        }

        #[test]
        fn prop_image_to_dir_is_unit_or_none(px in -5.0f32..70.0, py in -5.0f32..70.0) {
            for p in Projection::ALL {
                if let Some(d) = p.image_to_dir(px, py, 64, 64) {
                    prop_assert!(d.is_finite() && (d.length() - 1.0).abs() < 1e-5);
                }
            }
        }

        #[test]
        fn prop_bilinear_within_pixel_range(theta in 0.0f32..PI, phi in 0.0f32..TAU) {
            let img = gradient_latlong(8, 4);
            let c = sample_bilinear(&img, Projection::LatLong, from_spherical(theta, phi)).unwrap();
            prop_assert!(c.iter().all(|v| v.is_finite()));
            // Within the range of the pixels mixed, up to f32 rounding of the weights.
            prop_assert!((-1e-5..=7.0 + 1e-5).contains(&c[0]), "{:?}", c);
            prop_assert!((-1e-5..=3.0 + 1e-5).contains(&c[1]), "{:?}", c);
        }
    }
}
