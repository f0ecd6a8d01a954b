//! Panoramas (lat-long, angular map, any conventions.md §4 projection) rendered at any point
//! from the light field alone.

use sslf_model::sampling::{square_strata, stratified_offset};
use std::sync::atomic::{AtomicUsize, Ordering};

use glam::Vec3;
use rand::RngExt;
use rayon::prelude::*;
use sslf_model::projection::{Projection, in_missing_cone};
use sslf_model::{HdrImage, Pose};

use crate::error::{ReaderError, Result};
use crate::radiance::{RaySource, ResolveSettings, Resolver, Scratch};
use crate::scene::{LightFieldScene, ReaderPlan};
use crate::{Progress, sample_rng};

/// A panorama to render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PanoramaRequest {
    /// Centre of projection and world-from-probe rotation (conventions.md §2).
    pub pose: Pose,
    /// Image projection.
    pub projection: Projection,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Missing-cone half-angle around probe −Z, radians (0 = none); its pixels are black.
    pub missing_cone: f32,
    /// Rays per pixel: 1 is the pixel centre; more are jittered over the pixel (stratified
    /// on a √spp grid when spp is a perfect square), a box filter like the simulator's.
    pub spp: u32,
    /// Rays per pixel for a pixel across a light's edge: one whose first `spp` rays found
    /// both a light (a light-source triangle or an opening) and something else is rendered
    /// again with this many (when more than `spp`), so that a lamp or a window tens of times
    /// brighter than the room around it takes its true share of the pixel.
    pub edge_spp: u32,
    /// Seed of the jitter.
    pub seed: u64,
    /// Indirect resampling settings.
    pub resolve: ResolveSettings,
}

impl RenderedPanorama {
    /// Whether pixel `k`'s centre ray shows a light: a light-source triangle (its tables) or
    /// an opening (it leaves the mesh: sky, sun).
    pub fn is_light(&self, k: usize) -> bool {
        matches!(
            self.sources.get(k),
            Some(Some(RaySource::LightSource | RaySource::Leaving))
        )
    }

    /// Whether pixel `k`'s centre ray hit a light-source triangle.
    pub fn is_light_source(&self, k: usize) -> bool {
        matches!(self.sources.get(k), Some(Some(RaySource::LightSource)))
    }
}

impl PanoramaRequest {
    /// A lat-long panorama at `position` with identity rotation, one ray per pixel.
    pub fn lat_long(position: Vec3, width: u32, height: u32) -> Self {
        PanoramaRequest {
            pose: Pose::at(position),
            projection: Projection::LatLong,
            width,
            height,
            missing_cone: 0.0,
            spp: 1,
            edge_spp: 1,
            seed: 0,
            resolve: ResolveSettings::default(),
        }
    }

    fn validate(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 || self.width > 16384 || self.height > 16384 {
            return Err(ReaderError::Invalid(format!(
                "panorama size {}×{} (1 … 16384 each)",
                self.width, self.height
            )));
        }
        crate::check_range("spp", self.spp, 1, crate::MAX_SPP)?;
        crate::check_range("edge spp", self.edge_spp, 1, crate::MAX_SPP)?;
        if !self.pose.position.is_finite() {
            return Err(ReaderError::Invalid("non-finite panorama position".into()));
        }
        self.pose.validate()?;
        self.resolve.validate()
    }
}

/// A rendered panorama.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderedPanorama {
    /// Radiance per pixel (black where invalid or without an estimate).
    pub image: HdrImage,
    /// Whether each pixel's centre has a direction (inside the projection, outside the cone).
    pub valid: Vec<bool>,
    /// Where each pixel's centre ray was resolved from (`None` for invalid pixels).
    pub sources: Vec<Option<RaySource>>,
    /// Valid pixels with at least one sample without an estimate (no probe within d sees it).
    pub uncovered: usize,
    /// Valid pixels with a sample that left the mesh in a direction no probe saw out in,
    /// filled from the distant-light map's seen cells around the gap: the capture holds no
    /// measurement of what they show.
    pub gap_filled: usize,
    /// Pixels rendered again with `edge_spp` rays (across a light's edge).
    pub edge_pixels: usize,
    /// The effects used.
    pub plan: ReaderPlan,
}

/// Rays per pixel across a light-source triangle's edge in a check and a render by default
/// ([`PanoramaRequest::edge_spp`]): 32 × 32 strata, so that a lamp hundreds of times brighter
/// than the ceiling beside it takes its share of an edge pixel to within a stratum row of the
/// edge (1/1024 of the pixel per stratum it crosses). The battery's open box
/// (`sslf check --spp 64 --edge-spp N`): held-out error in excess of the floor 0.061 at 256,
/// 0.041 at 1024. `reproduce.rs`'s edge test holds it against that many rays everywhere.
/// Pixels across only an opening's edge get [`OPENING_EDGE_SHARE`] times fewer.
pub const DEFAULT_EDGE_SPP: u32 = 1024;

