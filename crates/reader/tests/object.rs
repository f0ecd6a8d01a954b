//! The virtual bunny rendered from the container against the simulator's ground truth of the
//! same bunny in the same room, direct and indirect separately.

mod common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use glam::Vec3;
use sslf_model::brdf::{Ggx, Surface};
use sslf_model::image::luminance;
use sslf_reader::{LightFieldScene, ResolveSettings, no_progress, render_object};

const W: u32 = 96;
const H: u32 = 72;
/// Probe width (lat-long, height half of it).
const PW: u32 = 128;

/// The lamp-lit room (no sun or sky: tests/daylight.rs has them), the lamp split 6 × 6 so
/// that its tables have interior vertices, captured once for this file's tests into the
/// target's test folder. The probes carry light reflected up to 2 times; what the object
/// reflects of it has been reflected up to 3 times, the cap of the ground truths.
fn lamp_container() -> &'static Path {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| {
        let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join("object-lamp-room.sslf");
        let scene = common::room(false, 6);
        let s = common::settings(4, 2);
        common::capture_container(&scene, &s, &common::object_test_positions(), PW, &path);
        path
    })
}

#[test]
fn virtual_object_agrees_with_ground_truth_direct_and_indirect() {
    // The lamp-lit room (no sun or sky: tests/daylight.rs has them), the lamp split 6 × 6 so
    // that its tables have interior vertices. Scores are over the object's interior pixels:
    // silhouette pixels mix in the room behind, which the truth has and our object passes
    // leave out.
    let scene = common::room(false, 6);
    let path = lamp_container();

    // Ground truth: the simulator with the bunny in the room, 64 spp, 3 reflections.
    let bunny = common::bunny();
    let truth = common::object_truth(&scene, &bunny, 64, 3);
    let lf = LightFieldScene::open(path).unwrap();
    let req = bunny.request(64, 1, ResolveSettings::default());
    assert_eq!((req.view.width, req.view.height), (W, H));
    let out = render_object(&lf, &req, &no_progress).unwrap();
    assert!(out.plan.light_sources && out.plan.shadow_rays && out.plan.probes);
    let n_mask = out.interior.iter().filter(|m| **m).count();
    assert!(n_mask > 100, "{n_mask} interior object pixels");
    let stats = |ours: &sslf_model::HdrImage, theirs: &sslf_model::HdrImage| {
        let s = sslf_reader::object_score(ours, theirs, &out.interior).unwrap();
        assert_eq!(s.pixels, n_mask);
        (s.bias, s.rel_rmse, s.mean_truth)
    };
    let (bd, rd, md) = stats(&out.direct, &truth.direct);
    let (bi, ri, mi) = stats(&out.indirect, &truth.indirect);
    let (bb, rb, mb) = stats(&out.both, &truth.total);
    println!(
        "object vs ground truth over {n_mask} interior pixels (mean Y of truth, bias of mean, rel RMSE):\n  direct   {md:.4}  {bd:+.3}  {rd:.3}\n  indirect {mi:.4}  {bi:+.3}  {ri:.3}\n  both     {mb:.4}  {bb:+.3}  {rb:.3}\n  truth noise_rms {:.4}",
        truth.noise_rms
    );
    // The composite: the room with the object's shadow. Off the object the composite is the
    // room scaled by a per-pixel irradiance ratio in [0, 2]; the bunny on the floor under a
    // ceiling lamp must darken the room around it, and most pixels must be untouched.
    // Pixels next to the object's mask may be partly covered by it: only those whose 3 × 3
    // neighbourhood misses the object are compared.
    let mask = out.mask();
    let near_object = |k: usize| {
        let (i, j) = ((k as u32 % W) as i64, (k as u32 / W) as i64);
        (-1..=1).any(|dj| {
            (-1..=1).any(|di| {
                let (x, y) = (i + di, j + dj);
                x >= 0
                    && y >= 0
                    && x < W as i64
                    && y < H as i64
                    && mask[(y * W as i64 + x) as usize]
            })
        })
    };
    let (mut room_y, mut comp_y, mut darker, mut same, mut off) =
        (0.0f64, 0.0f64, 0usize, 0usize, 0usize);
    let room = out.room.as_ref().expect("the room, without a plate");
    for k in 0..room.pixels.len() {
        if near_object(k) {
            continue;
        }
        off += 1;
        let (r, c) = (
            luminance(room.pixels[k]),
            luminance(out.composite.pixels[k]),
        );
        assert!(
            c.is_finite() && c >= 0.0 && c <= 2.0 * r + 1e-6,
            "pixel {k}: composite {c}, room {r}"
        );
        room_y += f64::from(r);
        comp_y += f64::from(c);
        if c < 0.98 * r {
            darker += 1;
        }
        // Unchanged up to the rounding of two BVHs finding the same hit (1e-3).
        if (c - r).abs() <= 1e-3 * r {
            same += 1;
        }
    }
    let darkening = 1.0 - comp_y / room_y;
    println!(
        "composite: {darker} of {off} room pixels darker by > 2 %, {same} within 0.1 %; room luminance lowered by {:.2} %",
        100.0 * darkening
    );
    assert!(
        darker > 20,
        "the object casts a visible shadow ({darker} pixels)"
    );
    // The camera looks at floor within a metre of the bunny, which subtends a sizeable solid
    // angle from there: of the light samples and cosine rays per sample that look for
    // its shadow, some meet it from most of the floor in view, each taking a little light
    // away (pixels untouched to 0.1 %: 24 %, and 40 % when one ray looked). The shadow proper
    // is the pixels darkened by more than 2 %: a few per cent of the room in view.
    assert!(
        same > 0 && darker < off / 10,
        "{same} of {off} untouched, {darker} darker by > 2 %"
    );
    assert!(darkening > 0.0 && darkening < 0.25, "{darkening}");
    // Direct: the lamp's radiance comes from its vertex tables, the border vertices' probe
    // pixels' light solved apart from the ceiling behind (`LightReader`; plain lookups read about
    // −17 % here). Stated bound 5 %: the truth's noise over the interior pixels (its
    // noise_rms is 6 % of the mean per pixel), ours, and the tables' angular interpolation.
    assert!(bd.abs() < 0.05, "direct bias {bd}");
    // Indirect: probes captured without the bunny (no contact shadow on the floor), 44 probes
    // at 128 × 64 blended by Eq. 6, 4-spp probe noise; the ceiling beside the lamp read from
    // probe pixels that hold no lamp light, or with its share taken out (measured +1.0 %;
    // +9.9 % when the lamp's edge pixels counted it again). Stated bound: 10 %, issue 10's for
    // indirect light.
    assert!(bi.abs() < 0.10, "indirect bias {bi}");

    // On a plate (differential rendering): the same render at 4 spp with and without a
    // plate (a uniform grey "photograph"), the same random streams. Off the object, a pixel
    // the object changes nothing in (its composite is the room's exactly) is the plate's to
    // the bit; one it changes gets the same shadow (composite / room) on the plate; on the
    // object's interior the composite is the object's render alone. On the plate no room is
    // rendered.
    let mut req4 = bunny.request(4, 1, ResolveSettings::default());
    let plain = render_object(&lf, &req4, &no_progress).unwrap();
    let grey = [0.3f32, 0.25, 0.2];
    req4.plate = Some(sslf_model::HdrImage {
        width: W,
        height: H,
        pixels: vec![grey; (W * H) as usize],
    });
    let on_plate = render_object(&lf, &req4, &no_progress).unwrap();
    assert!(on_plate.room.is_none());
    let room = plain.room.as_ref().expect("the room, without a plate");
    let (mut kept, mut changed) = (0, 0);
    for k in 0..plain.composite.pixels.len() {
        if near_object(k) {
            continue;
        }
        let (c, r, p) = (
            plain.composite.pixels[k],
            room.pixels[k],
            on_plate.composite.pixels[k],
        );
        if c == r {
            assert_eq!(
                p, grey,
                "pixel {k}: unchanged on the room, changed on the plate"
            );
            kept += 1;
        } else {
            // The same shadow, on the plate instead of the room (f32 rounding of the
            // ratio computed twice: 1e-5).
            for ch in 0..3 {
                let want = if r[ch] > 0.0 {
                    grey[ch] * c[ch] / r[ch]
                } else {
                    grey[ch]
                };
                assert!(
                    (p[ch] - want).abs() <= 1e-5 * (1.0 + want.abs()),
                    "pixel {k}: {p:?}, want {want} in channel {ch}"
                );
            }
            changed += 1;
        }
    }
    println!("on a plate: {kept} room pixels kept to the bit, {changed} changed");
    assert!(kept > 0 && changed > 0, "{kept} kept, {changed} changed");
    for k in (0..plain.composite.pixels.len()).filter(|&k| plain.interior[k]) {
        let (p, b) = (on_plate.composite.pixels[k], plain.both.pixels[k]);
        for ch in 0..3 {
            assert!(
                (p[ch] - b[ch]).abs() <= 1e-5 * (1.0 + b[ch]),
                "pixel {k}: {p:?} vs {b:?}"
            );
        }
    }
}

