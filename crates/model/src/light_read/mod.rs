//! Reading a light source's radiance out of probe images (Sec. 3.1.2), for its vertex tables.
//!
//! A probe pixel wholly on a light holds the light's radiance in that direction, exactly (an
//! emitter seen directly carries no Monte Carlo noise). A pixel across its edge holds
//! `Σ f_g·L_g + (1 − F)·B`: the shares `f_g` of its footprint on each light `g` (`F` their
//! sum), and the background `B` around. Taking `B` out of one such pixel and dividing by its
//! share (what plain unmixing does) divides the pixel's noise by the share too: a probe
//! rendered with 16 samples per pixel puts a pixel half on a lamp anywhere from 3/8 to 5/8
//! lamp, ±25 % of the lamp after unmixing. So where a light point's own pixel is not wholly on
//! its light, the sample is the light's radiance solved from *every* pixel of the probe its
//! footprint touches, by least squares over their shares ([`LightReader::probe_lights`]):
//! their errors average out (a lamp a few pixels wide: a few per cent), and lights of
//! different radiance side by side (a panel of two triangles, 2 : 1) are solved together
//! instead of read as one.

use std::collections::{BTreeMap, BTreeSet};

use glam::Vec3;

use crate::lights::ProbeView;
use crate::mesh::Mesh;
use crate::projection::{PIXEL_SPOTS, Projection, in_missing_cone};
use crate::raycast::RayCaster;

mod groups;
mod smooth;

pub use groups::LightGroups;
pub use smooth::{LightSample, SMOOTH_ANGLE, smooth_solved};

/// Sub-rays per pixel side with which the reader's unmixing measures a pixel's light share.
pub const UNMIX_SUB: u32 = 4;
/// Sub-rays per pixel side with which a pixel's shares on the lights are measured here: the
/// share divides the sample, so its error is the sample's (4 × 4 rays put a pixel a quarter
/// on the light anywhere from 0.19 to 0.31: ±12 %).
pub const SAMPLE_SUB: u32 = 16;
/// Least footprint, in pixels (the sum of its shares), a light must have in a probe for
/// [`LightReader::probe_lights`] to solve its radiance there: below a quarter of a pixel the
/// light is a sliver whose value is mostly the background's error.
pub const MIN_LIGHT_PIXELS: f64 = 0.25;

/// What one probe shows of each light: its radiance solved from every pixel its footprint
/// touches ([`LightReader::probe_lights`]), only for the lights the probe sees enough of
/// (a mesh may hold millions of lights; a probe sees a few).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ProbeLights {
    radiance: BTreeMap<u32, [f32; 3]>,
}

impl ProbeLights {
    /// Light `g`'s radiance ([`LightGroups::group`]) as the probe sees it; `None` where it
    /// does not see enough of it.
    pub fn get(&self, g: u32) -> Option<[f32; 3]> {
        self.radiance.get(&g).copied()
    }
}

/// Most lights a probe's edge pixels are solved for together; beyond, each light is solved on
/// its own (their normal equations grow with the square of their number).
pub const MAX_JOINT_LIGHTS: usize = 64;

/// What a ray through a probe pixel meets first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Seen {
    /// The front of a triangle of this light.
    Light(u32),
    /// Any other surface (a light's back included).
    Surface,
    /// Nothing: it leaves the mesh (sky, an opening).
    Open,
}

/// Reads light sources' samples from probe images (see the module doc).
#[derive(Clone, Copy)]
pub struct LightReader<'a> {
    /// The mesh the light triangles are numbered in.
    pub mesh: &'a Mesh,
    /// A ray caster over the same triangles.
    pub caster: &'a RayCaster,
    /// The lights.
    pub groups: &'a LightGroups,
}

