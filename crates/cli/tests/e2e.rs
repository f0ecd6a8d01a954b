//! The `sslf` binary on the invalid inputs of `tests/invalid/` (at the workspace root) and on
//! containers that break spec §6: exit status 1, a message naming the item, nothing left at
//! the output path, no temporary file left (issue 11).

use std::path::{Path, PathBuf};
use std::process::Command;

use sslf_container::synthetic::{self, Spec};
use sslf_container::{ContainerWriter, PARTIAL_PREFIX, WriteOptions};

fn invalid(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/invalid")
        .join(rel)
}

/// Runs `sslf` with `args`; returns the exit code and standard error.
fn sslf(args: &[&std::ffi::OsStr]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_sslf"))
        .args(args)
        .output()
        .expect("run sslf");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs `sslf` with `args`; returns the exit code and all it said (standard output, then
/// standard error).
fn sslf_said(args: &[impl AsRef<std::ffi::OsStr>]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_sslf"))
        .args(args)
        .output()
        .expect("run sslf");
    let said =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    (out.status.code(), said)
}

/// Files in `dir` (names), sorted.
fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

#[test]
fn convert_refuses_a_huge_stage_count_before_sizing_anything() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.sslf");
    let (code, err) = sslf(&[
        "convert".as_ref(),
        "probes".as_ref(),
        invalid("manifest/huge-stage-count.json").as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("stage x: count 4294967295") && err.contains("parameters.max_probes"),
        "{err}"
    );
    assert!(files(dir.path()).is_empty(), "{:?}", files(dir.path()));
}

#[test]
fn info_and_validate_name_a_file_that_is_not_a_container() {
    let f = invalid("sslf/not-a-container.sslf");
    for cmd in ["info", "validate"] {
        let (code, err) = sslf(&[cmd.as_ref(), f.as_os_str()]);
        assert_eq!(code, 1, "{cmd}: {err}");
        assert!(err.contains("not-a-container.sslf"), "{cmd}: {err}");
    }
}

/// The synthetic tiny light field with probe 1 at a NaN position, in `dir`.
fn nan_probe(dir: &Path) -> PathBuf {
    let mut w = ContainerWriter::new(Vec::new(), WriteOptions::default(), "nan").unwrap();
    synthetic::write_altered(
        &mut w,
        &Spec::TINY,
        |i, r| {
            if i == 1 {
                r.position[2] = f32::NAN;
            }
        },
        |_| {},
    )
    .unwrap();
    let path = dir.join("nan.sslf");
    std::fs::write(&path, w.finish().unwrap()).unwrap();
    path
}

#[test]
fn render_and_validate_refuse_a_probe_at_nan() {
    let dir = tempfile::tempdir().unwrap();
    let file = nan_probe(dir.path());
    let out = dir.path().join("render");
    let (code, err) = sslf(&[
        "render".as_ref(),
        file.as_os_str(),
        "--at".as_ref(),
        "1,1,1".as_ref(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("probe 1: position is not finite"), "{err}");
    assert!(files(&out).is_empty(), "{:?}", files(&out));
    let (code, err) = sslf(&["validate".as_ref(), file.as_os_str()]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("probe 1: position is not finite"), "{err}");
    // No temporary file of any command is left beside the file.
    assert!(
        !files(dir.path())
            .iter()
            .any(|f| f.starts_with(PARTIAL_PREFIX)),
        "{:?}",
        files(dir.path())
    );
}

/// The memory budget every command keeps to on hostile input (format-spec/scene.md §Limits
/// and the container's `max_decode_bytes`: 2 GiB), in KiB for `ulimit -v`.
const BUDGET_KIB: u64 = 2 << 20;

/// Every hostile input above, each run with its address space limited to the budget (`ulimit
/// -v`, which bounds everything a process maps, its resident memory included): each still
/// ends in its own error, exit status 1, not in an allocation failure (before the manifest
/// limit, the huge stage count alone asked for 51.5 GB and aborted).
#[cfg(unix)]
#[test]
fn hostile_inputs_stay_under_the_memory_budget() {
    let dir = tempfile::tempdir().unwrap();
    let nan = nan_probe(dir.path());
    let out = dir.path().join("out.sslf");
    let render_out = dir.path().join("r");
    let manifest = invalid("manifest/huge-stage-count.json");
    let garbage = invalid("sslf/not-a-container.sslf");
    let runs: Vec<Vec<&Path>> = vec![
        vec![
            Path::new("convert"),
            Path::new("probes"),
            &manifest,
            Path::new("-o"),
            &out,
        ],
        vec![Path::new("info"), &garbage],
        vec![
            Path::new("render"),
            &nan,
            Path::new("--at"),
            Path::new("1,1,1"),
            Path::new("-o"),
            &render_out,
        ],
    ];
    for args in &runs {
        let (code, err) = sslf_in_budget(args, dir.path());
        assert_eq!(code, 1, "{args:?}: {err}");
        assert!(!err.contains("memory allocation"), "{args:?}: {err}");
    }
}

/// Runs `sslf` with `args` in folder `cwd`, its address space limited to [`BUDGET_KIB`];
/// returns the exit code and standard error.
#[cfg(unix)]
fn sslf_in_budget(args: &[impl AsRef<std::ffi::OsStr>], cwd: &Path) -> (i32, String) {
    let out = Command::new("sh")
        .current_dir(cwd)
        .arg("-c")
        .arg(format!("ulimit -v {BUDGET_KIB} && exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_sslf"))
        .args(args)
        .output()
        .expect("run sslf under sh");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Every file of `tests/invalid/` (written by its `make_invalid.py`), through the command
/// that reads it, run from that folder within the memory budget: exit status 1, a message
/// naming the file and what is wrong with it, nothing at the output path and no temporary
/// file left. Before issue 11 these were 51.5 GB aborts (the EXR, the stage count), a
/// 4 GiB zero-fill (the container), an endless loop (the glTF cycle) and an overflow (the
/// Bundler count).
#[cfg(unix)]
#[test]
fn every_invalid_file_is_refused_naming_it_within_the_budget() {
    let out = tempfile::tempdir().unwrap();
    let tiny =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../format-spec/samples/v1.0/tiny.sslf");
    let o = |name: &str| {
        out.path()
            .join(name)
            .into_os_string()
            .into_string()
            .unwrap()
    };
    let convert = |m: &str| {
        vec![
            "convert".into(),
            "probes".into(),
            format!("manifest/{m}"),
            "-o".into(),
            o("c.sslf"),
        ]
    };
    let lif = |name: &str| {
        vec![
            "convert".into(),
            "lif".into(),
            format!("lif/{name}.lif"),
            "--mesh".into(),
            "obj/face-past-the-vertices.obj".into(),
            "--radiance-scale".into(),
            "1".into(),
            "-o".into(),
            o("l.sslf"),
        ]
    };
    let cases: Vec<(Vec<String>, &[&str])> = vec![
        (
            convert("huge-stage-count.json"),
            &["count 4294967295", "parameters.max_probes"],
        ),
        (
            convert("probe-exr-huge.json"),
            &["exr/huge-data-window.exr", "65536×65536"],
        ),
        (
            convert("probe-hdr-huge.json"),
            &["hdr/huge-resolution.hdr", "65536×65536"],
        ),
        (
            convert("bracket-ppm-huge.json"),
            &["ppm/huge-resolution.ppm", "width 4294967296 is not in 1"],
        ),
        (
            convert("mesh-obj-bad-face.json"),
            &["obj/face-past-the-vertices.obj", "line 4", "index 9"],
        ),
        (
            convert("mesh-gltf-cycle.json"),
            &["gltf/node-cycle.gltf", "node 0", "cycle"],
        ),
        (
            convert("bundler-huge.json"),
            &["bundler/huge-view-count.out", "4294967295 cameras"],
        ),
        (
            vec![
                "simulate".into(),
                "scene/huge-slab.json".into(),
                "-o".into(),
                o("sim"),
            ],
            &[
                "scene/huge-slab.json",
                "capture.slabs[0].n_u × n_v",
                "max_count",
            ],
        ),
        (
            vec![
                "simulate".into(),
                "scene/environment-exr-huge.json".into(),
                "-o".into(),
                o("sim"),
            ],
            &[
                "exr/huge-data-window.exr",
                "dataWindow 65536 × 65536",
                "max_pixels",
            ],
        ),
        (
            vec![
                "check".into(),
                tiny.display().to_string(),
                "--against".into(),
                "sidecar/huge-images.json".into(),
                "-o".into(),
                o("check"),
            ],
            &["sidecar/huge-images.json", "65536 × 65536", "max_pixels"],
        ),
        (
            vec!["info".into(), "sslf/decode-bomb.sslf".into()],
            &["decode-bomb.sslf", "probe.pixel_offsets", "357913941"],
        ),
        (
            vec!["validate".into(), "sslf/decode-bomb.sslf".into()],
            &["decode-bomb.sslf", "probe.pixels", "357913941"],
        ),
        (
            vec![
                "render".into(),
                "sslf/decode-bomb.sslf".into(),
                "--at".into(),
                "1,1,1".into(),
                "-o".into(),
                o("render"),
            ],
            &["decode-bomb.sslf", "357913941"],
        ),
        (
            vec!["info".into(), "sslf/not-a-container.sslf".into()],
            &["not-a-container.sslf"],
        ),
        (
            lif("no-endheader"),
            &["no-endheader.lif", "before endheader"],
        ),
        (
            lif("offset-past-the-end"),
            &["offset-past-the-end.lif", "1099511627776", "past the end"],
        ),
        (
            lif("huge-counts"),
            &["huge-counts.lif", "4294967295", "overflows 64 bits"],
        ),
        (lif("nan-corner"), &["nan-corner.lif", "geometry_uv", "NaN"]),
    ];
    for (args, says) in &cases {
        let (code, err) = sslf_in_budget(args, &invalid(""));
        assert_eq!(code, 1, "{args:?}: {err}");
        for s in *says {
            assert!(err.contains(s), "{args:?} should say {s:?}: {err}");
        }
        assert!(
            files(out.path()).is_empty(),
            "{args:?} left {:?}",
            files(out.path())
        );
    }
    // Every file of the folder is tried above (the generator and the README aside).
    let mut tried = 0;
    for sub in std::fs::read_dir(invalid("")).unwrap().flatten() {
        if !sub.path().is_dir() {
            continue;
        }
        for f in std::fs::read_dir(sub.path()).unwrap().flatten() {
            let rel = format!(
                "{}/{}",
                sub.file_name().to_string_lossy(),
                f.file_name().to_string_lossy()
            );
            let named = cases
                .iter()
                .any(|(args, _)| args.iter().any(|a| a.ends_with(&rel)))
                || cases.iter().any(|(args, says)| {
                    args.iter().any(|a| a.starts_with("manifest/"))
                        && says.iter().any(|s| *s == rel)
                });
            assert!(named, "tests/invalid/{rel} is not tried");
            tried += 1;
        }
    }
    assert_eq!(tried, 22, "files in tests/invalid/*/");
}

/// `sslf simulate --spp` beyond the scene file's own limit (65536) is refused at once, not
/// rendered for days.
#[test]
fn simulate_refuses_an_spp_past_the_limit() {
    let dir = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../samples/room/scene.json");
    let out = dir.path().join("cap");
    let (code, err) = sslf(&[
        "simulate".as_ref(),
        scene.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--spp".as_ref(),
        "100000".as_ref(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("100000 is not in 1..=65536"), "{err}");
    assert!(files(&out).is_empty(), "{:?}", files(&out));
}

/// A container whose probe pixels are damaged: `render` fails naming the probe; with
/// `--best-effort` it renders from the rest and lists what it left out.
#[test]
fn render_best_effort_leaves_out_a_damaged_probe_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = synthetic::to_vec(&Spec::TINY, WriteOptions::default()).unwrap();
    let c = sslf_container::Container::from_bytes(bytes.clone()).unwrap();
    let px = c.section(sslf_container::kinds::PROBE_PIXELS).unwrap();
    let mid = (px.offset + px.stored_len / 2) as usize;
    drop(c);
    let mut damaged = bytes;
    for b in &mut damaged[mid..mid + 16] {
        *b ^= 0x5A;
    }
    let file = dir.path().join("damaged.sslf");
    std::fs::write(&file, &damaged).unwrap();
    let out = dir.path().join("r");
    let args = |extra: Option<&str>| {
        let mut v: Vec<std::ffi::OsString> = vec![
            "render".into(),
            file.clone().into(),
            "--at".into(),
            "1,1,1".into(),
            "--width".into(),
            "16".into(),
            "--height".into(),
            "8".into(),
            "--spp".into(),
            "1".into(),
            "-o".into(),
            out.clone().into(),
        ];
        v.extend(extra.map(Into::into));
        v
    };
    let strict = args(None);
    let (code, err) = sslf(&strict.iter().map(|a| a.as_os_str()).collect::<Vec<_>>());
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("probe") && err.contains("checksum"), "{err}");
    let (code, said) = sslf_said(&args(Some("--best-effort")));
    assert_eq!(code, Some(0), "{said}");
    assert!(
        said.contains("best effort:") && said.contains("left out"),
        "{said}"
    );
    assert!(
        files(&out).iter().any(|f| f.ends_with(".exr")),
        "{:?}",
        files(&out)
    );
}

/// `render --scene` of the sample's object view shrunk to 12 × 9 at 2 spp, on a tiny
/// container: on a plate it writes the composite and the side-by-side with the truth, prints
/// the composite's scores once, and writes no `room` layer (the plate stands for it); without
/// one it writes the room and prints no scores (issue 14).
#[test]
fn render_scene_on_a_plate_scores_the_composite_against_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("tiny.sslf");
    std::fs::write(
        &file,
        synthetic::to_vec(&Spec::TINY, WriteOptions::default()).unwrap(),
    )
    .unwrap();
    let room = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../samples/room");
    let scene = std::fs::read_to_string(room.join("scene.json"))
        .unwrap()
        .replace(
            "\"width\": 480, \"height\": 360",
            "\"width\": 12, \"height\": 9",
        )
        .replace("\"path\": \"", &format!("\"path\": \"{}/", room.display()));
    assert!(
        scene.contains("\"width\": 12, \"height\": 9"),
        "the sample's view size moved"
    );
    let scene_path = dir.path().join("scene.json");
    std::fs::write(&scene_path, scene).unwrap();
    let grey = vec![[0.3f32, 0.25, 0.2]; 12 * 9];
    let plate = dir.path().join("plate.exr");
    sslf_io::hdr::write_exr(&plate, 12, 9, &grey).unwrap();
    let run = |out: &Path, with_plate: bool| {
        let mut args: Vec<std::ffi::OsString> = vec![
            "render".into(),
            file.clone().into(),
            "--scene".into(),
            scene_path.clone().into(),
            "--spp".into(),
            "2".into(),
            "--truth".into(),
            plate.clone().into(),
            "-o".into(),
            out.into(),
        ];
        if with_plate {
            args.extend(["--plate".into(), plate.clone().into()]);
        }
        sslf_said(&args)
    };
    let on = dir.path().join("on");
    let (code, said) = run(&on, true);
    assert_eq!(code, Some(0), "{said}");
    assert_eq!(
        said.matches("the composite on the plate").count(),
        1,
        "{said}"
    );
    assert!(said.contains("unchanged to the bit"), "{said}");
    let f = files(&on);
    for want in [
        "composite.exr",
        "side_by_side.png",
        "direct.exr",
        "mask.png",
    ] {
        assert!(f.iter().any(|n| n == want), "{want} missing: {f:?}");
    }
    assert!(!f.iter().any(|n| n.starts_with("room")), "{f:?}");
    let off = dir.path().join("off");
    let (code, said) = run(&off, false);
    assert_eq!(code, Some(0), "{said}");
    assert!(!said.contains("the composite on the plate"), "{said}");
    assert!(
        files(&off).iter().any(|n| n == "room.exr"),
        "{:?}",
        files(&off)
    );
}

#[test]
fn simulate_view_renders_only_the_named_object_views() {
    // `--view` picks object views by name (to render one view's truth again at length); a
    // name the scene file does not hold is refused, naming the views it does.
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../samples/room/scene.json");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cap");
    let args = |view: &str| {
        vec![
            "simulate".into(),
            scene.clone().into_os_string(),
            "--only".into(),
            "objects".into(),
            "--view".into(),
            view.into(),
            "--spp".into(),
            "1".into(),
            "-o".into(),
            out.clone().into_os_string(),
        ]
    };
    let (code, said) = sslf_said(&args("nope"));
    assert_eq!(code, Some(1), "{said}");
    assert!(
        said.contains("no object view \"nope\"") && said.contains("bunny, glossy-bunny"),
        "{said}"
    );
    assert!(!out.join("objects").exists());
    let (code, said) = sslf_said(&args("glossy-bunny"));
    assert_eq!(code, Some(0), "{said}");
    assert!(out.join("objects/glossy-bunny/both.exr").is_file());
    assert!(!out.join("objects/bunny").exists());
}
