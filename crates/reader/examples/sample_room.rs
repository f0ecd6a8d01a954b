//! The reader on a full simulator capture of a scene (the bundled sample room): builds a
//! container from the capture's stage probes (mesh and emitter triangles from the scene file,
//! light-source tables from `vertex_samples`), checks it against the held-out probes and
//! renders the first object view against its ground truth. A stand-in for
//! `convert` → `check` until the probe converter is wired.
//!
//! `cargo run --release -p sslf-reader --example sample_room -- SCENE.json CAPTURE_DIR OUT_DIR`
//! (CAPTURE_DIR from `cargo run --release -p sslf-sim --example capture -- SCENE.json DIR`).

use std::path::PathBuf;

use glam::{Mat3, Vec3};
use sslf_container::{Metadata, WriteOptions};
use sslf_io::sidecar::Sidecar;
use sslf_model::image::luminance;
use sslf_model::lights::ProbeView;
use sslf_model::projection::Projection;
use sslf_model::{HdrImage, LightFieldWriter, Pose, ProbeInfo, RadianceTable, vertex_samples};
use sslf_reader::{
    CheckSettings, LightFieldScene, ObjectRequest, PinholeView, Progress, ResolveSettings,
    render_object,
};

fn quiet(_: Progress<'_>) {}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scene_path, capture, out] =
        [0, 1, 2].map(|k| PathBuf::from(args.get(k).cloned().unwrap_or_default()));
    std::fs::create_dir_all(&out)?;
    let (scene, file) = sslf_sim::Scene::load(&scene_path)?;
    let side = Sidecar::read(&capture.join("probes/sidecar.json"))?;
    let proj =
        Projection::from_name(&side.projection).ok_or_else(|| anyhow::anyhow!("projection"))?;
    let mut infos = Vec::new();
    let mut images: Vec<HdrImage> = Vec::new();
    for r in &side.images {
        images.push(sslf_io::hdr::read_hdr_image(
            &capture.join("probes").join(&r.file),
        )?);
        infos.push(ProbeInfo {
            pose: Pose {
                position: Vec3::from_array(r.position),
                rotation: Mat3::from_cols_array(&r.rotation).transpose(),
            },
            projection: proj,
            width: side.width,
            height: side.height,
            missing_cone: side.missing_cone,
        });
    }
    let views: Vec<ProbeView<'_>> = infos
        .iter()
        .zip(&images)
        .map(|(i, img)| ProbeView {
            image: img,
            projection: i.projection,
            pose: i.pose,
            missing_cone: i.missing_cone,
        })
        .collect();
    let mesh = &scene.mesh;
    let mut light = vec![false; mesh.triangles.len()];
    for &t in &scene.emitters.triangles {
        light[t as usize] = true;
    }
    let mut tables = Vec::new();
    for v in sslf_model::light_source_vertices(&mesh.triangles, &scene.emitters.triangles) {
        let (d, r) = vertex_samples(mesh.positions[v as usize], &views, Some(&scene.caster));
        if let Ok(t) = RadianceTable::build_mean_axis(&d, &r) {
            tables.push((v, t));
        }
    }
    let path = out.join("sample.sslf");
    let mut w = LightFieldWriter::create(&path, WriteOptions::default())?;
    w.write_mesh(mesh, &light, None)?;
    let refs: Vec<(u32, &RadianceTable)> = tables.iter().map(|(v, t)| (*v, t)).collect();
    w.write_tables(&refs)?;
    let mut s = w.begin_probes()?;
    for (i, img) in infos.iter().zip(&images) {
        s.push(i, img)?;
    }
    s.finish()?;
    w.commit(&Metadata::default())?;
    println!(
        "container: {} probes {}×{} {}, {} light-source tables",
        infos.len(),
        side.width,
        side.height,
        proj.name(),
        tables.len()
    );

    let lf = LightFieldScene::open(&path)?;
    let settings = CheckSettings {
        out_dir: Some(out.join("check")),
        ..CheckSettings::default()
    };
    let t = std::time::Instant::now();
    let report = sslf_reader::check::check_scene(
        &lf,
        &capture.join("held-out/sidecar.json"),
        &settings,
        &quiet,
    )?;
    print!("{}", report.plan.report());
    print!("{}", report.table());
    println!("check: {:.2} s", t.elapsed().as_secs_f64());

    let Some(view) = file.capture.as_ref().and_then(|c| c.object_views.first()) else {
        return Ok(());
    };
    let obj = sslf_io::scene::load_mesh_ref(
        &sslf_io::scene::SceneFile::resolve(&scene_path, &view.object.path),
        &view.object,
    )?;
    let c = &view.camera;
    let req = ObjectRequest {
        mesh: obj.to_model_mesh(),
        albedo: view.albedo,
        view: PinholeView {
            position: Vec3::from_array(c.position),
            look_at: Vec3::from_array(c.look_at),
            up: Vec3::from_array(c.up),
            vfov_deg: c.vfov_deg,
            width: c.width,
            height: c.height,
        },
        spp: view.spp.unwrap_or(64),
        seed: 1,
        light_samples: 1,
        object_bounces: 2,
        resolve: ResolveSettings::default(),
    };
    let t = std::time::Instant::now();
    let r = render_object(&lf, &req, &quiet)?;
    let secs = t.elapsed().as_secs_f64();
    print!("{}", r.plan.report());
    let odir = capture.join("objects").join(&view.name);
    let tm = sslf_reader::tonemap::ToneMap::auto(&r.composite);
    for (name, img) in [
        ("direct", &r.direct),
        ("indirect", &r.indirect),
        ("both", &r.both),
        ("composite", &r.composite),
    ] {
        sslf_reader::output::write_image_pair(&out, &format!("object_{name}"), img, Some(tm))?;
    }
    let n = r.mask.iter().filter(|m| **m).count() as f64;
    println!(
        "object view {} ({} spp, {secs:.2} s), {n} object pixels: bias of mean luminance, rel RMSE",
        view.name, req.spp
    );
    for (name, ours) in [
        ("direct", &r.direct),
        ("indirect", &r.indirect),
        ("both", &r.both),
    ] {
        let truth = sslf_io::hdr::read_hdr_image(&odir.join(format!("{name}.exr")))?;
        let (mut a, mut b, mut e2) = (0.0f64, 0.0f64, 0.0f64);
        for k in 0..ours.pixels.len() {
            if r.mask[k] {
                let (x, y) = (
                    luminance(ours.pixels[k]) as f64,
                    luminance(truth.pixels[k]) as f64,
                );
                a += x;
                b += y;
                e2 += (x - y) * (x - y);
            }
        }
        println!(
            "  {name:<9} {:+.3}  {:.3}",
            a / b - 1.0,
            (e2 / n).sqrt() / (b / n)
        );
    }
    Ok(())
}
