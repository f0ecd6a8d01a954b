//! `check`: renders a light field at the positions of a capture sidecar (held-out probes,
//! or the input probes) and compares with the reference images.
//!
//! Per image, over valid pixels (conventions.md §4; the reference's own mask):
//! - **relative RMSE of luminance**: `√mean((Y − Y_ref)²) / mean(Y_ref)` (Rec. 709 Y);
//! - **bias** per channel: `mean(c − c_ref) / mean(c_ref)`;
//! - the same relative RMSE **inside light-source regions** (the render's centre ray hits a
//!   light-source triangle or leaves the mesh through an opening — sky and sun) and
//!   **outside** them (the room's surfaces, resolved from the probes), each normalized by its
//!   own region's mean Y_ref. The regions are dilated by one pixel: a light's border pixels
//!   mix it with its surround (box filter, bilinear probe lookups), and the simulator gives
//!   the sun's whole power to the pixel holding its centre whatever that pixel's centre ray
//!   hits;
//! - the **noise floor**: the sidecar's `noise_rms` (RMS standard error of the reference's
//!   pixels) over mean(Y_ref), the error a perfect reconstruction would still show, and the
//!   **error in excess of it**, `√max(0, rel² − floor²)` (independent errors add in squares);
//! - the same after a **4 × 4 box filter** of render and reference (blocks whose 16 pixels are
//!   all valid): the low-frequency light that shades objects, with the noise floor ÷ 4 (the
//!   mean of 16 independent pixels).

use std::path::{Path, PathBuf};

use glam::Vec3;
use sslf_io::sidecar::{OutputKind, Sidecar};
use sslf_model::image::luminance;
use sslf_model::projection::Projection;
use sslf_model::{HdrImage, Pose};

use crate::Progress;
use crate::coverage::{COVERAGE_RAYS, COVERAGE_VIEWPOINTS, OpeningCoverage, opening_coverage};
use crate::error::{ReaderError, Result};
use crate::output::{create_dir, write_image_pair, write_png_grey};
use crate::panorama::{DEFAULT_EDGE_SPP, PanoramaRequest, RenderedPanorama, render_panorama};
use crate::radiance::ResolveSettings;
use crate::scene::{LightFieldScene, ReaderPlan};
use crate::tonemap::{ToneMap, srgb8};

/// How to check.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckSettings {
    /// Indirect resampling settings.
    pub resolve: ResolveSettings,
    /// Rays per pixel of the renders (4 or more box-filters like the simulator).
    pub spp: u32,
    /// Rays per pixel across a light's edge ([`PanoramaRequest::edge_spp`]).
    pub edge_spp: u32,
    /// Seed of the jitter.
    pub seed: u64,
    /// Folder for renders, references and error maps (EXR + PNG); none written without it.
    pub out_dir: Option<PathBuf>,
    /// Leave out damaged probe images (listed in [`CheckReport::unreadable`]) instead of
    /// failing ([`LightFieldScene::set_best_effort`]).
    pub best_effort: bool,
}

impl Default for CheckSettings {
    fn default() -> Self {
        CheckSettings {
            resolve: ResolveSettings::default(),
            spp: 4,
            edge_spp: DEFAULT_EDGE_SPP,
            seed: 0,
            out_dir: None,
            best_effort: false,
        }
    }
}

/// The scores of one image.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageScore {
    /// The reference file (relative to the sidecar).
    pub file: String,
    /// Where it was taken.
    pub position: [f32; 3],
    /// Relative RMSE of luminance over valid pixels.
    pub rel_rmse: f32,
    /// Relative bias per channel.
    pub bias: [f32; 3],
    /// Relative RMSE of luminance inside light-source regions (NaN when there are none).
    pub rel_rmse_light: f32,
    /// Relative RMSE of luminance outside light-source regions.
    pub rel_rmse_other: f32,
    /// Valid pixels inside light-source regions (dilated by one pixel).
    pub light_pixels: usize,
    /// Valid pixels.
    pub valid_pixels: usize,
    /// The reference's noise floor relative to its mean luminance.
    pub noise_floor: f32,
    /// Relative RMSE in excess of the noise floor, `√max(0, rel² − floor²)`.
    pub excess: f32,
    /// Relative RMSE of luminance after a 4 × 4 box filter of render and reference.
    pub rel_rmse_box4: f32,
    /// [`Self::rel_rmse_box4`] in excess of the noise floor ÷ 4.
    pub excess_box4: f32,
    /// Valid pixels with a sample no probe could answer.
    pub uncovered: usize,
    /// Valid pixels with a sample looking out where no probe saw out
    /// ([`RenderedPanorama::gap_filled`]).
    pub gap_filled: usize,
    /// Pixels across a light's edge, rendered with the edge rays.
    pub edge_pixels: usize,
}

