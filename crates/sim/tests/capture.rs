//! A small capture end to end: files, sidecars, Eq. 2 positions, brackets through the
//! response curve, and the bundled sample scene file.

mod common;

use common::sample_scene_path;
use sslf_io::scene::CaptureSpec;
use sslf_io::sidecar::{OutputKind, Sidecar};
use sslf_sim::{RenderSettings, Scene, capture};

/// The sample's capture plan shrunk: 2 groups of 3 probes at 8×4 (the second turned 90°),
/// 2 held-out, one bracketed
/// probe, a 2×1 slab of 4×4, a 2×1 ILF plane, a 12×9 object view; 4 spp.
fn small_capture() -> (Scene, CaptureSpec, RenderSettings, std::path::PathBuf) {
    let path = sample_scene_path();
    let (scene, file) = Scene::load(&path).unwrap();
    let mut spec = file.capture.clone().unwrap();
    spec.probes.width = 8;
    spec.probes.height = 4;
    spec.groups.truncate(2);
    for g in &mut spec.groups {
        g.count = 3;
    }
    spec.groups[1].yaw_deg = 90.0;
    spec.held_out.truncate(2);
    let b = spec.brackets.as_mut().unwrap();
    b.probes = vec![format!("{}:1", spec.groups[0].name)];
    spec.slabs[0].n_u = 2;
    spec.slabs[0].n_v = 1;
    spec.slabs[0].width = 4;
    spec.slabs[0].height = 4;
    spec.ilf_planes[0].n_u = 2;
    spec.ilf_planes[0].n_v = 1;
    spec.ilf_planes[0].probe.width = 8;
    spec.ilf_planes[0].probe.height = 4;
    for v in &mut spec.object_views {
        v.camera.width = 12;
        v.camera.height = 9;
        v.spp = Some(4);
    }
    let settings = RenderSettings {
        spp: 4,
        ..RenderSettings::from_defaults(&file.render)
    };
    (scene, spec, settings, path)
}

