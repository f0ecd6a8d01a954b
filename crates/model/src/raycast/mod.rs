//! Ray casting against the scene mesh: a wide BVH for traversal (`accel`, `wide`), a
//! watertight ray–triangle test in `f64` for the leaves.
//!
//! obvhs's own `Triangle::intersect` is a Möller–Trumbore test whose source notes it is not
//! watertight (rays through shared edges can slip between triangles). The leaf test here is
//! therefore our own: Woop, Benthin and Wald, "Watertight ray/triangle intersection" (JCGT
//! 2013), evaluated in `f64` relative to the ray origin. Each edge function is computed from
//! the two edge vertices alone, so the two triangles sharing an edge get exactly opposite values
//! and a ray through the edge (or a shared vertex) hits at least one of them; `f64` keeps it
//! precise for scenes far from the origin.

mod accel;
mod wide;

use glam::{DVec3, Vec3, Vec3A};
use obvhs::aabb::Aabb;

use accel::Accel;

/// A ray's closest intersection with the mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Distance along the (normalized) ray direction.
    pub t: f32,
    /// Index of the triangle hit, in the input triangle list.
    pub triangle: u32,
    /// Barycentric weights of the triangle's vertices a, b, c at the hit (sum to 1).
    pub barycentric: [f32; 3],
    /// The hit point, computed from the barycentric weights (not from `t`) for precision.
    pub point: Vec3,
    /// Unit geometric normal `normalize((b − a) × (c − a))` of the triangle hit.
    pub geometric_normal: Vec3,
}

/// Ray caster over one mesh: closest hit and any-hit queries. `Send + Sync`; built once.
#[derive(Clone)]
pub struct RayCaster {
    /// `None` when no triangle can be hit (empty mesh or all degenerate).
    bvh: Option<Accel>,
    /// Triangle corners in BVH primitive order.
    tris: Vec<[Vec3; 3]>,
    /// Input index of each entry of `tris`.
    ids: Vec<u32>,
    /// Number of input triangles.
    count: usize,
    /// Largest absolute coordinate of any vertex (scale for offsets).
    magnitude: f32,
    /// Diagonal length of the mesh's bounding box.
    extent: f32,
}

impl std::fmt::Debug for RayCaster {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RayCaster")
            .field("triangles", &self.count)
            .field("hittable", &self.tris.len())
            .field("magnitude", &self.magnitude)
            .field("extent", &self.extent)
            .finish()
    }
}

/// Precomputed per-ray data of the watertight test (Woop, Benthin and Wald 2013), in `f64`:
/// the axes permuted so the direction's largest component is the third (`k`), the origin in
/// that order, and the shear taking the direction to +z.
struct WatertightRay {
    origin: [f64; 3],
    k: [usize; 3],
    sx: f64,
    sy: f64,
    sz: f64,
}

impl WatertightRay {
    fn new(origin: Vec3, dir: Vec3) -> Self {
        // Arrays, not `DVec3`, whose `Index` branches on the component: the axis picked
        // depends on the direction, so those branches mispredict.
        let d = dir.as_dvec3().to_array();
        let a = d.map(f64::abs);
        let kz = if a[0] >= a[1] && a[0] >= a[2] {
            0
        } else if a[1] >= a[2] {
            1
        } else {
            2
        };
        const NEXT: [usize; 3] = [1, 2, 0];
        let (kx, ky) = (NEXT[kz], NEXT[NEXT[kz]]);
        let (kx, ky) = if d[kz] < 0.0 { (ky, kx) } else { (kx, ky) };
        let o = origin.as_dvec3().to_array();
        WatertightRay {
            origin: [o[kx], o[ky], o[kz]],
            k: [kx, ky, kz],
            sx: d[kx] / d[kz],
            sy: d[ky] / d[kz],
            sz: 1.0 / d[kz],
        }
    }

    /// Corner `v` relative to the origin, in the permuted axes (array indexing: one compare a
    /// component, where a vector's `Index` branches three ways).
    #[inline(always)]
    fn relative(&self, v: Vec3) -> [f64; 3] {
        let v = v.to_array();
        let [kx, ky, kz] = self.k;
        [
            f64::from(v[kx]) - self.origin[0],
            f64::from(v[ky]) - self.origin[1],
            f64::from(v[kz]) - self.origin[2],
        ]
    }

