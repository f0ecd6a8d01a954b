//! The path tracer: Lambertian surfaces, next-event estimation of area lights and the sun
//! with shadow rays, environment radiance on leaving rays, a fixed reflection budget from the
//! [`EffectPlan`], and per-pixel noise estimates.
//!
//! Estimators (each light path is counted by exactly one of them, so nothing is counted
//! twice):
//! - emitters: seen directly by camera rays; at reflections, only through next-event
//!   estimation (a point on an emitter picked by power) with a shadow ray;
//! - the sun: seen directly, it is given to the pixel its disc falls in (exact and noise-free,
//!   see `render`); at reflections, next-event estimation (a direction in its cone) with a
//!   shadow ray;
//! - the environment: only along rays that leave the scene (camera rays and cosine-sampled
//!   continuations), never by next-event estimation;
//! - a mirror (a virtual object's, [`sslf_model::brdf::Surface::mirror`]): no light sample can find its one
//!   direction, so it takes no next-event estimation, and the ray it reflects counts the
//!   emitter it hits, or the sun's disc where it leaves the scene through it.
//!
//! Determinism: every camera sample has its own PCG stream seeded from (seed, image key,
//! pixel, sample), and every path vertex draws the same seven numbers whatever effects are on,
//! so the output is bit-identical on any number of threads, and turning on an effect that
//! contributes exactly nothing leaves it bit-identical too.

use glam::Vec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;
use sslf_model::HdrImage;
use sslf_model::sampling::{cone_dir, cosine_dir, splitmix};

use crate::plan::EffectPlan;
use crate::scene::{INV_PI, Scene};

/// Radiance carried by a path, split by the number of diffuse reflections: `direct` holds
/// emission seen directly and light reflected once (what the reader's light-source part
/// renders), `indirect` light reflected two or more times.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Split {
    /// Emission seen directly and single reflections.
    pub direct: Vec3,
    /// Two or more reflections.
    pub indirect: Vec3,
}

impl Split {
    /// `direct + indirect`.
    pub fn total(&self) -> Vec3 {
        self.direct + self.indirect
    }
}

