//! The plane geometry a table interpolates with: barycentric coordinates, segments, the
//! Delaunay triangulation of the disk coordinates, collinear samples and the hull.

use glam::DVec2;
use spade::{DelaunayTriangulation, Point2, Triangulation};

use super::{COLLINEAR_TOLERANCE, MERGE_DISTANCE, Shape, Vtx};
use crate::error::ModelError;

pub(super) fn c64(c: [f32; 2]) -> DVec2 {
    DVec2::new(c[0] as f64, c[1] as f64)
}

/// Barycentric weights of `p` in triangle (a, b, c), `None` for a degenerate triangle.
pub(super) fn barycentric(p: DVec2, a: DVec2, b: DVec2, c: DVec2) -> Option<[f64; 3]> {
    let det = (b - a).perp_dot(c - a);
    let scale = (b - a).length_squared().max((c - a).length_squared());
    if det.abs() <= 1e-12 * scale || det == 0.0 {
        return None;
    }
    let wb = (p - a).perp_dot(c - a) / det;
    let wc = (b - a).perp_dot(p - a) / det;
    Some([1.0 - wb - wc, wb, wc])
}

/// Closest point of segment [a, b] to p: (squared distance, parameter in [0, 1]).
pub(super) fn closest_on_segment(p: DVec2, a: DVec2, b: DVec2) -> (f64, f64) {
    let ab = b - a;
    let l2 = ab.length_squared();
    let s = if l2 > 0.0 {
        ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((a + ab * s - p).length_squared(), s)
}

pub(super) fn mix(a: [f32; 3], b: [f32; 3], s: f64) -> [f32; 3] {
    let s = s.clamp(0.0, 1.0);
    std::array::from_fn(|k| ((1.0 - s) * a[k] as f64 + s * b[k] as f64) as f32)
}

/// Spade Delaunay triangles over `coords` (CCW), or none when the samples are (nearly)
/// collinear or fewer than three.
pub(super) fn triangulate(coords: &[[f32; 2]]) -> Result<Vec<[u32; 3]>, ModelError> {
    if coords.len() < 3 || nearly_collinear(coords) {
        return Ok(Vec::new());
    }
    let verts: Vec<Vtx> = coords
        .iter()
        .enumerate()
        .map(|(i, c)| Vtx {
            p: Point2::new(c[0] as f64, c[1] as f64),
            idx: i as u32,
        })
        .collect();
    let tri = DelaunayTriangulation::<Vtx>::bulk_load(verts)
        .map_err(|e| ModelError::Triangulation(format!("{e:?}")))?;
    Ok(tri
        .inner_faces()
        .map(|f| f.vertices().map(|v| v.data().idx))
        .collect())
}

/// The two extreme samples of the coordinates' spread: `a` farthest from sample 0, `b`
/// farthest from `a`.
pub(super) fn extremes(coords: &[[f32; 2]]) -> (usize, usize) {
    let far = |from: usize| {
        let o = c64(coords[from]);
        (0..coords.len())
            .max_by(|&i, &j| {
                (c64(coords[i]) - o)
                    .length_squared()
                    .total_cmp(&(c64(coords[j]) - o).length_squared())
            })
            .unwrap_or(from)
    };
    let a = far(0);
    (a, far(a))
}

pub(super) fn nearly_collinear(coords: &[[f32; 2]]) -> bool {
    let (a, b) = extremes(coords);
    let (pa, pb) = (c64(coords[a]), c64(coords[b]));
    let len = (pb - pa).length();
    if len == 0.0 {
        return true;
    }
    let u = (pb - pa) / len;
    let tol = COLLINEAR_TOLERANCE as f64 * len + MERGE_DISTANCE as f64;
    coords
        .iter()
        .all(|c| (c64(*c) - pa).perp_dot(u).abs() <= tol)
}

pub(super) fn line_shape(coords: &[[f32; 2]]) -> Shape {
    let (a, b) = extremes(coords);
    let (pa, pb) = (c64(coords[a]), c64(coords[b]));
    let dir = (pb - pa).try_normalize().unwrap_or(DVec2::X);
    let mut order: Vec<u32> = (0..coords.len() as u32).collect();
    let param = |i: u32| (c64(coords[i as usize]) - pa).dot(dir);
    order.sort_by(|&i, &j| param(i).total_cmp(&param(j)));
    let params = order.iter().map(|&i| param(i)).collect();
    Shape::Line {
        origin: pa,
        dir,
        order,
        params,
    }
}

/// Edges used by exactly one triangle: the hull boundary of a triangulated (convex) region.
pub(super) fn hull_edges(triangles: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let mut edges: Vec<([u32; 2], bool)> = Vec::with_capacity(triangles.len() * 3);
    for t in triangles {
        for k in 0..3 {
            let (i, j) = (t[k], t[(k + 1) % 3]);
            edges.push(([i.min(j), i.max(j)], true));
        }
    }
    edges.sort_unstable_by_key(|e| e.0);
    let mut hull = Vec::new();
    let mut k = 0;
    while k < edges.len() {
        let mut n = 1;
        while k + n < edges.len() && edges[k + n].0 == edges[k].0 {
            n += 1;
        }
        if n == 1 {
            hull.push(edges[k].0);
        }
        k += n;
    }
    hull
}
