use std::path::PathBuf;

/// Everything that can go wrong reading or writing the files this crate handles.
///
/// Every variant names the file, so a message can be acted on without a backtrace.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// The operating system refused to open, read, write or rename a file.
    #[error("{path}: {source}")]
    File {
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// An OpenEXR file could not be decoded or encoded.
    #[error("{path}: OpenEXR: {message}")]
    Exr {
        /// The file concerned.
        path: PathBuf,
        /// What the `exr` crate reported.
        message: String,
    },
    /// An OBJ file could not be parsed.
    #[error("{path}: OBJ: {message}")]
    Obj {
        /// The file concerned.
        path: PathBuf,
        /// What `tobj` reported.
        message: String,
    },
    /// A glTF file could not be parsed or its buffers could not be loaded.
    #[error("{path}: glTF: {message}")]
    Gltf {
        /// The file concerned.
        path: PathBuf,
        /// What the `gltf` crate reported.
        message: String,
    },
    /// A JSON file (scene file, sidecar) is malformed or does not match its schema.
    #[error("{path}: JSON: {source}")]
    Json {
        /// The file concerned.
        path: PathBuf,
        /// What serde_json reported (with line and column).
        #[source]
        source: serde_json::Error,
    },
    /// A Bundler `bundle.out` text could not be parsed ([`crate::bundler::parse_bundle_out`];
    /// [`crate::bundler::read_bundle_out`] names the file).
    #[error("bundle.out line {line}: {reason}")]
    Bundler {
        /// 1-based line number where the problem was found.
        line: usize,
        /// What was expected or wrong.
        reason: String,
    },
    /// The file parsed but its content is invalid (a value out of range, an unknown name,
    /// a size mismatch).
    #[error("{path}: {message}")]
    Invalid {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong, in words.
        message: String,
    },
    /// A count or size read from the file exceeds a field of [`Limits`](crate::Limits): the
    /// file is refused before anything is allocated for it.
    #[error("{path}: {what} = {value} {unit} exceeds the limit of {limit} (Limits::{name})")]
    Limit {
        /// The file concerned.
        path: PathBuf,
        /// The field or quantity, as the file spells it (e.g. `capture.probes.width ×
        /// height`).
        what: String,
        /// Its value (products saturate at `u64::MAX`).
        value: u64,
        /// Unit of `value` and `limit` (`"pixels"`, `"bytes"`, …).
        unit: &'static str,
        /// The limit exceeded.
        limit: u64,
        /// Name of the [`Limits`](crate::Limits) field holding the limit.
        name: &'static str,
    },
}

impl IoError {
    pub(crate) fn file(path: &std::path::Path, source: std::io::Error) -> Self {
        Self::File {
            path: path.to_path_buf(),
            source,
        }
    }

    pub(crate) fn invalid(path: &std::path::Path, message: impl Into<String>) -> Self {
        Self::Invalid {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}
