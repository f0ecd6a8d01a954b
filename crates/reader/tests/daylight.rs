//! Daylight: the sun and sky enter the sample room through its window opening; the reader
//! samples them as distant light from the probes that see out. Direct light at floor points
//! against the simulator's irradiance, and the bunny in daylight against its ground truth.

mod common;

use glam::Vec3;
use sslf_model::brdf::{Ggx, Surface};
use sslf_model::image::luminance;
use sslf_model::{HdrImage, Mesh};
use sslf_reader::{
    LightFieldScene, ObjectRequest, PinholeView, ResolveSettings, no_progress, render_object,
};
use sslf_sim::render::irradiance;

const PW: u32 = 128;

#[test]
fn daylight_direct_light_and_the_bunny() {
    let scene = common::room(true, 6);
    let s = common::settings(4, 2);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("day.sslf");
    common::capture_container(&scene, &s, &common::object_test_positions(), PW, &path);
    let lf = LightFieldScene::open(&path).unwrap();

    // (a) A 10 cm grey square on the floor, seen from above: its direct radiance against the
    // simulator's direct irradiance there (20 000 samples, a/π · E).
    let direct_plan = common::plan(&scene, &common::settings(4, 1), &[]);
    let mut lines = String::new();
    for (c, what, bound) in [
        // In the sun patch: sun and sky through the window dominate. The sun's one probe pixel
        // (2.8° × 2.1° at 128 × 64) is sampled uniformly, so only its penumbra differs.
        (Vec3::new(2.8, 2.0, 0.02), "sun patch", 0.05),
        // Under the lamp, out of the sun: the lamp's tables, border pixels unmixed (as in
        // tests/object.rs). Stated bound 5 %.
        (Vec3::new(1.0, 1.0, 0.02), "lamp-lit", 0.05),
    ] {
        let h = 0.05;
        let mesh = Mesh {
            positions: vec![
                c + Vec3::new(-h, -h, 0.0),
                c + Vec3::new(h, -h, 0.0),
                c + Vec3::new(h, h, 0.0),
                c + Vec3::new(-h, h, 0.0),
            ],
            normals: vec![],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        };
        let req = ObjectRequest {
            objects: vec![sslf_reader::VirtualObject {
                mesh,
                surface: Surface::diffuse(Vec3::splat(0.5)),
            }],
            view: PinholeView {
                position: c + Vec3::new(0.0, 0.0, 0.3),
                look_at: c,
                up: Vec3::Y,
                vfov_deg: 10.0,
                width: 8,
                height: 8,
            },
            spp: 256,
            seed: 1,
            light_samples: 4,
            object_bounces: 1,
            resolve: ResolveSettings::default(),
            plate: None,
        };
        let out = render_object(&lf, &req, &no_progress).unwrap();
        assert!(out.plan.distant_lights && out.mask().iter().all(|m| *m));
        let ours = out.direct.pixels.iter().map(|p| luminance(*p)).sum::<f32>() / 64.0;
        let e = irradiance(&scene, &direct_plan, c, Vec3::Z, 20_000, 3);
        let truth = 0.5 * std::f32::consts::FRAC_1_PI * luminance(e.to_array());
        let rel = ours / truth - 1.0;
        lines.push_str(&format!(
            "  {what:<10} ours {ours:.4}  truth {truth:.4}  {rel:+.3}\n"
        ));
        assert!(rel.abs() < bound, "{what}: {rel}\n{lines}");
    }
    println!("direct radiance of a floor square (luminance):\n{lines}");

    // (c) The sun the reader finds: towards the simulator's sun, and sunlit where the
    // simulator's sun reaches the floor. The distant-light map cannot place the sun closer
    // than the probes' pixels (2.8° here); the patches' edges in the probes place it (the
    // fit of `sslf_reader::sun`). Bound: within the sun's own angular radius (0.27°) of the
    // true direction, and within a probe pixel in any case.
    let sun = lf.sun().expect("the sample room's sun");
    let true_sun = scene.sun.as_ref().unwrap().dir;
    let probe_pixel = 180.0 / (PW / 2) as f32;
    let radius = scene.sun.as_ref().unwrap().radius.to_degrees();
    let angles: Vec<f32> = sun
        .directions()
        .iter()
        .map(|d| d.angle_between(true_sun).to_degrees())
        .collect();
    println!("sun: the reader's directions {angles:?}° from the simulator's");
    assert!(
        angles.iter().all(|a| *a < probe_pixel.min(radius)),
        "{:?} against {true_sun:?}",
        sun.directions()
    );
    // Over a 5 cm grid of the floor, the points whose shadow ray towards the true sun and the
    // reader's test disagree lie along the patch's edge. Measured 2 of 4584 points (287
    // sunlit; with any of the map's cells counting, 23). Stated bound: 0.5 % of the floor's
    // points, the old test's count, which the fit must beat on another capture's noise.
    let (mut disagree, mut lit, mut n) = (0, 0, 0);
    for i in 0..80 {
        for j in 0..60 {
            let p = Vec3::new(0.025 + 0.05 * i as f32, 0.025 + 0.05 * j as f32, 0.0);
            let Some(hit) = lf.caster.closest_hit(p + Vec3::Z, -Vec3::Z, 2.0) else {
                continue;
            };
            if hit.point.z > 1e-3 {
                continue; // under the table
            }
            let truth = !lf
                .caster
                .occluded(hit.point + 1e-4 * Vec3::Z, true_sun, f32::INFINITY);
            let ours = sun.lit(&lf.caster, hit.point, Vec3::Z);
            disagree += usize::from(truth != ours);
            lit += usize::from(truth);
            n += 1;
        }
    }
    println!(
        "sun: {} directions; floor points {n}, sunlit {lit}, the reader disagrees on {disagree}",
        sun.directions().len()
    );
    assert!(lit > n / 50, "the sun patch: {lit} of {n}");
    assert!((disagree as f64) < 0.005 * n as f64, "{disagree} of {n}");

    // (b) The bunny in daylight, 96 × 72 at 64 spp, against the simulator (3 reflections).
    let bunny = common::bunny();
    let truth = common::object_truth(&scene, &bunny, 64, 3);
    let out = render_object(
        &lf,
        &bunny.request(64, 1, ResolveSettings::default()),
        &no_progress,
    )
    .unwrap();
    let n = out.mask().iter().filter(|m| **m).count();
    let stats = |ours: &HdrImage, theirs: &HdrImage| {
        let s = sslf_reader::object_score(ours, theirs, &out.interior).unwrap();
        (s.bias, s.rel_rmse)
    };
    let (bd, rd) = stats(&out.direct, &truth.direct);
    let (bi, ri) = stats(&out.indirect, &truth.indirect);
    let (bb, rb) = stats(&out.both, &truth.total);
    println!(
        "daylight bunny over {n} pixels (bias of mean, rel RMSE):\n  direct   {bd:+.3}  {rd:.3}\n  indirect {bi:+.3}  {ri:.3}\n  both     {bb:+.3}  {rb:.3}\n  truth noise_rms {:.4}",
        truth.noise_rms
    );
    // The bunny stands next to the window's sun patch, out of the sun: sun and sky reach it
    // through the distant-light map, the patch next to it as indirect light from the probes.
    // Stated bounds: direct 10 % (the map blurs the sun over about two of its 0.7° cells
    // and the truth's sky is cosine-sampled, 64 spp), indirect 10 % (issue 10's; measured
    // +4.0 %, was +11.3 % before surfaces beside the sun patch's edge and the lamp were read
    // from clean probe pixels only), the sum 10 %.
    assert!(bd.abs() < 0.10, "direct {bd}");
    assert!(bi.abs() < 0.10, "indirect {bi}");
    assert!(bb.abs() < 0.10, "both {bb}");

    // (d) A glossy floor square (F₀ 0.9, roughness 0.3 over an albedo of 0.05) out of the
    // sun, seen from where its lobe reflects the window: its direct light is the sky through
    // the window, which the reader weighs between the map's samples and the lobe's (multiple
    // importance sampling), against the simulator's truth at 4096 spp. At (1.8, 1.0) every
    // lobe direction that leaves the room falls in a map cell some probe saw; at (3.5, 1.0),
    // the lobe looking up at 62°, 4120 of 5392 do not (a grid of the lobe's samples, measured
    // once): there the lobe's samples read the sky around the gap, as the panorama does.
    let mut lines = String::new();
    for (c, what) in [
        (Vec3::new(1.8, 1.0, 0.005), "seen sky"),
        (Vec3::new(3.5, 1.0, 0.005), "a gap"),
    ] {
        assert!(!sun.lit(&lf.caster, c, Vec3::Z), "{what}: out of the sun");
        let (rel, rmse) = glossy_square(&scene, &lf, c);
        lines.push_str(&format!("  {what:<9} {rel:+.3}  rel RMSE {rmse:.3}\n"));
        // Measured: seen sky −0.8 %, RMSE 0.155 (−3.6 %, 0.250 with the lobe lit by the
        // map's samples alone); the gap +1.8 %, 0.071 (−75 % when the lobe's samples read
        // nothing there). Stated bound: 5 %, the floor squares' above.
        assert!(rel.abs() < 0.05, "glossy square, {what}: {rel}\n{lines}");
    }
    println!("glossy floor square reflecting the window, direct light (bias of mean):\n{lines}");
}

