//! Distant light (sky and sun through the room's openings) as one map of world directions,
//! estimated jointly from every probe pixel that sees out of the mesh.
//!
//! Distant light is the same wherever it is seen from; only its visibility changes with the
//! position. A probe pixel that looks out holds the mean of the distant radiance over the
//! part of its footprint that is not blocked by the mesh. Each probe sees the sun (or any
//! small bright source) smeared over a whole pixel, but probes near a window's frame see only
//! part of that pixel out of the room, and which part differs from probe to probe. The map is
//! therefore finer than the probes (cells of about an eighth of a probe pixel at the sample's
//! resolution) and solved for by maximum-likelihood expectation maximisation (Shepp and Vardi
//! 1982), the multiplicative non-negative update for `y = A L`: `y` the probe pixels, `A` the
//! visible share of each map cell in each pixel's footprint (cast against the mesh), `L` the
//! map. Where no probe tells parts of a pixel apart the map stays flat over it, as the probes
//! show; where the frame does, the light moves to the cells that explain every probe.
//!
//! A pixel's blocked share holds the wall's radiance, which the model leaves out (it is
//! small next to what comes through an opening); the map is a little bright next to frames.

use glam::Vec3;
use rayon::prelude::*;
use sslf_model::image::luminance;
use sslf_model::projection::{PIXEL_SPOTS, Projection, in_missing_cone};
use sslf_model::sampling::Discrete;

use crate::error::Result;
use crate::scene::LightFieldScene;

/// Settings of the distant-light map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DistantSettings {
    /// Map width in cells (height is half); at least the widest probe's width.
    pub width: u32,
    /// Expectation-maximisation iterations.
    pub iterations: u32,
}

impl Default for DistantSettings {
    /// 512 × 256 cells (0.7°, about the sun's diameter), 200 iterations: the update moves a
    /// sun's light into its cell slowly, and at 40 a third of it still sat in cells up to two
    /// cells away, open to viewers that do not see the sun (the sample's `held_04`: 0.58 → 0.14
    /// relative RMSE; 1000 iterations change nothing more).
    fn default() -> Self {
        DistantSettings {
            width: 512,
            iterations: 200,
        }
    }
}

/// The distant-light map with a sampling distribution over its cells.
#[derive(Clone, Debug)]
pub struct DistantMap {
    w: u32,
    h: u32,
    /// Per cell: radiance; meaningful where `seen`.
    radiance: Vec<[f32; 3]>,
    /// Per cell: whether some probe pixel sees out through it.
    seen: Vec<bool>,
    /// The seen cells, and which to sample.
    cells: Vec<u32>,
    pick: Discrete,
    /// Probe pixels that looked out (the measurements).
    pub pixels: usize,
}

/// How far (in cells of the map, 0.7° each at its default size) a leaving ray that no probe
/// answers looks for a seen cell ([`DistantMap::radiance_near`]): 32 cells, about 22°, the
/// width of the gaps a capture on stage lines leaves in a window's sky.
pub const GAP_CELLS: u32 = 32;

/// Most map cells (4096 × 2048).
const MAX_WIDTH: u32 = 4096;
/// Rings of map cells beyond the nearest seen one that [`DistantMap::radiance_near`] blends:
/// 4 cells, about one probe pixel of the sample (2.8°). Measured on the sample's held-out
/// views before its `window` group (`held_08` then looked through a gap of the capture's
/// sky): relative RMSE 0.38 with the nearest cell alone, 0.29 with 4 rings, 0.30 with 8, 0.29 with 16 (mean over the views 0.153, 0.145,
/// 0.145, 0.147).
const GAP_BLEND: i64 = 4;

/// Most sub-directions per probe pixel side.
const MAX_SUB: u32 = 8;

/// Which cell of a `w × h` lat-long map (conventions.md §4) world direction `d` falls in.
fn cell_index(w: u32, h: u32, d: Vec3) -> usize {
    let (i, j) = Projection::LatLong.dir_to_pixel(d, w, h).unwrap_or((0, 0));
    (j * w + i) as usize
}

