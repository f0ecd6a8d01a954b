//! One module per subcommand.

pub mod check;
pub mod convert;
pub mod info;
pub mod pipeline;
pub mod render;
pub mod simulate;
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

/// Options shared by the commands that render from a container.
#[derive(Clone, Debug, clap::Args)]
pub struct RenderOptions {
    /// Samples per pixel.
    #[arg(long, default_value_t = 4)]
    pub spp: u32,
    /// Seed of the random streams (same seed, same bytes).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Probes blended per ray (Eq. 6).
    #[arg(long, default_value_t = 3)]
    pub k: usize,
    /// Maximum probe distance d of Eq. 6, scene units.
    #[arg(long, default_value_t = 1.5)]
    pub max_distance: f32,
}

impl RenderOptions {
    /// The reader's ray-resolution settings for these options.
    pub fn resolve(&self) -> sslf_reader::ResolveSettings {
        sslf_reader::ResolveSettings::new(self.k, self.max_distance)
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
