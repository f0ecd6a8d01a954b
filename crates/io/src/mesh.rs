//! Triangle meshes from OBJ (through `tobj`) and glTF 2.0 (through `gltf`), as plain vectors
//! in the +Z-up world frame of conventions.md §1.
//!
//! Each triangle carries a *group*: the name its material is looked up by in the scene file.
//! For OBJ the group is the `usemtl` material name when the MTL library loads, else the
//! `o`/`g` object name; for glTF it is the primitive's material name (or `material<N>`, or
//! `default` without one).

use std::path::Path;

use glam::{Mat4, Vec3};
use serde::{Deserialize, Serialize};

use crate::{IoError, Result};

/// The up axis of a mesh file. Version-1 scenes are +Z up; a +Y-up file is rotated by +90°
/// about +X, so that file +Y becomes world +Z and file +Z becomes world −Y (a rotation:
/// handedness and winding are kept).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum UpAxis {
    /// +Z up: used as is.
    #[default]
    #[serde(rename = "+z")]
    Z,
    /// +Y up (glTF, many OBJ exports).
    #[serde(rename = "+y")]
    Y,
}

impl UpAxis {
    /// Maps a point or direction of a file with this up axis into the +Z-up frame.
    pub fn to_z_up(self, p: Vec3) -> Vec3 {
        match self {
            UpAxis::Z => p,
            UpAxis::Y => Vec3::new(p.x, -p.z, p.y),
        }
    }
}

/// A triangle soup with a group (material key) per triangle.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    /// Vertex positions (world frame after [`load_mesh`]'s up-axis rotation).
    pub positions: Vec<Vec3>,
    /// Vertex indices of each triangle, counter-clockwise seen from the front.
    pub triangles: Vec<[u32; 3]>,
    /// Index into `groups` for each triangle.
    pub triangle_groups: Vec<u32>,
    /// Group (material) names.
    pub groups: Vec<String>,
}

impl MeshData {
    /// Index of the group named `name`, adding it if new.
    pub fn group_index(&mut self, name: &str) -> u32 {
        if let Some(k) = self.groups.iter().position(|g| g == name) {
            return k as u32;
        }
        self.groups.push(name.to_string());
        (self.groups.len() - 1) as u32
    }

    /// Appends `other`, re-indexing its vertices and merging groups by name.
    pub fn append(&mut self, other: &MeshData) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        let remap: Vec<u32> = other.groups.iter().map(|g| self.group_index(g)).collect();
        for (t, &g) in other.triangles.iter().zip(&other.triangle_groups) {
            self.triangles.push([t[0] + base, t[1] + base, t[2] + base]);
            self.triangle_groups.push(remap[g as usize]);
        }
    }

    /// Applies `p ↦ m · p` to every position (a similarity or any affine map; a map with a
    /// negative determinant flips each triangle's winding back so fronts stay fronts).
    pub fn transform(&mut self, m: Mat4) {
        for p in &mut self.positions {
            *p = m.transform_point3(*p);
        }
        if m.determinant() < 0.0 {
            for t in &mut self.triangles {
                t.swap(1, 2);
            }
        }
    }

    /// Checks indices are in range and positions finite, naming `path` in the error.
    pub fn validate(&self, path: &Path) -> Result<()> {
        let n = self.positions.len() as u32;
        if let Some(t) = self.triangles.iter().find(|t| t.iter().any(|&i| i >= n)) {
            return Err(IoError::invalid(
                path,
                format!("triangle {t:?} indexes past {n} vertices"),
            ));
        }
        if self.positions.iter().any(|p| !p.is_finite()) {
            return Err(IoError::invalid(path, "non-finite vertex position"));
        }
        if self.triangle_groups.len() != self.triangles.len()
            || self
                .triangle_groups
                .iter()
                .any(|&g| g as usize >= self.groups.len())
        {
            return Err(IoError::invalid(path, "bad triangle groups"));
        }
        Ok(())
    }
}

