//! The acceleration structure under the ray caster: our wide BVH ([`super::wide`]: obvhs's
//! CWBVH topology, exact `f32` child boxes, our own traversal), or obvhs's binary BVH where the
//! wide tree cannot be made (a malformed collapse, or more primitives than a leaf code holds).
//! Traversal only: the leaves' triangles are tested by the caller (the watertight test),
//! through the callbacks.

use std::time::Duration;

use glam::Vec3;
use obvhs::{
    BvhBuildParams,
    aabb::Aabb,
    bvh2::{Bvh2, builder::build_bvh2},
    cwbvh::builder::build_cwbvh,
    ray::{Ray, RayHit},
};

use super::wide::{self, BatchRay, MAX_PRIMITIVES, WideBvh, simd_path};

/// How the wide tree is built: obvhs's medium preset with reinsertion run over the whole
/// tree (ratio 1.0, as in its slowest preset, against the medium preset's 0.05). Reinsertion
/// moves subtrees to where they lower the tree's surface-area cost, which rays pay in boxes
/// tested; the build takes about four times as long. `cargo bench -p sslf-model --bench model
/// -- --peers rays` prints both the build's time and the rays' rate.
const WIDE_BUILD: BvhBuildParams = BvhBuildParams {
    reinsertion_batch_ratio: 1.0,
    ..BvhBuildParams::medium_build()
};

/// The structure a caster traverses.
#[derive(Clone)]
pub(super) enum Accel {
    Wide(WideBvh),
    Binary(Bvh2),
}

impl Accel {
    /// Builds over the primitives' boxes (the wide BVH only if `wide`): the structure, and the
    /// primitive order its leaves number primitives in (the callbacks get positions in it).
    pub(super) fn build(aabbs: &[Aabb], wide: bool) -> (Accel, Vec<u32>) {
        if wide && aabbs.len() < MAX_PRIMITIVES {
            let tree = build_cwbvh(aabbs, WIDE_BUILD, &mut Duration::default());
            if let Some(w) = WideBvh::from_cwbvh(&tree, aabbs) {
                return (Accel::Wide(w), tree.primitive_indices);
            }
        }
        let binary = build_bvh2(
            aabbs,
            BvhBuildParams::fast_build(),
            &mut Duration::default(),
        );
        let order = binary.primitive_indices.clone();
        (Accel::Binary(binary), order)
    }

    /// Which structure is in use, and for the wide one which build of its traversal runs, in
    /// words (for reports).
    pub(super) fn name(&self) -> &'static str {
        match (self, simd_path()) {
            (Accel::Wide(_), "avx2") => "wide BVH (avx2)",
            (Accel::Wide(_), _) => "wide BVH (baseline)",
            (Accel::Binary(_), _) => "binary BVH",
        }
    }

    /// Closest-hit traversal of `origin + t·dir` (unit `dir`) for `t_min < t ≤ t_max`: `test(k)`
    /// tests primitive `k` (of `prims`, in the structure's order) and returns the distance of a
    /// hit closer than any before, or infinity; boxes beyond the closest so far are skipped.
    pub(super) fn closest(
        &self,
        (origin, dir): (Vec3, Vec3),
        t_min: f32,
        t_max: f32,
        prims: &[[Vec3; 3]],
        mut test: impl FnMut(usize) -> f32,
    ) {
        match self {
            Accel::Wide(b) => wide::closest(
                b,
                (origin.into(), dir.into()),
                t_min,
                t_max,
                prims,
                &mut test,
            ),
            Accel::Binary(b) => {
                let ray = Ray::new(origin.into(), dir.into(), t_min.max(0.0), t_max);
                b.ray_traverse(ray, &mut RayHit::none(), |_, k| test(k));
            }
        }
    }

    /// Any-hit traversal: whether `test(k)` holds for some primitive `k` of a leaf the ray
    /// reaches within `t_min < t ≤ t_max`; stops at the first.
    pub(super) fn any(
        &self,
        (origin, dir): (Vec3, Vec3),
        t_min: f32,
        t_max: f32,
        prims: &[[Vec3; 3]],
        mut test: impl FnMut(usize) -> bool,
    ) -> bool {
        match self {
            Accel::Wide(b) => wide::any(
                b,
                (origin.into(), dir.into()),
                t_min,
                t_max,
                prims,
                &mut test,
            ),
            Accel::Binary(b) => {
                // A hit reports distance 0, inside any traversal ray's range; a miss infinity.
                let mut as_t = |k| if test(k) { 0.0 } else { f32::INFINITY };
                let ray = Ray::new(origin.into(), dir.into(), t_min.max(0.0), t_max);
                !b.ray_traverse_miss(ray, |_, k| as_t(k))
            }
        }
    }
    /// [`Self::closest`] for every ray of `rays` (unit directions), in an order of the
    /// structure's choosing: `test(r, k)` tests primitive `k` for ray `r` (its index in
    /// `rays`). The wide tree advances several rays in turn; the binary one takes them one
    /// by one.
    pub(super) fn closest_batch(
        &self,
        rays: &[BatchRay],
        t_min: f32,
        t_max: f32,
        prims: &[[Vec3; 3]],
        mut test: impl FnMut(usize, usize) -> f32,
    ) {
        match self {
            Accel::Wide(b) => wide::closest_batch(b, rays, t_min, t_max, prims, &mut test),
            Accel::Binary(_) => {
                for (r, &(o, d)) in rays.iter().enumerate() {
                    self.closest((o.into(), d.into()), t_min, t_max, prims, |k| test(r, k));
                }
            }
        }
    }

    /// [`Self::any`] for every ray of `rays`: `test(r, k)` whether primitive `k` blocks ray
    /// `r`; `answer[r]` is set to ray `r`'s answer (`answer` as long as `rays`).
    pub(super) fn any_batch(
        &self,
        rays: &[BatchRay],
        t_min: f32,
        t_max: f32,
        prims: &[[Vec3; 3]],
        mut test: impl FnMut(usize, usize) -> bool,
        answer: &mut [bool],
    ) {
        match self {
            Accel::Wide(b) => wide::any_batch(b, rays, t_min, t_max, prims, &mut test, answer),
            Accel::Binary(_) => {
                for ((r, &(o, d)), a) in rays.iter().enumerate().zip(answer) {
                    *a = self.any((o.into(), d.into()), t_min, t_max, prims, |k| test(r, k));
                }
            }
        }
    }
}
