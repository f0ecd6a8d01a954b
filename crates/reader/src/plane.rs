//! ILF planes and light slabs out (issue 12): the light field rendered by the reference reader
//! at the probes of a plane, or the cameras of a slab, and written as the folder the converter
//! reads back (`sslf convert ilf` / `slab`): `p_<a>_<b>.exr` per grid cell and a
//! `sidecar.json` of kind `ilf-plane`, or `uv_<a>_<b>.exr` and kind `light-slab`
//! (format-spec/sidecar.md), so that an export converts back.

use std::path::{Path, PathBuf};

use glam::{Mat3, Vec3};
use sslf_io::sidecar::{
    EffectsRecord, ImageProjection, ImageRecord, OutputKind, Sidecar, SlabRecord,
};
use sslf_model::projection::Window;
use sslf_model::{HdrImage, Pose, Projection};

use crate::error::{ReaderError, Result};
use crate::panorama::{PanoramaRequest, render_panorama};
use crate::scene::LightFieldScene;
use crate::{Progress, output};

/// Most probes a plane may have (`n_u × n_v`), the scene file's `max_count`.
pub const MAX_PLANE_PROBES: u64 = 1 << 20;

/// A planar grid of probe positions: probe (a, b) of `n_u × n_v` at the centre of its cell,
/// `origin + (a + ½)/n_u · u_edge + (b + ½)/n_v · v_edge` (scene.md's rule, the converter's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneGrid {
    /// A corner of the plane (world).
    pub origin: Vec3,
    /// The edge along which `a` counts.
    pub u_edge: Vec3,
    /// The edge along which `b` counts.
    pub v_edge: Vec3,
    /// Probes along `u_edge`.
    pub n_u: u32,
    /// Probes along `v_edge`.
    pub n_v: u32,
    /// World-from-probe rotation of every probe.
    pub rotation: Mat3,
}

impl PlaneGrid {
    /// Probe (a, b)'s position.
    pub fn position(&self, a: u32, b: u32) -> Vec3 {
        sslf_model::pose::grid_cell_centre(
            self.origin,
            self.u_edge,
            self.v_edge,
            [self.n_u, self.n_v],
            [a, b],
        )
    }

    fn validate(&self) -> Result<()> {
        let n = u64::from(self.n_u) * u64::from(self.n_v);
        if n == 0 || n > MAX_PLANE_PROBES {
            return Err(ReaderError::Invalid(format!(
                "plane grid {} × {} (1 … {MAX_PLANE_PROBES} probes)",
                self.n_u, self.n_v
            )));
        }
        let spans = self.u_edge.cross(self.v_edge).length()
            > 1e-6
                * self
                    .u_edge
                    .length_squared()
                    .max(self.v_edge.length_squared());
        if !(self.origin.is_finite() && self.u_edge.is_finite() && self.v_edge.is_finite() && spans)
        {
            return Err(ReaderError::Invalid(
                "plane origin and edges must be finite, the edges not parallel".into(),
            ));
        }
        if !self.rotation.is_finite() {
            return Err(ReaderError::Invalid("plane rotation is not finite".into()));
        }
        Ok(())
    }
}

/// An ILF plane to render: where its probes are and how each is rendered.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaneExport {
    /// The set's name (the sidecar's `name`).
    pub name: String,
    /// The probes' grid.
    pub grid: PlaneGrid,
    /// How every probe is rendered: its pose is set per probe from the grid, and probe k
    /// renders with seed `probe.seed + k`.
    pub probe: PanoramaRequest,
}

