//! The capture sidecar (`format-spec/sidecar.md`): one JSON file per output set describing
//! every image of the set — where it was taken, how, and how noisy the simulator thinks it
//! is — so a comparison can tell reconstruction error from Monte Carlo noise.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::limits::{Cap, RGB_F32_BYTES};
use crate::{IoError, Limits, Result};

/// The `format` value of a sidecar.
pub const SIDECAR_FORMAT: &str = "sslf-capture-sidecar";
/// The sidecar version this crate writes.
pub const SIDECAR_VERSION: u32 = 1;
/// File name of the sidecar inside each output folder.
pub const SIDECAR_FILE: &str = "sidecar.json";

/// How a set's images map pixels to directions: a probe projection (conventions.md §4), a
/// pinhole camera (`perspective`: object views) or a light slab's camera (`light-slab`).
/// Stored as its name; an unknown name is refused as the sidecar is read, listing the names.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum ImageProjection {
    /// A probe projection.
    Probe(sslf_model::Projection),
    /// A pinhole camera.
    Perspective,
    /// A light slab's camera through its st plane.
    LightSlab,
}

impl ImageProjection {
    /// The sidecar's name for it.
    pub fn name(self) -> &'static str {
        match self {
            ImageProjection::Probe(p) => p.name(),
            ImageProjection::Perspective => "perspective",
            ImageProjection::LightSlab => "light-slab",
        }
    }
}

impl TryFrom<String> for ImageProjection {
    type Error = String;
    fn try_from(name: String) -> std::result::Result<Self, String> {
        match name.as_str() {
            "perspective" => Ok(ImageProjection::Perspective),
            "light-slab" => Ok(ImageProjection::LightSlab),
            other => sslf_model::Projection::from_name(other)
                .map(ImageProjection::Probe)
                .ok_or_else(|| {
                    format!(
                        "unknown projection {other:?}: one of angular-map, angular-map-debevec, \
                         lat-long, mirror-ball, perspective, light-slab"
                    )
                }),
        }
    }
}

impl From<ImageProjection> for String {
    fn from(p: ImageProjection) -> String {
        p.name().to_string()
    }
}

/// What an output set holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OutputKind {
    /// HDR probe panoramas of the stage groups (converter input).
    Probes,
    /// HDR probe panoramas at held-out positions (scoring only; never converter input).
    HeldOutProbes,
    /// 8-bit exposure brackets of some stage probes.
    Brackets,
    /// A Levoy–Hanrahan light slab.
    LightSlab,
    /// An ILF plane of probes.
    IlfPlane,
    /// Ground truth of a virtual object: direct, indirect and both.
    ObjectView,
}

/// Which light transport the simulator computed, and why.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EffectsRecord {
    /// Emission seen directly (area lights, the sun disc, the environment).
    pub emission: bool,
    /// Direct light from area lights, with shadow rays.
    pub area_lights: bool,
    /// Direct light from the sun, with shadow rays.
    pub sun: bool,
    /// Environment lookups on rays leaving the scene.
    pub environment: bool,
    /// Largest number of diffuse reflections along a path (1 = direct lighting only).
    pub bounces: u32,
    /// One line per decision, in words.
    pub reasons: Vec<String>,
}

/// One image of an output set.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ImageRecord {
    /// File name, relative to the sidecar's folder.
    pub file: String,
    /// Centre of projection in world coordinates (scene units).
    pub position: [f32; 3],
    /// World-from-camera rotation, row-major 3 × 3 (probe frame of conventions.md §2; for
    /// perspective and slab cameras, columns are right, up and backward (−view)).
    pub rotation: [f32; 9],
    /// Stage group name (probes and brackets).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub group: Option<String>,
    /// Index within the group, the held-out set or the slab/plane grid (row-major `v·n_u + u`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub index: Option<u32>,
    /// Grid cell `[u, v]` (slabs and ILF planes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grid: Option<[u32; 2]>,
    /// Exposure time in seconds (brackets).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exposure_time: Option<f32>,
    /// The HDR image a bracket was made from, relative to the sidecar's folder.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// `"direct"`, `"indirect"`, `"both"` or `"plate"` (object views).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub component: Option<String>,
    /// The simulator's noise estimate: RMS over valid pixels and channels of the standard
    /// error of the pixel mean (radiance units; 0 for brackets).
    pub noise_rms: f32,
    /// Mean radiance over valid pixels, per channel.
    pub mean: [f32; 3],
}

