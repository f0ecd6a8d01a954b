//! Monte Carlo building blocks shared by the simulator and the reader: a discrete
//! distribution to pick lights by power, square strata of a pixel's samples, direction
//! sampling about a normal or in a cone, and the seed mixer of the random streams.

use glam::Vec3;

/// SplitMix64 finalizer: a bijective 64-bit mix, the one the per-pixel random streams of the
/// simulator and the reader are seeded with.
pub fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Orthonormal basis `(t, b)` with unit `n` (Duff et al. 2017; conventions.md §5).
pub fn basis(n: Vec3) -> (Vec3, Vec3) {
    let s = if n.z >= 0.0 { 1.0 } else { -1.0 };
    let c = -1.0 / (s + n.z);
    let b = n.x * n.y * c;
    (
        Vec3::new(1.0 + s * n.x * n.x * c, s * b, -s * n.x),
        Vec3::new(b, s + n.y * n.y * c, -n.y),
    )
}

/// Cosine-weighted direction about unit `n` from two uniforms.
pub fn cosine_dir(n: Vec3, u1: f32, u2: f32) -> Vec3 {
    let (t, b) = basis(n);
    let r = u1.sqrt();
    let phi = std::f32::consts::TAU * u2;
    let z = (1.0 - u1).max(0.0).sqrt();
    (t * (r * phi.cos()) + b * (r * phi.sin()) + n * z).normalize()
}

/// Uniform direction in the cone of `1 − cos` half-angle `omc` about unit `axis`.
pub fn cone_dir(axis: Vec3, omc: f32, u1: f32, u2: f32) -> Vec3 {
    let (t, b) = basis(axis);
    let x = u1 * omc; // 1 − cos θ
    let cos_t = 1.0 - x;
    let sin_t = (x * (2.0 - x)).max(0.0).sqrt();
    let phi = std::f32::consts::TAU * u2;
    (t * (sin_t * phi.cos()) + b * (sin_t * phi.sin()) + axis * cos_t).normalize()
}

/// A distribution over `0..n` from non-negative weights, sampled by inverting its CDF.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Discrete {
    /// Cumulative probabilities, the last exactly 1.
    cdf: Vec<f32>,
    /// Probability of each index.
    pick: Vec<f32>,
}

impl Discrete {
    /// The distribution proportional to `weights`; empty when their sum is not a positive
    /// finite number (negative or non-finite weights count as 0).
    pub fn new(weights: impl IntoIterator<Item = f64>) -> Self {
        let w: Vec<f64> = weights
            .into_iter()
            .map(|x| if x.is_finite() { x.max(0.0) } else { 0.0 })
            .collect();
        let total: f64 = w.iter().sum();
        if !(total.is_finite() && total > 0.0) {
            return Discrete::default();
        }
        let mut run = 0.0f64;
        let mut d = Discrete {
            cdf: Vec::with_capacity(w.len()),
            pick: Vec::with_capacity(w.len()),
        };
        for x in &w {
            run += x;
            d.cdf.push((run / total) as f32);
            d.pick.push((x / total) as f32);
        }
        if let Some(last) = d.cdf.last_mut() {
            *last = 1.0;
        }
        d
    }

    /// Number of indices (0 when empty).
    pub fn len(&self) -> usize {
        self.pick.len()
    }

    /// Whether there is nothing to pick.
    pub fn is_empty(&self) -> bool {
        self.pick.is_empty()
    }

    /// The probability of index `k` (0 past the end).
    pub fn probability(&self, k: usize) -> f32 {
        self.pick.get(k).copied().unwrap_or(0.0)
    }

    /// The index a uniform `u` in [0, 1) picks, and its probability. Panics when empty.
    pub fn sample(&self, u: f32) -> (usize, f32) {
        let k = self
            .cdf
            .partition_point(|&c| c <= u)
            .min(self.cdf.len() - 1);
        (k, self.pick[k])
    }
}

/// Samples per side of a square grid of `spp` strata; 0 when `spp` is not a square.
pub fn square_strata(spp: u32) -> u32 {
    let r = f64::from(spp).sqrt().round() as u32;
    if r * r == spp { r } else { 0 }
}

/// Offset in the unit pixel of sample `s` with jitter `(jx, jy)`: in stratum `s` of a
/// `strata × strata` grid (row by row), or the jitter itself when `strata` is 0.
pub fn stratified_offset(s: u32, strata: u32, jx: f32, jy: f32) -> (f32, f32) {
    if strata == 0 {
        return (jx, jy);
    }
    (
        ((s % strata) as f32 + jx) / strata as f32,
        ((s / strata) as f32 + jy) / strata as f32,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampled_directions_stay_in_their_domains() {
        let axis = Vec3::new(0.3, -0.5, 0.8).normalize();
        let omc = 1e-3f32;
        for k in 0..500 {
            let (u1, u2) = ((k as f32 + 0.5) / 500.0, (k * 37 % 500) as f32 / 500.0);
            let d = cone_dir(axis, omc, u1, u2);
            assert!((d.length() - 1.0).abs() < 1e-5);
            // 1 − cos θ ≤ omc, within f32 rounding of the dot product.
            assert!(1.0 - d.dot(axis) <= omc * 1.01 + 1e-6);
            let c = cosine_dir(axis, u1, u2);
            assert!(c.dot(axis) >= -1e-6);
        }
        // Basis is orthonormal, also for the −Z axis singular case of the naive formula.
        for n in [Vec3::Z, -Vec3::Z, axis] {
            let (t, b) = basis(n);
            assert!(t.dot(b).abs() < 1e-6 && t.dot(n).abs() < 1e-6 && b.dot(n).abs() < 1e-6);
        }
    }

    #[test]
    fn picks_in_proportion_to_weight() {
        let d = Discrete::new([1.0, 0.0, 3.0]);
        assert_eq!(d.len(), 3);
        assert_eq!(d.sample(0.0), (0, 0.25));
        assert_eq!(d.sample(0.2499), (0, 0.25));
        // A zero weight is never picked: u = 0.25 falls past it.
        assert_eq!(d.sample(0.25), (2, 0.75));
        assert_eq!(d.sample(0.999_999), (2, 0.75));
        assert!(Discrete::new([0.0, f64::NAN, -1.0]).is_empty());
        assert!(Discrete::new(std::iter::empty()).is_empty());
    }

    #[test]
    fn strata_cover_the_pixel() {
        assert_eq!(square_strata(16), 4);
        assert_eq!(square_strata(1), 1);
        assert_eq!(square_strata(8), 0);
        assert_eq!(stratified_offset(5, 4, 0.5, 0.5), (0.375, 0.375));
        assert_eq!(stratified_offset(3, 0, 0.25, 0.75), (0.25, 0.75));
    }
}
