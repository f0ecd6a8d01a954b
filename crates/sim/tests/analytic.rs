//! Analytic checks: the closed furnace, irradiance from an emitting quad, the sun's shadow edge.

mod common;

use std::f32::consts::PI;

use common::Builder;
use glam::{Mat3, Vec3};
use sslf_io::scene::Sun;
use sslf_model::Pose;
use sslf_model::projection::Projection;
use sslf_sim::camera::ProbeCamera;
use sslf_sim::render::{irradiance, render};
use sslf_sim::scene::SunLight;
use sslf_sim::{RenderSettings, Scene, analyse};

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

/// A closed box, every wall of albedo a emitting Le: the radiance everywhere is Le/(1 − a)
/// with unlimited bounces, and Le·Σ_{k=0..K} a^k with K reflections.
#[test]
fn furnace_radiance_is_le_over_one_minus_a() {
    let (a, le) = (0.5f32, 1.0f32);
    let mut b = Builder::default();
    let m = b.material(a, le);
    b.cube(m, Vec3::ZERO, Vec3::ONE, true);
    let scene = Scene::new(b.geo, None, None, "m").unwrap();
    let settings = RenderSettings {
        spp: 64,
        seed: 3,
        tolerance: 0.01,
        max_bounces: 16,
        ..Default::default()
    };
    let c = Vec3::splat(0.5);
    let plan = analyse(&scene, &settings, &[c]);
    // 0.5^(k−1) ≥ 0.01 ⇔ k ≤ 1 + 6.64: seven reflections.
    assert_eq!(plan.bounces, 7, "{}", plan.report());
    let k = plan.bounces as i32;
    let truncated = le * (1.0 - a.powi(k + 1)) / (1.0 - a);
    let infinite = le / (1.0 - a);
    // The dropped tail is exactly a^(K+1)/(1−a)·Le = 0.0078: within the tolerance bound.
    assert!((infinite - truncated) / infinite <= settings.tolerance);
    let r = render(
        &scene,
        &plan,
        &probe(c, 16, 8),
        settings.spp,
        settings.seed,
        1,
    );
    let mean = r.mean[0];
    eprintln!(
        "furnace: mean {mean} truncated {truncated} infinite {infinite} noise_rms {}",
        r.noise_rms
    );
    // 8192 paths. Next-event estimation inside a box is heavy-tailed (cos·cos/r² near the
    // edges), so the sample standard error is itself noisy: seeds 1–6 gave means 1.966–2.008
    // (within 1.3 % of the truncated sum). Tolerances: 2.5 % of the truncated sum, and 2 % of
    // Le/(1 − a), whose gap to the truncated sum (0.4 %) is inside the bounce tolerance.
    assert!(
        (mean - truncated).abs() / truncated < 0.025,
        "mean {mean} vs truncated {truncated}"
    );
    assert!(
        (mean - infinite).abs() / infinite < 0.02,
        "mean {mean} vs Le/(1−a) = {infinite}"
    );
    // All channels agree (grey), and direct = Le + a·Le (emission + one reflection).
    let d = r.direct.pixels.iter().map(|p| p[1]).sum::<f32>() / 128.0;
    assert!((d - (le + a * le)).abs() < 0.03, "direct part {d}");
    // The paper's angular map (Eq. 1) with a 30° missing cone: the same radiance inside the
    // disk, exactly 0 outside it and in the cone.
    let cam = ProbeCamera {
        projection: Projection::AngularMap,
        missing_cone: 30f32.to_radians(),
        ..probe(c, 16, 16)
    };
    let r = render(&scene, &plan, &cam, 256, 4, 2);
    let (mut sum, mut n) = (0.0f32, 0);
    for j in 0..16 {
        for i in 0..16 {
            let v = r.total.get(i, j)[0];
            match Projection::AngularMap.pixel_dir(i, j, 16, 16) {
                Some(dir) if !sslf_model::projection::in_missing_cone(dir, cam.missing_cone) => {
                    sum += v;
                    n += 1;
                }
                _ => assert_eq!(v, 0.0, "pixel ({i}, {j}) has no valid direction"),
            }
        }
    }
    let mean = sum / n as f32;
    eprintln!("angular map: mean {mean} over {n} pixels");
    // 35 840 paths. Heavy tails again (see above): seeds 1–8 gave means 1.973–2.044, within
    // 2.6 % of the truncated sum. A 3 % tolerance.
    assert!(
        (mean - truncated).abs() / truncated < 0.03,
        "angular map mean {mean} vs {truncated}"
    );
}

