//! Deterministic synthetic light fields for tests, fuzzing seeds, frozen samples and benchmarks.
//!
//! The numbers have the shape of real data (smooth HDR panoramas with a sun far above f16's
//! range and low-order noise, unit directions, CSR tables of varying size) but no physical
//! meaning; real captures come from the simulator and converters.

use std::io::Write;

use crate::error::Result;
use crate::schema::kdtree::KdTreeData;
use crate::schema::mesh::{FLAG_LIGHT_SOURCE, MeshData};
use crate::schema::metadata::Metadata;
use crate::schema::probes::ProbeRecord;
use crate::schema::tables::{TableData, TablesData};
use crate::writer::ContainerWriter;

/// Sizes of a synthetic light field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Spec {
    /// Number of probes.
    pub probes: usize,
    /// Probe image width (lat-long, so height is half of it).
    pub width: u32,
    /// Mesh grid cells per side (the mesh is a floor of 2 × cells² triangles).
    pub cells: u32,
    /// Number of vertices with a radiance table.
    pub tables: usize,
    /// How many of the last probes are two-plane (projection 5, since 1.1) instead of lat-long.
    pub two_plane_probes: usize,
}

impl Spec {
    /// A file of a few kilobytes: every section present.
    pub const TINY: Spec = Spec {
        probes: 3,
        width: 8,
        cells: 2,
        tables: 4,
        two_plane_probes: 0,
    };

    /// [`Spec::TINY`] with its last probe two-plane ([`TINY_WINDOW`]).
    pub const TINY_TWO_PLANE: Spec = Spec {
        two_plane_probes: 1,
        ..Spec::TINY
    };
}

/// The window of the synthetic two-plane probes: 1 ahead (+X), 1 wide, ½ high, centred.
pub const TINY_WINDOW: [f32; 9] = [1.0, 0.5, -0.25, 0.0, -1.0, 0.0, 0.0, 0.0, 0.5];

/// A 64-bit mix (SplitMix64's finalizer): deterministic noise from an index.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform in [0, 1) from an index.
fn unit(z: u64) -> f32 {
    (mix(z) >> 40) as f32 / (1u64 << 24) as f32
}

/// Probe `i`'s record.
pub fn probe_record(spec: &Spec, i: usize) -> ProbeRecord {
    let t = i as f32 / spec.probes.max(1) as f32;
    let two_plane = i + spec.two_plane_probes >= spec.probes;
    ProbeRecord {
        position: [0.5 + 2.0 * t, 1.0 + 0.25 * (i % 3) as f32, 1.2],
        rotation: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        projection: if two_plane { 5 } else { 3 },
        width: spec.width,
        height: spec.width / 2,
        scale: 1.0,
        missing_cone: if i % 2 == 1 { 0.3 } else { 0.0 },
        window: if two_plane { TINY_WINDOW } else { [0.0; 9] },
    }
}

/// Probe `i`'s lat-long image: a sky gradient, a wall band, a sun of radiance 5e4 × (1 + i/10)
/// (beyond f16's 65504 from i = 4) and multiplicative noise of ±1 %.
pub fn probe_image(spec: &Spec, i: usize) -> Vec<[f32; 3]> {
    let (w, h) = (spec.width as usize, (spec.width / 2) as usize);
    let sun = (w / 3 + i % w.max(1), h / 4);
    let mut px = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let v = y as f32 / h as f32;
            let base = if v < 0.5 {
                [0.4 + 0.6 * v, 0.6 + 0.5 * v, 1.2 - 0.4 * v]
            } else {
                [0.25, 0.2, 0.15 + 0.05 * (x as f32 / w as f32)]
            };
            let n = 1.0 + 0.02 * (unit(((i * w * h + y * w + x) as u64) << 1) - 0.5);
            let mut c = base.map(|b| b * n);
            let (dx, dy) = (x.abs_diff(sun.0), y.abs_diff(sun.1));
            if dx <= 1 && dy <= 1 {
                let s = 5.0e4 * (1.0 + i as f32 / 10.0);
                c = [s, 0.95 * s, 0.9 * s];
            }
            px.push(c);
        }
    }
    px
}

