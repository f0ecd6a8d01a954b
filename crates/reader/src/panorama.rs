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
    /// The effects used.
    pub plan: ReaderPlan,
}

/// How far (in cells of the distant-light map, 0.7° each at its default size) a leaving ray
/// that no probe answers looks for a seen cell: 32 cells, about 22°, the width of the gaps a
/// capture on stage lines leaves in a window's sky.
const GAP_CELLS: u32 = 32;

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
            "a leaving ray no probe answers is read from the distant-light map (its nearest seen cell within 22°)".into(),
        );
    }
    let resolver = Resolver::new(scene, req.resolve, &plan);
    let strata = square_strata(req.spp);
    let key = 0x9A40_0000_u64 ^ (u64::from(w) << 32 | u64::from(h));
    let ray = |px: f32, py: f32| -> Option<Vec3> {
        let d = req.projection.image_to_dir(px, py, w, h)?;
        if in_missing_cone(d, req.missing_cone) {
            return None;
        }
        req.pose.dir_to_world(d).try_normalize()
    };
    let done = AtomicUsize::new(0);
    type Px = ([f32; 3], bool, Option<RaySource>, bool);
    let rows: Vec<Vec<Px>> = (0..h)
        .into_par_iter()
        .map(|j| {
            let mut scratch = Scratch::default();
            let row = (0..w)
                .map(|i| {
                    let Some(centre) = ray(i as f32 + 0.5, j as f32 + 0.5) else {
                        return ([0.0; 3], false, None, false);
                    };
                    let pixel = u64::from(j) * u64::from(w) + u64::from(i);
                    let mut acc = [0.0f64; 3];
                    let mut source = RaySource::None;
                    let mut uncovered = false;
                    for s in 0..req.spp {
                        let d = if req.spp == 1 {
                            centre
                        } else {
                            let mut rng = sample_rng(req.seed, key, pixel, u64::from(s));
                            let (jx, jy) = (rng.random::<f32>(), rng.random::<f32>());
                            let (fx, fy) = stratified_offset(s, strata, jx, jy);
                            ray(i as f32 + fx, j as f32 + fy).unwrap_or(centre)
                        };
                        let hit = scene
                            .caster
                            .closest_hit(req.pose.position, d, f32::INFINITY);
                        let mut r = resolver.resolve(
                            req.pose.position,
                            d,
                            hit.as_ref(),
                            false,
                            &mut scratch,
                        );
                        if r.radiance.is_none() && hit.is_none() && plan.probes {
                            let far = scene.distant_map().ok().flatten();
                            if let Some(v) = far.and_then(|m| m.radiance_near(d, GAP_CELLS)) {
                                r.radiance = Some(v);
                                r.source = RaySource::Leaving;
                            }
                        }
                        if s == 0 && req.spp == 1 {
                            source = r.source;
                        }
                        match r.radiance {
                            Some(v) => {
                                for c in 0..3 {
                                    acc[c] += v[c] as f64;
                                }
                            }
                            None => uncovered = true,
                        }
                    }
                    if req.spp > 1 {
                        source = resolver
                            .radiance(req.pose.position, centre, &mut scratch)
                            .source;
                    }
                    let n = req.spp as f64;
                    (acc.map(|a| (a / n) as f32), true, Some(source), uncovered)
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
    let mut out = RenderedPanorama {
        image: HdrImage::new(w, h),
        valid: Vec::with_capacity((w * h) as usize),
        sources: Vec::with_capacity((w * h) as usize),
        uncovered: 0,
        plan,
    };
    for (k, (v, valid, source, unc)) in rows.into_iter().flatten().enumerate() {
        out.image.pixels[k] = v;
        out.valid.push(valid);
        out.sources.push(source);
        out.uncovered += unc as usize;
    }
    Ok(out)
}
