//! The scene file (`format-spec/scene.md`): geometry, materials, sun, environment, render
//! defaults and an optional capture plan, as JSON.
//!
//! [`load_scene_file`] parses and validates; [`SceneFile::load_geometry`] loads the meshes
//! and resolves every triangle's material. Paths inside the file are relative to its folder.
//!
//! The file's structures and their serde defaults are in `types`, the checks of every value
//! and count against [`Limits`] in `validate`, the loading of the meshes in `geometry`; all
//! are re-exported here.

mod geometry;
mod types;
mod validate;

use std::path::Path;

use crate::{Limits, Result};

pub use self::geometry::{SceneGeometry, SceneObject, load_mesh_ref, load_mesh_ref_with};
pub use self::types::{
    BracketSpec, CaptureSpec, Environment, Glossy, IlfSpec, Material, MeshRef, ObjectSpec,
    ObjectViewSpec, PerspectiveCamera, ProbeFormat, RenderDefaults, SceneFile, SlabSpec,
    StageGroup, Sun, Transform,
};

/// The `format` value of a scene file.
pub const SCENE_FORMAT: &str = "sslf-scene";
/// The scene-file version this crate reads and writes.
pub const SCENE_VERSION: u32 = 1;
/// The Sun's mean angular radius seen from the Earth, in radians (0.2666°), the default.
pub const SUN_ANGULAR_RADIUS: f32 = 0.004_653;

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

#[cfg(test)]
mod tests {
    /// A scene of one OBJ mesh with two materials.
    pub(super) fn minimal() -> &'static str {
        r#"{"format":"sslf-scene","version":1,"meshes":[{"path":"a.obj"}],
            "materials":{"floor":{"albedo":[0.5,0.5,0.5]},
                         "lamp":{"albedo":[0,0,0],"emission":[10,10,10]}}}"#
    }
}
