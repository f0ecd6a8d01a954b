//! Triangle meshes from OBJ (through `tobj`) and glTF 2.0 (through `gltf`), as plain vectors
//! in the +Z-up world frame of conventions.md §1.
//!
//! Each triangle carries a *group*: the name its material is looked up by in the scene file.
//! For OBJ the group is the `usemtl` material name when the MTL library loads, else the
//! `o`/`g` object name; for glTF it is the primitive's material name (or `material<N>`, or
//! `default` without one).
//!
//! The two formats are loaded by [`load_obj_with`] (a counting pass, then `tobj`) and
//! [`load_gltf_with`] (GLB, buffer and accessor checks, then the node hierarchy); this
//! module holds the mesh type they fill and the loader choosing between them.

mod gltf;
mod obj;

use std::collections::HashMap;
use std::path::Path;

use glam::{Mat4, Vec3};
use serde::{Deserialize, Serialize};

use crate::{IoError, Limits, Result};

pub use self::gltf::{load_gltf, load_gltf_with};
pub use self::obj::{load_obj, load_obj_with};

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
pub struct MeshSoup {
    /// Vertex positions (world frame after [`load_mesh`]'s up-axis rotation).
    pub positions: Vec<Vec3>,
    /// Vertex indices of each triangle, counter-clockwise seen from the front.
    pub triangles: Vec<[u32; 3]>,
    /// Index into `groups` for each triangle.
    pub triangle_groups: Vec<u32>,
    /// Group (material) names.
    pub groups: Vec<String>,
}

impl MeshSoup {
    /// Index of the group named `name`, adding it if new.
    pub fn group_index(&mut self, name: &str) -> u32 {
        if let Some(k) = self.groups.iter().position(|g| g == name) {
            return k as u32;
        }
        self.groups.push(name.to_string());
        (self.groups.len() - 1) as u32
    }

    /// Appends `other`, re-indexing its vertices and merging groups by name.
    pub fn append(&mut self, other: &MeshSoup) {
        let mut index = group_map(&self.groups);
        self.append_with(other, &mut index);
    }

    /// [`append`](Self::append) with `index` mapping each of `self.groups` to its index, kept
    /// up to date (so appending many meshes does not search the group list each time).
    pub(crate) fn append_with(&mut self, other: &MeshSoup, index: &mut HashMap<String, u32>) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        let remap: Vec<u32> = other
            .groups
            .iter()
            .map(|g| group_in(self, index, g))
            .collect();
        self.triangles.reserve(other.triangles.len());
        self.triangle_groups.reserve(other.triangles.len());
        for (t, &g) in other.triangles.iter().zip(&other.triangle_groups) {
            self.triangles.push([t[0] + base, t[1] + base, t[2] + base]);
            self.triangle_groups.push(remap[g as usize]);
        }
    }

    /// Bytes the vectors of a mesh of `vertices` and `triangles` take, with room for their
    /// growth (at most twice the length).
    pub(crate) fn bytes_for(vertices: u64, triangles: u64) -> u64 {
        2 * (vertices.saturating_mul(12) + triangles.saturating_mul(16))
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

/// Index of each group name of `groups`.
pub(crate) fn group_map(groups: &[String]) -> HashMap<String, u32> {
    groups
        .iter()
        .enumerate()
        .map(|(k, g)| (g.clone(), k as u32))
        .collect()
}

/// [`MeshSoup::group_index`] through `index` (the map of `mesh.groups`), in constant time.
pub(crate) fn group_in(mesh: &mut MeshSoup, index: &mut HashMap<String, u32>, name: &str) -> u32 {
    if let Some(&k) = index.get(name) {
        return k;
    }
    let k = mesh.groups.len() as u32;
    mesh.groups.push(name.to_string());
    index.insert(name.to_string(), k);
    k
}

/// Loads an OBJ (`.obj`) or glTF (`.gltf`, `.glb`) file, chosen by extension, and rotates it
/// from `up` into +Z up. glTF is +Y up by definition: pass [`UpAxis::Y`] for it. Within
/// [`Limits::default()`]; see [`load_mesh_with`].
pub fn load_mesh(path: &Path, up: UpAxis) -> Result<MeshSoup> {
    load_mesh_with(path, up, &Limits::default())
}

/// [`load_mesh`] within `limits` ([`load_obj_with`], [`load_gltf_with`]).
pub fn load_mesh_with(path: &Path, up: UpAxis, limits: &Limits) -> Result<MeshSoup> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let mut mesh = match ext.as_str() {
        "obj" => load_obj_with(path, limits)?,
        "gltf" | "glb" => load_gltf_with(path, limits)?,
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

impl MeshSoup {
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
    fn bad_files_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.obj");
        std::fs::write(&p, "v 0 0 0\nf 1 2 3\n").unwrap();
        assert!(load_mesh(&p, UpAxis::Z).is_err());
        assert!(load_mesh(&dir.path().join("missing.obj"), UpAxis::Z).is_err());
        assert!(load_mesh(&dir.path().join("a.stl"), UpAxis::Z).is_err());
    }
}
