//! Virtual objects placed in the room and lit by the light field (the paper's Fig. 13–14):
//! each Lambertian, glossy (GGX over a diffuse albedo) or a perfect mirror.
//!
//! - **Direct**: next-event estimation on the light-source triangles — a triangle picked by
//!   area × table brightness, a point on it, the radiance its three vertex tables send
//!   towards the shaded point blended barycentrically (Sec. 3.1.3), and a shadow ray (when the
//!   plan says something can occlude).
//! - **Distant light** (sky and sun through openings), also direct: a map of world
//!   directions solved from every probe pixel that sees out of the mesh
//!   ([`crate::distant`]), sampled by power and by solid angle, each ray cast (it must leave
//!   the mesh). Where the map holds a sun ([`crate::sun`]), the sun is a light of its own —
//!   its cells' irradiance, one shadow ray along its fitted direction per light pass — and
//!   the map's samples are drawn from the rest: found by chance among the map's samples, the
//!   sun left bright speckles where a sample got through (the sample's bunny: direct-light
//!   RMSE 1.12 → 0.59 of the mean at 16 spp against its 64-spp truth). Indirect rays that leave the mesh then count nothing. This matches the
//!   simulator's split (sun and environment reflected once are direct).
//! - **Indirect**: Monte Carlo over the reflectance's own samples ([`LOBE_DRAWS`] where the
//!   camera sees the object, one at later bounces), each ray resolved by
//!   [`Resolver`] with the shaded point as the viewer (Sec. 3.2, Fig. 11); rays that hit a
//!   light source give nothing (the direct pass counted it); rays that hit the object again
//!   are shaded there recursively (up to `object_bounces` reflections on the object).
//! - **Mirrors**: one ray, the reflected one; what it meets is the light: a light source's
//!   tables or the distant map through an opening (direct), the room's light field
//!   (indirect). No light sample can find a mirror's one direction, so the sun's own rays
//!   (one direction, no extent) are not seen in it.
//! - Outputs: `direct`, `indirect`, `both` (black off the object), `room` (the room alone) and
//!   `composite`, the object in the room by differential rendering (Debevec 1998): the
//!   object's samples rendered, a plate (a photograph of the empty room from the same camera,
//!   [`ObjectRequest::plate`]; else the room rendered from the light field) for the rest of
//!   the pixel, times the object's shadow on the room — the ratio of the irradiance the
//!   room's surface point receives with the object to what it receives without (estimated
//!   from the same random numbers, so exactly 1 where the object changes nothing: the plate's
//!   pixel to the bit). For diffuse room surfaces this is the plate plus the rendered change
//!   (with − without), with the change scaled to the plate's own brightness, so the light
//!   field's coarser room does not show through. Room surfaces are assumed diffuse.
//!
//! Every camera sample has its own random stream seeded from (seed, pixel, sample); rows run
//! in parallel; the result is identical on any thread count.

use std::sync::atomic::{AtomicUsize, Ordering};

use glam::Vec3;
use rayon::prelude::*;
pub use sslf_io::scene::SceneObject;
use sslf_model::brdf::Surface;
use sslf_model::camera::Pinhole;
use sslf_model::sampling::square_strata;
use sslf_model::{HdrImage, Mesh, RayCaster};

use crate::Progress;
use crate::distant::DistantMap;
use crate::error::{ReaderError, Result};
use crate::radiance::{ResolveSettings, Resolver, Scratch};
use crate::scene::{LightFieldScene, ReaderPlan};
use crate::sun::{MAX_SUN_CELLS, SUN_CONTRAST};
use sslf_model::image::luminance;
use sslf_model::mesh::is_convex;

mod shade;
mod shadow;

pub use shade::{LOBE_DRAWS, SHADOW_RAYS, SHADOW_SAMPLES};
use shade::{LightSampler, Px, Shader};
pub use shadow::{INDIRECT_RADIUS, SHARE_RADIUS};

