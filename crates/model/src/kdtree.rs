//! The probe kd-tree (conventions.md §6, `implicit-median-v1`): pointer-free arrays of probe
//! indices in tree order, with each slot's position and split axis.
//!
//! Searches run over borrowed slices ([`KdTreeView`]) so they work straight from memory-mapped
//! arrays; [`KdTree`] owns the arrays it builds. [`knn_brute_force`] is the reference.

use glam::Vec3;

use crate::error::ModelError;

/// The layout name stored with trees (conventions.md §6).
pub const LAYOUT: &str = "implicit-median-v1";

/// A search result: a probe number and its squared distance to the query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbor {
    /// The probe number (row in the probe arrays).
    pub probe: u32,
    /// Squared Euclidean distance to the query (`f32`, computed as Σ (qᵢ − pᵢ)²).
    pub dist2: f32,
}

impl Neighbor {
    /// Euclidean distance.
    pub fn distance(&self) -> f32 {
        self.dist2.sqrt()
    }
}

fn dist2(a: [f32; 3], b: [f32; 3]) -> f32 {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    let dz = a[2] - b[2];
    dx * dx + dy * dy + dz * dz
}

/// An owned kd-tree over probe positions.
#[derive(Clone, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct KdTree {
    /// Position of the probe held at each slot (tree order).
    pub pos: Vec<[f32; 3]>,
    /// Probe number held at each slot: a permutation of `0..n`.
    pub index: Vec<u32>,
    /// Split axis (0, 1, 2) of each slot.
    pub axis: Vec<u8>,
}

impl KdTree {
    /// Builds the tree over `positions` (probe `i` at `positions[i]`): the root of range
    /// `[lo, hi)` is slot `lo + ⌊(hi − lo)/2⌋`, split on the axis of the range's largest extent
    /// (the reference writer's choice). An error for a non-finite position.
    pub fn build(positions: &[[f32; 3]]) -> Result<KdTree, ModelError> {
        if let Some(i) = positions
            .iter()
            .position(|p| !p.iter().all(|v| v.is_finite()))
        {
            return Err(ModelError::NonFinite {
                what: "probe positions",
                index: i,
            });
        }
        if positions.len() > u32::MAX as usize {
            return Err(ModelError::InvalidArgument {
                what: "probe positions",
                reason: "more than u32::MAX probes".into(),
            });
        }
        let n = positions.len();
        let mut index: Vec<u32> = (0..n as u32).collect();
        let mut axis = vec![0u8; n];
        // Explicit stack of ranges: no recursion depth concerns.
        let mut stack = vec![(0usize, n)];
        while let Some((lo, hi)) = stack.pop() {
            if lo >= hi {
                continue;
            }
            let mut mn = [f32::INFINITY; 3];
            let mut mx = [f32::NEG_INFINITY; 3];
            for &i in &index[lo..hi] {
                let p = positions[i as usize];
                for k in 0..3 {
                    mn[k] = mn[k].min(p[k]);
                    mx[k] = mx[k].max(p[k]);
                }
            }
            let ext = [mx[0] - mn[0], mx[1] - mn[1], mx[2] - mn[2]];
            let ax = if ext[0] >= ext[1] && ext[0] >= ext[2] {
                0
            } else if ext[1] >= ext[2] {
                1
            } else {
                2
            };
            let m = lo + (hi - lo) / 2;
            index[lo..hi].select_nth_unstable_by(m - lo, |&a, &b| {
                positions[a as usize][ax].total_cmp(&positions[b as usize][ax])
            });
            axis[m] = ax as u8;
            stack.push((lo, m));
            stack.push((m + 1, hi));
        }
        let pos = index.iter().map(|&i| positions[i as usize]).collect();
        Ok(KdTree { pos, index, axis })
    }

    /// A borrowed view for searching.
    pub fn view(&self) -> KdTreeView<'_> {
        KdTreeView {
            pos: &self.pos,
            index: &self.index,
            axis: &self.axis,
        }
    }

    /// Number of probes.
    pub fn len(&self) -> usize {
        self.index.len()
    }

    /// Whether the tree holds no probes.
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }
}

/// A kd-tree over borrowed arrays (e.g. memory-mapped from a file).
#[derive(Clone, Copy, Debug)]
pub struct KdTreeView<'a> {
    pos: &'a [[f32; 3]],
    index: &'a [u32],
    axis: &'a [u8],
}

