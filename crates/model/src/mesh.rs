//! Triangle meshes of the reconstructed scene.

use glam::Vec3;

use crate::error::ModelError;

/// Triangle mesh in world coordinates (+Z up, right-handed).
///
/// Triangles are wound counter-clockwise seen from the front (conventions.md §1). `normals` is
/// either empty or one unit normal per vertex.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Per-vertex normals (empty when not known; see [`Mesh::compute_vertex_normals`]).
    pub normals: Vec<Vec3>,
    /// Vertex indices of each triangle (a, b, c).
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    /// Checks that every index is in range, positions and normals are finite, and `normals`
    /// is empty or has one entry per vertex. Degenerate (zero-area) triangles are allowed: they
    /// are valid input that simply never reflects or emits.
    pub fn validate(&self) -> Result<(), ModelError> {
        if let Some(index) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(ModelError::NonFinite {
                what: "mesh positions",
                index,
            });
        }
        if !self.normals.is_empty() && self.normals.len() != self.positions.len() {
            return Err(ModelError::LengthMismatch {
                what: "mesh normals",
                got: self.normals.len(),
                expected: self.positions.len(),
            });
        }
        if let Some(index) = self.normals.iter().position(|n| !n.is_finite()) {
            return Err(ModelError::NonFinite {
                what: "mesh normals",
                index,
            });
        }
        let n = self.positions.len();
        for (t, tri) in self.triangles.iter().enumerate() {
            for &v in tri {
                if v as usize >= n {
                    return Err(ModelError::VertexOutOfRange {
                        triangle: t as u32,
                        vertex: v,
                        vertex_count: n,
                    });
                }
            }
        }
        Ok(())
    }

    /// The three corner positions of triangle `t`, or `None` if `t` or an index is out of range.
    pub fn triangle_positions(&self, t: u32) -> Option<[Vec3; 3]> {
        let tri = self.triangles.get(t as usize)?;
        Some([
            *self.positions.get(tri[0] as usize)?,
            *self.positions.get(tri[1] as usize)?,
            *self.positions.get(tri[2] as usize)?,
        ])
    }

    /// Replaces `normals` with area-weighted averages of the incident triangles' geometric
    /// normals (the unnormalized cross products summed, so large triangles count more).
    ///
    /// A vertex with no non-degenerate incident triangle gets +Z (the documented fallback).
    /// Triangles with out-of-range indices are skipped.
    pub fn compute_vertex_normals(&mut self) {
        let mut acc = vec![Vec3::ZERO; self.positions.len()];
        for t in 0..self.triangles.len() as u32 {
            let Some([a, b, c]) = self.triangle_positions(t) else {
                continue;
            };
            let n = (b - a).cross(c - a);
            if !n.is_finite() {
                continue;
            }
            for &v in &self.triangles[t as usize] {
                acc[v as usize] += n;
            }
        }
        self.normals = acc.into_iter().map(|n| n.normalize_or(Vec3::Z)).collect();
    }

    /// Area of triangle `t`; 0 for a degenerate or out-of-range triangle.
    pub fn triangle_area(&self, t: u32) -> f32 {
        self.triangle_positions(t).map_or(0.0, |[a, b, c]| {
            let area = 0.5 * (b - a).cross(c - a).length();
            if area.is_finite() { area } else { 0.0 }
        })
    }

    /// Geometric normal `normalize((b − a) × (c − a))` of triangle `t`; the zero vector for a
    /// degenerate or out-of-range triangle.
    pub fn geometric_normal(&self, t: u32) -> Vec3 {
        self.triangle_positions(t).map_or(Vec3::ZERO, |[a, b, c]| {
            (b - a).cross(c - a).normalize_or_zero()
        })
    }

    /// Interpolated unit normal at barycentric weights `w` of triangle `t` from the vertex
    /// normals, or the geometric normal when the mesh has no vertex normals.
    pub fn shading_normal(&self, t: u32, w: [f32; 3]) -> Vec3 {
        let g = self.geometric_normal(t);
        if self.normals.len() != self.positions.len() {
            return g;
        }
        let Some(tri) = self.triangles.get(t as usize) else {
            return g;
        };
        let mut n = Vec3::ZERO;
        for k in 0..3 {
            match self.normals.get(tri[k] as usize) {
                Some(v) => n += w[k] * *v,
                None => return g,
            }
        }
        n.try_normalize().unwrap_or(g)
    }
}

