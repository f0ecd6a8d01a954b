//! The scene surface light field model (Yu, Zhou, Hu, Zhao, Opt. Eng. 52(12), 2013).
//!
//! The mathematics the converters and the reader share, with no file I/O:
//! - [`image`]: linear HDR images in memory; [`camera`]: the pinhole camera of object views;
//! - [`brdf`]: the glossy (GGX) reflectance of virtual objects, one definition for the
//!   simulator's truth and the reader;
//! - [`projection`]: probe pixel ↔ direction (Eq. 1, Eq. 5; conventions.md §2–4), bilinear
//!   lookup, pixel solid angles;
//! - [`mesh`] and [`raycast`]: the scene mesh and watertight ray casting over an obvhs BVH;
//! - [`pose`]: stage positions (Eq. 2), pose composition (Eq. 3), Bundler `bundle.out`;
//! - [`table`]: angular radiance tables (Sec. 3.1.3; conventions.md §5);
//! - [`kdtree`] and [`idw`]: the probe index (conventions.md §6) and indirect light (Eq. 6);
//!   [`idw_reach`]: Eq. 6's default maximum distance from the probes' spacing;
//! - [`lights`]: light-source extraction (Sec. 3.1.1), Otsu on log luminance;
//! - [`light_read`]: a light source's radiance read out of the probes for its tables
//!   (Sec. 3.1.2), pixels across its edge solved together;
//! - [`emission`]: the energy test that tells emitters from lit surfaces (`πL/E` from the
//!   probes);
//!
//! Pure mathematics: no files, no container. The light field in a `.sslf` file is
//! `sslf-field`'s.
//!
//! Geometry follows `format-spec/conventions.md` (normative).

pub mod brdf;
pub mod camera;
pub mod emission;
pub mod error;
mod hint;
pub mod idw;
pub mod idw_reach;
pub mod image;
pub mod kdtree;
pub mod light_read;
pub mod lights;
pub mod mesh;
pub mod pose;
pub mod projection;
pub mod raycast;
pub mod sampling;
pub mod table;

pub use error::ModelError;
pub use idw::{IdwQuery, IdwSample, idw_estimate, idw_weights};
pub use image::HdrImage;
pub use kdtree::{KdTree, KdTreeView, Neighbor};
pub use light_read::{LightGroups, LightReader, ProbeLights};
pub use lights::{
    LightExtraction, ProbeView, extract_light_triangles, extract_light_triangles_with,
    light_source_vertices,
};
pub use mesh::Mesh;
pub use pose::{Pose, stage_positions};
pub use projection::{Projection, from_spherical, sample_bilinear, sample_world, spherical_angles};
pub use raycast::{Hit, RayCaster};
pub use table::{RadianceTable, TableArrays, interpolate_over_triangle, vertex_samples};
