use std::io::Write;
use std::path::Path;

use crate::input::read_input;
use crate::limits::Cap;
use crate::{IoError, Limits, Result};

/// Writes a file atomically: `write` fills a temporary file created in the destination's
/// folder, which is then renamed over `path`. On any error the temporary file is removed and
/// `path` is left as it was.
pub fn write_atomic<F>(path: &Path, write: F) -> Result<()>
where
    F: FnOnce(&Path, &mut std::fs::File) -> Result<()>,
{
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::Builder::new()
        .prefix(".sslf-tmp-")
        .tempfile_in(dir)
        .map_err(|e| IoError::file(path, e))?;
    let tmp_path = tmp.path().to_path_buf();
    write(&tmp_path, tmp.as_file_mut())?;
    tmp.as_file_mut()
        .flush()
        .map_err(|e| IoError::file(path, e))?;
    tmp.persist(path)
        .map_err(|e| IoError::file(path, e.error))?;
    Ok(())
}

/// Serializes `value` as pretty-printed JSON (with a trailing newline) and writes it
/// atomically to `path`.
pub fn write_json_atomic<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let mut text = serde_json::to_string_pretty(value).map_err(|source| IoError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    text.push('\n');
    write_atomic(path, |_, f| {
        f.write_all(text.as_bytes())
            .map_err(|e| IoError::file(path, e))
    })
}

/// Reads and deserializes a JSON file of at most [`Limits::max_text_bytes`].
pub(crate) fn read_json<T: serde::de::DeserializeOwned>(path: &Path, limits: &Limits) -> Result<T> {
    let data = read_input(path, limits, Cap::TextBytes)?;
    serde_json::from_slice(&data).map_err(|source| IoError::Json {
        path: path.to_path_buf(),
        source,
    })
}
