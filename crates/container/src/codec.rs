//! Byte-level transforms: the shuffle filter and zstd, both ways (spec §5).

use std::ops::Range;

use crate::error::{ContainerError, Result};

/// Most decoded bytes one stored zstd byte can stand for. A zstd block decodes to at most
/// 128 KiB (Block_Maximum_Size, RFC 8878 §3.1.1.2) and takes at least 4 stored bytes to
/// produce anything (a 3-byte block header and the byte an RLE block repeats), so no frame
/// expands more than 131072 / 4 = 32768-fold. A table that claims more than this many times a
/// block's stored length lies, whatever its frame header says. (Runs of zeros, the most
/// compressible data, reach about 32500-fold.)
pub const ZSTD_MAX_EXPANSION: u64 = 32768;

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
    unshuffle_span(data, n, size, 0..n, &mut out[..n * size]);
}

/// [`unshuffle_into`] for 4-byte f32 scalars, each multiplied by `scale` (unless it is 1) as it
/// is stored; says whether any value (after scaling) is not finite and non-negative. One pass:
/// the values are written once and not read back. `out` has the length of `data`.
pub(crate) fn unshuffle_f32_scaled_into(data: &[u8], out: &mut [u8], scale: f32) -> bool {
    let n = data.len() / 4;
    let plane = |b: usize| &data[b * n..(b + 1) * n];
    let bad = crate::kernels::interleave4_scale_find_bad(
        plane(0),
        plane(1),
        plane(2),
        plane(3),
        &mut out[..n * 4],
        scale,
    );
    // Bytes past the last whole scalar (never present in a block of whole rows) as they are.
    out[n * 4..].copy_from_slice(&data[n * 4..]);
    bad
}

/// Appends the inverse of [`shuffle`] of `data` to `out`, writing each byte once: unlike
/// [`unshuffle_into`] it needs no zero-filled destination, so a large block is never touched
/// twice.
pub fn unshuffle_extend(data: &[u8], size: usize, out: &mut Vec<u8>) {
    if size <= 1 {
        out.extend_from_slice(data);
        return;
    }
    // Scalars per step: the step's output stays in a small buffer that is then appended.
    const STEP: usize = 4096;
    let n = data.len() / size;
    out.reserve_exact(data.len());
    let mut tmp = vec![0u8; STEP.min(n) * size];
    let mut i = 0;
    while i < n {
        let k = STEP.min(n - i);
        unshuffle_span(data, n, size, i..i + k, &mut tmp[..k * size]);
        out.extend_from_slice(&tmp[..k * size]);
        i += k;
    }
    // Bytes past the last whole scalar (never present in a block of whole rows) are copied as
    // they are.
    out.extend_from_slice(&data[n * size..]);
}