/// A pinhole camera with square pixels; the same model as the simulator's object views
/// (world-from-camera columns right, up, backward; rows top first).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PinholeView {
    /// Centre of projection.
    pub position: Vec3,
    /// A point on the view axis.
    pub look_at: Vec3,
    /// Up hint.
    pub up: Vec3,
    /// Vertical field of view, degrees, in (0, 179).
    pub vfov_deg: f32,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl PinholeView {
    /// The camera (the model's pinhole, the simulator's too); `None` when the view direction
    /// is zero or parallel to `up`.
    pub fn camera(&self) -> Option<Pinhole> {
        Pinhole::look_at(
            self.position,
            self.look_at,
            self.up,
            self.vfov_deg.to_radians(),
            self.width,
            self.height,
        )
    }
}

/// An object view of a scene file (format-spec/scene.md `capture.object_views`), loaded: the
/// objects' meshes placed in the world, their materials and the camera. The simulator renders
/// the ground truth of the same view; [`SceneObjectView::request`] asks the reader for it.
#[derive(Clone, Debug)]
pub struct SceneObjectView {
    /// The view's name (the simulator's output folder `objects/<name>/`).
    pub name: String,
    /// The objects, in the file's order.
    pub objects: Vec<SceneObject>,
    /// The camera.
    pub view: PinholeView,
    /// Samples per pixel the scene file gives the view (its truth's), if any.
    pub spp: Option<u32>,
}

impl SceneObjectView {
    /// Loads the view called `name` (the first when `None`) of the scene file at `scene_path`.
    pub fn load(scene_path: &std::path::Path, name: Option<&str>) -> Result<Self> {
        let file = sslf_io::scene::load_scene_file(scene_path)?;
        let views = Self::specs(&file);
        let v = match name {
            Some(n) => views.iter().find(|v| v.name == n),
            None => views.first(),
        }
        .ok_or_else(|| {
            ReaderError::Invalid(format!(
                "{}: no object view {:?}",
                scene_path.display(),
                name.unwrap_or("(any)")
            ))
        })?;
        Self::from_spec(scene_path, v)
    }

    /// Every object view of the scene file at `scene_path`, in the file's order (none when it
    /// has no capture plan or no views), the file read once and each view's meshes loaded
    /// only when the iterator reaches it (one view's in memory at a time).
    pub fn load_each(
        scene_path: &std::path::Path,
    ) -> Result<impl Iterator<Item = Result<Self>> + '_> {
        let file = sslf_io::scene::load_scene_file(scene_path)?;
        let specs = file.capture.map(|c| c.object_views).unwrap_or_default();
        Ok(specs
            .into_iter()
            .map(move |v| Self::from_spec(scene_path, &v)))
    }

    fn specs(file: &sslf_io::scene::SceneFile) -> &[sslf_io::scene::ObjectViewSpec] {
        file.capture
            .as_ref()
            .map_or(&[][..], |c| c.object_views.as_slice())
    }

    fn from_spec(scene_path: &std::path::Path, v: &sslf_io::scene::ObjectViewSpec) -> Result<Self> {
        let objects = v.load_objects(scene_path)?;
        let c = &v.camera;
        Ok(SceneObjectView {
            name: v.name.clone(),
            objects,
            view: PinholeView {
                position: Vec3::from_array(c.position),
                look_at: Vec3::from_array(c.look_at),
                up: Vec3::from_array(c.up),
                vfov_deg: c.vfov_deg,
                width: c.width,
                height: c.height,
            },
            spp: v.spp,
        })
    }

    /// The reader's request for this view at `spp` samples per pixel (four light samples per
    /// shaded point, two reflections on the objects). Four, not one: the sample's bunny at 16
    /// spp against its 4096-spp truth, direct light's per-pixel RMSE 0.43 → 0.15 of the mean,
    /// the object view's time unchanged (6.9 → 7.0 s; its room pixels cost the most).
    pub fn request(&self, spp: u32, seed: u64, resolve: ResolveSettings) -> ObjectRequest {
        ObjectRequest {
            objects: self
                .objects
                .iter()
                .map(|o| VirtualObject {
                    mesh: o.mesh.to_model_mesh(),
                    surface: o.surface,
                })
                .collect(),
            view: self.view,
            spp,
            seed,
            light_samples: 4,
            object_bounces: 2,
            resolve,
            plate: None,
        }
    }
}

