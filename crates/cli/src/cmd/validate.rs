//! `sslf validate`.

use std::path::Path;

use anyhow::Context;
use sslf_container::Container;

/// Validates `file` and prints a one-line summary.
pub fn run(file: &Path) -> anyhow::Result<()> {
    let c = Container::open(file)
        .with_context(|| format!("{} is not a valid .sslf file", file.display()))?;
    let r = c
        .validate()
        .with_context(|| format!("{} is damaged", file.display()))?;
    super::emit(&format!(
        "{}: valid (format {}.{}, {} sections, {} chunks, {} bytes checked{})\n",
        file.display(),
        c.header().major,
        c.header().minor,
        r.sections,
        r.chunks,
        r.bytes_checked,
        if r.unknown_sections.is_empty() {
            String::new()
        } else {
            format!(", skipped unknown: {}", r.unknown_sections.join(", "))
        }
    ))
}
