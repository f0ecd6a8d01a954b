//! The `.sslf` container: a scene surface light field on disk.
//!
//! This crate knows bytes, not light. It writes and reads the sections that format-spec/
//! describes — the scene mesh, per-vertex radiance tables in CSR layout, light probes and their
//! kd-tree, MessagePack metadata — with checked decoding of untrusted files, lazy chunked reads
//! through a memory map, and atomic, deterministic, streaming writes.
//!
//! The modules follow the file: [`header`] (header and footer), [`section`] (the section table
//! and kinds), [`chunk`] (chunk index), [`codec`] (shuffle and zstd), [`schema`] (what the
//! sections mean together), [`reader`], [`writer`], [`validate`].

// File values are little-endian (format-spec/container.md) and the reader hands decoded bytes
// to callers as native `f32`, `u32` and `f16` slices (bytemuck casts, no per-value swap): right
// on little-endian targets only, so say so at build time rather than misread files.
#[cfg(target_endian = "big")]
compile_error!(
    "sslf-container reads the file's little-endian values as native ones: big-endian targets \
     are not supported"
);

pub mod bytes;
mod cache;
pub mod chunk;
pub mod codec;
pub mod error;
pub mod fuzzing;
pub mod header;
mod kernels;
pub mod limits;
mod mapped;
pub mod reader;
pub mod schema;
pub mod section;
pub mod synthetic;
pub mod validate;
pub mod writer;

pub use error::{ContainerError, Result};
pub use kernels::simd_path;
pub use limits::Limits;
pub use reader::{Container, ReadStats};
pub use schema::kdtree::{KdTreeArrays, KdTreeData};
pub use schema::mesh::{FLAG_LIGHT_SOURCE, MeshData, MeshView};
pub use schema::metadata::{Color, Coordinates, Metadata, Provenance, Reconstruction, SourceFile};
pub use schema::probes::{ProbeRecord, ProbeWriter, ProbesView};
pub use schema::tables::{TableData, TablesData, TablesView};
pub use section::{Codec, DType, Filter, Kind, SectionEntry, kinds};
pub use validate::ValidationReport;
pub use writer::{
    ContainerWriter, FileWriter, PARTIAL_PREFIX, STALE_PARTIAL_AGE, Storage, WriteOptions,
    remove_stale_partials,
};
