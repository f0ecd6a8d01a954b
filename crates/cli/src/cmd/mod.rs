//! One module per subcommand.

pub mod check;
pub mod convert;
pub mod export;
pub mod info;
pub mod pipeline;
pub mod render;
pub mod simulate;
pub mod tradeoffs;
pub mod validate;

/// Writes `text` to standard output; a closed pipe (`sslf info f | head`) ends quietly.
pub fn emit(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}

/// A progress bar on standard error when it is a terminal, hidden otherwise (logs and pipes
/// stay clean). Callers set its prefix, length and position from their library's progress
/// callback.
pub fn progress_bar() -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{prefix:>10} [{bar:40}] {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}

/// Samples per pixel of `render` and `check` without `--spp` (and of an object view whose
/// scene file gives none).
pub const DEFAULT_SPP: u32 = 4;

/// Options shared by the commands that render from a container.
#[derive(Clone, Debug, clap::Args)]
pub struct RenderOptions {
    /// Samples per pixel [default: 4; an object view (`render --scene`): the view's own spp
    /// in the scene file, else 4].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: Option<u32>,
    /// Samples per pixel for a pixel across the edge of a lamp (its first samples found both
    /// the light and something else): rendered again with this many, so that a light far
    /// brighter than the room takes its true share; a pixel across only an opening's edge
    /// gets a quarter as many [at most --spp turns it off].
    #[arg(long, default_value_t = sslf_reader::panorama::DEFAULT_EDGE_SPP)]
    pub edge_spp: u32,
    /// Seed of the random streams (same seed, same bytes).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Probes blended per ray (Eq. 6's k) [default: the container's reconstruction.idw_k,
    /// else 3].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub k: Option<u32>,
    /// Maximum probe distance d of Eq. 6, scene units [default: the container's
    /// reconstruction.idw_max_distance, else 1.5].
    #[arg(long, allow_negative_numbers = true)]
    pub max_distance: Option<f32>,
    /// Read what can be read of a damaged container: probe images that fail their checksum or
    /// do not decode are left out of every estimate and listed, instead of failing the command
    /// (the value rules of the file's small sections still hold or it is refused).
    #[arg(long)]
    pub best_effort: bool,
}

/// The report line of a best-effort read: which probes were left out and why (empty when
/// none was).
pub fn skipped_probes(unreadable: &[(usize, String)]) -> String {
    if unreadable.is_empty() {
        return String::new();
    }
    let mut s = format!(
        "best effort: {} damaged probe image(s) left out\n",
        unreadable.len()
    );
    for (i, cause) in unreadable {
        s += &format!("  probe {i}: {cause}\n");
    }
    s
}

/// Eq. 6's k and d for one container: the command line's, else the container's, else the
/// reader's defaults, with a line saying which.
#[derive(Clone, Debug)]
pub struct Resolved {
    /// The reader's settings.
    pub settings: sslf_reader::ResolveSettings,
    /// Where each came from, for the report ("k = 4 (container), d = 2 (--max-distance; the
    /// container says 1.5)").
    pub note: String,
}

// The reader's k and d when neither the command line nor the container gives one.
use sslf_reader::query::{DEFAULT_K, DEFAULT_MAX_DISTANCE};

impl RenderOptions {
    /// The reconstruction settings for the light field `lf`: flags override its metadata
    /// (`reconstruction`, container.md §7), which overrides the reader's defaults.
    pub fn resolve(&self, lf: &sslf_field::LightField) -> anyhow::Result<Resolved> {
        let stored = lf.metadata()?.reconstruction;
        if let Some(d) = self.max_distance {
            anyhow::ensure!(
                d.is_finite() && d > 0.0,
                "--max-distance {d}: must be a finite number > 0"
            );
        }
        fn pick<T: Copy + std::fmt::Display + PartialEq>(
            name: &str,
            flag: Option<T>,
            stored: Option<T>,
            default: T,
        ) -> (T, String) {
            match (flag, stored) {
                (Some(f), Some(s)) if f != s => {
                    (f, format!("{name} = {f} (--flag; the container says {s})"))
                }
                (Some(f), _) => (f, format!("{name} = {f} (command line)")),
                (None, Some(s)) => (s, format!("{name} = {s} (container)")),
                (None, None) => (default, format!("{name} = {default} (reader default)")),
            }
        }
        let (k, nk) = pick("k", self.k, stored.idw_k, DEFAULT_K);
        let (d, nd) = pick(
            "d",
            self.max_distance,
            stored.idw_max_distance,
            DEFAULT_MAX_DISTANCE,
        );
        Ok(Resolved {
            settings: sslf_reader::ResolveSettings::new(k as usize, d),
            note: format!(
                "{}, {}",
                nk.replace("--flag", "--k"),
                nd.replace("--flag", "--max-distance")
            ),
        })
    }
}

/// A reader progress callback that drives `bar` (messages are printed above it).
pub fn reader_progress(
    bar: &indicatif::ProgressBar,
) -> impl Fn(sslf_reader::Progress<'_>) + Sync + '_ {
    move |p| match p {
        sslf_reader::Progress::Message(m) => say(bar, m),
        sslf_reader::Progress::Step { what, done, total } => {
            bar.set_prefix(what.to_string());
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        }
    }
}

/// Prints a progress message above `bar`, or on standard error when the bar is hidden.
pub fn say(bar: &indicatif::ProgressBar, message: &str) {
    let m = message.trim_end();
    if bar.is_hidden() {
        eprintln!("{m}");
    } else {
        bar.println(m);
    }
}
