//! Reader bench (prints tables; quick by default, `-- --full` for larger sizes):
//!
//! 1. rays per second of the BVH ray caster against the brute-force reference on the same
//!    rays (the sample room, and the room with the bunny), with their agreement;
//! 2. render time against held-out error for samples per pixel, k and d (Eq. 6), on a small
//!    capture of the daylight sample room made by the simulator in the same run;
//! 3. the reader's samples per second on a panorama beside its own ray caster's closest hits
//!    along the same primary rays, on one thread and on two (caches warm: a first render
//!    fills them), on that capture or on the container `--file F` names (at `--at X,Y,Z`).
//!
//! `cargo bench -p sslf-reader --bench render [-- --full] [--file F --at X,Y,Z]`

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use glam::Vec3;
use rand::{RngExt, SeedableRng};
use sslf_model::RayCaster;
use sslf_reader::metrics::score;
use sslf_reader::{
    LightFieldScene, PanoramaRequest, ResolveSettings, no_progress, render_panorama,
};

fn rays(n: usize, seed: u64) -> Vec<(Vec3, Vec3)> {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let o = Vec3::new(
                0.2 + 3.6 * rng.random::<f32>(),
                0.2 + 2.6 * rng.random::<f32>(),
                0.1 + 2.3 * rng.random::<f32>(),
            );
            let z = 2.0 * rng.random::<f32>() - 1.0;
            let phi = std::f32::consts::TAU * rng.random::<f32>();
            let r = (1.0 - z * z).max(0.0).sqrt();
            (o, Vec3::new(r * phi.cos(), r * phi.sin(), z))
        })
        .collect()
}

fn ray_table(full: bool) {
    let room = common::room(false, 1);
    let obj = common::bunny().objects.swap_remove(0).mesh;
    let mut pos = room.mesh.positions.clone();
    let base = pos.len() as u32;
    pos.extend(&obj.positions);
    let mut tris = room.mesh.triangles.clone();
    tris.extend(obj.triangles.iter().map(|t| t.map(|v| v + base)));
    let cases = [
        (
            "room",
            RayCaster::new(&room.mesh.positions, &room.mesh.triangles),
        ),
        ("room + bunny", RayCaster::new(&pos, &tris)),
    ];
    let n = if full { 200_000 } else { 20_000 };
    println!("ray casting, closest hit, {n} random rays from inside the room (one thread)");
    println!(
        "{:<14} {:>9} {:>14} {:>16} {:>9} {:>10}",
        "mesh", "triangles", "BVH rays/s", "brute rays/s", "speed-up", "agree"
    );
    for (name, rc) in &cases {
        let rs = rays(n, 11);
        let t = Instant::now();
        let a: Vec<_> = rs
            .iter()
            .map(|(o, d)| rc.closest_hit(*o, *d, f32::INFINITY))
            .collect();
        let tb = t.elapsed().as_secs_f64();
        let m = (n / 10).max(1);
        let t = Instant::now();
        let b: Vec<_> = rs[..m]
            .iter()
            .map(|(o, d)| rc.closest_hit_brute_force(*o, *d, f32::INFINITY))
            .collect();
        let tf = t.elapsed().as_secs_f64();
        let agree = a[..m]
            .iter()
            .zip(&b)
            .filter(|(x, y)| match (x, y) {
                (Some(x), Some(y)) => (x.t - y.t).abs() <= 1e-5 * x.t.max(1.0),
                (None, None) => true,
                _ => false,
            })
            .count();
        println!(
            "{:<14} {:>9} {:>14.0} {:>16.0} {:>8.1}× {:>6}/{}",
            name,
            rc.triangle_count(),
            n as f64 / tb,
            m as f64 / tf,
            (m as f64 / tf).recip() / (n as f64 / tb).recip(),
            agree,
            m
        );
    }
    println!();
}

