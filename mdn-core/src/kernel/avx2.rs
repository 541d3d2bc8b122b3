//! The f32 dense kernels and tanh with AVX2 (x86-64), chosen at run time.
//!
//! # Same bits as the scalar kernels
//!
//! Each output keeps the scalar order of [`super`]: it starts at its bias and
//! adds `w(j, i)·x[j]` for `j = 0, 1, …` in turn, the product rounded by
//! `vmulps` and the sum by `vaddps`. No FMA is used (the functions enable
//! `avx2`, not `fma`, so LLVM cannot contract them either); lanes never mix,
//! so a lane's result is its scalar result bit for bit. What changes is only
//! which outputs are computed together: up to four full tiles (eight
//! registers of eight sums) of one layer, or all the tiles of the three heads,
//! advance over `j` side by side, so that the additions of independent sums
//! overlap instead of waiting on each other's latency. The tanh is
//! [`crate::activation::tanh`] operation for operation (clamp by
//! `vmaxps`/`vminps`, which pass a NaN through as `f32::clamp` does; the
//! rational function by separate multiplies and adds; one correctly rounded
//! `vdivps`).
//!
//! # Run-time detection, and why it is sound
//!
//! `is_x86_feature_detected!` needs `std`, so [`available`] asks the
//! processor itself: CPUID leaf 1 for AVX and OSXSAVE, XGETBV for the
//! operating system saving the YMM registers on context switches (XCR0 bits 1
//! and 2), CPUID leaf 7 for AVX2 — the same test as std's detection. The
//! answer is cached in an atomic (relaxed order suffices: every thread
//! computes the same value). Every `#[target_feature(enable = "avx2")]`
//! function is entered only from this module's safe wrappers, after
//! [`available`] returned true; without AVX2 they run the scalar code.

use super::{Stream, Tile, TILE};
use core::arch::x86_64::{
    __m128, __m256, _mm256_add_ps, _mm256_castps256_ps128, _mm256_div_ps, _mm256_loadu_ps, _mm256_max_ps,
    _mm256_min_ps, _mm256_mul_ps, _mm256_set1_ps, _mm256_setzero_ps, _mm256_storeu_ps, _mm_add_ps, _mm_loadu_ps,
    _mm_mul_ps, _mm_setr_ps, _mm_setzero_ps, _mm_storeu_ps,
};
use core::sync::atomic::{AtomicU8, Ordering};

const UNKNOWN: u8 = 0;
const ABSENT: u8 = 1;
const PRESENT: u8 = 2;

static AVX2: AtomicU8 = AtomicU8::new(UNKNOWN);

/// Whether the processor and the operating system support AVX2 (detected
/// on the first call, cached after it).
#[inline]
pub(super) fn available() -> bool {
    if cfg!(target_feature = "avx2") {
        // The build already requires AVX2 (e.g. `-C target-cpu=native`).
        return true;
    }
    match AVX2.load(Ordering::Relaxed) {
        PRESENT => true,
        ABSENT => false,
        _ => {
            let found = detect();
            AVX2.store(if found { PRESENT } else { ABSENT }, Ordering::Relaxed);
            found
        }
    }
}

#[cold]
fn detect() -> bool {
    use core::arch::x86_64::{__cpuid, __cpuid_count, _xgetbv};
    // `__cpuid` is an `unsafe fn` in Rust 1.88 (the MSRV) and safe in 1.95;
    // the `allow` keeps both the MSRV and newer compilers quiet.
    #[allow(unused_unsafe)]
    // SAFETY: every x86-64 processor has CPUID; it only reads identification
    // registers.
    let max_leaf = unsafe { __cpuid(0) }.eax;
    if max_leaf < 7 {
        return false;
    }
    #[allow(unused_unsafe)]
    // SAFETY: as above; leaf 1 exists (max_leaf ≥ 7).
    let leaf1 = unsafe { __cpuid(1) };
    let osxsave = leaf1.ecx & (1 << 27) != 0;
    let avx = leaf1.ecx & (1 << 28) != 0;
    if !(osxsave && avx) {
        return false;
    }
    // SAFETY: OSXSAVE (CPUID.1:ECX bit 27) says the operating system has
    // enabled XGETBV, which then cannot fault; register 0 (XCR0) always exists.
    let xcr0 = unsafe { _xgetbv(0) };
    if xcr0 & 0b110 != 0b110 {
        // The OS does not save the XMM and YMM state: AVX is unusable.
        return false;
    }
    #[allow(unused_unsafe)]
    // SAFETY: as for leaf 0; leaf 7 exists (max_leaf ≥ 7).
    let leaf7 = unsafe { __cpuid_count(7, 0) };
    leaf7.ebx & (1 << 5) != 0
}

