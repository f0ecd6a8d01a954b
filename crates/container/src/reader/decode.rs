//! Decoding a section's blocks: the checks that bound a block's memory before it is
//! allocated, zstd into the caller's buffer or through the cache, the shuffle filter's inverse
//! (with its per-thread scratch), and the radiance pass applied as each block lands.

use std::ops::Range;
use std::sync::Arc;
use std::sync::atomic::Ordering;

use bytemuck::Pod;

use super::Container;
use crate::bytes::check_crc;
use crate::codec;
use crate::error::{ContainerError, Result};
use crate::section::{Codec, DType, Filter, SectionEntry};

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
pub(super) struct ScalePass {
    pub(super) scale: f32,
    pub(super) bad: bool,
}

impl ScalePass {
    /// Scales and checks `bytes`, little-endian f32 values.
    fn apply(&mut self, bytes: &mut [u8]) {
        self.bad |= crate::kernels::scale_and_find_bad(bytes, self.scale);
    }
}

/// Capacity of this thread's scratch buffer (for tests of its bound).
#[cfg(test)]
fn scratch_capacity() -> usize {
    SCRATCH.with(|s| s.borrow().capacity())
}

impl Container {
    /// The stored bytes of chunk `c` of entry `i` (for an unchunked zstd section, chunk 0 is the
    /// whole section) with their checksum verified, its decoded length, name and file offset.
    ///
    /// Everything that bounds the memory decoding it takes is checked here, before the caller
    /// allocates: the decoded length against the limits (`max_read_bytes` for a whole section,
    /// `max_chunk_bytes` when the index was decoded, `max_decode_bytes` with the shuffle
    /// scratch), and against what the zstd frame can produce ([`codec::check_frame`]).
    pub(super) fn chunk_source(&self, i: usize, c: u32) -> Result<(&[u8], usize, String, u64)> {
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
    pub(super) fn decode_chunk_into(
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
    pub(super) fn count_decoded(&self, len: usize) {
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
    pub(super) fn cached(&self, i: usize, c: u32) -> bool {
        self.cache.lock().expect("cache lock").contains((i, c))
    }

    /// Fills `out` with bytes `a..b` (rows `rows`) of entry `i`, checked by
    /// [`Self::row_span`].
    pub(super) fn fill_entry_rows<T: Pod>(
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
    pub(super) fn fill_chunked(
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
