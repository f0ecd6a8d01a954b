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
use sslf_io::scene::{CaptureSpec, SceneFile};
use sslf_io::sidecar::{
    CameraRecord, ImageProjection, ImageRecord, ObjectRecord, OutputKind, ResponseRecord,
    SIDECAR_FILE, SIDECAR_FORMAT, SIDECAR_VERSION, Sidecar, SlabRecord,
};
use sslf_model::pose::mat3_to_row_major;
use sslf_model::{HdrImage, Pose, stage_positions};

use crate::SimError;
use crate::camera::{PinholeCamera, ProbeCamera, SlabCamera};
use crate::plan::{EffectPlan, RenderSettings, analyse};
use crate::render::{Rendered, key_of, render};
use crate::scene::Scene;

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
    Vec3::from_array(origin)
        + Vec3::from_array(e1) * ((a as f32 + 0.5) / n1 as f32)
        + Vec3::from_array(e2) * ((b as f32 + 0.5) / n2 as f32)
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
            object: None,
        }
    }
}

/// The stage and held-out probes, each set in its folder with its sidecar.
fn probe_sets(ctx: &Ctx<'_>, out: &mut Written) -> Result<ProbeSets, SimError> {
    let Ctx {
        scene,
        spec,
        settings,
        plan,
        out_dir,
        progress,
        ..
    } = *ctx;
    let pf = &spec.probes;
    let proj = pf.projection;
    let cone = pf.missing_cone_deg.to_radians();
    let probes = capture_probes(spec);
    let bracketed: Vec<(String, u32)> = spec
        .brackets
        .iter()
        .flat_map(|b| b.probes.iter())
        .filter_map(|s| {
            let (g, k) = s.split_once(':')?;
            Some((g.to_string(), k.parse().ok()?))
        })
        .collect();
    let mut kept: HashMap<(String, u32), Rendered> = HashMap::new();
    for set in ["probes", "held-out"] {
        let members: Vec<&ProbeSpec> = probes.iter().filter(|p| p.set == set).collect();
        if members.is_empty() {
            continue;
        }
        let dir = out_dir.join(set);
        mkdir(&dir)?;
        let kind = if set == "probes" {
            OutputKind::Probes
        } else {
            OutputKind::HeldOutProbes
        };
        progress(Progress::Message(&format!(
            "{set}: {} probes",
            members.len()
        )));
        let mut w = SetWriter {
            sidecar: ctx.base(
                kind,
                set,
                ImageProjection::Probe(proj),
                pf.width,
                pf.height,
                cone,
                plan,
                settings.spp,
            ),
            dir: dir.clone(),
            progress,
            total: members.len(),
        };
        for p in members {
            let cam = ProbeCamera {
                pose: p.pose,
                projection: proj,
                width: pf.width,
                height: pf.height,
                missing_cone: cone,
            };
            let key = key_of(&format!("{}/{}/{}", p.set, p.group, p.index));
            let r = render(scene, plan, &cam, settings.spp, settings.seed, key);
            let file = if set == "probes" {
                format!("{}_{:02}.exr", p.group, p.index)
            } else {
                format!("held_{:02}.exr", p.index)
            };
            sslf_io::hdr::write_exr_image(&dir.join(&file), &r.total)?;
            out.images += 1;
            w.record(ImageRecord {
                file,
                position: p.pose.position.to_array(),
                rotation: mat3_to_row_major(p.pose.rotation),
                group: Some(p.group.clone()),
                index: Some(p.index),
                noise_rms: r.noise_rms,
                mean: r.mean,
                ..Default::default()
            });
            if set == "probes" && bracketed.contains(&(p.group.clone(), p.index)) {
                kept.insert((p.group.clone(), p.index), r);
            }
        }
        out.sidecars.push(w.finish()?);
    }
    Ok(ProbeSets {
        probes,
        bracketed,
        kept,
    })
}

/// Exposure brackets of the bracketed stage probes, from their renders.
fn brackets(ctx: &Ctx<'_>, sets: &ProbeSets, out: &mut Written) -> Result<(), SimError> {
    let Ctx {
        spec,
        settings,
        plan,
        out_dir,
        progress,
        ..
    } = *ctx;
    let ProbeSets {
        probes,
        bracketed,
        kept,
    } = sets;
    let pf = &spec.probes;
    let proj = pf.projection;
    let cone = pf.missing_cone_deg.to_radians();
    if let Some(b) = &spec.brackets {
        let dir = out_dir.join("brackets");
        mkdir(&dir)?;
        let total = bracketed.len() * b.exposures.len();
        let mut sc = ctx.base(
            OutputKind::Brackets,
            "brackets",
            ImageProjection::Probe(proj),
            pf.width,
            pf.height,
            cone,
            plan,
            settings.spp,
        );
        sc.response = Some(ResponseRecord {
            gamma: b.gamma,
            gain: b.gain,
        });
        let mut w = SetWriter {
            sidecar: sc,
            dir: dir.clone(),
            progress,
            total,
        };
        for (g, k) in bracketed {
            let Some(r) = kept.get(&(g.clone(), *k)) else {
                continue;
            };
            let p = probes
                .iter()
                .find(|p| p.set == "probes" && &p.group == g && p.index == *k)
                .ok_or_else(|| SimError::Invalid(format!("bracket probe {g}:{k} not found")))?;
            for (e, &t) in b.exposures.iter().enumerate() {
                let px = expose(&r.total, t, b.gain, b.gamma);
                let file = format!("{g}_{k:02}_e{e}.ppm");
                sslf_io::ldr::write_ppm(&dir.join(&file), pf.width, pf.height, &px)?;
                out.images += 1;
                w.record(ImageRecord {
                    file,
                    position: p.pose.position.to_array(),
                    rotation: mat3_to_row_major(p.pose.rotation),
                    group: Some(g.clone()),
                    index: Some(*k),
                    exposure_time: Some(t),
                    source: Some(format!("../probes/{g}_{k:02}.exr")),
                    noise_rms: 0.0,
                    mean: r.mean,
                    ..Default::default()
                });
            }
        }
        out.sidecars.push(w.finish()?);
    }
    Ok(())
}

