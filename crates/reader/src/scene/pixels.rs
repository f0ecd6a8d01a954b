//! The reader's questions about single probe pixels — does it hold light, see out, see one
//! surface, mix light in; where its centre ray lands — each answered the first time it is
//! asked and kept in per-probe caches (where they fit the read budget).

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU16, AtomicU64, Ordering};

use glam::Vec3;
use sslf_field::ProbeInfo;
use sslf_model::projection::PixelDirs;

use super::LightFieldScene;

/// [`LightFieldScene::light_in_pixel`]'s test with 20 rays.
const FOOTPRINT_COARSE: u8 = 0;
/// [`LightFieldScene::light_in_pixel`]'s test with `SAMPLE_SUB`² + 4 rays.
const FOOTPRINT_FINE: u8 = 1;
/// [`LightFieldScene::pixel_sees_out`]'s test: the coarse test's 20 rays all leave the mesh.
const FOOTPRINT_OPEN: u8 = 2;
/// [`LightFieldScene::pixel_is_one_surface`]'s test: the coarse test's 20 rays all meet the
/// plane the pixel's centre ray meets.
const FOOTPRINT_ONE_SURFACE: u8 = 3;
/// [`LightFieldScene::pixel_is_mixed`]'s answer, kept like the footprint tests' (it reads
/// nine of their answers).
const PIXEL_MIXED: u8 = 4;

/// The kept answers, one slot per probe (filled on first use).
pub(super) struct PixelCaches {
    /// Per probe, per pixel: what [`LightFieldScene::footprint_test`]'s four tests and
    /// [`LightFieldScene::pixel_is_mixed`] found, two bits each (known, holds).
    mixed: Vec<OnceLock<Vec<AtomicU16>>>,
    /// Per probe, per pixel: where its centre ray meets the mesh
    /// ([`LightFieldScene::pixel_centre_hit`]).
    centre_hits: Vec<OnceLock<Vec<AtomicU64>>>,
    /// Per probe, which entry of `format_dirs` holds its pixels' directions: probes in a run of
    /// one format (projection and size) share one.
    format_of: Vec<usize>,
    /// The probe-frame direction of every pixel centre of each run's format, made on first
    /// use ([`LightFieldScene::pixel_centre_hit`] reads it instead of computing it each time).
    format_dirs: Vec<OnceLock<PixelDirs>>,
}

impl PixelCaches {
    /// Empty caches for `probes`.
    pub(super) fn new(probes: &[ProbeInfo]) -> Self {
        // A new run wherever a probe's format differs from the one before it.
        let format_of: Vec<usize> = probes
            .iter()
            .enumerate()
            .scan(0, |run, (k, p)| {
                let q = &probes[k.saturating_sub(1)];
                *run += usize::from(
                    (q.projection, q.width, q.height) != (p.projection, p.width, p.height),
                );
                Some(*run)
            })
            .collect();
        PixelCaches {
            mixed: (0..probes.len()).map(|_| OnceLock::new()).collect(),
            centre_hits: (0..probes.len()).map(|_| OnceLock::new()).collect(),
            format_dirs: (0..format_of.last().map_or(0, |&f| f + 1))
                .map(|_| OnceLock::new())
                .collect(),
            format_of,
        }
    }
}

impl LightFieldScene {
    /// Whether pixel `(i, j)` of probe `probe` may mix light from elsewhere into what its
    /// centre sees: it or one of its 8 neighbours holds light ([`Self::pixel_holds_light`]).
    /// Such a pixel, read for a surface beside a lamp or a window, would count the lamp or the
    /// sun again (a halo a pixel wide). The neighbours count because rays only sample a
    /// footprint: a lamp 400 times brighter than the ceiling beside it doubles a pixel it
    /// covers 0.25 % of, and a renderer whose pixel filter is wider than the pixel (Mitsuba's
    /// Gaussian) spreads a lamp into the pixels beside it.
    pub fn pixel_is_mixed(&self, probe: u32, i: u32, j: u32) -> bool {
        // Beside light or not, the coarse test settles it (the fine one only tells a pixel
        // beside light whether it holds some itself).
        self.kept(probe, i, j, PIXEL_MIXED, || {
            self.light_in_pixel(probe, i, j, FOOTPRINT_COARSE) || self.beside_light(probe, i, j)
        })
    }

