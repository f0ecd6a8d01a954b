//! The light field served to renderers that are not ours: one open container, read with its
//! own Eq. 6 settings, and every query single or batched over plain arrays (slices in, slices
//! out), so that a binding (the C ABI in `sslf-capi`, a Python module) is only glue.
//!
//! - [`LightFieldQuery::vertex_radiance`]: a light-source vertex's table in a direction
//!   (Sec. 3.1.3);
//! - [`LightFieldQuery::surface_radiance`]: a point of a light-source triangle (triangle,
//!   barycentric weights) in a direction, its three vertex tables blended;
//! - [`LightFieldQuery::hit_radiance`]: what a shading point receives from a hit point (the
//!   reader's [`Resolver::resolve`]: a light-source hit from its tables, any other by Eq. 6
//!   with visibility from the probes nearest the shading point);
//! - [`LightFieldQuery::ray_radiance`]: the same along a ray cast against the mesh (a ray
//!   that leaves through an opening included);
//! - [`LightFieldQuery::nearest_probes`]: the k nearest probes of a point (the stored kd-tree);
//! - [`LightFieldQuery::probe_image_into`]: a probe's image decoded into the caller's buffer.
//!
//! Each batched call runs on the calling thread and may be made from many threads at once:
//! [`LightFieldQuery`] is `Sync` (what the reader learns on the way — decoded probes, pixel
//! tests, the distant-light map — is kept behind `OnceLock`s and atomics).

use std::path::Path;

use glam::Vec3;
use sslf_container::{MeshView, Reconstruction};
use sslf_field::ProbeInfo;
use sslf_model::Hit;

use crate::error::{ReaderError, Result};
use crate::radiance::{RaySource, ResolveSettings, Resolver, Scratch};
use crate::scene::{LightFieldScene, ReaderPlan};

/// The reader's k when neither its user nor the container gives one (the paper's Fig. 11).
pub const DEFAULT_K: u32 = 3;
/// The reader's d, in scene units, when neither its user nor the container gives one.
pub const DEFAULT_MAX_DISTANCE: f32 = 1.5;

/// Where an answer came from, as one byte per query ([`Source::code`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Source {
    /// No estimate: the radiance written is 0 (no table, not a light-source triangle, no probe
    /// within reach sees the point, a degenerate query).
    None = 0,
    /// A light source's vertex tables.
    LightSource = 1,
    /// Probes looking at the hit point (Eq. 6).
    Probes = 2,
    /// Probes looking along a ray that leaves the mesh.
    Leaving = 3,
}

impl Source {
    /// The byte written for this source.
    pub fn code(self) -> u8 {
        self as u8
    }
}

impl From<RaySource> for Source {
    fn from(s: RaySource) -> Self {
        match s {
            RaySource::LightSource => Source::LightSource,
            RaySource::Probes => Source::Probes,
            RaySource::Leaving => Source::Leaving,
            RaySource::None => Source::None,
        }
    }
}

impl ResolveSettings {
    /// The settings a container asks for (its metadata's `reconstruction`, container.md §7),
    /// the reader's defaults ([`DEFAULT_K`], [`DEFAULT_MAX_DISTANCE`]) for what it leaves out.
    pub fn stored(r: &Reconstruction) -> Self {
        ResolveSettings::new(
            r.idw_k.unwrap_or(DEFAULT_K) as usize,
            r.idw_max_distance.unwrap_or(DEFAULT_MAX_DISTANCE),
        )
    }
}

/// One open light field and the settings its queries use. `Send + Sync`.
#[derive(Debug)]
pub struct LightFieldQuery {
    scene: LightFieldScene,
    settings: ResolveSettings,
    plan: ReaderPlan,
}

/// Checks that every length in `lens` equals `n`.
fn same_len(what: &str, n: usize, lens: &[usize]) -> Result<()> {
    match lens.iter().find(|&&l| l != n) {
        Some(l) => Err(ReaderError::Invalid(format!(
            "{what}: an array of {l} entries for {n} queries"
        ))),
        None => Ok(()),
    }
}

/// Writes answer `i` (`None`: zero radiance and [`Source::None`]).
fn put(
    rgb: &mut [[f32; 3]],
    source: &mut Option<&mut [u8]>,
    i: usize,
    v: Option<[f32; 3]>,
    s: Source,
) {
    rgb[i] = v.unwrap_or([0.0; 3]);
    if let Some(src) = source {
        src[i] = if v.is_some() { s } else { Source::None }.code();
    }
}

