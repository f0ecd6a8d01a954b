//! Per-vertex radiance tables in CSR layout: shared sample and triangle arrays, offsets per table.

use std::borrow::Cow;
use std::io::Write;

use crate::error::{ContainerError, Result};
use crate::reader::Container;
use crate::section::{DType, kinds};
use crate::writer::{ContainerWriter, Storage};

use super::{check_offsets, count_mismatch};

/// One vertex's table as plain data.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TableData {
    /// The mesh vertex the table belongs to.
    pub vertex: u32,
    /// Axis of the angular parameterization (unit, world frame).
    pub axis: [f32; 3],
    /// Unit sample directions leaving the vertex (world frame).
    pub directions: Vec<[f32; 3]>,
    /// Sample coordinates in the angular parameterization.
    pub coords: Vec<[f32; 2]>,
    /// RGB radiance of each sample.
    pub radiance: Vec<[f32; 3]>,
    /// Delaunay triangles over the samples, as indices into this table's samples.
    pub triangles: Vec<[u32; 3]>,
}

/// All tables of a light field, to write.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TablesData {
    /// The tables, in increasing vertex order.
    pub tables: Vec<TableData>,
}

impl TablesData {
    /// Writes the table sections: per-table arrays uncompressed, per-sample arrays chunked with
    /// chunk boundaries on table boundaries so one table decodes one chunk. Radiance is stored as
    /// f16 when `half` is set and every value fits, else f32; the type used is returned.
    pub fn write<W: Write>(&self, w: &mut ContainerWriter<W>, half: bool) -> Result<DType> {
        let n = self.tables.len();
        let mut vertices = Vec::with_capacity(n);
        let mut axes = Vec::with_capacity(n);
        let mut sample_offsets = vec![0u64];
        let mut triangle_offsets = vec![0u64];
        let (mut dirs, mut coords, mut rad, mut tris) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for t in &self.tables {
            let ns = t.directions.len();
            if t.coords.len() != ns || t.radiance.len() != ns {
                return Err(ContainerError::InvalidInput(format!(
                    "table of vertex {}: sample arrays differ in length",
                    t.vertex
                )));
            }
            if vertices.last().is_some_and(|&v| v >= t.vertex) {
                return Err(ContainerError::InvalidInput(
                    "tables must be in strictly increasing vertex order".into(),
                ));
            }
            if t.triangles.iter().flatten().any(|&i| i as usize >= ns) {
                return Err(ContainerError::InvalidInput(format!(
                    "table of vertex {}: triangle index past its samples",
                    t.vertex
                )));
            }
            vertices.push(t.vertex);
            axes.push(t.axis);
            dirs.extend_from_slice(&t.directions);
            coords.extend_from_slice(&t.coords);
            rad.extend_from_slice(&t.radiance);
            tris.extend_from_slice(&t.triangles);
            sample_offsets.push(dirs.len() as u64);
            triangle_offsets.push(tris.len() as u64);
        }
        w.write_section(
            kinds::TABLE_VERTICES,
            DType::U32,
            1,
            &vertices,
            Storage::Raw,
        )?;
        w.write_section(kinds::TABLE_AXES, DType::F32, 3, &axes, Storage::Raw)?;
        w.write_section(
            kinds::TABLE_SAMPLE_OFFSETS,
            DType::U64,
            1,
            &sample_offsets,
            Storage::Raw,
        )?;
        w.write_section(
            kinds::TABLE_TRIANGLE_OFFSETS,
            DType::U64,
            1,
            &triangle_offsets,
            Storage::Raw,
        )?;
        w.write_chunked(
            kinds::TABLE_SAMPLE_DIRECTIONS,
            DType::F32,
            3,
            &dirs,
            &sample_offsets,
        )?;
        w.write_chunked(
            kinds::TABLE_SAMPLE_COORDS,
            DType::F32,
            2,
            &coords,
            &sample_offsets,
        )?;
        let flat: &[f32] = bytemuck::cast_slice(&rad);
        let dtype = if half && crate::writer::fits_f16(flat) {
            let h: Vec<[u16; 3]> = rad
                .iter()
                .map(|r| r.map(|v| ::half::f16::from_f32(v).to_bits()))
                .collect();
            w.write_chunked(
                kinds::TABLE_SAMPLE_RADIANCE,
                DType::F16,
                3,
                &h,
                &sample_offsets,
            )?;
            DType::F16
        } else {
            w.write_chunked(
                kinds::TABLE_SAMPLE_RADIANCE,
                DType::F32,
                3,
                &rad,
                &sample_offsets,
            )?;
            DType::F32
        };
        w.write_chunked(
            kinds::TABLE_TRIANGLES,
            DType::U32,
            3,
            &tris,
            &triangle_offsets,
        )?;
        Ok(dtype)
    }
}