/// Renders `plane` from `scene` (read from `source`, named in the sidecar) into the folder
/// `dir`, which must not exist: the images and the sidecar are written into a temporary
/// folder beside it, renamed to `dir` when every file is written, so `dir` appears whole or
/// not at all. Returns the sidecar written.
pub fn export_ilf_plane(
    scene: &LightFieldScene,
    source: &Path,
    plane: &PlaneExport,
    dir: &Path,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<Sidecar> {
    plane.grid.validate()?;
    export_set(dir, |partial| {
        write_plane(scene, source, plane, partial, progress)
    })
}

/// A light slab to render (Levoy–Hanrahan): its geometry as a slab sidecar records it, and how
/// every camera is rendered (its pose and two-plane projection set per camera).
#[derive(Clone, Debug, PartialEq)]
pub struct SlabExport {
    /// The set's name (the sidecar's `name`).
    pub name: String,
    /// The uv grid of cameras and the st plane they look through (finite).
    pub slab: SlabRecord,
    /// Image size, spp, seed and resolve settings; camera k renders with seed `seed + k`.
    pub camera: PanoramaRequest,
}

/// Renders `slab` from `scene` into the folder `dir` as the light-slab converter reads it
/// (`uv_<a>_<b>.exr`, a sidecar of kind `light-slab` with the slab's geometry), appearing
/// whole or not at all as [`export_ilf_plane`]'s. Returns the sidecar written.
pub fn export_slab(
    scene: &LightFieldScene,
    source: &Path,
    slab: &SlabExport,
    dir: &Path,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<Sidecar> {
    let r = &slab.slab;
    let [n_u, n_v] = r.n;
    let n = u64::from(n_u) * u64::from(n_v);
    if n == 0 || n > MAX_PLANE_PROBES {
        return Err(ReaderError::Invalid(format!(
            "slab grid {n_u} × {n_v} (1 … {MAX_PLANE_PROBES} cameras)"
        )));
    }
    let v3 = Vec3::from_array;
    let mut cams = Vec::with_capacity(n as usize);
    for b in 0..n_v {
        for a in 0..n_u {
            let eye = sslf_model::pose::grid_cell_centre(
                v3(r.uv_origin),
                v3(r.uv_u),
                v3(r.uv_v),
                r.n,
                [a, b],
            );
            let (rotation, window) =
                Window::slab_camera(eye, v3(r.st_origin), v3(r.st_s), v3(r.st_t), false)
                    .map_err(|e| ReaderError::Invalid(format!("slab camera ({a}, {b}): {e}")))?;
            cams.push(Camera {
                file: format!("uv_{a:02}_{b:02}.exr"),
                pose: Pose {
                    position: eye,
                    rotation,
                },
                projection: Projection::TwoPlane(window),
                grid: [a, b],
            });
        }
    }
    export_set(dir, |partial| {
        let images = render_cameras(scene, &cams, &slab.camera, partial, progress)?;
        let mut sidecar = set_sidecar(
            scene,
            source,
            &slab.name,
            OutputKind::LightSlab,
            ImageProjection::LightSlab,
            &slab.camera,
            images,
        );
        sidecar.slab = Some(*r);
        sidecar.write(&partial.join("sidecar.json"))?;
        Ok(sidecar)
    })
}

/// Writes a set with `write` into a temporary folder beside `dir` (which must not exist),
/// renamed to `dir` once `write` succeeds, removed when it fails.
fn export_set(dir: &Path, write: impl FnOnce(&Path) -> Result<Sidecar>) -> Result<Sidecar> {
    if dir.exists() {
        return Err(ReaderError::Invalid(format!(
            "{} exists: the set is written into a new folder",
            dir.display()
        )));
    }
    let partial = partial_dir(dir)?;
    output::create_dir(&partial)?;
    let written = write(&partial).and_then(|sidecar| {
        std::fs::rename(&partial, dir).map_err(|source| ReaderError::File {
            path: dir.to_path_buf(),
            source,
        })?;
        Ok(sidecar)
    });
    if written.is_err() {
        let _ = std::fs::remove_dir_all(&partial);
    }
    written
}

/// One camera of a set: its file, pose, projection and grid cell.
struct Camera {
    file: String,
    pose: Pose,
    projection: Projection,
    grid: [u32; 2],
}

/// Renders each camera with `base` (pose, projection and seed `base.seed + k` per camera k)
/// into `dir`; their sidecar records, in order.
fn render_cameras(
    scene: &LightFieldScene,
    cams: &[Camera],
    base: &PanoramaRequest,
    dir: &Path,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<Vec<ImageRecord>> {
    let mut images = Vec::with_capacity(cams.len());
    for (k, cam) in cams.iter().enumerate() {
        let req = PanoramaRequest {
            pose: cam.pose,
            projection: cam.projection,
            seed: base.seed.wrapping_add(k as u64),
            ..*base
        };
        let rendered = render_panorama(scene, &req, &crate::no_progress)?;
        output::write_exr(&dir.join(&cam.file), &rendered.image)?;
        images.push(record(
            cam.file.clone(),
            cam.pose,
            cam.grid,
            k as u32,
            &rendered.image,
            &rendered.valid,
        ));
        progress(Progress::Step {
            what: "cameras",
            done: images.len(),
            total: cams.len(),
        });
    }
    Ok(images)
}

/// `<parent>/.<name>.partial-<pid>`, beside `dir`.
fn partial_dir(dir: &Path) -> Result<PathBuf> {
    let name = dir
        .file_name()
        .ok_or_else(|| ReaderError::Invalid(format!("{} names no folder", dir.display())))?;
    let parent = dir.parent().filter(|p| !p.as_os_str().is_empty());
    let partial = format!(".{}.partial-{}", name.to_string_lossy(), std::process::id());
    Ok(parent.map_or_else(|| PathBuf::from(&partial), |p| p.join(&partial)))
}

/// Renders every probe of `plane` into `dir` and writes its sidecar there.
fn write_plane(
    scene: &LightFieldScene,
    source: &Path,
    plane: &PlaneExport,
    dir: &Path,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<Sidecar> {
    let g = &plane.grid;
    let mut cams = Vec::with_capacity((g.n_u * g.n_v) as usize);
    for b in 0..g.n_v {
        for a in 0..g.n_u {
            cams.push(Camera {
                file: format!("p_{a:02}_{b:02}.exr"),
                pose: Pose {
                    position: g.position(a, b),
                    rotation: g.rotation,
                },
                projection: plane.probe.projection,
                grid: [a, b],
            });
        }
    }
    let images = render_cameras(scene, &cams, &plane.probe, dir, progress)?;
    let sidecar = set_sidecar(
        scene,
        source,
        &plane.name,
        OutputKind::IlfPlane,
        ImageProjection::Probe(plane.probe.projection),
        &plane.probe,
        images,
    );
    sidecar.write(&dir.join("sidecar.json"))?;
    Ok(sidecar)
}

/// The sidecar of a set rendered with `req` from `scene` (read from `source`).
fn set_sidecar(
    scene: &LightFieldScene,
    source: &Path,
    name: &str,
    kind: OutputKind,
    projection: ImageProjection,
    req: &PanoramaRequest,
    images: Vec<ImageRecord>,
) -> Sidecar {
    let units = scene
        .light_field()
        .metadata()
        .map(|m| m.coordinates.units)
        .unwrap_or_else(|_| "m".into());
    Sidecar {
        format: "sslf-capture-sidecar".into(),
        version: 1,
        kind,
        name: name.to_string(),
        scene: source.display().to_string(),
        units,
        seed: req.seed,
        spp: req.spp,
        effects: EffectsRecord {
            reasons: vec![format!(
                "rendered by the reference reader from {} (Eq. 6, k = {}, d = {})",
                source.display(),
                req.resolve.k,
                req.resolve.max_distance
            )],
            ..EffectsRecord::default()
        },
        projection,
        width: req.width,
        height: req.height,
        missing_cone: req.missing_cone,
        images,
        response: None,
        slab: None,
        camera: None,
        objects: Vec::new(),
    }
}

/// The sidecar record of probe (a, b): its pose, cell and mean radiance over valid pixels (a
/// render's noise is not estimated: 0).
fn record(
    file: String,
    pose: Pose,
    grid: [u32; 2],
    index: u32,
    image: &HdrImage,
    valid: &[bool],
) -> ImageRecord {
    let (mut sum, mut n) = ([0.0f64; 3], 0u64);
    for (p, _) in image.pixels.iter().zip(valid).filter(|(_, v)| **v) {
        for c in 0..3 {
            sum[c] += p[c] as f64;
        }
        n += 1;
    }
    let r = pose.rotation.transpose().to_cols_array();
    ImageRecord {
        file,
        position: pose.position.to_array(),
        rotation: r,
        group: None,
        index: Some(index),
        grid: Some(grid),
        exposure_time: None,
        source: None,
        component: None,
        noise_rms: 0.0,
        mean: sum.map(|s| (s / n.max(1) as f64) as f32),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Cell centres by scene.md's rule; empty, huge, flat or non-finite grids refused.
    #[test]
    fn grid_positions_and_rules() {
        let g = PlaneGrid {
            origin: Vec3::new(1.0, 2.0, 0.5),
            u_edge: Vec3::new(2.0, 0.0, 0.0),
            v_edge: Vec3::new(0.0, 1.0, 1.0),
            n_u: 4,
            n_v: 2,
            rotation: Mat3::IDENTITY,
        };
        assert!(g.validate().is_ok());
        assert_eq!(g.position(3, 1), Vec3::new(1.0 + 1.75, 2.75, 1.25));
        for bad in [
            PlaneGrid { n_u: 0, ..g },
            PlaneGrid {
                n_u: 1 << 11,
                n_v: 1 << 10,
                ..g
            },
            PlaneGrid {
                v_edge: Vec3::new(4.0, 0.0, 0.0),
                ..g
            },
            PlaneGrid {
                origin: Vec3::NAN,
                ..g
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
        assert_eq!(
            partial_dir(Path::new("out/plane")).unwrap(),
            PathBuf::from(format!("out/.plane.partial-{}", std::process::id()))
        );
    }
}
