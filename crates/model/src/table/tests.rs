//! Tests of the radiance tables.

use super::*;
use crate::pose::stage_positions;
use proptest::prelude::*;

fn assert_rgb(a: [f32; 3], b: [f32; 3], tol: f32) {
    for k in 0..3 {
        assert!((a[k] - b[k]).abs() <= tol, "{a:?} vs {b:?}");
    }
}

/// Five samples around +Z: the axis and four at θ = π/4 in ±X, ±Y.
fn cross_table() -> RadianceTable {
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let dirs = [
        Vec3::Z,
        Vec3::new(s, 0.0, s),
        Vec3::new(0.0, s, s),
        Vec3::new(-s, 0.0, s),
        Vec3::new(0.0, -s, s),
    ];
    let rad = [
        [5.0, 5.0, 5.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [2.0, 2.0, 2.0],
    ];
    RadianceTable::build(&dirs, &rad, Vec3::Z).unwrap()
}

#[test]
fn duff_frame_is_orthonormal_and_disk_map_inverts() {
    for a in [
        Vec3::Z,
        -Vec3::Z,
        Vec3::X,
        Vec3::new(0.3, -0.4, -0.866),
        Vec3::new(1e-8, 0.0, -1.0),
    ] {
        let f = AxisFrame::new(a).unwrap();
        assert!((f.t.length() - 1.0).abs() < 1e-5 && (f.bt.length() - 1.0).abs() < 1e-5);
        assert!(f.t.dot(f.bt).abs() < 1e-5 && f.t.dot(f.axis).abs() < 1e-5);
        assert!((f.t.cross(f.bt) - f.axis).length() < 1e-5, "right-handed");
        // The axis maps to the centre up to the frame's own rounding (|a·t| ~ 1e-8).
        assert!(f.to_disk(f.axis).length() < 1e-7, "{:?}", f.to_disk(f.axis));
        let w = (f.axis + 0.7 * f.t - 0.2 * f.bt).normalize();
        assert!((f.from_disk(f.to_disk(w)) - w).length() < 1e-4);
    }
    // Axis +Z: t = +X, bt = +Y (s = 1, c = −1, b = 0), so the disk is Eq. 1's map:
    // +X at θ = π/2 lands at (0.5, 0).
    let f = AxisFrame::new(Vec3::Z).unwrap();
    assert_eq!(f.t, Vec3::X);
    assert_eq!(f.bt, Vec3::Y);
    assert!((f.to_disk(Vec3::X) - Vec2::new(0.5, 0.0)).length() < 1e-6);
    assert!((f.to_disk(-Vec3::Y) - Vec2::new(0.0, -0.5)).length() < 1e-6);
    assert!(AxisFrame::new(Vec3::ZERO).is_err());
    assert!(AxisFrame::new(Vec3::NAN).is_err());
}

#[test]
fn interpolation_at_a_sample_exactly() {
    let t = cross_table();
    assert_eq!(t.data().triangles.len(), 4);
    assert_rgb(t.lookup(Vec3::Z), [5.0; 3], 1e-6);
    let s = std::f32::consts::FRAC_1_SQRT_2;
    assert_rgb(t.lookup(Vec3::new(s, 0.0, s)), [1.0, 0.0, 0.0], 1e-5);
    assert_rgb(t.lookup(Vec3::new(0.0, -s, s)), [2.0; 3], 1e-5);
}

#[test]
fn interpolation_on_a_triangle_edge() {
    let t = cross_table();
    // Midway (in the disk) between the centre (0,0) and +X's sample (0.25, 0): a shared
    // edge of two triangles: (5 + 1)/2, 5/2, 5/2.
    let w = t.frame().from_disk(Vec2::new(0.125, 0.0));
    assert_rgb(t.lookup(w), [3.0, 2.5, 2.5], 1e-4);
    assert_rgb(t.lookup_brute_force(w), [3.0, 2.5, 2.5], 1e-4);
    // Inside: centroid of (0,0), (0.25,0), (0,0.25) → mean of values.
    let w = t.frame().from_disk(Vec2::new(0.25 / 3.0, 0.25 / 3.0));
    assert_rgb(t.lookup(w), [2.0, 2.0, 5.0 / 3.0], 1e-4);
}

#[test]
fn interpolation_at_a_hull_vertex_and_just_outside() {
    let t = cross_table();
    // Exactly at the hull vertex +X sample (0.25, 0): its value.
    assert_rgb(t.lookup_disk(Vec2::new(0.25, 0.0)), [1.0, 0.0, 0.0], 1e-6);
    // Just outside along +x: the vertex's value.
    let w = t.frame().from_disk(Vec2::new(0.25 + 1e-4, 0.0));
    assert_rgb(t.lookup(w), [1.0, 0.0, 0.0], 1e-3);
    // Far outside beyond the middle of the hull edge (0.25,0)–(0,0.25): the edge's
    // midpoint value (0.5, 0.5, 0).
    let w = t.frame().from_disk(Vec2::new(0.5, 0.5));
    assert_rgb(t.lookup(w), [0.5, 0.5, 0.0], 1e-4);
    // Continuity across the hull: just inside vs just outside the edge midpoint.
    let inside = t.lookup(t.frame().from_disk(Vec2::new(0.12499, 0.12499)));
    let outside = t.lookup(t.frame().from_disk(Vec2::new(0.12501, 0.12501)));
    assert_rgb(inside, outside, 2e-3);
    // The opposite pole of the axis (the singular point) still gives a hull value.
    let v = t.lookup(-Vec3::Z);
    assert!(v.iter().all(|x| x.is_finite() && *x >= 0.0));
}

#[test]
fn fewer_than_three_samples() {
    let one = RadianceTable::build(&[Vec3::X], &[[3.0, 2.0, 1.0]], Vec3::Z).unwrap();
    assert_rgb(one.lookup(-Vec3::Y), [3.0, 2.0, 1.0], 0.0);
    // Two samples at θ = π/2 in +X and +Y: disk (0.5, 0) and (0, 0.5).
    let two = RadianceTable::build(&[Vec3::X, Vec3::Y], &[[0.0; 3], [4.0; 3]], Vec3::Z).unwrap();
    assert!(two.data().triangles.is_empty());
    // The disk centre projects onto the middle of the segment.
    assert_rgb(two.lookup(Vec3::Z), [2.0; 3], 1e-5);
    // Beyond the ends: clamped.
    assert_rgb(two.lookup(-Vec3::Y), [0.0; 3], 1e-5);
    assert_rgb(two.lookup(Vec3::new(-1.0, 1.0, 0.0)), [4.0; 3], 1e-5);
    assert!(matches!(
        RadianceTable::build(&[], &[], Vec3::Z),
        Err(ModelError::EmptyTable)
    ));
}

#[test]
fn duplicate_and_near_duplicate_directions() {
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let d = Vec3::new(s, 0.0, s);
    // 1e-7 rad away from d, turned about Y.
    let near = glam::Quat::from_rotation_y(1e-7) * d;
    let dirs = [
        Vec3::Z,
        d,
        d,
        near,
        Vec3::new(0.0, s, s),
        Vec3::new(-s, 0.0, s),
    ];
    let rad = [[1.0; 3], [2.0; 3], [4.0; 3], [6.0; 3], [0.0; 3], [1.0; 3]];
    let t = RadianceTable::build(&dirs, &rad, Vec3::Z).unwrap();
    assert_eq!(t.len(), 4, "three copies merged into one");
    assert_rgb(t.lookup(d), [4.0; 3], 1e-4); // (2 + 4 + 6)/3
    // The centre sits (up to rounding) on the hull edge between ±X: any sliver there must
    // still interpolate within range.
    for x in [-0.2f32, -0.1, 0.0, 0.1, 0.2] {
        for y in [-1e-3f32, -1e-6, 0.0, 1e-6, 1e-3] {
            let v = t.lookup_disk(Vec2::new(x, y));
            assert!(
                v.iter()
                    .all(|c| c.is_finite() && (0.0..=4.0 + 1e-5).contains(c)),
                "{v:?}"
            );
        }
    }
}

/// Probes on a straight stage seen from a vertex: directions on one great circle.
#[test]
fn collinear_samples_from_a_translation_stage() {
    let vertex = Vec3::new(0.3, 0.2, 0.0);
    let probes = stage_positions(Vec3::new(-0.5, 0.2, 1.5), Vec3::new(1.5, 0.2, 1.5), 20);
    let dirs: Vec<Vec3> = probes.iter().map(|p| *p - vertex).collect();
    let rad: Vec<[f32; 3]> = (0..20).map(|k| [k as f32, 0.0, 1.0]).collect();
    // (a) The great circle passes the axis (stage right above, axis = floor normal): the
    // disk points lie on a line → line rule.
    let t = RadianceTable::build(&dirs, &rad, Vec3::Z).unwrap();
    assert!(
        t.data().triangles.is_empty(),
        "degenerate triangulation avoided"
    );
    for (k, d) in dirs.iter().enumerate() {
        assert_rgb(t.lookup(*d), rad[k], 1e-3);
    }
    // Between probes 4 and 5: between their values; off the line: its projection.
    let mid = (dirs[4].normalize() + dirs[5].normalize()).normalize();
    let v = t.lookup(mid);
    assert!(v[0] > 4.0 && v[0] < 5.0, "{v:?}");
    let off = mid + Vec3::new(0.0, 0.3, 0.0);
    let v = t.lookup(off);
    assert!(v[0] >= 3.0 && v[0] <= 6.0 && v[0].is_finite(), "{v:?}");
    assert_rgb(t.lookup(Vec3::new(-1.0, 0.0, 0.05)), rad[0], 1e-5);
    // (b) The circle misses the axis (tilted axis): an arc, properly triangulated, thin
    // triangles, every value still in range.
    let t = RadianceTable::build(&dirs, &rad, Vec3::new(0.0, 0.6, 0.8)).unwrap();
    assert!(!t.data().triangles.is_empty());
    for (k, d) in dirs.iter().enumerate() {
        assert_rgb(t.lookup(*d), rad[k], 1e-3);
    }
    for k in 0..200 {
        let a = k as f32 * 0.031;
        let w = Vec3::new(a.cos(), a.sin(), 0.5 + 0.4 * (k as f32 * 0.7).sin());
        let v = t.lookup(w);
        assert!((0.0..=19.0 + 1e-3).contains(&v[0]), "{v:?}");
        assert!((v[2] - 1.0).abs() < 1e-6, "{v:?}");
        assert_rgb(v, t.lookup_brute_force(w), 1e-4);
    }
}

/// Samples straddling the lat-long seam φ = 0/2π and the table frame's own atan2 branch cut.
#[test]
fn samples_straddling_the_seam() {
    // Directions around −X (φ = π, the frame's atan2 cut at axis +Z lies along −X).
    let mut dirs = Vec::new();
    let mut rad = Vec::new();
    for k in 0..12 {
        let phi = std::f32::consts::PI + (k as f32 - 5.5) * 0.05;
        for th in [1.0f32, 1.2] {
            dirs.push(crate::projection::from_spherical(th, phi));
            rad.push([1.0 + (phi - std::f32::consts::PI).abs(), th, 0.0]);
        }
    }
    let t = RadianceTable::build(&dirs, &rad, Vec3::Z).unwrap();
    // At φ = π exactly (between the two middle columns): value ≈ 1.025, smooth.
    let v = t.lookup(crate::projection::from_spherical(1.1, std::f32::consts::PI));
    assert!((v[0] - 1.025).abs() < 1e-2, "{v:?}");
    let v1 = t.lookup(crate::projection::from_spherical(
        1.1,
        std::f32::consts::PI - 1e-4,
    ));
    let v2 = t.lookup(crate::projection::from_spherical(
        1.1,
        std::f32::consts::PI + 1e-4,
    ));
    assert_rgb(v1, v2, 1e-3);
    // Around +X (the lat-long seam φ = 0 = 2π) with the mean axis.
    let dirs: Vec<Vec3> = dirs.iter().map(|d| Vec3::new(-d.x, -d.y, d.z)).collect();
    let t = RadianceTable::build_mean_axis(&dirs, &rad).unwrap();
    let v1 = t.lookup(crate::projection::from_spherical(1.1, 1e-4));
    let v2 = t.lookup(crate::projection::from_spherical(
        1.1,
        std::f32::consts::TAU - 1e-4,
    ));
    assert_rgb(v1, v2, 1e-3);
}

#[test]
fn plain_data_roundtrip_without_retriangulating() {
    let t = cross_table();
    let data = t.data().clone();
    let back = RadianceTable::from_data(data.clone()).unwrap();
    for w in [Vec3::X, Vec3::new(0.2, 0.1, 0.9), -Vec3::Z] {
        assert_eq!(t.lookup(w), back.lookup(w));
    }
    let mut bad = data.clone();
    bad.triangles.push([0, 1, 99]);
    assert!(matches!(
        RadianceTable::from_data(bad),
        Err(ModelError::InvalidTable(_))
    ));
    let mut bad = data.clone();
    bad.radiance[0][1] = -1.0;
    assert!(RadianceTable::from_data(bad).is_err());
    let mut bad = data;
    bad.coords.pop();
    assert!(matches!(
        RadianceTable::from_data(bad),
        Err(ModelError::LengthMismatch { .. })
    ));
}

/// A stored table (from another writer) with a zero-area triangle still interpolates
/// along the degenerate triangle's edge instead of jumping to the hull.
#[test]
fn degenerate_stored_triangle_interpolates_along_its_edge() {
    let data = TableArrays {
        coords: vec![[0.0, 0.0], [0.2, 0.0], [0.4, 0.0], [0.2, 0.2]],
        directions: vec![[0.0, 0.0, 1.0]; 4],
        radiance: vec![[0.0; 3], [5.0; 3], [4.0; 3], [9.0; 3]],
        // (0, 1, 2) is collinear: zero area. (0, 2, 3) covers the rest.
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        axis: [0.0, 0.0, 1.0],
    };
    let t = RadianceTable::from_data(data).unwrap();
    // Sample 1 (value 5) sits on the edge: honoured, not skipped (triangle (0, 2, 3)
    // alone would give 1.0 and 3.0 here).
    assert_rgb(t.lookup_disk(Vec2::new(0.1, 0.0)), [2.5; 3], 1e-6);
    assert_rgb(t.lookup_disk(Vec2::new(0.3, 0.0)), [4.5; 3], 1e-6);
    assert_rgb(t.lookup_disk(Vec2::new(0.2, 0.0)), [5.0; 3], 1e-6);
}

/// Sec. 3.1.2 / Eq. 5: a ceiling vertex seen by three lat-long probes below it; each
/// probe's image is a constant colour, so each sample carries its probe's colour, and
/// the sample directions are vertex → probe.
#[test]
fn vertex_samples_from_probes_and_eq5_directions() {
    use crate::lights::ProbeView;
    use crate::pose::Pose;
    use crate::projection::{Projection, spherical_angles};
    let vertex = Vec3::new(0.0, 0.0, 3.0);
    let colours = [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]];
    let positions = [
        Vec3::new(1.0, 0.0, 2.0),
        Vec3::new(0.0, 1.0, 2.0),
        Vec3::new(-1.0, -1.0, 1.0),
    ];
    let images: Vec<crate::image::HdrImage> = colours
        .iter()
        .map(|c| {
            let mut img = crate::image::HdrImage::new(8, 4);
            img.pixels.iter_mut().for_each(|p| *p = *c);
            img
        })
        .collect();
    let mut views: Vec<ProbeView> = images
        .iter()
        .zip(positions)
        .map(|(image, p)| ProbeView {
            image,
            projection: Projection::LatLong,
            pose: Pose::at(p),
            missing_cone: 0.0,
        })
        .collect();
    let (dirs, rad) = vertex_samples(vertex, &views, None);
    assert_eq!(rad, colours.to_vec());
    // Eq. 5 golden for probe 0: v = (1, 0, −1): θ = acos(−1/√2) = 3π/4, φ = 0.
    let (t, f) = spherical_angles(dirs[0]);
    assert!((t - 0.75 * std::f32::consts::PI).abs() < 1e-6 && f == 0.0);
    // Probe 2: v = (−1, −1, −2): θ = acos(−2/√6) = 2.526113, φ = 5π/4.
    let (t, f) = spherical_angles(dirs[2]);
    assert!((t - 2.526_113).abs() < 1e-5 && (f - 1.25 * std::f32::consts::PI).abs() < 1e-5);
    // The table built from them, around the downward normal, returns each colour towards
    // its probe.
    let t = RadianceTable::build(&dirs, &rad, -Vec3::Z).unwrap();
    for (d, c) in dirs.iter().zip(colours) {
        assert_rgb(t.lookup(*d), c, 1e-4);
    }
    // A missing cone that hides the vertex from probe 0 (looking straight up is θ = 0,
    // the cone is around −Z: tilt probe 0 upside down so the vertex falls in it).
    views[0].pose.rotation = glam::Mat3::from_rotation_x(std::f32::consts::PI);
    views[0].missing_cone = 1.0;
    let (dirs, _) = vertex_samples(vertex, &views, None);
    assert_eq!(dirs.len(), 2);
    // An occluder between probe 1 and the vertex removes it.
    let wall = [
        Vec3::new(-5.0, 0.5, -5.0),
        Vec3::new(5.0, 0.5, -5.0),
        Vec3::new(5.0, 0.5, 5.0),
        Vec3::new(-5.0, 0.5, 5.0),
    ];
    let rc = crate::raycast::RayCaster::new(&wall, &[[0, 1, 2], [0, 2, 3]]);
    let (_, rad) = vertex_samples(vertex, &views, Some(&rc));
    assert_eq!(rad, vec![colours[2]]);
}

