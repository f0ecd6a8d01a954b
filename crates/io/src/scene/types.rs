//! The structures of a scene file as serde reads and writes them, with their defaults.

use std::collections::BTreeMap;

use glam::{Mat4, Quat, Vec3};
use serde::{Deserialize, Serialize};

use super::SUN_ANGULAR_RADIUS;
use crate::mesh::UpAxis;

fn default_units() -> String {
    "m".into()
}
fn default_up() -> String {
    "+z".into()
}
fn one() -> f32 {
    1.0
}
fn default_projection() -> sslf_model::Projection {
    sslf_model::Projection::LatLong
}
fn default_sun_radius() -> f32 {
    SUN_ANGULAR_RADIUS
}
fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

/// A whole scene file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Always `"sslf-scene"`.
    pub format: String,
    /// Always 1 for this version.
    pub version: u32,
    /// Length unit of every position in the file and the meshes (default `"m"`).
    #[serde(default = "default_units")]
    pub units: String,
    /// Up axis of the world: must be `"+z"` (conventions.md §1).
    #[serde(default = "default_up")]
    pub up: String,
    /// The meshes making up the scene, concatenated.
    pub meshes: Vec<MeshRef>,
    /// Materials by name; triangles find theirs by group name (see [`crate::mesh`]).
    #[serde(default)]
    pub materials: BTreeMap<String, Material>,
    /// Material of triangles whose group names no entry of `materials`; without it such a
    /// triangle is an error.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub default_material: Option<Material>,
    /// A distant disc light (the sun), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sun: Option<Sun>,
    /// A distant environment (sky) seen through openings, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub environment: Option<Environment>,
    /// Sampling and accuracy defaults for renderers.
    #[serde(default)]
    pub render: RenderDefaults,
    /// What a capture of this scene renders, if this file carries a capture plan.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub capture: Option<CaptureSpec>,
}

/// One mesh file and where it goes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshRef {
    /// Path of the `.obj`, `.gltf` or `.glb` file, relative to the scene file.
    pub path: String,
    /// Up axis of the file; default `+z` for OBJ and `+y` for glTF (glTF is +Y up).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub up: Option<UpAxis>,
    /// Placement applied after the up-axis rotation.
    #[serde(default, skip_serializing_if = "is_default")]
    pub transform: Transform,
    /// Material name for every triangle of this mesh, overriding its groups.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<String>,
}

/// A similarity placement: `p ↦ translate + Rz(rotate_z_deg) · (scale · p)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Transform {
    /// Uniform scale (> 0), default 1.
    #[serde(default = "one")]
    pub scale: f32,
    /// Rotation about world +Z in degrees, counter-clockwise seen from above, default 0.
    #[serde(default)]
    pub rotate_z_deg: f32,
    /// Translation in scene units, default 0.
    #[serde(default)]
    pub translate: [f32; 3],
}

impl Default for Transform {
    fn default() -> Self {
        Self {
            scale: 1.0,
            rotate_z_deg: 0.0,
            translate: [0.0; 3],
        }
    }
}

impl Transform {
    /// The affine map as a matrix.
    pub fn matrix(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(
            Vec3::splat(self.scale),
            Quat::from_rotation_z(self.rotate_z_deg.to_radians()),
            Vec3::from_array(self.translate),
        )
    }
}

/// A Lambertian material, optionally emitting (an area light).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Diffuse reflectance per channel, each in [0, 1).
    pub albedo: [f32; 3],
    /// Emitted radiance (W·sr⁻¹·m⁻² in linear RGB), uniform over the front hemisphere of
    /// each triangle; default 0.
    #[serde(default, skip_serializing_if = "is_default")]
    pub emission: [f32; 3],
}

/// The sun: a uniform disc of the given angular radius, infinitely far.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sun {
    /// World direction *towards* the sun (need not be unit length).
    pub direction: [f32; 3],
    /// Radiance of the disc (W·sr⁻¹·m⁻²); the irradiance on a surface facing it squarely is
    /// `π sin²(angular_radius) · radiance`.
    pub radiance: [f32; 3],
    /// Angular radius in radians, in (0, 0.5]; default 0.004653 (the real sun).
    #[serde(default = "default_sun_radius")]
    pub angular_radius: f32,
}

/// A distant environment map seen along rays that leave the scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Environment {
    /// Image file (`.exr`, or Radiance `.hdr`), relative to the scene file.
    pub path: String,
    /// Projection of the image, a conventions.md §4 name; default `"lat-long"`. The map's
    /// frame is a probe frame (+Z up, +X forward).
    #[serde(default = "default_projection")]
    pub projection: sslf_model::Projection,
    /// Factor applied to the stored values, default 1.
    #[serde(default = "one")]
    pub scale: f32,
    /// Rotation of the map about world +Z in degrees: the map's forward (+X) is turned to
    /// azimuth `rotate_z_deg`; default 0.
    #[serde(default)]
    pub rotate_z_deg: f32,
    /// Largest value kept per channel after scaling (removes a sun painted into the map
    /// when the scene models the sun separately); default none. Negative stored values
    /// (from lossy codecs) are always clamped to 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clamp: Option<f32>,
}