impl<'a> KdTreeView<'a> {
    /// Wraps stored arrays after the cheap checks searching relies on to never panic: equal
    /// lengths, axes in {0, 1, 2}, finite positions. (A wrong ordering gives wrong answers, not
    /// a panic; the container's reader checks the full layout, `sslf_field::StoredKdTree::view`.)
    pub fn new(pos: &'a [[f32; 3]], index: &'a [u32], axis: &'a [u8]) -> Result<Self, ModelError> {
        let n = pos.len();
        if index.len() != n || axis.len() != n {
            return Err(ModelError::InvalidKdTree(format!(
                "array lengths differ: pos {n}, index {}, axis {}",
                index.len(),
                axis.len()
            )));
        }
        if u32::try_from(n).is_err() {
            return Err(ModelError::InvalidKdTree(format!(
                "{n} slots: more than u32::MAX"
            )));
        }
        if let Some(s) = axis.iter().position(|&a| a > 2) {
            return Err(ModelError::InvalidKdTree(format!(
                "axis {} at slot {s}",
                axis[s]
            )));
        }
        if let Some(s) = pos.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
            return Err(ModelError::InvalidKdTree(format!(
                "non-finite position at slot {s}"
            )));
        }
        Ok(KdTreeView { pos, index, axis })
    }

    /// Number of probes.
    pub fn len(&self) -> usize {
        self.index.len()
    }

    /// Whether the tree holds no probes.
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// The `k` nearest probes with distance strictly below `max_distance`, nearest first
    /// (ties broken by probe number), written into `out` (cleared first). Exact: identical to
    /// [`knn_brute_force`]. A non-finite query, `k = 0` or a non-positive/NaN `max_distance`
    /// gives no result; an infinite `max_distance` means no limit.
    pub fn knn(&self, q: Vec3, k: usize, max_distance: f32, out: &mut Vec<Neighbor>) {
        out.clear();
        if k == 0
            || self.index.is_empty()
            || !q.is_finite()
            || max_distance.is_nan()
            || max_distance <= 0.0
        {
            return;
        }
        let limit = if max_distance.is_infinite() {
            f32::INFINITY
        } else {
            max_distance * max_distance
        };
        // One comparison rejects both a candidate past the k-th best and one at or past the
        // limit: the bound starts just below the limit (the strict radius) and, once `k` are
        // held, is the k-th best's distance, itself below the limit.
        let bound = limit.next_down();
        if k <= FEW {
            let mut s = self.search(
                q,
                FewBest {
                    items: [Neighbor {
                        probe: 0,
                        dist2: 0.0,
                    }; FEW],
                    len: 0,
                    k,
                    bound,
                },
            );
            s.run();
            out.extend_from_slice(&s.best.items[..s.best.len]);
        } else {
            self.search(q, ManyBest { out, k, bound }).run();
        }
    }

    fn search<B: Best>(&self, q: Vec3, best: B) -> Search<'a, B> {
        Search {
            pos: self.pos,
            index: self.index,
            axis: self.axis,
            q: q.to_array(),
            best,
        }
    }

    /// All probes with distance strictly below `max_distance`, nearest first (a radius
    /// search: [`Self::knn`] with no count limit).
    pub fn within(&self, q: Vec3, max_distance: f32, out: &mut Vec<Neighbor>) {
        self.knn(q, usize::MAX, max_distance, out);
    }

    /// Convenience form of [`Self::knn`] returning a new vector.
    pub fn knn_vec(&self, q: Vec3, k: usize, max_distance: f32) -> Vec<Neighbor> {
        let mut out = Vec::with_capacity(k.min(64));
        self.knn(q, k, max_distance, &mut out);
        out
    }
}

/// Ranges this short are scanned rather than split further.
const LEAF: usize = 8;

/// Whether `a` comes before `b` in the result order: by distance, then by probe number.
fn before(a: &Neighbor, b: &Neighbor) -> bool {
    a.dist2 < b.dist2 || (a.dist2 == b.dist2 && a.probe < b.probe)
}

/// The best candidates found so far, in result order, at most `k` of them.
trait Best {
    /// A candidate farther than this (squared) cannot be among the results.
    fn bound(&self) -> f32;
    /// Takes a candidate within the bound, dropping the last if `k` are held.
    fn insert(&mut self, cand: Neighbor);
}