/// The result of a check.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckReport {
    /// The sidecar's kind (`held-out-probes`, `probes`, `ilf-plane`).
    pub kind: String,
    /// Scores per image, in sidecar order.
    pub images: Vec<ImageScore>,
    /// The effects used.
    pub plan: ReaderPlan,
    /// Probe images decoded to render (of the file's total).
    pub probes_decoded: usize,
    /// Probes in the file.
    pub probes_total: usize,
    /// Rays per pixel across a light source's edge.
    pub edge_spp: u32,
    /// Rays per pixel across only an opening's edge.
    pub opening_edge_spp: u32,
    /// Files written (with `out_dir`).
    pub written: Vec<PathBuf>,
    /// Probes left out because their image could not be read, with the cause (a best-effort
    /// check; otherwise the check failed instead).
    pub unreadable: Vec<(usize, String)>,
    /// How much of the view out of the openings the capture saw ([`crate::coverage`]);
    /// `None` when no render looked out.
    pub coverage: Option<OpeningCoverage>,
}

impl CheckReport {
    /// Mean of the images' relative RMSE.
    pub fn mean_rel_rmse(&self) -> f32 {
        mean(self.images.iter().map(|s| s.rel_rmse))
    }

    /// Mean of the images' relative RMSE outside light-source regions.
    pub fn mean_rel_rmse_other(&self) -> f32 {
        mean(self.images.iter().map(|s| s.rel_rmse_other))
    }

    /// Mean of the images' error in excess of their noise floor.
    pub fn mean_excess(&self) -> f32 {
        mean(self.images.iter().map(|s| s.excess))
    }

    /// Mean of the images' error in excess of the noise floor after the 4 × 4 box filter.
    pub fn mean_excess_box4(&self) -> f32 {
        mean(self.images.iter().map(|s| s.excess_box4))
    }

    /// The scores as a text table with a mean row.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{:<16} {:>22} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8} {:>8} {:>24} {:>6} {:>6}\n",
            "image",
            "position",
            "rel RMSE",
            "lights",
            "other",
            "noise",
            "excess",
            "4x4",
            "4x4 exc",
            "bias r/g/b",
            "uncov",
            "gap"
        );
        let f = |v: f32| {
            if v.is_nan() {
                "-".to_string()
            } else {
                format!("{:.4}", v)
            }
        };
        for i in &self.images {
            s.push_str(&format!(
                "{:<16} {:>22} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8} {:>8} {:>24} {:>6} {:>6}\n",
                i.file,
                format!(
                    "({:.2}, {:.2}, {:.2})",
                    i.position[0], i.position[1], i.position[2]
                ),
                f(i.rel_rmse),
                f(i.rel_rmse_light),
                f(i.rel_rmse_other),
                f(i.noise_floor),
                f(i.excess),
                f(i.rel_rmse_box4),
                f(i.excess_box4),
                format!("{:+.3}/{:+.3}/{:+.3}", i.bias[0], i.bias[1], i.bias[2]),
                i.uncovered,
                i.gap_filled
            ));
        }
        s.push_str(&format!(
            "{:<16} {:>22} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8} {:>8}\n",
            "mean",
            "",
            f(self.mean_rel_rmse()),
            f(mean(
                self.images
                    .iter()
                    .map(|s| s.rel_rmse_light)
                    .filter(|v| !v.is_nan())
            )),
            f(self.mean_rel_rmse_other()),
            f(mean(self.images.iter().map(|s| s.noise_floor))),
            f(self.mean_excess()),
            f(mean(self.images.iter().map(|s| s.rel_rmse_box4))),
            f(self.mean_excess_box4()),
        ));
        s.push_str(&format!(
            "pixels across a light's edge, rendered again at {} rays ({} across only an opening's): {}\n",
            self.edge_spp,
            self.opening_edge_spp,
            self.images.iter().map(|i| i.edge_pixels).sum::<usize>()
        ));
        s.push_str(&format!(
            "probe images decoded: {} of {}\n",
            self.probes_decoded, self.probes_total
        ));
        if let Some(share) = self
            .coverage
            .as_ref()
            .and_then(|c| c.share().map(|v| (c, v)))
        {
            let (c, v) = share;
            s.push_str(&format!(
                "openings seen by the capture: {:.1} % of the rays {} viewpoints in the room send out of the mesh ({} of {}; the rest is filled from the sky around it: the gap column)\n",
                100.0 * v,
                c.viewpoints,
                c.seen,
                c.leaving
            ));
        }
        s
    }
}

