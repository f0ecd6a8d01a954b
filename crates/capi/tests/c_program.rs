//! The C program `tests/c/sslf_test.c`, built with the system C compiler against
//! `include/sslf.h` and `libsslf.a`, opens a small container, reads its mesh, makes every
//! query single and batched (also from 4 threads at once) and compares each answer, to the
//! bit, with the Rust reader's answers for the same queries written here; it also opens a
//! missing, a truncated and a damaged file. It runs on a room open to the sky (rays leaving
//! through the opening, the distant-light map) and on the same room closed; then on the closed
//! room under valgrind (required under `CI=true`: solving the map takes a minute there), which
//! must report no invalid access and no leak.

mod common;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

use glam::Vec3;
use sslf_reader::LightFieldQuery;
use sslf_reader::radiance::{ResolveSettings, Scratch};

use common::Lcg;

/// Little-endian writer of the expected-answers file (layout read by `sslf_test.c`).
#[derive(Default)]
struct Out(Vec<u8>);

impl Out {
    fn u32s(&mut self, v: impl IntoIterator<Item = u32>) {
        for x in v {
            self.0.extend(x.to_le_bytes());
        }
    }
    fn f32s(&mut self, v: impl IntoIterator<Item = f32>) {
        for x in v {
            self.0.extend(x.to_le_bytes());
        }
    }
    fn triples(&mut self, v: &[[f32; 3]]) {
        self.f32s(v.iter().flatten().copied());
    }
    /// Bytes, padded to 4.
    fn bytes(&mut self, v: &[u8]) {
        self.0.extend(v);
        self.0.resize(self.0.len().next_multiple_of(4), 0);
    }
}

/// Radiance and source code of one answer, as the C ABI writes it.
fn answer(r: Option<[f32; 3]>, code: u8) -> ([f32; 3], u8) {
    match r {
        Some(v) => (v, code),
        None => ([0.0; 3], 0),
    }
}