/// Camera-response parameters of brackets: `z = round(255 · min(1, gain·t·L)^(1/gamma))`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResponseRecord {
    /// Gamma of the response.
    pub gamma: f32,
    /// Gain (exposure scale) of the response.
    pub gain: f32,
}

/// Geometry of a light slab (as in the scene file's `SlabSpec`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SlabRecord {
    /// Corner of the uv rectangle.
    pub uv_origin: [f32; 3],
    /// uv edge along u.
    pub uv_u: [f32; 3],
    /// uv edge along v.
    pub uv_v: [f32; 3],
    /// Cameras along u and v.
    pub n: [u32; 2],
    /// Corner of the st rectangle.
    pub st_origin: [f32; 3],
    /// st edge along s (image columns).
    pub st_s: [f32; 3],
    /// st edge along t (image rows, bottom to top).
    pub st_t: [f32; 3],
}

/// A perspective camera (object views).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraRecord {
    /// Vertical field of view in degrees.
    pub vfov_deg: f32,
    /// Point the camera looks at.
    pub look_at: [f32; 3],
}

/// A virtual object of an object view.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectRecord {
    /// Mesh path as given in the scene file.
    pub path: String,
    /// World-space axis-aligned bounds after placement: `[min, max]`.
    pub bounds: [[f32; 3]; 2],
    /// Diffuse albedo.
    pub albedo: [f32; 3],
    /// The glossy lobe over it, if any (scene.md, object views).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub glossy: Option<crate::scene::Glossy>,
    /// A perfect mirror's reflectance, if the object is one (scene.md, object views).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mirror: Option<[f32; 3]>,
    /// Triangles.
    pub triangles: u32,
}

/// A sidecar: everything about one output set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sidecar {
    /// Always `"sslf-capture-sidecar"`.
    pub format: String,
    /// Always 1.
    pub version: u32,
    /// What the set holds.
    pub kind: OutputKind,
    /// Name of the set (group set, slab, plane or view name).
    pub name: String,
    /// The scene file the set was rendered from, as given to the simulator.
    pub scene: String,
    /// Length unit of positions.
    pub units: String,
    /// Seed of the random streams.
    pub seed: u64,
    /// Samples per pixel.
    pub spp: u32,
    /// The light transport simulated.
    pub effects: EffectsRecord,
    /// How the images map pixels to directions.
    pub projection: ImageProjection,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Missing-cone half-angle around probe −Z in radians (0 = none).
    pub missing_cone: f32,
    /// The images.
    pub images: Vec<ImageRecord>,
    /// Camera response (brackets).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub response: Option<ResponseRecord>,
    /// Slab geometry (light slabs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slab: Option<SlabRecord>,
    /// Camera (object views).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<CameraRecord>,
    /// The virtual objects (object views), in the scene file's order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub objects: Vec<ObjectRecord>,
}

impl Sidecar {
    /// Writes the sidecar as pretty JSON, atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        crate::write_json_atomic(path, self)
    }

    /// Reads a sidecar, checking its format and version, within [`Limits::default()`]; see
    /// [`read_with`](Self::read_with).
    pub fn read(path: &Path) -> Result<Sidecar> {
        Self::read_with(path, &Limits::default())
    }

    /// [`read`](Self::read) within `limits`: the file within [`Limits::max_text_bytes`],
    /// `width × height` within [`Limits::max_pixels`], and the number of images within
    /// [`Limits::max_count`].
    pub fn read_with(path: &Path, limits: &Limits) -> Result<Sidecar> {
        let s: Sidecar = crate::atomic::read_json(path, limits)?;
        if s.format != SIDECAR_FORMAT || s.version != SIDECAR_VERSION {
            return Err(IoError::invalid(
                path,
                format!("not an {SIDECAR_FORMAT} version {SIDECAR_VERSION} file"),
            ));
        }
        limits.check(
            path,
            Cap::Pixels,
            format_args!("width × height ({} × {})", s.width, s.height),
            u64::from(s.width) * u64::from(s.height),
        )?;
        limits.check(path, Cap::Count, "images", s.images.len() as u64)?;
        Ok(s)
    }
}

impl ImageRecord {
    /// The image's pose: `position` and the world-from-camera `rotation` (stored row-major).
    pub fn pose(&self) -> sslf_model::Pose {
        let r = self.rotation;
        sslf_model::Pose {
            position: glam::Vec3::from_array(self.position),
            rotation: sslf_model::pose::mat3_from_row_major(&r),
        }
    }
}