/// A random stream for one camera sample.
pub fn sample_rng(seed: u64, image_key: u64, pixel: u64, sample: u64) -> Pcg64Mcg {
    let mut h = splitmix(seed ^ 0x5EED_5EED_5EED_5EED);
    h = splitmix(h ^ image_key);
    h = splitmix(h ^ pixel);
    h = splitmix(h ^ sample.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    Pcg64Mcg::seed_from_u64(h)
}

/// A stable 64-bit key of a string (FNV-1a), for seeding per image.
pub fn key_of(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Direct irradiance (W/m²) at `p` with unit normal `n` from the lights `plan` enables, from
/// one set of uniforms `u = [pick, a, b, sun1, sun2]`; `p` must already be offset off its
/// surface. The sum of [`direct_light`]'s samples.
fn direct_irradiance(scene: &Scene, plan: &EffectPlan, p: Vec3, n: Vec3, u: &[f32; 5]) -> Vec3 {
    let mut e = Vec3::ZERO;
    direct_light(scene, plan, p, n, u, |_, v| e += v);
    e
}

/// The light samples of next-event estimation at `p` (offset off its surface, unit normal
/// `n`) from the uniforms `u = [pick, a, b, sun1, sun2]`: one point on an area light, one
/// direction in the sun's disc, each unoccluded one passed to `visit` with its direction
/// `wi` and its irradiance estimate `L cos / pdf` (a surface of reflectance `f` reflects
/// `f(wo, wi)` times it).
fn direct_light(
    scene: &Scene,
    plan: &EffectPlan,
    p: Vec3,
    n: Vec3,
    u: &[f32; 5],
    mut visit: impl FnMut(Vec3, Vec3),
) {
    if plan.area_lights && !scene.emitters.triangles.is_empty() {
        let em = &scene.emitters;
        let (k, pick) = em.pick.sample(u[0]);
        let t = em.triangles[k];
        let [a, b, c] = scene.mesh.triangle_positions(t).unwrap_or([Vec3::ZERO; 3]);
        let su = u[1].sqrt();
        let q = a * (1.0 - su) + b * (su * (1.0 - u[2])) + c * (su * u[2]);
        let d = q - p;
        let dist2 = d.length_squared();
        if dist2 > 0.0 {
            let wi = d / dist2.sqrt();
            let nl = scene.mesh.geometric_normal(t);
            let cos_x = n.dot(wi);
            let cos_l = -nl.dot(wi);
            if cos_x > 0.0 && cos_l > 0.0 && !scene.caster.segment_occluded(p, q) {
                let area = scene.mesh.triangle_area(t);
                let le = Vec3::from_array(scene.material(t).emission);
                visit(wi, le * (cos_x * cos_l * area / (dist2 * pick)));
            }
        }
    }
    if plan.sun
        && let Some(sun) = &scene.sun
    {
        let wi = cone_dir(sun.dir, sun.one_minus_cos, u[3], u[4]);
        let cos_x = n.dot(wi);
        if cos_x > 0.0 && !scene.caster.occluded(p, wi, f32::INFINITY) {
            visit(wi, sun.radiance * (cos_x * sun.solid_angle()));
        }
    }
}

/// Radiance arriving at `origin` from direction `-dir` (i.e. seen looking along unit `dir`),
/// one path. The sun disc seen directly is left out (it is smaller than any pixel: [`render`]
/// adds it to the pixel it falls in, without noise).
pub fn trace(
    scene: &Scene,
    plan: &EffectPlan,
    origin: Vec3,
    dir: Vec3,
    rng: &mut Pcg64Mcg,
) -> Split {
    let mut out = Split::default();
    let mut o = origin;
    let mut d = dir;
    let mut throughput = Vec3::ONE;
    let mut depth = 0u32;
    // Whether the last reflection was a mirror's (its ray counts the light it meets).
    let mut specular = false;
    let add = |out: &mut Split, reflections: u32, v: Vec3| {
        if reflections <= 1 {
            out.direct += v;
        } else {
            out.indirect += v;
        }
    };
    loop {
        let u: [f32; 7] = std::array::from_fn(|_| rng.random::<f32>());
        let hit = scene.caster.closest_hit(o, d, f32::INFINITY);
        let Some(h) = hit else {
            // The sun disc seen directly is not added here: `render` gives it to its pixel.
            if plan.environment
                && let Some(env) = &scene.environment
            {
                add(&mut out, depth, throughput * env.radiance(d));
            }
            if specular
                && plan.sun
                && let Some(sun) = scene.sun.as_ref().filter(|s| s.contains(d))
            {
                add(&mut out, depth, throughput * sun.radiance);
            }
            break;
        };
        let mat = *scene.material(h.triangle);
        let ng = h.geometric_normal;
        let front = ng.dot(d) < 0.0;
        let n = if front { ng } else { -ng };
        let seen = if depth == 0 {
            plan.emission
        } else {
            specular && plan.area_lights
        };
        if front && seen {
            let le = Vec3::from_array(mat.emission);
            if le != Vec3::ZERO {
                add(&mut out, depth, throughput * le);
            }
        }
        if depth >= plan.bounces {
            break;
        }
        let surface = scene.surface(h.triangle);
        if surface.is_black() {
            break;
        }
        let (p, wo) = (scene.caster.offset_ray_origin(h.point, n), -d);
        let nee = [u[0], u[1], u[2], u[3], u[4]];
        let reflected = match surface.glossy {
            // A mirror: nothing a light sample finds (its ray, below, meets the light).
            _ if surface.is_delta() => Vec3::ZERO,
            // Lambertian: albedo/π times the irradiance.
            None => {
                throughput * surface.albedo * INV_PI * direct_irradiance(scene, plan, p, n, &nee)
            }
            // Glossy: each light sample weighed by the reflectance towards the viewer.
            Some(_) => {
                let mut l = Vec3::ZERO;
                direct_light(scene, plan, p, n, &nee, |wi, e| {
                    l += surface.eval(n, wo, wi) * e;
                });
                throughput * l
            }
        };
        if reflected != Vec3::ZERO {
            add(&mut out, depth + 1, reflected);
        }
        depth += 1;
        if depth >= plan.bounces && !plan.environment {
            break;
        }
        // The path goes on in a direction the reflectance draws (cosine-distributed, weight
        // the albedo, for a Lambertian surface).
        let Some((wi, weight)) = surface.sample(n, wo, u[5], u[6]) else {
            break;
        };
        throughput *= weight;
        specular = surface.is_delta();
        o = p;
        d = wi;
    }
    out
}

/// Direct irradiance at a surface point (`p` on the surface, unit normal `n` on the lit
/// side), averaged over `samples` estimates: area lights and sun by next-event estimation,
/// the environment by cosine-sampled leaving rays (as [`trace`] would count them). The
/// reflected radiance of a Lambertian surface of albedo `a` there is `a/π · E`.
pub fn irradiance(
    scene: &Scene,
    plan: &EffectPlan,
    p: Vec3,
    n: Vec3,
    samples: u32,
    seed: u64,
) -> Vec3 {
    let n = n.normalize();
    let p = scene.caster.offset_ray_origin(p, n);
    let sum: Vec3 = (0..samples)
        .into_par_iter()
        .map(|s| {
            let mut rng = sample_rng(seed, 0x1AAD_1A4C_E000_u64, 0, s as u64);
            let u: [f32; 7] = std::array::from_fn(|_| rng.random::<f32>());
            let mut e = direct_irradiance(scene, plan, p, n, &[u[0], u[1], u[2], u[3], u[4]]);
            if plan.environment
                && let Some(env) = &scene.environment
            {
                let d = cosine_dir(n, u[5], u[6]);
                if scene.caster.closest_hit(p, d, f32::INFINITY).is_none() {
                    e += env.radiance(d) * std::f32::consts::PI;
                }
            }
            e
        })
        .reduce(|| Vec3::ZERO, |a, b| a + b);
    sum / samples.max(1) as f32
}

/// A camera with a single centre of projection: maps continuous pixel coordinates to a world
/// ray `(origin, unit dir)`, or `None` where the image has no valid direction (outside a
/// disk, in a missing cone), and back.
pub trait Camera: Sync {
    /// Image width in pixels.
    fn width(&self) -> u32;
    /// Image height in pixels.
    fn height(&self) -> u32;
    /// The ray through continuous pixel coordinates `(px, py)`.
    fn ray(&self, px: f32, py: f32) -> Option<(Vec3, Vec3)>;
    /// The centre of projection.
    fn origin(&self) -> Vec3;
    /// Continuous pixel coordinates of a world direction from the origin, if it is imaged.
    fn pixel_of(&self, d: Vec3) -> Option<(f32, f32)>;
    /// Solid angle (sr) of pixel (i, j).
    fn pixel_solid_angle(&self, i: u32, j: u32) -> f32;
}

/// The sun disc seen directly by `camera`, as a (pixel index, radiance) to add: the disc is
/// far smaller than a pixel, so its visible power `L · Ω_sun · visible` is given to the pixel
/// of its centre as the radiance `L · Ω_sun · visible / Ω_pixel` — exact in the pixel mean and
/// free of the noise of hitting a 10⁻⁵ sr disc with jittered samples. Visibility is the
/// fraction of 16 fixed directions across the disc not occluded from the camera.
fn sun_pixel(scene: &Scene, camera: &dyn Camera) -> Option<(usize, Vec3)> {
    let sun = scene.sun.as_ref()?;
    let (px, py) = camera.pixel_of(sun.dir)?;
    let (w, h) = (camera.width(), camera.height());
    let (i, j) = (px.floor(), py.floor());
    if !(i >= 0.0 && j >= 0.0 && i < w as f32 && j < h as f32) {
        return None;
    }
    let (i, j) = (i as u32, j as u32);
    camera.ray(i as f32 + 0.5, j as f32 + 0.5)?;
    let omega = camera.pixel_solid_angle(i, j);
    if omega.is_nan() || omega <= 0.0 {
        return None;
    }
    let o = camera.origin();
    let n = 16;
    let visible = (0..n)
        .filter(|&k| {
            // A Fibonacci spiral over the disc (uniform in solid angle).
            let u1 = (k as f32 + 0.5) / n as f32;
            let u2 = (k as f32 * 0.618_034).fract();
            let d = cone_dir(sun.dir, sun.one_minus_cos, u1, u2);
            !scene.caster.occluded(o, d, f32::INFINITY)
        })
        .count();
    if visible == 0 {
        return None;
    }
    let frac = visible as f32 / n as f32;
    Some((
        (j * w + i) as usize,
        sun.radiance * (sun.solid_angle() * frac / omega),
    ))
}

/// One rendered image: the two parts, their sum, and noise.
#[derive(Clone, Debug, PartialEq)]
pub struct Rendered {
    /// Emission seen directly plus single reflections.
    pub direct: HdrImage,
    /// Two or more reflections.
    pub indirect: HdrImage,
    /// `direct + indirect` (from the same samples).
    pub total: HdrImage,
    /// Whether each pixel has a valid direction (its centre maps to one).
    pub valid: Vec<bool>,
    /// Standard error of each pixel's mean of `total`, per channel: from the sample variance
    /// for independent samples, from neighbouring strata's differences (collapsed strata)
    /// when the samples are stratified.
    pub std_error: Vec<[f32; 3]>,
    /// RMS over valid pixels and channels of `std_error`.
    pub noise_rms: f32,
    /// Mean of `total` over valid pixels.
    pub mean: [f32; 3],
}

/// Renders `camera` with `spp` samples per pixel (stratified on a √spp grid when spp is a
/// perfect square, else uniformly jittered). Parallel over rows; bit-identical for any
/// thread count. `image_key` separates the random streams of different images.
pub fn render(
    scene: &Scene,
    plan: &EffectPlan,
    camera: &dyn Camera,
    spp: u32,
    seed: u64,
    image_key: u64,
) -> Rendered {
    let (w, h) = (camera.width(), camera.height());
    let spp = spp.max(1);
    let strata = sslf_model::sampling::square_strata(spp);
    type Pixel = (Split, [f32; 3], [f32; 3], bool);
    let rows: Vec<Vec<Pixel>> = (0..h)
        .into_par_iter()
        .map(|j| {
            (0..w)
                .map(|i| {
                    let pixel = j as u64 * w as u64 + i as u64;
                    let centre = camera.ray(i as f32 + 0.5, j as f32 + 0.5);
                    let Some(centre) = centre else {
                        return (Split::default(), [0.0; 3], [0.0; 3], false);
                    };
                    let mut acc = Split::default();
                    let mut sum = [0.0f64; 3];
                    let mut sum2 = [0.0f64; 3];
                    // Squared differences of consecutive (neighbouring) strata.
                    let mut dsum = [0.0f64; 3];
                    let mut prev = Vec3::ZERO;
                    for s in 0..spp {
                        let mut rng = sample_rng(seed, image_key, pixel, s as u64);
                        let (jx, jy) = (rng.random::<f32>(), rng.random::<f32>());
                        let (fx, fy) = if let Some(row) = s.checked_div(strata) {
                            // Serpentine order: strata s and s + 1 are always neighbours.
                            let col = if row % 2 == 0 {
                                s % strata
                            } else {
                                strata - 1 - s % strata
                            };
                            (
                                (col as f32 + jx) / strata as f32,
                                (row as f32 + jy) / strata as f32,
                            )
                        } else {
                            (jx, jy)
                        };
                        let (o, d) = camera.ray(i as f32 + fx, j as f32 + fy).unwrap_or(centre);
                        let l = trace(scene, plan, o, d, &mut rng);
                        acc.direct += l.direct;
                        acc.indirect += l.indirect;
                        let t = l.total();
                        for c in 0..3 {
                            sum[c] += t[c] as f64;
                            sum2[c] += (t[c] as f64) * (t[c] as f64);
                            if s % 2 == 1 {
                                dsum[c] += (t[c] as f64 - prev[c] as f64).powi(2);
                            }
                        }
                        prev = t;
                    }
                    let n = spp as f64;
                    let pairs = (spp / 2) as f64;
                    let se = std::array::from_fn(|c| {
                        if spp < 2 {
                            return 0.0;
                        }
                        let var_mean = if strata > 0 {
                            // Collapsed strata: E[(x_a − x_b)²] ≥ σ_a² + σ_b² for neighbouring
                            // strata a, b, so Σ d² / (2 P n) estimates (from above, tightly)
                            // the variance (1/n²) Σ σ_h² of the stratified mean.
                            dsum[c] / (2.0 * pairs * n)
                        } else {
                            let m = sum[c] / n;
                            ((sum2[c] / n - m * m) * n / (n - 1.0)).max(0.0) / n
                        };
                        var_mean.sqrt() as f32
                    });
                    let inv = 1.0 / spp as f32;
                    let split = Split {
                        direct: acc.direct * inv,
                        indirect: acc.indirect * inv,
                    };
                    let mean = split.total().to_array();
                    (split, se, mean, true)
                })
                .collect()
        })
        .collect();
    let sun = if plan.emission {
        sun_pixel(scene, camera)
    } else {
        None
    };
    let mut out = Rendered {
        direct: HdrImage::new(w, h),
        indirect: HdrImage::new(w, h),
        total: HdrImage::new(w, h),
        valid: Vec::with_capacity((w * h) as usize),
        std_error: Vec::with_capacity((w * h) as usize),
        noise_rms: 0.0,
        mean: [0.0; 3],
    };
    let (mut n_valid, mut se2, mut mean) = (0usize, 0.0f64, [0.0f64; 3]);
    for (k, (mut split, se, mut total, valid)) in rows.into_iter().flatten().enumerate() {
        if let Some((ks, l)) = sun
            && ks == k
            && valid
        {
            split.direct += l;
            total = split.total().to_array();
        }
        out.direct.pixels[k] = split.direct.to_array();
        out.indirect.pixels[k] = split.indirect.to_array();
        out.total.pixels[k] = total;
        out.valid.push(valid);
        out.std_error.push(se);
        if valid {
            n_valid += 1;
            for c in 0..3 {
                se2 += (se[c] as f64).powi(2);
                mean[c] += total[c] as f64;
            }
        }
    }
    if n_valid > 0 {
        out.noise_rms = (se2 / (3 * n_valid) as f64).sqrt() as f32;
        out.mean = mean.map(|m| (m / n_valid as f64) as f32);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_streams_differ_and_repeat() {
        let mut a = sample_rng(1, 2, 3, 4);
        let mut b = sample_rng(1, 2, 3, 4);
        let mut c = sample_rng(1, 2, 3, 5);
        let (x, y, z): (u64, u64, u64) = (a.random(), b.random(), c.random());
        assert_eq!(x, y);
        assert_ne!(x, z);
        assert_ne!(key_of("probes/a/1"), key_of("probes/a/2"));
    }
}
