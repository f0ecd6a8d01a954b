//! Caps on what an untrusted input file may make this crate allocate or compute.
//!
//! Modelled on image-rs's `Limits`: every count and size read from a file (image
//! dimensions, vertex and triangle counts, list lengths, grid sizes, samples per pixel) is
//! checked against a [`Limits`] before anything is allocated for it, and the memory a read
//! will need is estimated from those counts and checked against one allocation budget. A
//! file over a limit is refused with [`IoError::Limit`](crate::IoError::Limit), which names
//! the file, the field, the value and the limit.
//!
//! Every reader has a `*_with(…, &Limits)` form; the plain form uses [`Limits::default()`].

use std::fmt::Display;
use std::path::Path;

use crate::{IoError, Result};

/// Caps on what one input file may make a reader allocate or a capture plan ask for.
///
/// The defaults accept every input this project produces or ships with a wide margin (the
/// sample scenes use probes of at most 128 × 72 pixels, 4096 spp, 6 × 6 grids and meshes
/// under 50 K triangles) and keep one read under 2 GiB of memory, so a hostile or corrupt
/// file fails fast with an error instead of aborting the process on a failed allocation or
/// running for hours. Change a field on a copy of the default to accept larger inputs:
///
/// ```
/// let mut limits = sslf_io::Limits::default();
/// limits.max_pixels = 1 << 30;
/// limits.max_alloc_bytes = 16 << 30;
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct Limits {
    /// Largest input file of any kind, in bytes (checked on the open file before reading).
    ///
    /// Default 1 GiB: the largest inputs expected are 16 K × 8 K environment maps, 512 MiB as
    /// flat Radiance RGBE and 768 MiB as uncompressed half-float RGB OpenEXR (compressed ones
    /// are smaller).
    pub max_file_bytes: u64,
    /// Largest text file parsed whole into structures: scene files, sidecars, the JSON of a
    /// glTF file and OBJ material (`.mtl`) libraries, in bytes.
    ///
    /// Default 64 MiB: the project's scene files and sidecars are a few KiB, a glTF scene of
    /// 100 K nodes a few tens of MiB. Parsed structures can take several times their text.
    pub max_text_bytes: u64,
    /// Largest image, in pixels (width × height): image files, sidecar image sizes, probe,
    /// slab and camera resolutions in a capture plan.
    ///
    /// Default 2^28 = 268 435 456 (16 K × 16 K; a 16 K × 8 K lat-long map, the largest HDRI
    /// commonly published, is half of it). An `f32` RGB image of that size takes 3 GiB, so
    /// for HDR images [`max_alloc_bytes`](Self::max_alloc_bytes) binds first, at 178 M pixels;
    /// this cap bounds the dimensions themselves, whatever the bytes per pixel.
    pub max_pixels: u64,
    /// Most triangles of one mesh file, or of all the meshes of a scene together (after
    /// polygon fans and glTF instancing).
    ///
    /// Default 2^24 = 16 777 216: 0.5 GiB as [`MeshSoup`](crate::mesh::MeshSoup) (a
    /// glTF file reaches it within the budget). Parsing OBJ holds far more (`tobj`'s face
    /// list and per-vertex maps, bounded at about 400 bytes a triangle), so under the
    /// default budget an OBJ file is limited to about 5 M triangles by
    /// [`max_alloc_bytes`](Self::max_alloc_bytes).
    pub max_triangles: u64,
    /// Most vertices of one mesh file, or of all the meshes of a scene together.
    ///
    /// Default 2^24 = 16 777 216, as [`max_triangles`](Self::max_triangles).
    pub max_vertices: u64,
    /// Most entries of one list or grid: probes of a stage group, held-out positions,
    /// cameras of a light slab, probes of an ILF plane, bracketed probes × exposures, images
    /// of a sidecar.
    ///
    /// Default 2^20 = 1 048 576, far above any capture (the samples use at most 36 images a
    /// set) and small enough that a per-entry plan stays in the megabytes.
    pub max_count: u64,
    /// Most samples per pixel a scene file may ask for (`render.spp`, an object view's
    /// `spp`).
    ///
    /// Default 65 536, the reader's own cap (the committed references use 3136).
    pub max_spp: u32,
    /// Overall allocation budget: the bytes one read may allocate in total, for what it
    /// returns and its intermediate buffers, estimated from the counts in the file before
    /// anything is allocated. For a capture plan, the bytes of each output set as `f32` RGB
    /// (readers such as [`read_image_set`](crate::sidecar::read_image_set) load a set whole).
    ///
    /// Default 2 GiB in total: what a workstation or CI runner can give one input without
    /// swapping, and twice a 16 K × 8 K `f32` environment map.
    pub max_alloc_bytes: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_file_bytes: 1 << 30,
            max_text_bytes: 64 << 20,
            max_pixels: 1 << 28,
            max_triangles: 1 << 24,
            max_vertices: 1 << 24,
            max_count: 1 << 20,
            max_spp: 1 << 16,
            max_alloc_bytes: 2 << 30,
        }
    }
}