fn default_tolerance() -> f32 {
    0.05
}
fn default_max_bounces() -> u32 {
    16
}
fn default_spp() -> u32 {
    16
}

/// Renderer defaults: sampling and the accuracy that decides which effects are simulated.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderDefaults {
    /// Relative tolerance in (0, 1): an interreflection bounce whose bound on its
    /// contribution, relative to the bound on direct lighting, is below this is not traced.
    #[serde(default = "default_tolerance")]
    pub tolerance: f32,
    /// Hard cap on the number of diffuse reflections along a path.
    #[serde(default = "default_max_bounces")]
    pub max_bounces: u32,
    /// Samples per pixel.
    #[serde(default = "default_spp")]
    pub spp: u32,
    /// Seed of every random stream.
    #[serde(default)]
    pub seed: u64,
}

impl Default for RenderDefaults {
    fn default() -> Self {
        Self {
            tolerance: default_tolerance(),
            max_bounces: default_max_bounces(),
            spp: default_spp(),
            seed: 0,
        }
    }
}

fn default_width() -> u32 {
    64
}
fn default_height() -> u32 {
    32
}
fn default_count() -> u32 {
    20
}

/// Image format of probe panoramas.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeFormat {
    /// A conventions.md §4 name: `"angular-map"` (Eq. 1), `"angular-map-debevec"`,
    /// `"lat-long"` or `"mirror-ball"`; default lat-long.
    #[serde(default = "default_projection")]
    pub projection: sslf_model::Projection,
    /// Width in pixels, default 64.
    #[serde(default = "default_width")]
    pub width: u32,
    /// Height in pixels, default 32.
    #[serde(default = "default_height")]
    pub height: u32,
    /// Half-angle of the missing cone around probe −Z in degrees (0 = none), default 0.
    #[serde(default)]
    pub missing_cone_deg: f32,
}

impl Default for ProbeFormat {
    fn default() -> Self {
        Self {
            projection: default_projection(),
            width: default_width(),
            height: default_height(),
            missing_cone_deg: 0.0,
        }
    }
}

/// A group of probes on a translation stage (the paper's Eq. 2):
/// `P_k = start + k/count · (end − start)`, k = 0 … count − 1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageGroup {
    /// Name, used in file names (letters, digits, `-`, `_`).
    pub name: String,
    /// Stage start position.
    pub start: [f32; 3],
    /// Stage end position (one step past the last probe).
    pub end: [f32; 3],
    /// Number of probes, default 20.
    #[serde(default = "default_count")]
    pub count: u32,
    /// Probe heading: the probe's +X is world azimuth `yaw_deg` (rotation about +Z).
    #[serde(default)]
    pub yaw_deg: f32,
}

fn default_exposures() -> Vec<f32> {
    (0..8).map(|k| 256f32.powf(k as f32 / 7.0 - 1.0)).collect()
}
fn default_gamma() -> f32 {
    2.2
}

/// Exposure brackets of some probes: 8-bit images through a camera response.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BracketSpec {
    /// Probes to bracket, as `"group:index"`; `"held-out:index"` is not allowed.
    pub probes: Vec<String>,
    /// Exposure times in seconds, default 8 times from 1/256 s to 1 s, evenly spaced in log.
    #[serde(default = "default_exposures")]
    pub exposures: Vec<f32>,
    /// Response `z = round(255 · min(1, gain · t · L)^(1/gamma))`: gamma, default 2.2.
    #[serde(default = "default_gamma")]
    pub gamma: f32,
    /// Response gain (sensor sensitivity), default 1.
    #[serde(default = "one")]
    pub gain: f32,
}

/// A Levoy–Hanrahan light slab: pinhole cameras on a grid of the uv plane, each imaging the
/// st rectangle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlabSpec {
    /// Name, used as the output folder.
    pub name: String,
    /// Corner of the uv rectangle.
    pub uv_origin: [f32; 3],
    /// uv rectangle edge along u.
    pub uv_u: [f32; 3],
    /// uv rectangle edge along v.
    pub uv_v: [f32; 3],
    /// Cameras along u (≥ 1); camera a sits at `uv_origin + (a + ½)/n_u · uv_u + …`.
    pub n_u: u32,
    /// Cameras along v (≥ 1).
    pub n_v: u32,
    /// Corner of the st rectangle.
    pub st_origin: [f32; 3],
    /// st rectangle edge along s (image columns, left to right).
    pub st_s: [f32; 3],
    /// st rectangle edge along t (image rows, bottom to top).
    pub st_t: [f32; 3],
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

