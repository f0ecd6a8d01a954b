//! The acceleration structure under the ray caster: obvhs's compressed wide BVH (CWBVH: 8
//! children a node, child boxes quantized outwards to 8 bits) wherever its fixed traversal
//! stack holds the tree, its binary BVH otherwise. Traversal only: the leaves' triangles are
//! tested by the caller (the watertight test), through the callbacks.

use std::time::Duration;

use glam::{Vec3, Vec3A};
use obvhs::{
    BvhBuildParams,
    aabb::Aabb,
    bvh2::{Bvh2, builder::build_bvh2},
    cwbvh::{CwBvh, builder::build_cwbvh},
    ray::{Ray, RayHit},
};

/// obvhs's CWBVH node test starts every box at `t = 1e-4` (`cwbvh::node::EPSILON`, not public),
/// whatever the ray's `t_min`: a box the ray leaves before that is skipped. Wide traversals
/// therefore start their ray this far (and more, below) behind its origin.
const WIDE_NODE_T_MIN: f32 = 1e-4;

/// The CWBVH's traversal stack (`cwbvh::TRAVERSAL_STACK_SIZE`, not public) holds 32 node
/// groups, at most one a level; a full stack overwrites its top, which would lose a subtree.
/// Trees deeper than this use the binary BVH, whose stack grows.
const WIDE_MAX_DEPTH: usize = 28;

/// The structure a caster traverses.
#[derive(Clone)]
pub(super) enum Accel {
    Wide(CwBvh),
    Binary(Bvh2),
}

impl Accel {
    /// Builds over the primitives' boxes (the wide BVH only if `wide`): the structure, and the
    /// primitive order its leaves number primitives in (the callbacks get positions in it).
    pub(super) fn build(aabbs: &[Aabb], wide: bool) -> (Accel, Vec<u32>) {
        if wide {
            let tree = build_cwbvh(
                aabbs,
                BvhBuildParams::medium_build(),
                &mut Duration::default(),
            );
            if wide_depth(&tree).is_some_and(|d| d <= WIDE_MAX_DEPTH) {
                let order = tree.primitive_indices.clone();
                return (Accel::Wide(tree), order);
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

    /// Which structure is in use, in words (for reports).
    pub(super) fn name(&self) -> &'static str {
        match self {
            Accel::Wide(_) => "wide BVH (CWBVH)",
            Accel::Binary(_) => "binary BVH",
        }
    }

    /// Closest-hit traversal of `origin + t·dir` (unit `dir`) for `t_min < t ≤ t_max`: `test(k)`
    /// tests primitive `k` and returns the distance of a hit closer than any before, or
    /// infinity; boxes beyond the closest so far are skipped.
    pub(super) fn closest(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: f32,
        t_max: f32,
        mut test: impl FnMut(usize) -> f32,
    ) {
        let mut hit = RayHit::none();
        match self {
            Accel::Wide(b) => {
                let (ray, back) = wide_ray(origin, dir, t_min, t_max);
                b.ray_traverse(ray, &mut hit, |_, k| shifted(test(k), back));
            }
            Accel::Binary(b) => {
                let ray = Ray::new(origin.into(), dir.into(), t_min.max(0.0), t_max);
                b.ray_traverse(ray, &mut hit, |_, k| test(k));
            }
        }
    }

    /// Any-hit traversal: whether `test(k)` holds for some primitive `k` of a leaf the ray
    /// reaches within `t_min < t ≤ t_max`; stops at the first.
    pub(super) fn any(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: f32,
        t_max: f32,
        mut test: impl FnMut(usize) -> bool,
    ) -> bool {
        // A hit reports distance 0, inside any traversal ray's range; a miss infinity.
        let mut as_t = |k| if test(k) { 0.0 } else { f32::INFINITY };
        match self {
            Accel::Wide(b) => {
                let (ray, _) = wide_ray(origin, dir, t_min, t_max);
                !b.ray_traverse_miss(ray, |_, k| as_t(k))
            }
            Accel::Binary(b) => {
                let ray = Ray::new(origin.into(), dir.into(), t_min.max(0.0), t_max);
                !b.ray_traverse_miss(ray, |_, k| as_t(k))
            }
        }
    }
}

/// The traversal ray of a wide BVH and how far behind `origin` it starts: far enough that the
/// node test's own start (`WIDE_NODE_T_MIN`) falls before `t_min` (which may be negative), and
/// by more than the rounding of the shifted origin's coordinates.
///
/// A zero component of `dir` is made `+0.0`: the node test picks a child box's near plane by
/// the component's sign bit (`d < 0`) but its reciprocal from `signum` (−1 for `−0.0`), so a
/// `−0.0` would look at the far plane from the wrong side and miss every box.
fn wide_ray(origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> (Ray, f32) {
    let dir = dir + Vec3::ZERO;
    let back = 2.0 * WIDE_NODE_T_MIN
        + (-t_min).max(0.0)
        + 16.0 * f32::EPSILON * origin.abs().max_element();
    let start = Vec3A::from(origin - dir * back);
    (Ray::new(start, dir.into(), 0.0, t_max + back), back)
}

/// A distance along the caller's ray as one along the wide traversal's, rounded up so that no
/// box holding a nearer hit is skipped for rounding.
fn shifted(t: f32, back: f32) -> f32 {
    if t.is_finite() {
        (t + back).next_up()
    } else {
        t
    }
}

/// The number of levels of a CWBVH (1: the root alone), or `None` for a malformed tree (a child
/// index out of range, or more nodes reached than it holds).
fn wide_depth(b: &CwBvh) -> Option<usize> {
    if b.nodes.is_empty() {
        return None;
    }
    let mut deepest = 0;
    let mut reached = 0usize;
    let mut stack = vec![(0u32, 1usize)];
    while let Some((n, depth)) = stack.pop() {
        reached += 1;
        if reached > b.nodes.len() {
            return None;
        }
        let node = b.nodes.get(n as usize)?;
        deepest = deepest.max(depth);
        for ch in 0..8 {
            if !node.is_child_empty(ch) && !node.is_leaf(ch) {
                stack.push((node.child_node_index(ch), depth + 1));
            }
        }
    }
    Some(deepest)
}
