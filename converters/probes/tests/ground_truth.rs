//! The converter against the sample room's ground truth: light-source precision and recall,
//! tables reproducing their samples, held-out probes' view of the lamp, deterministic bytes,
//! and the bracket merge against the HDR probe it was exposed from.

mod common;

use std::collections::HashMap;

use common::{BRACKETED, converted, fixture, mesh_path};
use glam::Vec3;
use sslf_convert_probes::check::{HeldOut, light_prediction_error};
use sslf_convert_probes::merge::{ResponseCurve, merge_bracket, recover_response};
use sslf_convert_probes::validate::load_mesh;
use sslf_convert_probes::{ConvertOptions, convert};
use sslf_field::LightField;
use sslf_io::mesh::UpAxis;
use sslf_model::{LightGroups, LightReader};
use sslf_model::{Pose, ProbeView, Projection, RadianceTable, RayCaster};

/// Triangles of emitting materials (the lamp) in the mesh file, by triangle index.
fn emitter_triangles() -> Vec<bool> {
    let scene = sslf_io::scene::load_scene_file(&common::scene_path()).unwrap();
    let emissive: Vec<&String> = scene
        .materials
        .iter()
        .filter(|(_, m)| m.emission.iter().any(|e| *e > 0.0))
        .map(|(n, _)| n)
        .collect();
    let m = load_mesh(&mesh_path(), UpAxis::Z).unwrap();
    assert_eq!(m.dropped_degenerate, 0);
    m.groups.iter().map(|g| emissive.contains(&g)).collect()
}

#[test]
fn light_sources_cover_the_lamp() {
    let c = converted();
    let s = &c.summary;
    let truth = emitter_triangles();
    let mesh = load_mesh(&mesh_path(), UpAxis::Z).unwrap();
    let found: Vec<bool> = (0..truth.len())
        .map(|t| s.light_triangles_original.contains(&(t as u32)))
        .collect();
    let tp = found.iter().zip(&truth).filter(|(f, t)| **f && **t).count();
    let n_found = found.iter().filter(|f| **f).count();
    let n_true = truth.iter().filter(|t| **t).count();
    let area = |sel: &dyn Fn(usize) -> bool| -> f32 {
        (0..truth.len())
            .filter(|&t| sel(t))
            .map(|t| mesh.mesh.triangle_area(t as u32))
            .sum()
    };
    let tp_area = area(&|t| found[t] && truth[t]);
    let precision = tp as f64 / n_found as f64;
    let recall = tp as f64 / n_true as f64;
    let precision_area = tp_area / area(&|t| found[t]);
    let recall_area = tp_area / area(&|t| truth[t]);
    let escaped = s.rays_escaped as f64 / s.rays_cast as f64;
    println!(
        "light-source triangles: {n_found} found, {n_true} emitters; precision {precision:.3} \
         (by area {precision_area:.3}), recall {recall:.3} (by area {recall_area:.3}); \
         {:.1} % of the {} bright rays left through the window opening",
        100.0 * escaped,
        s.rays_cast
    );
    let groups: Vec<&str> = s
        .light_triangles_original
        .iter()
        .map(|&t| mesh.groups[t as usize].as_str())
        .collect();
    println!("found triangles' groups: {groups:?}");

    // Every lamp triangle is found: the lamp is the brightest thing most probes see.
    assert_eq!(recall, 1.0);
    // The window has no triangles: its bright sky leaves the mesh. A real share of the bright
    // rays must do so, or the window would be missing from what Otsu called bright.
    assert!(escaped > 0.01, "{escaped}");
    // Issue 10: precision by emitting area ≥ 0.95. The sunlit table and floor are not lights
    // (the energy test: their apparent albedo is below 1.5).
    assert!(precision_area >= 0.95, "{precision_area}");
}

