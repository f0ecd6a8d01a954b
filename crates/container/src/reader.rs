//! Opening a container and reading its sections lazily, chunk by chunk.

use std::borrow::Cow;
use std::ops::Range;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

use bytemuck::Pod;

use crate::bytes::check_crc;
use crate::cache::ChunkCache;
use crate::chunk::{ChunkEntry, decode_index};
use crate::error::{ContainerError, Result};
use crate::header::{FOOTER_LEN, Footer, Header};
use crate::limits::Limits;
use crate::mapped::Mapped;
use crate::section::{Codec, DType, Kind, SectionEntry, decode_table};

mod decode;

use decode::ScalePass;

enum Backing {
    Mapped(Mapped),
    Owned(Vec<u8>),
}

impl Backing {
    fn bytes(&self) -> &[u8] {
        match self {
            Backing::Mapped(m) => m.bytes(),
            Backing::Owned(v) => v,
        }
    }
}

#[derive(Default)]
struct SectionState {
    verified: AtomicBool,
    index: OnceLock<Arc<Vec<ChunkEntry>>>,
}

/// Counters of the work a container has done, to check that reads stay lazy.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReadStats {
    /// Chunks (or whole compressed sections) decompressed so far.
    pub chunks_decoded: u64,
    /// Bytes those chunks decoded to.
    pub bytes_decoded: u64,
    /// Reads answered from the chunk cache.
    pub cache_hits: u64,
}

/// An open `.sslf` file: header, footer and section table decoded, everything else on demand.
///
/// It is `Send + Sync`: threads may read sections concurrently; decoded chunks are shared through
/// a bounded cache.
pub struct Container {
    backing: Backing,
    header: Header,
    entries: Vec<SectionEntry>,
    limits: Limits,
    state: Vec<SectionState>,
    cache: Mutex<ChunkCache>,
    chunks_decoded: AtomicU64,
    bytes_decoded: AtomicU64,
    cache_hits: AtomicU64,
}

impl std::fmt::Debug for Container {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Container")
            .field("header", &self.header)
            .field("sections", &self.entries.len())
            .field("len", &self.backing.bytes().len())
            .finish()
    }
}

impl Container {
    /// Maps `path` and decodes its header, footer and section table; nothing else is read, so the
    /// cost does not grow with the file's size.
    ///
    /// The file must not be modified while it is open (writers in this crate never modify a file
    /// in place; they replace it).
    pub fn open(path: impl AsRef<Path>) -> Result<Container> {
        Self::open_with(path, Limits::default())
    }

    /// [`Container::open`] with explicit memory limits.
    pub fn open_with(path: impl AsRef<Path>, limits: Limits) -> Result<Container> {
        let path = path.as_ref();
        let file = std::fs::File::open(path).map_err(|e| ContainerError::io(path, e))?;
        let len = file
            .metadata()
            .map_err(|e| ContainerError::io(path, e))?
            .len();
        // Mapping an empty file fails on some systems; route it through the in-memory path,
        // which reports it as truncated.
        if len == 0 {
            return Self::from_bytes_with(Vec::new(), limits);
        }
        let map = Mapped::new(&file).map_err(|e| ContainerError::io(path, e))?;
        Self::from_backing(Backing::Mapped(map), limits)
    }

    /// A container over bytes already in memory (tests, fuzzing, network buffers).
    pub fn from_bytes(bytes: Vec<u8>) -> Result<Container> {
        Self::from_bytes_with(bytes, Limits::default())
    }

    /// [`Container::from_bytes`] with explicit memory limits.
    pub fn from_bytes_with(bytes: Vec<u8>, limits: Limits) -> Result<Container> {
        Self::from_backing(Backing::Owned(bytes), limits)
    }

    fn from_backing(backing: Backing, limits: Limits) -> Result<Container> {
        let file = backing.bytes();
        let header = Header::decode(file)?;
        let footer = Footer::decode(file, &header)?;
        if footer.section_count > limits.max_sections {
            return Err(ContainerError::LimitExceeded {
                where_: "section table".into(),
                offset: footer.table_offset,
                requested: u64::from(footer.section_count),
                limit: u64::from(limits.max_sections),
                what: "max_sections",
            });
        }
        let table_end = file.len() as u64 - FOOTER_LEN;
        let table = &file[footer.table_offset as usize..table_end as usize];
        check_crc(
            table,
            footer.table_crc,
            "section table",
            footer.table_offset,
        )?;
        let entries = decode_table(table, footer.table_offset, footer.section_count)?;
        let state = entries.iter().map(|_| SectionState::default()).collect();
        Ok(Container {
            header,
            state,
            cache: Mutex::new(ChunkCache::new(limits.cache_bytes)),
            entries,
            limits,
            backing,
            chunks_decoded: AtomicU64::new(0),
            bytes_decoded: AtomicU64::new(0),
            cache_hits: AtomicU64::new(0),
        })
    }