/// Loads an OBJ (`.obj`) or glTF (`.gltf`, `.glb`) file, chosen by extension, and rotates it
/// from `up` into +Z up. glTF is +Y up by definition: pass [`UpAxis::Y`] for it.
pub fn load_mesh(path: &Path, up: UpAxis) -> Result<MeshData> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let mut mesh = match ext.as_str() {
        "obj" => load_obj(path)?,
        "gltf" | "glb" => load_gltf(path)?,
        _ => {
            return Err(IoError::invalid(
                path,
                "unknown mesh format (expected .obj, .gltf or .glb)",
            ));
        }
    };
    for p in &mut mesh.positions {
        *p = up.to_z_up(*p);
    }
    mesh.validate(path)?;
    Ok(mesh)
}

/// Loads an OBJ file as it is (no axis change); polygons are triangulated as fans.
pub fn load_obj(path: &Path) -> Result<MeshData> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, materials) = tobj::load_obj(path, &opts).map_err(|e| IoError::Obj {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let materials = materials.unwrap_or_default();
    let mut out = MeshData::default();
    for model in &models {
        let m = &model.mesh;
        if m.positions.len() % 3 != 0 || m.indices.len() % 3 != 0 {
            return Err(IoError::Obj {
                path: path.to_path_buf(),
                message: format!("object {:?}: malformed arrays", model.name),
            });
        }
        let name = m
            .material_id
            .and_then(|k| materials.get(k))
            .map(|mat| mat.name.clone())
            .unwrap_or_else(|| model.name.clone());
        let g = out.group_index(&name);
        let base = out.positions.len() as u32;
        out.positions.extend(
            m.positions
                .chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2])),
        );
        for t in m.indices.chunks_exact(3) {
            out.triangles.push([t[0] + base, t[1] + base, t[2] + base]);
            out.triangle_groups.push(g);
        }
    }
    out.validate(path)?;
    Ok(out)
}

/// Loads the triangles of a glTF 2.0 file (`.gltf` with its buffers, or `.glb`) as it is
/// (still +Y up), with node transforms of the default scene applied (all meshes untransformed
/// when the file has no scene). Non-triangle primitives are skipped.
pub fn load_gltf(path: &Path) -> Result<MeshData> {
    let err = |e: gltf::Error| IoError::Gltf {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let gltf::Gltf { document, blob } = gltf::Gltf::open(path).map_err(err)?;
    let base = path.parent();
    let buffers = gltf::import_buffers(&document, base, blob).map_err(err)?;
    let mut out = MeshData::default();
    let add_mesh = |mesh: gltf::Mesh<'_>, m: Mat4, out: &mut MeshData| -> Result<()> {
        for prim in mesh.primitives() {
            if prim.mode() != gltf::mesh::Mode::Triangles {
                continue;
            }
            let mat = prim.material();
            let name = match (mat.name(), mat.index()) {
                (Some(n), _) => n.to_string(),
                (None, Some(k)) => format!("material{k}"),
                (None, None) => "default".to_string(),
            };
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let Some(pos) = reader.read_positions() else {
                continue;
            };
            let base = out.positions.len() as u32;
            out.positions
                .extend(pos.map(|p| m.transform_point3(Vec3::from_array(p))));
            let n = out.positions.len() as u32 - base;
            let idx: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..n).collect(),
            };
            if idx.iter().any(|&i| i >= n) {
                return Err(IoError::invalid(path, "glTF index out of range"));
            }
            let g = out.group_index(&name);
            let flip = m.determinant() < 0.0;
            for t in idx.chunks_exact(3) {
                let tri = if flip {
                    [t[0] + base, t[2] + base, t[1] + base]
                } else {
                    [t[0] + base, t[1] + base, t[2] + base]
                };
                out.triangles.push(tri);
                out.triangle_groups.push(g);
            }
        }
        Ok(())
    };
    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next());
    match scene {
        Some(scene) => {
            let mut stack: Vec<(gltf::Node<'_>, Mat4)> =
                scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
            while let Some((node, parent)) = stack.pop() {
                let m = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
                if let Some(mesh) = node.mesh() {
                    add_mesh(mesh, m, &mut out)?;
                }
                stack.extend(node.children().map(|c| (c, m)));
            }
        }
        None => {
            for mesh in document.meshes() {
                add_mesh(mesh, Mat4::IDENTITY, &mut out)?;
            }
        }
    }
    out.validate(path)?;
    Ok(out)
}

