//! The light-source battery (`samples/battery`, issue 10): scenes made to trip light
//! extraction — a box open onto black, a night room, three lamps spanning 100 : 1, a dense
//! mesh, a two-triangle panel, a room lit by a sunset through its window, a corridor with a
//! doorway and a sunlit floor — each captured by the simulator from its own scene file
//! (128 × 64 probes at 16 spp; the daylight scenes' committed at 256), converted with the
//! defaults, and scored against the scene's emitting
//! materials: precision and recall by emitting area ≥ 0.95, and each light's flux from its
//! tables within 5 %.
//!
//! The flux of a light is `π Σ A_t L̄_t` over its triangles found, `L̄_t` the mean luminance of
//! the samples of the triangle's three vertex tables (the simulator's emitters are Lambertian,
//! so every sample should read the emitter's radiance); the truth is `π · Y(emission) · A`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use sslf_convert_probes::validate::load_mesh;
use sslf_convert_probes::{ConvertOptions, Summary, convert};
use sslf_field::LightField;
use sslf_io::mesh::UpAxis;
use sslf_model::image::luminance;
use sslf_sim::{RenderSettings, Scene, capture};

fn battery_dir(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../samples/battery")
        .join(name)
}

/// One scene's light-extraction score.
struct Score {
    precision: f64,
    recall: f64,
    /// Per light (emitting material): (name, true flux, recovered flux).
    flux: Vec<(String, f64, f64)>,
}

/// Captures, converts and scores scene `name` of the battery; a scene whose probes are
/// committed (`probes/`, rendered once at length) is converted from them instead.
fn score(name: &str) -> Score {
    let dir = battery_dir(name);
    if dir.join("probes/sidecar.json").is_file() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("out.sslf");
        let (score, summary) = score_capture(name, &dir, &dir.join("manifest.json"), &out);
        let reference = dir.join("reference/held-out/sidecar.json");
        held_out_check(name, &out, &reference, &summary, OTHER_EXCESS_16SPP);
        return score;
    }
    let scene_path = dir.join("scene.json");
    let (scene, file) = Scene::load(&scene_path).unwrap();
    let spec = file.capture.clone().unwrap();
    let settings = RenderSettings::from_defaults(&file.render);
    let tmp = tempfile::tempdir().unwrap();
    capture(
        &scene,
        &spec,
        &settings,
        &scene_path,
        &tmp.path().join("capture"),
        &|_| {},
    )
    .unwrap();
    let mut manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap();
    let mesh_path = dir.join("mesh.obj");
    manifest["mesh"]["path"] = serde_json::json!(mesh_path.to_str().unwrap());
    let manifest_path = tmp.path().join("manifest.json");
    std::fs::write(&manifest_path, serde_json::to_vec(&manifest).unwrap()).unwrap();
    let out = tmp.path().join("out.sslf");
    let (score, summary) = score_capture(name, &dir, &manifest_path, &out);
    let reference = dir.join("reference/held-out/sidecar.json");
    if reference.is_file() {
        held_out_check(name, &out, &reference, &summary, OTHER_EXCESS_16SPP);
    }
    score
}

/// Bound on the error outside the light sources, in excess of the references' noise floor,
/// for the battery's 16-spp captures: the probes' own noise (a quarter of a pixel's value at
/// 16 spp, blended by Eq. 6 over 4 probes) is most of it. A regression guard, not issue 10's
/// 5 %, which cleaner probes are needed to meet (measured 0.027 … 0.078 when it was set).
const OTHER_EXCESS_16SPP: f32 = 0.12;

/// Issue 10's bounds on the whole image's error in excess of the noise floor, lights
/// included: the mean over a scene's held-out views, the worst view, and the mean after a
/// 4 × 4 box filter. Measured when they were set (mean / worst / 4 × 4): dense 0.024 / 0.041 /
/// 0.011, night room 0.023 / 0.042 / 0.009, open box 0.039 / 0.053 / 0.015, Mitsuba's open
/// box 0.026 / 0.036 / 0.009, panel 0.041 / 0.051 / 0.015, three lamps 0.043 / 0.060 / 0.015.
const MEAN_EXCESS: f32 = 0.05;
/// See [`MEAN_EXCESS`].
const WORST_EXCESS: f32 = 0.10;
/// See [`MEAN_EXCESS`].
const MEAN_EXCESS_BOX4: f32 = 0.03;

