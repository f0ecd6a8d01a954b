//! Simulate only what the scene calls for: the plan's decisions, bit-identical images when an
//! unneeded effect is forced on, larger error when a needed one is forced off, and
//! determinism across thread counts.

mod common;

use common::{Builder, closed_box_with_sun_and_sky, rmse, sample_scene_path, sun};
use glam::{Mat3, Vec3};
use sslf_model::Pose;
use sslf_model::projection::Projection;
use sslf_sim::camera::ProbeCamera;
use sslf_sim::render::render;
use sslf_sim::{EffectOverrides, RenderSettings, Scene, analyse};

fn probe(p: Vec3, w: u32, h: u32) -> ProbeCamera {
    ProbeCamera {
        pose: Pose {
            position: p,
            rotation: Mat3::IDENTITY,
        },
        projection: Projection::LatLong,
        width: w,
        height: h,
        missing_cone: 0.0,
    }
}

/// A ground plane under the sun (convex: nothing sees anything else).
fn sunlit_plane() -> Scene {
    let mut b = Builder::default();
    let g = b.material(0.5, 0.0);
    b.quad(
        g,
        Vec3::new(-5.0, -5.0, 0.0),
        Vec3::new(5.0, -5.0, 0.0),
        Vec3::new(5.0, 5.0, 0.0),
        Vec3::new(-5.0, 5.0, 0.0),
    );
    Scene::new(b.geo, Some(sun()), None, "m").unwrap()
}

#[test]
fn plan_turns_off_sun_and_sky_in_a_closed_room() {
    let scene = closed_box_with_sun_and_sky();
    // The lamp is an open sheet (4 boundary edges) inside the closed walls.
    assert_eq!(scene.boundary_edges, 4);
    assert_eq!(scene.topology.closed.iter().filter(|&&c| c).count(), 1);
    let c = Vec3::splat(1.0);
    assert!(scene.encloses(c));
    assert!(!scene.encloses(Vec3::new(5.0, 1.0, 1.0)));
    let plan = analyse(&scene, &RenderSettings::default(), &[c]);
    assert!(
        plan.area_lights && !plan.sun && !plan.environment,
        "{}",
        plan.report()
    );
    // 0.6^(k−1) ≥ 0.05 ⇔ k ≤ 1 + 5.86.
    assert_eq!(plan.bounces, 6);
    assert!(plan.reasons.iter().any(|r| r.starts_with("sun off")));
    // A camera outside the box sees the sun and the sky.
    let outside = analyse(
        &scene,
        &RenderSettings::default(),
        &[Vec3::new(5.0, 1.0, 1.0)],
    );
    assert!(outside.sun && outside.environment);
}

#[test]
fn plan_for_a_convex_scene_is_direct_only_and_for_no_light_emission_only() {
    let plan = analyse(&sunlit_plane(), &RenderSettings::default(), &[Vec3::Z]);
    assert!(plan.sun && !plan.area_lights && !plan.environment);
    assert_eq!(plan.bounces, 1, "{}", plan.report());
    let mut b = Builder::default();
    let m = b.material(0.5, 0.0);
    b.cube(m, Vec3::ZERO, Vec3::ONE, true);
    let dark = Scene::new(b.geo, None, None, "m").unwrap();
    let plan = analyse(&dark, &RenderSettings::default(), &[Vec3::splat(0.5)]);
    assert_eq!(plan.bounces, 0);
    assert!(!plan.emission);
}

#[test]
fn sample_room_plan_turns_everything_on() {
    let (scene, file) = Scene::load(&sample_scene_path()).unwrap();
    let spec = file.capture.as_ref().unwrap();
    let settings = RenderSettings::from_defaults(&file.render);
    let plan = analyse(&scene, &settings, &sslf_sim::capture::viewpoints(spec));
    assert!(
        plan.area_lights && plan.sun && plan.environment,
        "{}",
        plan.report()
    );
    assert!(scene.boundary_edges > 0, "the window is an opening");
    // Max albedo 0.75 (ceiling): reflection k is traced while 0.75^(k−1) ≥ tolerance.
    let k = 1 + (settings.tolerance.ln() / 0.75f32.ln()).floor() as u32;
    assert_eq!(plan.bounces, k.min(settings.max_bounces));
    assert_eq!(settings.tolerance, 0.15);
    assert_eq!(plan.bounces, 7);
}

