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
    let mut w = ContainerWriter::new(Vec::new(), WriteOptions::default(), name).unwrap();
    synthetic::write_altered(
        &mut w,
        &Spec::TINY,
        |i, r| {
            if i == 1 {
                record(r)
            }
        },
        tables,
    )
    .unwrap();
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

/// A sidecar of two held-out images at `dir`, of which only the first exists.
fn half_a_reference_set(dir: &std::path::Path) -> std::path::PathBuf {
    let (w, h) = (8u32, 4u32);
    sslf_io::hdr::write_exr(
        &dir.join("held_00.exr"),
        w,
        h,
        &vec![[0.5; 3]; (w * h) as usize],
    )
    .unwrap();
    let image = |k: u32| {
        format!(
            r#"{{"file": "held_{k:02}.exr", "position": [1.0, 1.0, 1.0], "rotation": [1, 0, 0, 0, 1, 0, 0, 0, 1], "group": "held-out", "index": {k}, "noise_rms": 0.01, "mean": [0.5, 0.5, 0.5]}}"#
        )
    };
    let sidecar = format!(
        r#"{{"format": "sslf-capture-sidecar", "version": 1, "kind": "held-out-probes", "name": "held-out", "scene": "x.json", "units": "m", "seed": 1, "spp": 16, "effects": {{"emission": true, "area_lights": true, "sun": false, "environment": false, "bounces": 1, "reasons": []}}, "projection": "lat-long", "width": {w}, "height": {h}, "missing_cone": 0.0, "images": [{}, {}]}}"#,
        image(0),
        image(1)
    );
    let path = dir.join("sidecar.json");
    std::fs::write(&path, sidecar).unwrap();
    path
}

#[test]
fn a_failed_check_leaves_no_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let container = write(dir.path(), "good.sslf", |_| {}, |_| {});
    let refs = dir.path().join("refs");
    std::fs::create_dir(&refs).unwrap();
    let sidecar = half_a_reference_set(&refs);
    let out = dir.path().join("check");
    let settings = sslf_reader::check::CheckSettings {
        out_dir: Some(out.clone()),
        ..Default::default()
    };
    let e = sslf_reader::check::check(&container, &sidecar, &settings, &sslf_reader::no_progress)
        .unwrap_err()
        .to_string();
    assert!(e.contains("held_01.exr"), "{e}");
    // The first image's render, reference and error map were written, then taken back with
    // the folder the check made.
    assert!(
        !out.exists(),
        "{:?}",
        std::fs::read_dir(&out).map(|d| d.count())
    );

    // Into a folder that was there: the folder stays, empty of the check's files.
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("mine.txt"), b"kept").unwrap();
    assert!(
        sslf_reader::check::check(&container, &sidecar, &settings, &sslf_reader::no_progress)
            .is_err()
    );
    let left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(left, vec![std::ffi::OsString::from("mine.txt")]);
}
