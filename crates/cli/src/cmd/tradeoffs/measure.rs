//! Measuring one stage: its wall time, the process's peak resident memory while it ran, and
//! the scores of the check and of the object view.

use std::path::Path;
use std::time::Instant;

use sslf_reader::metrics::excess_over;

/// What one stage took.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Cost {
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Peak resident memory of the process while it ran, bytes (`None` where the system does
    /// not say: not Linux, or `/proc/self/clear_refs` not writable).
    pub peak: Option<u64>,
}

/// Runs `work`, timing it and measuring the peak resident memory it reached: the kernel's
/// high-water mark (`VmHWM`) is reset before (`/proc/self/clear_refs`, code 5) and read after,
/// so it covers this stage alone (plus what the process already held).
pub fn cost<T>(work: impl FnOnce() -> anyhow::Result<T>) -> anyhow::Result<(T, Cost)> {
    let reset = std::fs::write("/proc/self/clear_refs", "5").is_ok();
    let t = Instant::now();
    let out = work()?;
    let seconds = t.elapsed().as_secs_f64();
    let peak = if reset {
        std::fs::read_to_string("/proc/self/status")
            .ok()
            .and_then(|s| high_water_mark(&s))
    } else {
        None
    };
    Ok((out, Cost { seconds, peak }))
}

/// The `VmHWM:` line of a `/proc/<pid>/status` text, in bytes.
fn high_water_mark(status: &str) -> Option<u64> {
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let mut parts = line["VmHWM:".len()..].split_whitespace();
    let value: u64 = parts.next()?.parse().ok()?;
    match parts.next()? {
        "kB" => Some(value * 1024),
        _ => None,
    }
}

/// The held-out check's scores.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct CheckScore {
    /// Mean over the held-out probes of the relative RMSE of luminance.
    pub rel_rmse: f64,
    /// Mean of their noise floors.
    pub floor: f64,
    /// Mean of their errors in excess of the floor (`√max(0, rmse² − floor²)` per image).
    pub excess: f64,
    /// Median of the same: one probe whose render shows a sun the reference does not (or
    /// misses one) carries a relative RMSE in the tens, which the mean shows and this does not.
    pub median_excess: f64,
}

impl CheckScore {
    /// From the reader's check report.
    pub fn of(r: &sslf_reader::CheckReport) -> Self {
        let mean = |f: &dyn Fn(&sslf_reader::ImageScore) -> f32| {
            r.images.iter().map(|i| f64::from(f(i))).sum::<f64>() / r.images.len().max(1) as f64
        };
        CheckScore {
            rel_rmse: mean(&|i| i.rel_rmse),
            floor: mean(&|i| i.noise_floor),
            excess: mean(&|i| i.excess),
            median_excess: median(r.images.iter().map(|i| f64::from(i.excess)).collect()),
        }
    }
}

/// The median of `v` (the mean of the middle two for an even count; NaN when empty).
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// The object view's errors over the objects' interiors, in 5 × 5 blocks
/// ([`sslf_reader::SCORE_BLOCK`]: the truth's noise a fifth of a pixel's), in excess of that
/// noise.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct ObjectErrors {
    /// Direct light on the objects.
    pub direct: f64,
    /// Indirect light on the objects.
    pub indirect: f64,
}

/// Renders the first object view of `scene` from the container `lf` at `spp` on its plate in
/// `truth_dir` and scores its direct and indirect light against the truth there.
pub fn object_view(
    lf: &sslf_reader::LightFieldScene,
    view: &sslf_reader::SceneObjectView,
    truth_dir: &Path,
    spp: u32,
    resolve: sslf_reader::ResolveSettings,
) -> anyhow::Result<ObjectErrors> {
    use crate::cmd::render::{read_view_image, truth_noise};
    let mut req = view.request(spp, 0, resolve);
    req.plate = Some(read_view_image(
        &truth_dir.join("plate.exr"),
        "plate",
        view,
    )?);
    let r = sslf_reader::render_object(lf, &req, &|_| {})?;
    let b = sslf_reader::SCORE_BLOCK;
    let score = |ours: &sslf_model::HdrImage, file: &str| -> anyhow::Result<f64> {
        let path = truth_dir.join(file);
        let truth = read_view_image(&path, "truth", view)?;
        let s = sslf_reader::object_block_score(ours, &truth, &r.interior, b)?;
        let noise = f64::from(truth_noise(&path).unwrap_or(0.0));
        let floor = noise / f64::from(s.mean_truth) / f64::from(b);
        Ok(f64::from(excess_over(s.rel_rmse, floor as f32)))
    };
    Ok(ObjectErrors {
        direct: score(&r.direct, "direct.exr")?,
        indirect: score(&r.indirect, "indirect.exr")?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians_of_odd_and_even_counts() {
        assert_eq!(median(vec![3.0, 1.0, 29.0]), 3.0);
        assert_eq!(median(vec![4.0, 1.0, 2.0, 40.0]), 3.0);
        assert!(median(Vec::new()).is_nan());
    }

    #[test]
    fn high_water_mark_is_read_in_bytes() {
        let status = "Name:\tsslf\nVmPeak:\t  99 kB\nVmHWM:\t   13632 kB\nVmRSS:\t 100 kB\n";
        assert_eq!(high_water_mark(status), Some(13632 * 1024));
        assert_eq!(high_water_mark("VmHWM: 12 MB\n"), None);
        assert_eq!(high_water_mark("VmRSS: 12 kB\n"), None);
    }

    #[test]
    fn a_stage_that_allocates_shows_in_its_peak() {
        // 64 MiB touched page by page: the peak must cover it (where the system reports one).
        let ((), c) = cost(|| {
            let v = vec![1u8; 64 << 20];
            assert_eq!(
                v.iter().step_by(4096).map(|&x| x as usize).sum::<usize>(),
                16384
            );
            Ok(())
        })
        .unwrap();
        // Linux reports it (the CI machines are Linux); elsewhere there is nothing to check.
        if cfg!(target_os = "linux") {
            assert!(c.peak.is_some(), "no peak on Linux");
        }
        if let Some(p) = c.peak {
            assert!(p >= 64 << 20, "peak {p} bytes");
        }
        // A stage that allocates nothing peaks well under that, as the reset must make it.
        let ((), small) = cost(|| Ok(())).unwrap();
        if let Some(p) = small.peak {
            assert!(p < 64 << 20, "peak {p} bytes after a reset");
        }
    }
}
