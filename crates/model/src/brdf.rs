//! The glossy microfacet reflectance of virtual objects (issue 14): GGX (Trowbridge–Reitz)
//! normals, Smith's height-correlated masking–shadowing, Schlick's Fresnel, and sampling of
//! reflected directions by the normal distribution. One definition, so that the simulator's
//! truth and the reader's render of a glossy object mean the same material.
//!
//! `f(wo, wi) = D(h) · G₂(wo, wi) · F(wo · h) / (4 |n · wo| |n · wi|)`, `h` the unit half
//! vector of `wo` and `wi` (both pointing away from the surface), for `wo` and `wi` above the
//! surface; 0 otherwise. `α = roughness²` (Disney's remapping, so that roughness reads
//! roughly linearly by eye).
//!
//! - `D(h) = α² / (π ((n·h)² (α² − 1) + 1)²)`, normalized: `∫ D(h) (n·h) dω_h = 1`;
//! - `Λ(v) = (√(1 + α² tan²θ_v) − 1) / 2`, `G₂ = 1 / (1 + Λ(wo) + Λ(wi))`;
//! - `F = F₀ + (1 − F₀)(1 − wo·h)⁵` per channel.
//!
//! A perfect mirror ([`Surface::mirror`]) reflects only along `wo` mirrored about `n`, by a
//! reflectance per channel (no Fresnel: a polished metal's, nearly constant); no light sample
//! can find such a direction, so it is shaded by its one reflected ray alone.
//!
//! Single scattering only: a rough surface loses the light that would bounce between its
//! microfacets (a white surface of roughness 1 seen at 75° reflects 0.59 of it, the tests'
//! figure), as most renderers' plain GGX does.

use glam::Vec3;

use crate::image::luminance;
use crate::sampling::{basis, cosine_dir};

/// Roughness below which a surface is refused: the distribution becomes a spike no light
/// sample finds and no probe pixel resolves (a mirror is [`Surface::mirror`], shaded by its
/// one reflected ray).
pub const MIN_ROUGHNESS: f32 = 0.05;

/// A GGX reflector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ggx {
    /// `roughness²`.
    alpha: f32,
    /// Reflectance at normal incidence, per channel.
    f0: Vec3,
}

impl Ggx {
    /// A reflector of perceptual `roughness` in [[`MIN_ROUGHNESS`], 1] and normal-incidence
    /// reflectance `f0` (each channel in [0, 1]); `None` outside those ranges.
    pub fn new(roughness: f32, f0: [f32; 3]) -> Option<Self> {
        let ok = (MIN_ROUGHNESS..=1.0).contains(&roughness)
            && f0.iter().all(|c| (0.0..=1.0).contains(c));
        ok.then(|| Ggx {
            alpha: roughness * roughness,
            f0: Vec3::from_array(f0),
        })
    }

    /// `α = roughness²`.
    pub fn alpha(&self) -> f32 {
        self.alpha
    }

    /// Reflectance at normal incidence, per channel.
    pub fn f0(&self) -> Vec3 {
        self.f0
    }

    /// The normal distribution `D(h)` for `cos θ_h = n · h`.
    pub fn d(&self, cos_h: f32) -> f32 {
        if cos_h <= 0.0 {
            return 0.0;
        }
        let a2 = self.alpha * self.alpha;
        let t = cos_h * cos_h * (a2 - 1.0) + 1.0;
        a2 / (std::f32::consts::PI * t * t)
    }

    /// Smith's `Λ` for a direction at `cos θ` from the normal.
    fn lambda(&self, cos: f32) -> f32 {
        let c2 = (cos * cos).clamp(1e-12, 1.0);
        let tan2 = (1.0 - c2) / c2;
        0.5 * ((1.0 + self.alpha * self.alpha * tan2).sqrt() - 1.0)
    }

