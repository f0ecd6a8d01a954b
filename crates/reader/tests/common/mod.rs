//! Small test captures: the sample room rendered by the simulator at low resolution, and a
//! `.sslf` container built from it with `LightFieldWriter` (mesh, emitter-triangle tables from
//! `LightReader::point_samples` + `build_mean_axis`, probes, kd-tree), until the probe converter lands.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use glam::Vec3;
use sslf_container::{Metadata, WriteOptions};
use sslf_field::{LightFieldWriter, ProbeInfo};
use sslf_model::lights::ProbeView;
use sslf_model::projection::Projection;
use sslf_model::{HdrImage, LightGroups, LightReader, Pose, RadianceTable};
use sslf_sim::camera::ProbeCamera;
use sslf_sim::render::{Rendered, key_of, render};
use sslf_sim::scene::{EnvLight, SunLight};
use sslf_sim::{EffectOverrides, EffectPlan, RenderSettings, Scene, analyse};

/// The sample room's scene file.
pub fn scene_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../samples/room/scene.json")
}

/// The sample room; `daylight` keeps its sun and sky, `lamp_grid` > 1 splits each lamp
/// triangle into `lamp_grid²` (a denser reconstruction of the light: vertex tables on its
/// border see the lamp's edge, interior ones its full radiance).
pub fn room(daylight: bool, lamp_grid: u32) -> Scene {
    let path = scene_path();
    let file = sslf_io::scene::load_scene_file(&path).unwrap();
    let mut geo = file.load_geometry(&path).unwrap();
    if lamp_grid > 1 {
        let lamp = geo.material_names.iter().position(|n| n == "lamp").unwrap() as u32;
        let old = std::mem::take(&mut geo.mesh.triangles);
        let old_groups = std::mem::take(&mut geo.mesh.triangle_groups);
        let old_mats = std::mem::take(&mut geo.triangle_materials);
        let m = lamp_grid;
        for ((tri, g), mat) in old.into_iter().zip(old_groups).zip(old_mats) {
            if mat != lamp {
                geo.mesh.triangles.push(tri);
                geo.mesh.triangle_groups.push(g);
                geo.triangle_materials.push(mat);
                continue;
            }
            let [a, b, c] = tri.map(|v| geo.mesh.positions[v as usize]);
            let base = geo.mesh.positions.len() as u32;
            let mut id = std::collections::HashMap::new();
            for i in 0..=m {
                for j in 0..=(m - i) {
                    let p = a + (b - a) * (i as f32 / m as f32) + (c - a) * (j as f32 / m as f32);
                    id.insert((i, j), base + id.len() as u32);
                    geo.mesh.positions.push(p);
                }
            }
            let mut push = |t: [u32; 3]| {
                geo.mesh.triangles.push(t);
                geo.mesh.triangle_groups.push(g);
                geo.triangle_materials.push(mat);
            };
            for i in 0..m {
                for j in 0..(m - i) {
                    push([id[&(i, j)], id[&(i + 1, j)], id[&(i, j + 1)]]);
                    if i + j + 1 < m {
                        push([id[&(i + 1, j)], id[&(i + 1, j + 1)], id[&(i, j + 1)]]);
                    }
                }
            }
        }
    }
    let (sun, env) = if daylight {
        let e = file.environment.as_ref().unwrap();
        let img = sslf_io::hdr::read_hdr_image(&sslf_io::scene::SceneFile::resolve(&path, &e.path))
            .unwrap();
        (
            file.sun.as_ref().map(SunLight::new),
            Some(EnvLight::new(img, e)),
        )
    } else {
        (None, None)
    };
    Scene::new(geo, sun, env, &file.units).unwrap()
}

/// Simulator settings of the test captures: `bounces` reflections at most.
pub fn settings(spp: u32, bounces: u32) -> RenderSettings {
    RenderSettings {
        spp,
        seed: 7,
        tolerance: 0.15,
        max_bounces: bounces,
        overrides: EffectOverrides::default(),
    }
}

/// The simulator's plan for cameras at `at`.
pub fn plan(scene: &Scene, s: &RenderSettings, at: &[Vec3]) -> EffectPlan {
    analyse(scene, s, at)
}

/// A lat-long probe (identity rotation, no missing cone) rendered by the simulator.
pub fn probe(
    scene: &Scene,
    plan: &EffectPlan,
    s: &RenderSettings,
    pos: Vec3,
    w: u32,
    h: u32,
) -> Rendered {
    let cam = ProbeCamera {
        pose: Pose::at(pos),
        projection: Projection::LatLong,
        width: w,
        height: h,
        missing_cone: 0.0,
    };
    let key = key_of(&format!("test/{:.4}/{:.4}/{:.4}", pos.x, pos.y, pos.z));
    render(scene, plan, &cam, s.spp, s.seed, key)
}

