//! Byte-level transforms: the shuffle filter and zstd, both ways (spec §5).

use crate::error::{ContainerError, Result};

/// Byte-shuffles `data` by scalar size `size`: output holds byte 0 of every scalar, then byte 1, …
///
/// On floats this groups sign and exponent bytes together, which compress far better than the
/// interleaved mantissas. `data.len()` must be a multiple of `size`.
pub fn shuffle(data: &[u8], size: usize) -> Vec<u8> {
    if size <= 1 {
        return data.to_vec();
    }
    let n = data.len() / size;
    let mut out = vec![0u8; data.len()];
    for (b, plane) in out.chunks_exact_mut(n.max(1)).enumerate().take(size) {
        for (i, o) in plane.iter_mut().enumerate().take(n) {
            *o = data[i * size + b];
        }
    }
    out
}

/// Inverts [`shuffle`] in place of a fresh buffer.
pub fn unshuffle(data: &[u8], size: usize) -> Vec<u8> {
    if size <= 1 {
        return data.to_vec();
    }
    let n = data.len() / size;
    let mut out = vec![0u8; data.len()];
    for b in 0..size {
        let plane = &data[b * n..(b + 1) * n];
        for (i, &v) in plane.iter().enumerate() {
            out[i * size + b] = v;
        }
    }
    out
}

/// Compresses one buffer as a single zstd frame at `level` (deterministic for a given level).
pub(crate) fn compress(data: &[u8], level: i32) -> Result<Vec<u8>> {
    zstd::bulk::compress(data, level)
        .map_err(|e| ContainerError::InvalidInput(format!("zstd compression failed: {e}")))
}

/// Decompresses one zstd frame into exactly `decoded_len` bytes (the length the section table
/// gives, already checked against the memory budget), never more.
pub(crate) fn decompress(
    stored: &[u8],
    decoded_len: usize,
    where_: &str,
    offset: u64,
) -> Result<Vec<u8>> {
    let mut out = vec![0u8; decoded_len];
    let n = zstd::bulk::decompress_to_buffer(stored, &mut out[..]).map_err(|e| {
        ContainerError::format(
            where_,
            offset,
            format!("zstd data does not decode to {decoded_len} bytes: {e}"),
        )
    })?;
    if n != decoded_len {
        return Err(ContainerError::format(
            where_,
            offset,
            format!("zstd data decodes to {n} bytes, the table says {decoded_len}"),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shuffle_groups_bytes_by_position_and_inverts() {
        let data = [1u8, 2, 3, 4, 5, 6, 7, 8];
        let s = shuffle(&data, 4);
        assert_eq!(s, [1, 5, 2, 6, 3, 7, 4, 8]);
        assert_eq!(unshuffle(&s, 4), data);
        assert_eq!(shuffle(&data, 1), data);
        assert!(shuffle(&[], 4).is_empty());
    }

    #[test]
    fn decompress_refuses_more_than_the_table_says() {
        let z = compress(&[7u8; 1000], 3).unwrap();
        assert!(decompress(&z, 999, "t", 0).is_err());
        assert!(decompress(&z, 1001, "t", 0).is_err());
        assert_eq!(decompress(&z, 1000, "t", 0).unwrap(), vec![7u8; 1000]);
        assert!(decompress(&z[..z.len() - 1], 1000, "t", 0).is_err());
    }
}
