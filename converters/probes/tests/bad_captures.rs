//! Bad captures give a clear error naming the item, or a documented repair, and never a
//! panic or a partial output file.

mod common;

use std::path::Path;

use common::{BRACKETED, H, W, converted, copy_fixture, files_in};
use sslf_convert_probes::{ConvertError, ConvertOptions, convert};

/// Converts `dir/manifest.json` into a fresh folder; returns the result and the folder's
/// files afterwards (empty unless it succeeded).
fn run(
    dir: &Path,
    options: &ConvertOptions,
) -> (
    Result<sslf_convert_probes::Summary, ConvertError>,
    Vec<String>,
) {
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("out.sslf");
    let r = convert(&dir.join("manifest.json"), &out, options, &|_| {});
    (r, files_in(out_dir.path()))
}

fn edit_manifest(dir: &Path, f: impl FnOnce(&mut serde_json::Value)) {
    let p = dir.join("manifest.json");
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
    f(&mut v);
    std::fs::write(&p, serde_json::to_string_pretty(&v).unwrap()).unwrap();
}

#[test]
fn a_truncated_exr_is_an_error_naming_the_probe() {
    let d = copy_fixture();
    let p = d.path().join("probes/table_03.exr");
    let bytes = std::fs::read(&p).unwrap();
    // Keep the header, cut the pixel data: validation passes, decoding fails.
    std::fs::write(&p, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let (r, files) = run(d.path(), &ConvertOptions::default());
    let e = r.unwrap_err();
    let msg = e.to_string();
    println!("{msg}");
    assert!(
        msg.contains("table:3") && msg.contains("table_03.exr"),
        "{msg}"
    );
    assert!(files.is_empty(), "left behind: {files:?}");
    // A file cut inside its header fails already in validation.
    std::fs::write(&p, &bytes[..20]).unwrap();
    let (r, files) = run(d.path(), &ConvertOptions::default());
    assert!(matches!(r, Err(ConvertError::Decode { ref item, .. }) if item == "table:3"));
    assert!(files.is_empty());
}

#[test]
fn a_missing_file_and_a_wrong_size_are_errors() {
    let d = copy_fixture();
    std::fs::remove_file(d.path().join("probes/west_04.exr")).unwrap();
    let (r, files) = run(d.path(), &ConvertOptions::default());
    assert!(
        matches!(r, Err(ConvertError::MissingFile { ref item, .. }) if item == "west:4"),
        "{r:?}"
    );
    assert!(files.is_empty());
    let d = copy_fixture();
    let img = sslf_model::HdrImage::new(W / 2, H);
    sslf_io::hdr::write_exr_image(&d.path().join("probes/west_04.exr"), &img).unwrap();
    let (r, _) = run(d.path(), &ConvertOptions::default());
    let e = r.unwrap_err();
    println!("{e}");
    assert!(matches!(e, ConvertError::ImageSize { got_width, .. } if got_width == W / 2));
}

#[test]
fn nan_pixels_are_an_error_or_repaired_to_zero() {
    let d = copy_fixture();
    let p = d.path().join("probes/north_01.exr");
    let mut img = sslf_io::hdr::read_hdr_image(&p).unwrap();
    // Three NaN channel values and one +∞, in valid (not missing-cone) rows.
    img.set(3, 2, [f32::NAN, 0.1, f32::NAN]);
    img.set(7, 5, [0.2, f32::NAN, f32::INFINITY]);
    // The EXR writer turns non-finite values into 0, so write the pixels through exr directly.
    write_raw_exr(&p, &img);
    let (r, files) = run(d.path(), &ConvertOptions::default());
    let e = r.unwrap_err();
    println!("{e}");
    assert!(
        matches!(e, ConvertError::NonFinitePixels { ref item, count: 4, column: 3, row: 2, .. } if item == "north:1"),
        "{e:?}"
    );
    assert!(files.is_empty());
    let (r, files) = run(
        d.path(),
        &ConvertOptions {
            repair_nonfinite: Some(true),
            ..ConvertOptions::default()
        },
    );
    let s = r.unwrap();
    assert_eq!(s.repairs.nonfinite, 4);
    assert_eq!(files, vec!["out.sslf"]);
}

fn write_raw_exr(path: &Path, img: &sslf_model::HdrImage) {
    use exr::prelude::*;
    let w = img.width as usize;
    let px = img.pixels.clone();
    let channels = SpecificChannels::rgb(move |Vec2(x, y): Vec2<usize>| {
        let p = px[y * w + x];
        (p[0], p[1], p[2])
    });
    Image::from_channels((w, img.height as usize), channels)
        .write()
        .to_file(path)
        .unwrap();
}

#[test]
fn a_bracket_saturated_in_every_exposure_is_an_error_or_bounded() {
    let (g, k) = BRACKETED;
    let saturate = |dir: &Path, rows: u32| {
        for e in 0..8 {
            let p = dir.join(format!("brackets/{g}_{k:02}_e{e}.ppm"));
            let (w, h, mut px) = sslf_io::ldr::read_ppm(&p).unwrap();
            for j in 0..rows {
                for i in 0..w {
                    px[(j * w + i) as usize] = [255; 3];
                }
            }
            sslf_io::ldr::write_ppm(&p, w, h, &px).unwrap();
        }
    };
    // Four rows (of 24) white in every exposure: far above the 1 % allowed.
    let d = copy_fixture();
    saturate(d.path(), 4);
    let (r, files) = run(d.path(), &ConvertOptions::default());
    let e = r.unwrap_err();
    println!("{e}");
    assert!(
        matches!(e, ConvertError::SaturatedBracket { ref item, count, .. } if item == "patch-x:2" && count == 4 * W as usize),
        "{e:?}"
    );
    assert!(files.is_empty());
    // Allowed up to 20 %: the pixels get the bracket's upper bound exp(g(255)) / t_min, counted.
    edit_manifest(d.path(), |v| {
        v["parameters"]["max_saturated_fraction"] = serde_json::json!(0.2)
    });
    let (r, _) = run(d.path(), &ConvertOptions::default());
    let s = r.unwrap();
    assert!(s.repairs.saturated >= 4 * W as usize, "{:?}", s.repairs);
}

#[test]
fn duplicate_positions_non_rotations_and_probes_outside_are_errors() {
    let d = copy_fixture();
    // An explicit probe at the position of south:0 (the south stage's start). By default
    // it is dropped (the first in manifest order is kept) and named in the summary.
    edit_manifest(d.path(), |v| {
        let start = v["stages"][7]["start"].clone();
        v["probes"] = serde_json::json!([{ "name": "extra", "position": start, "image": "probes/south_00.exr" }]);
    });
    let (r, _) = run(d.path(), &ConvertOptions::default());
    let s = r.unwrap();
    assert_eq!(s.probes, 45);
    assert_eq!(
        s.dropped_duplicates,
        vec!["extra (at the position of south:0)"]
    );
    // With the policy "error" it is an error naming both.
    edit_manifest(d.path(), |v| {
        v["parameters"]["duplicates"] = serde_json::json!("error");
    });
    let (r, files) = run(d.path(), &ConvertOptions::default());
    let e = r.unwrap_err();
    println!("{e}");
    assert!(
        matches!(e, ConvertError::DuplicatePosition { ref first, ref second, .. } if first == "south:0" && second == "extra"),
        "{e:?}"
    );
    assert!(files.is_empty());

    let d = copy_fixture();
    edit_manifest(d.path(), |v| {
        v["stages"][1]["transform"] =
            serde_json::json!({"rotation": [1, 0, 0, 0, 1, 0, 0, 0, 1.1]});
    });
    let (r, _) = run(d.path(), &ConvertOptions::default());
    let e = r.unwrap_err();
    println!("{e}");
    assert!(
        matches!(e, ConvertError::Pose { ref item, .. } if item == "patch-y:0"),
        "{e:?}"
    );

    let d = copy_fixture();
    edit_manifest(d.path(), |v| {
        v["stages"][2]["transform"] = serde_json::json!({"translation": [0, 0, 3.0]});
    });
    let (r, _) = run(d.path(), &ConvertOptions::default());
    let e = r.unwrap_err();
    println!("{e}");
    assert!(
        matches!(e, ConvertError::OutsideMesh { ref item, .. } if item == "table:0"),
        "{e:?}"
    );
}

/// Degenerate triangles (a repeated index, collinear corners) are dropped, counted, and the
/// conversion is otherwise unchanged: the same light sources by original index.
#[test]
fn degenerate_triangles_are_dropped() {
    let d = copy_fixture();
    let mut obj = std::fs::read_to_string(common::mesh_path()).unwrap();
    // Vertices 1 and 2 of the OBJ are floor corners (0,0,0) and (4,0,0); vertex 69 is their
    // midpoint, so 1-69-2 is collinear; 5-5-6 repeats an index. Appended after every other
    // face, so the original triangle numbers stay the same.
    obj.push_str("v 2 0 0\no junk\nf 1 69 2\nf 5 5 6\n");
    std::fs::write(d.path().join("room.obj"), obj).unwrap();
    edit_manifest(d.path(), |v| {
        v["mesh"]["path"] = serde_json::json!("room.obj")
    });
    let (r, _) = run(d.path(), &ConvertOptions::default());
    let s = r.unwrap();
    assert_eq!(s.dropped_degenerate, 2);
    let base = &converted().summary;
    assert_eq!(s.mesh_triangles, base.mesh_triangles);
    assert_eq!(s.light_triangles_original, base.light_triangles_original);
}

#[test]
fn a_manifest_with_a_typo_names_the_key() {
    let d = copy_fixture();
    edit_manifest(d.path(), |v| v["paramters"] = serde_json::json!({}));
    let (r, files) = run(d.path(), &ConvertOptions::default());
    let e = r.unwrap_err();
    println!("{e}");
    assert!(e.to_string().contains("paramters"), "{e}");
    assert!(files.is_empty());
}

/// An output path that cannot be written fails before the manifest is even read (issue 11:
/// `-o` problems were found only after the whole conversion), naming the path.
#[test]
fn an_unwritable_output_fails_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let stages = std::sync::Mutex::new(0usize);
    let count = |p: sslf_convert_probes::Progress<'_>| {
        if matches!(p, sslf_convert_probes::Progress::Stage { .. }) {
            *stages.lock().unwrap() += 1;
        }
    };
    let missing = dir.path().join("no-such-folder/out.sslf");
    let manifest = dir.path().join("no-such-manifest.json");
    let opts = sslf_convert_probes::ConvertOptions::default();
    for (out, says) in [
        (missing.as_path(), "does not exist"),
        (dir.path(), "is a folder"),
    ] {
        let err = sslf_convert_probes::convert(&manifest, out, &opts, &count).unwrap_err();
        assert!(
            matches!(err, sslf_convert_probes::ConvertError::Output { .. }),
            "{err}"
        );
        assert!(err.to_string().contains(says), "{err}");
    }
    assert_eq!(*stages.lock().unwrap(), 0);
    // Nothing left behind by the check.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}