    /// Schlick's Fresnel at `cos = wo · h`.
    fn fresnel(&self, cos: f32) -> Vec3 {
        let m = (1.0 - cos.clamp(0.0, 1.0)).powi(5);
        self.f0 + (Vec3::ONE - self.f0) * m
    }

    /// `f(wo, wi)` at a surface of unit normal `n` (all unit vectors, pointing away from the
    /// surface): zero unless both lie above it.
    pub fn eval(&self, n: Vec3, wo: Vec3, wi: Vec3) -> Vec3 {
        let (co, ci) = (n.dot(wo), n.dot(wi));
        if co <= 0.0 || ci <= 0.0 {
            return Vec3::ZERO;
        }
        let Some(h) = (wo + wi).try_normalize() else {
            return Vec3::ZERO;
        };
        let g2 = 1.0 / (1.0 + self.lambda(co) + self.lambda(ci));
        self.fresnel(wo.dot(h)) * (self.d(n.dot(h)) * g2 / (4.0 * co * ci))
    }

    /// A reflected direction for `wo` from two uniforms: a half vector drawn with density
    /// `D(h) (n·h)`, `wo` mirrored about it. Returns the direction and its density per
    /// steradian, `D(h) (n·h) / (4 |wo · h|)`; `None` when the mirrored direction falls
    /// below the surface (that sample carries nothing).
    pub fn sample(&self, n: Vec3, wo: Vec3, u1: f32, u2: f32) -> Option<(Vec3, f32)> {
        if n.dot(wo) <= 0.0 {
            return None;
        }
        let a2 = self.alpha * self.alpha;
        // Inverting the CDF of D(h) cos θ_h in cos² θ_h.
        let cos2 = (1.0 - u1) / (1.0 + (a2 - 1.0) * u1);
        let cos = cos2.clamp(0.0, 1.0).sqrt();
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        let phi = std::f32::consts::TAU * u2;
        let (t, b) = basis(n);
        let h = (t * (sin * phi.cos()) + b * (sin * phi.sin()) + n * cos).normalize();
        let oh = wo.dot(h);
        if oh <= 0.0 {
            return None;
        }
        let wi = 2.0 * oh * h - wo;
        if n.dot(wi) <= 0.0 {
            return None;
        }
        Some((wi, self.d(cos) * cos / (4.0 * oh)))
    }

    /// The density [`Self::sample`] draws `wi` with, for `wo` (0 below the surface).
    pub fn pdf(&self, n: Vec3, wo: Vec3, wi: Vec3) -> f32 {
        if n.dot(wo) <= 0.0 || n.dot(wi) <= 0.0 {
            return 0.0;
        }
        let Some(h) = (wo + wi).try_normalize() else {
            return 0.0;
        };
        let cos = n.dot(h);
        self.d(cos) * cos / (4.0 * wo.dot(h).max(1e-12))
    }
}

/// A virtual object's reflectance (scene.md, object views): Lambertian `albedo`, plus a GGX
/// lobe where `glossy` is given, `f = albedo/π + f_GGX` — a plastic or a lacquered surface (the
/// lobe alone, with `albedo` 0, a rough metal); or a perfect mirror. The simulator's truth and
/// the reader's render shade objects through this one type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    /// Diffuse reflectance per channel (0 for a mirror).
    pub albedo: Vec3,
    /// The glossy lobe, if any (none for a mirror).
    pub glossy: Option<Ggx>,
    /// A perfect mirror's reflectance per channel: the surface then reflects only along the
    /// mirrored direction, and `albedo` and `glossy` are unused ([`Self::check`] wants them
    /// 0 and `None`).
    pub mirror: Option<Vec3>,
}

impl Surface {
    /// A Lambertian surface.
    pub fn diffuse(albedo: Vec3) -> Self {
        Surface {
            albedo,
            glossy: None,
            mirror: None,
        }
    }

    /// Lambertian `albedo` under the GGX lobe `glossy`.
    pub fn plastic(albedo: Vec3, glossy: Ggx) -> Self {
        Surface {
            albedo,
            glossy: Some(glossy),
            mirror: None,
        }
    }

