//! The scene mesh: positions, normals, triangles, per-triangle flags, optional albedo.

use std::borrow::Cow;
use std::io::Write;

use crate::error::{ContainerError, Result};
use crate::reader::Container;
use crate::section::{DType, kinds};
use crate::writer::{ContainerWriter, Storage};

use super::count_mismatch;

/// Triangle flag bit: the triangle was extracted as a light source (paper Sec. 3.1.1).
pub const FLAG_LIGHT_SOURCE: u8 = 1;

/// A mesh to write.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    /// Vertex positions in the world frame.
    pub positions: Vec<[f32; 3]>,
    /// Unit vertex normals.
    pub normals: Vec<[f32; 3]>,
    /// Vertex indices of each triangle, counter-clockwise from the front.
    pub triangles: Vec<[u32; 3]>,
    /// Flags per triangle ([`FLAG_LIGHT_SOURCE`]).
    pub triangle_flags: Vec<u8>,
    /// Optional diffuse albedo per vertex.
    pub albedo: Option<Vec<[f32; 3]>>,
}

/// A mesh read from a container; arrays are borrowed from the file map where possible.
#[derive(Clone, Debug)]
pub struct MeshView<'a> {
    /// Vertex positions.
    pub positions: Cow<'a, [[f32; 3]]>,
    /// Vertex normals.
    pub normals: Cow<'a, [[f32; 3]]>,
    /// Triangles.
    pub triangles: Cow<'a, [[u32; 3]]>,
    /// Per-triangle flags.
    pub triangle_flags: Cow<'a, [u8]>,
    /// Per-vertex albedo, if stored.
    pub albedo: Option<Cow<'a, [[f32; 3]]>>,
}

impl MeshData {
    /// Writes the mesh sections, uncompressed so readers map them directly.
    pub fn write<W: Write>(&self, w: &mut ContainerWriter<W>) -> Result<()> {
        let nv = self.positions.len();
        if self.normals.len() != nv || self.albedo.as_ref().is_some_and(|a| a.len() != nv) {
            return Err(ContainerError::InvalidInput(
                "normals and albedo need one row per vertex".into(),
            ));
        }
        if self.triangle_flags.len() != self.triangles.len() {
            return Err(ContainerError::InvalidInput(
                "triangle_flags needs one byte per triangle".into(),
            ));
        }
        if let Some(t) = self
            .triangles
            .iter()
            .find(|t| t.iter().any(|&v| v as usize >= nv))
        {
            return Err(ContainerError::InvalidInput(format!(
                "triangle {t:?} indexes past {nv} vertices"
            )));
        }
        let flat = |v: &[[f32; 3]]| -> Vec<f32> { v.iter().flatten().copied().collect() };
        w.write_section(
            kinds::MESH_POSITIONS,
            DType::F32,
            3,
            &flat(&self.positions),
            Storage::Raw,
        )?;
        w.write_section(
            kinds::MESH_NORMALS,
            DType::F32,
            3,
            &flat(&self.normals),
            Storage::Raw,
        )?;
        let tris: Vec<u32> = self.triangles.iter().flatten().copied().collect();
        w.write_section(kinds::MESH_TRIANGLES, DType::U32, 3, &tris, Storage::Raw)?;
        w.write_section(
            kinds::MESH_TRIANGLE_FLAGS,
            DType::U8,
            1,
            &self.triangle_flags,
            Storage::Raw,
        )?;
        if let Some(a) = &self.albedo {
            w.write_section(kinds::MESH_ALBEDO, DType::F32, 3, &flat(a), Storage::Raw)?;
        }
        Ok(())
    }
}

impl Container {
    /// The mesh, or `None` when the file has no mesh sections. Counts are checked against each
    /// other; triangle indices are checked by [`Container::validate`].
    pub fn mesh(&self) -> Result<Option<MeshView<'_>>> {
        if self.section(kinds::MESH_POSITIONS).is_none() {
            return Ok(None);
        }
        const W: &str = "mesh";
        let positions: Cow<'_, [[f32; 3]]> = self.read_all(kinds::MESH_POSITIONS)?;
        let normals: Cow<'_, [[f32; 3]]> = self.read_all(kinds::MESH_NORMALS)?;
        let triangles: Cow<'_, [[u32; 3]]> = self.read_all(kinds::MESH_TRIANGLES)?;
        let triangle_flags: Cow<'_, [u8]> = self.read_all(kinds::MESH_TRIANGLE_FLAGS)?;
        let albedo = match self.section(kinds::MESH_ALBEDO) {
            Some(_) => Some(self.read_all::<[f32; 3]>(kinds::MESH_ALBEDO)?),
            None => None,
        };
        let nv = positions.len() as u64;
        if normals.len() as u64 != nv {
            return Err(count_mismatch(
                W,
                "mesh.normals",
                normals.len() as u64,
                "mesh.positions",
                nv,
            ));
        }
        if let Some(a) = &albedo
            && a.len() as u64 != nv
        {
            return Err(count_mismatch(
                W,
                "mesh.albedo",
                a.len() as u64,
                "mesh.positions",
                nv,
            ));
        }
        if triangle_flags.len() != triangles.len() {
            return Err(count_mismatch(
                W,
                "mesh.triangle_flags",
                triangle_flags.len() as u64,
                "mesh.triangles",
                triangles.len() as u64,
            ));
        }
        Ok(Some(MeshView {
            positions,
            normals,
            triangles,
            triangle_flags,
            albedo,
        }))
    }
}