    /// Whether pixel `(i, j)` of probe `probe` holds light from a light source or an opening:
    /// one of 4 × 4 rays through it or its corners leaves the mesh (sky, sun) or meets the
    /// front of a light-source triangle; for a pixel beside one that does, one of
    /// [`SAMPLE_SUB`]² rays (a sliver of a lamp 1/32 of a pixel wide is found). Measured the
    /// first time a pixel is asked about, then kept (one byte per pixel of the probes used).
    ///
    /// [`SAMPLE_SUB`]: sslf_model::light_read::SAMPLE_SUB
    pub fn pixel_holds_light(&self, probe: u32, i: u32, j: u32) -> bool {
        self.light_in_pixel(probe, i, j, FOOTPRINT_COARSE)
            || (self.beside_light(probe, i, j) && self.light_in_pixel(probe, i, j, FOOTPRINT_FINE))
    }

    /// Whether one of the 8 neighbours of pixel `(i, j)` (wrapping round a lat-long image)
    /// holds light by the coarse test.
    fn beside_light(&self, probe: u32, i: u32, j: u32) -> bool {
        let Some(info) = self.probes.get(probe as usize) else {
            return false;
        };
        let (w, h) = (i64::from(info.width), i64::from(info.height));
        let wrap = info.projection == sslf_model::projection::Projection::LatLong;
        (-1i64..=1).any(|dj| {
            (-1i64..=1).any(|di| {
                let (mut x, y) = (i64::from(i) + di, i64::from(j) + dj);
                if wrap {
                    x = x.rem_euclid(w);
                }
                (di, dj) != (0, 0)
                    && (0..w).contains(&x)
                    && (0..h).contains(&y)
                    && self.light_in_pixel(probe, x as u32, y as u32, FOOTPRINT_COARSE)
            })
        })
    }

    /// Whether probe `probe` sees out of the mesh through the whole of pixel `(i, j)`: all of
    /// the coarse test's 20 rays (a 4 × 4 sub-pixel grid and the corners) leave it. A pixel
    /// across a window's frame averages the sky with the wall; read for a ray leaving through
    /// the window, it darkens the sky by the frame's share. Kept like the light tests.
    pub fn pixel_sees_out(&self, probe: u32, i: u32, j: u32) -> bool {
        self.footprint_test(probe, i, j, FOOTPRINT_OPEN, |d, info| {
            !self
                .caster
                .occluded(info.pose.position, info.pose.dir_to_world(d), f32::INFINITY)
        })
    }

    /// Whether pixel `(i, j)` of probe `probe` sees one surface through its whole footprint:
    /// all of the coarse test's 20 rays meet the plane its centre ray meets (the same triangle
    /// or one coplanar with it). A pixel across a silhouette (a shelf's edge against the wall
    /// behind it) averages the two; read for a point on either, it blends the other in, and
    /// the viewer, seeing the edge from elsewhere, gets the blend a pixel or more away from
    /// where the edge is. Kept like the light tests.
    pub fn pixel_is_one_surface(&self, probe: u32, i: u32, j: u32) -> bool {
        let Some(info) = self.probes.get(probe as usize) else {
            return false;
        };
        if let Some(known) = self.footprint_known(probe, i, j, FOOTPRINT_ONE_SURFACE) {
            return known;
        }
        let Some((tri, c)) = self.pixel_centre_hit(probe, i, j) else {
            // Nothing in the centre: kept as not one surface.
            return self.footprint_test(probe, i, j, FOOTPRINT_ONE_SURFACE, |_, _| false);
        };
        let n = self.triangle_normal(tri);
        // Coplanar within a thousandth of the centre hit's distance (about a twentieth of a
        // pixel's footprint at the sample's 128 × 64).
        let tol = 1e-3 * (c - info.pose.position).length();
        self.footprint_test(probe, i, j, FOOTPRINT_ONE_SURFACE, |d, info| {
            self.caster
                .closest_hit(info.pose.position, info.pose.dir_to_world(d), f32::INFINITY)
                .is_some_and(|h| {
                    h.triangle == tri
                        || (h.geometric_normal.dot(n) > 0.9999 && n.dot(h.point - c).abs() <= tol)
                })
        })
    }

