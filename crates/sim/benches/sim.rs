//! Render time against error on the sample room, for samples per pixel and bounce count,
//! plus the cost of forcing on effects a closed room does not need.
//!
//! `cargo bench -p sslf-sim` (quick: a 32 × 16 probe); `SSLF_BENCH_FULL=1 cargo bench -p
//! sslf-sim` also renders the sample's whole capture into a temporary folder and times it.
//! `cargo bench -p sslf-sim --bench sim -- --peers` renders the closed box's panorama beside
//! Mitsuba 3 instead, at equal error against a converged reference (`support/mitsuba.rs`; run
//! by `python3` or the interpreter `SSLF_PYTHON` names, with `pip install mitsuba==3.9.1
//! numpy` and Debian's `libllvm19` for its LLVM variant).

#[path = "support/mitsuba.rs"]
mod mitsuba;

use std::path::Path;
use std::time::Instant;

use glam::{Mat3, Vec3};
use sslf_model::projection::Projection;
use sslf_model::{HdrImage, Pose};
use sslf_sim::camera::ProbeCamera;
use sslf_sim::render::render;
use sslf_sim::{EffectOverrides, RenderSettings, Scene, analyse};

fn rmse(a: &HdrImage, b: &HdrImage) -> f64 {
    let s: f64 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .flat_map(|(p, q)| (0..3).map(move |c| (p[c] as f64 - q[c] as f64).powi(2)))
        .sum();
    (s / (3 * a.pixels.len()) as f64).sqrt()
}

fn main() {
    // `cargo bench` passes `--bench`; `--peers` is the only argument read.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scene_path = root.join("samples/room/scene.json");
    let (scene, file) = Scene::load(&scene_path).expect("sample scene");
    let settings = RenderSettings::from_defaults(&file.render);
    if std::env::args().any(|a| a == "--peers") {
        mitsuba::run(closed_box(), &settings);
        return;
    }
    let p = Vec3::new(2.2, 2.2, 0.35);
    let cam = ProbeCamera {
        pose: Pose {
            position: p,
            rotation: Mat3::IDENTITY,
        },
        projection: Projection::LatLong,
        width: 32,
        height: 16,
        missing_cone: 0.0,
    };
    let plan = analyse(&scene, &settings, &[p]);
    print!("{}", plan.report());
    let ref_spp = 1024;
    let t = Instant::now();
    let reference = render(&scene, &plan, &cam, ref_spp, 12345, 1).total;
    println!(
        "reference: {ref_spp} spp, {} bounces, {:.2} s ({} threads)\n",
        plan.bounces,
        t.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    );
    println!("| spp | bounces | time (ms) | RMSE vs reference | noise estimate |");
    println!("|----:|--------:|----------:|------------------:|---------------:|");
    for spp in [4u32, 16, 17, 64] {
        let all = [1u32, 2, 4, plan.bounces];
        // 17 spp (not a square: no stratification) only at the planned bounce count.
        let counts: &[u32] = if spp == 17 { &all[3..] } else { &all };
        for &bounces in counts {
            let s = RenderSettings {
                overrides: EffectOverrides {
                    bounces: Some(bounces),
                    ..Default::default()
                },
                ..settings
            };
            let pl = analyse(&scene, &s, &[p]);
            let t = Instant::now();
            let r = render(&scene, &pl, &cam, spp, 1, 1);
            let ms = t.elapsed().as_secs_f64() * 1e3;
            println!(
                "| {spp} | {bounces} | {ms:.1} | {:.4} | {:.4} |",
                rmse(&r.total, &reference),
                r.noise_rms
            );
        }
    }

    // Forcing the sun and the sky on inside a closed room: same image, more time.
    let closed = closed_room();
    let c = Vec3::splat(1.0);
    let cam = ProbeCamera {
        pose: Pose::at(c),
        ..cam
    };
    let base = analyse(&closed, &settings, &[c]);
    let forced = analyse(
        &closed,
        &RenderSettings {
            overrides: EffectOverrides {
                sun: Some(true),
                environment: Some(true),
                ..Default::default()
            },
            ..settings
        },
        &[c],
    );
    println!("\n| closed room, 64 spp | time (ms) | identical |");
    println!("|---|---:|---|");
    let t = Instant::now();
    let a = render(&closed, &base, &cam, 64, 1, 1);
    let ta = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    let b = render(&closed, &forced, &cam, 64, 1, 1);
    let tb = t.elapsed().as_secs_f64() * 1e3;
    println!("| planned (sun, sky off) | {ta:.1} | - |");
    println!(
        "| sun and sky forced on | {tb:.1} | {} |",
        a.total == b.total
    );

    if std::env::var_os("SSLF_BENCH_FULL").is_some() {
        let dir = tempfile::tempdir().expect("temp dir");
        let t = Instant::now();
        let s =
            sslf_sim::capture_scene_file(&scene_path, dir.path(), None, &|_| {}).expect("capture");
        println!(
            "\nfull sample capture: {} images in {:.2} s ({} threads)",
            s.images,
            t.elapsed().as_secs_f64(),
            rayon::current_num_threads()
        );
    }
}