/// Unshuffles scalars `span` of the `n` scalars of `size` bytes held as planes in `data` into
/// `out`, which holds `span.len() × size` bytes.
fn unshuffle_span(data: &[u8], n: usize, size: usize, span: Range<usize>, out: &mut [u8]) {
    if span.is_empty() {
        return;
    }
    let plane = |b: usize| &data[b * n + span.start..b * n + span.end];
    match size {
        // The common cases: each scalar assembled as a word and stored whole, built for the
        // CPU it runs on (crate::kernels).
        2 => crate::kernels::interleave2(plane(0), plane(1), out),
        4 => crate::kernels::interleave4(plane(0), plane(1), plane(2), plane(3), out),
        _ => {
            for b in 0..size {
                for (o, &v) in out[b..].iter_mut().step_by(size).zip(plane(b)) {
                    *o = v;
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

/// Checks, before anything is allocated, that the zstd frame `stored` can decode to the `want`
/// bytes the section table (or chunk index) gives: the stored bytes must be enough to expand
/// that far ([`ZSTD_MAX_EXPANSION`]) and the frame header must record exactly that content size.
/// `where_` and `offset` name the block in errors ([`ContainerError::DecodedSize`]).
pub(crate) fn check_frame(stored: &[u8], want: u64, where_: &str, offset: u64) -> Result<()> {
    let fail = |what: String| ContainerError::DecodedSize {
        where_: where_.to_string(),
        offset,
        claimed: want,
        what,
    };
    let most = (stored.len() as u64).saturating_mul(ZSTD_MAX_EXPANSION);
    if want > most {
        return Err(fail(format!(
            "{} stored bytes of zstd decode to at most {most}",
            stored.len()
        )));
    }
    match zstd::zstd_safe::get_frame_content_size(stored) {
        Ok(Some(n)) if n == want => Ok(()),
        Ok(Some(n)) => Err(fail(format!("its zstd frame header records {n}"))),
        Ok(None) => Err(fail(
            "its zstd frame header does not record the decoded size".into(),
        )),
        Err(_) => Err(fail("its zstd frame header is missing or damaged".into())),
    }
}

thread_local! {
    /// This thread's zstd decompression context, made once: a fresh one per block costs an
    /// allocation and its set-up every time.
    static DCTX: std::cell::RefCell<Option<zstd::bulk::Decompressor<'static>>> =
        const { std::cell::RefCell::new(None) };
}

/// Runs `f` with this thread's zstd decompression context.
fn with_dctx<R>(
    f: impl FnOnce(&mut zstd::bulk::Decompressor<'static>) -> std::io::Result<R>,
) -> std::io::Result<R> {
    DCTX.with(|cell| {
        let mut slot = cell.borrow_mut();
        let d = match slot.as_mut() {
            Some(d) => d,
            None => slot.insert(zstd::bulk::Decompressor::new()?),
        };
        f(d)
    })
}

/// Decompresses one zstd frame into `out`, replacing what it held, straight into capacity
/// reserved for exactly `want` bytes (nothing is zero-filled first); the frame must produce
/// exactly `want` bytes. Call [`check_frame`] first: this allocates `want` bytes.
pub(crate) fn decompress_to_vec(
    stored: &[u8],
    want: usize,
    out: &mut Vec<u8>,
    where_: &str,
    offset: u64,
) -> Result<()> {
    out.clear();
    out.try_reserve_exact(want)
        .map_err(|_| ContainerError::LimitExceeded {
            where_: where_.to_string(),
            offset,
            requested: want as u64,
            limit: out.capacity() as u64,
            what: "memory the allocator could give",
        })?;
    let fail = |e: std::io::Error| {
        ContainerError::format(
            where_,
            offset,
            format!("zstd data does not decode to {want} bytes: {e}"),
        )
    };
    let n = with_dctx(|d| d.decompress_to_buffer(stored, out)).map_err(fail)?;
    if n != want {
        out.clear();
        return Err(ContainerError::format(
            where_,
            offset,
            format!("zstd data decodes to {n} bytes, the table says {want}"),
        ));
    }
    Ok(())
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
    let n = with_dctx(|d| d.decompress_to_buffer(stored, out)).map_err(|e| {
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
    fn unshuffle_extend_matches_unshuffle_into_and_appends() {
        // Lengths around the step size, and scalar sizes with and without a fast path.
        for size in [1usize, 2, 3, 4, 8] {
            for n in [0usize, 1, 7, 4095, 4096, 4097, 10_000] {
                let data: Vec<u8> = (0..n * size).map(|i| (i * 7 + i / 251) as u8).collect();
                let s = shuffle(&data, size);
                let mut out = vec![9u8];
                unshuffle_extend(&s, size, &mut out);
                assert_eq!(out[0], 9);
                assert_eq!(&out[1..], &data[..], "size {size}, {n} scalars");
                assert_eq!(unshuffle(&s, size), data, "size {size}, {n} scalars");
            }
        }
    }

    #[test]
    fn check_frame_wants_the_table_size_in_the_frame_header() {
        let z = compress(&[7u8; 1000], 3).unwrap();
        assert!(check_frame(&z, 1000, "t", 0).is_ok());
        for want in [0, 999, 1001, 1 << 32] {
            let e = check_frame(&z, want, "t", 64).unwrap_err();
            assert!(
                matches!(
                    &e,
                    ContainerError::DecodedSize { claimed, offset: 64, .. } if *claimed == want
                ),
                "{e}"
            );
        }
        // Beyond what the stored bytes can expand to, whatever the header says.
        let e = check_frame(&z, z.len() as u64 * ZSTD_MAX_EXPANSION + 1, "t", 0).unwrap_err();
        assert!(e.to_string().contains("decode to at most"), "{e}");
        assert!(check_frame(&z[..3], 1000, "t", 0).is_err());
        assert!(check_frame(&[], 0, "t", 0).is_err());
        // The reference writer's frames record their size, also when empty.
        let empty = compress(&[], 3).unwrap();
        assert!(check_frame(&empty, 0, "t", 0).is_ok());
    }

    #[test]
    fn zstd_cannot_beat_the_expansion_bound() {
        // The most compressible input there is: a run of one byte value.
        for (n, level) in [(1usize, 19), (1 << 17, 19), (3 << 20, 19), (16 << 20, 3)] {
            let z = compress(&vec![0u8; n], level).unwrap();
            assert!(
                (n as u64) <= z.len() as u64 * ZSTD_MAX_EXPANSION,
                "{n} bytes from {} stored",
                z.len()
            );
        }
    }

    #[test]
    fn decompress_to_vec_fills_exactly_and_refuses_more_or_less() {
        let z = compress(&[7u8; 1000], 3).unwrap();
        let mut out = vec![1u8; 5000];
        decompress_to_vec(&z, 1000, &mut out, "t", 0).unwrap();
        assert_eq!(out, vec![7u8; 1000]);
        assert!(decompress_to_vec(&z, 999, &mut out, "t", 0).is_err());
        assert!(out.is_empty());
        let mut fresh = Vec::new();
        assert!(decompress_to_vec(&z, 1001, &mut fresh, "t", 0).is_err());
        assert!(decompress_to_vec(&z[..z.len() - 1], 1000, &mut fresh, "t", 0).is_err());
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
