//! How far Eq. 6 must reach in a capture: a default maximum distance `d` from how densely the
//! probes fill the space they light (format-spec/manifest.md, `parameters.max_distance`).
//!
//! Eq. 6 weighs a probe at distance `D` by `((d − D)/(d·D))²`: zero at `d`. With `d` at or
//! below the distance of a point's `k`-th probe, the weights collapse onto the one or two
//! nearest, and the estimate carries one probe's noise and its view of the surface (a wall
//! seen at a grazing angle through a few magnified pixels). A `d` fixed by the room's size
//! ignores how many probes there are; this one follows their spacing.

use glam::Vec3;

use crate::idw::IdwQuery;
use crate::kdtree::{KdTree, Neighbor};
use crate::raycast::RayCaster;

/// Points per axis of the grid over the mesh's bounds the probes' reach is measured on
/// (16³ = 4096 points: a 5 m room sampled every 30 cm).
pub const REACH_GRID: usize = 16;

/// The share of the lit grid points whose `k`-th visible probe must lie well inside `d`
/// (the rest, corners far from every probe, do not set `d` for the whole room).
pub const REACH_PERCENTILE: f64 = 0.95;

/// `d` as a multiple of that distance: at `d = 2 D_k` every probe up to the `k`-th weighs
/// `(1 − D/d)²` times plain inverse-square weighting `1/D²`, between ¼ and 1, instead of
/// falling to the zero Eq. 6 gives at `D = d`.
pub const REACH_FACTOR: f32 = 2.0;