    /// `(t, [wa, wb, wc])` of a hit with `t_min < t ≤ t_max`, else `None`. Degenerate triangles
    /// (zero determinant) never hit.
    fn intersect(&self, tri: &[Vec3; 3], t_min: f64, t_max: f64) -> Option<(f64, [f64; 3])> {
        let a = self.relative(tri[0]);
        let b = self.relative(tri[1]);
        let c = self.relative(tri[2]);
        let ax = a[0] - self.sx * a[2];
        let ay = a[1] - self.sy * a[2];
        let bx = b[0] - self.sx * b[2];
        let by = b[1] - self.sy * b[2];
        let cx = c[0] - self.sx * c[2];
        let cy = c[1] - self.sy * c[2];
        let u = cx * by - cy * bx;
        let v = ax * cy - ay * cx;
        let w = bx * ay - by * ax;
        // Mixed signs: the ray passes outside. Evaluated without short-circuits, so one
        // branch (on the whole answer) instead of one a comparison, whose outcomes are random.
        let mixed = ((u < 0.0) | (v < 0.0) | (w < 0.0)) & ((u > 0.0) | (v > 0.0) | (w > 0.0));
        if mixed {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let az = self.sz * a[2];
        let bz = self.sz * b[2];
        let cz = self.sz * c[2];
        let t = (u * az + v * bz + w * cz) / det;
        if t.is_nan() || t <= t_min || t > t_max {
            return None;
        }
        Some((t, [u / det, v / det, w / det]))
    }
}

/// Rays a batch query prepares at a time (bounding its scratch memory).
const BATCH: usize = 256;

/// A batch query's scratch: the valid rays of a chunk (unit directions) as the traversal takes
/// them, their watertight tests, and each one's index in the chunk.
#[derive(Default)]
struct RayBatch {
    rays: Vec<([f32; 3], [f32; 3])>,
    wrays: Vec<WatertightRay>,
    index: Vec<usize>,
}

impl RayBatch {
    /// Prepares `chunk`'s rays, leaving out those no query hits (a zero or non-finite ray).
    fn fill(&mut self, chunk: &[(Vec3, Vec3)]) {
        self.rays.clear();
        self.wrays.clear();
        self.index.clear();
        for (i, &(o, d)) in chunk.iter().enumerate() {
            if let Some(d) = unit_dir(o, d) {
                self.rays.push((o.into(), d.into()));
                self.wrays.push(WatertightRay::new(o, d));
                self.index.push(i);
            }
        }
    }
}

/// A normalized ray direction, or `None` for zero/non-finite input.
fn unit_dir(origin: Vec3, dir: Vec3) -> Option<Vec3> {
    if !origin.is_finite() || !dir.is_finite() {
        return None;
    }
    dir.try_normalize()
}

impl RayCaster {
    /// Builds the BVH over the mesh's triangles.
    ///
    /// Triangles with an out-of-range index, a non-finite corner, or zero area are kept in the
    /// count but can never be hit (they are left out of the BVH). Each triangle's box is padded
    /// by a few ulps of its coordinates so the `f32` box test of obvhs never culls a ray that
    /// the `f64` triangle test would hit.
    pub fn new(positions: &[Vec3], triangles: &[[u32; 3]]) -> Self {
        Self::build(positions, triangles, true)
    }

    /// [`Self::new`], with `wide` false forcing the binary BVH (which a tree too deep for the
    /// wide traversal gets), so tests reach both structures.
    fn build(positions: &[Vec3], triangles: &[[u32; 3]], wide: bool) -> Self {
        let mut tris = Vec::new();
        let mut ids = Vec::new();
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for (t, tri) in triangles.iter().enumerate() {
            let corners = tri.map(|v| positions.get(v as usize).copied());
            let [Some(a), Some(b), Some(c)] = corners else {
                continue;
            };
            if !(a.is_finite() && b.is_finite() && c.is_finite()) {
                continue;
            }
            let area2 = (b.as_dvec3() - a.as_dvec3()).cross(c.as_dvec3() - a.as_dvec3());
            if area2 == DVec3::ZERO {
                continue;
            }
            lo = lo.min(a.min(b).min(c));
            hi = hi.max(a.max(b).max(c));
            tris.push([a, b, c]);
            ids.push(t as u32);
        }
        let (magnitude, extent) = if tris.is_empty() {
            (0.0, 0.0)
        } else {
            (lo.abs().max(hi.abs()).max_element(), (hi - lo).length())
        };
        let bvh = if tris.is_empty() {
            None
        } else {
            let aabbs: Vec<Aabb> = tris
                .iter()
                .map(|[a, b, c]| {
                    let mn = a.min(*b).min(*c);
                    let mx = a.max(*b).max(*c);
                    let pad = 4.0 * f32::EPSILON * (mn.abs().max(mx.abs()).max_element())
                        + 1e-6 * (mx - mn).max_element()
                        + f32::MIN_POSITIVE;
                    Aabb::new(Vec3A::from(mn - pad), Vec3A::from(mx + pad))
                })
                .collect();
            Some(Accel::build(&aabbs, wide))
        };
        // Reorder triangles into BVH primitive order.
        let (bvh, tris, ids) = match bvh {
            Some((b, order)) => (
                Some(b),
                order.iter().map(|&k| tris[k as usize]).collect(),
                order.iter().map(|&k| ids[k as usize]).collect(),
            ),
            None => (None, tris, ids),
        };
        RayCaster {
            bvh,
            tris,
            ids,
            count: triangles.len(),
            magnitude,
            extent,
        }
    }

