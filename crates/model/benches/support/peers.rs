//! The model bench's rows beside other libraries (`-- --peers`): the kd-tree against scipy's
//! cKDTree and a plain hand-written tree, ray casting against Embree. The peers run in Python
//! (`python3`, or the interpreter `SSLF_PYTHON` names) on inputs written to a temporary folder,
//! each the same as ours; their answers come back and are compared.

use std::hint::black_box;
use std::time::Instant;

use glam::Vec3;
use sslf_model::kdtree::KdTree;
use sslf_model::projection::from_spherical;
use sslf_model::raycast::RayCaster;

#[path = "exchange.rs"]
mod exchange;

use exchange::Exchange;

use super::Rng;
use super::plain_kdtree::PlainKdTree;

/// Timed passes per measurement; the best is reported.
const ROUNDS: usize = 5;

fn f32_bytes(x: f32) -> [u8; 4] {
    x.to_le_bytes()
}

fn u32_bytes(x: u32) -> [u8; 4] {
    x.to_le_bytes()
}

/// Nanoseconds per item of the best of [`ROUNDS`] passes of `f` over `items` items.
fn best_of(items: usize, mut f: impl FnMut()) -> f64 {
    (0..ROUNDS)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_nanos() as f64 / items as f64
        })
        .fold(f64::INFINITY, f64::min)
}

/// The kd-tree's 3-NN beside its peers: scipy's cKDTree (one worker) and the plain tree of
/// `support/plain_kdtree.rs`, 1 000 probes in the hall, 1 M queries (4 096 distinct ones
/// repeated); the answers of the distinct queries compared.
pub fn kdtree() {
    const N: usize = 1000;
    const DISTINCT: usize = 4096;
    const QUERIES: usize = 1_000_000;
    let mut rng = Rng(0x5eed);
    let mut hall = || [rng.f32() * 20.0, rng.f32() * 20.0, rng.f32() * 3.0];
    let pts: Vec<[f32; 3]> = (0..N).map(|_| hall()).collect();
    let qs: Vec<[f32; 3]> = (0..DISTINCT).map(|_| hall()).collect();

    let t0 = Instant::now();
    let tree = KdTree::build(&pts).expect("tree");
    let ours_build = t0.elapsed().as_nanos() as f64;
    let view = tree.view();
    let mut out = Vec::with_capacity(4);
    let ours = best_of(QUERIES, || {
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
    let plain = PlainKdTree::build(&pts);
    let plain_build = t0.elapsed().as_nanos() as f64;
    let plain_ns = best_of(QUERIES, || {
        for i in 0..QUERIES {
            black_box(plain.knn3(black_box(qs[i % DISTINCT])));
        }
    });
    let plain_agree = qs
        .iter()
        .zip(&ours_ids)
        .filter(|(q, o)| plain.knn3(**q).map(|b| b.1) == **o)
        .count();

    let scipy = scipy_knn3(&pts, &qs, QUERIES);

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
    println!();
}

/// Runs `peers/kdtree_scipy.py` on the same probes and queries: (build ns, ns per query, the
/// 3 probes of each distinct query).
fn scipy_knn3(
    pts: &[[f32; 3]],
    qs: &[[f32; 3]],
    queries: usize,
) -> Result<(f64, f64, Vec<[u32; 3]>), String> {
    let ex = Exchange::new("kdtree")?;
    ex.write("points.f32", pts, f32_bytes)?;
    ex.write("queries.f32", qs, f32_bytes)?;
    let path = |n: &str| ex.path(n).display().to_string();
    let args = [
        path("points.f32"),
        path("queries.f32"),
        path("ids.u32"),
        queries.to_string(),
        ROUNDS.to_string(),
    ];
    let nums = ex.run("kdtree_scipy.py", &args, "pip install scipy")?;
    let [build, ns] = nums[..] else {
        return Err(format!("expected 2 numbers, got {nums:?}"));
    };
    let ids = ex
        .read("ids.u32")?
        .chunks_exact(12)
        .map(|c| {
            let u = |k: usize| u32::from_le_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]);
            [u(0), u(4), u(8)]
        })
        .collect();
    Ok((build, ns, ids))
}

/// A mesh of the ray rows with its rays: origins inside it, directions uniform on the sphere.
struct RayCase {
    name: &'static str,
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    rays: Vec<(Vec3, Vec3)>,
    /// The closest hit's search distance (every ray of a closed mesh hits within it).
    t_closest: f32,
}

/// The repository's Stanford bunny (`samples/room/bunny.obj`, 3 674 triangles), read with a
/// minimal OBJ reader (vertices and triangular faces only, which is all it holds).
fn bunny() -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../samples/room/bunny.obj");
    let text = std::fs::read_to_string(path).expect("samples/room/bunny.obj");
    let (mut v, mut f) = (Vec::new(), Vec::new());
    for line in text.lines() {
        let mut w = line.split_whitespace();
        match w.next() {
            Some("v") => {
                let c: Vec<f32> = w.take(3).map(|x| x.parse().expect("vertex")).collect();
                v.push(Vec3::new(c[0], c[1], c[2]));
            }
            Some("f") => {
                let c: Vec<u32> = w
                    .take(3)
                    .map(|x| {
                        x.split('/')
                            .next()
                            .and_then(|i| i.parse::<u32>().ok())
                            .expect("face")
                            - 1
                    })
                    .collect();
                f.push([c[0], c[1], c[2]]);
            }
            _ => {}
        }
    }
    (v, f)
}

