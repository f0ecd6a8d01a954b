//! The crate's single error type.

use thiserror::Error;

/// Everything that can go wrong in the light-field model.
///
/// One enum for the whole crate so callers match on one type; `#[non_exhaustive]` so new
/// failure modes can be added without a breaking change.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A mesh's triangle refers to a vertex index that does not exist.
    #[error(
        "triangle {triangle} refers to vertex {vertex}, but the mesh has {vertex_count} vertices"
    )]
    VertexOutOfRange {
        /// The offending triangle.
        triangle: u32,
        /// The out-of-range vertex index.
        vertex: u32,
        /// How many vertices the mesh has.
        vertex_count: usize,
    },
    /// A coordinate, direction or value is NaN or infinite where a finite number is required.
    #[error("non-finite value in {what} at index {index}")]
    NonFinite {
        /// Which array or argument held it.
        what: &'static str,
        /// Its index in that array (0 for a scalar argument).
        index: usize,
    },
    /// Two arrays that must have the same length do not.
    #[error("length mismatch: {what} has {got} entries, expected {expected}")]
    LengthMismatch {
        /// Which array.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length it should have.
        expected: usize,
    },
    /// An argument is outside its documented domain.
    #[error("invalid argument {what}: {reason}")]
    InvalidArgument {
        /// The argument.
        what: &'static str,
        /// Why it is invalid.
        reason: String,
    },
    /// A matrix that must be invertible (a pose) is singular.
    #[error("singular matrix in {what}")]
    Singular {
        /// Which matrix.
        what: &'static str,
    },
    /// A table was given no samples, or no usable (finite, non-negative) samples.
    #[error("radiance table has no usable samples")]
    EmptyTable,
    /// A table's stored (plain-data) form is inconsistent.
    #[error("invalid radiance table: {0}")]
    InvalidTable(String),
    /// A kd-tree's stored arrays break the layout rules of conventions.md §6.
    #[error("invalid kd-tree: {0}")]
    InvalidKdTree(String),
    /// Spade rejected a point during triangulation.
    #[error("triangulation failed: {0}")]
    Triangulation(String),
}
