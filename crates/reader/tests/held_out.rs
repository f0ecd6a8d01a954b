//! Held-out error against probe count, uniform and non-uniform placement (the paper's
//! Fig. 12 argument), on a small capture of the daylight sample room.

mod common;

use glam::Vec3;
use sslf_reader::metrics::score;
use sslf_reader::{LightFieldScene, PanoramaRequest, no_progress, render_panorama};

const W: u32 = 48;
const H: u32 = 24;

#[test]
fn held_out_error_falls_with_probes_and_non_uniform_placement_needs_fewer() {
    let scene = common::room(true, 1);
    // 32 spp: at 4 spp the references' own noise (noise_rms ≈ 0.7 of their mean luminance)
    // hides every difference between captures.
    let s = common::settings(32, 2);
    // The region where light changes fastest: the sun patch on the floor and its edges,
    // up to half a metre above it (samples/README.md). Held-out probes lie there.
    let (lo, hi) = (Vec3::new(2.2, 1.3, 0.1), Vec3::new(3.3, 2.9, 0.7));
    let held = common::grid(
        Vec3::new(2.35, 1.45, 0.2),
        Vec3::new(3.15, 2.7, 0.5),
        [3, 2, 1],
    );
    let room_lo = Vec3::new(0.2, 0.2, 0.2);
    let room_hi = Vec3::new(3.8, 2.8, 2.3);
    let uniform: Vec<Vec<Vec3>> = [[2, 2, 2], [3, 3, 2], [4, 3, 3], [6, 4, 3]]
        .iter()
        .map(|n| common::grid(room_lo, room_hi, *n))
        .collect();
    let sparse = common::grid(room_lo, room_hi, [2, 2, 1]);
    let non_uniform: Vec<Vec<Vec3>> = [[2, 2, 1], [3, 3, 1], [4, 4, 2]]
        .iter()
        .map(|n| {
            let mut v = common::grid(lo, hi, *n);
            v.extend(&sparse);
            v
        })
        .collect();
    let mut all: Vec<Vec3> = held.clone();
    all.extend(uniform.iter().flatten());
    all.extend(non_uniform.iter().flatten());
    let plan = common::plan(&scene, &s, &all);
    let refs: Vec<_> = held
        .iter()
        .map(|p| common::probe(&scene, &plan, &s, *p, W, H))
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, set: &[Vec3]| -> (f32, f32) {
        let probes: Vec<_> = set
            .iter()
            .map(|p| (*p, common::probe(&scene, &plan, &s, *p, W, H).total))
            .collect();
        let path = dir.path().join(format!("{name}_{}.sslf", set.len()));
        common::write_container(&path, &scene, &probes);
        let lf = LightFieldScene::open(&path).unwrap();
        let (mut other, mut all) = (0.0f32, 0.0f32);
        for (p, r) in held.iter().zip(&refs) {
            let mut req = PanoramaRequest::lat_long(*p, W, H);
            req.spp = 4;
            let out = render_panorama(&lf, &req, &no_progress).unwrap();
            let (sc, _) = score(&out, &r.total, r.noise_rms).unwrap();
            other += sc.rel_rmse_other;
            all += sc.rel_rmse;
        }
        let n = held.len() as f32;
        (other / n, all / n)
    };
    // "off lights": the room's surfaces (module check's regions); "all" includes the sun
    // (one pixel of ~2000 in the reference, spread by bilinear lookups in the render).
    let mut table = String::from("placement     probes  rel RMSE off lights  rel RMSE all\n");
    let mut u = Vec::new();
    for set in &uniform {
        let (o, a) = run("uniform", set);
        table.push_str(&format!(
            "uniform       {:>6}  {:>19.4}  {:>12.4}\n",
            set.len(),
            o,
            a
        ));
        u.push((set.len(), o));
    }
    let mut nu = Vec::new();
    for set in &non_uniform {
        let (o, a) = run("non-uniform", set);
        table.push_str(&format!(
            "non-uniform   {:>6}  {:>19.4}  {:>12.4}\n",
            set.len(),
            o,
            a
        ));
        nu.push((set.len(), o));
    }
    let noise = refs.iter().map(|r| r.noise_rms).sum::<f32>() / refs.len() as f32;
    table.push_str(&format!(
        "held-out reference noise_rms (radiance): {noise:.4}\n"
    ));
    println!("{table}");
    // The error falls step by step as probes are added, for both placements.
    assert!(u.windows(2).all(|p| p[1].1 < p[0].1), "{table}");
    assert!(nu.windows(2).all(|p| p[1].1 < p[0].1), "{table}");
    // The non-uniform capture of 13 probes (9 in the fast-varying region, 4 elsewhere)
    // reaches the error of the uniform capture of 36, with about a third of the probes.
    assert!(nu[1].1 <= u[2].1, "{table}");
}
