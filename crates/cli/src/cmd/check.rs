//! `sslf check OUT.sslf --against SIDE.json [--out DIR]`: renders the light field at a probe
//! set's positions (held-out probes, or the input probes) and compares with the references.

use std::path::{Path, PathBuf};

use anyhow::Context;
use sslf_reader::{CheckSettings, Progress, ResolveSettings};

fn progress(p: Progress<'_>) {
    match p {
        Progress::Message(m) => eprint!("{m}"),
        Progress::Step { what, done, total } => eprint!("\r{what}: {done}/{total}"),
    }
}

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
    /// Samples per pixel.
    #[arg(long, default_value_t = 4)]
    pub spp: u32,
    /// Seed of the random streams.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Probes blended per ray (Eq. 6).
    #[arg(long, default_value_t = 3)]
    pub k: usize,
    /// Maximum probe distance d of Eq. 6, scene units.
    #[arg(long, default_value_t = 1.5)]
    pub max_distance: f32,
}

/// Runs `sslf check`: prints the effect plan and the error table; writes renders, references
/// and error maps under `out` when given. Returns the report for callers that summarize it.
pub fn run(args: &CheckArgs) -> anyhow::Result<sslf_reader::CheckReport> {
    let (file, against, spp, seed, k, max_distance) = (
        &args.file,
        &args.against,
        args.spp,
        args.seed,
        args.k,
        args.max_distance,
    );
    let out = args.out.as_deref();
    let settings = CheckSettings {
        resolve: ResolveSettings::new(k, max_distance),
        spp,
        seed,
        out_dir: out.map(Path::to_path_buf),
    };
    let report = sslf_reader::check(file, against, &settings, &progress)
        .with_context(|| format!("checking {} against {}", file.display(), against.display()))?;
    eprintln!();
    let mut text = report.plan.report();
    text += &format!(
        "{} ({} images), k = {k}, d = {max_distance}, {spp} spp\n",
        report.kind,
        report.images.len()
    );
    text += &report.table();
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
