//! The probe converter's evidence: throughput per stage, peak memory, output size against the
//! input images, and how conversion time and held-out error change with angular table density
//! (probes per table) and storage precision.
//!
//! ```sh
//! cargo bench -p sslf-convert-probes --bench convert                 # the sample capture
//! cargo bench -p sslf-convert-probes --bench convert -- --paper      # + 1 000 probes of 500 × 500
//! cargo bench -p sslf-convert-probes --bench convert -- --paper --probes 200 --size 300
//! ```
//!
//! Each conversion runs in a child process (this binary with `--convert-one`) so that its
//! peak memory (`VmHWM` of /proc/self/status) is its own, not the rendering's.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;
use sslf_convert_probes::check::{HeldOut, light_prediction_error};
use sslf_convert_probes::{ConvertOptions, convert};
use sslf_field::LightField;
use sslf_model::{HdrImage, Pose, Projection, RayCaster};

fn vm_hwm_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(0)
}

fn room() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../samples/room")
}

/// Child mode: convert, print one line `seconds_per_stage... | peak_kib | summary fields`.
fn convert_one(manifest: &Path, out: &Path, stride: u32, half: bool) {
    let options = ConvertOptions {
        table_probe_stride: Some(stride),
        half: Some(half),
        ..ConvertOptions::default()
    };
    match convert(manifest, out, &options, &|_| {}) {
        Ok(s) => {
            let stage = |n: &str| s.stages.iter().find(|x| x.name == n).cloned();
            let rate = |n: &str| stage(n).map_or(0.0, |x| x.items as f64 / x.seconds.max(1e-9));
            let secs = |n: &str| stage(n).map_or(0.0, |x| x.seconds);
            println!(
                "RESULT {} {} {} {} {} {} {} {} {} {} {} {} {} {} {}",
                s.total_seconds(),
                vm_hwm_kib(),
                s.output_bytes,
                s.input_image_bytes,
                s.probes as f64 / (secs("extract") + secs("tables")).max(1e-9),
                rate("extract"),
                rate("tables"),
                // Probes decoded, checked, cast and streamed into the container, in pass 1.
                s.probes as f64 / secs("extract").max(1e-9),
                s.light_triangles.len(),
                s.tables,
                s.samples_stats().1,
                secs("validate") + secs("merge"),
                secs("extract"),
                secs("tables"),
                secs("write"),
            );
        }
        Err(e) => {
            eprintln!("convert failed: {e}");
            std::process::exit(1);
        }
    }
}

struct Row {
    label: String,
    fields: Vec<f64>,
    held_out: Option<(f64, f64)>,
}

