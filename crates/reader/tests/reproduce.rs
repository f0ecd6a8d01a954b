//! Format round trip, determinism, lazy reading, and a probe re-rendered at its own capture
//! position.

mod common;

use glam::Vec3;
use sslf_container::{Container, FileWriter, WriteOptions};
use sslf_model::image::luminance;
use sslf_reader::{LightFieldScene, PanoramaRequest, no_progress, render_panorama};

/// 12 probes of the daylight room (sun, sky, lamp split `lamp_grid`²), 32 × 16, 4 spp, 2
/// reflections.
fn capture(
    dir: &std::path::Path,
    lamp_grid: u32,
) -> (std::path::PathBuf, Vec<(Vec3, sslf_model::HdrImage)>) {
    let scene = common::room(true, lamp_grid);
    let s = common::settings(4, 2);
    let pos = common::grid(
        Vec3::new(0.3, 0.3, 0.3),
        Vec3::new(3.7, 2.7, 2.0),
        [3, 2, 2],
    );
    let plan = common::plan(&scene, &s, &pos);
    let probes: Vec<_> = pos
        .iter()
        .map(|p| (*p, common::probe(&scene, &plan, &s, *p, 32, 16).total))
        .collect();
    let path = dir.join("room.sslf");
    common::write_container(&path, &scene, &probes);
    (path, probes)
}

#[test]
fn round_trip_through_copy_gives_identical_bytes_and_reads_lazily() {
    let dir = tempfile::tempdir().unwrap();
    let (path, probes) = capture(dir.path(), 1);
    let mut req = PanoramaRequest::lat_long(Vec3::new(2.0, 1.4, 1.1), 48, 24);
    req.spp = 4;
    req.seed = 3;
    // d = 1 m without the fallback beyond d: 4 of the 12 probes are within d of the viewer
    // (0.62–0.85 m; the others are 1.13 m or more away); surface points use only those.
    req.resolve.max_distance = 1.0;
    req.resolve.beyond_d = false;

    let a = LightFieldScene::open(&path).unwrap();
    let ra = render_panorama(&a, &req, &no_progress).unwrap();
    assert!(
        a.decoded_probes() > 0 && a.decoded_probes() <= 4,
        "{}",
        a.decoded_probes()
    );
    assert_eq!(probes.len(), 12);

    let copy = dir.path().join("copy.sslf");
    let c = Container::open(&path).unwrap();
    let mut w = FileWriter::create(&copy, WriteOptions::default()).unwrap();
    c.copy_into(w.sections()).unwrap();
    w.commit().unwrap();
    let b = LightFieldScene::open(&copy).unwrap();
    let rb = render_panorama(&b, &req, &no_progress).unwrap();

    let (ea, eb) = (dir.path().join("a.exr"), dir.path().join("b.exr"));
    sslf_reader::output::write_exr(&ea, &ra.image).unwrap();
    sslf_reader::output::write_exr(&eb, &rb.image).unwrap();
    assert_eq!(std::fs::read(&ea).unwrap(), std::fs::read(&eb).unwrap());
    assert!(ra.image.pixels.iter().any(|p| luminance(*p) > 0.0));

    // The same render on one thread is bit-identical (per-pixel streams).
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let r1 = pool.install(|| render_panorama(&a, &req, &no_progress).unwrap());
    assert_eq!(r1.image, ra.image);
}

const LAMP_GRID: u32 = 6;

#[test]
fn a_probe_rerendered_at_its_own_position_reproduces_it() {
    let dir = tempfile::tempdir().unwrap();
    let (path, probes) = capture(dir.path(), LAMP_GRID);
    let lf = LightFieldScene::open(&path).unwrap();
    let (mut worst_other, mut worst_light) = (0.0f64, 0.0f64);
    let mut light_px = 0;
    for (pos, img) in &probes {
        let req = PanoramaRequest::lat_long(*pos, img.width, img.height);
        let r = render_panorama(&lf, &req, &no_progress).unwrap();
        let (mut e2, mut y, mut n) = (0.0f64, 0.0f64, 0usize);
        let (mut le, mut ly) = (0.0f64, 0.0f64);
        for k in 0..img.pixels.len() {
            let (a, b) = (
                luminance(r.image.pixels[k]) as f64,
                luminance(img.pixels[k]) as f64,
            );
            if r.is_light_source(k) {
                le += a - b;
                ly += b;
                light_px += 1;
            } else {
                e2 += (a - b) * (a - b);
                y += b;
                n += 1;
            }
        }
        let rel = (e2 / n as f64).sqrt() / (y / n as f64);
        worst_other = worst_other.max(rel);
        if ly > 0.0 {
            worst_light = worst_light.max((le / ly).abs());
        }
    }
    println!(
        "own-position re-render: worst rel RMSE off light sources {worst_other:.2e}; worst relative error of summed lamp luminance {worst_light:.3} ({light_px} lamp pixels)"
    );
    // Off the light sources the probe itself takes the whole Eq. 6 weight (D = 0) and is read
    // at the pixel its own pixel-centre ray falls in (nearest-pixel lookup): exact, except
    // where f32 rounding of the direction to the hit point and back moves it across a pixel
    // border. 1e-4 relative allows for a few such pixels; measured 0.
    assert!(worst_other < 1e-4, "{worst_other}");
    // On the lamp the radiance comes from the vertex tables, interpolated over the triangle
    // (the lamp is split 6 × 6 so that it has interior vertices): vertices on its border see
    // its edge through each probe's bilinear lookup, which mixes lamp and ceiling, and a
    // 32 × 16 probe pixel (11°) blurs it further. Stated bound: the summed luminance of the
    // lamp pixels within 25 % (with the lamp's bare 2 triangles, all 4 vertices on its
    // border, it is 66 % low).
    assert!(light_px > 0);
    assert!(worst_light < 0.25, "{worst_light}");
}
