//! The light field loaded for rendering: mesh, ray caster, light-source tables, probes (images
//! decoded on demand, one chunk each) and the stored kd-tree; and the plan of which effects a
//! render needs.

use std::collections::HashMap;
use std::path::Path;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU16, AtomicU64, Ordering};

use glam::Vec3;
use sslf_field::{LightField, ProbeInfo};
use sslf_model::projection::PixelDirs;
use sslf_model::{HdrImage, KdTree, KdTreeView, Mesh, RadianceTable, RayCaster};

use crate::distant::{DistantMap, DistantSettings};
use crate::error::{ReaderError, Result};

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

/// Which effects a render uses, and why (one line per decision), like the simulator's plan.
#[derive(Clone, Debug, PartialEq)]
pub struct ReaderPlan {
    /// Light-source triangles are resolved from their vertex tables, and a virtual object
    /// gets a direct pass from them (false when the container has no usable light source).
    pub light_sources: bool,
    /// Shadow rays towards the light sources (false when nothing can come between a shaded
    /// point and a light).
    pub shadow_rays: bool,
    /// Other surfaces and leaving rays are resolved from the probes (Eq. 6).
    pub probes: bool,
    /// Light arriving through openings (directions in which probes see out of the mesh: sky,
    /// sun) is sampled as distant light in a virtual object's direct pass (set by
    /// [`crate::render_object`] when some probe sees out; never for panoramas).
    pub distant_lights: bool,
    /// Probes are kept only where their segment to the hit point is unoccluded (false when
    /// the mesh is convex: nothing can block a probe's view).
    pub probe_visibility: bool,
    /// One line per decision.
    pub reasons: Vec<String>,
}

impl ReaderPlan {
    /// Human-readable summary, one effect per line.
    pub fn report(&self) -> String {
        let on = |b: bool| if b { "on " } else { "off" };
        let mut s = format!(
            "reader effects: light sources {} | shadow rays {} | probes {} | probe visibility {} | distant lights {}\n",
            on(self.light_sources),
            on(self.shadow_rays),
            on(self.probes),
            on(self.probe_visibility),
            on(self.distant_lights)
        );
        for r in &self.reasons {
            s.push_str("  - ");
            s.push_str(r);
            s.push('\n');
        }
        s
    }
}

/// The error for part `what` of the light field that could not be read (`cause`).
fn unreadable(what: &str, cause: &str) -> ReaderError {
    ReaderError::Missing(format!("{what}: {cause}"))
}

/// A `.sslf` light field ready for rendering. `Sync`: one instance serves all threads.
pub struct LightFieldScene {
    lf: LightField,
    /// The scene mesh.
    pub mesh: Mesh,
    /// Ray caster over the scene mesh.
    pub caster: RayCaster,
    /// Per triangle, its unit geometric normal ([`Mesh::geometric_normal`], computed once).
    triangle_normals: Vec<Vec3>,
    /// Per triangle: a light source whose three vertices all have tables.
    pub light_triangle: Vec<bool>,
    /// Light-source triangles flagged in the file but lacking a vertex table (not used).
    pub light_triangles_without_tables: usize,
    /// Radiance tables by vertex.
    pub tables: HashMap<u32, RadianceTable>,
    /// Every probe's pose, projection and size.
    pub probes: Vec<ProbeInfo>,
    images: Vec<OnceLock<std::result::Result<HdrImage, String>>>,
    tree: KdTree,
    convex_inside: bool,
    distant: OnceLock<std::result::Result<Option<DistantMap>, String>>,
    /// Per probe, per pixel: what [`Self::footprint_test`]'s four tests and
    /// [`Self::pixel_is_mixed`] found, two bits each (known, holds).
    mixed: Vec<OnceLock<Vec<AtomicU16>>>,
    /// Per probe, per pixel: where its centre ray meets the mesh ([`Self::pixel_centre_hit`]).
    centre_hits: Vec<OnceLock<Vec<AtomicU64>>>,
    /// Per probe, which entry of `format_dirs` holds its pixels' directions: probes in a run of
    /// one format (projection and size) share one.
    format_of: Vec<usize>,
    /// The probe-frame direction of every pixel centre of each run's format, made on first
    /// use ([`Self::pixel_centre_hit`] reads it instead of computing it each time).
    format_dirs: Vec<OnceLock<PixelDirs>>,
    /// The distant-light map's sun, found on first use.
    sun: OnceLock<Option<crate::sun::Sun>>,
    /// Leave out probe images that cannot be read instead of failing ([`Self::set_best_effort`]).
    best_effort: bool,
}

impl std::fmt::Debug for LightFieldScene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LightFieldScene")
            .field("triangles", &self.mesh.triangles.len())
            .field("tables", &self.tables.len())
            .field("probes", &self.probes.len())
            .finish()
    }
}

