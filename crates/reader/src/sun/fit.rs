//! The sun's direction placed by the edges of the patches it casts, finer than the
//! distant-light map can place it.
//!
//! The map sees the sun only through probe pixels (2.8° at the sample's 128 × 64) and spreads
//! it over cells up to a degree apart. The edge of a sunlit patch on the floor, seen by many
//! probes, says far more: its pixels are part lit and part shadow, and the lit share of each
//! depends on where the sun is, to a fraction of a degree at the metres between a window's
//! frame and the floor. So each probe pixel across a patch's edge gives a measured lit share
//! (its value between the shadowed and the sunlit surface beside it, on the same plane), and
//! the direction chosen is the one whose shadow rays from the pixel's sub-ray hits reproduce
//! those shares best (least squares, a coarse-to-fine grid search around the map's estimate).

use glam::Vec3;
use rayon::prelude::*;
use sslf_model::image::luminance;

use crate::scene::LightFieldScene;

use super::SURFACE_OFFSET;

/// Most edge pixels the fit uses (spread evenly over those found): each costs [`SUB`]²
/// shadow rays per candidate direction.
const MAX_EDGE_PIXELS: usize = 768;
/// Sub-rays per side of an edge pixel.
const SUB: u32 = 4;
/// Half-width of the neighbourhood (in pixels) whose same-plane pixels give the shadowed and
/// the sunlit values beside an edge pixel.
const NEAR: i64 = 2;
/// A pixel is a candidate when its 3 × 3 neighbourhood spans this ratio of luminance (a sun
/// patch is ten times its shadow or more; 16-spp noise is well under this).
const EDGE_CONTRAST: f32 = 3.0;
/// A candidate is kept when the sunlit surface beside it is this many times the shadowed.
const SUN_CONTRAST: f32 = 3.0;
/// Search levels: (half-width, step) in degrees, each centred on the last level's best.
const LEVELS: [(f32, f32); 3] = [(1.2, 0.2), (0.25, 0.05), (0.06, 0.01)];

/// One probe pixel across a sun patch's edge.
struct EdgePixel {
    /// Sub-ray hit points, moved off their surface, and their facing normals.
    hits: Vec<(Vec3, Vec3)>,
    /// Measured lit share of the pixel, in [0, 1].
    share: f32,
}

/// The direction near `start` (a unit vector) that best explains the sun patch edges the
/// probes of `scene` see; `None` when they show none (no shadow edge of a surface beside a
/// sunlit one). Reads every probe image (decoded already for the distant-light map).
pub fn refine(scene: &LightFieldScene, start: Vec3) -> Option<Vec3> {
    let found: Vec<EdgePixel> = (0..scene.probes.len() as u32)
        .into_par_iter()
        .flat_map_iter(|k| probe_edges(scene, k, start))
        .collect();
    if found.is_empty() {
        return None;
    }
    let stride = (found.len() as f64 / MAX_EDGE_PIXELS as f64).max(1.0);
    let edges: Vec<&EdgePixel> = (0..found.len().min(MAX_EDGE_PIXELS))
        .filter_map(|i| found.get((i as f64 * stride) as usize))
        .collect();
    // A frame in the plane across `start`.
    let a = start.any_orthonormal_vector();
    let b = start.cross(a);
    let mut best = start;
    for (half, step) in LEVELS {
        let n = (half / step).round() as i32;
        let centre = best;
        let candidates: Vec<Vec3> = (-n..=n)
            .flat_map(|u| (-n..=n).map(move |v| (u, v)))
            .map(|(u, v)| {
                let (du, dv) = (
                    (u as f32 * step).to_radians(),
                    (v as f32 * step).to_radians(),
                );
                (centre + a * du.tan() + b * dv.tan()).normalize()
            })
            .collect();
        let scores: Vec<f64> = candidates
            .par_iter()
            .map(|&s| score(scene, &edges, s))
            .collect();
        let (i, _) = scores
            .iter()
            .enumerate()
            .min_by(|x, y| x.1.total_cmp(y.1))?;
        best = candidates[i];
    }
    Some(best)
}

/// Squared misfit between the edge pixels' measured lit shares and those shadow rays towards
/// `s` give.
fn score(scene: &LightFieldScene, edges: &[&EdgePixel], s: Vec3) -> f64 {
    edges
        .iter()
        .map(|e| {
            let lit = e
                .hits
                .iter()
                .filter(|(p, n)| n.dot(s) > 0.0 && !scene.caster.occluded(*p, s, f32::INFINITY))
                .count();
            let f = lit as f64 / e.hits.len().max(1) as f64;
            (f - e.share as f64).powi(2)
        })
        .sum()
}

