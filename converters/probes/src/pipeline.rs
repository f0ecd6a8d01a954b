//! The conversion, stage by stage (the paper's Sec. 2–3):
//!
//! 1. **validate** — manifest, mesh, poses, files, sizes, hashes ([`crate::validate`]);
//! 2. **merge** — response curves for the brackets (given, or recovered by Debevec–Malik);
//! 3. **extract** (pass 1 over the probes) — each probe decoded (brackets merged), checked,
//!    Otsu on its log luminance, its bright pixels cast onto the mesh; hit counts per triangle
//!    summed; the selection rule gives the light-source triangles (Sec. 3.1.1); the default
//!    rule reads the probes that its energy test needs once more (`sslf_model::emission`).
//!    Each decoded batch is streamed into the container at the same time (the images are
//!    compressed while the other threads cast rays), then the kd-tree over the probe
//!    positions is written (Sec. 3.2);
//! 4. **tables** (pass 2) — for every vertex of a light-source triangle, one sample per probe
//!    that sees it unoccluded (Eq. 5 direction, radiance read from the probe), then its angular
//!    table (Sec. 3.1.2–3.1.3);
//! 5. **write** — mesh (with the light-source flags) and tables, provenance metadata, and the
//!    file appears atomically.
//!
//! No pass holds more than one batch of probe images (one per worker thread), so peak memory
//! does not grow with the probe count. Nothing is created at the output path unless every
//! stage succeeds.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use sslf_container::{Color, Coordinates, Metadata, Provenance, Reconstruction};
use sslf_model::emission::{EmissionParams, EmissionTest, EmissionVerdict, ProbeFrame};
use sslf_model::lights::{count_threshold, light_source_vertices, split_light_seams};
use sslf_model::{HdrImage, Mesh, RayCaster};

use crate::Progress;
use crate::error::ConvertError;
use crate::manifest::{LightSelection, Manifest, Parameters, ProbeEntry, Source};
use crate::passes::{
    HitCounts, Loader, Tables, build_tables, count_hits, open_writer, write_scene,
};
use crate::report::{StageTime, Summary};
use crate::validate::{
    ImageRepairs, ValidatedCapture, response_curves, valid_mask, validate_capture,
};

/// Overrides of the manifest's parameters (the command line's options); `None` keeps the
/// manifest's value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ConvertOptions {
    /// Store radiance as half floats.
    pub half: Option<bool>,
    /// zstd level 1–22.
    pub zstd_level: Option<i32>,
    /// Eq. 6's maximum distance d.
    pub max_distance: Option<f32>,
    /// Probes per IDW estimate.
    pub k: Option<u32>,
    /// Use every n-th probe for the tables.
    pub table_probe_stride: Option<u32>,
    /// Replace NaN/∞ pixels by 0.
    pub repair_nonfinite: Option<bool>,
    /// Sample inset towards the light triangle's centroid.
    pub sample_inset: Option<f32>,
    /// Take the background out of light-edge pixels (`Parameters::unmix_edges`).
    pub unmix_edges: Option<bool>,
    /// Worker threads (default: rayon's global pool).
    pub threads: Option<usize>,
}

impl ConvertOptions {
    fn apply(&self, p: &mut Parameters) -> Result<(), String> {
        if let Some(v) = self.half {
            p.half = v;
        }
        if let Some(v) = self.zstd_level {
            if !(1..=22).contains(&v) {
                return Err(format!("zstd level {v} not in 1…22"));
            }
            p.zstd_level = v;
        }
        if let Some(v) = self.max_distance {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("max distance {v} must be > 0"));
            }
            p.max_distance = Some(v);
        }
        if let Some(v) = self.k {
            if v == 0 {
                return Err("k must be ≥ 1".into());
            }
            p.k = v;
        }
        if let Some(v) = self.table_probe_stride {
            if v == 0 {
                return Err("table probe stride must be ≥ 1".into());
            }
            p.table_probe_stride = v;
        }
        if let Some(v) = self.sample_inset {
            if !(0.0..=0.9).contains(&v) {
                return Err(format!("sample inset {v} not in [0, 0.9]"));
            }
            p.sample_inset = v;
        }
        if let Some(v) = self.repair_nonfinite {
            p.repair_nonfinite = v;
        }
        if let Some(v) = self.unmix_edges {
            p.unmix_edges = v;
        }
        Ok(())
    }
}