    /// Whether a ray of footprint test `test` ([`FOOTPRINT_COARSE`]: the 4 × 4 sub-pixel grid
    /// `Resolver`'s unmixing measures with, so a pixel it would find light in is never called
    /// clean, and the corners; [`FOOTPRINT_FINE`]: [`SAMPLE_SUB`]² rays and the corners)
    /// through pixel `(i, j)` of probe `probe` leaves the mesh or meets a light source's front.
    ///
    /// [`SAMPLE_SUB`]: sslf_model::light_read::SAMPLE_SUB
    fn light_in_pixel(&self, probe: u32, i: u32, j: u32, test: u8) -> bool {
        let lit = |d: Vec3, info: &ProbeInfo| {
            let wd = info.pose.dir_to_world(d);
            match self
                .caster
                .closest_hit(info.pose.position, wd, f32::INFINITY)
            {
                None => true,
                Some(hit) => {
                    self.light_triangle.get(hit.triangle as usize) == Some(&true)
                        && hit.geometric_normal.dot(wd) < 0.0
                }
            }
        };
        // Light somewhere in the footprint: not every ray misses it.
        !self.footprint_test(probe, i, j, test, |d, info| !lit(d, info))
    }

    /// Whether the per-pixel caches of a probe of `info`'s size — directions 16 bytes a pixel
    /// per format, centre hits 8 and footprint answers 2 a pixel per probe — fit the
    /// container's read budget (`Limits::max_read_bytes`). The size is the file's claim, and a
    /// small file can claim billions of pixels for an image it never holds: over the budget,
    /// answers are worked out each time instead of kept (the same answers).
    fn pixel_caches_fit(&self, info: &ProbeInfo) -> bool {
        u64::from(info.width)
            .saturating_mul(u64::from(info.height))
            .saturating_mul(16)
            <= self.lf.container().limits().max_read_bytes
    }

    /// Where the centre ray of pixel `(i, j)` of probe `probe` first meets the mesh: the
    /// triangle and the point; `None` where it leaves the mesh or outside the image. Cast the
    /// first time, then kept (8 bytes per pixel of the probes asked about, and the pixels'
    /// directions 16 bytes per pixel of each probe format asked about), where
    /// `Self::pixel_caches_fit`.
    pub fn pixel_centre_hit(&self, probe: u32, i: u32, j: u32) -> Option<(u32, Vec3)> {
        let info = self.probes.get(probe as usize)?;
        let (w, h) = (info.width, info.height);
        if i >= w || j >= h {
            return None;
        }
        let at = j as usize * w as usize + i as usize;
        let cast = |d: Vec3| {
            self.caster
                .closest_hit(info.pose.position, d, f32::INFINITY)
        };
        if !self.pixel_caches_fit(info) {
            let d = info
                .pose
                .dir_to_world(info.projection.pixel_dir(i, j, w, h)?);
            return cast(d).map(|hit| (hit.triangle, info.pose.position + d * hit.t));
        }
        let dirs = self
            .pixels
            .format_dirs
            .get(*self.pixels.format_of.get(probe as usize)?)?
            .get_or_init(|| PixelDirs::new(info.projection, w, h, 0.0));
        let d = info.pose.dir_to_world((*dirs.dirs().get(at)?)?);
        let cells = self.pixels.centre_hits[probe as usize].get_or_init(|| {
            (0..w as usize * h as usize)
                .map(|_| AtomicU64::new(0))
                .collect()
        });
        let cell = cells.get(at)?;
        // 0: not cast yet; u64::MAX: leaves the mesh; else (triangle + 1) << 32 | t's bits.
        let mut v = cell.load(Ordering::Relaxed);
        if v == 0 {
            v = cast(d).map_or(u64::MAX, |hit| {
                (u64::from(hit.triangle) + 1) << 32 | u64::from(hit.t.to_bits())
            });
            cell.store(v, Ordering::Relaxed);
        }
        (v != u64::MAX).then(|| {
            let t = f32::from_bits(v as u32);
            (((v >> 32) - 1) as u32, info.pose.position + d * t)
        })
    }

