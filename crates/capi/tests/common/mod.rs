//! A small light field for the C ABI's tests and bench: a 2 m room, open on one side (sky) or
//! closed (no distant-light map to solve: the quick case under valgrind), a pillar inside (so probes must be tested for visibility), a ceiling light with its three
//! vertex tables, and probes rendered by one ray per pixel from the mesh itself. Written in a
//! few milliseconds; its metadata asks for k = 3 and d = 1.2.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use glam::Vec3;
use sslf_container::{Metadata, Reconstruction, WriteOptions};
use sslf_field::{LightFieldWriter, ProbeInfo};
use sslf_model::projection::Projection;
use sslf_model::{HdrImage, Mesh, Pose, RadianceTable, RayCaster};

/// The k and d the container asks for.
pub const K: u32 = 3;
/// The d the container asks for.
pub const D: f32 = 1.2;

/// Axis-aligned box `lo..hi` as 12 triangles facing inwards (`inward`) or outwards, leaving
/// out the faces whose index is in `skip` (0/1: x = lo/hi, 2/3: y, 4/5: z).
fn boxed(mesh: &mut Mesh, lo: Vec3, hi: Vec3, inward: bool, skip: &[usize]) {
    let base = mesh.positions.len() as u32;
    for k in 0..8u32 {
        let pick = |bit: u32, a: f32, b: f32| if k & bit != 0 { b } else { a };
        mesh.positions.push(Vec3::new(
            pick(1, lo.x, hi.x),
            pick(2, lo.y, hi.y),
            pick(4, lo.z, hi.z),
        ));
    }
    let quads = [
        [0, 2, 6, 4],
        [1, 3, 7, 5],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [0, 1, 3, 2],
        [4, 5, 7, 6],
    ];
    let centre = (lo + hi) * 0.5;
    for (f, q) in quads.iter().enumerate() {
        if skip.contains(&f) {
            continue;
        }
        for t in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
            let [a, b, c] = t.map(|v: u32| mesh.positions[(base + v) as usize]);
            let towards_centre = (b - a).cross(c - a).dot(centre - a) > 0.0;
            let t = if towards_centre == inward {
                t
            } else {
                [t[0], t[2], t[1]]
            };
            mesh.triangles.push(t.map(|v| v + base));
        }
    }
}

/// The room's mesh (its +x wall left out if `open`) and the index of its light-source
/// triangle.
pub fn room(open: bool) -> (Mesh, usize) {
    let mut mesh = Mesh {
        positions: vec![],
        normals: vec![],
        triangles: vec![],
    };
    let skip: &[usize] = if open { &[1] } else { &[] };
    boxed(&mut mesh, Vec3::ZERO, Vec3::splat(2.0), true, skip);
    // A pillar.
    boxed(
        &mut mesh,
        Vec3::new(0.9, 0.8, 0.0),
        Vec3::new(1.2, 1.1, 1.3),
        false,
        &[4],
    );
    // A small lamp under the ceiling: one triangle facing down.
    let base = mesh.positions.len() as u32;
    mesh.positions.extend([
        Vec3::new(0.6, 0.6, 1.95),
        Vec3::new(0.6, 1.0, 1.95),
        Vec3::new(1.0, 0.6, 1.95),
    ]);
    let light = mesh.triangles.len();
    mesh.triangles.push([base, base + 1, base + 2]);
    let [a, b, c] = mesh.triangle_positions(light as u32).unwrap();
    assert!((b - a).cross(c - a).z < 0.0, "the lamp faces down");
    mesh.compute_vertex_normals();
    (mesh, light)
}

/// The radiance the lamp sends in direction `d` (brighter straight down), per vertex `v`.
fn lamp(v: usize, d: Vec3) -> [f32; 3] {
    let down = (-d.z).max(0.0);
    let s = 10.0 + 6.0 * down + v as f32;
    [s, 0.9 * s, 0.7 * s + d.x]
}

/// What a probe sees along `d` from `p`: sky, the lamp's front, or a surface coloured by
/// where it is.
fn seen(caster: &RayCaster, light: usize, p: Vec3, d: Vec3) -> [f32; 3] {
    match caster.closest_hit(p, d, f32::INFINITY) {
        None => [1.5 + 0.5 * d.z, 2.0, 3.0 - d.y],
        Some(h) if h.triangle as usize == light && h.geometric_normal.dot(d) < 0.0 => lamp(0, -d),
        Some(h) => {
            let q = h.point;
            [
                0.2 + 0.1 * q.x,
                0.25 + 0.05 * (3.0 * q.y).sin(),
                0.2 + 0.08 * q.z,
            ]
        }
    }
}

