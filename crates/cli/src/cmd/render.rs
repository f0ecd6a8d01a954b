//! `sslf render`: a panorama at a point, or a virtual object from a scene file's object view,
//! rendered from a `.sslf` light field alone (EXR + tone-mapped PNG).

use std::path::{Path, PathBuf};

use anyhow::Context;
use glam::Vec3;
use sslf_model::Pose;
use sslf_model::projection::Projection;
use sslf_reader::output::{create_dir, write_image_pair, write_png_grey};
use sslf_reader::{
    LightFieldScene, PanoramaRequest, Progress, SceneObjectView, render_object, render_panorama,
};

/// Arguments of `sslf render`.
#[derive(Clone, Debug, clap::Args)]
pub struct RenderArgs {
    /// The `.sslf` file.
    pub file: PathBuf,
    /// Output folder (created if missing).
    #[arg(short, long)]
    pub out: PathBuf,
    /// Panorama centre `X,Y,Z` in scene units (e.g. `--at 1.2,-0.5,1`).
    #[arg(
        long,
        value_parser = parse_point,
        allow_hyphen_values = true,
        required_unless_present = "scene",
        value_name = "X,Y,Z"
    )]
    pub at: Option<[f32; 3]>,
    /// Panorama projection (`lat-long`, `angular-map`, `angular-map-debevec`, `mirror-ball`).
    #[arg(long, default_value = "lat-long")]
    pub projection: String,
    /// Panorama width in pixels.
    #[arg(long, default_value_t = 128)]
    pub width: u32,
    /// Panorama height in pixels.
    #[arg(long, default_value_t = 64)]
    pub height: u32,
    /// Render a virtual object instead: a scene file whose `capture.object_views` holds it.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// The object view's name (default: the first).
    #[arg(long, requires = "scene")]
    pub view: Option<String>,
    /// A photograph of the empty room from the object view's camera (an HDR image, EXR or
    /// Radiance `.hdr`, of the view's size, linear in radiance): the composite is made on it
    /// by differential rendering (the object, and the plate times the object's shadow on the
    /// room) instead of on the room rendered from the container, which is then not rendered
    /// (no `room` layer). For the simulator's scenes, its `objects/<view>/plate.exr`.
    #[arg(long, requires = "scene")]
    pub plate: Option<PathBuf>,
    /// The truth of the object view (an HDR image of the room with the object, of the view's
    /// size; for the simulator's scenes, its `objects/<view>/both.exr`): writes
    /// `side_by_side.png`, truth | our composite | the error map with its colour bar, and
    /// with `--plate` prints the composite's scores (the object, its shadow, the rest of the
    /// plate; per pixel and over 5 × 5 blocks; the truth's noise where its sidecar gives it).
    #[arg(long, requires = "scene")]
    pub truth: Option<PathBuf>,
    /// Sampling and probe-blending options.
    #[command(flatten)]
    pub render: super::RenderOptions,
}

/// Runs `sslf render`.
pub fn run(args: &RenderArgs) -> anyhow::Result<()> {
    let mut lf = LightFieldScene::open(&args.file)
        .with_context(|| format!("cannot read {}", args.file.display()))?;
    lf.set_best_effort(args.render.best_effort);
    create_dir(&args.out)?;
    let resolved = args.render.resolve(lf.light_field())?;
    let resolve = resolved.settings;
    let bar = super::progress_bar();
    let progress = super::reader_progress(&bar);
    let mut written: Vec<PathBuf> = Vec::new();
    match &args.scene {
        None => {
            let at = args
                .at
                .context("--at X,Y,Z or --scene SCENE: one of them is needed")?;
            let projection = Projection::from_name(&args.projection)
                .with_context(|| format!("unknown projection {:?}", args.projection))?;
            let req = PanoramaRequest {
                pose: Pose::at(Vec3::from_array(at)),
                projection,
                width: args.width,
                height: args.height,
                missing_cone: 0.0,
                spp: args.render.spp.unwrap_or(super::DEFAULT_SPP),
                edge_spp: args.render.edge_spp,
                seed: args.render.seed,
                resolve,
            };
            let r = render_panorama(&lf, &req, &progress)?;
            bar.finish_and_clear();
            written.extend(write_image_pair(&args.out, "panorama", &r.image, None)?);
            super::emit(
                &(format!(
                    "panorama at ({}, {}, {}): {}×{} {}, {} spp, {}; {} pixels without an estimate",
                    at[0],
                    at[1],
                    at[2],
                    args.width,
                    args.height,
                    projection.name(),
                    args.render.spp.unwrap_or(super::DEFAULT_SPP),
                    resolved.note,
                    r.uncovered
                ) + "\n"),
            )?;
        }
        Some(scene_path) => {
            let view = render_view(
                &lf,
                SceneObjectView::load(scene_path, args.view.as_deref())?,
                args.plate.as_deref(),
                args.truth.as_deref(),
                &args.out,
                &args.render,
                &progress,
            )?;
            bar.finish_and_clear();
            if let Some(scores) = &view.scores {
                super::emit(scores)?;
            }
            written.extend(view.written);
        }
    }
    super::emit(
        &(format!(
            "probe images decoded: {} of {}",
            lf.decoded_probes(),
            lf.probes.len()
        ) + "\n"),
    )?;
    for p in written {
        super::emit(&(format!("wrote {}", p.display()) + "\n"))?;
    }
    super::emit(&super::skipped_probes(&lf.unreadable_probes()))?;
    Ok(())
}

