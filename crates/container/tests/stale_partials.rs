//! A writer killed mid-file (`kill -9`) leaves its temporary file; the next writer into the same
//! folder removes it (issue 11). Before, nothing ever did.

use sslf_container::{FileWriter, PARTIAL_PREFIX, WriteOptions, synthetic};

#[test]
fn a_killed_writers_partial_file_is_removed_by_the_next_writer() {
    let dir = tempfile::tempdir().unwrap();
    // A run killed mid-write: a spawned process writes a partial file and is killed.
    let mut child = std::process::Command::new("sleep")
        .arg("30")
        .spawn()
        .expect("sleep");
    let dead = child.id();
    child.kill().unwrap();
    child.wait().unwrap();
    let stale = dir.path().join(format!("{PARTIAL_PREFIX}{dead}-aaaaaa"));
    std::fs::write(&stale, b"half a container").unwrap();
    // A live writer's file (this process's own id, and a running process's) stays.
    let mine = dir
        .path()
        .join(format!("{PARTIAL_PREFIX}{}-bbbbbb", std::process::id()));
    std::fs::write(&mine, b"being written").unwrap();
    let mut live = std::process::Command::new("sleep")
        .arg("30")
        .spawn()
        .expect("sleep");
    let running = dir
        .path()
        .join(format!("{PARTIAL_PREFIX}{}-cccccc", live.id()));
    std::fs::write(&running, b"being written").unwrap();
    // Something else that merely looks alike stays too.
    let other = dir.path().join("sslf-partial-notes.txt");
    std::fs::write(&other, b"mine").unwrap();

    let target = dir.path().join("out.sslf");
    let mut w = FileWriter::create(&target, WriteOptions::default()).unwrap();
    synthetic::write(w.sections(), &synthetic::Spec::TINY).unwrap();
    w.commit().unwrap();
    live.kill().unwrap();
    live.wait().unwrap();

    assert!(target.is_file());
    assert!(
        !stale.exists(),
        "the killed run's partial file is still there"
    );
    if std::path::Path::new("/proc/self").exists() {
        assert!(mine.exists() && running.exists() && other.exists());
    }
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(PARTIAL_PREFIX))
        .collect();
    assert_eq!(left.len(), 2, "{left:?}");
}