/// Converts the capture described by `manifest_path` into the container `out` (see the module
/// doc). `progress` is called from the converting thread only.
pub fn convert(
    manifest_path: &Path,
    out: &Path,
    options: &ConvertOptions,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<Summary, ConvertError> {
    check_output(out)?;
    let manifest = Manifest::load(manifest_path)?;
    convert_manifest(manifest, manifest_path, out, options, progress)
}

/// Converts a manifest already read (with its bytes, hashed for the provenance), as
/// [`convert`] does; its relative paths resolve against `manifest_path`'s folder, which also
/// names it in messages. The ILF-plane converter ([`crate::ilf`]) builds its manifest in
/// memory and converts it here.
pub fn convert_manifest(
    manifest: (Manifest, Vec<u8>),
    manifest_path: &Path,
    out: &Path,
    options: &ConvertOptions,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<Summary, ConvertError> {
    check_output(out)?;
    match options.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()
            .map_err(|e| ConvertError::Empty(format!("cannot start {n} threads: {e}")))?
            .install(|| convert_in_pool(manifest, manifest_path, out, options, progress)),
        None => convert_in_pool(manifest, manifest_path, out, options, progress),
    }
}

/// Fails before any work when `out` cannot be written (a conversion can take minutes; its
/// output path should not fail at the end): `sslf_container::FileWriter::check_target`.
fn check_output(out: &Path) -> Result<(), ConvertError> {
    sslf_container::FileWriter::check_target(out).map_err(|e| ConvertError::Output {
        path: out.to_path_buf(),
        message: match e {
            // The path is named by the variant already.
            sslf_container::ContainerError::Io { source, .. } => source.to_string(),
            other => other.to_string(),
        },
    })
}

struct Clock<'a> {
    stages: Vec<StageTime>,
    start: Instant,
    progress: &'a (dyn Fn(Progress<'_>) + Sync),
}

impl Clock<'_> {
    fn begin(&mut self, name: &'static str) {
        self.start = Instant::now();
        (self.progress)(Progress::Stage { name });
    }
    fn end(&mut self, name: &'static str, items: u64, unit: &'static str) {
        self.stages.push(StageTime {
            name,
            seconds: self.start.elapsed().as_secs_f64(),
            items,
            unit,
        });
    }
}

/// The light-source triangles and the threshold used (see [`LightSelection`]).
///
/// `bright-fraction`: a triangle's score is `hits / max(seen, hits)`; Otsu's threshold is
/// taken over the scores, each triangle counted once per bright ray that hit it (so a triangle
/// glimpsed by one pixel barely moves the split); triangles scoring above it with at least
/// 0.1 % of all bright hits (and ≥ 2) are kept — the paper's "patches that contain few
/// intersections are abandoned".
/// `hit-count`: the model's Otsu on the counts (the paper's rule).
fn select_light_triangles(hits: &[u64], seen: &[u64], mode: LightSelection) -> (Vec<u32>, f64) {
    match mode {
        LightSelection::HitCount => {
            let counts32: Vec<u32> = hits
                .iter()
                .map(|&c| c.min(u32::MAX as u64) as u32)
                .collect();
            let threshold = count_threshold(&counts32);
            let tris = counts32
                .iter()
                .enumerate()
                .filter(|(_, c)| **c > 0 && **c >= threshold)
                .map(|(t, _)| t as u32)
                .collect();
            (tris, threshold as f64)
        }
        LightSelection::BrightFraction | LightSelection::Emission => {
            let score: Vec<f32> = hits
                .iter()
                .zip(seen)
                .map(|(&h, &s)| {
                    if h == 0 {
                        0.0
                    } else {
                        (h as f64 / s.max(h) as f64) as f32
                    }
                })
                .collect();
            // Each bright ray votes with its triangle's score (a histogram weighted by hits,
            // by repetition, capped so the input stays small).
            let total: u64 = hits.iter().sum();
            let scale = (total as f64 / 1e6).max(1.0);
            let values = hits
                .iter()
                .zip(&score)
                .filter(|(h, _)| **h > 0)
                .flat_map(|(h, &v)| {
                    std::iter::repeat_n(v, ((*h as f64 / scale).ceil() as usize).max(1))
                });
            let t = sslf_model::lights::otsu_threshold(values).unwrap_or(0.0);
            let min_hits = ((total as f64 * 1e-3).ceil() as u64).max(2);
            let tris = score
                .iter()
                .zip(hits)
                .enumerate()
                .filter(|(_, (v, h))| **h >= min_hits && **v > t)
                .map(|(k, _)| k as u32)
                .collect();
            (tris, t as f64)
        }
    }
}

