//! The decoder's hot loops, compiled for the CPU they run on: each is built for AVX2 as well
//! as for the baseline, and the first call picks the build the CPU supports (`multiversion`;
//! [`simd_path`] says which). Safe code only; the dispatch `multiversion` generates is
//! audited upstream.

use multiversion::multiversion;

/// Scalars interleaved per step of the 4-byte loops: one AVX2 register of each plane. A step
/// of fixed size lets the compiler turn the byte interleave into unpack instructions, where
/// assembling each word by shifts took three times the instructions.
const STEP: usize = 32;

/// Interleaves four byte planes into 4-byte scalars: `out[4i + b] = planes[b][i]`, for the
/// planes' common length (`out` holds four times it).
#[multiversion(targets("x86_64+avx2"))]
pub(crate) fn interleave4(p0: &[u8], p1: &[u8], p2: &[u8], p3: &[u8], out: &mut [u8]) {
    let (whole, n) = steps4(p0, p1, p2, p3, out, |_| {});
    for ((((o, &a), &b), &c), &d) in out[whole * 4..n * 4]
        .chunks_exact_mut(4)
        .zip(&p0[whole..n])
        .zip(&p1[whole..n])
        .zip(&p2[whole..n])
        .zip(&p3[whole..n])
    {
        o.copy_from_slice(&[a, b, c, d]);
    }
}

/// Interleaves the whole [`STEP`]s of four planes into `out` and hands each step's output to
/// `then`; returns the scalars done and the planes' common length (the caller does the rest,
/// fewer than a step).
#[inline(always)]
fn steps4(
    p0: &[u8],
    p1: &[u8],
    p2: &[u8],
    p3: &[u8],
    out: &mut [u8],
    mut then: impl FnMut(&mut [[u8; 4]; STEP]),
) -> (usize, usize) {
    let n = p0
        .len()
        .min(p1.len())
        .min(p2.len())
        .min(p3.len())
        .min(out.len() / 4);
    let whole = n / STEP * STEP;
    // Whole steps as arrays, so that the compiler sees their sizes (`bytemuck` casts byte
    // slices of a multiple of the step's length; they cannot fail, and if they did the
    // caller's scalar loop would do every value).
    let (Ok(a), Ok(b), Ok(c), Ok(d), Ok(o)) = (
        bytemuck::try_cast_slice::<u8, [u8; STEP]>(&p0[..whole]),
        bytemuck::try_cast_slice::<u8, [u8; STEP]>(&p1[..whole]),
        bytemuck::try_cast_slice::<u8, [u8; STEP]>(&p2[..whole]),
        bytemuck::try_cast_slice::<u8, [u8; STEP]>(&p3[..whole]),
        bytemuck::try_cast_slice_mut::<u8, [[u8; 4]; STEP]>(&mut out[..4 * whole]),
    ) else {
        return (0, n);
    };
    for ((((o, a), b), c), d) in o.iter_mut().zip(a).zip(b).zip(c).zip(d) {
        for i in 0..STEP {
            o[i] = [a[i], b[i], c[i], d[i]];
        }
        then(o);
    }
    (whole, n)
}

/// Interleaves two byte planes into 2-byte scalars.
#[multiversion(targets("x86_64+avx2"))]
pub(crate) fn interleave2(p0: &[u8], p1: &[u8], out: &mut [u8]) {
    for ((o, &a), &b) in out.chunks_exact_mut(2).zip(p0).zip(p1) {
        let w = u16::from(a) | u16::from(b) << 8;
        o.copy_from_slice(&w.to_le_bytes());
    }
}

/// [`interleave4`] of f32 scalars fused with [`scale_and_find_bad`]: each value is multiplied
/// by `scale` (unless it is 1) as it is assembled, so the block is written once and never read
/// back; says whether any value (after scaling) is not finite and non-negative.
#[multiversion(targets("x86_64+avx2"))]
pub(crate) fn interleave4_scale_find_bad(
    p0: &[u8],
    p1: &[u8],
    p2: &[u8],
    p3: &[u8],
    out: &mut [u8],
    scale: f32,
) -> bool {
    let mut scan = BadScan::<STEP>::NONE;
    // Two loops, so that the unscaled one has no multiply.
    let (whole, n) = if scale != 1.0 {
        steps4(p0, p1, p2, p3, out, |o| {
            for (i, w) in o.iter_mut().enumerate() {
                let v = f32::from_le_bytes(*w) * scale;
                scan.add(i, v);
                *w = v.to_le_bytes();
            }
        })
    } else {
        steps4(p0, p1, p2, p3, out, |o| {
            for (i, w) in o.iter().enumerate() {
                scan.add(i, f32::from_le_bytes(*w));
            }
        })
    };
    interleave4(
        &p0[whole..n],
        &p1[whole..n],
        &p2[whole..n],
        &p3[whole..n],
        &mut out[whole * 4..n * 4],
    );
    scan.found() | scale_and_find_bad(&mut out[whole * 4..n * 4], scale)
}

/// Multiplies every value of little-endian f32 `bytes` (any alignment; a ragged tail of
/// fewer than 4 bytes is left alone) by `scale` (unless it is 1) and says whether any is not
/// finite and non-negative; one pass without an early exit.
#[multiversion(targets("x86_64+avx2"))]
pub(crate) fn scale_and_find_bad(bytes: &mut [u8], scale: f32) -> bool {
    let mut scan = BadScan::<1>::NONE;
    for w in bytes.chunks_exact_mut(4) {
        let mut v = f32::from_le_bytes([w[0], w[1], w[2], w[3]]);
        if scale != 1.0 {
            v *= scale;
            w.copy_from_slice(&v.to_le_bytes());
        }
        scan.add(0, v);
    }
    scan.found()
}

/// Tells whether values hold bad radiance — an exponent of all ones (infinite or NaN), or the
/// sign bit on anything but −0 — from two running maxima of their bits in each of `L` lanes:
/// two vector operations a value where comparing each takes seven.
#[derive(Clone, Copy)]
struct BadScan<const L: usize> {
    /// Largest bit pattern: above `0x8000_0000` (−0) only when a value below zero is there.
    bits: [u32; L],
    /// Largest bit pattern without the sign: `0x7f80_0000` or more only for an infinity or a NaN.
    magnitude: [u32; L],
}

impl<const L: usize> BadScan<L> {
    /// No values seen.
    const NONE: Self = Self {
        bits: [0; L],
        magnitude: [0; L],
    };

    /// Counts `v` in lane `lane`.
    #[inline(always)]
    fn add(&mut self, lane: usize, v: f32) {
        let b = v.to_bits();
        self.bits[lane] = self.bits[lane].max(b);
        self.magnitude[lane] = self.magnitude[lane].max(b & 0x7fff_ffff);
    }

    /// Whether any value seen is bad.
    #[inline(always)]
    fn found(&self) -> bool {
        self.bits.iter().any(|&b| b > 0x8000_0000)
            || self.magnitude.iter().any(|&m| m >= 0x7f80_0000)
    }
}

/// Whether `v` is not finite and non-negative (−0 is non-negative): the rule
/// [`scale_and_find_bad`] applies, one value at a time.
pub(crate) fn is_bad(v: f32) -> bool {
    let mut scan = BadScan::<1>::NONE;
    scan.add(0, v);
    scan.found()
}

/// The build of the hot loops this CPU runs: `"avx2"` or `"baseline"`.
pub fn simd_path() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        return "avx2";
    }
    "baseline"
}