/// Results kept on the stack: the usual `k` (1 to [`FEW`]: the reader asks for up to
/// `max(4k, 16)` candidates, 32 at the sample's k = 8).
const FEW: usize = 32;

struct FewBest {
    items: [Neighbor; FEW],
    len: usize,
    k: usize,
    bound: f32,
}

impl Best for FewBest {
    #[inline(always)]
    fn bound(&self) -> f32 {
        self.bound
    }

    #[inline(never)]
    fn insert(&mut self, cand: Neighbor) {
        if self.len >= self.k {
            if !before(&cand, &self.items[self.k - 1]) {
                return;
            }
            self.len = self.k - 1;
        }
        let mut i = self.len;
        while i > 0 && before(&cand, &self.items[i - 1]) {
            self.items[i] = self.items[i - 1];
            i -= 1;
        }
        self.items[i] = cand;
        self.len += 1;
        if self.len == self.k {
            self.bound = self.items[self.k - 1].dist2;
        }
    }
}

/// Results of any count, straight into the caller's vector (radius searches).
struct ManyBest<'o> {
    out: &'o mut Vec<Neighbor>,
    k: usize,
    bound: f32,
}

impl Best for ManyBest<'_> {
    #[inline(always)]
    fn bound(&self) -> f32 {
        self.bound
    }

    #[inline(never)]
    fn insert(&mut self, cand: Neighbor) {
        if self.out.len() >= self.k {
            match self.out.last() {
                Some(last) if before(&cand, last) => {
                    self.out.pop();
                }
                _ => return,
            }
        }
        // From the back: most candidates land near the end.
        let mut i = self.out.len();
        self.out.push(cand);
        while i > 0 && before(&cand, &self.out[i - 1]) {
            self.out[i] = self.out[i - 1];
            i -= 1;
        }
        self.out[i] = cand;
        if self.out.len() == self.k {
            self.bound = self.out[self.k - 1].dist2;
        }
    }
}

struct Search<'a, B> {
    pos: &'a [[f32; 3]],
    index: &'a [u32],
    axis: &'a [u8],
    q: [f32; 3],
    best: B,
}

impl<B: Best> Search<'_, B> {
    /// Offers a probe at `p` to the query `q` (the search's own, passed so a scan can hold it
    /// in registers: the insertion could change `self`): the distance test inline, the
    /// insertion out of line (it is rare once `k` candidates are held). Equality goes on to
    /// the tie-break by probe number.
    #[inline(always)]
    fn offer(&mut self, q: [f32; 3], p: [f32; 3], probe: u32) {
        let d2 = dist2(q, p);
        if d2 <= self.best.bound() {
            self.best.insert(Neighbor { probe, dist2: d2 });
        }
    }

    /// Searches the whole tree (slot numbers are `u32`: a view holds at most `u32::MAX`).
    fn run(&mut self) {
        let n = u32::try_from(self.index.len()).unwrap_or(u32::MAX);
        self.range(0, n);
    }

    /// Searches slots `[lo, hi)`: the near half first, then the splitting probe and the far
    /// half if the bound still allows them. Ranges halve at each level: at most 33 levels deep.
    fn range(&mut self, lo: u32, hi: u32) {
        let (pos, index, axis) = (self.pos, self.index, self.axis);
        // Small ranges: scan (exact, cheaper than descending).
        if ((hi - lo) as usize) <= LEAF {
            let leaf = lo as usize..hi as usize;
            if let (Some(ps), Some(ids)) = (pos.get(leaf.clone()), index.get(leaf)) {
                let q = self.q;
                for (p, &probe) in ps.iter().zip(ids) {
                    self.offer(q, *p, probe);
                }
            }
            return;
        }
        let m = lo + (hi - lo) / 2;
        let slot = m as usize;
        let (Some(&ax), Some(p), Some(&probe)) = (axis.get(slot), pos.get(slot), index.get(slot))
        else {
            return;
        };
        let ax = usize::from(ax).min(2);
        let diff = self.q[ax] - p[ax];
        let (near, far) = if diff > 0.0 {
            ((m + 1, hi), (lo, m))
        } else {
            ((lo, m), (m + 1, hi))
        };
        // The near half first: the first candidates held are its leaf's, which tightens the
        // bound soonest.
        self.range(near.0, near.1);
        // The splitting probe and the far half lie on or beyond the plane: each is at least
        // `|diff|` from the query along `ax`, and in floats too (subtraction, squaring and
        // adding non-negative terms are monotone), so none is nearer than `diff²` and the
        // search stays exact. Equality is searched, so ties by probe number come out as the
        // brute force's. (Offsets to every plane crossed would prune a few more cells; they
        // cost more per cell than they save: the bench's 3-NN took 391.6–402.9 ns with them,
        // 357.9–379.9 without.)
        let rd = diff * diff;
        if rd <= self.best.bound() {
            self.offer(self.q, *p, probe);
            self.range(far.0, far.1);
        }
    }
}