impl LightFieldQuery {
    /// Opens `path` as the reader does ([`LightFieldScene::open`]: the file mapped, the value
    /// rules of its small sections checked, the mesh, tables, probe records and kd-tree loaded;
    /// no probe image is decoded) with the container's own k and d ([`ResolveSettings::stored`]).
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        Self::new(LightFieldScene::open(path)?)
    }

    /// Serves `scene` with the container's own settings.
    pub fn new(scene: LightFieldScene) -> Result<Self> {
        let stored = scene.light_field().metadata()?.reconstruction;
        let settings = ResolveSettings::stored(&stored);
        Self::with_settings(scene, settings)
    }

    /// Serves `scene` with `settings` (checked).
    pub fn with_settings(scene: LightFieldScene, settings: ResolveSettings) -> Result<Self> {
        settings.validate()?;
        let plan = scene.plan(None);
        Ok(LightFieldQuery {
            scene,
            settings,
            plan,
        })
    }

    /// The scene underneath.
    pub fn scene(&self) -> &LightFieldScene {
        &self.scene
    }

    /// The Eq. 6 settings the queries use.
    pub fn settings(&self) -> ResolveSettings {
        self.settings
    }

    /// The effect plan the queries follow (a panorama's: no object).
    pub fn plan(&self) -> &ReaderPlan {
        &self.plan
    }

    /// The resolver the radiance queries use (the first one built reads every probe once
    /// for the distant-light map, as a render does).
    pub fn resolver(&self) -> Resolver<'_> {
        Resolver::new(&self.scene, self.settings, &self.plan)
    }

    /// The mesh arrays as stored, borrowed straight from the file's mapping where the section
    /// is stored raw and aligned (an owned copy otherwise).
    pub fn mesh_view(&self) -> Result<MeshView<'_>> {
        self.scene
            .light_field()
            .container()
            .mesh()?
            .ok_or_else(|| ReaderError::Missing("the file has no mesh".into()))
    }

    /// Fails when a probe image (or the distant-light map) that a query needed could not be
    /// read: a damaged file is an error, never quietly different answers. Once one has failed,
    /// every later batch fails too ([`LightFieldScene::read_failure`]).
    fn read_failure(&self) -> Result<()> {
        self.scene.read_failure()
    }

    /// Radiance of vertex `vertex[i]`'s table in world direction `dir[i]` (Sec. 3.1.3),
    /// into `rgb[i]`; [`Source::None`] for a vertex without a table.
    pub fn vertex_radiance(
        &self,
        vertex: &[u32],
        dir: &[[f32; 3]],
        rgb: &mut [[f32; 3]],
        mut source: Option<&mut [u8]>,
    ) -> Result<()> {
        let n = vertex.len();
        let src = source.as_ref().map_or(n, |s| s.len());
        same_len("vertex radiance", n, &[dir.len(), rgb.len(), src])?;
        for i in 0..n {
            let v = self
                .scene
                .tables
                .get(&vertex[i])
                .map(|t| t.lookup(Vec3::from_array(dir[i])));
            put(rgb, &mut source, i, v, Source::LightSource);
        }
        Ok(())
    }

    /// Radiance leaving the point of light-source triangle `triangle[i]` at barycentric
    /// weights `weights[i]` in world direction `dir[i]` (its three vertex tables blended,
    /// [`Resolver::light_radiance`]); [`Source::None`] for a triangle that is not a usable
    /// light source ([`LightFieldScene::light_triangle`]).
    pub fn surface_radiance(
        &self,
        triangle: &[u32],
        weights: &[[f32; 3]],
        dir: &[[f32; 3]],
        rgb: &mut [[f32; 3]],
        mut source: Option<&mut [u8]>,
    ) -> Result<()> {
        let n = triangle.len();
        let src = source.as_ref().map_or(n, |s| s.len());
        same_len(
            "surface radiance",
            n,
            &[weights.len(), dir.len(), rgb.len(), src],
        )?;
        let resolver = self.resolver();
        for i in 0..n {
            let t = triangle[i];
            let usable = self.scene.light_triangle.get(t as usize) == Some(&true);
            let v = usable
                .then(|| resolver.light_radiance(t, weights[i], Vec3::from_array(dir[i])))
                .flatten();
            put(rgb, &mut source, i, v, Source::LightSource);
        }
        Ok(())
    }

    /// The hit of a ray from `viewer` on triangle `t` at barycentric weights `w` (the point
    /// computed from them as the ray caster does); `None` for a triangle past the mesh, a
    /// non-finite point or a point at the viewer.
    pub fn hit_at(&self, viewer: Vec3, t: u32, w: [f32; 3]) -> Option<(Vec3, Hit)> {
        let [a, b, c] = self.scene.mesh.triangle_positions(t)?;
        let p = a.as_dvec3() * f64::from(w[0])
            + b.as_dvec3() * f64::from(w[1])
            + c.as_dvec3() * f64::from(w[2]);
        let point = p.as_vec3();
        let along = p - viewer.as_dvec3();
        let dir = along.try_normalize().filter(|_| viewer.is_finite())?;
        Some((
            dir.as_vec3(),
            Hit {
                t: along.length() as f32,
                triangle: t,
                barycentric: w,
                point,
                geometric_normal: self.scene.triangle_normal(t),
            },
        ))
    }

    /// Radiance that shading point `viewer[i]` receives from the point of triangle
    /// `triangle[i]` at barycentric weights `weights[i]` ([`Resolver::resolve`]: the front of
    /// a light-source triangle from its tables — zero with `skip_lights`, for a caller that
    /// samples the lights itself — anything else by Eq. 6 with visibility from the k probes
    /// nearest the shading point within d, the container's own k and d).
    pub fn hit_radiance(
        &self,
        viewer: &[[f32; 3]],
        triangle: &[u32],
        weights: &[[f32; 3]],
        skip_lights: bool,
        rgb: &mut [[f32; 3]],
        mut source: Option<&mut [u8]>,
    ) -> Result<()> {
        let n = viewer.len();
        let src = source.as_ref().map_or(n, |s| s.len());
        same_len(
            "hit radiance",
            n,
            &[triangle.len(), weights.len(), rgb.len(), src],
        )?;
        let resolver = self.resolver();
        let mut scratch = Scratch::default();
        for i in 0..n {
            let v = Vec3::from_array(viewer[i]);
            let (value, s) = match self.hit_at(v, triangle[i], weights[i]) {
                Some((dir, hit)) => {
                    let r = resolver.resolve(v, dir, Some(&hit), skip_lights, &mut scratch);
                    (r.radiance, Source::from(r.source))
                }
                None => (None, Source::None),
            };
            put(rgb, &mut source, i, value, s);
        }
        self.read_failure()
    }

    /// Radiance arriving at `origin[i]` along `dir[i]` (normalized here), the ray cast against
    /// the mesh ([`Resolver::radiance`]; with `skip_lights`, zero from a light source's front).
    pub fn ray_radiance(
        &self,
        origin: &[[f32; 3]],
        dir: &[[f32; 3]],
        skip_lights: bool,
        rgb: &mut [[f32; 3]],
        mut source: Option<&mut [u8]>,
    ) -> Result<()> {
        let n = origin.len();
        let src = source.as_ref().map_or(n, |s| s.len());
        same_len("ray radiance", n, &[dir.len(), rgb.len(), src])?;
        let resolver = self.resolver();
        let mut scratch = Scratch::default();
        for i in 0..n {
            let o = Vec3::from_array(origin[i]);
            let d = Vec3::from_array(dir[i]).try_normalize();
            let (value, s) = match d.filter(|_| o.is_finite()) {
                Some(d) => {
                    let hit = self.scene.caster.closest_hit(o, d, f32::INFINITY);
                    let r = resolver.resolve(o, d, hit.as_ref(), skip_lights, &mut scratch);
                    (r.radiance, Source::from(r.source))
                }
                None => (None, Source::None),
            };
            put(rgb, &mut source, i, value, s);
        }
        self.read_failure()
    }

    /// The `k` probes nearest each point `point[i]` within `max_distance` (may be infinite),
    /// nearest first: `probe[i·k ..][..count[i]]` and their distances `distance[i·k ..]`, the
    /// rest of each row `u32::MAX` and infinity.
    pub fn nearest_probes(
        &self,
        point: &[[f32; 3]],
        k: usize,
        max_distance: f32,
        probe: &mut [u32],
        mut distance: Option<&mut [f32]>,
        count: &mut [u32],
    ) -> Result<()> {
        let n = point.len();
        let cells = n
            .checked_mul(k)
            .ok_or_else(|| ReaderError::Invalid(format!("{n} points × k = {k} overflows")))?;
        let dl = distance.as_ref().map_or(cells, |d| d.len());
        same_len("nearest probes", n, &[count.len()])?;
        same_len("nearest probes (k per point)", cells, &[probe.len(), dl])?;
        if max_distance.is_nan() || max_distance <= 0.0 {
            return Err(ReaderError::Invalid(format!(
                "max distance {max_distance} must be positive"
            )));
        }
        let tree = self.scene.tree();
        let mut found = Vec::new();
        for i in 0..n {
            found.clear();
            if let Some(t) = &tree {
                t.knn(Vec3::from_array(point[i]), k, max_distance, &mut found);
            }
            count[i] = found.len() as u32;
            for j in 0..k {
                let nb = found.get(j);
                probe[i * k + j] = nb.map_or(u32::MAX, |nb| nb.probe);
                if let Some(d) = distance.as_deref_mut() {
                    d[i * k + j] = nb.map_or(f32::INFINITY, |nb| nb.dist2.sqrt());
                }
            }
        }
        Ok(())
    }

    /// Probe `i`'s pose, projection and size.
    pub fn probe_info(&self, i: u32) -> Result<ProbeInfo> {
        self.scene
            .probes
            .get(i as usize)
            .copied()
            .ok_or_else(|| ReaderError::Invalid(format!("no probe {i}")))
    }

    /// Decodes probe `i`'s image (its chunk only, nothing kept) into `out`, row by row from
    /// the top, which must hold at least width × height pixels; returns (width, height).
    pub fn probe_image_into(&self, i: u32, out: &mut [[f32; 3]]) -> Result<(u32, u32)> {
        let info = self.probe_info(i)?;
        let need = info.width as usize * info.height as usize;
        if out.len() < need {
            return Err(ReaderError::Invalid(format!(
                "probe {i} is {} × {}: a buffer of {} pixels is too small",
                info.width,
                info.height,
                out.len()
            )));
        }
        let img = self.scene.light_field().probe_image(i as usize)?;
        out[..need].copy_from_slice(&img.pixels);
        Ok((img.width, img.height))
    }
}

