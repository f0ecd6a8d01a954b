//! `sslf simulate SCENE --out DIR`: render a scene file's capture plan with the simulator.

use std::path::PathBuf;

use anyhow::Context;
use sslf_sim::Progress;

/// Arguments of `sslf simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// The scene file (format-spec/scene.md) with a capture section, e.g. samples/room/scene.json.
    pub scene: PathBuf,
    /// Folder for the capture (probes/, held-out/, brackets/, … each with a sidecar.json).
    #[arg(short, long)]
    pub out: PathBuf,
}

/// Renders the capture with a progress bar on a terminal and prints the effect plan and summary.
pub fn run(args: &SimulateArgs) -> anyhow::Result<()> {
    let bar = super::progress_bar();
    let progress = |p: Progress<'_>| match p {
        Progress::Message(m) => super::say(&bar, m),
        Progress::Image { set, done, total } => {
            bar.set_prefix(set.to_string());
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        }
    };
    let summary = sslf_sim::capture_scene_file(&args.scene, &args.out, None, &progress)
        .with_context(|| format!("simulating {}", args.scene.display()))?;
    bar.finish_and_clear();
    super::emit(&format!(
        "wrote {} images and {} sidecars into {} in {:.1} s\n",
        summary.images,
        summary.sidecars.len(),
        args.out.display(),
        summary.seconds
    ))
}
