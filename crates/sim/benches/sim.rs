//! Render time against error on the sample room, for samples per pixel and bounce count,
//! plus the cost of forcing on effects a closed room does not need.
//!
//! `cargo bench -p sslf-sim` (quick: a 32 × 16 probe); `SSLF_BENCH_FULL=1 cargo bench -p
//! sslf-sim` also renders the sample's whole capture into a temporary folder and times it.
//! `cargo bench -p sslf-sim --bench sim -- --peers` renders the closed box's panorama beside
//! Mitsuba 3 instead, at equal error against a converged reference (`support/mitsuba.rs`; run
//! by `python3` or the interpreter `SSLF_PYTHON` names, with `pip install mitsuba==3.9.1
//! numpy` and Debian's `libllvm19` for its LLVM variant).

#[path = "../tests/common/mod.rs"]
mod common;
#[path = "support/mitsuba.rs"]
mod mitsuba;

use std::path::Path;
use std::time::Instant;

use glam::{Mat3, Vec3};
use sslf_model::Pose;
use sslf_model::projection::Projection;
use sslf_sim::camera::ProbeCamera;
use sslf_sim::render::render;
use sslf_sim::{EffectOverrides, RenderSettings, Scene, analyse};

fn main() {
    // `cargo bench` passes `--bench`; `--peers` is the only argument read.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scene_path = root.join("samples/room/scene.json");
    let (scene, file) = Scene::load(&scene_path).expect("sample scene");
    let settings = RenderSettings::from_defaults(&file.render);
    if std::env::args().any(|a| a == "--peers") {
        mitsuba::run(common::closed_box(), &settings);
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
                common::rmse(&r.total, &reference),
                r.noise_rms
            );
        }
    }

    // Forcing the sun and the sky on inside a closed room: same image, more time.
    let closed = common::closed_box_with_sun_and_sky();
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
