//! The object view's shading: one pixel's samples ([`Shader::pixel`]), the direct and
//! indirect light an object point receives ([`Shader::shade`]), and the room's irradiance with
//! and without the object for its shadow (`Shader::room_shadow_pair`).

use glam::Vec3;
use rand::RngExt;
use rand_pcg::Pcg64Mcg;
use sslf_model::brdf::Surface;
use sslf_model::camera::Pinhole;
use sslf_model::image::luminance;
use sslf_model::sampling::{Discrete, cosine_dir, stratified_offset};
use sslf_model::{Hit, RayCaster};

use super::ObjectRequest;
use super::shadow::ShadowSums;
use crate::distant::DistantMap;
use crate::radiance::{RaySource, Resolver, Scratch};
use crate::sample_rng;
use crate::scene::{LightFieldScene, ReaderPlan};

/// Light-source triangles with a pick distribution.
pub(super) struct LightSampler {
    tris: Vec<u32>,
    pick: Discrete,
}

impl LightSampler {
    pub(super) fn new(scene: &LightFieldScene) -> Self {
        let mut tris = Vec::new();
        let mut power = Vec::new();
        for (t, &l) in scene.light_triangle.iter().enumerate() {
            if !l {
                continue;
            }
            let area = scene.mesh.triangle_area(t as u32);
            if area <= 0.0 {
                continue;
            }
            // Mean stored luminance of the three tables: a brightness estimate for picking.
            let tri = scene.mesh.triangles[t];
            let mut y = 0.0f64;
            for v in tri {
                if let Some(tb) = scene.tables.get(&v) {
                    let d = tb.data();
                    let n = d.radiance.len().max(1) as f64;
                    y += d.radiance.iter().map(|r| luminance(*r) as f64).sum::<f64>() / n;
                }
            }
            tris.push(t as u32);
            power.push(area as f64 * (y / 3.0 + 1e-9));
        }
        LightSampler {
            tris,
            pick: Discrete::new(power),
        }
    }
}

pub(super) struct Shader<'a> {
    pub(super) scene: &'a LightFieldScene,
    pub(super) resolver: Resolver<'a>,
    pub(super) caster: RayCaster,
    /// The object alone: rays that miss its bounds cost one box test.
    pub(super) object: RayCaster,
    pub(super) n_scene: u32,
    pub(super) lights: LightSampler,
    pub(super) distant: Option<&'a DistantMap>,
    /// The sun, apart from `distant` (which then holds the rest of the map): per direction,
    /// the irradiance it sends a surface facing it.
    pub(super) sun: Vec<(Vec3, Vec3)>,
    pub(super) plan: &'a ReaderPlan,
    /// Each object's reflectance.
    pub(super) surfaces: Vec<Surface>,
    /// Per object triangle (the scene's come first), the index of its object.
    pub(super) owner: Vec<u32>,
    pub(super) light_samples: u32,
    pub(super) object_bounces: u32,
}

/// One light sample of [`Shader::light_rays`].
enum LightRay {
    /// A point on light-source triangle `t` (barycentric `w`), in direction `wi`, `end` along
    /// it (short of the light by the offset distance); `geometry` = cos · cos · area / (d² ·
    /// pick probability).
    Triangle {
        t: u32,
        w: [f32; 3],
        wi: Vec3,
        end: f32,
        geometry: f32,
    },
    /// A direction of the distant light and its irradiance weight `L cos / pdf`; `pdf` the
    /// density per steradian the map drew it with, 0 for the sun's one ray (not drawn).
    Distant { wi: Vec3, e: Vec3, pdf: f32 },
}

impl LightRay {
    fn is_distant(&self) -> bool {
        matches!(self, LightRay::Distant { .. })
    }

    /// Whether this is the sun's one ray (deterministic, not drawn from the map).
    fn is_sun(&self) -> bool {
        matches!(self, LightRay::Distant { pdf, .. } if *pdf == 0.0)
    }

    /// The direction towards the light.
    fn wi(&self) -> Vec3 {
        match *self {
            LightRay::Triangle { wi, .. } | LightRay::Distant { wi, .. } => wi,
        }
    }