/// The layers `streams`, each as the scalar `Stream::scalar` computes it
/// (the same tiles in the same order, the same bits), by the AVX2 kernels
/// if this processor has them.
pub(super) fn layers(streams: &mut [Stream<'_, '_>], x: &[f32]) {
    if available() {
        // SAFETY: `available()` checked that the processor and the OS
        // support AVX2, the only feature `layers_avx2` enables.
        unsafe { layers_avx2(streams, x) }
    } else {
        streams.iter_mut().for_each(|s| s.scalar(x, false));
    }
}

/// `v[i] = tanh(v[i])` with [`crate::activation::tanh`], bit for bit.
pub(super) fn tanh_in_place(v: &mut [f32]) {
    if available() {
        // SAFETY: AVX2 checked by `available()`.
        unsafe { tanh_avx2(v) }
    } else {
        v.iter_mut().for_each(|o| *o = crate::activation::tanh(*o));
    }
}

/// Puts `t` into the first free slot of `slots` (a full `slots` cannot
/// happen: callers give at most one tile per slot).
#[inline(always)]
fn push<T, const N: usize>(slots: &mut [Option<T>; N], t: Option<T>) {
    if let Some(free) = slots.iter_mut().find(|s| s.is_none()) {
        *free = t;
    }
}

#[target_feature(enable = "avx2")]
fn layers_avx2(streams: &mut [Stream<'_, '_>], x: &[f32]) {
    let n = x.len();
    // Full tiles, four side by side, across the layers in order.
    let mut full: [Option<Tile<'_, '_, TILE>>; 4] = [None, None, None, None];
    for s in streams.iter_mut() {
        while let Some(t) = s.take::<TILE>(n) {
            push(&mut full, Some(t));
            if let [Some(_), Some(_), Some(_), Some(_)] = full {
                if let [Some(a), Some(b), Some(c), Some(d)] = core::mem::take(&mut full) {
                    mixed::<4, 0, 0, 0, 0>([a, b, c, d], [], [], [], [], x);
                }
            }
        }
    }
    // The partial tiles (at most one of each width per layer), three layers
    // at a time, together with the full tiles left over.
    for group in streams.chunks_mut(3) {
        let mut t8 = [None, None, None];
        let mut t4 = [None, None, None];
        let mut t2 = [None, None, None];
        let mut t1 = [None, None, None];
        for s in group.iter_mut() {
            push(&mut t8, s.take::<8>(n));
            push(&mut t4, s.take::<4>(n));
            push(&mut t2, s.take::<2>(n));
            push(&mut t1, s.take::<1>(n));
        }
        rest(core::mem::take(&mut full), t8, t4, t2, t1, x);
    }
}

type Slots<'a, 'o, const T: usize, const N: usize> = [Option<Tile<'a, 'o, T>>; N];