/// An object view rendered by [`render_view`], with the files it wrote.
pub struct RenderedView {
    /// The object view's name in the scene file.
    pub name: String,
    /// The render: direct, indirect, both, composite and the object mask.
    pub render: sslf_reader::ObjectRender,
    /// Files written.
    pub written: Vec<PathBuf>,
    /// How it was sampled and shaded, for a report: samples per pixel, light samples per
    /// shaded point, reflections on the object, its material, its shadow's samples.
    pub sampling: String,
    /// The composite's scores against the truth ([`composite_score_text`]), where both a
    /// truth and a plate were given.
    pub scores: Option<String>,
    /// The truth, where one was given (read once, for the side-by-side and the scores).
    pub truth: Option<sslf_model::HdrImage>,
}

/// Renders the object view `view` (loaded from a scene file) from the container, composited
/// on the image at `plate` when given, and writes its EXR/PNG files into `out_dir`.
pub fn render_view(
    lf: &LightFieldScene,
    view: SceneObjectView,
    plate: Option<&Path>,
    truth: Option<&Path>,
    out_dir: &Path,
    options: &super::RenderOptions,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> anyhow::Result<RenderedView> {
    let resolved = options.resolve(lf.light_field())?;
    // The view's own spp unless the command line gives one.
    let spp = options.spp.or(view.spp).unwrap_or(super::DEFAULT_SPP);
    let mut req = view.request(spp, options.seed, resolved.settings);
    if let Some(p) = plate {
        req.plate = Some(read_view_image(p, "plate", &view)?);
    }
    let c = &view.view;
    let r = render_object(lf, &req, progress)?;
    create_dir(out_dir)?;
    let mut out = Vec::new();
    let tm = sslf_reader::tonemap::ToneMap::auto(&r.composite);
    for (name, img) in [
        ("direct", Some(&r.direct)),
        ("indirect", Some(&r.indirect)),
        ("both", Some(&r.both)),
        ("room", r.room.as_ref()),
        ("composite", Some(&r.composite)),
    ] {
        if let Some(img) = img {
            out.extend(write_image_pair(out_dir, name, img, Some(tm))?);
        }
    }
    let (mut scores, mut truth_img) = (None, None);
    if let Some(t) = truth {
        let truth = read_view_image(t, "truth", &view)?;
        let ours = format!("ours ({spp} spp)");
        let pic = sslf_reader::figure::side_by_side(&truth, &r.composite, tm, ["truth", &ours])?;
        let p = out_dir.join("side_by_side.png");
        sslf_reader::output::write_png_rgb(&p, pic.width, pic.height, &pic.pixels)?;
        out.push(p);
        if let (Some(plate_path), Some(plate_img)) = (plate, req.plate.as_ref()) {
            let noise = truth_noise(t);
            let names: Vec<String> = view
                .objects
                .iter()
                .enumerate()
                .map(|(k, o)| format!("{} {}", k + 1, material_kind(&o.surface)))
                .collect();
            scores = Some(composite_score_text(
                &r, &truth, plate_img, plate_path, noise, &names,
            )?);
        }
        truth_img = Some(truth);
    }
    let mask: Vec<u8> = r
        .seen
        .iter()
        .map(|m| if m.is_some() { 255 } else { 0 })
        .collect();
    let p = out_dir.join("mask.png");
    write_png_grey(&p, c.width, c.height, &mask)?;
    out.push(p);
    super::emit(
        &(format!(
            "object view {}: {} triangles, {}×{} at {} spp, {} object pixels; {}",
            view.name,
            view.objects
                .iter()
                .map(|o| o.mesh.triangles.len())
                .sum::<usize>(),
            c.width,
            c.height,
            spp,
            r.seen.iter().filter(|m| m.is_some()).count(),
            resolved.note
        ) + "\n"),
    )?;
    let material = view
        .objects
        .iter()
        .enumerate()
        .map(|(k, o)| format!("object {} {}: {}", k + 1, o.path, material_text(&o.surface)))
        .collect::<Vec<_>>()
        .join("; ");
    let side = 2 * sslf_reader::object::SHARE_RADIUS + 1;
    let wide = 2 * sslf_reader::object::INDIRECT_RADIUS + 1;
    let sampling = format!(
        "{spp} samples per pixel; {} light samples per shaded point (a shadow ray each) and {} reflectance draws where the camera sees the object (a mirror's one reflected ray); {} reflections on the object; {material}\n\
         its shadow on the room: at the first {} samples of a pixel on the room, {} light samples per light and {} cosine rays (those meeting the object resolved), pooled over the pixel's neighbours on the same surface ({side} × {side} for the sun's shadow and the direct light, up to {wide} × {wide} farther from the object for the rest)",
        req.light_samples,
        sslf_reader::object::LOBE_DRAWS,
        req.object_bounces,
        sslf_reader::object::SHADOW_SAMPLES,
        sslf_reader::object::SHADOW_RAYS,
        sslf_reader::object::SHADOW_RAYS,
    );
    Ok(RenderedView {
        name: view.name,
        render: r,
        written: out,
        sampling,
        scores,
        truth: truth_img,
    })
}

/// The report's lines scoring the composite `r` made on `plate` (read from `plate_path`)
/// against `truth`, the room with the object: over the object's interior, over its shadow
/// (pixels off the object whose truth differs from the plate by more than
/// [`sslf_reader::composite::SHADOW_CHANGE`]), and how much of the rest is the plate's to the bit;
/// with more than one object, each one's interior too (labelled by `names`, in order).
/// With the truth's per-pixel noise (`noise_rms`, from its sidecar), also what that noise
/// alone makes of each region's RMSE: the floor the error is to be read against.
pub fn composite_score_text(
    r: &sslf_reader::ObjectRender,
    truth: &sslf_model::HdrImage,
    plate: &sslf_model::HdrImage,
    plate_path: &Path,
    noise_rms: Option<f32>,
    names: &[String],
) -> anyhow::Result<String> {
    use std::fmt::Write as _;
    let c = r.score(truth, plate)?;
    let b = sslf_reader::SCORE_BLOCK;
    let mut text = format!(
        "the composite on the plate {}, against the truth with the object:\n\
         region         pixels   mean Y truth   bias of mean   rel RMSE   rel RMSE {b}×{b}\n",
        plate_path.display()
    );
    text += &score_row("object", &c.object, &c.object_blocks);
    // Several objects: each one's interior apart too.
    if names.len() > 1 {
        for (k, name) in names.iter().enumerate() {
            let mask = r.interior_of(k as u32);
            let s = sslf_reader::object_score(&r.composite, truth, &mask)?;
            let sb = sslf_reader::object_block_score(&r.composite, truth, &mask, b)?;
            text += &score_row(&format!(" {name}"), &s, &sb);
        }
    }
    text += &score_row("shadow", &c.shadow, &c.shadow_blocks);
    writeln!(
        text,
        "(object: its interior pixels; shadow: pixels off the object whose truth differs from the plate by > {:.0} %; {b}×{b}: the means of blocks of {b} × {b} pixels, where the truth's noise is a fifth)\n\
         the rest of the plate: {} pixels, {} unchanged to the bit; the composite changes them by {:.2} % of the plate on average, {:.2} % at most (the truth by {:.2} % on average, up to {:.0} %); it is off the truth there by {:.2} % on average",
        100.0 * sslf_reader::composite::SHADOW_CHANGE,
        c.rest,
        c.rest_unchanged,
        100.0 * c.rest_mean_change,
        100.0 * c.rest_max_change,
        100.0 * c.rest_truth_change,
        100.0 * sslf_reader::composite::SHADOW_CHANGE,
        100.0 * c.rest_mean_error,
    )?;
    if let Some(n) = noise_rms {
        writeln!(
            text,
            "the truth's own noise (its sidecar's noise_rms {n:.4} a pixel): a rel RMSE of {:.3} over the object from it alone, a fifth of that over {b}×{b} blocks (over the shadow the composite carries the plate's noise, the truth's from the same random streams, and most of it cancels)",
            n / c.object.mean_truth,
        )?;
    }
    Ok(text)
}

/// One line of a score table: the region's name, its pixels, the truth's mean, the bias of
/// ours, the per-pixel relative RMSE and that over blocks (`blocks`).
pub fn score_row(
    name: &str,
    s: &sslf_reader::ObjectScore,
    blocks: &sslf_reader::ObjectScore,
) -> String {
    format!(
        "{name:<12} {:>8} {:>14.4} {:>+14.3} {:>10.3} {:>14.3}\n",
        s.pixels, s.mean_truth, s.bias, s.rel_rmse, blocks.rel_rmse
    )
}

/// An object's kind of material in a word, for the score table.
fn material_kind(s: &sslf_model::brdf::Surface) -> &'static str {
    match (s.mirror, s.glossy) {
        (Some(_), _) => "mirror",
        (None, Some(_)) => "glossy",
        (None, None) => "diffuse",
    }
}

