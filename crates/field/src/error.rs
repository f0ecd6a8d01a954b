//! The crate's single error type.

use thiserror::Error;

/// What can go wrong reading or writing a light field.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum FieldError {
    /// The container refused the file or a section of it (bytes, checksums, value rules).
    #[error(transparent)]
    Container(#[from] sslf_container::ContainerError),
    /// The data does not make model objects (a table, a tree, a probe's projection code).
    #[error(transparent)]
    Model(#[from] sslf_model::ModelError),
}

/// This crate's result type.
pub type Result<T> = std::result::Result<T, FieldError>;