/// One virtual object: its triangles in world coordinates (normals unused: shading uses the
/// geometric normal, both sides reflect) and its reflectance.
#[derive(Clone, Debug, PartialEq)]
pub struct VirtualObject {
    /// The triangles.
    pub mesh: Mesh,
    /// Lambertian, glossy (`albedo + F₀` below 1 per channel) or a mirror.
    pub surface: Surface,
}

/// Virtual objects to render.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectRequest {
    /// The objects (one at least).
    pub objects: Vec<VirtualObject>,
    /// The camera.
    pub view: PinholeView,
    /// Camera samples per pixel (stratified on a √spp grid when a perfect square).
    pub spp: u32,
    /// Seed of all random streams.
    pub seed: u64,
    /// Light-source samples per shading point.
    pub light_samples: u32,
    /// Reflections on the objects themselves followed by indirect rays (1 = none: an
    /// indirect ray that hits an object again contributes nothing).
    pub object_bounces: u32,
    /// Indirect resampling settings.
    pub resolve: ResolveSettings,
    /// A photograph of the empty room from this camera (the view's size): the composite is
    /// made on it by differential rendering. `None`: on the room rendered from the light field.
    pub plate: Option<HdrImage>,
}

impl ObjectRequest {
    /// Every object's triangles in one mesh, in order, and per triangle the index of its
    /// object.
    fn joined(&self) -> (Mesh, Vec<u32>) {
        let mut mesh = Mesh::default();
        let mut owner = Vec::new();
        for (k, o) in self.objects.iter().enumerate() {
            let base = mesh.positions.len() as u32;
            mesh.positions.extend_from_slice(&o.mesh.positions);
            mesh.triangles
                .extend(o.mesh.triangles.iter().map(|t| t.map(|v| v + base)));
            owner.extend(std::iter::repeat_n(k as u32, o.mesh.triangles.len()));
        }
        (mesh, owner)
    }
}

/// The rendered object.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectRender {
    /// Light reflected once from the light sources (black off the object).
    pub direct: HdrImage,
    /// Light reflected two or more times: from the probes and the object itself.
    pub indirect: HdrImage,
    /// `direct + indirect`.
    pub both: HdrImage,
    /// The object in the room: with a plate, differential rendering on it (Debevec 1998) —
    /// per pixel, the object's share of its samples rendered, the plate for the rest times
    /// the object's shadow on it (the ratio of the room's irradiance with the object to
    /// without), so a pixel the object changes nothing in is the plate's to the bit. Without
    /// a plate, the same on the room rendered from the light field.
    pub composite: HdrImage,
    /// The room alone, rendered from the light field as if the object were not there; `None`
    /// on a plate (which is the room, and spares the reader resolving it).
    pub room: Option<HdrImage>,
    /// Per pixel, the object (its index in the request) that the pixel's centre ray first
    /// hits, if any.
    pub seen: Vec<Option<u32>>,
    /// Pixels of [`Self::mask`] whose eight neighbours are in it too: covered by the objects
    /// whole, so that no room shows through at the silhouette. Compare with a ground truth
    /// here: `direct`, `indirect` and `both` leave the room out, a true render has it.
    pub interior: Vec<bool>,
    /// The effects used.
    pub plan: ReaderPlan,
}

impl ObjectRender {
    /// Pixels whose centre ray first hits an object.
    pub fn mask(&self) -> Vec<bool> {
        self.seen.iter().map(Option::is_some).collect()
    }

    /// The composite's scores against `truth`, the room with the objects, made on `plate`
    /// ([`crate::composite_score`] over this render's mask and interior).
    pub fn score(&self, truth: &HdrImage, plate: &HdrImage) -> Result<crate::CompositeScore> {
        crate::composite_score(&self.composite, truth, plate, &self.mask(), &self.interior)
    }