    /// The format version the file declares.
    pub fn header(&self) -> Header {
        self.header
    }

    /// The section table, in file order of entries.
    pub fn sections(&self) -> &[SectionEntry] {
        &self.entries
    }

    /// The limits this container was opened with.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// Size of the file in bytes.
    pub fn file_len(&self) -> u64 {
        self.backing.bytes().len() as u64
    }

    /// What reading has cost so far.
    pub fn stats(&self) -> ReadStats {
        ReadStats {
            chunks_decoded: self.chunks_decoded.load(Ordering::Relaxed),
            bytes_decoded: self.bytes_decoded.load(Ordering::Relaxed),
            cache_hits: self.cache_hits.load(Ordering::Relaxed),
        }
    }

    /// The entry of a section by kind, if present.
    pub fn section(&self, kind: Kind) -> Option<&SectionEntry> {
        self.find(kind).map(|i| &self.entries[i])
    }

    fn find(&self, kind: Kind) -> Option<usize> {
        self.entries.iter().position(|e| e.kind == kind)
    }

    fn require(&self, kind: Kind) -> Result<usize> {
        self.find(kind).ok_or_else(|| {
            ContainerError::MissingSection(kind.info().map_or("unknown", |i| i.name))
        })
    }

    /// The stored bytes of entry `i` (bounds were checked when the table was decoded).
    pub(crate) fn stored(&self, i: usize) -> &[u8] {
        let e = &self.entries[i];
        &self.backing.bytes()[e.offset as usize..(e.offset + e.stored_len) as usize]
    }

    /// File bytes `[a, b)` (callers pass ranges inside the file).
    pub(crate) fn bytes_at(&self, a: u64, b: u64) -> &[u8] {
        let f = self.backing.bytes();
        &f[(a as usize).min(f.len())..(b as usize).min(f.len()).max((a as usize).min(f.len()))]
    }

    /// Checks entry `i`'s whole-section checksum (once; later calls are free).
    pub(crate) fn verify_section(&self, i: usize) -> Result<()> {
        if self.state[i].verified.load(Ordering::Acquire) {
            return Ok(());
        }
        let e = &self.entries[i];
        check_crc(self.stored(i), e.crc, e.kind.name(), e.offset)?;
        self.state[i].verified.store(true, Ordering::Release);
        Ok(())
    }

    /// The chunk index of chunked entry `i`, decoded and checked once.
    pub(crate) fn chunk_index(&self, i: usize) -> Result<Arc<Vec<ChunkEntry>>> {
        if let Some(ix) = self.state[i].index.get() {
            return Ok(ix.clone());
        }
        let ix = Arc::new(decode_index(
            &self.entries[i],
            self.stored(i),
            self.limits.max_chunk_bytes,
        )?);
        let _ = self.state[i].index.set(ix.clone());
        Ok(ix)
    }

    fn check_alloc(
        &self,
        e: &SectionEntry,
        bytes: u64,
        limit: u64,
        what: &'static str,
    ) -> Result<()> {
        if bytes > limit {
            return Err(ContainerError::LimitExceeded {
                where_: e.kind.name(),
                offset: e.offset,
                requested: bytes,
                limit,
                what,
            });
        }
        Ok(())
    }

