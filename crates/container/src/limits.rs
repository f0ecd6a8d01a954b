//! The reader's memory budget.

/// Caps on what a file may make the reader allocate. Every size read from a file is checked
/// against these before any allocation, so a hostile file cannot exhaust memory.
///
/// Besides these caps, a compressed section or chunk must be able to produce the decoded length
/// its table entry claims: its zstd frame header has to record that same length, and its stored
/// bytes have to be enough to expand to it ([`ZSTD_MAX_EXPANSION`]). Both are checked before its
/// buffers are allocated.
///
/// [`ZSTD_MAX_EXPANSION`]: crate::codec::ZSTD_MAX_EXPANSION
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Largest buffer one read may return or one unchunked section may decode into.
    pub max_read_bytes: u64,
    /// Largest decoded chunk.
    pub max_chunk_bytes: u64,
    /// Bytes of decoded chunks kept in the cache.
    pub cache_bytes: u64,
    /// Most section-table entries accepted.
    pub max_sections: u32,
    /// Largest metadata section.
    pub max_metadata_bytes: u64,
    /// Most bytes that decoding one compressed section or chunk may allocate in all: its decoded
    /// length, twice over when it is byte-shuffled (the zstd output and the unshuffled result
    /// live at once). Default 2 GiB.
    pub max_decode_bytes: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_read_bytes: 4 << 30,
            max_chunk_bytes: 256 << 20,
            cache_bytes: 256 << 20,
            max_sections: 4096,
            max_metadata_bytes: 16 << 20,
            max_decode_bytes: 2 << 30,
        }
    }
}