    /// Pixels of [`Self::interior`] whose centre ray first hits object `k`.
    pub fn interior_of(&self, k: u32) -> Vec<bool> {
        self.seen
            .iter()
            .zip(&self.interior)
            .map(|(s, &i)| i && *s == Some(k))
            .collect()
    }
}

fn validate(req: &ObjectRequest) -> Result<()> {
    let v = &req.view;
    if v.width == 0 || v.height == 0 || v.width > 16384 || v.height > 16384 {
        return Err(ReaderError::Invalid(format!(
            "image size {}×{} (1 … 16384 each)",
            v.width, v.height
        )));
    }
    if !(v.vfov_deg > 0.0 && v.vfov_deg < 179.0) {
        return Err(ReaderError::Invalid(format!(
            "vertical field of view {}° (0 … 179)",
            v.vfov_deg
        )));
    }
    if !(v.position.is_finite() && v.look_at.is_finite() && v.up.is_finite()) {
        return Err(ReaderError::Invalid("non-finite camera".into()));
    }
    crate::check_range("spp", req.spp, 1, crate::MAX_SPP)?;
    crate::check_range("light samples", req.light_samples, 1, 1024)?;
    crate::check_range("object bounces", req.object_bounces, 1, 16)?;
    if req.objects.is_empty() {
        return Err(ReaderError::Invalid("no objects".into()));
    }
    for (k, o) in req.objects.iter().enumerate() {
        o.surface
            .check()
            .map_err(|why| ReaderError::Invalid(format!("object {k}: {why}")))?;
        if o.mesh.triangles.is_empty() {
            return Err(ReaderError::Invalid(format!("object {k} has no triangles")));
        }
        o.mesh.validate()?;
    }
    if let Some(p) = &req.plate {
        if (p.width, p.height) != (v.width, v.height)
            || p.pixels.len() != (v.width * v.height) as usize
        {
            return Err(ReaderError::Invalid(format!(
                "plate {}×{} for a {}×{} view",
                p.width, p.height, v.width, v.height
            )));
        }
        if !p
            .pixels
            .iter()
            .flatten()
            .all(|c| c.is_finite() && *c >= 0.0)
        {
            return Err(ReaderError::Invalid(
                "plate: a pixel is negative or not finite".into(),
            ));
        }
    }
    req.resolve.validate()
}

/// The light through the mesh's openings an object view samples: the distant-light map
/// (none without probes, or when no probe sees out) and, where the map holds a sun, the sun
/// apart from it — one shadow ray towards it per light pass, instead of the few map samples
/// that happen to pick its cells (bright speckles where they get through) — with the map then
/// sampled over the rest. Says which in `plan`.
struct DistantLights<'a> {
    map: Option<std::borrow::Cow<'a, DistantMap>>,
    /// Per sun direction, the irradiance it sends a surface facing it.
    sun: Vec<(Vec3, Vec3)>,
}

fn distant_lights<'a>(
    scene: &'a LightFieldScene,
    plan: &mut ReaderPlan,
) -> Result<DistantLights<'a>> {
    let distant = if plan.probes {
        scene.distant_map()?
    } else {
        None
    };
    plan.distant_lights = distant.is_some();
    plan.reasons.push(match &distant {
        Some(d) => {
            let (w, h) = d.size();
            format!(
                "{} probe pixels see out of the mesh: light through openings is a {w} × {h} distant-light map ({} cells seen, solved from them), sampled in the direct pass",
                d.pixels,
                d.seen_cells()
            )
        }
        None => "no probe sees out of the mesh: no distant light".into(),
    });
    let split = distant.and_then(|m| {
        let sun = scene.sun()?;
        let (e, rest) = m.split_bright(SUN_CONTRAST, MAX_SUN_CELLS)?;
        Some((sun, Vec3::from_array(e), rest))
    });
    let Some((sun, e, rest)) = split else {
        return Ok(DistantLights {
            map: distant.map(std::borrow::Cow::Borrowed),
            sun: Vec::new(),
        });
    };
    let dirs: Vec<(Vec3, Vec3)> = sun
        .directions()
        .iter()
        .zip(sun.shares())
        .map(|(&d, &share)| (d, e * share))
        .collect();
    let towards = if dirs.len() == 1 {
        "its fitted direction".to_string()
    } else {
        format!("each of its {} cells", dirs.len())
    };
    plan.reasons.push(format!(
        "the map's sun (cells {SUN_CONTRAST} × its median; irradiance {:.3} facing it) is a light of its own: one shadow ray towards {towards}",
        luminance(e.to_array()),
    ));
    Ok(DistantLights {
        map: Some(std::borrow::Cow::Owned(rest)),
        sun: dirs,
    })
}

