//! The crate's one `unsafe` module: a cache prefetch hint, which stable Rust offers only as
//! an intrinsic taking a raw pointer (`std::hint::prefetch_read` is not stable).
#![allow(unsafe_code)]

/// Asks for the `lines` 64-byte cache lines from `p` on (the first holding `p`) ahead of their
/// use, so the load overlaps other work instead of stalling it. A hint: it cannot fault and
/// changes nothing any load returns, so `p` need not even be valid. A no-op off x86-64.
#[inline(always)]
pub(crate) fn prefetch_lines<T>(p: *const T, lines: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let p = p.cast::<i8>();
        for line in 0..lines {
            // SAFETY: PREFETCHT0 needs only SSE, which every x86-64 CPU has; it dereferences
            // nothing and raises no fault whatever the address (Intel SDM vol. 2B, PREFETCHh),
            // and `wrapping_add` forms the address without a pointer-arithmetic precondition.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(64 * line)) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (p, lines);
}
