//! The simulator beside Mitsuba 3 (`-- --peers`): the closed box's six cube faces from its
//! centre (a full panorama as six 90° pinholes, the one camera both renderers have), rendered
//! by us on one thread and by Mitsuba's `scalar_rgb` on one thread and `llvm_ad_rgb` on all
//! cores, every image's error measured against one converged reference (Mitsuba's LLVM variant
//! at many samples, rendered as two independent halves so that its own noise is known).
//!
//! At equal error is what the goal asks, and equal spp is not equal error (both stratified
//! renderers converge faster than 1/√spp here). So for each of our renders the bench reads the
//! CPU time each Mitsuba configuration needs for the same error in excess of the reference's
//! noise off that configuration's own error-against-time curve; peer / ours > 1 means we reach
//! that error sooner.

use std::time::Instant;

use glam::Vec3;
use sslf_io::scene::SceneGeometry;
use sslf_sim::camera::PinholeCamera;
use sslf_sim::render::render;
use sslf_sim::{RenderSettings, Scene, analyse};

#[path = "../../../model/benches/support/exchange.rs"]
mod exchange;

use exchange::Exchange;

/// Pixels along a face's side.
const SIZE: u32 = 32;
/// Samples per pixel of the timed renders (squares: both renderers stratify them).
const SPPS: [u32; 4] = [16, 64, 256, 1024];
/// The reference: two halves of `REF_PASSES` × `REF_SPP` stratified samples per pixel each.
const REF_SPP: u32 = 4096;
const REF_PASSES: u32 = 2;
const INSTALL: &str = "pip install mitsuba==3.9.1 numpy; apt-get install libllvm19";

/// One renderer's images at one spp and what they cost.
struct Run {
    who: String,
    spp: u32,
    cpu_s: f64,
    wall_s: f64,
    image: Vec<f32>,
}

/// The six faces: forward and up of each, seen from `c`.
fn faces() -> [(Vec3, Vec3); 6] {
    [
        (Vec3::X, Vec3::Z),
        (Vec3::NEG_X, Vec3::Z),
        (Vec3::Y, Vec3::Z),
        (Vec3::NEG_Y, Vec3::Z),
        (Vec3::Z, Vec3::X),
        (Vec3::NEG_Z, Vec3::X),
    ]
}

fn rms_diff(a: &[f32], b: &[f32]) -> f64 {
    let s: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (*x as f64 - *y as f64).powi(2))
        .sum();
    (s / a.len() as f64).sqrt()
}

fn mean(a: &[f32]) -> f64 {
    a.iter().map(|x| *x as f64).sum::<f64>() / a.len() as f64
}

/// The bench's scene as the peer script reads it.
fn scene_json(geo: &SceneGeometry, c: Vec3, max_depth: u32) -> serde_json::Value {
    let faces: Vec<_> = faces()
        .iter()
        .map(|(f, u)| {
            serde_json::json!({
                "origin": c.to_array(),
                "target": (c + *f).to_array(),
                "up": u.to_array(),
            })
        })
        .collect();
    let materials: Vec<_> = geo
        .materials
        .iter()
        .map(|m| serde_json::json!({"albedo": m.albedo, "emission": m.emission}))
        .collect();
    serde_json::json!({
        "positions": geo.mesh.positions.iter().map(|p| p.to_array()).collect::<Vec<_>>(),
        "triangles": geo.mesh.triangles,
        "materials": materials,
        "triangle_materials": geo.triangle_materials,
        "faces": faces,
        "size": SIZE,
        "max_depth": max_depth,
    })
}

