//! Radiance along a ray, from the light field alone.
//!
//! - A ray that hits the front of a **light-source triangle** takes the radiance of the
//!   triangle's three vertex tables in the direction back towards the viewer, blended with the
//!   hit's barycentric weights (Sec. 3.1.3, conventions.md §5).
//! - Any other hit point P is resolved by the paper's **indirect resampling** (Sec. 3.2,
//!   Fig. 11): the k probes nearest the *viewer* V (within the maximum distance d) that see P
//!   (unoccluded segment), each probe's pixel looking at P (the pixel the direction falls in,
//!   Sec. 3.1.2: a pixel is the mean over its footprint, so a one-pixel source keeps its
//!   power; bilinear reads spread it and blend across the edges the pixel tests below keep
//!   apart), weighted by Eq. 6 on the distance from V to the probe
//!   (conventions.md §7); if none within d sees P, by default the nearest beyond d that do
//!   ([`ResolveSettings::beyond_d`]).
//! - A ray that leaves the mesh (through an opening) is resolved the same way, P at infinity:
//!   the nearest probes whose own ray in that direction also leaves the mesh, looked up in that
//!   direction; when none within d does, the nearest beyond d that do (distant light does not
//!   depend on where it is seen from; Eq. 6 with d = ∞ weighs them by 1/D²).

use glam::Vec3;
use sslf_model::idw::{IdwSample, ZERO_DISTANCE_RELATIVE, idw_weights};
use sslf_model::kdtree::Neighbor;
use sslf_model::{Hit, interpolate_over_triangle};

use crate::scene::{LightFieldScene, ReaderPlan};
use crate::sun::{Sun, SunState};
use pixel::nearest;

mod pixel;

/// Settings of the indirect resampling (Eq. 6).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResolveSettings {
    /// How many probes to blend (the paper's Fig. 11 uses 3).
    pub k: usize,
    /// The maximum distance `d` of Eq. 6, in scene units (may be infinite).
    pub max_distance: f32,
    /// How many nearest probes are tested for visibility to find `k` that see the point.
    pub candidates: usize,
    /// When no probe within d sees a hit point, resolve it from the nearest probes beyond d
    /// that do (Eq. 6 with d = ∞: weights 1/D²) instead of leaving it without an estimate
    /// (conventions.md §7 gives none). Leaving rays always fall back: distant light does not
    /// depend on where it is seen from.
    pub beyond_d: bool,
    /// Scale a leaving ray's probe pixel to the mean over the part of its footprint the viewer
    /// sees out through, the light located within the pixel by the distant-light map
    /// (`Resolver::open_ratio`),
    /// and read a surface point from probe pixels that agree with it about the map's sun
    /// (`crate::sun`). Building the map reads every probe once; off, a render reads only the
    /// probes it uses.
    pub distant_share: bool,
    /// Test whether a probe sees the surface point before blending it, where the plan calls
    /// for it (a mesh that is not a convex room). Off, the `k` nearest probes are blended
    /// whether or not they see the point: cheaper, and wrong behind walls (what `sslf
    /// tradeoffs` measures).
    pub probe_visibility: bool,
}

impl ResolveSettings {
    /// `k` probes within `max_distance`, `max(4k, 16)` candidates, nearest-pixel lookups,
    /// falling back beyond d, leaving rays sharpened by the distant-light map.
    pub fn new(k: usize, max_distance: f32) -> Self {
        ResolveSettings {
            k,
            max_distance,
            candidates: (4 * k).max(16),
            beyond_d: true,
            distant_share: true,
            probe_visibility: true,
        }
    }

    /// Checks `k ≥ 1`, `candidates ≥ k` and a positive (possibly infinite) `max_distance`.
    pub fn validate(&self) -> crate::Result<()> {
        if self.k == 0 || self.candidates < self.k {
            return Err(crate::ReaderError::Invalid(format!(
                "k = {} and candidates = {}: need 1 ≤ k ≤ candidates",
                self.k, self.candidates
            )));
        }
        if self.max_distance.is_nan() || self.max_distance <= 0.0 {
            return Err(crate::ReaderError::Invalid(format!(
                "max distance d = {} must be positive",
                self.max_distance
            )));
        }
        Ok(())
    }
}

