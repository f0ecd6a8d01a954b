//! The effect plan on a convex box room (no visibility tests, no shadow rays for a convex
//! object) against a non-convex object, exact values on constant data, and object renders
//! identical on any thread count.

use glam::Vec3;
use sslf_container::{Metadata, WriteOptions};
use sslf_field::{LightFieldWriter, ProbeInfo};
use sslf_model::brdf::Surface;
use sslf_model::projection::Projection;
use sslf_model::{HdrImage, Mesh, Pose, RadianceTable};
use sslf_reader::{
    LightFieldScene, ObjectRequest, PanoramaRequest, PinholeView, ResolveSettings, no_progress,
    render_object, render_panorama,
};

/// A 2 m cube with faces wound towards the inside.
fn box_room() -> Mesh {
    let p: Vec<Vec3> = (0..8)
        .map(|k| Vec3::new((k & 1) as f32, ((k >> 1) & 1) as f32, ((k >> 2) & 1) as f32) * 2.0)
        .collect();
    let quads = [
        [0, 1, 3, 2],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 3, 7, 5],
    ];
    let c = Vec3::ONE;
    let mut triangles = Vec::new();
    for q in quads {
        for t in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
            let [a, b, cc] = t.map(|v: u32| p[v as usize]);
            let inward = (b - a).cross(cc - a).dot(c - a) > 0.0;
            triangles.push(if inward { t } else { [t[0], t[2], t[1]] });
        }
    }
    let mut m = Mesh {
        positions: p,
        normals: vec![],
        triangles,
    };
    m.compute_vertex_normals();
    m
}

fn tetra(at: Vec3, s: f32, dent: bool) -> Mesh {
    let mut positions = vec![at, at + Vec3::X * s, at + Vec3::Y * s, at + Vec3::Z * s];
    if dent {
        // Pull the apex through the base: a non-convex (self-shadowing) shape.
        positions.push(at + Vec3::new(0.3, 0.3, -0.5) * s);
    }
    let mut triangles = vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
    if dent {
        triangles.push([0, 1, 4]);
    }
    Mesh {
        positions,
        normals: vec![],
        triangles,
    }
}

fn container(dir: &std::path::Path) -> std::path::PathBuf {
    let mesh = box_room();
    // The ceiling triangle containing (1.5, 0.5, 2) is the light source.
    let light_t = (0..mesh.triangles.len())
        .find(|&t| {
            let [a, b, c] = mesh.triangle_positions(t as u32).unwrap();
            a.z == 2.0 && b.z == 2.0 && c.z == 2.0 && (a + b + c).x > 3.0
        })
        .unwrap();
    let mut light = vec![false; mesh.triangles.len()];
    light[light_t] = true;
    let dirs = [
        Vec3::new(0.3, 0.1, -1.0),
        Vec3::new(-0.4, 0.2, -1.0),
        Vec3::new(0.1, -0.5, -1.0),
    ];
    let table = RadianceTable::build_mean_axis(&dirs, &[[5.0; 3]; 3]).unwrap();
    let path = dir.join("box.sslf");
    let mut w = LightFieldWriter::create(&path, WriteOptions::default()).unwrap();
    w.write_mesh(&mesh, &light, None).unwrap();
    let tri = mesh.triangles[light_t];
    w.write_tables(&[(tri[0], &table), (tri[1], &table), (tri[2], &table)])
        .unwrap();
    let mut s = w.begin_probes().unwrap();
    // Each probe pixel is the box filter of a scene at 0.5 with the light at 5: 0.5 + 4.5 f,
    // f the share of its footprint (4 × 4 rays) on the light's front.
    let caster = sslf_model::RayCaster::new(&mesh.positions, &mesh.triangles);
    for x in [0.7, 1.3] {
        let pos = Vec3::new(x, 1.0, 1.0);
        let mut img = HdrImage::new(16, 8);
        for j in 0..8 {
            for i in 0..16 {
                let mut lit = 0;
                for b in 0..4 {
                    for a in 0..4 {
                        let (px, py) = (
                            i as f32 + (a as f32 + 0.5) / 4.0,
                            j as f32 + (b as f32 + 0.5) / 4.0,
                        );
                        let d = Projection::LatLong.image_to_dir(px, py, 16, 8).unwrap();
                        let h = caster.closest_hit(pos, d, f32::INFINITY).unwrap();
                        lit += usize::from(
                            h.triangle as usize == light_t && h.geometric_normal.dot(d) < 0.0,
                        );
                    }
                }
                img.set(i, j, [0.5 + 4.5 * lit as f32 / 16.0; 3]);
            }
        }
        let info = ProbeInfo {
            pose: Pose::at(pos),
            projection: Projection::LatLong,
            width: 16,
            height: 8,
            missing_cone: 0.0,
        };
        s.push(&info, &img).unwrap();
    }
    s.finish().unwrap();
    w.commit(&Metadata::default()).unwrap();
    path
}

