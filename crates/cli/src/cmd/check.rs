//! `sslf check OUT.sslf --against SIDE.json [--out DIR]`: renders the light field at a probe
//! set's positions (held-out probes, or the input probes) and compares with the references.

use std::path::{Path, PathBuf};

use anyhow::Context;
use sslf_reader::CheckSettings;

/// Arguments of `sslf check`.
#[derive(Clone, Debug, clap::Args)]
pub struct CheckArgs {
    /// The `.sslf` file to check.
    pub file: PathBuf,
    /// The sidecar of the reference images (e.g. a capture's held-out/sidecar.json).
    #[arg(long)]
    pub against: PathBuf,
    /// Folder for renders, references and error maps (PNG and EXR).
    #[arg(short, long)]
    pub out: Option<PathBuf>,
    /// Sampling and probe-blending options.
    #[command(flatten)]
    pub render: super::RenderOptions,
}

/// Runs `sslf check`: prints the effect plan and the error table; writes renders, references
/// and error maps under `out` when given. Returns the report for callers that summarize it.
pub fn run(args: &CheckArgs) -> anyhow::Result<sslf_reader::CheckReport> {
    let (file, against) = (&args.file, &args.against);
    let out = args.out.as_deref();
    let (settings, resolved) = settings(file, &args.render, out)?;
    let spp = settings.spp;
    let bar = super::progress_bar();
    let report = sslf_reader::check(file, against, &settings, &super::reader_progress(&bar))
        .with_context(|| format!("checking {} against {}", file.display(), against.display()))?;
    bar.finish_and_clear();
    // The effect plan was already shown through the progress messages.
    let mut text = String::new();
    text += &format!(
        "{} ({} images), {}, {spp} spp\n",
        report.kind,
        report.images.len(),
        resolved.note
    );
    text += &report.table();
    text += &super::skipped_probes(&report.unreadable);
    if let Some(dir) = out {
        text += &format!(
            "wrote {} files under {}\n",
            report.written.len(),
            dir.display()
        );
    }
    super::emit(&text)?;
    Ok(report)
}

/// The reader's check settings for the container `file` from the render options `r` (k and d
/// resolved against the container's metadata, [`super::RenderOptions::resolve`]), its renders
/// written under `out` when given; with the note of where k and d came from.
pub fn settings(
    file: &Path,
    r: &super::RenderOptions,
    out: Option<&Path>,
) -> anyhow::Result<(CheckSettings, super::Resolved)> {
    let resolved = r.resolve(
        &sslf_field::LightField::open(file)
            .with_context(|| format!("cannot read {}", file.display()))?,
    )?;
    let settings = CheckSettings {
        resolve: resolved.settings,
        spp: r.spp.unwrap_or(super::DEFAULT_SPP),
        edge_spp: r.edge_spp,
        seed: r.seed,
        out_dir: out.map(Path::to_path_buf),
        best_effort: r.best_effort,
    };
    Ok((settings, resolved))
}