fn run_child(manifest: &Path, out: &Path, stride: u32, half: bool) -> Vec<f64> {
    let exe = std::env::current_exe().unwrap();
    let o = Command::new(exe)
        .args([
            "--convert-one",
            manifest.to_str().unwrap(),
            out.to_str().unwrap(),
            &stride.to_string(),
            if half { "half" } else { "f32" },
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    let Some(line) = text.lines().find(|l| l.starts_with("RESULT ")) else {
        panic!(
            "child failed: {}{}",
            text,
            String::from_utf8_lossy(&o.stderr)
        );
    };
    line[7..]
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect()
}

fn print_table(title: &str, rows: &[Row]) {
    println!("\n{title}");
    println!(
        "{:<22} {:>8} {:>22} {:>9} {:>9} {:>8} {:>10} {:>9} {:>9} {:>7} {:>7} {:>8} {:>17}",
        "variant",
        "total s",
        "val/extr/tbl/write s",
        "probes/s",
        "rays/s",
        "segs/s",
        "pass 1 p/s",
        "peak MiB",
        "out MiB",
        "out/in",
        "tables",
        "smp/tbl",
        "held-out bias/RMS"
    );
    for r in rows {
        let f = &r.fields;
        let ho = r.held_out.map_or("-".to_string(), |(b, e)| {
            format!("{:+.1} % / {:.1} %", 100.0 * b, 100.0 * e)
        });
        println!(
            "{:<22} {:>8.2} {:>22} {:>9.1} {:>9.2e} {:>8.2e} {:>10.1} {:>9.1} {:>9.2} {:>7.2} {:>7} {:>8.1} {:>17}",
            r.label,
            f[0],
            format!("{:.2}/{:.2}/{:.2}/{:.2}", f[11], f[12], f[13], f[14]),
            f[4],
            f[5],
            f[6],
            f[7],
            f[1] / 1024.0,
            f[2] / 1048576.0,
            f[2] / f[3].max(1.0),
            f[9],
            f[10],
            ho
        );
    }
}

/// The sample room's capture (the bundled plan without slabs, ILF planes and object views),
/// converted through the bundled `samples/room/manifest.json`.
fn sample(rows: &mut Vec<Row>) {
    let dir = tempfile::tempdir().unwrap();
    let scene_path = room().join("scene.json");
    let (scene, file) = sslf_sim::Scene::load(&scene_path).unwrap();
    let mut spec = file.capture.clone().unwrap();
    spec.slabs.clear();
    spec.ilf_planes.clear();
    spec.object_views.clear();
    let t = Instant::now();
    let settings = sslf_sim::RenderSettings::from_defaults(&file.render);
    sslf_sim::capture(
        &scene,
        &spec,
        &settings,
        &scene_path,
        &dir.path().join("capture"),
        &|_| {},
    )
    .unwrap();
    println!(
        "rendered the sample capture ({} probes {}×{}, {} spp) in {:.1} s",
        spec.groups.iter().map(|g| g.count).sum::<u32>(),
        spec.probes.width,
        spec.probes.height,
        settings.spp,
        t.elapsed().as_secs_f64()
    );
    let mut m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(room().join("manifest.json")).unwrap()).unwrap();
    m["mesh"]["path"] = serde_json::json!(room().join("room.obj").to_str().unwrap());
    // Beside the capture: the manifest names its images relative to itself.
    let manifest = dir.path().join("capture/manifest.json");
    std::fs::write(&manifest, serde_json::to_string(&m).unwrap()).unwrap();

    // Ground truth: emitting triangles, held-out probes.
    let scene_file = sslf_io::scene::load_scene_file(&scene_path).unwrap();
    let mesh_data =
        sslf_io::mesh::load_mesh(&room().join("room.obj"), sslf_io::mesh::UpAxis::Z).unwrap();
    let emissive: Vec<bool> = mesh_data
        .triangle_groups
        .iter()
        .map(|&g| {
            scene_file
                .materials
                .get(&mesh_data.groups[g as usize])
                .is_some_and(|m| m.emission.iter().any(|e| *e > 0.0))
        })
        .collect();
    let images: Vec<HdrImage> = (0..spec.held_out.len())
        .map(|k| {
            sslf_io::hdr::read_hdr_image(
                &dir.path().join(format!("capture/held-out/held_{k:02}.exr")),
            )
            .unwrap()
        })
        .collect();
    let proj = spec.probes.projection;
    let held: Vec<HeldOut> = spec
        .held_out
        .iter()
        .zip(&images)
        .map(|(p, image)| HeldOut {
            pose: Pose::at(Vec3::from_array(*p)),
            projection: proj,
            image,
        })
        .collect();
    for (stride, half) in [(1, false), (2, false), (4, false), (8, false), (1, true)] {
        let out = dir.path().join(format!("s{stride}{half}.sslf"));
        let fields = run_child(&manifest, &out, stride, half);
        let lf = LightField::open(&out).unwrap();
        let e =
            light_prediction_error(&lf.mesh().unwrap(), &lf.tables().unwrap(), &emissive, &held);
        rows.push(Row {
            label: format!(
                "sample stride {stride} {}",
                if half { "f16" } else { "f32" }
            ),
            fields,
            held_out: Some((e.bias, e.rms)),
        });
    }
}

/// A synthetic capture of the paper's size: `n` probes (stages of 20, 5 cm apart, Eq. 2) of
/// `size × size` angular maps (Eq. 1) in the sample room, each seeing the lamp at its true
/// radiance (cast against the mesh) over a smooth background.
fn paper(rows: &mut Vec<Row>, n: usize, size: u32) {
    let dir = tempfile::tempdir().unwrap();
    let mesh_data =
        sslf_io::mesh::load_mesh(&room().join("room.obj"), sslf_io::mesh::UpAxis::Z).unwrap();
    let lamp_group = mesh_data.groups.iter().position(|g| g == "lamp").unwrap() as u32;
    let lamp: Vec<bool> = mesh_data
        .triangle_groups
        .iter()
        .map(|&g| g == lamp_group)
        .collect();
    let caster = RayCaster::new(&mesh_data.positions, &mesh_data.triangles);
    let lamp_centre = Vec3::new(1.5, 1.5, 2.45);
    let groups = n.div_ceil(20);
    let mut stages = Vec::new();
    let t = Instant::now();
    std::fs::create_dir_all(dir.path().join("probes")).unwrap();
    for g in 0..groups {
        // Stages spread over the room on a deterministic pattern, 1 m long, along x or y.
        let fx = (g as f32 * 0.618_034).fract();
        let fy = (g as f32 * 0.381_966 + 0.25).fract();
        let z = 0.3 + 1.6 * (g as f32 * 0.754_878).fract();
        let along_x = g % 2 == 0;
        let start = if along_x {
            Vec3::new(0.3 + 2.6 * fx, 0.3 + 2.4 * fy, z)
        } else {
            Vec3::new(0.3 + 3.4 * fx, 0.3 + 1.6 * fy, z)
        };
        let end = start + if along_x { Vec3::X } else { Vec3::Y };
        let count = (n - g * 20).min(20) as u32;
        stages.push(serde_json::json!({
            "name": format!("g{g:02}"), "start": start.to_array(), "end": end.to_array(),
            "count": count, "images": format!("probes/g{g:02}_{{k:02}}.exr"),
        }));
        let positions = sslf_model::stage_positions(start, end, count);
        positions.par_iter().enumerate().for_each(|(k, &p)| {
            let mut img = HdrImage::new(size, size);
            let to_lamp = (lamp_centre - p).normalize();
            for j in 0..size {
                for i in 0..size {
                    let Some(d) = Projection::AngularMap.pixel_dir(i, j, size, size) else {
                        continue;
                    };
                    // A dim room (0.15–0.20, brighter upwards) and the lamp at 12.
                    let mut v = 0.15 + 0.04 * (0.5 + 0.5 * d.z) + 0.01 * (0.5 + 0.5 * d.x);
                    if d.dot(to_lamp) > 0.8 {
                        if let Some(h) = caster.closest_hit(p, d, 100.0) {
                            if lamp[h.triangle as usize] {
                                v = 12.0;
                            }
                        }
                    }
                    img.set(i, j, [v, v * 0.92, v * 0.8]);
                }
            }
            sslf_io::hdr::write_exr_image(
                &dir.path().join(format!("probes/g{g:02}_{k:02}.exr")),
                &img,
            )
            .unwrap();
        });
    }
    println!(
        "synthesized {n} probes of {size}×{size} (angular map) in {:.1} s",
        t.elapsed().as_secs_f64()
    );
    let manifest = dir.path().join("manifest.json");
    let m = serde_json::json!({
        "format": "sslf-capture-manifest", "version": 1, "units": "m",
        "mesh": {"path": room().join("room.obj").to_str().unwrap()},
        "image": {"projection": "angular-map", "width": size, "height": size},
        "stages": stages,
    });
    std::fs::write(&manifest, serde_json::to_string(&m).unwrap()).unwrap();
    for (stride, half) in [(1, false), (1, true), (4, false)] {
        let out = dir.path().join(format!("p{stride}{half}.sslf"));
        let fields = run_child(&manifest, &out, stride, half);
        rows.push(Row {
            label: format!(
                "paper {n}×{size}² s{stride} {}",
                if half { "f16" } else { "f32" }
            ),
            fields,
            held_out: None,
        });
        std::fs::remove_file(&out).ok();
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("--convert-one") {
        convert_one(
            Path::new(&args[2]),
            Path::new(&args[3]),
            args[4].parse().unwrap(),
            args[5] == "half",
        );
        return;
    }
    let flag = |f: &str| args.iter().any(|a| a == f);
    let value = |f: &str, d: usize| {
        args.iter()
            .position(|a| a == f)
            .and_then(|i| args.get(i + 1))
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    println!(
        "probe converter bench on {} threads",
        rayon::current_num_threads()
    );
    let mut rows = Vec::new();
    sample(&mut rows);
    if flag("--paper") {
        paper(
            &mut rows,
            value("--probes", 1000),
            value("--size", 500) as u32,
        );
    }
    print_table(
        "val/extr/tbl/write: seconds of validate+merge, pass 1 (decode, Otsu, cast, stream probes \
         into the container, kd-tree), pass 2 (vertex samples, tables), write (mesh, tables, \
         commit); probes/s: probes over the two passes; rays/s: bright-pixel rays of the \
         extraction; segs/s: vertex–probe samples; pass 1 p/s: probes through pass 1; peak: the converting process's VmHWM; out/in: container bytes over input \
         image bytes; held-out: the tables' prediction of the held-out probes' lamp pixels",
        &rows,
    );
}