#[test]
fn convex_room_plan_and_exact_constant_values() {
    let dir = tempfile::tempdir().unwrap();
    let lf = LightFieldScene::open(container(dir.path())).unwrap();
    assert!(lf.is_convex_inside());
    let p = lf.plan(None);
    assert!(p.light_sources && p.probes && !p.probe_visibility && !p.shadow_rays);
    assert!(!lf.plan(Some(true)).shadow_rays);
    assert!(lf.plan(Some(false)).shadow_rays);

    let req = PanoramaRequest::lat_long(Vec3::new(1.0, 1.0, 1.0), 32, 16);
    let r = render_panorama(&lf, &req, &no_progress).unwrap();
    let n_light = (0..r.sources.len())
        .filter(|&k| r.is_light_source(k))
        .count();
    assert!(n_light > 0);
    for (k, px) in r.image.pixels.iter().enumerate() {
        // Constant data: Eq. 6 is a convex combination of 0.5s (read from clean pixels, or
        // from pixels with the light's share taken out), the tables of 5s (f32 rounding only).
        let want = if r.is_light_source(k) { 5.0 } else { 0.5 };
        assert!(
            px.iter().all(|v| (v - want).abs() < 1e-5),
            "{px:?} vs {want} at pixel {k} ({:?})",
            r.sources[k]
        );
    }
}

#[test]
fn object_renders_are_identical_on_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let lf = LightFieldScene::open(container(dir.path())).unwrap();
    for dent in [false, true] {
        let req = ObjectRequest {
            objects: vec![sslf_reader::VirtualObject {
                mesh: tetra(Vec3::new(0.8, 0.8, 0.2), 0.5, dent),
                surface: Surface::diffuse(Vec3::new(0.6, 0.5, 0.4)),
            }],
            view: PinholeView {
                position: Vec3::new(1.9, 1.8, 1.5),
                look_at: Vec3::new(1.0, 1.0, 0.4),
                up: Vec3::Z,
                vfov_deg: 50.0,
                width: 24,
                height: 18,
            },
            spp: 4,
            seed: 9,
            light_samples: 2,
            object_bounces: 2,
            resolve: ResolveSettings::default(),
            plate: None,
        };
        let a = render_object(&lf, &req, &no_progress).unwrap();
        assert_eq!(a.plan.shadow_rays, dent);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let b = pool.install(|| render_object(&lf, &req, &no_progress).unwrap());
        assert_eq!(a, b);
        let mask = a.mask();
        let on = mask.iter().filter(|m| **m).count();
        assert!(on > 10, "{on}");
        // Off the object (pixels with no object centre in their 3 × 3 neighbourhood, so no
        // sample of theirs hits it) the room is 0.5 from the probes, 5 on the light, between
        // the two on the light's border pixels.
        let (w, h) = (24i64, 18i64);
        let near = |k: usize| {
            let (i, j) = (k as i64 % w, k as i64 / w);
            (-1..=1).any(|dj| {
                (-1..=1).any(|di| {
                    let (ii, jj) = (i + di, j + dj);
                    (0..w).contains(&ii) && (0..h).contains(&jj) && mask[(jj * w + ii) as usize]
                })
            })
        };
        // Off the object the room alone is exactly that; the composite is the room darkened by
        // the object's shadow (never brighter than twice the room, never negative).
        for (k, (r, c)) in a
            .room
            .as_ref()
            .unwrap()
            .pixels
            .iter()
            .zip(&a.composite.pixels)
            .enumerate()
        {
            if !near(k) {
                assert!(
                    r.iter().all(|v| *v >= 0.5 - 1e-4 && *v <= 5.0 + 1e-4),
                    "{r:?}"
                );
                assert!(
                    c.iter()
                        .zip(r)
                        .all(|(c, r)| *c >= 0.0 && *c <= 2.0 * r + 1e-6),
                    "{c:?} over {r:?}"
                );
            }
        }
        // Indirect on the object: albedo × 0.5 where its rays reach the room (less where
        // they hit the object again or the light, which the direct pass counts).
        let max_ind = a
            .indirect
            .pixels
            .iter()
            .map(|p| p[0])
            .fold(0.0f32, f32::max);
        assert!(max_ind <= 0.6 * 0.5 + 1e-4, "{max_ind}");
    }
}
