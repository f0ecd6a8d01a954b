//! SVG plots of error against time (plotters' SVG backend): a knob's settings joined in order,
//! or a scene's every point with its Pareto front.

use std::path::Path;

use anyhow::anyhow;
use plotters::prelude::*;

/// One plotted point.
#[derive(Clone, Debug)]
pub struct Dot {
    /// Seconds.
    pub time: f64,
    /// Error in excess of the noise floor.
    pub error: f64,
    /// Its label on the plot (empty: none).
    pub label: String,
    /// Drawn as the default.
    pub is_default: bool,
}

/// An axis: linear, or log10 where its values span more than 10× (and are all positive).
#[derive(Clone, Copy)]
struct Axis {
    log: bool,
    lo: f64,
    hi: f64,
}

impl Axis {
    fn of(values: impl Iterator<Item = f64> + Clone) -> Axis {
        let (mut lo, mut hi) = values
            .clone()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if !lo.is_finite() || !hi.is_finite() {
            (lo, hi) = (0.0, 1.0);
        }
        let log = lo > 0.0 && hi / lo > 10.0;
        let (mut a, mut b) = if log {
            (lo.log10(), hi.log10())
        } else {
            (lo, hi)
        };
        // A linear span under a tenth of the values' size is widened to that, centred: else
        // errors alike to the digits the tables print (0.025429 against 0.025446) would be
        // drawn as slopes across the whole plot.
        let least = 0.1 * a.abs().max(b.abs());
        if !log && b - a < least {
            let c = 0.5 * (a + b);
            (a, b) = (c - 0.5 * least, c + 0.5 * least);
        }
        // A margin of a tenth of the span (or of the value, when they are all equal).
        let pad = if b > a {
            0.1 * (b - a)
        } else {
            0.1 * a.abs().max(1e-3)
        };
        let lo = if log { a - pad } else { (a - pad).max(0.0) };
        Axis {
            log,
            lo,
            hi: b + pad,
        }
    }

    fn to(self, v: f64) -> f64 {
        if self.log { v.log10() } else { v }
    }

    /// A tick's label: 0, 1 or 3 decimals by magnitude, and on a linear axis at least enough
    /// that ticks a tenth of the span apart read differently (a span of 0.0254–0.0256 would
    /// otherwise label every tick 0.025).
    fn label(self, v: f64) -> String {
        let x = if self.log { 10f64.powf(v) } else { v };
        if x == 0.0 {
            return "0".into();
        }
        let by_magnitude = if x.abs() >= 100.0 {
            0
        } else if x.abs() >= 1.0 {
            1
        } else {
            3
        };
        let step = (self.hi - self.lo) / 10.0;
        let by_step = if self.log || step.is_nan() || step <= 0.0 {
            0
        } else {
            (-step.log10()).ceil().clamp(0.0, 9.0) as usize
        };
        format!("{x:.*}", by_magnitude.max(by_step))
    }

    fn desc(self, name: &str) -> String {
        if self.log {
            format!("{name} (log scale)")
        } else {
            name.to_string()
        }
    }
}