/// A closed 2 m box with a lamp, a sun and a sky outside.
fn closed_room() -> Scene {
    use sslf_io::scene::{Environment, Sun};
    let mut sky = HdrImage::new(8, 4);
    sky.pixels.iter_mut().for_each(|p| *p = [1.0; 3]);
    let env = sslf_sim::scene::EnvLight::new(
        sky,
        &Environment {
            path: String::new(),
            projection: sslf_model::Projection::LatLong,
            scale: 1.0,
            rotate_z_deg: 0.0,
            clamp: None,
        },
    );
    let sun = sslf_sim::scene::SunLight::new(&Sun {
        direction: [0.3, 0.2, 0.9],
        radiance: [5e4; 3],
        angular_radius: 0.01,
    });
    Scene::new(closed_box(), Some(sun), Some(env), "m").expect("scene")
}

/// The closed room's geometry: a 2 m box of grey walls (albedo 0.6, faces inward) and a
/// 0.4 m square lamp of radiance 4 facing down 0.1 m under the ceiling.
fn closed_box() -> sslf_io::scene::SceneGeometry {
    use sslf_io::mesh::MeshSoup;
    use sslf_io::scene::{Material, SceneGeometry};
    let mut mesh = MeshSoup {
        groups: vec!["all".into()],
        ..Default::default()
    };
    let mut tri_mat = Vec::new();
    let mut quad = |m: u32, q: [Vec3; 4]| {
        let base = mesh.positions.len() as u32;
        mesh.positions.extend(q);
        for t in [[0, 1, 2], [0, 2, 3]] {
            mesh.triangles.push(t.map(|k| base + k));
            mesh.triangle_groups.push(0);
            tri_mat.push(m);
        }
    };
    let (lo, hi) = (Vec3::ZERO, Vec3::splat(2.0));
    let c = |x: bool, y: bool, z: bool| {
        Vec3::new(
            if x { hi.x } else { lo.x },
            if y { hi.y } else { lo.y },
            if z { hi.z } else { lo.z },
        )
    };
    // Inward-facing faces.
    for [a, b, cc, d] in [
        [
            c(false, false, false),
            c(true, false, false),
            c(true, true, false),
            c(false, true, false),
        ],
        [
            c(false, false, true),
            c(false, true, true),
            c(true, true, true),
            c(true, false, true),
        ],
        [
            c(false, false, false),
            c(false, false, true),
            c(true, false, true),
            c(true, false, false),
        ],
        [
            c(true, true, false),
            c(true, true, true),
            c(false, true, true),
            c(false, true, false),
        ],
        [
            c(false, true, false),
            c(false, true, true),
            c(false, false, true),
            c(false, false, false),
        ],
        [
            c(true, false, false),
            c(true, false, true),
            c(true, true, true),
            c(true, true, false),
        ],
    ] {
        quad(0, [a, b, cc, d]);
    }
    quad(
        1,
        [
            Vec3::new(0.8, 0.8, 1.9),
            Vec3::new(0.8, 1.2, 1.9),
            Vec3::new(1.2, 1.2, 1.9),
            Vec3::new(1.2, 0.8, 1.9),
        ],
    );
    SceneGeometry {
        mesh,
        materials: vec![
            Material {
                albedo: [0.6; 3],
                emission: [0.0; 3],
            },
            Material {
                albedo: [0.0; 3],
                emission: [4.0; 3],
            },
        ],
        material_names: vec!["wall".into(), "lamp".into()],
        triangle_materials: tri_mat,
    }
}
