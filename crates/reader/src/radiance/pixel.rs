//! Reading one probe's pixels for a surface point: the pixel a direction falls in, a bilinear
//! read where the pixels around it see the point's surface, and the surface beside a light
//! source read out of pixels that hold some of its light.

use glam::Vec3;

use super::Resolver;
use crate::sun::SunState;

/// How far (in pixels) [`Resolver::unmix_lights`] looks for pixels without light when a pixel
/// is mostly light and no neighbour is clean: a ceiling point a few millimetres beside a lamp
/// hung under it is seen by few probes, each through a pixel on the lamp (the sunset room's
/// `held_01` read 10.5 for a ceiling of 0.1 there). 3 pixels: 8° at 128 × 64, a lamp's width
/// from a few metres.
const FAR_RING: u32 = 3;

/// The pixel of `img` (probe `info`) that world direction `d` falls in; `None` outside the
/// projection's valid region or in the missing cone.
pub(super) fn nearest(
    img: &sslf_model::HdrImage,
    info: &sslf_field::ProbeInfo,
    d: Vec3,
) -> Option<[f32; 3]> {
    let dp = info.pose.dir_to_probe(d);
    if sslf_model::projection::in_missing_cone(dp, info.missing_cone) {
        return None;
    }
    let (w, h) = (img.width, img.height);
    let c = info.projection.dir_to_image(dp, w, h)?;
    let i = (c.x.floor().max(0.0) as u32).min(w.saturating_sub(1));
    let j = (c.y.floor().max(0.0) as u32).min(h.saturating_sub(1));
    if !info.projection.pixel_is_valid(i, j, w, h) {
        return None;
    }
    img.index(i, j).map(|k| img.pixels[k])
}

