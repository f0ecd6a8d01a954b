//! `sslf tradeoffs`: what accuracy costs in time. Sweeps one knob at a time from the defaults
//! — the capture's probe count, spp and size; the conversion's settings; the read's k, d,
//! visibility, spp and distant-light map — on scenes with converged held-out references, and
//! records for each setting the time of every stage, the container's size, the peak memory
//! and the held-out error in excess of the references' noise floor; writes `tradeoffs.md`
//! with one table per knob and one SVG plot per knob and scene, and a Pareto plot per scene.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail, ensure};

mod knobs;
mod measure;
mod plot;
mod report;
mod stage;
mod variant;

use knobs::{Capture, CaptureDefaults, Point};
use measure::{CheckScore, Cost, ObjectErrors};

/// Arguments of `sslf tradeoffs`.
#[derive(Debug, clap::Args)]
pub struct TradeoffsArgs {
    /// A scene folder to sweep (repeat the flag): it holds `scene.json`, the capture manifest
    /// `manifest.json` with its committed probes, and converged held-out references in
    /// `reference/held-out/`; an `objects/<view>/` truth and plate adds the first object
    /// view's errors [default: samples/room and samples/battery/corridor; with --quick,
    /// samples/battery/corridor].
    #[arg(long)]
    pub scene: Vec<PathBuf>,
    /// The reduced sweep (one knob per stage, two settings each, nothing simulated; about
    /// 15 s on 2 cores, where the full sweep takes 40–80 minutes): checks that every table
    /// and plot is made and every number is finite, and fails otherwise.
    #[arg(long)]
    pub quick: bool,
    /// Folder for tradeoffs.md and the SVG plots (created if missing; its `work/`
    /// subfolder holds the containers and captures while it runs and is removed after).
    #[arg(short, long)]
    pub out: PathBuf,
    /// Keep `work/` (the containers and the simulated captures) after the run.
    #[arg(long)]
    pub keep_work: bool,
    /// Sweep only these knobs (repeat the flag, or separate with commas; e.g. `--knob
    /// placement,k`), with the defaults beside them: to measure one knob again without the
    /// whole sweep [default: every knob of the sweep].
    #[arg(long, value_delimiter = ',')]
    pub knob: Vec<String>,
    /// Internal: run one conversion or read of a sweep in this process (a stage spec the
    /// sweep wrote) and write its result beside it.
    #[arg(long, hide = true, value_name = "SPEC")]
    pub stage: Option<PathBuf>,
}

/// One swept scene.
pub struct SceneDir {
    /// Its folder's name.
    pub name: String,
    /// Its scene file.
    pub scene: PathBuf,
    /// Its capture manifest.
    pub manifest: PathBuf,
    /// The held-out references' sidecar.
    pub held_out: PathBuf,
    /// The first object view and its truth folder, when the scene has both.
    pub object: Option<(sslf_reader::SceneObjectView, PathBuf)>,
    /// The committed probes' spp and size.
    pub capture: CaptureDefaults,
    /// Probes in the committed capture.
    pub probes: usize,
}

impl SceneDir {
    fn open(dir: &Path) -> anyhow::Result<Self> {
        let dir = dir
            .canonicalize()
            .with_context(|| format!("no scene folder {}", dir.display()))?;
        let name = dir
            .file_name()
            .map_or("scene".into(), |n| n.to_string_lossy().into_owned());
        let (scene, manifest) = (dir.join("scene.json"), dir.join("manifest.json"));
        let held_out = dir.join("reference").join("held-out").join("sidecar.json");
        for p in [&scene, &manifest, &held_out] {
            ensure!(
                p.is_file(),
                "{}: no {} (a swept scene needs a scene file, a manifest and converged held-out references)",
                dir.display(),
                p.strip_prefix(&dir).unwrap_or(p).display()
            );
        }
        let probes = sslf_io::sidecar::Sidecar::read(&dir.join("probes").join("sidecar.json"))
            .with_context(|| format!("{}: the committed probes' sidecar", dir.display()))?;
        let object = match sslf_reader::SceneObjectView::load_each(&scene)?.next() {
            Some(view) => {
                let view = view?;
                let truth = dir.join("objects").join(&view.name);
                truth.join("direct.exr").is_file().then_some((view, truth))
            }
            None => None,
        };
        Ok(SceneDir {
            name,
            scene,
            manifest,
            held_out,
            object,
            capture: CaptureDefaults {
                spp: probes.spp,
                size: (probes.width, probes.height),
                probes: u32::try_from(probes.images.len()).unwrap_or(u32::MAX),
            },
            probes: probes.images.len(),
        })
    }
}

/// Everything measured at one point.
#[derive(Clone, Debug)]
pub struct Measured {
    /// The configuration.
    pub point: Point,
    /// Probes in its container.
    pub probes: usize,
    /// The simulator's time for its probes, when it rendered them.
    pub capture: Option<Cost>,
    /// The conversion's cost.
    pub convert: Cost,
    /// The container's size in bytes.
    pub size: u64,
    /// Light-source triangles the converter found.
    pub lights: usize,
    /// The check's cost (rendering the held-out probes).
    pub check: Cost,
    /// The check's scores.
    pub score: CheckScore,
    /// The object view's cost and errors, where the scene has one.
    pub object: Option<(Cost, ObjectErrors)>,
}

