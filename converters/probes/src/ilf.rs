//! ILF planes in (Unger's incident light fields, issue 12): a folder of probes taken on a
//! planar grid, described by its `sidecar.json` (kind `ilf-plane`, format-spec/sidecar.md, as
//! the simulator writes `ilf/<name>/`), becomes a capture manifest with one
//! [`IlfPlane`] — the schema users write by hand too — and is
//! converted like any capture ([`crate::pipeline::convert_manifest`]).
//!
//! The plane is recovered from the images: probe (a, b) of an `n_u × n_v` grid (its `grid`)
//! stands at `origin + (a + ½)/n_u · u_edge + (b + ½)/n_v · v_edge`; origin and edges are
//! fitted to the positions by least squares, and every position must lie on that grid within
//! [`GRID_TOLERANCE`] of the plane's extent. The grid must be complete (each cell once), at
//! least 2 × 2, and every probe must have the same rotation.

use std::path::Path;

use glam::{DMat3, DVec3, Vec3};
use sslf_io::sidecar::{ImageProjection, ImageRecord, OutputKind, Sidecar};

use crate::ConvertError;
use crate::manifest::{
    Files, IlfPlane, ImageFormat, MANIFEST_FORMAT, MANIFEST_VERSION, Manifest, MeshSpec, Parameters,
};

/// How far (relative to the plane's extent, `|u_edge| + |v_edge|`) a probe may stand from
/// its grid position: positions written as decimal text keep about 7 digits, a gantry's
/// placement error is a user's to state by moving the probes onto the grid.
pub const GRID_TOLERANCE: f64 = 1e-4;

/// Most rotation difference (per matrix element) between probes of one plane.
const ROTATION_TOLERANCE: f32 = 1e-5;

/// The capture manifest of the ILF plane whose sidecar is `sidecar_path`, with the scene
/// mesh `mesh` (up axis `up`) and the images' `radiance_units` (`"relative"` or
/// `"W/(sr m^2)"`, manifest.md), and its bytes (the provenance hashes them). Image paths stay
/// relative to the sidecar's folder, so convert it with `sidecar_path` as the manifest path.
pub fn plane_manifest(
    sidecar_path: &Path,
    mesh: &Path,
    up: Option<sslf_io::mesh::UpAxis>,
    radiance_units: &str,
) -> Result<(Manifest, Vec<u8>), ConvertError> {
    let sidecar = read_sidecar(sidecar_path, OutputKind::IlfPlane)?;
    let bad = |message: String| manifest_error(sidecar_path, message);
    let ImageProjection::Probe(projection) = sidecar.projection else {
        return Err(bad(format!(
            "projection {} is not a probe projection (conventions.md §4)",
            sidecar.projection.name()
        )));
    };
    let plane = fit_plane(&sidecar).map_err(bad)?;
    let image = ImageFormat {
        projection,
        width: sidecar.width,
        height: sidecar.height,
        missing_cone_deg: sidecar.missing_cone.to_degrees(),
    };
    set_manifest(
        sidecar_path,
        &sidecar.units,
        mesh,
        up,
        radiance_units,
        image,
        |m| m.planes = vec![plane],
    )
}

/// A manifest error about `path`.
fn manifest_error(path: &Path, message: String) -> ConvertError {
    ConvertError::Manifest {
        path: path.to_path_buf(),
        message,
    }
}

/// The sidecar at `path`, which must be of `kind`.
pub(crate) fn read_sidecar(path: &Path, kind: OutputKind) -> Result<Sidecar, ConvertError> {
    let sidecar = Sidecar::read(path).map_err(|source| ConvertError::Decode {
        item: "sidecar".into(),
        source,
    })?;
    if sidecar.kind != kind {
        let name = |k: OutputKind| serde_json::to_value(k).unwrap_or_default();
        return Err(manifest_error(
            path,
            format!("kind is {}, expected {}", name(sidecar.kind), name(kind)),
        ));
    }
    Ok(sidecar)
}

