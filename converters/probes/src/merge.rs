//! HDR merge of 8-bit exposure brackets (Debevec and Malik, "Recovering high dynamic range
//! radiance maps from photographs", SIGGRAPH 1997 — the paper's Ref. 12).
//!
//! A pixel value z of exposure time t is `z = f(E · t)`; with `g = ln f⁻¹`,
//! `g(z) = ln E + ln t`. [`recover_response`] solves DM's least-squares system for g (256
//! values per channel) and the sample pixels' `ln E` with the hat weight
//! `w(z) = min(z, 255 − z)`, the constraint `g(128) = 0` and smoothness `λ Σ w(z) g''(z)²`;
//! [`merge_bracket`] then takes, per pixel and channel, the weighted mean
//! `ln E = Σ w(z_j)(g(z_j) − ln t_j) / Σ w(z_j)` over the exposures.
//!
//! Pixels with zero total weight are repaired as documented in manifest.md: all exposures
//! at 0 → radiance 0; saturated (255) in every exposure → the largest radiance the bracket can
//! measure, `exp(g(255)) / t_min` (a lower bound), counted in [`MergeStats::saturated`].

/// One bracket as the recovery reads it: its 8-bit exposures and their times (seconds).
pub type BracketRef<'a> = (&'a [Vec<[u8; 3]>], &'a [f32]);

/// A response curve per channel: `ln_exposure[c][z] = g_c(z)`.
#[derive(Clone, Debug, PartialEq)]
pub struct ResponseCurve {
    /// g per channel, 256 values each; `-inf` allowed at z = 0.
    pub ln_exposure: [Vec<f64>; 3],
}

/// Debevec–Malik's hat weight.
pub fn hat(z: u8) -> f64 {
    let z = z as f64;
    if z <= 127.5 { z } else { 255.0 - z }
}

impl ResponseCurve {
    /// The simulator's response `z = round(255 · min(1, gain · t · L)^(1/gamma))`:
    /// `g(z) = gamma · ln(z / 255) − ln(gain)` (so absolute radiance comes out).
    pub fn gamma(gamma: f32, gain: f32) -> Self {
        let g: Vec<f64> = (0..256)
            .map(|z| gamma as f64 * (z as f64 / 255.0).ln() - (gain as f64).ln())
            .collect();
        ResponseCurve {
            ln_exposure: [g.clone(), g.clone(), g],
        }
    }

    /// A given curve, the same for the three channels.
    pub fn given(ln_exposure: &[f32]) -> Self {
        let g: Vec<f64> = ln_exposure.iter().map(|&v| v as f64).collect();
        ResponseCurve {
            ln_exposure: [g.clone(), g.clone(), g],
        }
    }
}

/// What a merge repaired.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MergeStats {
    /// Pixels (any channel) saturated in every exposure, set to the bracket's upper bound.
    pub saturated: usize,
    /// Pixels (any channel) at 0 in every exposure, set to 0.
    pub black: usize,
}

/// Pixels whose some channel is 255 in the exposure `shortest` (index into `exposures`).
pub fn saturated_in(exposure: &[[u8; 3]]) -> usize {
    exposure.iter().filter(|p| p.contains(&255)).count()
}

/// Merges one bracket (`exposures[j]` of time `times[j]`, all the same length) into linear
/// radiance, multiplied by `scale`.
pub fn merge_bracket(
    exposures: &[Vec<[u8; 3]>],
    times: &[f32],
    curve: &ResponseCurve,
    scale: f64,
) -> (Vec<[f32; 3]>, MergeStats) {
    let n = exposures.first().map_or(0, Vec::len);
    let ln_t: Vec<f64> = times.iter().map(|&t| (t as f64).ln()).collect();
    let j_min = (0..times.len())
        .min_by(|&a, &b| times[a].total_cmp(&times[b]))
        .unwrap_or(0);
    let mut stats = MergeStats::default();
    let mut out = vec![[0.0f32; 3]; n];
    for (k, px) in out.iter_mut().enumerate() {
        let (mut sat, mut black) = (false, false);
        for c in 0..3 {
            let g = &curve.ln_exposure[c];
            let (mut num, mut den) = (0.0f64, 0.0f64);
            for (j, e) in exposures.iter().enumerate() {
                let z = e[k][c];
                let w = hat(z);
                if w > 0.0 {
                    num += w * (g[z as usize] - ln_t[j]);
                    den += w;
                }
            }
            let v = if den > 0.0 {
                (num / den).exp()
            } else if exposures.iter().all(|e| e[k][c] == 255) {
                sat = true;
                (g[255] - ln_t[j_min]).exp()
            } else {
                black = true;
                0.0
            };
            px[c] = (v * scale) as f32;
        }
        stats.saturated += sat as usize;
        stats.black += black as usize;
    }
    (out, stats)
}