/// Form factor from a point to a parallel rectangle X·h by Y·h with one corner above it.
fn corner_factor(x: f32, y: f32) -> f32 {
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
}

fn quad_light(le: f32, s: f32, h: f32) -> Scene {
    let mut b = Builder::default();
    let m = b.material(0.0, le);
    // Square [−s, s]² at height h, facing down (−z).
    b.quad(
        m,
        Vec3::new(-s, -s, h),
        Vec3::new(-s, s, h),
        Vec3::new(s, s, h),
        Vec3::new(s, -s, h),
    );
    Scene::new(b.geo, None, None, "m").unwrap()
}

/// Irradiance under an emitting square, against the closed-form form factor, at the centre
/// and off-centre (sum of four corner rectangles).
#[test]
fn quad_irradiance_matches_closed_form() {
    let (le, s, h) = (5.0f32, 0.5f32, 1.0f32);
    let scene = quad_light(le, s, h);
    let settings = RenderSettings::default();
    let plan = analyse(&scene, &settings, &[Vec3::ZERO]);
    assert!(plan.area_lights && !plan.sun && !plan.environment);
    for (dx, dy) in [(0.0f32, 0.0f32), (0.3, -0.2)] {
        let f: f32 = [
            (s + dx, s + dy),
            (s - dx, s + dy),
            (s + dx, s - dy),
            (s - dx, s - dy),
        ]
        .iter()
        .map(|&(x, y)| corner_factor(x / h, y / h))
        .sum();
        let exact = PI * le * f;
        let e = irradiance(&scene, &plan, Vec3::new(dx, dy, 0.0), Vec3::Z, 20_000, 9)[0];
        eprintln!("quad ({dx},{dy}): {e} vs exact {exact}");
        // 20 000 area samples of a smooth integrand: relative standard error ≈ 0.2 %.
        assert!(
            (e - exact).abs() / exact < 0.01,
            "({dx},{dy}): {e} vs {exact}"
        );
    }
}

/// The same irradiance from rendered probes, lat-long and the paper's angular map (Eq. 1):
/// Σ L cos θ Ω over the upper hemisphere. This checks the camera rays, emission seen directly
/// and the model's pixel solid angles for both projections.
#[test]
fn probe_integrates_to_quad_irradiance() {
    let (le, s, h) = (5.0f32, 0.5f32, 1.0f32);
    let scene = quad_light(le, s, h);
    let settings = RenderSettings::default();
    let plan = analyse(&scene, &settings, &[Vec3::ZERO]);
    let exact = PI * le * 4.0 * corner_factor(s / h, s / h);
    for (proj, w, hh) in [
        (Projection::LatLong, 64u32, 32u32),
        (Projection::AngularMap, 64, 64),
    ] {
        let cam = ProbeCamera {
            projection: proj,
            ..probe(Vec3::ZERO, w, hh)
        };
        let r = render(&scene, &plan, &cam, 16, 1, 2);
        let mut e = 0.0f64;
        for j in 0..hh {
            for i in 0..w {
                if let Some(d) = proj.pixel_dir(i, j, w, hh)
                    && d.z > 0.0
                {
                    let om = proj.pixel_solid_angle(i, j, w, hh);
                    e += (r.total.get(i, j)[0] * d.z * om) as f64;
                }
            }
        }
        eprintln!("{proj:?} probe integral {e} vs exact {exact}");
        // Pixels straddling the square's edges are averaged over 16 stratified samples; cos θ
        // is taken at the pixel centre: a 2 % discretization tolerance.
        assert!(
            ((e as f32) - exact).abs() / exact < 0.02,
            "{proj:?}: {e} vs {exact}"
        );
    }
}