/// The tables of a container: the small per-table arrays are read at once, each table's samples
/// on demand.
#[derive(Debug)]
pub struct TablesView<'a> {
    container: &'a Container,
    /// Vertex of each table, strictly increasing.
    pub vertices: Cow<'a, [u32]>,
    /// Axis of each table.
    pub axes: Cow<'a, [[f32; 3]]>,
    /// CSR offsets into the sample arrays.
    pub sample_offsets: Cow<'a, [u64]>,
    /// CSR offsets into the triangle array.
    pub triangle_offsets: Cow<'a, [u64]>,
}

impl<'a> TablesView<'a> {
    /// Number of tables.
    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    /// True when there are no tables.
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    /// The table index of `vertex`, if it has one.
    pub fn find(&self, vertex: u32) -> Option<usize> {
        self.vertices.binary_search(&vertex).ok()
    }

    /// Table `i`, decoding only the chunks that hold it.
    pub fn table(&self, i: usize) -> Result<TableData> {
        let c = self.container;
        if i >= self.len() {
            return Err(ContainerError::format(
                "table",
                0,
                format!("no table {i} of {}", self.len()),
            ));
        }
        let s = self.sample_offsets[i]..self.sample_offsets[i + 1];
        let t = self.triangle_offsets[i]..self.triangle_offsets[i + 1];
        let directions = c
            .read_f32_rows::<3>(kinds::TABLE_SAMPLE_DIRECTIONS, s.clone())?
            .into_owned();
        let coords = c
            .read_f32_rows::<2>(kinds::TABLE_SAMPLE_COORDS, s.clone())?
            .into_owned();
        let radiance = c
            .read_f32_rows::<3>(kinds::TABLE_SAMPLE_RADIANCE, s.clone())?
            .into_owned();
        let triangles = c
            .read_rows::<[u32; 3]>(kinds::TABLE_TRIANGLES, t)?
            .into_owned();
        let n = s.end - s.start;
        if let Some(bad) = triangles.iter().flatten().find(|&&v| u64::from(v) >= n) {
            return Err(ContainerError::format(
                "table.triangles",
                c.section(kinds::TABLE_TRIANGLES).map_or(0, |e| e.offset),
                format!("table {i} has a triangle index {bad} past its {n} samples"),
            ));
        }
        Ok(TableData {
            vertex: self.vertices[i],
            axis: self.axes[i],
            directions,
            coords,
            radiance,
            triangles,
        })
    }
}

impl Container {
    /// The radiance tables, or `None` when the file has none. Offsets are checked here, so that
    /// [`TablesView::table`] only reads ranges that exist.
    pub fn tables(&self) -> Result<Option<TablesView<'_>>> {
        if self.section(kinds::TABLE_VERTICES).is_none() {
            return Ok(None);
        }
        const W: &str = "tables";
        let vertices: Cow<'_, [u32]> = self.read_all(kinds::TABLE_VERTICES)?;
        let axes: Cow<'_, [[f32; 3]]> = self.read_all(kinds::TABLE_AXES)?;
        let sample_offsets: Cow<'_, [u64]> = self.read_all(kinds::TABLE_SAMPLE_OFFSETS)?;
        let triangle_offsets: Cow<'_, [u64]> = self.read_all(kinds::TABLE_TRIANGLE_OFFSETS)?;
        let n = vertices.len() as u64;
        if axes.len() as u64 != n {
            return Err(count_mismatch(
                W,
                "table.axes",
                axes.len() as u64,
                "table.vertices",
                n,
            ));
        }
        if sample_offsets.len() as u64 != n + 1 || triangle_offsets.len() as u64 != n + 1 {
            return Err(count_mismatch(
                W,
                "table offsets",
                sample_offsets.len() as u64,
                "table.vertices + 1",
                n + 1,
            ));
        }
        let ns = self.rows(kinds::TABLE_SAMPLE_DIRECTIONS);
        for k in [kinds::TABLE_SAMPLE_COORDS, kinds::TABLE_SAMPLE_RADIANCE] {
            if self.section(k).is_none() {
                return Err(ContainerError::MissingSection(
                    k.info().map_or("", |i| i.name),
                ));
            }
            if self.rows(k) != ns {
                return Err(count_mismatch(
                    W,
                    &k.name(),
                    self.rows(k),
                    "table.sample_directions",
                    ns,
                ));
            }
        }
        check_offsets(&sample_offsets, ns, "table.sample_offsets")?;
        check_offsets(
            &triangle_offsets,
            self.rows(kinds::TABLE_TRIANGLES),
            "table.triangle_offsets",
        )?;
        if vertices.windows(2).any(|w| w[0] >= w[1]) {
            return Err(ContainerError::format(
                "table.vertices",
                0,
                "vertices must be strictly increasing",
            ));
        }
        Ok(Some(TablesView {
            container: self,
            vertices,
            axes,
            sample_offsets,
            triangle_offsets,
        }))
    }
}