/// One measurement: a probe pixel's value and the visible cells of its footprint.
struct Row {
    y: [f32; 3],
    /// (cell, share of the pixel's footprint), shares summing to at most 1.
    a: Vec<(u32, f32)>,
}

impl DistantMap {
    /// Builds the map from every probe of `scene`; `None` when no probe pixel sees out.
    /// Stages: each probe's pixels that see out as measurements (`probe_rows`), the map
    /// solved from them (`solve`), and the distribution that samples it (`cell_picker`).
    pub fn build(scene: &LightFieldScene, settings: DistantSettings) -> Result<Option<Self>> {
        let widest = scene.probes.iter().map(|p| p.width).max().unwrap_or(0);
        if widest == 0 {
            return Ok(None);
        }
        let w = settings.width.max(widest).clamp(4, MAX_WIDTH) & !1;
        let h = w / 2;
        // A best-effort read leaves out the probes it cannot read (listed by the scene).
        let images: Vec<Option<&sslf_model::HdrImage>> = (0..scene.probes.len() as u32)
            .map(|k| match scene.probe_image(k) {
                Ok(img) => Ok(Some(img)),
                Err(_) if scene.best_effort() => Ok(None),
                Err(e) => Err(e),
            })
            .collect::<Result<_>>()?;
        let rows: Vec<Row> = scene
            .probes
            .par_iter()
            .zip(images.par_iter())
            .flat_map_iter(|(info, img)| match img {
                Some(img) => probe_rows(&scene.caster, info, img, w, h),
                None => Vec::new(),
            })
            .collect();
        if rows.is_empty() {
            return Ok(None);
        }
        let (radiance, seen) = solve(&rows, (w * h) as usize, settings.iterations);
        let Some((cells, pick)) = cell_picker(&radiance, &seen, w, h) else {
            return Ok(None);
        };
        Ok(Some(DistantMap {
            w,
            h,
            radiance,
            seen,
            cells,
            pick,
            pixels: rows.len(),
        }))
    }

    /// Map size in cells (width, height).
    pub fn size(&self) -> (u32, u32) {
        (self.w, self.h)
    }

    /// Cells some probe sees out through.
    pub fn seen_cells(&self) -> usize {
        self.cells.len()
    }

    /// The centre directions of the seen cells whose luminance is above `contrast` times the
    /// median seen cell's and that lie within 4 cells of the brightest, brightest first, at
    /// most `max` (a compact bright source: the sun), each with its share of their light
    /// (luminance × solid angle; the shares sum to 1).
    /// None where the median cell is black (an opening onto black: a few noisy cells would
    /// otherwise stand out of nothing).
    pub fn bright_cells(&self, contrast: f32, max: usize) -> Vec<(Vec3, f32)> {
        self.disc(&self.bright_cell_indices(contrast, max))
    }

    /// The centre directions of `cells`, each with its share of their light (luminance ×
    /// solid angle; the shares sum to 1); none when they hold no light.
    pub(crate) fn disc(&self, cells: &[u32]) -> Vec<(Vec3, f32)> {
        let dir = |c: u32| Projection::LatLong.pixel_dir(c % self.w, c / self.w, self.w, self.h);
        let mut disc: Vec<(Vec3, f32)> = cells
            .iter()
            .filter_map(|&c| {
                let e = luminance(self.radiance[c as usize]) * self.solid_angle(c);
                dir(c).map(|d| (d, e))
            })
            .collect();
        let total: f32 = disc.iter().map(|(_, e)| e).sum();
        if !(total > 0.0 && total.is_finite()) {
            return Vec::new();
        }
        for (_, e) in &mut disc {
            *e /= total;
        }
        disc
    }