impl LightFieldScene {
    /// Opens `path`: reads the mesh, tables, probe records and kd-tree (probe images are
    /// decoded later, only those a render touches).
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        Self::from_light_field(LightField::open(path)?)
    }

    /// Loads from an open light field.
    pub fn from_light_field(lf: LightField) -> Result<Self> {
        let mesh = lf.mesh()?;
        let flags = lf.light_source_triangles()?;
        let tables = lf.tables()?;
        let probes = lf.probe_infos()?;
        let tree = match lf.kdtree()? {
            Some(stored) => {
                // An owned copy of the small arrays, their layout checked (conventions.md §6).
                let tree = stored.to_tree()?;
                if tree.index.len() != probes.len() {
                    return Err(ReaderError::Missing(format!(
                        "the kd-tree holds {} probes but the file has {}",
                        tree.index.len(),
                        probes.len()
                    )));
                }
                tree
            }
            None if probes.is_empty() => KdTree::default(),
            None => {
                return Err(ReaderError::Missing(
                    "the file has probes but no kd-tree".into(),
                ));
            }
        };
        let mut without = 0;
        let light_triangle: Vec<bool> = mesh
            .triangles
            .iter()
            .enumerate()
            .map(|(t, tri)| {
                let flagged = flags.get(t).copied().unwrap_or(false);
                let ok = flagged && tri.iter().all(|v| tables.contains_key(v));
                without += (flagged && !ok) as usize;
                ok
            })
            .collect();
        let caster = RayCaster::new(&mesh.positions, &mesh.triangles);
        let triangle_normals = (0..mesh.triangles.len() as u32)
            .map(|t| mesh.geometric_normal(t))
            .collect();
        let convex_inside = sslf_model::mesh::plane_sides(&mesh.positions, &mesh.triangles).1;
        let images = (0..probes.len()).map(|_| OnceLock::new()).collect();
        let mixed = (0..probes.len()).map(|_| OnceLock::new()).collect();
        let centre_hits = (0..probes.len()).map(|_| OnceLock::new()).collect();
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
        let format_dirs = (0..format_of.last().map_or(0, |&f| f + 1))
            .map(|_| OnceLock::new())
            .collect();
        Ok(LightFieldScene {
            lf,
            mesh,
            caster,
            triangle_normals,
            light_triangle,
            light_triangles_without_tables: without,
            tables,
            probes,
            images,
            tree,
            convex_inside,
            distant: OnceLock::new(),
            mixed,
            centre_hits,
            format_of,
            format_dirs,
            sun: OnceLock::new(),
            best_effort: false,
        })
    }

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
    /// [`Self::pixel_caches_fit`].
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
            .format_dirs
            .get(*self.format_of.get(probe as usize)?)?
            .get_or_init(|| PixelDirs::new(info.projection, w, h, 0.0));
        let d = info.pose.dir_to_world((*dirs.dirs().get(at)?)?);
        let cells = self.centre_hits[probe as usize].get_or_init(|| {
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

    /// Triangle `t`'s unit geometric normal, as [`Mesh::geometric_normal`] gives it (zero for a
    /// triangle that is not there), computed when the scene was opened.
    pub fn triangle_normal(&self, t: u32) -> Vec3 {
        self.triangle_normals
            .get(t as usize)
            .copied()
            .unwrap_or(Vec3::ZERO)
    }

    /// Footprint test `test`'s answer for pixel `(i, j)` of probe `probe` if it was measured.
    fn footprint_known(&self, probe: u32, i: u32, j: u32, test: u8) -> Option<bool> {
        let info = self.probes.get(probe as usize)?;
        if i >= info.width || j >= info.height {
            return Some(false);
        }
        let cell = self.mixed[probe as usize]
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
        let cells = self.mixed[probe as usize].get_or_init(|| {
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

    /// A best-effort read (`on`): a probe image that fails its checksum or does not decode is
    /// left out of every estimate (and listed by [`Self::unreadable_probes`]) instead of
    /// failing the render. Off by default: a damaged file is an error, never quietly changed
    /// pixels. The value rules of the small sections are checked at open either way.
    pub fn set_best_effort(&mut self, on: bool) {
        self.best_effort = on;
    }

    /// Whether reads are best-effort ([`Self::set_best_effort`]).
    pub fn best_effort(&self) -> bool {
        self.best_effort
    }

    /// The probes whose image could not be read so far, with the cause, in probe order.
    pub fn unreadable_probes(&self) -> Vec<(usize, String)> {
        self.images
            .iter()
            .enumerate()
            .filter_map(|(i, slot)| match slot.get() {
                Some(Err(e)) => Some((i, e.clone())),
                _ => None,
            })
            .collect()
    }

    /// The light field underneath (its container's read statistics show what was decoded).
    pub fn light_field(&self) -> &LightField {
        &self.lf
    }

    /// The probe kd-tree, searchable (`None` only if its arrays were rejected, which
    /// loading already rules out).
    pub fn tree(&self) -> Option<KdTreeView<'_>> {
        // The arrays were validated when loaded (and a search never panics on any arrays):
        // not checked again on every query.
        Some(self.tree.view())
    }

    /// Position of probe `i`.
    pub fn probe_position(&self, i: u32) -> Option<Vec3> {
        self.probes.get(i as usize).map(|p| p.pose.position)
    }

    /// Probe `i`'s image, decoded on first use (its chunk only) and kept.
    pub fn probe_image(&self, i: u32) -> Result<&HdrImage> {
        let slot = self
            .images
            .get(i as usize)
            .ok_or_else(|| ReaderError::Invalid(format!("no probe {i}")))?;
        slot.get_or_init(|| self.lf.probe_image(i as usize).map_err(|e| e.to_string()))
            .as_ref()
            .map_err(|e| unreadable(&format!("probe {i}"), e))
    }

    /// The distant-light map's sun ([`crate::sun::Sun`]): `None` without a map (a closed
    /// room, or one that cannot be built) or without a cell that stands out.
    pub fn sun(&self) -> Option<&crate::sun::Sun> {
        self.sun
            .get_or_init(|| {
                let map = self.distant_map().ok().flatten()?;
                crate::sun::Sun::from_map(map, self)
            })
            .as_ref()
    }

    /// Light through the mesh's openings as a map of world directions, solved on first use
    /// from every probe and kept ([`DistantMap::build`] with default settings); `None` when
    /// no probe pixel sees out. Decodes every probe image the first time.
    pub fn distant_map(&self) -> Result<Option<&DistantMap>> {
        self.distant
            .get_or_init(|| {
                DistantMap::build(self, DistantSettings::default()).map_err(|e| e.to_string())
            })
            .as_ref()
            .map(Option::as_ref)
            .map_err(|e| unreadable("distant light", e))
    }

    /// The distant-light map if a render has built it already (nothing is decoded).
    pub fn built_distant_map(&self) -> Option<&DistantMap> {
        self.distant.get()?.as_ref().ok()?.as_ref()
    }

    /// The first probe image, or the distant-light map, that could not be read so far: a
    /// render that met one (a failed checksum, a damaged chunk index or zstd frame) must not
    /// pass for a render of the whole light field, so every render ends with this check and
    /// fails with the probe and the cause.
    pub fn read_failure(&self) -> Result<()> {
        if let (Some((i, e)), false) = (
            self.unreadable_probes().into_iter().next(),
            self.best_effort,
        ) {
            return Err(unreadable(&format!("probe {i}"), &e));
        }
        if let Some(Err(e)) = self.distant.get() {
            return Err(unreadable("distant light", e));
        }
        Ok(())
    }

    /// Number of probe images decoded so far.
    pub fn decoded_probes(&self) -> usize {
        self.images.iter().filter(|s| s.get().is_some()).count()
    }

    /// Whether the scene mesh is the inside of a convex room (no surface hides another from
    /// a point inside).
    pub fn is_convex_inside(&self) -> bool {
        self.convex_inside
    }

    /// Whether any light-source triangle is usable.
    pub fn has_light_sources(&self) -> bool {
        self.light_triangle.iter().any(|&l| l)
    }

    /// The plan for rendering this light field, with an optional virtual object
    /// (`object_convex`: whether the object is a convex body; `None`: no object).
    pub fn plan(&self, object_convex: Option<bool>) -> ReaderPlan {
        let mut reasons = Vec::new();
        let n_light = self.light_triangle.iter().filter(|&&l| l).count();
        let light_sources = n_light > 0;
        if light_sources {
            reasons.push(format!(
                "{n_light} light-source triangles with vertex tables ({} vertices): direct light from their anisotropic point lights",
                self.tables.len()
            ));
        } else {
            reasons.push("no light-source triangle with tables: no direct pass".into());
        }
        if self.light_triangles_without_tables > 0 {
            reasons.push(format!(
                "{} flagged light-source triangles lack a vertex table and are resolved from the probes",
                self.light_triangles_without_tables
            ));
        }
        let probes = !self.probes.is_empty();
        reasons.push(if probes {
            format!(
                "{} probes: other surfaces and leaving rays by Eq. 6 from the nearest probes",
                self.probes.len()
            )
        } else {
            "no probes: surfaces other than light sources are black".into()
        });
        let probe_visibility = probes && !self.convex_inside;
        if probes {
            reasons.push(if self.convex_inside {
                "the mesh is a convex room: nothing hides a hit point from a probe, no visibility test".into()
            } else {
                "the mesh is not a convex room: probes are kept only where they see the hit point".into()
            });
        }
        // A convex object cannot shadow its own lit side; a convex room cannot come between
        // two points inside it.
        let can_occlude = !self.convex_inside || object_convex == Some(false);
        let shadow_rays = light_sources && object_convex.is_some() && can_occlude;
        if object_convex.is_some() && light_sources {
            reasons.push(if shadow_rays {
                "something can come between the object and the lights: shadow rays on".into()
            } else {
                "nothing can occlude the lights: no shadow rays".into()
            });
        }
        ReaderPlan {
            light_sources,
            shadow_rays,
            probes,
            probe_visibility,
            distant_lights: false,
            reasons,
        }
    }
}
