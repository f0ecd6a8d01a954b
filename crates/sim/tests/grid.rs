//! Probe grids over a scene's free space (`sslf_sim::capture::grid_groups`).

mod common;

use common::Builder;
use glam::Vec3;
use sslf_io::scene::StageGroup;
use sslf_model::stage_positions;
use sslf_sim::Scene;
use sslf_sim::capture::{GRID_MARGIN, grid_groups};

/// A closed 4 × 3 × 2.5 room (faces inward) holding a closed 1 × 1 × 0.8 table block on
/// its floor.
fn room_with_table() -> Scene {
    let mut b = Builder::default();
    let grey = b.material(0.5, 0.0);
    b.cube(grey, Vec3::ZERO, Vec3::new(4.0, 3.0, 2.5), true);
    b.cube(
        grey,
        Vec3::new(1.5, 1.0, 0.0),
        Vec3::new(2.5, 2.0, 0.8),
        false,
    );
    Scene::new(b.geo, None, None, "m").unwrap()
}

fn positions(lines: &[StageGroup]) -> Vec<Vec3> {
    lines
        .iter()
        .flat_map(|g| stage_positions(Vec3::from_array(g.start), Vec3::from_array(g.end), g.count))
        .collect()
}

#[test]
fn grid_probes_lie_in_free_space_on_uniform_stage_lines() {
    let scene = room_with_table();
    let free = Vec3::new(0.5, 0.5, 1.0);
    let lines = grid_groups(&scene, free, 60).unwrap();
    let p = positions(&lines);
    // About the count: of the 27 grids a cell finer or coarser per axis around the first
    // spacing that holds it, the nearest (58 here; a
    // tenth off would mean the neighbours were not searched).
    assert!((54..=66).contains(&p.len()), "{}", p.len());
    let room = Vec3::new(4.0, 3.0, 2.5);
    // The table and the margin around it.
    let by_table = |q: Vec3| {
        (1.5 - GRID_MARGIN..=2.5 + GRID_MARGIN).contains(&q.x)
            && (1.0 - GRID_MARGIN..=2.0 + GRID_MARGIN).contains(&q.y)
            && q.z <= 0.8 + GRID_MARGIN
    };
    for &q in &p {
        let inside = q.cmpge(Vec3::splat(GRID_MARGIN)).all() && q.cmple(room - GRID_MARGIN).all();
        assert!(inside && !by_table(q), "{q}");
    }
    // Uniform: every line has the same step along +X and none across it; the heights and
    // rows fall on the same steps.
    let dx = |g: &StageGroup| (g.end[0] - g.start[0]) / g.count as f32;
    for g in &lines {
        assert!((dx(g) - dx(&lines[0])).abs() < 1e-4, "{}", g.name);
        assert_eq!(g.start[1..], g.end[1..], "{}", g.name);
    }
    // The grid goes on above the table, and the table's rows are split around it.
    assert!(
        p.iter()
            .any(|q| q.z > 1.0 && (1.6..2.4).contains(&q.x) && (1.1..1.9).contains(&q.y))
    );
    assert!(
        lines.len()
            > lines
                .iter()
                .map(|g| (g.start[1].to_bits(), g.start[2].to_bits()))
                .collect::<std::collections::HashSet<_>>()
                .len()
    );
}

#[test]
fn a_grid_keeps_to_the_free_space_it_is_given() {
    let scene = room_with_table();
    // From inside the closed table block, the grid is the block's inside.
    let lines = grid_groups(&scene, Vec3::new(2.0, 1.5, 0.4), 4).unwrap();
    for q in positions(&lines) {
        assert!(
            (1.5..2.5).contains(&q.x) && (1.0..2.0).contains(&q.y) && q.z < 0.8,
            "{q}"
        );
    }
    // A free position by a wall, and counts of none or past the bound, are refused.
    for (free, n) in [
        (Vec3::new(0.05, 1.5, 1.0), 10),
        (Vec3::new(0.5, 0.5, 1.0), 0),
        (
            Vec3::new(0.5, 0.5, 1.0),
            sslf_sim::capture::MAX_GRID_PROBES + 1,
        ),
    ] {
        assert!(grid_groups(&scene, free, n).is_err(), "{free} {n}");
    }
}

/// The table block stands on the floor, its bottom face in the floor's plane: a point inside
/// it is inside both closed components and one beside it inside the room alone, whichever of
/// the coincident faces a ray through them reports first.
#[test]
fn enclosure_counts_each_component_where_faces_coincide() {
    let scene = room_with_table();
    assert_eq!(scene.enclosing(Vec3::new(2.0, 1.5, 0.4)), [true, true]);
    assert_eq!(scene.enclosing(Vec3::new(1.1, 1.5, 0.725)), [true, false]);
}