/// The mesh arrays of an open file pinned for a binding that hands out raw views (the C ABI,
/// the Python module): each array's address in the file's mapping where its section is stored
/// raw and aligned, else in a copy kept here. A moved `Vec` keeps its heap buffer where it is,
/// and the mapping does not move while the [`LightFieldQuery`] it came from lives, so the
/// addresses stay valid as long as both this value and that query do.
#[derive(Debug)]
pub struct PinnedMesh {
    /// Vertices.
    pub vertex_count: usize,
    /// Triangles.
    pub triangle_count: usize,
    /// Addresses of positions, normals, triangles, triangle flags ([`MeshArray`] order).
    addr: [usize; 4],
    /// Bit i set: array i points into the mapping.
    in_mapping: u32,
    _owned: OwnedMesh,
}

/// The copies of mesh arrays that could not be borrowed from the mapping.
type OwnedMesh = (
    Option<Vec<[f32; 3]>>,
    Option<Vec<[f32; 3]>>,
    Option<Vec<[u32; 3]>>,
    Option<Vec<u8>>,
);

/// One of the four mesh arrays, in [`PinnedMesh`]'s order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshArray {
    /// `[f32; 3]` per vertex.
    Positions = 0,
    /// `[f32; 3]` per vertex.
    Normals = 1,
    /// `[u32; 3]` per triangle.
    Triangles = 2,
    /// `u8` per triangle.
    TriangleFlags = 3,
}

