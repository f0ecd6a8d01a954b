//! A whole capture from a scene file's `capture` section: stage-group probes, held-out
//! probes, exposure brackets, light slabs, ILF planes and object views, each set in its own
//! folder with a sidecar.
//!
//! Layout under the output folder:
//!
//! | folder | files | sidecar kind |
//! |---|---|---|
//! | `probes/` | `<group>_<kk>.exr` | `probes` |
//! | `held-out/` | `held_<kk>.exr` | `held-out-probes` |
//! | `brackets/` | `<group>_<kk>_e<e>.ppm` (binary PPM, 8-bit) | `brackets` |
//! | `slabs/<name>/` | `uv_<a>_<b>.exr` | `light-slab` |
//! | `ilf/<name>/` | `p_<a>_<b>.exr` | `ilf-plane` |
//! | `objects/<name>/` | `direct.exr`, `indirect.exr`, `both.exr`, `plate.exr`, `mask.pgm` | `object-view` |

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::{Mat3, Vec3};
use sslf_io::scene::CaptureSpec;
use sslf_io::sidecar::{
    ImageProjection, ImageRecord, OutputKind, SIDECAR_FILE, SIDECAR_FORMAT, SIDECAR_VERSION,
    Sidecar,
};
use sslf_model::{HdrImage, Pose, stage_positions};

use crate::SimError;
use crate::plan::{EffectPlan, RenderSettings, analyse};
use crate::render::Rendered;
use crate::scene::Scene;

mod grid;
mod objects;
mod planes;
mod probes;

pub use grid::{GRID_MARGIN, MAX_GRID_PROBES, grid_groups};
use objects::object_views;
use planes::{ilf_planes, slabs};
use probes::{brackets, probe_sets};
pub use probes::{expose, stage_probe_file};

/// What a capture reports while it runs.
#[derive(Clone, Copy, Debug)]
pub enum Progress<'a> {
    /// A line to show (the effect plan, a set starting).
    Message(&'a str),
    /// One more image of a set is done.
    Image {
        /// The set (folder) name.
        set: &'a str,
        /// Images done in this set.
        done: usize,
        /// Images in this set.
        total: usize,
    },
}

/// What a capture wrote.
#[derive(Clone, Debug)]
pub struct CaptureSummary {
    /// The effect plan used for the room (object views re-plan with their object added).
    pub plan: EffectPlan,
    /// Number of image files written (EXR and PPM, masks excluded).
    pub images: usize,
    /// Sidecars written.
    pub sidecars: Vec<PathBuf>,
    /// Wall-clock seconds.
    pub seconds: f64,
}

fn mkdir(p: &Path) -> Result<(), SimError> {
    std::fs::create_dir_all(p).map_err(|source| SimError::Dir {
        path: p.to_path_buf(),
        source,
    })
}

/// A probe of the capture: its set, group, index, pose.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeSpec {
    /// `"probes"` or `"held-out"`.
    pub set: String,
    /// Group name (`"held-out"` for held-out probes).
    pub group: String,
    /// Index in the group.
    pub index: u32,
    /// Pose.
    pub pose: Pose,
}

/// The stage-group probes (Eq. 2, via `sslf_model::stage_positions`) then the held-out
/// probes of a capture spec.
pub fn capture_probes(spec: &CaptureSpec) -> Vec<ProbeSpec> {
    let mut out = Vec::new();
    for g in &spec.groups {
        let rot = Mat3::from_rotation_z(g.yaw_deg.to_radians());
        let pos = stage_positions(Vec3::from_array(g.start), Vec3::from_array(g.end), g.count);
        for (k, p) in pos.into_iter().enumerate() {
            out.push(ProbeSpec {
                set: "probes".into(),
                group: g.name.clone(),
                index: k as u32,
                pose: Pose {
                    position: p,
                    rotation: rot,
                },
            });
        }
    }
    for (k, p) in spec.held_out.iter().enumerate() {
        out.push(ProbeSpec {
            set: "held-out".into(),
            group: "held-out".into(),
            index: k as u32,
            pose: Pose::at(Vec3::from_array(*p)),
        });
    }
    out
}

fn grid_point(
    origin: [f32; 3],
    e1: [f32; 3],
    e2: [f32; 3],
    n1: u32,
    n2: u32,
    a: u32,
    b: u32,
) -> Vec3 {
    sslf_model::pose::grid_cell_centre(
        Vec3::from_array(origin),
        Vec3::from_array(e1),
        Vec3::from_array(e2),
        [n1, n2],
        [a, b],
    )
}

/// Every camera position of a capture (what the planner checks for enclosure).
pub fn viewpoints(spec: &CaptureSpec) -> Vec<Vec3> {
    let mut v: Vec<Vec3> = capture_probes(spec)
        .iter()
        .map(|p| p.pose.position)
        .collect();
    for s in &spec.slabs {
        for b in 0..s.n_v {
            for a in 0..s.n_u {
                v.push(grid_point(s.uv_origin, s.uv_u, s.uv_v, s.n_u, s.n_v, a, b));
            }
        }
    }
    for p in &spec.ilf_planes {
        for b in 0..p.n_v {
            for a in 0..p.n_u {
                v.push(grid_point(p.origin, p.u_edge, p.v_edge, p.n_u, p.n_v, a, b));
            }
        }
    }
    v.extend(
        spec.object_views
            .iter()
            .map(|o| Vec3::from_array(o.camera.position)),
    );
    v
}

