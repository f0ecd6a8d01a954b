//! The crate's single error type.

use std::path::PathBuf;

/// Everything that can stop a conversion. Each variant names the item (probe, file, triangle)
/// so the message can be acted on without a backtrace.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConvertError {
    /// The manifest could not be read or does not parse against the schema.
    #[error("{path}: {message}")]
    Manifest {
        /// The manifest file.
        path: PathBuf,
        /// What is wrong (serde's message with line and column, or a rule of manifest.md).
        message: String,
    },
    /// A file named by the manifest does not exist or cannot be read.
    #[error("{item}: cannot read {path}: {source}")]
    MissingFile {
        /// The manifest item that names it (`patch-x:10`, `mesh`, …).
        item: String,
        /// The resolved path.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// An image, mesh or bundle file exists but cannot be decoded.
    #[error("{item}: {source}")]
    Decode {
        /// The manifest item.
        item: String,
        /// What the decoder reported (it names the file).
        #[source]
        source: sslf_io::IoError,
    },
    /// An image has another size than the manifest declares.
    #[error("{item}: {path} is {got_width}×{got_height}, the manifest declares {width}×{height}")]
    ImageSize {
        /// The manifest item.
        item: String,
        /// The image file.
        path: PathBuf,
        /// Size found.
        got_width: u32,
        /// Size found.
        got_height: u32,
        /// Size declared.
        width: u32,
        /// Size declared.
        height: u32,
    },
    /// An image holds NaN or infinite pixels (and `repair_nonfinite` is off).
    #[error(
        "{item}: {path} has {count} non-finite pixel values (first at column {column}, row {row}); \
         set parameters.repair_nonfinite to replace them by 0"
    )]
    NonFinitePixels {
        /// The manifest item.
        item: String,
        /// The image file.
        path: PathBuf,
        /// Number of non-finite channel values.
        count: usize,
        /// Column of the first one.
        column: u32,
        /// Row of the first one.
        row: u32,
    },
    /// Too many pixels of a bracket are saturated even in its shortest exposure.
    #[error(
        "{item}: {count} of {valid} pixels ({percent:.2} %) are saturated even in the shortest \
         exposure ({shortest} s); the bracket cannot measure them (limit: \
         parameters.max_saturated_fraction)"
    )]
    SaturatedBracket {
        /// The manifest item.
        item: String,
        /// Saturated pixels.
        count: usize,
        /// Valid pixels.
        valid: usize,
        /// `100 · count / valid`.
        percent: f64,
        /// The shortest exposure time, seconds.
        shortest: f32,
    },
    /// A bracket is malformed (exposure times, sizes, response).
    #[error("{item}: {message}")]
    Bracket {
        /// The manifest item.
        item: String,
        /// What is wrong.
        message: String,
    },
    /// A manifest item is inconsistent (an unknown projection, a file list of the wrong
    /// length, a bad pattern).
    #[error("{item}: {message}")]
    Invalid {
        /// The manifest item.
        item: String,
        /// What is wrong.
        message: String,
    },
    /// A pose (or a stage transform, or M₁) is not a rotation, or is not finite.
    #[error("{item}: {message}")]
    Pose {
        /// The manifest item.
        item: String,
        /// What is wrong.
        message: String,
    },
    /// A probe lies outside the mesh's bounding box.
    #[error(
        "{item}: probe at {position:?} lies outside the mesh bounds {min:?} … {max:?} \
         (wrong units, transform or pose?)"
    )]
    OutsideMesh {
        /// The probe.
        item: String,
        /// Its position.
        position: [f32; 3],
        /// Mesh bounds, lower corner (padded).
        min: [f32; 3],
        /// Mesh bounds, upper corner (padded).
        max: [f32; 3],
    },
    /// Two probes stand at the same place.
    #[error("{first} and {second} are at the same position {position:?} (within {tolerance:e})")]
    DuplicatePosition {
        /// One probe.
        first: String,
        /// The other.
        second: String,
        /// Where.
        position: [f32; 3],
        /// The distance below which positions count as the same.
        tolerance: f32,
    },
    /// The mesh is unusable (no triangles, bad indices, non-finite positions).
    #[error("mesh {path}: {message}")]
    Mesh {
        /// The mesh file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A Bundler `bundle.out` file could not be used.
    #[error("{path}: {message}")]
    Bundler {
        /// The bundle file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The capture is valid but nothing can be built from it (no probes, no light source).
    #[error("{0}")]
    Empty(String),
    /// The model rejected data (a table, the mesh, a probe) while building or writing.
    #[error("{what}: {source}")]
    Model {
        /// What was being built or written.
        what: String,
        /// The model's error.
        #[source]
        source: sslf_model::ModelError,
    },
    /// The output path cannot be written (checked before any work starts).
    #[error("output {path}: {message}")]
    Output {
        /// The output file.
        path: PathBuf,
        /// Why it cannot be written.
        message: String,
    },
    /// Writing the output failed (nothing is left at the output path).
    #[error("writing {path}: {source}")]
    Write {
        /// The output file.
        path: PathBuf,
        /// The light field's (model or container) error.
        #[source]
        source: sslf_field::FieldError,
    },
}

impl ConvertError {
    /// The error for a failed write of the output at `path`, for `map_err`.
    pub(crate) fn writing(
        path: &std::path::Path,
    ) -> impl Fn(sslf_field::FieldError) -> Self + Copy + '_ {
        move |source| ConvertError::Write {
            path: path.to_path_buf(),
            source,
        }
    }

    pub(crate) fn model(what: impl Into<String>, source: sslf_model::ModelError) -> Self {
        ConvertError::Model {
            what: what.into(),
            source,
        }
    }
}