/// An ILF plane (Unger): probes on a regular grid over a rectangle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IlfSpec {
    /// Name, used as the output folder.
    pub name: String,
    /// Corner of the rectangle.
    pub origin: [f32; 3],
    /// Edge along u.
    pub u_edge: [f32; 3],
    /// Edge along v.
    pub v_edge: [f32; 3],
    /// Probes along u (≥ 1); probe a at `origin + (a + ½)/n_u · u_edge + …`.
    pub n_u: u32,
    /// Probes along v (≥ 1).
    pub n_v: u32,
    /// Probe image format.
    #[serde(default)]
    pub probe: ProbeFormat,
}

/// Virtual objects placed in the scene and a perspective camera looking at them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectViewSpec {
    /// Name, used as the output folder.
    pub name: String,
    /// The objects (one at least), each of its own material: a bunny with a mirror and a
    /// diffuse sphere beside it, say.
    pub objects: Vec<ObjectSpec>,
    /// The camera.
    pub camera: PerspectiveCamera,
    /// Samples per pixel (default: the capture's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spp: Option<u32>,
}

/// One virtual object of an object view: a mesh, placed, of one material — Lambertian
/// `albedo` with a `glossy` lobe over it where given, or a perfect `mirror`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// The mesh and its placement.
    pub mesh: MeshRef,
    /// Diffuse albedo per channel, each in [0, 1) (default black: a mirror, a metal).
    #[serde(default)]
    pub albedo: [f32; 3],
    /// A glossy (GGX) lobe over the diffuse one, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub glossy: Option<Glossy>,
    /// A perfect mirror's reflectance per channel, each in [0, 1], instead of `albedo` and
    /// `glossy` (a chrome ball, the usual light-probe check).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mirror: Option<[f32; 3]>,
}

impl ObjectSpec {
    /// The object's reflectance, or why it is not one (values out of range, a mirror with
    /// an albedo or a lobe besides).
    pub fn surface(&self) -> Result<sslf_model::brdf::Surface, String> {
        use sslf_model::brdf::Surface;
        let albedo = glam::Vec3::from_array(self.albedo);
        let s = match (self.mirror, &self.glossy) {
            (Some(r), None) => {
                let mut s = Surface::mirror(glam::Vec3::from_array(r));
                s.albedo = albedo;
                s
            }
            (Some(_), Some(_)) => return Err("a mirror has no glossy lobe besides".into()),
            (None, Some(g)) => Surface::plastic(
                albedo,
                g.ggx().ok_or_else(|| {
                    format!(
                        "glossy roughness {} in [{}, 1], specular {:?} in [0, 1]",
                        g.roughness,
                        sslf_model::brdf::MIN_ROUGHNESS,
                        g.specular
                    )
                })?,
            ),
            (None, None) => Surface::diffuse(albedo),
        };
        s.check()?;
        Ok(s)
    }
}

/// A glossy lobe of an object (`sslf_model::brdf::Ggx`): `f = albedo/π + f_GGX`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Glossy {
    /// Perceptual roughness, in [`sslf_model::brdf::MIN_ROUGHNESS`], 1] (`α = roughness²`).
    pub roughness: f32,
    /// Reflectance at normal incidence per channel (F₀; 0.04 for plastics and paints), each in
    /// [0, 1], with `albedo + specular` below 1 in every channel.
    pub specular: [f32; 3],
}

impl Glossy {
    /// The model's lobe; `None` outside the ranges above.
    pub fn ggx(&self) -> Option<sslf_model::brdf::Ggx> {
        sslf_model::brdf::Ggx::new(self.roughness, self.specular)
    }
}

/// A pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerspectiveCamera {
    /// Centre of projection.
    pub position: [f32; 3],
    /// A point on the optical axis.
    pub look_at: [f32; 3],
    /// Up hint (default +Z).
    #[serde(default = "z_axis")]
    pub up: [f32; 3],
    /// Vertical field of view in degrees, in (0, 179).
    pub vfov_deg: f32,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

fn z_axis() -> [f32; 3] {
    [0.0, 0.0, 1.0]
}

/// What a capture renders (all optional but `groups`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaptureSpec {
    /// Image format of every stage and held-out probe.
    #[serde(default)]
    pub probes: ProbeFormat,
    /// Stage groups (the converters' input).
    pub groups: Vec<StageGroup>,
    /// Held-out probe positions, never given to converters (scoring only).
    #[serde(default)]
    pub held_out: Vec<[f32; 3]>,
    /// Exposure brackets.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub brackets: Option<BracketSpec>,
    /// Light slabs.
    #[serde(default)]
    pub slabs: Vec<SlabSpec>,
    /// ILF planes.
    #[serde(default)]
    pub ilf_planes: Vec<IlfSpec>,
    /// Ground-truth views of virtual objects.
    #[serde(default)]
    pub object_views: Vec<ObjectViewSpec>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_exposures_span_1_256_to_1_second() {
        let e = default_exposures();
        assert_eq!(e.len(), 8);
        assert!((e[0] - 1.0 / 256.0).abs() < 1e-7 && (e[7] - 1.0).abs() < 1e-6);
    }
}
