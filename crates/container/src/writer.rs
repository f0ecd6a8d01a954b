//! Writing a container in one pass: sections stream out in order, the table and footer go last,
//! and a file appears under its name only once complete (temporary file, fsync, rename).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use bytemuck::Pod;

use crate::bytes::{Encoder, crc32};
use crate::chunk::ChunkEntry;
use crate::codec;
use crate::error::{ContainerError, Result};
use crate::header::{ALIGN, Footer, HEADER_LEN, Header, MAJOR, MINOR};
use crate::section::{Codec, DType, Filter, Kind, SectionEntry};

/// How the writer stores what it is given. The same options and input give the same bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct WriteOptions {
    /// zstd level for compressed sections (1–22; 3 is zstd's default).
    pub zstd_level: i32,
    /// Byte-shuffle multi-byte scalars before zstd.
    pub shuffle: bool,
    /// Store radiance (probe pixels, table samples) as half floats where every value fits.
    pub half_radiance: bool,
    /// Target decoded size of one chunk in bytes for chunked sections without natural breaks.
    pub chunk_bytes: usize,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            zstd_level: 3,
            shuffle: true,
            half_radiance: false,
            chunk_bytes: 1 << 20,
        }
    }
}

/// How one section is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Storage {
    /// Uncompressed and aligned, readable zero-copy from the map.
    Raw,
    /// One zstd frame.
    Zstd,
}

/// A writer counting the bytes it has passed on.
struct Counted<W: Write> {
    inner: W,
    pos: u64,
}

impl<W: Write> Counted<W> {
    fn put(&mut self, b: &[u8]) -> std::io::Result<()> {
        self.inner.write_all(b)?;
        self.pos += b.len() as u64;
        Ok(())
    }

    fn pad_to_align(&mut self) -> std::io::Result<()> {
        let pad = (ALIGN - self.pos % ALIGN) % ALIGN;
        self.put(&[0u8; ALIGN as usize][..pad as usize])
    }
}

/// Streams sections into any byte sink. For files use [`FileWriter`], which adds atomicity.
pub struct ContainerWriter<W: Write> {
    out: Counted<W>,
    entries: Vec<SectionEntry>,
    options: WriteOptions,
    io_path: PathBuf,
}

/// Number of scalars in `data` for element type `dtype`, when `T` is a whole number of scalars.
fn scalar_count<T: Pod>(kind: Kind, dtype: DType, data: &[T]) -> Result<usize> {
    let t = std::mem::size_of::<T>() as u64;
    if t == 0 || t % dtype.size() != 0 {
        return Err(ContainerError::InvalidInput(format!(
            "{}: {t}-byte values are not whole {} scalars",
            kind.name(),
            dtype.name()
        )));
    }
    Ok(data.len() * (t / dtype.size()) as usize)
}

fn check_shape(kind: Kind, dtype: DType, components: u8, scalars: usize) -> Result<u64> {
    if components == 0 || scalars % components as usize != 0 {
        return Err(ContainerError::InvalidInput(format!(
            "{}: {scalars} scalars do not make whole rows of {components}",
            kind.name()
        )));
    }
    if let Some(info) = kind.info()
        && (!info.dtypes.contains(&dtype) || info.components != components)
    {
        return Err(ContainerError::InvalidInput(format!(
            "{}: stored as {} × {components}, the spec wants {:?} × {}",
            kind.name(),
            dtype.name(),
            info.dtypes,
            info.components
        )));
    }
    Ok((scalars / components as usize) as u64)
}

impl<W: Write> ContainerWriter<W> {
    /// Starts a container on `sink`; `io_path` only names the sink in I/O errors.
    pub fn new(sink: W, options: WriteOptions, io_path: impl Into<PathBuf>) -> Result<Self> {
        let mut w = ContainerWriter {
            out: Counted {
                inner: sink,
                pos: 0,
            },
            entries: Vec::new(),
            options,
            io_path: io_path.into(),
        };
        let header = Header {
            major: MAJOR,
            minor: MINOR,
        }
        .encode();
        w.put(&header)?;
        debug_assert_eq!(w.out.pos, HEADER_LEN);
        Ok(w)
    }

    /// The options in force.
    pub fn options(&self) -> &WriteOptions {
        &self.options
    }

    fn put(&mut self, b: &[u8]) -> Result<()> {
        self.out
            .put(b)
            .map_err(|e| ContainerError::io(&self.io_path, e))
    }

    fn align(&mut self) -> Result<()> {
        self.out
            .pad_to_align()
            .map_err(|e| ContainerError::io(&self.io_path, e))
    }

    fn check_new_kind(&self, kind: Kind) -> Result<()> {
        if self.entries.iter().any(|e| e.kind == kind) {
            return Err(ContainerError::InvalidInput(format!(
                "section {} written twice",
                kind.name()
            )));
        }
        Ok(())
    }