/// A sphere around `positions`: the centre of their box, the farthest of them from it.
fn bounding_sphere(positions: &[Vec3]) -> (Vec3, f32) {
    let (lo, hi) = sslf_model::mesh::bounds(positions);
    let c = 0.5 * (lo + hi);
    let r = positions
        .iter()
        .map(|p| p.distance(c))
        .fold(0.0f32, f32::max);
    (c, r)
}

/// The pixels a camera may see an object in: the box around its vertices' projections,
/// widened by a pixel; every pixel where a vertex is behind the camera.
struct ScreenBox {
    lo: (f32, f32),
    hi: (f32, f32),
}

impl ScreenBox {
    fn of(cam: &Pinhole, positions: &[Vec3]) -> Self {
        let all = ScreenBox {
            lo: (f32::NEG_INFINITY, f32::NEG_INFINITY),
            hi: (f32::INFINITY, f32::INFINITY),
        };
        let mut b = ScreenBox {
            lo: (f32::INFINITY, f32::INFINITY),
            hi: (f32::NEG_INFINITY, f32::NEG_INFINITY),
        };
        for &p in positions {
            match cam.project(p) {
                Some((x, y)) if x.is_finite() && y.is_finite() => {
                    b.lo = (b.lo.0.min(x - 1.0), b.lo.1.min(y - 1.0));
                    b.hi = (b.hi.0.max(x + 1.0), b.hi.1.max(y + 1.0));
                }
                _ => return all,
            }
        }
        b
    }

    /// Whether pixel `(i, j)` (spanning [i, i + 1) × [j, j + 1)) meets the box.
    fn contains(&self, i: u32, j: u32) -> bool {
        let (x, y) = (i as f32, j as f32);
        x + 1.0 >= self.lo.0 && x <= self.hi.0 && y + 1.0 >= self.lo.1 && y <= self.hi.1
    }
}