/// Tables give back every sample they were built from: the samples are recomputed here from
/// the probes stored in the container (bit-identical f32 to the inputs) and looked up
/// through the stored tables. At a stored sample the barycentric weights are (1, 0, 0) up to
/// the rounding of the f32 disk coordinates (~1e-7), which the table's contrast amplifies:
/// the tolerance is 3e-5 of the table's largest sample value (≈ 250 f32 ulps of it).
#[test]
fn tables_reproduce_their_input_samples() {
    let c = converted();
    let lf = LightField::open(&c.out).unwrap();
    let mesh = lf.mesh().unwrap();
    let tables = lf.tables().unwrap();
    let infos = lf.probe_infos().unwrap();
    let images: Vec<_> = (0..infos.len())
        .map(|i| lf.probe_image(i).unwrap())
        .collect();
    let views: Vec<ProbeView> = infos
        .iter()
        .zip(&images)
        .map(|(info, image)| ProbeView {
            image,
            projection: info.projection,
            pose: info.pose,
            missing_cone: info.missing_cone,
        })
        .collect();
    let caster = RayCaster::new(&mesh.positions, &mesh.triangles);
    assert_eq!(tables.len(), c.summary.tables);
    let (mut worst, mut checked) = (0f32, 0usize);
    let inset = 0.5; // the default sample_inset: samples are read half-way to the centroid
    let light: Vec<u32> = (0..mesh.triangles.len() as u32)
        .filter(|t| c.summary.light_triangles.contains(t))
        .collect();
    let groups = LightGroups::new(&mesh, &light, |_, _| true);
    let reader = LightReader {
        mesh: &mesh,
        caster: &caster,
        groups: &groups,
    };
    for (&v, table) in &tables {
        // The sample point, as the converter chooses it (largest incident light triangle).
        let t = light
            .iter()
            .filter(|&&t| mesh.triangles[t as usize].contains(&v))
            .max_by(|&&a, &&b| {
                mesh.triangle_area(a)
                    .total_cmp(&mesh.triangle_area(b))
                    .then(b.cmp(&a))
            })
            .copied()
            .unwrap();
        let [a, b, cc] = mesh.triangle_positions(t).unwrap();
        let p = mesh.positions[v as usize];
        let x = p + inset * ((a + b + cc) / 3.0 - p);
        let (dirs, rad) = reader.point_samples(x, &views);
        let top = table
            .data()
            .radiance
            .iter()
            .flatten()
            .fold(0f32, |m, v| m.max(*v));
        assert_eq!(
            dirs.len(),
            table.len(),
            "vertex {v}: samples merged or lost"
        );
        for (d, r) in dirs.iter().zip(&rad) {
            let got = table.lookup(*d);
            for k in 0..3 {
                let err = (got[k] - r[k]).abs();
                assert!(err <= 3e-5 * top, "vertex {v}: {got:?} vs {r:?}");
                worst = worst.max(err / top);
            }
            checked += 1;
        }
    }
    println!(
        "{} tables, {checked} samples read back; worst error {worst:e} of the table's largest value",
        tables.len()
    );
    assert!(checked >= 4 * 10, "{checked}");
}

/// Held-out probes (never converter input) looking at the lamp: the tables' prediction
/// against the rendered pixels (see `check::light_prediction_error`).
fn held_out_lamp_error(
    tables: &HashMap<u32, RadianceTable>,
    mesh: &sslf_model::Mesh,
) -> (f64, f64, usize) {
    let f = fixture();
    let truth = emitter_triangles();
    let images: Vec<_> = (0..f.held_out.len())
        .map(|k| {
            sslf_io::hdr::read_hdr_image(&f.path().join(format!("held-out/held_{k:02}.exr")))
                .unwrap()
        })
        .collect();
    let held: Vec<HeldOut> = f
        .held_out
        .iter()
        .zip(&images)
        .map(|(p, image)| HeldOut {
            pose: Pose::at(Vec3::from_array(*p)),
            projection: Projection::LatLong,
            image,
        })
        .collect();
    let e = light_prediction_error(mesh, tables, &truth, &held);
    (e.bias, e.rms, e.pixels)
}