/// Writes a container at `path` from the scene's mesh, its emitter triangles as light
/// sources (tables from the probes), and the probes.
pub fn write_container(path: &Path, scene: &Scene, probes: &[(Vec3, HdrImage)]) {
    let mesh = &scene.mesh;
    let mut light = vec![false; mesh.triangles.len()];
    for &t in &scene.emitters.triangles {
        light[t as usize] = true;
    }
    let views: Vec<ProbeView<'_>> = probes
        .iter()
        .map(|(p, img)| ProbeView {
            image: img,
            projection: Projection::LatLong,
            pose: Pose::at(*p),
            missing_cone: 0.0,
        })
        .collect();
    let verts = sslf_model::light_source_vertices(&mesh.triangles, &scene.emitters.triangles);
    let mut tables: Vec<(u32, RadianceTable)> = Vec::new();
    let groups = LightGroups::new(mesh, &scene.emitters.triangles, |_, _| true);
    let reader = LightReader {
        mesh,
        caster: &scene.caster,
        groups: &groups,
    };
    for v in verts {
        let (d, r) = reader.point_samples(mesh.positions[v as usize], &views);
        if let Ok(t) = RadianceTable::build_mean_axis(&d, &r) {
            tables.push((v, t));
        }
    }
    let mut w = LightFieldWriter::create(path, WriteOptions::default()).unwrap();
    w.write_mesh(mesh, &light, None).unwrap();
    let refs: Vec<(u32, &RadianceTable)> = tables.iter().map(|(v, t)| (*v, t)).collect();
    w.write_tables(&refs).unwrap();
    let mut s = w.begin_probes().unwrap();
    for (p, img) in probes {
        let info = ProbeInfo {
            pose: Pose::at(*p),
            projection: Projection::LatLong,
            width: img.width,
            height: img.height,
            missing_cone: 0.0,
        };
        s.push(&info, img).unwrap();
    }
    s.finish().unwrap();
    w.commit(&Metadata::default()).unwrap();
}

/// Points of an `n` grid over the box `[lo, hi]`, cell centres.
pub fn grid(lo: Vec3, hi: Vec3, n: [u32; 3]) -> Vec<Vec3> {
    let mut out = Vec::new();
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let f = Vec3::new(
                    (i as f32 + 0.5) / n[0] as f32,
                    (j as f32 + 0.5) / n[1] as f32,
                    (k as f32 + 0.5) / n[2] as f32,
                );
                out.push(lo + (hi - lo) * f);
            }
        }
    }
    out
}

/// The probe positions of the object tests: a 4 × 3 × 3 grid over the room and a 2 × 2 × 2
/// grid around the bunny's place on the floor.
pub fn object_test_positions() -> Vec<Vec3> {
    let mut pos = grid(
        Vec3::new(0.2, 0.2, 0.2),
        Vec3::new(3.8, 2.8, 2.3),
        [4, 3, 3],
    );
    pos.extend(grid(
        Vec3::new(1.6, 1.9, 0.1),
        Vec3::new(2.6, 2.9, 0.8),
        [2, 2, 2],
    ));
    pos
}

/// Renders `w × w/2` lat-long probes at `pos` with settings `s` and writes them, with the
/// scene's mesh and emitter tables, into a container at `path`.
pub fn capture_container(scene: &Scene, s: &RenderSettings, pos: &[Vec3], w: u32, path: &Path) {
    let plan = plan(scene, s, pos);
    let probes: Vec<_> = pos
        .iter()
        .map(|p| (*p, probe(scene, &plan, s, *p, w, w / 2).total))
        .collect();
    write_container(path, scene, &probes);
}

/// The sample scene file's first object view's bunny (its first object, without the spheres
/// beside it), at the tests' 96 × 72 (the sample's view is 480 × 360, 25 times the work; the
/// same camera and field of view).
pub fn bunny() -> sslf_reader::SceneObjectView {
    let mut v = sslf_reader::SceneObjectView::load(&scene_path(), None).unwrap();
    (v.view.width, v.view.height) = (96, 72);
    v.objects.truncate(1);
    v
}

/// The simulator's ground truth of `view` in `scene` (the object added), at `spp` samples per
/// pixel and up to `bounces` reflections.
pub fn object_truth(
    scene: &Scene,
    view: &sslf_reader::SceneObjectView,
    spp: u32,
    bounces: u32,
) -> Rendered {
    object_truth_and_plate(scene, view, spp, bounces, false).0
}

/// [`object_truth`], and with `plate` also the plate: the same camera and random streams in
/// the room without the object, as the simulator's object views render it.
pub fn object_truth_and_plate(
    scene: &Scene,
    view: &sslf_reader::SceneObjectView,
    spp: u32,
    bounces: u32,
    plate: bool,
) -> (Rendered, Option<Rendered>) {
    let objects: Vec<_> = view
        .objects
        .iter()
        .map(|o| (o.mesh.clone(), o.surface))
        .collect();
    let with = scene.with_objects(&objects).unwrap();
    let gs = settings(spp, bounces);
    let v = &view.view;
    let cam = view.view.camera().unwrap();
    let gplan = plan(&with, &gs, &[v.position]);
    let truth = render(&with, &gplan, &cam, gs.spp, gs.seed, key_of("bunny"));
    let plate = plate.then(|| render(scene, &gplan, &cam, gs.spp, gs.seed, key_of("bunny")));
    (truth, plate)
}
