//! The sections of a light field (spec §6): plain data to write, typed views to read.
//!
//! This layer knows which arrays a scene surface light field consists of and how they relate
//! (counts, offsets, index ranges); it does not know what the numbers mean as light.

pub mod kdtree;
pub mod mesh;
pub mod metadata;
pub mod probes;
pub mod tables;

use crate::error::{ContainerError, Result};

/// Checks that CSR `offsets` start at 0, never decrease and end at `total`.
pub(crate) fn check_offsets(offsets: &[u64], total: u64, what: &str) -> Result<()> {
    if offsets.first() != Some(&0)
        || offsets.last() != Some(&total)
        || offsets.windows(2).any(|w| w[0] > w[1])
    {
        return Err(ContainerError::format(
            what,
            0,
            format!(
                "offsets must rise from 0 to {total} ({} offsets)",
                offsets.len()
            ),
        ));
    }
    Ok(())
}

/// The error for sections of one group whose row counts disagree.
pub(crate) fn count_mismatch(what: &str, a: &str, na: u64, b: &str, nb: u64) -> ContainerError {
    ContainerError::format(what, 0, format!("{a} has {na} rows but {b} has {nb}"))
}

impl crate::reader::Container {
    /// Copies every known section, through the typed views, into `w` (recompressing with `w`'s
    /// options). Sections of unknown kinds are dropped. Used to recompress files and by the
    /// write-read-write round-trip checks.
    pub fn copy_into<W: std::io::Write>(
        &self,
        w: &mut crate::writer::ContainerWriter<W>,
    ) -> Result<()> {
        let half = w.options().half_radiance;
        if let Some(m) = self.mesh()? {
            mesh::MeshData {
                positions: m.positions.to_vec(),
                normals: m.normals.to_vec(),
                triangles: m.triangles.to_vec(),
                triangle_flags: m.triangle_flags.to_vec(),
                albedo: m.albedo.as_ref().map(|a| a.to_vec()),
            }
            .write(w)?;
        }
        if let Some(t) = self.tables()? {
            let tables = (0..t.len())
                .map(|i| t.table(i))
                .collect::<Result<Vec<_>>>()?;
            tables::TablesData { tables }.write(w, half)?;
        }
        if let Some(p) = self.probes()? {
            let mut pw = w.begin_probes(half)?;
            for i in 0..p.len() {
                let mut r = p.record(i);
                let img = p.image(i)?;
                // `image` applied the scale; store radiance with scale 1 (the writer rescales
                // half-float probes again where needed).
                r.scale = 1.0;
                pw.push(r, &img)?;
            }
            pw.finish()?;
        }
        if let Some(k) = self.kdtree()? {
            kdtree::KdTreeData {
                index: k.index.to_vec(),
                positions: k.positions.to_vec(),
                axes: k.axes.to_vec(),
            }
            .write(w)?;
        }
        self.metadata()?.write(w)
    }
}