    /// The cells of [`Self::bright_cells`], brightest first.
    pub(crate) fn bright_cell_indices(&self, contrast: f32, max: usize) -> Vec<u32> {
        let mut lum: Vec<(f32, u32)> = self
            .cells
            .iter()
            .map(|&c| (luminance(self.radiance[c as usize]), c))
            .filter(|(l, _)| l.is_finite())
            .collect();
        lum.sort_by(|a, b| b.0.total_cmp(&a.0));
        let Some(&(median, _)) = lum.get(lum.len() / 2) else {
            return Vec::new();
        };
        if median <= 0.0 {
            return Vec::new();
        }
        let dir = |c: u32| Projection::LatLong.pixel_dir(c % self.w, c / self.w, self.w, self.h);
        let bright: Vec<(Vec3, u32)> = lum
            .iter()
            .take_while(|(l, _)| *l > contrast * median)
            .take(max)
            .filter_map(|&(_, c)| dir(c).map(|d| (d, c)))
            .collect();
        // One disc: the brightest cell and those within `cluster` radians of it (a cell the
        // map's solve left bright elsewhere is not a second sun).
        let cluster = 4.0 * std::f32::consts::PI / self.h.max(1) as f32;
        let Some(&(top, _)) = bright.first() else {
            return Vec::new();
        };
        bright
            .into_iter()
            .filter(|(d, _)| d.angle_between(top) <= cluster)
            .map(|(_, c)| c)
            .collect()
    }

    /// The map split into a compact bright source and the rest (the sun and the sky): the
    /// irradiance the cells of [`Self::bright_cells`] send (per channel, radiance × solid
    /// angle, summed: what a surface facing them receives) and a copy of the map that samples
    /// only the other cells. A renderer then sends one shadow ray towards the sun instead of
    /// finding it by chance among the map's samples. `None` without such cells, or when no
    /// other cell is seen.
    pub fn split_bright(&self, contrast: f32, max: usize) -> Option<([f32; 3], DistantMap)> {
        let bright = self.bright_cell_indices(contrast, max);
        if bright.is_empty() {
            return None;
        }
        let mut e = [0.0f64; 3];
        for &c in &bright {
            let omega = f64::from(self.solid_angle(c));
            for (ch, v) in e.iter_mut().enumerate() {
                *v += f64::from(self.radiance[c as usize][ch]) * omega;
            }
        }
        let mut seen = self.seen.clone();
        for &c in &bright {
            seen[c as usize] = false;
        }
        let (cells, pick) = cell_picker(&self.radiance, &seen, self.w, self.h)?;
        let rest = DistantMap {
            w: self.w,
            h: self.h,
            radiance: self.radiance.clone(),
            seen,
            cells,
            pick,
            pixels: self.pixels,
        };
        Some((e.map(|v| v as f32), rest))
    }