/// Brute-force reference for [`KdTreeView::knn`]: all probes with distance strictly below
/// `max_distance`, sorted by (distance, probe number), the first `k`.
pub fn knn_brute_force(
    positions: &[[f32; 3]],
    q: Vec3,
    k: usize,
    max_distance: f32,
) -> Vec<Neighbor> {
    if k == 0 || !q.is_finite() || max_distance.is_nan() || max_distance <= 0.0 {
        return Vec::new();
    }
    let limit = if max_distance.is_infinite() {
        f32::INFINITY
    } else {
        max_distance * max_distance
    };
    let q = q.to_array();
    let mut all: Vec<Neighbor> = positions
        .iter()
        .enumerate()
        .map(|(i, p)| Neighbor {
            probe: i as u32,
            dist2: dist2(q, *p),
        })
        .filter(|n| n.dist2 < limit)
        .collect();
    let order =
        |a: &Neighbor, b: &Neighbor| a.dist2.total_cmp(&b.dist2).then(a.probe.cmp(&b.probe));
    if all.len() > k {
        // Linear-time selection of the k best, then sort just those.
        all.select_nth_unstable_by(k - 1, order);
        all.truncate(k);
    }
    all.sort_by(order);
    all
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn grid_points() -> Vec<[f32; 3]> {
        let mut v = Vec::new();
        for x in 0..5 {
            for y in 0..4 {
                for z in 0..3 {
                    v.push([x as f32, y as f32 * 0.5, z as f32 * 2.0]);
                }
            }
        }
        v
    }

    #[test]
    fn layout_follows_the_spec() {
        let pts = grid_points();
        let t = KdTree::build(&pts).unwrap();
        // Root of [0, 60) at slot 30, split on x (largest extent: z spans 4, x spans 4 → x
        // wins ties by the reference order x, y, z).
        assert_eq!(t.axis[30], 0);
        assert_eq!(t.pos[30][0], 2.0);
        for (s, &i) in t.index.iter().enumerate() {
            assert_eq!(t.pos[s], pts[i as usize]);
        }
        assert!(KdTree::build(&[[0.0, f32::NAN, 0.0]]).is_err());
    }

    #[test]
    fn knn_matches_brute_force_with_ties() {
        let pts = grid_points();
        let t = KdTree::build(&pts).unwrap();
        for q in [
            Vec3::new(2.0, 0.75, 2.0),
            Vec3::new(0.5, 0.25, 1.0),
            Vec3::new(-3.0, 9.0, 0.0),
        ] {
            for k in [1, 3, 8, 100] {
                for d in [0.3, 1.0, 2.5, f32::INFINITY] {
                    assert_eq!(
                        t.view().knn_vec(q, k, d),
                        knn_brute_force(&pts, q, k, d),
                        "{q} {k} {d}"
                    );
                }
            }
        }
        // Equal distances: the query at the centre of a unit cell has 8 corners at equal
        // distance; the 3 with the lowest probe numbers win.
        let r = t.view().knn_vec(Vec3::new(0.5, 0.25, 1.0), 3, 10.0);
        assert!(
            r.windows(2)
                .all(|w| w[0].dist2 == w[1].dist2 && w[0].probe < w[1].probe)
        );
    }

    /// On an integer lattice, distances and plane offsets are exact and tie everywhere: a
    /// search that prunes a cell whose bound equals the k-th best (or gets a bound wrong by
    /// one rounding) loses a tied probe of lower number, which the brute force keeps.
    #[test]
    fn knn_matches_brute_force_on_a_lattice_of_ties() {
        let mut pts = Vec::new();
        for x in 0..7 {
            for y in 0..6 {
                for z in 0..5 {
                    pts.push([x as f32, y as f32, z as f32]);
                }
            }
        }
        let t = KdTree::build(&pts).unwrap();
        let mut n = 0;
        for qx in -2..16 {
            for qy in -2..14 {
                for qz in [-1, 2, 5, 9] {
                    let q = Vec3::new(qx as f32 * 0.5, qy as f32 * 0.5, qz as f32 * 0.5);
                    for k in [1, 2, 3, 5, 8, 9, 16, 27, 31, 32, 33] {
                        for d in [1.0, 1.5, f32::INFINITY] {
                            assert_eq!(
                                t.view().knn_vec(q, k, d),
                                knn_brute_force(&pts, q, k, d),
                                "{q} {k} {d}"
                            );
                            n += 1;
                        }
                    }
                }
            }
        }
        assert_eq!(n, 18 * 16 * 4 * 11 * 3);
    }

    #[test]
    fn max_distance_is_strict_and_edge_cases() {
        let pts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        let t = KdTree::build(&pts).unwrap();
        let r = t.view().knn_vec(Vec3::ZERO, 5, 1.0);
        assert_eq!(r.len(), 1, "D = d is not within d");
        assert_eq!(t.view().knn_vec(Vec3::ZERO, 0, 1.0), vec![]);
        assert_eq!(t.view().knn_vec(Vec3::NAN, 2, 1.0), vec![]);
        assert_eq!(t.view().knn_vec(Vec3::ZERO, 2, 0.0), vec![]);
        assert_eq!(t.view().knn_vec(Vec3::ZERO, 2, -5.0), vec![]);
        assert_eq!(knn_brute_force(&pts, Vec3::ZERO, 2, -5.0), vec![]);
        let empty = KdTree::build(&[]).unwrap();
        assert!(empty.view().knn_vec(Vec3::ZERO, 3, 1.0).is_empty());
        let one = KdTree::build(&[[1.0, 2.0, 3.0]]).unwrap();
        assert_eq!(
            one.view().knn_vec(Vec3::new(1.0, 2.0, 3.0), 3, 1.0)[0].dist2,
            0.0
        );
    }

    #[test]
    fn views_over_borrowed_arrays_are_checked() {
        let t = KdTree::build(&grid_points()).unwrap();
        let v = KdTreeView::new(&t.pos, &t.index, &t.axis).unwrap();
        assert_eq!(v.len(), 60);
        assert!(KdTreeView::new(&t.pos, &t.index[1..], &t.axis).is_err());
        let mut axis = t.axis.clone();
        axis[3] = 3;
        assert!(KdTreeView::new(&t.pos, &t.index, &axis).is_err());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn prop_knn_exact(
            pts in prop::collection::vec((-10.0f32..10.0, -10.0f32..10.0, -1.0f32..1.0), 0..200),
            q in (-12.0f32..12.0, -12.0f32..12.0, -2.0f32..2.0),
            k in 1usize..40,
            d in 0.1f32..30.0,
        ) {
            // Quantize to force duplicates and ties.
            let pts: Vec<[f32; 3]> = pts.iter().map(|p| [(p.0 * 2.0).round() / 2.0, p.1, (p.2 * 2.0).round() / 2.0]).collect();
            let t = KdTree::build(&pts).unwrap();
                let q = Vec3::new(q.0, q.1, q.2);
            prop_assert_eq!(t.view().knn_vec(q, k, d), knn_brute_force(&pts, q, k, d));
            let mut all = Vec::new();
            t.view().within(q, d, &mut all);
            prop_assert_eq!(all, knn_brute_force(&pts, q, usize::MAX, d));
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Stored arrays that pass the cheap checks but break the layout never panic a search.
        #[test]
        fn prop_garbage_view_never_panics(
            pos in prop::collection::vec((-5.0f32..5.0, -5.0f32..5.0, -5.0f32..5.0), 0..40),
            seed in prop::collection::vec((0u32..1000, 0u8..3), 40),
            q in (-6.0f32..6.0, -6.0f32..6.0, -6.0f32..6.0),
        ) {
            let n = pos.len();
            let pos: Vec<[f32; 3]> = pos.iter().map(|p| [p.0, p.1, p.2]).collect();
            let index: Vec<u32> = seed[..n].iter().map(|s| s.0).collect();
            let axis: Vec<u8> = seed[..n].iter().map(|s| s.1).collect();
            let v = KdTreeView::new(&pos, &index, &axis).unwrap();
            let r = v.knn_vec(Vec3::new(q.0, q.1, q.2), 3, 4.0);
            prop_assert!(r.len() <= 3 && r.iter().all(|x| x.dist2 < 16.0));
        }
    }
}
