//! The C ABI's cost: batched queries per second through the `extern "C"` entry points (their
//! C signatures: pointer checks, slices, panic guard, the query layer) against the same
//! queries through the reader's Rust API in one run, one thread, batches of 10 000 (issue 13
//! asks under 5 %). On the tests' small room by default, or on any container:
//!
//! `cargo bench -p sslf-capi --bench capi [-- --file $PWD/out/sample/sample.sslf] [--batch N]`
//! (cargo runs benches in the crate's folder: a relative `--file` is taken from there).
// Calling the C entry points from Rust is `unsafe`, as it is from C.
#![allow(unsafe_code)]

#[path = "../tests/common/mod.rs"]
mod common;

use std::ffi::CString;
use std::time::Instant;

use glam::Vec3;
use sslf::ffi::*;
use sslf_reader::LightFieldQuery;
use sslf_reader::query::Source;
use sslf_reader::radiance::Scratch;

/// One kind of query: its C batch, the query layer's batch it wraps, and the reader's Rust
/// API in a loop writing the same arrays, each run over the whole batch.
struct Case<'a> {
    name: &'static str,
    c: Box<dyn Fn() + 'a>,
    layer: Box<dyn Fn() + 'a>,
    rust: Box<dyn Fn() + 'a>,
}

/// A batch of the query layer writing radiance and sources.
type LayerBatch<'a> = dyn Fn(&mut [[f32; 3]], &mut [u8]) -> sslf_reader::Result<()> + 'a;