    /// A perfect mirror of `reflectance` per channel.
    pub fn mirror(reflectance: Vec3) -> Self {
        Surface {
            albedo: Vec3::ZERO,
            glossy: None,
            mirror: Some(reflectance),
        }
    }

    /// Why this surface is not a physical reflector, if it is not: the albedo in [0, 1) and
    /// `albedo + F₀` below 1 per channel (energy kept below what arrives); a mirror's
    /// reflectance in [0, 1] with no other lobe.
    pub fn check(&self) -> Result<(), String> {
        let unit = |v: Vec3, hi_open: bool| {
            v.to_array()
                .iter()
                .all(|c| *c >= 0.0 && if hi_open { *c < 1.0 } else { *c <= 1.0 })
        };
        if let Some(r) = self.mirror {
            if !unit(r, false) {
                return Err(format!(
                    "mirror reflectance {:?}: each channel in [0, 1]",
                    r.to_array()
                ));
            }
            if self.albedo != Vec3::ZERO || self.glossy.is_some() {
                return Err("a mirror has no albedo or glossy lobe besides".into());
            }
            return Ok(());
        }
        if !unit(self.albedo, true) {
            return Err(format!(
                "albedo {:?}: each channel in [0, 1)",
                self.albedo.to_array()
            ));
        }
        if let Some(g) = self.glossy
            && (self.albedo + g.f0).max_element() >= 1.0
        {
            return Err(format!(
                "albedo {:?} + glossy F₀ {:?}: each channel below 1",
                self.albedo.to_array(),
                g.f0.to_array()
            ));
        }
        Ok(())
    }

    /// Whether the surface reflects only along one direction (a mirror): no light sample can
    /// draw it, and [`Self::eval`] and [`Self::pdf`] are 0.
    pub fn is_delta(&self) -> bool {
        self.mirror.is_some()
    }

    /// Whether the surface reflects nothing (then a path ends on it).
    pub fn is_black(&self) -> bool {
        match self.mirror {
            Some(r) => r == Vec3::ZERO,
            None => self.albedo == Vec3::ZERO && self.glossy.is_none(),
        }
    }

    /// The largest share of arriving light the surface reflects in any channel, seen from
    /// above (`albedo + F₀`, or the mirror's reflectance): a bound for the reflections a
    /// renderer needs.
    pub fn max_reflectance(&self) -> f32 {
        match self.mirror {
            Some(r) => r.max_element(),
            None => (self.albedo + self.glossy.map_or(Vec3::ZERO, |g| g.f0)).max_element(),
        }
    }

    /// The share of [`Self::sample`]'s directions drawn from the glossy lobe: its `F₀`'s
    /// luminance over that plus the albedo's, kept in [0.1, 0.9] while both lobes reflect
    /// (neither left without samples); 0 without a lobe, 1 with a black albedo.
    pub fn glossy_share(&self) -> f32 {
        let Some(g) = self.glossy else {
            return 0.0;
        };
        let (s, d) = (
            luminance(g.f0.to_array()),
            luminance(self.albedo.to_array()),
        );
        if d <= 0.0 {
            1.0
        } else if s <= 0.0 {
            0.0
        } else {
            (s / (s + d)).clamp(0.1, 0.9)
        }
    }

    /// `f(wo, wi)` at unit normal `n` (both directions away from the surface); zero unless
    /// both lie above it.
    pub fn eval(&self, n: Vec3, wo: Vec3, wi: Vec3) -> Vec3 {
        if n.dot(wi) <= 0.0 || n.dot(wo) <= 0.0 || self.is_delta() {
            return Vec3::ZERO;
        }
        let d = self.albedo * std::f32::consts::FRAC_1_PI;
        match self.glossy {
            Some(g) => d + g.eval(n, wo, wi),
            None => d,
        }
    }