/// Decodes the probes of a batch (indices), in order.
type BatchLoader<'a> = dyn Fn(&[usize]) -> Result<Vec<(HdrImage, ImageRepairs)>, ConvertError> + 'a;

/// Most candidate triangles the energy test examines (those with the most candidate hits):
/// bounds its rays (a few thousand per test point) on a dense mesh.
const MAX_EMISSION_CANDIDATES: usize = 4096;

/// The `emission` rule: candidates are the triangles hit at least twice by pixels above their
/// probe's candidate threshold; the bright sources integrated explicitly are those holding at
/// least 0.1 % of all bright hits (and ≥ 2), as `bright-fraction` keeps them; the probes the
/// test reads are decoded once more, a batch at a time.
fn emission_test(
    mesh: &sslf_model::Mesh,
    caster: &RayCaster,
    probes: &[ProbeEntry],
    hits: &[u64],
    candidate_hits: &[u64],
    tau: f32,
    load: &BatchLoader<'_>,
) -> Result<Vec<EmissionVerdict>, ConvertError> {
    let total: u64 = hits.iter().sum();
    let min_hits = ((total as f64 * 1e-3).ceil() as u64).max(2);
    let sources: Vec<u32> = (0..hits.len() as u32)
        .filter(|&t| hits[t as usize] >= min_hits)
        .collect();
    let mut candidates: Vec<u32> = (0..candidate_hits.len() as u32)
        .filter(|&t| candidate_hits[t as usize] >= 2 || hits[t as usize] >= min_hits)
        .collect();
    candidates.sort_by_key(|&t| std::cmp::Reverse(candidate_hits[t as usize]));
    candidates.truncate(MAX_EMISSION_CANDIDATES);
    candidates.sort_unstable();
    let frames: Vec<ProbeFrame> = probes
        .iter()
        .map(|p| ProbeFrame {
            pose: p.pose,
            projection: p.format.projection,
            width: p.format.width,
            height: p.format.height,
            missing_cone: p.format.missing_cone,
        })
        .collect();
    let params = EmissionParams {
        tau,
        ..EmissionParams::default()
    };
    let mut test = EmissionTest::plan(mesh, caster, &frames, &candidates, &sources, params);
    let needed = test.probes_needed();
    let batch = rayon::current_num_threads().max(1);
    for chunk in needed.chunks(batch) {
        for ((img, _), &i) in load(chunk)?.iter().zip(chunk) {
            test.feed(i, img);
        }
    }
    Ok(test.finish(caster))
}

/// How far apart (relative) the energy test's radiance of two light triangles may be for
/// them to count as one light (`sslf_model::LightGroups`, whose radiance a probe's pixels
/// across its edge are solved for, and `split_light_seams`): a
/// light split into triangles reads one radiance on all of them, to within its probes' noise
/// (the battery's lamps: within 1 %), while lights side by side that differ, such as the
/// battery's two-triangle panel (2 : 1), differ by far more than this.
const SAME_LIGHT_TOLERANCE: f32 = 0.2;

/// Per triangle: the energy test's measured radiance (luminance), where it measured one.
fn measured_radiance(triangles: usize, tests: &[EmissionVerdict]) -> Vec<Option<f32>> {
    let mut out = vec![None; triangles];
    for v in tests {
        if let Some(slot) = out.get_mut(v.triangle as usize) {
            *slot = v.radiance.filter(|r| r.is_finite() && *r > 0.0);
        }
    }
    out
}

/// Whether light triangles `a` and `b` are lights of different radiance: both measured by the
/// energy test and not within [`SAME_LIGHT_TOLERANCE`] of each other (without measurements,
/// as from the hit-count rules, lights are not told apart).
pub(crate) fn different_lights(measured: &[Option<f32>], a: u32, b: u32) -> bool {
    let get = |t: u32| measured.get(t as usize).copied().flatten();
    match (get(a), get(b)) {
        (Some(x), Some(y)) => a != b && (x - y).abs() > SAME_LIGHT_TOLERANCE * x.max(y),
        _ => false,
    }
}

