//! The reference reader of `.sslf` scene surface light fields (Yu, Zhou, Hu, Zhao, Opt. Eng.
//! 52(12), 2013, Sec. 3–4): render from the container alone and check against ground truth.
//!
//! - [`scene`]: the light field loaded for rendering (mesh, ray caster, light-source tables,
//!   probes decoded on demand through the memory map, the stored kd-tree) and the
//!   [`ReaderPlan`] of the effects it calls for;
//! - [`radiance`]: radiance along a ray — light-source triangles from their vertex tables
//!   (Sec. 3.1.3), everything else by the paper's indirect resampling (Sec. 3.2, Fig. 11,
//!   Eq. 6) from the probes nearest the viewer that see the hit point;
//! - [`distant`] and [`sun`]: the light arriving through openings, and where its sun falls;
//!   [`coverage`]: how much of the view out of the openings the capture saw;
//! - [`panorama`]: lat-long or angular-map panoramas at any point; [`plane`]: an ILF plane of
//!   them written as the folder the ILF converter reads back (`sslf export ilf`);
//! - [`object`]: a virtual Lambertian mesh lit by the light field (Fig. 13–14): direct,
//!   indirect, both, and composited over the room;
//! - [`mod@check`]: renders at a sidecar's positions and compares with its reference images;
//!   [`composite`]: scores an object composited on a plate, region by region;
//! - [`tonemap`] and [`output`]: EXR and tone-mapped PNG files, written atomically;
//! - [`query`]: single and batched queries over plain arrays, for bindings (the C ABI).
//!
//! Every render is deterministic per seed and independent of the thread count: each pixel
//! and sample has its own random stream.

pub mod check;
pub mod composite;
pub mod coverage;
pub mod distant;
mod error;
pub mod figure;
pub mod metrics;
pub mod object;
pub mod output;
pub mod panorama;
pub mod plane;
pub mod query;
pub mod radiance;
pub mod scene;
pub mod sun;
pub mod tonemap;

pub use check::{CheckReport, CheckSettings, check};
pub use composite::{CompositeScore, composite_score};
pub use coverage::{OpeningCoverage, opening_coverage};
pub use distant::{DistantMap, DistantSettings};
pub use error::{ReaderError, Result};
pub use metrics::{ImageScore, ObjectScore, SCORE_BLOCK, object_block_score, object_score};
pub use object::{
    ObjectRender, ObjectRequest, PinholeView, SceneObject, SceneObjectView, VirtualObject,
    render_object,
};
pub use panorama::{PanoramaRequest, RenderedPanorama, render_panorama};
pub use query::LightFieldQuery;
pub use radiance::{RaySource, ResolveSettings, Resolver};
pub use scene::{LightFieldScene, ReaderPlan};

/// What a long-running call reports while it runs (as `sslf-sim` does).
#[derive(Clone, Copy, Debug)]
pub enum Progress<'a> {
    /// A line to show (the effect plan, a step starting).
    Message(&'a str),
    /// One more unit of a step is done.
    Step {
        /// The step's name.
        what: &'a str,
        /// Units done.
        done: usize,
        /// Units in the step.
        total: usize,
    },
}

/// A progress callback that ignores everything.
pub fn no_progress(_: Progress<'_>) {}

pub(crate) use sslf_model::sampling::splitmix;

/// Checks that request setting `what` lies in `lo ..= hi`, with an error that says so.
pub(crate) fn check_range(what: &str, value: u32, lo: u32, hi: u32) -> Result<()> {
    if (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(ReaderError::Invalid(format!(
            "{what} = {value} ({lo} … {hi})"
        )))
    }
}

/// Most samples per pixel a request may ask for.
pub(crate) const MAX_SPP: u32 = 65536;

/// The random stream of one pixel sample of one image.
pub(crate) fn sample_rng(seed: u64, image_key: u64, pixel: u64, sample: u64) -> rand_pcg::Pcg64Mcg {
    use rand::SeedableRng;
    let mut h = splitmix(seed ^ 0x5EAD_E45E_ED00_0001);
    h = splitmix(h ^ image_key);
    h = splitmix(h ^ pixel);
    h = splitmix(h ^ sample.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    rand_pcg::Pcg64Mcg::seed_from_u64(h)
}
