//! The summary of a conversion: what was found and written, and how long each stage took.

use std::fmt;
use std::path::PathBuf;

use crate::validate::ImageRepairs;

/// Time and throughput of one stage.
#[derive(Clone, Debug, PartialEq)]
pub struct StageTime {
    /// Stage name (`validate`, `merge`, `extract`, `tables`, `probes`, `write`).
    pub name: &'static str,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Items processed (see `unit`).
    pub items: u64,
    /// What an item is (`probes`, `rays`, `segments`, …).
    pub unit: &'static str,
}

/// What [`crate::convert`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// The container written.
    pub output: PathBuf,
    /// Probes written.
    pub probes: usize,
    /// Of which merged from brackets.
    pub bracketed_probes: usize,
    /// Probes left out as duplicates of an earlier probe's position.
    pub dropped_duplicates: Vec<String>,
    /// Mesh vertices.
    pub mesh_vertices: usize,
    /// Mesh triangles written (after dropping degenerate ones).
    pub mesh_triangles: usize,
    /// Degenerate triangles dropped (repair).
    pub dropped_degenerate: usize,
    /// Light-source triangles, as indices into the written mesh.
    pub light_triangles: Vec<u32>,
    /// Light-source triangles, as indices into the mesh file.
    pub light_triangles_original: Vec<u32>,
    /// Vertices of the light-source triangles (anisotropic point lights).
    pub light_vertices: usize,
    /// The light-source selection rule used.
    pub light_selection: crate::manifest::LightSelection,
    /// Its threshold: an apparent albedo (`emission`), a bright fraction (`bright-fraction`)
    /// or a hit count (`hit-count`).
    pub selection_threshold: f64,
    /// The energy test's verdict on every candidate triangle (`emission` only; triangles as
    /// indices into the written mesh).
    pub light_tests: Vec<sslf_model::emission::EmissionVerdict>,
    /// Bright pixels cast onto the mesh.
    pub rays_cast: u64,
    /// Of which hit nothing (left the mesh, e.g. through a window opening).
    pub rays_escaped: u64,
    /// Probes whose image had no Otsu threshold (constant image).
    pub probes_without_threshold: usize,
    /// Radiance tables written.
    pub tables: usize,
    /// Light-source vertices no probe sees (no table).
    pub vertices_without_samples: usize,
    /// Samples per written table.
    pub samples_per_table: Vec<usize>,
    /// Probes used for the tables.
    pub table_probes: usize,
    /// Pixel repairs, counted in pass 1 (each image's first decode).
    pub repairs: ImageRepairs,
    /// Eq. 6's d stored in the metadata.
    pub max_distance: f32,
    /// k stored in the metadata.
    pub k: u32,
    /// Bytes of the input image files.
    pub input_image_bytes: u64,
    /// Bytes of the container.
    pub output_bytes: u64,
    /// Per stage, in order.
    pub stages: Vec<StageTime>,
}

impl Summary {
    /// (min, mean, max) samples per table; zeros without tables.
    pub fn samples_stats(&self) -> (usize, f64, usize) {
        let s = &self.samples_per_table;
        if s.is_empty() {
            return (0, 0.0, 0);
        }
        let min = s.iter().copied().min().unwrap_or(0);
        let max = s.iter().copied().max().unwrap_or(0);
        (min, s.iter().sum::<usize>() as f64 / s.len() as f64, max)
    }

    /// Total seconds over the stages.
    pub fn total_seconds(&self) -> f64 {
        self.stages.iter().map(|s| s.seconds).sum()
    }
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (smin, smean, smax) = self.samples_stats();
        writeln!(f, "wrote {}", self.output.display())?;
        writeln!(
            f,
            "probes              {} ({} merged from brackets; {} duplicates dropped{}{})",
            self.probes,
            self.bracketed_probes,
            self.dropped_duplicates.len(),
            if self.dropped_duplicates.is_empty() {
                ""
            } else {
                ": "
            },
            self.dropped_duplicates.join(", ")
        )?;
        writeln!(
            f,
            "mesh                {} vertices, {} triangles ({} degenerate dropped)",
            self.mesh_vertices, self.mesh_triangles, self.dropped_degenerate
        )?;
        writeln!(
            f,
            "light sources       {} triangles, {} vertices ({} threshold {:.3}; {} bright rays, {} left the mesh)",
            self.light_triangles.len(),
            self.light_vertices,
            self.light_selection.name(),
            self.selection_threshold,
            self.rays_cast,
            self.rays_escaped
        )?;
        writeln!(
            f,
            "tables              {} (samples per table min {smin}, mean {smean:.1}, max {smax}; from {} probes; {} vertices unseen)",
            self.tables, self.table_probes, self.vertices_without_samples
        )?;
        writeln!(
            f,
            "repairs             {} non-finite, {} negative values set to 0; {} saturated bracket pixels at the upper bound",
            self.repairs.nonfinite, self.repairs.negative, self.repairs.saturated
        )?;
        writeln!(
            f,
            "indirect (Eq. 6)    d = {}, k = {}",
            self.max_distance, self.k
        )?;
        let ratio = if self.input_image_bytes > 0 {
            self.output_bytes as f64 / self.input_image_bytes as f64
        } else {
            0.0
        };
        writeln!(
            f,
            "sizes               input images {:.2} MiB, container {:.2} MiB ({ratio:.2}×)",
            self.input_image_bytes as f64 / 1048576.0,
            self.output_bytes as f64 / 1048576.0
        )?;
        writeln!(f, "stage        seconds   items")?;
        for s in &self.stages {
            let rate = if s.seconds > 0.0 {
                format!("{:.3e} {}/s", s.items as f64 / s.seconds, s.unit)
            } else {
                String::new()
            };
            writeln!(
                f,
                "{:<10} {:>9.3}   {} {} {}",
                s.name, s.seconds, s.items, s.unit, rate
            )?;
        }
        writeln!(f, "total      {:>9.3}", self.total_seconds())
    }
}
