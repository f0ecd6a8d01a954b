//! Probe positions on a uniform grid over a scene's free space, written as stage lines: the
//! placement a capture on hand-placed stage lines is compared against (`sslf simulate
//! --probe-grid`, `sslf tradeoffs`).
//!
//! The grid fills the mesh's bounding box, less [`GRID_MARGIN`] on every side, with cells
//! of equal size per axis, one probe at each cell's centre. A position is kept when it lies
//! in the same free space as a probe known to be free (inside the same closed components of
//! the mesh: not inside a piece of furniture, not outside a closed room) and nothing of the
//! mesh is nearer than the margin along 26 directions. The spacing shrinks until the
//! asked-for count is kept; of the grids a cell finer or coarser per axis, the one nearest
//! the count is taken. Each run of kept positions along +X is one stage line, so
//! the paper's Eq. 2 (`P_k = P_s + k/n · (P_e − P_s)`) puts its probes on the grid.

use glam::Vec3;
use sslf_io::scene::StageGroup;

use crate::SimError;
use crate::scene::Scene;

/// How far a grid probe keeps from the mesh (and the grid from the bounding box), in scene
/// units: 0.2 m, about a tripod head's clearance and the committed stage lines' lowest
/// height above the sample room's floor (0.25–0.3 m).
pub const GRID_MARGIN: f32 = 0.2;

/// Most probes a grid may hold (a grid is asked for by count; this bounds the search).
pub const MAX_GRID_PROBES: u32 = 100_000;

/// Each try shrinks the spacing by this factor until the count is reached.
const SHRINK: f32 = 0.97;

/// Most spacing tries (0.97¹⁵⁰ ≈ 1 %: a scene whose free space is that much smaller than
/// its box has no room for the grid).
const MAX_TRIES: u32 = 150;

/// Stage lines of about `count` probes on a uniform grid over the free space of `scene`
/// that holds `free` (a position known to be free, e.g. a committed stage probe): the
/// spacing shrinks until `count` positions are kept, then of the grids one cell more or
/// fewer per axis around it, the one keeping the nearest count (the most cubic cells among
/// equals). Errors when `count` is 0 or above [`MAX_GRID_PROBES`], when `free` is itself
/// within [`GRID_MARGIN`] of the mesh, or when no spacing keeps `count` positions.
pub fn grid_groups(scene: &Scene, free: Vec3, count: u32) -> Result<Vec<StageGroup>, SimError> {
    if count == 0 || count > MAX_GRID_PROBES {
        return Err(SimError::Invalid(format!(
            "a probe grid of {count} probes: must be 1 … {MAX_GRID_PROBES}"
        )));
    }
    let (lo, hi) = sslf_model::mesh::bounds(&scene.mesh.positions);
    let (lo, hi) = (lo + Vec3::splat(GRID_MARGIN), hi - Vec3::splat(GRID_MARGIN));
    let size = hi - lo;
    if !(size.min_element() > 0.0 && size.is_finite()) {
        return Err(SimError::Invalid(format!(
            "a probe grid: the mesh's box less {GRID_MARGIN} on each side is empty"
        )));
    }
    let space = scene.enclosing(free);
    let is_free = |p: Vec3| clear(scene, p) && scene.enclosing(p) == space;
    if !is_free(free) {
        return Err(SimError::Invalid(format!(
            "a probe grid: the free position {free} is within {GRID_MARGIN} of the mesh"
        )));
    }
    let grid = |n: [u32; 3]| -> Vec<StageGroup> {
        let step = size / Vec3::new(n[0] as f32, n[1] as f32, n[2] as f32);
        let at = |i: u32, j: u32, k: u32| {
            lo + step * Vec3::new(i as f32 + 0.5, j as f32 + 0.5, k as f32 + 0.5)
        };
        stage_lines(n, step.x, at, &is_free)
    };
    let kept = |lines: &[StageGroup]| lines.iter().map(|g| g.count).sum::<u32>();
    let cells = |n: [u32; 3]| n.iter().map(|&v| u64::from(v)).product::<u64>();
    let mut spacing = (size.x * size.y * size.z / count as f32).cbrt();
    for _ in 0..MAX_TRIES {
        let r = (size / spacing).round().max(Vec3::ONE);
        let n = [r.x as u32, r.y as u32, r.z as u32];
        if cells(n) <= 8 * u64::from(MAX_GRID_PROBES) && kept(&grid(n)) >= count {
            return Ok(nearest_grid(n, count, size, &grid, &kept));
        }
        spacing *= SHRINK;
    }
    Err(SimError::Invalid(format!(
        "a probe grid of {count} probes: the free space around {free} does not hold them \
         {GRID_MARGIN} from the mesh"
    )))
}

