//! Our own 8-wide BVH and its traversal: obvhs's CWBVH topology (its SAH collapse of a PLOC
//! binary tree into nodes of up to 8 children) with each child's box stored exactly, in `f32`,
//! one array per plane, so a node's eight slab tests run as vector operations and no box is
//! unpacked from 8-bit planes on the way (obvhs's own traversal's hot spot). The traversals are
//! compiled for AVX2 as well as the baseline, the first call picking what the CPU has
//! (`multiversion`; [`simd_path`] says which).
//!
//! Box tests are conservative: a box is entered when its slab interval, its far end widened by
//! the rounding of its computation (PBRT's `2γ₃` bound, Pharr et al. §6.8), meets the ray's.
//! The boxes hold the caller's padded triangle boxes, so no triangle the `f64` leaf test
//! would hit is culled.

use glam::Vec3;
use multiversion::multiversion;
use obvhs::{aabb::Aabb, cwbvh::CwBvh};

use crate::hint::prefetch;

/// A slot's code: an internal child's node index, or (bit 31 set) a leaf's first primitive
/// in bits 0–27 and its primitive count in bits 28–30.
const LEAF: u32 = 1 << 31;
/// Primitives a tree may hold: a leaf's start must fit its 28 bits.
pub(super) const MAX_PRIMITIVES: usize = 1 << 28;

/// `2γ₃` with `γₙ = nε/(1 − nε)`, `ε` half an ulp of one: how far, relative to itself, a
/// far-plane distance may fall short of the exact one after the subtraction, the reciprocal
/// and the product.
const FAR_SLACK: f32 = 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// Stack entries held without allocating; deeper traversals spill to a vector.
const FIXED_STACK: usize = 96;

/// One node: its eight children's boxes (planes: min x, y, z, then max x, y, z; an empty slot
/// has an empty box, min +∞ and max −∞, which no ray enters) and their codes.
#[derive(Clone, Copy)]
#[repr(C, align(32))]
struct Node {
    planes: [[f32; 8]; 6],
    code: [u32; 8],
}

impl Node {
    /// Eight empty slots. An empty slot is never entered; were it, its code is a leaf of no
    /// primitives.
    const EMPTY: Node = Node {
        planes: [
            [f32::INFINITY; 8],
            [f32::INFINITY; 8],
            [f32::INFINITY; 8],
            [f32::NEG_INFINITY; 8],
            [f32::NEG_INFINITY; 8],
            [f32::NEG_INFINITY; 8],
        ],
        code: [LEAF; 8],
    };
}

/// The wide BVH: node 0 is the root.
#[derive(Clone)]
pub(super) struct WideBvh {
    nodes: Vec<Node>,
}

/// A ray prepared for the slab tests: origin, reciprocal direction (no zero component, so no
/// `0 · ∞`), and for each axis which plane row it enters a box through.
struct SlabRay {
    origin: [f32; 3],
    inv: [f32; 3],
    near: [usize; 3],
    far: [usize; 3],
}

impl SlabRay {
    fn new(origin: [f32; 3], dir: [f32; 3]) -> Self {
        let mut inv = [0.0; 3];
        let mut near = [0; 3];
        let mut far = [0; 3];
        for a in 0..3 {
            // A zero component becomes a tiny one of the same sign: the ray then crosses the
            // slab's planes at ±huge distances (or at 0 when it starts on one), never NaN
            // (the reciprocal is finite and non-zero; a plane is finite or, in an empty slot,
            // infinite).
            let d = if dir[a].abs() < 1e-30 {
                1e-30f32.copysign(dir[a])
            } else {
                dir[a]
            };
            inv[a] = 1.0 / d;
            (near[a], far[a]) = if inv[a] >= 0.0 {
                (a, a + 3)
            } else {
                (a + 3, a)
            };
        }
        SlabRay {
            origin,
            inv,
            near,
            far,
        }
    }

