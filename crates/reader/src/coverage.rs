//! How much of the view out of the room's openings the capture saw: a measure of the
//! capture itself, made without any held-out view.
//!
//! A viewer anywhere in the room looks out of a window through directions that depend on
//! where it stands; a probe pixel measures the distant light only in the directions it sees
//! out in. Where a viewer looks out in a direction no probe saw, the reader has no
//! measurement and fills the direction from the sky around it (`sslf check`'s `gap`
//! column); no reconstruction can recover what is there. This module samples viewpoints in
//! the room's free space (uniform in the mesh's bounding box, kept where the nearest probe
//! sees them, so inside closed objects and outside the walls do not count) and directions
//! uniform on the sphere from each, and counts the rays that leave the mesh and the share of
//! them whose direction some probe saw out in.

use glam::Vec3;
use rayon::prelude::*;

use crate::distant::DistantMap;
use crate::scene::LightFieldScene;
use crate::splitmix;

/// Viewpoints [`opening_coverage`] samples by default.
pub const COVERAGE_VIEWPOINTS: u32 = 512;
/// Rays per viewpoint by default: with 512 viewpoints, about a million rays, of which the
/// sample room sends about 2 % out of its window (some 24 000: the share they give is known
/// to well under ±1 %). They take about 0.1 s.
pub const COVERAGE_RAYS: u32 = 2048;
/// Candidate points tried per viewpoint before giving up (a mesh whose bounding box is
/// mostly solid, or whose probes see little of it).
const TRIES_PER_VIEWPOINT: u32 = 64;

/// What [`opening_coverage`] counted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OpeningCoverage {
    /// Viewpoints found in the room's free space.
    pub viewpoints: u32,
    /// Rays cast from them that left the mesh.
    pub leaving: u64,
    /// Of those, rays whose direction some probe saw out in (a seen cell of the map).
    pub seen: u64,
}

impl OpeningCoverage {
    /// Share of the leaving rays that a probe saw out in; `None` when no ray left.
    pub fn share(&self) -> Option<f64> {
        (self.leaving > 0).then(|| self.seen as f64 / self.leaving as f64)
    }
}

/// A uniform value in [0, 1) from a hash.
fn unit(h: u64) -> f32 {
    (h >> 40) as f32 / (1u64 << 24) as f32
}

/// Counts, from `viewpoints` points of the room's free space with `rays` directions each,
/// the rays that leave the mesh and those `map` holds a measurement for. Deterministic for
/// a `seed`, whatever the thread count.
pub fn opening_coverage(
    scene: &LightFieldScene,
    map: &DistantMap,
    viewpoints: u32,
    rays: u32,
    seed: u64,
) -> OpeningCoverage {
    let (lo, hi) = scene.mesh.positions.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    let tree = scene.tree();
    let counts: Vec<(bool, u64, u64)> = (0..viewpoints)
        .into_par_iter()
        .map_with(Vec::new(), |near, v| {
            let mut h = splitmix(seed ^ 0xC0FE_4A6E_0000_0000 ^ u64::from(v));
            let mut next = || {
                h = splitmix(h);
                unit(h)
            };
            let Some(p) = (0..TRIES_PER_VIEWPOINT).find_map(|_| {
                let p = lo + (hi - lo) * Vec3::new(next(), next(), next());
                tree.as_ref()?.knn(p, 1, f32::INFINITY, near);
                let probe = scene.probe_position(near.first()?.probe)?;
                (!scene.caster.segment_occluded(probe, p)).then_some(p)
            }) else {
                return (false, 0, 0);
            };
            let (mut leaving, mut seen) = (0u64, 0u64);
            for _ in 0..rays {
                let z = 1.0 - 2.0 * next();
                let phi = std::f32::consts::TAU * next();
                let r = (1.0 - z * z).max(0.0).sqrt();
                let d = Vec3::new(r * phi.cos(), r * phi.sin(), z);
                if scene.caster.occluded(p, d, f32::INFINITY) {
                    continue;
                }
                leaving += 1;
                seen += map.radiance(d).is_some() as u64;
            }
            (true, leaving, seen)
        })
        .collect();
    counts.iter().fold(
        OpeningCoverage {
            viewpoints: 0,
            leaving: 0,
            seen: 0,
        },
        |mut c, &(found, l, s)| {
            c.viewpoints += found as u32;
            c.leaving += l;
            c.seen += s;
            c
        },
    )
}