/// 27 bunnies on a 3 × 3 × 3 grid inside a closed box (12 triangles), and a soup of 100 000
/// small random triangles in a 20 m × 20 m × 3 m hall (the quick bench's ray case).
fn ray_cases(rays: usize) -> Vec<RayCase> {
    let mut rng = Rng(0x7a5);
    let dir = |rng: &mut Rng| {
        from_spherical(
            (1.0 - 2.0 * rng.f32()).clamp(-1.0, 1.0).acos(),
            std::f32::consts::TAU * rng.f32(),
        )
    };
    // Bunnies, each scaled to 0.8 of a 1 m cell, in a 3 m box.
    let (bv, bf) = bunny();
    let (lo, hi) = bv.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(l, h), p| (l.min(*p), h.max(*p)),
    );
    let scale = 0.8 / (hi - lo).max_element();
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for cell in 0..27u32 {
        let at = Vec3::new((cell % 3) as f32, (cell / 3 % 3) as f32, (cell / 9) as f32) + 0.5;
        let base = positions.len() as u32;
        positions.extend(bv.iter().map(|p| (*p - (lo + hi) * 0.5) * scale + at));
        triangles.extend(bf.iter().map(|t| t.map(|i| i + base)));
    }
    let base = positions.len() as u32;
    for k in 0..8u32 {
        positions.push(Vec3::new((k & 1) as f32, (k >> 1 & 1) as f32, (k >> 2) as f32) * 3.0);
    }
    for q in [
        [0, 1, 3, 2],
        [4, 6, 7, 5],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 5, 7, 3],
    ] {
        triangles.push([q[0], q[1], q[2]].map(|i| i + base));
        triangles.push([q[0], q[2], q[3]].map(|i| i + base));
    }
    let box_rays = (0..rays)
        .map(|_| {
            (
                Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 3.0,
                dir(&mut rng),
            )
        })
        .collect();
    let bunnies = RayCase {
        name: "27 bunnies in a box",
        positions,
        triangles,
        rays: box_rays,
        t_closest: 100.0,
    };
    // The soup.
    let n = 100_000u32;
    let s = 0.3 / (n as f32 / 1000.0).sqrt();
    let mut positions = Vec::new();
    for _ in 0..n {
        let c = Vec3::new(rng.f32() * 20.0, rng.f32() * 20.0, rng.f32() * 3.0);
        for _ in 0..3 {
            positions.push(c + Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5) * s);
        }
    }
    let triangles = (0..n).map(|k| [3 * k, 3 * k + 1, 3 * k + 2]).collect();
    let soup_rays = (0..rays)
        .map(|_| {
            let o = Vec3::new(rng.f32() * 20.0, rng.f32() * 20.0, rng.f32() * 3.0);
            (o, dir(&mut rng))
        })
        .collect();
    let soup = RayCase {
        name: "100 000-triangle soup",
        positions,
        triangles,
        rays: soup_rays,
        t_closest: 30.0,
    };
    vec![bunnies, soup]
}