    fn filter_for(&self, dtype: DType) -> Filter {
        if self.options.shuffle && dtype.size() > 1 {
            Filter::Shuffle
        } else {
            Filter::None
        }
    }

    fn encode_block(&self, bytes: &[u8], dtype: DType, filter: Filter) -> Result<Vec<u8>> {
        let filtered;
        let input = match filter {
            Filter::Shuffle => {
                filtered = codec::shuffle(bytes, dtype.size() as usize);
                &filtered[..]
            }
            Filter::None => bytes,
        };
        codec::compress(input, self.options.zstd_level)
    }

    /// Writes one whole section of scalars `data` (rows of `components`).
    pub fn write_section<T: Pod>(
        &mut self,
        kind: Kind,
        dtype: DType,
        components: u8,
        data: &[T],
        storage: Storage,
    ) -> Result<()> {
        self.check_new_kind(kind)?;
        let rows = check_shape(kind, dtype, components, scalar_count(kind, dtype, data)?)?;
        let bytes: &[u8] = bytemuck::cast_slice(data);
        let (codec, filter, stored) = match storage {
            Storage::Raw => (Codec::Raw, Filter::None, None),
            Storage::Zstd => {
                let f = self.filter_for(dtype);
                (Codec::Zstd, f, Some(self.encode_block(bytes, dtype, f)?))
            }
        };
        let stored = stored.as_deref().unwrap_or(bytes);
        self.align()?;
        let entry = SectionEntry {
            kind,
            dtype: dtype as u8,
            components,
            codec: codec as u8,
            filter: filter as u8,
            rows,
            offset: self.out.pos,
            stored_len: stored.len() as u64,
            decoded_len: bytes.len() as u64,
            crc: crc32(stored),
            chunk_count: 0,
            index_crc: 0,
        };
        self.put(stored)?;
        self.entries.push(entry);
        Ok(())
    }

    /// Writes a float section as half floats when `half` is asked and every value fits f16's
    /// finite range; otherwise as f32. Returns the type used.
    pub fn write_float_section<T: Pod>(
        &mut self,
        kind: Kind,
        components: u8,
        data: &[T],
        half: bool,
        storage: Storage,
    ) -> Result<DType> {
        let data: &[f32] = bytemuck::try_cast_slice(data).map_err(|_| {
            ContainerError::InvalidInput(format!("{}: not f32 values", kind.name()))
        })?;
        if half && fits_f16(data) {
            let h: Vec<u16> = data
                .iter()
                .map(|&v| half::f16::from_f32(v).to_bits())
                .collect();
            self.write_section(kind, DType::F16, components, &h, storage)?;
            Ok(DType::F16)
        } else {
            self.write_section(kind, DType::F32, components, data, storage)?;
            Ok(DType::F32)
        }
    }

    /// Starts a chunked section; push chunks of whole rows to it, then finish it.
    pub fn begin_chunked(
        &mut self,
        kind: Kind,
        dtype: DType,
        components: u8,
    ) -> Result<ChunkedSection<'_, W>> {
        self.check_new_kind(kind)?;
        check_shape(kind, dtype, components, 0)?;
        self.align()?;
        let filter = self.filter_for(dtype);
        Ok(ChunkedSection {
            offset: self.out.pos,
            writer: self,
            kind,
            dtype,
            components,
            filter,
            chunks: Vec::new(),
            rows: 0,
            crc: crc32fast::Hasher::new(),
        })
    }

    /// Writes a whole chunked section, cutting chunks after the rows listed in `breaks` (row
    /// indices where a new chunk may start, ascending) so that each chunk is about
    /// `chunk_bytes` decoded; a chunk never spans a break it could have stopped at once full.
    pub fn write_chunked<T: Pod>(
        &mut self,
        kind: Kind,
        dtype: DType,
        components: u8,
        data: &[T],
        breaks: &[u64],
    ) -> Result<()> {
        let rows = check_shape(kind, dtype, components, scalar_count(kind, dtype, data)?)?;
        // Work on bytes so that `T` may be a scalar or a whole row.
        let data: &[u8] = bytemuck::cast_slice(data);
        let row_bytes = u64::from(components) * dtype.size();
        let row_scalars = row_bytes as usize;
        let target_rows = (self.options.chunk_bytes as u64 / row_bytes.max(1)).max(1);
        let mut s = self.begin_chunked(kind, dtype, components)?;
        let mut cut_points: Vec<u64> = breaks
            .iter()
            .copied()
            .filter(|&b| b > 0 && b < rows)
            .collect();
        cut_points.sort_unstable();
        cut_points.dedup();
        cut_points.push(rows);
        let (mut start, mut prev) = (0u64, 0u64);
        for &b in &cut_points {
            // Close the chunk at the previous break before it grows past the target…
            if b - start > target_rows && prev > start {
                s.push_bytes(&data[start as usize * row_scalars..prev as usize * row_scalars])?;
                start = prev;
            }
            // …and split a single span longer than the target evenly.
            while b - start > target_rows {
                let end = start + target_rows;
                s.push_bytes(&data[start as usize * row_scalars..end as usize * row_scalars])?;
                start = end;
            }
            prev = b;
        }
        if rows > start {
            s.push_bytes(&data[start as usize * row_scalars..])?;
        }
        s.finish().map(|_| ())
    }

    /// Writes the section table and footer and returns the sink.
    pub fn finish(mut self) -> Result<W> {
        self.align()?;
        let table_offset = self.out.pos;
        let mut e = Encoder::default();
        for entry in &self.entries {
            entry.encode(&mut e);
        }
        let table = e.buf;
        self.put(&table)?;
        let footer = Footer {
            table_offset,
            section_count: self.entries.len() as u32,
            table_crc: crc32(&table),
            major: MAJOR,
            minor: MINOR,
            file_len: self.out.pos + crate::header::FOOTER_LEN,
        }
        .encode();
        self.put(&footer)?;
        self.out
            .inner
            .flush()
            .map_err(|e| ContainerError::io(&self.io_path, e))?;
        Ok(self.out.inner)
    }
}

