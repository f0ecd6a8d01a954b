//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong reading, validating or writing a `.sslf` container.
///
/// Errors about file contents name the structure (`where_`), the byte offset in the file and what
/// was wrong, so that a damaged file can be diagnosed without a debugger.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ContainerError {
    /// An operating-system error on `path`.
    #[error("{path}: {source}")]
    Io {
        /// The file being read or written.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not a `.sslf` container, or its header or footer is damaged.
    #[error("{where_} at offset {offset}: {what}")]
    Format {
        /// The structure being decoded ("header", "footer", "section table", a section's name…).
        where_: String,
        /// Absolute byte offset in the file of the faulty field.
        offset: u64,
        /// What was wrong, in words.
        what: String,
    },
    /// The file was written by an incompatible major version of the format.
    #[error(
        "unsupported format version {major}.{minor}: this reader reads major version {supported}"
    )]
    UnsupportedVersion {
        /// Major version found in the file.
        major: u16,
        /// Minor version found in the file.
        minor: u16,
        /// The major version this reader implements.
        supported: u16,
    },
    /// A checksum did not match: the data was damaged after it was written.
    #[error(
        "{where_} at offset {offset}: checksum mismatch (stored {stored:#010x}, computed {computed:#010x})"
    )]
    Checksum {
        /// The section or chunk whose checksum failed.
        where_: String,
        /// Absolute byte offset of the checksummed bytes.
        offset: u64,
        /// The checksum recorded in the file.
        stored: u32,
        /// The checksum of the bytes as read.
        computed: u32,
    },
    /// Decoding would need more memory than the reader's [`Limits`](crate::Limits) allow.
    #[error(
        "{where_} at offset {offset}: needs {requested} bytes, over the limit of {limit} bytes ({what})"
    )]
    LimitExceeded {
        /// The section or chunk being decoded.
        where_: String,
        /// Absolute byte offset of its stored bytes.
        offset: u64,
        /// Bytes the file asks for.
        requested: u64,
        /// The configured limit.
        limit: u64,
        /// Which limit.
        what: &'static str,
    },
    /// A compressed section or chunk cannot decode to the length its table entry claims: its
    /// zstd frame header records no length or another one, or its stored bytes are too few to
    /// expand that far. Found before anything is allocated for it.
    #[error("{where_} at offset {offset}: the table claims {claimed} decoded bytes, but {what}")]
    DecodedSize {
        /// The section or chunk being decoded.
        where_: String,
        /// Absolute byte offset of its stored bytes.
        offset: u64,
        /// Decoded bytes the table (or chunk index) claims.
        claimed: u64,
        /// What the stored bytes say instead, in words.
        what: String,
    },
    /// A required section is absent.
    #[error("missing section {0}")]
    MissingSection(&'static str),
    /// The data handed to the writer is inconsistent (a bug in the caller, not in a file).
    #[error("invalid input to the writer: {0}")]
    InvalidInput(String),
}

impl ContainerError {
    /// Builds a [`ContainerError::Format`].
    pub(crate) fn format(where_: impl Into<String>, offset: u64, what: impl Into<String>) -> Self {
        ContainerError::Format {
            where_: where_.into(),
            offset,
            what: what.into(),
        }
    }

    /// Builds a [`ContainerError::Io`].
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        ContainerError::Io {
            path: path.into(),
            source,
        }
    }
}

/// Result with a [`ContainerError`].
pub type Result<T, E = ContainerError> = std::result::Result<T, E>;
