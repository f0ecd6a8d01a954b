//! The converter's passes over the probes (Sec. 3.1): pass 1 decodes every probe, counts where
//! its bright pixels land on the mesh and streams the image into the file ([`count_hits`],
//! [`stream_batch`]); pass 2 reads each light-source vertex's samples and builds its radiance
//! table ([`build_tables`]); then mesh and tables are written ([`write_scene`]). Each pass
//! decodes the probes again in batches ([`Loader`]) rather than keep every image in memory.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use glam::Vec3;
use rayon::prelude::*;
use sslf_container::WriteOptions;
use sslf_field::{FieldError, LightFieldWriter, ProbeInfo, ProbeStream};
use sslf_model::light_read::{LightSample, smooth_solved};
use sslf_model::lights::extract_light_triangles_with;
use sslf_model::projection::PixelDirs;
use sslf_model::table::{RadianceTable, mean_axis, vertex_samples};
use sslf_model::{HdrImage, LightGroups, LightReader, ProbeLights, ProbeView, RayCaster};

use crate::Progress;
use crate::error::ConvertError;
use crate::manifest::{Parameters, ProbeEntry, TableAxis};
use crate::merge::ResponseCurve;
use crate::pipeline::different_lights;
use crate::validate::{ImageRepairs, load_probe_image};

/// Loads the probes `idx` of `probes` in parallel, in order, returning the first error in
/// manifest order.
pub(crate) fn load_batch(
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

pub(crate) fn view<'a>(p: &ProbeEntry, image: &'a HdrImage) -> ProbeView<'a> {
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
pub(crate) fn seen_counts_of(
    p: &ProbeEntry,
    mask: &[bool],
    caster: &RayCaster,
    max_rays: u32,
) -> Vec<u32> {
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

/// Where each light-source vertex's samples are read (see `Parameters::sample_inset`).
pub(crate) fn sample_points(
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

/// The decoded batches of probe images every pass reads (each pass decodes again rather than
/// keep every image in memory).
pub(crate) struct Loader<'a> {
    pub(crate) probes: &'a [ProbeEntry],
    pub(crate) masks: &'a [Arc<Vec<bool>>],
    pub(crate) curves: &'a BTreeMap<String, (ResponseCurve, f64)>,
    pub(crate) params: &'a Parameters,
    /// Probes decoded at a time (the pool's threads).
    pub(crate) batch: usize,
}

impl Loader<'_> {
    /// The images (and their repairs) of probes `idx`.
    pub(crate) fn batch(
        &self,
        idx: &[usize],
    ) -> Result<Vec<(HdrImage, ImageRepairs)>, ConvertError> {
        load_batch(self.probes, idx, self.masks, self.curves, self.params)
    }
}

/// What pass 1 counted over every probe (Sec. 3.1.1).
pub(crate) struct HitCounts {
    /// Per triangle: bright pixels whose ray hit it.
    pub(crate) hit: Vec<u64>,
    /// Per triangle: pixels that see it at all (`bright-fraction` only).
    pub(crate) seen: Vec<u64>,
    /// Per triangle: candidate bright pixels (the energy test's).
    pub(crate) candidate: Vec<u64>,
    pub(crate) rays_cast: u64,
    pub(crate) repairs: ImageRepairs,
    /// Probes whose pixels gave no Otsu threshold.
    pub(crate) no_threshold: usize,
}

