//! Indirect light by inverse-distance weighting of nearby probes (Sec. 3.2, Eq. 6;
//! conventions.md §7), with an occlusion check so light does not leak through walls.

use glam::Vec3;

use crate::kdtree::{KdTreeView, Neighbor};
use crate::raycast::RayCaster;

/// Relative distance below which a probe counts as *at* the query point (conventions.md §7:
/// "within 1e-6 of the scene's size"); it then takes the whole weight.
pub const ZERO_DISTANCE_RELATIVE: f32 = 1e-6;

/// One probe's share of an estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdwSample {
    /// The probe number.
    pub probe: u32,
    /// Distance `Dᵢ` from the query point.
    pub distance: f32,
    /// Normalized weight `wᵢ / Σ w` (the weights of one estimate sum to 1).
    pub weight: f32,
}

/// The paper's raw Eq. 6 weight `((d − D) / (d · D))²`: infinite at `D = 0`, 0 at `D ≥ d`
/// (and for NaN input). Use [`idw_weights`] to combine probes; this is the formula itself.
pub fn eq6_weight(distance: f32, max_distance: f32) -> f32 {
    if distance.is_nan() || max_distance.is_nan() || distance >= max_distance || distance < 0.0 {
        return 0.0;
    }
    if distance == 0.0 {
        return f32::INFINITY;
    }
    if max_distance.is_infinite() {
        // The d → ∞ limit: (1/D)².
        return (1.0 / (distance as f64 * distance as f64)) as f32;
    }
    let w = (max_distance as f64 - distance as f64) / (max_distance as f64 * distance as f64);
    (w * w) as f32
}

/// Normalized Eq. 6 weights of neighbours (any order) for maximum distance `d`.
///
/// Neighbours at `D ≥ d` (or non-finite) are dropped. If any neighbour is within
/// `zero_distance` it takes the whole weight (several such share it equally), so a query
/// exactly at a probe returns that probe's value, not NaN. Otherwise `wᵢ ∝ ((d − Dᵢ)/Dᵢ)²`
/// (the common `1/d²` cancels), computed in `f64` relative to the largest term so no weight
/// overflows. Equal distances get equal weights. Writes into `out` (cleared); returns whether
/// there is an estimate.
pub fn idw_weights(
    neighbors: &[Neighbor],
    max_distance: f32,
    zero_distance: f32,
    out: &mut Vec<IdwSample>,
) -> bool {
    out.clear();
    if max_distance.is_nan() || max_distance <= 0.0 {
        return false;
    }
    let zero = if zero_distance.is_finite() {
        zero_distance.max(0.0)
    } else {
        0.0
    };
    let d = max_distance as f64;
    let valid = || {
        neighbors
            .iter()
            .map(|n| (n.probe, n.distance()))
            .filter(move |(_, dist)| dist.is_finite() && (*dist as f64) < d)
    };
    let at_zero = valid().filter(|(_, dist)| *dist <= zero).count();
    if at_zero > 0 {
        let w = 1.0 / at_zero as f32;
        out.extend(valid().map(|(probe, distance)| IdwSample {
            probe,
            distance,
            weight: if distance <= zero { w } else { 0.0 },
        }));
        return true;
    }
    // (d − D)/D, or its d → ∞ limit shape 1/D (the common factor cancels in the normalization).
    let ratio = |dist: f32| {
        if d.is_infinite() {
            1.0 / dist as f64
        } else {
            (d - dist as f64) / dist as f64
        }
    };
    let Some(rmax) = valid().map(|(_, dist)| ratio(dist)).max_by(f64::total_cmp) else {
        return false;
    };
    let mut sum = 0.0f64;
    for (probe, distance) in valid() {
        let r = ratio(distance) / rmax;
        let w = r * r;
        sum += w;
        out.push(IdwSample {
            probe,
            distance,
            weight: w as f32,
        });
    }
    if sum.is_nan() || sum <= 0.0 {
        out.clear();
        return false;
    }
    for s in out.iter_mut() {
        s.weight = (s.weight as f64 / sum) as f32;
    }
    true
}

