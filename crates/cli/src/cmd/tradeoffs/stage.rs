//! One conversion or one read of a sweep point, run in a process of its own (`sslf tradeoffs
//! --stage SPEC`), so that its peak memory is its own: inside one long process the high-water
//! mark starts from whatever the allocator kept from earlier stages.

use std::path::{Path, PathBuf};

use anyhow::{Context, ensure};
use serde::{Deserialize, Serialize};

use super::knobs::Read;
use super::measure::{self, CheckScore, Cost, ObjectErrors};

/// What a stage process is asked to do.
#[derive(Debug, Serialize, Deserialize)]
pub enum Spec {
    /// Convert `manifest` into `container`.
    Convert {
        /// The point's manifest.
        manifest: PathBuf,
        /// The container to write.
        container: PathBuf,
    },
    /// Check `container` against `held_out`, then render the object view of `scene` (its
    /// first) against `truth` when given.
    Read {
        /// The container.
        container: PathBuf,
        /// The held-out references' sidecar.
        held_out: PathBuf,
        /// The scene file and the first object view's truth folder.
        object: Option<(PathBuf, PathBuf)>,
        /// The read's settings.
        read: Read,
    },
}

/// What a conversion measured.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Converted {
    /// Its cost.
    pub cost: Cost,
    /// The container's size in bytes.
    pub size: u64,
    /// Light-source triangles found.
    pub lights: usize,
    /// Probes written.
    pub probes: usize,
}

/// What a read measured.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct ReadOut {
    /// The check's cost.
    pub check: Cost,
    /// Its scores.
    pub score: CheckScore,
    /// The object view's cost and errors.
    pub object: Option<(Cost, ObjectErrors)>,
}

/// Runs `spec` in a new `sslf tradeoffs --stage` process and returns what it wrote: `T` is
/// [`Converted`] for a conversion, [`ReadOut`] for a read.
pub fn spawn<T: for<'de> Deserialize<'de>>(
    spec: &Spec,
    work: &Path,
    n: usize,
) -> anyhow::Result<T> {
    let spec_path = work.join(format!("stage-{n}.json"));
    std::fs::write(&spec_path, serde_json::to_string_pretty(spec)?)
        .with_context(|| format!("cannot write {}", spec_path.display()))?;
    let exe = std::env::current_exe().context("cannot find the sslf program to run a stage")?;
    let status = std::process::Command::new(&exe)
        .arg("tradeoffs")
        .arg("--stage")
        .arg(&spec_path)
        .arg("--out")
        .arg(work)
        .status()
        .with_context(|| format!("cannot run {}", exe.display()))?;
    ensure!(
        status.success(),
        "the stage {} failed ({status})",
        spec_path.display()
    );
    let result = result_path(&spec_path);
    let text = std::fs::read_to_string(&result)
        .with_context(|| format!("cannot read {}", result.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("{} is not a stage result", result.display()))
}

fn result_path(spec: &Path) -> PathBuf {
    spec.with_extension("result.json")
}

/// The stage process: runs the spec at `spec_path` and writes its result beside it.
pub fn run(spec_path: &Path) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(spec_path)
        .with_context(|| format!("cannot read {}", spec_path.display()))?;
    let spec: Spec = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a stage spec", spec_path.display()))?;
    let out = match spec {
        Spec::Convert {
            manifest,
            container,
        } => serde_json::to_string(&convert(&manifest, &container)?)?,
        Spec::Read {
            container,
            held_out,
            object,
            read,
        } => serde_json::to_string(&read_stage(&container, &held_out, object.as_ref(), &read)?)?,
    };
    let result = result_path(spec_path);
    std::fs::write(&result, out).with_context(|| format!("cannot write {}", result.display()))
}

fn convert(manifest: &Path, container: &Path) -> anyhow::Result<Converted> {
    let (summary, cost) = measure::cost(|| {
        sslf_convert_probes::convert(manifest, container, &Default::default(), &|_| {})
            .with_context(|| format!("converting {}", manifest.display()))
    })?;
    Ok(Converted {
        cost,
        size: std::fs::metadata(container)?.len(),
        lights: summary.light_triangles.len(),
        probes: summary.probes,
    })
}

fn read_stage(
    container: &Path,
    held_out: &Path,
    object: Option<&(PathBuf, PathBuf)>,
    r: &Read,
) -> anyhow::Result<ReadOut> {
    let options = crate::cmd::RenderOptions {
        spp: Some(r.spp),
        edge_spp: sslf_reader::panorama::DEFAULT_EDGE_SPP,
        seed: 0,
        k: r.k,
        max_distance: r.max_distance,
        best_effort: false,
    };
    let (mut settings, _) = crate::cmd::check::settings(container, &options, None)?;
    settings.resolve.distant_share = r.distant_map;
    settings.resolve.probe_visibility = r.visibility;
    let resolve = settings.resolve;
    let (report, check) = measure::cost(|| {
        sslf_reader::check(container, held_out, &settings, &|_| {})
            .context("checking against the held-out references")
    })?;
    let object = match object {
        Some((scene, truth)) => {
            let view = sslf_reader::SceneObjectView::load_each(scene)?
                .next()
                .context("the scene has no object view")??;
            let (errors, cost) = measure::cost(|| {
                let lf = sslf_reader::LightFieldScene::open(container)?;
                measure::object_view(&lf, &view, truth, 4 * r.spp, resolve)
            })?;
            Some((cost, errors))
        }
        None => None,
    };
    Ok(ReadOut {
        check,
        score: CheckScore::of(&report),
        object,
    })
}
