//! Analytic cases on a unit cube open on its top face, one probe at its centre.
//!
//! **Openings' coverage** (`sslf_reader::coverage`): from viewpoints uniform in a cube, a ray
//! leaves through any one face with probability 1/6 (the six faces are alike). The centre
//! probe sees out in the directions of the pyramid over the open face, `|dx| ≤ dz` and
//! `|dy| ≤ dz`; a viewer's leaving ray is covered when its direction lies in it. The map holds
//! that pyramid in cells of 0.7°, so the measured share must lie between the true shares of
//! the pyramid shrunk and grown by one cell's diagonal.
//!
//! **One surface per pixel** (`LightFieldScene::pixel_is_one_surface`): the centre probe's
//! pixels see one wall each except those across an edge where two faces meet.

use glam::Vec3;
use sslf_container::{Metadata, WriteOptions};
use sslf_field::{LightFieldWriter, ProbeInfo};
use sslf_model::projection::Projection;
use sslf_model::{HdrImage, Mesh, Pose};
use sslf_reader::{LightFieldScene, opening_coverage};

/// The cube `[0, 1]³` without its top face, triangles facing inwards.
fn open_cube() -> Mesh {
    let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let positions = vec![
        p(0., 0., 0.),
        p(1., 0., 0.),
        p(1., 1., 0.),
        p(0., 1., 0.),
        p(0., 0., 1.),
        p(1., 0., 1.),
        p(1., 1., 1.),
        p(0., 1., 1.),
    ];
    // Floor, then the four walls, wound to face the inside.
    let quads = [
        [0, 1, 2, 3],
        [0, 4, 5, 1],
        [1, 5, 6, 2],
        [2, 6, 7, 3],
        [3, 7, 4, 0],
    ];
    let triangles = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    Mesh {
        positions,
        normals: vec![],
        triangles,
    }
}

/// Whether direction `d` lies within `margin` radians of the centre's pyramid (`margin < 0`:
/// at least `-margin` inside it): `|dx|, |dy| ≤ dz` loosened or tightened by the angle.
fn in_pyramid(d: Vec3, margin: f32) -> bool {
    let t = (std::f32::consts::FRAC_PI_4 + margin).tan();
    d.z > 0.0 && d.x.abs() <= t * d.z && d.y.abs() <= t * d.z
}

/// The open cube with one 256 × 128 probe at its centre (every pixel 1), written to `path`.
fn write_cube(path: &std::path::Path) {
    write_cube_with(
        path,
        &[(Pose::at(Vec3::splat(0.5)), Projection::LatLong, 256, 128)],
    );
}

/// The open cube with `probes` (pose, projection, width, height; every pixel 1), written to
/// `path`.
fn write_cube_with(path: &std::path::Path, probes: &[(Pose, Projection, u32, u32)]) {
    let mut mesh = open_cube();
    mesh.compute_vertex_normals();
    let mut w = LightFieldWriter::create(path, WriteOptions::default()).unwrap();
    w.write_mesh(&mesh, &vec![false; mesh.triangles.len()], None)
        .unwrap();
    w.write_tables(&[]).unwrap();
    let mut s = w.begin_probes().unwrap();
    for &(pose, projection, pw, ph) in probes {
        let mut img = HdrImage::new(pw, ph);
        img.pixels.iter_mut().for_each(|p| *p = [1.0; 3]);
        let info = ProbeInfo {
            pose,
            projection,
            width: pw,
            height: ph,
            missing_cone: 0.0,
        };
        s.push(&info, &img).unwrap();
    }
    s.finish().unwrap();
    w.commit(&Metadata::default()).unwrap();
}

