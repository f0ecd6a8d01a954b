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
use sslf_model::Pose;
use sslf_model::projection::Projection;

use crate::Progress;
use crate::coverage::{COVERAGE_RAYS, COVERAGE_VIEWPOINTS, OpeningCoverage, opening_coverage};
use crate::error::{ReaderError, Result};
use crate::metrics::{ImageScore, mean, score};
use crate::output::{create_dir, write_image_pair, write_png_grey};
use crate::panorama::{DEFAULT_EDGE_SPP, PanoramaRequest, render_panorama};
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