/// The capture manifest of a set (read from `path`, named in errors) in length unit `units`:
/// the mesh `mesh` (made absolute, as image paths stay relative to the set's folder), default
/// parameters, and the probes `fill` puts in; checked as a manifest from a file is, and
/// returned with its bytes (the provenance hashes them).
pub(crate) fn set_manifest(
    sidecar_path: &Path,
    units: &str,
    mesh: &Path,
    up: Option<sslf_io::mesh::UpAxis>,
    radiance_units: &str,
    image: ImageFormat,
    fill: impl FnOnce(&mut Manifest),
) -> Result<(Manifest, Vec<u8>), ConvertError> {
    let bad = |message: String| manifest_error(sidecar_path, message);
    let mesh_path = std::path::absolute(mesh).map_err(|source| ConvertError::MissingFile {
        item: "mesh".into(),
        path: mesh.to_path_buf(),
        source,
    })?;
    let mut manifest = Manifest {
        format: MANIFEST_FORMAT.into(),
        version: MANIFEST_VERSION,
        units: units.into(),
        radiance_units: radiance_units.into(),
        mesh: MeshSpec {
            path: mesh_path.to_string_lossy().into_owned(),
            up,
        },
        image,
        responses: Default::default(),
        stages: Vec::new(),
        planes: Vec::new(),
        slabs: Vec::new(),
        probes: Vec::new(),
        bundler: None,
        parameters: Parameters::default(),
    };
    fill(&mut manifest);
    let bytes = serde_json::to_vec_pretty(&manifest).map_err(|e| bad(e.to_string()))?;
    // The same checks as a manifest from a file.
    let manifest = Manifest::parse(&bytes).map_err(bad)?;
    Ok((manifest, bytes))
}