#[test]
fn pixels_across_an_edge_see_two_surfaces() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cube.sslf");
    write_cube(&path);
    let scene = LightFieldScene::open(&path).unwrap();
    let info = &scene.probes[0];
    let pixel = |d: Vec3| {
        info.projection
            .dir_to_pixel(d.normalize(), info.width, info.height)
            .unwrap()
    };
    // Towards the middle of the +x wall, and of the floor: one surface each.
    for d in [Vec3::X, Vec3::new(0.2, 0.1, -1.0)] {
        let (i, j) = pixel(d);
        assert!(scene.pixel_is_one_surface(0, i, j), "{d}");
    }
    // Towards points on the edges between the floor and the +x wall, (1, 0.65, 0), and the
    // floor and the -y wall, (0.6, 0, 0): the pixel each edge's direction falls in straddles
    // two faces. (Not the vertical edges, nor (0.5, 0, 0): from the centre at 256 × 128 they
    // lie on pixel boundaries, 45° of azimuth and 135° from +Z being whole pixels, so the
    // pixel either side sees one face and the edge only along its border, where which face
    // a ray exactly through the edge reports is a tie.)
    for d in [Vec3::new(1.0, 0.3, -1.0), Vec3::new(0.2, -1.0, -1.0)] {
        let (i, j) = pixel(d);
        assert!(!scene.pixel_is_one_surface(0, i, j), "{d}");
    }
    // Out through the open top: no surface at all.
    let (i, j) = pixel(Vec3::Z);
    assert!(!scene.pixel_is_one_surface(0, i, j));
}

#[test]
fn an_open_cube_seen_from_its_centre() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cube.sslf");
    write_cube(&path);
    let scene = LightFieldScene::open(&path).unwrap();
    let map = scene.distant_map().unwrap().expect("the probe sees out");
    let (viewpoints, rays) = (512, 2048);
    let c = opening_coverage(&scene, map, viewpoints, rays, 7);
    assert_eq!(
        c.viewpoints, viewpoints,
        "every point of a convex cube is seen"
    );

    // Leaving share: 1/6; binomial standard error over 1 M rays (correlated within a
    // viewpoint: the per-viewpoint share varies from about 0 to 1/2) is under 0.004, so 0.01.
    let total = f64::from(viewpoints) * f64::from(rays);
    let leaving = c.leaving as f64 / total;
    assert!(
        (leaving - 1.0 / 6.0).abs() < 0.01,
        "leaving share {leaving}"
    );

    // Truth by Monte Carlo of our own (other streams), for the pyramid and one cell's
    // diagonal either side of it.
    let cell = std::f32::consts::PI / 256.0 * std::f32::consts::SQRT_2;
    let mut h = 0x1234_5678_9abc_def0_u64;
    let mut u = || {
        h = sslf_model::sampling::splitmix(h);
        (h >> 40) as f32 / (1u64 << 24) as f32
    };
    let (mut out, mut tight, mut loose) = (0u64, 0u64, 0u64);
    for _ in 0..400_000 {
        let p = Vec3::new(u(), u(), u());
        let z = 1.0 - 2.0 * u();
        let phi = std::f32::consts::TAU * u();
        let r = (1.0 - z * z).max(0.0).sqrt();
        let d = Vec3::new(r * phi.cos(), r * phi.sin(), z);
        if d.z <= 0.0 {
            continue;
        }
        let t = (1.0 - p.z) / d.z;
        let q = p + d * t;
        if !(0.0..=1.0).contains(&q.x) || !(0.0..=1.0).contains(&q.y) {
            continue;
        }
        out += 1;
        tight += in_pyramid(d, -cell) as u64;
        loose += in_pyramid(d, cell) as u64;
    }
    let (lo, hi) = (tight as f64 / out as f64, loose as f64 / out as f64);
    let share = c.share().unwrap();
    println!("coverage {share:.4}, truth between {lo:.4} and {hi:.4} ({out} leaving rays)");
    // Both sides loosened by 0.01: the measured share's own statistical error.
    assert!(
        share > lo - 0.01 && share < hi + 0.01,
        "coverage {share} outside [{lo}, {hi}]"
    );
    // And the bracket itself is narrow enough to mean something.
    assert!(hi - lo < 0.05, "bracket [{lo}, {hi}]");
}

