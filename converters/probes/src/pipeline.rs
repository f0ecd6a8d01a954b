//! The conversion, stage by stage (the paper's Sec. 2–3):
//!
//! 1. **validate** — manifest, mesh, poses, files, sizes, hashes ([`crate::validate`]);
//! 2. **merge** — response curves for the brackets (given, or recovered by Debevec–Malik);
//! 3. **extract** (pass 1 over the probes) — each probe decoded (brackets merged), checked,
//!    Otsu on its log luminance, its bright pixels cast onto the mesh; hit counts per triangle
//!    summed; the selection rule gives the light-source triangles (Sec. 3.1.1); the default
//!    rule reads the probes that its energy test needs once more (`sslf_model::emission`);
//! 4. **tables** (pass 2) — for every vertex of a light-source triangle, one sample per probe
//!    that sees it unoccluded (Eq. 5 direction, radiance read from the probe), then its angular
//!    table (Sec. 3.1.2–3.1.3);
//! 5. **probes** (pass 3) — mesh and tables written, then every probe streamed into the
//!    container one image at a time, then the kd-tree over their positions (Sec. 3.2);
//! 6. **write** — provenance metadata, and the file appears atomically.
//!
//! No pass holds more than one batch of probe images (one per worker thread), so peak memory
//! does not grow with the probe count. Nothing is created at the output path unless every
//! stage succeeds.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;
use sslf_container::{Color, Coordinates, Metadata, Provenance, Reconstruction, WriteOptions};
use sslf_field::{LightFieldWriter, ProbeInfo};
use sslf_model::emission::{EmissionParams, EmissionTest, EmissionVerdict, ProbeFrame};
use sslf_model::light_read::{LightSample, smooth_solved};
use sslf_model::lights::{
    count_threshold, extract_light_triangles, light_source_vertices, split_light_seams,
};
use sslf_model::table::{RadianceTable, mean_axis, vertex_samples};
use sslf_model::{HdrImage, LightGroups, LightReader, ProbeLights, ProbeView, RayCaster};

use crate::Progress;
use crate::error::ConvertError;
use crate::manifest::{LightSelection, Manifest, Parameters, ProbeEntry, Source, TableAxis};
use crate::merge::ResponseCurve;
use crate::report::{StageTime, Summary};
use crate::validate::{
    ImageRepairs, load_probe_image, response_curves, valid_mask, validate_capture,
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
    match options.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()
            .map_err(|e| ConvertError::Empty(format!("cannot start {n} threads: {e}")))?
            .install(|| convert_in_pool(manifest_path, out, options, progress)),
        None => convert_in_pool(manifest_path, out, options, progress),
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

/// Loads the probes `idx` of `probes` in parallel, in order, returning the first error in
/// manifest order.
fn load_batch(
    probes: &[ProbeEntry],
    idx: &[usize],
    masks: &[Arc<Vec<bool>>],
    curves: &BTreeMap<String, (ResponseCurve, f64)>,
    params: &Parameters,
) -> Result<Vec<(HdrImage, ImageRepairs)>, ConvertError> {
    idx.par_iter()
        .map(|&i| load_probe_image(&probes[i], curves, params, &masks[i]))
        .collect::<Vec<_>>()
        .into_iter()
        .collect()
}

fn view<'a>(p: &ProbeEntry, image: &'a HdrImage) -> ProbeView<'a> {
    ProbeView {
        image,
        projection: p.format.projection,
        pose: p.pose,
        missing_cone: p.format.missing_cone,
    }
}