    /// Which of `node`'s children the ray enters within `t0 ≤ t ≤ t1` (bit `i` for child `i`),
    /// and each child's entry distance. A far end of −∞ (an empty slot, or a box wholly behind)
    /// widens to NaN, which compares false: not entered.
    #[inline(always)]
    fn hits(&self, node: &Node, t0: f32, t1: f32, entry: &mut [f32; 8]) -> u32 {
        let [ox, oy, oz] = self.origin;
        let [ix, iy, iz] = self.inv;
        let (nx, ny, nz) = (
            &node.planes[self.near[0]],
            &node.planes[self.near[1]],
            &node.planes[self.near[2]],
        );
        let (fx, fy, fz) = (
            &node.planes[self.far[0]],
            &node.planes[self.far[1]],
            &node.planes[self.far[2]],
        );
        let mut mask = 0;
        for i in 0..8 {
            let tn = max(
                max((nx[i] - ox) * ix, (ny[i] - oy) * iy),
                max((nz[i] - oz) * iz, t0),
            );
            let tf = min(
                min((fx[i] - ox) * ix, (fy[i] - oy) * iy),
                min((fz[i] - oz) * iz, t1),
            );
            entry[i] = tn;
            mask |= u32::from(tn <= tf + tf.abs() * FAR_SLACK) << i;
        }
        mask
    }
}