/// Renders the object of `req` in `scene`. Parallel over rows, identical on any thread count.
pub fn render_object(
    scene: &LightFieldScene,
    req: &ObjectRequest,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<ObjectRender> {
    validate(req)?;
    let cam = req
        .view
        .camera()
        .ok_or_else(|| ReaderError::Invalid("degenerate camera (view parallel to up)".into()))?;
    let (mesh, owner) = req.joined();
    let convex = is_convex(&mesh.positions, &mesh.triangles);
    let mut plan = scene.plan(Some(convex));
    let lights = distant_lights(scene, &mut plan)?;
    let (distant, sun) = (lights.map.as_deref(), lights.sun);
    progress(Progress::Message(&plan.report()));
    let n_scene = scene.mesh.triangles.len() as u32;
    let base = scene.mesh.positions.len() as u32;
    let mut positions = scene.mesh.positions.clone();
    positions.extend_from_slice(&mesh.positions);
    let mut triangles = scene.mesh.triangles.clone();
    triangles.extend(mesh.triangles.iter().map(|t| t.map(|v| v + base)));
    let shader = Shader {
        scene,
        resolver: Resolver::new(scene, req.resolve, &plan),
        caster: RayCaster::new(&positions, &triangles),
        object: RayCaster::new(&mesh.positions, &mesh.triangles),
        n_scene,
        lights: LightSampler::new(scene),
        distant,
        sun,
        plan: &plan,
        surfaces: req.objects.iter().map(|o| o.surface).collect(),
        owner,
        light_samples: req.light_samples,
        object_bounces: req.object_bounces,
    };
    let (w, h) = (req.view.width, req.view.height);
    let strata = square_strata(req.spp);
    let on_screen = ScreenBox::of(&cam, &mesh.positions);
    let done = AtomicUsize::new(0);
    let rows: Vec<Vec<Px>> = (0..h)
        .into_par_iter()
        .map(|j| {
            let mut scratch = Scratch::default();
            let row = (0..w)
                .map(|i| {
                    let apart = !on_screen.contains(i, j);
                    shader.pixel(req, &cam, (i, j), strata, apart, &mut scratch)
                })
                .collect();
            let k = done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(Progress::Step {
                what: "object rows",
                done: k,
                total: h as usize,
            });
            row
        })
        .collect();
    let mut out = ObjectRender {
        direct: HdrImage::new(w, h),
        indirect: HdrImage::new(w, h),
        both: HdrImage::new(w, h),
        composite: HdrImage::new(w, h),
        room: req.plate.is_none().then(|| HdrImage::new(w, h)),
        seen: Vec::with_capacity((w * h) as usize),
        interior: Vec::new(),
        plan: plan.clone(),
    };
    let pixels: Vec<Px> = rows.into_iter().flatten().collect();
    let sums: Vec<_> = pixels.iter().map(|px| px.shadow).collect();
    let bound = bounding_sphere(&mesh.positions);
    let ratios = shadow::shared_ratios(&sums, w, h, req.view.position, bound);
    for (k, (px, ratio)) in pixels.into_iter().zip(ratios).enumerate() {
        out.direct.pixels[k] = px.direct.to_array();
        out.indirect.pixels[k] = px.indirect.to_array();
        out.both.pixels[k] = (px.direct + px.indirect).to_array();
        if let (Some(room), Some(l)) = (out.room.as_mut(), px.room) {
            room.pixels[k] = l.to_array();
        }
        // The room under the object's samples, the plate's or the light field's, times the
        // object's shadow on it: exactly the room where the object changes nothing.
        let room = match &req.plate {
            Some(plate) => Vec3::from_array(plate.pixels[k]) * px.room_share,
            None => px.room_seen,
        };
        out.composite.pixels[k] = (px.object + room * ratio).to_array();
        out.seen.push(px.seen);
    }
    out.interior = sslf_model::image::mask_erode(&out.mask(), w, h);
    scene.read_failure()?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_screen_box_holds_every_pixel_the_object_is_seen_in() {
        let cam = Pinhole::look_at(
            Vec3::ZERO,
            Vec3::new(0.0, 2.0, 0.0),
            Vec3::Z,
            60f32.to_radians(),
            40,
            30,
        )
        .unwrap();
        // A small triangle ahead: every pixel a ray through it crosses is in the box.
        let tri = [
            Vec3::new(-0.1, 2.0, -0.1),
            Vec3::new(0.1, 2.0, -0.1),
            Vec3::new(0.0, 2.0, 0.1),
        ];
        let b = ScreenBox::of(&cam, &tri);
        let caster = RayCaster::new(&tri, &[[0, 1, 2]]);
        let (mut seen, mut apart) = (0, 0);
        for j in 0..30 {
            for i in 0..40 {
                let hit = (0..4).any(|s| {
                    let (fx, fy) = (0.25 + 0.5 * (s % 2) as f32, 0.25 + 0.5 * (s / 2) as f32);
                    let d = cam.ray_dir(i as f32 + fx, j as f32 + fy);
                    caster.closest_hit(Vec3::ZERO, d, f32::INFINITY).is_some()
                });
                if hit {
                    seen += 1;
                    assert!(b.contains(i, j), "pixel ({i}, {j}) sees the object");
                } else if !b.contains(i, j) {
                    apart += 1;
                }
            }
        }
        assert!(seen > 0 && apart > 1000, "{seen} seen, {apart} apart");
        // A vertex behind the camera: every pixel may see the object.
        let behind = ScreenBox::of(&cam, &[tri[0], Vec3::new(0.0, -1.0, 0.0)]);
        assert!(behind.contains(0, 0) && behind.contains(39, 29));
    }
}
