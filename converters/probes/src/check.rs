//! Scoring a converted light field against probes it was not built from: how well the
//! radiance tables predict a held-out probe's view of the light sources (Sec. 3.1.3).

use glam::Vec3;
use sslf_model::image::luminance;
use sslf_model::table::interpolate_over_triangle;
use sslf_model::{HdrImage, Mesh, Pose, Projection, RadianceTable, RayCaster};
use std::collections::HashMap;

/// A held-out probe: pose, projection and image.
#[derive(Clone, Copy, Debug)]
pub struct HeldOut<'a> {
    /// Where it is and how it is turned.
    pub pose: Pose,
    /// Its projection.
    pub projection: Projection,
    /// Its image.
    pub image: &'a HdrImage,
}

/// The tables' prediction error over held-out pixels that see a light.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LightPredictionError {
    /// Pixels compared.
    pub pixels: usize,
    /// `Σ predicted / Σ true − 1` of luminance.
    pub bias: f64,
    /// RMS over pixels of `(predicted − true) / true` luminance.
    pub rms: f64,
}

/// Compares the tables' prediction with the held-out pixels whose whole footprint (centre and
/// four corners inset by 5 %) first hits a triangle marked in `target` (the ground-truth
/// emitters) whose three vertices have tables. Prediction: Sec. 3.1.3's barycentric mix of
/// the three vertex tables, each looked up in the direction from the surface back to the probe.
pub fn light_prediction_error(
    mesh: &Mesh,
    tables: &HashMap<u32, RadianceTable>,
    target: &[bool],
    held_out: &[HeldOut<'_>],
) -> LightPredictionError {
    let caster = RayCaster::new(&mesh.positions, &mesh.triangles);
    let (mut sum_pred, mut sum_true, mut sq, mut n) = (0f64, 0f64, 0f64, 0usize);
    let corners = [
        (0.5, 0.5),
        (0.05, 0.05),
        (0.95, 0.05),
        (0.05, 0.95),
        (0.95, 0.95),
    ];
    for h in held_out {
        let (w, ht) = (h.image.width, h.image.height);
        for j in 0..ht {
            for i in 0..w {
                let mut hit = None;
                let mut all = true;
                for (k, (dx, dy)) in corners.iter().enumerate() {
                    let Some(d) = h
                        .projection
                        .image_to_dir(i as f32 + dx, j as f32 + dy, w, ht)
                    else {
                        all = false;
                        break;
                    };
                    let d: Vec3 = h.pose.dir_to_world(d);
                    match caster.closest_hit(h.pose.position, d, f32::INFINITY) {
                        Some(x) if target.get(x.triangle as usize) == Some(&true) => {
                            if k == 0 {
                                hit = Some((x, d));
                            }
                        }
                        _ => {
                            all = false;
                            break;
                        }
                    }
                }
                let (true, Some((x, d))) = (all, hit) else {
                    continue;
                };
                let tri = mesh.triangles[x.triangle as usize];
                let (Some(a), Some(b), Some(c)) = (
                    tables.get(&tri[0]),
                    tables.get(&tri[1]),
                    tables.get(&tri[2]),
                ) else {
                    continue;
                };
                let t = luminance(h.image.get(i, j)) as f64;
                if t <= 0.0 {
                    continue;
                }
                let pred =
                    luminance(interpolate_over_triangle([a, b, c], x.barycentric, -d)) as f64;
                sum_pred += pred;
                sum_true += t;
                sq += ((pred - t) / t).powi(2);
                n += 1;
            }
        }
    }
    if n == 0 {
        return LightPredictionError::default();
    }
    LightPredictionError {
        pixels: n,
        bias: sum_pred / sum_true - 1.0,
        rms: (sq / n as f64).sqrt(),
    }
}
