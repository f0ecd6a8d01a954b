//! Opening and reading untrusted input files within [`Limits`].

use std::fs::File;
use std::io::Read;
use std::path::Path;

use crate::limits::Cap;
use crate::{IoError, Limits, Result};

/// Opens an input file for reading: it must be a regular file (not a device, a pipe or a
/// folder, which could be endless) of at most the `cap` limit. Returns the file and its
/// length; read it through [`Read::take`] of that length so a file growing meanwhile is
/// still bounded. The kind of file is checked before it is opened too, since opening a
/// named pipe blocks until something writes to it.
pub(crate) fn open_input(path: &Path, limits: &Limits, cap: Cap) -> Result<(File, u64)> {
    let kind = std::fs::metadata(path).map_err(|e| IoError::file(path, e))?;
    if !kind.is_file() {
        return Err(IoError::invalid(path, "not a regular file"));
    }
    let file = File::open(path).map_err(|e| IoError::file(path, e))?;
    let meta = file.metadata().map_err(|e| IoError::file(path, e))?;
    if !meta.is_file() {
        return Err(IoError::invalid(path, "not a regular file"));
    }
    let len = meta.len();
    limits.check(path, cap, "file size", len)?;
    Ok((file, len))
}

/// Reads a whole input file of at most the `cap` limit (see [`open_input`]), the bytes
/// charged to the allocation budget.
pub(crate) fn read_input(path: &Path, limits: &Limits, cap: Cap) -> Result<Vec<u8>> {
    let (file, len) = open_input(path, limits, cap)?;
    limits.check(path, Cap::AllocBytes, "file size", len)?;
    read_all(path, file, len)
}

/// Reads the `len` bytes of a file [`open_input`] opened (no more, should it have grown).
pub(crate) fn read_all(path: &Path, file: File, len: u64) -> Result<Vec<u8>> {
    let mut data = Vec::with_capacity(len as usize);
    file.take(len)
        .read_to_end(&mut data)
        .map_err(|e| IoError::file(path, e))?;
    Ok(data)
}

/// Runs a third-party decoder, turning a panic inside it (a bug it has on some malformed
/// input) into an error naming the file, so no input can take the process down.
pub(crate) fn guard<T>(path: &Path, what: &str, f: impl FnOnce() -> Result<T>) -> Result<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(panic) => {
            let msg = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(IoError::invalid(
                path,
                format!("{what} decoder failed on this file ({msg})"),
            ))
        }
    }
}

/// A byte reader over an input with a small buffer of its own, counting what it consumed:
/// the streaming decoders read through it so a file is never held whole.
pub(crate) struct ByteReader<R> {
    inner: R,
    buf: Box<[u8]>,
    pos: usize,
    end: usize,
    consumed: u64,
}

impl<R: Read> ByteReader<R> {
    pub(crate) fn new(inner: R) -> Self {
        Self {
            inner,
            buf: vec![0; 64 << 10].into_boxed_slice(),
            pos: 0,
            end: 0,
            consumed: 0,
        }
    }

    /// Bytes consumed so far.
    pub(crate) fn consumed(&self) -> u64 {
        self.consumed
    }

