//! `sslf simulate SCENE --out DIR`: render a scene file's capture plan with the simulator.

use std::path::PathBuf;

use anyhow::Context;
use sslf_sim::{Progress, RenderSettings, Scene};

/// One set of images a capture plan renders.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CaptureSet {
    /// The stage probes (`probes/`), the converters' input.
    Probes,
    /// The held-out probes (`held-out/`), for scoring only.
    HeldOut,
    /// Exposure brackets of some stage probes (`brackets/`; needs `probes`).
    Brackets,
    /// Light slabs (`slabs/`).
    Slabs,
    /// ILF planes (`ilf/`).
    Ilf,
    /// Ground truth of virtual objects (`objects/`).
    Objects,
}

/// Arguments of `sslf simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// The scene file (format-spec/scene.md) with a capture section, e.g. samples/room/scene.json.
    pub scene: PathBuf,
    /// Folder for the capture (probes/, held-out/, brackets/, … each with a sidecar.json).
    #[arg(short, long)]
    pub out: PathBuf,
    /// Render only these sets (repeat the flag, or separate with commas) [default: all the
    /// plan has].
    #[arg(long, value_enum, value_delimiter = ',')]
    pub only: Vec<CaptureSet>,
    /// Leave these sets out (repeat the flag, or separate with commas).
    #[arg(long, value_enum, value_delimiter = ',')]
    pub skip: Vec<CaptureSet>,
    /// Samples per pixel of every set, replacing the scene's render.spp and each object
    /// view's own spp (e.g. converged references: `--only held-out --spp 3136`); at most
    /// 65536, the scene file's own limit (`max_spp`).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub spp: Option<u32>,
    /// Of the object views, render only these (repeat the flag, or separate with commas):
    /// to render one view's truth again at length (`--only objects --view bunny --spp 512`)
    /// without the others' [default: every view].
    #[arg(long, value_delimiter = ',')]
    pub view: Vec<String>,
    /// Width × height of the stage and held-out probes, replacing the plan's
    /// `capture.probes` size (e.g. `--probe-size 64x32`; each side 1–16384): to see what a
    /// coarser or finer capture costs and gives (`sslf tradeoffs`).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub probe_size: Option<(u32, u32)>,
    /// Replace the plan's stage lines by a uniform grid of at least N probes over the free
    /// space the first stage probe stands in (cells of equal size per axis, kept 0.2 scene
    /// units from the mesh, each run along +X one stage line `grid-<row>-<height>-<run>`):
    /// to compare a placement against the plan's (`sslf tradeoffs`). Exposure brackets,
    /// which name the plan's groups, are left out.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=i64::from(sslf_sim::capture::MAX_GRID_PROBES)))]
    pub probe_grid: Option<u32>,
}

/// Parses `WxH` (each side 1–16384).
fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("{s:?} is not a probe size WxH with sides 1–16384 (e.g. 64x32)");
    let (w, h) = s.split_once(['x', 'X', '×']).ok_or_else(bad)?;
    let side = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|n| (1..=16384).contains(n))
    };
    Ok((side(w).ok_or_else(bad)?, side(h).ok_or_else(bad)?))
}

impl SimulateArgs {
    /// The whole plan of `scene` into `out`.
    pub fn all(scene: PathBuf, out: PathBuf) -> Self {
        SimulateArgs {
            scene,
            out,
            only: Vec::new(),
            skip: Vec::new(),
            spp: None,
            view: Vec::new(),
            probe_size: None,
            probe_grid: None,
        }
    }

    fn wants(&self, set: CaptureSet) -> bool {
        (self.only.is_empty() || self.only.contains(&set)) && !self.skip.contains(&set)
    }
}

/// The stage lines of a uniform grid of at least `n` probes over the free space of `scene`
/// that the first stage probe of `spec` stands in (`--probe-grid`).
pub fn probe_grid(
    scene: &Scene,
    spec: &sslf_io::scene::CaptureSpec,
    n: u32,
) -> anyhow::Result<Vec<sslf_io::scene::StageGroup>> {
    let first = spec
        .groups
        .first()
        .context("the plan has no stage group whose first probe marks the free space")?;
    Ok(sslf_sim::capture::grid_groups(
        scene,
        glam::Vec3::from_array(first.start),
        n,
    )?)
}

