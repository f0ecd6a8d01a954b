//! Angular radiance tables (Sec. 3.1.3; conventions.md §5, `azimuthal-equidistant-v1`).
//!
//! A table holds one vertex's samples (direction leaving the vertex, RGB radiance). The
//! directions are mapped to the unit disk by the angular map of Eq. 1 centred on the table's
//! axis, triangulated there with spade's Delaunay triangulation, and interpolated
//! barycentrically inside the triangles, by the nearest hull edge outside, and along a line
//! when the samples are collinear.
//!
//! Point location runs over the *stored* triangles (a uniform grid of triangle lists over the
//! disk) rather than spade's own, because a table rebuilt from its plain-data form
//! ([`TableArrays`]) has triangles but no spade triangulation, and re-triangulating would defeat
//! storing them.

use glam::{DVec2, Vec2, Vec3};
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};

use crate::error::ModelError;

/// The parameterization name stored with tables (conventions.md §5).
pub const PARAMETERIZATION: &str = "azimuthal-equidistant-v1";

/// Samples whose disk coordinates are closer than this (disk units; the disk's radius is π
/// radians, so ≈ 3e-6 rad) are merged into one by averaging. It is ~16 `f32` ulps at the rim:
/// closer samples would give slivers whose barycentric weights are mostly rounding.
pub const MERGE_DISTANCE: f32 = 1e-6;

/// Samples whose distance from their best line is below this fraction of the line's length
/// (plus [`MERGE_DISTANCE`]) are treated as collinear: the line rule replaces triangles.
pub const COLLINEAR_TOLERANCE: f32 = 1e-5;

/// The orthonormal frame of a table's axis (Duff et al., JCGT 2017), computed in `f32` exactly
/// as conventions.md §5 writes it, and the disk map built on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisFrame {
    /// The unit axis `a` (disk centre).
    pub axis: Vec3,
    /// First tangent `t` (disk +x).
    pub t: Vec3,
    /// Second tangent `bt` (disk +y).
    pub bt: Vec3,
}

impl AxisFrame {
    /// The frame of `axis`; an error for a zero or non-finite axis.
    ///
    /// An axis already unit to within a few ulps (a stored one) is used exactly as given, so a
    /// table rebuilt from its stored axis maps directions bit-identically; others are
    /// normalized first.
    pub fn new(axis: Vec3) -> Result<Self, ModelError> {
        if !axis.is_finite() {
            return Err(ModelError::NonFinite {
                what: "table axis",
                index: 0,
            });
        }
        let a = if (axis.length_squared() - 1.0).abs() <= 4.0 * f32::EPSILON {
            axis
        } else {
            axis.try_normalize().ok_or(ModelError::InvalidArgument {
                what: "table axis",
                reason: "zero vector".into(),
            })?
        };
        let s = if a.z >= 0.0 { 1.0f32 } else { -1.0 };
        let c = -1.0 / (s + a.z);
        let b = a.x * a.y * c;
        let t = Vec3::new(1.0 + s * a.x * a.x * c, s * b, -s * a.x);
        let bt = Vec3::new(b, s + a.y * a.y * c, -a.y);
        Ok(AxisFrame { axis: a, t, bt })
    }

    /// Disk coordinates `(θ/π)(cos φ, sin φ)` of a unit direction (§5 step 2).
    ///
    /// `θ = atan2(|(ω·t, ω·bt)|, ω·a)` (accurate near the axis, where `acos` of a dot product
    /// resolves only ~3e-4 rad in `f32`), `φ = atan2(ω·bt, ω·t)`. Non-unit input is normalized;
    /// a zero or non-finite direction maps to the centre (documented fallback).
    pub fn to_disk(&self, w: Vec3) -> Vec2 {
        let Some(w) = w.try_normalize() else {
            return Vec2::ZERO;
        };
        let (x, y) = (w.dot(self.t), w.dot(self.bt));
        let h = x.hypot(y);
        let r = h.atan2(w.dot(self.axis)) / std::f32::consts::PI;
        // (cos φ, sin φ) of φ = atan2(ω·bt, ω·t), without the atan2 and sin_cos round trip
        // (equal up to rounding); φ = atan2(0, 0) = 0 on the axis and at −a.
        if h == 0.0 {
            return Vec2::new(r, 0.0);
        }
        Vec2::new(r * (x / h), r * (y / h))
    }

    /// The unit direction of disk coordinates (the inverse map of §5).
    pub fn from_disk(&self, c: Vec2) -> Vec3 {
        let rho = c.length();
        if rho == 0.0 || !rho.is_finite() {
            return self.axis;
        }
        let (s, co) = (std::f32::consts::PI * rho).sin_cos();
        (co * self.axis + s * (c.x / rho * self.t + c.y / rho * self.bt)).normalize_or(self.axis)
    }
}

/// The plain-data form of a table, for storing and rebuilding without re-triangulating.
///
/// `coords[i]`, `directions[i]` and `radiance[i]` describe sample `i`; `triangles` index into
/// them (counter-clockwise in the disk); `axis` is the unit axis.
#[derive(Clone, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct TableArrays {
    /// Disk coordinates the table was triangulated with.
    pub coords: Vec<[f32; 2]>,
    /// Unit sample directions (world frame, leaving the vertex).
    pub directions: Vec<[f32; 3]>,
    /// Linear RGB radiance per sample (finite, non-negative).
    pub radiance: Vec<[f32; 3]>,
    /// Delaunay triangles over `coords`.
    pub triangles: Vec<[u32; 3]>,
    /// The table's unit axis.
    pub axis: [f32; 3],
}

/// How a table interpolates.
#[derive(Clone, Debug, PartialEq)]
enum Shape {
    /// One sample: constant.
    Single,
    /// Samples on one line: `order` sorts them by `param` along `origin + s·dir`.
    Line {
        origin: DVec2,
        dir: DVec2,
        order: Vec<u32>,
        params: Vec<f64>,
    },
    /// A triangulation with a point-location grid and the hull's boundary edges.
    Mesh { grid: Grid, hull: Vec<[u32; 2]> },
}

/// Uniform grid of triangle lists over the coordinates' bounding box.
#[derive(Clone, Debug, PartialEq)]
struct Grid {
    lo: DVec2,
    inv_cell: DVec2,
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    items: Vec<u32>,
}