#[test]
fn bad_samples_are_errors_and_negatives_clamp() {
    assert!(RadianceTable::build(&[Vec3::NAN], &[[1.0; 3]], Vec3::Z).is_err());
    assert!(RadianceTable::build(&[Vec3::ZERO], &[[1.0; 3]], Vec3::Z).is_err());
    assert!(RadianceTable::build(&[Vec3::X], &[[f32::INFINITY; 3]], Vec3::Z).is_err());
    assert!(RadianceTable::build(&[Vec3::X], &[], Vec3::Z).is_err());
    let t = RadianceTable::build(&[Vec3::X], &[[-1.0, 2.0, 0.0]], Vec3::Z).unwrap();
    assert_eq!(t.lookup(Vec3::X), [0.0, 2.0, 0.0]);
}

#[test]
fn surface_interpolation_over_a_triangle() {
    let a = RadianceTable::build(&[Vec3::Z], &[[1.0; 3]], Vec3::Z).unwrap();
    let b = RadianceTable::build(&[Vec3::Z], &[[4.0; 3]], Vec3::Z).unwrap();
    let c = cross_table();
    // At vertex a: a's value; at the centroid: mean of the three lookups.
    assert_rgb(
        interpolate_over_triangle([&a, &b, &c], [1.0, 0.0, 0.0], Vec3::Z),
        [1.0; 3],
        1e-6,
    );
    let v = interpolate_over_triangle([&a, &b, &c], [1.0 / 3.0; 3], Vec3::Z);
    assert_rgb(v, [10.0 / 3.0; 3], 1e-5);
    // Negative / NaN weights are clamped.
    let v = interpolate_over_triangle([&a, &b, &c], [-1.0, f32::NAN, 0.0], Vec3::Z);
    assert_rgb(v, [10.0 / 3.0; 3], 1e-5);
}

