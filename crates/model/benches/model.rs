//! Single-core benchmark of the light-field model, each fast path beside its brute-force
//! reference measured in the same run.
//!
//! `cargo bench -p sslf-model --bench model` runs the quick sizes (seconds);
//! `cargo bench -p sslf-model --bench model -- --full` runs more queries (1 M kd-tree queries
//! over 1 000 probes); `-- --peers` times the kd-tree's 3-NN against scipy's cKDTree (run by
//! `python3`, or the interpreter `SSLF_PYTHON` names; `pip install scipy`) and a plain
//! hand-written kd-tree, and ray casting against Embree (`pip install embreex`), on the same
//! inputs, and checks their answers agree (`-- --peers kdtree` or `-- --peers rays`: one half).

#[path = "support/peers.rs"]
mod peers;
#[path = "support/plain_kdtree.rs"]
mod plain_kdtree;

use std::hint::black_box;
use std::time::Instant;

use glam::Vec3;
use sslf_model::idw::{IdwQuery, idw_select, idw_select_brute_force};
use sslf_model::kdtree::{KdTree, knn_brute_force};
use sslf_model::projection::from_spherical;
use sslf_model::raycast::RayCaster;
use sslf_model::table::{RadianceTable, interpolate_over_triangle};

/// Small deterministic PCG-style generator (no dependency needed for a bench).
struct Rng(u64);

impl Rng {
    fn next_u32(&mut self) -> u32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let x = ((self.0 >> 18) ^ self.0) >> 27;
        let rot = (self.0 >> 59) as u32;
        (x as u32).rotate_right(rot)
    }
    fn f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 / (1u32 << 24) as f32
    }
    fn dir_upper(&mut self) -> Vec3 {
        // Directions within θ ≤ 0.45π of +Z (a vertex's hemisphere of probes).
        let theta = 0.45 * std::f32::consts::PI * self.f32().sqrt();
        from_spherical(theta, std::f32::consts::TAU * self.f32())
    }
}

/// Nanoseconds per call of `f` over `n` calls.
fn time_ns(n: usize, mut f: impl FnMut(usize)) -> f64 {
    let t = Instant::now();
    for i in 0..n {
        f(i);
    }
    t.elapsed().as_nanos() as f64 / n as f64
}

fn row(case: &str, n: usize, reference: Option<f64>, fast: f64) {
    let (r, s) = match reference {
        Some(r) => (format!("{r:>12.1}"), format!("{:>8.1}x", r / fast)),
        None => (format!("{:>12}", "-"), format!("{:>9}", "-")),
    };
    println!(
        "| {case:<34} | {n:>7} | {r} | {fast:>10.1} | {s} | {:>12.0} |",
        1e9 / fast
    );
}