#[test]
fn held_out_probes_see_the_lamp_as_predicted() {
    let c = converted();
    let lf = LightField::open(&c.out).unwrap();
    let (bias, rms, n) = held_out_lamp_error(&lf.tables().unwrap(), &lf.mesh().unwrap());
    println!(
        "held-out view of the lamp (default sample_inset 0.5): {n} pixels, mean-luminance \
         bias {:+.1} %, per-pixel RMS relative error {:.1} %",
        100.0 * bias,
        100.0 * rms
    );
    assert!(n >= 50, "{n} lamp pixels");
    // Stated bounds: 5 % bias, 8 % RMS. What is left is interpolation over the table's
    // Delaunay triangles, the probes' 4-spp noise and the blocked-share model (a uniform
    // lamp, background from the neighbouring pixels).
    assert!(bias.abs() < 0.05 && rms < 0.08, "{bias} {rms}");

    // At the paper's vertices (inset 0) on the lamp's rim, with plain lookups (the paper as
    // printed) and with the background taken out of the rim pixels.
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let mut rows = Vec::new();
    for unmix in [false, true] {
        let out = dir.path().join(format!("inset0-{unmix}.sslf"));
        convert(
            &f.path().join("manifest.json"),
            &out,
            &ConvertOptions {
                sample_inset: Some(0.0),
                unmix_edges: Some(unmix),
                ..ConvertOptions::default()
            },
            &|_| {},
        )
        .unwrap();
        let lf = LightField::open(&out).unwrap();
        let (b, r, _) = held_out_lamp_error(&lf.tables().unwrap(), &lf.mesh().unwrap());
        println!(
            "held-out view of the lamp (sample_inset 0, the paper's vertices, unmix_edges \
             {unmix}): mean-luminance bias {:+.1} %, per-pixel RMS relative error {:.1} %",
            100.0 * b,
            100.0 * r
        );
        rows.push((b, r));
    }
    let [(bias0, rms0), (bias_u, rms_u)] = [rows[0], rows[1]];
    // Plain lookups on the rim see about a quarter lamp at a corner: a much dimmer lamp.
    // Unmixed, the rim vertices read the lamp itself, from a neighbouring pixel wholly on the
    // lamp where the probe has one, else the corner pixel unmixed (a quarter of it is lamp,
    // so its errors are amplified 4 ×). Measured +2.4 % bias, 5.2 % RMS (16.9 % when every
    // corner pixel was unmixed with a 4 × 4-ray share); stated bounds 5 % bias, 8 % RMS.
    assert!(bias_u.abs() < 0.05 && rms_u < 0.08, "{bias_u} {rms_u}");
    assert!(bias0 < -0.4 && rms0 > rms_u, "{bias0} {rms0}");
}

#[test]
fn converting_twice_gives_the_same_bytes() {
    let c = converted();
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("again.sslf");
    // A different thread count must not change a byte either.
    convert(
        &f.path().join("manifest.json"),
        &out,
        &ConvertOptions {
            threads: Some(1),
            ..ConvertOptions::default()
        },
        &|_| {},
    )
    .unwrap();
    let a = std::fs::read(&c.out).unwrap();
    let b = std::fs::read(&out).unwrap();
    assert_eq!(a.len(), b.len());
    assert!(a == b, "the two containers differ");
    let lf = LightField::open(&out).unwrap();
    lf.container().validate().unwrap();
    let md = lf.metadata().unwrap();
    assert_eq!(md.provenance.converter, "sslf convert probes");
    assert!(md.provenance.manifest_hash.starts_with("sha256:"));
    // Mesh + 45 probe files (one probe is a bracket of 8 exposures instead of its EXR).
    assert_eq!(md.provenance.sources.len(), 1 + 44 + 8);
    assert_eq!(md.reconstruction.idw_max_distance, Some(1.5));
    assert_eq!(md.reconstruction.idw_k, Some(8));
    assert_eq!(lf.probe_count().unwrap(), 45);
}

/// The bracketed probe merged through the given response equals the HDR image it was exposed
/// from within 8-bit quantization; the response recovered from the bracket alone matches the
/// true curve up to its free offset.
#[test]
fn bracket_merge_matches_the_hdr_probe() {
    let f = fixture();
    let (g, k) = BRACKETED;
    let exposures: Vec<Vec<[u8; 3]>> = (0..f.exposures.len())
        .map(|e| {
            sslf_io::ldr::read_ppm(&f.path().join(format!("brackets/{g}_{k:02}_e{e}.ppm")))
                .unwrap()
                .2
        })
        .collect();
    let hdr =
        sslf_io::hdr::read_hdr_image(&f.path().join(format!("probes/{g}_{k:02}.exr"))).unwrap();
    let (merged, stats) = merge_bracket(
        &exposures,
        &f.exposures,
        &ResponseCurve::gamma(2.2, 4.0),
        1.0,
    );
    // Pixels bright enough to reach z ≥ 64 in the longest exposure (L ≥ 0.012): 8-bit
    // rounding there is ≤ ½ / 64 in z, i.e. ≤ 2.2 · 0.5/64 ≈ 1.7 % in radiance; allow 3 %.
    let (mut worst, mut n) = (0f32, 0usize);
    for (m, h) in merged.iter().zip(&hdr.pixels) {
        for c in 0..3 {
            if h[c] > 0.012 && h[c] < 1.0 / (4.0 * f.exposures[0]) {
                worst = worst.max((m[c] / h[c] - 1.0).abs());
                n += 1;
            }
        }
    }
    println!("merge vs HDR: {n} channel values, worst relative error {worst:.4}; {stats:?}");
    assert!(n > 1000 && worst < 0.03, "{n} {worst}");

    let curve = recover_response(&[(&exposures, &f.exposures)], 10.0, 200).unwrap();
    let truth = ResponseCurve::gamma(2.2, 4.0);
    let mut worst_g = 0f64;
    for z in 32..=250usize {
        let d = curve.ln_exposure[1][z] - (truth.ln_exposure[1][z] - truth.ln_exposure[1][128]);
        worst_g = worst_g.max(d.abs());
    }
    println!("recovered response: worst |Δg| over z 32…250 = {worst_g:.4}");
    // One 48 × 24 probe has few distinct levels; 0.1 in ln is 10 % in radiance.
    assert!(worst_g < 0.1, "{worst_g}");
}