/// `√max(0, rel² − floor²)`: the error in excess of a noise floor (NaN in, NaN out).
pub fn excess_over(rel: f32, floor: f32) -> f32 {
    (rel * rel - floor * floor).max(0.0).sqrt()
}

/// Relative RMSE of luminance between the 4 × 4 block means of `a` and `b` over the blocks
/// whose 16 pixels are all `valid`, normalized by the mean of `b`'s block means (NaN when no
/// block is complete).
pub fn box4_rel_rmse(a: &HdrImage, b: &HdrImage, valid: &[bool]) -> f32 {
    let (w, h) = (a.width as usize, a.height as usize);
    let (mut se, mut yr, mut n) = (0.0f64, 0.0f64, 0usize);
    for bj in 0..h / 4 {
        for bi in 0..w / 4 {
            let (mut sa, mut sb, mut ok) = (0.0f64, 0.0f64, true);
            for j in bj * 4..bj * 4 + 4 {
                for i in bi * 4..bi * 4 + 4 {
                    let k = j * w + i;
                    ok &= valid.get(k).copied().unwrap_or(false);
                    sa += luminance(a.pixels[k]) as f64;
                    sb += luminance(b.pixels[k]) as f64;
                }
            }
            if ok {
                se += ((sa - sb) / 16.0).powi(2);
                yr += sb / 16.0;
                n += 1;
            }
        }
    }
    if n == 0 || yr <= 0.0 {
        f32::NAN
    } else {
        ((se / n as f64).sqrt() / (yr / n as f64)) as f32
    }
}

fn mean(v: impl Iterator<Item = f32>) -> f32 {
    let (s, n) = v.fold((0.0f64, 0usize), |(s, n), x| (s + x as f64, n + 1));
    if n == 0 {
        f32::NAN
    } else {
        (s / n as f64) as f32
    }
}

/// How a rendered virtual object compares with its ground truth over the object's pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectScore {
    /// Pixels compared (the object mask).
    pub pixels: usize,
    /// Mean luminance of the ground truth over those pixels.
    pub mean_truth: f32,
    /// Relative bias of the mean luminance: mean(ours) / mean(truth) − 1.
    pub bias: f32,
    /// RMS of the per-pixel luminance error, relative to the truth's mean.
    pub rel_rmse: f32,
}

/// Scores `ours` against `truth` (same size) over the pixels where `mask` is set.
pub fn object_score(ours: &HdrImage, truth: &HdrImage, mask: &[bool]) -> Result<ObjectScore> {
    if ours.pixels.len() != truth.pixels.len() || mask.len() != ours.pixels.len() {
        return Err(ReaderError::Invalid(format!(
            "object render of {} pixels, truth of {}, mask of {}",
            ours.pixels.len(),
            truth.pixels.len(),
            mask.len()
        )));
    }
    let (mut a, mut b, mut e2, mut n) = (0.0f64, 0.0f64, 0.0f64, 0usize);
    for ((o, t), _) in ours
        .pixels
        .iter()
        .zip(&truth.pixels)
        .zip(mask)
        .filter(|(_, m)| **m)
    {
        let (x, y) = (f64::from(luminance(*o)), f64::from(luminance(*t)));
        a += x;
        b += y;
        e2 += (x - y) * (x - y);
        n += 1;
    }
    let nf = n.max(1) as f64;
    Ok(ObjectScore {
        pixels: n,
        mean_truth: (b / nf) as f32,
        bias: (a / b - 1.0) as f32,
        rel_rmse: ((e2 / nf).sqrt() / (b / nf)) as f32,
    })
}