#[test]
fn small_capture_writes_every_set_with_sidecars() {
    let (scene, spec, settings, path) = small_capture();
    let dir = tempfile::tempdir().unwrap();
    let lines = std::sync::Mutex::new(Vec::new());
    let summary = capture(&scene, &spec, &settings, &path, dir.path(), &|p| {
        if let sslf_sim::Progress::Message(m) = p {
            lines.lock().unwrap().push(m.to_string());
        }
    })
    .unwrap();
    // 6 + 2 probes, 8 bracket exposures, 2 slab views, 2 ILF probes, 4 images of each of
    // the two object views (direct, indirect, both, plate).
    assert_eq!(summary.images, 6 + 2 + 8 + 2 + 2 + 2 * 4);
    assert_eq!(summary.sidecars.len(), 7);
    assert!(
        lines.lock().unwrap()[0].starts_with("effects:"),
        "the plan is printed first"
    );

    let probes = Sidecar::read(&dir.path().join("probes/sidecar.json")).unwrap();
    assert_eq!(probes.kind, OutputKind::Probes);
    assert_eq!(probes.images.len(), 6);
    assert_eq!(
        (probes.width, probes.height, probes.projection.name()),
        (8, 4, "lat-long")
    );
    // Eq. 2 with n = 3: P_k = P_s + k/3 (P_e − P_s).
    let g = &spec.groups[0];
    for (k, im) in probes.images.iter().take(3).enumerate() {
        for c in 0..3 {
            let want = g.start[c] + (k as f32 / 3.0) * (g.end[c] - g.start[c]);
            assert!((im.position[c] - want).abs() < 1e-6);
        }
        assert!(im.noise_rms > 0.0 && im.noise_rms.is_finite());
        assert!(dir.path().join("probes").join(&im.file).exists());
    }
    // Group 1 is turned 90° about +Z: its probes' +X looks along world +Y.
    let turned = probes.images[3].pose();
    assert!((turned.dir_to_world(glam::Vec3::X) - glam::Vec3::Y).length() < 1e-6);
    let held = Sidecar::read(&dir.path().join("held-out/sidecar.json")).unwrap();
    assert_eq!(held.kind, OutputKind::HeldOutProbes);
    assert_eq!(held.images[1].position, spec.held_out[1]);

    // Brackets follow z = round(255 · min(1, gain·t·L)^(1/γ)) of the stored HDR probe.
    let br = Sidecar::read(&dir.path().join("brackets/sidecar.json")).unwrap();
    assert_eq!(br.images.len(), 8);
    let src = &br.images[3];
    let hdr = sslf_io::hdr::read_exr(
        &dir.path()
            .join("brackets")
            .join(src.source.as_ref().unwrap()),
    )
    .unwrap();
    let (_, _, ldr) = sslf_io::ldr::read_ppm(&dir.path().join("brackets").join(&src.file)).unwrap();
    let resp = br.response.unwrap();
    let t = src.exposure_time.unwrap();
    for (h, l) in hdr.2.iter().zip(&ldr) {
        for c in 0..3 {
            let z = (255.0 * (resp.gain * t * h[c]).min(1.0).powf(1.0 / resp.gamma)).round() as u8;
            assert_eq!(z, l[c]);
        }
    }

    let slab = Sidecar::read(&dir.path().join("slabs/table-west/sidecar.json")).unwrap();
    assert_eq!(slab.images.len(), 2);
    assert!(slab.slab.is_some());
    let ilf = Sidecar::read(&dir.path().join("ilf/over-table/sidecar.json")).unwrap();
    assert_eq!(ilf.images[1].grid, Some([1, 0]));
    let obj = Sidecar::read(&dir.path().join("objects/bunny/sidecar.json")).unwrap();
    assert_eq!(obj.images.len(), 4);
    // The sidecar records the object's material: the glossy view's lobe, none for the other.
    assert_eq!(obj.objects[0].glossy, None);
    // The bunny view's spheres beside the bunny: a mirror, then a grey ball.
    assert_eq!(obj.objects.len(), 3);
    assert_eq!(obj.objects[1].mirror, Some([0.9; 3]));
    assert_eq!(
        (obj.objects[2].mirror, obj.objects[2].albedo),
        (None, [0.5; 3])
    );
    let glossy = Sidecar::read(&dir.path().join("objects/glossy-bunny/sidecar.json")).unwrap();
    let lobe = glossy.objects[0].glossy.unwrap();
    assert_eq!((lobe.roughness, lobe.specular), (0.3, [0.8, 0.75, 0.7]));
    // direct + indirect = both, pixel by pixel (same samples), on the object and beside it;
    // black elsewhere.
    let rd = |n: &str| {
        sslf_io::hdr::read_exr(&dir.path().join("objects/bunny").join(n))
            .unwrap()
            .2
    };
    let (d, i, both) = (rd("direct.exr"), rd("indirect.exr"), rd("both.exr"));
    let mask = std::fs::read(dir.path().join("objects/bunny/mask.pgm")).unwrap();
    let m = &mask[mask.len() - 12 * 9..];
    let near = |k: usize| {
        let (x, y) = ((k % 12) as i64, (k / 12) as i64);
        (-1..=1).any(|dy| {
            (-1..=1).any(|dx| {
                let (a, b) = (x + dx, y + dy);
                (0..12).contains(&a) && (0..9).contains(&b) && m[(b * 12 + a) as usize] == 255
            })
        })
    };
    let (mut on, mut off) = (0, 0);
    for k in 0..both.len() {
        if near(k) {
            on += 1;
            for c in 0..3 {
                assert!((d[k][c] + i[k][c] - both[k][c]).abs() <= 1e-5 * both[k][c].abs().max(1.0));
            }
        } else {
            off += 1;
            assert_eq!(
                (d[k], i[k]),
                ([0.0; 3], [0.0; 3]),
                "pixel {k} off the object"
            );
        }
    }
    assert!(
        on > 0 && off > 0,
        "{on} pixels near the object, {off} off it"
    );
    assert!(
        mask.iter().rev().take(12 * 9).any(|&m| m == 255),
        "the bunny is in view"
    );
    // The plate: the same camera and random streams without the bunny. On the bunny it
    // differs; where no path of a pixel met the bunny it is the same to the bit.
    let plate = rd("plate.exr");
    // The PGM's last 12 × 9 bytes are its pixels.
    let on_bunny = &mask[mask.len() - 12 * 9..];
    let same = (0..both.len()).filter(|&k| plate[k] == both[k]).count();
    assert!(
        (0..both.len()).all(|k| on_bunny[k] == 0 || plate[k] != both[k]),
        "the plate shows the bunny"
    );
    assert!(same > 0, "no pixel of the plate is the truth's");
}

#[test]
fn sample_scene_file_loads_and_validates() {
    let (scene, file) = Scene::load(&sample_scene_path()).unwrap();
    let spec = file.capture.unwrap();
    assert_eq!(spec.groups.len(), 9);
    // Eight stages 1 m long, 20 probes 5 cm apart; then the window's 4 probes, 30 cm apart
    // (samples/README.md).
    let (stages, window) = spec.groups.split_at(8);
    assert!(stages.iter().all(|g| g.count == 20));
    assert_eq!((window[0].name.as_str(), window[0].count), ("window", 4));
    for g in stages {
        let len: f32 = (0..3)
            .map(|c| (g.end[c] - g.start[c]).powi(2))
            .sum::<f32>()
            .sqrt();
        assert!((len - 1.0).abs() < 1e-5, "{}: {len}", g.name);
    }
    assert_eq!(spec.held_out.len(), 16);
    assert_eq!(scene.emitters.triangles.len(), 2);
    assert!(scene.sun.is_some() && scene.environment.is_some());
}

