use std::io::Write;
use std::path::Path;

use crate::input::read_input;
use crate::limits::Cap;
use crate::{IoError, Limits, Result};

/// Writes a file atomically and durably, as the container's writer does (format-spec
/// container.md §8): `write` fills a temporary file created in the destination's folder,
/// which is flushed to disk, given the usual mode of a new file (0644 under umask 022, not the
/// temporary's 0600), renamed over `path`, and the folder flushed. On any error the temporary
/// file is removed and `path` is left as it was.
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
    let file = tmp.as_file_mut();
    file.flush().map_err(|e| IoError::file(path, e))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        file.set_permissions(std::fs::Permissions::from_mode(0o644))
            .map_err(|e| IoError::file(path, e))?;
    }
    file.sync_all().map_err(|e| IoError::file(path, e))?;
    tmp.persist(path)
        .map_err(|e| IoError::file(path, e.error))?;
    // Make the rename itself durable.
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A file written atomically gets a new file's usual mode, not the temporary's 0600
    /// (a render's PNG other users could not open), and no temporary file stays.
    #[cfg(unix)]
    #[test]
    fn atomic_files_get_the_usual_mode_and_leave_nothing_behind() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.json");
        write_json_atomic(&p, &[1, 2, 3]).unwrap();
        let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o644);
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().flatten().collect();
        assert_eq!(names.len(), 1);
    }
}