/// Scores `render` against `reference` (same size) with the reference's `noise_rms`; the
/// per-pixel absolute luminance error relative to mean(Y_ref) is returned as the error map.
pub fn score(
    render: &RenderedPanorama,
    reference: &HdrImage,
    noise_rms: f32,
) -> Result<(ImageScore, Vec<f32>)> {
    let img = &render.image;
    if img.width != reference.width
        || img.height != reference.height
        || reference.pixels.len() != img.pixels.len()
    {
        return Err(ReaderError::Invalid(format!(
            "render {}×{} vs reference {}×{}",
            img.width, img.height, reference.width, reference.height
        )));
    }
    let (w, h) = (img.width as usize, img.height as usize);
    let mut near_light = vec![false; img.pixels.len()];
    for j in 0..h {
        for i in 0..w {
            if !render.is_light(j * w + i) {
                continue;
            }
            for dj in -1i64..=1 {
                for di in -1i64..=1 {
                    let jj = j as i64 + dj;
                    // Columns wrap (lat-long seam; harmless for disk projections, whose
                    // border columns are outside the disk).
                    let ii = (i as i64 + di).rem_euclid(w as i64);
                    if (0..h as i64).contains(&jj) {
                        near_light[jj as usize * w + ii as usize] = true;
                    }
                }
            }
        }
    }
    let (mut n, mut nl) = (0usize, 0usize);
    let (mut y_ref, mut y_ref_l, mut y_ref_o) = (0.0f64, 0.0f64, 0.0f64);
    let (mut se, mut se_l, mut se_o) = (0.0f64, 0.0f64, 0.0f64);
    let mut diff = [0.0f64; 3];
    let mut cref = [0.0f64; 3];
    for (k, (&a, &b)) in img.pixels.iter().zip(&reference.pixels).enumerate() {
        if !render.valid[k] {
            continue;
        }
        let (ya, yb) = (luminance(a) as f64, luminance(b) as f64);
        let e2 = (ya - yb) * (ya - yb);
        n += 1;
        y_ref += yb;
        se += e2;
        for c in 0..3 {
            diff[c] += a[c] as f64 - b[c] as f64;
            cref[c] += b[c] as f64;
        }
        if near_light[k] {
            nl += 1;
            y_ref_l += yb;
            se_l += e2;
        } else {
            y_ref_o += yb;
            se_o += e2;
        }
    }
    let rel = |se: f64, yr: f64, n: usize| {
        if n == 0 || yr <= 0.0 {
            f32::NAN
        } else {
            ((se / n as f64).sqrt() / (yr / n as f64)) as f32
        }
    };
    let mean_ref = if n > 0 { y_ref / n as f64 } else { 0.0 };
    let noise_floor = if mean_ref > 0.0 {
        (noise_rms as f64 / mean_ref) as f32
    } else {
        f32::NAN
    };
    let rel_rmse = rel(se, y_ref, n);
    let rel_rmse_box4 = box4_rel_rmse(img, reference, &render.valid);
    let map = img
        .pixels
        .iter()
        .zip(&reference.pixels)
        .zip(&render.valid)
        .map(|((a, b), v)| {
            if *v && mean_ref > 0.0 {
                ((luminance(*a) - luminance(*b)).abs() as f64 / mean_ref) as f32
            } else {
                0.0
            }
        })
        .collect();
    Ok((
        ImageScore {
            file: String::new(),
            position: [0.0; 3],
            rel_rmse,
            bias: std::array::from_fn(|c| {
                if cref[c] > 0.0 {
                    (diff[c] / cref[c]) as f32
                } else {
                    f32::NAN
                }
            }),
            rel_rmse_light: rel(se_l, y_ref_l, nl),
            rel_rmse_other: rel(se_o, y_ref_o, n - nl),
            light_pixels: nl,
            valid_pixels: n,
            noise_floor,
            excess: excess_over(rel_rmse, noise_floor),
            rel_rmse_box4,
            excess_box4: excess_over(rel_rmse_box4, noise_floor / 4.0),
            uncovered: render.uncovered,
            gap_filled: render.gap_filled,
            edge_pixels: 0,
        },
        map,
    ))
}

