//! `sslf`: the scene surface light field toolkit's command line. It only wires the library
//! crates together; every piece of logic lives in them.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cmd;

/// Scene surface light fields: capture, convert, inspect, render, check.
///
/// A `.sslf` file holds a reconstructed scene mesh, per-vertex radiance tables for the light
/// sources found in it, and the HDR light probes with their kd-tree (Yu et al., Optical
/// Engineering 52(12), 2013). See format-spec/ for the bytes.
#[derive(Parser)]
#[command(name = "sslf", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print what a container holds: sections, sizes, compression ratios, counts, metadata.
    Info {
        /// The .sslf file.
        file: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Check every checksum, chunk and cross-reference; exit non-zero with a precise message on
    /// the first fault.
    Validate {
        /// The .sslf file.
        file: PathBuf,
    },
    /// Render a scene file's capture plan: ground-truth probes, held-out probes, brackets,
    /// light slabs, ILF planes and object views, each set with a sidecar.json.
    Simulate(cmd::simulate::SimulateArgs),
    /// Convert a capture into a `.sslf` container.
    Convert {
        /// What kind of capture.
        #[command(subcommand)]
        what: ConvertWhat,
    },
    /// Export a container to another format for other programs (a glTF scene for viewers).
    Export {
        /// Which format.
        #[command(subcommand)]
        what: ExportWhat,
    },
    /// Render from a container alone: a panorama at any point, or a virtual object of a scene
    /// file's object view (direct, indirect, both, composite), as EXR and tone-mapped PNG.
    Render(cmd::render::RenderArgs),
    /// Render a container at a reference probe set's positions and compare: relative RMSE of
    /// luminance, per-channel bias, error inside and outside light sources, the noise floor.
    Check(cmd::check::CheckArgs),
    /// Run the main job on the bundled sample: simulate its capture, convert it, validate the
    /// container, check it against held-out ground truth, render the virtual object, and write
    /// a report.
    Pipeline(cmd::pipeline::PipelineArgs),
    /// Show what accuracy costs in time: sweep one knob at a time from the defaults (the
    /// capture's probe count, placement, spp and size; the conversion's settings; the read's
    /// k, d, visibility, spp and distant-light map) on scenes with converged held-out references,
    /// and write tradeoffs.md (a table per knob: every stage's time, the container's size,
    /// peak memory, the held-out error in excess of the noise floor) with an SVG plot per knob
    /// and a Pareto plot per scene.
    Tradeoffs(cmd::tradeoffs::TradeoffsArgs),
}

#[derive(Subcommand)]
enum ConvertWhat {
    /// A sequence of HDR light probes (or exposure brackets) and a scene mesh, as described by
    /// a capture manifest (format-spec/manifest.md): the paper's whole pipeline.
    Probes(cmd::convert::ProbesArgs),
    /// An ILF plane (Unger's incident light field): a folder of HDR probes on a planar grid
    /// with its sidecar.json (format-spec/sidecar.md, kind `ilf-plane`) and the scene mesh;
    /// the plane is fitted to the probes' positions, then converted as a capture.
    Ilf(cmd::convert::SetArgs),
    /// A light slab (Levoy–Hanrahan): a folder of HDR images, one per camera of the uv plane
    /// looking through the st plane, with its sidecar.json (format-spec/sidecar.md, kind
    /// `light-slab`) and the scene mesh; each camera becomes a two-plane probe
    /// (format-spec/conventions.md §4, code 5), then converted as a capture.
    Slab(cmd::convert::SetArgs),
    /// lightpack's `.lif` light slabs (LIF 1.0, compression none; format-spec/lif.md) and
    /// the scene mesh: each slab's 8-bit samples decoded by `--radiance-scale` and
    /// `--gamma`, its cameras two-plane probes, then converted as a capture.
    Lif(cmd::convert::LifArgs),
}

#[derive(Subcommand)]
enum ExportWhat {
    /// A binary glTF (.glb): the scene mesh with its light sources as emissive materials,
    /// optional point lights, the probes as nodes, the metadata in extras.
    #[command(long_about = cmd::export::LONG_ABOUT)]
    Gltf(cmd::export::GltfArgs),
    /// An ILF plane: the container rendered by the reference reader at the probes of a
    /// planar grid, written as the folder `sslf convert ilf` reads (`p_<a>_<b>.exr` and a
    /// sidecar.json of kind `ilf-plane`), so that an export converts back.
    Ilf(cmd::export::IlfArgs),
    /// A light slab: the container rendered by the reference reader at the cameras of a
    /// slab (two-plane probes), written as the folder `sslf convert slab` reads
    /// (`uv_<a>_<b>.exr` and a sidecar.json of kind `light-slab`), so that an export converts
    /// back.
    Slab(cmd::export::SlabArgs),
    /// lightpack's `.lif` (LIF 1.0, compression none): the container rendered at a light
    /// slab's cameras as `export slab` does, quantized to 8 bits by `--radiance-scale` and
    /// `--gamma`, so that `sslf convert lif` reads it back.
    Lif(cmd::export::LifArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Info { file, json } => cmd::info::run(&file, json),
        Command::Validate { file } => cmd::validate::run(&file),
        Command::Simulate(args) => cmd::simulate::run(&args),
        Command::Convert {
            what: ConvertWhat::Probes(args),
        } => cmd::convert::run(&args),
        Command::Convert {
            what: ConvertWhat::Ilf(args),
        } => cmd::convert::run_set(cmd::convert::SetKind::Ilf, &args),
        Command::Convert {
            what: ConvertWhat::Slab(args),
        } => cmd::convert::run_set(cmd::convert::SetKind::Slab, &args),
        Command::Convert {
            what: ConvertWhat::Lif(args),
        } => cmd::convert::run_lif(&args),
        Command::Export {
            what: ExportWhat::Gltf(args),
        } => cmd::export::run(&args),
        Command::Export {
            what: ExportWhat::Ilf(args),
        } => cmd::export::run_ilf(&args),
        Command::Export {
            what: ExportWhat::Slab(args),
        } => cmd::export::run_slab(&args),
        Command::Export {
            what: ExportWhat::Lif(args),
        } => cmd::export::run_lif(&args),
        Command::Render(args) => cmd::render::run(&args),
        Command::Check(args) => cmd::check::run(&args).map(|_| ()),
        Command::Pipeline(args) => cmd::pipeline::run(&args),
        Command::Tradeoffs(args) => cmd::tradeoffs::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sslf: error: {}", error_chain(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes joined by ": ", leaving out a cause whose text the message before
/// it already ends with (library errors include their source in their own message).
fn error_chain(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.ends_with(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

#[cfg(test)]
mod tests {
    use anyhow::Context;

    #[test]
    fn an_error_that_prints_its_source_is_not_repeated() {
        let e = sslf_container::Container::open("/nonexistent/x.sslf")
            .context("cannot open /nonexistent/x.sslf")
            .unwrap_err();
        let text = super::error_chain(&e);
        assert_eq!(
            text.matches("No such file or directory").count(),
            1,
            "{text}"
        );
        assert!(
            text.starts_with("cannot open /nonexistent/x.sslf: /nonexistent/x.sslf: "),
            "{text}"
        );
    }
}