impl PinnedMesh {
    /// The mesh of `q`, borrowed from the mapping where it can be, copied otherwise.
    pub fn of(q: &LightFieldQuery) -> Result<PinnedMesh> {
        let v = q.mesh_view()?;
        let (vertex_count, triangle_count) = (v.positions.len(), v.triangles.len());
        let (a0, o0, m0) = place(v.positions);
        let (a1, o1, m1) = place(v.normals);
        let (a2, o2, m2) = place(v.triangles);
        let (a3, o3, m3) = place(v.triangle_flags);
        let in_mapping = [m0, m1, m2, m3]
            .iter()
            .enumerate()
            .map(|(i, &m)| u32::from(m) << i)
            .sum();
        Ok(PinnedMesh {
            vertex_count,
            triangle_count,
            addr: [a0, a1, a2, a3],
            in_mapping,
            _owned: (o0, o1, o2, o3),
        })
    }

    /// The address of array `which` (valid as the type's doc says).
    pub fn address(&self, which: MeshArray) -> usize {
        self.addr[which as usize]
    }

    /// Bit i set when array i ([`MeshArray`] order) points into the file's mapping.
    pub fn in_mapping(&self) -> u32 {
        self.in_mapping
    }
}

/// The address of a borrowed or owned array, the owned copy (kept by the caller) and whether
/// it is borrowed from the mapping.
fn place<T: Clone>(c: std::borrow::Cow<'_, [T]>) -> (usize, Option<Vec<T>>, bool) {
    match c {
        std::borrow::Cow::Borrowed(s) => (s.as_ptr() as usize, None, true),
        // Moving the vector keeps its heap buffer where it is.
        std::borrow::Cow::Owned(v) => (v.as_ptr() as usize, Some(v), false),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_query_is_shared_between_threads_and_the_defaults_are_the_readers() {
        fn sync<T: Send + Sync>() {}
        sync::<LightFieldQuery>();
        assert_eq!(
            ResolveSettings::stored(&Reconstruction::default()),
            ResolveSettings::default()
        );
        let r = Reconstruction {
            idw_k: Some(8),
            idw_max_distance: Some(0.75),
        };
        assert_eq!(ResolveSettings::stored(&r), ResolveSettings::new(8, 0.75));
    }
}
