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

use crate::hint::prefetch_lines;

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

// A node, wherever its alignment puts it in a cache line, spans at most the four lines
// `prefetch_child` asks for.
const _: () = assert!(size_of::<Node>() + 64 - align_of::<Node>() <= 4 * 64);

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
/// `0 · ∞`), and for each axis whether it runs backwards (it then enters a box through the
/// max plane). The flag, not a plane index, is stored so the plane rows it picks are known to
/// be in range without a check.
struct SlabRay {
    origin: [f32; 3],
    inv: [f32; 3],
    back: [bool; 3],
}

impl SlabRay {
    fn new(origin: [f32; 3], dir: [f32; 3]) -> Self {
        let mut inv = [0.0; 3];
        let mut back = [false; 3];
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
            back[a] = inv[a] < 0.0;
        }
        SlabRay { origin, inv, back }
    }

    /// The plane row axis `a`'s slab is entered through (min for a forward component, max
    /// for a backward one) and the row it is left through.
    #[inline(always)]
    fn rows(&self, a: usize) -> (usize, usize) {
        let back = usize::from(self.back[a]);
        (a + 3 * back, a + 3 - 3 * back)
    }

    /// Which of `node`'s children the ray enters within `t0 ≤ t ≤ t1` (bit `i` for child `i`),
    /// and each child's entry distance. A far end of −∞ (an empty slot, or a box wholly behind)
    /// widens to NaN, which compares false: not entered.
    #[inline(always)]
    fn hits(&self, node: &Node, t0: f32, t1: f32, entry: &mut [f32; 8]) -> u32 {
        let [ox, oy, oz] = self.origin;
        let [ix, iy, iz] = self.inv;
        let ((nx, fx), (ny, fy), (nz, fz)) = (self.rows(0), self.rows(1), self.rows(2));
        let (nx, ny, nz) = (&node.planes[nx], &node.planes[ny], &node.planes[nz]);
        let (fx, fy, fz) = (&node.planes[fx], &node.planes[fy], &node.planes[fz]);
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

    /// Empties the stack, keeping its memory.
    fn clear(&mut self) {
        self.len = 0;
        self.spill.clear();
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

/// Prefetches a pushed child's memory: a node's, or a leaf's primitives', four cache lines
/// from its start (a node spans four; a leaf's three triangles at most three). The address is
/// selected, not branched to: whether a child is a leaf has no pattern to predict.
#[inline(always)]
fn prefetch_child(bvh: &WideBvh, prims: &[[Vec3; 3]], code: u32) {
    let node = bvh.nodes.as_ptr().wrapping_add(code as usize).cast::<u8>();
    let leaf = prims
        .as_ptr()
        .wrapping_add(leaf_range(code).start)
        .cast::<u8>();
    prefetch_lines(if code & LEAF != 0 { leaf } else { node }, 4);
}

/// A ray in a batch: origin and unit direction.
pub(super) type BatchRay = ([f32; 3], [f32; 3]);

/// Rays a batch traversal advances in turn, an entry each: an entry's memory, prefetched when
/// it was pushed, has the other lanes' steps to arrive in before it is read.
const LANES: usize = 4;

/// One ray's traversal in progress, advanced an entry (a node or a leaf) at a time:
/// closest-hit or any-hit.
struct Walk {
    ray: SlabRay,
    t_min: f32,
    /// The far end of the range searched: for a closest hit, the closest hit so far.
    t_max: f32,
    /// The entry to process next: a node's or a leaf's code. An entry is popped (its memory
    /// prefetched when it was pushed) at the end of one step and processed at the next, so in
    /// a batch the other lanes' steps run while its memory loads.
    next: u32,
    stack: Stack,
}

/// Where an any-hit walk stands after a step.
#[derive(Clone, Copy, PartialEq)]
enum AnyStep {
    /// An entry is left to process.
    Going,
    /// A primitive was hit.
    Hit,
    /// Nothing left: no hit.
    Missed,
}

impl Walk {
    fn new((origin, dir): BatchRay, t_min: f32, t_max: f32) -> Self {
        Walk {
            ray: SlabRay::new(origin, dir),
            t_min,
            t_max,
            next: 0,
            stack: Stack::new(),
        }
    }

    /// Starts the walk over for another ray, reusing the stack.
    fn restart(&mut self, (origin, dir): BatchRay, t_min: f32, t_max: f32) {
        self.ray = SlabRay::new(origin, dir);
        self.t_min = t_min;
        self.t_max = t_max;
        self.next = 0;
        self.stack.clear();
    }

    /// A closest-hit step: processes the next entry (a leaf's primitives tested with `test`,
    /// as for [`closest`]; a node's children tested and the entered ones pushed, nearest on
    /// top), then pops the next entry not beyond the closest hit so far. False when nothing
    /// is left: the walk is over. A child's memory (a node's, or a leaf's primitives) is
    /// prefetched when it is pushed.
    #[inline(always)]
    fn closest_step(
        &mut self,
        bvh: &WideBvh,
        prims: &[[Vec3; 3]],
        mut test: impl FnMut(usize) -> f32,
    ) -> bool {
        if self.next & LEAF != 0 {
            for k in leaf_range(self.next) {
                let t = test(k);
                if t < self.t_max {
                    self.t_max = t;
                }
            }
        } else {
            let node = &bvh.nodes[self.next as usize];
            let mut entry = [0.0; 8];
            let mut mask = self.ray.hits(node, self.t_min, self.t_max, &mut entry);
            // The hit children, pushed farthest first so the nearest is popped next.
            let base = self.stack.len;
            while mask != 0 {
                let i = mask.trailing_zeros() as usize & 7;
                mask &= mask - 1;
                let code = node.code[i];
                prefetch_child(bvh, prims, code);
                self.stack.push(Entry { code, t: entry[i] });
            }
            sort_top(&mut self.stack, base);
        }
        loop {
            let Some(e) = self.stack.pop() else {
                return false;
            };
            if e.t <= self.t_max + self.t_max.abs() * FAR_SLACK {
                self.next = e.code;
                return true;
            }
        }
    }

    /// An any-hit step: processes the next entry (a leaf's primitives tested with `test(k)`,
    /// whether primitive `k` is hit; a node's children tested and the entered ones pushed,
    /// leaves on top), then pops the next.
    #[inline(always)]
    fn any_step(
        &mut self,
        bvh: &WideBvh,
        prims: &[[Vec3; 3]],
        mut test: impl FnMut(usize) -> bool,
    ) -> AnyStep {
        if self.next & LEAF != 0 {
            if leaf_range(self.next).any(&mut test) {
                return AnyStep::Hit;
            }
        } else {
            let node = &bvh.nodes[self.next as usize];
            let mut entry = [0.0; 8];
            let hit = self.ray.hits(node, self.t_min, self.t_max, &mut entry);
            let leaves = node
                .code
                .iter()
                .enumerate()
                .fold(0u32, |m, (i, &c)| m | (u32::from(c & LEAF != 0) << i));
            // Nodes first, then leaves, so the leaves (which may end the walk) pop first.
            for mut mask in [hit & !leaves, hit & leaves] {
                while mask != 0 {
                    let i = mask.trailing_zeros() as usize & 7;
                    mask &= mask - 1;
                    let code = node.code[i];
                    prefetch_child(bvh, prims, code);
                    self.stack.push(Entry { code, t: 0.0 });
                }
            }
        }
        match self.stack.pop() {
            Some(e) => {
                self.next = e.code;
                AnyStep::Going
            }
            None => AnyStep::Missed,
        }
    }
}

/// Walks every ray of `rays` over `t_min ≤ t ≤ t_max`, [`LANES`] of them advanced in turn:
/// `step(walk, r)` advances ray `r`'s walk an entry, returning its answer once the walk is
/// over, which `finish(r, answer)` takes; a lane whose ray is done starts the next.
#[inline(always)]
fn in_lanes<A>(
    rays: &[BatchRay],
    (t_min, t_max): (f32, f32),
    mut step: impl FnMut(&mut Walk, usize) -> Option<A>,
    mut finish: impl FnMut(usize, A),
) {
    let mut lanes: [Option<(usize, Walk)>; LANES] = Default::default();
    let mut next = 0;
    for lane in &mut lanes {
        if let Some(&ray) = rays.get(next) {
            *lane = Some((next, Walk::new(ray, t_min, t_max)));
            next += 1;
        }
    }
    let mut live = lanes.iter().filter(|l| l.is_some()).count();
    while live > 0 {
        for lane in &mut lanes {
            let Some((r, walk)) = lane else {
                continue;
            };
            let Some(answer) = step(walk, *r) else {
                continue;
            };
            finish(*r, answer);
            match rays.get(next) {
                Some(&ray) => {
                    walk.restart(ray, t_min, t_max);
                    *r = next;
                    next += 1;
                }
                None => {
                    *lane = None;
                    live -= 1;
                }
            }
        }
    }
}

/// Closest-hit traversal of `origin + t·dir` for `t_min ≤ t ≤ t_max`: `test(k)` tests
/// primitive `k` and returns the distance of a hit closer than any before, or infinity.
/// `prims` are the primitives as `test` reads them (for prefetching). Compiled per CPU
/// feature set.
#[multiversion(targets("x86_64+avx2"))]
pub(super) fn closest(
    bvh: &WideBvh,
    ray: BatchRay,
    t_min: f32,
    t_max: f32,
    prims: &[[Vec3; 3]],
    test: &mut dyn FnMut(usize) -> f32,
) {
    let mut walk = Walk::new(ray, t_min, t_max);
    while walk.closest_step(bvh, prims, &mut *test) {}
}

/// [`closest`] for every ray of `rays`, several advanced in turn: `test(r, k)` tests
/// primitive `k` for ray `r` (its index in `rays`) as `test(k)` does for one ray. Compiled
/// per CPU feature set.
#[multiversion(targets("x86_64+avx2"))]
pub(super) fn closest_batch(
    bvh: &WideBvh,
    rays: &[BatchRay],
    t_min: f32,
    t_max: f32,
    prims: &[[Vec3; 3]],
    test: &mut dyn FnMut(usize, usize) -> f32,
) {
    in_lanes(
        rays,
        (t_min, t_max),
        |walk, r| (!walk.closest_step(bvh, prims, |k| test(r, k))).then_some(()),
        |_, ()| {},
    );
}

/// Any-hit traversal: whether `test(k)` holds for some primitive `k` of a leaf whose box the
/// ray enters within `t_min ≤ t ≤ t_max`; stops at the first. `prims` as for [`closest`].
/// Compiled per CPU feature set.
#[multiversion(targets("x86_64+avx2"))]
pub(super) fn any(
    bvh: &WideBvh,
    ray: BatchRay,
    t_min: f32,
    t_max: f32,
    prims: &[[Vec3; 3]],
    test: &mut dyn FnMut(usize) -> bool,
) -> bool {
    let mut walk = Walk::new(ray, t_min, t_max);
    loop {
        match walk.any_step(bvh, prims, &mut *test) {
            AnyStep::Going => {}
            AnyStep::Hit => return true,
            AnyStep::Missed => return false,
        }
    }
}

/// [`any`] for every ray of `rays`, several advanced in turn: `test(r, k)` whether primitive
/// `k` blocks ray `r`; `answer[r]` is set to ray `r`'s answer (`answer` as long as `rays`).
/// Compiled per CPU feature set.
#[multiversion(targets("x86_64+avx2"))]
pub(super) fn any_batch(
    bvh: &WideBvh,
    rays: &[BatchRay],
    t_min: f32,
    t_max: f32,
    prims: &[[Vec3; 3]],
    test: &mut dyn FnMut(usize, usize) -> bool,
    answer: &mut [bool],
) {
    in_lanes(
        rays,
        (t_min, t_max),
        |walk, r| match walk.any_step(bvh, prims, |k| test(r, k)) {
            AnyStep::Going => None,
            step => Some(step == AnyStep::Hit),
        },
        |r, hit| {
            if let Some(a) = answer.get_mut(r) {
                *a = hit;
            }
        },
    );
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
