//! Scene analysis: which effects a render needs, and why.
//!
//! The planner looks at the scene and at where the cameras are, and turns on only what can
//! contribute:
//! - **area lights** (direct light with shadow rays) when some triangle emits;
//! - **sun** when the scene has a sun and some camera is not enclosed by a closed mesh;
//! - **environment** lookups on leaving rays under the same condition;
//! - **bounces**: diffuse reflections along a path. Each reflection keeps at most the largest
//!   albedo `a_max` of the light reaching it (energy conservation), so the light reflected `k`
//!   times carries at most `a_max^(k−1)` of the power of directly reflected light. Reflection
//!   `k ≥ 2` is traced only while that bound is at least the relative `tolerance`:
//!   `K = 1 + ⌊ln(tolerance) / ln(a_max)⌋`, capped by `max_bounces`. A convex mesh (no surface
//!   sees another) needs `K = 1`; black surfaces need `K = 1`; no light at all needs `K = 0`.

use glam::Vec3;
use sslf_io::sidecar::EffectsRecord;

use crate::scene::Scene;

/// Caller's sampling and accuracy request.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Samples per pixel (a perfect square gives stratified pixel samples).
    pub spp: u32,
    /// Seed of all random streams.
    pub seed: u64,
    /// Relative tolerance on the power bound of an interreflection bounce, in (0, 1).
    pub tolerance: f32,
    /// Hard cap on reflections per path.
    pub max_bounces: u32,
    /// Effects forced on or off regardless of the analysis (tests, benches, studies).
    pub overrides: EffectOverrides,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            spp: 16,
            seed: 0,
            tolerance: 0.05,
            max_bounces: 16,
            overrides: EffectOverrides::default(),
        }
    }
}

impl RenderSettings {
    /// The settings a scene file asks for.
    pub fn from_defaults(r: &sslf_io::scene::RenderDefaults) -> Self {
        Self {
            spp: r.spp,
            seed: r.seed,
            tolerance: r.tolerance,
            max_bounces: r.max_bounces,
            overrides: EffectOverrides::default(),
        }
    }

    /// Checks the rules a scene file's `render` section obeys (format-spec/scene.md), for
    /// settings that did not come from one (`sslf simulate --spp`, a library caller): spp in
    /// 1 ..= `max_spp` of [`sslf_io::Limits`], tolerance in (0, 1), at most 64 reflections. A
    /// typo of `--spp 1000000` would otherwise render for days.
    pub fn validate(&self, limits: &sslf_io::Limits) -> Result<(), String> {
        if self.spp == 0 || self.spp > limits.max_spp {
            return Err(format!(
                "spp {} is not in 1 ..= {} (max_spp)",
                self.spp, limits.max_spp
            ));
        }
        if !(self.tolerance > 0.0 && self.tolerance < 1.0) {
            return Err(format!("tolerance {} is not in (0, 1)", self.tolerance));
        }
        if self.max_bounces > 64 {
            return Err(format!("max_bounces {} is over 64", self.max_bounces));
        }
        Ok(())
    }
}

/// Effects forced on (`Some(true)`), off (`Some(false)`), or left to the analysis (`None`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EffectOverrides {
    /// Direct light from area lights.
    pub area_lights: Option<bool>,
    /// Direct light from the sun.
    pub sun: Option<bool>,
    /// Environment lookups.
    pub environment: Option<bool>,
    /// Reflections per path.
    pub bounces: Option<u32>,
}

/// What a render computes.
#[derive(Clone, Debug, PartialEq)]
pub struct EffectPlan {
    /// Emission seen directly (emitters, sun disc, environment) by camera rays.
    pub emission: bool,
    /// Next-event estimation of area lights with shadow rays.
    pub area_lights: bool,
    /// Next-event estimation of the sun with shadow rays.
    pub sun: bool,
    /// Environment radiance on rays leaving the scene.
    pub environment: bool,
    /// Largest number of diffuse reflections along a path.
    pub bounces: u32,
    /// The analysis's bound on the relative power of reflection `k`, for k = 1 … bounces + 1
    /// (`a_max^(k−1)`): the first value not traced is the last entry.
    pub bounce_bounds: Vec<f32>,
    /// One line per decision.
    pub reasons: Vec<String>,
}

impl EffectPlan {
    /// The plan as recorded in sidecars.
    pub fn record(&self) -> EffectsRecord {
        EffectsRecord {
            emission: self.emission,
            area_lights: self.area_lights,
            sun: self.sun,
            environment: self.environment,
            bounces: self.bounces,
            reasons: self.reasons.clone(),
        }
    }

    /// Human-readable summary, one effect per line.
    pub fn report(&self) -> String {
        let on = |b: bool| if b { "on " } else { "off" };
        let mut s = format!(
            "effects: emission {} | area lights {} | sun {} | environment {} | bounces {}\n",
            on(self.emission),
            on(self.area_lights),
            on(self.sun),
            on(self.environment),
            self.bounces
        );
        for r in &self.reasons {
            s.push_str("  - ");
            s.push_str(r);
            s.push('\n');
        }
        s
    }
}