/// Where the ray from `origin` along `d` meets the mesh: the point moved off its surface, and
/// the normal facing the ray.
fn facing_hit(scene: &LightFieldScene, origin: Vec3, d: Vec3) -> Option<(Vec3, Vec3)> {
    let hit = scene.caster.closest_hit(origin, d, f32::INFINITY)?;
    let n = if hit.geometric_normal.dot(d) < 0.0 {
        hit.geometric_normal
    } else {
        -hit.geometric_normal
    };
    Some((hit.point + n * SURFACE_OFFSET, n))
}

/// The pixels of probe `k` across a sun patch's edge, as far as `start` tells: a contrasty
/// 3 × 3 neighbourhood, and same-plane pixels within [`NEAR`] that `start` lights and that it
/// does not, the lit ones [`SUN_CONTRAST`] times the others.
fn probe_edges(scene: &LightFieldScene, k: u32, start: Vec3) -> Vec<EdgePixel> {
    let (Some(info), Ok(img)) = (scene.probes.get(k as usize), scene.probe_image(k)) else {
        return Vec::new();
    };
    let (w, h) = (i64::from(img.width), i64::from(img.height));
    let lum = |i: i64, j: i64| -> Option<f32> {
        if !(0..h).contains(&j) {
            return None;
        }
        let v = luminance(*img.pixels.get((j * w + i.rem_euclid(w)) as usize)?);
        v.is_finite().then_some(v)
    };
    // Each pixel's centre hit and whether `start` lights it, cast once: a candidate's 5 × 5
    // neighbourhood overlaps its neighbours' (an edge pixel's neighbours were cast up to 25
    // times).
    let at = |i: i64, j: i64| (j * w + i.rem_euclid(w)) as usize;
    let mut hits: Vec<Option<Option<(Vec3, Vec3)>>> = vec![None; (w * h) as usize];
    let mut lits: Vec<Option<bool>> = vec![None; (w * h) as usize];
    let mut centre_hit = |i: i64, j: i64| -> Option<(Vec3, Vec3)> {
        if !(0..h).contains(&j) {
            return None;
        }
        *hits[at(i, j)].get_or_insert_with(|| {
            let d = info.projection.image_to_dir(
                i.rem_euclid(w) as f32 + 0.5,
                j as f32 + 0.5,
                info.width,
                info.height,
            )?;
            facing_hit(scene, info.pose.position, info.pose.dir_to_world(d))
        })
    };
    let mut lit = |i: i64, j: i64, p: Vec3, n: Vec3| {
        *lits[at(i, j)].get_or_insert_with(|| {
            n.dot(start) > 0.0 && !scene.caster.occluded(p, start, f32::INFINITY)
        })
    };
    let mut out = Vec::new();
    for j in 0..h {
        for i in 0..w {
            let Some(y) = lum(i, j) else { continue };
            let (mut lo, mut hi) = (f32::INFINITY, 0.0f32);
            for (di, dj) in (-1..=1).flat_map(|a| (-1..=1).map(move |b| (a, b))) {
                if let Some(v) = lum(i + di, j + dj) {
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
            }
            if hi <= EDGE_CONTRAST * lo.max(1e-6) {
                continue;
            }
            let Some((p, n)) = centre_hit(i, j) else {
                continue;
            };
            // The same plane's pixels beside it, sorted by what `start` says of them.
            let (mut dark, mut bright) = (Vec::new(), Vec::new());
            for dj in -NEAR..=NEAR {
                for di in -NEAR..=NEAR {
                    if (di, dj) == (0, 0) {
                        continue;
                    }
                    let (Some(v), Some((q, m))) = (lum(i + di, j + dj), centre_hit(i + di, j + dj))
                    else {
                        continue;
                    };
                    if m.dot(n) > 0.999 && (q - p).dot(n).abs() < 1e-3 {
                        if lit(i + di, j + dj, q, m) {
                            bright.push(v);
                        } else {
                            dark.push(v);
                        }
                    }
                }
            }
            let (Some(s), Some(l)) = (median(&mut dark), median(&mut bright)) else {
                continue;
            };
            if l <= SUN_CONTRAST * s.max(1e-6) {
                continue;
            }
            let share = ((y - s) / (l - s)).clamp(0.0, 1.0);
            let hits: Vec<(Vec3, Vec3)> = info
                .projection
                .sub_pixel_dirs(i as u32, j as u32, info.width, info.height, SUB)
                .filter_map(|d| facing_hit(scene, info.pose.position, info.pose.dir_to_world(d)))
                .collect();
            if hits.len() == (SUB * SUB) as usize {
                out.push(EdgePixel { hits, share });
            }
        }
    }
    out
}

/// The median of `v` (sorted in place); `None` when empty.
fn median(v: &mut [f32]) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f32::total_cmp);
    Some(v[v.len() / 2])
}