/// Per triangle, how many rays of a pixel grid over the probe's valid pixels hit it first
/// (the grid's stride is ⌈√(pixels / max_rays)⌉, scaled back by stride² so counts are
/// comparable with full-resolution hit counts).
fn seen_counts_of(p: &ProbeEntry, mask: &[bool], caster: &RayCaster, max_rays: u32) -> Vec<u32> {
    let f = p.format;
    let mut seen = vec![0u32; caster.triangle_count()];
    let stride = ((f.width as f64 * f.height as f64 / max_rays as f64)
        .sqrt()
        .ceil() as u32)
        .max(1);
    let weight = stride * stride;
    for j in (0..f.height).step_by(stride as usize) {
        for i in (0..f.width).step_by(stride as usize) {
            if !mask[(j * f.width + i) as usize] {
                continue;
            }
            let Some(d) = f.projection.pixel_dir(i, j, f.width, f.height) else {
                continue;
            };
            if let Some(h) =
                caster.closest_hit(p.pose.position, p.pose.dir_to_world(d), f32::INFINITY)
            {
                if let Some(c) = seen.get_mut(h.triangle as usize) {
                    *c = c.saturating_add(weight);
                }
            }
        }
    }
    seen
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
fn different_lights(measured: &[Option<f32>], a: u32, b: u32) -> bool {
    let get = |t: u32| measured.get(t as usize).copied().flatten();
    match (get(a), get(b)) {
        (Some(x), Some(y)) => a != b && (x - y).abs() > SAME_LIGHT_TOLERANCE * x.max(y),
        _ => false,
    }
}

/// Where each light-source vertex's samples are read (see `Parameters::sample_inset`).
fn sample_points(
    mesh: &sslf_model::Mesh,
    light_triangles: &[u32],
    light_vertices: &[u32],
    inset: f32,
) -> Vec<Vec3> {
    let mut best: BTreeMap<u32, (f32, u32)> = BTreeMap::new();
    if inset > 0.0 {
        for &t in light_triangles {
            let a = mesh.triangle_area(t);
            for &v in &mesh.triangles[t as usize] {
                let e = best.entry(v).or_insert((a, t));
                if a > e.0 {
                    *e = (a, t);
                }
            }
        }
    }
    light_vertices
        .iter()
        .map(|&v| {
            let p = mesh.positions[v as usize];
            match best.get(&v).and_then(|&(_, t)| mesh.triangle_positions(t)) {
                Some([a, b, c]) => p + inset * ((a + b + c) / 3.0 - p),
                None => p,
            }
        })
        .collect()
}

fn convert_in_pool(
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
    let (mut manifest, manifest_bytes) = Manifest::load(manifest_path)?;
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
    let max_distance = params
        .max_distance
        .unwrap_or(0.25 * capture.mesh.diagonal());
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
    let batch = rayon::current_num_threads().max(1);
    // Masks depend only on the format: compute once per distinct format.
    let mut mask_cache: Vec<(crate::manifest::ProbeFormat, Arc<Vec<bool>>)> = Vec::new();
    let masks: Vec<Arc<Vec<bool>>> = probes
        .iter()
        .map(|p| {
            if let Some((_, m)) = mask_cache.iter().find(|(f, _)| *f == p.format) {
                return m.clone();
            }
            let m = Arc::new(valid_mask(p));
            mask_cache.push((p.format, m.clone()));
            m
        })
        .collect();

    let load = Loader {
        probes,
        masks: &masks,
        curves: &curves,
        params: &params,
        batch,
    };

    // 3. Pass 1: decode, check, extract light sources.
    clock.begin("extract");
    let fraction = params.light_selection == LightSelection::BrightFraction;
    let HitCounts {
        hit: hit_counts,
        seen: seen_counts,
        candidate: candidate_counts,
        rays_cast,
        repairs,
        no_threshold,
    } = count_hits(&load, &caster, mesh.triangles.len(), fraction, progress)?;
    let (light_triangles, threshold, light_tests) = match params.light_selection {
        LightSelection::Emission => {
            let tests = emission_test(
                mesh,
                &caster,
                probes,
                &hit_counts,
                &candidate_counts,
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
            let (t, thr) = select_light_triangles(&hit_counts, &seen_counts, mode);
            (t, thr, Vec::new())
        }
    };
    let rays_hit: u64 = hit_counts.iter().sum();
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
    clock.end("extract", rays_cast, "rays");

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

    // 5. Pass 3: write mesh, tables, probes, kd-tree.
    clock.begin("probes");
    let write_err = |source| ConvertError::Write {
        path: out.to_path_buf(),
        source,
    };
    let (writer, tables) = write_probes(
        out,
        &load,
        mesh,
        &light_flag,
        &light_vertices,
        &built,
        progress,
    )?;
    clock.end("probes", probes.len() as u64, "probes");

    // 6. Provenance and commit.
    clock.begin("write");
    let parameters = manifest.parameter_strings(max_distance);
    let metadata = Metadata {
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
                crate::validate::hex(&<sha2::Sha256 as sha2::Digest>::digest(&manifest_bytes))
            ),
            sources: capture.sources.clone(),
        },
        reconstruction: Reconstruction {
            idw_k: Some(params.k),
            idw_max_distance: Some(max_distance),
        },
        ..Metadata::default()
    };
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
        rays_cast,
        rays_escaped: rays_cast.saturating_sub(rays_hit),
        probes_without_threshold: no_threshold,
        tables,
        vertices_without_samples: light_vertices.len() - tables,
        samples_per_table,
        table_probes: table_probes.len(),
        repairs,
        max_distance,
        k: params.k,
        input_image_bytes: capture.image_bytes,
        output_bytes,
        stages: clock.stages,
    })
}

/// The decoded batches of probe images every pass reads (each pass decodes again rather than
/// keep every image in memory).
struct Loader<'a> {
    probes: &'a [ProbeEntry],
    masks: &'a [Arc<Vec<bool>>],
    curves: &'a BTreeMap<String, (ResponseCurve, f64)>,
    params: &'a Parameters,
    /// Probes decoded at a time (the pool's threads).
    batch: usize,
}