    /// Whether `caster` holds something between `p` and the light.
    fn blocked(&self, p: Vec3, caster: &RayCaster) -> bool {
        match *self {
            LightRay::Triangle { wi, end, .. } => end > 0.0 && caster.occluded(p, wi, end),
            LightRay::Distant { wi, .. } => caster.occluded(p, wi, f32::INFINITY),
        }
    }
}

/// An object point's shading frame: its unit normal (on the side of the arriving ray), the
/// unit direction towards the viewer and its reflectance.
struct Frame<'s> {
    n: Vec3,
    wo: Vec3,
    surface: &'s Surface,
}

/// What a ray of the reflectance met, among the lights the direct pass samples.
enum Met {
    /// A light-source triangle's front (its hit).
    Light(Hit),
    /// Nothing: it left through an opening into the distant-light map.
    Opening,
    /// Anything else.
    Other,
}

impl Shader<'_> {
    /// The reflectance of object triangle `t` (numbered after the scene's).
    fn surface_of(&self, t: u32) -> Surface {
        self.owner
            .get((t - self.n_scene) as usize)
            .and_then(|&k| self.surfaces.get(k as usize))
            .copied()
            .unwrap_or(Surface::diffuse(Vec3::ZERO))
    }

    /// (direct, indirect) radiance leaving object point `x` of reflectance `surface` (unit
    /// normal `n` on the side of the arriving ray) towards `wo` (unit, away from the surface)
    /// after `depth` earlier reflections on the object.
    fn shade(
        &self,
        x: Vec3,
        at: &Frame<'_>,
        depth: u32,
        rng: &mut Pcg64Mcg,
        scratch: &mut Scratch,
    ) -> (Vec3, Vec3) {
        let Frame { n, wo, surface } = *at;
        let p = self.caster.offset_ray_origin(x, n);
        let direct = match surface.glossy {
            // A mirror: no light sample finds its one direction (its ray, below, does).
            _ if surface.is_delta() => Vec3::ZERO,
            // Lambertian: albedo/π times the irradiance.
            None => {
                let e = self.direct_irradiance(
                    p,
                    n,
                    &self.caster,
                    self.plan.shadow_rays,
                    self.light_samples,
                    rng,
                );
                surface.albedo * std::f32::consts::FRAC_1_PI * e
            }
            Some(_) => self.direct_glossy(p, at, depth, rng),
        };
        // The reflectance's own samples (cosine-distributed for a Lambertian surface, whose
        // weight f cos / pdf is its albedo), several where the camera sees the object; a
        // mirror's one reflected ray.
        let draws = if surface.is_delta() {
            1
        } else {
            lobe_draws(depth)
        };
        let mut direct = direct;
        let mut indirect = Vec3::ZERO;
        for _ in 0..draws {
            let (u1, u2) = (rng.random::<f32>(), rng.random::<f32>());
            let Some((wi, weight)) = surface.sample(n, wo, u1, u2) else {
                continue;
            };
            let weight = weight / draws as f32;
            let (incoming, met) = self.incoming(p, wi, &self.caster, depth, rng, scratch);
            indirect += weight * incoming;
            if surface.glossy.is_some() || surface.is_delta() {
                // The lobe's own sample met a light the direct pass samples: its light along
                // it, weighed against those samples (multiple importance sampling, below).
                let light = match met {
                    // Where no probe saw out that way (a gap the map's samples never draw:
                    // its density is 0 there, this sample's weight 1), the sky around the
                    // gap, as the panorama reads it.
                    Met::Opening => self.distant.and_then(|d| {
                        let l = d.radiance_near(wi, crate::distant::GAP_CELLS)?;
                        Some((Vec3::from_array(l), d.pdf(wi)))
                    }),
                    Met::Light(h) => self.light_hit(p, wi, &h),
                    Met::Other => None,
                };
                if let Some((l, p_light)) = light {
                    // A mirror's ray is the only way its light arrives.
                    let w = if surface.is_delta() {
                        1.0
                    } else {
                        self.balance(at, wi, p_light, depth, false)
                    };
                    direct += weight * l * w;
                }
            }
        }
        (direct, indirect)
    }

    /// The radiance a light-source triangle's tables send along `wi` from hit `h` back to
    /// `p`, and the density per steradian with which one light sample of the direct pass
    /// draws that direction (`None` without tables or a pick).
    fn light_hit(&self, p: Vec3, wi: Vec3, h: &Hit) -> Option<(Vec3, f32)> {
        let k = self.lights.tris.binary_search(&h.triangle).ok()?;
        let le = self
            .resolver
            .light_radiance(h.triangle, h.barycentric, -wi)?;
        let cos_l = -h.geometric_normal.dot(wi);
        let area = self.scene.mesh.triangle_area(h.triangle);
        if cos_l <= 0.0 || area <= 0.0 {
            return None;
        }
        let dist2 = (h.point - p).length_squared();
        let pdf = self.lights.pick.probability(k) * dist2 / (area * cos_l);
        Some((Vec3::from_array(le), pdf))
    }

    /// Multiple importance sampling of a glossy surface's direct light by the balance
    /// heuristic, between the direct pass's `light_samples` draws of a light (`p_light`: the
    /// density per steradian of one draw in direction `wi`) and the [`lobe_draws`] of the
    /// reflectance at `depth`: the weight of a light draw (`light_draw`) or of the
    /// reflectance's. A sharp
    /// lobe seeing a wide lamp or opening is then lit by the lobe's draws, a wide lobe seeing
    /// a small bright light by the light's.
    fn balance(&self, at: &Frame<'_>, wi: Vec3, p_light: f32, depth: u32, light_draw: bool) -> f32 {
        let p_lights = self.light_samples as f32 * p_light;
        let p_lobe = lobe_draws(depth) as f32 * at.surface.pdf(at.n, at.wo, wi);
        let sum = p_lights + p_lobe;
        match (sum > 0.0, light_draw) {
            (true, true) => p_lights / sum,
            (true, false) => p_lobe / sum,
            // Neither could draw it (or a density is NaN).
            (false, _) => 0.0,
        }
    }

    /// The direct light a glossy object point at `p` (offset, normal `n`) reflects towards
    /// `wo`: every light sample weighed by the reflectance from its direction and, where the
    /// lobe's own sample in [`Self::shade`] could have drawn it too, by [`Self::balance`].
    fn direct_glossy(&self, p: Vec3, at: &Frame<'_>, depth: u32, rng: &mut Pcg64Mcg) -> Vec3 {
        let Frame { n, wo, surface } = *at;
        let mut l = Vec3::ZERO;
        let shadow = self.plan.shadow_rays;
        self.light_rays(p, n, self.light_samples, rng, |ray| {
            if (shadow || ray.is_distant()) && ray.blocked(p, &self.caster) {
                return;
            }
            if let Some(v) = self.light_ray_irradiance(ray) {
                let w = match *ray {
                    LightRay::Distant { wi, pdf, .. } if pdf > 0.0 => {
                        self.balance(at, wi, pdf, depth, true)
                    }
                    // geometry = cos θ / (density per steradian of the draw).
                    LightRay::Triangle { wi, geometry, .. } if geometry > 0.0 => {
                        self.balance(at, wi, n.dot(wi) / geometry, depth, true)
                    }
                    _ => 1.0,
                };
                l += surface.eval(n, wo, ray.wi()) * v * w;
            }
        });
        l / self.light_samples.max(1) as f32
    }

    /// The light samples of the direct pass at `p` (offset off the surface, normal `n`):
    /// `samples` points on the light-source triangles (picked by area × table brightness),
    /// one ray per sun direction, then `samples` directions of the distant-light map, each
    /// passed to `visit` when it faces `p`. The random numbers drawn do not depend on what `visit` does, so two passes
    /// from clones of one generator see the same rays.
    fn light_rays(
        &self,
        p: Vec3,
        n: Vec3,
        samples: u32,
        rng: &mut Pcg64Mcg,
        mut visit: impl FnMut(&LightRay),
    ) {
        if self.plan.light_sources && !self.lights.pick.is_empty() {
            for _ in 0..samples {
                let u: [f32; 3] = std::array::from_fn(|_| rng.random::<f32>());
                let (k, pick) = self.lights.pick.sample(u[0]);
                let t = self.lights.tris[k];
                let Some([a, b, c]) = self.scene.mesh.triangle_positions(t) else {
                    continue;
                };
                let su = u[1].sqrt();
                let w = [1.0 - su, su * (1.0 - u[2]), su * u[2]];
                let q = a * w[0] + b * w[1] + c * w[2];
                let d = q - p;
                let dist2 = d.length_squared();
                if dist2.is_nan() || dist2 <= 0.0 {
                    continue;
                }
                let dist = dist2.sqrt();
                let wi = d / dist;
                let cos_x = n.dot(wi);
                let cos_l = -self.scene.triangle_normal(t).dot(wi);
                if cos_x <= 0.0 || cos_l <= 0.0 {
                    continue;
                }
                visit(&LightRay::Triangle {
                    t,
                    w,
                    wi,
                    end: dist - 2.0 * self.caster.offset_distance(q),
                    geometry: cos_x * cos_l * self.scene.mesh.triangle_area(t) / (dist2 * pick),
                });
            }
        }
        for &(wi, e) in &self.sun {
            let cos_x = n.dot(wi);
            if cos_x > 0.0 {
                // One ray, no random numbers: counted as all `samples` of them.
                visit(&LightRay::Distant {
                    wi,
                    e: e * (cos_x * samples as f32),
                    pdf: 0.0,
                });
            }
        }
        if let Some(dl) = self.distant {
            for _ in 0..samples {
                let u: [f32; 3] = std::array::from_fn(|_| rng.random::<f32>());
                let (wi, pdf, l) = dl.sample(u);
                let cos_x = n.dot(wi);
                if cos_x <= 0.0 || pdf <= 0.0 {
                    continue;
                }
                visit(&LightRay::Distant {
                    wi,
                    e: Vec3::from_array(l) * (cos_x / pdf),
                    pdf,
                });
            }
        }
    }

    /// A light ray's irradiance (times the sample count) were nothing in its way; `None`
    /// where its light source has no tables.
    fn light_ray_irradiance(&self, ray: &LightRay) -> Option<Vec3> {
        match *ray {
            LightRay::Triangle {
                t, w, wi, geometry, ..
            } => {
                let le = self.resolver.light_radiance(t, w, -wi)?;
                Some(Vec3::from_array(le) * geometry)
            }
            LightRay::Distant { e, .. } => Some(e),
        }
    }

    /// Irradiance at `p` (already offset off the surface, normal `n`) from the light-source
    /// triangles and the distant lights, with shadow rays against `caster` when `shadow`
    /// (distant light always: it counts only along rays that leave the mesh).
    fn direct_irradiance(
        &self,
        p: Vec3,
        n: Vec3,
        caster: &RayCaster,
        shadow: bool,
        samples: u32,
        rng: &mut Pcg64Mcg,
    ) -> Vec3 {
        let mut e = Vec3::ZERO;
        self.light_rays(p, n, samples, rng, |ray| {
            if (shadow || ray.is_distant()) && ray.blocked(p, caster) {
                return;
            }
            if let Some(v) = self.light_ray_irradiance(ray) {
                e += v;
            }
        });
        e / samples.max(1) as f32
    }

    /// Radiance arriving at `p` along `wi`: from the object (shaded recursively, up to
    /// `object_bounces`) when `caster` holds it and the ray hits it, else from the light field;
    /// and what it met of the lights the direct pass samples (their light is 0 here, not
    /// counted twice).
    fn incoming(
        &self,
        p: Vec3,
        wi: Vec3,
        caster: &RayCaster,
        depth: u32,
        rng: &mut Pcg64Mcg,
        scratch: &mut Scratch,
    ) -> (Vec3, Met) {
        let hit = caster.closest_hit(p, wi, f32::INFINITY);
        match hit {
            Some(h) if h.triangle >= self.n_scene => {
                if depth + 1 < self.object_bounces {
                    let ng = h.geometric_normal;
                    let n2 = if ng.dot(wi) < 0.0 { ng } else { -ng };
                    let surface = self.surface_of(h.triangle);
                    let at = Frame {
                        n: n2,
                        wo: -wi,
                        surface: &surface,
                    };
                    let (d2, i2) = self.shade(h.point, &at, depth + 1, rng, scratch);
                    (d2 + i2, Met::Other)
                } else {
                    (Vec3::ZERO, Met::Other)
                }
            }
            None if self.distant.is_some() => (Vec3::ZERO, Met::Opening),
            other => {
                let r =
                    self.resolver
                        .resolve(p, wi, other.as_ref(), self.plan.light_sources, scratch);
                let met = match other {
                    Some(h) if self.plan.light_sources && r.source == RaySource::LightSource => {
                        Met::Light(h)
                    }
                    _ => Met::Other,
                };
                (r.radiance.map_or(Vec3::ZERO, Vec3::from_array), met)
            }
        }
    }

    /// Whether the ray from `p` along `wi` meets the object before the room.
    fn meets_object(&self, p: Vec3, wi: Vec3) -> bool {
        self.object
            .closest_hit(p, wi, f32::INFINITY)
            .is_some_and(|h| !self.scene.caster.occluded(p, wi, h.t))
    }

    /// Whether any ray [`Self::room_shadow_pair`] casts from room point `x` (normal `n`)
    /// with the random stream `rng` meets the object (whatever the room holds in front of it:
    /// a conservative test, cast against the object alone). Where none does, the pair is equal
    /// to the bit and need not be computed.
    fn room_sample_meets_object(&self, x: Vec3, n: Vec3, rng: &Pcg64Mcg) -> bool {
        let p = self.caster.offset_ray_origin(x, n);
        let mut rng = rng.clone();
        let mut met = false;
        self.light_rays(p, n, SHADOW_RAYS, &mut rng, |ray| {
            met = met || ray.blocked(p, &self.object);
        });
        if met {
            return true;
        }
        // The cosine ray of the room without the object draws its two numbers and no more
        // (it cannot meet the object).
        let _ = (rng.random::<f32>(), rng.random::<f32>());
        (0..SHADOW_RAYS).any(|_| {
            let (u1, u2) = (rng.random::<f32>(), rng.random::<f32>());
            self.object
                .closest_hit(p, cosine_dir(n, u1, u2), f32::INFINITY)
                .is_some()
        })
    }

    /// The object's shadow at room point `x` (normal `n` facing the viewer): the irradiance
    /// there without the object, in its direct part (light from [`SHADOW_RAYS`] samples with
    /// shadow rays) and its indirect part (one cosine ray read from the light field), and the
    /// change the object makes to it, estimated apart — the same light samples with the
    /// object also in the way, and [`SHADOW_RAYS`] cosine rays of which only those that meet
    /// the object are resolved (with the object and without): the others change nothing; the
    /// sun's part of the change (sharp) apart from the rest (soft). Where nothing meets the
    /// object the changes are exactly 0.
    fn room_shadow_pair(
        &self,
        x: Vec3,
        n: Vec3,
        rng: &Pcg64Mcg,
        scratch: &mut Scratch,
    ) -> ShadowSums {
        let p = self.caster.offset_ray_origin(x, n);
        let room = &self.scene.caster;
        let mut rng = rng.clone();
        // The sun's rays (deterministic, a sharp shadow) apart from the other light samples.
        let (mut sun_with, mut sun_without) = (Vec3::ZERO, Vec3::ZERO);
        let (mut direct_with, mut direct_without) = (Vec3::ZERO, Vec3::ZERO);
        self.light_rays(p, n, SHADOW_RAYS, &mut rng, |ray| {
            if ray.blocked(p, room) {
                return;
            }
            let Some(e) = self.light_ray_irradiance(ray) else {
                return;
            };
            let (with, without) = if ray.is_sun() {
                (&mut sun_with, &mut sun_without)
            } else {
                (&mut direct_with, &mut direct_without)
            };
            *without += e;
            if !ray.blocked(p, &self.object) {
                *with += e;
            }
        });
        let k = SHADOW_RAYS as f32;
        let (u1, u2) = (rng.random::<f32>(), rng.random::<f32>());
        // Cosine sampling: E = π · L on average.
        let indirect = std::f32::consts::PI
            * self
                .incoming(p, cosine_dir(n, u1, u2), room, 0, &mut rng, scratch)
                .0;
        let mut change = (direct_with - direct_without) / k;
        for _ in 0..SHADOW_RAYS {
            let (u1, u2) = (rng.random::<f32>(), rng.random::<f32>());
            let wi = cosine_dir(n, u1, u2);
            if self.meets_object(p, wi) {
                let l_with = self.incoming(p, wi, &self.caster, 0, &mut rng, scratch).0;
                let l_without = self.incoming(p, wi, room, 0, &mut rng, scratch).0;
                change += (l_with - l_without) * (std::f32::consts::PI / SHADOW_RAYS as f32);
            }
        }
        // One pair: its pixel counts the samples and keeps the surface.
        ShadowSums {
            pairs: 1,
            sun_change: (sun_with - sun_without) / k,
            change,
            sun: sun_without / k,
            direct: direct_without / k,
            indirect,
            ..ShadowSums::default()
        }
    }
}

