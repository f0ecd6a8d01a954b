/// Everything that can go wrong simulating a capture.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// Reading the scene, its meshes or maps, or writing an output, failed.
    #[error(transparent)]
    Io(#[from] sslf_io::IoError),
    /// The model rejected a value (a pose, a mesh).
    #[error(transparent)]
    Model(#[from] sslf_model::ModelError),
    /// The scene or the capture request is inconsistent.
    #[error("{0}")]
    Invalid(String),
    /// An output folder could not be created.
    #[error("{path}: {source}")]
    Dir {
        /// The folder.
        path: std::path::PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}