/// A 1 m plate 1 m above the ground under a sun of angular radius 0.05 at 30° from the
/// zenith: the shadow edge lies at x = 0.5 − cot(60°) = −0.0774; half the disc is hidden
/// there, none a penumbra half-width (≈ h·r / sin²(60°) = 0.067) outside, all inside.
#[test]
fn sun_shadow_edge_is_where_geometry_puts_it() {
    let mut b = Builder::default();
    let ground = b.material(0.5, 0.0);
    b.quad(
        ground,
        Vec3::new(-10.0, -10.0, 0.0),
        Vec3::new(10.0, -10.0, 0.0),
        Vec3::new(10.0, 10.0, 0.0),
        Vec3::new(-10.0, 10.0, 0.0),
    );
    b.quad(
        ground,
        Vec3::new(-0.5, -0.5, 1.0),
        Vec3::new(-0.5, 0.5, 1.0),
        Vec3::new(0.5, 0.5, 1.0),
        Vec3::new(0.5, -0.5, 1.0),
    );
    let zen = 30f32.to_radians();
    let (r, l) = (0.05f32, 1000.0f32);
    let sun = SunLight::new(&Sun {
        direction: [zen.sin(), 0.0, zen.cos()],
        radiance: [l; 3],
        angular_radius: r,
    });
    let scene = Scene::new(b.geo, Some(sun), None, "m").unwrap();
    let plan = analyse(
        &scene,
        &RenderSettings::default(),
        &[Vec3::new(0.0, 0.0, 0.5)],
    );
    assert!(plan.sun && !plan.area_lights);
    let full = PI * r.sin().powi(2) * l * zen.cos();
    let edge = 0.5 - 1.0 / 60f32.to_radians().tan();
    let half_width = 1.0 * r / 60f32.to_radians().sin().powi(2);
    let e_at = |x: f32| irradiance(&scene, &plan, Vec3::new(x, 0.0, 0.0), Vec3::Z, 4000, 5)[0];
    let lit = e_at(edge + 1.3 * half_width);
    let dark = e_at(edge - 1.3 * half_width);
    let mid = e_at(edge);
    eprintln!("sun: lit {lit} dark {dark} mid {mid} full {full}");
    // Unshadowed: the exact disc formula π sin²r L cos θs; the cone sampling's only error is
    // the variation of cos over the disc (±2.5 %), averaged over 4000 samples: < 0.2 %.
    assert!((lit - full).abs() / full < 0.002, "lit {lit} vs {full}");
    assert_eq!(dark, 0.0, "inside the umbra no sun sample gets through");
    // At the edge the plate's border passes through the disc centre: half hidden, ± the
    // binomial noise of 4000 samples (σ = 0.008) and the cos asymmetry (< 0.01).
    assert!(
        (mid / full - 0.5).abs() < 0.03,
        "edge {mid} vs half of {full}"
    );
}

/// The sun disc seen directly: Σ L·Ω over a probe or pinhole image is the disc's L·Ω_sun
/// (its power per unit area facing it), put in the one pixel it falls in, noise-free; a wall
/// in front of it leaves nothing.
#[test]
fn sun_seen_directly_carries_its_solid_angle() {
    use sslf_sim::camera::PinholeCamera;
    use sslf_sim::render::Camera;
    let black_ground = |wall: bool| {
        let mut b = Builder::default();
        let g = b.material(0.0, 0.0);
        b.quad(
            g,
            Vec3::new(-5.0, -5.0, 0.0),
            Vec3::new(5.0, -5.0, 0.0),
            Vec3::new(5.0, 5.0, 0.0),
            Vec3::new(-5.0, 5.0, 0.0),
        );
        if wall {
            // A vertical wall at x = 2 facing −x, between the camera and the sun.
            b.quad(
                g,
                Vec3::new(2.0, -5.0, 0.0),
                Vec3::new(2.0, -5.0, 5.0),
                Vec3::new(2.0, 5.0, 5.0),
                Vec3::new(2.0, 5.0, 0.0),
            );
        }
        let sun = SunLight::new(&Sun {
            direction: [0.8, 0.1, 0.6],
            radiance: [2e4; 3],
            angular_radius: 0.004653,
        });
        Scene::new(b.geo, Some(sun), None, "m").unwrap()
    };
    let scene = black_ground(false);
    let sun = scene.sun.unwrap();
    let power = sun.radiance.x * sun.solid_angle();
    let p = Vec3::new(0.0, 0.0, 1.0);
    let plan = analyse(&scene, &RenderSettings::default(), &[p]);
    let integral = |cam: &dyn Camera, scene: &Scene| -> f64 {
        let r = render(scene, &plan, cam, 4, 1, 3);
        let mut s = 0.0f64;
        for j in 0..cam.height() {
            for i in 0..cam.width() {
                s += (r.total.get(i, j)[0] * cam.pixel_solid_angle(i, j)) as f64;
            }
        }
        assert!(
            r.noise_rms == 0.0,
            "a black scene and a deterministic sun: no noise"
        );
        s
    };
    let lat = probe(p, 64, 32);
    let ang = ProbeCamera {
        projection: Projection::AngularMap,
        ..probe(p, 48, 48)
    };
    let pin = PinholeCamera::look_at(p, p + sun.dir, Vec3::Z, 0.5, 16, 12).unwrap();
    for (name, cam) in [
        ("lat-long", &lat as &dyn Camera),
        ("angular map", &ang),
        ("pinhole", &pin),
    ] {
        let s = integral(cam, &scene);
        // All of the disc is visible: equal to f32 rounding.
        assert!(
            ((s as f32) - power).abs() / power < 1e-4,
            "{name}: {s} vs {power}"
        );
    }
    let walled = black_ground(true);
    assert_eq!(integral(&lat, &walled), 0.0);
}

