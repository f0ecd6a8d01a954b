//! Fuzz entry points of the converter's own parser, the capture manifest (run by
//! `fuzz/fuzz_targets/manifest.rs` under libFuzzer; replayed on stable by
//! `tests/fuzz_corpus.rs` from `fuzz/corpus/manifest/` and `fuzz/artifacts/manifest/`).

use std::path::Path;

use crate::manifest::Manifest;

/// The names of this crate's fuzz targets, as `fuzz/fuzz_targets/` and `fuzz/corpus/` name
/// them.
pub const TARGETS: [&str; 1] = ["manifest"];

/// Most probes a fuzzed manifest may describe before its poses and file names are resolved:
/// the harness's memory budget (a count the manifest allows, up to its own
/// `parameters.max_probes`, is sized honestly; libFuzzer's 2 GB limit would call that a crash).
pub const FUZZ_MAX_PROBES: u64 = 1 << 16;

/// `data` as a capture manifest: parsed and checked ([`Manifest::parse`]), then every
/// probe's pose and file names resolved ([`Manifest::probes`]) against a folder of nothing.
/// A Bundler file named in it is not read (its parser has its own target, `bundle_out`, and
/// a fuzzer must not read paths an input names).
pub fn manifest(data: &[u8]) {
    let Ok(mut m) = Manifest::parse(data) else {
        return;
    };
    let grid = |n_u: u32, n_v: u32| u64::from(n_u) * u64::from(n_v);
    let total: u64 = m.stages.iter().map(|s| u64::from(s.count)).sum::<u64>()
        + m.planes.iter().map(|p| grid(p.n_u, p.n_v)).sum::<u64>()
        + m.slabs.iter().map(|s| grid(s.n_u, s.n_v)).sum::<u64>()
        + m.probes.len() as u64;
    if total > FUZZ_MAX_PROBES {
        return;
    }
    m.bundler = None;
    let _ = m.probes(Path::new("/nonexistent-sslf-fuzz/manifest.json"));
}

/// Runs the fuzz target called `name` on `data`; `false` for an unknown name.
pub fn run_target(name: &str, data: &[u8]) -> bool {
    match name {
        "manifest" => manifest(data),
        _ => return false,
    }
    true
}
