//! Probe poses: translation-stage positions (Eq. 2), the world pose from the camera-frame pose
//! (Eq. 3), and Bundler `bundle.out` camera files.

use glam::{Mat3, Mat4, Vec3, Vec4};

use crate::error::ModelError;

/// The row-major 9 numbers of a 3 × 3 matrix, the order rotations are stored in (containers,
/// sidecars, manifests; conventions.md §2).
pub fn mat3_to_row_major(m: Mat3) -> [f32; 9] {
    m.transpose().to_cols_array()
}

/// The 3 × 3 matrix of 9 row-major numbers (the inverse of [`mat3_to_row_major`]).
pub fn mat3_from_row_major(r: &[f32; 9]) -> Mat3 {
    Mat3::from_cols_array(r).transpose()
}

/// A probe's pose in the world: where it is and how its frame is turned.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Pose {
    /// Probe centre in world coordinates.
    pub position: Vec3,
    /// World-from-probe rotation: `d_world = rotation · d_probe` (conventions.md §2).
    pub rotation: Mat3,
}

impl Default for Pose {
    fn default() -> Self {
        Pose {
            position: Vec3::ZERO,
            rotation: Mat3::IDENTITY,
        }
    }
}

impl Pose {
    /// A pose at `position` with the probe frame aligned with the world.
    pub fn at(position: Vec3) -> Self {
        Pose {
            position,
            rotation: Mat3::IDENTITY,
        }
    }

    /// Probe-frame direction → world direction.
    pub fn dir_to_world(&self, d_probe: Vec3) -> Vec3 {
        self.rotation * d_probe
    }

    /// World direction → probe-frame direction (the transpose, `rotation` being a rotation).
    pub fn dir_to_probe(&self, d_world: Vec3) -> Vec3 {
        self.rotation.transpose() * d_world
    }

    /// Checks the spec's rotation rule: `|RᵀR − I|∞ ≤ 1e-4`, `det R > 0`, finite position.
    pub fn validate(&self) -> Result<(), ModelError> {
        if !self.position.is_finite() {
            return Err(ModelError::NonFinite {
                what: "pose position",
                index: 0,
            });
        }
        let r = self.rotation;
        if !r.is_finite() {
            return Err(ModelError::NonFinite {
                what: "pose rotation",
                index: 0,
            });
        }
        let e = r.transpose() * r - Mat3::IDENTITY;
        let err = e.to_cols_array().iter().fold(0.0f32, |m, v| m.max(v.abs()));
        if err > 1e-4 || r.determinant() <= 0.0 {
            return Err(ModelError::InvalidArgument {
                what: "pose rotation",
                reason: format!(
                    "not a rotation (|RᵀR − I|∞ = {err:e}, det = {})",
                    r.determinant()
                ),
            });
        }
        Ok(())
    }

    /// The 4 × 4 homogeneous world-from-probe matrix `[R p; 0 1]`.
    pub fn to_mat4(&self) -> Mat4 {
        RigidTransform::from(*self).to_mat4()
    }
}

/// Probe positions along a translation stage, exactly the paper's Eq. 2:
/// `P_k = P_s + k/n · (P_e − P_s)` for `k = 0 … n − 1`, with `n = count`.
///
/// The last position is `P_e − (P_e − P_s)/n`, not `P_e`: `P_e` is where the stage *would* put
/// shot n. So 20 positions on a 1 m stage are 5 cm apart (the paper's Sec. 2.2 setup) and span
/// 95 cm. `count = 0` gives no positions.
pub fn stage_positions(start: Vec3, end: Vec3, count: u32) -> Vec<Vec3> {
    let n = count as f32;
    (0..count)
        .map(|k| start + (end - start) * (k as f32 / n))
        .collect()
}

/// A rigid transform `x ↦ R x + T` (the paper's `[R T; 0 1]` matrices of Eq. 3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidTransform {
    /// Rotation part `R` (only required to be invertible here).
    pub rotation: Mat3,
    /// Translation part `T`.
    pub translation: Vec3,
}

impl RigidTransform {
    /// The identity transform.
    pub const IDENTITY: RigidTransform = RigidTransform {
        rotation: Mat3::IDENTITY,
        translation: Vec3::ZERO,
    };