impl Default for ResolveSettings {
    /// k = 3 (Fig. 11), d = 1.5 scene units (metres in the sample room).
    fn default() -> Self {
        use crate::query::{DEFAULT_K, DEFAULT_MAX_DISTANCE};
        ResolveSettings::new(DEFAULT_K as usize, DEFAULT_MAX_DISTANCE)
    }
}

/// Which probe pixels [`Resolver::resample_probes`] accepts, tried in turn: the light tier (3:
/// the pixel sees out through its whole footprint; 2: no light in or beside it; 1: no light in
/// it; 0: any), the sun state its whole footprint must share with the point (when a sun is
/// known), and whether the footprint must see one surface
/// ([`LightFieldScene::pixel_is_one_surface`]).
type Tier = (u8, Option<bool>, bool);

/// The tiers of a surface point in the sun's shadow (`[0]`) or in its light (`[1]`).
const SUN_TIERS: [[Tier; 8]; 2] = {
    const fn tiers(lit: bool) -> [Tier; 8] {
        [
            (2, Some(lit), true),
            (2, Some(lit), false),
            (1, Some(lit), true),
            (1, Some(lit), false),
            (2, None, true),
            (2, None, false),
            (1, None, true),
            (1, None, false),
        ]
    }
    [tiers(false), tiers(true)]
};

/// Where a ray's radiance came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RaySource {
    /// A light-source triangle's vertex tables.
    LightSource,
    /// Probes looking at the hit point.
    Probes,
    /// Probes looking along a ray that leaves the mesh.
    Leaving,
    /// No estimate (no probe within d sees the point).
    None,
}

/// A resolved ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resolved {
    /// Radiance towards the viewer; `None` without an estimate.
    pub radiance: Option<[f32; 3]>,
    /// Where it came from.
    pub source: RaySource,
    /// For a surface point, whether the light field's sun falls on it (`None`: no sun, or
    /// not a surface point).
    pub sunlit: Option<bool>,
}

/// Reusable buffers of one thread.
#[derive(Clone, Debug, Default)]
pub struct Scratch {
    neighbors: Vec<Neighbor>,
    /// Per entry of `neighbors`, what the lookup has learnt of it so far.
    seen: Vec<Candidate>,
    /// Every probe within d, and what was learnt of each (filled when needed).
    within: Vec<Neighbor>,
    within_seen: Vec<Candidate>,
    kept: Vec<Neighbor>,
    weights: Vec<IdwSample>,
}

/// What one lookup has learnt of a candidate probe, kept across its tiers: whether it sees
/// the point (`None`: not tested yet) and where the direction falls in its image.
#[derive(Clone, Copy, Debug, Default)]
struct Candidate {
    visible: Option<bool>,
    pixel: CandidatePixel,
}

/// Where a lookup's direction falls in a candidate probe's image.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
enum CandidatePixel {
    /// Not computed yet.
    #[default]
    Unknown,
    /// In the probe's missing cone: it cannot answer.
    InCone,
    /// In the cone the probe saw, outside its image (a projection's unused corners).
    Outside,
    /// Pixel `(i, j)`.
    At(u32, u32),
}

/// Which probe pixels a lookup prefers ([`Resolver::resample_probes`]).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Clean {
    /// A leaving ray's (the probe's pixel is the light itself): with `whole`, only pixels
    /// that see out through their whole footprint ([`LightFieldScene::pixel_sees_out`]).
    Leaving {
        /// Only pixels wholly open.
        whole: bool,
    },
    /// A surface point's: pixels without light in or beside them first; with `sunlit`, first
    /// of all those whose footprint agrees with the point about the sun.
    Surface {
        /// Whether the sun falls on the point (`None`: the light field has no sun).
        sunlit: Option<bool>,
        /// The point.
        at: Vec3,
        /// The surface's normal at `at`.
        normal: Vec3,
    },
}