/// Forcing on an effect the scene cannot use leaves the image bit-identical (same seed).
#[test]
fn unneeded_effects_leave_the_image_bit_identical() {
    let scene = closed_box_with_sun_and_sky();
    let c = Vec3::splat(1.0);
    let mut settings = RenderSettings {
        spp: 4,
        ..Default::default()
    };
    let cam = probe(c, 16, 8);
    let plan = analyse(&scene, &settings, &[c]);
    let base = render(&scene, &plan, &cam, 4, 7, 1);
    settings.overrides = EffectOverrides {
        sun: Some(true),
        environment: Some(true),
        ..Default::default()
    };
    let forced = analyse(&scene, &settings, &[c]);
    assert!(forced.sun && forced.environment);
    let again = render(&scene, &forced, &cam, 4, 7, 1);
    assert_eq!(
        base.total, again.total,
        "sun and sky in a closed room change nothing"
    );

    // More bounces on a convex scene: every continuation ray leaves, adding exactly 0.
    let plane = sunlit_plane();
    let p = Vec3::new(0.0, 0.0, 1.0);
    let cam = probe(p, 16, 8);
    let plan = analyse(&plane, &RenderSettings::default(), &[p]);
    let base = render(&plane, &plan, &cam, 4, 7, 1);
    let more = analyse(
        &plane,
        &RenderSettings {
            overrides: EffectOverrides {
                bounces: Some(4),
                area_lights: Some(true),
                ..Default::default()
            },
            ..Default::default()
        },
        &[p],
    );
    assert_eq!(more.bounces, 4);
    assert_eq!(base.total, render(&plane, &more, &cam, 4, 7, 1).total);
    assert!(base.mean[0] > 0.0, "the lit plane is visible");
}

/// Turning off an effect the sample room needs raises the error against a converged
/// reference well above the Monte Carlo error of the planned render.
#[test]
fn needed_effects_off_raise_the_error() {
    let (scene, file) = Scene::load(&sample_scene_path()).unwrap();
    let settings = RenderSettings::from_defaults(&file.render);
    // A probe near the floor beside the sun patch and the table.
    let p = Vec3::new(2.2, 2.2, 0.35);
    let cam = probe(p, 16, 8);
    let plan = analyse(&scene, &settings, &[p]);
    let reference = render(&scene, &plan, &cam, 1024, 99, 5).total;
    let with = |o: EffectOverrides| {
        let s = RenderSettings {
            overrides: o,
            ..settings
        };
        let pl = analyse(&scene, &s, &[p]);
        rmse(&render(&scene, &pl, &cam, 64, 1, 5).total, &reference)
    };
    let planned = with(EffectOverrides::default());
    let no_sun = with(EffectOverrides {
        sun: Some(false),
        ..Default::default()
    });
    let direct_only = with(EffectOverrides {
        bounces: Some(1),
        ..Default::default()
    });
    let no_lamp = with(EffectOverrides {
        area_lights: Some(false),
        ..Default::default()
    });
    let no_sky = with(EffectOverrides {
        environment: Some(false),
        ..Default::default()
    });
    eprintln!(
        "rmse vs reference: planned {planned:.4}, no sun {no_sun:.4}, 1 bounce {direct_only:.4}, no lamp {no_lamp:.4}, no sky {no_sky:.4}"
    );
    // Measured (seed 1, reference seed 99): planned 0.050, no sun 0.538 (10.7×), 1 bounce
    // 0.138 (2.7×), no lamp 0.109 (2.2×), no sky 0.320 (6.4×: the window is in view). The
    // reference's own noise is √(64/1024) = 0.25 of the planned render's; the asserted factors
    // leave room for that and for other seeds.
    assert!(
        no_sun > 5.0 * planned,
        "no sun {no_sun} vs planned {planned}"
    );
    assert!(
        direct_only > 2.0 * planned,
        "1 bounce {direct_only} vs planned {planned}"
    );
    assert!(
        no_lamp > 1.5 * planned,
        "no lamp {no_lamp} vs planned {planned}"
    );
    assert!(
        no_sky > 3.0 * planned,
        "no sky {no_sky} vs planned {planned}"
    );
}

/// Same seed, same bytes, on 1 and 2 threads; another seed differs.
#[test]
fn output_is_identical_across_thread_counts() {
    let (scene, file) = Scene::load(&sample_scene_path()).unwrap();
    let settings = RenderSettings::from_defaults(&file.render);
    let p = Vec3::new(1.5, 1.5, 1.0);
    let cam = probe(p, 16, 8);
    let plan = analyse(&scene, &settings, &[p]);
    let run = |threads: usize, seed: u64| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| render(&scene, &plan, &cam, 4, seed, 11))
    };
    let one = run(1, 5);
    let two = run(2, 5);
    let bits = |r: &sslf_sim::render::Rendered| -> Vec<u32> {
        r.total
            .pixels
            .iter()
            .flatten()
            .map(|v| v.to_bits())
            .collect()
    };
    assert_eq!(bits(&one), bits(&two));
    assert_eq!(one.std_error, two.std_error);
    assert_ne!(bits(&one), bits(&run(2, 6)));
    // Looking up at the lamp (Le = 12, 11, 9.5) from under it: the top row is the lamp.
    // The 22.5° top row is mostly lamp (its half-angle from here is 11.7°) and ceiling.
    let top = one.total.get(0, 0);
    assert!(top[0] > 6.0 && top[0] <= 12.0, "zenith pixel {top:?}");
}
