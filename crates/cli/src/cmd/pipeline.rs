//! `sslf pipeline`: the main job on the bundled sample — capture, convert, validate, check
//! against held-out ground truth, render the virtual objects — with a report.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use sslf_container::Container;

/// Arguments of `sslf pipeline`.
#[derive(Debug, clap::Args)]
pub struct PipelineArgs {
    /// The scene file whose capture plan is simulated (the capture is written into the folder
    /// `capture/` beside the manifest; the sets committed beside the manifest, `probes/` with
    /// its `brackets/`, and beside the scene file, `objects/` (the object views' truth and
    /// plates), are used as they are and not rendered again).
    #[arg(long, default_value = "samples/room/scene.json")]
    pub scene: PathBuf,
    /// The capture manifest handed to the probe converter.
    #[arg(long, default_value = "samples/room/manifest.json")]
    pub manifest: PathBuf,
    /// Folder for the container, the check's renders and error maps, the object views
    /// (`objects/<view>/`) and report.txt (created if missing).
    #[arg(long, default_value = "out/sample")]
    pub out: PathBuf,
    /// Store radiance as half floats where values fit.
    #[arg(long)]
    pub half: bool,
    /// Converged held-out references rendered once and committed (a folder holding
    /// held-out/sidecar.json) [default: reference/ beside the scene file, when it exists;
    /// otherwise the capture renders its own held-out probes at the scene's spp].
    #[arg(long)]
    pub references: Option<PathBuf>,
    /// Sampling and probe-blending options of the check and the object views (4 and 16 spp
    /// without `--spp`).
    #[command(flatten)]
    pub render: super::RenderOptions,
}

/// Samples per pixel of the object view without `--spp`: at 4 the mean direct light over the
/// sample's bunny moved by ±5 % between seeds (−7.8 %, +1.6 % against its 4096-spp truth), at
/// 16 by ±1 % (−1.3 %, +0.4 %), in 7 s.
const OBJECT_SPP: u32 = 16;

/// Appends `text` to the report and prints it.
fn step(report: &mut String, text: &str) -> anyhow::Result<()> {
    report.push_str(text);
    if !text.ends_with('\n') {
        report.push('\n');
    }
    super::emit(text)?;
    if !text.ends_with('\n') {
        super::emit("\n")?;
    }
    Ok(())
}

/// Runs every stage and writes `report.txt`; fails on the first stage that fails.
pub fn run(args: &PipelineArgs) -> anyhow::Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let capture = args
        .manifest
        .parent()
        .map_or_else(|| PathBuf::from("capture"), |d| d.join("capture"));
    let container = args.out.join("sample.sslf");
    let mut report = String::new();
    let mut times: Vec<(String, f64)> = Vec::new();

    // 1. Capture: ground-truth probes, brackets, the object view, and the held-out probes
    //    unless converged references are committed.
    let references = args.references.clone().or_else(|| {
        let dir = args.scene.parent()?.join("reference");
        dir.join("held-out")
            .join("sidecar.json")
            .is_file()
            .then_some(dir)
    });
    // The sample's stage probes and their brackets are committed beside the manifest too
    //    (rendered once at length: 16-spp probes put their noise into every render).
    let committed_probes = args
        .manifest
        .parent()
        .map(|d| d.join("probes").join("sidecar.json"))
        .filter(|p| p.is_file());
    // The object views' truth and plates, when committed beside the scene file
    //    (`objects/<view>/`, rendered once at length: a 64-spp truth is too noisy to measure
    //    the object's light to 5 %).
    let committed_objects = args
        .scene
        .parent()
        .map(|d| d.join("objects"))
        .filter(|d| d.is_dir());
    let t = Instant::now();
    let mut sim = super::simulate::SimulateArgs::all(args.scene.clone(), capture.clone());
    if let Some(d) = &committed_objects {
        sim.skip.push(super::simulate::CaptureSet::Objects);
        step(
            &mut report,
            &format!(
                "== capture: the object views' truth and plates committed in {} (not rendered again)",
                d.display()
            ),
        )?;
    }
    if references.is_some() {
        sim.skip.push(super::simulate::CaptureSet::HeldOut);
    }
    if let Some(p) = &committed_probes {
        sim.skip.push(super::simulate::CaptureSet::Probes);
        sim.skip.push(super::simulate::CaptureSet::Brackets);
        step(
            &mut report,
            &format!(
                "== capture: the stage probes and brackets committed in {} (not rendered again)",
                p.parent().map_or(p.as_path(), |d| d).display()
            ),
        )?;
    }
    super::simulate::run(&sim)?;
    times.push(("capture (simulator)".into(), t.elapsed().as_secs_f64()));

    // 2. Convert the capture (never the held-out probes) into a container.
    let t = Instant::now();
    let summary = super::convert::convert_quietly(&super::convert::ProbesArgs {
        manifest: args.manifest.clone(),
        out: container.clone(),
        settings: super::convert::Settings {
            half: args.half,
            ..Default::default()
        },
    })?;
    times.push(("convert".into(), t.elapsed().as_secs_f64()));
    step(
        &mut report,
        &format!("== convert {}\n{summary}", args.manifest.display()),
    )?;

    // 3. Read it back: validate every checksum and cross-reference, list what it holds.
    let t = Instant::now();
    let c = Container::open(&container)?;
    let v = c
        .validate()
        .with_context(|| format!("{} failed validation", container.display()))?;
    let info = super::info::render_table(&super::info::describe(&c)?);
    times.push(("validate".into(), t.elapsed().as_secs_f64()));
    step(
        &mut report,
        &format!(
            "== validate {}: valid ({} sections, {} chunks, {} bytes checked)\n{info}",
            container.display(),
            v.sections,
            v.chunks,
            v.bytes_checked
        ),
    )?;

    // 4. Render the container at the held-out positions and compare with the ground truth.
    let t = Instant::now();
    let held_out = references
        .as_deref()
        .unwrap_or(&capture)
        .join("held-out")
        .join("sidecar.json");
    let check = super::check::run(&super::check::CheckArgs {
        file: container.clone(),
        against: held_out.clone(),
        out: Some(args.out.join("check")),
        render: args.render.clone(),
    })?;
    times.push(("check (held-out probes)".into(), t.elapsed().as_secs_f64()));
    let mut text = format!(
        "== check against {} held-out probes ({})\n",
        check.images.len(),
        held_out.display()
    );
    text += &check.plan.report();
    text += &check.table();
    writeln!(
        text,
        "mean relative RMSE of luminance {:.3} (outside light sources {:.3}); probe images decoded {} of {}",
        check.mean_rel_rmse(),
        check.mean_rel_rmse_other(),
        check.probes_decoded,
        check.probes_total
    )?;
    report.push_str(&text);

    // 5. The virtual object of each of the scene's object views, lit by the container alone,
    //    and its error against the simulator's ground truth of the same object in the same
    //    room; the composite made on the view's plate (the simulator's render of its camera
    //    without the object) by differential rendering.
    let lf = sslf_reader::LightFieldScene::open(&container)?;
    let objects = committed_objects.unwrap_or_else(|| capture.join("objects"));
    for view in sslf_reader::SceneObjectView::load_each(&args.scene)? {
        let t = Instant::now();
        let view = view?;
        let name = view.name.clone();
        let text = object_view(&lf, view, &objects, &args.out.join("objects"), &args.render)?;
        times.push((format!("object view {name:?}"), t.elapsed().as_secs_f64()));
        step(&mut report, &text)?;
    }

    let mut t = String::from("== time per stage\n");
    for (name, s) in &times {
        writeln!(t, "{name:<26} {s:>8.2} s")?;
    }
    step(&mut report, &t)?;
    let path = args.out.join("report.txt");
    write_report(&path, &report)?;
    super::emit(&format!("wrote {}\n", path.display()))
}