/// The paper's count rule as printed, on this coarse mesh: the floor and ceiling (two triangles
/// each) collect more bright hits than the lamp, so it misses the lamp — the reason
/// the paper's rule is not the default.
#[test]
fn the_hit_count_rule_favours_big_triangles() {
    let f = fixture();
    let mut m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(f.path().join("manifest.json")).unwrap()).unwrap();
    m["parameters"]["light_selection"] = serde_json::json!("hit-count");
    let manifest = f.path().join("manifest-hit-count.json");
    std::fs::write(&manifest, serde_json::to_string(&m).unwrap()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let s = convert(
        &manifest,
        &dir.path().join("hc.sslf"),
        &ConvertOptions::default(),
        &|_| {},
    )
    .unwrap();
    let truth = emitter_triangles();
    let tp = s
        .light_triangles_original
        .iter()
        .filter(|&&t| truth[t as usize])
        .count();
    println!(
        "hit-count rule: {} triangles found, {tp} of them lamp (recall {:.2})",
        s.light_triangles.len(),
        tp as f64 / truth.iter().filter(|t| **t).count() as f64
    );
    assert!(
        tp < 2,
        "the count rule found the lamp on a coarse mesh after all"
    );
}

/// The whole bracket path with a recovered response: `recover` with `scale` set to the true
/// curve's `exp(g(128))` puts the merged probe on the HDR probes' scale; the stored probe then
/// equals the HDR image it was exposed from within 5 % (8-bit rounding ≤ 2.5 %, recovery
/// error ≤ 0.4 % in ln, see `bracket_merge_matches_the_hdr_probe`).
#[test]
fn a_recovered_response_converts_on_the_true_scale() {
    let f = fixture();
    let mut m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(f.path().join("manifest.json")).unwrap()).unwrap();
    let scale = ResponseCurve::gamma(2.2, 4.0).ln_exposure[0][128].exp();
    m["responses"]["camera"] = serde_json::json!({"kind": "recover", "scale": scale});
    let manifest = f.path().join("manifest-recover.json");
    std::fs::write(&manifest, serde_json::to_string(&m).unwrap()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rec.sslf");
    let s = convert(&manifest, &out, &ConvertOptions::default(), &|_| {}).unwrap();
    assert_eq!(s.bracketed_probes, 1);
    let lf = LightField::open(&out).unwrap();
    // patch-x is the first stage: probe number BRACKETED.1.
    let stored = lf.probe_image(BRACKETED.1 as usize).unwrap();
    let (g, k) = BRACKETED;
    let hdr =
        sslf_io::hdr::read_hdr_image(&f.path().join(format!("probes/{g}_{k:02}.exr"))).unwrap();
    let (mut worst, mut n) = (0f32, 0usize);
    for (a, b) in stored.pixels.iter().zip(&hdr.pixels) {
        for c in 0..3 {
            if b[c] > 0.012 && b[c] < 1.0 / (4.0 * f.exposures[0]) {
                worst = worst.max((a[c] / b[c] - 1.0).abs());
                n += 1;
            }
        }
    }
    println!("recovered-response probe vs HDR: {n} values, worst relative error {worst:.4}");
    assert!(n > 1000 && worst < 0.05, "{n} {worst}");
}
