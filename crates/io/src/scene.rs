//! The scene file (`format-spec/scene.md`): geometry, materials, sun, environment, render
//! defaults and an optional capture plan, as JSON.
//!
//! [`load_scene_file`] parses and validates; [`SceneFile::load_geometry`] loads the meshes
//! and resolves every triangle's material. Paths inside the file are relative to its folder.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::{Path, PathBuf};

use glam::{Mat4, Quat, Vec3};
use serde::{Deserialize, Serialize};

use crate::limits::{Cap, RGB_F32_BYTES};
use crate::mesh::{MeshData, UpAxis, group_map, load_mesh_with};
use crate::{IoError, Limits, Result};

/// The `format` value of a scene file.
pub const SCENE_FORMAT: &str = "sslf-scene";
/// The scene-file version this crate reads and writes.
pub const SCENE_VERSION: u32 = 1;
/// The Sun's mean angular radius seen from the Earth, in radians (0.2666°), the default.
pub const SUN_ANGULAR_RADIUS: f32 = 0.004_653;

fn default_units() -> String {
    "m".into()
}
fn default_up() -> String {
    "+z".into()
}
fn one() -> f32 {
    1.0
}
fn default_projection() -> String {
    "lat-long".into()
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
    pub projection: String,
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
    pub projection: String,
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

/// A virtual object placed in the scene and a perspective camera looking at it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectViewSpec {
    /// Name, used as the output folder.
    pub name: String,
    /// The object's mesh; every triangle takes `albedo`.
    pub object: MeshRef,
    /// The object's diffuse albedo.
    pub albedo: [f32; 3],
    /// The camera.
    pub camera: PerspectiveCamera,
    /// Samples per pixel (default: the capture's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spp: Option<u32>,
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

/// The meshes of a scene, concatenated, with a material per triangle.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneGeometry {
    /// All triangles; `mesh.groups` are the source group names.
    pub mesh: MeshData,
    /// Distinct materials; index 0.. as referenced by `triangle_materials`.
    pub materials: Vec<Material>,
    /// Names of `materials` (`"<default>"` for the default material).
    pub material_names: Vec<String>,
    /// Material index of each triangle.
    pub triangle_materials: Vec<u32>,
}

/// Reads and validates a scene file, within [`Limits::default()`]; see
/// [`load_scene_file_with`].
pub fn load_scene_file(path: &Path) -> Result<SceneFile> {
    load_scene_file_with(path, &Limits::default())
}

/// [`load_scene_file`] within `limits`: the file must be within
/// [`Limits::max_text_bytes`], and every count and size of it within the limits
/// ([`SceneFile::validate_with`]) before anything is loaded or rendered.
pub fn load_scene_file_with(path: &Path, limits: &Limits) -> Result<SceneFile> {
    let scene: SceneFile = crate::atomic::read_json(path, limits)?;
    scene.validate_with(path, limits)?;
    Ok(scene)
}