/// Ray casting beside Embree (through embreex): closest hit and occlusion within 1, 1 M rays
/// a mesh, one thread; the answers compared ray by ray.
pub fn rays() {
    const RAYS: usize = 1_000_000;
    const T_OCCLUDED: f32 = 1.0;
    println!("ray casting beside Embree (embreex): {RAYS} rays a mesh from inside it, directions");
    println!(
        "uniform; closest hit, and occlusion within t <= {T_OCCLUDED}; one thread, best of {ROUNDS}"
    );
    println!(
        "(ours: the batch queries, as Embree is called; one by one: a call a ray, and the batch's\n\
         rate to it; the ratio is the batch's to Embree's rate; same answer: the batch's against\n\
         Embree's, and against one by one's)\n"
    );
    println!(
        "| {:<22} | {:>9} | {:<9} | {:>10} | {:>16} | {:>12} | {:>7} | {:>15} | {:>9} |",
        "mesh",
        "triangles",
        "query",
        "ours Mr/s",
        "one by one",
        "Embree Mr/s",
        "ratio",
        "same answer",
        "as 1 by 1"
    );
    println!(
        "|{:-<24}|{:-<11}|{:-<11}|{:-<12}|{:-<18}|{:-<14}|{:-<9}|{:-<17}|{:-<11}|",
        "", "", "", "", "", "", "", "", ""
    );
    for case in ray_cases(RAYS) {
        let t0 = Instant::now();
        let rc = RayCaster::new(&case.positions, &case.triangles);
        let build_ms = t0.elapsed().as_secs_f64() * 1e3;
        let mut hits = Vec::with_capacity(RAYS);
        let mut occluded = Vec::with_capacity(RAYS);
        let closest_ns = best_of(RAYS, || {
            rc.closest_hits(black_box(&case.rays), case.t_closest, &mut hits);
            black_box(&hits);
        });
        let occluded_ns = best_of(RAYS, || {
            rc.occlusions(black_box(&case.rays), T_OCCLUDED, &mut occluded);
            black_box(&occluded);
        });
        let single_closest_ns = best_of(RAYS, || {
            for (o, d) in &case.rays {
                black_box(rc.closest_hit(*o, *d, case.t_closest));
            }
        });
        let single_occluded_ns = best_of(RAYS, || {
            for (o, d) in &case.rays {
                black_box(rc.occluded(*o, *d, T_OCCLUDED));
            }
        });
        let ours_t: Vec<f32> = hits
            .iter()
            .map(|h| h.map_or(f32::INFINITY, |h| h.t))
            .collect();
        let as_single_t = case
            .rays
            .iter()
            .zip(&hits)
            .filter(|((o, d), h)| rc.closest_hit(*o, *d, case.t_closest) == **h)
            .count();
        let as_single_occ = case
            .rays
            .iter()
            .zip(&occluded)
            .filter(|((o, d), a)| rc.occluded(*o, *d, T_OCCLUDED) == **a)
            .count();
        let peer = embree(&case, T_OCCLUDED);
        let ratio = |ours: f64, theirs: Option<f64>| {
            theirs.map_or("-".to_string(), |t| format!("{:.2}x", t / ours))
        };
        let peer_ok = peer.as_ref().ok();
        let same_t = peer_ok.map(|p| {
            ours_t
                .iter()
                .zip(&p.t)
                .filter(|(a, b)| a == b || (**a - **b).abs() <= 1e-4 * a.max(1.0))
                .count()
        });
        let same_occ = peer_ok.map(|p| {
            occluded
                .iter()
                .zip(&p.occluded)
                .filter(|(a, b)| a == b)
                .count()
        });
        let rows = [
            (
                "closest",
                closest_ns,
                single_closest_ns,
                peer_ok.map(|p| p.closest_ns),
                same_t,
                as_single_t,
            ),
            (
                "occluded",
                occluded_ns,
                single_occluded_ns,
                peer_ok.map(|p| p.occluded_ns),
                same_occ,
                as_single_occ,
            ),
        ];
        for (query, ns, single_ns, theirs, same, as_single) in rows {
            println!(
                "| {:<22} | {:>9} | {query:<9} | {:>10.3} | {:>16} | {:>12} | {:>7} | {:>15} | {:>9} |",
                case.name,
                case.triangles.len(),
                1e3 / ns,
                format!("{:.3} ({:.2}x)", 1e3 / single_ns, single_ns / ns),
                theirs.map_or("-".to_string(), |t| format!("{:.3}", 1e3 / t)),
                ratio(ns, theirs),
                same.map_or("-".to_string(), |s| format!("{s}/{RAYS}")),
                if as_single == RAYS {
                    "all".to_string()
                } else {
                    format!("{as_single}")
                },
            );
        }
        println!(
            "|   build: ours {build_ms:.1} ms ({}){}",
            rc.structure(),
            peer_ok.map_or(String::new(), |p| format!(
                ", Embree {:.1} ms",
                p.build_ns / 1e6
            ))
        );
        if let Err(e) = &peer {
            println!("|   Embree: not run ({e})");
        }
    }
    println!();
}

/// Embree's answers and times on a case.
struct EmbreeRun {
    build_ns: f64,
    closest_ns: f64,
    occluded_ns: f64,
    /// Closest hit distance per ray (infinity: a miss).
    t: Vec<f32>,
    occluded: Vec<bool>,
}

fn embree(case: &RayCase, t_occluded: f32) -> Result<EmbreeRun, String> {
    let ex = Exchange::new("rays")?;
    let pos: Vec<[f32; 3]> = case.positions.iter().map(|p| p.to_array()).collect();
    ex.write("positions.f32", &pos, f32_bytes)?;
    ex.write("triangles.u32", &case.triangles, u32_bytes)?;
    let origins: Vec<[f32; 3]> = case.rays.iter().map(|r| r.0.to_array()).collect();
    let dirs: Vec<[f32; 3]> = case.rays.iter().map(|r| r.1.to_array()).collect();
    ex.write("origins.f32", &origins, f32_bytes)?;
    ex.write("dirs.f32", &dirs, f32_bytes)?;
    let args = [
        ex.dir().display().to_string(),
        case.t_closest.to_string(),
        t_occluded.to_string(),
        ROUNDS.to_string(),
    ];
    let nums = ex.run("rays_embree.py", &args, "pip install embreex")?;
    let [build_ns, closest_ns, occluded_ns] = nums[..] else {
        return Err(format!("expected 3 numbers, got {nums:?}"));
    };
    let t = ex
        .read("embree_t.f32")?
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    let occluded = ex
        .read("embree_occluded.u8")?
        .iter()
        .map(|&b| b != 0)
        .collect();
    Ok(EmbreeRun {
        build_ns,
        closest_ns,
        occluded_ns,
        t,
        occluded,
    })
}
