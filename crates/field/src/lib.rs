//! The light field as stored in a `.sslf` container, typed and checked: the one layer between
//! the container (bytes, sections, checksums) and its users (the converters, the reader).
//!
//! [`LightField`] opens a file, checks the value rules of its small sections once
//! (format-spec/container.md §6) and hands out model types (`sslf_model::Mesh`, radiance
//! tables, [`ProbeInfo`], probe images, the kd-tree searched in place); [`LightFieldWriter`]
//! streams model types into a new file. `sslf-model` itself is pure mathematics and knows no
//! files.

mod error;
pub mod store;

pub use error::{FieldError, Result};
pub use store::{LightField, LightFieldWriter, ProbeInfo, ProbeStream, StoredKdTree};