/// A glossy plane (diffuse albedo 0.2 under a GGX lobe of roughness 0.4, F₀ 0.6) under a
/// white sky of radiance 1, seen from 1 m above it: each pixel shows the plane's directional
/// reflectance `∫ f(wo, wi) cos θᵢ dωᵢ` for its view angle, which a quadrature of the BRDF
/// over the hemisphere gives independently of the simulator's sampling (its next events
/// towards the sky and its reflected paths).
#[test]
fn a_glossy_plane_under_a_white_sky_shows_its_directional_reflectance() {
    use sslf_model::brdf::{Ggx, Surface};
    let env = common::white_env();
    // A black speck far below (a scene has geometry), then the plane as the virtual object.
    let mut b = Builder::default();
    let black = b.material(0.0, 0.0);
    b.quad(
        black,
        Vec3::new(0.0, 0.0, -50.0),
        Vec3::new(0.0, 1.0, -50.0),
        Vec3::new(1.0, 1.0, -50.0),
        Vec3::new(1.0, 0.0, -50.0),
    );
    let base = Scene::new(b.geo, None, Some(env), "m").unwrap();
    let mut plane = Builder::default();
    let m = plane.material(0.0, 0.0);
    let r = 400.0;
    plane.quad(
        m,
        Vec3::new(-r, -r, 0.0),
        Vec3::new(r, -r, 0.0),
        Vec3::new(r, r, 0.0),
        Vec3::new(-r, r, 0.0),
    );
    let lobe = Ggx::new(0.4, [0.6; 3]).unwrap();
    let surface = Surface::plastic(Vec3::splat(0.2), lobe);
    let scene = base
        .with_objects(&[(plane.geo.mesh.clone(), surface)])
        .unwrap();
    let p = Vec3::new(0.0, 0.0, 1.0);
    let plan = analyse(&scene, &RenderSettings::default(), &[p]);
    assert_eq!(
        plan.bounces,
        1,
        "a flat scene reflects once: {}",
        plan.report()
    );
    let (w, h) = (64u32, 32u32);
    let rendered = render(&scene, &plan, &probe(p, w, h), 256, 5, 1);

    // The quadrature: midpoints in cos θᵢ and φ (the lobe is symmetric about the plane of
    // wo and n, so φ over [0, π], doubled). Its step, 1/800 in cos θ and π/800 in φ, is a
    // tenth of the lobe's width (α = 0.16 rad).
    let n = Vec3::Z;
    let reflectance = |cos_o: f32| -> f32 {
        let wo = Vec3::new((1.0 - cos_o * cos_o).max(0.0).sqrt(), 0.0, cos_o);
        let (nm, nf) = (800, 800);
        let mut s = 0.0f64;
        for a in 0..nm {
            let mu = (a as f32 + 0.5) / nm as f32;
            let st = (1.0 - mu * mu).sqrt();
            for c in 0..nf {
                let phi = PI * (c as f32 + 0.5) / nf as f32;
                let wi = Vec3::new(st * phi.cos(), st * phi.sin(), mu);
                s += (lobe.eval(n, wo, wi).x * mu) as f64;
            }
        }
        0.2 + (s * 2.0 * (1.0 / nm as f64) * (PI as f64 / nf as f64)) as f32
    };
    // Rows looking 14° … 76° below the horizon (view angles 76° … 14° from the normal; the
    // plane's edge, 400 m away, lies past every row). A row's pixels average their
    // elevation band uniformly, as the truth does over 8 elevations across it.
    let mut worst = 0.0f32;
    for j in (h / 2 + 2)..(h - 2) {
        let band = PI / h as f32;
        let centre = Projection::LatLong.pixel_dir(0, j, w, h).unwrap();
        let below = (-centre.z).asin();
        let truth = (0..8)
            .map(|k| reflectance((below + band * ((k as f32 + 0.5) / 8.0 - 0.5)).sin()))
            .sum::<f32>()
            / 8.0;
        let ours = (0..w).map(|i| rendered.total.get(i, j)[1]).sum::<f32>() / w as f32;
        let err = (ours - truth) / truth;
        eprintln!(
            "{:5.1}° below the horizon: truth {truth:.4}, simulated {ours:.4} ({err:+.4})",
            below.to_degrees()
        );
        worst = worst.max(err.abs());
    }
    // 16 384 paths a row; seeds 1–5 gave worst rows of 0.53 %, 0.44 %, 0.98 %, 0.53 % and
    // 0.37 %. A 2 % bound: twice the worst seed; a simulator that dropped the lobe's next
    // events or its reflected paths would miss by a large share of the lobe's 0.57 of 0.77.
    assert!(worst < 0.02, "worst row {worst}");
}