/// The light slabs: a camera per (u, v) through the st plane.
fn slabs(ctx: &Ctx<'_>, out: &mut Written) -> Result<(), SimError> {
    let Ctx {
        scene,
        spec,
        settings,
        plan,
        out_dir,
        progress,
        ..
    } = *ctx;
    for s in &spec.slabs {
        let dir = out_dir.join("slabs").join(&s.name);
        mkdir(&dir)?;
        progress(Progress::Message(&format!(
            "light slab {}: {}×{} cameras",
            s.name, s.n_u, s.n_v
        )));
        let mut sc = ctx.base(
            OutputKind::LightSlab,
            &s.name,
            ImageProjection::LightSlab,
            s.width,
            s.height,
            0.0,
            plan,
            settings.spp,
        );
        sc.slab = Some(SlabRecord {
            uv_origin: s.uv_origin,
            uv_u: s.uv_u,
            uv_v: s.uv_v,
            n: [s.n_u, s.n_v],
            st_origin: s.st_origin,
            st_s: s.st_s,
            st_t: s.st_t,
        });
        let mut w = SetWriter {
            sidecar: sc,
            dir: dir.clone(),
            progress,
            total: (s.n_u * s.n_v) as usize,
        };
        for b in 0..s.n_v {
            for a in 0..s.n_u {
                let cam = SlabCamera {
                    uv: grid_point(s.uv_origin, s.uv_u, s.uv_v, s.n_u, s.n_v, a, b),
                    st_origin: Vec3::from_array(s.st_origin),
                    st_s: Vec3::from_array(s.st_s),
                    st_t: Vec3::from_array(s.st_t),
                    width: s.width,
                    height: s.height,
                };
                let key = key_of(&format!("slab/{}/{a}/{b}", s.name));
                let r = render(scene, plan, &cam, settings.spp, settings.seed, key);
                let file = format!("uv_{a:02}_{b:02}.exr");
                sslf_io::hdr::write_exr_image(&dir.join(&file), &r.total)?;
                out.images += 1;
                w.record(ImageRecord {
                    file,
                    position: cam.uv.to_array(),
                    rotation: mat3_to_row_major(cam.rotation()),
                    index: Some(b * s.n_u + a),
                    grid: Some([a, b]),
                    noise_rms: r.noise_rms,
                    mean: r.mean,
                    ..Default::default()
                });
            }
        }
        out.sidecars.push(w.finish()?);
    }
    Ok(())
}

/// The ILF planes: a grid of probes on each plane.
fn ilf_planes(ctx: &Ctx<'_>, out: &mut Written) -> Result<(), SimError> {
    let Ctx {
        scene,
        spec,
        settings,
        plan,
        out_dir,
        progress,
        ..
    } = *ctx;
    for p in &spec.ilf_planes {
        let dir = out_dir.join("ilf").join(&p.name);
        mkdir(&dir)?;
        progress(Progress::Message(&format!(
            "ILF plane {}: {}×{} probes",
            p.name, p.n_u, p.n_v
        )));
        let pproj = p.probe.projection;
        let pcone = p.probe.missing_cone_deg.to_radians();
        let mut w = SetWriter {
            sidecar: ctx.base(
                OutputKind::IlfPlane,
                &p.name,
                ImageProjection::Probe(pproj),
                p.probe.width,
                p.probe.height,
                pcone,
                plan,
                settings.spp,
            ),
            dir: dir.clone(),
            progress,
            total: (p.n_u * p.n_v) as usize,
        };
        for b in 0..p.n_v {
            for a in 0..p.n_u {
                let pose = Pose::at(grid_point(p.origin, p.u_edge, p.v_edge, p.n_u, p.n_v, a, b));
                let cam = ProbeCamera {
                    pose,
                    projection: pproj,
                    width: p.probe.width,
                    height: p.probe.height,
                    missing_cone: pcone,
                };
                let key = key_of(&format!("ilf/{}/{a}/{b}", p.name));
                let r = render(scene, plan, &cam, settings.spp, settings.seed, key);
                let file = format!("p_{a:02}_{b:02}.exr");
                sslf_io::hdr::write_exr_image(&dir.join(&file), &r.total)?;
                out.images += 1;
                w.record(ImageRecord {
                    file,
                    position: pose.position.to_array(),
                    rotation: mat3_to_row_major(pose.rotation),
                    index: Some(b * p.n_u + a),
                    grid: Some([a, b]),
                    noise_rms: r.noise_rms,
                    mean: r.mean,
                    ..Default::default()
                });
            }
        }
        out.sidecars.push(w.finish()?);
    }
    Ok(())
}

