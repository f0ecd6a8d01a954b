//! A deterministic capture simulator: physically based HDR light probes, exposure brackets,
//! light slabs, ILF planes and ground-truth views of virtual objects, rendered from a scene
//! file (`format-spec/scene.md`) with sidecars (`format-spec/sidecar.md`).
//!
//! The renderer ([`render`]) is a path tracer on Lambertian surfaces with next-event
//! estimation; [`plan::analyse`] decides first which effects the scene needs and why
//! (area lights, sun, environment, number of bounces), so nothing is simulated that cannot
//! contribute. [`capture::capture`] renders a whole capture plan.

pub mod camera;
pub mod capture;
mod error;
pub mod plan;
pub mod render;
pub mod scene;

pub use capture::{CaptureSummary, Progress, capture, capture_scene_file};
pub use error::SimError;
pub use plan::{EffectOverrides, EffectPlan, RenderSettings, analyse};
pub use scene::Scene;