/// Draws `dots` (error against time) into the SVG file `path` (which appears only when
/// whole): joined in order by a line
/// when `joined` (a knob's settings), else with their Pareto front drawn (the points no
/// faster point beats), each dot with its label.
pub fn error_against_time(
    path: &Path,
    title: &str,
    x_name: &str,
    dots: &[Dot],
    joined: bool,
) -> anyhow::Result<()> {
    let e = |e: &dyn std::fmt::Display| anyhow!("plotting {}: {e}", path.display());
    let x = Axis::of(dots.iter().map(|d| d.time));
    let y = Axis::of(dots.iter().map(|d| d.error));
    // Drawn beside its path and renamed into place once whole.
    let tmp = path.with_extension("svg.tmp");
    let root = SVGBackend::new(&tmp, (820, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(|er| e(&er))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(x.lo..x.hi, y.lo..y.hi)
        .map_err(|er| e(&er))?;
    chart
        .configure_mesh()
        .x_desc(x.desc(x_name))
        .y_desc(y.desc("held-out error in excess of the noise floor"))
        .x_label_formatter(&|v| x.label(*v))
        .y_label_formatter(&|v| y.label(*v))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(|er| e(&er))?;
    let at = |d: &Dot| (x.to(d.time), y.to(d.error));
    let blue = RGBColor(40, 90, 170);
    let line: Vec<(f64, f64)> = if joined {
        dots.iter().map(at).collect()
    } else {
        pareto(dots).into_iter().map(|i| at(&dots[i])).collect()
    };
    chart
        .draw_series(LineSeries::new(line, blue.stroke_width(2)))
        .map_err(|er| e(&er))?;
    let font = ("sans-serif", 12).into_font();
    let shown = legible(dots, |d| at(d), (x, y));
    chart
        .draw_series(dots.iter().zip(shown).map(|(d, (dx, show))| {
            let colour = if d.is_default { RED } else { blue };
            let label = if show { d.label.clone() } else { String::new() };
            EmptyElement::at(at(d))
                + Circle::new((0, 0), 4, colour.filled())
                + Text::new(label, (dx, -14), font.clone())
        }))
        .map_err(|er| e(&er))?;
    root.present().map_err(|er| e(&er))?;
    drop(chart);
    drop(root);
    std::fs::rename(&tmp, path).map_err(|er| e(&er))?;
    Ok(())
}

/// Where each dot's label goes and whether it is drawn: labels of dots in the right third go
/// to their left, so that they stay on the plot, and a label that would overlap one already
/// placed (the default's first, then in order) is left out. Sizes are estimates for the
/// chart's plotting area (about 718 × 414 pixels) and 6.5 pixels a character.
fn legible(
    dots: &[Dot],
    at: impl Fn(&Dot) -> (f64, f64),
    (x, y): (Axis, Axis),
) -> Vec<(i32, bool)> {
    let (w, h) = (718.0, 414.0);
    let mut order: Vec<usize> = (0..dots.len()).collect();
    order.sort_by_key(|&i| !dots[i].is_default);
    let mut placed: Vec<[f64; 4]> = Vec::new();
    let mut out = vec![(6, false); dots.len()];
    for i in order {
        let d = &dots[i];
        let (px, py) = at(d);
        let px = (px - x.lo) / (x.hi - x.lo) * w;
        let py = (1.0 - (py - y.lo) / (y.hi - y.lo)) * h;
        let len = 6.5 * d.label.chars().count() as f64;
        let dx = if px > 0.66 * w { -6.0 - len } else { 6.0 };
        let b = [px + dx, py - 14.0, px + dx + len, py - 2.0];
        let overlaps = placed
            .iter()
            .any(|p| b[0] < p[2] && p[0] < b[2] && b[1] < p[3] && p[1] < b[3]);
        let show = !d.label.is_empty() && !overlaps;
        if show {
            placed.push(b);
        }
        out[i] = (dx as i32, show);
    }
    out
}

/// Indices of the points on the Pareto front of error against time, fastest first: each one
/// has a lower error than every point faster than it.
pub fn pareto(dots: &[Dot]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..dots.len()).collect();
    order.sort_by(|&a, &b| {
        dots[a]
            .time
            .total_cmp(&dots[b].time)
            .then(dots[a].error.total_cmp(&dots[b].error))
    });
    let mut best = f64::INFINITY;
    order
        .into_iter()
        .filter(|&i| {
            let keep = dots[i].error < best;
            if keep {
                best = dots[i].error;
            }
            keep
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dot(time: f64, error: f64) -> Dot {
        Dot {
            time,
            error,
            label: format!("{time}"),
            is_default: false,
        }
    }

    /// Ticks a tenth of the span apart get different labels on a narrow axis (the room's f32
    /// and f16 rows differ in the fifth decimal), and a wide one keeps its short labels.
    #[test]
    fn tick_labels_tell_neighbouring_ticks_apart() {
        let narrow = Axis::of([0.02541, 0.02548, 0.02556].into_iter());
        let step = (narrow.hi - narrow.lo) / 10.0;
        let ticks: Vec<String> = (0..10)
            .map(|k| narrow.label(narrow.lo + k as f64 * step))
            .collect();
        for pair in ticks.windows(2) {
            assert_ne!(pair[0], pair[1], "{ticks:?}");
        }
        let wide = Axis::of([40.0, 85.0].into_iter());
        assert_eq!(wide.label(50.0), "50.0");
        let seconds = Axis::of([180.0, 690.0].into_iter());
        assert_eq!(seconds.label(300.0), "300");
    }

    #[test]
    fn values_alike_to_the_printed_digits_get_a_span_of_a_tenth_of_their_size() {
        let alike = Axis::of([0.025429, 0.025446].into_iter());
        assert!(alike.hi - alike.lo >= 0.0025, "{} … {}", alike.lo, alike.hi);
        assert!(alike.lo < 0.025429 && alike.hi > 0.025446);
        // A span already wider is left as it was (a tenth of it added each side).
        let wide = Axis::of([1.0, 2.0].into_iter());
        assert!((wide.lo - 0.9).abs() < 1e-12 && (wide.hi - 2.1).abs() < 1e-12);
    }

    #[test]
    fn the_pareto_front_keeps_only_points_no_faster_point_beats() {
        let dots = [
            dot(3.0, 0.1),
            dot(1.0, 0.5),
            dot(2.0, 0.6),
            dot(4.0, 0.05),
            dot(5.0, 0.2),
        ];
        assert_eq!(pareto(&dots), vec![1, 0, 3]);
    }

    #[test]
    fn overlapping_labels_are_left_out_but_the_defaults_is_kept() {
        let mut dots = vec![dot(1.0, 0.5), dot(1.001, 0.5), dot(9.0, 0.1)];
        dots[1].is_default = true;
        let x = Axis::of(dots.iter().map(|d| d.time));
        let y = Axis::of(dots.iter().map(|d| d.error));
        let shown = legible(&dots, |d| (x.to(d.time), y.to(d.error)), (x, y));
        assert_eq!(
            shown.iter().map(|s| s.1).collect::<Vec<_>>(),
            [false, true, true]
        );
        // The right-hand dot's label goes to its left.
        assert!(shown[2].0 < 0 && shown[0].0 > 0);
    }

    #[test]
    fn a_plot_is_an_svg_with_every_label() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("k.svg");
        let mut dots = vec![dot(1.0, 0.02), dot(40.0, 0.01), dot(300.0, 0.004)];
        dots[1].is_default = true;
        error_against_time(&p, "knob", "seconds", &dots, true).unwrap();
        let svg = std::fs::read_to_string(&p).unwrap();
        assert!(svg.contains("<svg"), "{}", &svg[..100]);
        // plotters writes each text element's content on a line of its own.
        let texts: Vec<&str> = svg
            .split("<text")
            .skip(1)
            .filter_map(|t| Some(t.split_once('>')?.1.split_once("</text>")?.0.trim()))
            .collect();
        for d in &dots {
            assert!(
                texts.contains(&d.label.as_str()),
                "label {} in {texts:?}",
                d.label
            );
        }
        assert!(svg.contains("(log scale)"), "time spans 300×: log axis");
    }
}