/// Renders the container `out` at the held-out positions of `reference` (converged
/// references committed beside the scene) at 64 spp, prints the table and checks every
/// image's error outside the light sources, in excess of the noise floor, against `bound`.
fn held_out_check(name: &str, out: &Path, reference: &Path, summary: &Summary, bound: f32) {
    let settings = sslf_reader::CheckSettings {
        // What the converter decided (the container's reconstruction metadata).
        resolve: sslf_reader::ResolveSettings::new(summary.k as usize, summary.max_distance),
        spp: 64,
        edge_spp: sslf_reader::panorama::DEFAULT_EDGE_SPP,
        seed: 0,
        out_dir: None,
        best_effort: false,
    };
    let report = sslf_reader::check(out, reference, &settings, &|_| {}).unwrap();
    print!(
        "{name}: held-out check against {}\n{}",
        reference.display(),
        report.table()
    );
    assert!(
        report.mean_excess() <= MEAN_EXCESS,
        "{name}: mean excess {}",
        report.mean_excess()
    );
    assert!(
        report.mean_excess_box4() <= MEAN_EXCESS_BOX4,
        "{name}: mean 4 × 4 excess {}",
        report.mean_excess_box4()
    );
    for i in &report.images {
        let excess = sslf_reader::metrics::excess_over(i.rel_rmse_other, i.noise_floor);
        println!(
            "{name}: {}: outside the light sources {excess:.4} in excess of the floor",
            i.file
        );
        assert!(excess <= bound, "{name} {}: {excess}", i.file);
        assert!(
            i.excess <= WORST_EXCESS,
            "{name} {}: excess {}",
            i.file,
            i.excess
        );
    }
}

/// Converts the capture of `manifest_path` (of battery scene `dir`) into `out` with the
/// defaults and scores its light sources; also returns the conversion summary.
fn score_capture(name: &str, dir: &Path, manifest_path: &Path, out: &Path) -> (Score, Summary) {
    let scene_path = dir.join("scene.json");
    let mesh_path = dir.join("mesh.obj");
    let summary = convert(manifest_path, out, &ConvertOptions::default(), &|_| {}).unwrap();

    let file_scene = sslf_io::scene::load_scene_file(&scene_path).unwrap();
    let mesh = load_mesh(&mesh_path, UpAxis::Z).unwrap();
    assert_eq!(mesh.dropped_degenerate, 0);
    let emission: BTreeMap<&str, f64> = file_scene
        .materials
        .iter()
        .filter(|(_, m)| m.emission.iter().any(|e| *e > 0.0))
        .map(|(n, m)| (n.as_str(), luminance(m.emission) as f64))
        .collect();
    let group = |t: usize| mesh.groups[t].as_str();
    let area = |t: usize| mesh.mesh.triangle_area(t as u32) as f64;
    let n = mesh.mesh.triangles.len();
    let found: Vec<bool> = (0..n)
        .map(|t| summary.light_triangles_original.contains(&(t as u32)))
        .collect();
    let truth: Vec<bool> = (0..n).map(|t| emission.contains_key(group(t))).collect();
    let sum = |f: &dyn Fn(usize) -> bool| (0..n).filter(|&t| f(t)).map(area).sum::<f64>();
    let tp = sum(&|t| found[t] && truth[t]);
    let precision = tp / sum(&|t| found[t]).max(f64::MIN_POSITIVE);
    let recall = tp / sum(&|t| truth[t]);
    print_tests(name, &summary, &mesh);

    let lf = LightField::open(out).unwrap();
    let tables = lf.tables().unwrap();
    let written = lf.mesh().unwrap();
    // A triangle's flux from its tables: `π A L̄`, L̄ the mean luminance of the samples of its
    // three vertex tables (the simulator's emitters are Lambertian: every sample should read
    // the emitter's radiance).
    let mean_l = |v: u32| -> Option<f64> {
        let r = &tables.get(&v)?.data().radiance;
        Some(r.iter().map(|c| luminance(*c) as f64).sum::<f64>() / r.len().max(1) as f64)
    };
    let triangle_flux = |t: u32| -> f64 {
        let ls: Vec<f64> = written.triangles[t as usize]
            .iter()
            .filter_map(|&v| mean_l(v))
            .collect();
        let lt = ls.iter().sum::<f64>() / ls.len().max(1) as f64;
        std::f64::consts::PI * written.triangle_area(t) as f64 * lt
    };
    let mut flux = Vec::new();
    for (&light, &l) in &emission {
        let true_flux = std::f64::consts::PI * l * sum(&|t| group(t) == light);
        let got: f64 = summary
            .light_triangles
            .iter()
            .zip(&summary.light_triangles_original)
            .filter(|(_, o)| group(**o as usize) == light)
            .map(|(&t, _)| triangle_flux(t))
            .sum();
        flux.push((light.to_string(), true_flux, got));
    }
    println!(
        "{name}: {} light-source triangles found; precision {precision:.3}, recall {recall:.3} \
         (by emitting area)",
        summary.light_triangles.len()
    );
    for (light, t, g) in &flux {
        println!(
            "{name}: {light}: flux truth {t:.4}, from tables {g:.4} ({:+.1} %)",
            100.0 * (g / t - 1.0)
        );
    }
    (
        Score {
            precision,
            recall,
            flux,
        },
        summary,
    )
}