/// The default `d` for probes at `probes` in the mesh of `caster` (bounds `lo`, `hi`) and `k`
/// probes per estimate: [`REACH_FACTOR`] times the [`REACH_PERCENTILE`] quantile, over the
/// cell centres of a [`REACH_GRID`]³ grid over the bounds that some probe sees, of the
/// distance to the `k`-th nearest probe that sees the point, among the candidates the reader
/// tests ([`IdwQuery::new`]; the farthest visible one where fewer than `k` are). `None` when
/// no grid point is seen by any probe, or for no probes or `k = 0` (the caller falls back to a
/// size rule).
pub fn capture_max_distance(
    probes: &[Vec3],
    caster: &RayCaster,
    lo: Vec3,
    hi: Vec3,
    k: usize,
) -> Option<f32> {
    if probes.is_empty() || k == 0 || !lo.is_finite() || !hi.is_finite() {
        return None;
    }
    let positions: Vec<[f32; 3]> = probes.iter().map(|p| p.to_array()).collect();
    let tree = KdTree::build(&positions).ok()?;
    let view = tree.view();
    let candidates = IdwQuery::new(k, f32::INFINITY, 1.0).candidates.max(k);
    let mut near: Vec<Neighbor> = Vec::with_capacity(candidates);
    let mut reach: Vec<f32> = Vec::with_capacity(REACH_GRID.pow(3));
    let cell = (hi - lo) / REACH_GRID as f32;
    for i in 0..REACH_GRID {
        for j in 0..REACH_GRID {
            for l in 0..REACH_GRID {
                let p = lo + cell * Vec3::new(i as f32 + 0.5, j as f32 + 0.5, l as f32 + 0.5);
                view.knn(p, candidates, f32::INFINITY, &mut near);
                let mut seen = 0;
                let mut last = None;
                for n in &near {
                    if !caster.segment_occluded(probes[n.probe as usize], p) {
                        seen += 1;
                        last = Some(n.distance());
                        if seen == k {
                            break;
                        }
                    }
                }
                reach.extend(last);
            }
        }
    }
    if reach.is_empty() {
        return None;
    }
    reach.sort_by(f32::total_cmp);
    let at = ((reach.len() - 1) as f64 * REACH_PERCENTILE).round() as usize;
    let d = REACH_FACTOR * reach[at];
    (d.is_finite() && d > 0.0).then_some(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed axis-aligned box from `lo` to `hi`, facing inwards.
    fn boxed(lo: Vec3, hi: Vec3) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        crate::raycast::tests::box_room(lo, hi - lo)
    }

    /// Probes at the centres of an `n`³ lattice of cells filling the box `[0, s·n]³`.
    fn lattice(n: usize, s: f32) -> Vec<Vec3> {
        let mut p = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for l in 0..n {
                    p.push(Vec3::new(i as f32 + 0.5, j as f32 + 0.5, l as f32 + 0.5) * s);
                }
            }
        }
        p
    }

    #[test]
    fn one_probe_per_lattice_cell_reaches_within_the_cell() {
        // k = 1: every point lies within half a cell's diagonal (s√3/2) of its cell's probe,
        // and most points of a cell lie farther than s/4 from its centre: d = 2 · P95 lies in
        // (s/2, s√3].
        let s = 0.5;
        let side = Vec3::splat(4.0 * s);
        let (v, t) = boxed(Vec3::ZERO, side);
        let rc = RayCaster::new(&v, &t);
        let d = capture_max_distance(&lattice(4, s), &rc, Vec3::ZERO, side, 1).unwrap();
        assert!(d > 0.5 * s && d <= s * 3f32.sqrt() + 1e-5, "d = {d}");
    }

    #[test]
    fn scales_with_the_scene_and_shrinks_with_denser_probes() {
        let (v, t) = boxed(Vec3::ZERO, Vec3::splat(2.0));
        let rc = RayCaster::new(&v, &t);
        let coarse = capture_max_distance(&lattice(2, 1.0), &rc, Vec3::ZERO, Vec3::splat(2.0), 4);
        let fine = capture_max_distance(&lattice(4, 0.5), &rc, Vec3::ZERO, Vec3::splat(2.0), 4);
        let (coarse, fine) = (coarse.unwrap(), fine.unwrap());
        // Eight times the probes: each point's 4th nearest is about half as far.
        assert!(fine < 0.7 * coarse, "coarse {coarse}, fine {fine}");
        // The same capture three times bigger: three times the reach.
        let big: Vec<Vec3> = v.iter().map(|p| *p * 3.0).collect();
        let rc3 = RayCaster::new(&big, &t);
        let probes3: Vec<Vec3> = lattice(2, 1.0).iter().map(|p| *p * 3.0).collect();
        let scaled = capture_max_distance(&probes3, &rc3, Vec3::ZERO, Vec3::splat(6.0), 4).unwrap();
        assert!(
            (scaled - 3.0 * coarse).abs() < 1e-3 * scaled,
            "{scaled} vs {coarse}"
        );
    }

    #[test]
    fn space_no_probe_sees_does_not_count() {
        // Two closed rooms side by side, probes only in the first: the second room's points
        // are seen by none and leave d as it is for the first room alone.
        let (mut v, mut t) = boxed(Vec3::ZERO, Vec3::splat(2.0));
        let alone = RayCaster::new(&v, &t);
        let probes = lattice(2, 1.0);
        let lo = Vec3::ZERO;
        let d_alone = capture_max_distance(&probes, &alone, lo, Vec3::splat(2.0), 2).unwrap();
        let (v2, t2) = boxed(Vec3::new(2.0, 0.0, 0.0), Vec3::new(4.0, 2.0, 2.0));
        let base = v.len() as u32;
        v.extend(v2);
        t.extend(t2.iter().map(|f| f.map(|i| i + base)));
        let both = RayCaster::new(&v, &t);
        // The same grid over the first room: half the cells of a grid twice as long in x.
        let hi = Vec3::new(4.0, 2.0, 2.0);
        let d_both = capture_max_distance(&probes, &both, lo, hi, 2).unwrap();
        let (vl, tl) = boxed(lo, hi);
        let long = RayCaster::new(&vl, &tl);
        let d_open = capture_max_distance(&probes, &long, lo, hi, 2).unwrap();
        // One long room: the far half's points, seen through no wall, raise d well above.
        assert!(d_open > 1.5 * d_alone, "open {d_open}, alone {d_alone}");
        assert!(
            (d_both - d_alone).abs() <= 0.15 * d_alone,
            "{d_both} vs {d_alone}"
        );
    }

    #[test]
    fn nothing_to_measure_is_none() {
        let (v, t) = boxed(Vec3::ZERO, Vec3::ONE);
        let rc = RayCaster::new(&v, &t);
        assert_eq!(
            capture_max_distance(&[], &rc, Vec3::ZERO, Vec3::ONE, 8),
            None
        );
        let one = [Vec3::splat(0.5)];
        assert_eq!(
            capture_max_distance(&one, &rc, Vec3::ZERO, Vec3::ONE, 0),
            None
        );
        let nan = Vec3::new(f32::NAN, 0.0, 0.0);
        assert_eq!(capture_max_distance(&one, &rc, nan, Vec3::ONE, 8), None);
        // A probe outside the closed box sees none of its points.
        let outside = [Vec3::splat(5.0)];
        assert_eq!(
            capture_max_distance(&outside, &rc, Vec3::ZERO, Vec3::ONE, 8),
            None
        );
    }
}