/// An object's material in words, for the report.
fn material_text(s: &sslf_model::brdf::Surface) -> String {
    let v = |c: glam::Vec3| format!("[{:.2}, {:.2}, {:.2}]", c.x, c.y, c.z);
    match (s.mirror, s.glossy) {
        (Some(r), _) => format!("a perfect mirror of reflectance {}", v(r)),
        (None, Some(g)) => format!(
            "albedo {} under a GGX lobe of roughness {:.2} and F₀ {}",
            v(s.albedo),
            g.alpha().sqrt(),
            v(g.f0())
        ),
        (None, None) => format!("Lambertian, albedo {}", v(s.albedo)),
    }
}

/// The per-pixel noise of the truth image at `truth` that the simulator's sidecar beside it
/// records (`noise_rms`); `None` without one (a photograph, or a truth from elsewhere).
pub(crate) fn truth_noise(truth: &Path) -> Option<f32> {
    let sidecar = sslf_io::sidecar::Sidecar::read(&truth.parent()?.join("sidecar.json")).ok()?;
    let file = truth.file_name()?.to_str()?;
    sidecar
        .images
        .iter()
        .find(|i| i.file == file)
        .map(|i| i.noise_rms)
}

/// Reads the HDR image at `path` (the view's `what`: its plate or truth), of the view's size.
pub(crate) fn read_view_image(
    path: &Path,
    what: &str,
    view: &SceneObjectView,
) -> anyhow::Result<sslf_model::HdrImage> {
    let img = sslf_io::hdr::read_hdr_image(path)
        .with_context(|| format!("cannot read the {what} {}", path.display()))?;
    anyhow::ensure!(
        (img.width, img.height) == (view.view.width, view.view.height),
        "the {what} {} is {}×{}; the object view {:?} is {}×{}",
        path.display(),
        img.width,
        img.height,
        view.name,
        view.view.width,
        view.view.height
    );
    Ok(img)
}

/// Parses `X,Y,Z` (three finite numbers, commas between) into a point.
pub(crate) fn parse_point(s: &str) -> Result<[f32; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("{s:?}: want X,Y,Z (three numbers, commas between)"));
    }
    let mut p = [0.0f32; 3];
    for (v, t) in p.iter_mut().zip(&parts) {
        *v = t
            .parse::<f32>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{s:?}: {t:?} is not a finite number"))?;
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::parse_point;

    #[test]
    fn points_parse_as_documented() {
        assert_eq!(parse_point("1,1,1"), Ok([1.0, 1.0, 1.0]));
        assert_eq!(parse_point("-0.5, 2,3e-1"), Ok([-0.5, 2.0, 0.3]));
        assert!(parse_point("1,1").is_err());
        assert!(parse_point("1,nan,1").is_err());
        assert!(parse_point("1,x,1").is_err());
    }
}