#[test]
fn a_glossy_object_agrees_with_ground_truth_direct_and_indirect() {
    // The bunny as a rough metal-like surface (GGX, roughness 0.3, F₀ 0.8 … 0.7 over an albedo
    // of 0.1) in the same room: its direct light is the lamp's tables read in the directions
    // the lobe weighs, its indirect light the probes' radiance along the lobe's samples.
    let scene = common::room(false, 6);
    let mut bunny = common::bunny();
    bunny.objects[0].surface =
        Surface::plastic(Vec3::splat(0.1), Ggx::new(0.3, [0.8, 0.75, 0.7]).unwrap());
    // Ground truth at 512 spp: the lobe's direct light is small here (the lamp's highlight
    // faces away from the camera) and at 64 or 256 spp the truth's own noise moved its mean
    // by more than 5 % (measured against ours at 64 spp, before ours weighed its light
    // samples against the lobe's: +0.058 at 64, +0.056 at 256, +0.032 at 512; +0.016 at 1024
    // against ours at 256). With the weighing, +0.021 at 512 (per-pixel RMSE 0.519 → 0.397).
    // With its plate (the room without the bunny, the same random streams), to score the
    // composite too: this is the second scene of issue 14, after the sample.
    let (truth, plate) = common::object_truth_and_plate(&scene, &bunny, 512, 3, true);
    let plate = plate.unwrap().total;
    let lf = LightFieldScene::open(lamp_container()).unwrap();
    let mut req = bunny.request(64, 1, ResolveSettings::default());
    assert!(req.objects[0].surface.glossy.is_some());
    req.plate = Some(plate.clone());
    let out = render_object(&lf, &req, &no_progress).unwrap();
    let n = out.interior.iter().filter(|m| **m).count();
    assert!(n > 100, "{n} interior object pixels");
    let stats = |ours: &sslf_model::HdrImage, theirs: &sslf_model::HdrImage| {
        let s = sslf_reader::object_score(ours, theirs, &out.interior).unwrap();
        (s.bias, s.rel_rmse, s.mean_truth)
    };
    let (bd, rd, md) = stats(&out.direct, &truth.direct);
    let (bi, ri, mi) = stats(&out.indirect, &truth.indirect);
    let (bb, rb, mb) = stats(&out.both, &truth.total);
    // The same bunny rendered as if it were Lambertian with the same total reflectance seen
    // from above (albedo 0.1 + F₀): the glossy lobe's highlights and dark flanks are what
    // tell the two apart, pixel by pixel.
    let mut lambert = req.clone();
    lambert.objects[0].surface = Surface::diffuse(Vec3::new(0.9, 0.85, 0.8));
    let flat = render_object(&lf, &lambert, &no_progress).unwrap();
    let (_, rf, _) = stats(&flat.both, &truth.total);
    println!(
        "glossy object vs ground truth over {n} interior pixels (mean Y of truth, bias of mean, rel RMSE):\n  direct   {md:.4}  {bd:+.3}  {rd:.3}\n  indirect {mi:.4}  {bi:+.3}  {ri:.3}\n  both     {mb:.4}  {bb:+.3}  {rb:.3}\n  a Lambertian stand-in: rel RMSE {rf:.3}\n  truth noise_rms {:.4}",
        truth.noise_rms
    );
    // The bounds of the diffuse test above, for the same reasons: 5 % direct, 10 % indirect.
    assert!(bd.abs() < 0.05, "direct bias {bd}");
    assert!(bi.abs() < 0.10, "indirect bias {bi}");
    // Pixel by pixel, ours follows the glossy truth more closely than the Lambertian stand-in
    // does (which would pass a test of means alone).
    assert!(
        rb < rf,
        "rel RMSE {rb} (glossy) against {rf} (Lambertian stand-in)"
    );
    // The composite on the plate against the truth of the room with the bunny, issue 14's
    // bounds: the object within 5 % (its interior is `both`, scored above), its shadow (the
    // pixels whose truth differs from the plate by > 5 %) within 10 %, and the rest of the
    // plate mostly kept to the bit and changed by under 1 % on average (the truth changes
    // it by up to 5 %).
    let c = out.score(&truth.total, &plate).unwrap();
    println!(
        "composite on the plate: object {:+.3} ({:.3}), {}",
        c.object.bias,
        c.object.rel_rmse,
        shadow_and_rest(&c)
    );
    assert!((c.object.bias - bb).abs() < 1e-6, "{c:?}");
    assert!(c.object.bias.abs() < 0.05, "{c:?}");
    assert!(c.shadow.pixels > 50, "{c:?}");
    assert!(c.shadow.bias.abs() < 0.10, "{c:?}");
    assert!(c.rest_unchanged > 0 && c.rest_mean_change < 0.01, "{c:?}");
}