/// `a.max(b)` for values known not NaN, in one instruction.
#[inline(always)]
fn max(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

/// `a.min(b)` for values known not NaN, in one instruction.
#[inline(always)]
fn min(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
}

/// A traversal stack entry: a slot's code and the ray's entry distance into its box.
#[derive(Clone, Copy, Default)]
struct Entry {
    code: u32,
    t: f32,
}

/// A traversal stack: a fixed array, then a vector for deep trees.
struct Stack {
    fixed: [Entry; FIXED_STACK],
    len: usize,
    spill: Vec<Entry>,
}

impl Stack {
    fn new() -> Self {
        Stack {
            fixed: [Entry::default(); FIXED_STACK],
            len: 0,
            spill: Vec::new(),
        }
    }

    #[inline(always)]
    fn push(&mut self, e: Entry) {
        if self.len < FIXED_STACK {
            self.fixed[self.len] = e;
            self.len += 1;
        } else {
            self.spill.push(e);
        }
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<Entry> {
        if let Some(e) = self.spill.pop() {
            return Some(e);
        }
        self.len = self.len.checked_sub(1)?;
        Some(self.fixed[self.len])
    }
}

/// A leaf code's primitive range.
#[inline(always)]
fn leaf_range(code: u32) -> std::ops::Range<usize> {
    let start = (code & (MAX_PRIMITIVES as u32 - 1)) as usize;
    let count = ((code >> 28) & 7) as usize;
    start..start + count
}

impl WideBvh {
    /// The wide tree of `cw` (built over `aabbs`, indexed as the input primitives are) with
    /// exact child boxes, leaves numbering primitives by their position in
    /// `cw.primitive_indices`. `None` for a tree that is malformed (an index out of range, a
    /// node reached twice) or holds too many primitives for a leaf code.
    pub(super) fn from_cwbvh(cw: &CwBvh, aabbs: &[Aabb]) -> Option<WideBvh> {
        let order = &cw.primitive_indices;
        if cw.nodes.is_empty() || order.len() >= MAX_PRIMITIVES {
            return None;
        }
        // Nodes in depth-first order from the root; each reached once.
        let mut preorder = Vec::with_capacity(cw.nodes.len());
        let mut reached = vec![false; cw.nodes.len()];
        let mut todo = vec![0u32];
        while let Some(n) = todo.pop() {
            let seen = reached.get_mut(n as usize)?;
            if *seen {
                return None;
            }
            *seen = true;
            preorder.push(n);
            let node = &cw.nodes[n as usize];
            for ch in 0..8 {
                if !node.is_child_empty(ch) && !node.is_leaf(ch) {
                    todo.push(node.child_node_index(ch));
                }
            }
        }
        let empty = Node::EMPTY;
        let mut nodes = vec![empty; cw.nodes.len()];
        let mut boxes = vec![Aabb::empty(); cw.nodes.len()];
        // Children come after their parent in preorder: in reverse, every child's box is known
        // before its parent's.
        for &n in preorder.iter().rev() {
            let src = &cw.nodes[n as usize];
            let mut node = empty;
            let mut whole = Aabb::empty();
            for ch in 0..8 {
                if src.is_child_empty(ch) {
                    continue;
                }
                let (bx, code) = if src.is_leaf(ch) {
                    let (start, count) = src.child_primitives(ch);
                    let range = start as usize..start as usize + count as usize;
                    let mut bx = Aabb::empty();
                    for &p in order.get(range)? {
                        bx = bx.union(aabbs.get(p as usize)?);
                    }
                    (bx, LEAF | (count << 28) | start)
                } else {
                    let c = src.child_node_index(ch);
                    (boxes[c as usize], c)
                };
                for a in 0..3 {
                    node.planes[a][ch] = bx.min[a];
                    node.planes[a + 3][ch] = bx.max[a];
                }
                node.code[ch] = code;
                whole = whole.union(&bx);
            }
            nodes[n as usize] = node;
            boxes[n as usize] = whole;
        }
        Some(WideBvh { nodes })
    }
}

/// Prefetches a leaf's primitives.
#[inline(always)]
fn prefetch_leaf(prims: &[[Vec3; 3]], code: u32) {
    let r = leaf_range(code);
    prefetch(
        prims.as_ptr().wrapping_add(r.start),
        r.len() * size_of::<[Vec3; 3]>(),
    );
}

/// Prefetches a node.
#[inline(always)]
fn prefetch_node(bvh: &WideBvh, code: u32) {
    prefetch(
        bvh.nodes.as_ptr().wrapping_add(code as usize),
        size_of::<Node>(),
    );
}

/// Closest-hit traversal of `origin + t·dir` for `t_min ≤ t ≤ t_max`: `test(k)` tests
/// primitive `k` and returns the distance of a hit closer than any before, or infinity.
/// Children are visited nearest first; boxes beyond the closest hit so far are skipped.
/// `prims` are the primitives as `test` reads them: a leaf's are prefetched when its box is
/// entered (as is a child node's memory), so their cache lines load while the node's other
/// children are handled. Compiled per CPU feature set.
#[multiversion(targets("x86_64+avx2"))]
pub(super) fn closest(
    bvh: &WideBvh,
    (origin, dir): ([f32; 3], [f32; 3]),
    t_min: f32,
    t_max: f32,
    prims: &[[Vec3; 3]],
    test: &mut dyn FnMut(usize) -> f32,
) {
    let ray = SlabRay::new(origin, dir);
    let mut closest = t_max;
    let mut stack = Stack::new();
    let mut entry = [0.0; 8];
    let mut node = &bvh.nodes[0];
    loop {
        let mut mask = ray.hits(node, t_min, closest, &mut entry);
        // The hit children, pushed farthest first so the nearest is popped next.
        let base = stack.len;
        while mask != 0 {
            let i = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            let code = node.code[i];
            if code & LEAF != 0 {
                prefetch_leaf(prims, code);
            } else {
                prefetch_node(bvh, code);
            }
            stack.push(Entry { code, t: entry[i] });
        }
        sort_top(&mut stack, base);
        loop {
            let Some(e) = stack.pop() else {
                return;
            };
            if e.t > closest + closest.abs() * FAR_SLACK {
                continue;
            }
            if e.code & LEAF == 0 {
                node = &bvh.nodes[e.code as usize];
                break;
            }
            for k in leaf_range(e.code) {
                let t = test(k);
                if t < closest {
                    closest = t;
                }
            }
        }
    }
}

/// Any-hit traversal: whether `test(k)` holds for some primitive `k` of a leaf whose box the
/// ray enters within `t_min ≤ t ≤ t_max`; stops at the first. `prims` as for [`closest`].
/// Compiled per CPU feature set.
#[multiversion(targets("x86_64+avx2"))]
pub(super) fn any(
    bvh: &WideBvh,
    (origin, dir): ([f32; 3], [f32; 3]),
    t_min: f32,
    t_max: f32,
    prims: &[[Vec3; 3]],
    test: &mut dyn FnMut(usize) -> bool,
) -> bool {
    let ray = SlabRay::new(origin, dir);
    let mut stack = Stack::new();
    let mut entry = [0.0; 8];
    let mut node = &bvh.nodes[0];
    loop {
        let mut mask = ray.hits(node, t_min, t_max, &mut entry);
        let mut leaves = 0u32;
        while mask != 0 {
            let i = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            let code = node.code[i];
            if code & LEAF != 0 {
                prefetch_leaf(prims, code);
                leaves |= 1 << i;
            } else {
                prefetch_node(bvh, code);
                stack.push(Entry { code, t: 0.0 });
            }
        }
        while leaves != 0 {
            let i = leaves.trailing_zeros() as usize;
            leaves &= leaves - 1;
            if leaf_range(node.code[i]).any(&mut *test) {
                return true;
            }
        }
        let Some(e) = stack.pop() else {
            return false;
        };
        node = &bvh.nodes[e.code as usize];
    }
}

/// Which build of the traversals runs on this CPU: `"avx2"` or `"baseline"` (SSE2 on x86-64).
pub(super) fn simd_path() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        return "avx2";
    }
    "baseline"
}