/// Which field of [`Limits`] a check is against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Cap {
    FileBytes,
    TextBytes,
    Pixels,
    Triangles,
    Vertices,
    Count,
    Spp,
    AllocBytes,
}

impl Limits {
    /// The limit, its field name and the unit of the values checked against it.
    fn cap(&self, cap: Cap) -> (u64, &'static str, &'static str) {
        match cap {
            Cap::FileBytes => (self.max_file_bytes, "max_file_bytes", "bytes"),
            Cap::TextBytes => (self.max_text_bytes, "max_text_bytes", "bytes"),
            Cap::Pixels => (self.max_pixels, "max_pixels", "pixels"),
            Cap::Triangles => (self.max_triangles, "max_triangles", "triangles"),
            Cap::Vertices => (self.max_vertices, "max_vertices", "vertices"),
            Cap::Count => (self.max_count, "max_count", "entries"),
            Cap::Spp => (u64::from(self.max_spp), "max_spp", "samples per pixel"),
            Cap::AllocBytes => (self.max_alloc_bytes, "max_alloc_bytes", "bytes"),
        }
    }

    /// `Ok` when `value` is within the limit `cap`; else an [`IoError::Limit`] naming `path`
    /// and `what` (the field, as the file spells it).
    pub(crate) fn check(
        &self,
        path: &Path,
        cap: Cap,
        what: impl Display,
        value: u64,
    ) -> Result<()> {
        let (limit, name, unit) = self.cap(cap);
        if value <= limit {
            return Ok(());
        }
        Err(IoError::Limit {
            path: path.to_path_buf(),
            what: what.to_string(),
            value,
            unit,
            limit,
            name,
        })
    }

    /// This budget less what has already been used: for a read that is one part of a larger
    /// one (the meshes of a scene), so the parts together stay within the limits.
    pub(crate) fn less(&self, triangles: u64, vertices: u64, bytes: u64) -> Limits {
        Limits {
            max_triangles: self.max_triangles.saturating_sub(triangles),
            max_vertices: self.max_vertices.saturating_sub(vertices),
            max_alloc_bytes: self.max_alloc_bytes.saturating_sub(bytes),
            ..self.clone()
        }
    }
}

/// Bytes of one decoded `f32` RGB pixel (`[f32; 3]`).
pub(crate) const RGB_F32_BYTES: u64 = 12;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_names_file_field_value_and_limit() {
        let l = Limits::default();
        assert!(
            l.check(Path::new("s.json"), Cap::Pixels, "w × h", 1 << 28)
                .is_ok()
        );
        let e = l
            .check(
                Path::new("scene.json"),
                Cap::Pixels,
                "capture.probes.width × height",
                4_294_836_225,
            )
            .unwrap_err();
        assert!(matches!(
            e,
            IoError::Limit {
                limit: 268_435_456,
                name: "max_pixels",
                ..
            }
        ));
        assert_eq!(
            e.to_string(),
            "scene.json: capture.probes.width × height = 4294836225 pixels exceeds the limit \
             of 268435456 (Limits::max_pixels)"
        );
    }

    #[test]
    fn less_subtracts_without_wrapping() {
        let l = Limits::default().less(10, 1 << 30, 5);
        assert_eq!(l.max_triangles, (1 << 24) - 10);
        assert_eq!(l.max_vertices, 0);
        assert_eq!(l.max_alloc_bytes, (2 << 30) - 5);
        assert_eq!(l.max_pixels, 1 << 28);
    }
}