/// The sample's sky is rotated so that the sun painted into it lies where the scene's sun is:
/// checks the lat-long orientation (Blender's convention = conventions.md's) and the sign of
/// `rotate_z_deg` on the map's brightest pixel.
#[test]
fn sample_sky_sun_lines_up_with_the_scene_sun() {
    let path = sample_scene_path();
    let file = sslf_io::scene::load_scene_file(&path).unwrap();
    let env = file.environment.as_ref().unwrap();
    let img = sslf_io::hdr::read_hdr_image(&sslf_io::scene::SceneFile::resolve(&path, &env.path))
        .unwrap();
    let (k, _) =
        img.pixels.iter().enumerate().fold(
            (0, f32::MIN),
            |b, (k, p)| if p[1] > b.1 { (k, p[1]) } else { b },
        );
    let (i, j) = (k as u32 % img.width, k as u32 / img.width);
    let d_map = sslf_model::Projection::LatLong
        .pixel_dir(i, j, img.width, img.height)
        .unwrap();
    let d_world = glam::Mat3::from_rotation_z(env.rotate_z_deg.to_radians()) * d_map;
    let sun = glam::Vec3::from_array(file.sun.unwrap().direction).normalize();
    let angle = d_world.dot(sun).clamp(-1.0, 1.0).acos().to_degrees();
    // One pixel of a 1024 × 512 map is 0.35°.
    assert!(
        angle < 0.5,
        "painted sun {angle}° away from the scene's sun"
    );
}

/// In the sample room the sun patch is where the window puts it: a floor point whose ray to
/// the sun passes through the window opening (and clear of the table) gets the disc's full
/// irradiance π sin²r · L · cos θs, one whose ray meets the wall above it gets none.
#[test]
fn sample_room_sun_patch_is_where_the_window_puts_it() {
    use glam::Vec3;
    use sslf_sim::EffectOverrides;
    let (scene, file) = Scene::load(&sample_scene_path()).unwrap();
    let only_sun = RenderSettings {
        overrides: EffectOverrides {
            area_lights: Some(false),
            environment: Some(false),
            ..Default::default()
        },
        ..RenderSettings::from_defaults(&file.render)
    };
    let plan = sslf_sim::analyse(&scene, &only_sun, &[Vec3::new(2.0, 1.5, 1.0)]);
    let sun = scene.sun.unwrap();
    let exact = std::f32::consts::PI * sun.radius.sin().powi(2) * sun.radiance.x * sun.dir.z;
    // (2.75, 2.3, 0) → towards the sun, x = 4 is reached at z = 1.46, y = 1.85: inside the
    // window (y 1.0–2.2, z 0.9–2.0); at the table-top height it is at y = 2.07, past the table.
    let lit =
        sslf_sim::render::irradiance(&scene, &plan, Vec3::new(2.75, 2.3, 0.0), Vec3::Z, 2000, 1);
    // Cone sampling of a 0.27° disc: cos θ varies by < 0.01 % across it.
    assert!(
        (lit.x - exact).abs() / exact < 1e-3,
        "lit {} vs {exact}",
        lit.x
    );
    // (1.5, 2.3, 0) → x = 4 at z = 2.91: above the window.
    let dark =
        sslf_sim::render::irradiance(&scene, &plan, Vec3::new(1.5, 2.3, 0.0), Vec3::Z, 2000, 1);
    assert_eq!(dark, Vec3::ZERO);
}

/// The same seed gives the same bytes in every file, on 1 and on 2 threads.
#[test]
fn capture_files_are_identical_across_thread_counts() {
    let (scene, spec, settings, path) = small_capture();
    let run = |threads: usize| {
        let dir = tempfile::tempdir().unwrap();
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| capture(&scene, &spec, &settings, &path, dir.path(), &|_| {}))
            .unwrap();
        let mut files = Vec::new();
        let mut stack = vec![dir.path().to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else {
                    let rel = p.strip_prefix(dir.path()).unwrap().to_path_buf();
                    files.push((rel, std::fs::read(&p).unwrap()));
                }
            }
        }
        files.sort();
        files
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(
        one.len(),
        6 + 2 + 8 + 2 + 2 + 2 * (4 + 1) + 7,
        "images, mask and sidecars"
    );
    for ((pa, a), (pb, b)) in one.iter().zip(&two) {
        assert_eq!(pa, pb);
        assert!(a == b, "{} differs between 1 and 2 threads", pa.display());
    }
}