/// Analyses `scene` for cameras at `viewpoints` (the positions rays start from).
pub fn analyse(scene: &Scene, settings: &RenderSettings, viewpoints: &[Vec3]) -> EffectPlan {
    let mut reasons = Vec::new();
    let n_emit = scene.emitters.triangles.len();
    let area_lights = n_emit > 0;
    reasons.push(if area_lights {
        format!(
            "area lights on: {n_emit} emitting triangles, power {:.3} W (luminance)",
            scene.emitters.total_power
        )
    } else {
        "area lights off: no triangle emits".into()
    });
    let enclosed = !viewpoints.is_empty() && viewpoints.iter().all(|&p| scene.encloses(p));
    let openings = if enclosed {
        "every camera is inside a closed part of the mesh".to_string()
    } else if scene.boundary_edges > 0 {
        format!(
            "the mesh has {} boundary edges (openings) and some camera is not inside a closed part",
            scene.boundary_edges
        )
    } else {
        "the mesh is closed but some camera is outside it".to_string()
    };
    let sun = match &scene.sun {
        None => {
            reasons.push("sun off: the scene has none".into());
            false
        }
        Some(s) if s.radiance.max_element() <= 0.0 => {
            reasons.push("sun off: its radiance is zero".into());
            false
        }
        Some(_) if enclosed => {
            reasons.push(format!(
                "sun off: no sunlight can reach a camera ({openings})"
            ));
            false
        }
        Some(s) => {
            reasons.push(format!(
                "sun on: {openings}; irradiance facing it {:.3} W/m²",
                std::f32::consts::PI * s.radius.sin().powi(2) * luminance(s.radiance)
            ));
            true
        }
    };
    let environment = match &scene.environment {
        None => {
            reasons.push("environment off: the scene has none".into());
            false
        }
        Some(e) if e.max_radiance <= 0.0 => {
            reasons.push("environment off: the map is black".into());
            false
        }
        Some(_) if enclosed => {
            reasons.push(format!(
                "environment off: no ray can leave the scene ({openings})"
            ));
            false
        }
        Some(e) => {
            reasons.push(format!(
                "environment on: {openings}; map peak {:.3}",
                e.max_radiance
            ));
            true
        }
    };
    let any_light = area_lights || sun || environment;
    let a_max = scene.max_albedo();
    let (mut bounces, why) = if !any_light {
        (0, "no light reaches the cameras: emission only".to_string())
    } else if a_max <= 0.0 {
        (1, "all albedos are 0: direct lighting only".to_string())
    } else if scene.convex {
        (
            1,
            "the mesh is convex (no surface sees another): direct lighting only".to_string(),
        )
    } else {
        let tol = settings.tolerance.clamp(1e-9, 0.999_999);
        let k = if a_max >= 1.0 {
            u32::MAX
        } else {
            1 + (tol.ln() / a_max.ln()).floor().max(0.0) as u32
        };
        (
            k,
            format!(
                "max albedo {a_max:.3}: reflection k carries at most {a_max:.3}^(k−1) of the direct power; \
                 tolerance {tol} keeps k ≤ {k}"
            ),
        )
    };
    if bounces > settings.max_bounces {
        reasons.push(format!(
            "bounces: {why}; capped at max_bounces = {}",
            settings.max_bounces
        ));
        bounces = settings.max_bounces;
    } else {
        reasons.push(format!("bounces {bounces}: {why}"));
    }
    let mut plan = EffectPlan {
        emission: any_light,
        area_lights,
        sun,
        environment,
        bounces,
        bounce_bounds: Vec::new(),
        reasons,
    };
    let o = settings.overrides;
    for (name, v, slot) in [
        ("area lights", o.area_lights, &mut plan.area_lights),
        ("sun", o.sun, &mut plan.sun),
        ("environment", o.environment, &mut plan.environment),
    ] {
        if let Some(v) = v
            && *slot != v
        {
            *slot = v;
            plan.reasons.push(format!(
                "{name} forced {} by the caller",
                if v { "on" } else { "off" }
            ));
        }
    }
    if let Some(b) = o.bounces
        && b != plan.bounces
    {
        plan.reasons.push(format!(
            "bounces forced to {b} by the caller (analysis: {})",
            plan.bounces
        ));
        plan.bounces = b;
    }
    plan.bounce_bounds = (1..=plan.bounces + 1)
        .map(|k| a_max.powi(k as i32 - 1))
        .collect();
    plan
}

fn luminance(v: Vec3) -> f32 {
    sslf_model::image::luminance(v.to_array())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Settings that did not come from a scene file obey its rules: the simulator refuses an
    /// spp past `max_spp` before rendering anything.
    #[test]
    fn render_settings_are_checked_like_a_scene_files() {
        let limits = sslf_io::Limits::default();
        assert!(RenderSettings::default().validate(&limits).is_ok());
        let e = RenderSettings {
            spp: u32::MAX,
            ..RenderSettings::default()
        }
        .validate(&limits)
        .unwrap_err();
        assert!(e.contains("spp 4294967295 is not in 1 ..= 65536"), "{e}");
        for bad in [
            RenderSettings {
                spp: 0,
                ..RenderSettings::default()
            },
            RenderSettings {
                tolerance: 1.0,
                ..RenderSettings::default()
            },
            RenderSettings {
                max_bounces: 65,
                ..RenderSettings::default()
            },
        ] {
            assert!(bad.validate(&limits).is_err(), "{bad:?}");
        }
    }
}