/// Light samples (per light: lamps, the sky map) and cosine rays per room sample that look
/// for the object's shadow and occlusion (`Shader::room_shadow_pair`): with one each, a
/// floor pixel whose one sky sample or indirect ray met the object lost all of that light, a
/// dark speckle; only the cosine rays that meet the object are resolved. 12, pooled over 9
/// to 81 pixels' samples (`super::shadow`): the sample's bunny at 480 × 360 (`sslf render
/// --scene samples/room/scene.json --plate … --truth …`), its shadow's per-pixel RMSE 0.062
/// of the mean in 16 s, against 0.070 in 12 s with 8 and 0.058 in 17–19 s with 16.
pub const SHADOW_RAYS: u32 = 12;

/// Draws of the reflectance (indirect rays) at a point the camera sees on the object: a
/// bright patch of the room (the sun's on the floor) is found by one in a few rays, which
/// with one draw per camera sample left bright speckles on the object's side facing it; the
/// object's pixels are a few per cent of the view, so 4 cost little. One at later bounces.
pub const LOBE_DRAWS: u32 = 4;

/// [`LOBE_DRAWS`] at `depth` 0 (the camera's hit), else 1.
fn lobe_draws(depth: u32) -> u32 {
    if depth == 0 { LOBE_DRAWS } else { 1 }
}