/// Reads the sidecar of an output folder and every HDR image it lists (EXR or Radiance
/// `.hdr`), in sidecar order: what a converter needs to load a probe set. Sets of 8-bit
/// images (brackets) are an error: read those with [`crate::ldr::read_ppm`]. Within
/// [`Limits::default()`]; see [`read_image_set_with`].
pub fn read_image_set(dir: &Path) -> Result<(Sidecar, Vec<sslf_model::HdrImage>)> {
    read_image_set_with(dir, &Limits::default())
}

/// [`read_image_set`] within `limits`: the sidecar is read with [`Sidecar::read_with`], and
/// the whole set (images × width × height as `f32` RGB) must be within
/// [`Limits::max_alloc_bytes`] before the first image is read; each image is read within
/// the budget the ones before it left.
pub fn read_image_set_with(
    dir: &Path,
    limits: &Limits,
) -> Result<(Sidecar, Vec<sslf_model::HdrImage>)> {
    let sidecar = dir.join(SIDECAR_FILE);
    let sc = Sidecar::read_with(&sidecar, limits)?;
    if sc.kind == OutputKind::Brackets {
        return Err(IoError::invalid(
            dir,
            "a bracket set holds 8-bit images, not HDR",
        ));
    }
    let image_bytes = u64::from(sc.width) * u64::from(sc.height) * RGB_F32_BYTES;
    let n = sc.images.len() as u64;
    limits.check(
        &sidecar,
        Cap::AllocBytes,
        format_args!(
            "images × width × height ({n} × {} × {}) as f32 RGB",
            sc.width, sc.height
        ),
        n.saturating_mul(image_bytes),
    )?;
    let mut images = Vec::with_capacity(sc.images.len());
    for (k, rec) in sc.images.iter().enumerate() {
        let path = dir.join(&rec.file);
        let held = (k as u64) * image_bytes;
        let img = crate::hdr::read_hdr_image_with(&path, &limits.less(0, 0, held))?;
        if img.width != sc.width || img.height != sc.height {
            return Err(IoError::invalid(
                &path,
                format!(
                    "{}x{} image in a {}x{} set",
                    img.width, img.height, sc.width, sc.height
                ),
            ));
        }
        images.push(img);
    }
    Ok((sc, images))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sidecar_roundtrips_and_checks_its_format() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(SIDECAR_FILE);
        let mut s = Sidecar {
            format: SIDECAR_FORMAT.into(),
            version: SIDECAR_VERSION,
            kind: OutputKind::HeldOutProbes,
            name: "held-out".into(),
            scene: "scene.json".into(),
            units: "m".into(),
            seed: 7,
            spp: 16,
            effects: EffectsRecord::default(),
            projection: ImageProjection::Probe(sslf_model::Projection::LatLong),
            width: 64,
            height: 32,
            missing_cone: 0.35,
            images: vec![ImageRecord {
                file: "held_00.exr".into(),
                position: [1.0, 2.0, 3.0],
                rotation: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                noise_rms: 0.01,
                ..Default::default()
            }],
            response: None,
            slab: None,
            camera: None,
            objects: Vec::new(),
        };
        s.write(&p).unwrap();
        let img = sslf_model::HdrImage::new(64, 32);
        crate::hdr::write_exr_image(&dir.path().join("held_00.exr"), &img).unwrap();
        let (back, images) = read_image_set(dir.path()).unwrap();
        assert_eq!(back, s);
        assert_eq!(images, vec![img]);
        assert_eq!(s.images[0].pose().rotation, glam::Mat3::IDENTITY);
        // Row-major Rz(90°) = [[0, −1, 0], [1, 0, 0], [0, 0, 1]] turns probe +X to world +Y.
        let turned = ImageRecord {
            rotation: [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            ..Default::default()
        };
        assert_eq!(turned.pose().dir_to_world(glam::Vec3::X), glam::Vec3::Y);
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.contains("\"kind\": \"held-out-probes\""));
        assert!(
            !text.contains("exposure_time"),
            "absent options are left out"
        );
        assert_eq!(Sidecar::read(&p).unwrap(), s);
        s.format = "other".into();
        s.write(&p).unwrap();
        assert!(Sidecar::read(&p).is_err());
    }
}
