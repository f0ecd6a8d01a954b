//! The decoder's hot loops, compiled for the CPU they run on: each is built for AVX2 as well
//! as for the baseline, and the first call picks the build the CPU supports (`multiversion`;
//! [`simd_path`] says which). Safe code only; the dispatch `multiversion` generates is
//! audited upstream.

use multiversion::multiversion;

/// Interleaves four byte planes into 4-byte scalars: `out[4i + b] = planes[b][i]`, for the
/// planes' common length (`out` holds four times it).
#[multiversion(targets("x86_64+avx2"))]
pub(crate) fn interleave4(p0: &[u8], p1: &[u8], p2: &[u8], p3: &[u8], out: &mut [u8]) {
    for ((((o, &a), &b), &c), &d) in out.chunks_exact_mut(4).zip(p0).zip(p1).zip(p2).zip(p3) {
        let w = u32::from(a) | u32::from(b) << 8 | u32::from(c) << 16 | u32::from(d) << 24;
        o.copy_from_slice(&w.to_le_bytes());
    }
}

/// Interleaves two byte planes into 2-byte scalars.
#[multiversion(targets("x86_64+avx2"))]
pub(crate) fn interleave2(p0: &[u8], p1: &[u8], out: &mut [u8]) {
    for ((o, &a), &b) in out.chunks_exact_mut(2).zip(p0).zip(p1) {
        let w = u16::from(a) | u16::from(b) << 8;
        o.copy_from_slice(&w.to_le_bytes());
    }
}

/// Whether `v` is bad radiance: an exponent of all ones (infinite or NaN), or the sign bit
/// on anything but −0.
#[inline(always)]
fn bad_bits(v: f32) -> u32 {
    let b = v.to_bits();
    u32::from((b & 0x7fff_ffff) >= 0x7f80_0000) | u32::from(b > 0x8000_0000)
}

/// Whether `v` is not finite and non-negative (−0 is non-negative): the rule
/// [`scale_and_find_bad`] applies, one value at a time.
pub(crate) fn is_bad(v: f32) -> bool {
    bad_bits(v) != 0
}

/// Multiplies every value by `scale` (unless it is 1) and says whether any is not finite and
/// non-negative; one pass without an early exit.
#[multiversion(targets("x86_64+avx2"))]
pub(crate) fn scale_and_find_bad(values: &mut [f32], scale: f32) -> bool {
    if scale != 1.0 {
        values.iter_mut().fold(0, |acc, v| {
            *v *= scale;
            acc | bad_bits(*v)
        }) != 0
    } else {
        values.iter().fold(0, |acc, &v| acc | bad_bits(v)) != 0
    }
}

/// The build of the hot loops this CPU runs: `"avx2"` or `"baseline"`.
pub fn simd_path() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        return "avx2";
    }
    "baseline"
}