/// Samples on the room per pixel at which the object's shadow is estimated (the first ones;
/// each casts [`SHADOW_RAYS`] light samples and cosine rays): their pairs cost the most of a
/// room pixel, and the shadow is smooth over a few pixels, so each pixel pools its
/// neighbours' pairs (`super::shadow`) rather than casting more of its own.
pub const SHADOW_SAMPLES: usize = 2;

/// One object-view pixel: the means of direct and indirect light on the object, of the room
/// alone (as if the object were not there; `None` on a plate, which stands for it) and of the
/// room where the object does not hide it (0 on a plate); the object's samples' sum over all
/// samples (its share of the pixel, rendered), the share of samples on the room, its shadow
/// sums (the change the object makes to the room's irradiance and that irradiance, pooled
/// with the neighbours' into the shadow); and the object the pixel's centre ray meets first,
/// if any.
pub(super) struct Px {
    pub(super) direct: Vec3,
    pub(super) indirect: Vec3,
    pub(super) room: Option<Vec3>,
    pub(super) room_seen: Vec3,
    pub(super) object: Vec3,
    pub(super) room_share: f32,
    pub(super) shadow: ShadowSums,
    pub(super) seen: Option<u32>,
}

/// The random-stream key of object views.
const OBJECT_KEY: u64 = 0x0B1E_C700;

