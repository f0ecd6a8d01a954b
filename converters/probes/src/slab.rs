//! Light slabs in (Levoy–Hanrahan, issue 12): a folder of per-(u, v) camera images described
//! by its `sidecar.json` (kind `light-slab` with its `slab` geometry, format-spec/sidecar.md,
//! as the simulator writes `slabs/<name>/`) becomes a capture manifest with one
//! [`LightSlab`] — the schema users write by hand too — and is converted like any capture
//! ([`crate::pipeline::convert_manifest`]). Each camera is a two-plane probe
//! (conventions.md §4, code 5).
//!
//! The images must be the complete grid, each cell once (`grid`), at the position the slab's
//! uv plane gives it (the cell centre, within [`GRID_TOLERANCE`]
//! of the plane's extent).

use std::path::Path;

use glam::Vec3;
use sslf_io::sidecar::{ImageProjection, OutputKind, Sidecar};

use crate::ConvertError;
use crate::ilf::{GRID_TOLERANCE, read_sidecar, set_manifest};
use crate::manifest::{Files, ImageFormat, LightSlab, Manifest};

/// The capture manifest of the light slab whose sidecar is `sidecar_path`, with the scene
/// mesh `mesh` (up axis `up`) and the images' `radiance_units`, and its bytes. Image paths
/// stay relative to the sidecar's folder, so convert it with `sidecar_path` as the manifest
/// path.
pub fn slab_manifest(
    sidecar_path: &Path,
    mesh: &Path,
    up: Option<sslf_io::mesh::UpAxis>,
    radiance_units: &str,
) -> Result<(Manifest, Vec<u8>), ConvertError> {
    let sidecar = read_sidecar(sidecar_path, OutputKind::LightSlab)?;
    let bad = |message: String| ConvertError::Manifest {
        path: sidecar_path.to_path_buf(),
        message,
    };
    if sidecar.projection != ImageProjection::LightSlab {
        return Err(bad(format!(
            "projection {} is not a light slab's",
            sidecar.projection.name()
        )));
    }
    let slab = slab_of(&sidecar).map_err(bad)?;
    // The schema's default image format; every probe here is a slab camera with its own.
    let image = ImageFormat {
        projection: sslf_model::Projection::LatLong,
        width: sidecar.width,
        height: sidecar.height,
        missing_cone_deg: 0.0,
    };
    set_manifest(
        sidecar_path,
        &sidecar.units,
        mesh,
        up,
        radiance_units,
        image,
        |m| m.slabs = vec![slab],
    )
}

/// The slab of a sidecar's `slab` record and images, its files in grid order; an error says
/// which image breaks which rule.
pub fn slab_of(sidecar: &Sidecar) -> Result<LightSlab, String> {
    let Some(r) = sidecar.slab else {
        return Err("a light slab's sidecar has no \"slab\" geometry".into());
    };
    let [n_u, n_v] = r.n;
    let cells = u64::from(n_u) * u64::from(n_v);
    if cells == 0 || cells != sidecar.images.len() as u64 {
        return Err(format!(
            "{} images for a {n_u} × {n_v} slab",
            sidecar.images.len()
        ));
    }
    let v3 = Vec3::from_array;
    let (uo, uu, uv) = (v3(r.uv_origin), v3(r.uv_u), v3(r.uv_v));
    let extent = uu.length() + uv.length();
    let mut files = vec![None; cells as usize];
    for image in &sidecar.images {
        let Some([a, b]) = image.grid.filter(|[a, b]| *a < n_u && *b < n_v) else {
            return Err(format!(
                "image {}: no grid cell within {n_u} × {n_v}",
                image.file
            ));
        };
        let k = (b * n_u + a) as usize;
        if files[k].replace(image.file.clone()).is_some() {
            return Err(format!("image {}: cell ({a}, {b}) given twice", image.file));
        }
        let want = sslf_model::pose::grid_cell_centre(uo, uu, uv, r.n, [a, b]);
        let off = (v3(image.position) - want).length();
        if off.is_nan() || f64::from(off) > GRID_TOLERANCE * f64::from(extent) {
            return Err(format!(
                "image {}: at {:?}, {off} from its cell ({a}, {b})'s centre {want}",
                image.file, image.position
            ));
        }
    }
    Ok(LightSlab {
        name: sidecar.name.clone(),
        uv_origin: r.uv_origin,
        uv_u: r.uv_u,
        uv_v: r.uv_v,
        n_u,
        n_v,
        st_origin: r.st_origin,
        st_s: r.st_s,
        st_t: r.st_t,
        st_at_infinity: false,
        width: sidecar.width,
        height: sidecar.height,
        images: Files::List(files.into_iter().map(Option::unwrap_or_default).collect()),
    })
}
