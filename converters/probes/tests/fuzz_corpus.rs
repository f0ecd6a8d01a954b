//! Replays the manifest fuzz corpus and crash files (`fuzz/corpus/manifest/`,
//! `fuzz/artifacts/manifest/`) through `sslf_convert_probes::fuzzing` on stable, so CI runs
//! what the fuzzer found; and (ignored, run by hand) writes the seed files.

use std::path::PathBuf;

use sslf_convert_probes::fuzzing::{TARGETS, run_target};
use sslf_io::fuzzing::corpus_files;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz")
}

#[test]
fn every_manifest_corpus_file_runs_without_panicking() {
    for name in TARGETS {
        let mut n = 0;
        for area in ["corpus", "artifacts"] {
            for path in corpus_files(&root().join(area).join(name)) {
                let data = std::fs::read(&path).unwrap();
                let ok = std::panic::catch_unwind(|| assert!(run_target(name, &data)));
                assert!(ok.is_ok(), "{} panicked", path.display());
                n += 1;
            }
        }
        assert!(n >= 5, "only {n} corpus files for {name}");
        assert!(
            root()
                .join("fuzz_targets")
                .join(format!("{name}.rs"))
                .is_file()
        );
    }
}

/// Writes `fuzz/corpus/manifest/seed-*`: the bundled manifests and damaged variants of them.
/// Run by hand after the manifest format changes:
/// `cargo test -p sslf-convert-probes --test fuzz_corpus -- --ignored`.
#[test]
#[ignore = "writes the seed files of fuzz/corpus/manifest; run by hand"]
fn write_seed_corpus() {
    let samples = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../samples");
    let dir = root().join("corpus").join("manifest");
    std::fs::create_dir_all(&dir).unwrap();
    let mut seeds: Vec<(String, Vec<u8>)> = Vec::new();
    let room = std::fs::read(samples.join("room/manifest.json")).unwrap();
    seeds.push(("room".into(), room.clone()));
    for b in ["open-box", "panel", "three-lamps"] {
        let p = samples.join("battery").join(b).join("manifest.json");
        seeds.push((b.into(), std::fs::read(p).unwrap()));
    }
    let text = String::from_utf8(room).unwrap();
    let variants: [(&str, &str, &str); 5] = [
        ("count-max", "\"count\": 20", "\"count\": 4294967295"),
        ("count-zero", "\"count\": 20", "\"count\": 0"),
        ("pattern-brace", "{k:02}", "{k:02"),
        ("projection-unknown", "\"lat-long\"", "\"latlong\""),
        ("nan-start", "[1.8, 2.4, 0.3]", "[1e999, 2.4, 0.3]"),
    ];
    for (name, from, to) in variants {
        assert!(text.contains(from), "{from}");
        seeds.push((name.into(), text.replacen(from, to, 1).into_bytes()));
    }
    seeds.push((
        "truncated".into(),
        text.as_bytes()[..text.len() / 2].to_vec(),
    ));
    // ILF planes: a pattern in {a} and {b}, a list, a rotation, an image override.
    seeds.push((
        "planes".into(),
        br#"{"format":"sslf-capture-manifest","version":1,"mesh":{"path":"m.obj"},
 "image":{"projection":"mirror-ball","width":16,"height":16},
 "planes":[{"name":"p","origin":[1,2,1],"u_edge":[2,0,0],"v_edge":[0,0,1],
   "n_u":3,"n_v":2,"images":"ilf/p_{a:02}_{b}.exr"},
  {"name":"q","origin":[0,0,0],"u_edge":[1,0,0],"v_edge":[0,1,0],"n_u":2,"n_v":1,
   "rotation":[0,-1,0,1,0,0,0,0,1],"images":["a.exr","b.exr"],
   "image":{"projection":"lat-long","width":8,"height":4}}]}"#
            .to_vec(),
    ));
    // A light slab (two-plane cameras): a pattern in {a} and {b}, st at a finite plane; and one
    // with st at infinity.
    seeds.push((
        "slabs".into(),
        br#"{"format":"sslf-capture-manifest","version":1,"mesh":{"path":"m.obj"},
 "slabs":[{"name":"w","uv_origin":[1,0.5,1],"uv_u":[1,0,0],"uv_v":[0,0,1],"n_u":2,"n_v":2,
   "st_origin":[0.5,-1,0.5],"st_s":[2,0,0],"st_t":[0,0,2],"width":8,"height":8,
   "images":"slab/w_{a}_{b}.exr"},
  {"name":"sky","uv_origin":[0,0,0],"uv_u":[1,0,0],"uv_v":[0,1,0],"n_u":1,"n_v":2,
   "st_origin":[-1,-1,1],"st_s":[2,0,0],"st_t":[0,2,0],"st_at_infinity":true,
   "width":4,"height":4,"images":["a.exr","b.exr"]}]}"#
            .to_vec(),
    ));
    for (name, bytes) in seeds {
        std::fs::write(dir.join(format!("seed-{name}")), bytes).unwrap();
    }
}