    /// Over the map cells whose centres lie within `radius` radians of `d` and satisfy
    /// `inside` (a probe pixel's footprint): the mean radiance of the cells `open` says are
    /// open, over the mean of them all (luminance, by solid angle); `None` where the
    /// footprint holds no light or no open cell. A probe pixel that sees out through its whole
    /// footprint holds the footprint's mean; a viewer's ray that leaves through part of it
    /// should read the mean of that part, which is the pixel times this ratio: a sun a map
    /// cell wide in the part counts fully, one behind a frame not at all, and a uniform sky
    /// reads as the pixel (the viewer's rays that meet the frame already stand for the part
    /// it hides).
    ///
    /// `sun`: the cells (sorted) that hold a compact source whose direction is known more
    /// finely than the map's cells, and the share of its light the viewer sees
    /// (`sun_open`, asked only when such a cell lies in the footprint). Their light counts as
    /// open by that share rather than by each cell's centre: where few probes saw the sun
    /// past a frame, the solve leaves its light spread over cells up to a few degrees apart,
    /// and a viewer that sees one of them past the frame would otherwise see a sun that is
    /// hidden from it.
    pub fn open_ratio(
        &self,
        d: Vec3,
        radius: f32,
        inside: impl Fn(Vec3) -> bool,
        open: impl Fn(Vec3) -> bool,
        sun: &[u32],
        sun_open: impl FnOnce() -> f32,
    ) -> Option<f32> {
        let (w, h) = (self.w as i64, self.h as i64);
        let c = cell_index(self.w, self.h, d) as i64;
        let (ci, cj) = (c % w, c / w);
        let pi = std::f32::consts::PI;
        let rows = (radius / (pi / h as f32)).ceil() as i64 + 1;
        let cos_r = radius.cos();
        // Luminance × solid angle and solid angle, of all the footprint's cells and of the
        // open ones.
        let (mut all, mut seen, mut all_sa, mut seen_sa) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        // The light of the footprint's sun cells, counted open by `sun_open`'s share.
        let mut sun_light = 0.0f64;
        for j in (cj - rows).max(0)..=(cj + rows).min(h - 1) {
            let theta = pi * (j as f32 + 0.5) / h as f32;
            let sin = theta.sin().max(1e-3);
            let cols = ((radius / sin) / (std::f32::consts::TAU / w as f32)).ceil() as i64 + 1;
            for i in (ci - cols)..=(ci + cols).min(ci + w / 2) {
                let k = (j * w + i.rem_euclid(w)) as u32;
                if !self.seen[k as usize] {
                    continue;
                }
                let Some(dc) =
                    Projection::LatLong.pixel_dir(k % self.w, k / self.w, self.w, self.h)
                else {
                    continue;
                };
                if dc.dot(d) < cos_r || !inside(dc) {
                    continue;
                }
                let sa = self.solid_angle(k) as f64;
                let e = (luminance(self.radiance[k as usize]) as f64).max(0.0) * sa;
                all += e;
                all_sa += sa;
                let is_open = open(dc);
                if is_open {
                    seen_sa += sa;
                }
                if sun.binary_search(&k).is_ok() {
                    sun_light += e;
                } else if is_open {
                    seen += e;
                }
            }
        }
        if sun_light > 0.0 {
            seen += sun_light * f64::from(sun_open().clamp(0.0, 1.0));
        }
        (all > 0.0 && seen_sa > 0.0).then(|| ((seen / all) / (seen_sa / all_sa)) as f32)
    }

    /// Radiance from world direction `d`, or where no probe saw out that way, from the seen
    /// cells around the gap: the nearest Chebyshev ring within `ring` cells that holds one, and
    /// `GAP_BLEND` rings beyond, weighted by inverse squared distance. The sky varies slowly,
    /// and a capture leaves gaps in it that a viewer elsewhere looks through.
    pub fn radiance_near(&self, d: Vec3, ring: u32) -> Option<[f32; 3]> {
        let c = cell_index(self.w, self.h, d);
        if self.seen[c] {
            return Some(self.radiance[c]);
        }
        let (w, h) = (self.w as i64, self.h as i64);
        let (ci, cj) = ((c as i64) % w, (c as i64) / w);
        let seen_at = |di: i64, dj: i64| -> Option<usize> {
            let j = cj + dj;
            if !(0..h).contains(&j) {
                return None;
            }
            let k = (j * w + (ci + di).rem_euclid(w)) as usize;
            self.seen[k].then_some(k)
        };
        // The seen cells on Chebyshev ring r around the gap's cell.
        let ring_cells = |r: i64| {
            (-r..=r)
                .flat_map(move |dj| (-r..=r).map(move |di| (di, dj)))
                .filter(move |&(di, dj)| di.abs().max(dj.abs()) == r)
                .filter_map(move |(di, dj)| seen_at(di, dj).map(|k| (di, dj, k)))
        };
        // The nearest ring holding a seen cell and GAP_BLEND rings beyond it (the rings inside
        // it hold none), weighted by inverse squared cell distance: one cell alone is one noisy
        // solve of the map, and the sky beside a gap is what the gap most likely holds.
        let r0 = (1..=ring as i64).find(|&r| ring_cells(r).next().is_some())?;
        let (mut acc, mut wsum) = ([0.0f64; 3], 0.0f64);
        for (di, dj, k) in (r0..=r0 + GAP_BLEND).flat_map(ring_cells) {
            let wt = 1.0 / (di * di + dj * dj) as f64;
            for (a, v) in acc.iter_mut().zip(self.radiance[k]) {
                *a += wt * v as f64;
            }
            wsum += wt;
        }
        (wsum > 0.0).then(|| acc.map(|a| (a / wsum) as f32))
    }