/// The virtual objects' ground truth: each view rendered with its object added.
fn object_views(ctx: &Ctx<'_>, out: &mut Written) -> Result<(), SimError> {
    let Ctx {
        scene,
        spec,
        settings,
        scene_path,
        out_dir,
        progress,
        ..
    } = *ctx;
    for v in &spec.object_views {
        let dir = out_dir.join("objects").join(&v.name);
        mkdir(&dir)?;
        let file = SceneFile::resolve(scene_path, &v.object.path);
        let obj = sslf_io::scene::load_mesh_ref(&file, &v.object)?;
        let with = scene.with_object(&obj, v.albedo)?;
        let c = &v.camera;
        let vplan = analyse(&with, settings, &[Vec3::from_array(c.position)]);
        progress(Progress::Message(&format!(
            "object view {}: {} object triangles\n{}",
            v.name,
            obj.triangles.len(),
            vplan.report()
        )));
        let cam = PinholeCamera::look_at(
            Vec3::from_array(c.position),
            Vec3::from_array(c.look_at),
            Vec3::from_array(c.up),
            c.vfov_deg.to_radians(),
            c.width,
            c.height,
        )
        .ok_or_else(|| SimError::Invalid(format!("object view {}: degenerate camera", v.name)))?;
        let spp = v.spp.unwrap_or(settings.spp);
        let r = render(
            &with,
            &vplan,
            &cam,
            spp,
            settings.seed,
            key_of(&format!("object/{}", v.name)),
        );
        // The plate: the same camera without the object (a photograph of the empty room,
        // for differential rendering), from the same random streams.
        let plate = render(
            scene,
            &vplan,
            &cam,
            spp,
            settings.seed,
            key_of(&format!("object/{}", v.name)),
        );
        let (lo, hi) = obj.positions.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(l, h), p| (l.min(*p), h.max(*p)),
        );
        let mut sc = ctx.base(
            OutputKind::ObjectView,
            &v.name,
            ImageProjection::Perspective,
            c.width,
            c.height,
            0.0,
            &vplan,
            spp,
        );
        sc.camera = Some(CameraRecord {
            vfov_deg: c.vfov_deg,
            look_at: c.look_at,
        });
        sc.object = Some(ObjectRecord {
            path: v.object.path.clone(),
            bounds: [lo.to_array(), hi.to_array()],
            albedo: v.albedo,
            triangles: obj.triangles.len() as u32,
        });
        let mut w = SetWriter {
            sidecar: sc,
            dir: dir.clone(),
            progress,
            total: 4,
        };
        let n_scene = scene.mesh.triangles.len() as u32;
        let mask: Vec<u8> = (0..c.height)
            .flat_map(|j| (0..c.width).map(move |i| (i, j)))
            .map(|(i, j)| {
                let hit = crate::render::Camera::ray(&cam, i as f32 + 0.5, j as f32 + 0.5)
                    .and_then(|(o, d)| with.caster.closest_hit(o, d, f32::INFINITY));
                if hit.is_some_and(|h| h.triangle >= n_scene) {
                    255
                } else {
                    0
                }
            })
            .collect();
        sslf_io::ldr::write_pgm(&dir.join("mask.pgm"), c.width, c.height, &mask)?;
        for (name, img) in [
            ("direct", &r.direct),
            ("indirect", &r.indirect),
            ("both", &r.total),
            ("plate", &plate.total),
        ] {
            let file = format!("{name}.exr");
            sslf_io::hdr::write_exr_image(&dir.join(&file), img)?;
            out.images += 1;
            let (mean, noise) = if name == "both" {
                (r.mean, r.noise_rms)
            } else if name == "plate" {
                (plate.mean, plate.noise_rms)
            } else {
                (image_mean(img), r.noise_rms)
            };
            w.record(ImageRecord {
                file,
                position: c.position,
                rotation: mat3_to_row_major(cam.rotation),
                component: Some(name.into()),
                noise_rms: noise,
                mean,
                ..Default::default()
            });
        }
        out.sidecars.push(w.finish()?);
    }
    Ok(())
}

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

/// One exposure of an HDR image through the camera response
/// `z = round(255 · min(1, gain · t · L)^(1/gamma))`, per channel.
pub fn expose(img: &HdrImage, t: f32, gain: f32, gamma: f32) -> Vec<[u8; 3]> {
    let inv = 1.0 / gamma;
    img.pixels
        .iter()
        .map(|p| p.map(|l| (255.0 * (gain * t * l.max(0.0)).min(1.0).powf(inv)).round() as u8))
        .collect()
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