/// Settings of an indirect-light query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdwQuery {
    /// How many probes to blend (the paper's Fig. 11 uses 3).
    pub k: usize,
    /// The maximum distance `d` of Eq. 6.
    pub max_distance: f32,
    /// Distance under which a probe is *at* the point (see [`ZERO_DISTANCE_RELATIVE`]).
    pub zero_distance: f32,
    /// How many nearest candidates to test for visibility to find `k` visible ones.
    pub candidates: usize,
}

impl IdwQuery {
    /// `k` probes within `max_distance`, zero distance `1e-6 · scene_size`, and `4k`
    /// candidates (at least 16) tested for occlusion.
    pub fn new(k: usize, max_distance: f32, scene_size: f32) -> Self {
        IdwQuery {
            k,
            max_distance,
            zero_distance: ZERO_DISTANCE_RELATIVE * scene_size.abs(),
            candidates: (4 * k).max(16),
        }
    }
}

/// The probes that light `point` and their normalized weights: the `k` nearest probes within
/// `max_distance` whose segment to `point` is unoccluded (when a `caster` is given), among the
/// `candidates` nearest; Eq. 6 weights over those. `scratch` is reused between calls.
/// Returns whether there is an estimate (false when no visible probe is within `d`).
pub fn idw_select(
    tree: &KdTreeView<'_>,
    caster: Option<&RayCaster>,
    probe_positions: impl Fn(u32) -> Option<Vec3>,
    point: Vec3,
    query: &IdwQuery,
    scratch: &mut Vec<Neighbor>,
    out: &mut Vec<IdwSample>,
) -> bool {
    out.clear();
    if query.k == 0 || !point.is_finite() {
        return false;
    }
    let want = match caster {
        Some(_) => query.candidates.max(query.k),
        None => query.k,
    };
    tree.knn(point, want, query.max_distance, scratch);
    if let Some(rc) = caster {
        let mut kept = 0;
        scratch.retain(|n| {
            if kept >= query.k {
                return false;
            }
            let visible = probe_positions(n.probe).is_some_and(|p| !rc.segment_occluded(p, point));
            kept += visible as usize;
            visible
        });
    }
    let neighbors = std::mem::take(scratch);
    let ok = idw_weights(&neighbors, query.max_distance, query.zero_distance, out);
    *scratch = neighbors;
    ok
}

/// Eq. 6 estimate `Σ wᵢ Rᵢ / Σ wᵢ` at a scene point: [`idw_select`], then `radiance(probe,
/// dir)` for each selected probe, `dir` the unit direction from the probe towards the point
/// (the ray rᵢ of Fig. 11, seen from the probe). A probe for which `radiance` returns `None`
/// (e.g. the direction is in its missing cone) is left out and the rest renormalized. `None`
/// when nothing is left. The result is a convex combination of the `Rᵢ`.
#[allow(clippy::too_many_arguments)]
pub fn idw_estimate(
    tree: &KdTreeView<'_>,
    caster: Option<&RayCaster>,
    probe_positions: impl Fn(u32) -> Option<Vec3>,
    point: Vec3,
    query: &IdwQuery,
    mut radiance: impl FnMut(u32, Vec3) -> Option<[f32; 3]>,
    scratch: &mut Vec<Neighbor>,
    samples: &mut Vec<IdwSample>,
) -> Option<[f32; 3]> {
    if !idw_select(
        tree,
        caster,
        &probe_positions,
        point,
        query,
        scratch,
        samples,
    ) {
        return None;
    }
    let mut acc = [0.0f64; 3];
    let mut wsum = 0.0f64;
    for s in samples.iter() {
        if s.weight <= 0.0 {
            continue;
        }
        let Some(p) = probe_positions(s.probe) else {
            continue;
        };
        let dir = (point - p).try_normalize().unwrap_or(Vec3::Z);
        let Some(r) = radiance(s.probe, dir) else {
            continue;
        };
        if !r.iter().all(|v| v.is_finite()) {
            continue;
        }
        for k in 0..3 {
            acc[k] += s.weight as f64 * r[k] as f64;
        }
        wsum += s.weight as f64;
    }
    (wsum > 0.0).then(|| acc.map(|v| (v / wsum) as f32))
}