/// A composite's scores over the shadow and the rest of the plate, for the tests' output.
fn shadow_and_rest(c: &sslf_reader::CompositeScore) -> String {
    format!(
        "shadow {} pixels {:+.3} ({:.3}); rest {} pixels, {} unchanged to the bit, mean change {:.4} (the truth's {:.4}), max {:.3}, mean error {:.4}",
        c.shadow.pixels,
        c.shadow.bias,
        c.shadow.rel_rmse,
        c.rest,
        c.rest_unchanged,
        c.rest_mean_change,
        c.rest_truth_change,
        c.rest_max_change,
        c.rest_mean_error
    )
}

#[test]
fn a_mirror_and_a_diffuse_sphere_agree_with_ground_truth() {
    // The sample's two spheres beside its bunny (a mirror of reflectance 0.9, a grey ball of
    // albedo 0.5), in the lamp room, seen from the sample view's camera through a narrower
    // field between them; the composite on the plate as for the bunny. The mirror shows the
    // room as the light field resolves it along each reflected ray: its error is the light
    // field's, pixel by pixel, that a diffuse object averages away.
    let scene = common::room(false, 6);
    let mut view = sslf_reader::SceneObjectView::load(&common::scene_path(), None).unwrap();
    view.objects.remove(0);
    assert!(view.objects[0].surface.is_delta() && !view.objects[1].surface.is_delta());
    view.view.look_at = Vec3::new(1.66, 2.3, 0.09);
    view.view.vfov_deg = 14.0;
    (view.view.width, view.view.height) = (W, H);
    let (truth, plate) = common::object_truth_and_plate(&scene, &view, 256, 3, true);
    let plate = plate.unwrap().total;
    let lf = LightFieldScene::open(lamp_container()).unwrap();
    let mut req = view.request(64, 1, ResolveSettings::default());
    req.plate = Some(plate.clone());
    let out = render_object(&lf, &req, &no_progress).unwrap();
    let mut lines = String::new();
    for (k, what) in [(0u32, "mirror"), (1, "diffuse")] {
        let mask = out.interior_of(k);
        let n = mask.iter().filter(|m| **m).count();
        assert!(n > 200, "{what}: {n} interior pixels");
        let s = sslf_reader::object_score(&out.both, &truth.total, &mask).unwrap();
        let d = sslf_reader::object_score(&out.direct, &truth.direct, &mask).unwrap();
        lines += &format!(
            "  {what:<8} {n:>5} px  both {:+.3} ({:.3})  direct {:+.3} ({:.3})  mean Y truth {:.4}\n",
            s.bias, s.rel_rmse, d.bias, d.rel_rmse, s.mean_truth
        );
        // Issue 14's 5 % on the mean; per pixel, the mirror shows the light field's
        // resolution of the room along each reflected ray (measured 0.184; the truth's noise
        // alone makes 0.04), the grey ball averages it away (0.017): bounds at about 1.4 and
        // 3 times those.
        assert!(s.bias.abs() < 0.05, "{what}: {s:?}\n{lines}");
        let bound = if k == 0 { 0.25 } else { 0.05 };
        assert!(s.rel_rmse < bound, "{what}: {s:?}\n{lines}");
    }
    let c = out.score(&truth.total, &plate).unwrap();
    println!(
        "spheres vs ground truth (bias of mean, rel RMSE per pixel):\n{lines}  {}; truth noise_rms {:.4}",
        shadow_and_rest(&c),
        truth.noise_rms
    );
    assert!(c.shadow.pixels > 50, "{c:?}");
    assert!(c.shadow.bias.abs() < 0.10, "{c:?}");
    // The rest: in this narrow view all of it is floor and wall near the spheres, which the
    // truth changes by 1.07 % on average (the bunny's wide view: under 1 %, its test above).
    // The composite keeps a third of it to the bit and is off the truth by 1.37 % on average:
    // bound 2 %, under half the 5 % that makes a pixel shadow.
    assert!(c.rest_unchanged * 5 > c.rest, "{c:?}");
    assert!(c.rest_mean_error < 0.02, "{c:?}");
}