/// The tiles left after the groups of four full tiles: one loop for the
/// head shapes of the shipped networks, else one loop per width.
#[target_feature(enable = "avx2")]
fn rest(
    t16: Slots<'_, '_, 16, 4>,
    t8: Slots<'_, '_, 8, 3>,
    t4: Slots<'_, '_, 4, 3>,
    t2: Slots<'_, '_, 2, 3>,
    t1: Slots<'_, '_, 1, 3>,
    x: &[f32],
) {
    match (t16, t8, t4, t2, t1) {
        // K = 10, D = 2 (the paper's network): logits 8 + 2, means and
        // variances 16 + 4 each.
        (
            [Some(a), Some(b), None, None],
            [Some(c), None, None],
            [Some(d), Some(e), None],
            [Some(f), None, None],
            [None, None, None],
        ) => mixed::<2, 1, 2, 1, 0>([a, b], [c], [d, e], [f], [], x),
        // K = 10, D = 3: logits 8 + 2, means and variances 16 + 8 + 4 + 2 each.
        (
            [Some(a), Some(b), None, None],
            [Some(c), Some(d), Some(e)],
            [Some(f), Some(g), None],
            [Some(h), Some(i), Some(j)],
            [None, None, None],
        ) => mixed::<2, 3, 2, 3, 0>([a, b], [c, d, e], [f, g], [h, i, j], [], x),
        // K = 1, D = 2: logit 1, means and variances 2 each.
        (
            [None, None, None, None],
            [None, None, None],
            [None, None, None],
            [Some(a), Some(b), None],
            [Some(c), None, None],
        ) => mixed::<0, 0, 0, 2, 1>([], [], [], [a, b], [c], x),
        (t16, t8, t4, t2, t1) => {
            match t16 {
                [Some(a), Some(b), Some(c), Some(d)] => w16([a, b, c, d], x),
                [Some(a), Some(b), Some(c), None] => w16([a, b, c], x),
                [Some(a), Some(b), None, None] => w16([a, b], x),
                [Some(a), None, None, None] => w16([a], x),
                // `push` fills the slots from the front: no tile is left.
                _ => {}
            }
            macro_rules! by_count {
                ($f:ident, $slots:expr) => {
                    match $slots {
                        [Some(a), Some(b), Some(c)] => $f([a, b, c], x),
                        [Some(a), Some(b), None] => $f([a, b], x),
                        [Some(a), None, None] => $f([a], x),
                        _ => {}
                    }
                };
            }
            by_count!(w8, t8);
            by_count!(w4, t4);
            by_count!(w2, t2);
            by_count!(w1, t1);
        }
    }
}