    /// Radiance arriving from world direction `d`; `None` where no probe saw out that way.
    pub fn radiance(&self, d: Vec3) -> Option<[f32; 3]> {
        let c = cell_index(self.w, self.h, d);
        self.seen[c].then(|| self.radiance[c])
    }

    /// `(cos θ0, cos θ1, φ at column start, Δφ)` of cell `c` (φ decreases with the column).
    fn bounds(&self, c: u32) -> (f32, f32, f32, f32) {
        let (i, j) = (c % self.w, c / self.w);
        let pi = std::f32::consts::PI;
        let t0 = pi * j as f32 / self.h as f32;
        let t1 = pi * (j + 1) as f32 / self.h as f32;
        let dphi = std::f32::consts::TAU / self.w as f32;
        (t0.cos(), t1.cos(), pi - dphi * i as f32, dphi)
    }

    fn solid_angle(&self, c: u32) -> f32 {
        Projection::LatLong.pixel_solid_angle(c % self.w, c / self.w, self.w, self.h)
    }

    /// The density per steradian with which [`Self::sample`] draws world direction `d` (0
    /// where its cell is not sampled), so that a renderer can weigh these samples against
    /// directions drawn another way (multiple importance sampling).
    pub fn pdf(&self, d: Vec3) -> f32 {
        let c = cell_index(self.w, self.h, d) as u32;
        match self.cells.binary_search(&c) {
            Ok(k) => self.pick.probability(k) / self.solid_angle(c).max(f32::MIN_POSITIVE),
            Err(_) => 0.0,
        }
    }

    /// A world direction from three uniforms: a cell picked as [`DistantMap::build`] says,
    /// uniform in solid angle within it. Returns the direction, its pdf (per steradian) and
    /// the cell's radiance.
    pub fn sample(&self, u: [f32; 3]) -> (Vec3, f32, [f32; 3]) {
        let (k, p) = self.pick.sample(u[0]);
        let c = self.cells[k];
        let (z0, z1, phi0, dphi) = self.bounds(c);
        let z = z0 + (z1 - z0) * u[1];
        let phi = phi0 - dphi * u[2];
        let r = (1.0 - z * z).max(0.0).sqrt();
        let d = Vec3::new(r * phi.cos(), r * phi.sin(), z);
        let pdf = p / self.solid_angle(c).max(f32::MIN_POSITIVE);
        (d, pdf, self.radiance[c as usize])
    }
}