/// True when every value is finite and within f16's finite range (|v| ≤ 65504).
pub fn fits_f16(data: &[f32]) -> bool {
    data.iter()
        .all(|v| v.is_finite() && v.abs() <= f32::from(half::f16::MAX))
}

/// A chunked section being written; see [`ContainerWriter::begin_chunked`].
pub struct ChunkedSection<'a, W: Write> {
    writer: &'a mut ContainerWriter<W>,
    kind: Kind,
    dtype: DType,
    components: u8,
    filter: Filter,
    offset: u64,
    chunks: Vec<ChunkEntry>,
    rows: u64,
    crc: crc32fast::Hasher,
}

impl<'a, W: Write> ChunkedSection<'a, W> {
    /// Compresses and writes one chunk of whole rows (`data` holds rows × components scalars).
    pub fn push<T: Pod>(&mut self, data: &[T]) -> Result<()> {
        let scalars = scalar_count(self.kind, self.dtype, data)?;
        check_shape(self.kind, self.dtype, self.components, scalars)?;
        self.push_bytes(bytemuck::cast_slice(data))
    }

    /// Writes one chunk given as the bytes of whole rows.
    pub(crate) fn push_bytes(&mut self, bytes: &[u8]) -> Result<()> {
        let row_bytes = u64::from(self.components) * self.dtype.size();
        let rows = bytes.len() as u64 / row_bytes;
        if rows == 0 {
            return Ok(());
        }
        let rows32 = u32::try_from(rows)
            .map_err(|_| ContainerError::InvalidInput("chunk of over 2³² rows".into()))?;
        let stored = self.writer.encode_block(bytes, self.dtype, self.filter)?;
        let stored_len = u32::try_from(stored.len())
            .map_err(|_| ContainerError::InvalidInput("chunk over 4 GiB".into()))?;
        self.chunks.push(ChunkEntry {
            first_row: self.rows,
            rows: rows32,
            crc: crc32(&stored),
            offset: self.writer.out.pos - self.offset,
            stored_len,
        });
        self.crc.update(&stored);
        self.writer.put(&stored)?;
        self.rows += rows;
        Ok(())
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Writes the chunk index and records the section; gives the writer back.
    pub fn finish(mut self) -> Result<&'a mut ContainerWriter<W>> {
        let mut e = Encoder::default();
        for c in &self.chunks {
            c.encode(&mut e);
        }
        let index = e.buf;
        self.crc.update(&index);
        self.writer.put(&index)?;
        let stored_len = self.writer.out.pos - self.offset;
        let row_bytes = u64::from(self.components) * self.dtype.size();
        self.writer.entries.push(SectionEntry {
            kind: self.kind,
            dtype: self.dtype as u8,
            components: self.components,
            codec: Codec::ChunkedZstd as u8,
            filter: self.filter as u8,
            rows: self.rows,
            offset: self.offset,
            stored_len,
            decoded_len: self.rows * row_bytes,
            crc: self.crc.clone().finalize(),
            chunk_count: self.chunks.len() as u32,
            index_crc: crc32(&index),
        });
        Ok(self.writer)
    }
}

/// A container written to a temporary file beside `path` and renamed over it on
/// [`FileWriter::commit`]: a crash or an error never leaves a partial file under the name.
pub struct FileWriter {
    inner: ContainerWriter<BufWriter<File>>,
    temp: tempfile::TempPath,
    target: PathBuf,
}