    fn refill(&mut self) -> std::io::Result<bool> {
        if self.pos < self.end {
            return Ok(true);
        }
        loop {
            match self.inner.read(&mut self.buf) {
                Ok(n) => {
                    self.pos = 0;
                    self.end = n;
                    return Ok(n > 0);
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
    }

    /// The next byte, without consuming it; `None` at the end.
    pub(crate) fn peek(&mut self) -> std::io::Result<Option<u8>> {
        Ok(if self.refill()? {
            Some(self.buf[self.pos])
        } else {
            None
        })
    }

    /// The next byte; `None` at the end.
    #[inline]
    pub(crate) fn byte(&mut self) -> std::io::Result<Option<u8>> {
        if self.pos < self.end {
            self.pos += 1;
            self.consumed += 1;
            return Ok(Some(self.buf[self.pos - 1]));
        }
        let b = self.peek()?;
        if b.is_some() {
            self.pos += 1;
            self.consumed += 1;
        }
        Ok(b)
    }

    /// Fills `out` entirely; `false` when the input ends first.
    pub(crate) fn exact(&mut self, out: &mut [u8]) -> std::io::Result<bool> {
        let mut done = 0;
        while done < out.len() {
            if !self.refill()? {
                return Ok(false);
            }
            let n = (self.end - self.pos).min(out.len() - done);
            out[done..done + n].copy_from_slice(&self.buf[self.pos..self.pos + n]);
            self.pos += n;
            self.consumed += n as u64;
            done += n;
        }
        Ok(true)
    }

    /// Reads one line into `line` (cleared first), without its `\n`; `false` at the end of
    /// the input. A line longer than `max` bytes is an `InvalidData` error, read no further.
    pub(crate) fn read_line(&mut self, line: &mut Vec<u8>, max: usize) -> std::io::Result<bool> {
        line.clear();
        loop {
            match self.byte()? {
                None => return Ok(!line.is_empty()),
                Some(b'\n') => return Ok(true),
                Some(_) if line.len() == max => {
                    return Err(std::io::Error::new(
                        std::io::ErrorKind::InvalidData,
                        format!("line longer than {max} bytes"),
                    ));
                }
                Some(b) => line.push(b),
            }
        }
    }
}

/// Reads a text input (a manifest, a `bundle.out`) of at most [`Limits::max_text_bytes`]: a
/// regular file, checked before it is read, never read whole past the limit.
pub fn read_text_file(path: &Path, limits: &Limits) -> Result<Vec<u8>> {
    read_input(path, limits, Cap::TextBytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_and_folders_are_not_inputs() {
        let dir = tempfile::tempdir().unwrap();
        let l = Limits::default();
        let e = open_input(dir.path(), &l, Cap::FileBytes).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        if Path::new("/dev/zero").exists() {
            let e = read_input(Path::new("/dev/zero"), &l, Cap::FileBytes).unwrap_err();
            assert!(e.to_string().contains("not a regular file"), "{e}");
        }
    }

    /// A named pipe is refused without being opened: opening one for reading blocks until a
    /// writer comes, so the old check after opening never ran (a FIFO input hung forever).
    #[test]
    fn a_named_pipe_is_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("in.exr");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if !made.is_ok_and(|s| s.success()) {
            eprintln!("no mkfifo here: skipped");
            return;
        }
        let (tx, rx) = std::sync::mpsc::channel();
        let path = fifo.clone();
        std::thread::spawn(move || {
            let r = open_input(&path, &Limits::default(), Cap::FileBytes).map(|_| ());
            let _ = tx.send(r.map_err(|e| e.to_string()));
        });
        match rx.recv_timeout(std::time::Duration::from_secs(10)) {
            Ok(r) => {
                let e = r.unwrap_err();
                assert!(e.contains("not a regular file"), "{e}");
            }
            Err(_) => {
                // Unblock the reader so the test process can end, then fail.
                let _ = std::fs::OpenOptions::new().write(true).open(&fifo);
                panic!("opening a named pipe blocked");
            }
        }
    }

    #[test]
    fn a_panicking_decoder_is_an_error() {
        let r: Result<()> = guard(Path::new("a.glb"), "glTF", || panic!("index out of range"));
        let e = r.unwrap_err().to_string();
        assert!(e.starts_with("a.glb: glTF decoder failed"), "{e}");
        assert!(e.contains("index out of range"), "{e}");
    }

    #[test]
    fn byte_reader_reads_lines_bytes_and_exact_runs() {
        let data: Vec<u8> = b"ab\ncd\n".iter().copied().chain(0..200u8).collect();
        let mut r = ByteReader::new(&data[..]);
        let mut line = Vec::new();
        assert!(r.read_line(&mut line, 10).unwrap());
        assert_eq!(line, b"ab");
        // "cd" is longer than 1 byte: both are consumed, the rest is left.
        assert!(r.read_line(&mut line, 1).is_err());
        assert_eq!(r.peek().unwrap(), Some(b'\n'));
        assert_eq!(r.byte().unwrap(), Some(b'\n'));
        let mut out = [0u8; 150];
        assert!(r.exact(&mut out).unwrap());
        assert_eq!(out[149], 149);
        assert_eq!(r.consumed(), 6 + 150);
        assert!(!r.exact(&mut out).unwrap());
        assert_eq!(r.byte().unwrap(), None);
    }
}