struct SetWriter<'a> {
    sidecar: Sidecar,
    dir: PathBuf,
    progress: &'a (dyn Fn(Progress<'_>) + Sync),
    total: usize,
}

impl SetWriter<'_> {
    fn record(&mut self, rec: ImageRecord) {
        self.sidecar.images.push(rec);
        (self.progress)(Progress::Image {
            set: &self.sidecar.name,
            done: self.sidecar.images.len(),
            total: self.total,
        });
    }
    fn finish(self) -> Result<PathBuf, SimError> {
        let p = self.dir.join(SIDECAR_FILE);
        self.sidecar.write(&p)?;
        Ok(p)
    }
}

/// Renders and writes everything `spec` asks for into `out_dir` (created if needed).
/// `scene_path` resolves object-view meshes and labels the sidecars.
pub fn capture(
    scene: &Scene,
    spec: &CaptureSpec,
    settings: &RenderSettings,
    scene_path: &Path,
    out_dir: &Path,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<CaptureSummary, SimError> {
    let start = Instant::now();
    spec.validate(scene_path)?;
    settings
        .validate(&sslf_io::Limits::default())
        .map_err(|e| SimError::Invalid(format!("render settings: {e}")))?;
    let plan = analyse(scene, settings, &viewpoints(spec));
    progress(Progress::Message(&plan.report()));
    let label = scene_path.display().to_string();
    let ctx = Ctx {
        scene,
        spec,
        settings,
        plan: &plan,
        label: &label,
        scene_path,
        out_dir,
        progress,
    };
    let mut out = Written::default();
    let sets = probe_sets(&ctx, &mut out)?;
    brackets(&ctx, &sets, &mut out)?;
    slabs(&ctx, &mut out)?;
    ilf_planes(&ctx, &mut out)?;
    object_views(&ctx, &mut out)?;
    Ok(CaptureSummary {
        plan,
        images: out.images,
        sidecars: out.sidecars,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// What [`capture`]'s stages share: the scene and plan, where the capture goes, who hears
/// of progress.
struct Ctx<'a> {
    scene: &'a Scene,
    spec: &'a CaptureSpec,
    settings: &'a RenderSettings,
    plan: &'a EffectPlan,
    label: &'a str,
    scene_path: &'a Path,
    out_dir: &'a Path,
    progress: &'a (dyn Fn(Progress<'_>) + Sync),
}

/// What the stages wrote: image files and sidecars.
#[derive(Default)]
struct Written {
    images: usize,
    sidecars: Vec<PathBuf>,
}

/// The stage probes' renders the brackets are exposed from, and which probes are bracketed.
struct ProbeSets {
    probes: Vec<ProbeSpec>,
    bracketed: Vec<(String, u32)>,
    kept: HashMap<(String, u32), Rendered>,
}

impl Ctx<'_> {
    /// A set's sidecar before its images are added.
    #[allow(clippy::too_many_arguments)]
    fn base(
        &self,
        kind: OutputKind,
        name: &str,
        projection: ImageProjection,
        w: u32,
        h: u32,
        cone: f32,
        plan: &EffectPlan,
        spp: u32,
    ) -> Sidecar {
        Sidecar {
            format: SIDECAR_FORMAT.into(),
            version: SIDECAR_VERSION,
            kind,
            name: name.into(),
            scene: self.label.to_string(),
            units: self.scene.units.clone(),
            seed: self.settings.seed,
            spp,
            effects: plan.record(),
            projection,
            width: w,
            height: h,
            missing_cone: cone,
            images: Vec::new(),
            response: None,
            slab: None,
            camera: None,
            objects: Vec::new(),
        }
    }
}

/// Per channel, the mean of an image's pixels.
fn image_mean(img: &HdrImage) -> [f32; 3] {
    let n = img.pixels.len().max(1) as f64;
    let mut m = [0.0f64; 3];
    for p in &img.pixels {
        for c in 0..3 {
            m[c] += p[c] as f64;
        }
    }
    m.map(|v| (v / n) as f32)
}

/// Loads a scene file and captures what its `capture` section asks for, with the file's
/// render defaults unless `settings` is given. The entry point for the CLI.
pub fn capture_scene_file(
    scene_path: &Path,
    out_dir: &Path,
    settings: Option<RenderSettings>,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<CaptureSummary, SimError> {
    let (scene, file) = Scene::load(scene_path)?;
    let spec = file.capture.as_ref().ok_or_else(|| {
        SimError::Invalid(format!("{}: no capture section", scene_path.display()))
    })?;
    let settings = settings.unwrap_or_else(|| RenderSettings::from_defaults(&file.render));
    capture(&scene, spec, &settings, scene_path, out_dir, progress)
}
