//! Single-core benchmark of the light-field model, each fast path beside its brute-force
//! reference measured in the same run.
//!
//! `cargo bench -p sslf-model --bench model` runs the quick sizes (seconds);
//! `cargo bench -p sslf-model --bench model -- --full` runs more queries (1 M kd-tree queries
//! over 1 000 probes); `-- --peers` times the kd-tree's 3-NN against scipy's cKDTree (run by
//! `python3`, or the interpreter `SSLF_PYTHON` names; `pip install scipy`) and a plain
//! hand-written kd-tree on the same probes and queries, and checks their answers agree.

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
    if args.iter().any(|a| a == "--peers") {
        kdtree_peers();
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

/// The kd-tree's 3-NN beside its peers: scipy's cKDTree (one worker) and the plain tree of
/// `support/plain_kdtree.rs`, 1 000 probes in the hall, 1 M queries (4 096 distinct ones
/// repeated), best of 5 passes each; the answers of the distinct queries compared.
fn kdtree_peers() {
    const N: usize = 1000;
    const DISTINCT: usize = 4096;
    const QUERIES: usize = 1_000_000;
    const ROUNDS: usize = 5;
    let mut rng = Rng(0x5eed);
    let pts: Vec<[f32; 3]> = (0..N)
        .map(|_| [rng.f32() * 20.0, rng.f32() * 20.0, rng.f32() * 3.0])
        .collect();
    let qs: Vec<[f32; 3]> = (0..DISTINCT)
        .map(|_| [rng.f32() * 20.0, rng.f32() * 20.0, rng.f32() * 3.0])
        .collect();
    let best_of = |f: &mut dyn FnMut()| {
        (0..ROUNDS)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_nanos() as f64 / QUERIES as f64
            })
            .fold(f64::INFINITY, f64::min)
    };

    let t0 = Instant::now();
    let tree = KdTree::build(&pts).expect("tree");
    let ours_build = t0.elapsed().as_nanos() as f64;
    let view = tree.view();
    let mut out = Vec::with_capacity(4);
    let ours = best_of(&mut || {
        for i in 0..QUERIES {
            view.knn(
                Vec3::from_array(black_box(qs[i % DISTINCT])),
                3,
                f32::INFINITY,
                &mut out,
            );
            black_box(&out);
        }
    });
    let ours_ids: Vec<[u32; 3]> = qs
        .iter()
        .map(|q| {
            let r = view.knn_vec(Vec3::from_array(*q), 3, f32::INFINITY);
            [r[0].probe, r[1].probe, r[2].probe]
        })
        .collect();

    let t0 = Instant::now();
    let plain = plain_kdtree::PlainKdTree::build(&pts);
    let plain_build = t0.elapsed().as_nanos() as f64;
    let plain_ns = best_of(&mut || {
        for i in 0..QUERIES {
            black_box(plain.knn3(black_box(qs[i % DISTINCT])));
        }
    });
    let plain_agree = qs
        .iter()
        .zip(&ours_ids)
        .filter(|(q, o)| plain.knn3(**q).map(|b| b.1) == **o)
        .count();

    let scipy = scipy_knn3(&pts, &qs, QUERIES, ROUNDS);

    println!(
        "kd-tree 3-NN beside its peers: {N} probes in a 20 m x 20 m x 3 m hall, {QUERIES} queries"
    );
    println!("({DISTINCT} distinct, uniform in the hall), one thread, best of {ROUNDS} passes\n");
    println!(
        "| {:<34} | {:>10} | {:>8} | {:>10} | {:>9} | {:>13} |",
        "tree", "build us", "ns/query", "M q/s", "vs scipy", "same 3 probes"
    );
    println!(
        "|{:-<36}|{:-<12}|{:-<10}|{:-<12}|{:-<11}|{:-<15}|",
        "", "", "", "", "", ""
    );
    let peer_ns = scipy.as_ref().ok().map(|s| s.1);
    let line = |name: &str, build: f64, ns: f64, agree: String| {
        let ratio = peer_ns.map_or("-".to_string(), |p| format!("{:.2}x", p / ns));
        println!(
            "| {name:<34} | {:>10.1} | {ns:>8.1} | {:>10.2} | {ratio:>9} | {agree:>13} |",
            build / 1e3,
            1e3 / ns
        );
    };
    line("sslf (implicit-median-v1)", ours_build, ours, "-".into());
    line(
        "plain hand-written (support/)",
        plain_build,
        plain_ns,
        format!("{plain_agree}/{DISTINCT}"),
    );
    match scipy {
        Ok((build, ns, ids)) => {
            let agree = ids.iter().zip(&ours_ids).filter(|(s, o)| s == o).count();
            line(
                "scipy cKDTree (workers=1)",
                build,
                ns,
                format!("{agree}/{DISTINCT}"),
            );
        }
        Err(e) => println!("| scipy cKDTree: not run ({e})"),
    }
}

/// Runs `peers/kdtree_scipy.py` on the same probes and queries: (build ns, ns per query, the
/// 3 probes of each distinct query).
fn scipy_knn3(
    pts: &[[f32; 3]],
    qs: &[[f32; 3]],
    queries: usize,
    rounds: usize,
) -> Result<(f64, f64, Vec<[u32; 3]>), String> {
    let dir = std::env::temp_dir().join(format!("sslf-kdtree-peer-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let write = |name: &str, v: &[[f32; 3]]| {
        let bytes: Vec<u8> = v.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        std::fs::write(dir.join(name), bytes)
    };
    write("points.f32", pts).map_err(|e| e.to_string())?;
    write("queries.f32", qs).map_err(|e| e.to_string())?;
    let python = std::env::var("SSLF_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/peers/kdtree_scipy.py");
    let run = std::process::Command::new(&python)
        .arg(script)
        .arg(dir.join("points.f32"))
        .arg(dir.join("queries.f32"))
        .arg(dir.join("ids.u32"))
        .arg(queries.to_string())
        .arg(rounds.to_string())
        .output()
        .map_err(|e| format!("{python}: {e}"))?;
    let result = (|| {
        if !run.status.success() {
            let err = String::from_utf8_lossy(&run.stderr);
            return Err(format!(
                "{python} failed: {} (pip install scipy, or set SSLF_PYTHON)",
                err.lines().last().unwrap_or("")
            ));
        }
        let text = String::from_utf8_lossy(&run.stdout);
        let mut it = text.split_whitespace().map(str::parse::<f64>);
        let (Some(Ok(build)), Some(Ok(ns))) = (it.next(), it.next()) else {
            return Err(format!("unexpected output {text:?}"));
        };
        let raw = std::fs::read(dir.join("ids.u32")).map_err(|e| e.to_string())?;
        let ids = raw
            .chunks_exact(12)
            .map(|c| {
                let u = |k: usize| u32::from_le_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]);
                [u(0), u(4), u(8)]
            })
            .collect();
        Ok((build, ns, ids))
    })();
    let _ = std::fs::remove_dir_all(&dir);
    result
}
