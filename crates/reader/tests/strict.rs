//! Every reader refuses a container whose values break spec §6, at open (issue 11): before,
//! only `validate` looked, and `render` drew a probe at a NaN position or a table at a vertex
//! the mesh does not have.

use sslf_container::synthetic::{self, Spec};
use sslf_container::{ContainerWriter, ProbeRecord, TablesData, WriteOptions};
use sslf_reader::LightFieldScene;

/// A synthetic light field with probe 1's record and the tables changed by the closures,
/// written to a file in `dir`.
fn write(
    dir: &std::path::Path,
    name: &str,
    record: impl Fn(&mut ProbeRecord),
    tables: impl Fn(&mut TablesData),
) -> std::path::PathBuf {
    let spec = Spec::TINY;
    let mut w = ContainerWriter::new(Vec::new(), WriteOptions::default(), name).unwrap();
    synthetic::mesh(&spec).write(&mut w).unwrap();
    let mut t = synthetic::tables(&spec);
    tables(&mut t);
    t.write(&mut w, false).unwrap();
    let mut probes = w.begin_probes(false).unwrap();
    let mut positions = Vec::new();
    for i in 0..spec.probes {
        let mut r = synthetic::probe_record(&spec, i);
        // The kd-tree's own writer refuses a non-finite position: it gets the probe's true one.
        positions.push(r.position);
        if i == 1 {
            record(&mut r);
        }
        probes.push(r, &synthetic::probe_image(&spec, i)).unwrap();
    }
    let tail = probes.finish().unwrap();
    synthetic::kdtree(&positions).write(tail).unwrap();
    synthetic::metadata().write(tail).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, w.finish().unwrap()).unwrap();
    path
}

fn open_error(path: &std::path::Path) -> String {
    match LightFieldScene::open(path) {
        Ok(_) => panic!("{} opened", path.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn value_rules_hold_at_open() {
    let dir = tempfile::tempdir().unwrap();
    let good = write(dir.path(), "good.sslf", |_| {}, |_| {});
    assert!(LightFieldScene::open(&good).is_ok());

    let nan = write(dir.path(), "nan.sslf", |r| r.position[1] = f32::NAN, |_| {});
    let e = open_error(&nan);
    assert!(e.contains("probe 1: position is not finite"), "{e}");

    let skew = write(dir.path(), "skew.sslf", |r| r.rotation[1] = 0.5, |_| {});
    let e = open_error(&skew);
    assert!(e.contains("probe 1: rotation is not orthonormal"), "{e}");

    let past = write(
        dir.path(),
        "past.sslf",
        |_| {},
        |t| t.tables.last_mut().unwrap().vertex = 9999,
    );
    let e = open_error(&past);
    assert!(e.contains("vertex 9999 is past the mesh's 9"), "{e}");
}