impl FileWriter {
    /// Starts writing the container that will appear at `path`.
    pub fn create(path: impl AsRef<Path>, options: WriteOptions) -> Result<FileWriter> {
        let target = path.as_ref().to_path_buf();
        let (file, temp) = partial_file(&target)?.into_parts();
        let inner = ContainerWriter::new(BufWriter::new(file), options, &target)?;
        Ok(FileWriter {
            inner,
            temp,
            target,
        })
    }

    /// Checks, before any work, that [`FileWriter::create`] at `path` would succeed: `path`
    /// is not a folder, its folder exists and takes a new file (the temporary file `create`
    /// would write, made and removed at once). A long conversion calls this first, so that a
    /// bad output path fails at the start rather than at the end.
    pub fn check_target(path: impl AsRef<Path>) -> Result<()> {
        let target = path.as_ref();
        if target.is_dir() {
            return Err(ContainerError::io(
                target,
                std::io::Error::new(std::io::ErrorKind::IsADirectory, "is a folder"),
            ));
        }
        let dir = target_dir(target);
        if !dir.is_dir() {
            return Err(ContainerError::io(
                target,
                std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    format!("its folder {} does not exist", dir.display()),
                ),
            ));
        }
        partial_file(target).map(drop)
    }

    /// The streaming writer, to add sections.
    pub fn sections(&mut self) -> &mut ContainerWriter<BufWriter<File>> {
        &mut self.inner
    }

    /// Finishes the file, flushes it to disk and renames it into place.
    pub fn commit(self) -> Result<()> {
        let target = self.target;
        let buf = self.inner.finish()?;
        let file = buf
            .into_inner()
            .map_err(|e| ContainerError::io(&target, e.into_error()))?;
        // Temporary files are created private (0600); the finished file gets the usual mode of
        // a new file (0644 under the common umask 022), not the temporary's.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            file.set_permissions(std::fs::Permissions::from_mode(0o644))
                .map_err(|e| ContainerError::io(&target, e))?;
        }
        file.sync_all()
            .map_err(|e| ContainerError::io(&target, e))?;
        drop(file);
        self.temp
            .persist(&target)
            .map_err(|e| ContainerError::io(&target, e.error))?;
        // Make the rename itself durable.
        if let Some(dir) = target.parent().filter(|d| !d.as_os_str().is_empty())
            && let Ok(d) = File::open(dir)
        {
            let _ = d.sync_all();
        }
        Ok(())
    }
}

/// The folder a file at `target` is written in (`.` for a bare name).
fn target_dir(target: &Path) -> PathBuf {
    match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Names of the temporary files [`FileWriter`] writes: this prefix, the writing process's id,
/// a dash and a random suffix (spec §8).
pub const PARTIAL_PREFIX: &str = ".sslf-partial-";

/// How old a temporary file of a writer whose process cannot be asked about must be before
/// [`remove_stale_partials`] takes it for a killed run's (a conversion of hours finishes well
/// within it).
pub const STALE_PARTIAL_AGE: std::time::Duration = std::time::Duration::from_secs(24 * 3600);

/// A new temporary file beside `target`, removed when dropped: where [`FileWriter`] writes
/// before it renames into place. Stale ones of killed runs in the same folder are removed
/// first ([`remove_stale_partials`]).
fn partial_file(target: &Path) -> Result<tempfile::NamedTempFile> {
    let dir = target_dir(target);
    remove_stale_partials(&dir);
    tempfile::Builder::new()
        .prefix(&format!("{PARTIAL_PREFIX}{}-", std::process::id()))
        .tempfile_in(&dir)
        .map_err(|e| ContainerError::io(&dir, e))
}

/// Removes from `dir` the temporary files of writers that were killed (`kill -9`, a power
/// cut: the file is never renamed and nothing removes it): those whose process id is not a
/// running process (where the system can tell: Linux's `/proc`), else those older than
/// [`STALE_PARTIAL_AGE`]. A file of this process or of a live one is left alone. Returns the
/// paths removed; a file that cannot be removed is left, silently (it is only clutter).
pub fn remove_stale_partials(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let proc = Path::new("/proc/self");
    let can_ask = proc.exists();
    let mut removed = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(PARTIAL_PREFIX)) else {
            continue;
        };
        let pid: Option<u32> = rest.split('-').next().and_then(|p| p.parse().ok());
        let stale = match pid {
            Some(p) if p == std::process::id() => false,
            Some(p) if can_ask => !Path::new("/proc").join(p.to_string()).exists(),
            _ => entry
                .metadata()
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok())
                .is_some_and(|age| age > STALE_PARTIAL_AGE),
        };
        let path = entry.path();
        if stale && path.is_file() && std::fs::remove_file(&path).is_ok() {
            removed.push(path);
        }
    }
    removed
}