impl Resolver<'_> {
    /// What probe `info`'s pixel in world direction `d`, of value `y`, shows of the surface
    /// beside the light sources in it: when the pixel holds light
    /// ([`LightFieldScene::pixel_holds_light`]), the mean of its neighbours that hold none (the
    /// surface a pixel away, as this probe sees it). Only without such a neighbour is the
    /// pixel unmixed: [`UNMIX_SUB`]² rays find the share `f` on light-source fronts and their
    /// radiance from the tables (mean `L` over those rays), and the surface reads
    /// `(y − f·L) / (1 − f)`; `None` when the light holds more than three quarters of the pixel
    /// or `y < f·L` (tables and probe disagree). Unmixing divides the pixel's noise by
    /// `1 − f`: a 16-spp probe's pixel a tenth on a lamp 400 times brighter than the ceiling
    /// beside it reads the ceiling tens of times off, where the neighbours are a pixel away
    /// but clean. The converter's reading of a light (`sslf_model::light_read`) is the other
    /// way round.
    ///
    /// [`UNMIX_SUB`]: sslf_model::light_read::UNMIX_SUB
    pub(super) fn unmix_lights(
        &self,
        probe: u32,
        info: &sslf_field::ProbeInfo,
        d: Vec3,
        y: [f32; 3],
    ) -> Option<[f32; 3]> {
        let (w, h) = (info.width, info.height);
        let (i, j) = info
            .projection
            .dir_to_pixel(info.pose.dir_to_probe(d), w, h)?;
        if self.scene.pixel_holds_light(probe, i, j) {
            let img = self.scene.probe_image(probe).ok()?;
            if let Some(v) =
                img.neighbour_mean(i, j, |x, yy| !self.scene.pixel_holds_light(probe, x, yy))
            {
                return Some(v);
            }
        }
        let pos = info.pose.position;
        let (mut lit, mut valid) = (0u32, 0u32);
        let mut sum = [0.0f64; 3];
        for dp in info
            .projection
            .sub_pixel_dirs(i, j, w, h, sslf_model::light_read::UNMIX_SUB)
        {
            let wd = info.pose.dir_to_world(dp);
            valid += 1;
            let Some(hit) = self.scene.caster.closest_hit(pos, wd, f32::INFINITY) else {
                continue;
            };
            let t = hit.triangle as usize;
            if self.scene.light_triangle.get(t) == Some(&true) && hit.geometric_normal.dot(wd) < 0.0
            {
                if let Some(l) = self.light_radiance(hit.triangle, hit.barycentric, -wd) {
                    lit += 1;
                    for c in 0..3 {
                        sum[c] += l[c] as f64;
                    }
                }
            }
        }
        if valid == 0 || lit == 0 {
            return Some(y);
        }
        let f = lit as f64 / valid as f64;
        let rest: [f64; 3] = std::array::from_fn(|c| y[c] as f64 - sum[c] / valid as f64);
        // Too little surface left in the pixel, or a pixel holding less than the tables say the
        // light sends (tables and probes disagree): the nearest pixels that hold no light, up
        // to FAR_RING pixels away (the surface a little further on, as this probe sees it).
        if f > 0.75 || rest.iter().any(|r| *r < 0.0) {
            let img = self.scene.probe_image(probe).ok()?;
            return (2..=FAR_RING).find_map(|r| {
                img.ring_mean(i, j, r, |x, yy| !self.scene.pixel_holds_light(probe, x, yy))
            });
        }
        Some(rest.map(|r| (r / (1.0 - f)) as f32))
    }

    /// Probe `probe`'s image in world direction `d` read bilinearly between the four pixel
    /// centres around it, when all four see one surface through their footprint, hold no light
    /// in or beside them, meet the surface of the point `at` (normal `normal`: within 15° and
    /// 2 % of their distance from its plane) and agree with it about the sun; `None`
    /// otherwise (the pixel itself is read). The pixel alone is a step a probe pixel wide, and
    /// a probe seen from elsewhere magnifies its pixels (a wall at a grazing angle): streaks.
    pub(super) fn bilinear_on_plane(
        &self,
        probe: u32,
        img: &sslf_model::HdrImage,
        info: &sslf_field::ProbeInfo,
        d: Vec3,
        (at, normal, sunlit): (Vec3, Vec3, Option<bool>),
    ) -> Option<[f32; 3]> {
        let scene = self.scene;
        let (w, h) = (img.width, img.height);
        let c = info
            .projection
            .dir_to_image(info.pose.dir_to_probe(d), w, h)?;
        let (x, y) = (c.x - 0.5, c.y - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let wrap = info.projection == sslf_model::projection::Projection::LatLong;
        let tol = 0.02 * (at - info.pose.position).length();
        let want = sunlit.map(|lit| if lit { SunState::Lit } else { SunState::Shadow });
        let mut acc = [0.0f32; 3];
        for (dj, di) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
            let mut i = x0 as i64 + di;
            let j = y0 as i64 + dj;
            if wrap {
                i = i.rem_euclid(i64::from(w));
            }
            if !(0..i64::from(w)).contains(&i) || !(0..i64::from(h)).contains(&j) {
                return None;
            }
            let (i, j) = (i as u32, j as u32);
            if !scene.pixel_is_one_surface(probe, i, j) || scene.pixel_is_mixed(probe, i, j) {
                return None;
            }
            let (tri, p) = scene.pixel_centre_hit(probe, i, j)?;
            if scene.triangle_normal(tri).dot(normal) < 0.966 || normal.dot(p - at).abs() > tol {
                return None;
            }
            if let (Some(want), Some(sun)) = (want, self.sun)
                && sun.pixel_state(scene, probe, i, j) != Some(want)
            {
                return None;
            }
            let wt = if di == 1 { fx } else { 1.0 - fx } * if dj == 1 { fy } else { 1.0 - fy };
            let v = img.pixels[img.index(i, j)?];
            for k in 0..3 {
                acc[k] += wt * v[k];
            }
        }
        Some(acc)
    }
}