#[test]
fn a_viewer_beside_the_opening_looks_through_sky_no_probe_saw() {
    // At the probe, every direction out of the top is one the probe saw: no gap. From just
    // under the opening's edge a viewer looks out almost horizontally, where the centre probe
    // (which sees out only within 45° of the zenith) never did: those pixels are filled from
    // the sky around the gap and counted, or left without an estimate beyond 22° of it. The
    // cube is convex, so the reader tests no probe's visibility of surface points; a leaving
    // ray's probes are tested all the same (before, the centre probe's wall pixels answered).
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cube.sslf");
    write_cube(&path);
    let scene = LightFieldScene::open(&path).unwrap();
    let render = |at: Vec3| {
        let req = sslf_reader::PanoramaRequest::lat_long(at, 64, 32);
        sslf_reader::render_panorama(&scene, &req, &sslf_reader::no_progress).unwrap()
    };
    let at_probe = render(Vec3::splat(0.5));
    assert_eq!(at_probe.gap_filled, 0);
    let beside = render(Vec3::new(0.05, 0.5, 0.95));
    assert!(beside.gap_filled > 0, "{} gap pixels", beside.gap_filled);
}

#[test]
fn pixel_centre_hits_are_the_pixels_own_rays_in_every_probe_format() {
    // Probes in runs of formats — two lat-long sizes, an angular map, a rotated pose — so
    // that the directions shared by a run's probes are checked against each probe's own.
    let turn = Pose {
        position: Vec3::new(0.4, 0.6, 0.3),
        rotation: glam::Mat3::from_rotation_z(0.7) * glam::Mat3::from_rotation_x(0.3),
    };
    let at = |x, y, z| Pose::at(Vec3::new(x, y, z));
    let formats = [
        (at(0.5, 0.5, 0.5), Projection::LatLong, 32, 16),
        (at(0.3, 0.3, 0.5), Projection::LatLong, 32, 16),
        (at(0.6, 0.4, 0.2), Projection::LatLong, 24, 12),
        (turn, Projection::LatLong, 24, 12),
        (at(0.5, 0.5, 0.7), Projection::AngularMap, 20, 20),
        (at(0.2, 0.7, 0.4), Projection::LatLong, 32, 16),
    ];
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cube.sslf");
    write_cube_with(&path, &formats);
    // Read with the default budget (every cache kept) and with one too small for the 32 × 16
    // probes' caches (16 bytes a pixel: 8 192), which then work each answer out again: the
    // answers are the same.
    let tight = sslf_container::Limits {
        max_read_bytes: 32 * 16 * 16 - 1,
        ..sslf_container::Limits::default()
    };
    let scenes = [
        LightFieldScene::open(&path).unwrap(),
        LightFieldScene::from_light_field(
            sslf_field::LightField::from_container(
                sslf_container::Container::open_with(&path, tight).unwrap(),
            )
            .unwrap(),
        )
        .unwrap(),
    ];
    let (mut hits, mut open) = (0, 0);
    for (s, scene) in scenes.iter().enumerate() {
        for (k, &(pose, projection, pw, ph)) in formats.iter().enumerate() {
            let probe = k as u32;
            for j in 0..ph + 1 {
                for i in 0..pw + 1 {
                    let got = scene.pixel_centre_hit(probe, i, j);
                    let want = projection.pixel_dir(i, j, pw, ph).and_then(|d| {
                        let d = pose.dir_to_world(d);
                        scene
                            .caster
                            .closest_hit(pose.position, d, f32::INFINITY)
                            .map(|h| (h.triangle, pose.position + d * h.t))
                    });
                    assert_eq!(got, want, "probe {k} pixel {i},{j}");
                    // Asked again: from the cache (where kept), the same.
                    assert_eq!(scene.pixel_centre_hit(probe, i, j), want);
                    if s > 0 {
                        // The tight read's one-surface answers are the default read's.
                        assert_eq!(
                            scene.pixel_is_one_surface(probe, i, j),
                            scenes[0].pixel_is_one_surface(probe, i, j),
                            "probe {k} pixel {i},{j}"
                        );
                    }
                    match want {
                        Some(_) => hits += 1,
                        None if i < pw && j < ph => open += 1,
                        None => {}
                    }
                }
            }
        }
    }
    // Both answers occur: walls and floor, and the open top (or outside the angular map).
    assert!(hits > 2000 && open > 200, "{hits} hits, {open} open");
}