impl Measured {
    /// Time of the read: the check and the object view.
    pub fn read_seconds(&self) -> f64 {
        self.check.seconds + self.object.map_or(0.0, |o| o.0.seconds)
    }
}

/// A container made from one capture and one set of parameters.
struct Made {
    capture: Capture,
    params: Vec<(&'static str, serde_json::Value)>,
    path: PathBuf,
    convert: Cost,
    size: u64,
    lights: usize,
    probes: usize,
}

/// The sweep of one scene: its captures and containers made once each.
struct Sweep<'a> {
    scene: &'a SceneDir,
    work: PathBuf,
    captures: Vec<(Capture, PathBuf, Option<Cost>)>,
    made: Vec<Made>,
    measured: Vec<Measured>,
    spawned: usize,
}

impl Sweep<'_> {
    /// The folder holding `probes/` (and `brackets/`) for `capture`, rendering it first if
    /// it is simulated.
    fn capture(&mut self, capture: &Capture) -> anyhow::Result<(PathBuf, Option<Cost>)> {
        if let Some((_, dir, cost)) = self.captures.iter().find(|c| &c.0 == capture) {
            return Ok((dir.clone(), *cost));
        }
        let (dir, cost) = match *capture {
            Capture::Committed { .. } => (
                self.scene
                    .manifest
                    .parent()
                    .context("manifest without a folder")?
                    .to_path_buf(),
                None,
            ),
            Capture::Simulated { spp, size, grid } => {
                let placement = grid.map_or(String::new(), |n| format!("-grid{n}"));
                let dir = self
                    .work
                    .join(format!("capture-{spp}spp-{}x{}{placement}", size.0, size.1));
                let mut args =
                    crate::cmd::simulate::SimulateArgs::all(self.scene.scene.clone(), dir.clone());
                args.only = vec![
                    crate::cmd::simulate::CaptureSet::Probes,
                    crate::cmd::simulate::CaptureSet::Brackets,
                ];
                args.spp = Some(spp);
                args.probe_size = Some(size);
                args.probe_grid = grid;
                let ((), cost) =
                    measure::cost(|| crate::cmd::simulate::capture(&args).map(|_| ()))?;
                (dir, Some(cost))
            }
        };
        self.captures.push((capture.clone(), dir.clone(), cost));
        Ok((dir, cost))
    }

    /// The container of `point`'s capture and parameters, converting it first if needed.
    fn container(&mut self, point: &Point) -> anyhow::Result<usize> {
        if let Some(i) = self
            .made
            .iter()
            .position(|m| m.capture == point.capture && m.params == point.params)
        {
            return Ok(i);
        }
        let (images, _) = self.capture(&point.capture)?;
        let mut m = variant::load(&self.scene.manifest)?;
        let mesh_dir = self
            .scene
            .manifest
            .parent()
            .context("manifest without a folder")?;
        variant::rebase(&mut m, &images, mesh_dir)?;
        match point.capture {
            Capture::Committed { stride } => variant::subsample(&mut m, stride)?,
            Capture::Simulated { size, grid, .. } => {
                variant::set_size(&mut m, size)?;
                if let Some(n) = grid {
                    let lines = crate::cmd::simulate::probe_grid_of(&self.scene.scene, n)?;
                    variant::set_stages(&mut m, &lines, &images)?;
                }
            }
        }
        variant::set_params(&mut m, &point.params)?;
        let n = self.made.len();
        let manifest = self.work.join(format!("manifest-{n}.json"));
        std::fs::write(&manifest, serde_json::to_string_pretty(&m)?)
            .with_context(|| format!("cannot write {}", manifest.display()))?;
        let path = self.work.join(format!("c{n}.sslf"));
        let k = self.stages();
        let c: stage::Converted = stage::spawn(
            &stage::Spec::Convert {
                manifest,
                container: path.clone(),
            },
            &self.work,
            k,
        )?;
        self.made.push(Made {
            capture: point.capture.clone(),
            params: point.params.clone(),
            path,
            convert: c.cost,
            size: c.size,
            lights: c.lights,
            probes: c.probes,
        });
        Ok(n)
    }

    /// A number for the next stage process's spec file.
    fn stages(&mut self) -> usize {
        self.spawned += 1;
        self.spawned
    }

    /// Measures `point` (once: a point met again is looked up).
    fn measure(&mut self, point: &Point) -> anyhow::Result<Measured> {
        if let Some(m) = self.measured.iter().find(|m| &m.point == point) {
            return Ok(m.clone());
        }
        let i = self.container(point)?;
        let capture = self.capture(&point.capture)?.1;
        let spec = stage::Spec::Read {
            container: self.made[i].path.clone(),
            held_out: self.scene.held_out.clone(),
            object: self
                .scene
                .object
                .as_ref()
                .map(|(_, truth)| (self.scene.scene.clone(), truth.clone())),
            read: point.read.clone(),
        };
        let k = self.stages();
        let read: stage::ReadOut = stage::spawn(&spec, &self.work, k)?;
        let made = &self.made[i];
        let m = Measured {
            point: point.clone(),
            probes: made.probes,
            capture,
            convert: made.convert,
            size: made.size,
            lights: made.lights,
            check: read.check,
            score: read.score,
            object: read.object,
        };
        self.measured.push(m.clone());
        Ok(m)
    }
}