    /// `[R T; 0 1]⁻¹ = [R⁻¹  −R⁻¹T; 0 1]`; an error if `R` is singular or non-finite.
    pub fn inverse(&self) -> Result<RigidTransform, ModelError> {
        let det = self.rotation.determinant();
        if det == 0.0 || !det.is_finite() || !self.translation.is_finite() {
            return Err(ModelError::Singular {
                what: "rigid transform",
            });
        }
        let ri = self.rotation.inverse();
        Ok(RigidTransform {
            rotation: ri,
            translation: -(ri * self.translation),
        })
    }

    /// Composition `self · other` (apply `other` first).
    pub fn then_after(&self, other: &RigidTransform) -> RigidTransform {
        RigidTransform {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }

    /// Applies the transform to a point.
    pub fn transform_point(&self, p: Vec3) -> Vec3 {
        self.rotation * p + self.translation
    }

    /// The homogeneous 4 × 4 matrix.
    pub fn to_mat4(&self) -> Mat4 {
        Mat4::from_cols(
            self.rotation.x_axis.extend(0.0),
            self.rotation.y_axis.extend(0.0),
            self.rotation.z_axis.extend(0.0),
            self.translation.extend(1.0),
        )
    }

    /// From a homogeneous matrix; an error unless the bottom row is `(0, 0, 0, 1)`.
    pub fn from_mat4(m: Mat4) -> Result<RigidTransform, ModelError> {
        if m.row(3) != Vec4::new(0.0, 0.0, 0.0, 1.0) {
            return Err(ModelError::InvalidArgument {
                what: "rigid transform matrix",
                reason: "bottom row is not (0, 0, 0, 1)".into(),
            });
        }
        Ok(RigidTransform {
            rotation: Mat3::from_mat4(m),
            translation: m.w_axis.truncate(),
        })
    }
}

impl From<Pose> for RigidTransform {
    fn from(p: Pose) -> Self {
        RigidTransform {
            rotation: p.rotation,
            translation: p.position,
        }
    }
}

impl From<RigidTransform> for Pose {
    fn from(t: RigidTransform) -> Self {
        Pose {
            position: t.translation,
            rotation: t.rotation,
        }
    }
}

/// The paper's Eq. 3: `M = M₁⁻¹ · M₂ = [R₁⁻¹R₂, R₁⁻¹T₂ − R₁⁻¹T₁; 0 1]`.
///
/// `m1` is the Kinect's first frame in the camera (SfM) coordinates, `m2` a probe's pose in the
/// same camera coordinates; the result is the probe's pose in the world (Kinect) frame.
pub fn compose_eq3(m1: &RigidTransform, m2: &RigidTransform) -> Result<RigidTransform, ModelError> {
    Ok(m1.inverse()?.then_after(m2))
}

/// The rotation from the probe frame (+X forward, +Y left, +Z up) to a Bundler camera frame
/// (x right, y up, looking down −Z): probe +X ↦ camera −Z, +Y ↦ −X, +Z ↦ +Y.
pub const PROBE_TO_BUNDLER_CAMERA: Mat3 = Mat3::from_cols(
    Vec3::new(0.0, 0.0, -1.0),
    Vec3::new(-1.0, 0.0, 0.0),
    Vec3::new(0.0, 1.0, 0.0),
);

/// One camera of a Bundler `bundle.out` file.
///
/// Bundler's convention: a world point `X` is at `R·X + t` in camera coordinates, the camera
/// looks down its −Z axis with +Y up, and projects with focal length `f` and radial distortion
/// `k1, k2`. A camera Bundler could not register is written as all zeros.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BundlerCamera {
    /// Focal length in pixels.
    pub focal: f32,
    /// Radial distortion coefficients (k1, k2).
    pub radial: [f32; 2],
    /// World→camera rotation `R`.
    pub rotation: Mat3,
    /// World→camera translation `t`.
    pub translation: Vec3,
}

impl BundlerCamera {
    /// Whether Bundler registered this camera (unregistered cameras are all zeros).
    pub fn is_registered(&self) -> bool {
        self.focal != 0.0 || self.rotation != Mat3::ZERO
    }

    /// The camera centre in world coordinates, `c = −Rᵀ t`.
    pub fn center(&self) -> Vec3 {
        -(self.rotation.transpose() * self.translation)
    }

    /// The camera-to-world transform `[Rᵀ, −Rᵀt]` (what Eq. 3 calls the camera's pose).
    pub fn camera_to_world(&self) -> RigidTransform {
        let rt = self.rotation.transpose();
        RigidTransform {
            rotation: rt,
            translation: -(rt * self.translation),
        }
    }

