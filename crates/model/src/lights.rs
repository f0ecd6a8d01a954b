//! Light-source extraction (Sec. 3.1.1): Otsu's threshold on each probe's log luminance
//! ([`otsu_threshold`], [`luminance_thresholds`]), the bright pixels cast onto the mesh, hit
//! counts per triangle, and a second Otsu on the counts.

mod otsu;

use glam::Vec3;

use crate::image::{HdrImage, luminance};
use crate::pose::Pose;
use crate::projection::{PixelDirs, Projection};
use crate::raycast::RayCaster;

use otsu::is_bright;
pub use otsu::{
    OTSU_BINS, bright_mask, log_luminance_threshold, luminance_threshold, luminance_thresholds,
    otsu_threshold,
};

/// One probe as light extraction sees it.
#[derive(Clone, Copy, Debug)]
pub struct ProbeView<'a> {
    /// The probe's HDR image.
    pub image: &'a HdrImage,
    /// Its projection.
    pub projection: Projection,
    /// Its pose (position and world-from-probe rotation).
    pub pose: Pose,
    /// Half-angle of its missing cone around probe −Z (0 for none).
    pub missing_cone: f32,
}

/// The result of light-source extraction.
#[derive(Clone, Debug, PartialEq)]
pub struct LightExtraction {
    /// Each probe's luminance threshold (`None`: no bright pixels, e.g. a constant image).
    pub pixel_thresholds: Vec<Option<f32>>,
    /// Bright pixels cast, over all probes.
    pub rays_cast: u64,
    /// Hits per triangle (indexed like the mesh's triangles).
    pub hit_counts: Vec<u32>,
    /// Hits per triangle of the pixels above the candidate threshold
    /// ([`luminance_thresholds`]), the bright ones included.
    pub candidate_counts: Vec<u32>,
    /// Minimum hit count a triangle needs to be a light source (Otsu on the non-zero counts).
    pub count_threshold: u32,
    /// The light-source triangles, ascending.
    pub triangles: Vec<u32>,
}

/// Otsu threshold on per-triangle hit counts: the minimum count kept. Only triangles with at
/// least one hit take part ("only a small part of patches contain intersections"; counting the
/// many zeros would always split at zero). When all hit triangles have the same count, all are
/// kept (threshold = that count). `0` when nothing was hit.
pub fn count_threshold(hit_counts: &[u32]) -> u32 {
    let nz: Vec<u32> = hit_counts.iter().copied().filter(|&c| c > 0).collect();
    let Some(&min) = nz.iter().min() else {
        return 0;
    };
    match otsu_threshold(nz.iter().map(|&c| c as f32)) {
        // Counts are integers: keep those strictly above the split.
        Some(t) => (t.floor() as u32 + 1).max(min),
        None => min,
    }
}

