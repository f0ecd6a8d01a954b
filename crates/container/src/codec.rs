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

/// Inverts [`shuffle`] into `out`, which has the length of `data`.
pub fn unshuffle_into(data: &[u8], size: usize, out: &mut [u8]) {
    if size <= 1 {
        out.copy_from_slice(data);
        return;
    }
    let n = data.len() / size;
    match size {
        // The common cases get loops without bounds checks, which the compiler vectorizes.
        2 => {
            let (p0, p1) = data.split_at(n);
            for ((o, &a), &b) in out.chunks_exact_mut(2).zip(p0).zip(&p1[..n]) {
                o[0] = a;
                o[1] = b;
            }
        }
        4 => {
            let (p0, rest) = data.split_at(n);
            let (p1, rest) = rest.split_at(n);
            let (p2, p3) = rest.split_at(n);
            for ((((o, &a), &b), &c), &d) in out
                .chunks_exact_mut(4)
                .zip(p0)
                .zip(p1)
                .zip(p2)
                .zip(&p3[..n])
            {
                o[0] = a;
                o[1] = b;
                o[2] = c;
                o[3] = d;
            }
        }
        _ => {
            for b in 0..size {
                for (i, &v) in data[b * n..(b + 1) * n].iter().enumerate() {
                    out[i * size + b] = v;
                }
            }
        }
    }
}

/// Compresses one buffer as a single zstd frame at `level` (deterministic for a given level).
pub(crate) fn compress(data: &[u8], level: i32) -> Result<Vec<u8>> {
    zstd::bulk::compress(data, level)
        .map_err(|e| ContainerError::InvalidInput(format!("zstd compression failed: {e}")))
}

/// Decompresses one zstd frame into `out`, whose length is the one the section table gives
/// (already checked against the memory budget); the frame must fill it exactly, never more.
pub(crate) fn decompress_into(
    stored: &[u8],
    out: &mut [u8],
    where_: &str,
    offset: u64,
) -> Result<()> {
    let want = out.len();
    let n = zstd::bulk::decompress_to_buffer(stored, out).map_err(|e| {
        ContainerError::format(
            where_,
            offset,
            format!("zstd data does not decode to {want} bytes: {e}"),
        )
    })?;
    if n != want {
        return Err(ContainerError::format(
            where_,
            offset,
            format!("zstd data decodes to {n} bytes, the table says {want}"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unshuffle(data: &[u8], size: usize) -> Vec<u8> {
        let mut out = vec![0u8; data.len()];
        unshuffle_into(data, size, &mut out);
        out
    }

    #[test]
    fn shuffle_groups_bytes_by_position_and_inverts() {
        let data = [1u8, 2, 3, 4, 5, 6, 7, 8];
        let s = shuffle(&data, 4);
        assert_eq!(s, [1, 5, 2, 6, 3, 7, 4, 8]);
        assert_eq!(unshuffle(&s, 4), data);
        assert_eq!(shuffle(&data, 1), data);
        let long: Vec<u8> = (0..=255u8).cycle().take(1000).collect();
        for size in [2, 4, 8] {
            assert_eq!(unshuffle(&shuffle(&long, size), size), long, "size {size}");
        }
        assert!(shuffle(&[], 4).is_empty());
    }

    #[test]
    fn decompress_refuses_more_or_less_than_the_table_says() {
        let z = compress(&[7u8; 1000], 3).unwrap();
        let run = |n: usize, z: &[u8]| {
            let mut out = vec![0u8; n];
            decompress_into(z, &mut out, "t", 0).map(|_| out)
        };
        assert!(run(999, &z).is_err());
        assert!(run(1001, &z).is_err());
        assert_eq!(run(1000, &z).unwrap(), vec![7u8; 1000]);
        assert!(run(1000, &z[..z.len() - 1]).is_err());
    }
}