/// One scene's results: each knob with its settings' measurements.
pub struct SceneResult {
    /// The scene.
    pub scene: SceneDir,
    /// The defaults' measurement.
    pub default: Measured,
    /// Each knob and, per setting, its label, whether it is the default, and what it
    /// measured.
    pub knobs: Vec<(knobs::Knob, Vec<Measured>)>,
}

/// Runs the sweep and writes the page and the plots.
pub fn run(args: &TradeoffsArgs) -> anyhow::Result<()> {
    if let Some(spec) = &args.stage {
        return stage::run(spec);
    }
    let dirs: Vec<PathBuf> = if !args.scene.is_empty() {
        args.scene.clone()
    } else if args.quick {
        vec!["samples/battery/corridor".into()]
    } else {
        vec!["samples/room".into(), "samples/battery/corridor".into()]
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    // Absolute: the manifests written there name their captures by absolute paths.
    let work = args
        .out
        .canonicalize()
        .with_context(|| format!("cannot resolve {}", args.out.display()))?
        .join("work");
    let scenes = dirs
        .iter()
        .map(|d| SceneDir::open(d))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut results = Vec::new();
    let started = std::time::Instant::now();
    for scene in scenes {
        let work = work.join(&scene.name);
        std::fs::create_dir_all(&work)
            .with_context(|| format!("cannot create {}", work.display()))?;
        let mut knobs = if args.quick {
            knobs::quick()
        } else {
            knobs::full(scene.capture)
        };
        if let Some(bad) = args
            .knob
            .iter()
            .find(|n| !knobs.iter().any(|k| k.name == n.as_str()))
        {
            bail!(
                "--knob {bad}: no such knob in this sweep (knobs: {})",
                knobs.iter().map(|k| k.name).collect::<Vec<_>>().join(", ")
            );
        }
        if !args.knob.is_empty() {
            knobs.retain(|k| args.knob.iter().any(|n| n == k.name));
        }
        let total: usize = 1 + knobs.iter().map(|k| k.settings.len()).sum::<usize>();
        let mut sweep = Sweep {
            scene: &scene,
            work,
            captures: Vec::new(),
            made: Vec::new(),
            measured: Vec::new(),
            spawned: 0,
        };
        let mut done = 0;
        let mut one = |sweep: &mut Sweep, label: &str, point: &Point| -> anyhow::Result<Measured> {
            done += 1;
            let m = sweep
                .measure(point)
                .with_context(|| format!("{}: {label}", scene.name))?;
            eprintln!(
                "[{done}/{total}] {} {label}: convert {:.1} s, read {:.1} s, held-out excess {:.4} ({:.0} s so far)",
                scene.name,
                m.convert.seconds,
                m.read_seconds(),
                m.score.excess,
                started.elapsed().as_secs_f64()
            );
            Ok(m)
        };
        let default = one(&mut sweep, "defaults", &knobs::default_point())?;
        let mut measured = Vec::new();
        for knob in knobs {
            let mut rows = Vec::new();
            for s in &knob.settings {
                rows.push(one(
                    &mut sweep,
                    &format!("{} = {}", knob.name, s.label),
                    &s.point,
                )?);
            }
            measured.push((knob, rows));
        }
        results.push(SceneResult {
            scene,
            default,
            knobs: measured,
        });
    }
    let written = report::write(
        &args.out,
        &results,
        args.quick,
        started.elapsed().as_secs_f64(),
    )?;
    if args.quick {
        check_output(&written, &results)?;
    }
    if !args.keep_work {
        let _ = std::fs::remove_dir_all(&work);
    }
    super::emit(&format!(
        "wrote {} files into {} in {:.0} s\n",
        written.len(),
        args.out.display(),
        started.elapsed().as_secs_f64()
    ))
}

/// `--quick`'s check: every file written is there and not empty, every number measured is
/// finite.
fn check_output(written: &[PathBuf], results: &[SceneResult]) -> anyhow::Result<()> {
    for p in written {
        let len = std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
        ensure!(len > 0, "{} was not written", p.display());
    }
    for r in results {
        for (knob, rows) in &r.knobs {
            for m in rows {
                let mut numbers = vec![
                    m.convert.seconds,
                    m.check.seconds,
                    m.score.rel_rmse,
                    m.score.floor,
                    m.score.excess,
                    m.score.median_excess,
                    m.size as f64,
                ];
                if let Some((c, e)) = m.object {
                    numbers.extend([c.seconds, e.direct, e.indirect]);
                }
                if numbers.iter().any(|v| !v.is_finite()) {
                    bail!(
                        "{} {}: a number is not finite: {numbers:?}",
                        r.scene.name,
                        knob.name
                    );
                }
            }
        }
    }
    Ok(())
}
