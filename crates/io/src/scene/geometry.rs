//! Loading a scene's meshes and giving every triangle its material.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::types::{Material, MeshRef, ObjectViewSpec, SceneFile};
use crate::mesh::{MeshSoup, UpAxis, group_map, load_mesh_with};
use crate::{IoError, Limits, Result};

/// The meshes of a scene, concatenated, with a material per triangle.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneGeometry {
    /// All triangles; `mesh.groups` are the source group names.
    pub mesh: MeshSoup,
    /// Distinct materials; index 0.. as referenced by `triangle_materials`.
    pub materials: Vec<Material>,
    /// Names of `materials` (`"<default>"` for the default material).
    pub material_names: Vec<String>,
    /// Material index of each triangle.
    pub triangle_materials: Vec<u32>,
}

impl SceneFile {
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
            let held = MeshSoup::bytes_for(v, t) + 8 * t;
            let mesh = load_mesh_ref_with(&file, mref, &limits.less(t, v, held))
                .map_err(|e| with_meshes_before(e, t, v, held, "the scene's meshes"))?;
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

/// One object of an object view, loaded: its mesh placed in the world and its reflectance.
#[derive(Clone, Debug)]
pub struct SceneObject {
    /// The mesh's path as the scene file gives it.
    pub path: String,
    /// The mesh after the file's placement.
    pub mesh: MeshSoup,
    /// Its reflectance (checked).
    pub surface: sslf_model::brdf::Surface,
}

impl ObjectViewSpec {
    /// Loads the view's objects (paths relative to the scene file at `scene_path`), within
    /// [`Limits::default()`]; see [`Self::load_objects_with`].
    pub fn load_objects(&self, scene_path: &Path) -> Result<Vec<SceneObject>> {
        self.load_objects_with(scene_path, &Limits::default())
    }

    /// Loads the view's objects within `limits`, as [`SceneFile::load_geometry_with`] loads
    /// the scene's meshes: together they must stay within [`Limits::max_triangles`],
    /// [`Limits::max_vertices`] and [`Limits::max_alloc_bytes`] (each loaded within what the
    /// ones before it left), and each must have a triangle and a valid material.
    pub fn load_objects_with(
        &self,
        scene_path: &Path,
        limits: &Limits,
    ) -> Result<Vec<SceneObject>> {
        let mut out = Vec::new();
        let (mut t, mut v) = (0u64, 0u64);
        for (k, o) in self.objects.iter().enumerate() {
            let what = format!("object view {}: objects[{k}]", self.name);
            let surface = o
                .surface()
                .map_err(|why| IoError::invalid(scene_path, format!("{what}: {why}")))?;
            let file = SceneFile::resolve(scene_path, &o.mesh.path);
            let held = MeshSoup::bytes_for(v, t);
            let mesh = load_mesh_ref_with(&file, &o.mesh, &limits.less(t, v, held))
                .map_err(|e| with_meshes_before(e, t, v, held, "the view's objects"))?;
            if mesh.triangles.is_empty() {
                return Err(IoError::invalid(&file, format!("{what} has no triangles")));
            }
            t += mesh.triangles.len() as u64;
            v += mesh.positions.len() as u64;
            out.push(SceneObject {
                path: o.mesh.path.clone(),
                mesh,
                surface,
            });
        }
        Ok(out)
    }
}

/// Restates a limit error of one mesh, loaded within what the meshes before it (`whose`)
/// left, against the whole limit: the value and the limit with what those meshes hold.
fn with_meshes_before(
    e: IoError,
    triangles: u64,
    vertices: u64,
    bytes: u64,
    whose: &str,
) -> IoError {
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
                what: format!("{what}, with the {before} {unit} of {whose} before it"),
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
pub fn load_mesh_ref(file: &Path, mref: &MeshRef) -> Result<MeshSoup> {
    load_mesh_ref_with(file, mref, &Limits::default())
}

/// [`load_mesh_ref`] within `limits` ([`crate::mesh::load_mesh_with`]).
pub fn load_mesh_ref_with(file: &Path, mref: &MeshRef, limits: &Limits) -> Result<MeshSoup> {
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

#[cfg(test)]
mod tests {
    use crate::scene::load_scene_file;
    use crate::scene::tests::minimal;

    #[test]
    fn a_views_objects_share_one_budget() {
        // Two one-triangle objects: each within a budget of one triangle, not both.
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("t.obj"),
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        )
        .unwrap();
        let scene = dir.path().join("s.json");
        let view: super::ObjectViewSpec = serde_json::from_str(
            r#"{"name":"v","objects":[{"mesh":{"path":"t.obj"},"albedo":[0.5,0.5,0.5]},
                {"mesh":{"path":"t.obj"},"mirror":[0.9,0.9,0.9]}],
                "camera":{"position":[0,0,1],"look_at":[0,0,0],"up":[0,1,0],"vfov_deg":40,"width":4,"height":4}}"#,
        )
        .unwrap();
        let all = view.load_objects(&scene).unwrap();
        assert_eq!(all.len(), 2);
        assert!(all[1].surface.is_delta());
        let one = crate::Limits {
            max_triangles: 1,
            ..crate::Limits::default()
        };
        let e = view
            .load_objects_with(&scene, &one)
            .unwrap_err()
            .to_string();
        assert!(e.contains("the view's objects before it"), "{e}");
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
}