/// A radiance table ready for queries.
#[derive(Clone, Debug, PartialEq)]
pub struct RadianceTable {
    data: TableArrays,
    frame: AxisFrame,
    shape: Shape,
}

/// Spade vertex carrying its sample index.
#[derive(Clone, Copy, Debug)]
struct Vtx {
    p: Point2<f64>,
    idx: u32,
}

impl HasPosition for Vtx {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.p
    }
}

/// The normalized mean of sample directions, the axis conventions.md §5 suggests when no
/// vertex normal is at hand; +Z when the mean vanishes (or there are no finite directions).
pub fn mean_axis(directions: &[Vec3]) -> Vec3 {
    let s: Vec3 = directions
        .iter()
        .filter(|d| d.is_finite())
        .filter_map(|d| d.try_normalize())
        .sum();
    s.try_normalize().unwrap_or(Vec3::Z)
}

fn c64(c: [f32; 2]) -> DVec2 {
    DVec2::new(c[0] as f64, c[1] as f64)
}

/// Barycentric weights of `p` in triangle (a, b, c), `None` for a degenerate triangle.
fn barycentric(p: DVec2, a: DVec2, b: DVec2, c: DVec2) -> Option<[f64; 3]> {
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
fn closest_on_segment(p: DVec2, a: DVec2, b: DVec2) -> (f64, f64) {
    let ab = b - a;
    let l2 = ab.length_squared();
    let s = if l2 > 0.0 {
        ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((a + ab * s - p).length_squared(), s)
}

fn mix(a: [f32; 3], b: [f32; 3], s: f64) -> [f32; 3] {
    let s = s.clamp(0.0, 1.0);
    std::array::from_fn(|k| ((1.0 - s) * a[k] as f64 + s * b[k] as f64) as f32)
}

impl RadianceTable {
    /// Builds a table from sample directions (leaving the vertex, any length) and their RGB
    /// radiance, around `axis` (the vertex normal, or [`mean_axis`]).
    ///
    /// Samples whose disk coordinates are within [`MERGE_DISTANCE`] of each other (duplicates
    /// and near-duplicates) are merged, averaging direction and radiance. Negative radiance is
    /// clamped to 0 (lossy codecs produce it). Errors: length mismatch, no samples, a zero or
    /// non-finite direction or axis, non-finite radiance.
    pub fn build(
        directions: &[Vec3],
        radiance: &[[f32; 3]],
        axis: Vec3,
    ) -> Result<Self, ModelError> {
        if directions.len() != radiance.len() {
            return Err(ModelError::LengthMismatch {
                what: "table radiance",
                got: radiance.len(),
                expected: directions.len(),
            });
        }
        if directions.is_empty() {
            return Err(ModelError::EmptyTable);
        }
        let frame = AxisFrame::new(axis)?;
        let mut dirs = Vec::with_capacity(directions.len());
        for (i, d) in directions.iter().enumerate() {
            if !d.is_finite() {
                return Err(ModelError::NonFinite {
                    what: "table directions",
                    index: i,
                });
            }
            dirs.push(d.try_normalize().ok_or(ModelError::InvalidArgument {
                what: "table directions",
                reason: format!("direction {i} is the zero vector"),
            })?);
        }
        if let Some(i) = radiance
            .iter()
            .position(|r| !r.iter().all(|v| v.is_finite()))
        {
            return Err(ModelError::NonFinite {
                what: "table radiance",
                index: i,
            });
        }
        // Merge near-duplicates: sweep in x order, cluster within MERGE_DISTANCE.
        let coords: Vec<Vec2> = dirs.iter().map(|d| frame.to_disk(*d)).collect();
        let mut order: Vec<usize> = (0..dirs.len()).collect();
        order.sort_by(|&a, &b| coords[a].x.total_cmp(&coords[b].x));
        let mut cluster = vec![usize::MAX; dirs.len()];
        let mut reps: Vec<usize> = Vec::new();
        for (oi, &i) in order.iter().enumerate() {
            if cluster[i] != usize::MAX {
                continue;
            }
            cluster[i] = reps.len();
            for &j in &order[oi + 1..] {
                if coords[j].x - coords[i].x > MERGE_DISTANCE {
                    break;
                }
                if cluster[j] == usize::MAX && coords[j].distance(coords[i]) <= MERGE_DISTANCE {
                    cluster[j] = reps.len();
                }
            }
            reps.push(i);
        }
        let m = reps.len();
        let mut dsum = vec![Vec3::ZERO; m];
        let mut rsum = vec![[0.0f64; 3]; m];
        let mut count = vec![0u32; m];
        for i in 0..dirs.len() {
            let c = cluster[i];
            dsum[c] += dirs[i];
            for k in 0..3 {
                rsum[c][k] += radiance[i][k].max(0.0) as f64;
            }
            count[c] += 1;
        }
        let mut data = TableArrays {
            axis: frame.axis.to_array(),
            ..TableArrays::default()
        };
        for c in 0..m {
            let d = dsum[c].try_normalize().unwrap_or(dirs[reps[c]]);
            data.directions.push(d.to_array());
            data.coords.push(frame.to_disk(d).to_array());
            data.radiance
                .push(rsum[c].map(|v| (v / count[c] as f64) as f32));
        }
        data.triangles = triangulate(&data.coords)?;
        Self::from_parts(data, frame)
    }

    /// [`Self::build`] around the samples' [`mean_axis`].
    pub fn build_mean_axis(directions: &[Vec3], radiance: &[[f32; 3]]) -> Result<Self, ModelError> {
        Self::build(directions, radiance, mean_axis(directions))
    }

    /// Rebuilds a table from its plain-data form without re-triangulating. Checks lengths,
    /// finiteness, non-negative radiance, triangle indices and the axis.
    pub fn from_data(data: TableArrays) -> Result<Self, ModelError> {
        let n = data.coords.len();
        if n == 0 {
            return Err(ModelError::EmptyTable);
        }
        for (what, len) in [
            ("table directions", data.directions.len()),
            ("table radiance", data.radiance.len()),
        ] {
            if len != n {
                return Err(ModelError::LengthMismatch {
                    what,
                    got: len,
                    expected: n,
                });
            }
        }
        let bad = |s: String| Err(ModelError::InvalidTable(s));
        if let Some(i) = data
            .coords
            .iter()
            .position(|c| !c.iter().all(|v| v.is_finite()))
        {
            return bad(format!("coordinate {i} is not finite"));
        }
        if let Some(i) = data
            .directions
            .iter()
            .position(|c| !c.iter().all(|v| v.is_finite()))
        {
            return bad(format!("direction {i} is not finite"));
        }
        if let Some(i) = data
            .radiance
            .iter()
            .position(|c| !c.iter().all(|v| v.is_finite() && *v >= 0.0))
        {
            return bad(format!("radiance {i} is negative or not finite"));
        }
        if let Some(t) = data
            .triangles
            .iter()
            .find(|t| t.iter().any(|&v| v as usize >= n))
        {
            return bad(format!("triangle {t:?} indexes beyond {n} samples"));
        }
        let frame = AxisFrame::new(Vec3::from_array(data.axis))?;
        Self::from_parts(data, frame)
    }

    fn from_parts(data: TableArrays, frame: AxisFrame) -> Result<Self, ModelError> {
        let n = data.coords.len();
        let shape = if n == 1 {
            Shape::Single
        } else if data.triangles.is_empty() {
            line_shape(&data.coords)
        } else {
            let hull = hull_edges(&data.triangles);
            Shape::Mesh {
                grid: Grid::new(&data.coords, &data.triangles),
                hull,
            }
        };
        Ok(RadianceTable { data, frame, shape })
    }

    /// The plain-data form (borrowed).
    pub fn data(&self) -> &TableArrays {
        &self.data
    }

    /// The plain-data form (owned).
    pub fn into_data(self) -> TableArrays {
        self.data
    }

    /// The axis frame.
    pub fn frame(&self) -> &AxisFrame {
        &self.frame
    }

    /// Number of (merged) samples.
    pub fn len(&self) -> usize {
        self.data.coords.len()
    }

    /// Whether the table has no samples (never true for a built table).
    pub fn is_empty(&self) -> bool {
        self.data.coords.is_empty()
    }

    /// Radiance leaving the vertex in world direction `w` (need not be unit length).
    ///
    /// Inside a Delaunay triangle: barycentric. Outside the hull: the value at the closest
    /// point of the hull boundary. One sample: its value. Collinear samples: piecewise-linear
    /// along the line through them after projecting the query onto it, clamped at the two
    /// extreme samples. The result is always a convex combination of stored values (finite,
    /// non-negative). A zero or non-finite `w` looks up the axis direction.
    pub fn lookup(&self, w: Vec3) -> [f32; 3] {
        self.lookup_disk(self.frame.to_disk(w))
    }

    /// [`Self::lookup`] at disk coordinates.
    pub fn lookup_disk(&self, c: Vec2) -> [f32; 3] {
        let p = if c.is_finite() {
            DVec2::new(c.x as f64, c.y as f64)
        } else {
            DVec2::ZERO
        };
        match &self.shape {
            Shape::Single => self.data.radiance[0],
            Shape::Line {
                origin,
                dir,
                order,
                params,
            } => self.lookup_line(p, *origin, *dir, order, params),
            Shape::Mesh { grid, hull } => {
                if let Some(v) = grid
                    .candidates(p)
                    .iter()
                    .find_map(|&t| self.in_triangle(p, t as usize))
                {
                    return v;
                }
                self.nearest_hull(p, hull)
            }
        }
    }

    /// Reference lookup without the grid: every triangle tested, then every hull edge. Same
    /// rules as [`Self::lookup`]; for tests and benchmarks.
    pub fn lookup_brute_force(&self, w: Vec3) -> [f32; 3] {
        let c = self.frame.to_disk(w);
        let p = DVec2::new(c.x as f64, c.y as f64);
        match &self.shape {
            Shape::Mesh { hull, .. } => (0..self.data.triangles.len())
                .find_map(|t| self.in_triangle(p, t))
                .unwrap_or_else(|| self.nearest_hull(p, hull)),
            _ => self.lookup_disk(c),
        }
    }

    /// The interpolated value if `p` is inside triangle `t` (with a relative tolerance).
    fn in_triangle(&self, p: DVec2, t: usize) -> Option<[f32; 3]> {
        let tri = self.data.triangles[t];
        let [a, b, c] = tri.map(|v| c64(self.data.coords[v as usize]));
        let Some(w) = barycentric(p, a, b, c) else {
            // A degenerate (zero-area) stored triangle: a point on it lies on one of its edges;
            // interpolate along the nearest edge when the point is (numerically) on it.
            let corners = [a, b, c];
            let (d2, e, s) = (0..3)
                .map(|e| {
                    let (d2, s) = closest_on_segment(p, corners[e], corners[(e + 1) % 3]);
                    (d2, e, s)
                })
                .min_by(|x, y| x.0.total_cmp(&y.0))?;
            let scale = (b - a)
                .length_squared()
                .max((c - a).length_squared())
                .max(1e-30);
            if d2 > 1e-18 * scale {
                return None;
            }
            let (i, j) = (tri[e] as usize, tri[(e + 1) % 3] as usize);
            return Some(mix(self.data.radiance[i], self.data.radiance[j], s));
        };
        const EPS: f64 = 1e-9;
        if w.iter().any(|&x| x < -EPS) {
            return None;
        }
        let w = w.map(|x| x.max(0.0));
        let s: f64 = w.iter().sum();
        let r = tri.map(|v| self.data.radiance[v as usize]);
        Some(std::array::from_fn(|k| {
            ((w[0] * r[0][k] as f64 + w[1] * r[1][k] as f64 + w[2] * r[2][k] as f64) / s) as f32
        }))
    }

    fn nearest_hull(&self, p: DVec2, hull: &[[u32; 2]]) -> [f32; 3] {
        let mut best = (f64::INFINITY, 0usize, 0.0f64);
        for (e, [i, j]) in hull.iter().enumerate() {
            let (d2, s) = closest_on_segment(
                p,
                c64(self.data.coords[*i as usize]),
                c64(self.data.coords[*j as usize]),
            );
            if d2 < best.0 {
                best = (d2, e, s);
            }
        }
        match hull.get(best.1) {
            Some([i, j]) => mix(
                self.data.radiance[*i as usize],
                self.data.radiance[*j as usize],
                best.2,
            ),
            // A triangulation always has a hull; fall back to the first sample.
            None => self.data.radiance[0],
        }
    }

    fn lookup_line(
        &self,
        p: DVec2,
        origin: DVec2,
        dir: DVec2,
        order: &[u32],
        params: &[f64],
    ) -> [f32; 3] {
        let s = (p - origin).dot(dir);
        let rad = |k: usize| self.data.radiance[order[k] as usize];
        let last = params.len() - 1;
        if s <= params[0] {
            return rad(0);
        }
        if s >= params[last] {
            return rad(last);
        }
        // First param > s (params sorted ascending; ties skipped by the search).
        let hi = params.partition_point(|&x| x <= s).clamp(1, last);
        let lo = hi - 1;
        let span = params[hi] - params[lo];
        let f = if span > 0.0 {
            (s - params[lo]) / span
        } else {
            0.0
        };
        mix(rad(lo), rad(hi), f)
    }
}

/// Spade Delaunay triangles over `coords` (CCW), or none when the samples are (nearly)
/// collinear or fewer than three.
fn triangulate(coords: &[[f32; 2]]) -> Result<Vec<[u32; 3]>, ModelError> {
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
fn extremes(coords: &[[f32; 2]]) -> (usize, usize) {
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

fn nearly_collinear(coords: &[[f32; 2]]) -> bool {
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

fn line_shape(coords: &[[f32; 2]]) -> Shape {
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
fn hull_edges(triangles: &[[u32; 3]]) -> Vec<[u32; 2]> {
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

impl Grid {
    fn new(coords: &[[f32; 2]], triangles: &[[u32; 3]]) -> Grid {
        let mut lo = DVec2::splat(f64::INFINITY);
        let mut hi = DVec2::splat(f64::NEG_INFINITY);
        for t in triangles {
            for &v in t {
                let p = c64(coords[v as usize]);
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        let side = ((triangles.len() as f64 / 2.0).sqrt().ceil() as usize).clamp(1, 256);
        let ext = (hi - lo).max(DVec2::splat(1e-12));
        let inv_cell = DVec2::new(side as f64 / ext.x, side as f64 / ext.y);
        let (nx, ny) = (side, side);
        let cell_range = |t: &[u32; 3]| {
            let mut a = DVec2::splat(f64::INFINITY);
            let mut b = DVec2::splat(f64::NEG_INFINITY);
            for &v in t {
                let p = c64(coords[v as usize]);
                a = a.min(p);
                b = b.max(p);
            }
            // Pad by a hair so points on shared edges find both triangles.
            let pad = 1e-9;
            let cx = |x: f64| {
                ((x - lo.x) * inv_cell.x)
                    .floor()
                    .clamp(0.0, (nx - 1) as f64) as usize
            };
            let cy = |y: f64| {
                ((y - lo.y) * inv_cell.y)
                    .floor()
                    .clamp(0.0, (ny - 1) as f64) as usize
            };
            (cx(a.x - pad), cx(b.x + pad), cy(a.y - pad), cy(b.y + pad))
        };
        let mut counts = vec![0u32; nx * ny + 1];
        for t in triangles {
            let (x0, x1, y0, y1) = cell_range(t);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    counts[y * nx + x + 1] += 1;
                }
            }
        }
        for k in 1..counts.len() {
            counts[k] += counts[k - 1];
        }
        let mut fill = counts.clone();
        let mut items = vec![0u32; *counts.last().unwrap_or(&0) as usize];
        for (ti, t) in triangles.iter().enumerate() {
            let (x0, x1, y0, y1) = cell_range(t);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let c = y * nx + x;
                    items[fill[c] as usize] = ti as u32;
                    fill[c] += 1;
                }
            }
        }
        Grid {
            lo,
            inv_cell,
            nx,
            ny,
            start: counts,
            items,
        }
    }

    /// Triangles whose bounding box touches the cell containing `p` (empty outside the grid).
    fn candidates(&self, p: DVec2) -> &[u32] {
        let fx = (p.x - self.lo.x) * self.inv_cell.x;
        let fy = (p.y - self.lo.y) * self.inv_cell.y;
        let eps = 1e-6;
        if !(fx >= -eps && fy >= -eps && fx <= self.nx as f64 + eps && fy <= self.ny as f64 + eps) {
            return &[];
        }
        let x = (fx.floor().max(0.0) as usize).min(self.nx - 1);
        let y = (fy.floor().max(0.0) as usize).min(self.ny - 1);
        let c = y * self.nx + x;
        &self.items[self.start[c] as usize..self.start[c + 1] as usize]
    }
}

/// The samples of a vertex's anisotropic point light (Sec. 3.1.2, Fig. 9): for each probe,
/// the direction from the vertex to the probe centre (whose Eq. 5 angles are
/// [`crate::projection::spherical_angles`] of it) and the radiance that probe recorded looking
/// back at the vertex (bilinear lookup in the world direction vertex − probe).
///
/// A probe is left out when it sits at the vertex, when the direction falls outside its image
/// or in its missing cone, when its image has the wrong size, or (with a `caster`) when the
/// segment from the probe to the vertex is occluded. Returns `(directions, radiance)` ready
/// for [`RadianceTable::build`]; non-finite or negative radiance is clamped to 0.
pub fn vertex_samples(
    vertex: Vec3,
    probes: &[crate::lights::ProbeView<'_>],
    caster: Option<&crate::raycast::RayCaster>,
) -> (Vec<Vec3>, Vec<[f32; 3]>) {
    let mut dirs = Vec::with_capacity(probes.len());
    let mut rad = Vec::with_capacity(probes.len());
    for probe in probes {
        let v = probe.pose.position - vertex;
        if !v.is_finite() || v == Vec3::ZERO {
            continue;
        }
        if caster.is_some_and(|rc| rc.segment_occluded(probe.pose.position, vertex)) {
            continue;
        }
        let Some(r) = crate::projection::sample_world(
            probe.image,
            probe.projection,
            &probe.pose,
            probe.missing_cone,
            -v,
        ) else {
            continue;
        };
        dirs.push(v);
        rad.push(r.map(|x| if x.is_finite() { x.max(0.0) } else { 0.0 }));
    }
    (dirs, rad)
}

/// Radiance at a point of a light-source triangle in world direction `w` (Sec. 3.1.3):
/// `Σ wᵢ · Lᵢ(w)` over the triangle's three vertex tables with barycentric weights `weights`.
///
/// Weights are clamped to be non-negative and renormalized (all zero or non-finite → equal
/// thirds), so the result stays a convex combination of the three lookups.
pub fn interpolate_over_triangle(
    tables: [&RadianceTable; 3],
    weights: [f32; 3],
    w: Vec3,
) -> [f32; 3] {
    let mut wt = weights.map(|x| {
        if x.is_finite() {
            x.max(0.0) as f64
        } else {
            0.0
        }
    });
    let s: f64 = wt.iter().sum();
    if s > 0.0 {
        wt = wt.map(|x| x / s);
    } else {
        wt = [1.0 / 3.0; 3];
    }
    let mut acc = [0.0f64; 3];
    for (t, wi) in tables.iter().zip(wt) {
        if wi == 0.0 {
            continue;
        }
        let v = t.lookup(w);
        for k in 0..3 {
            acc[k] += wi * v[k] as f64;
        }
    }
    acc.map(|v| v as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::stage_positions;
    use proptest::prelude::*;

    fn assert_rgb(a: [f32; 3], b: [f32; 3], tol: f32) {
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() <= tol, "{a:?} vs {b:?}");
        }
    }

    /// Five samples around +Z: the axis and four at θ = π/4 in ±X, ±Y.
    fn cross_table() -> RadianceTable {
        let s = std::f32::consts::FRAC_1_SQRT_2;
        let dirs = [
            Vec3::Z,
            Vec3::new(s, 0.0, s),
            Vec3::new(0.0, s, s),
            Vec3::new(-s, 0.0, s),
            Vec3::new(0.0, -s, s),
        ];
        let rad = [
            [5.0, 5.0, 5.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [2.0, 2.0, 2.0],
        ];
        RadianceTable::build(&dirs, &rad, Vec3::Z).unwrap()
    }

    #[test]
    fn duff_frame_is_orthonormal_and_disk_map_inverts() {
        for a in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            Vec3::new(0.3, -0.4, -0.866),
            Vec3::new(1e-8, 0.0, -1.0),
        ] {
            let f = AxisFrame::new(a).unwrap();
            assert!((f.t.length() - 1.0).abs() < 1e-5 && (f.bt.length() - 1.0).abs() < 1e-5);
            assert!(f.t.dot(f.bt).abs() < 1e-5 && f.t.dot(f.axis).abs() < 1e-5);
            assert!((f.t.cross(f.bt) - f.axis).length() < 1e-5, "right-handed");
            // The axis maps to the centre up to the frame's own rounding (|a·t| ~ 1e-8).
            assert!(f.to_disk(f.axis).length() < 1e-7, "{:?}", f.to_disk(f.axis));
            let w = (f.axis + 0.7 * f.t - 0.2 * f.bt).normalize();
            assert!((f.from_disk(f.to_disk(w)) - w).length() < 1e-4);
        }
        // Axis +Z: t = +X, bt = +Y (s = 1, c = −1, b = 0), so the disk is Eq. 1's map:
        // +X at θ = π/2 lands at (0.5, 0).
        let f = AxisFrame::new(Vec3::Z).unwrap();
        assert_eq!(f.t, Vec3::X);
        assert_eq!(f.bt, Vec3::Y);
        assert!((f.to_disk(Vec3::X) - Vec2::new(0.5, 0.0)).length() < 1e-6);
        assert!((f.to_disk(-Vec3::Y) - Vec2::new(0.0, -0.5)).length() < 1e-6);
        assert!(AxisFrame::new(Vec3::ZERO).is_err());
        assert!(AxisFrame::new(Vec3::NAN).is_err());
    }

    #[test]
    fn interpolation_at_a_sample_exactly() {
        let t = cross_table();
        assert_eq!(t.data().triangles.len(), 4);
        assert_rgb(t.lookup(Vec3::Z), [5.0; 3], 1e-6);
        let s = std::f32::consts::FRAC_1_SQRT_2;
        assert_rgb(t.lookup(Vec3::new(s, 0.0, s)), [1.0, 0.0, 0.0], 1e-5);
        assert_rgb(t.lookup(Vec3::new(0.0, -s, s)), [2.0; 3], 1e-5);
    }

    #[test]
    fn interpolation_on_a_triangle_edge() {
        let t = cross_table();
        // Midway (in the disk) between the centre (0,0) and +X's sample (0.25, 0): a shared
        // edge of two triangles: (5 + 1)/2, 5/2, 5/2.
        let w = t.frame().from_disk(Vec2::new(0.125, 0.0));
        assert_rgb(t.lookup(w), [3.0, 2.5, 2.5], 1e-4);
        assert_rgb(t.lookup_brute_force(w), [3.0, 2.5, 2.5], 1e-4);
        // Inside: centroid of (0,0), (0.25,0), (0,0.25) → mean of values.
        let w = t.frame().from_disk(Vec2::new(0.25 / 3.0, 0.25 / 3.0));
        assert_rgb(t.lookup(w), [2.0, 2.0, 5.0 / 3.0], 1e-4);
    }

    #[test]
    fn interpolation_at_a_hull_vertex_and_just_outside() {
        let t = cross_table();
        // Exactly at the hull vertex +X sample (0.25, 0): its value.
        assert_rgb(t.lookup_disk(Vec2::new(0.25, 0.0)), [1.0, 0.0, 0.0], 1e-6);
        // Just outside along +x: the vertex's value.
        let w = t.frame().from_disk(Vec2::new(0.25 + 1e-4, 0.0));
        assert_rgb(t.lookup(w), [1.0, 0.0, 0.0], 1e-3);
        // Far outside beyond the middle of the hull edge (0.25,0)–(0,0.25): the edge's
        // midpoint value (0.5, 0.5, 0).
        let w = t.frame().from_disk(Vec2::new(0.5, 0.5));
        assert_rgb(t.lookup(w), [0.5, 0.5, 0.0], 1e-4);
        // Continuity across the hull: just inside vs just outside the edge midpoint.
        let inside = t.lookup(t.frame().from_disk(Vec2::new(0.12499, 0.12499)));
        let outside = t.lookup(t.frame().from_disk(Vec2::new(0.12501, 0.12501)));
        assert_rgb(inside, outside, 2e-3);
        // The opposite pole of the axis (the singular point) still gives a hull value.
        let v = t.lookup(-Vec3::Z);
        assert!(v.iter().all(|x| x.is_finite() && *x >= 0.0));
    }

    #[test]
    fn fewer_than_three_samples() {
        let one = RadianceTable::build(&[Vec3::X], &[[3.0, 2.0, 1.0]], Vec3::Z).unwrap();
        assert_rgb(one.lookup(-Vec3::Y), [3.0, 2.0, 1.0], 0.0);
        // Two samples at θ = π/2 in +X and +Y: disk (0.5, 0) and (0, 0.5).
        let two =
            RadianceTable::build(&[Vec3::X, Vec3::Y], &[[0.0; 3], [4.0; 3]], Vec3::Z).unwrap();
        assert!(two.data().triangles.is_empty());
        // The disk centre projects onto the middle of the segment.
        assert_rgb(two.lookup(Vec3::Z), [2.0; 3], 1e-5);
        // Beyond the ends: clamped.
        assert_rgb(two.lookup(-Vec3::Y), [0.0; 3], 1e-5);
        assert_rgb(two.lookup(Vec3::new(-1.0, 1.0, 0.0)), [4.0; 3], 1e-5);
        assert!(matches!(
            RadianceTable::build(&[], &[], Vec3::Z),
            Err(ModelError::EmptyTable)
        ));
    }

    #[test]
    fn duplicate_and_near_duplicate_directions() {
        let s = std::f32::consts::FRAC_1_SQRT_2;
        let d = Vec3::new(s, 0.0, s);
        // 1e-7 rad away from d, turned about Y.
        let near = glam::Quat::from_rotation_y(1e-7) * d;
        let dirs = [
            Vec3::Z,
            d,
            d,
            near,
            Vec3::new(0.0, s, s),
            Vec3::new(-s, 0.0, s),
        ];
        let rad = [[1.0; 3], [2.0; 3], [4.0; 3], [6.0; 3], [0.0; 3], [1.0; 3]];
        let t = RadianceTable::build(&dirs, &rad, Vec3::Z).unwrap();
        assert_eq!(t.len(), 4, "three copies merged into one");
        assert_rgb(t.lookup(d), [4.0; 3], 1e-4); // (2 + 4 + 6)/3
        // The centre sits (up to rounding) on the hull edge between ±X: any sliver there must
        // still interpolate within range.
        for x in [-0.2f32, -0.1, 0.0, 0.1, 0.2] {
            for y in [-1e-3f32, -1e-6, 0.0, 1e-6, 1e-3] {
                let v = t.lookup_disk(Vec2::new(x, y));
                assert!(
                    v.iter()
                        .all(|c| c.is_finite() && (0.0..=4.0 + 1e-5).contains(c)),
                    "{v:?}"
                );
            }
        }
    }

    /// Probes on a straight stage seen from a vertex: directions on one great circle.
    #[test]
    fn collinear_samples_from_a_translation_stage() {
        let vertex = Vec3::new(0.3, 0.2, 0.0);
        let probes = stage_positions(Vec3::new(-0.5, 0.2, 1.5), Vec3::new(1.5, 0.2, 1.5), 20);
        let dirs: Vec<Vec3> = probes.iter().map(|p| *p - vertex).collect();
        let rad: Vec<[f32; 3]> = (0..20).map(|k| [k as f32, 0.0, 1.0]).collect();
        // (a) The great circle passes the axis (stage right above, axis = floor normal): the
        // disk points lie on a line → line rule.
        let t = RadianceTable::build(&dirs, &rad, Vec3::Z).unwrap();
        assert!(
            t.data().triangles.is_empty(),
            "degenerate triangulation avoided"
        );
        for (k, d) in dirs.iter().enumerate() {
            assert_rgb(t.lookup(*d), rad[k], 1e-3);
        }
        // Between probes 4 and 5: between their values; off the line: its projection.
        let mid = (dirs[4].normalize() + dirs[5].normalize()).normalize();
        let v = t.lookup(mid);
        assert!(v[0] > 4.0 && v[0] < 5.0, "{v:?}");
        let off = mid + Vec3::new(0.0, 0.3, 0.0);
        let v = t.lookup(off);
        assert!(v[0] >= 3.0 && v[0] <= 6.0 && v[0].is_finite(), "{v:?}");
        assert_rgb(t.lookup(Vec3::new(-1.0, 0.0, 0.05)), rad[0], 1e-5);
        // (b) The circle misses the axis (tilted axis): an arc, properly triangulated, thin
        // triangles, every value still in range.
        let t = RadianceTable::build(&dirs, &rad, Vec3::new(0.0, 0.6, 0.8)).unwrap();
        assert!(!t.data().triangles.is_empty());
        for (k, d) in dirs.iter().enumerate() {
            assert_rgb(t.lookup(*d), rad[k], 1e-3);
        }
        for k in 0..200 {
            let a = k as f32 * 0.031;
            let w = Vec3::new(a.cos(), a.sin(), 0.5 + 0.4 * (k as f32 * 0.7).sin());
            let v = t.lookup(w);
            assert!((0.0..=19.0 + 1e-3).contains(&v[0]), "{v:?}");
            assert!((v[2] - 1.0).abs() < 1e-6, "{v:?}");
            assert_rgb(v, t.lookup_brute_force(w), 1e-4);
        }
    }

    /// Samples straddling the lat-long seam φ = 0/2π and the table frame's own atan2 branch cut.
    #[test]
    fn samples_straddling_the_seam() {
        // Directions around −X (φ = π, the frame's atan2 cut at axis +Z lies along −X).
        let mut dirs = Vec::new();
        let mut rad = Vec::new();
        for k in 0..12 {
            let phi = std::f32::consts::PI + (k as f32 - 5.5) * 0.05;
            for th in [1.0f32, 1.2] {
                dirs.push(crate::projection::from_spherical(th, phi));
                rad.push([1.0 + (phi - std::f32::consts::PI).abs(), th, 0.0]);
            }
        }
        let t = RadianceTable::build(&dirs, &rad, Vec3::Z).unwrap();
        // At φ = π exactly (between the two middle columns): value ≈ 1.025, smooth.
        let v = t.lookup(crate::projection::from_spherical(1.1, std::f32::consts::PI));
        assert!((v[0] - 1.025).abs() < 1e-2, "{v:?}");
        let v1 = t.lookup(crate::projection::from_spherical(
            1.1,
            std::f32::consts::PI - 1e-4,
        ));
        let v2 = t.lookup(crate::projection::from_spherical(
            1.1,
            std::f32::consts::PI + 1e-4,
        ));
        assert_rgb(v1, v2, 1e-3);
        // Around +X (the lat-long seam φ = 0 = 2π) with the mean axis.
        let dirs: Vec<Vec3> = dirs.iter().map(|d| Vec3::new(-d.x, -d.y, d.z)).collect();
        let t = RadianceTable::build_mean_axis(&dirs, &rad).unwrap();
        let v1 = t.lookup(crate::projection::from_spherical(1.1, 1e-4));
        let v2 = t.lookup(crate::projection::from_spherical(
            1.1,
            std::f32::consts::TAU - 1e-4,
        ));
        assert_rgb(v1, v2, 1e-3);
    }

    #[test]
    fn plain_data_roundtrip_without_retriangulating() {
        let t = cross_table();
        let data = t.data().clone();
        let back = RadianceTable::from_data(data.clone()).unwrap();
        for w in [Vec3::X, Vec3::new(0.2, 0.1, 0.9), -Vec3::Z] {
            assert_eq!(t.lookup(w), back.lookup(w));
        }
        let mut bad = data.clone();
        bad.triangles.push([0, 1, 99]);
        assert!(matches!(
            RadianceTable::from_data(bad),
            Err(ModelError::InvalidTable(_))
        ));
        let mut bad = data.clone();
        bad.radiance[0][1] = -1.0;
        assert!(RadianceTable::from_data(bad).is_err());
        let mut bad = data;
        bad.coords.pop();
        assert!(matches!(
            RadianceTable::from_data(bad),
            Err(ModelError::LengthMismatch { .. })
        ));
    }

    /// A stored table (from another writer) with a zero-area triangle still interpolates
    /// along the degenerate triangle's edge instead of jumping to the hull.
    #[test]
    fn degenerate_stored_triangle_interpolates_along_its_edge() {
        let data = TableArrays {
            coords: vec![[0.0, 0.0], [0.2, 0.0], [0.4, 0.0], [0.2, 0.2]],
            directions: vec![[0.0, 0.0, 1.0]; 4],
            radiance: vec![[0.0; 3], [5.0; 3], [4.0; 3], [9.0; 3]],
            // (0, 1, 2) is collinear: zero area. (0, 2, 3) covers the rest.
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            axis: [0.0, 0.0, 1.0],
        };
        let t = RadianceTable::from_data(data).unwrap();
        // Sample 1 (value 5) sits on the edge: honoured, not skipped (triangle (0, 2, 3)
        // alone would give 1.0 and 3.0 here).
        assert_rgb(t.lookup_disk(Vec2::new(0.1, 0.0)), [2.5; 3], 1e-6);
        assert_rgb(t.lookup_disk(Vec2::new(0.3, 0.0)), [4.5; 3], 1e-6);
        assert_rgb(t.lookup_disk(Vec2::new(0.2, 0.0)), [5.0; 3], 1e-6);
    }

    /// Sec. 3.1.2 / Eq. 5: a ceiling vertex seen by three lat-long probes below it; each
    /// probe's image is a constant colour, so each sample carries its probe's colour, and
    /// the sample directions are vertex → probe.
    #[test]
    fn vertex_samples_from_probes_and_eq5_directions() {
        use crate::lights::ProbeView;
        use crate::pose::Pose;
        use crate::projection::{Projection, spherical_angles};
        let vertex = Vec3::new(0.0, 0.0, 3.0);
        let colours = [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]];
        let positions = [
            Vec3::new(1.0, 0.0, 2.0),
            Vec3::new(0.0, 1.0, 2.0),
            Vec3::new(-1.0, -1.0, 1.0),
        ];
        let images: Vec<crate::image::HdrImage> = colours
            .iter()
            .map(|c| {
                let mut img = crate::image::HdrImage::new(8, 4);
                img.pixels.iter_mut().for_each(|p| *p = *c);
                img
            })
            .collect();
        let mut views: Vec<ProbeView> = images
            .iter()
            .zip(positions)
            .map(|(image, p)| ProbeView {
                image,
                projection: Projection::LatLong,
                pose: Pose::at(p),
                missing_cone: 0.0,
            })
            .collect();
        let (dirs, rad) = vertex_samples(vertex, &views, None);
        assert_eq!(rad, colours.to_vec());
        // Eq. 5 golden for probe 0: v = (1, 0, −1): θ = acos(−1/√2) = 3π/4, φ = 0.
        let (t, f) = spherical_angles(dirs[0]);
        assert!((t - 0.75 * std::f32::consts::PI).abs() < 1e-6 && f == 0.0);
        // Probe 2: v = (−1, −1, −2): θ = acos(−2/√6) = 2.526113, φ = 5π/4.
        let (t, f) = spherical_angles(dirs[2]);
        assert!((t - 2.526_113).abs() < 1e-5 && (f - 1.25 * std::f32::consts::PI).abs() < 1e-5);
        // The table built from them, around the downward normal, returns each colour towards
        // its probe.
        let t = RadianceTable::build(&dirs, &rad, -Vec3::Z).unwrap();
        for (d, c) in dirs.iter().zip(colours) {
            assert_rgb(t.lookup(*d), c, 1e-4);
        }
        // A missing cone that hides the vertex from probe 0 (looking straight up is θ = 0,
        // the cone is around −Z: tilt probe 0 upside down so the vertex falls in it).
        views[0].pose.rotation = glam::Mat3::from_rotation_x(std::f32::consts::PI);
        views[0].missing_cone = 1.0;
        let (dirs, _) = vertex_samples(vertex, &views, None);
        assert_eq!(dirs.len(), 2);
        // An occluder between probe 1 and the vertex removes it.
        let wall = [
            Vec3::new(-5.0, 0.5, -5.0),
            Vec3::new(5.0, 0.5, -5.0),
            Vec3::new(5.0, 0.5, 5.0),
            Vec3::new(-5.0, 0.5, 5.0),
        ];
        let rc = crate::raycast::RayCaster::new(&wall, &[[0, 1, 2], [0, 2, 3]]);
        let (_, rad) = vertex_samples(vertex, &views, Some(&rc));
        assert_eq!(rad, vec![colours[2]]);
    }

    #[test]
    fn bad_samples_are_errors_and_negatives_clamp() {
        assert!(RadianceTable::build(&[Vec3::NAN], &[[1.0; 3]], Vec3::Z).is_err());
        assert!(RadianceTable::build(&[Vec3::ZERO], &[[1.0; 3]], Vec3::Z).is_err());
        assert!(RadianceTable::build(&[Vec3::X], &[[f32::INFINITY; 3]], Vec3::Z).is_err());
        assert!(RadianceTable::build(&[Vec3::X], &[], Vec3::Z).is_err());
        let t = RadianceTable::build(&[Vec3::X], &[[-1.0, 2.0, 0.0]], Vec3::Z).unwrap();
        assert_eq!(t.lookup(Vec3::X), [0.0, 2.0, 0.0]);
    }

    #[test]
    fn surface_interpolation_over_a_triangle() {
        let a = RadianceTable::build(&[Vec3::Z], &[[1.0; 3]], Vec3::Z).unwrap();
        let b = RadianceTable::build(&[Vec3::Z], &[[4.0; 3]], Vec3::Z).unwrap();
        let c = cross_table();
        // At vertex a: a's value; at the centroid: mean of the three lookups.
        assert_rgb(
            interpolate_over_triangle([&a, &b, &c], [1.0, 0.0, 0.0], Vec3::Z),
            [1.0; 3],
            1e-6,
        );
        let v = interpolate_over_triangle([&a, &b, &c], [1.0 / 3.0; 3], Vec3::Z);
        assert_rgb(v, [10.0 / 3.0; 3], 1e-5);
        // Negative / NaN weights are clamped.
        let v = interpolate_over_triangle([&a, &b, &c], [-1.0, f32::NAN, 0.0], Vec3::Z);
        assert_rgb(v, [10.0 / 3.0; 3], 1e-5);
    }

    fn sample_set() -> impl Strategy<Value = Vec<(f32, f32, f32)>> {
        prop::collection::vec(
            (0.0f32..2.8, 0.0f32..std::f32::consts::TAU, 0.0f32..1e4),
            1..40,
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn prop_lookup_finite_nonnegative_within_hull(
            samples in sample_set(),
            q in (0.0f32..std::f32::consts::PI, 0.0f32..std::f32::consts::TAU),
            ax in (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0),
        ) {
            let dirs: Vec<Vec3> = samples.iter().map(|s| crate::projection::from_spherical(s.0, s.1)).collect();
            let rad: Vec<[f32; 3]> = samples.iter().map(|s| [s.2, 1.0, 0.5 * s.2]).collect();
            let axis = Vec3::new(ax.0, ax.1, ax.2);
            let axis = if axis.length() < 1e-3 { Vec3::Z } else { axis };
            let t = RadianceTable::build(&dirs, &rad, axis).unwrap();
            let w = crate::projection::from_spherical(q.0, q.1);
            let v = t.lookup(w);
            let (lo, hi) = rad.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), r| (l.min(r[0]), h.max(r[0])));
            prop_assert!(v.iter().all(|x| x.is_finite() && *x >= 0.0));
            prop_assert!(v[0] >= lo * (1.0 - 1e-5) - 1e-3 && v[0] <= hi * (1.0 + 1e-5) + 1e-3, "{:?} not in [{}, {}]", v, lo, hi);
            prop_assert!((v[1] - 1.0).abs() < 1e-4);
            let b = t.lookup_brute_force(w);
            for k in 0..3 { prop_assert!((v[k] - b[k]).abs() <= 1e-3 * (1.0 + b[k].abs())); }
            let back = RadianceTable::from_data(t.data().clone()).unwrap();
            prop_assert_eq!(back.lookup(w), v);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// Surface interpolation stays within the range of the three tables' values.
        #[test]
        fn prop_surface_interpolation_convex(
            seeds in prop::collection::vec(sample_set(), 3),
            w in (-0.5f32..1.0, -0.5f32..1.0, -0.5f32..1.0),
            q in (0.0f32..std::f32::consts::PI, 0.0f32..std::f32::consts::TAU),
        ) {
            let tables: Vec<RadianceTable> = seeds.iter().map(|s| {
                let dirs: Vec<Vec3> = s.iter().map(|x| crate::projection::from_spherical(x.0, x.1)).collect();
                let rad: Vec<[f32; 3]> = s.iter().map(|x| [x.2, x.2, x.2]).collect();
                RadianceTable::build_mean_axis(&dirs, &rad).unwrap()
            }).collect();
            let v = interpolate_over_triangle([&tables[0], &tables[1], &tables[2]], [w.0, w.1, w.2], crate::projection::from_spherical(q.0, q.1));
            let all = seeds.iter().flatten().map(|x| x.2);
            let (lo, hi) = all.fold((f32::INFINITY, 0.0f32), |(l, h), x| (l.min(x), h.max(x)));
            prop_assert!(v.iter().all(|x| x.is_finite() && *x >= lo * (1.0 - 1e-5) - 1e-3 && *x <= hi * (1.0 + 1e-5) + 1e-3), "{:?}", v);
        }

        /// Garbage plain data is rejected or answers finite values; it never panics.
        #[test]
        fn prop_from_data_never_panics(
            coords in prop::collection::vec((-2.0f32..2.0, -2.0f32..2.0), 0..12),
            tris in prop::collection::vec((0u32..14, 0u32..14, 0u32..14), 0..12),
            q in (-2.0f32..2.0, -2.0f32..2.0),
        ) {
            let n = coords.len();
            let data = TableArrays {
                coords: coords.iter().map(|c| [c.0, c.1]).collect(),
                directions: vec![[0.0, 0.0, 1.0]; n],
                radiance: (0..n).map(|i| [i as f32; 3]).collect(),
                triangles: tris.iter().map(|t| [t.0, t.1, t.2]).collect(),
                axis: [0.0, 0.0, 1.0],
            };
            if let Ok(t) = RadianceTable::from_data(data) {
                let v = t.lookup_disk(Vec2::new(q.0, q.1));
                prop_assert!(v.iter().all(|x| x.is_finite() && *x >= 0.0 && *x <= n as f32));
            }
        }
    }
}