/// Writes the queries and the Rust reader's answers for `path`; returns the file.
fn expected(path: &Path, open: bool) -> PathBuf {
    let q = LightFieldQuery::open(path).unwrap();
    // The container's own k and d, stated independently of `ResolveSettings::stored`.
    assert_eq!(q.settings(), ResolveSettings::new(3, 1.2));
    let scene = q.scene();
    let lf = scene.light_field();
    let resolver = q.resolver();
    let mut o = Out::default();
    o.0.extend(b"SSLFQ1\0\0");
    let mesh = lf.mesh().unwrap();
    let flags = lf.light_source_triangles().unwrap();
    o.u32s([mesh.positions.len() as u32, mesh.triangles.len() as u32]);
    o.f32s(mesh.positions.iter().flat_map(|p| p.to_array()));
    o.f32s(mesh.normals.iter().flat_map(|p| p.to_array()));
    o.u32s(mesh.triangles.iter().flatten().copied());
    o.bytes(&flags.iter().map(|&f| u8::from(f)).collect::<Vec<_>>());
    let lights = scene.light_triangle.iter().filter(|&&l| l).count();
    assert_eq!(lights, 1);
    o.u32s([
        3,
        lights as u32,
        scene.tables.len() as u32,
        scene.probes.len() as u32,
    ]);
    o.f32s([1.2]);

    let mut rng = Lcg(7);
    // Vertex tables: every table's vertex, one without a table, one past the mesh.
    let mut verts: Vec<u32> = scene.tables.keys().copied().collect();
    verts.sort_unstable();
    let verts: Vec<u32> = (0..16)
        .map(|i| verts[i % verts.len()])
        .chain([0, u32::MAX])
        .collect();
    let dirs: Vec<[f32; 3]> = verts.iter().map(|_| rng.dir()).collect();
    let (rgb, src): (Vec<_>, Vec<_>) = verts
        .iter()
        .zip(&dirs)
        .map(|(v, d)| {
            answer(
                scene.tables.get(v).map(|t| t.lookup(Vec3::from_array(*d))),
                1,
            )
        })
        .unzip();
    o.u32s([verts.len() as u32]);
    o.u32s(verts.iter().copied());
    o.triples(&dirs);
    o.triples(&rgb);
    o.bytes(&src);

    // Surface points: the lamp, and triangles that are not light sources.
    let light = scene.light_triangle.iter().position(|&l| l).unwrap() as u32;
    let tris: Vec<u32> = (0..12).map(|i| if i < 9 { light } else { i }).collect();
    let w: Vec<[f32; 3]> = tris.iter().map(|_| rng.weights()).collect();
    let dirs: Vec<[f32; 3]> = tris.iter().map(|_| rng.dir()).collect();
    let (rgb, src): (Vec<_>, Vec<_>) = (0..tris.len())
        .map(|i| {
            let usable = scene.light_triangle[tris[i] as usize];
            let r = usable
                .then(|| resolver.light_radiance(tris[i], w[i], Vec3::from_array(dirs[i])))
                .flatten();
            answer(r, 1)
        })
        .unzip();
    assert!(src.iter().filter(|&&s| s == 1).count() == 9);
    o.u32s([tris.len() as u32]);
    o.u32s(tris.iter().copied());
    o.triples(&w);
    o.triples(&dirs);
    o.triples(&rgb);
    o.bytes(&src);

    // Hit points seen from shading points: every triangle, twice (lights skipped, then not).
    let mut scratch = Scratch::default();
    for flags in [1u32, 0] {
        let n = 2 * scene.mesh.triangles.len();
        let viewer: Vec<[f32; 3]> = (0..n).map(|_| rng.point()).collect();
        let tris: Vec<u32> = (0..n).map(|i| (i / 2) as u32).collect();
        let w: Vec<[f32; 3]> = (0..n).map(|_| rng.weights()).collect();
        let (rgb, src): (Vec<_>, Vec<_>) = (0..n)
            .map(|i| {
                let v = Vec3::from_array(viewer[i]);
                let (dir, hit) = q.hit_at(v, tris[i], w[i]).unwrap();
                let r = resolver.resolve(v, dir, Some(&hit), flags == 1, &mut scratch);
                answer(
                    r.radiance,
                    sslf_reader::query::Source::from(r.source).code(),
                )
            })
            .unzip();
        // Both Eq. 6 and the lamp's tables answer some.
        assert!(src.contains(&2) && src.contains(&1), "{src:?}");
        o.u32s([n as u32, flags]);
        o.triples(&viewer);
        o.u32s(tris.iter().copied());
        o.triples(&w);
        o.triples(&rgb);
        o.bytes(&src);
    }

    // Rays cast from points of the room: the reader's own `radiance` (lights included).
    for flags in [0u32, 1] {
        let n = 64;
        let origin: Vec<[f32; 3]> = (0..n).map(|_| rng.point()).collect();
        let dirs: Vec<[f32; 3]> = (0..n).map(|_| rng.dir()).collect();
        let (rgb, src): (Vec<_>, Vec<_>) = (0..n)
            .map(|i| {
                let (o, d) = (Vec3::from_array(origin[i]), Vec3::from_array(dirs[i]));
                let d = d.normalize();
                let r = if flags == 0 {
                    resolver.radiance(o, d, &mut scratch)
                } else {
                    let hit = scene.caster.closest_hit(o, d, f32::INFINITY);
                    resolver.resolve(o, d, hit.as_ref(), true, &mut scratch)
                };
                answer(
                    r.radiance,
                    sslf_reader::query::Source::from(r.source).code(),
                )
            })
            .unzip();
        assert_eq!(src.contains(&3), open, "rays leave through an opening");
        o.u32s([n as u32, flags]);
        o.triples(&origin);
        o.triples(&dirs);
        o.triples(&rgb);
        o.bytes(&src);
    }

    // Nearest probes: the container's k and d, then every probe and two more, unbounded.
    let tree = scene.tree().unwrap();
    for (k, d) in [(3usize, 1.2f32), (scene.probes.len() + 2, f32::INFINITY)] {
        let n = 20;
        let points: Vec<[f32; 3]> = (0..n).map(|_| rng.point()).collect();
        let mut probes = vec![u32::MAX; n * k];
        let mut dist = vec![f32::INFINITY; n * k];
        let mut counts = vec![0u32; n];
        for i in 0..n {
            let found = tree.knn_vec(Vec3::from_array(points[i]), k, d);
            counts[i] = found.len() as u32;
            for (j, nb) in found.iter().enumerate() {
                probes[i * k + j] = nb.probe;
                dist[i * k + j] = nb.dist2.sqrt();
            }
        }
        o.u32s([n as u32, k as u32]);
        o.f32s([d]);
        o.triples(&points);
        o.u32s(probes);
        o.f32s(dist);
        o.u32s(counts);
    }

    // Every probe's record and image.
    for (i, info) in lf.probe_infos().unwrap().iter().enumerate() {
        o.f32s(info.pose.position.to_array());
        o.f32s(sslf_model::pose::mat3_to_row_major(info.pose.rotation));
        o.u32s([info.projection.code(), info.width, info.height]);
        o.f32s([info.missing_cone]);
        let window = info.projection.window().map_or([0.0; 9], |w| w.to_array());
        o.f32s(window);
        o.triples(&lf.probe_image(i).unwrap().pixels);
    }
    let out = path.with_extension("expected");
    std::fs::File::create(&out)
        .unwrap()
        .write_all(&o.0)
        .unwrap();
    out
}

/// A copy of `path` cut to half its length.
fn truncated(path: &Path) -> PathBuf {
    let bytes = std::fs::read(path).unwrap();
    let out = path.with_extension("truncated");
    std::fs::write(&out, &bytes[..bytes.len() / 2]).unwrap();
    out
}