/// The measurements of one probe for the map of `w × h` cells: each pixel that sees out
/// (its centre or a corner) with the cells its visible sub-rays fall in.
fn probe_rows(
    caster: &sslf_model::RayCaster,
    info: &sslf_field::ProbeInfo,
    img: &sslf_model::HdrImage,
    w: u32,
    h: u32,
) -> Vec<Row> {
    let (pw, ph) = (info.width, info.height);
    let q = w.div_ceil(pw).clamp(1, MAX_SUB);
    let pos = info.pose.position;
    let sees_out = |dp: Vec3| {
        !in_missing_cone(dp, info.missing_cone)
            && !caster.occluded(pos, info.pose.dir_to_world(dp), f32::INFINITY)
    };
    // Per pixel: whether any of its centre and corners sees out.
    let out: Vec<bool> = (0..ph)
        .flat_map(|j| (0..pw).map(move |i| (i, j)))
        .map(|(i, j)| {
            PIXEL_SPOTS.iter().any(|&(a, b)| {
                info.projection
                    .image_to_dir(i as f32 + a, j as f32 + b, pw, ph)
                    .is_some_and(sees_out)
            })
        })
        .collect();
    let mut rows = Vec::new();
    for j in 0..ph {
        for i in 0..pw {
            let y = img.get(i, j);
            if !out[(j * pw + i) as usize] || !y.iter().all(|c| c.is_finite() && *c >= 0.0) {
                continue;
            }
            let mut a: Vec<(u32, f32)> = Vec::with_capacity((q * q) as usize);
            let mut valid = 0u32;
            for b in 0..q {
                for c in 0..q {
                    let x = i as f32 + (c as f32 + 0.5) / q as f32;
                    let yy = j as f32 + (b as f32 + 0.5) / q as f32;
                    let Some(dp) = info.projection.image_to_dir(x, yy, pw, ph) else {
                        continue;
                    };
                    valid += 1;
                    if sees_out(dp) {
                        let cell = cell_index(w, h, info.pose.dir_to_world(dp));
                        a.push((cell as u32, 1.0));
                    }
                }
            }
            if a.is_empty() {
                continue;
            }
            let share = a.len() as f32 / valid as f32;
            // The blocked share shows the mesh: take out the mean of the
            // neighbouring pixels that see only the mesh.
            let inside = img.neighbour_mean(i, j, |x, y| !out[(y * pw + x) as usize]);
            let y: [f32; 3] = match inside {
                Some(m) => std::array::from_fn(|c| (y[c] - (1.0 - share) * m[c]).max(0.0)),
                None => y,
            };
            a.sort_unstable_by_key(|e| e.0);
            let mut merged: Vec<(u32, f32)> = Vec::with_capacity(a.len());
            for (cell, s) in a {
                match merged.last_mut() {
                    Some(last) if last.0 == cell => last.1 += s,
                    _ => merged.push((cell, s)),
                }
            }
            let inv = 1.0 / valid as f32;
            merged.iter_mut().for_each(|e| e.1 *= inv);
            rows.push(Row { y, a: merged });
        }
    }
    rows
}

/// Solves `y = A L` for the map by maximum-likelihood EM over `rows`, `n` cells,
/// `iterations` rounds per channel; returns the radiance per cell and whether some pixel saw
/// it.
fn solve(rows: &[Row], n: usize, iterations: u32) -> (Vec<[f32; 3]>, Vec<bool>) {
    // Sensitivity (Σ_m a_ms) and the starting map: per cell, the share-weighted mean of
    // the pixels that see it.
    let mut norm = vec![0.0f64; n];
    let mut start = vec![[0.0f64; 3]; n];
    for r in rows {
        let total: f32 = r.a.iter().map(|e| e.1).sum();
        for &(cell, s) in &r.a {
            norm[cell as usize] += s as f64;
            for (acc, y) in start[cell as usize].iter_mut().zip(r.y) {
                *acc += s as f64 * (y / total) as f64;
            }
        }
    }
    let seen: Vec<bool> = norm.iter().map(|s| *s > 0.0).collect();
    let channels: Vec<Vec<f64>> = (0..3)
        .into_par_iter()
        .map(|ch| {
            let mut l: Vec<f64> = (0..n)
                .map(|c| if seen[c] { start[c][ch] / norm[c] } else { 0.0 })
                .collect();
            let mut back = vec![0.0f64; n];
            for _ in 0..iterations {
                back.iter_mut().for_each(|b| *b = 0.0);
                for r in rows {
                    let pred: f64 = r.a.iter().map(|&(c, s)| s as f64 * l[c as usize]).sum();
                    let y = r.y[ch] as f64;
                    if pred <= 0.0 {
                        continue;
                    }
                    let ratio = y / pred;
                    for &(c, s) in &r.a {
                        back[c as usize] += s as f64 * ratio;
                    }
                }
                for c in 0..n {
                    if seen[c] {
                        l[c] *= back[c] / norm[c];
                    }
                }
            }
            l
        })
        .collect();
    let radiance: Vec<[f32; 3]> = (0..n)
        .map(|c| std::array::from_fn(|ch| channels[ch][c] as f32))
        .collect();
    (radiance, seen)
}