    /// Rows `rows` of section `kind` as values of type `T`, which must be the size of one scalar
    /// or of one whole row (`[f32; 3]` for a three-component f32 section). Raw sections are borrowed straight from the map when aligned; others are decoded,
    /// touching only the chunks that hold the rows.
    pub fn read_rows<T: Pod>(&self, kind: Kind, rows: Range<u64>) -> Result<Cow<'_, [T]>> {
        let i = self.require(kind)?;
        self.read_entry_rows(i, rows)
    }

    pub(crate) fn read_entry_rows<T: Pod>(
        &self,
        i: usize,
        rows: Range<u64>,
    ) -> Result<Cow<'_, [T]>> {
        let (a, b) = self.row_span::<T>(i, &rows)?;
        if self.entries[i].codec() == Some(Codec::Raw) {
            self.verify_section(i)?;
            let bytes = &self.stored(i)[a as usize..b as usize];
            return Ok(match bytemuck::try_cast_slice(bytes) {
                Ok(s) => Cow::Borrowed(s),
                Err(_) => Cow::Owned(bytemuck::pod_collect_to_vec(bytes)),
            });
        }
        let mut out = Vec::new();
        self.fill_entry_rows(i, rows, (a, b), &mut out, None)?;
        Ok(Cow::Owned(out))
    }

    /// Rows `rows` of section `kind` as values of type `T` (as [`Self::read_rows`]) into
    /// `out`, replacing what it held: a caller decoding many blocks of one size in turn (every
    /// probe image of a file, say) reuses one buffer, so that no block pays for fresh pages.
    /// `out` is resized only when its length differs; every value is then overwritten.
    pub fn read_rows_into<T: Pod>(
        &self,
        kind: Kind,
        rows: Range<u64>,
        out: &mut Vec<T>,
    ) -> Result<()> {
        let i = self.require(kind)?;
        let span = self.row_span::<T>(i, &rows)?;
        self.fill_entry_rows(i, rows, span, out, None)
    }

    /// [`Self::read_rows_into`] for a section of f32 values, each multiplied by `scale` (1
    /// leaves them as stored); returns whether any value is then not finite and non-negative
    /// (−0 counts as non-negative). The scaling and the check are done to each block as it
    /// is decoded, while it is still in cache — for shuffled blocks in the same pass as the
    /// filter's inverse — instead of in a second pass over the whole read. Asking this of a
    /// section that is not f32 is an error.
    pub fn read_f32_rows_scaled_into<const N: usize>(
        &self,
        kind: Kind,
        rows: Range<u64>,
        scale: f32,
        out: &mut Vec<[f32; N]>,
    ) -> Result<bool> {
        let i = self.require(kind)?;
        let e = &self.entries[i];
        if e.dtype() != Some(DType::F32) {
            return Err(ContainerError::format(
                e.kind.name(),
                e.offset,
                format!(
                    "values are {}; asked as f32",
                    e.dtype().map_or("unknown", DType::name)
                ),
            ));
        }
        let span = self.row_span::<[f32; N]>(i, &rows)?;
        let mut pass = ScalePass { scale, bad: false };
        self.fill_entry_rows(i, rows, span, out, Some(&mut pass))?;
        Ok(pass.bad)
    }

    /// The byte span `(a, b)` of rows `rows` of entry `i` read as `T` values, with the type's
    /// size, the range and the read budget checked.
    fn row_span<T: Pod>(&self, i: usize, rows: &Range<u64>) -> Result<(u64, u64)> {
        let e = &self.entries[i];
        let w = e.kind.name();
        let size = e.dtype().map_or(1, DType::size);
        let tsize = std::mem::size_of::<T>() as u64;
        if tsize != size && tsize != e.row_bytes() {
            return Err(ContainerError::format(
                &w,
                e.offset,
                format!(
                    "rows are {} × {}; asked as {tsize}-byte values",
                    e.components,
                    e.dtype().map_or("unknown", DType::name)
                ),
            ));
        }
        if rows.start > rows.end || rows.end > e.rows {
            return Err(ContainerError::format(
                &w,
                e.offset,
                format!(
                    "rows {}..{} asked of a section with {} rows",
                    rows.start, rows.end, e.rows
                ),
            ));
        }
        let rb = e.row_bytes();
        let (a, b) = (rows.start * rb, rows.end * rb);
        self.check_alloc(e, b - a, self.limits.max_read_bytes, "max_read_bytes")?;
        Ok((a, b))
    }

    /// Rows of a float section as `[f32; N]` rows (N = its component count), widening half floats.
    pub fn read_f32_rows<const N: usize>(
        &self,
        kind: Kind,
        rows: Range<u64>,
    ) -> Result<Cow<'_, [[f32; N]]>> {
        let i = self.require(kind)?;
        match self.entries[i].dtype() {
            Some(DType::F16) => {
                let h: Cow<'_, [[u16; N]]> = self.read_entry_rows(i, rows)?;
                Ok(Cow::Owned(
                    h.iter()
                        .map(|r| r.map(|b| half::f16::from_bits(b).to_f32()))
                        .collect(),
                ))
            }
            _ => self.read_entry_rows(i, rows),
        }
    }

    /// All rows of a section as values of type `T` (scalars or whole rows).
    pub fn read_all<T: Pod>(&self, kind: Kind) -> Result<Cow<'_, [T]>> {
        let i = self.require(kind)?;
        self.read_entry_rows(i, 0..self.entries[i].rows)
    }

    /// The chunk index of a chunked section, decoded and checked once.
    pub fn chunks(&self, kind: Kind) -> Result<Arc<Vec<ChunkEntry>>> {
        let i = self.require(kind)?;
        if self.entries[i].codec() != Some(Codec::ChunkedZstd) {
            return Err(ContainerError::format(
                kind.name(),
                self.entries[i].offset,
                "not a chunked section",
            ));
        }
        self.chunk_index(i)
    }

    /// The stored (possibly compressed) bytes of a section, as in the file; checksums are not
    /// verified here (tools and benchmarks look at raw bytes through this).
    pub fn stored_bytes(&self, kind: Kind) -> Option<&[u8]> {
        self.find(kind).map(|i| self.stored(i))
    }

    /// Row count of a section, 0 when absent.
    pub fn rows(&self, kind: Kind) -> u64 {
        self.section(kind).map_or(0, |e| e.rows)
    }
}