/// The box around `positions`: (lowest, highest) per axis; (+∞, −∞) when there are none.
pub fn bounds(positions: &[Vec3]) -> (Vec3, Vec3) {
    positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(l, h), p| (l.min(*p), h.max(*p)),
    )
}

/// Which side of every triangle's plane all vertices lie on, within a relative tolerance:
/// `(behind, in_front)`. All behind: a convex body seen from outside (or a plane); all in
/// front: the inside of a convex room (faces wound towards the inside), where no segment
/// between two points inside or on it can be blocked.
pub fn plane_sides(positions: &[Vec3], triangles: &[[u32; 3]]) -> (bool, bool) {
    let (lo, hi) = bounds(positions);
    let tol = 1e-5 * (hi - lo).length().max(f32::MIN_POSITIVE);
    let (mut behind, mut front) = (true, true);
    for t in triangles {
        let (Some(a), Some(b), Some(c)) = (
            positions.get(t[0] as usize),
            positions.get(t[1] as usize),
            positions.get(t[2] as usize),
        ) else {
            continue;
        };
        let Some(n) = (*b - *a).cross(*c - *a).try_normalize() else {
            continue;
        };
        for p in positions {
            let s = n.dot(*p - *a);
            behind &= s <= tol;
            front &= s >= -tol;
        }
        if !behind && !front {
            break;
        }
    }
    (behind, front)
}

/// Whether a mesh is a convex body seen from outside: [`plane_sides`]' first answer.
pub fn is_convex(positions: &[Vec3], triangles: &[[u32; 3]]) -> bool {
    plane_sides(positions, triangles).0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> Mesh {
        Mesh {
            positions: vec![
                Vec3::ZERO,
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(2.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            normals: vec![],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    #[test]
    fn area_normal_and_vertex_normals() {
        let mut m = quad();
        m.validate().unwrap();
        assert!((m.triangle_area(0) - 1.0).abs() < 1e-6);
        assert_eq!(m.geometric_normal(1), Vec3::Z);
        assert_eq!(m.triangle_area(7), 0.0);
        assert_eq!(m.geometric_normal(7), Vec3::ZERO);
        m.compute_vertex_normals();
        assert!(m.normals.iter().all(|n| (*n - Vec3::Z).length() < 1e-6));
        assert_eq!(m.shading_normal(0, [0.2, 0.3, 0.5]), Vec3::Z);
    }

    #[test]
    fn degenerate_triangles_zero_area_and_repeated_vertices() {
        let mut m = quad();
        m.triangles.push([1, 1, 2]); // repeated vertex
        m.positions.push(Vec3::new(4.0, 0.0, 0.0));
        m.triangles.push([0, 1, 4]); // collinear: zero area
        m.validate().unwrap();
        assert_eq!(m.triangle_area(2), 0.0);
        assert_eq!(m.triangle_area(3), 0.0);
        assert_eq!(m.geometric_normal(2), Vec3::ZERO);
        assert_eq!(m.geometric_normal(3), Vec3::ZERO);
        m.compute_vertex_normals();
        // Vertex 4 only touches the degenerate triangle: documented +Z fallback.
        assert_eq!(m.normals[4], Vec3::Z);
        assert!(m.normals.iter().all(|n| n.is_finite()));
    }

    #[test]
    fn validate_rejects_bad_input() {
        let mut m = quad();
        m.triangles.push([0, 1, 9]);
        assert!(matches!(
            m.validate(),
            Err(ModelError::VertexOutOfRange {
                triangle: 2,
                vertex: 9,
                ..
            })
        ));
        let mut m = quad();
        m.positions[1].x = f32::NAN;
        assert!(matches!(
            m.validate(),
            Err(ModelError::NonFinite { index: 1, .. })
        ));
        let mut m = quad();
        m.normals = vec![Vec3::Z];
        assert!(matches!(
            m.validate(),
            Err(ModelError::LengthMismatch { .. })
        ));
    }
}
