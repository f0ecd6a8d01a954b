//! `tradeoffs.md`: per scene, the defaults and one table per knob (the default marked), each
//! with its plot; and a Pareto plot of error against total time.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;

use super::knobs::{Capture, Stage};
use super::plot::{Dot, error_against_time, pareto};
use super::{Measured, SceneResult};

/// The capture's seconds for `m`: measured where the simulator rendered it; else estimated
/// from the run that rendered the committed capture's settings again, by its share of the
/// probes (`true`: estimated); `None` where neither is known.
fn capture_seconds(m: &Measured, r: &SceneResult) -> Option<(f64, bool)> {
    if let Some(c) = m.capture {
        return Some((c.seconds, false));
    }
    let d = r.scene.capture;
    let again = r.knobs.iter().flat_map(|(_, rows)| rows).find(|x| {
        x.point.capture
            == Capture::Simulated {
                spp: d.spp,
                size: d.size,
                grid: None,
            }
    })?;
    let c = again.capture?;
    Some((
        c.seconds * m.probes as f64 / r.scene.probes.max(1) as f64,
        true,
    ))
}

/// Total seconds of capture (where known), conversion and read.
fn total_seconds(m: &Measured, r: &SceneResult) -> f64 {
    capture_seconds(m, r).map_or(0.0, |c| c.0) + m.convert.seconds + m.read_seconds()
}

/// Seconds of the stage `stage`.
fn stage_seconds(m: &Measured, r: &SceneResult, stage: Stage) -> f64 {
    match stage {
        Stage::Capture => capture_seconds(m, r).map_or(f64::NAN, |c| c.0),
        Stage::Convert => m.convert.seconds,
        Stage::Read => m.read_seconds(),
    }
}

fn mib(bytes: Option<u64>) -> String {
    bytes.map_or("-".into(), |b| {
        format!("{:.0}", b as f64 / (1u64 << 20) as f64)
    })
}

/// The table's header.
fn header(objects: bool) -> String {
    let mut h = String::from(
        "| setting | probes | capture s | convert s | read s | total s | size MiB | peak MiB convert / read | lights | held-out rel RMSE | noise floor | **excess** | median excess |",
    );
    let mut rule =
        String::from("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    if objects {
        h += " object direct excess | object indirect excess |";
        rule += "---:|---:|";
    }
    format!("{h}\n{rule}\n")
}

/// One row of a knob's table.
fn row(label: &str, is_default: bool, m: &Measured, r: &SceneResult) -> String {
    let capture = match capture_seconds(m, r) {
        Some((s, true)) => format!("~{s:.1}"),
        Some((s, false)) => format!("{s:.1}"),
        None => "committed".into(),
    };
    let name = if is_default {
        format!("**{label}** (default)")
    } else {
        label.to_string()
    };
    let mut s = format!(
        "| {name} | {} | {capture} | {:.2} | {:.2} | {:.1} | {:.2} | {} / {} | {} | {:.4} | {:.4} | **{:.4}** | {:.4} |",
        m.probes,
        m.convert.seconds,
        m.read_seconds(),
        total_seconds(m, r),
        m.size as f64 / (1u64 << 20) as f64,
        mib(m.convert.peak),
        mib(m.check.peak.max(m.object.and_then(|o| o.0.peak))),
        m.lights,
        m.score.rel_rmse,
        m.score.floor,
        m.score.excess,
        m.score.median_excess,
    );
    if r.scene.object.is_some() {
        match m.object {
            Some((_, e)) => write!(s, " {:.4} | {:.4} |", e.direct, e.indirect).unwrap(),
            None => s += " - | - |",
        }
    }
    s + "\n"
}

/// The machine, in a line: CPU model, cores, memory.
fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let mem = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            let l = s.lines().find(|l| l.starts_with("MemTotal:"))?;
            let kb: f64 = l.split_whitespace().nth(1)?.parse().ok()?;
            Some(format!(", {:.0} GiB", kb / (1u64 << 20) as f64))
        })
        .unwrap_or_default();
    format!("{cpu}, {cores} cores{mem}")
}

