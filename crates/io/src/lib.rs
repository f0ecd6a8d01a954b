//! Files around the `.sslf` container: HDR images (OpenEXR, Radiance `.hdr`), 8-bit
//! PPM/PGM images, meshes (OBJ, glTF), the scene file and the capture sidecar.
//!
//! Everything here converts between files and plain in-memory values (vectors of
//! positions and triangles, RGB pixel vectors, serde structs); nothing renders. Writes are
//! atomic: a temporary file in the destination folder is renamed over the target, so a
//! failed write never leaves a half-written file behind.

mod atomic;
mod error;
pub mod hdr;
pub mod ldr;
pub mod mesh;
pub mod scene;
pub mod sidecar;

pub use atomic::{write_atomic, write_json_atomic};
pub use error::IoError;

/// Result type of this crate.
pub type Result<T> = std::result::Result<T, IoError>;