/// The vertices of the light-source triangles, ascending and without repeats: where the
/// anisotropic point lights of Sec. 3.1.2 are created. Out-of-range triangle numbers are
/// skipped.
pub fn light_source_vertices(triangles: &[[u32; 3]], light_triangles: &[u32]) -> Vec<u32> {
    let mut v: Vec<u32> = light_triangles
        .iter()
        .filter_map(|&t| triangles.get(t as usize))
        .flatten()
        .copied()
        .collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// `mesh` with the vertices that light sources of different radiance share split, one copy
/// for each light about the vertex, so that each light's triangles interpolate only its own
/// vertex tables (Sec. 3.1.3). A panel of two triangles at radiances 2 : 1 otherwise blends
/// the bright triangle's corner tables into the dim one across their shared edge (a third of
/// the dim triangle's light wrong). Around each vertex, light triangles `a` and `b` are one
/// light when `different(a, b)` is false, directly or through others about the vertex; the
/// first light keeps the vertex, each other gets a copy (same position and normal). Triangle
/// numbers do not change, so a ray caster over `mesh` serves the result. Returns the mesh and
/// how many vertices were added.
pub fn split_light_seams(
    mesh: &crate::mesh::Mesh,
    light_triangles: &[u32],
    different: impl Fn(u32, u32) -> bool,
) -> (crate::mesh::Mesh, usize) {
    let mut out = mesh.clone();
    let mut about: std::collections::BTreeMap<u32, Vec<u32>> = std::collections::BTreeMap::new();
    for &t in light_triangles {
        for &v in mesh.triangles.get(t as usize).into_iter().flatten() {
            about.entry(v).or_default().push(t);
        }
    }
    let mut added = 0;
    for (v, tris) in about {
        // Lights about `v`: each triangle joins the first group holding one it is not
        // different from, merging the groups it bridges.
        let mut groups: Vec<Vec<u32>> = Vec::new();
        for &t in &tris {
            let (mut joined, rest): (Vec<Vec<u32>>, Vec<Vec<u32>>) = groups
                .into_iter()
                .partition(|g| g.iter().any(|&u| !different(t, u)));
            let mut merged: Vec<u32> = joined.drain(..).flatten().collect();
            merged.push(t);
            groups = rest;
            groups.push(merged);
        }
        if groups.len() < 2 {
            continue;
        }
        // The group holding the lowest triangle number keeps `v`, for a result independent of
        // merge order.
        groups.sort_by_key(|g| g.iter().copied().min());
        for g in &groups[1..] {
            let copy = out.positions.len() as u32;
            out.positions.push(mesh.positions[v as usize]);
            if let Some(&n) = mesh.normals.get(v as usize) {
                out.normals.push(n);
            }
            for &t in g {
                for slot in out.triangles[t as usize].iter_mut() {
                    if *slot == v {
                        *slot = copy;
                    }
                }
            }
            added += 1;
        }
    }
    (out, added)
}

/// Light-source extraction over all probes (Sec. 3.1.1 steps 1–4): bright pixels (Otsu on log
/// luminance per probe) are cast from the probe centre along their pixel-centre direction;
/// hits are counted per triangle; triangles with fewer hits than Otsu's threshold on the
/// counts are dropped; the rest are the light sources. Pixels above the lower, candidate
/// threshold ([`luminance_thresholds`]) are cast too and counted in `candidate_counts`.
/// Pixels outside the projection's valid region or in the missing cone are left out of both
/// the thresholds and the casting.
pub fn extract_light_triangles(probes: &[ProbeView<'_>], caster: &RayCaster) -> LightExtraction {
    extract_light_triangles_with(probes, caster, None)
}

/// [`extract_light_triangles`] reading the pixel directions of probes of `dirs`'s format from
/// it instead of computing them (a capture's probes mostly share one format); probes of
/// another format get theirs computed.
pub fn extract_light_triangles_with(
    probes: &[ProbeView<'_>],
    caster: &RayCaster,
    dirs: Option<&PixelDirs>,
) -> LightExtraction {
    let mut hit_counts = vec![0u32; caster.triangle_count()];
    let mut candidate_counts = vec![0u32; caster.triangle_count()];
    let mut pixel_thresholds = Vec::with_capacity(probes.len());
    let mut rays_cast = 0u64;
    for probe in probes {
        let img = probe.image;
        let (w, h) = (img.width, img.height);
        if img.pixels.len() != w as usize * h as usize {
            pixel_thresholds.push(None);
            continue;
        }
        // Valid pixels only: outside the disk or in the missing cone there is no light, and
        // their zeros would skew the histogram.
        let own;
        let dirs = match dirs.filter(|t| t.is_for(probe.projection, w, h, probe.missing_cone)) {
            Some(t) => t.dirs(),
            None => {
                own = PixelDirs::new(probe.projection, w, h, probe.missing_cone);
                own.dirs()
            }
        };
        let thr = luminance_thresholds(
            img.pixels
                .iter()
                .zip(dirs)
                .filter(|(_, d)| d.is_some())
                .map(|(p, _)| luminance(*p)),
        );
        pixel_thresholds.push(thr.map(|t| t.0));
        let Some((thr, low)) = thr else {
            continue;
        };
        if !probe.pose.position.is_finite() {
            continue;
        }
        for (p, d) in img.pixels.iter().zip(dirs) {
            let Some(d) = d else {
                continue;
            };
            let y = luminance(*p);
            if !is_bright(y, low) {
                continue;
            }
            let bright = is_bright(y, thr);
            let w: Vec3 = probe.pose.dir_to_world(*d);
            rays_cast += u64::from(bright);
            if let Some(h) = caster.closest_hit(probe.pose.position, w, f32::INFINITY) {
                if let Some(c) = candidate_counts.get_mut(h.triangle as usize) {
                    *c += 1;
                }
                if let Some(c) = hit_counts.get_mut(h.triangle as usize).filter(|_| bright) {
                    *c += 1;
                }
            }
        }
    }
    let count_threshold = count_threshold(&hit_counts);
    let triangles = hit_counts
        .iter()
        .enumerate()
        .filter(|(_, c)| **c > 0 && **c >= count_threshold)
        .map(|(t, _)| t as u32)
        .collect();
    LightExtraction {
        pixel_thresholds,
        rays_cast,
        hit_counts,
        candidate_counts,
        count_threshold,
        triangles,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raycast::tests::box_room;

    /// A panel of two triangles sharing an edge, plus a wall triangle on the same vertex:
    /// told apart, the second light gets its own copies of the shared edge's two vertices
    /// and the wall keeps the originals; one light, nothing changes.
    #[test]
    fn lights_of_different_radiance_get_their_own_vertices() {
        let mesh = crate::mesh::Mesh {
            positions: vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
                Vec3::new(0.0, 0.0, -1.0),
            ],
            normals: vec![Vec3::Z; 5],
            triangles: vec![[0, 1, 2], [0, 2, 3], [0, 4, 1]],
        };
        let (same, added) = split_light_seams(&mesh, &[0, 1], |_, _| false);
        assert_eq!((added, &same), (0, &mesh));
        let (split, added) = split_light_seams(&mesh, &[0, 1], |a, b| a != b);
        assert_eq!(added, 2);
        assert_eq!(split.positions.len(), 7);
        assert_eq!(split.normals.len(), 7);
        assert_eq!(split.triangles[0], [0, 1, 2]);
        assert_eq!(split.triangles[2], [0, 4, 1]);
        let t1 = split.triangles[1];
        assert!(t1[0] >= 5 && t1[1] >= 5 && t1[2] == 3, "{t1:?}");
        for (k, &v) in t1.iter().enumerate() {
            assert_eq!(
                split.positions[v as usize],
                mesh.positions[mesh.triangles[1][k] as usize]
            );
        }
        assert_eq!(light_source_vertices(&split.triangles, &[0, 1]).len(), 6);
    }

    #[test]
    fn count_threshold_cases() {
        assert_eq!(count_threshold(&[]), 0);
        assert_eq!(count_threshold(&[0, 0]), 0);
        assert_eq!(count_threshold(&[0, 5, 5, 0]), 5);
        // Stray hits (1, 2) vs a lamp (40, 45, 50).
        let t = count_threshold(&[1, 0, 2, 40, 45, 50, 0]);
        assert!(t > 2 && t <= 40, "{t}");
    }

    /// A box room with a bright ceiling patch, seen by two lat-long probes.
    #[test]
    fn extraction_finds_the_lamp_triangles() {
        let (mut p, mut t) = box_room(Vec3::ZERO, Vec3::new(4.0, 4.0, 3.0));
        // A lamp: a small quad just under the ceiling (facing down), triangles 12 and 13.
        let base = p.len() as u32;
        p.extend([
            Vec3::new(1.5, 1.5, 2.99),
            Vec3::new(2.5, 1.5, 2.99),
            Vec3::new(2.5, 2.5, 2.99),
            Vec3::new(1.5, 2.5, 2.99),
        ]);
        t.push([base, base + 2, base + 1]);
        t.push([base, base + 3, base + 2]);
        let rc = RayCaster::new(&p, &t);
        let (w, h) = (64u32, 32u32);
        let poses = [
            Pose::at(Vec3::new(1.0, 1.2, 1.5)),
            Pose::at(Vec3::new(3.0, 2.8, 1.2)),
        ];
        let mut images = Vec::new();
        for pose in &poses {
            let mut img = HdrImage::new(w, h);
            for j in 0..h {
                for i in 0..w {
                    let d = Projection::LatLong.pixel_dir(i, j, w, h).unwrap();
                    let hit = rc.closest_hit(pose.position, d, 100.0).unwrap();
                    // Specular glints (every 97th pixel) give the walls stray hits, as the
                    // paper's window reflections do; the count Otsu must drop them.
                    let glint = (j * w + i) % 97 == 5;
                    let v = if hit.triangle >= 12 || glint {
                        5000.0
                    } else {
                        0.2 + 0.1 * (i % 3) as f32
                    };
                    img.set(i, j, [v; 3]);
                }
            }
            images.push(img);
        }
        let views: Vec<ProbeView> = images
            .iter()
            .zip(poses)
            .map(|(image, pose)| ProbeView {
                image,
                projection: Projection::LatLong,
                pose,
                missing_cone: 0.0,
            })
            .collect();
        let ex = extract_light_triangles(&views, &rc);
        assert_eq!(ex.triangles, vec![12, 13], "{ex:?}");
        assert_eq!(light_source_vertices(&t, &ex.triangles), vec![8, 9, 10, 11]);
        assert_eq!(light_source_vertices(&t, &[99]), Vec::<u32>::new());
        assert!(
            ex.hit_counts[..12].iter().any(|c| *c > 0),
            "glints hit the walls"
        );
        assert!(ex.rays_cast > 0);
        assert_eq!(
            ex.hit_counts.iter().map(|c| *c as u64).sum::<u64>(),
            ex.rays_cast
        );
    }

    /// Outside-the-disk zeros of an angular-map probe do not take part in its threshold.
    ///
    /// Valid pixels: 40 % at 100, 40 % at 10, 20 % at 1 (by disk area, r = θ/π). Otsu on their
    /// log10 values {2, 1, 0}: split {0,1}|{2} scores 0.6·0.4·(2 − 0.667)² = 0.427 against
    /// {0}|{1,2}'s 0.2·0.8·1.5² = 0.36, so only the 100s are bright. Counting the ~21 % of
    /// outside pixels (black level 1) would flip it to 0.526 vs 0.512 and make the 10s bright too.
    #[test]
    fn threshold_uses_valid_pixels_only() {
        let (w, h) = (64u32, 64u32);
        let level = |d: Vec3| {
            let r = d.z.clamp(-1.0, 1.0).acos() / std::f32::consts::PI;
            if r < 0.4f32.sqrt() {
                100.0
            } else if r < 0.8f32.sqrt() {
                10.0
            } else {
                1.0
            }
        };
        let mut img = HdrImage::new(w, h);
        let mut brightest = 0u64;
        for j in 0..h {
            for i in 0..w {
                match Projection::AngularMap.pixel_dir(i, j, w, h) {
                    Some(d) => {
                        img.set(i, j, [level(d); 3]);
                        brightest += (level(d) == 100.0) as u64;
                    }
                    // A camera's black level outside the disk: positive, so only the valid
                    // mask keeps it out.
                    None => img.set(i, j, [1.0; 3]),
                }
            }
        }
        let whole = log_luminance_threshold(&img).unwrap();
        assert!(whole > 1.0 && whole < 10.0, "whole-image threshold {whole}");
        let rc = RayCaster::new(&[], &[]);
        let view = ProbeView {
            image: &img,
            projection: Projection::AngularMap,
            pose: Pose::default(),
            missing_cone: 0.0,
        };
        let ex = extract_light_triangles(&[view], &rc);
        let t = ex.pixel_thresholds[0].unwrap();
        assert!(t > 10.0 && t < 100.0, "valid-pixel threshold {t}");
        assert_eq!(ex.rays_cast, brightest);
    }
}