/// Sorts the entries pushed since `base` (a length of the fixed part) so the nearest is on
/// top (insertion sort: at most eight, usually two or three). When any spilled to the vector
/// they are left in push order: the order only saves work, it decides no answer.
#[inline(always)]
fn sort_top(stack: &mut Stack, base: usize) {
    if !stack.spill.is_empty() || base >= stack.len {
        return;
    }
    let s = &mut stack.fixed[base..stack.len];
    for i in 1..s.len() {
        let e = s[i];
        let mut j = i;
        while j > 0 && s[j - 1].t < e.t {
            s[j] = s[j - 1];
            j -= 1;
        }
        s[j] = e;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Past its fixed part the stack spills to the vector and still pops last-in first-out;
    /// entries sorted after a push come off nearest first.
    #[test]
    fn stack_spills_and_pops_in_order() {
        let mut s = Stack::new();
        let n = 3 * FIXED_STACK as u32 + 5;
        for k in 0..n {
            s.push(Entry { code: k, t: 0.0 });
        }
        for k in (0..n).rev() {
            assert_eq!(s.pop().map(|e| e.code), Some(k));
        }
        assert!(s.pop().is_none());
        let base = s.len;
        for (code, t) in [(0, 2.0), (1, 0.5), (2, 3.0), (3, 1.0)] {
            s.push(Entry { code, t });
        }
        sort_top(&mut s, base);
        let order: Vec<u32> = std::iter::from_fn(|| s.pop().map(|e| e.code)).collect();
        assert_eq!(order, [1, 3, 0, 2]);
    }

    /// A slab test against boxes whose answers are known: a ray along +x (its y and z
    /// components zero, even −0) enters the boxes it passes through at their near faces, and
    /// none beside, behind, beyond `t1`, or in an empty slot.
    #[test]
    fn slab_test_enters_exactly_the_boxes_on_the_ray() {
        let mut node = Node::EMPTY;
        // (min, max) per child: ahead at x 2–3, beside it (y 1–2), behind (x −3 – −2),
        // straddling the origin, far ahead (x 50–51), ahead at x 4–5 and off-centre. (A box
        // whose face the ray runs along, its direction's component zero, may go either way:
        // the leaf boxes are padded, so no triangle lies on such a face.)
        let boxes = [
            ([2.0, -1.0, -1.0], [3.0, 1.0, 1.0]),
            ([2.0, 1.0, -1.0], [3.0, 2.0, 1.0]),
            ([-3.0, -1.0, -1.0], [-2.0, 1.0, 1.0]),
            ([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]),
            ([50.0, -1.0, -1.0], [51.0, 1.0, 1.0]),
            ([4.0, -0.5, -1.0], [5.0, 1.0, 0.25]),
        ];
        for (ch, (lo, hi)) in boxes.iter().enumerate() {
            for a in 0..3 {
                node.planes[a][ch] = lo[a];
                node.planes[a + 3][ch] = hi[a];
            }
        }
        for dir in [[1.0, 0.0, 0.0], [1.0, -0.0, -0.0]] {
            let ray = SlabRay::new([0.0; 3], dir);
            let mut entry = [0.0; 8];
            let mask = ray.hits(&node, 0.0, 10.0, &mut entry);
            assert_eq!(mask, 0b101001, "{dir:?}");
            assert_eq!((entry[0], entry[3], entry[5]), (2.0, 0.0, 4.0));
        }
        // Backwards, the box behind is entered at 2 and the one ahead not.
        let ray = SlabRay::new([0.0; 3], [-1.0, 0.0, 0.0]);
        let mut entry = [0.0; 8];
        assert_eq!(ray.hits(&node, 0.0, 10.0, &mut entry), 0b1100);
        assert_eq!(entry[2], 2.0);
    }
}