impl Shader<'_> {
    /// Pixel `(i, j)` of the object view `req` through `cam`: `req.spp` stratified samples.
    /// On a plate the room's radiance is not resolved (the plate is the room); the shadow is
    /// estimated at the first [`SHADOW_SAMPLES`] samples on the room. A pixel `apart` from the
    /// object (outside its box on screen) on a plate casts only those samples: the others
    /// would all meet the room and add nothing.
    pub(super) fn pixel(
        &self,
        req: &ObjectRequest,
        cam: &Pinhole,
        (i, j): (u32, u32),
        strata: u32,
        apart: bool,
        scratch: &mut Scratch,
    ) -> Px {
        let w = req.view.width;
        let on_plate = req.plate.is_some();
        let only_shadow = on_plate && apart;
        let pixel = u64::from(j) * u64::from(w) + u64::from(i);
        let centre = cam.ray_dir(i as f32 + 0.5, j as f32 + 0.5);
        let seen = self
            .caster
            .closest_hit(req.view.position, centre, f32::INFINITY)
            .filter(|h| h.triangle >= self.n_scene)
            .and_then(|h| {
                self.owner
                    .get((h.triangle - self.n_scene) as usize)
                    .copied()
            });
        let (mut dsum, mut isum, mut osum) = (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO);
        let mut rsum = Vec3::ZERO;
        // The room alone (as if the object were not there), every sample.
        let mut bg = Vec3::ZERO;
        let mut room_samples = 0u32;
        let mut shadow_samples: Vec<(Vec3, Vec3, Pcg64Mcg)> = Vec::new();
        for s in 0..req.spp {
            if only_shadow && shadow_samples.len() == SHADOW_SAMPLES {
                break;
            }
            let mut rng = sample_rng(req.seed, OBJECT_KEY, pixel, u64::from(s));
            let (jx, jy) = (rng.random::<f32>(), rng.random::<f32>());
            let (fx, fy) = stratified_offset(s, strata, jx, jy);
            let d = cam.ray_dir(i as f32 + fx, j as f32 + fy);
            let hit = self.caster.closest_hit(req.view.position, d, f32::INFINITY);
            match hit {
                Some(hh) if hh.triangle >= self.n_scene => {
                    let ng = hh.geometric_normal;
                    let n = if ng.dot(d) < 0.0 { ng } else { -ng };
                    let surface = self.surface_of(hh.triangle);
                    let at = Frame {
                        n,
                        wo: -d,
                        surface: &surface,
                    };
                    let (dl, il) = self.shade(hh.point, &at, 0, &mut rng, scratch);
                    dsum += dl;
                    isum += il;
                    osum += dl + il;
                    if !on_plate {
                        // The room behind the object, for the room alone.
                        let behind =
                            self.scene
                                .caster
                                .closest_hit(req.view.position, d, f32::INFINITY);
                        bg += self.room_radiance(req, d, behind.as_ref(), scratch);
                    }
                }
                other => {
                    room_samples += 1;
                    if !on_plate {
                        let l = self.room_radiance(req, d, other.as_ref(), scratch);
                        rsum += l;
                        bg += l;
                    }
                    // The object's shadow on diffuse room surfaces (not on light
                    // sources, which emit): differential irradiance.
                    if let Some(hh) = other.as_ref().filter(|hh| {
                        shadow_samples.len() < SHADOW_SAMPLES
                            && !self
                                .scene
                                .light_triangle
                                .get(hh.triangle as usize)
                                .copied()
                                .unwrap_or(false)
                    }) {
                        let ng = hh.geometric_normal;
                        let n = if ng.dot(d) < 0.0 { ng } else { -ng };
                        let srng = sample_rng(req.seed, OBJECT_KEY ^ 0x5AD0, pixel, u64::from(s));
                        shadow_samples.push((hh.point, n, srng));
                    }
                }
            }
        }
        // The shadow: only where some sample's rays meet the object (elsewhere the ratio is
        // exactly 1, and the pairs need not be computed).
        let met = shadow_samples
            .iter()
            .any(|(x, n, r)| self.room_sample_meets_object(*x, *n, r));
        let mut shadow = ShadowSums {
            samples: shadow_samples.len() as u32,
            surface: shadow_samples.first().map(|(x, n, _)| (*x, *n)),
            ..ShadowSums::default()
        };
        if met {
            for (x, n, r) in &shadow_samples {
                shadow.add(&self.room_shadow_pair(*x, *n, r, scratch));
            }
        }
        let inv = 1.0 / req.spp as f32;
        Px {
            direct: dsum * inv,
            indirect: isum * inv,
            room: (!on_plate).then_some(bg * inv),
            room_seen: rsum * inv,
            object: osum * inv,
            room_share: if only_shadow {
                1.0
            } else {
                room_samples as f32 * inv
            },
            shadow,
            seen,
        }
    }

    /// The room's radiance along camera ray `d` to its hit `hit`, from the light field.
    fn room_radiance(
        &self,
        req: &ObjectRequest,
        d: Vec3,
        hit: Option<&Hit>,
        scratch: &mut Scratch,
    ) -> Vec3 {
        let r = self
            .resolver
            .resolve(req.view.position, d, hit, false, scratch);
        r.radiance.map_or(Vec3::ZERO, Vec3::from_array)
    }
}