    /// The probe pose of a panorama camera registered by Bundler: at the camera centre, with
    /// world-from-probe rotation `Rᵀ · PROBE_TO_BUNDLER_CAMERA` (probe forward = camera −Z).
    pub fn probe_pose(&self) -> Pose {
        Pose {
            position: self.center(),
            rotation: self.rotation.transpose() * PROBE_TO_BUNDLER_CAMERA,
        }
    }
}

/// One 3-D point of a Bundler file.
#[derive(Clone, Debug, PartialEq)]
pub struct BundlerPoint {
    /// World position.
    pub position: Vec3,
    /// RGB colour, 0–255.
    pub color: [u8; 3],
    /// (camera index, key index, x, y) of each view of the point.
    pub views: Vec<(u32, u32, f32, f32)>,
}

/// The contents of a Bundler `bundle.out` (v0.3) file.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Bundle {
    /// Cameras in file order (unregistered ones included, see [`BundlerCamera::is_registered`]).
    pub cameras: Vec<BundlerCamera>,
    /// 3-D points in file order.
    pub points: Vec<BundlerPoint>,
}

/// A line-oriented reader of whitespace-separated numbers that remembers line numbers and
/// how many data lines are left (so a count read from the file can be checked against what
/// the rest of the text can hold before anything is allocated for it).
struct Lines<'a> {
    lines: std::iter::Peekable<std::iter::Enumerate<std::str::Lines<'a>>>,
    last: usize,
    /// Data lines (neither blank nor a `#` comment) not yet read.
    left: usize,
}

/// Whether a line holds data (is neither blank nor a `#` comment).
fn is_data(line: &str) -> bool {
    let t = line.trim();
    !t.is_empty() && !t.starts_with('#')
}

impl<'a> Lines<'a> {
    fn new(text: &'a str) -> Self {
        Lines {
            lines: text.lines().enumerate().peekable(),
            last: 0,
            left: text.lines().filter(|l| is_data(l)).count(),
        }
    }

    /// The next line that is not blank and not a `#` comment, with its 1-based number.
    fn next_data(&mut self, what: &str) -> Result<(usize, &'a str), ModelError> {
        for (i, line) in self.lines.by_ref() {
            self.last = i + 1;
            if is_data(line) {
                self.left -= 1;
                return Ok((i + 1, line.trim()));
            }
        }
        Err(ModelError::Bundler {
            line: self.last + 1,
            reason: format!("unexpected end of file, expected {what}"),
        })
    }

    /// Parses the next data line as exactly `n` numbers of type `T`.
    fn numbers<T: std::str::FromStr>(
        &mut self,
        n: usize,
        what: &str,
    ) -> Result<(usize, Vec<T>), ModelError> {
        let (line, text) = self.next_data(what)?;
        let v = parse_all::<T>(text, line, what)?;
        if v.len() != n {
            return Err(ModelError::Bundler {
                line,
                reason: format!("expected {n} numbers ({what}), found {}", v.len()),
            });
        }
        Ok((line, v))
    }
}

fn parse_all<T: std::str::FromStr>(
    text: &str,
    line: usize,
    what: &str,
) -> Result<Vec<T>, ModelError> {
    text.split_whitespace()
        .map(|tok| {
            tok.parse::<T>().map_err(|_| ModelError::Bundler {
                line,
                reason: format!("{what}: cannot parse {tok:?} as a number"),
            })
        })
        .collect()
}

fn finite3(v: &[f32], line: usize, what: &str) -> Result<Vec3, ModelError> {
    let p = Vec3::new(v[0], v[1], v[2]);
    if p.is_finite() {
        Ok(p)
    } else {
        Err(ModelError::Bundler {
            line,
            reason: format!("{what} is not finite"),
        })
    }
}

