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
use crate::codec;
use crate::error::{ContainerError, Result};
use crate::header::{FOOTER_LEN, Footer, Header};
use crate::limits::Limits;
use crate::mapped::Mapped;
use crate::section::{Codec, DType, Filter, Kind, SectionEntry, decode_table};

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

/// Scratch buffers of more than this many bytes are freed after use instead of being kept for
/// the thread's next decode, so that one large section does not pin its size in every thread.
const SCRATCH_KEEP_BYTES: usize = 64 << 20;

thread_local! {
    /// Per-thread scratch for the zstd output of shuffled blocks, before the inverse filter.
    static SCRATCH: std::cell::RefCell<Vec<u8>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Runs `f` with this thread's scratch buffer, then frees the buffer if it grew past
/// [`SCRATCH_KEEP_BYTES`] (also when `f` failed).
fn with_scratch<R>(f: impl FnOnce(&mut Vec<u8>) -> R) -> R {
    SCRATCH.with(|s| {
        let mut s = s.borrow_mut();
        let r = f(&mut s);
        if s.capacity() > SCRATCH_KEEP_BYTES {
            *s = Vec::new();
        } else {
            s.clear();
        }
        r
    })
}

/// True when entry `e`'s blocks are byte-shuffled with a scalar of more than one byte, so that
/// decoding one needs scratch for the zstd output besides the result.
fn shuffled(e: &SectionEntry) -> bool {
    e.filter() == Some(Filter::Shuffle) && e.dtype().map_or(1, DType::size) > 1
}

/// What is done to f32 values as each decoded block lands in the caller's buffer
/// ([`Container::read_f32_rows_scaled_into`]): each multiplied by `scale`, and whether any is
/// then not finite and non-negative remembered.
struct ScalePass {
    scale: f32,
    bad: bool,
}

impl ScalePass {
    /// Scales and checks `bytes`, little-endian f32 values.
    fn apply(&mut self, bytes: &mut [u8]) {
        self.bad |= crate::kernels::scale_and_find_bad_bytes(bytes, self.scale);
    }
}

/// Capacity of this thread's scratch buffer (for tests of its bound).
#[cfg(test)]
fn scratch_capacity() -> usize {
    SCRATCH.with(|s| s.borrow().capacity())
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

    /// The stored bytes of chunk `c` of entry `i` (for an unchunked zstd section, chunk 0 is the
    /// whole section) with their checksum verified, its decoded length, name and file offset.
    ///
    /// Everything that bounds the memory decoding it takes is checked here, before the caller
    /// allocates: the decoded length against the limits (`max_read_bytes` for a whole section,
    /// `max_chunk_bytes` when the index was decoded, `max_decode_bytes` with the shuffle
    /// scratch), and against what the zstd frame can produce ([`codec::check_frame`]).
    fn chunk_source(&self, i: usize, c: u32) -> Result<(&[u8], usize, String, u64)> {
        let e = &self.entries[i];
        let (bytes, len, w, abs, chunk_crc) = match e.codec() {
            Some(Codec::Zstd) if c == 0 => {
                self.check_alloc(
                    e,
                    e.decoded_len,
                    self.limits.max_read_bytes,
                    "max_read_bytes",
                )?;
                (self.stored(i), e.decoded_len, e.kind.name(), e.offset, None)
            }
            Some(Codec::ChunkedZstd) => {
                let ix = self.chunk_index(i)?;
                let ch = ix.get(c as usize).ok_or_else(|| {
                    ContainerError::format(e.kind.name(), e.offset, format!("no chunk {c}"))
                })?;
                let start = ch.offset as usize;
                let bytes = &self.stored(i)[start..start + ch.stored_len as usize];
                let abs = e.offset + ch.offset;
                let w = format!("chunk {c} of {}", e.kind.name());
                // The size was checked against max_chunk_bytes when the index was decoded.
                let len = u64::from(ch.rows) * e.row_bytes();
                (bytes, len, w, abs, Some(ch.crc))
            }
            _ => {
                return Err(ContainerError::format(
                    e.kind.name(),
                    e.offset,
                    format!("codec {} has no chunk {c}", e.codec),
                ));
            }
        };
        let decode = if shuffled(e) {
            len.saturating_mul(2)
        } else {
            len
        };
        if decode > self.limits.max_decode_bytes {
            return Err(ContainerError::LimitExceeded {
                where_: w,
                offset: abs,
                requested: decode,
                limit: self.limits.max_decode_bytes,
                what: "max_decode_bytes",
            });
        }
        match chunk_crc {
            Some(crc) => check_crc(bytes, crc, &w, abs)?,
            None => self.verify_section(i)?,
        }
        codec::check_frame(bytes, len, &w, abs)?;
        let len = usize::try_from(len).map_err(|_| ContainerError::LimitExceeded {
            where_: w.clone(),
            offset: abs,
            requested: len,
            limit: usize::MAX as u64,
            what: "address space",
        })?;
        Ok((bytes, len, w, abs))
    }

    /// Decodes chunk `c` of entry `i` into `dst`, which has exactly its decoded length, then
    /// applies `pass` (fused with the shuffle filter's inverse for 4-byte scalars).
    fn decode_chunk_into(
        &self,
        i: usize,
        c: u32,
        dst: &mut [u8],
        pass: Option<&mut ScalePass>,
    ) -> Result<()> {
        let (stored, len, w, abs) = self.chunk_source(i, c)?;
        debug_assert_eq!(len, dst.len());
        let e = &self.entries[i];
        if shuffled(e) {
            let size = e.dtype().map_or(1, DType::size) as usize;
            with_scratch(|s| -> Result<()> {
                codec::decompress_to_vec(stored, len, s, &w, abs)?;
                match pass {
                    Some(p) if size == 4 => {
                        p.bad |= codec::unshuffle_f32_scaled_into(s, dst, p.scale);
                    }
                    p => {
                        codec::unshuffle_into(s, size, dst);
                        if let Some(p) = p {
                            p.apply(dst);
                        }
                    }
                }
                Ok(())
            })?;
        } else {
            codec::decompress_into(stored, dst, &w, abs)?;
            if let Some(p) = pass {
                p.apply(dst);
            }
        }
        self.count_decoded(len);
        Ok(())
    }

    /// Counts one decoded block of `len` bytes in the stats.
    fn count_decoded(&self, len: usize) {
        self.chunks_decoded.fetch_add(1, Ordering::Relaxed);
        self.bytes_decoded.fetch_add(len as u64, Ordering::Relaxed);
    }

    /// Decodes chunk `c` of entry `i` into `buf` (replacing its contents), bypassing the cache.
    /// Nothing is allocated before the sizes are checked (`chunk_source`), and zstd writes
    /// straight into `buf`'s spare capacity, so no buffer is zero-filled first.
    pub(crate) fn decode_chunk_vec(&self, i: usize, c: u32, buf: &mut Vec<u8>) -> Result<()> {
        let (stored, len, w, abs) = self.chunk_source(i, c)?;
        let e = &self.entries[i];
        if shuffled(e) {
            with_scratch(|s| -> Result<()> {
                codec::decompress_to_vec(stored, len, s, &w, abs)?;
                buf.clear();
                codec::unshuffle_extend(s, e.dtype().map_or(1, DType::size) as usize, buf);
                Ok(())
            })?;
        } else {
            codec::decompress_to_vec(stored, len, buf, &w, abs)?;
        }
        self.count_decoded(len);
        Ok(())
    }

    /// Decoded bytes of chunk `c` of entry `i`, through the cache.
    pub(crate) fn decoded_chunk(&self, i: usize, c: u32) -> Result<Arc<Vec<u8>>> {
        if let Some(v) = self.cache.lock().expect("cache lock").get((i, c)) {
            self.cache_hits.fetch_add(1, Ordering::Relaxed);
            return Ok(v);
        }
        let mut v = Vec::new();
        self.decode_chunk_vec(i, c, &mut v)?;
        let v = Arc::new(v);
        self.cache
            .lock()
            .expect("cache lock")
            .insert((i, c), v.clone());
        Ok(v)
    }

    /// True when chunk `c` of entry `i` is in the cache.
    fn cached(&self, i: usize, c: u32) -> bool {
        self.cache.lock().expect("cache lock").contains((i, c))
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

    /// Fills `out` with bytes `a..b` (rows `rows`) of entry `i`, checked by
    /// [`Self::row_span`].
    fn fill_entry_rows<T: Pod>(
        &self,
        i: usize,
        rows: Range<u64>,
        (a, b): (u64, u64),
        out: &mut Vec<T>,
        mut pass: Option<&mut ScalePass>,
    ) -> Result<()> {
        let e = &self.entries[i];
        let n = ((b - a) / std::mem::size_of::<T>() as u64) as usize;
        if out.capacity() < n {
            // Fresh memory from the allocator's zeroed path (for a large block, pages the
            // system hands over zeroed), not filled with zeros here only to be overwritten.
            *out = bytemuck::allocation::try_zeroed_vec(n).map_err(|()| {
                ContainerError::LimitExceeded {
                    where_: e.kind.name(),
                    offset: e.offset,
                    requested: b - a,
                    limit: (out.capacity() * std::mem::size_of::<T>()) as u64,
                    what: "memory the allocator could give",
                }
            })?;
        } else if out.len() != n {
            out.clear();
            out.resize(n, T::zeroed());
        }
        let dst: &mut [u8] = bytemuck::cast_slice_mut(out);
        match e.codec() {
            Some(Codec::Raw) => {
                self.verify_section(i)?;
                dst.copy_from_slice(&self.stored(i)[a as usize..b as usize]);
                if let Some(p) = pass.as_deref_mut() {
                    p.apply(dst);
                }
                Ok(())
            }
            Some(Codec::Zstd) => {
                let d = self.decoded_chunk(i, 0)?;
                dst.copy_from_slice(&d[a as usize..b as usize]);
                if let Some(p) = pass.as_deref_mut() {
                    p.apply(dst);
                }
                Ok(())
            }
            Some(Codec::ChunkedZstd) => self.fill_chunked(i, rows, dst, pass),
            None => Err(ContainerError::format(
                e.kind.name(),
                e.offset,
                format!("unknown codec {}", e.codec),
            )),
        }
    }

    /// Decodes rows `rows` of chunked entry `i` into `dst` (their bytes exactly), touching
    /// only the chunks that hold them, and applies `pass` to each chunk's part as it lands.
    fn fill_chunked(
        &self,
        i: usize,
        rows: Range<u64>,
        dst: &mut [u8],
        mut pass: Option<&mut ScalePass>,
    ) -> Result<()> {
        let rb = self.entries[i].row_bytes();
        let ix = self.chunk_index(i)?;
        let mut at = 0usize;
        if rows.start >= rows.end {
            return Ok(());
        }
        let first = ix.partition_point(|c| c.first_row + u64::from(c.rows) <= rows.start);
        for (ci, ch) in ix.iter().enumerate().skip(first) {
            if ch.first_row >= rows.end {
                break;
            }
            let lo = (rows.start.max(ch.first_row) - ch.first_row) * rb;
            let hi = (rows.end.min(ch.first_row + u64::from(ch.rows)) - ch.first_row) * rb;
            let n = (hi - lo) as usize;
            let whole = lo == 0 && hi == u64::from(ch.rows) * rb;
            if whole && !self.cached(i, ci as u32) {
                // A whole chunk goes straight to the caller: caching it would only keep a
                // second copy of what the caller now owns.
                self.decode_chunk_into(i, ci as u32, &mut dst[at..at + n], pass.as_deref_mut())?;
            } else {
                let d = self.decoded_chunk(i, ci as u32)?;
                dst[at..at + n].copy_from_slice(&d[lo as usize..hi as usize]);
                if let Some(p) = pass.as_deref_mut() {
                    p.apply(&mut dst[at..at + n]);
                }
            }
            at += n;
        }
        Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scratch_buffer_does_not_keep_a_large_allocation() {
        // Reserving does not touch the pages, so this costs no memory.
        with_scratch(|s| s.reserve_exact(SCRATCH_KEEP_BYTES + 1));
        assert_eq!(scratch_capacity(), 0);
        with_scratch(|s| s.reserve_exact(1 << 20));
        assert!(scratch_capacity() >= 1 << 20);
        // Also when the decode fails.
        let r: Result<(), ()> = with_scratch(|s| {
            s.reserve_exact(SCRATCH_KEEP_BYTES + 1);
            Err(())
        });
        assert!(r.is_err());
        assert_eq!(scratch_capacity(), 0);
    }
}
