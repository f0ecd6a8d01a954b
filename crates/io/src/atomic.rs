use std::io::Write;
use std::path::Path;

use crate::{IoError, Result};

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

/// Reads and deserializes a JSON file.
pub(crate) fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::file(path, e))?;
    serde_json::from_str(&text).map_err(|source| IoError::Json {
        path: path.to_path_buf(),
        source,
    })
}