/// The plane of a sidecar's images (see the module doc), its files in grid order; an error
/// says which image breaks which rule.
pub fn fit_plane(sidecar: &Sidecar) -> Result<IlfPlane, String> {
    let images = &sidecar.images;
    let cell = |i: &ImageRecord| {
        i.grid
            .ok_or_else(|| format!("image {} has no grid cell", i.file))
    };
    let mut n = [0u32; 2];
    for i in images {
        let [a, b] = cell(i)?;
        n = [n[0].max(a.saturating_add(1)), n[1].max(b.saturating_add(1))];
    }
    let [n_u, n_v] = n;
    let cells = u64::from(n_u) * u64::from(n_v);
    if n_u < 2 || n_v < 2 || cells != images.len() as u64 {
        return Err(format!(
            "{} images on a grid of {n_u} × {n_v}: an ILF plane needs a complete grid of at \
             least 2 × 2, each cell once",
            images.len()
        ));
    }
    let mut ordered: Vec<Option<&ImageRecord>> = vec![None; images.len()];
    for i in images {
        let [a, b] = cell(i)?;
        let slot = &mut ordered[(b * n_u + a) as usize];
        if slot.is_some() {
            return Err(format!("grid cell [{a}, {b}] is taken twice ({})", i.file));
        }
        *slot = Some(i);
    }
    let ordered: Vec<&ImageRecord> = ordered.into_iter().flatten().collect();
    let rotation = ordered[0].rotation;
    if let Some(i) = ordered.iter().find(|i| {
        i.rotation.iter().zip(&rotation).any(|(x, y)| {
            let d = (x - y).abs();
            d.is_nan() || d > ROTATION_TOLERANCE
        })
    }) {
        return Err(format!(
            "image {} is rotated unlike {}: an ILF plane's probes share one rotation",
            i.file, ordered[0].file
        ));
    }
    // p(a, b) = c + a·U + b·V by least squares over the basis (1, a, b).
    let (mut m, mut rhs) = (DMat3::ZERO, [DVec3::ZERO; 3]);
    for (k, i) in ordered.iter().enumerate() {
        let basis = DVec3::new(1.0, (k as u32 % n_u) as f64, (k as u32 / n_u) as f64);
        let p = Vec3::from_array(i.position).as_dvec3();
        if !p.is_finite() {
            return Err(format!("image {}: position is not finite", i.file));
        }
        m += DMat3::from_cols(basis * basis.x, basis * basis.y, basis * basis.z);
        for (r, w) in rhs.iter_mut().zip(basis.to_array()) {
            *r += p * w;
        }
    }
    let inv = m.inverse();
    let solve = |row: usize| (0..3).fold(DVec3::ZERO, |acc, c| acc + rhs[c] * inv.col(c)[row]);
    let (c, du, dv) = (solve(0), solve(1), solve(2));
    let (u_edge, v_edge) = (du * n_u as f64, dv * n_v as f64);
    let extent = u_edge.length() + v_edge.length();
    // The probe farthest from its grid position names the fault (a least-squares fit spreads
    // one displaced probe's offset over all of them, the most on itself).
    let (worst, off) = ordered
        .iter()
        .enumerate()
        .map(|(k, i)| {
            let (a, b) = ((k as u32 % n_u) as f64, (k as u32 / n_u) as f64);
            let off = (Vec3::from_array(i.position).as_dvec3() - (c + a * du + b * dv)).length();
            (i, off)
        })
        .max_by(|x, y| x.1.total_cmp(&y.1))
        .ok_or("no images")?;
    if off.is_nan() || off > GRID_TOLERANCE * extent {
        return Err(format!(
            "image {} stands {off:.3e} off the {n_u} × {n_v} grid fitted to the probes (at most \
             {GRID_TOLERANCE} of the plane's extent {extent:.3})",
            worst.file
        ));
    }
    let origin = c - 0.5 * du - 0.5 * dv;
    Ok(IlfPlane {
        name: sidecar.name.clone(),
        origin: origin.as_vec3().to_array(),
        u_edge: u_edge.as_vec3().to_array(),
        v_edge: v_edge.as_vec3().to_array(),
        n_u,
        n_v,
        rotation,
        images: Files::List(ordered.iter().map(|i| i.file.clone()).collect()),
        image: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use sslf_io::sidecar::EffectsRecord;

    /// A sidecar of a 3 × 2 plane with the given positions per cell (listed out of order).
    fn sidecar(position: impl Fn(u32, u32) -> [f32; 3]) -> Sidecar {
        let images = [(2, 1), (0, 0), (1, 0), (2, 0), (0, 1), (1, 1)]
            .into_iter()
            .map(|(a, b)| ImageRecord {
                file: format!("p_{a:02}_{b:02}.exr"),
                position: position(a, b),
                rotation: [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
                group: None,
                index: Some(b * 3 + a),
                grid: Some([a, b]),
                exposure_time: None,
                source: None,
                component: None,
                noise_rms: 0.0,
                mean: [0.0; 3],
            })
            .collect();
        Sidecar {
            format: "sslf-capture-sidecar".into(),
            version: 1,
            kind: OutputKind::IlfPlane,
            name: "wall".into(),
            scene: "s.json".into(),
            units: "m".into(),
            seed: 0,
            spp: 1,
            effects: EffectsRecord::default(),
            projection: ImageProjection::Probe(sslf_model::Projection::LatLong),
            width: 8,
            height: 4,
            missing_cone: 0.0,
            images,
            response: None,
            slab: None,
            camera: None,
            objects: Vec::new(),
        }
    }

    /// The simulator's rule for a plane at origin (0.5, 1, 0.2) with edges (3, 0, 0.3) and
    /// (0, 0, 1.4).
    fn on_plane(a: u32, b: u32) -> [f32; 3] {
        let (o, u, v) = (
            Vec3::new(0.5, 1.0, 0.2),
            Vec3::new(3.0, 0.0, 0.3),
            Vec3::new(0.0, 0.0, 1.4),
        );
        (o + (a as f32 + 0.5) / 3.0 * u + (b as f32 + 0.5) / 2.0 * v).to_array()
    }

    #[test]
    fn the_plane_comes_back_from_its_probes() {
        let plane = fit_plane(&sidecar(on_plane)).unwrap();
        assert_eq!((plane.n_u, plane.n_v), (3, 2));
        let close = |x: [f32; 3], y: [f32; 3]| x.iter().zip(&y).all(|(a, b)| (a - b).abs() < 1e-5);
        assert!(close(plane.origin, [0.5, 1.0, 0.2]), "{:?}", plane.origin);
        assert!(close(plane.u_edge, [3.0, 0.0, 0.3]), "{:?}", plane.u_edge);
        assert!(close(plane.v_edge, [0.0, 0.0, 1.4]), "{:?}", plane.v_edge);
        assert_eq!(plane.rotation[1], -1.0);
        let Files::List(files) = &plane.images else {
            panic!("{:?}", plane.images)
        };
        assert_eq!(files[4], "p_01_01.exr");
    }

    #[test]
    fn probes_off_the_grid_or_missing_or_turned_are_refused_naming_them() {
        let off = sidecar(|a, b| {
            let mut p = on_plane(a, b);
            if (a, b) == (1, 1) {
                p[1] += 0.01;
            }
            p
        });
        let e = fit_plane(&off).unwrap_err();
        assert!(
            e.contains("p_01_01.exr") && e.contains("off the 3 × 2 grid"),
            "{e}"
        );
        let mut missing = sidecar(on_plane);
        missing.images.pop();
        let e = fit_plane(&missing).unwrap_err();
        assert!(e.contains("5 images on a grid of 3 × 2"), "{e}");
        let mut twice = sidecar(on_plane);
        twice.images[0].grid = Some([0, 0]);
        assert!(fit_plane(&twice).is_err());
        let mut turned = sidecar(on_plane);
        turned.images[3].rotation = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let e = fit_plane(&turned).unwrap_err();
        assert!(e.contains("p_02_00.exr is rotated"), "{e}");
    }
}