/// Resolves rays against a light field (see the module doc). Cheap to build once the scene
/// has its distant-light map (the first resolver with `distant_share` builds it); `Sync`.
#[derive(Clone, Copy, Debug)]
pub struct Resolver<'a> {
    scene: &'a LightFieldScene,
    settings: ResolveSettings,
    lights: bool,
    visibility: bool,
    zero: f32,
    /// The sun surface points are matched against (`ResolveSettings::distant_share`).
    sun: Option<&'a Sun>,
}

impl<'a> Resolver<'a> {
    /// A resolver following `plan` (light sources and probe visibility as it says).
    pub fn new(scene: &'a LightFieldScene, settings: ResolveSettings, plan: &ReaderPlan) -> Self {
        Resolver {
            scene,
            settings,
            lights: plan.light_sources,
            visibility: plan.probe_visibility && settings.probe_visibility,
            zero: ZERO_DISTANCE_RELATIVE * scene.caster.scene_extent(),
            sun: if settings.distant_share && plan.probes {
                scene.sun()
            } else {
                None
            },
        }
    }

    /// The scene resolved against.
    pub fn scene(&self) -> &'a LightFieldScene {
        self.scene
    }

    /// Radiance arriving at `origin` along unit `dir` (the viewer is `origin`).
    pub fn radiance(&self, origin: Vec3, dir: Vec3, scratch: &mut Scratch) -> Resolved {
        let hit = self.scene.caster.closest_hit(origin, dir, f32::INFINITY);
        self.resolve(origin, dir, hit.as_ref(), false, scratch)
    }

    /// Resolves a ray from viewer `viewer` along unit `dir` whose closest scene hit is `hit`
    /// (`None`: it leaves the mesh). With `skip_lights`, light-source hits give zero radiance
    /// (a caller that sampled the lights directly must not count them twice).
    pub fn resolve(
        &self,
        viewer: Vec3,
        dir: Vec3,
        hit: Option<&Hit>,
        skip_lights: bool,
        scratch: &mut Scratch,
    ) -> Resolved {
        let Some(h) = hit else {
            let caster = &self.scene.caster;
            let sees_out = |p: Vec3| !caster.occluded(p, dir, f32::INFINITY);
            // Distant light does not depend on where it is seen from: a probe beyond d that
            // sees out this way through its whole pixel comes before one within d whose pixel
            // also holds a window's frame; the nearest beyond d before none at all.
            let mut probes = |whole: bool| {
                [self.settings.max_distance, f32::INFINITY]
                    .into_iter()
                    .find_map(|d| {
                        self.resample_probes(
                            viewer,
                            sees_out,
                            |_| dir,
                            d,
                            Clean::Leaving { whole },
                            scratch,
                        )
                    })
                    .map(|v| {
                        let ratio = if self.settings.distant_share {
                            self.open_ratio(viewer, dir, scratch).unwrap_or(1.0)
                        } else {
                            1.0
                        };
                        v.map(|c| c * ratio)
                    })
            };
            // Where no probe sees out this way through a whole pixel, the distant-light map
            // (which solved for where in each pixel the light came through) comes before a
            // pixel the frame crosses: such a pixel averages the sky with the frame, and a
            // viewer that sees sky there would read it dark by the frame's share.
            let map = || {
                self.settings
                    .distant_share
                    .then(|| self.scene.distant_map().ok().flatten())
                    .flatten()
                    .and_then(|m| m.radiance(dir))
            };
            let r = probes(true).or_else(map).or_else(|| probes(false));
            return Resolved {
                radiance: r,
                source: if r.is_some() {
                    RaySource::Leaving
                } else {
                    RaySource::None
                },
                sunlit: None,
            };
        };
        let t = h.triangle as usize;
        if self.lights
            && self.scene.light_triangle.get(t).copied().unwrap_or(false)
            && h.geometric_normal.dot(dir) < 0.0
        {
            if skip_lights {
                return Resolved {
                    radiance: Some([0.0; 3]),
                    source: RaySource::LightSource,
                    sunlit: None,
                };
            }
            if let Some(v) = self.light_radiance(h.triangle, h.barycentric, -dir) {
                return Resolved {
                    radiance: Some(v),
                    source: RaySource::LightSource,
                    sunlit: None,
                };
            }
        }
        let p = h.point;
        let caster = &self.scene.caster;
        let sees = |q: Vec3| !caster.segment_occluded(q, p);
        let toward = |q: Vec3| (p - q).try_normalize().unwrap_or(dir);
        let d = self.settings.max_distance;
        // Whether the sun falls on the point (its normal turned towards the viewer).
        let facing = if h.geometric_normal.dot(dir) < 0.0 {
            h.geometric_normal
        } else {
            -h.geometric_normal
        };
        let sunlit = self.sun.map(|sun| sun.lit(caster, p, facing));
        let clean = Clean::Surface {
            sunlit,
            at: p,
            normal: h.geometric_normal,
        };
        let mut r = self.resample_probes(viewer, sees, toward, d, clean, scratch);
        if r.is_none() && self.settings.beyond_d {
            r = self.resample_probes(viewer, sees, toward, f32::INFINITY, clean, scratch);
        }
        Resolved {
            radiance: r,
            source: if r.is_some() {
                RaySource::Probes
            } else {
                RaySource::None
            },
            sunlit,
        }
    }

    /// The mean radiance over the part of the footprint that `viewer` sees out through, over
    /// the mean of the whole footprint, of the pixel that answered a leaving ray (the
    /// heaviest-weighted probe's pixel in `dir`, from the last [`Self::resample_probes`]):
    /// the probe saw out through all of it, the viewer may see out through only part (a
    /// window frame's or a table's edge across it), and the distant-light map says where in
    /// the footprint the light is (a sun 0.5° wide in a 2.8° pixel). 1 for a uniform sky: the
    /// viewer's rays that meet the frame stand for the part it hides. `None` without a map or
    /// light there.
    fn open_ratio(&self, viewer: Vec3, dir: Vec3, scratch: &Scratch) -> Option<f32> {
        let best = scratch
            .weights
            .iter()
            .filter(|w| w.weight > 0.0)
            .max_by(|a, b| a.weight.total_cmp(&b.weight))?;
        let info = self.scene.probes.get(best.probe as usize)?;
        let map = self.scene.distant_map().ok().flatten()?;
        let (w, h) = (info.width, info.height);
        let pixel = info
            .projection
            .dir_to_pixel(info.pose.dir_to_probe(dir), w, h)?;
        let radius = 2.0 * std::f32::consts::PI / h.min(w / 2).max(1) as f32;
        let caster = &self.scene.caster;
        // The sun's light is placed by its fitted direction, not by the map's cells.
        let sun_cells = self.sun.map_or(&[][..], Sun::cells);
        map.open_ratio(
            dir,
            radius,
            |c| {
                info.projection
                    .dir_to_pixel(info.pose.dir_to_probe(c), w, h)
                    == Some(pixel)
            },
            |c| !caster.occluded(viewer, c, f32::INFINITY),
            sun_cells,
            || self.sun.map_or(0.0, |s| s.open_share(caster, viewer)),
        )
    }

    /// Radiance leaving light-source triangle `t` at barycentric `w` in world direction
    /// `out` (Sec. 3.1.3); `None` if `t` is not a usable light source.
    pub fn light_radiance(&self, t: u32, w: [f32; 3], out: Vec3) -> Option<[f32; 3]> {
        let tri = self.scene.mesh.triangles.get(t as usize)?;
        let tables = [
            self.scene.tables.get(&tri[0])?,
            self.scene.tables.get(&tri[1])?,
            self.scene.tables.get(&tri[2])?,
        ];
        Some(interpolate_over_triangle(tables, w, out))
    }

    /// Eq. 6 over the k probes nearest `viewer` for which `sees` holds, probe i looked up in
    /// world direction `dir_of(position_i)`. Probes that cannot answer (the direction is in
    /// their missing cone) are dropped and the weights recomputed over the rest. With
    /// `clean`, probes whose pixel in that direction is mixed
    /// ([`LightFieldScene::pixel_is_mixed`]) are passed over while any probe has a clean one
    /// (a probe at the viewer too: a ray that meets the ceiling beside a lamp must not read a
    /// pixel that averages the lamp in).
    fn resample_probes(
        &self,
        viewer: Vec3,
        sees: impl Fn(Vec3) -> bool,
        dir_of: impl Fn(Vec3) -> Vec3,
        max_distance: f32,
        clean: Clean,
        scratch: &mut Scratch,
    ) -> Option<[f32; 3]> {
        let s = ResolveSettings {
            max_distance,
            ..self.settings
        };
        let s = &s;
        let scene = self.scene;
        if scene.probes.is_empty() || !viewer.is_finite() {
            return None;
        }
        let tree = scene.tree()?;
        let want = if self.visibility { s.candidates } else { s.k };
        // The candidates once for every tier, each probe's visibility tested at most once.
        tree.knn(viewer, want, s.max_distance, &mut scratch.neighbors);
        scratch.seen.clear();
        scratch
            .seen
            .resize(scratch.neighbors.len(), Candidate::default());
        let mut within_ready = false;
        // `tier` 3: pixels that see out through their whole footprint; 2: pixels with no light
        // in or beside them; 1: no light in them; 0: any. With `sun`, only pixels whose whole
        // footprint agrees with the point about the sun.
        let select = |list: &[Neighbor],
                      seen: &mut [Candidate],
                      kept: &mut Vec<Neighbor>,
                      (tier, sun, one): Tier| {
            kept.clear();
            for (n, seen) in list.iter().zip(seen.iter_mut()) {
                if kept.len() >= s.k {
                    break;
                }
                let Some(info) = scene.probes.get(n.probe as usize) else {
                    continue;
                };
                let pos = info.pose.position;
                // A probe whose missing cone holds the direction cannot answer: skip it here
                // rather than after it took a place among the k.
                if seen.pixel == CandidatePixel::Unknown {
                    let d = info.pose.dir_to_probe(dir_of(pos));
                    seen.pixel = if sslf_model::projection::in_missing_cone(d, info.missing_cone) {
                        CandidatePixel::InCone
                    } else {
                        info.projection
                            .dir_to_pixel(d, info.width, info.height)
                            .map_or(CandidatePixel::Outside, |(i, j)| CandidatePixel::At(i, j))
                    };
                }
                let pixel = match seen.pixel {
                    CandidatePixel::InCone => continue,
                    CandidatePixel::At(i, j) => Some((i, j)),
                    _ => None,
                };
                if tier > 0
                    && pixel.is_some_and(|(i, j)| match tier {
                        1 => scene.pixel_holds_light(n.probe, i, j),
                        2 => scene.pixel_is_mixed(n.probe, i, j),
                        _ => !scene.pixel_sees_out(n.probe, i, j),
                    })
                {
                    continue;
                }
                // A probe at the viewer sees through the viewer's own footprint: its pixel
                // is the answer whatever the sun or a silhouette does across it.
                let at_viewer = n.dist2 <= self.zero * self.zero;
                if one
                    && !at_viewer
                    && !pixel.is_some_and(|(i, j)| scene.pixel_is_one_surface(n.probe, i, j))
                {
                    continue;
                }
                if let (Some(lit), Some((i, j)), Some(sunmap), false) =
                    (sun, pixel, self.sun, at_viewer)
                {
                    let want = if lit { SunState::Lit } else { SunState::Shadow };
                    if sunmap.pixel_state(scene, n.probe, i, j) != Some(want) {
                        continue;
                    }
                }
                // A convex room lets every probe see every surface point (no visibility test),
                // but not see out in every direction: a leaving ray's probes are always tested.
                let leaving = matches!(clean, Clean::Leaving { .. });
                if !(self.visibility || leaving) {
                    kept.push(*n);
                    continue;
                }
                if *seen.visible.get_or_insert_with(|| sees(pos)) {
                    kept.push(*n);
                }
            }
        };
        // The nearest candidates, else every probe within d when none of them qualifies.
        let mut gather = |scratch: &mut Scratch, tier: Tier| {
            select(
                &scratch.neighbors,
                &mut scratch.seen,
                &mut scratch.kept,
                tier,
            );
            if scratch.kept.is_empty() && scratch.neighbors.len() == want {
                if !within_ready {
                    tree.within(viewer, s.max_distance, &mut scratch.within);
                    scratch.within_seen.clear();
                    scratch
                        .within_seen
                        .resize(scratch.within.len(), Candidate::default());
                    within_ready = true;
                }
                select(
                    &scratch.within,
                    &mut scratch.within_seen,
                    &mut scratch.kept,
                    tier,
                );
            }
        };
        // Within each tier, pixels that see one surface through their whole footprint first.
        let tiers: &[Tier] = match clean {
            Clean::Leaving { whole: true } => &[(3, None, false)],
            Clean::Leaving { whole: false } => &[(0, None, false)],
            Clean::Surface { sunlit: None, .. } => &[
                (2, None, true),
                (2, None, false),
                (1, None, true),
                (1, None, false),
            ],
            Clean::Surface {
                sunlit: Some(lit), ..
            } => &SUN_TIERS[usize::from(lit)],
        };
        let mut one_surface = false;
        for &tier in tiers {
            gather(scratch, tier);
            if !scratch.kept.is_empty() {
                one_surface = tier.2;
                break;
            }
        }
        // Pixels that see one surface are read bilinearly where their neighbours do too.
        let plane = match clean {
            Clean::Surface { at, normal, sunlit } if one_surface => Some((at, normal, sunlit)),
            _ => None,
        };
        let clean = matches!(clean, Clean::Surface { .. });
        let mut unmix = false;
        if scratch.kept.is_empty() && clean {
            // Every probe that sees the point sees it in a pixel holding light: use those,
            // with the light sources' share taken out.
            unmix = true;
            gather(scratch, (0, None, false));
        }
        // At most two rounds: the second without the probes that could not answer.
        for _ in 0..2 {
            if !idw_weights(
                &scratch.kept,
                s.max_distance,
                self.zero,
                &mut scratch.weights,
            ) {
                return None;
            }
            // [unmixed or plain, raw pixels that could not be unmixed]: the second only when
            // no probe's pixel could be.
            let mut acc = [[0.0f64; 3]; 2];
            let mut wsum = [0.0f64; 2];
            let mut failed = Vec::new();
            for w in &scratch.weights {
                if w.weight <= 0.0 {
                    continue;
                }
                let info = &scene.probes[w.probe as usize];
                let d = dir_of(info.pose.position);
                let value = scene
                    .probe_image(w.probe)
                    .ok()
                    .and_then(|img| {
                        // A probe at the viewer is read at its own pixel (its footprint is
                        // the viewer's).
                        plane
                            .filter(|_| !unmix && w.distance > self.zero)
                            .and_then(|pl| self.bilinear_on_plane(w.probe, img, info, d, pl))
                            .or_else(|| nearest(img, info, d))
                    })
                    .map(|v| {
                        if !unmix {
                            return (v, 0);
                        }
                        self.unmix_lights(w.probe, info, d, v)
                            .map_or((v, 1), |u| (u, 0))
                    });
                match value {
                    Some((v, tier)) if v.iter().all(|c| c.is_finite()) => {
                        for c in 0..3 {
                            acc[tier][c] += w.weight as f64 * v[c] as f64;
                        }
                        wsum[tier] += w.weight as f64;
                    }
                    _ => failed.push(w.probe),
                }
            }
            if let Some(t) = (0..2).find(|&t| wsum[t] > 0.0) {
                // Renormalized over the probes that answered: Eq. 6 over them.
                return Some(acc[t].map(|a| (a / wsum[t]) as f32));
            }
            if failed.is_empty() {
                return None;
            }
            scratch.kept.retain(|n| !failed.contains(&n.probe));
        }
        None
    }
}