fn finite3(v: &[f32; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn check_name(path: &Path, what: &str, name: &str) -> Result<()> {
    let ok = !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if ok {
        Ok(())
    } else {
        Err(IoError::invalid(
            path,
            format!("{what} name {name:?} must be non-empty letters, digits, '-' or '_'"),
        ))
    }
}

impl SceneFile {
    /// Checks every value is in range; `path` names the file in errors. Within
    /// [`Limits::default()`]; see [`validate_with`](Self::validate_with).
    pub fn validate(&self, path: &Path) -> Result<()> {
        self.validate_with(path, &Limits::default())
    }

    /// [`validate`](Self::validate) within `limits`: the number of meshes
    /// ([`Limits::max_count`]), `render.spp` ([`Limits::max_spp`]) and the capture plan
    /// ([`CaptureSpec::validate_with`]).
    pub fn validate_with(&self, path: &Path, limits: &Limits) -> Result<()> {
        let bad = |m: String| Err(IoError::invalid(path, m));
        if self.format != SCENE_FORMAT {
            return bad(format!(
                "format is {:?}, expected {SCENE_FORMAT:?}",
                self.format
            ));
        }
        if self.version != SCENE_VERSION {
            return bad(format!(
                "version {} is not supported (expected 1)",
                self.version
            ));
        }
        if self.up != "+z" {
            return bad(format!("up is {:?}; version-1 scenes are \"+z\"", self.up));
        }
        if self.meshes.is_empty() {
            return bad("no meshes".into());
        }
        limits.check(path, Cap::Count, "meshes", self.meshes.len() as u64)?;
        for m in &self.meshes {
            let t = &m.transform;
            if !(t.scale.is_finite()
                && t.scale > 0.0
                && t.rotate_z_deg.is_finite()
                && finite3(&t.translate))
            {
                return bad(format!("mesh {}: bad transform", m.path));
            }
        }
        let check_mat = |name: &str, m: &Material| {
            let ok = m.albedo.iter().all(|a| (0.0..1.0).contains(a))
                && m.emission.iter().all(|e| e.is_finite() && *e >= 0.0);
            if ok {
                Ok(())
            } else {
                Err(IoError::invalid(
                    path,
                    format!("material {name}: albedo must be in [0, 1), emission finite and ≥ 0"),
                ))
            }
        };
        for (name, m) in &self.materials {
            check_mat(name, m)?;
        }
        if let Some(m) = &self.default_material {
            check_mat("default_material", m)?;
        }
        if let Some(s) = &self.sun {
            let d = Vec3::from_array(s.direction);
            if !(d.is_finite() && d.length() > 1e-6) {
                return bad("sun direction must be finite and non-zero".into());
            }
            if !(s.angular_radius > 0.0 && s.angular_radius <= 0.5) {
                return bad("sun angular_radius must be in (0, 0.5] radians".into());
            }
            if !s.radiance.iter().all(|r| r.is_finite() && *r >= 0.0) {
                return bad("sun radiance must be finite and ≥ 0".into());
            }
        }
        if let Some(e) = &self.environment {
            if sslf_model::Projection::from_name(&e.projection).is_none() {
                return bad(format!(
                    "environment projection {:?} is unknown",
                    e.projection
                ));
            }
            if !(e.scale.is_finite() && e.scale >= 0.0 && e.rotate_z_deg.is_finite()) {
                return bad("environment scale/rotation out of range".into());
            }
            if e.clamp.is_some_and(|c| c.is_nan() || c <= 0.0) {
                return bad("environment clamp must be > 0".into());
            }
        }
        let r = &self.render;
        if !(r.tolerance > 0.0 && r.tolerance < 1.0) || r.spp == 0 || r.max_bounces > 64 {
            return bad("render: tolerance in (0, 1), spp ≥ 1, max_bounces ≤ 64".into());
        }
        limits.check(path, Cap::Spp, "render.spp", u64::from(r.spp))?;
        if let Some(c) = &self.capture {
            c.validate_with(path, limits)?;
        }
        Ok(())
    }

    /// Resolves a path written in the scene file against the scene file's folder.
    pub fn resolve(scene_path: &Path, rel: &str) -> PathBuf {
        let p = Path::new(rel);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            scene_path.parent().unwrap_or(Path::new(".")).join(p)
        }
    }

    /// Loads every mesh (up-axis rotation, then placement) and gives each triangle its
    /// material. `scene_path` is where this file lives (paths are relative to it). Within
    /// [`Limits::default()`]; see [`load_geometry_with`](Self::load_geometry_with).
    pub fn load_geometry(&self, scene_path: &Path) -> Result<SceneGeometry> {
        self.load_geometry_with(scene_path, &Limits::default())
    }

    /// [`load_geometry`](Self::load_geometry) within `limits`: the meshes together must stay
    /// within [`Limits::max_triangles`], [`Limits::max_vertices`] and
    /// [`Limits::max_alloc_bytes`] (each is loaded within what the ones before it left).
    pub fn load_geometry_with(&self, scene_path: &Path, limits: &Limits) -> Result<SceneGeometry> {
        let mut geo = SceneGeometry::default();
        let mut material_index: HashMap<String, u32> = HashMap::new();
        let mut index_of = |name: &str, m: Material, geo: &mut SceneGeometry| -> u32 {
            if let Some(&k) = material_index.get(name) {
                return k;
            }
            geo.material_names.push(name.to_string());
            geo.materials.push(m);
            let k = (geo.materials.len() - 1) as u32;
            material_index.insert(name.to_string(), k);
            k
        };
        let mut groups = group_map(&geo.mesh.groups);
        for mref in &self.meshes {
            let file = Self::resolve(scene_path, &mref.path);
            let (t, v) = (
                geo.mesh.triangles.len() as u64,
                geo.mesh.positions.len() as u64,
            );
            // What the geometry so far holds: the mesh, and 4 bytes a triangle's material.
            let held = MeshData::bytes_for(v, t) + 8 * t;
            let mesh = load_mesh_ref_with(&file, mref, &limits.less(t, v, held))
                .map_err(|e| with_meshes_before(e, t, v, held))?;
            // Each group's material, found at its first triangle.
            let mut group_material: Vec<Option<u32>> = vec![None; mesh.groups.len()];
            for &g in &mesh.triangle_groups {
                if let Some(k) = group_material[g as usize] {
                    geo.triangle_materials.push(k);
                    continue;
                }
                let group = &mesh.groups[g as usize];
                let name = mref.material.as_deref().unwrap_or(group);
                let k = match (self.materials.get(name), &self.default_material) {
                    (Some(m), _) => index_of(name, *m, &mut geo),
                    (None, Some(d)) => index_of("<default>", *d, &mut geo),
                    (None, None) => {
                        return Err(IoError::invalid(
                            scene_path,
                            format!(
                                "mesh {}: no material named {name:?} and no default_material",
                                mref.path
                            ),
                        ));
                    }
                };
                group_material[g as usize] = Some(k);
                geo.triangle_materials.push(k);
            }
            geo.mesh.append_with(&mesh, &mut groups);
        }
        Ok(geo)
    }
}

/// Restates a limit error of one mesh of a scene, loaded within what the meshes before it
/// left, against the whole limit: the value and the limit with what those meshes hold.
fn with_meshes_before(e: IoError, triangles: u64, vertices: u64, bytes: u64) -> IoError {
    match e {
        IoError::Limit {
            path,
            what,
            value,
            unit,
            limit,
            name,
        } if matches!(name, "max_triangles" | "max_vertices" | "max_alloc_bytes") => {
            let before = match name {
                "max_triangles" => triangles,
                "max_vertices" => vertices,
                _ => bytes,
            };
            IoError::Limit {
                path,
                what: format!("{what}, with the {before} {unit} of the scene's meshes before it"),
                value: value.saturating_add(before),
                unit,
                limit: limit.saturating_add(before),
                name,
            }
        }
        e => e,
    }
}

/// Loads the mesh a [`MeshRef`] names (already resolved to `file`): up-axis rotation (the
/// default for the file's format when `up` is absent), then its transform. Within
/// [`Limits::default()`]; see [`load_mesh_ref_with`].
pub fn load_mesh_ref(file: &Path, mref: &MeshRef) -> Result<MeshData> {
    load_mesh_ref_with(file, mref, &Limits::default())
}

/// [`load_mesh_ref`] within `limits` ([`crate::mesh::load_mesh_with`]).
pub fn load_mesh_ref_with(file: &Path, mref: &MeshRef, limits: &Limits) -> Result<MeshData> {
    let is_gltf = file
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"));
    let up = mref
        .up
        .unwrap_or(if is_gltf { UpAxis::Y } else { UpAxis::Z });
    let mut mesh = load_mesh_with(file, up, limits)?;
    mesh.transform(mref.transform.matrix());
    Ok(mesh)
}

impl CaptureSpec {
    /// Checks names, counts and sizes, within [`Limits::default()`]; see
    /// [`validate_with`](Self::validate_with).
    pub fn validate(&self, path: &Path) -> Result<()> {
        self.validate_with(path, &Limits::default())
    }

    /// [`validate`](Self::validate) within `limits`, before anything is allocated or
    /// rendered: list and grid counts (probes of a group and of all groups, held-out
    /// positions, bracketed probes × exposures, slab and ILF grids) within
    /// [`Limits::max_count`]; probe, slab and camera images within [`Limits::max_pixels`];
    /// object-view `spp` within [`Limits::max_spp`]; and every output set, as `f32` RGB
    /// images, within [`Limits::max_alloc_bytes`] (readers load a set whole). Errors name
    /// the field as the scene file spells it.
    pub fn validate_with(&self, path: &Path, limits: &Limits) -> Result<()> {
        let bad = |m: String| Err(IoError::invalid(path, m));
        let pixels = |what: &str, w: u32, h: u32| -> Result<u64> {
            let n = u64::from(w) * u64::from(h);
            limits.check(path, Cap::Pixels, format_args!("{what}.width × height"), n)?;
            Ok(n)
        };
        // A set of `images` images of `px` pixels each, as f32 RGB.
        let set_bytes = |what: String, images: u64, px: u64| {
            limits.check(
                path,
                Cap::AllocBytes,
                format_args!("{what} as f32 RGB"),
                images.saturating_mul(px).saturating_mul(RGB_F32_BYTES),
            )
        };
        let check_probe = |what: &str, p: &ProbeFormat| -> Result<u64> {
            if sslf_model::Projection::from_name(&p.projection).is_none() {
                return Err(IoError::invalid(
                    path,
                    format!(
                        "{what}: probe projection {:?}: one of angular-map, angular-map-debevec, lat-long, mirror-ball",
                        p.projection
                    ),
                ));
            }
            if p.width == 0 || p.height == 0 || p.width > 8192 || p.height > 8192 {
                return Err(IoError::invalid(
                    path,
                    format!(
                        "{what}: probe size must be 1 … 8192 (is {} × {})",
                        p.width, p.height
                    ),
                ));
            }
            if !(0.0..90.0).contains(&p.missing_cone_deg) {
                return Err(IoError::invalid(
                    path,
                    format!("{what}: missing_cone_deg must be in [0, 90)"),
                ));
            }
            pixels(what, p.width, p.height)
        };
        let probe_px = check_probe("capture.probes", &self.probes)?;
        for (what, n) in [
            ("capture.groups", self.groups.len()),
            ("capture.slabs", self.slabs.len()),
            ("capture.ilf_planes", self.ilf_planes.len()),
            ("capture.object_views", self.object_views.len()),
        ] {
            limits.check(path, Cap::Count, what, n as u64)?;
        }
        let mut names = HashSet::new();
        let mut stage_probes = 0u64;
        for (k, g) in self.groups.iter().enumerate() {
            check_name(path, "group", &g.name)?;
            if g.count == 0 || !finite3(&g.start) || !finite3(&g.end) || !g.yaw_deg.is_finite() {
                return bad(format!("group {}: count ≥ 1 and finite positions", g.name));
            }
            if g.name == "held-out" || !names.insert(g.name.as_str()) {
                return bad(format!("group name {:?} repeated or reserved", g.name));
            }
            limits.check(
                path,
                Cap::Count,
                format_args!("capture.groups[{k}].count"),
                u64::from(g.count),
            )?;
            stage_probes += u64::from(g.count);
        }
        limits.check(
            path,
            Cap::Count,
            "capture.groups: probes of all groups",
            stage_probes,
        )?;
        set_bytes(
            format!("capture.groups: {stage_probes} probes of {probe_px} pixels"),
            stage_probes,
            probe_px,
        )?;
        let held = self.held_out.len() as u64;
        limits.check(path, Cap::Count, "capture.held_out", held)?;
        if self.held_out.iter().any(|p| !finite3(p)) {
            return bad("held-out positions must be finite".into());
        }
        set_bytes(
            format!("capture.held_out: {held} probes of {probe_px} pixels"),
            held,
            probe_px,
        )?;
        if let Some(b) = &self.brackets {
            let (n_p, n_e) = (b.probes.len() as u64, b.exposures.len() as u64);
            limits.check(path, Cap::Count, "capture.brackets.probes", n_p)?;
            limits.check(path, Cap::Count, "capture.brackets.exposures", n_e)?;
            limits.check(
                path,
                Cap::Count,
                "capture.brackets: probes × exposures",
                n_p * n_e,
            )?;
            if b.exposures.is_empty() || b.exposures.iter().any(|t| !(*t > 0.0 && t.is_finite())) {
                return bad("bracket exposures must be > 0".into());
            }
            if !(b.gamma > 0.0 && b.gain > 0.0 && b.gamma.is_finite() && b.gain.is_finite()) {
                return bad("bracket gamma and gain must be > 0".into());
            }
            let groups: HashMap<&str, u32> = self
                .groups
                .iter()
                .map(|g| (g.name.as_str(), g.count))
                .collect();
            for p in &b.probes {
                let ok = p.split_once(':').is_some_and(|(g, k)| {
                    matches!((groups.get(g), k.parse::<u32>()), (Some(&count), Ok(k)) if k < count)
                });
                if !ok {
                    return bad(format!(
                        "bracket probe {p:?} is not group:index of a stage group"
                    ));
                }
            }
            // The bracketed probes' renders are kept (f32 RGB) to expose them.
            set_bytes(
                format!("capture.brackets.probes: {n_p} probes of {probe_px} pixels"),
                n_p,
                probe_px,
            )?;
        }
        let mut outs = Vec::new();
        for (k, s) in self.slabs.iter().enumerate() {
            check_name(path, "slab", &s.name)?;
            if s.n_u == 0 || s.n_v == 0 || s.width == 0 || s.height == 0 {
                return bad(format!("slab {}: counts and sizes ≥ 1", s.name));
            }
            let what = format!("capture.slabs[{k}]");
            let cams = u64::from(s.n_u) * u64::from(s.n_v);
            limits.check(path, Cap::Count, format_args!("{what}.n_u × n_v"), cams)?;
            let px = pixels(&what, s.width, s.height)?;
            set_bytes(format!("{what}: {cams} images of {px} pixels"), cams, px)?;
            outs.push(&s.name);
        }
        for (k, p) in self.ilf_planes.iter().enumerate() {
            check_name(path, "ILF plane", &p.name)?;
            let what = format!("capture.ilf_planes[{k}]");
            let px = check_probe(&format!("{what}.probe"), &p.probe)?;
            if p.n_u == 0 || p.n_v == 0 {
                return bad(format!("ILF plane {}: counts ≥ 1", p.name));
            }
            let probes = u64::from(p.n_u) * u64::from(p.n_v);
            limits.check(path, Cap::Count, format_args!("{what}.n_u × n_v"), probes)?;
            set_bytes(
                format!("{what}: {probes} probes of {px} pixels"),
                probes,
                px,
            )?;
            outs.push(&p.name);
        }
        for (k, v) in self.object_views.iter().enumerate() {
            check_name(path, "object view", &v.name)?;
            let c = &v.camera;
            if c.width == 0 || c.height == 0 || !(c.vfov_deg > 0.0 && c.vfov_deg < 179.0) {
                return bad(format!(
                    "object view {}: camera size ≥ 1, vfov in (0, 179)",
                    v.name
                ));
            }
            if !v.albedo.iter().all(|a| (0.0..1.0).contains(a)) || v.spp == Some(0) {
                return bad(format!("object view {}: albedo in [0, 1), spp ≥ 1", v.name));
            }
            let what = format!("capture.object_views[{k}]");
            if let Some(spp) = v.spp {
                limits.check(path, Cap::Spp, format_args!("{what}.spp"), u64::from(spp))?;
            }
            let px = pixels(&format!("{what}.camera"), c.width, c.height)?;
            // Direct, indirect and both.
            set_bytes(format!("{what}: 3 images of {px} pixels"), 3, px)?;
            outs.push(&v.name);
        }
        let mut sorted = outs.clone();
        sorted.sort();
        sorted.dedup();
        if sorted.len() != outs.len() {
            return bad("slab, ILF plane and object view names must be distinct".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn minimal() -> &'static str {
        r#"{"format":"sslf-scene","version":1,"meshes":[{"path":"a.obj"}],
            "materials":{"floor":{"albedo":[0.5,0.5,0.5]},
                         "lamp":{"albedo":[0,0,0],"emission":[10,10,10]}}}"#
    }

    #[test]
    fn defaults_fill_in_and_geometry_resolves_materials() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("a.obj"),
            "o floor\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\no lamp\nv 0 0 1\nv 0 1 1\nv 1 0 1\nf 4 5 6\n",
        )
        .unwrap();
        let p = dir.path().join("s.json");
        std::fs::write(&p, minimal()).unwrap();
        let s = load_scene_file(&p).unwrap();
        assert_eq!(s.units, "m");
        assert_eq!(s.render.spp, 16);
        assert!(s.sun.is_none() && s.capture.is_none());
        let g = s.load_geometry(&p).unwrap();
        assert_eq!(g.triangle_materials, vec![0, 1]);
        assert_eq!(g.materials[1].emission, [10.0; 3]);
    }

    #[test]
    fn unknown_material_without_default_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("a.obj"),
            "o wall\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        )
        .unwrap();
        let p = dir.path().join("s.json");
        std::fs::write(&p, minimal()).unwrap();
        let s = load_scene_file(&p).unwrap();
        let e = s.load_geometry(&p).unwrap_err().to_string();
        assert!(e.contains("wall"), "{e}");
    }

    #[test]
    fn out_of_range_values_are_rejected() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.json");
        for bad in [
            minimal().replace("0.5,0.5,0.5", "1.5,0.5,0.5"),
            minimal().replace("\"version\":1", "\"version\":2"),
            minimal().replace("\"meshes\"", "\"typo\":1,\"meshes\""),
        ] {
            std::fs::write(&p, bad).unwrap();
            assert!(load_scene_file(&p).is_err());
        }
    }

    #[test]
    fn default_exposures_span_1_256_to_1_second() {
        let e = default_exposures();
        assert_eq!(e.len(), 8);
        assert!((e[0] - 1.0 / 256.0).abs() < 1e-7 && (e[7] - 1.0).abs() < 1e-6);
    }
}
