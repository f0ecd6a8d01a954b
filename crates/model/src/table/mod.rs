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
use spade::{HasPosition, Point2};

use crate::error::ModelError;

mod frame;
mod geometry;
mod grid;
#[cfg(test)]
mod tests;

pub use frame::AxisFrame;
use geometry::{barycentric, c64, closest_on_segment, hull_edges, line_shape, mix, triangulate};
use grid::Grid;

/// The parameterization name stored with tables (conventions.md §5).
pub const PARAMETERIZATION: &str = "azimuthal-equidistant-v1";

/// Samples whose disk coordinates are closer than this (disk units; the disk's radius is π
/// radians, so ≈ 3e-6 rad) are merged into one by averaging. It is ~16 `f32` ulps at the rim:
/// closer samples would give slivers whose barycentric weights are mostly rounding.
pub const MERGE_DISTANCE: f32 = 1e-6;

/// Samples whose distance from their best line is below this fraction of the line's length
/// (plus [`MERGE_DISTANCE`]) are treated as collinear: the line rule replaces triangles.
pub const COLLINEAR_TOLERANCE: f32 = 1e-5;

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