/// Renders one object view from the container into `out/<view name>/` at the pipeline's spp
/// (not the view's, its truth's) on its plate, and scores it against the truth in
/// `objects/<view name>/`: the report's section for it.
fn object_view(
    lf: &sslf_reader::LightFieldScene,
    view: sslf_reader::SceneObjectView,
    objects: &Path,
    out: &Path,
    render: &super::RenderOptions,
) -> anyhow::Result<String> {
    let truth_dir = objects.join(&view.name);
    let out_dir = out.join(&view.name);
    let plate = truth_dir.join("plate.exr");
    let object_spp = render.spp.unwrap_or(OBJECT_SPP);
    let options = super::RenderOptions {
        spp: Some(object_spp),
        ..render.clone()
    };
    let bar = super::progress_bar();
    let view = super::render::render_view(
        lf,
        view,
        Some(&plate),
        Some(&truth_dir.join("both.exr")),
        &out_dir,
        &options,
        &super::reader_progress(&bar),
    )?;
    bar.finish_and_clear();
    let b = sslf_reader::SCORE_BLOCK;
    let mut text = format!(
        "== object view {:?} rendered from the container into {} ({} spp), against the simulator's ground truth in {}\n{}\n{}\
         component      pixels   mean Y truth   bias of mean   rel RMSE   rel RMSE {b}×{b}\n",
        view.name,
        out_dir.display(),
        object_spp,
        truth_dir.display(),
        view.sampling,
        view.render.plan.report()
    );
    let r = &view.render;
    let both = view
        .truth
        .as_ref()
        .context("the object view was rendered without its truth")?;
    for (name, ours) in [
        ("direct", &r.direct),
        ("indirect", &r.indirect),
        ("both", &r.both),
    ] {
        let read;
        let truth = if name == "both" {
            both
        } else {
            let path = truth_dir.join(format!("{name}.exr"));
            read = sslf_io::hdr::read_hdr_image(&path)
                .with_context(|| format!("cannot read the ground truth {}", path.display()))?;
            &read
        };
        let s = sslf_reader::object_score(ours, truth, &r.interior)?;
        let sb = sslf_reader::object_block_score(ours, truth, &r.interior, b)?;
        text += &super::render::score_row(name, &s, &sb);
    }
    // The composite on the plate against the truth of the room with the object.
    text += view
        .scores
        .as_deref()
        .context("the object view was scored without its plate")?;
    Ok(text)
}

fn write_report(path: &Path, text: &str) -> anyhow::Result<()> {
    sslf_io::write_atomic(path, |_, f| {
        use std::io::Write;
        f.write_all(text.as_bytes())
            .map_err(|source| sslf_io::IoError::File {
                path: path.to_path_buf(),
                source,
            })
    })
    .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}