/// The seen cells of a `w × h` map and the distribution that picks them: half by power
/// (solid angle × luminance), half by solid angle alone, so that dim sky behind a sun that is
/// mostly blocked is still sampled. `None` when no cell was seen.
fn cell_picker(
    radiance: &[[f32; 3]],
    seen: &[bool],
    w: u32,
    h: u32,
) -> Option<(Vec<u32>, Discrete)> {
    // Pick cells half by power (solid angle × luminance), half by solid angle alone, so
    // that dim sky behind a sun that is mostly blocked is still sampled.
    let cells: Vec<u32> = (0..(w * h)).filter(|&c| seen[c as usize]).collect();
    let omega = |c: u32| f64::from(Projection::LatLong.pixel_solid_angle(c % w, c / w, w, h));
    let power: Vec<f64> = cells
        .iter()
        .map(|&c| omega(c) * f64::from(luminance(radiance[c as usize]).max(0.0)))
        .collect();
    let (pt, at): (f64, f64) = (power.iter().sum(), cells.iter().map(|&c| omega(c)).sum());
    if at <= 0.0 {
        return None;
    }
    let pick = Discrete::new(cells.iter().zip(&power).map(|(&c, p)| {
        if pt > 0.0 {
            0.5 * p / pt + 0.5 * omega(c) / at
        } else {
            omega(c) / at
        }
    }));
    Some((cells, pick))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `w × h` map of uniform sky radiance `sky` with cell `sun` at `bright`, all seen.
    fn map_with_sun(w: u32, h: u32, sky: f32, sun: u32, bright: f32) -> DistantMap {
        let mut radiance = vec![[sky; 3]; (w * h) as usize];
        radiance[sun as usize] = [bright; 3];
        let seen = vec![true; (w * h) as usize];
        let (cells, pick) = cell_picker(&radiance, &seen, w, h).unwrap();
        DistantMap {
            w,
            h,
            radiance,
            seen,
            cells,
            pick,
            pixels: 1,
        }
    }

    #[test]
    fn the_sun_splits_off_with_its_irradiance_and_is_never_sampled_again() {
        let (w, h) = (64, 32);
        let sun = 10 * w + 20;
        let map = map_with_sun(w, h, 1.0, sun, 1e5);
        let (e, rest) = map.split_bright(SUN_CONTRAST_FOR_TEST, 16).unwrap();
        // The sun cell's radiance times its solid angle (one cell stands out).
        let omega = Projection::LatLong.pixel_solid_angle(sun % w, sun / w, w, h);
        for c in e {
            assert!(
                (c - 1e5 * omega).abs() <= 1e-4 * 1e5 * omega,
                "{c} vs {}",
                1e5 * omega
            );
        }
        // The rest never picks the sun's cell; its samples are the uniform sky (pdf by solid
        // angle, equal to 1/(4π) over the sphere less one cell).
        for k in 0..2000u32 {
            let u = [(k as f32 + 0.5) / 2000.0, 0.37, 0.61];
            let (d, pdf, l) = rest.sample(u);
            assert_ne!(cell_index(w, h, d), sun as usize);
            assert_eq!(l, [1.0; 3]);
            let want = 1.0 / (4.0 * std::f32::consts::PI - omega);
            assert!((pdf - want).abs() <= 1e-3 * want, "{pdf} vs {want}");
            // The density of a direction, asked afterwards, is the one it was drawn with.
            assert!(
                (rest.pdf(d) - pdf).abs() <= 1e-5 * pdf,
                "{} vs {pdf}",
                rest.pdf(d)
            );
        }
        // That density integrates to 1 over the sphere; in the sun's cell it is 0 for the rest
        // and, for the whole map, far above the sky's (half its picks go by power).
        let integral = |m: &DistantMap| -> f64 {
            (0..w * h)
                .map(|c| {
                    let d = Projection::LatLong.pixel_dir(c % w, c / w, w, h).unwrap();
                    f64::from(m.pdf(d) * Projection::LatLong.pixel_solid_angle(c % w, c / w, w, h))
                })
                .sum()
        };
        let sun_dir = Projection::LatLong
            .pixel_dir(sun % w, sun / w, w, h)
            .unwrap();
        for m in [&map, &rest] {
            assert!((integral(m) - 1.0).abs() < 1e-4, "{}", integral(m));
        }
        assert_eq!(rest.pdf(sun_dir), 0.0);
        assert!(map.pdf(sun_dir) > 1000.0 * map.pdf(-sun_dir));
        // A uniform sky has no sun to split.
        assert!(
            map_with_sun(w, h, 1.0, sun, 1.0)
                .split_bright(SUN_CONTRAST_FOR_TEST, 16)
                .is_none()
        );
    }

    #[test]
    fn a_spread_sun_counts_open_by_its_known_direction_not_by_its_cells() {
        // The solve left the sun's light over two cells of one row (equal solid angles); the
        // sun is in the first, which the viewer does not see; the second and the sky at and
        // right of its column it does.
        let (w, h) = (64, 32);
        let (c1, c2) = (10 * w + 20, 10 * w + 21);
        let mut spread = map_with_sun(w, h, 1.0, c1, 1e4);
        spread.radiance[c2 as usize] = [1e4; 3];
        let d = Projection::LatLong.pixel_dir(c1 % w, c1 / w, w, h).unwrap();
        let radius = 4.0 * std::f32::consts::PI / h as f32;
        let right_of = |col: u32| {
            move |dc: Vec3| cell_index(w, h, dc) as u32 % w >= col && dc.dot(d) > radius.cos()
        };
        let open = right_of(21);
        let ratio = |m: &DistantMap, open: &dyn Fn(Vec3) -> bool, sun: &[u32], share: f32| {
            m.open_ratio(d, radius, |_| true, open, sun, || share)
                .unwrap()
        };
        // The same light in one cell (twice the radiance; a sun cell's light is all the
        // sun's, so the other holds none), read cell by cell: in the hidden c1, the truth for
        // a viewer that does not see the sun's direction (share 0); in the open c2, for one
        // that does (share 1; the cells' solid angles are equal).
        let placed = |at: u32, other: u32| {
            let mut m = map_with_sun(w, h, 1.0, at, 2e4);
            m.radiance[other as usize] = [0.0; 3];
            m
        };
        let hidden = ratio(&placed(c1, c2), &open, &[], 0.0);
        let seen = ratio(&placed(c2, c1), &open, &[], 0.0);
        let sun = [c1, c2];
        for (got, want) in [
            (ratio(&spread, &open, &sun, 0.0), hidden),
            (ratio(&spread, &open, &sun, 1.0), seen),
        ] {
            // The same sums in another order: f32 rounding of f64 sums.
            assert!((got - want).abs() <= 1e-4 * want, "{got} vs {want}");
        }
        // Read by its cells, the spread sun leaks half its light into the open part.
        let leak = ratio(&spread, &open, &[], 0.0);
        assert!(leak > 10.0 * hidden, "{leak} vs {hidden}");
    }

    /// `crate::sun::SUN_CONTRAST`.
    const SUN_CONTRAST_FOR_TEST: f32 = crate::sun::SUN_CONTRAST;

    #[test]
    fn cells_follow_the_lat_long_layout() {
        // +X (φ = 0) is the middle column; −Y (φ = −π/2) three quarters across; +Z the top row.
        assert_eq!(cell_index(8, 4, Vec3::X), 2 * 8 + 4);
        assert_eq!(cell_index(8, 4, Vec3::NEG_Y) % 8, 6);
        assert_eq!(cell_index(8, 4, Vec3::Z) / 8, 0);
        assert_eq!(cell_index(8, 4, Vec3::NEG_Z) / 8, 3);
    }
}
