//! `sslf pipeline`: the main job on the bundled sample.

use std::path::Path;

use anyhow::Context;
use sslf_container::synthetic::{self, Spec};
use sslf_container::{Container, FileWriter, WriteOptions};

/// Writes the sample container into `out`, reads it back, validates it and writes a report.
pub fn run(out: &Path, half: bool) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let file = out.join("sample.sslf");
    let spec = Spec {
        probes: 40,
        width: 128,
        cells: 16,
        tables: 64,
    };
    let t0 = std::time::Instant::now();
    let mut w = FileWriter::create(
        &file,
        WriteOptions {
            half_radiance: half,
            ..WriteOptions::default()
        },
    )?;
    synthetic::write(w.sections(), &spec)?;
    w.commit()?;
    let write_s = t0.elapsed().as_secs_f64();

    let t1 = std::time::Instant::now();
    let c = Container::open(&file)?;
    let v = c
        .validate()
        .with_context(|| format!("{} failed validation", file.display()))?;
    let validate_s = t1.elapsed().as_secs_f64();

    // Round trip: every probe read back must equal what was written (bit for bit in f32; within
    // f16 rounding, 2^-11 relative, with --half).
    let probes = c.probes()?.context("the sample has no probes")?;
    let mut worst = 0f32;
    for i in 0..probes.len() {
        let want = synthetic::probe_image(&spec, i);
        let got = probes.image(i)?;
        for (g, w) in got.iter().flatten().zip(want.iter().flatten()) {
            worst = worst.max((g - w).abs() / w.abs().max(f32::MIN_POSITIVE));
        }
    }
    let tolerance = if half { 2f32.powi(-11) * 1.0001 } else { 0.0 };
    anyhow::ensure!(
        worst <= tolerance,
        "probe round trip error {worst:e} exceeds {tolerance:e}"
    );

    let report = super::info::describe(&c)?;
    let mut text = super::info::render_table(&report);
    text += &format!(
        "\nround trip: {} probes, worst relative pixel error {worst:e} (tolerance {tolerance:e})\n\
         write {write_s:.3} s, open + validate {validate_s:.3} s ({} sections, {} chunks checked)\n",
        probes.len(),
        v.sections,
        v.chunks
    );
    let report_path = out.join("report.txt");
    std::fs::write(&report_path, &text)
        .with_context(|| format!("cannot write {}", report_path.display()))?;
    super::emit(&format!(
        "{text}wrote {} and {}\n",
        file.display(),
        report_path.display()
    ))
}