/// Runs the peer script: one [`Run`] per spp (`passes` > 1: their mean, for the reference),
/// on `threads` threads (0: all).
fn mitsuba(
    ex: &Exchange,
    variant: &str,
    sampler: &str,
    spps: &[u32],
    seed: u32,
    threads: u32,
    passes: u32,
) -> Result<Vec<Run>, String> {
    let tag = format!("{variant}-{sampler}-{seed}");
    let who = match threads {
        0 => format!("Mitsuba {variant}, {sampler}, all threads"),
        1 => format!("Mitsuba {variant}, {sampler}, 1 thread"),
        n => format!("Mitsuba {variant}, {sampler}, {n} threads"),
    };
    let list: Vec<String> = spps.iter().map(|s| s.to_string()).collect();
    let args = [
        ex.dir().display().to_string(),
        variant.to_string(),
        tag.clone(),
        list.join(","),
        seed.to_string(),
        threads.to_string(),
        passes.to_string(),
        sampler.to_string(),
    ];
    let out = ex.run("sim_mitsuba.py", &args, INSTALL)?;
    if out.len() != 3 * spps.len() {
        return Err(format!("expected {} numbers, got {out:?}", 3 * spps.len()));
    }
    let want = (6 * SIZE * SIZE * 3) as usize;
    spps.iter()
        .zip(out.chunks(3))
        .map(|(&spp, row)| {
            let raw = ex.read(&format!("{tag}-{spp}.f32"))?;
            if raw.len() != 4 * want {
                return Err(format!(
                    "{tag}-{spp}.f32: {} bytes, not {}",
                    raw.len(),
                    4 * want
                ));
            }
            let image = raw
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            Ok(Run {
                who: who.clone(),
                spp: row[0] as u32,
                cpu_s: row[1],
                wall_s: row[2],
                image,
            })
        })
        .collect()
}

/// Our six faces at `spp` on a one-thread pool: (face, row, column, rgb).
fn ours(scene: &Scene, settings: &RenderSettings, c: Vec3, spp: u32) -> Run {
    let plan = analyse(scene, settings, &[c]);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    let cams: Vec<PinholeCamera> = faces()
        .iter()
        .map(|(f, u)| {
            PinholeCamera::look_at(c, c + *f, *u, 90f32.to_radians(), SIZE, SIZE)
                .expect("face camera")
        })
        .collect();
    let t = Instant::now();
    let image: Vec<f32> = pool.install(|| {
        cams.iter()
            .enumerate()
            .flat_map(|(k, cam)| {
                let r = render(scene, &plan, cam, spp, 1, k as u64);
                r.total.pixels.into_iter().flatten().collect::<Vec<f32>>()
            })
            .collect()
    });
    let s = t.elapsed().as_secs_f64();
    Run {
        who: "sslf-sim".into(),
        spp,
        cpu_s: s,
        wall_s: s,
        image,
    }
}

/// Prints the table; errors from the peer (Mitsuba missing) are printed, not fatal.
pub fn run(geo: SceneGeometry, settings: &RenderSettings) {
    let c = Vec3::splat(1.0);
    let scene = Scene::new(geo.clone(), None, None, "m").expect("closed box");
    let plan = analyse(&scene, settings, &[c]);
    let max_depth = plan.bounces + 1;
    println!(
        "\n## Simulator against Mitsuba 3: the closed box's 6 cube faces of {SIZE}x{SIZE} from \
         its centre, {} bounces (Mitsuba path, max_depth {max_depth}, no Russian roulette)\n",
        plan.bounces
    );
    if let Err(e) = peers(&geo, &scene, settings, c, max_depth) {
        println!("Mitsuba peer not run: {e}");
    }
}