/// Seconds `f` takes, the least of `rounds` runs.
fn best(rounds: usize, f: &dyn Fn()) -> f64 {
    (0..rounds)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let n: usize = arg("--batch").map_or(10_000, |s| s.parse().expect("--batch N"));
    let dir = tempfile::tempdir().unwrap();
    let path = arg("--file").map_or_else(|| common::write(dir.path(), true), Into::into);

    let q = LightFieldQuery::open(&path).unwrap_or_else(|e| {
        eprintln!(
            "cannot open {} (relative to crates/capi): {e}",
            path.display()
        );
        std::process::exit(2)
    });
    let scene = q.scene();
    let resolver = q.resolver();
    let cpath = CString::new(path.to_str().unwrap()).unwrap();
    let mut file = std::ptr::null_mut();
    // SAFETY: a NUL-terminated path and a writable handle slot.
    assert_eq!(unsafe { sslf_open(cpath.as_ptr(), &mut file) }, SSLF_OK);
    let file = file as *const sslf_file;

    // Queries drawn inside the mesh's bounding box.
    let (lo, hi) = scene.mesh.positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let mut rng = common::Lcg(42);
    let mut point = || {
        let u = Vec3::new(rng.next(), rng.next(), rng.next());
        (lo + (hi - lo) * (0.1 + 0.8 * u)).to_array()
    };
    let points: Vec<[f32; 3]> = (0..n).map(|_| point()).collect();
    let mut rng = common::Lcg(43);
    let dirs: Vec<[f32; 3]> = (0..n).map(|_| rng.dir()).collect();
    let weights: Vec<[f32; 3]> = (0..n).map(|_| rng.weights()).collect();
    let mut verts: Vec<u32> = scene.tables.keys().copied().collect();
    verts.sort_unstable();
    let verts: Vec<u32> = (0..n).map(|i| verts[i % verts.len()]).collect();
    let lights: Vec<u32> = (0..scene.light_triangle.len() as u32)
        .filter(|&t| scene.light_triangle[t as usize])
        .collect();
    let light_tris: Vec<u32> = (0..n).map(|i| lights[i % lights.len()]).collect();
    let nt = scene.mesh.triangles.len() as u32;
    let tris: Vec<u32> = (0..n as u32).map(|i| (i * 7919) % nt).collect();
    let k = q.settings().k;
    let d = q.settings().max_distance;

    let rgb = std::cell::RefCell::new(vec![[0f32; 3]; n]);
    let src = std::cell::RefCell::new(vec![0u8; n]);
    let knn_out = std::cell::RefCell::new((vec![0u32; n * k], vec![0f32; n * k], vec![0u32; n]));
    let knn_out2 = std::cell::RefCell::new((vec![0u32; n * k], vec![0f32; n * k], vec![0u32; n]));
    let flat = |v: &[[f32; 3]]| v.as_ptr() as *const f32;
    let out = |f: &dyn Fn(*mut f32, *mut u8) -> sslf_status| {
        let (mut r, mut s) = (rgb.borrow_mut(), src.borrow_mut());
        assert_eq!(f(r.as_mut_ptr() as *mut f32, s.as_mut_ptr()), SSLF_OK);
    };
    let rgb2 = std::cell::RefCell::new(vec![[0f32; 3]; n]);
    let src2 = std::cell::RefCell::new(vec![0u8; n]);
    // The Rust API's answers written as the C ABI writes them.
    let keep = |i: usize, v: Option<[f32; 3]>, code: u8| {
        rgb2.borrow_mut()[i] = v.unwrap_or([0.0; 3]);
        src2.borrow_mut()[i] = if v.is_some() { code } else { 0 };
    };
    let layer = |f: &LayerBatch| {
        let (mut r, mut s) = (rgb.borrow_mut(), src.borrow_mut());
        f(&mut r, &mut s).unwrap();
    };
    // SAFETY (every C call below): the arrays hold n queries, the outputs are distinct.
    let cases = vec![
        Case {
            name: "vertex table",
            c: Box::new(|| {
                out(&|r, s| unsafe {
                    sslf_vertex_radiance_batch(file, n, verts.as_ptr(), flat(&dirs), r, s)
                })
            }),
            layer: Box::new(|| layer(&|r, s| q.vertex_radiance(&verts, &dirs, r, Some(s)))),
            rust: Box::new(|| {
                for i in 0..n {
                    let v = scene.tables.get(&verts[i]);
                    keep(i, v.map(|t| t.lookup(Vec3::from_array(dirs[i]))), 1);
                }
            }),
        },
        Case {
            name: "light surface",
            c: Box::new(|| {
                out(&|r, s| unsafe {
                    sslf_surface_radiance_batch(
                        file,
                        n,
                        light_tris.as_ptr(),
                        flat(&weights),
                        flat(&dirs),
                        r,
                        s,
                    )
                })
            }),
            layer: Box::new(|| {
                layer(&|r, s| q.surface_radiance(&light_tris, &weights, &dirs, r, Some(s)))
            }),
            rust: Box::new(|| {
                for i in 0..n {
                    let t = light_tris[i];
                    let ok = scene.light_triangle[t as usize];
                    keep(
                        i,
                        ok.then(|| {
                            resolver.light_radiance(t, weights[i], Vec3::from_array(dirs[i]))
                        })
                        .flatten(),
                        1,
                    );
                }
            }),
        },
        Case {
            name: "hit point (Eq. 6)",
            c: Box::new(|| {
                out(&|r, s| unsafe {
                    sslf_hit_radiance_batch(
                        file,
                        n,
                        flat(&points),
                        tris.as_ptr(),
                        flat(&weights),
                        0,
                        r,
                        s,
                    )
                })
            }),
            layer: Box::new(|| {
                layer(&|r, s| q.hit_radiance(&points, &tris, &weights, false, r, Some(s)))
            }),
            rust: Box::new(|| {
                let mut scratch = Scratch::default();
                for i in 0..n {
                    let v = Vec3::from_array(points[i]);
                    let r = q.hit_at(v, tris[i], weights[i]).map(|(dir, hit)| {
                        resolver.resolve(v, dir, Some(&hit), false, &mut scratch)
                    });
                    let code = r.map_or(0, |r| Source::from(r.source).code());
                    keep(i, r.and_then(|r| r.radiance), code);
                }
            }),
        },
        Case {
            name: "ray",
            c: Box::new(|| {
                out(&|r, s| unsafe {
                    sslf_ray_radiance_batch(file, n, flat(&points), flat(&dirs), 0, r, s)
                })
            }),
            layer: Box::new(|| layer(&|r, s| q.ray_radiance(&points, &dirs, false, r, Some(s)))),
            rust: Box::new(|| {
                let mut scratch = Scratch::default();
                for i in 0..n {
                    let d = Vec3::from_array(dirs[i]).normalize();
                    let o = Vec3::from_array(points[i]);
                    let r = resolver.radiance(o, d, &mut scratch);
                    keep(i, r.radiance, Source::from(r.source).code());
                }
            }),
        },
        Case {
            name: "k nearest probes",
            c: Box::new(|| {
                let mut o = knn_out.borrow_mut();
                let (p, dd, c) = &mut *o;
                let s = unsafe {
                    sslf_nearest_probes_batch(
                        file,
                        n,
                        flat(&points),
                        k as u32,
                        d,
                        p.as_mut_ptr(),
                        dd.as_mut_ptr(),
                        c.as_mut_ptr(),
                    )
                };
                assert_eq!(s, SSLF_OK);
            }),
            layer: Box::new(|| {
                let mut o = knn_out.borrow_mut();
                let (p, dd, c) = &mut *o;
                q.nearest_probes(&points, k, d, p, Some(dd), c).unwrap();
            }),
            rust: Box::new(|| {
                let tree = scene.tree().unwrap();
                let mut found = Vec::new();
                let mut o = knn_out2.borrow_mut();
                let (p, dd, c) = &mut *o;
                for (i, pt) in points.iter().enumerate() {
                    tree.knn(Vec3::from_array(*pt), k, d, &mut found);
                    c[i] = found.len() as u32;
                    for j in 0..k {
                        let nb = found.get(j);
                        p[i * k + j] = nb.map_or(u32::MAX, |nb| nb.probe);
                        dd[i * k + j] = nb.map_or(f32::INFINITY, |nb| nb.dist2.sqrt());
                    }
                }
            }),
        },
    ];

    println!(
        "C ABI against the Rust API, {n} queries a batch, one thread, best of 5 ({})",
        path.display()
    );
    println!(
        "{:<20} {:>13} {:>13} {:>13} {:>9} {:>9}",
        "query", "C ABI q/s", "layer q/s", "Rust q/s", "C/Rust", "C/layer"
    );
    for case in &cases {
        // Warm: the distant-light map, the pixel tests and the decoded probes are kept.
        (case.c)();
        (case.layer)();
        (case.rust)();
        let (mut tc, mut tl, mut tr) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
        for _ in 0..5 {
            tc = tc.min(best(1, &*case.c));
            tl = tl.min(best(1, &*case.layer));
            tr = tr.min(best(1, &*case.rust));
        }
        println!(
            "{:<20} {:>13.0} {:>13.0} {:>13.0} {:>8.3}x {:>8.3}x",
            case.name,
            n as f64 / tc,
            n as f64 / tl,
            n as f64 / tr,
            tc / tr,
            tc / tl
        );
    }
    // The three ways gave the same answers (the last case run of each writes its arrays).
    assert_eq!(knn_out.borrow().0, knn_out2.borrow().0);
    assert_eq!(*rgb.borrow(), *rgb2.borrow());
    assert_eq!(*src.borrow(), *src2.borrow());
    // SAFETY: the handle from `sslf_open`, closed once, no call in flight.
    unsafe { sslf_close(file as *mut sslf_file) };
}