/// Pass 1: every probe decoded and checked, its bright pixels cast onto the mesh of
/// `triangles` triangles and counted (and, with `fraction`, what each triangle is seen by),
/// while the same decoded batch is streamed into `stream` (the file at `out`): the pool's
/// threads cast rays as the images are compressed, and no pass decodes them again to write
/// them.
pub(crate) fn count_hits(
    load: &Loader<'_>,
    caster: &RayCaster,
    triangles: usize,
    fraction: bool,
    (stream, out): (&mut ProbeStream<'_>, &Path),
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<HitCounts, ConvertError> {
    let probes = load.probes;
    let mut counts = HitCounts {
        hit: vec![0; triangles],
        seen: vec![0; triangles],
        candidate: vec![0; triangles],
        rays_cast: 0,
        repairs: ImageRepairs::default(),
        no_threshold: 0,
    };
    // The pixel directions of the latest batch's first probe's format, computed once for all
    // the probes that share it (one table, so memory stays that of one image's directions).
    let mut dirs: Option<PixelDirs> = None;
    for lo in (0..probes.len()).step_by(load.batch) {
        let hi = (lo + load.batch).min(probes.len());
        let idx: Vec<usize> = (lo..hi).collect();
        let images = load.batch(&idx)?;
        let f = probes[lo].format;
        if !dirs
            .as_ref()
            .is_some_and(|d| d.is_for(f.projection, f.width, f.height, f.missing_cone))
        {
            dirs = Some(PixelDirs::new(
                f.projection,
                f.width,
                f.height,
                f.missing_cone,
            ));
        }
        let dirs = dirs.as_ref();
        let (results, streamed) = rayon::join(
            || {
                images
                    .par_iter()
                    .zip(&probes[lo..hi])
                    .zip(&idx)
                    .map(|(((img, _), p), &i)| {
                        let ex = extract_light_triangles_with(&[view(p, img)], caster, dirs);
                        let seen = if fraction {
                            seen_counts_of(p, &load.masks[i], caster, load.params.visibility_rays)
                        } else {
                            Vec::new()
                        };
                        (ex, seen)
                    })
                    .collect::<Vec<_>>()
            },
            || stream_batch(&mut *stream, &probes[lo..hi], &images),
        );
        streamed.map_err(ConvertError::writing(out))?;
        for ((_, r), (ex, seen)) in images.iter().zip(results) {
            for (t, c) in counts.seen.iter_mut().zip(&seen) {
                *t += *c as u64;
            }
            counts.repairs += *r;
            counts.rays_cast += ex.rays_cast;
            counts.no_threshold += ex.pixel_thresholds[0].is_none() as usize;
            for (t, c) in counts.hit.iter_mut().zip(&ex.hit_counts) {
                *t += *c as u64;
            }
            for (t, c) in counts.candidate.iter_mut().zip(&ex.candidate_counts) {
                *t += *c as u64;
            }
        }
        progress(Progress::Item {
            stage: "extract",
            done: hi,
            total: probes.len(),
        });
    }
    Ok(counts)
}

/// What pass 2 built: a table per light-source vertex (none without samples).
pub(crate) struct Tables {
    pub(crate) built: Vec<Option<RadianceTable>>,
    pub(crate) samples_per_table: Vec<usize>,
    /// The probes read (every `table_probe_stride`-th).
    pub(crate) table_probes: Vec<usize>,
    /// Vertex-probe segments tested.
    pub(crate) segment_tests: u64,
}

/// Pass 2 (Sec. 3.1.2–3.1.3): each light-source vertex's samples read from the probes (a
/// light's radiance solved where its pixels cross an edge, `sslf_model::light_read`),
/// smoothed, and made into its Delaunay radiance table.
pub(crate) fn build_tables(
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

/// The file at `out`, not yet committed, written with the parameters' storage options.
pub(crate) fn open_writer(
    out: &Path,
    params: &Parameters,
) -> Result<LightFieldWriter, ConvertError> {
    LightFieldWriter::create(
        out,
        WriteOptions {
            zstd_level: params.zstd_level,
            shuffle: params.shuffle,
            half_radiance: params.half,
            ..WriteOptions::default()
        },
    )
    .map_err(ConvertError::writing(out))
}

/// Streams the decoded `images` of `probes` (in order) into the file.
pub(crate) fn stream_batch(
    stream: &mut ProbeStream<'_>,
    probes: &[ProbeEntry],
    images: &[(HdrImage, ImageRepairs)],
) -> Result<(), FieldError> {
    for ((img, _), p) in images.iter().zip(probes) {
        let info = ProbeInfo {
            pose: p.pose,
            projection: p.format.projection,
            width: p.format.width,
            height: p.format.height,
            missing_cone: p.format.missing_cone,
        };
        stream.push(&info, img)?;
    }
    Ok(())
}

/// The mesh (with its light-source flags) and the tables written into the file at `out`;
/// returns how many tables it wrote.
pub(crate) fn write_scene(
    (writer, out): (&mut LightFieldWriter, &Path),
    mesh: &sslf_model::Mesh,
    light_flag: &[bool],
    light_vertices: &[u32],
    built: &[Option<RadianceTable>],
) -> Result<usize, ConvertError> {
    let write_err = ConvertError::writing(out);
    writer
        .write_mesh(mesh, light_flag, None)
        .map_err(write_err)?;
    let tables: Vec<(u32, &RadianceTable)> = light_vertices
        .iter()
        .zip(built)
        .filter_map(|(&v, t)| t.as_ref().map(|t| (v, t)))
        .collect();
    writer.write_tables(&tables).map_err(write_err)?;
    Ok(tables.len())
}