/// How many times fewer rays than `edge_spp` a pixel across only an opening's edge (a window
/// frame against the sky) gets: on the sample room, 1024 rays in each doubled the check's time
/// (18 s → 36 s) for 0.0005 of its held-out error.
pub const OPENING_EDGE_SHARE: u32 = 4;

/// Rays for a pixel across only an opening's edge, given `spp` and `edge_spp`
/// ([`OPENING_EDGE_SHARE`]; more than `spp`, so the pixel is still rendered again).
pub fn opening_edge_spp(spp: u32, edge_spp: u32) -> u32 {
    (edge_spp / OPENING_EDGE_SHARE).max(spp.saturating_add(1))
}

/// The `Estimate::sources` bit of a surface point the sun falls on ([`crate::sun`]).
const SUNLIT_BIT: u8 = 16;
/// The `Estimate::sources` bit of a surface point in the sun's shadow.
const SHADOWED_BIT: u8 = 32;

/// One bit per ray source, to record which answered a pixel's rays.
fn source_bit(s: RaySource) -> u8 {
    match s {
        RaySource::LightSource => 1,
        RaySource::Probes => 2,
        RaySource::Leaving => 4,
        RaySource::None => 8,
    }
}

/// Renders `req` from `scene`. Parallel over rows, identical on any thread count.
pub fn render_panorama(
    scene: &LightFieldScene,
    req: &PanoramaRequest,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<RenderedPanorama> {
    req.validate()?;
    let mut plan = scene.plan(None);
    let (w, h) = (req.width, req.height);
    // Leaving rays are resolved by Eq. 6 from the probes that see out the same way (the
    // sun in the pixel that holds it, seen or not from each probe); a direction no probe
    // sees out in is read from the distant-light map, solved from every probe (built on the
    // first such ray: it decodes every probe).
    if plan.probes {
        plan.reasons.push(
            "a leaving ray no probe answers is read from the distant-light map (the seen cells around it, within 22°)".into(),
        );
    }
    let resolver = Resolver::new(scene, req.resolve, &plan);
    let key = 0x9A40_0000_u64 ^ (u64::from(w) << 32 | u64::from(h));
    let ray = |px: f32, py: f32| -> Option<Vec3> {
        let d = req.projection.image_to_dir(px, py, w, h)?;
        if in_missing_cone(d, req.missing_cone) {
            return None;
        }
        req.pose.dir_to_world(d).try_normalize()
    };
    // `n` rays stratified over pixel (i, j) whose centre ray is `centre`, random streams
    // from sample `offset` on.
    let estimate = |i: u32, j: u32, centre: Vec3, n: u32, offset: u32, scratch: &mut Scratch| {
        let pixel = u64::from(j) * u64::from(w) + u64::from(i);
        let strata = square_strata(n);
        let mut est = Estimate {
            mean: [0.0; 3],
            sources: 0,
            first: RaySource::None,
            uncovered: false,
            gap: false,
        };
        let mut acc = [0.0f64; 3];
        for s in 0..n {
            let d = if n == 1 {
                centre
            } else {
                let mut rng = sample_rng(req.seed, key, pixel, u64::from(offset + s));
                let (jx, jy) = (rng.random::<f32>(), rng.random::<f32>());
                let (fx, fy) = stratified_offset(s, strata, jx, jy);
                ray(i as f32 + fx, j as f32 + fy).unwrap_or(centre)
            };
            let hit = scene
                .caster
                .closest_hit(req.pose.position, d, f32::INFINITY);
            let mut r = resolver.resolve(req.pose.position, d, hit.as_ref(), false, scratch);
            if r.radiance.is_none() && hit.is_none() && plan.probes {
                let far = scene.distant_map().ok().flatten();
                if let Some(v) = far.and_then(|m| m.radiance_near(d, crate::distant::GAP_CELLS)) {
                    r.radiance = Some(v);
                    r.source = RaySource::Leaving;
                    est.gap = true;
                }
            }
            est.sources |= source_bit(r.source)
                | match r.sunlit {
                    Some(true) => SUNLIT_BIT,
                    Some(false) => SHADOWED_BIT,
                    None => 0,
                };
            if s == 0 {
                est.first = r.source;
            }
            match r.radiance {
                Some(v) => {
                    for c in 0..3 {
                        acc[c] += v[c] as f64;
                    }
                }
                None => est.uncovered = true,
            }
        }
        est.mean = acc.map(|a| (a / f64::from(n.max(1))) as f32);
        est
    };
    let done = AtomicUsize::new(0);
    // Per pixel: its estimate and its centre ray's source; `None` outside the image's
    // valid region.
    let rows: Vec<Vec<Option<(Estimate, RaySource)>>> = (0..h)
        .into_par_iter()
        .map(|j| {
            let mut scratch = Scratch::default();
            let row = (0..w)
                .map(|i| {
                    let centre = ray(i as f32 + 0.5, j as f32 + 0.5)?;
                    let est = estimate(i, j, centre, req.spp, 0, &mut scratch);
                    // The centre ray's source (the first ray when it is the only one).
                    let source = if req.spp == 1 {
                        est.first
                    } else {
                        resolver
                            .radiance(req.pose.position, centre, &mut scratch)
                            .source
                    };
                    Some((est, source))
                })
                .collect();
            let k = done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(Progress::Step {
                what: "panorama rows",
                done: k,
                total: h as usize,
            });
            row
        })
        .collect();
    let mut pixels: Vec<Option<(Estimate, RaySource)>> = rows.into_iter().flatten().collect();
    // A pixel across a light's edge (a light-source triangle or an opening beside something
    // else) holds light tens of times brighter than the room in part of it, and its few rays
    // decide the share. Such a pixel (its rays found both, or it borders a pixel whose rays
    // differ from its own in finding a light: an edge that clips a corner) is rendered again
    // with `edge_spp` rays on streams independent of the first.
    let mut refined = 0;
    if req.edge_spp > req.spp {
        let edge: Vec<(u32, bool)> = edge_pixels(&pixels, w, h);
        refined = edge.len();
        let opening_spp = opening_edge_spp(req.spp, req.edge_spp);
        let again: Vec<(u32, Estimate)> = edge
            .par_iter()
            .map_init(Scratch::default, |scratch, &(k, lamp)| {
                let (i, j) = (k % w, k / w);
                // An edge pixel is a valid one: its centre ray exists.
                let centre = ray(i as f32 + 0.5, j as f32 + 0.5)?;
                let n = if lamp { req.edge_spp } else { opening_spp };
                Some((k, estimate(i, j, centre, n, req.spp, scratch)))
            })
            .flatten()
            .collect();
        for (k, est) in again {
            if let Some(p) = pixels[k as usize].as_mut() {
                p.0 = est;
            }
        }
    }
    let mut out = RenderedPanorama {
        image: HdrImage::new(w, h),
        valid: Vec::with_capacity((w * h) as usize),
        sources: Vec::with_capacity((w * h) as usize),
        uncovered: 0,
        gap_filled: 0,
        edge_pixels: refined,
        plan,
    };
    for (k, p) in pixels.into_iter().enumerate() {
        out.valid.push(p.is_some());
        out.sources.push(p.map(|p| p.1));
        if let Some((est, _)) = p {
            out.image.pixels[k] = est.mean;
            out.uncovered += est.uncovered as usize;
            out.gap_filled += est.gap as usize;
        }
    }
    scene.read_failure()?;
    Ok(out)
}

/// One pixel's estimate.
#[derive(Clone, Copy, Debug)]
struct Estimate {
    /// Mean radiance over its rays (a ray without an estimate counts as black).
    mean: [f32; 3],
    /// Which sources answered its rays, a bit each ([`source_bit`]).
    sources: u8,
    /// The first ray's source.
    first: RaySource,
    /// Whether a ray had no estimate.
    uncovered: bool,
    /// Whether a ray was filled from the distant map around a gap no probe saw out through.
    gap: bool,
}

/// Pixels across a light's edge: whose rays found both a light (light-source triangle or
/// opening) and something else, or surface the sun falls on and surface in its shadow, or
/// that border (8-neighbourhood) a pixel that differs from them in finding a light at all or
/// sunlit surface; each with whether it or a neighbour found a light-source triangle (else
/// only openings or the sun's patches).
fn edge_pixels(pixels: &[Option<(Estimate, RaySource)>], w: u32, h: u32) -> Vec<(u32, bool)> {
    let bright = source_bit(RaySource::LightSource) | source_bit(RaySource::Leaving);
    let lamp_bit = source_bit(RaySource::LightSource);
    let sources = |k: usize| pixels[k].map(|p| p.0.sources);
    let mut out = Vec::new();
    for j in 0..h as i64 {
        for i in 0..w as i64 {
            let k = (j * w as i64 + i) as usize;
            let Some((est, _)) = pixels[k] else { continue };
            let sun = |s: u8| s & SUNLIT_BIT != 0;
            let mixed = est.sources & bright != 0
                && est.sources & !bright & !(SUNLIT_BIT | SHADOWED_BIT) != 0
                || (sun(est.sources) && est.sources & SHADOWED_BIT != 0);
            let own = est.sources & bright != 0;
            let (mut borders, mut lamp) = (false, est.sources & lamp_bit != 0);
            for dj in -1..=1i64 {
                for di in -1..=1i64 {
                    let (x, y) = (i + di, j + dj);
                    if !((0..w as i64).contains(&x) && (0..h as i64).contains(&y)) {
                        continue;
                    }
                    if let Some(s) = sources((y * w as i64 + x) as usize) {
                        borders |= (s & bright != 0) != own || sun(s) != sun(est.sources);
                        lamp |= s & lamp_bit != 0;
                    }
                }
            }
            if mixed || borders {
                out.push((k as u32, lamp));
            }
        }
    }
    out
}