/// The energy test's verdicts, grouped by material, as the closing table of a scene.
fn print_tests(name: &str, s: &Summary, mesh: &sslf_convert_probes::validate::LoadedMesh) {
    // Per material: tested, emitters, apparent albedo range, measured radiance range.
    type Row = (usize, usize, f32, f32, f32, f32);
    let mut by: BTreeMap<&str, Row> = BTreeMap::new();
    for v in &s.light_tests {
        let e = by
            .entry(mesh.groups[v.triangle as usize].as_str())
            .or_insert((0, 0, f32::INFINITY, 0.0, f32::INFINITY, 0.0));
        e.0 += 1;
        e.1 += v.emitter as usize;
        e.2 = e.2.min(v.apparent_albedo);
        e.3 = e.3.max(v.apparent_albedo);
        if let Some(r) = v.radiance {
            e.4 = e.4.min(r);
            e.5 = e.5.max(r);
        }
    }
    for (g, (n, k, lo, hi, rlo, rhi)) in by {
        println!(
            "{name}: candidates {g:<12} {n:>5} tested, {k:>5} emitters, apparent albedo {lo:.3} … {hi:.3}, radiance {rlo:.3} … {rhi:.3}"
        );
    }
}

/// Precision and recall by area ≥ 0.95 (issue 10); flux within 5 % (issue 10: the tables
/// carry each light's power, the quantity that lights an object), except for the lights named
/// in `known_gaps` with their own bound.
fn assert_score(s: &Score, known_gaps: &[(&str, f64)]) {
    assert!(s.precision >= 0.95, "precision {}", s.precision);
    assert!(s.recall >= 0.95, "recall {}", s.recall);
    for (light, t, g) in &s.flux {
        let bound = known_gaps
            .iter()
            .find(|(l, _)| l == light)
            .map_or(0.05, |(_, b)| *b);
        assert!(
            (g / t - 1.0).abs() <= bound,
            "{light}: flux {g} against {t}"
        );
    }
}

#[test]
fn open_box() {
    assert_score(&score("open-box"), &[]);
}

#[test]
fn night_room() {
    assert_score(&score("night-room"), &[]);
}

#[test]
fn three_lamps() {
    // The dim sconce hangs 2 cm off the wall, 10 cm under a ceiling the bright lamp lights,
    // and most probes see it at a grazing angle, a sliver a few pixels across; its tables read
    // −2.7 % (−5.0 % while every rim pixel was unmixed with its neighbours' background).
    assert_score(&score("three-lamps"), &[]);
}

#[test]
fn dense_mesh() {
    assert_score(&score("dense"), &[]);
}

#[test]
fn two_triangle_panel() {
    assert_score(&score("panel"), &[]);
}

/// Daylight the reader was not tuned on: a sunset through a window, the low sun cast across
/// the room onto a wall (the sample room, whose sun falls on the floor, is the only other
/// daylight scene). The sunlit wall must not be taken for a light.
#[test]
fn sunset_room() {
    assert_score(&score("sunset-room"), &[]);
}

/// A scene made after the reader's last change, to judge it on what it was never tuned on
/// (issue 10): a corridor split by a partition with a doorway, a lamp in one half, a window
/// onto a courtyard (`courtyard.exr`) and the sun's patch on the floor in the other; probes
/// committed at 256 spp. The sunlit floor and bench must not be taken for lights.
#[test]
fn corridor() {
    assert_score(&score("corridor"), &[]);
}

/// The second judge (issue 10): the open box rendered by Mitsuba 3 (judge/mitsuba, committed
/// references, 256-spp probes and 4096-spp held-out probes), converted by our converter and
/// read back by our reader. The same light-source bounds as for our simulator's capture; and
/// our render at the held-out positions against Mitsuba's, outside the light sources, within
/// 5 % in excess of the references' noise floor (issue 10's bound).
#[test]
fn open_box_rendered_by_mitsuba() {
    let judge = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../judge/mitsuba/open-box");
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("mitsuba.sslf");
    let (s, summary) = score_capture(
        "mitsuba-open-box",
        &battery_dir("open-box"),
        &judge.join("manifest.json"),
        &out,
    );
    assert_score(&s, &[]);
    assert_eq!(summary.probes, 40);
    held_out_check(
        "mitsuba-open-box",
        &out,
        &judge.join("held-out/sidecar.json"),
        &summary,
        0.05,
    );
}