/// Writes `tradeoffs.md` and the plots into `out`; returns every file written.
pub fn write(
    out: &Path,
    results: &[SceneResult],
    quick: bool,
    seconds: f64,
) -> anyhow::Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let mut md = String::from("# What accuracy costs in time\n\n");
    let command: Vec<String> = std::iter::once("sslf".to_string())
        .chain(std::env::args().skip(1))
        .collect();
    writeln!(
        md,
        "Made by `{}` in {:.0} s on {} (every figure here is from that run{}).\n",
        command.join(" "),
        seconds,
        machine(),
        if quick {
            "; `--quick`: a reduced sweep that checks the page is made"
        } else {
            ""
        },
    )?;
    md += "Each knob is swept alone from the defaults. **excess** is the mean over the scene's \
held-out probes of the relative RMSE of luminance in excess of the converged references' noise \
floor (`√max(0, rmse² − floor²)` per probe; `sslf check`'s excess column; median excess: the \
median over the probes, which one probe's sun pixel does not move: where the sun is in view, a \
render that puts it a pixel off, or misses it, has a relative RMSE in the tens); the object columns \
are the first object view's direct and indirect light over the objects' interiors in 5 × 5 \
blocks, in excess of the truth's noise there. Times are wall-clock seconds on all cores: \
capture is the simulator's (measured where it rendered the probes; `~`: the run that rendered \
the committed capture's settings again, scaled by its share of the probes; `committed`: not \
rendered in this run), read is the check of the held-out probes plus the object view. Each \
conversion and each read runs in a process of its own (`sslf tradeoffs --stage`); peak memory \
is that process's resident high-water mark (the read's over the check and the object view). \
Lights: light-source triangles the converter found.\n\n";
    for r in results {
        let objects = r.scene.object.is_some();
        writeln!(md, "## {}\n", r.scene.name)?;
        writeln!(
            md,
            "`{}`: {} committed probes of {} × {} at {} spp; held-out references {}{}.\n",
            relative(&r.scene.scene),
            r.scene.probes,
            r.scene.capture.size.0,
            r.scene.capture.size.1,
            r.scene.capture.spp,
            relative(&r.scene.held_out),
            r.scene
                .object
                .as_ref()
                .map_or(String::new(), |(v, _)| format!(
                    "; object view `{}`",
                    v.name
                ))
        )?;
        md += &header(objects);
        md += &row("defaults", true, &r.default, r);
        md += "\n";
        let mut all = vec![Dot {
            time: total_seconds(&r.default, r),
            error: r.default.score.excess,
            label: "defaults".into(),
            is_default: true,
        }];
        for (knob, rows) in &r.knobs {
            let svg = format!("{}-{}.svg", r.scene.name, knob.name);
            writeln!(
                md,
                "### {} ({}): {}\n\n![{} against {} time]({svg})\n",
                knob.name,
                knob.stage.name(),
                knob.what,
                knob.name,
                knob.stage.name()
            )?;
            md += &header(objects);
            let mut dots = Vec::new();
            for (s, m) in knob.settings.iter().zip(rows) {
                md += &row(&s.label, s.is_default, m, r);
                dots.push(Dot {
                    time: stage_seconds(m, r, knob.stage),
                    error: m.score.excess,
                    label: s.label.clone(),
                    is_default: s.is_default,
                });
                if !s.is_default {
                    all.push(Dot {
                        time: total_seconds(m, r),
                        error: m.score.excess,
                        label: format!("{}: {}", knob.name, s.label),
                        is_default: false,
                    });
                }
            }
            md += "\n";
            dots.retain(|d| d.time.is_finite());
            let path = out.join(&svg);
            error_against_time(
                &path,
                &format!("{}: {}", r.scene.name, knob.name),
                &format!("{} seconds", knob.stage.name()),
                &dots,
                true,
            )?;
            written.push(path);
        }
        // The Pareto plot labels its front only (every point's label would be unreadable).
        let front = pareto(&all);
        let mut labelled = all.clone();
        for (i, d) in labelled.iter_mut().enumerate() {
            if !front.contains(&i) && !d.is_default {
                d.label.clear();
            }
        }
        let svg = format!("{}-pareto.svg", r.scene.name);
        let path = out.join(&svg);
        error_against_time(
            &path,
            &format!("{}: every setting, error against total time", r.scene.name),
            "total seconds (capture where known, convert, read)",
            &labelled,
            false,
        )?;
        written.push(path);
        writeln!(
            md,
            "### Pareto front\n\n![error against total time]({svg})\n\nThe settings no faster setting beats, fastest first:\n"
        )?;
        for i in front {
            let d = &all[i];
            writeln!(md, "- {}: {:.1} s, excess {:.4}", d.label, d.time, d.error)?;
        }
        md += "\n";
    }
    let path = out.join("tradeoffs.md");
    let tmp = out.join("tradeoffs.md.tmp");
    std::fs::write(&tmp, md).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, &path).with_context(|| format!("cannot write {}", path.display()))?;
    written.push(path);
    Ok(written)
}

/// `p` relative to the working directory where it lies inside it.
fn relative(p: &Path) -> String {
    std::env::current_dir()
        .ok()
        .and_then(|d| d.canonicalize().ok())
        .and_then(|d| p.strip_prefix(d).ok().map(Path::to_path_buf))
        .unwrap_or_else(|| p.to_path_buf())
        .display()
        .to_string()
}