fn table(n: usize, rng: &mut Rng) -> RadianceTable {
    let dirs: Vec<Vec3> = (0..n).map(|_| rng.dir_upper()).collect();
    let rad: Vec<[f32; 3]> = (0..n)
        .map(|_| [rng.f32() * 100.0, rng.f32(), rng.f32()])
        .collect();
    RadianceTable::build(&dirs, &rad, Vec3::Z).expect("table")
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let full = args.iter().any(|a| a == "--full");
    if let Some(k) = args.iter().position(|a| a == "--peers") {
        // `--peers kdtree` or `--peers rays` runs one of the two.
        let which = args.get(k + 1).map(String::as_str);
        if which != Some("rays") {
            peers::kdtree();
        }
        if which != Some("kdtree") {
            peers::rays();
        }
        return;
    }
    // `--only <word>` runs only the sections whose name contains the word.
    let only = args
        .iter()
        .position(|a| a == "--only")
        .and_then(|k| args.get(k + 1).cloned());
    let run = |name: &str| only.as_deref().is_none_or(|w| name.contains(w));
    let scale = if full { 10 } else { 1 };
    let mut rng = Rng(0x5eed);
    println!(
        "sslf-model bench ({} mode, single core)\n",
        if full { "full" } else { "quick" }
    );
    println!(
        "| {:<34} | {:>7} | {:>12} | {:>10} | {:>9} | {:>12} |",
        "case", "n", "ref ns/op", "ns/op", "speedup", "ops/s"
    );
    println!(
        "|{:-<36}|{:-<9}|{:-<14}|{:-<12}|{:-<11}|{:-<14}|",
        "", "", "", "", "", ""
    );

    // Table build (spade Delaunay + merge + grid).
    for n in [20usize, 200, 2000]
        .into_iter()
        .filter(|_| run("table build"))
    {
        let dirs: Vec<Vec3> = (0..n).map(|_| rng.dir_upper()).collect();
        let rad: Vec<[f32; 3]> = (0..n).map(|_| [rng.f32(), rng.f32(), rng.f32()]).collect();
        let reps = (20_000 / n).max(5) * scale;
        let ns = time_ns(reps, |_| {
            black_box(RadianceTable::build(black_box(&dirs), &rad, Vec3::Z).expect("build"));
        });
        row("table build", n, None, ns);
    }

    // Table lookup at one vertex: grid point location vs testing every triangle.
    let queries: Vec<Vec3> = (0..4096).map(|_| rng.dir_upper()).collect();
    for n in [20usize, 200, 2000]
        .into_iter()
        .filter(|_| run("table lookup"))
    {
        let t = table(n, &mut rng);
        let reps = 200_000 * scale;
        let fast = time_ns(reps, |i| {
            black_box(t.lookup(black_box(queries[i & 4095])));
        });
        let bref = (2_000_000 / n).clamp(500, 100_000) * scale;
        let reference = time_ns(bref, |i| {
            black_box(t.lookup_brute_force(black_box(queries[i & 4095])));
        });
        row("table lookup (1 vertex)", n, Some(reference), fast);
    }

    // Full surface query: three vertex tables blended by barycentric weights.
    for n in [20usize, 200, 2000]
        .into_iter()
        .filter(|_| run("surface query"))
    {
        let ts = [table(n, &mut rng), table(n, &mut rng), table(n, &mut rng)];
        let w = [0.2f32, 0.3, 0.5];
        let reps = 100_000 * scale;
        let fast = time_ns(reps, |i| {
            black_box(interpolate_over_triangle(
                [&ts[0], &ts[1], &ts[2]],
                w,
                black_box(queries[i & 4095]),
            ));
        });
        let bref = (600_000 / n).clamp(200, 50_000) * scale;
        let reference = time_ns(bref, |i| {
            let q = black_box(queries[i & 4095]);
            let mut acc = [0.0f32; 3];
            for (t, wi) in ts.iter().zip(w) {
                let v = t.lookup_brute_force(q);
                for k in 0..3 {
                    acc[k] += wi * v[k];
                }
            }
            black_box(acc);
        });
        row("surface query (3 vertices)", n, Some(reference), fast);
    }

    // Ray casting: closest hit in a closed room lined with small random triangles.
    for n in [1_000usize, 100_000]
        .into_iter()
        .filter(|_| run("ray cast"))
    {
        let mut pos = Vec::new();
        let mut tris = Vec::new();
        for k in 0..n as u32 {
            let c = Vec3::new(rng.f32() * 20.0, rng.f32() * 20.0, rng.f32() * 3.0);
            let s = 0.3 / (n as f32 / 1000.0).sqrt();
            for _ in 0..3 {
                pos.push(c + Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5) * s);
            }
            tris.push([3 * k, 3 * k + 1, 3 * k + 2]);
        }
        let t0 = Instant::now();
        let rc = RayCaster::new(&pos, &tris);
        row("BVH build (obvhs)", n, None, t0.elapsed().as_nanos() as f64);
        let rays: Vec<(Vec3, Vec3)> = (0..4096)
            .map(|_| {
                let o = Vec3::new(rng.f32() * 20.0, rng.f32() * 20.0, rng.f32() * 3.0);
                (
                    o,
                    from_spherical(
                        std::f32::consts::PI * rng.f32(),
                        std::f32::consts::TAU * rng.f32(),
                    ),
                )
            })
            .collect();
        let fast = time_ns(100_000 * scale, |i| {
            let (o, d) = rays[i & 4095];
            black_box(rc.closest_hit(black_box(o), d, 30.0));
        });
        let bref = (10_000_000 / n).clamp(20, 20_000) * scale;
        let reference = time_ns(bref, |i| {
            let (o, d) = rays[i & 4095];
            black_box(rc.closest_hit_brute_force(black_box(o), d, 30.0));
        });
        row("ray closest hit", n, Some(reference), fast);
    }

    // Probe index: kd-tree 3-NN and IDW (k = 3) vs brute force, in a 20 m × 20 m × 3 m hall.
    for n in [50usize, 1000, 100_000]
        .into_iter()
        .filter(|_| run("kd-tree IDW"))
    {
        let pts: Vec<[f32; 3]> = (0..n)
            .map(|_| [rng.f32() * 20.0, rng.f32() * 20.0, rng.f32() * 3.0])
            .collect();
        let qs: Vec<Vec3> = (0..4096)
            .map(|_| Vec3::new(rng.f32() * 20.0, rng.f32() * 20.0, rng.f32() * 3.0))
            .collect();
        let t0 = Instant::now();
        let tree = KdTree::build(&pts).expect("tree");
        let build_ns = t0.elapsed().as_nanos() as f64;
        row("kd-tree build", n, None, build_ns);
        let view = tree.view();
        let d = f32::INFINITY;
        let reps = if full && n == 1000 {
            1_000_000
        } else {
            200_000 * scale
        };
        let mut out = Vec::with_capacity(8);
        let t_all = Instant::now();
        let fast = time_ns(reps, |i| {
            view.knn(black_box(qs[i & 4095]), 3, d, &mut out);
            black_box(&out);
        });
        let total = t_all.elapsed().as_secs_f64();
        let bref = (20_000_000 / n).clamp(100, 200_000) * scale;
        let reference = time_ns(bref, |i| {
            black_box(knn_brute_force(&pts, black_box(qs[i & 4095]), 3, d));
        });
        row("kd-tree 3-NN", n, Some(reference), fast);
        if full && n == 1000 {
            println!("|   (1 M 3-NN queries over 1 000 probes: {total:.3} s total)");
        }
        // IDW with k = 3 and max distance 4 m, weights included (no occlusion caster).
        let q = IdwQuery::new(3, 4.0, 20.0);
        let mut scratch = Vec::new();
        let mut samples = Vec::new();
        let pos = |i: u32| pts.get(i as usize).map(|p| Vec3::from_array(*p));
        let fast = time_ns(reps.min(200_000 * scale), |i| {
            black_box(idw_select(
                &view,
                None,
                pos,
                black_box(qs[i & 4095]),
                &q,
                &mut scratch,
                &mut samples,
            ));
        });
        let reference = time_ns(bref, |i| {
            black_box(idw_select_brute_force(
                &pts,
                None,
                black_box(qs[i & 4095]),
                &q,
                &mut samples,
            ));
        });
        row("IDW k=3 (d = 4 m)", n, Some(reference), fast);
    }
}
