//! The model's kd-tree builder writes the layout the container's rules ask for
//! (conventions.md §6), and the rules catch a tree whose order is broken.

use sslf_container::schema::kdtree::check_layout;
use sslf_model::KdTree;

#[test]
fn the_builder_follows_the_layout_rules_and_breaks_are_caught() {
    // A 5 × 4 × 3 grid with unequal spacings (ties on every axis).
    let pts: Vec<[f32; 3]> = (0..60)
        .map(|i| {
            [
                (i % 5) as f32,
                (i / 5 % 4) as f32 * 0.5,
                (i / 20) as f32 * 2.0,
            ]
        })
        .collect();
    let t = KdTree::build(&pts).unwrap();
    check_layout(&t.index, &t.pos, &t.axis).unwrap();
    let mut index = t.index.clone();
    index[0] = index[1];
    assert!(check_layout(&index, &t.pos, &t.axis).is_err());
    let mut pos = t.pos.clone();
    pos.swap(0, 59);
    assert!(check_layout(&t.index, &pos, &t.axis).is_err());
}