/// Eq. 6's `d` when the manifest gives none (format-spec/manifest.md, `max_distance`): from
/// the probes' spacing ([`sslf_model::idw_reach::capture_max_distance`]), else ¼ of the mesh's
/// bounding-box diagonal where no point of the room is seen by a probe.
fn default_max_distance(capture: &ValidatedCapture, caster: &RayCaster, k: u32) -> f32 {
    let positions: Vec<glam::Vec3> = capture.probes.iter().map(|p| p.pose.position).collect();
    let (lo, hi) = capture.mesh.bounds;
    sslf_model::idw_reach::capture_max_distance(&positions, caster, lo, hi, k as usize)
        .unwrap_or(0.25 * capture.mesh.diagonal())
}

/// The valid-pixel mask of each probe, computed once per distinct image format.
fn probe_masks(probes: &[ProbeEntry]) -> Vec<Arc<Vec<bool>>> {
    let mut cache: Vec<(crate::manifest::ProbeFormat, Arc<Vec<bool>>)> = Vec::new();
    probes
        .iter()
        .map(|p| {
            if let Some((_, m)) = cache.iter().find(|(f, _)| *f == p.format) {
                return m.clone();
            }
            let m = Arc::new(valid_mask(p));
            cache.push((p.format, m.clone()));
            m
        })
        .collect()
}

/// Sec. 3.1.1 step 3 by the manifest's rule: the light-source triangles, the threshold
/// they passed, and the energy test's verdicts (empty for the count rules).
fn choose_lights(
    load: &Loader<'_>,
    mesh: &Mesh,
    caster: &RayCaster,
    hits: &HitCounts,
    params: &Parameters,
) -> Result<(Vec<u32>, f64, Vec<EmissionVerdict>), ConvertError> {
    Ok(match params.light_selection {
        LightSelection::Emission => {
            let tests = emission_test(
                mesh,
                caster,
                load.probes,
                &hits.hit,
                &hits.candidate,
                params.emitter_threshold,
                &|idx| load.batch(idx),
            )?;
            let tris = tests
                .iter()
                .filter(|v| v.emitter)
                .map(|v| v.triangle)
                .collect();
            (tris, params.emitter_threshold as f64, tests)
        }
        mode => {
            let (t, thr) = select_light_triangles(&hits.hit, &hits.seen, mode);
            (t, thr, Vec::new())
        }
    })
}

/// The container's metadata: units, the provenance (converter, parameters as used, the
/// manifest's hash, the sources) and the reconstruction settings the reader is to use.
fn container_metadata(
    manifest: &Manifest,
    manifest_bytes: &[u8],
    capture: &ValidatedCapture,
    params: &Parameters,
    max_distance: f32,
) -> Metadata {
    let parameters = manifest.parameter_strings(max_distance);
    Metadata {
        coordinates: Coordinates {
            units: manifest.units.clone(),
            ..Coordinates::default()
        },
        color: Color {
            radiance_units: manifest.radiance_units.clone(),
            ..Color::default()
        },
        provenance: Provenance {
            converter: "sslf convert probes".into(),
            converter_version: env!("CARGO_PKG_VERSION").into(),
            parameters,
            manifest_hash: format!(
                "sha256:{}",
                crate::validate::hex(&<sha2::Sha256 as sha2::Digest>::digest(manifest_bytes))
            ),
            sources: capture.sources.clone(),
        },
        reconstruction: Reconstruction {
            idw_k: Some(params.k),
            idw_max_distance: Some(max_distance),
        },
        ..Metadata::default()
    }
}