    /// Footprint test `test`'s answer for pixel `(i, j)` of probe `probe` if it was measured.
    fn footprint_known(&self, probe: u32, i: u32, j: u32, test: u8) -> Option<bool> {
        let info = self.probes.get(probe as usize)?;
        if i >= info.width || j >= info.height {
            return Some(false);
        }
        let cell = self.pixels.mixed[probe as usize]
            .get()?
            .get(j as usize * info.width as usize + i as usize)?;
        let state = cell.load(Ordering::Relaxed);
        (state & (1u16 << (2 * test)) != 0).then_some(state & (2u16 << (2 * test)) != 0)
    }

    /// Whether `ray` (a probe-frame direction and the probe) holds for every ray of footprint
    /// test `test` through pixel `(i, j)` of probe `probe` ([`FOOTPRINT_FINE`]:
    /// [`SAMPLE_SUB`]² sub-pixel rays, else [`UNMIX_SUB`]², and the pixel's corners). The
    /// answer is measured the first time and kept ([`Self::kept`]); false for a pixel outside
    /// the image.
    ///
    /// [`SAMPLE_SUB`]: sslf_model::light_read::SAMPLE_SUB
    /// [`UNMIX_SUB`]: sslf_model::light_read::UNMIX_SUB
    fn footprint_test(
        &self,
        probe: u32,
        i: u32,
        j: u32,
        test: u8,
        ray: impl Fn(Vec3, &ProbeInfo) -> bool,
    ) -> bool {
        self.kept(probe, i, j, test, || {
            let Some(info) = self.probes.get(probe as usize) else {
                return false;
            };
            let (w, h) = (info.width, info.height);
            let proj = info.projection;
            let sub = if test == FOOTPRINT_FINE {
                sslf_model::light_read::SAMPLE_SUB
            } else {
                sslf_model::light_read::UNMIX_SUB
            };
            let grid = proj.sub_pixel_dirs(i, j, w, h, sub);
            let corners = sslf_model::projection::PIXEL_SPOTS[1..]
                .iter()
                .filter_map(|&(a, b)| proj.image_to_dir(i as f32 + a, j as f32 + b, w, h));
            grid.chain(corners).all(|d| ray(d, info))
        })
    }

    /// The answer of per-pixel question `test` about pixel `(i, j)` of probe `probe`:
    /// `answer()` the first time it is asked, then kept in two bits (known, holds) of the
    /// pixel's cell; false for a pixel outside the image.
    fn kept(&self, probe: u32, i: u32, j: u32, test: u8, answer: impl FnOnce() -> bool) -> bool {
        let Some(info) = self.probes.get(probe as usize) else {
            return false;
        };
        let (w, h) = (info.width, info.height);
        if i >= w || j >= h {
            return false;
        }
        if !self.pixel_caches_fit(info) {
            return answer();
        }
        let cells = self.pixels.mixed[probe as usize].get_or_init(|| {
            (0..w as usize * h as usize)
                .map(|_| AtomicU16::new(0))
                .collect()
        });
        let Some(cell) = cells.get(j as usize * w as usize + i as usize) else {
            return answer();
        };
        let (known, holds) = (1u16 << (2 * test), 2u16 << (2 * test));
        let state = cell.load(Ordering::Relaxed);
        if state & known != 0 {
            return state & holds != 0;
        }
        let yes = answer();
        cell.fetch_or(known | if yes { holds } else { 0 }, Ordering::Relaxed);
        yes
    }
}