impl LightReader<'_> {
    fn seen(&self, origin: Vec3, probe: &ProbeView<'_>, d: Vec3) -> Option<Seen> {
        if in_missing_cone(d, probe.missing_cone) {
            return None;
        }
        let wd = probe.pose.dir_to_world(d);
        Some(match self.caster.closest_hit(origin, wd, f32::INFINITY) {
            None => Seen::Open,
            Some(hit) => match self.groups.group(hit.triangle) {
                Some(g) if hit.geometric_normal.dot(wd) < 0.0 => Seen::Light(g),
                _ => Seen::Surface,
            },
        })
    }

    /// The pixels of `probe` that a light triangle's footprint may touch: every light
    /// triangle's surface sampled finer than half a pixel, projected, and the pixels found
    /// widened by one (a lat-long image wraps round). Occlusion is not looked at here.
    fn light_pixels(&self, probe: &ProbeView<'_>) -> BTreeSet<(u32, u32)> {
        let (w, h) = (probe.image.width, probe.image.height);
        let pos = probe.pose.position;
        // The angle a pixel spans, at its smallest (a lat-long pixel: π / h tall).
        let pixel_angle = std::f32::consts::PI / h.max(w / 2).max(1) as f32;
        let mut found = BTreeSet::new();
        for t in self.groups.light_triangles() {
            let Some([a, b, c]) = self.mesh.triangle_positions(t) else {
                continue;
            };
            let near = [a, b, c, (a + b + c) / 3.0]
                .iter()
                .map(|p| p.distance(pos))
                .fold(f32::INFINITY, f32::min)
                .max(1e-6);
            let edge = a.distance(b).max(b.distance(c)).max(c.distance(a));
            let m = ((2.0 * edge / (near * pixel_angle)).ceil() as u32).clamp(1, 256);
            for i in 0..=m {
                for k in 0..=(m - i) {
                    let p = a + (b - a) * (i as f32 / m as f32) + (c - a) * (k as f32 / m as f32);
                    let Some(d) = (p - pos).try_normalize() else {
                        continue;
                    };
                    if let Some(px) =
                        probe
                            .projection
                            .dir_to_pixel(probe.pose.dir_to_probe(d), w, h)
                    {
                        found.insert(px);
                    }
                }
            }
        }
        let wrap = probe.projection == Projection::LatLong;
        let mut out = BTreeSet::new();
        for &(i, j) in &found {
            for dj in -1i64..=1 {
                for di in -1i64..=1 {
                    let (mut x, y) = (i64::from(i) + di, i64::from(j) + dj);
                    if wrap {
                        x = x.rem_euclid(i64::from(w));
                    }
                    if (0..i64::from(w)).contains(&x) && (0..i64::from(h)).contains(&y) {
                        out.insert((x as u32, y as u32));
                    }
                }
            }
        }
        out
    }

    /// Pixel `(i, j)`'s footprint: the share on each light, and on open sky. The centre and
    /// corners first: when they all meet one light, the pixel is wholly on it; else
    /// [`SAMPLE_SUB`]² rays. `None` without a valid ray.
    fn footprint(&self, probe: &ProbeView<'_>, i: u32, j: u32) -> Option<Footprint> {
        let (w, h) = (probe.image.width, probe.image.height);
        let proj = probe.projection;
        let pos = probe.pose.position;
        let spots: Vec<Seen> = PIXEL_SPOTS
            .iter()
            .filter_map(|&(a, b)| proj.image_to_dir(i as f32 + a, j as f32 + b, w, h))
            .filter_map(|d| self.seen(pos, probe, d))
            .collect();
        if let [Seen::Light(g), rest @ ..] = spots.as_slice()
            && spots.len() == PIXEL_SPOTS.len()
            && rest.iter().all(|s| *s == Seen::Light(*g))
        {
            return Some(Footprint {
                lights: vec![(*g, 1.0)],
                open: 0.0,
            });
        }
        let mut counts: BTreeMap<u32, u32> = BTreeMap::new();
        let (mut open, mut valid) = (0u32, 0u32);
        for d in proj.sub_pixel_dirs(i, j, w, h, SAMPLE_SUB) {
            match self.seen(pos, probe, d) {
                None => continue,
                Some(Seen::Light(g)) => *counts.entry(g).or_default() += 1,
                Some(Seen::Open) => open += 1,
                Some(Seen::Surface) => {}
            }
            valid += 1;
        }
        (valid > 0).then(|| Footprint {
            lights: counts
                .into_iter()
                .map(|(g, c)| (g, c as f64 / valid as f64))
                .collect(),
            open: open as f64 / valid as f64,
        })
    }

    /// Each light's radiance as `probe` sees it, by least squares over the pixels its
    /// footprint touches (module doc): pixel `p` of value `y_p` and shares `f_pg` asks
    /// `Σ_g f_pg·L_g = y_p − (1 − F_p)·B_p`, weighted by its solid angle, `B_p` the mean of
    /// the pixels within two that hold no light and no sky. Pixels holding sky are left out
    /// (the sky's share is not background), as are mixed pixels without background around.
    /// A light with less than [`MIN_LIGHT_PIXELS`] of footprint is `None`.
    pub fn probe_lights(&self, probe: &ProbeView<'_>) -> ProbeLights {
        let mut out = ProbeLights::default();
        if self.groups.count() == 0 {
            return out;
        }
        let (w, h) = (probe.image.width, probe.image.height);
        let value = |i: u32, j: u32| -> Option<[f64; 3]> {
            let v = probe.image.pixels[probe.image.index(i, j)?];
            v.iter()
                .all(|c| c.is_finite())
                .then(|| v.map(|c| f64::from(c.max(0.0))))
        };
        let pixels: Vec<((u32, u32), Footprint)> = self
            .light_pixels(probe)
            .into_iter()
            .filter_map(|(i, j)| Some(((i, j), self.footprint(probe, i, j)?)))
            .collect();
        let background: BTreeSet<(u32, u32)> = pixels
            .iter()
            .filter(|(_, f)| f.lights.is_empty() && f.open == 0.0)
            .map(|(p, _)| *p)
            .collect();
        let wrap = probe.projection == Projection::LatLong;
        let background_near = |i: u32, j: u32| -> Option<[f64; 3]> {
            let (mut sum, mut k) = ([0.0f64; 3], 0u32);
            for dj in -2i64..=2 {
                for di in -2i64..=2 {
                    let (mut x, y) = (i64::from(i) + di, i64::from(j) + dj);
                    if wrap {
                        x = x.rem_euclid(i64::from(w));
                    }
                    if x < 0 || y < 0 || x >= i64::from(w) || y >= i64::from(h) {
                        continue;
                    }
                    let p = (x as u32, y as u32);
                    if let (true, Some(v)) = (background.contains(&p), value(p.0, p.1)) {
                        (0..3).for_each(|c| sum[c] += v[c]);
                        k += 1;
                    }
                }
            }
            (k > 0).then(|| sum.map(|s| s / f64::from(k)))
        };
        // Normal equations A·L = b (one right-hand side per channel), over the lights the
        // pixels hold.
        let mut a: BTreeMap<(u32, u32), f64> = BTreeMap::new();
        let mut b: BTreeMap<u32, [f64; 3]> = BTreeMap::new();
        let mut cover: BTreeMap<u32, f64> = BTreeMap::new();
        for ((i, j), f) in &pixels {
            if f.lights.is_empty() || f.open > 0.0 {
                continue;
            }
            let Some(y) = value(*i, *j) else { continue };
            let lit: f64 = f.lights.iter().map(|(_, s)| s).sum();
            let rest = if lit < 1.0 {
                match background_near(*i, *j) {
                    Some(bg) => bg.map(|c| (1.0 - lit) * c),
                    None => continue,
                }
            } else {
                [0.0; 3]
            };
            let omega = f64::from(probe.projection.pixel_solid_angle(*i, *j, w, h));
            for &(g, s) in &f.lights {
                *cover.entry(g).or_default() += s;
                for &(g2, s2) in &f.lights {
                    *a.entry((g, g2)).or_default() += omega * s * s2;
                }
                let bg = b.entry(g).or_default();
                for c in 0..3 {
                    bg[c] += omega * s * (y[c] - rest[c]);
                }
            }
        }
        let at = |g: u32, k: u32| a.get(&(g, k)).copied().unwrap_or(0.0);
        let seen: Vec<u32> = b.keys().copied().filter(|&g| at(g, g) > 0.0).collect();
        // Each light on its own: lights whose shares cannot be told apart, or too many.
        let alone = || seen.iter().map(|&g| b[&g].map(|x| x / at(g, g))).collect();
        let solved: Vec<[f64; 3]> = if seen.len() > MAX_JOINT_LIGHTS {
            alone()
        } else {
            solve(
                &seen
                    .iter()
                    .map(|&g| seen.iter().map(|&k| at(g, k)).collect())
                    .collect::<Vec<Vec<f64>>>(),
                &seen.iter().map(|&g| b[&g]).collect::<Vec<_>>(),
            )
            .unwrap_or_else(alone)
        };
        for (&g, l) in seen.iter().zip(solved) {
            if cover[&g] >= MIN_LIGHT_PIXELS && l.iter().all(|c| c.is_finite()) {
                out.radiance.insert(g, l.map(|c| c.max(0.0) as f32));
            }
        }
        out
    }

    /// The sample of light point `point` that `probe` gives (direction from the point towards
    /// the probe, radiance), `None` when the probe does not see it or cannot say:
    ///
    /// - the pixel the point falls in, when all of it lies on the point's own light (the
    ///   light triangle that pixel meets nearest the point);
    /// - else the nearest of its 8 neighbours that lies wholly on that light, a pixel away
    ///   but exact;
    /// - else the light's radiance solved from all its pixels (`lights`, this probe's
    ///   [`Self::probe_lights`]).
    pub fn point_sample(
        &self,
        point: Vec3,
        probe: &ProbeView<'_>,
        lights: &ProbeLights,
    ) -> Option<LightSample> {
        let pos = probe.pose.position;
        let v = pos - point;
        if !v.is_finite() || v == Vec3::ZERO || self.caster.segment_occluded(pos, point) {
            return None;
        }
        let (w, h) = (probe.image.width, probe.image.height);
        let proj = probe.projection;
        let dp = probe.pose.dir_to_probe(-v.normalize());
        if in_missing_cone(dp, probe.missing_cone) {
            return None;
        }
        let c = proj.dir_to_image(dp, w, h)?;
        let (ci, cj) = proj.dir_to_pixel(dp, w, h)?;
        let read = |i: u32, j: u32| -> Option<[f32; 3]> {
            let y = probe.image.pixels[probe.image.index(i, j)?];
            Some(y.map(|x| if x.is_finite() { x.max(0.0) } else { 0.0 }))
        };
        // A pixel wholly on one light (the common case inside a light): that light is the
        // point's own, and the pixel its sample.
        if let Some(Footprint { lights, open }) = self.footprint(probe, ci, cj)
            && open == 0.0
            && let [(_, share)] = lights.as_slice()
            && *share >= 1.0
        {
            return Some(LightSample::new(v, read(ci, cj)?, true));
        }
        // The point's own light: the light triangle its pixel meets nearest to it.
        let mut nearest: Option<(f32, u32)> = None;
        for d in proj.sub_pixel_dirs(ci, cj, w, h, SAMPLE_SUB) {
            if in_missing_cone(d, probe.missing_cone) {
                continue;
            }
            let wd = probe.pose.dir_to_world(d);
            if let Some(hit) = self.caster.closest_hit(pos, wd, f32::INFINITY)
                && hit.geometric_normal.dot(wd) < 0.0
                && let Some(g) = self.groups.group(hit.triangle)
            {
                let d2 = hit.point.distance_squared(point);
                if nearest.is_none_or(|(n, _)| d2 < n) {
                    nearest = Some((d2, g));
                }
            }
        }
        let (_, own) = nearest?;
        let wholly_own = |i: u32, j: u32| {
            self.footprint(probe, i, j)
                .is_some_and(|f| f.open == 0.0 && f.lights == [(own, 1.0)])
        };
        let mut around: Vec<(f32, u32, u32)> = (-1i64..=1)
            .flat_map(|dj| (-1i64..=1).map(move |di| (ci as i64 + di, cj as i64 + dj)))
            .filter(|&(x, y)| {
                (x, y) != (ci as i64, cj as i64)
                    && (0..w as i64).contains(&x)
                    && (0..h as i64).contains(&y)
            })
            .map(|(x, y)| {
                let d2 = (x as f32 + 0.5 - c.x).powi(2) + (y as f32 + 0.5 - c.y).powi(2);
                (d2, x as u32, y as u32)
            })
            .collect();
        // Nearest first (stable: ties keep row order), so the first clean one is taken and
        // the farther ones are never cast.
        around.sort_by(|a, b| a.0.total_cmp(&b.0));
        if let Some(&(_, x, y)) = around.iter().find(|&&(_, x, y)| wholly_own(x, y)) {
            return Some(LightSample::new(v, read(x, y)?, true));
        }
        let solved = lights.get(own)?;
        Some(LightSample::new(v, solved, false))
    }

    /// The samples of `point` over `probes` ([`Self::point_sample`]), each probe's lights
    /// solved on the way, the solved ones smoothed ([`smooth_solved`]): the table input the
    /// converter builds (which solves each probe's lights once for all points), for a caller
    /// with the probes at hand.
    pub fn point_samples(
        &self,
        point: Vec3,
        probes: &[ProbeView<'_>],
    ) -> (Vec<Vec3>, Vec<[f32; 3]>) {
        let mut samples: Vec<LightSample> = probes
            .iter()
            .filter_map(|p| self.point_sample(point, p, &self.probe_lights(p)))
            .collect();
        smooth_solved(&mut samples);
        samples
            .into_iter()
            .map(|s| (s.direction, s.radiance))
            .unzip()
    }
}