/// Checks the light field at `container` against the sidecar at `sidecar` (a probe set:
/// `held-out-probes`, `probes` or `ilf-plane`).
pub fn check(
    container: &Path,
    sidecar: &Path,
    settings: &CheckSettings,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<CheckReport> {
    let mut scene = LightFieldScene::open(container)?;
    scene.set_best_effort(settings.best_effort);
    check_scene(&scene, sidecar, settings, progress)
}

/// [`check`] with the light field already loaded.
pub fn check_scene(
    scene: &LightFieldScene,
    sidecar: &Path,
    settings: &CheckSettings,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<CheckReport> {
    let sc = Sidecar::read(sidecar)?;
    let kind = match sc.kind {
        OutputKind::HeldOutProbes => "held-out-probes",
        OutputKind::Probes => "probes",
        OutputKind::IlfPlane => "ilf-plane",
        other => {
            return Err(ReaderError::Invalid(format!(
                "{}: a {other:?} sidecar; check compares probe sets (held-out-probes, probes, ilf-plane)",
                sidecar.display()
            )));
        }
    };
    let projection = match sc.projection {
        sslf_io::sidecar::ImageProjection::Probe(p) => p,
        other => {
            return Err(ReaderError::Invalid(format!(
                "{}: {} images; check compares panoramas of a probe projection",
                sidecar.display(),
                other.name()
            )));
        }
    };
    let folder = sidecar.parent().unwrap_or(Path::new("."));
    let plan = scene.plan(None);
    progress(Progress::Message(&plan.report()));
    // A folder this check makes is removed again if the check fails (with the files it wrote).
    let made = match &settings.out_dir {
        Some(d) => {
            let existed = d.exists();
            create_dir(d)?;
            (!existed).then(|| d.clone())
        }
        None => None,
    };
    let mut written = Vec::new();
    let images = match check_images(
        scene,
        &sc,
        folder,
        projection,
        settings,
        progress,
        &mut written,
    ) {
        Ok(images) => images,
        Err(e) => {
            // Nothing of a failed check stays behind: a half set of renders and error maps
            // reads as a finished one.
            for p in &written {
                let _ = std::fs::remove_file(p);
            }
            if let Some(d) = made {
                let _ = std::fs::remove_dir(d);
            }
            return Err(e);
        }
    };
    Ok(CheckReport {
        kind: kind.into(),
        images,
        plan,
        probes_decoded: scene.decoded_probes(),
        probes_total: scene.probes.len(),
        edge_spp: settings.edge_spp,
        opening_edge_spp: crate::panorama::opening_edge_spp(settings.spp, settings.edge_spp),
        written,
        unreadable: scene.unreadable_probes(),
        coverage: scene
            .built_distant_map()
            .map(|m| opening_coverage(scene, m, COVERAGE_VIEWPOINTS, COVERAGE_RAYS, settings.seed)),
    })
}

/// [`check_scene`]'s renders and scores of the sidecar `sc`'s images (in `folder`), each file
/// written added to `written` as soon as it exists.
fn check_images(
    scene: &LightFieldScene,
    sc: &Sidecar,
    folder: &Path,
    projection: Projection,
    settings: &CheckSettings,
    progress: &(dyn Fn(Progress<'_>) + Sync),
    written: &mut Vec<PathBuf>,
) -> Result<Vec<ImageScore>> {
    let mut images = Vec::new();
    for (k, rec) in sc.images.iter().enumerate() {
        let reference = sslf_io::hdr::read_hdr_image(&folder.join(&rec.file))?;
        let req = PanoramaRequest {
            pose: Pose {
                position: Vec3::from_array(rec.position),
                rotation: sslf_model::pose::mat3_from_row_major(&rec.rotation),
            },
            projection,
            width: reference.width,
            height: reference.height,
            missing_cone: sc.missing_cone,
            spp: settings.spp,
            edge_spp: settings.edge_spp,
            seed: settings.seed,
            resolve: settings.resolve,
        };
        let render = render_panorama(scene, &req, &crate::no_progress)?;
        let (mut s, map) = score(&render, &reference, rec.noise_rms)?;
        s.file = rec.file.clone();
        s.position = rec.position;
        s.edge_pixels = render.edge_pixels;
        if let Some(d) = &settings.out_dir {
            let stem = Path::new(&rec.file).file_stem().map_or_else(
                || format!("image_{k:03}"),
                |s| s.to_string_lossy().into_owned(),
            );
            let tm = ToneMap::auto(&reference);
            written.extend(write_image_pair(
                d,
                &format!("{stem}_render"),
                &render.image,
                Some(tm),
            )?);
            written.extend(write_image_pair(
                d,
                &format!("{stem}_reference"),
                &reference,
                Some(tm),
            )?);
            // Error map: |ΔY| / mean(Y_ref), white at 100 %, sRGB-encoded.
            let grey: Vec<u8> = map.iter().map(|v| srgb8(*v)).collect();
            let p = d.join(format!("{stem}_error.png"));
            write_png_grey(&p, reference.width, reference.height, &grey)?;
            written.push(p);
        }
        images.push(s);
        progress(Progress::Step {
            what: "images",
            done: k + 1,
            total: sc.images.len(),
        });
    }
    Ok(images)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::radiance::RaySource;

    fn pano(w: u32, h: u32, v: f32) -> RenderedPanorama {
        let mut image = HdrImage::new(w, h);
        image.pixels = vec![[v; 3]; (w * h) as usize];
        RenderedPanorama {
            image,
            valid: vec![true; (w * h) as usize],
            sources: vec![Some(RaySource::Probes); (w * h) as usize],
            uncovered: 0,
            gap_filled: 0,
            edge_pixels: 0,
            plan: ReaderPlan {
                light_sources: false,
                shadow_rays: false,
                probes: true,
                probe_visibility: false,
                distant_lights: false,
                reasons: vec![],
            },
        }
    }

    #[test]
    fn scores_by_hand() {
        // Reference 1 everywhere (Y = 1); render 1.1 everywhere: RMSE 0.1 → relative 0.1,
        // bias +0.1 per channel.
        let reference = pano(8, 4, 1.0).image;
        let r = pano(8, 4, 1.1);
        let (s, map) = score(&r, &reference, 0.05).unwrap();
        assert!((s.rel_rmse - 0.1).abs() < 1e-5, "{}", s.rel_rmse);
        assert!(s.bias.iter().all(|b| (b - 0.1).abs() < 1e-5));
        assert!((s.noise_floor - 0.05).abs() < 1e-6);
        // Excess: √(0.1² − 0.05²) = 0.0866; a uniform error survives the box filter whole,
        // against a floor of 0.05 / 4: √(0.1² − 0.0125²) = 0.0992.
        assert!((s.excess - 0.086_602_5).abs() < 1e-5, "{}", s.excess);
        assert!((s.rel_rmse_box4 - 0.1).abs() < 1e-5, "{}", s.rel_rmse_box4);
        assert!(
            (s.excess_box4 - 0.099_215_7).abs() < 1e-5,
            "{}",
            s.excess_box4
        );
        assert!(s.rel_rmse_light.is_nan() && s.light_pixels == 0);
        assert!(map.iter().all(|m| (m - 0.1).abs() < 1e-5));
        // One light pixel at column 0, row 1: its 3 × 3 neighbourhood (wrapping to column 7)
        // is the light region, 9 pixels; invalid pixels are left out.
        let mut r = pano(8, 4, 1.0);
        r.sources[8] = Some(RaySource::LightSource);
        r.image.pixels[8] = [3.0; 3];
        r.valid[31] = false;
        let (s, _) = score(&r, &reference, 0.0).unwrap();
        assert_eq!((s.light_pixels, s.valid_pixels), (9, 31));
        assert_eq!(s.rel_rmse_other, 0.0);
        // Light region: one error of 2 among 9 pixels of Y 1: √(4/9) = 0.6667.
        assert!((s.rel_rmse_light - 2.0 / 3.0).abs() < 1e-5);
        // The box filter: pixel 31 is invalid, so only the block of columns 0–3 counts; its
        // mean is (15 + 3) / 16 = 1.125 against 1.
        assert!(
            (s.rel_rmse_box4 - 0.125).abs() < 1e-5,
            "{}",
            s.rel_rmse_box4
        );
        // Zero-mean noise of ±0.2 in a checkerboard: 0.2 per pixel, nothing after the filter.
        let mut r = pano(8, 4, 1.0);
        for (k, p) in r.image.pixels.iter_mut().enumerate() {
            let v = if (k % 8 + k / 8) % 2 == 0 { 1.2 } else { 0.8 };
            *p = [v; 3];
        }
        let (s, _) = score(&r, &reference, 0.2).unwrap();
        assert!(
            (s.rel_rmse - 0.2).abs() < 1e-5 && s.excess.abs() < 1e-3,
            "{s:?}"
        );
        assert!(
            s.rel_rmse_box4.abs() < 1e-5 && s.excess_box4.abs() < 1e-5,
            "{s:?}"
        );
        assert!(score(&pano(4, 4, 1.0), &reference, 0.0).is_err());
    }
}
