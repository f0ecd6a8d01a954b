//! The chunk index of a chunked section (spec §5): where each chunk of rows is and its checksum.

use crate::bytes::{Cursor, Encoder, add};
use crate::error::{ContainerError, Result};
use crate::section::SectionEntry;

/// Size of one chunk-index entry in bytes.
pub const CHUNK_ENTRY_LEN: u64 = 32;

/// One chunk: a run of whole rows compressed on its own.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChunkEntry {
    /// First row of the chunk.
    pub first_row: u64,
    /// Rows in the chunk.
    pub rows: u32,
    /// CRC-32 of the chunk's stored bytes.
    pub crc: u32,
    /// Offset of the stored bytes, relative to the section's first byte.
    pub offset: u64,
    /// Number of stored bytes.
    pub stored_len: u32,
}

impl ChunkEntry {
    pub(crate) fn encode(&self, e: &mut Encoder) {
        e.u64(self.first_row);
        e.u32(self.rows);
        e.u32(self.crc);
        e.u64(self.offset);
        e.u32(self.stored_len);
        e.u32(0);
    }
}

/// Decodes the chunk index at the end of a chunked section's stored bytes and checks that the
/// chunks tile the rows in order and lie, without overlap, before the index.
pub(crate) fn decode_index(
    section: &SectionEntry,
    stored: &[u8],
    max_chunk: u64,
) -> Result<Vec<ChunkEntry>> {
    let w = format!("chunk index of {}", section.kind.name());
    let index_len = u64::from(section.chunk_count) * CHUNK_ENTRY_LEN;
    let index_start = section.stored_len - index_len;
    let index_abs = section.offset + index_start;
    let index = &stored[index_start as usize..];
    crate::bytes::check_crc(index, section.index_crc, &w, index_abs)?;
    let mut c = Cursor::new(index, index_abs, "chunk index");
    let mut chunks = Vec::with_capacity(section.chunk_count as usize);
    let mut next_row = 0u64;
    let mut next_byte = 0u64;
    let row_bytes = section.row_bytes();
    for i in 0..section.chunk_count {
        let at = c.offset();
        let ch = ChunkEntry {
            first_row: c.u64()?,
            rows: c.u32()?,
            crc: c.u32()?,
            offset: c.u64()?,
            stored_len: c.u32()?,
        };
        c.zeros(4, "chunk reserved")?;
        if ch.first_row != next_row || ch.rows == 0 {
            return Err(ContainerError::format(
                &w,
                at,
                format!(
                    "chunk {i} starts at row {} with {} rows; expected a non-empty chunk at row {next_row}",
                    ch.first_row, ch.rows
                ),
            ));
        }
        let end = add(ch.offset, u64::from(ch.stored_len), &w, at)?;
        if ch.offset < next_byte || end > index_start {
            return Err(ContainerError::format(
                &w,
                at + 16,
                format!(
                    "chunk {i} bytes [{}, {end}) overlap the previous chunk or the index",
                    ch.offset
                ),
            ));
        }
        let decoded = u64::from(ch.rows) * row_bytes;
        if decoded > max_chunk {
            return Err(ContainerError::LimitExceeded {
                where_: format!("chunk {i} of {}", section.kind.name()),
                offset: section.offset + ch.offset,
                requested: decoded,
                limit: max_chunk,
                what: "max_chunk_bytes",
            });
        }
        // A chunk whose stored bytes cannot expand to its rows is refused here, before any
        // read sizes a buffer from the rows it claims.
        let most = u64::from(ch.stored_len) * crate::codec::ZSTD_MAX_EXPANSION;
        if decoded > most {
            return Err(ContainerError::DecodedSize {
                where_: format!("chunk {i} of {}", section.kind.name()),
                offset: section.offset + ch.offset,
                claimed: decoded,
                what: format!(
                    "{} stored bytes of zstd decode to at most {most}",
                    ch.stored_len
                ),
            });
        }
        next_row = add(next_row, u64::from(ch.rows), &w, at)?;
        next_byte = end;
        chunks.push(ch);
    }
    if next_row != section.rows {
        return Err(ContainerError::format(
            &w,
            index_abs,
            format!(
                "chunks hold {next_row} rows, the section has {}",
                section.rows
            ),
        ));
    }
    Ok(chunks)
}