    /// The density per steradian with which [`Self::sample`] draws `wi` for `wo`.
    pub fn pdf(&self, n: Vec3, wo: Vec3, wi: Vec3) -> f32 {
        let cos = n.dot(wi);
        if cos <= 0.0 || n.dot(wo) <= 0.0 || self.is_delta() {
            return 0.0;
        }
        let ps = self.glossy_share();
        let diffuse = (1.0 - ps) * cos * std::f32::consts::FRAC_1_PI;
        match self.glossy {
            Some(g) if ps > 0.0 => diffuse + ps * g.pdf(n, wo, wi),
            _ => diffuse,
        }
    }

    /// A reflected direction for `wo` from two uniforms and its weight `f cos / pdf`: `u1`
    /// picks the lobe ([`Self::glossy_share`]) and, rescaled, draws within it (one pair of
    /// numbers either way, so a caller's random streams do not depend on the material). A
    /// Lambertian surface gives `cosine_dir(n, u1, u2)` and weight `albedo` exactly, a mirror
    /// `wo` mirrored about `n` and its reflectance whatever the numbers. `None` when the
    /// direction carries nothing (below the surface).
    pub fn sample(&self, n: Vec3, wo: Vec3, u1: f32, u2: f32) -> Option<(Vec3, Vec3)> {
        if let Some(r) = self.mirror {
            let c = n.dot(wo);
            return (c > 0.0).then(|| ((2.0 * c * n - wo).normalize(), r));
        }
        let Some(g) = self.glossy else {
            return Some((cosine_dir(n, u1, u2), self.albedo));
        };
        if n.dot(wo) <= 0.0 {
            return None;
        }
        let ps = self.glossy_share();
        let wi = if u1 < ps {
            g.sample(n, wo, (u1 / ps).min(1.0 - f32::EPSILON), u2)?.0
        } else {
            let v = ((u1 - ps) / (1.0 - ps)).clamp(0.0, 1.0 - f32::EPSILON);
            cosine_dir(n, v, u2)
        };
        let pdf = self.pdf(n, wo, wi);
        if pdf <= 0.0 || !pdf.is_finite() {
            return None;
        }
        Some((wi, self.eval(n, wo, wi) * (n.dot(wi) / pdf)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `k`-th point of a 2-D low-discrepancy sequence (golden-ratio lattice, shifted).
    fn point(k: u32, n: u32) -> (f32, f32) {
        let u1 = (k as f32 + 0.5) / n as f32;
        let u2 = ((k as f64 * 0.618_033_988_749_895) % 1.0) as f32;
        (u1, u2)
    }

    /// A unit direction from `u1, u2`, uniform over the hemisphere around `n`, and the
    /// density `1 / 2π`.
    fn uniform_hemisphere(n: Vec3, u1: f32, u2: f32) -> Vec3 {
        let cos = u1;
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        let phi = std::f32::consts::TAU * u2;
        let (t, b) = basis(n);
        t * (sin * phi.cos()) + b * (sin * phi.sin()) + n * cos
    }

    fn at(theta_deg: f32) -> Vec3 {
        let t = theta_deg.to_radians();
        Vec3::new(t.sin(), 0.0, t.cos())
    }

    #[test]
    fn the_distribution_is_normalized() {
        // ∫ D(h) (n·h) dω = 1 over the hemisphere, for smooth and rough alike.
        let n = Vec3::Z;
        for roughness in [0.2, 0.5, 1.0] {
            let g = Ggx::new(roughness, [1.0; 3]).unwrap();
            let m = 400_000;
            let s: f64 = (0..m)
                .map(|k| {
                    let (u1, u2) = point(k, m);
                    let h = uniform_hemisphere(n, u1, u2);
                    (g.d(h.z) * h.z) as f64 * std::f64::consts::TAU
                })
                .sum::<f64>()
                / m as f64;
            assert!((s - 1.0).abs() < 0.02, "roughness {roughness}: {s}");
        }
    }

    #[test]
    fn reflectance_is_reciprocal_and_zero_below_the_surface() {
        let g = Ggx::new(0.4, [0.9, 0.6, 0.3]).unwrap();
        let (a, b) = (at(20.0), Vec3::new(-0.5, 0.3, 0.81).normalize());
        let (ab, ba) = (g.eval(Vec3::Z, a, b), g.eval(Vec3::Z, b, a));
        assert!(
            (ab - ba).abs().max_element() <= 1e-5 * ab.max_element(),
            "{ab} {ba}"
        );
        assert_eq!(g.eval(Vec3::Z, a, -b), Vec3::ZERO);
        assert_eq!(g.pdf(Vec3::Z, a, -b), 0.0);
    }

    /// `∫ f(wi) dωi` over the hemisphere about `n` by the midpoint rule on a 1500 × 1500 grid
    /// of uniform hemisphere directions (summed in f64).
    fn hemisphere_grid(n: Vec3, f: impl Fn(Vec3) -> Vec3) -> Vec3 {
        let grid = 1500;
        let mut sum = glam::DVec3::ZERO;
        for i in 0..grid {
            for j in 0..grid {
                let (v1, v2) = (
                    (i as f32 + 0.5) / grid as f32,
                    (j as f32 + 0.5) / grid as f32,
                );
                sum += f(uniform_hemisphere(n, v1, v2)).as_dvec3();
            }
        }
        (sum * (std::f64::consts::TAU / (grid * grid) as f64)).as_vec3()
    }

    #[test]
    fn sampling_agrees_with_its_density_and_with_uniform_sampling() {
        // ∫ f cos dωi estimated two ways — by the BRDF's own samples (f cos / pdf) and by
        // uniform hemisphere samples — agree; the directional albedo of a white (F₀ = 1)
        // surface is at most 1, near 1 for a smooth one seen from above, and lower for a
        // rough one at a grazing angle (the single-scattering loss).
        let n = Vec3::Z;
        let m = 200_000;
        for (roughness, theta, lo, hi) in [
            (0.2, 10.0, 0.97, 1.0),
            (0.5, 45.0, 0.85, 1.0),
            (1.0, 75.0, 0.45, 0.85),
        ] {
            let g = Ggx::new(roughness, [1.0; 3]).unwrap();
            let wo = at(theta);
            let mut by_brdf = 0.0f64;
            for k in 0..m {
                let (u1, u2) = point(k, m);
                if let Some((wi, pdf)) = g.sample(n, wo, u1, u2) {
                    assert!((pdf - g.pdf(n, wo, wi)).abs() <= 1e-3 * pdf.max(1e-3));
                    by_brdf += (g.eval(n, wo, wi).x * wi.z / pdf) as f64;
                }
            }
            // The uniform estimate by the midpoint rule on a fine grid in (cos θ, φ): the
            // smooth lobe is a few degrees wide, which random uniform samples rarely find.
            let by_uniform = hemisphere_grid(n, |wi| g.eval(n, wo, wi) * wi.z).x as f64;
            let (a, b) = (by_brdf / m as f64, by_uniform);
            assert!(
                (lo..=hi).contains(&a),
                "roughness {roughness} at {theta}°: {a}"
            );
            assert!(
                (a - b).abs() < 0.03 * a,
                "roughness {roughness}: {a} vs {b}"
            );
        }
    }

    #[test]
    fn a_surfaces_samples_integrate_its_reflectance() {
        // ∫ f cos dωi (the directional albedo) by the surface's own mixture samples against
        // the midpoint rule on a fine grid, for a plastic (diffuse + lobe), a rough metal
        // (lobe alone) and a Lambertian surface (albedo exactly, every sample).
        let n = Vec3::Z;
        let plastic = Surface::plastic(Vec3::new(0.5, 0.3, 0.1), Ggx::new(0.3, [0.04; 3]).unwrap());
        let metal = Surface::plastic(Vec3::ZERO, Ggx::new(0.5, [0.9, 0.6, 0.3]).unwrap());
        let m = 200_000;
        for (s, theta) in [(plastic, 30.0), (metal, 60.0)] {
            let wo = at(theta);
            let mut by_samples = Vec3::ZERO;
            for k in 0..m {
                let (u1, u2) = point(k, m);
                if let Some((wi, w)) = s.sample(n, wo, u1, u2) {
                    let want = s.eval(n, wo, wi) * (wi.z / s.pdf(n, wo, wi));
                    assert!((w - want).abs().max_element() <= 1e-4 * want.max_element());
                    by_samples += w;
                }
            }
            let by_samples = by_samples / m as f32;
            let by_grid = hemisphere_grid(n, |wi| s.eval(n, wo, wi) * wi.z);
            for c in 0..3 {
                assert!(
                    (by_samples[c] - by_grid[c]).abs() < 0.02 * by_grid[c],
                    "{s:?} at {theta}°: {by_samples} vs {by_grid}"
                );
            }
        }
        let lambert = Surface::diffuse(Vec3::new(0.7, 0.6, 0.5));
        assert_eq!(lambert.glossy_share(), 0.0);
        for (u1, u2) in [(0.1, 0.2), (0.7, 0.9)] {
            let (wi, w) = lambert.sample(n, at(10.0), u1, u2).unwrap();
            assert_eq!(wi, cosine_dir(n, u1, u2));
            assert_eq!(w, lambert.albedo);
        }
    }

    #[test]
    fn out_of_range_materials_are_refused() {
        assert!(Ggx::new(0.01, [0.5; 3]).is_none());
        assert!(Ggx::new(1.5, [0.5; 3]).is_none());
        assert!(Ggx::new(0.5, [1.2, 0.5, 0.5]).is_none());
        assert!(Ggx::new(f32::NAN, [0.5; 3]).is_none());
        assert!(Ggx::new(0.5, [0.5; 3]).is_some());
        let g = Ggx::new(0.5, [0.5; 3]).unwrap();
        assert!(Surface::plastic(Vec3::splat(0.4), g).check().is_ok());
        assert!(Surface::plastic(Vec3::splat(0.5), g).check().is_err());
        assert!(Surface::diffuse(Vec3::new(0.5, 1.0, 0.5)).check().is_err());
        assert!(Surface::diffuse(Vec3::splat(f32::NAN)).check().is_err());
        assert!(Surface::mirror(Vec3::ONE).check().is_ok());
        assert!(Surface::mirror(Vec3::new(0.9, 1.1, 0.9)).check().is_err());
        let mut both = Surface::mirror(Vec3::splat(0.9));
        both.albedo = Vec3::splat(0.1);
        assert!(both.check().is_err());
    }

    #[test]
    fn a_mirror_reflects_along_the_mirrored_direction_only() {
        // The law of reflection, θ_i = θ_o in the plane of incidence, whatever the numbers;
        // weight the reflectance; nothing a light sample could draw (f and pdf 0), nothing
        // from below.
        let m = Surface::mirror(Vec3::new(0.9, 0.8, 0.7));
        let n = Vec3::new(0.0, 0.6, 0.8);
        let wo = Vec3::new(0.3, -0.2, 0.9).normalize();
        for (u1, u2) in [(0.0, 0.0), (0.3, 0.9), (0.99, 0.5)] {
            let (wi, w) = m.sample(n, wo, u1, u2).unwrap();
            assert!((wi.dot(n) - wo.dot(n)).abs() < 1e-6);
            assert!(((wi + wo).normalize() - n).length() < 1e-5, "{wi}");
            assert_eq!(w, Vec3::new(0.9, 0.8, 0.7));
            assert_eq!(m.eval(n, wo, wi), Vec3::ZERO);
            assert_eq!(m.pdf(n, wo, wi), 0.0);
        }
        assert!(m.sample(n, -wo, 0.5, 0.5).is_none());
        assert!(m.is_delta() && !m.is_black());
        assert_eq!(m.max_reflectance(), 0.9);
    }
}