fn sample_set() -> impl Strategy<Value = Vec<(f32, f32, f32)>> {
    prop::collection::vec(
        (0.0f32..2.8, 0.0f32..std::f32::consts::TAU, 0.0f32..1e4),
        1..40,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn prop_lookup_finite_nonnegative_within_hull(
        samples in sample_set(),
        q in (0.0f32..std::f32::consts::PI, 0.0f32..std::f32::consts::TAU),
        ax in (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0),
    ) {
        let dirs: Vec<Vec3> = samples.iter().map(|s| crate::projection::from_spherical(s.0, s.1)).collect();
        let rad: Vec<[f32; 3]> = samples.iter().map(|s| [s.2, 1.0, 0.5 * s.2]).collect();
        let axis = Vec3::new(ax.0, ax.1, ax.2);
        let axis = if axis.length() < 1e-3 { Vec3::Z } else { axis };
        let t = RadianceTable::build(&dirs, &rad, axis).unwrap();
        let w = crate::projection::from_spherical(q.0, q.1);
        let v = t.lookup(w);
        let (lo, hi) = rad.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), r| (l.min(r[0]), h.max(r[0])));
        prop_assert!(v.iter().all(|x| x.is_finite() && *x >= 0.0));
        prop_assert!(v[0] >= lo * (1.0 - 1e-5) - 1e-3 && v[0] <= hi * (1.0 + 1e-5) + 1e-3, "{:?} not in [{}, {}]", v, lo, hi);
        prop_assert!((v[1] - 1.0).abs() < 1e-4);
        let b = t.lookup_brute_force(w);
        for k in 0..3 { prop_assert!((v[k] - b[k]).abs() <= 1e-3 * (1.0 + b[k].abs())); }
        let back = RadianceTable::from_data(t.data().clone()).unwrap();
        prop_assert_eq!(back.lookup(w), v);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// Surface interpolation stays within the range of the three tables' values.
    #[test]
    fn prop_surface_interpolation_convex(
        seeds in prop::collection::vec(sample_set(), 3),
        w in (-0.5f32..1.0, -0.5f32..1.0, -0.5f32..1.0),
        q in (0.0f32..std::f32::consts::PI, 0.0f32..std::f32::consts::TAU),
    ) {
        let tables: Vec<RadianceTable> = seeds.iter().map(|s| {
            let dirs: Vec<Vec3> = s.iter().map(|x| crate::projection::from_spherical(x.0, x.1)).collect();
            let rad: Vec<[f32; 3]> = s.iter().map(|x| [x.2, x.2, x.2]).collect();
            RadianceTable::build_mean_axis(&dirs, &rad).unwrap()
        }).collect();
        let v = interpolate_over_triangle([&tables[0], &tables[1], &tables[2]], [w.0, w.1, w.2], crate::projection::from_spherical(q.0, q.1));
        let all = seeds.iter().flatten().map(|x| x.2);
        let (lo, hi) = all.fold((f32::INFINITY, 0.0f32), |(l, h), x| (l.min(x), h.max(x)));
        prop_assert!(v.iter().all(|x| x.is_finite() && *x >= lo * (1.0 - 1e-5) - 1e-3 && *x <= hi * (1.0 + 1e-5) + 1e-3), "{:?}", v);
    }

    /// Garbage plain data is rejected or answers finite values; it never panics.
    #[test]
    fn prop_from_data_never_panics(
        coords in prop::collection::vec((-2.0f32..2.0, -2.0f32..2.0), 0..12),
        tris in prop::collection::vec((0u32..14, 0u32..14, 0u32..14), 0..12),
        q in (-2.0f32..2.0, -2.0f32..2.0),
    ) {
        let n = coords.len();
        let data = TableArrays {
            coords: coords.iter().map(|c| [c.0, c.1]).collect(),
            directions: vec![[0.0, 0.0, 1.0]; n],
            radiance: (0..n).map(|i| [i as f32; 3]).collect(),
            triangles: tris.iter().map(|t| [t.0, t.1, t.2]).collect(),
            axis: [0.0, 0.0, 1.0],
        };
        if let Ok(t) = RadianceTable::from_data(data) {
            let v = t.lookup_disk(Vec2::new(q.0, q.1));
            prop_assert!(v.iter().all(|x| x.is_finite() && *x >= 0.0 && *x <= n as f32));
        }
    }
}