/// Brute-force reference of [`idw_select`] without a tree: all probes, sorted, filtered.
pub fn idw_select_brute_force(
    positions: &[[f32; 3]],
    caster: Option<&RayCaster>,
    point: Vec3,
    query: &IdwQuery,
    out: &mut Vec<IdwSample>,
) -> bool {
    let mut all = crate::kdtree::knn_brute_force(positions, point, usize::MAX, query.max_distance);
    if let Some(rc) = caster {
        all.retain(|n| !rc.segment_occluded(Vec3::from_array(positions[n.probe as usize]), point));
    }
    all.truncate(query.k);
    idw_weights(&all, query.max_distance, query.zero_distance, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kdtree::KdTree;
    use proptest::prelude::*;

    fn nb(probe: u32, d: f32) -> Neighbor {
        Neighbor {
            probe,
            dist2: d * d,
        }
    }

    /// Eq. 6 golden, by hand: d = 2, D = (0.5, 1, 1.5) → raw weights (1.5/1)² = 2.25,
    /// (1/2)² = 0.25, (0.5/3)² = 1/36; sum 2.5277…; normalized 0.890110, 0.098901, 0.010989;
    /// with R = (10, 20, 30): R = 11.208791.
    #[test]
    fn golden_eq6_weights() {
        assert!((eq6_weight(0.5, 2.0) - 2.25).abs() < 1e-6);
        assert!((eq6_weight(1.0, 2.0) - 0.25).abs() < 1e-7);
        assert!((eq6_weight(1.5, 2.0) - 1.0 / 36.0).abs() < 1e-7);
        assert_eq!(eq6_weight(2.0, 2.0), 0.0);
        assert_eq!(eq6_weight(0.0, 2.0), f32::INFINITY);
        assert_eq!(eq6_weight(2.0, f32::INFINITY), 0.25);
        let mut out = Vec::new();
        assert!(idw_weights(
            &[nb(7, 0.5), nb(8, 1.0), nb(9, 1.5)],
            2.0,
            0.0,
            &mut out
        ));
        let w: Vec<f32> = out.iter().map(|s| s.weight).collect();
        assert!((w[0] - 0.890_110).abs() < 1e-6 && (w[1] - 0.098_901).abs() < 1e-6);
        assert!((w[2] - 0.010_989).abs() < 1e-6);
        let r = 10.0 * w[0] + 20.0 * w[1] + 30.0 * w[2];
        assert!((r - 11.208_791).abs() < 1e-4);
    }

    #[test]
    fn idw_query_exactly_at_a_probe() {
        let mut out = Vec::new();
        assert!(idw_weights(&[nb(1, 0.0), nb(2, 0.5)], 2.0, 0.0, &mut out));
        assert_eq!(out[0].weight, 1.0);
        assert_eq!(out[1].weight, 0.0);
        // Within the zero distance (1e-6 of a 10 m scene) also counts as "at".
        assert!(idw_weights(&[nb(1, 5e-6), nb(2, 0.5)], 2.0, 1e-5, &mut out));
        assert_eq!(out[0].weight, 1.0);
        // Just outside it: huge but finite weights, no NaN.
        assert!(idw_weights(&[nb(1, 1e-30), nb(2, 0.5)], 2.0, 0.0, &mut out));
        assert!(out.iter().all(|s| s.weight.is_finite()));
        assert!((out[0].weight - 1.0).abs() < 1e-6);
    }

    #[test]
    fn idw_all_probes_beyond_d() {
        let mut out = Vec::new();
        assert!(!idw_weights(&[nb(1, 2.0), nb(2, 3.0)], 2.0, 0.0, &mut out));
        assert!(out.is_empty());
        assert!(!idw_weights(&[], 2.0, 0.0, &mut out));
        let pts = [[5.0, 0.0, 0.0], [0.0, 9.0, 0.0]];
        let t = KdTree::build(&pts).unwrap();
        let q = IdwQuery::new(3, 2.0, 10.0);
        let r = idw_estimate(
            &t.view(),
            None,
            |i| pts.get(i as usize).map(|p| Vec3::from_array(*p)),
            Vec3::ZERO,
            &q,
            |_, _| Some([1.0; 3]),
            &mut Vec::new(),
            &mut out,
        );
        assert_eq!(r, None);
    }

    #[test]
    fn idw_unlimited_distance_is_inverse_square() {
        let mut out = Vec::new();
        assert!(idw_weights(
            &[nb(1, 1.0), nb(2, 2.0)],
            f32::INFINITY,
            0.0,
            &mut out
        ));
        // 1/1² : 1/2² = 0.8 : 0.2.
        assert!((out[0].weight - 0.8).abs() < 1e-6 && (out[1].weight - 0.2).abs() < 1e-6);
        assert!(!idw_weights(&[nb(1, 1.0)], -1.0, 0.0, &mut out));
        assert!(!idw_weights(&[nb(1, 1.0)], f32::NAN, 0.0, &mut out));
    }

    #[test]
    fn idw_equal_distances() {
        let mut out = Vec::new();
        assert!(idw_weights(
            &[nb(1, 1.0), nb(2, 1.0), nb(3, 1.0)],
            2.0,
            0.0,
            &mut out
        ));
        assert!(out.iter().all(|s| (s.weight - 1.0 / 3.0).abs() < 1e-7));
        assert!(idw_weights(&[nb(1, 0.0), nb(2, 0.0)], 2.0, 0.0, &mut out));
        assert!(out.iter().all(|s| s.weight == 0.5));
    }

    #[test]
    fn idw_one_probe_only() {
        let pts = [[1.0, 0.0, 0.0]];
        let t = KdTree::build(&pts).unwrap();
        let q = IdwQuery::new(3, 2.0, 10.0);
        let mut out = Vec::new();
        let r = idw_estimate(
            &t.view(),
            None,
            |i| pts.get(i as usize).map(|p| Vec3::from_array(*p)),
            Vec3::ZERO,
            &q,
            |_, dir| {
                assert!(
                    (dir - -Vec3::X).length() < 1e-6,
                    "direction from probe to point"
                );
                Some([0.25, 0.5, 2.0])
            },
            &mut Vec::new(),
            &mut out,
        );
        assert_eq!(r, Some([0.25, 0.5, 2.0]));
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].weight, 1.0);
    }

    /// A wall between two probes: the point on one side only sees the probe on its side.
    #[test]
    fn occluded_probes_do_not_leak_through_walls() {
        // Wall x = 1, spanning y, z in [−5, 5].
        let wall = [
            Vec3::new(1.0, -5.0, -5.0),
            Vec3::new(1.0, 5.0, -5.0),
            Vec3::new(1.0, 5.0, 5.0),
            Vec3::new(1.0, -5.0, 5.0),
        ];
        let rc = RayCaster::new(&wall, &[[0, 1, 2], [0, 2, 3]]);
        let pts = [[0.0, 0.0, 0.0], [1.2, 0.0, 0.0], [-1.5, 0.0, 0.0]];
        let t = KdTree::build(&pts).unwrap();
        let q = IdwQuery::new(2, 3.0, 10.0);
        let pos = |i: u32| pts.get(i as usize).map(|p| Vec3::from_array(*p));
        let mut out = Vec::new();
        let point = Vec3::new(0.9, 0.0, 0.0);
        let rad = |p: u32, _| Some([[1.0; 3], [100.0; 3], [3.0; 3]][p as usize]);
        let r = idw_estimate(
            &t.view(),
            Some(&rc),
            pos,
            point,
            &q,
            rad,
            &mut Vec::new(),
            &mut out,
        )
        .unwrap();
        // Probe 1 (nearest, behind the wall) is skipped; probes 0 and 2 blend:
        // D = 0.9, 2.4; raw ((3 − D)/D)² = 5.4444, 0.0625 → 0.98865, 0.01135.
        assert!(out.iter().all(|s| s.probe != 1));
        assert!((r[0] - (0.988_65 + 3.0 * 0.011_35)).abs() < 1e-3, "{r:?}");
        let mut bf = Vec::new();
        idw_select_brute_force(&pts, Some(&rc), point, &q, &mut bf);
        assert_eq!(bf, out);
        // Without the caster the wall leaks: probe 1 dominates.
        let r = idw_estimate(
            &t.view(),
            None,
            pos,
            point,
            &q,
            rad,
            &mut Vec::new(),
            &mut out,
        )
        .unwrap();
        assert!(r[0] > 50.0);
    }

    /// A probe standing on the floor still lights points above the floor.
    #[test]
    fn probe_lying_on_a_surface() {
        let floor = [
            Vec3::new(-5.0, -5.0, 0.0),
            Vec3::new(5.0, -5.0, 0.0),
            Vec3::new(5.0, 5.0, 0.0),
            Vec3::new(-5.0, 5.0, 0.0),
        ];
        let rc = RayCaster::new(&floor, &[[0, 1, 2], [0, 2, 3]]);
        let pts = [[0.0, 0.0, 0.0]];
        let t = KdTree::build(&pts).unwrap();
        let q = IdwQuery::new(1, 3.0, 10.0);
        let mut out = Vec::new();
        let pos = |i: u32| pts.get(i as usize).map(|p| Vec3::from_array(*p));
        // A point on the floor 1 m away and one in the air.
        for point in [Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.3, 0.4, 1.0)] {
            let r = idw_estimate(
                &t.view(),
                Some(&rc),
                pos,
                point,
                &q,
                |_, _| Some([2.0; 3]),
                &mut Vec::new(),
                &mut out,
            );
            assert_eq!(r, Some([2.0; 3]), "{point}");
        }
        // A point below the floor is hidden.
        let r = idw_estimate(
            &t.view(),
            Some(&rc),
            pos,
            Vec3::new(0.5, 0.0, -1.0),
            &q,
            |_, _| Some([2.0; 3]),
            &mut Vec::new(),
            &mut out,
        );
        assert_eq!(r, None);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]
        #[test]
        fn prop_idw_convex_finite(
            ds in prop::collection::vec(0.0f32..3.0, 1..8),
            vals in prop::collection::vec(0.0f32..1e6, 8),
            d in 0.01f32..3.0,
        ) {
            let n: Vec<Neighbor> = ds.iter().enumerate().map(|(i, x)| nb(i as u32, *x)).collect();
            let mut out = Vec::new();
            if idw_weights(&n, d, 1e-6, &mut out) {
                let s: f32 = out.iter().map(|x| x.weight).sum();
                prop_assert!((s - 1.0).abs() < 1e-5);
                prop_assert!(out.iter().all(|x| x.weight.is_finite() && x.weight >= 0.0 && x.distance < d));
                let r: f32 = out.iter().map(|x| x.weight * vals[x.probe as usize]).sum();
                let lo = out.iter().map(|x| vals[x.probe as usize]).fold(f32::INFINITY, f32::min);
                let hi = out.iter().map(|x| vals[x.probe as usize]).fold(0.0, f32::max);
                prop_assert!(r.is_finite() && r >= lo * (1.0 - 1e-5) && r <= hi * (1.0 + 1e-5) + 1e-3);
            } else {
                prop_assert!(ds.iter().all(|x| *x >= d));
            }
        }
    }
}