    /// The acceleration structure traversed, in words: the wide BVH and which build of its
    /// traversal runs (`"wide BVH (avx2)"` or `"(baseline)"`), or the binary one where the wide
    /// tree cannot be made; `"none"` for a mesh nothing can hit.
    pub fn structure(&self) -> &'static str {
        self.bvh.as_ref().map_or("none", Accel::name)
    }

    /// Number of triangles the caster was built over (including unhittable ones).
    pub fn triangle_count(&self) -> usize {
        self.count
    }

    /// Diagonal of the mesh's bounding box (0 for an empty mesh): the scene's size.
    pub fn scene_extent(&self) -> f32 {
        self.extent
    }

    /// The closest hit along `origin + t·dir` with `0 < t ≤ t_max` (distances along the
    /// normalized direction). `None` on a miss, or for a zero/non-finite ray or a NaN or
    /// non-positive `t_max`.
    pub fn closest_hit(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<Hit> {
        self.closest_hit_in(origin, dir, 0.0, t_max)
    }

    /// [`Self::closest_hit`] restricted to `t_min < t ≤ t_max`.
    pub fn closest_hit_in(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> Option<Hit> {
        let dir = unit_dir(origin, dir)?;
        let bvh = self.bvh.as_ref()?;
        if t_min.is_nan() || t_max.is_nan() || t_max <= t_min {
            return None;
        }
        let wray = WatertightRay::new(origin, dir);
        let mut best = None;
        bvh.closest((origin, dir), t_min, t_max, &self.tris, |k| {
            self.offer(&wray, k, (t_min, t_max), &mut best)
        });
        let (t, k, w) = best?;
        Some(self.hit(t, k, w))
    }

    /// The closest hits of many rays, `out[i]` the answer [`Self::closest_hit`] gives for
    /// `rays[i]` (origin, direction) within `0 < t ≤ t_max`. `out` is emptied first, so one
    /// buffer serves many calls. Several rays' traversals advance in turn (`cargo bench -p
    /// sslf-model --bench model -- --peers rays` times it beside one call a ray).
    pub fn closest_hits(&self, rays: &[(Vec3, Vec3)], t_max: f32, out: &mut Vec<Option<Hit>>) {
        out.clear();
        out.resize(rays.len(), None);
        let Some(bvh) = self.bvh.as_ref() else {
            return;
        };
        if t_max.is_nan() || t_max <= 0.0 {
            return;
        }
        let mut batch = RayBatch::default();
        let mut best = Vec::new();
        for (rays, out) in rays.chunks(BATCH).zip(out.chunks_mut(BATCH)) {
            batch.fill(rays);
            best.clear();
            best.resize(batch.rays.len(), None);
            bvh.closest_batch(&batch.rays, 0.0, t_max, &self.tris, |r, k| {
                self.offer(&batch.wrays[r], k, (0.0, t_max), &mut best[r])
            });
            for (&i, b) in batch.index.iter().zip(&best) {
                out[i] = b.map(|(t, k, w)| self.hit(t, k, w));
            }
        }
    }

    /// Tests stored triangle `k` for a closest-hit search within `t_min < t ≤ t_max`, keeping
    /// in `best` the closest hit so far exactly (`f64`): the hit's distance as the traversal
    /// takes it (`f32`), or infinity for none closer.
    #[inline(always)]
    fn offer(
        &self,
        wray: &WatertightRay,
        k: usize,
        (t_min, t_max): (f32, f32),
        best: &mut Option<(f64, usize, [f64; 3])>,
    ) -> f32 {
        let limit = best.map_or(t_max as f64, |b| b.0);
        match wray.intersect(&self.tris[k], t_min as f64, limit) {
            Some((t, w)) => {
                if best.is_none_or(|b| t < b.0) {
                    *best = Some((t, k, w));
                }
                t as f32
            }
            None => f32::INFINITY,
        }
    }

    /// The hit on stored triangle `k` at distance `t` with barycentric weights `w`.
    fn hit(&self, t: f64, k: usize, w: [f64; 3]) -> Hit {
        let [a, b, c] = self.tris[k];
        let p = a.as_dvec3() * w[0] + b.as_dvec3() * w[1] + c.as_dvec3() * w[2];
        Hit {
            t: t as f32,
            triangle: self.ids[k],
            barycentric: [w[0] as f32, w[1] as f32, w[2] as f32],
            point: p.as_vec3(),
            geometric_normal: (b - a).cross(c - a).normalize_or_zero(),
        }
    }

    /// Reference for [`Self::closest_hit`] without the BVH: every triangle tested with the same
    /// watertight test (for tests and benchmarks). Ties at equal `t` may name a different
    /// triangle than the BVH search.
    pub fn closest_hit_brute_force(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<Hit> {
        let dir = unit_dir(origin, dir)?;
        if t_max.is_nan() || t_max <= 0.0 {
            return None;
        }
        let wray = WatertightRay::new(origin, dir);
        let mut best: Option<(f64, usize, [f64; 3])> = None;
        for (k, tri) in self.tris.iter().enumerate() {
            let limit = best.map_or(t_max as f64, |b| b.0);
            if let Some((t, w)) = wray.intersect(tri, 0.0, limit) {
                if best.is_none_or(|b| t < b.0) {
                    best = Some((t, k, w));
                }
            }
        }
        let (t, k, w) = best?;
        Some(self.hit(t, k, w))
    }

    /// Whether anything is hit along `origin + t·dir` with `0 < t < t_max` (any-hit, stops at
    /// the first). A zero/non-finite ray or a NaN/non-positive `t_max` is never occluded.
    pub fn occluded(&self, origin: Vec3, dir: Vec3, t_max: f32) -> bool {
        self.occluded_in(origin, dir, 0.0, t_max)
    }

    /// [`Self::occluded`] restricted to `t_min < t < t_max`.
    pub fn occluded_in(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> bool {
        let Some(dir) = unit_dir(origin, dir) else {
            return false;
        };
        let Some(bvh) = self.bvh.as_ref() else {
            return false;
        };
        if t_min.is_nan() || t_max.is_nan() || t_max <= t_min {
            return false;
        }
        let wray = WatertightRay::new(origin, dir);
        // Strictly below t_max: an end point lying on a surface does not occlude itself.
        let limit = (t_max as f64).next_down();
        bvh.any((origin, dir), t_min, t_max, &self.tris, |k| {
            wray.intersect(&self.tris[k], t_min as f64, limit).is_some()
        })
    }

    /// Whether each of many rays is occluded, `out[i]` the answer [`Self::occluded`] gives for
    /// `rays[i]` (origin, direction) within `0 < t < t_max`. `out` is emptied first; the rays
    /// are traversed as [`Self::closest_hits`] traverses them.
    pub fn occlusions(&self, rays: &[(Vec3, Vec3)], t_max: f32, out: &mut Vec<bool>) {
        out.clear();
        out.resize(rays.len(), false);
        let Some(bvh) = self.bvh.as_ref() else {
            return;
        };
        if t_max.is_nan() || t_max <= 0.0 {
            return;
        }
        let limit = (t_max as f64).next_down();
        let mut batch = RayBatch::default();
        let mut answer = Vec::new();
        for (rays, out) in rays.chunks(BATCH).zip(out.chunks_mut(BATCH)) {
            batch.fill(rays);
            answer.clear();
            answer.resize(batch.rays.len(), false);
            let test = |r: usize, k| {
                batch.wrays[r]
                    .intersect(&self.tris[k], 0.0, limit)
                    .is_some()
            };
            bvh.any_batch(&batch.rays, 0.0, t_max, &self.tris, test, &mut answer);
            for (&i, &a) in batch.index.iter().zip(&answer) {
                out[i] = a;
            }
        }
    }

    /// Whether the segment from `a` (a probe) to `b` (a scene point) is blocked.
    ///
    /// Both ends may lie on surfaces (a scene point always does; a probe may stand on a
    /// floor), so hits within the scale-aware offset distance of an end need care: near `b`
    /// they are ignored (the point's own surface); near `a` they count only when the segment
    /// enters a surface through its front face (`dir · n < 0`), so a probe lying on a floor
    /// sees the room above it but not the space under the floor. Coincident ends are never
    /// occluded.
    pub fn segment_occluded(&self, a: Vec3, b: Vec3) -> bool {
        let d = b - a;
        let len = d.length();
        if !len.is_finite() || len == 0.0 {
            return false;
        }
        let (Some(dir), Some(bvh)) = (unit_dir(a, d), self.bvh.as_ref()) else {
            return false;
        };
        let ea = self.offset_distance(a);
        let eb = self.offset_distance(b);
        // Between the ends' offsets any hit blocks (strictly before `len − eb`).
        let middle = (ea + eb < len).then(|| (f64::from(ea), f64::from(len - eb).next_down()));
        // Near the probe end, from `−ea` to `near`, front-face entries only.
        let near = f64::from(ea.min(len - eb.min(len)));
        let (lo, hi) = (-f64::from(ea), middle.map_or(near, |m| m.1.max(near)));
        let wray = WatertightRay::new(a, dir);
        // One traversal for both ranges; the f64 test and the rules above decide. The
        // traversal's range is padded around the near one.
        let range = (
            lo as f32 * 2.0 - f32::MIN_POSITIVE,
            (len - eb).max(near as f32 * 2.0 + f32::MIN_POSITIVE),
        );
        bvh.any((a, dir), range.0, range.1, &self.tris, |k| {
            let tri = &self.tris[k];
            wray.intersect(tri, lo, hi).is_some_and(|(t, _)| {
                middle.is_some_and(|(m0, m1)| t > m0 && t <= m1)
                    || (t <= near && (tri[1] - tri[0]).cross(tri[2] - tri[0]).dot(dir) < 0.0)
            })
        })
    }

    /// The self-intersection offset distance at `p`: `8 ε (|p|∞ + scene size)`, about 8 ulps
    /// of the coordinates there, so it grows with their magnitude (a room 10 km from the
    /// origin, where an `f32` ulp is ~1 mm, gets ~1 cm; a 10 m room at the origin ~10 µm).
    pub fn offset_distance(&self, p: Vec3) -> f32 {
        let mag = if p.is_finite() {
            p.abs().max_element()
        } else {
            0.0
        };
        8.0 * f32::EPSILON * (mag + self.extent) + f32::MIN_POSITIVE
    }

    /// Origin offset off a surface along n that scales with the coordinates' magnitude (a room
    /// 10 km from the origin still works). `n` need not be unit; a zero or non-finite `n`
    /// returns `p` unchanged. Offset towards the side a ray will leave on (pass `-n` for rays
    /// going into the surface).
    pub fn offset_ray_origin(&self, p: Vec3, n: Vec3) -> Vec3 {
        match n.try_normalize() {
            Some(n) if p.is_finite() => p + n * self.offset_distance(p),
            _ => p,
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A closed axis-aligned box room [o, o + size], triangles facing inwards.
    pub(crate) fn box_room(o: Vec3, size: Vec3) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let mut p = Vec::new();
        for k in 0..8u32 {
            p.push(
                o + size * Vec3::new((k & 1) as f32, ((k >> 1) & 1) as f32, ((k >> 2) & 1) as f32),
            );
        }
        // Quads (inward-facing): -z floor, +z ceiling, -x, +x, -y, +y.
        let quads = [
            [1, 3, 2, 0],
            [6, 7, 5, 4],
            [2, 6, 4, 0],
            [5, 7, 3, 1],
            [4, 5, 1, 0],
            [3, 7, 6, 2],
        ];
        let mut t = Vec::new();
        for q in quads {
            t.push([q[0], q[1], q[2]]);
            t.push([q[0], q[2], q[3]]);
        }
        (p, t)
    }

    #[test]
    fn closest_hit_in_box_and_inward_normals() {
        let (p, t) = box_room(Vec3::ZERO, Vec3::new(4.0, 3.0, 2.5));
        let mesh = crate::mesh::Mesh {
            positions: p.clone(),
            normals: vec![],
            triangles: t.clone(),
        };
        assert_eq!(
            mesh.geometric_normal(0),
            Vec3::Z,
            "floor faces up, into the room"
        );
        let rc = RayCaster::new(&p, &t);
        assert_eq!(rc.triangle_count(), 12);
        let h = rc
            .closest_hit(Vec3::new(1.0, 1.0, 1.0), Vec3::Z, f32::INFINITY)
            .unwrap();
        assert!((h.t - 1.5).abs() < 1e-5);
        assert!((h.point - Vec3::new(1.0, 1.0, 2.5)).length() < 1e-5);
        assert!(
            (h.geometric_normal - -Vec3::Z).length() < 1e-6,
            "ceiling faces in"
        );
        assert!(h.triangle == 2 || h.triangle == 3);
        let s: f32 = h.barycentric.iter().sum();
        assert!((s - 1.0).abs() < 1e-5 && h.barycentric.iter().all(|w| *w >= 0.0));
        // t_max shorter than the wall: miss.
        assert!(
            rc.closest_hit(Vec3::new(1.0, 1.0, 1.0), Vec3::Z, 1.0)
                .is_none()
        );
        assert!(rc.occluded(Vec3::new(1.0, 1.0, 1.0), Vec3::X, 10.0));
        assert!(!rc.occluded(Vec3::new(1.0, 1.0, 1.0), Vec3::X, 2.9));
        assert!(rc.closest_hit(Vec3::ONE, Vec3::ZERO, 1.0).is_none());
        assert!(rc.closest_hit(Vec3::NAN, Vec3::X, 1.0).is_none());
        assert!(!rc.occluded(Vec3::ONE, Vec3::X, f32::NAN));
    }

    #[test]
    fn ray_caster_is_send_and_sync() {
        fn check<T: Send + Sync>() {}
        check::<RayCaster>();
        check::<Hit>();
    }

    #[test]
    fn empty_and_degenerate_meshes_never_hit() {
        let rc = RayCaster::new(&[], &[]);
        assert!(rc.closest_hit(Vec3::ZERO, Vec3::X, 1e9).is_none());
        assert!(!rc.occluded(Vec3::ZERO, Vec3::X, 1e9));
        let p = [Vec3::ZERO, Vec3::X, Vec3::X * 2.0, Vec3::Y];
        let rc = RayCaster::new(&p, &[[0, 1, 2], [0, 0, 3], [0, 1, 9]]);
        assert_eq!(rc.triangle_count(), 3);
        assert!(
            rc.closest_hit(Vec3::new(0.5, 0.0, 1.0), -Vec3::Z, 10.0)
                .is_none()
        );
        // A single valid triangle among degenerate ones is still hit, with its input index.
        let rc = RayCaster::new(&p, &[[0, 0, 3], [0, 1, 3]]);
        let h = rc
            .closest_hit(Vec3::new(0.25, 0.25, 1.0), -Vec3::Z, 10.0)
            .unwrap();
        assert_eq!(h.triangle, 1);
        assert!((h.t - 1.0).abs() < 1e-6);
        // Barycentric weights of a, b, c: point = 0.5·a + 0.25·b + 0.25·c.
        assert!((h.barycentric[0] - 0.5).abs() < 1e-6 && (h.barycentric[1] - 0.25).abs() < 1e-6);
        assert_eq!(h.geometric_normal, Vec3::Z);
    }

    /// Rays through a shared edge and a shared vertex of a fan must not slip through.
    #[test]
    fn watertight_shared_edges_and_vertices() {
        // A fan of 8 triangles around the origin in the z = 0 plane.
        let mut p = vec![Vec3::ZERO];
        for k in 0..8 {
            let a = k as f32 * std::f32::consts::TAU / 8.0;
            p.push(Vec3::new(a.cos(), a.sin(), 0.0));
        }
        let t: Vec<[u32; 3]> = (0..8).map(|k| [0, 1 + k, 1 + (k + 1) % 8]).collect();
        let rc = RayCaster::new(&p, &t);
        // Through the shared centre vertex, from many slanted directions.
        for k in 0..64 {
            let a = k as f32 * 0.1;
            let o = Vec3::new(a.cos(), a.sin(), 1.0) * 0.37;
            let d = -o;
            assert!(rc.closest_hit(o, d, 10.0).is_some(), "vertex ray {k}");
        }
        // Through points on each shared edge.
        for k in 0..8 {
            for s in [0.1f32, 0.333, 0.5, 0.9] {
                let e = p[1 + k] * s;
                let o = e + Vec3::new(0.013, -0.027, 1.0);
                assert!(rc.closest_hit(o, e - o, 10.0).is_some(), "edge {k} at {s}");
            }
        }
    }

    #[test]
    fn grazing_rays_and_offsets() {
        let (p, t) = box_room(Vec3::ZERO, Vec3::splat(2.0));
        let rc = RayCaster::new(&p, &t);
        // A ray skimming the floor from an offset origin hits the far wall, not the floor.
        let floor = Vec3::new(0.5, 1.0, 0.0);
        let o = rc.offset_ray_origin(floor, Vec3::Z);
        assert!(o.z > 0.0);
        let h = rc.closest_hit(o, Vec3::X, 10.0).unwrap();
        assert!((h.point.x - 2.0).abs() < 1e-4, "{h:?}");
        // Nearly grazing: 1e-4 rad downwards from 1 mm up hits the floor at ~10 m: beyond
        // the wall at x = 2, so the wall is hit.
        let d = Vec3::new(1.0, 0.0, -1e-4);
        let h = rc.closest_hit(Vec3::new(0.5, 1.0, 1e-3), d, 10.0).unwrap();
        assert!((h.point.x - 2.0).abs() < 1e-3);
        // Leaving the floor upwards does not hit the floor itself.
        let h = rc.closest_hit(o, Vec3::new(0.3, 0.1, 1.0), 10.0).unwrap();
        assert!(h.point.z > 1.0);
        assert_eq!(rc.offset_ray_origin(floor, Vec3::ZERO), floor);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(256))]
        /// A closed box is watertight: every ray from inside hits it, at a finite point on
        /// the box, including rays aimed exactly at edges and corners.
        #[test]
        fn prop_closed_box_never_leaks(
            o in (0.01f32..0.99, 0.01f32..0.99, 0.01f32..0.99),
            target in (0usize..8, 0.0f32..1.0, 0usize..3),
            far in proptest::bool::ANY,
        ) {
            let base = if far { Vec3::new(1.0e4, -2.0e4, 5.0e3) } else { Vec3::ZERO };
            let size = Vec3::new(3.0, 2.0, 2.5);
            let (p, t) = box_room(base, size);
            let rc = RayCaster::new(&p, &t);
            let origin = base + size * Vec3::new(o.0, o.1, o.2);
            // Aim at a corner, or at a point along an edge from that corner.
            let corner = p[target.0];
            let mut aim = corner;
            aim[target.2] = base[target.2] + size[target.2] * target.1;
            let h = rc.closest_hit(origin, aim - origin, f32::INFINITY);
            proptest::prop_assert!(h.is_some(), "leak towards {}", aim);
            let h = h.unwrap();
            proptest::prop_assert!(h.point.is_finite() && h.t > 0.0);
            let tol = if far { 2e-2 } else { 1e-4 };
            proptest::prop_assert!((h.point - aim).length() < tol * (1.0 + (aim - origin).length()), "{} vs {}", h.point, aim);
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        /// The BVH search finds exactly what testing every triangle finds, on random triangle
        /// soups (some degenerate), and any-hit agrees with closest-hit.
        #[test]
        fn prop_bvh_matches_brute_force(
            verts in proptest::collection::vec((-5.0f32..5.0, -5.0f32..5.0, -5.0f32..5.0), 3..60),
            tris in proptest::collection::vec((0u32..60, 0u32..60, 0u32..60), 1..80),
            rays in proptest::collection::vec(((-6.0f32..6.0, -6.0f32..6.0, -6.0f32..6.0), (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0)), 16),
        ) {
            let p: Vec<Vec3> = verts.iter().map(|v| Vec3::new(v.0, v.1, v.2)).collect();
            let t: Vec<[u32; 3]> = tris.iter().map(|t| [t.0 % p.len() as u32, t.1 % p.len() as u32, t.2 % p.len() as u32]).collect();
            for wide in [true, false] {
                let rc = RayCaster::build(&p, &t, wide);
                for &(o, d) in &rays {
                    let (o, d) = (Vec3::new(o.0, o.1, o.2), Vec3::new(d.0, d.1, d.2));
                    let a = rc.closest_hit(o, d, 20.0);
                    let b = rc.closest_hit_brute_force(o, d, 20.0);
                    proptest::prop_assert_eq!(a.is_some(), b.is_some());
                    if let (Some(a), Some(b)) = (a, b) {
                        proptest::prop_assert_eq!(a.t, b.t);
                        proptest::prop_assert!(a.point.is_finite() && a.barycentric.iter().all(|w| w.is_finite()));
                        proptest::prop_assert!(rc.occluded(o, d, a.t * 1.001 + 1e-6));
                        proptest::prop_assert!(!rc.occluded(o, d, a.t * 0.999));
                    }
                }
            }
        }
    }

    /// `n` random triangles (edges up to 0.8) with centres in a 10 m cube, from a linear
    /// congruential generator seeded with `seed`, and the generator, to draw on.
    fn random_soup(mut seed: u64, n: u32) -> (Vec<Vec3>, Vec<[u32; 3]>, impl FnMut() -> f32) {
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut p = Vec::new();
        let mut t = Vec::new();
        for k in 0..n {
            let c = Vec3::new(rnd(), rnd(), rnd()) * 10.0;
            for _ in 0..3 {
                p.push(c + (Vec3::new(rnd(), rnd(), rnd()) - 0.5) * 0.8);
            }
            t.push([3 * k, 3 * k + 1, 3 * k + 2]);
        }
        (p, t, rnd)
    }

    /// On a soup big enough for trees several levels deep, both structures find what testing
    /// every triangle finds, and any-hit agrees with it just short of and past each hit.
    #[test]
    fn deep_trees_match_brute_force() {
        let (p, t, mut rnd) = random_soup(0x9e37_79b9_7f4a_7c15, 3000);
        for wide in [true, false] {
            let rc = RayCaster::build(&p, &t, wide);
            let mut hits = 0;
            for _ in 0..3000 {
                let o = Vec3::new(rnd(), rnd(), rnd()) * 12.0 - 1.0;
                let d = Vec3::new(rnd(), rnd(), rnd()) - 0.5;
                let a = rc.closest_hit(o, d, 30.0);
                let b = rc.closest_hit_brute_force(o, d, 30.0);
                assert_eq!(a.map(|h| h.t), b.map(|h| h.t), "{wide} {o} {d}");
                if let Some(h) = a {
                    hits += 1;
                    assert!(rc.occluded(o, d, h.t * 1.0001));
                    assert!(!rc.occluded(o, d, h.t * 0.9999));
                }
            }
            // The soup fills a third of the rays' box: about a third hit (966 of 3000 here);
            // fewer would leave the hit checks above barely exercised.
            assert!(hits > 500, "{hits}");
        }
    }

    /// The batch queries answer every ray exactly as the one-ray queries do (the same hit,
    /// triangle and weights included), on both structures, over batches longer than a chunk
    /// and holding rays no query hits (zero direction, non-finite origin) among the rest; an
    /// invalid `t_max` answers every ray with a miss.
    #[test]
    fn batches_answer_as_single_rays() {
        let (p, t, mut rnd) = random_soup(0x2545_f491_4f6c_dd1d, 2000);
        let mut rays: Vec<(Vec3, Vec3)> = (0..3 * BATCH + 7)
            .map(|_| {
                let o = Vec3::new(rnd(), rnd(), rnd()) * 12.0 - 1.0;
                (o, Vec3::new(rnd(), rnd(), rnd()) - 0.5)
            })
            .collect();
        rays[3].1 = Vec3::ZERO;
        rays[BATCH + 1].0 = Vec3::NAN;
        rays[2 * BATCH].1 = Vec3::new(f32::INFINITY, 0.0, 0.0);
        for wide in [true, false] {
            let rc = RayCaster::build(&p, &t, wide);
            let (mut hits, mut occluded) = (Vec::new(), Vec::new());
            rc.closest_hits(&rays, 30.0, &mut hits);
            rc.occlusions(&rays, 2.0, &mut occluded);
            assert_eq!((hits.len(), occluded.len()), (rays.len(), rays.len()));
            for (i, &(o, d)) in rays.iter().enumerate() {
                assert_eq!(hits[i], rc.closest_hit(o, d, 30.0), "{wide} ray {i}");
                assert_eq!(occluded[i], rc.occluded(o, d, 2.0), "{wide} ray {i}");
            }
            // Both answers occur, so a batch answering all alike would fail.
            let n_hits = hits.iter().filter(|h| h.is_some()).count();
            let n_occ = occluded.iter().filter(|&&o| o).count();
            assert!(n_hits > 100 && n_hits < rays.len() - 100, "{n_hits}");
            assert!(n_occ > 50 && n_occ < rays.len() - 50, "{n_occ}");
            assert!(hits[3].is_none() && hits[BATCH + 1].is_none() && !occluded[3]);
            rc.closest_hits(&rays, f32::NAN, &mut hits);
            rc.occlusions(&rays, -1.0, &mut occluded);
            assert!(hits.iter().all(Option::is_none) && occluded.iter().all(|&o| !o));
            assert_eq!((hits.len(), occluded.len()), (rays.len(), rays.len()));
        }
    }

    /// Hits closer to the origin than obvhs's wide node test starts (1e-4) are found, on
    /// both structures, along axis-aligned rays (whose zero components are `-0.0` here).
    #[test]
    fn hits_just_ahead_of_the_origin() {
        let (p, t) = box_room(Vec3::ZERO, Vec3::splat(2.0));
        for wide in [true, false] {
            let rc = RayCaster::build(&p, &t, wide);
            assert_eq!(rc.structure().starts_with("wide BVH ("), wide);
            assert_eq!(rc.structure() == "binary BVH", !wide);
            for (o, d) in [
                (Vec3::new(0.5, 1.0, 1e-6), -Vec3::Z),
                (Vec3::new(2.0 - 3e-6, 1.0, 0.7), Vec3::X),
                (Vec3::new(0.3, 5e-5, 1.1), -Vec3::Y),
            ] {
                let h = rc.closest_hit(o, d, 10.0).expect("the wall just ahead");
                assert!(h.t < 1e-4 && h.t > 0.0, "{wide} {o} {d}: {h:?}");
                assert!(rc.occluded(o, d, 2e-4), "{wide} {o} {d}");
                assert!(!rc.occluded(o, d, h.t * 0.5), "{wide} {o} {d}");
            }
            // A probe lying on the floor does not see under it.
            let probe = Vec3::new(0.5, 1.0, 0.0);
            assert!(
                rc.segment_occluded(probe, Vec3::new(0.6, 1.0, -1.0)),
                "{wide}"
            );
            assert!(
                !rc.segment_occluded(probe, Vec3::new(0.6, 1.0, 1.0)),
                "{wide}"
            );
        }
    }

    /// A room 10 km from the origin: offsets still clear the surface and walls still block.
    #[test]
    fn huge_coordinate_offsets() {
        let o = Vec3::new(1.0e4, -1.0e4, 1.0e4);
        let (p, t) = box_room(o, Vec3::new(4.0, 3.0, 2.5));
        let rc = RayCaster::new(&p, &t);
        let floor = o + Vec3::new(1.3, 1.7, 0.0);
        let start = rc.offset_ray_origin(floor, Vec3::Z);
        assert!(start.z > floor.z, "offset survives f32 rounding");
        for k in 0..32 {
            let a = k as f32 * 0.19;
            let d = Vec3::new(a.cos(), a.sin(), 0.05);
            let h = rc.closest_hit(start, d, 100.0).unwrap();
            // Never the floor (normal +Z) we start on.
            assert!(h.geometric_normal.z <= 0.5, "self-hit at {k}: {h:?}");
        }
        // Straight up hits the ceiling 2.5 m above.
        let h = rc.closest_hit(start, Vec3::Z, 100.0).unwrap();
        assert!((h.point.z - (o.z + 2.5)).abs() < 5e-3);
        // Two floor points see each other; a point outside does not see in.
        let q = o + Vec3::new(3.1, 2.2, 0.0);
        assert!(!rc.segment_occluded(floor, q));
        assert!(rc.segment_occluded(floor + Vec3::Z, o + Vec3::new(-1.0, 1.0, 1.0)));
    }
}