/// A copy of `path` with one byte of the last probe's image flipped: it opens (the small
/// sections are intact) but that image fails its checksum.
fn damaged_probe(path: &Path) -> PathBuf {
    let c = sslf_container::Container::open(path).unwrap();
    let kind = sslf_container::kinds::PROBE_PIXELS;
    let e = c.section(kind).unwrap();
    let last = c.chunks(kind).unwrap().last().unwrap().clone();
    let at = (e.offset + last.offset + u64::from(last.stored_len) / 2) as usize;
    let mut bytes = std::fs::read(path).unwrap();
    bytes[at] ^= 0x5A;
    let out = path.with_extension("damaged");
    std::fs::write(&out, bytes).unwrap();
    // The Rust reader's view of it, which the C program must match.
    let q = LightFieldQuery::open(&out).unwrap();
    let last = q.scene().probes.len() - 1;
    let err = q.scene().light_field().probe_image(last).unwrap_err();
    assert!(err.to_string().contains("checksum"), "{err}");
    out
}

/// The static library `cargo test` builds with this test: `deps/libsslf.a` beside the test
/// binary (cargo builds the staticlib for an integration test, not the cdylib, which a plain
/// `cargo build` makes), so the C program links the library of this very build.
fn static_lib() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().join("libsslf.a")
}

/// The native libraries a Rust staticlib needs on Linux (`rustc --print native-static-libs`).
const NATIVE_LIBS: [&str; 7] = [
    "-lgcc_s",
    "-lutil",
    "-lrt",
    "-lpthread",
    "-lm",
    "-ldl",
    "-lc",
];

/// Builds the C program; returns its path.
fn build_c(dir: &Path) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let lib = static_lib();
    assert!(lib.exists(), "no {}", lib.display());
    let exe = dir.join("sslf_test");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let out = Command::new(&cc)
        .args([
            "-std=c11",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-g",
            "-O1",
        ])
        .arg("-I")
        .arg(root.join("include"))
        .arg(root.join("tests/c/sslf_test.c"))
        .arg("-o")
        .arg(&exe)
        .arg(&lib)
        .args(NATIVE_LIBS)
        .output()
        .unwrap_or_else(|e| panic!("{cc}: {e}"));
    assert!(
        out.status.success(),
        "{cc} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}

/// The room (open or closed), its expected answers, and its truncated and damaged copies.
fn case(dir: &Path, open: bool) -> Vec<PathBuf> {
    let path = common::write(dir, open);
    vec![
        expected(&path, open),
        truncated(&path),
        damaged_probe(&path),
        path,
    ]
}

/// Runs `prefix` (a memory checker, or nothing) on the C program `exe` with the files of a
/// case; returns what it printed, after checking it passed.
fn run(exe: &Path, prefix: &[&str], case: &[PathBuf]) -> String {
    let mut c = match prefix.split_first() {
        Some((tool, rest)) => {
            let mut c = Command::new(tool);
            c.args(rest).arg(exe);
            c
        }
        None => Command::new(exe),
    };
    // ROOM EXPECTED TRUNCATED DAMAGED.
    c.arg(&case[3]).args(&case[..3]);
    if !prefix.is_empty() {
        c.arg("quick");
    }
    let t = std::time::Instant::now();
    let out = c
        .output()
        .unwrap_or_else(|e| panic!("{prefix:?} {}: {e}", exe.display()));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{prefix:?} sslf_test failed:\n{text}");
    assert!(text.contains("sslf_test: all checks passed"), "{text}");
    eprintln!(
        "{prefix:?} sslf_test {}: {:.1} s",
        case[3].display(),
        t.elapsed().as_secs_f64()
    );
    text
}

#[test]
fn the_c_program_gets_the_rust_readers_answers_also_under_valgrind() {
    let dir = tempfile::tempdir().unwrap();
    let exe = build_c(dir.path());
    let open = case(dir.path(), true);
    let closed = case(dir.path(), false);
    run(&exe, &[], &open);
    run(&exe, &[], &closed);

    if Command::new("valgrind").arg("--version").output().is_err() {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "valgrind is missing under CI=true (.ci/run installs it)"
        );
        eprintln!("valgrind not installed: the memory check was not run");
        return;
    }
    let v = run(
        &exe,
        &[
            "valgrind",
            "--error-exitcode=99",
            "--leak-check=full",
            "--errors-for-leak-kinds=definite,indirect",
            "--show-leak-kinds=definite,indirect",
        ],
        &closed,
    );
    assert!(v.contains("ERROR SUMMARY: 0 errors"), "{v}");
    assert!(
        v.contains("definitely lost: 0 bytes") || v.contains("no leaks are possible"),
        "{v}"
    );
    for line in v.lines().filter(|l| {
        [
            "ERROR SUMMARY",
            "definitely lost",
            "indirectly lost",
            "in use at exit",
            "no leaks",
        ]
        .iter()
        .any(|k| l.contains(k))
    }) {
        eprintln!("{line}");
    }
}
