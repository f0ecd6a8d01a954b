//! Monte Carlo building blocks shared by the simulator and the reader: a discrete
//! distribution to pick lights by power, and square strata of a pixel's samples.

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