impl MeshData {
    /// The triangles as an `sslf_model` mesh (vertex normals computed from the geometry).
    pub fn to_model_mesh(&self) -> sslf_model::Mesh {
        let mut m = sslf_model::Mesh {
            positions: self.positions.clone(),
            normals: Vec::new(),
            triangles: self.triangles.clone(),
        };
        m.compute_vertex_normals();
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_groups_by_object_name_and_fans_quads() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.obj");
        std::fs::write(
            &p,
            "o floor\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\no lamp\nv 0 0 1\nv 0 1 1\nv 1 0 1\nf 5 6 7\n",
        )
        .unwrap();
        let m = load_mesh(&p, UpAxis::Z).unwrap();
        assert_eq!(m.groups, vec!["floor", "lamp"]);
        assert_eq!(m.triangles.len(), 3);
        assert_eq!(m.triangle_groups, vec![0, 0, 1]);
        assert_eq!(
            m.positions[m.triangles[2][0] as usize],
            Vec3::new(0.0, 0.0, 1.0)
        );
    }

    #[test]
    fn y_up_rotation_maps_y_to_z_and_keeps_handedness() {
        let r = |v| UpAxis::Y.to_z_up(v);
        assert_eq!(r(Vec3::Y), Vec3::Z);
        assert_eq!(r(Vec3::Z), -Vec3::Y);
        assert_eq!(r(Vec3::X), Vec3::X);
        // A rotation keeps the cross product: r(a) × r(b) = r(a × b).
        let (a, b) = (Vec3::new(1.0, 2.0, 3.0), Vec3::new(-2.0, 0.5, 1.0));
        assert!((r(a).cross(r(b)) - r(a.cross(b))).length() < 1e-6);
    }

    #[test]
    fn gltf_triangle_with_node_translation_is_rotated_to_z_up() {
        let dir = tempfile::tempdir().unwrap();
        // One triangle (0,0,0) (1,0,0) (0,1,0), node translated by (0, 2, 0) in glTF's +Y-up frame.
        let mut bin = Vec::new();
        for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        std::fs::write(dir.path().join("t.bin"), &bin).unwrap();
        let json = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
          "nodes":[{"mesh":0,"translation":[0,2,0]}],
          "meshes":[{"primitives":[{"attributes":{"POSITION":0},"material":0}]}],
          "materials":[{"name":"paint"}],
          "buffers":[{"uri":"t.bin","byteLength":36}],
          "bufferViews":[{"buffer":0,"byteLength":36}],
          "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
             "min":[0,0,0],"max":[1,1,0]}]}"#;
        let p = dir.path().join("t.gltf");
        std::fs::write(&p, json).unwrap();
        let m = load_mesh(&p, UpAxis::Y).unwrap();
        assert_eq!(m.groups, vec!["paint"]);
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        // glTF (0,2,0) is 2 m up: world (0,0,2); glTF (0,3,0) → (0,0,3).
        assert_eq!(m.positions[0], Vec3::new(0.0, 0.0, 2.0));
        assert_eq!(m.positions[2], Vec3::new(0.0, 0.0, 3.0));
    }

    #[test]
    fn bad_files_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.obj");
        std::fs::write(&p, "v 0 0 0\nf 1 2 3\n").unwrap();
        assert!(load_mesh(&p, UpAxis::Z).is_err());
        assert!(load_mesh(&dir.path().join("missing.obj"), UpAxis::Z).is_err());
        assert!(load_mesh(&dir.path().join("a.stl"), UpAxis::Z).is_err());
    }
}