/// Parses the text of a Bundler `bundle.out` v0.3 file (no file I/O: pass the contents).
///
/// Layout: an optional `# Bundle file v0.3` header, `<num_cameras> <num_points>`, then per
/// camera `f k1 k2`, three rows of `R` and `t`, then per point its position, colour and view
/// list `n  cam key x y …`. Blank lines and `#` comments are skipped. Errors name the 1-based
/// line. A header naming another version is rejected.
///
/// Every count is checked against what the text can hold before anything is allocated for
/// it: the camera and point counts against the data lines left (5 a camera, 3 a point), a
/// view count against the numbers on its line (4 a view); an error names the count.
pub fn parse_bundle_out(text: &str) -> Result<Bundle, ModelError> {
    if let Some(first) = text.lines().next() {
        let f = first.trim();
        if f.starts_with('#')
            && f.to_ascii_lowercase().contains("bundle file")
            && !f.contains("v0.3")
        {
            return Err(ModelError::Bundler {
                line: 1,
                reason: format!("unsupported version header {f:?} (expected v0.3)"),
            });
        }
    }
    let mut r = Lines::new(text);
    let (line, counts) = r.numbers::<u64>(2, "<num_cameras> <num_points>")?;
    // Each camera takes 5 data lines and each point 3: counts the rest of the text cannot
    // hold are refused here, before anything is allocated for them.
    let (nc, np) = (counts[0], counts[1]);
    let (need_c, need_p) = (nc.saturating_mul(5), np.saturating_mul(3));
    let left = r.left as u64;
    if need_c.saturating_add(need_p) > left {
        let field = if need_c > left {
            "num_cameras"
        } else if need_p > left {
            "num_points"
        } else {
            "num_cameras + num_points"
        };
        return Err(ModelError::Bundler {
            line,
            reason: format!(
                "{field}: {nc} cameras and {np} points need {} more lines (5 a camera, 3 a \
                 point), the file has {left}",
                need_c.saturating_add(need_p)
            ),
        });
    }
    // Both within the data lines, so within usize.
    let (nc, np) = (nc as usize, np as usize);
    let mut cameras = Vec::with_capacity(nc);
    for c in 0..nc {
        let (line, fk) = r.numbers::<f32>(3, &format!("camera {c}: f k1 k2"))?;
        if !fk.iter().all(|v| v.is_finite()) {
            return Err(ModelError::Bundler {
                line,
                reason: format!("camera {c}: f k1 k2 not finite"),
            });
        }
        let mut rows = [Vec3::ZERO; 3];
        for (k, row) in rows.iter_mut().enumerate() {
            let (line, v) = r.numbers::<f32>(3, &format!("camera {c}: rotation row {k}"))?;
            *row = finite3(&v, line, "rotation row")?;
        }
        let (line, v) = r.numbers::<f32>(3, &format!("camera {c}: translation"))?;
        let t = finite3(&v, line, "translation")?;
        let rotation = Mat3::from_cols(rows[0], rows[1], rows[2]).transpose();
        let cam = BundlerCamera {
            focal: fk[0],
            radial: [fk[1], fk[2]],
            rotation,
            translation: t,
        };
        if cam.is_registered() {
            let e = rotation.transpose() * rotation - Mat3::IDENTITY;
            let err = e.to_cols_array().iter().fold(0.0f32, |m, v| m.max(v.abs()));
            if err > 1e-3 || rotation.determinant() <= 0.0 {
                return Err(ModelError::Bundler {
                    line: line.saturating_sub(3),
                    reason: format!("camera {c}: R is not a rotation (|RᵀR − I|∞ = {err:e})"),
                });
            }
        }
        cameras.push(cam);
    }
    let mut points = Vec::with_capacity(np);
    for p in 0..np {
        let (line, v) = r.numbers::<f32>(3, &format!("point {p}: position"))?;
        let position = finite3(&v, line, "point position")?;
        let (_, c) = r.numbers::<u8>(3, &format!("point {p}: colour"))?;
        let (line, vl) = r.next_data(&format!("point {p}: view list"))?;
        let toks: Vec<&str> = vl.split_whitespace().collect();
        let n: usize =
            toks.first()
                .and_then(|t| t.parse().ok())
                .ok_or_else(|| ModelError::Bundler {
                    line,
                    reason: format!("point {p}: view list must start with the view count"),
                })?;
        // 4 numbers a view after the count: a count the line cannot hold is refused before
        // anything is allocated for it (and before `1 + 4·n` could overflow).
        let after = toks.len() - 1;
        if n > after / 4 || after != 4 * n {
            return Err(ModelError::Bundler {
                line,
                reason: format!(
                    "point {p}: view count {n}: the line has {after} numbers after it, 4 a view"
                ),
            });
        }
        let mut views = Vec::with_capacity(n);
        for k in 0..n {
            let bad = |tok: &str| ModelError::Bundler {
                line,
                reason: format!("point {p}: view {k}: cannot parse {tok:?}"),
            };
            let t = &toks[1 + 4 * k..5 + 4 * k];
            let cam: u32 = t[0].parse().map_err(|_| bad(t[0]))?;
            let key: u32 = t[1].parse().map_err(|_| bad(t[1]))?;
            let x: f32 = t[2].parse().map_err(|_| bad(t[2]))?;
            let y: f32 = t[3].parse().map_err(|_| bad(t[3]))?;
            if cam as usize >= nc {
                return Err(ModelError::Bundler {
                    line,
                    reason: format!("point {p}: view {k} names camera {cam} of {nc}"),
                });
            }
            views.push((cam, key, x, y));
        }
        points.push(BundlerPoint {
            position,
            color: [c[0], c[1], c[2]],
            views,
        });
    }
    if let Ok((line, _)) = r.next_data("") {
        return Err(ModelError::Bundler {
            line,
            reason: "unexpected data after the last point".into(),
        });
    }
    Ok(Bundle { cameras, points })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Eq. 2 golden: P_s = (0,0,0), P_e = (1,0,0), n = 20 → P_k = (k/20, 0, 0): 5 cm apart.
    #[test]
    fn golden_eq2_stage_positions() {
        let p = stage_positions(Vec3::ZERO, Vec3::X, 20);
        assert_eq!(p.len(), 20);
        assert_eq!(p[0], Vec3::ZERO);
        assert!((p[1].x - 0.05).abs() < 1e-7);
        assert!((p[19].x - 0.95).abs() < 1e-6);
        for w in p.windows(2) {
            assert!(((w[1] - w[0]).length() - 0.05).abs() < 1e-6);
        }
        // Start (1, 2, 3), end (1, 6, 3), n = 4: (1,2,3), (1,3,3), (1,4,3), (1,5,3).
        let q = stage_positions(Vec3::new(1.0, 2.0, 3.0), Vec3::new(1.0, 6.0, 3.0), 4);
        assert_eq!(q[3], Vec3::new(1.0, 5.0, 3.0));
        assert!(stage_positions(Vec3::ZERO, Vec3::X, 0).is_empty());
        assert_eq!(stage_positions(Vec3::ONE, Vec3::X, 1), vec![Vec3::ONE]);
    }

    /// Eq. 3 golden, by hand: R₁ = rotation by 90° about Z, T₁ = (1, 0, 0); R₂ = I,
    /// T₂ = (0, 2, 0). R₁⁻¹ = rot(−90°) maps (x, y, z) ↦ (y, −x, z), so
    /// R₁⁻¹T₂ − R₁⁻¹T₁ = (2, 0, 0) − (0, −1, 0) = (2, 1, 0) and R = R₁⁻¹.
    #[test]
    fn golden_eq3_composition() {
        let r1 = Mat3::from_rotation_z(std::f32::consts::FRAC_PI_2);
        let m1 = RigidTransform {
            rotation: r1,
            translation: Vec3::new(1.0, 0.0, 0.0),
        };
        let m2 = RigidTransform {
            rotation: Mat3::IDENTITY,
            translation: Vec3::new(0.0, 2.0, 0.0),
        };
        let m = compose_eq3(&m1, &m2).unwrap();
        assert!((m.translation - Vec3::new(2.0, 1.0, 0.0)).length() < 1e-6);
        assert!((m.rotation * Vec3::X - -Vec3::Y).length() < 1e-6);
        // Same through 4 × 4 matrices: M₁⁻¹ · M₂.
        let mm = m1.to_mat4().inverse() * m2.to_mat4();
        assert!(mm.abs_diff_eq(m.to_mat4(), 1e-6));
        let singular = RigidTransform {
            rotation: Mat3::ZERO,
            translation: Vec3::ZERO,
        };
        assert!(matches!(
            compose_eq3(&singular, &m2),
            Err(ModelError::Singular { .. })
        ));
        assert_eq!(RigidTransform::from_mat4(m.to_mat4()).unwrap(), m);
    }

    #[test]
    fn pose_directions_and_validation() {
        let p = Pose {
            position: Vec3::ONE,
            rotation: Mat3::from_rotation_z(0.3),
        };
        p.validate().unwrap();
        let d = Vec3::new(0.2, -0.5, 0.8);
        assert!((p.dir_to_probe(p.dir_to_world(d)) - d).length() < 1e-6);
        let bad = Pose {
            position: Vec3::ZERO,
            rotation: Mat3::from_diagonal(Vec3::new(1.0, 1.0, -1.0)),
        };
        assert!(bad.validate().is_err());
    }

    const BUNDLE: &str = "# Bundle file v0.3
3 2
500 -0.1 0.01
1 0 0
0 1 0
0 0 1
0 0 -2
0 0 0
0 0 0
0 0 0
0 0 0
0 0 0
600 0 0
0 -1 0
1 0 0
0 0 1
1 2 3
0.5 0.25 -1
255 128 0
2 0 7 10.5 -3.25 2 9 1 2
1 1 1
10 20 30
0
";

    #[test]
    fn bundler_parse_and_conventions() {
        let b = parse_bundle_out(BUNDLE).unwrap();
        assert_eq!(b.cameras.len(), 3);
        assert_eq!(b.points.len(), 2);
        let c0 = b.cameras[0];
        assert_eq!(c0.focal, 500.0);
        assert_eq!(c0.radial, [-0.1, 0.01]);
        // R = I, t = (0, 0, −2): centre = −Rᵀt = (0, 0, 2).
        assert_eq!(c0.center(), Vec3::new(0.0, 0.0, 2.0));
        // Looking down −Z: probe forward (+X) is world −Z for R = I.
        let pose = c0.probe_pose();
        assert!((pose.dir_to_world(Vec3::X) - -Vec3::Z).length() < 1e-6);
        assert!((pose.dir_to_world(Vec3::Z) - Vec3::Y).length() < 1e-6);
        pose.validate().unwrap();
        assert!(!b.cameras[1].is_registered());
        // Camera 2: rows of R are (0,−1,0), (1,0,0), (0,0,1): R·X = (0, 1, 0).
        let c2 = b.cameras[2];
        assert_eq!(c2.rotation * Vec3::X, Vec3::Y);
        assert!((c2.camera_to_world().transform_point(Vec3::ZERO) - c2.center()).length() < 1e-6);
        assert!((c2.rotation * c2.center() + c2.translation).length() < 1e-6);
        assert_eq!(b.points[0].color, [255, 128, 0]);
        assert_eq!(
            b.points[0].views,
            vec![(0, 7, 10.5, -3.25), (2, 9, 1.0, 2.0)]
        );
        assert!(b.points[1].views.is_empty());
    }

    #[test]
    fn bundler_errors_name_lines() {
        let bad = BUNDLE.replace("0 0 -2", "0 zero -2");
        let e = parse_bundle_out(&bad).unwrap_err();
        assert!(matches!(e, ModelError::Bundler { line: 7, .. }), "{e}");
        let truncated: String = BUNDLE.lines().take(9).collect::<Vec<_>>().join("\n");
        let e = parse_bundle_out(&truncated).unwrap_err();
        assert!(matches!(e, ModelError::Bundler { .. }), "{e}");
        let bad = BUNDLE.replace("2 0 7 10.5 -3.25 2 9 1 2", "2 0 7 10.5 -3.25");
        assert!(matches!(
            parse_bundle_out(&bad),
            Err(ModelError::Bundler { line: 20, .. })
        ));
        let bad = BUNDLE.replace("2 0 7 10.5 -3.25 2 9 1 2", "1 5 7 10.5 -3.25");
        assert!(parse_bundle_out(&bad).is_err(), "camera index out of range");
        let bad = BUNDLE.replace("0 -1 0\n1 0 0", "0 -2 0\n1 0 0");
        assert!(matches!(
            parse_bundle_out(&bad),
            Err(ModelError::Bundler { line: 14, .. })
        ));
        assert!(parse_bundle_out("# Bundle file v0.2\n0 0\n").is_err());
        assert!(parse_bundle_out("").is_err());
        assert_eq!(parse_bundle_out("0 0\n").unwrap(), Bundle::default());
        assert!(parse_bundle_out("0 0\n1 2 3\n").is_err());
    }

    /// A header claiming more cameras or points than the rest of the text can hold is an
    /// error naming the count, at the header line, before anything is allocated for them (the
    /// old parser reserved up to 64 Ki cameras and 1 Mi points first, then ran out of lines).
    #[test]
    fn bundler_counts_beyond_the_text_are_refused_at_the_header() {
        let pad = |head: &str| {
            let mut t = format!("# Bundle file v0.3\n{head}\n");
            while t.len() < 100 {
                t.push_str("# padding\n");
            }
            t
        };
        for (head, field) in [
            ("4294967295 0", "num_cameras: 4294967295 cameras"),
            (
                "0 4294967295",
                "num_points: 0 cameras and 4294967295 points",
            ),
            ("18446744073709551615 18446744073709551615", "num_cameras"),
        ] {
            let text = pad(head);
            assert!(text.len() <= 110);
            match parse_bundle_out(&text) {
                Err(ModelError::Bundler { line: 2, reason }) => {
                    assert!(reason.starts_with(field), "{head}: {reason}");
                    assert!(reason.contains("the file has 0"), "{head}: {reason}");
                }
                other => panic!("{head}: expected an error at line 2, got {other:?}"),
            }
        }
        // One camera and one point need 8 lines; 7 are there.
        let short: String = BUNDLE
            .replace("3 2", "1 1")
            .lines()
            .take(9)
            .collect::<Vec<_>>()
            .join("\n");
        let e = parse_bundle_out(&short).unwrap_err().to_string();
        assert!(
            e.starts_with("bundle.out line 2: num_cameras + num_points"),
            "{e}"
        );
    }

    /// A view count whose `1 + 4·n` overflows is an error naming the point and the count (the
    /// old parser overflowed, and in a release build then asked `Vec::with_capacity` for
    /// 2^62 views).
    #[test]
    fn bundler_view_count_beyond_the_line_is_refused() {
        for n in ["4611686018427387904", "18446744073709551615", "3"] {
            let text = format!("0 1\n1 2 3\n255 0 0\n{n} 0 0 1.5 2.5\n");
            match parse_bundle_out(&text) {
                Err(ModelError::Bundler { line: 4, reason }) => assert_eq!(
                    reason,
                    format!("point 0: view count {n}: the line has 4 numbers after it, 4 a view")
                ),
                other => panic!("{n}: expected an error at line 4, got {other:?}"),
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]
        /// Eq. 3 equals the 4 × 4 product M₁⁻¹ · M₂ on random rigid transforms, and the probe
        /// pose it gives is a rotation.
        #[test]
        fn prop_eq3_matches_matrix_product(
            a in (-3.2f32..3.2, -1.5f32..1.5, -3.2f32..3.2), ta in (-50.0f32..50.0, -50.0f32..50.0, -50.0f32..50.0),
            b in (-3.2f32..3.2, -1.5f32..1.5, -3.2f32..3.2), tb in (-50.0f32..50.0, -50.0f32..50.0, -50.0f32..50.0),
        ) {
            let m1 = RigidTransform {
                rotation: Mat3::from_euler(glam::EulerRot::ZYX, a.0, a.1, a.2),
                translation: Vec3::new(ta.0, ta.1, ta.2),
            };
            let m2 = RigidTransform {
                rotation: Mat3::from_euler(glam::EulerRot::ZYX, b.0, b.1, b.2),
                translation: Vec3::new(tb.0, tb.1, tb.2),
            };
            let m = compose_eq3(&m1, &m2).unwrap();
            let mm = m1.to_mat4().inverse() * m2.to_mat4();
            prop_assert!(mm.abs_diff_eq(m.to_mat4(), 1e-3), "{:?} vs {:?}", mm, m.to_mat4());
            prop_assert!(Pose::from(m).validate().is_ok());
        }

        /// Arbitrary text never panics the Bundler parser.
        #[test]
        fn prop_bundler_never_panics(text in "\\PC{0,200}") {
            let _ = parse_bundle_out(&text);
        }

        /// Corrupting one token of a valid file gives an error or a parse, never a panic, and
        /// errors carry a line number inside the file.
        #[test]
        fn prop_bundler_corrupted_token(k in 0usize..80, junk in "[-a-z0-9.eE+]{0,6}") {
            let mut toks: Vec<String> = BUNDLE.split(' ').map(str::to_string).collect();
            let i = k % toks.len();
            toks[i] = junk;
            let text = toks.join(" ");
            if let Err(ModelError::Bundler { line, .. }) = parse_bundle_out(&text) {
                prop_assert!(line >= 1 && line <= text.lines().count() + 1);
            }
        }
    }
}