/// The probes' positions.
pub const PROBES: [[f32; 3]; 6] = [
    [0.4, 0.4, 1.0],
    [1.6, 0.4, 0.8],
    [0.4, 1.6, 1.4],
    [1.6, 1.6, 1.0],
    [1.0, 0.3, 1.6],
    [1.5, 1.0, 0.5],
];

/// The probe that looks through a window (two-plane, conventions.md §4 code 5): so the C
/// program reads a window that is not zeros.
pub const TWO_PLANE_PROBE: usize = 4;

/// Probe `n`'s projection: lat-long, except [`TWO_PLANE_PROBE`], which looks up and towards −x
/// through a 1.2 × 0.8 window 0.3 m away (the lamp and the ceiling in view).
fn probe_projection(n: usize) -> Projection {
    if n != TWO_PLANE_PROBE {
        return Projection::LatLong;
    }
    let w = sslf_model::projection::Window::new(
        Vec3::new(-0.6, -0.4, 0.3),
        Vec3::new(1.2, 0.0, 0.0),
        Vec3::new(0.0, 0.8, 0.0),
    )
    .unwrap();
    Projection::TwoPlane(w)
}

/// Writes the light field to `dir/open.sslf` or `dir/closed.sslf`.
pub fn write(dir: &Path, open: bool) -> PathBuf {
    let (mesh, light) = room(open);
    let mut flags = vec![false; mesh.triangles.len()];
    flags[light] = true;
    let dirs: Vec<Vec3> = (0..24)
        .map(|i| {
            let (t, p) = (0.1 + 1.3 * (i % 6) as f32 / 6.0, i as f32 * 1.7);
            Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), -t.cos())
        })
        .collect();
    let tri = mesh.triangles[light];
    let tables: Vec<RadianceTable> = (0..3)
        .map(|v| {
            let rad: Vec<[f32; 3]> = dirs.iter().map(|&d| lamp(v, d)).collect();
            RadianceTable::build(&dirs, &rad, Vec3::NEG_Z).unwrap()
        })
        .collect();
    let path = dir.join(if open { "open.sslf" } else { "closed.sslf" });
    let mut w = LightFieldWriter::create(&path, WriteOptions::default()).unwrap();
    w.write_mesh(&mesh, &flags, None).unwrap();
    w.write_tables(&[
        (tri[0], &tables[0]),
        (tri[1], &tables[1]),
        (tri[2], &tables[2]),
    ])
    .unwrap();
    let caster = RayCaster::new(&mesh.positions, &mesh.triangles);
    let (width, height) = (32, 16);
    let mut s = w.begin_probes().unwrap();
    for (n, p) in PROBES.into_iter().enumerate() {
        let pos = Vec3::from_array(p);
        let projection = probe_projection(n);
        let mut img = HdrImage::new(width, height);
        for j in 0..height {
            for i in 0..width {
                let d = projection.pixel_dir(i, j, width, height).unwrap();
                img.set(i, j, seen(&caster, light, pos, d));
            }
        }
        let info = ProbeInfo {
            pose: Pose::at(pos),
            projection,
            width,
            height,
            missing_cone: 0.0,
        };
        s.push(&info, &img).unwrap();
    }
    s.finish().unwrap();
    let metadata = Metadata {
        reconstruction: Reconstruction {
            idw_k: Some(K),
            idw_max_distance: Some(D),
        },
        ..Metadata::default()
    };
    w.commit(&metadata).unwrap();
    path
}

/// A deterministic stream of numbers in [0, 1).
pub struct Lcg(pub u64);

impl Lcg {
    /// The next number.
    pub fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }

    /// A point inside the room, off the pillar.
    pub fn point(&mut self) -> [f32; 3] {
        loop {
            let p = [
                0.1 + 1.8 * self.next(),
                0.1 + 1.8 * self.next(),
                0.1 + 1.8 * self.next(),
            ];
            let in_pillar = (0.85..1.25).contains(&p[0]) && (0.75..1.15).contains(&p[1]);
            if !in_pillar || p[2] > 1.35 {
                return p;
            }
        }
    }

    /// A unit direction.
    pub fn dir(&mut self) -> [f32; 3] {
        let z = 2.0 * self.next() - 1.0;
        let phi = std::f32::consts::TAU * self.next();
        let r = (1.0 - z * z).max(0.0).sqrt();
        [r * phi.cos(), r * phi.sin(), z]
    }

    /// Barycentric weights inside a triangle.
    pub fn weights(&mut self) -> [f32; 3] {
        let (a, b) = (self.next(), self.next());
        let (a, b) = if a + b > 1.0 {
            (1.0 - a, 1.0 - b)
        } else {
            (a, b)
        };
        [1.0 - a - b, a, b]
    }
}