/// A pixel's footprint: `(light, share)` for each light it holds, and its share on open sky.
#[derive(Clone, Debug, PartialEq)]
struct Footprint {
    lights: Vec<(u32, f64)>,
    open: f64,
}

/// Solves `a·x = b` (`b` three right-hand sides) by Gaussian elimination with partial
/// pivoting; `None` when `a` is singular (a pivot below 1e-12 of the largest entry).
fn solve(a: &[Vec<f64>], b: &[[f64; 3]]) -> Option<Vec<[f64; 3]>> {
    let n = a.len();
    let mut m: Vec<Vec<f64>> = a.to_vec();
    let mut r: Vec<[f64; 3]> = b.to_vec();
    let scale = m
        .iter()
        .flatten()
        .fold(0.0f64, |s, x| s.max(x.abs()))
        .max(f64::MIN_POSITIVE);
    for col in 0..n {
        let piv = (col..n).max_by(|&x, &y| m[x][col].abs().total_cmp(&m[y][col].abs()))?;
        if m[piv][col].abs() < 1e-12 * scale {
            return None;
        }
        m.swap(col, piv);
        r.swap(col, piv);
        let (pivot_row, pivot_r) = (m[col].clone(), r[col]);
        for (row, rr) in m.iter_mut().zip(r.iter_mut()).skip(col + 1) {
            let f = row[col] / pivot_row[col];
            for (x, p) in row.iter_mut().zip(&pivot_row).skip(col) {
                *x -= f * p;
            }
            for (x, p) in rr.iter_mut().zip(pivot_r) {
                *x -= f * p;
            }
        }
    }
    let mut x = vec![[0.0f64; 3]; n];
    for row in (0..n).rev() {
        for c in 0..3 {
            let s: f64 = (row + 1..n).map(|k| m[row][k] * x[k][c]).sum();
            x[row][c] = (r[row][c] - s) / m[row][row];
        }
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::Pose;

    /// A 0.4 m square light (radiance 10, facing down) just under a ceiling (0.5), probes
    /// whose pixels hold the mean over the same sub-rays the shares are measured with: the rim
    /// vertices' samples must come back as the light's own radiance.
    #[test]
    fn rim_points_read_the_light_without_its_background() {
        use crate::lights::ProbeView;
        use crate::pose::Pose;
        use crate::projection::Projection;
        use crate::raycast::RayCaster;
        let (l, b) = (10.0f32, 0.5f32);
        let z = 0.99;
        let positions = vec![
            // Ceiling at z = 1, facing down.
            Vec3::new(-5.0, -5.0, 1.0),
            Vec3::new(5.0, -5.0, 1.0),
            Vec3::new(5.0, 5.0, 1.0),
            Vec3::new(-5.0, 5.0, 1.0),
            // The light.
            Vec3::new(-0.2, -0.2, z),
            Vec3::new(0.2, -0.2, z),
            Vec3::new(0.2, 0.2, z),
            Vec3::new(-0.2, 0.2, z),
        ];
        let triangles = vec![[0, 2, 1], [0, 3, 2], [4, 6, 5], [4, 7, 6]];
        let caster = RayCaster::new(&positions, &triangles);
        let is_light = |t: u32| t >= 2;
        let mesh = Mesh {
            positions: positions.clone(),
            normals: Vec::new(),
            triangles: triangles.clone(),
        };
        let groups = LightGroups::new(&mesh, &[2, 3], |_, _| true);
        let reader = LightReader {
            mesh: &mesh,
            caster: &caster,
            groups: &groups,
        };
        let (w, h) = (64u32, 32u32);
        let probe_at = |p: Vec3| {
            let pose = Pose::at(p);
            let mut img = crate::image::HdrImage::new(w, h);
            for j in 0..h {
                for i in 0..w {
                    let mut sum = 0.0f32;
                    for bb in 0..SAMPLE_SUB {
                        for aa in 0..SAMPLE_SUB {
                            let x = i as f32 + (aa as f32 + 0.5) / SAMPLE_SUB as f32;
                            let y = j as f32 + (bb as f32 + 0.5) / SAMPLE_SUB as f32;
                            let d = Projection::LatLong.image_to_dir(x, y, w, h).unwrap();
                            sum += match caster.closest_hit(p, d, f32::INFINITY) {
                                Some(hit) if is_light(hit.triangle) => l,
                                Some(_) => b,
                                None => 0.0,
                            };
                        }
                    }
                    img.set(i, j, [sum / (SAMPLE_SUB * SAMPLE_SUB) as f32; 3]);
                }
            }
            (img, pose)
        };
        let probes: Vec<_> = [
            Vec3::ZERO,
            Vec3::new(0.3, 0.1, 0.0),
            Vec3::new(-0.2, 0.3, 0.2),
            Vec3::new(0.1, -0.3, 0.1),
        ]
        .into_iter()
        .map(probe_at)
        .collect();
        let views: Vec<ProbeView<'_>> = probes
            .iter()
            .map(|(img, pose)| ProbeView {
                image: img,
                projection: Projection::LatLong,
                pose: *pose,
                missing_cone: 0.0,
            })
            .collect();
        let (mut unmixed, mut plain) = (0usize, Vec::new());
        for v in [
            Vec3::new(0.2, 0.2, z),
            Vec3::new(0.2, 0.0, z),
            Vec3::new(-0.2, 0.2, z),
        ] {
            let (d, r) = reader.point_samples(v, &views);
            assert_eq!(d.len(), r.len());
            for x in &r {
                // Exact up to f32 rounding: the pixels were made by the model unmixed.
                assert_rgb(*x, [l; 3], 1e-4 * l);
            }
            unmixed += r.len();
            plain.extend(crate::table::vertex_samples(v, &views, Some(&caster)).1);
        }
        assert!(unmixed >= 6, "{unmixed} samples");
        // Plain lookups on the rim read part ceiling.
        let mean = plain.iter().map(|x| x[0]).sum::<f32>() / plain.len() as f32;
        assert!(mean < 0.8 * l, "plain lookups {mean}");
    }

    fn assert_rgb(a: [f32; 3], b: [f32; 3], tol: f32) {
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() <= tol, "{a:?} vs {b:?}");
        }
    }

    /// A 1.2 × 0.3 m panel of two triangles at radiances 12 and 6 side by side under a
    /// ceiling (0.4), seen by a 64 × 32 probe whose pixels are rendered as a 16-sample
    /// capture would be (16 random sample positions per pixel: the noise of a noisy probe
    /// across the edges). Each light's radiance, solved over all its pixels, comes back
    /// within 5 %, where one rim pixel unmixed is up to tens of per cent off and reading both
    /// lights as one would give their blend.
    #[test]
    fn lights_side_by_side_are_solved_apart_from_noisy_pixels() {
        let z = 2.2;
        let positions = vec![
            Vec3::new(-5.0, -5.0, 2.5),
            Vec3::new(5.0, -5.0, 2.5),
            Vec3::new(5.0, 5.0, 2.5),
            Vec3::new(-5.0, 5.0, 2.5),
            Vec3::new(-0.6, -0.15, z),
            Vec3::new(0.6, -0.15, z),
            Vec3::new(0.6, 0.15, z),
            Vec3::new(-0.6, 0.15, z),
        ];
        // Ceiling facing down; the panel's two triangles facing down.
        let triangles = vec![[0, 2, 1], [0, 3, 2], [4, 6, 5], [4, 7, 6]];
        let radiance = |t: u32| match t {
            2 => 12.0f32,
            3 => 6.0,
            _ => 0.4,
        };
        let caster = RayCaster::new(&positions, &triangles);
        let mesh = Mesh {
            positions,
            normals: Vec::new(),
            triangles,
        };
        let groups = LightGroups::new(&mesh, &[2, 3], |a, b| a == b);
        assert_eq!(groups.count(), 2);
        let reader = LightReader {
            mesh: &mesh,
            caster: &caster,
            groups: &groups,
        };
        let (w, h) = (128u32, 64u32);
        let at = Vec3::new(0.4, -1.0, 1.0);
        let mut img = crate::image::HdrImage::new(w, h);
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for j in 0..h {
            for i in 0..w {
                let mut sum = 0.0f32;
                for _ in 0..16 {
                    // xorshift: a capture's random sample positions in the pixel.
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    let (u, v) = (
                        (state >> 40) as f32 / (1u64 << 24) as f32,
                        (state & 0xff_ffff) as f32 / (1u64 << 24) as f32,
                    );
                    let d = Projection::LatLong
                        .image_to_dir(i as f32 + u, j as f32 + v, w, h)
                        .unwrap();
                    sum += caster
                        .closest_hit(at, d, f32::INFINITY)
                        .map_or(0.0, |hit| radiance(hit.triangle));
                }
                img.set(i, j, [sum / 16.0; 3]);
            }
        }
        let view = ProbeView {
            image: &img,
            projection: Projection::LatLong,
            pose: Pose::at(at),
            missing_cone: 0.0,
        };
        let lights = reader.probe_lights(&view);
        let got: Vec<f32> = (0..2).map(|g| lights.get(g).unwrap()[0]).collect();
        let [hi, lo] =
            [groups.group(2).unwrap(), groups.group(3).unwrap()].map(|g| got[g as usize]);
        // 5 %, the bound on a light's own pixels: the solved radiance keeps the
        // 16-sample noise of the rim pixels, averaged over the light's pixels (−1.7 … +3.5 %
        // over four seeds of the sample positions).
        assert!((hi / 12.0 - 1.0).abs() < 0.05, "{got:?}");
        assert!((lo / 6.0 - 1.0).abs() < 0.05, "{got:?}");
    }
}