/// Recovers a response curve per channel from brackets (each a list of exposures, all with
/// the same `times`), sampling up to `samples` pixels per channel spread over the middle
/// exposure's values (deterministic: the first pixel of each value level). `g(128) = 0`.
///
/// `None` when too few informative pixels exist (DM need `samples · (P − 1) > 255`; we ask
/// at least 16 pixels with two usable exposures each) or the system is singular.
pub fn recover_response(
    brackets: &[BracketRef<'_>],
    smoothness: f64,
    samples: usize,
) -> Option<ResponseCurve> {
    let mut curves: [Vec<f64>; 3] = Default::default();
    for (c, curve) in curves.iter_mut().enumerate() {
        // Candidate pixels: (bracket, pixel), one per middle-exposure level per bracket.
        let mut picks: Vec<(usize, usize)> = Vec::new();
        for (b, (ex, times)) in brackets.iter().enumerate() {
            if ex.is_empty() || ex.len() != times.len() {
                continue;
            }
            let mut order: Vec<usize> = (0..times.len()).collect();
            order.sort_by(|&a, &b| times[a].total_cmp(&times[b]));
            let mid = &ex[order[order.len() / 2]];
            let mut seen = [false; 256];
            for (k, p) in mid.iter().enumerate() {
                let z = p[c] as usize;
                if seen[z] {
                    continue;
                }
                // Informative: at least two exposures with non-zero weight.
                if ex.iter().filter(|e| hat(e[k][c]) > 0.0).count() >= 2 {
                    seen[z] = true;
                    picks.push((b, k));
                }
            }
        }
        if picks.len() < 16 {
            return None;
        }
        if picks.len() > samples {
            // Evenly spaced subset, deterministic.
            let step = picks.len() as f64 / samples as f64;
            picks = (0..samples)
                .map(|i| picks[(i as f64 * step) as usize])
                .collect();
        }
        *curve = solve_channel(brackets, &picks, c, smoothness)?;
    }
    Some(ResponseCurve {
        ln_exposure: curves,
    })
}

/// Solves DM's system for one channel through the normal equations (Cholesky, f64). Each
/// row has at most three non-zeros, so `AᵀA` is accumulated row by row.
fn solve_channel(
    brackets: &[BracketRef<'_>],
    picks: &[(usize, usize)],
    c: usize,
    lambda: f64,
) -> Option<Vec<f64>> {
    let n = 256 + picks.len();
    let mut ata = vec![0.0f64; n * n];
    let mut atb = vec![0.0f64; n];
    let mut add_row = |entries: &[(usize, f64)], b: f64| {
        for &(i, vi) in entries {
            atb[i] += vi * b;
            for &(j, vj) in entries {
                ata[i * n + j] += vi * vj;
            }
        }
    };
    for (s, &(b, k)) in picks.iter().enumerate() {
        let (ex, times) = brackets[b];
        for (e, t) in ex.iter().zip(times.iter()) {
            let z = e[k][c];
            let w = hat(z);
            if w > 0.0 {
                add_row(&[(z as usize, w), (256 + s, -w)], w * (*t as f64).ln());
            }
        }
    }
    add_row(&[(128, 1.0)], 0.0);
    for z in 1..255usize {
        let w = lambda * hat(z as u8);
        add_row(&[(z - 1, w), (z, -2.0 * w), (z + 1, w)], 0.0);
    }
    // A tiny ridge keeps values no row touches (never the case with λ > 0) determined.
    for i in 0..n {
        ata[i * n + i] += 1e-12;
    }
    let x = cholesky_solve(&mut ata, &atb, n)?;
    Some(x[..256].to_vec())
}

/// Solves `A x = b` for symmetric positive definite `A` (row-major n × n, overwritten by its
/// Cholesky factor). `None` if `A` is not positive definite.
fn cholesky_solve(a: &mut [f64], b: &[f64], n: usize) -> Option<Vec<f64>> {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    let mut y = b.to_vec();
    for i in 0..n {
        let mut s = y[i];
        for k in 0..i {
            s -= a[i * n + k] * y[k];
        }
        y[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = y[i];
        for k in i + 1..n {
            s -= a[k * n + i] * y[k];
        }
        y[i] = s / a[i * n + i];
    }
    Some(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exposes a synthetic radiance ramp through the simulator's response.
    fn bracket(radiance: &[f32], times: &[f32], gamma: f32, gain: f32) -> Vec<Vec<[u8; 3]>> {
        times
            .iter()
            .map(|&t| {
                radiance
                    .iter()
                    .map(|&l| {
                        let z = (255.0 * (gain * t * l).min(1.0).powf(1.0 / gamma)).round() as u8;
                        [z; 3]
                    })
                    .collect()
            })
            .collect()
    }

    fn times() -> Vec<f32> {
        (0..8).map(|k| 256f32.powf(k as f32 / 7.0 - 1.0)).collect()
    }

    #[test]
    fn the_given_gamma_curve_inverts_the_response() {
        let rad: Vec<f32> = (0..400)
            .map(|i| 10f32.powf(-2.0 + 4.0 * i as f32 / 399.0))
            .collect();
        let t = times();
        let ex = bracket(&rad, &t, 2.2, 4.0);
        let (hdr, stats) = merge_bracket(&ex, &t, &ResponseCurve::gamma(2.2, 4.0), 1.0);
        // Radiance 0.01 … 100 with gain 4: 4·(1/256)·100 = 1.56 saturates the shortest
        // exposure above L = 64, so those pixels are the bracket's upper bound, counted.
        let limit = 1.0 / (4.0 * t[0]);
        for (h, l) in hdr.iter().zip(&rad) {
            if *l < limit * 0.98 {
                // 8-bit quantization: |Δz| ≤ ½ at z ≥ ~40 of some exposure gives a relative
                // error ≤ γ·0.5/40 ≈ 3 %.
                assert!((h[0] / l - 1.0).abs() < 0.03, "{l}: {}", h[0]);
            } else if *l > limit * 1.02 {
                assert!((h[0] - limit).abs() < 1e-3 * limit, "{l}: {}", h[0]);
            }
        }
        assert!(stats.saturated > 0);
        assert_eq!(stats.black, 0);
    }

    #[test]
    fn recovery_matches_the_true_curve_up_to_its_offset() {
        let rad: Vec<f32> = (0..2000)
            .map(|i| 10f32.powf(-1.5 + 3.0 * ((i * 7919) % 2000) as f32 / 1999.0))
            .collect();
        let t = times();
        let ex = bracket(&rad, &t, 2.2, 4.0);
        let curve = recover_response(&[(&ex, &t)], 10.0, 200).unwrap();
        let truth = ResponseCurve::gamma(2.2, 4.0);
        let off = truth.ln_exposure[0][128];
        // Over z 16…250 the recovered g equals γ ln(z/255) − ln 4 − g(128) within 0.06 in ln
        // (6 % in radiance): the smoothness term bends g where the hat weight is small.
        for z in 16..=250usize {
            let d = curve.ln_exposure[1][z] - (truth.ln_exposure[1][z] - off);
            assert!(d.abs() < 0.06, "z = {z}: {d}");
        }
        assert!(curve.ln_exposure[0][128].abs() < 1e-6);
    }

    #[test]
    fn too_few_pixels_give_no_curve() {
        let t = times();
        let ex = bracket(&[0.5, 1.0], &t, 2.2, 4.0);
        assert!(recover_response(&[(&ex, &t)], 10.0, 200).is_none());
    }

    /// A longest exposure saturated everywhere (an over-exposed frame) has weight w(255) = 0
    /// at every pixel: the merge is exactly the merge without it.
    #[test]
    fn a_saturated_longest_exposure_drops_out() {
        let rad: Vec<f32> = (0..300)
            .map(|i| 10f32.powf(-2.0 + 3.0 * i as f32 / 299.0))
            .collect();
        let t = times();
        let mut ex = bracket(&rad, &t, 2.2, 4.0);
        let curve = ResponseCurve::gamma(2.2, 4.0);
        let (without, _) = merge_bracket(&ex[..7], &t[..7], &curve, 1.0);
        for p in ex[7].iter_mut() {
            *p = [255; 3];
        }
        let (with, stats) = merge_bracket(&ex, &t, &curve, 1.0);
        assert_eq!(with, without);
        assert_eq!(stats.saturated, 0);
    }
}
