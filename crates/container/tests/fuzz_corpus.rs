//! Replays every fuzz corpus and crash file through its target on stable, so CI runs what the
//! fuzzer found.

use std::path::PathBuf;

#[test]
fn every_corpus_and_artifact_file_runs_without_panicking() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz");
    let mut ran = 0;
    for area in ["corpus", "artifacts"] {
        // This crate's targets only: the other folders are other crates' targets, replayed
        // by their tests (sslf-io's checks that every folder belongs to one).
        for name in sslf_container::fuzzing::TARGETS {
            let Ok(files) = std::fs::read_dir(root.join(area).join(name)) else {
                continue;
            };
            for f in files {
                let path = f.unwrap().path();
                if path
                    .file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with('.'))
                {
                    continue;
                }
                let data = std::fs::read(&path).unwrap();
                assert!(
                    sslf_container::fuzzing::run_target(name, &data),
                    "no fuzz target {name}"
                );
                ran += 1;
            }
        }
    }
    // The seeds alone are 49 files; fewer means the corpus went missing.
    assert!(
        ran >= 49,
        "only {ran} corpus files found under {}",
        root.display()
    );
}