fn render_table(full: bool) {
    let (w, h) = if full { (64, 32) } else { (48, 24) };
    let scene = common::room(true, 1);
    let s = common::settings(32, 2);
    let probes_at = common::grid(
        Vec3::new(0.2, 0.2, 0.2),
        Vec3::new(3.8, 2.8, 2.3),
        if full { [6, 4, 3] } else { [4, 3, 3] },
    );
    let held = common::grid(
        Vec3::new(0.6, 0.5, 0.4),
        Vec3::new(3.4, 2.5, 1.8),
        [2, 2, 1],
    );
    let mut all = probes_at.clone();
    all.extend(&held);
    let plan = common::plan(&scene, &s, &all);
    let t = Instant::now();
    let probes: Vec<_> = probes_at
        .iter()
        .map(|p| (*p, common::probe(&scene, &plan, &s, *p, w, h).total))
        .collect();
    let refs: Vec<_> = held
        .iter()
        .map(|p| common::probe(&scene, &plan, &s, *p, w, h))
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bench.sslf");
    common::write_container(&path, &scene, &probes);
    println!(
        "capture: {} probes + {} held-out, {w}×{h} lat-long, {} spp, simulated in {:.2} s",
        probes.len(),
        held.len(),
        s.spp,
        t.elapsed().as_secs_f64()
    );
    let lf = LightFieldScene::open(&path).unwrap();
    println!(
        "{:<22} {:>10} {:>12} {:>20} {:>14}",
        "setting", "time (ms)", "Mrays/s", "rel RMSE off lights", "rel RMSE all"
    );
    let run = |label: String, spp: u32, k: usize, d: f32| {
        let t = Instant::now();
        let (mut other, mut all_e) = (0.0f32, 0.0f32);
        for (p, r) in held.iter().zip(&refs) {
            let mut req = PanoramaRequest::lat_long(*p, w, h);
            req.spp = spp;
            req.resolve = ResolveSettings::new(k, d);
            let out = render_panorama(&lf, &req, &no_progress).unwrap();
            let (sc, _) = score(&out, &r.total, r.noise_rms).unwrap();
            other += sc.rel_rmse_other;
            all_e += sc.rel_rmse;
        }
        let secs = t.elapsed().as_secs_f64();
        let n = held.len() as f32;
        let nrays = (held.len() as u32 * w * h * spp) as f64;
        println!(
            "{:<22} {:>10.1} {:>12.3} {:>20.4} {:>14.4}",
            label,
            1e3 * secs,
            nrays / secs / 1e6,
            other / n,
            all_e / n
        );
    };
    for spp in [1, 4, 16] {
        run(format!("spp {spp} (k 3, d 1.5)"), spp, 3, 1.5);
    }
    for k in [1, 3, 8] {
        run(format!("k {k} (spp 4, d 1.5)"), 4, k, 1.5);
    }
    for d in [0.75, 1.5, 3.0] {
        run(format!("d {d} (spp 4, k 3)"), 4, 3, d);
    }
    let noise = refs.iter().map(|r| r.noise_rms).sum::<f32>() / refs.len() as f32;
    println!("held-out reference noise_rms (radiance): {noise:.4}");
}

/// The reader's samples per second on a `w × h` lat-long panorama at `at` (`spp` rays a pixel,
/// no edge refinement), beside the caster's closest hits along the same pixels' centre rays,
/// each ray `spp` times; on one thread, then two.
fn speed_table(lf: &LightFieldScene, label: &str, at: Vec3, (w, h, spp): (u32, u32, u32)) {
    let mut req = PanoramaRequest::lat_long(at, w, h);
    req.spp = spp;
    req.edge_spp = spp;
    req.resolve = ResolveSettings::stored(&lf.light_field().metadata().unwrap().reconstruction);
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    // Warm: the distant-light map, every probe decoded, the probe pixels' classes filled.
    render_panorama(lf, &req, &no_progress).unwrap();
    let samples = f64::from(w * h * spp);
    let time_render = |threads: usize| {
        // The pool is made before the clock starts: its threads' start-up is not the render's.
        let pool = pool(threads);
        (0..3)
            .map(|_| {
                let t = Instant::now();
                pool.install(|| render_panorama(lf, &req, &no_progress).unwrap());
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let one = time_render(1);
    let two = time_render(2);
    let dirs: Vec<Vec3> = (0..h)
        .flat_map(|j| (0..w).map(move |i| (i, j)))
        .filter_map(|(i, j)| {
            sslf_model::Projection::LatLong.image_to_dir(i as f32 + 0.5, j as f32 + 0.5, w, h)
        })
        .collect();
    let caster = (0..3)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..spp {
                for d in &dirs {
                    std::hint::black_box(lf.caster.closest_hit(at, *d, f32::INFINITY));
                }
            }
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min);
    let caster_rate = f64::from(spp) * dirs.len() as f64 / caster;
    println!(
        "reader against its ray caster: {label}, {w}×{h} lat-long at {at}, {spp} spp, k = {}, d = {}",
        req.resolve.k, req.resolve.max_distance
    );
    println!(
        "{:<34} {:>12} {:>12} {:>9}",
        "", "samples/s", "vs caster", "scaling"
    );
    println!(
        "{:<34} {:>12.0} {:>11.3}× {:>9}",
        format!("caster closest hit ({})", lf.caster.structure()),
        caster_rate,
        1.0,
        "-"
    );
    println!(
        "{:<34} {:>12.0} {:>11.3}× {:>9}",
        "reader, 1 thread",
        samples / one,
        samples / one / caster_rate,
        "-"
    );
    println!(
        "{:<34} {:>12.0} {:>11.3}× {:>8.2}×",
        "reader, 2 threads",
        samples / two,
        samples / two / caster_rate,
        one / two
    );
    println!();
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let full = args.iter().any(|a| a == "--full");
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|k| args.get(k + 1).cloned())
    };
    if let Some(file) = value("--file") {
        let lf = LightFieldScene::open(&file).unwrap();
        let at = value("--at")
            .map(|s| {
                let v: Vec<f32> = s.split(',').map(|x| x.parse().unwrap()).collect();
                Vec3::new(v[0], v[1], v[2])
            })
            .unwrap_or_else(|| lf.probe_position(0).unwrap());
        speed_table(&lf, &file, at, (256, 128, 4));
        return;
    }
    ray_table(full);
    render_table(full);
}