/// The direct light of a 20 cm glossy floor square centred at `c`, seen from 0.6 m along the
/// mirror image of the window's centre: (relative bias of ours, per-pixel relative RMSE)
/// against the simulator's 4096-spp truth.
fn glossy_square(scene: &sslf_sim::Scene, lf: &LightFieldScene, c: Vec3) -> (f32, f32) {
    let towards_window = (Vec3::new(4.0, 1.6, 1.45) - c).normalize();
    let wo = Vec3::new(-towards_window.x, -towards_window.y, towards_window.z);
    let h = 0.1;
    let square = sslf_io::mesh::MeshSoup {
        positions: vec![
            c + Vec3::new(-h, -h, 0.0),
            c + Vec3::new(h, -h, 0.0),
            c + Vec3::new(h, h, 0.0),
            c + Vec3::new(-h, h, 0.0),
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        triangle_groups: vec![0, 0],
        groups: vec!["square".into()],
    };
    let view = sslf_reader::SceneObjectView {
        name: "glossy-square".into(),
        objects: vec![sslf_reader::SceneObject {
            path: "square".into(),
            mesh: square,
            surface: Surface::plastic(Vec3::splat(0.05), Ggx::new(0.3, [0.9; 3]).unwrap()),
        }],
        view: PinholeView {
            position: c + 0.6 * wo,
            look_at: c,
            up: Vec3::Z,
            vfov_deg: 6.0,
            width: 8,
            height: 8,
        },
        spp: None,
    };
    let truth = common::object_truth(scene, &view, 4096, 3);
    let out = render_object(
        lf,
        &view.request(256, 1, ResolveSettings::default()),
        &no_progress,
    )
    .unwrap();
    assert!(out.mask().iter().all(|m| *m), "the square fills the view");
    let s = sslf_reader::object_score(&out.direct, &truth.direct, &[true; 64]).unwrap();
    (s.bias, s.rel_rmse)
}