// One width at a time (the generic shapes), `N` tiles side by side.
#[target_feature(enable = "avx2")]
fn w16<const N: usize>(t: [Tile<'_, '_, 16>; N], x: &[f32]) {
    mixed::<N, 0, 0, 0, 0>(t, [], [], [], [], x);
}
#[target_feature(enable = "avx2")]
fn w8<const N: usize>(t: [Tile<'_, '_, 8>; N], x: &[f32]) {
    mixed::<0, N, 0, 0, 0>([], t, [], [], [], x);
}
#[target_feature(enable = "avx2")]
fn w4<const N: usize>(t: [Tile<'_, '_, 4>; N], x: &[f32]) {
    mixed::<0, 0, N, 0, 0>([], [], t, [], [], x);
}
#[target_feature(enable = "avx2")]
fn w2<const N: usize>(t: [Tile<'_, '_, 2>; N], x: &[f32]) {
    mixed::<0, 0, 0, N, 0>([], [], [], t, [], x);
}
#[target_feature(enable = "avx2")]
fn w1<const N: usize>(t: [Tile<'_, '_, 1>; N], x: &[f32]) {
    mixed::<0, 0, 0, 0, N>([], [], [], [], t, x);
}
/// `A` tiles of 16 outputs, `B` of 8, `C` of 4, `D` of 2 and `E` of 1, all
/// reading `x`, in one pass over `j`: each output `acc = acc + w·x[j]`
/// (multiply, round, add, round) in increasing `j`, its sums in registers.
#[target_feature(enable = "avx2")]
#[inline]
fn mixed<const A: usize, const B: usize, const C: usize, const D: usize, const E: usize>(
    t16: [Tile<'_, '_, 16>; A],
    t8: [Tile<'_, '_, 8>; B],
    t4: [Tile<'_, '_, 4>; C],
    t2: [Tile<'_, '_, 2>; D],
    t1: [Tile<'_, '_, 1>; E],
    x: &[f32],
) {
    let mut a16 = [[_mm256_setzero_ps(); 2]; A];
    for (a, t) in a16.iter_mut().zip(&t16) {
        *a = load16(t.bias);
    }
    let mut a8 = [_mm256_setzero_ps(); B];
    for (a, t) in a8.iter_mut().zip(&t8) {
        *a = load8(t.bias);
    }
    let mut a4 = [_mm_setzero_ps(); C];
    for (a, t) in a4.iter_mut().zip(&t4) {
        *a = load4(t.bias);
    }
    let mut a2 = [_mm_setzero_ps(); D];
    for (a, t) in a2.iter_mut().zip(&t2) {
        *a = load2(t.bias);
    }
    let mut a1 = [0.0f32; E];
    for (a, t) in a1.iter_mut().zip(&t1) {
        let [b] = *t.bias;
        *a = b;
    }
    // Every tile's rows cut to exactly `x.len()` (they have that length by
    // construction), then split into pairs of inputs: the compiler sees that
    // the `get`s below cannot fail, and the loop has no branch but its own.
    let n = x.len();
    let (Some(r16), Some(r8), Some(r4), Some(r2), Some(r1)) =
        (rows_of(&t16, n), rows_of(&t8, n), rows_of(&t4, n), rows_of(&t2, n), rows_of(&t1, n))
    else {
        return;
    };
    // One input for every tile: `acc = acc + w·x[j]`, multiply then add.
    macro_rules! input {
        ($rows:ident, $get:expr, $xj:expr) => {{
            let xj: f32 = $xj;
            let v8 = _mm256_set1_ps(xj);
            let v4 = _mm256_castps256_ps128(v8);
            for ([lo, hi], $rows) in a16.iter_mut().zip(&r16) {
                if let Some(w) = $get {
                    let [w_lo, w_hi] = load16(w);
                    *lo = _mm256_add_ps(*lo, _mm256_mul_ps(w_lo, v8));
                    *hi = _mm256_add_ps(*hi, _mm256_mul_ps(w_hi, v8));
                }
            }
            for (a, $rows) in a8.iter_mut().zip(&r8) {
                if let Some(w) = $get {
                    *a = _mm256_add_ps(*a, _mm256_mul_ps(load8(w), v8));
                }
            }
            for (a, $rows) in a4.iter_mut().zip(&r4) {
                if let Some(w) = $get {
                    *a = _mm_add_ps(*a, _mm_mul_ps(load4(w), v4));
                }
            }
            for (a, $rows) in a2.iter_mut().zip(&r2) {
                if let Some(w) = $get {
                    // Lanes 2 and 3 hold 0·x[j], computed and discarded.
                    *a = _mm_add_ps(*a, _mm_mul_ps(load2(w), v4));
                }
            }
            for (a, $rows) in a1.iter_mut().zip(&r1) {
                if let Some(&[w]) = $get {
                    *a += w * xj;
                }
            }
        }};
    }
    // Two inputs per iteration (j, then j + 1) halve the loop overhead.
    let (x_pairs, x_odd) = x.as_chunks::<2>();
    for (p, &[x0, x1]) in x_pairs.iter().enumerate() {
        input!(rows, rows.as_chunks::<2>().0.get(p).map(|[w, _]| w), x0);
        input!(rows, rows.as_chunks::<2>().0.get(p).map(|[_, w]| w), x1);
    }
    if let Some(&xl) = x_odd.first() {
        input!(rows, rows.last(), xl);
    }
    for (a, t) in a16.iter().zip(t16) {
        store16(t.out, *a);
    }
    for (a, t) in a8.iter().zip(t8) {
        store8(t.out, *a);
    }
    for (a, t) in a4.iter().zip(t4) {
        store4(t.out, *a);
    }
    for (a, t) in a2.iter().zip(t2) {
        let mut lanes = [0.0f32; 4];
        store4(&mut lanes, *a);
        *t.out = [lanes[0], lanes[1]];
    }
    for (&a, t) in a1.iter().zip(t1) {
        *t.out = [a];
    }
}

/// The rows of each tile, cut to `n`; `None` if one has fewer (which the
/// tiles' construction rules out).
#[inline(always)]
fn rows_of<'a, const T: usize, const N: usize>(tiles: &[Tile<'a, '_, T>; N], n: usize) -> Option<[&'a [[f32; T]]; N]> {
    let mut rows: [&[[f32; T]]; N] = [&[]; N];
    for (r, t) in rows.iter_mut().zip(tiles) {
        *r = t.rows.get(..n)?;
    }
    Some(rows)
}

#[target_feature(enable = "avx2")]
fn tanh_avx2(v: &mut [f32]) {
    let (chunks, rest) = v.as_chunks_mut::<8>();
    for c in chunks {
        let t = tanh8(load8(c));
        store8(c, t);
    }
    for o in rest {
        *o = crate::activation::tanh(*o);
    }
}