/// The floor mesh: a `cells × cells` grid of 4 m × 4 m, every other triangle of the first row
/// flagged as a light source.
pub fn mesh(spec: &Spec) -> MeshData {
    let n = spec.cells + 1;
    let mut positions = Vec::new();
    for y in 0..n {
        for x in 0..n {
            positions.push([
                4.0 * x as f32 / spec.cells as f32,
                4.0 * y as f32 / spec.cells as f32,
                0.0,
            ]);
        }
    }
    let mut triangles = Vec::new();
    for y in 0..spec.cells {
        for x in 0..spec.cells {
            let a = y * n + x;
            triangles.push([a, a + 1, a + n + 1]);
            triangles.push([a, a + n + 1, a + n]);
        }
    }
    let triangle_flags = (0..triangles.len())
        .map(|t| {
            if t < 2 * spec.cells as usize && t % 2 == 0 {
                FLAG_LIGHT_SOURCE
            } else {
                0
            }
        })
        .collect();
    MeshData {
        normals: vec![[0.0, 0.0, 1.0]; positions.len()],
        albedo: Some(
            (0..positions.len())
                .map(|v| [0.5, 0.45 + 0.01 * (v % 5) as f32, 0.4])
                .collect(),
        ),
        positions,
        triangles,
        triangle_flags,
    }
}

/// Radiance tables for the first `spec.tables` vertices: table `k` has `3 + k % 7` samples on a
/// ring around +Z, fanned into triangles about the first sample.
pub fn tables(spec: &Spec) -> TablesData {
    let nv = ((spec.cells + 1) * (spec.cells + 1)) as usize;
    let tables = (0..spec.tables.min(nv))
        .map(|k| {
            let ns = 3 + k % 7;
            let mut t = TableData {
                vertex: k as u32,
                axis: [0.0, 0.0, 1.0],
                ..TableData::default()
            };
            for s in 0..ns {
                let theta = 0.2 + 1.2 * s as f32 / ns as f32;
                let phi = 2.0 * std::f32::consts::PI * s as f32 / ns as f32;
                let (st, ct) = theta.sin_cos();
                t.directions.push([st * phi.cos(), st * phi.sin(), ct]);
                let r = theta / std::f32::consts::PI;
                t.coords.push([r * phi.cos(), r * phi.sin()]);
                let l = 100.0 * (1.0 + unit((k * 64 + s) as u64));
                t.radiance.push([l, 0.9 * l, 0.8 * l]);
            }
            t.triangles = (1..ns as u32 - 1).map(|s| [0, s, s + 1]).collect();
            t
        })
        .collect();
    TablesData { tables }
}

/// A kd-tree that satisfies the layout rules without being balanced on every axis: slots sorted
/// by x with every split on x (a median of a sorted range always separates it).
pub fn kdtree(positions: &[[f32; 3]]) -> KdTreeData {
    let mut index: Vec<u32> = (0..positions.len() as u32).collect();
    index.sort_by(|&a, &b| {
        positions[a as usize][0]
            .total_cmp(&positions[b as usize][0])
            .then(a.cmp(&b))
    });
    KdTreeData {
        positions: index.iter().map(|&i| positions[i as usize]).collect(),
        axes: vec![0; index.len()],
        index,
    }
}

/// The metadata of synthetic files.
pub fn metadata() -> Metadata {
    let mut m = Metadata::default();
    m.provenance.converter = "sslf-container synthetic".into();
    m.provenance.converter_version = env!("CARGO_PKG_VERSION").into();
    m.user.insert("purpose".into(), "test data".into());
    m
}

/// Writes a whole synthetic light field, streaming the probes.
pub fn write<W: Write>(w: &mut ContainerWriter<W>, spec: &Spec) -> Result<()> {
    write_altered(w, spec, |_, _| {}, |_| {})
}

/// [`write()`] with probe records and tables changed by `record` (given the probe number) and
/// `tables` before they are written: files that break the value rules of spec §6 for tests
/// (the writers check little; the kd-tree, whose writer refuses a non-finite position, gets
/// the records' unchanged positions).
pub fn write_altered<W: Write>(
    w: &mut ContainerWriter<W>,
    spec: &Spec,
    record: impl Fn(usize, &mut ProbeRecord),
    alter_tables: impl Fn(&mut TablesData),
) -> Result<()> {
    let half = w.options().half_radiance;
    mesh(spec).write(w)?;
    let mut t = tables(spec);
    alter_tables(&mut t);
    t.write(w, half)?;
    let mut probes = w.begin_probes(half)?;
    let mut positions = Vec::with_capacity(spec.probes);
    for i in 0..spec.probes {
        let mut r = probe_record(spec, i);
        positions.push(r.position);
        record(i, &mut r);
        probes.push(r, &probe_image(spec, i))?;
    }
    let w = probes.finish()?;
    kdtree(&positions).write(w)?;
    metadata().write(w)
}

/// A synthetic light field as the bytes of a file.
pub fn to_vec(spec: &Spec, options: crate::WriteOptions) -> Result<Vec<u8>> {
    let mut w = ContainerWriter::new(Vec::new(), options, "<memory>")?;
    write(&mut w, spec)?;
    w.finish()
}
