//! The model's kd-tree builder writes the layout the container's rules ask for
//! (conventions.md §6), and the rules catch a tree whose order is broken.

use sslf_container::schema::kdtree::check_layout;
use sslf_model::KdTree;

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
fn the_builder_follows_the_layout_rules_and_breaks_are_caught() {
    let t = KdTree::build(&grid_points()).unwrap();
    check_layout(&t.index, &t.pos, &t.axis).unwrap();
    let mut index = t.index.clone();
    index[0] = index[1];
    assert!(check_layout(&index, &t.pos, &t.axis).is_err());
    let mut pos = t.pos.clone();
    pos.swap(0, 59);
    assert!(check_layout(&t.index, &pos, &t.axis).is_err());
}