fn peers(
    geo: &SceneGeometry,
    scene: &Scene,
    settings: &RenderSettings,
    c: Vec3,
    max_depth: u32,
) -> Result<(), String> {
    let ex = Exchange::new("sim")?;
    let json = scene_json(geo, c, max_depth).to_string();
    std::fs::write(ex.path("scene.json"), json).map_err(|e| format!("scene.json: {e}"))?;
    let t = Instant::now();
    let llvm = "llvm_ad_rgb";
    let a = mitsuba(&ex, llvm, "stratified", &[REF_SPP], 1, 0, REF_PASSES)?;
    let b = mitsuba(&ex, llvm, "stratified", &[REF_SPP], 2, 0, REF_PASSES)?;
    let (a, b) = (&a[0].image, &b[0].image);
    let reference: Vec<f32> = a.iter().zip(b).map(|(x, y)| 0.5 * (x + y)).collect();
    // Var(A − B) = 2σ², and the mean of A and B has σ²/2: its noise is half their difference.
    let ref_noise = 0.5 * rms_diff(a, b);
    println!(
        "reference: Mitsuba {llvm}, stratified, 2 x {REF_PASSES} x {REF_SPP} spp, {:.1} s; mean radiance \
         {:.4}, its noise (RMS) {ref_noise:.5}\n",
        t.elapsed().as_secs_f64(),
        mean(&reference)
    );
    let mut runs: Vec<Run> = SPPS
        .iter()
        .map(|&spp| ours(scene, settings, c, spp))
        .collect();
    for (variant, threads) in [("scalar_rgb", 1), (llvm, 0)] {
        for sampler in ["independent", "stratified"] {
            runs.extend(mitsuba(&ex, variant, sampler, &SPPS, 3, threads, 1)?);
        }
    }
    let excess = |r: &Run| {
        (rms_diff(&r.image, &reference).powi(2) - ref_noise.powi(2))
            .max(0.0)
            .sqrt()
    };
    println!(
        "| renderer | spp | CPU s | wall s | samples per CPU-s | mean | RMSE | in excess of the \
         reference's noise |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    let pixels = (6 * SIZE * SIZE) as f64;
    for r in &runs {
        println!(
            "| {} | {} | {:.3} | {:.3} | {:.0} | {:.4} | {:.5} | {:.5} |",
            r.who,
            r.spp,
            r.cpu_s,
            r.wall_s,
            pixels * r.spp as f64 / r.cpu_s,
            mean(&r.image),
            rms_diff(&r.image, &reference),
            excess(r)
        );
    }
    // At equal error: for each of our renders, the CPU time each peer needs to reach its
    // excess error, read off the peer's own error-against-time curve (straight lines between
    // its renders on log-log axes; beyond its first or last render the nearest line is
    // extended, marked "~").
    let mut peers: Vec<&str> = Vec::new();
    for r in &runs {
        if r.who != "sslf-sim" && !peers.contains(&r.who.as_str()) {
            peers.push(&r.who);
        }
    }
    println!(
        "\n| sslf-sim spp | its CPU s | its excess error | peer | peer's CPU s at that error | peer / ours |"
    );
    println!("|---:|---:|---:|---|---:|---:|");
    for o in runs.iter().filter(|r| r.who == "sslf-sim") {
        let e = excess(o);
        if e <= 0.0 {
            println!(
                "| {} | {:.3} | below the reference's noise | - | - | - |",
                o.spp, o.cpu_s
            );
            continue;
        }
        for p in &peers {
            let curve: Vec<(f64, f64)> = runs
                .iter()
                .filter(|r| r.who == *p)
                .map(|r| (r.cpu_s.ln(), excess(r).max(1e-12).ln()))
                .collect();
            let (t, extrapolated) = time_at_error(&curve, e.max(1e-12).ln());
            let mark = if extrapolated { "~" } else { "" };
            println!(
                "| {} | {:.3} | {e:.5} | {p} | {mark}{:.3} | {mark}{:.2} |",
                o.spp,
                o.cpu_s,
                t.exp(),
                t.exp() / o.cpu_s
            );
        }
    }
    Ok(())
}

/// The log time at which a renderer's curve of (log time, log error), in order of time,
/// reaches log error `e`, and whether that lies outside its measured range.
fn time_at_error(curve: &[(f64, f64)], e: f64) -> (f64, bool) {
    if curve.len() < 2 {
        return (f64::NAN, true);
    }
    let seg = |(t0, e0): (f64, f64), (t1, e1): (f64, f64)| {
        if e1 == e0 {
            t1
        } else {
            t0 + (e - e0) * (t1 - t0) / (e1 - e0)
        }
    };
    for w in curve.windows(2) {
        let (lo, hi) = (w[0].1.min(w[1].1), w[0].1.max(w[1].1));
        if (lo..=hi).contains(&e) {
            return (seg(w[0], w[1]), false);
        }
    }
    let n = curve.len();
    if e > curve[0].1 {
        (seg(curve[0], curve[1]), true)
    } else {
        (seg(curve[n - 2], curve[n - 1]), true)
    }
}