impl Loader<'_> {
    /// The images (and their repairs) of probes `idx`.
    fn batch(&self, idx: &[usize]) -> Result<Vec<(HdrImage, ImageRepairs)>, ConvertError> {
        load_batch(self.probes, idx, self.masks, self.curves, self.params)
    }
}

/// What pass 1 counted over every probe (Sec. 3.1.1).
struct HitCounts {
    /// Per triangle: bright pixels whose ray hit it.
    hit: Vec<u64>,
    /// Per triangle: pixels that see it at all (`bright-fraction` only).
    seen: Vec<u64>,
    /// Per triangle: candidate bright pixels (the energy test's).
    candidate: Vec<u64>,
    rays_cast: u64,
    repairs: ImageRepairs,
    /// Probes whose pixels gave no Otsu threshold.
    no_threshold: usize,
}

/// Pass 1: every probe decoded and checked, its bright pixels cast onto the mesh of
/// `triangles` triangles and counted (and, with `fraction`, what each triangle is seen by).
fn count_hits(
    load: &Loader<'_>,
    caster: &RayCaster,
    triangles: usize,
    fraction: bool,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<HitCounts, ConvertError> {
    let probes = load.probes;
    let mut hit_counts = vec![0u64; triangles];
    let mut seen_counts = vec![0u64; triangles];
    let mut candidate_counts = vec![0u64; triangles];
    let mut rays_cast = 0u64;
    let mut repairs = ImageRepairs::default();
    let mut no_threshold = 0usize;
    for lo in (0..probes.len()).step_by(load.batch) {
        let hi = (lo + load.batch).min(probes.len());
        let idx: Vec<usize> = (lo..hi).collect();
        let images = load.batch(&idx)?;
        let results: Vec<_> = images
            .par_iter()
            .zip(&probes[lo..hi])
            .zip(&idx)
            .map(|(((img, _), p), &i)| {
                let ex = extract_light_triangles(&[view(p, img)], caster);
                let seen = if fraction {
                    seen_counts_of(p, &load.masks[i], caster, load.params.visibility_rays)
                } else {
                    Vec::new()
                };
                (ex, seen)
            })
            .collect();
        for ((_, r), (ex, seen)) in images.iter().zip(results) {
            for (t, c) in seen_counts.iter_mut().zip(&seen) {
                *t += *c as u64;
            }
            repairs += *r;
            rays_cast += ex.rays_cast;
            no_threshold += ex.pixel_thresholds[0].is_none() as usize;
            for (t, c) in hit_counts.iter_mut().zip(&ex.hit_counts) {
                *t += *c as u64;
            }
            for (t, c) in candidate_counts.iter_mut().zip(&ex.candidate_counts) {
                *t += *c as u64;
            }
        }
        progress(Progress::Item {
            stage: "extract",
            done: hi,
            total: probes.len(),
        });
    }
    Ok(HitCounts {
        hit: hit_counts,
        seen: seen_counts,
        candidate: candidate_counts,
        rays_cast,
        repairs,
        no_threshold,
    })
}

/// What pass 2 built: a table per light-source vertex (none without samples).
struct Tables {
    built: Vec<Option<RadianceTable>>,
    samples_per_table: Vec<usize>,
    /// The probes read (every `table_probe_stride`-th).
    table_probes: Vec<usize>,
    /// Vertex-probe segments tested.
    segment_tests: u64,
}

/// Pass 2 (Sec. 3.1.2–3.1.3): each light-source vertex's samples read from the probes (a
/// light's radiance solved where its pixels cross an edge, `sslf_model::light_read`),
/// smoothed, and made into its Delaunay radiance table.
fn build_tables(
    load: &Loader<'_>,
    mesh: &sslf_model::Mesh,
    caster: &RayCaster,
    light_triangles: &[u32],
    light_vertices: &[u32],
    measured: &[Option<f32>],
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<Tables, ConvertError> {
    let (probes, params) = (load.probes, load.params);
    let stride = params.table_probe_stride as usize;
    let table_probes: Vec<usize> = (0..probes.len()).step_by(stride).collect();
    let vpos = sample_points(mesh, light_triangles, light_vertices, params.sample_inset);
    let mut samples: Vec<Vec<LightSample>> = vec![Vec::new(); vpos.len()];
    let occl = params.occlusion.then_some(caster);
    // One light per run of touching light triangles the energy test cannot tell apart.
    let groups = LightGroups::new(mesh, light_triangles, |a, b| {
        !different_lights(measured, a, b)
    });
    let reader = LightReader {
        mesh,
        caster,
        groups: &groups,
    };
    let read_lights = occl.is_some() && params.unmix_edges;
    for chunk in table_probes.chunks(load.batch) {
        let images = load.batch(chunk)?;
        let views: Vec<ProbeView<'_>> = images
            .iter()
            .zip(chunk)
            .map(|((img, _), &i)| view(&probes[i], img))
            .collect();
        let lights: Vec<ProbeLights> = views
            .par_iter()
            .map(|v| {
                if read_lights {
                    reader.probe_lights(v)
                } else {
                    ProbeLights::default()
                }
            })
            .collect();
        for (v, lights) in views.iter().zip(&lights) {
            let per_vertex: Vec<Vec<LightSample>> = vpos
                .par_iter()
                .map(|&x| {
                    if read_lights {
                        reader.point_sample(x, v, lights).into_iter().collect()
                    } else {
                        let (d, r) = vertex_samples(x, std::slice::from_ref(v), occl);
                        d.into_iter()
                            .zip(r)
                            .map(|(direction, radiance)| LightSample {
                                direction,
                                radiance,
                                exact: true,
                            })
                            .collect()
                    }
                })
                .collect();
            for (acc, got) in samples.iter_mut().zip(per_vertex) {
                acc.extend(got);
            }
        }
        progress(Progress::Item {
            stage: "tables",
            done: chunk.last().map_or(0, |i| i + 1),
            total: probes.len(),
        });
    }
    let axis_of = |k: usize, dirs: &[Vec3]| match params.table_axis {
        TableAxis::Normal => mesh
            .normals
            .get(light_vertices[k] as usize)
            .copied()
            .filter(|n| n.is_finite() && n.length_squared() > 0.0)
            .unwrap_or_else(|| mean_axis(dirs)),
        TableAxis::Mean => mean_axis(dirs),
    };
    // Solved samples smoothed over their neighbours' directions, then split for the tables.
    let samples: Vec<(Vec<Vec3>, Vec<[f32; 3]>)> = samples
        .into_par_iter()
        .map(|mut s| {
            smooth_solved(&mut s);
            s.into_iter().map(|s| (s.direction, s.radiance)).unzip()
        })
        .collect();
    let built: Vec<Option<RadianceTable>> = samples
        .par_iter()
        .enumerate()
        .map(|(k, (d, r))| {
            if d.is_empty() {
                return Ok(None);
            }
            RadianceTable::build(d, r, axis_of(k, d))
                .map(Some)
                .map_err(|e| {
                    ConvertError::model(format!("table of vertex {}", light_vertices[k]), e)
                })
        })
        .collect::<Result<_, _>>()?;
    let samples_per_table: Vec<usize> = samples
        .iter()
        .filter(|(d, _)| !d.is_empty())
        .map(|(d, _)| d.len())
        .collect();
    let segment_tests = (table_probes.len() * vpos.len()) as u64;
    Ok(Tables {
        built,
        samples_per_table,
        table_probes,
        segment_tests,
    })
}

/// Pass 3: the mesh (with its light-source flags), the tables and every probe image streamed
/// into the file at `out`, not yet committed; returns the writer and how many tables it
/// wrote.
fn write_probes(
    out: &Path,
    load: &Loader<'_>,
    mesh: &sslf_model::Mesh,
    light_flag: &[bool],
    light_vertices: &[u32],
    built: &[Option<RadianceTable>],
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<(LightFieldWriter, usize), ConvertError> {
    let write_err = |source| ConvertError::Write {
        path: out.to_path_buf(),
        source,
    };
    let mut writer = LightFieldWriter::create(
        out,
        WriteOptions {
            zstd_level: load.params.zstd_level,
            shuffle: load.params.shuffle,
            half_radiance: load.params.half,
            ..WriteOptions::default()
        },
    )
    .map_err(write_err)?;
    writer
        .write_mesh(mesh, light_flag, None)
        .map_err(write_err)?;
    let tables: Vec<(u32, &RadianceTable)> = light_vertices
        .iter()
        .zip(built)
        .filter_map(|(&v, t)| t.as_ref().map(|t| (v, t)))
        .collect();
    writer.write_tables(&tables).map_err(write_err)?;
    let mut stream = writer.begin_probes().map_err(write_err)?;
    let probes = load.probes;
    for lo in (0..probes.len()).step_by(load.batch) {
        let hi = (lo + load.batch).min(probes.len());
        let idx: Vec<usize> = (lo..hi).collect();
        let images = load.batch(&idx)?;
        for ((img, _), p) in images.iter().zip(&probes[lo..hi]) {
            let info = ProbeInfo {
                pose: p.pose,
                projection: p.format.projection,
                width: p.format.width,
                height: p.format.height,
                missing_cone: p.format.missing_cone,
            };
            stream.push(&info, img).map_err(write_err)?;
        }
        progress(Progress::Item {
            stage: "probes",
            done: hi,
            total: probes.len(),
        });
    }
    stream.finish().map_err(write_err)?;
    Ok((writer, tables.len()))
}
