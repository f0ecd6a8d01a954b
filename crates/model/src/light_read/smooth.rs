//! A light point's samples ([`LightSample`]) and the smoothing of the solved ones
//! ([`smooth_solved`]).

use glam::Vec3;

/// One probe's sample of a light point: the direction from the point towards the probe (not
/// normalized), the radiance sent that way, and whether it was read from a pixel wholly on
/// the light (`exact`: an emitter seen directly carries no noise) or solved from the pixels
/// across the light's edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// From the point towards the probe.
    pub direction: Vec3,
    /// Radiance towards the probe.
    pub radiance: [f32; 3],
    /// Read from a pixel wholly on the light.
    pub exact: bool,
}

impl LightSample {
    pub(super) fn new(direction: Vec3, radiance: [f32; 3], exact: bool) -> Self {
        LightSample {
            direction,
            radiance,
            exact,
        }
    }
}

/// Half-width of the angular kernel of [`smooth_solved`], radians (12°).
pub const SMOOTH_ANGLE: f32 = 12.0 * std::f32::consts::PI / 180.0;

/// Replaces each solved (not exact) sample's radiance by the mean of the samples of the same
/// point within [`SMOOTH_ANGLE`] of its direction, weighted `(1 − (a / SMOOTH_ANGLE)²)²` by
/// angle `a`. A solved sample keeps the noise of the light's edge pixels in one probe (±7 %
/// for a lamp two pixels wide); its neighbours along a stage line see the light from a few
/// degrees away, with independent noise, and a light's radiance changes little over 12°. The
/// table's directions beyond the probes' take the hull's values, so the grazing samples'
/// noise would otherwise reach every view beyond them. Exact samples are left as they are.
pub fn smooth_solved(samples: &mut [LightSample]) {
    let dirs: Vec<Option<Vec3>> = samples
        .iter()
        .map(|s| s.direction.try_normalize())
        .collect();
    let cos_max = SMOOTH_ANGLE.cos();
    let out: Vec<[f32; 3]> = (0..samples.len())
        .map(|i| {
            let (Some(di), false) = (dirs[i], samples[i].exact) else {
                return samples[i].radiance;
            };
            let (mut sum, mut wsum) = ([0.0f64; 3], 0.0f64);
            for (s, dj) in samples.iter().zip(&dirs) {
                let Some(dj) = dj else { continue };
                let c = di.dot(*dj).clamp(-1.0, 1.0);
                if c < cos_max {
                    continue;
                }
                let a = c.acos() / SMOOTH_ANGLE;
                let w = f64::from((1.0 - a * a).powi(2));
                for (acc, r) in sum.iter_mut().zip(s.radiance) {
                    *acc += w * f64::from(r);
                }
                wsum += w;
            }
            if wsum > 0.0 {
                sum.map(|x| (x / wsum) as f32)
            } else {
                samples[i].radiance
            }
        })
        .collect();
    for (s, r) in samples.iter_mut().zip(out) {
        s.radiance = r;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A solved sample takes the kernel mean of the samples within 12° (itself included);
    /// an exact sample is untouched, and a solved one with no neighbour keeps its value.
    #[test]
    fn solved_samples_are_smoothed_over_their_neighbours_only() {
        let at = |deg: f32| {
            let a = deg.to_radians();
            Vec3::new(a.sin(), 0.0, a.cos()) * 2.0
        };
        let mut s = vec![
            LightSample::new(at(0.0), [10.0; 3], false),
            LightSample::new(at(6.0), [12.0; 3], true),
            LightSample::new(at(40.0), [100.0; 3], false),
        ];
        smooth_solved(&mut s);
        // Weights 1 (itself) and (1 − 0.25)² = 0.5625 for the sample 6° away.
        let want = (10.0 + 0.5625 * 12.0) / 1.5625;
        assert!((s[0].radiance[0] - want).abs() < 1e-3, "{:?}", s[0]);
        assert_eq!(s[1].radiance, [12.0; 3]);
        assert_eq!(s[2].radiance, [100.0; 3]);
    }
}