/// Of the grids with one cell more, as many or one fewer per axis than `n`, the lines of
/// the one that keeps the count nearest `count`, the most cubic cells (largest over
/// smallest side) among equals.
fn nearest_grid(
    n: [u32; 3],
    count: u32,
    size: Vec3,
    grid: &impl Fn([u32; 3]) -> Vec<StageGroup>,
    kept: &impl Fn(&[StageGroup]) -> u32,
) -> Vec<StageGroup> {
    let around = |v: u32| [v.saturating_sub(1).max(1), v, v + 1];
    let mut best: Option<((u32, f32), Vec<StageGroup>)> = None;
    for a in around(n[0]) {
        for b in around(n[1]) {
            for c in around(n[2]) {
                let lines = grid([a, b, c]);
                let step = size / Vec3::new(a as f32, b as f32, c as f32);
                let key = (
                    kept(&lines).abs_diff(count),
                    step.max_element() / step.min_element(),
                );
                if best.as_ref().is_none_or(|(k, _)| key < *k) {
                    best = Some((key, lines));
                }
            }
        }
    }
    best.map(|(_, lines)| lines).unwrap_or_default()
}

/// The runs of free grid positions along +X as stage lines (`grid-<j>-<k>-<run>`), for a grid
/// of `n` cells of width `dx` along X whose cell centres `at` gives.
fn stage_lines(
    n: [u32; 3],
    dx: f32,
    at: impl Fn(u32, u32, u32) -> Vec3,
    is_free: &impl Fn(Vec3) -> bool,
) -> Vec<StageGroup> {
    let mut lines = Vec::new();
    for k in 0..n[2] {
        for j in 0..n[1] {
            let mut run: Option<(u32, u32)> = None;
            let mut runs = 0;
            for i in 0..=n[0] {
                let free = i < n[0] && is_free(at(i, j, k));
                match (free, run) {
                    (true, None) => run = Some((i, i)),
                    (true, Some((a, _))) => run = Some((a, i)),
                    (false, Some((a, b))) => {
                        let (start, last) = (at(a, j, k), at(b, j, k));
                        lines.push(StageGroup {
                            name: format!("grid-{j:02}-{k:02}-{runs}"),
                            start: start.to_array(),
                            end: (last + Vec3::X * dx).to_array(),
                            count: b - a + 1,
                            yaw_deg: 0.0,
                        });
                        runs += 1;
                        run = None;
                    }
                    (false, None) => {}
                }
            }
        }
    }
    lines
}

/// Whether nothing of the mesh is within [`GRID_MARGIN`] of `p` along any of 26 directions
/// (the faces, edges and corners of a cube).
fn clear(scene: &Scene, p: Vec3) -> bool {
    (-1i32..=1)
        .flat_map(|x| (-1i32..=1).flat_map(move |y| (-1i32..=1).map(move |z| (x, y, z))))
        .filter(|&d| d != (0, 0, 0))
        .all(|(x, y, z)| {
            let d = Vec3::new(x as f32, y as f32, z as f32).normalize();
            !scene.caster.occluded(p, d, GRID_MARGIN)
        })
}
