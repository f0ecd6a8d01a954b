//! The crate's single error type.

use std::path::PathBuf;

use thiserror::Error;

/// Everything that can go wrong while reading, rendering or checking a light field.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ReaderError {
    /// The light-field model rejected the data (mesh, tables, kd-tree).
    #[error(transparent)]
    Model(#[from] sslf_model::ModelError),
    /// The light field could not be read from its container.
    #[error(transparent)]
    Field(#[from] sslf_field::FieldError),
    /// Reading or writing an image, mesh or sidecar failed.
    #[error(transparent)]
    Io(#[from] sslf_io::IoError),
    /// The container could not be read.
    #[error(transparent)]
    Container(#[from] sslf_container::ContainerError),
    /// A request (size, position, setting) is outside its documented domain.
    #[error("invalid request: {0}")]
    Invalid(String),
    /// The container lacks something the request needs.
    #[error("the light field cannot serve this request: {0}")]
    Missing(String),
    /// A file or folder operation failed.
    #[error("{}: {source}", path.display())]
    File {
        /// The path.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// PNG encoding failed.
    #[error("{}: PNG encoding failed: {message}", path.display())]
    Png {
        /// The path written.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
}

/// Result type of this crate.
pub type Result<T> = std::result::Result<T, ReaderError>;
