//! Format round trip, determinism, lazy reading, and a probe re-rendered at its own capture
//! position.

mod common;

use glam::Vec3;
use sslf_container::{Container, FileWriter, WriteOptions};
use sslf_model::image::luminance;
use sslf_reader::{LightFieldScene, PanoramaRequest, no_progress, render_panorama};

/// 12 probes of the daylight room (sun, sky, lamp split `lamp_grid`²), 64 × 32, `spp`
/// samples per pixel, 2 reflections.
fn capture(
    dir: &std::path::Path,
    lamp_grid: u32,
    spp: u32,
) -> (std::path::PathBuf, Vec<(Vec3, sslf_model::HdrImage)>) {
    let scene = common::room(true, lamp_grid);
    let s = common::settings(spp, 2);
    let pos = common::grid(
        Vec3::new(0.3, 0.3, 0.3),
        Vec3::new(3.7, 2.7, 2.0),
        [3, 2, 2],
    );
    let plan = common::plan(&scene, &s, &pos);
    let probes: Vec<_> = pos
        .iter()
        .map(|p| (*p, common::probe(&scene, &plan, &s, *p, 64, 32).total))
        .collect();
    let path = dir.join("room.sslf");
    common::write_container(&path, &scene, &probes);
    (path, probes)
}

#[test]
fn round_trip_through_copy_gives_identical_bytes_and_reads_lazily() {
    let dir = tempfile::tempdir().unwrap();
    let (path, probes) = capture(dir.path(), 1, 4);
    let mut req = PanoramaRequest::lat_long(Vec3::new(2.0, 1.4, 1.1), 48, 24);
    req.spp = 4;
    req.seed = 3;
    // d = 1 m without the fallback beyond d: 4 of the 12 probes are within d of the viewer
    // (0.62–0.85 m; the others are 1.13 m or more away); surface points use only those. A
    // ray leaving through the window may read a probe beyond d whose pixel sees out through
    // its whole footprint before one within d whose pixel also holds the frame (measured: 2
    // more probes decoded, 6 of 12).
    req.resolve.max_distance = 1.0;
    req.resolve.beyond_d = false;
    // The distant-light map reads every probe once; without it a render reads only the
    // probes it uses.
    req.resolve.distant_share = false;

    let a = LightFieldScene::open(&path).unwrap();
    let ra = render_panorama(&a, &req, &no_progress).unwrap();
    assert!(
        a.decoded_probes() > 0 && a.decoded_probes() <= 6,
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
/// The own-position test's probes: the lamp's tables hold its radiance solved over every
/// pixel across its edge, not each probe's own noisy edge pixels, so the probe compared with
/// must be clean enough to show a few per cent around the lamp (at 4 spp its summed edge
/// pixels are ±10 % about a far probe's small lamp; the worst measured: 13 % at 4 spp,
/// 5.1 % at 16, 3.0 % at 64, 3.5 % at 128).
const OWN_POSITION_SPP: u32 = 64;

#[test]
fn a_probe_rerendered_at_its_own_position_reproduces_it() {
    let dir = tempfile::tempdir().unwrap();
    let (path, probes) = capture(dir.path(), LAMP_GRID, OWN_POSITION_SPP);
    let lf = LightFieldScene::open(&path).unwrap();
    let (mut worst_other, mut worst_light) = (0.0f64, 0.0f64);
    let (mut light_px, mut rim_px) = (0, 0);
    for (p, (pos, img)) in probes.iter().enumerate() {
        let req = PanoramaRequest::lat_long(*pos, img.width, img.height);
        let r = render_panorama(&lf, &req, &no_progress).unwrap();
        let (mut e2, mut y, mut n) = (0.0f64, 0.0f64, 0usize);
        let (mut le, mut ly) = (0.0f64, 0.0f64);
        for k in 0..img.pixels.len() {
            let (a, b) = (
                luminance(r.image.pixels[k]) as f64,
                luminance(img.pixels[k]) as f64,
            );
            let (i, j) = (k as u32 % img.width, k as u32 / img.width);
            if r.is_light_source(k) {
                light_px += 1;
            } else if lf.pixel_is_mixed(p as u32, i, j) {
                // The probe's own pixel holds lamp light beside its centre's ceiling: the
                // reader reads the ceiling from other probes' clean pixels instead.
                rim_px += 1;
            } else {
                e2 += (a - b) * (a - b);
                y += b;
                n += 1;
            }
        }
        // The lamp: the probe's pixels on its edge are part lamp, part ceiling, so compare
        // the summed luminance over the lamp's pixels and their neighbours, rendered with
        // 8 × 8 samples per pixel (a box filter, like the probe's own pixels).
        let fine = render_panorama(&lf, &PanoramaRequest { spp: 64, ..req }, &no_progress).unwrap();
        let (w, h) = (img.width as i64, img.height as i64);
        for k in 0..img.pixels.len() {
            let (i, j) = (k as i64 % w, k as i64 / w);
            let near = (-1..=1).any(|dj| {
                (-1..=1).any(|di| {
                    let (x, yy) = ((i + di).rem_euclid(w), j + dj);
                    (0..h).contains(&yy) && r.is_light_source((yy * w + x) as usize)
                })
            });
            if near {
                let (a, b) = (
                    luminance(fine.image.pixels[k]) as f64,
                    luminance(img.pixels[k]) as f64,
                );
                le += a - b;
                ly += b;
            }
        }
        let rel = (e2 / n as f64).sqrt() / (y / n as f64);
        worst_other = worst_other.max(rel);
        if ly > 0.0 {
            println!(
                "probe at {pos:?}: around-lamp rel {:+.3} (sum truth {ly:.2})",
                le / ly
            );
            worst_light = worst_light.max((le / ly).abs());
        }
    }
    println!(
        "own-position re-render: worst rel RMSE off light sources and their rim {worst_other:.2e}; worst relative error of summed luminance around the lamp {worst_light:.3} ({light_px} lamp pixels, {rim_px} rim pixels)"
    );
    // Off the light sources the probe itself takes the whole Eq. 6 weight (D = 0) and is read
    // at the pixel its own pixel-centre ray falls in (nearest-pixel lookup): exact, except
    // where f32 rounding of the direction to the hit point and back moves it across a pixel
    // border. 1e-4 relative allows for a few such pixels; measured 0.
    assert!(worst_other < 1e-4, "{worst_other}");
    // On the lamp the radiance comes from the vertex tables, interpolated over the triangle
    // (the lamp is split 6 × 6 so that it has interior vertices), the border vertices' probe
    // pixels' light solved apart from the ceiling (`LightReader`), so the lamp itself is right. The
    // ceiling next to it is read from probe pixels that hold no lamp light
    // (`LightFieldScene::pixel_is_mixed`), or where every probe's pixel holds some, from those
    // pixels with the lamp's share taken out (`Resolver::unmix_lights`); before, the lamp's
    // edge pixels counted it again in a halo one probe pixel wide (+11 … +29 %). Measured now
    // −0.6 … +3.0 % (64-spp probes). Stated bound: 6 %, the measured worst with room for the
    // noise of the probes' and the 64-spp render's edge pixels about the far probes' lamp,
    // a few pixels wide.
    assert!(light_px > 0 && rim_px > 0);
    assert!(worst_light < 0.06, "{worst_light}");
}

/// Pixels across the lamp's edge, rendered again with `edge_spp` rays, against a brute-force
/// render with that many rays in every pixel: the refinement finds the edge pixels (an edge
/// that clips a pixel's corner included), so that at 4 rays per pixel the lamp's edge is as
/// close to the brute force as the brute force's own stratified noise allows, where plain 4
/// rays leave it many times further off.
#[test]
fn pixels_across_a_lamps_edge_are_rendered_with_the_edge_rays() {
    let dir = tempfile::tempdir().unwrap();
    let (path, _) = capture(dir.path(), 1, 4);
    let lf = LightFieldScene::open(&path).unwrap();
    let mut req = PanoramaRequest::lat_long(Vec3::new(2.0, 1.4, 1.1), 48, 24);
    req.seed = 5;
    // The lamp and the windows only: the refinement is about light sources and openings.
    req.resolve.distant_share = false;
    let brute = render_panorama(&lf, &PanoramaRequest { spp: 256, ..req }, &no_progress).unwrap();
    let plain = render_panorama(&lf, &PanoramaRequest { spp: 4, ..req }, &no_progress).unwrap();
    let refined = render_panorama(
        &lf,
        &PanoramaRequest {
            spp: 4,
            edge_spp: 256,
            ..req
        },
        &no_progress,
    )
    .unwrap();
    let lamp = lf
        .tables
        .values()
        .map(|t| luminance(t.lookup(Vec3::NEG_Z)) as f64)
        .fold(0.0, f64::max);
    // RMS over every pixel, relative to the lamp's luminance.
    let rms = |r: &sslf_reader::RenderedPanorama| {
        let n = r.image.pixels.len() as f64;
        let e2: f64 = r
            .image
            .pixels
            .iter()
            .zip(&brute.image.pixels)
            .map(|(a, b)| (luminance(*a) as f64 - luminance(*b) as f64).powi(2))
            .sum();
        (e2 / n).sqrt() / lamp
    };
    let (e_plain, e_refined) = (rms(&plain), rms(&refined));
    println!(
        "edge pixels {} of {}: RMS against 256 rays everywhere, of the lamp's luminance: plain 4 rays {e_plain:.4}, refined {e_refined:.4}",
        refined.edge_pixels,
        refined.image.pixels.len()
    );
    assert!(refined.edge_pixels > 0);
    // Two independent 256-ray stratified estimates of an edge pixel differ by a few
    // hundredths of the lamp (a stratum is 1/256 of the pixel, the edge crosses about 16);
    // over the whole image, measured 0.0020 of the lamp's luminance (plain 4 rays: 0.0189).
    // Bound 0.005: the measured value with room for another seed's noise.
    assert!(e_refined < 0.005, "{e_refined}");
    assert!(e_plain > 3.0 * e_refined, "{e_plain} vs {e_refined}");
}

/// A render that meets a damaged probe image fails, naming the probe, instead of leaving the
/// probe out (issue 11: `render` used to exit 0 on such files, with changed pixels).
#[test]
fn a_damaged_probe_image_fails_the_render() {
    let dir = tempfile::tempdir().unwrap();
    let (path, _) = capture(dir.path(), 1, 4);
    let c = Container::open(&path).unwrap();
    let pixels = c.section(sslf_container::kinds::PROBE_PIXELS).unwrap();
    let mid = (pixels.offset + pixels.stored_len / 2) as usize;
    drop(c);
    // Flip bytes in the middle of the probe pixels' stored bytes (past the chunk index).
    let mut bytes = std::fs::read(&path).unwrap();
    for b in &mut bytes[mid..mid + 64] {
        *b ^= 0x5A;
    }
    let damaged = dir.path().join("damaged.sslf");
    std::fs::write(&damaged, &bytes).unwrap();
    let lf = LightFieldScene::open(&damaged).unwrap();
    let mut req = PanoramaRequest::lat_long(Vec3::new(2.0, 1.4, 1.1), 48, 24);
    req.resolve.distant_share = false;
    let err = render_panorama(&lf, &req, &no_progress)
        .unwrap_err()
        .to_string();
    println!("{err}");
    assert!(err.contains("probe"), "{err}");
    // Asked for a best-effort read, the render leaves the damaged probes out and lists them.
    let mut lf = LightFieldScene::open(&damaged).unwrap();
    lf.set_best_effort(true);
    let out = render_panorama(&lf, &req, &no_progress).unwrap();
    let skipped = lf.unreadable_probes();
    println!("best effort left out {skipped:?}");
    assert!(!skipped.is_empty() && skipped.len() < probes_in(&damaged));
    assert!(out.image.pixels.iter().any(|p| luminance(*p) > 0.0));
    // The undamaged file renders.
    let ok = LightFieldScene::open(&path).unwrap();
    render_panorama(&ok, &req, &no_progress).unwrap();
}

/// How many probes the file at `path` holds.
fn probes_in(path: &std::path::Path) -> usize {
    LightFieldScene::open(path).unwrap().probes.len()
}