fn convert_in_pool(
    (mut manifest, manifest_bytes): (Manifest, Vec<u8>),
    manifest_path: &Path,
    out: &Path,
    options: &ConvertOptions,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<Summary, ConvertError> {
    let mut clock = Clock {
        stages: Vec::new(),
        start: Instant::now(),
        progress,
    };
    // 1. Validate.
    clock.begin("validate");
    options
        .apply(&mut manifest.parameters)
        .map_err(|message| ConvertError::Manifest {
            path: manifest_path.to_path_buf(),
            message,
        })?;
    let params = manifest.parameters.clone();
    let capture = validate_capture(&manifest, manifest_path)?;
    let probes = &capture.probes;
    let mesh = &capture.mesh.mesh;
    clock.end("validate", probes.len() as u64, "probes");

    // 2. Response curves for the brackets.
    clock.begin("merge");
    let curves = response_curves(&manifest, probes)?;
    let bracketed = probes
        .iter()
        .filter(|p| matches!(p.source, Source::Bracket { .. }))
        .count();
    clock.end("merge", bracketed as u64, "brackets");

    let caster = RayCaster::new(&mesh.positions, &mesh.triangles);
    let max_distance = params
        .max_distance
        .unwrap_or_else(|| default_max_distance(&capture, &caster, params.k));
    let batch = rayon::current_num_threads().max(1);
    let masks = probe_masks(probes);

    let load = Loader {
        probes,
        masks: &masks,
        curves: &curves,
        params: &params,
        batch,
    };

    // 3. Pass 1: decode, check, extract light sources; the probes streamed into the file.
    clock.begin("extract");
    let write_err = ConvertError::writing(out);
    let mut writer = open_writer(out, &params)?;
    let mut stream = writer.begin_probes().map_err(write_err)?;
    let fraction = params.light_selection == LightSelection::BrightFraction;
    let hits = count_hits(
        &load,
        &caster,
        mesh.triangles.len(),
        fraction,
        (&mut stream, out),
        progress,
    )?;
    // The probe records and the kd-tree over their positions.
    stream.finish().map_err(write_err)?;
    let (light_triangles, threshold, light_tests) =
        choose_lights(&load, mesh, &caster, &hits, &params)?;
    let rays_hit: u64 = hits.hit.iter().sum();
    if light_triangles.is_empty() {
        return Err(ConvertError::Empty(
            "no light source found: no bright pixel of any probe hit the mesh".into(),
        ));
    }
    // Lights of different radiance that share vertices get a vertex each (the mesh stored
    // is this one; triangle numbers, and so the ray caster, are unchanged).
    let measured = measured_radiance(mesh.triangles.len(), &light_tests);
    let (mesh, seam_vertices) = split_light_seams(mesh, &light_triangles, |a, b| {
        different_lights(&measured, a, b)
    });
    let mesh = &mesh;
    let light_vertices = light_source_vertices(&mesh.triangles, &light_triangles);
    progress(Progress::Message(&format!(
        "{} light-source triangles, {} vertices ({seam_vertices} added where lights of different radiance meet)",
        light_triangles.len(),
        light_vertices.len()
    )));
    clock.end("extract", hits.rays_cast, "rays");

    // 4. Pass 2: per-vertex samples and tables.
    clock.begin("tables");
    let mut light_flag = vec![false; mesh.triangles.len()];
    for &t in &light_triangles {
        light_flag[t as usize] = true;
    }
    let Tables {
        built,
        samples_per_table,
        table_probes,
        segment_tests,
    } = build_tables(
        &load,
        mesh,
        &caster,
        &light_triangles,
        &light_vertices,
        &measured,
        progress,
    )?;
    clock.end("tables", segment_tests, "segments");

    // 5. Mesh, tables, provenance; commit.
    clock.begin("write");
    let tables = write_scene(
        (&mut writer, out),
        mesh,
        &light_flag,
        &light_vertices,
        &built,
    )?;
    let metadata = container_metadata(&manifest, &manifest_bytes, &capture, &params, max_distance);
    writer.commit(&metadata).map_err(write_err)?;
    let output_bytes = std::fs::metadata(out).map(|m| m.len()).unwrap_or(0);
    clock.end("write", 1, "files");

    Ok(Summary {
        output: out.to_path_buf(),
        probes: probes.len(),
        bracketed_probes: bracketed,
        dropped_duplicates: capture.dropped_duplicates.clone(),
        mesh_vertices: capture.mesh.mesh.positions.len(),
        mesh_triangles: mesh.triangles.len(),
        dropped_degenerate: capture.mesh.dropped_degenerate,
        light_triangles_original: light_triangles
            .iter()
            .map(|&t| capture.mesh.original_triangle[t as usize])
            .collect(),
        light_triangles,
        light_vertices: light_vertices.len(),
        light_selection: params.light_selection,
        selection_threshold: threshold,
        light_tests,
        rays_cast: hits.rays_cast,
        rays_escaped: hits.rays_cast.saturating_sub(rays_hit),
        probes_without_threshold: hits.no_threshold,
        tables,
        vertices_without_samples: light_vertices.len() - tables,
        samples_per_table,
        table_probes: table_probes.len(),
        repairs: hits.repairs,
        max_distance,
        k: params.k,
        input_image_bytes: capture.image_bytes,
        output_bytes,
        stages: clock.stages,
    })
}