/// [`crate::activation::tanh`] of eight lanes, the same operations in the
/// same order.
#[target_feature(enable = "avx2")]
#[inline]
fn tanh8(x: __m256) -> __m256 {
    use crate::activation::TANH_CLAMP;
    use crate::activation::{A1, A11, A13, A3, A5, A7, A9, B0, B2, B4, B6};
    // `x.clamp(−c, c)`: `vmaxps(a, b)` is `a > b ? a : b` and `vminps(a, b)`
    // is `a < b ? a : b`, so a NaN `x` (the second operand) comes through.
    let x = _mm256_min_ps(_mm256_set1_ps(TANH_CLAMP), _mm256_max_ps(_mm256_set1_ps(-TANH_CLAMP), x));
    let x2 = _mm256_mul_ps(x, x);
    let mut p = _mm256_set1_ps(A13);
    for c in [A11, A9, A7, A5, A3, A1] {
        p = mul_add(p, x2, c);
    }
    p = _mm256_mul_ps(p, x);
    let mut q = _mm256_set1_ps(B6);
    for c in [B4, B2, B0] {
        q = mul_add(q, x2, c);
    }
    _mm256_div_ps(p, q)
}

/// `p·x + c`, rounded after the multiply and after the add (not fused).
#[target_feature(enable = "avx2")]
#[inline]
fn mul_add(p: __m256, x: __m256, c: f32) -> __m256 {
    _mm256_add_ps(_mm256_mul_ps(p, x), _mm256_set1_ps(c))
}

// Loads and stores. Unaligned forms: the arrays are `f32`-aligned only.

#[target_feature(enable = "avx")]
#[inline]
fn load16(a: &[f32; 16]) -> [__m256; 2] {
    // SAFETY: `a` holds 16 readable `f32`; `loadu` needs no alignment.
    unsafe { [_mm256_loadu_ps(a.as_ptr()), _mm256_loadu_ps(a.as_ptr().add(8))] }
}

#[target_feature(enable = "avx")]
#[inline]
fn load8(a: &[f32; 8]) -> __m256 {
    // SAFETY: `a` holds 8 readable `f32`; `loadu` needs no alignment.
    unsafe { _mm256_loadu_ps(a.as_ptr()) }
}

#[target_feature(enable = "avx")]
#[inline]
fn load4(a: &[f32; 4]) -> __m128 {
    // SAFETY: `a` holds 4 readable `f32`; `loadu` needs no alignment.
    unsafe { _mm_loadu_ps(a.as_ptr()) }
}

#[target_feature(enable = "avx")]
#[inline]
fn load2(a: &[f32; 2]) -> __m128 {
    let [a0, a1] = *a;
    _mm_setr_ps(a0, a1, 0.0, 0.0)
}

#[target_feature(enable = "avx")]
#[inline]
fn store16(out: &mut [f32; 16], v: [__m256; 2]) {
    let [lo, hi] = v;
    // SAFETY: `out` holds 16 writable `f32`; `storeu` needs no alignment.
    unsafe {
        _mm256_storeu_ps(out.as_mut_ptr(), lo);
        _mm256_storeu_ps(out.as_mut_ptr().add(8), hi);
    }
}

#[target_feature(enable = "avx")]
#[inline]
fn store8(out: &mut [f32; 8], v: __m256) {
    // SAFETY: `out` holds 8 writable `f32`; `storeu` needs no alignment.
    unsafe { _mm256_storeu_ps(out.as_mut_ptr(), v) }
}

#[target_feature(enable = "avx")]
#[inline]
fn store4(out: &mut [f32; 4], v: __m128) {
    // SAFETY: `out` holds 4 writable `f32`; `storeu` needs no alignment.
    unsafe { _mm_storeu_ps(out.as_mut_ptr(), v) }
}

#[cfg(test)]
mod tests {
    /// The hand-written CPUID/XGETBV check agrees with the standard
    /// library's (which also asks the OS for the YMM state).
    #[test]
    fn detection_agrees_with_std() {
        assert_eq!(super::detect(), std::arch::is_x86_feature_detected!("avx2"));
    }
}