/// A mirror floor (reflectance 0.8) under a square lamp (radiance 3, facing down, 1 m above
/// the probe) and a white sky of radiance 1, seen by a probe 1 m above the floor: looking
/// down, the probe sees the lamp's mirror image (from 1 m below the floor the lamp is 3 m up)
/// at 0.8 × 3 and the sky at 0.8 × 1 — exactly, with no noise (a mirror's one ray, an
/// emitter of constant radiance), and all of it direct light (reflected once). No light
/// sample could find either: a simulator that sampled lights only at the mirror would show
/// it black, one that also counted the lamp through a diffuse path would show more.
#[test]
fn a_mirror_floor_shows_the_lamp_and_the_sky_times_its_reflectance() {
    use sslf_model::brdf::Surface;
    let env = common::white_env();
    let (le, refl, half) = (3.0f32, 0.8f32, 1.0f32);
    let mut b = Builder::default();
    let lamp = b.material(0.0, le);
    // Wound so that its front faces down.
    b.quad(
        lamp,
        Vec3::new(-half, -half, 2.0),
        Vec3::new(-half, half, 2.0),
        Vec3::new(half, half, 2.0),
        Vec3::new(half, -half, 2.0),
    );
    let base = Scene::new(b.geo, None, Some(env), "m").unwrap();
    let mut floor = Builder::default();
    let m = floor.material(0.0, 0.0);
    let r = 400.0;
    floor.quad(
        m,
        Vec3::new(-r, -r, 0.0),
        Vec3::new(r, -r, 0.0),
        Vec3::new(r, r, 0.0),
        Vec3::new(-r, r, 0.0),
    );
    let scene = base
        .with_objects(&[(floor.geo.mesh.clone(), Surface::mirror(Vec3::splat(refl)))])
        .unwrap();
    let p = Vec3::new(0.0, 0.0, 1.0);
    let plan = analyse(&scene, &RenderSettings::default(), &[p]);
    let (w, h) = (64u32, 32u32);
    let rendered = render(&scene, &plan, &probe(p, w, h), 16, 3, 1);
    // What a direction from the probe sees: the lamp (directly, or in the mirror from the
    // probe's image 1 m below the floor) or the sky.
    let seen = |d: Vec3| -> f32 {
        let (from, gain, d) = if d.z < 0.0 {
            (Vec3::new(0.0, 0.0, -1.0), refl, Vec3::new(d.x, d.y, -d.z))
        } else {
            (p, 1.0, d)
        };
        let t = (2.0 - from.z) / d.z;
        let q = from + t * d;
        let on_lamp = d.z > 0.0 && q.x.abs() < half && q.y.abs() < half;
        gain * if on_lamp { le } else { 1.0 }
    };
    let (mut checked, mut lamp_px) = (0, 0);
    for j in 1..h - 1 {
        for i in 0..w {
            // Pixels away from the lamp's edge and the horizon: the centres of the pixel
            // and of its eight neighbours see the same thing.
            let at = |i: u32, j: u32| Projection::LatLong.pixel_dir(i % w, j, w, h).unwrap();
            let d = at(i, j);
            let want = seen(d);
            let uniform = (0..9).all(|k| {
                let (di, dj) = (k % 3, k / 3);
                let n = at(i + w + di - 1, j + dj - 1);
                n.z.signum() == d.z.signum() && seen(n) == want
            });
            if !uniform {
                continue;
            }
            let got = rendered.total.get(i, j);
            let direct = rendered.direct.get(i, j);
            for c in 0..3 {
                assert!(
                    (got[c] - want).abs() <= 1e-4 * want,
                    "pixel ({i}, {j}) looking {d}: {got:?}, want {want}"
                );
                // The lamp seen directly is direct light too; nothing is reflected twice.
                assert!(
                    (direct[c] - got[c]).abs() <= 1e-6 * want,
                    "{direct:?} {got:?}"
                );
            }
            checked += 1;
            lamp_px += usize::from(d.z < 0.0 && want == refl * le);
        }
    }
    assert!(
        checked > 1200 && lamp_px > 20,
        "{checked} pixels checked, {lamp_px} of the lamp in the mirror"
    );
}