/// [`probe_grid`] of the scene file at `path`.
pub fn probe_grid_of(
    path: &std::path::Path,
    n: u32,
) -> anyhow::Result<Vec<sslf_io::scene::StageGroup>> {
    let (scene, file) = Scene::load(path).with_context(|| format!("loading {}", path.display()))?;
    let spec = file
        .capture
        .with_context(|| format!("{}: no capture section", path.display()))?;
    probe_grid(&scene, &spec, n)
}

/// Renders the capture with a progress bar on a terminal and prints the effect plan and summary.
pub fn run(args: &SimulateArgs) -> anyhow::Result<()> {
    let summary = capture(args)?;
    super::emit(&format!(
        "wrote {} images and {} sidecars into {} in {:.1} s\n",
        summary.images,
        summary.sidecars.len(),
        args.out.display(),
        summary.seconds
    ))
}

/// Renders the capture with a progress bar on a terminal (the effect plan among its
/// messages) and returns the simulator's summary without printing it.
pub fn capture(args: &SimulateArgs) -> anyhow::Result<sslf_sim::CaptureSummary> {
    let (scene, file) =
        Scene::load(&args.scene).with_context(|| format!("loading {}", args.scene.display()))?;
    let mut spec = file
        .capture
        .clone()
        .with_context(|| format!("{}: no capture section", args.scene.display()))?;
    if let Some(n) = args.probe_grid {
        spec.groups = probe_grid(&scene, &spec, n)
            .with_context(|| format!("{}: --probe-grid {n}", args.scene.display()))?;
        spec.brackets = None;
    }
    if !args.wants(CaptureSet::Probes) {
        anyhow::ensure!(
            !args.wants(CaptureSet::Brackets) || spec.brackets.is_none(),
            "brackets are exposed from stage probes: leave out brackets too (--skip brackets) or keep probes"
        );
        spec.groups.clear();
    }
    if !args.wants(CaptureSet::HeldOut) {
        spec.held_out.clear();
    }
    if !args.wants(CaptureSet::Brackets) {
        spec.brackets = None;
    }
    if !args.wants(CaptureSet::Slabs) {
        spec.slabs.clear();
    }
    if !args.wants(CaptureSet::Ilf) {
        spec.ilf_planes.clear();
    }
    if !args.wants(CaptureSet::Objects) {
        spec.object_views.clear();
    }
    if let Some(v) = args
        .view
        .iter()
        .find(|v| !spec.object_views.iter().any(|o| &o.name == *v))
    {
        anyhow::bail!(
            "{}: no object view {v:?} to render (views: {})",
            args.scene.display(),
            spec.object_views
                .iter()
                .map(|o| o.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    if !args.view.is_empty() {
        spec.object_views.retain(|o| args.view.contains(&o.name));
    }
    if let Some((w, h)) = args.probe_size {
        spec.probes.width = w;
        spec.probes.height = h;
    }
    let mut settings = RenderSettings::from_defaults(&file.render);
    if let Some(spp) = args.spp {
        settings.spp = spp;
        for v in &mut spec.object_views {
            v.spp = Some(spp);
        }
    }
    let bar = super::progress_bar();
    let progress = |p: Progress<'_>| match p {
        Progress::Message(m) => super::say(&bar, m),
        Progress::Image { set, done, total } => {
            bar.set_prefix(set.to_string());
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        }
    };
    let summary = sslf_sim::capture(&scene, &spec, &settings, &args.scene, &args.out, &progress)
        .with_context(|| format!("simulating {}", args.scene.display()))?;
    bar.finish_and_clear();
    Ok(summary)
}

#[cfg(test)]
mod tests {
    #[test]
    fn probe_sizes_parse_and_bad_ones_are_named() {
        assert_eq!(super::parse_size("64x32"), Ok((64, 32)));
        assert_eq!(super::parse_size("256×128"), Ok((256, 128)));
        for bad in ["64", "0x32", "64x", "x32", "64x16385", "ax b"] {
            let e = super::parse_size(bad).unwrap_err();
            assert!(e.contains(&format!("{bad:?}")), "{e}");
        }
    }
}
