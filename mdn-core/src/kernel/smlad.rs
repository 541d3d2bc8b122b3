//! The integer dense kernel in hand-scheduled `SMLAD` assembly, for cores
//! with the Armv7E-M DSP extension (Cortex-M4/M7: every `thumbv7em-*`
//! target; the build script sets `cfg(mdn_smlad)` for them). Everywhere else
//! [`crate::fixed::kernel::dense_q_portable`] runs, and it stays the reference.
//!
//! # What it computes
//!
//! Exactly [`crate::fixed::kernel::dense_q_portable`]: `out[i] = bias[i] + Σ_j
//! w(j, i)·x[j]` in `i32`. `SMLAD acc, a, b, acc` adds `a.lo·b.lo + a.hi·b.hi`
//! (signed 16 × 16 products of the two halves) to `acc` modulo 2^32, which is
//! the portable kernel's `wrapping_add` of the same products; integer sums
//! do not depend on their order, so the bits are identical for every input.
//! The loader's no-overflow bound makes every partial sum exact anyway.
//!
//! # When it runs
//!
//! Only for layers whose weights and inputs start on a 4-byte boundary and
//! have an even input count (then every row of `w` starts on one too), and
//! whose slice lengths are exactly those of an `x.len() × out.len()` layer:
//! `LDRD` faults on an unaligned address on every Armv7-M core. Otherwise
//! [`dense_q`] returns `false` and the caller runs the portable kernel.
//! `QNetwork` and `QScratch` are `repr(C)` with every `i16` array after an
//! `i32` one, so their weights and activations are aligned; the paper
//! network's first layer (7 inputs) is the one layer that takes the portable
//! path.
//!
//! # Shape of the loop
//!
//! Two outputs per pass over `x`, so each 32-bit load of an input pair
//! serves both; eight inputs per iteration: 6 `LDRD` (two words each), 8
//! `SMLAD` (two multiply-adds each), `SUBS`, `BNE` — 16 instructions for 32
//! multiply-adds. Input pairs left over (up to three) go one at a time.
//!
//! # Safety
//!
//! This module is the crate's only `unsafe` code on Arm: one `asm!` block.
//! Its pointers come from slices whose lengths are checked first (each row
//! holds `n` values, `x` holds `n`), the loop reads `n / 2` words from each
//! and writes nothing to memory, and alignment is checked before the call.
#![allow(unsafe_code)]

use super::dot::dot;

/// Whether `s` starts on a 4-byte boundary.
#[inline(always)]
fn word_aligned(s: &[i16]) -> bool {
    s.as_ptr().align_offset(4) == 0
}

/// The `SMLAD` kernel with [`crate::fixed::kernel::dense_q`]'s contract. Returns
/// `false`, having written nothing, when the layer does not meet the module
/// docs' conditions; `true` when every output was computed.
#[inline]
pub(crate) fn dense_q(w: &[i16], bias: &[i32], x: &[i16], out: &mut [i32]) -> bool {
    let n = x.len();
    let m = out.len();
    if n == 0 || !n.is_multiple_of(2) || bias.len() != m || n.checked_mul(m) != Some(w.len()) {
        return false;
    }
    if !word_aligned(w) || !word_aligned(x) {
        return false;
    }
    let Some(row_pair) = n.checked_mul(2) else { return false };
    let (out2, out_rest) = out.as_chunks_mut::<2>();
    let (bias2, bias_rest) = bias.as_chunks::<2>();
    let mut rows = w.chunks_exact(row_pair);
    for ((o, b), pair) in out2.iter_mut().zip(bias2).zip(&mut rows) {
        let (r0, r1) = pair.split_at_checked(n).unwrap_or((pair, &[]));
        *o = dot2(r0, r1, x, *b);
    }
    for ((o, &b), row) in out_rest.iter_mut().zip(bias_rest).zip(rows.remainder().chunks_exact(n)) {
        *o = dot(row, x, b);
    }
    true
}

/// `[acc0 + Σ w0[j]·x[j], acc1 + Σ w1[j]·x[j]]`. The caller guarantees
/// `w0.len() == w1.len() == x.len()`, even, and all three word-aligned.
#[inline(always)]
fn dot2(w0: &[i16], w1: &[i16], x: &[i16], bias: [i32; 2]) -> [i32; 2] {
    let pairs = x.len().min(w0.len()).min(w1.len()) / 2;
    let [mut acc0, mut acc1] = bias;
    // SAFETY: `x`, `w0` and `w1` each hold at least `2 · pairs` `i16`s
    // (`pairs` is their shortest length over two), so the `4 · quads + rest
    // = pairs` words the loops read lie inside them; the pointers are
    // word-aligned (checked by the caller), as `LDRD` and `LDR` need. The
    // block writes no memory and uses no stack; it changes only its
    // operands and the flags (`SUBS`, and `SMLAD`'s sticky Q bit, which no
    // Rust code reads).
    unsafe {
        core::arch::asm!(
            "cmp {quads}, #0",
            "beq 2f",
            "1:",
            "ldrd {x0}, {x1}, [{x}], #8",
            "ldrd {a0}, {a1}, [{w0}], #8",
            "smlad {acc0}, {a0}, {x0}, {acc0}",
            "smlad {acc0}, {a1}, {x1}, {acc0}",
            "ldrd {a0}, {a1}, [{w1}], #8",
            "smlad {acc1}, {a0}, {x0}, {acc1}",
            "smlad {acc1}, {a1}, {x1}, {acc1}",
            "ldrd {x0}, {x1}, [{x}], #8",
            "ldrd {a0}, {a1}, [{w0}], #8",
            "smlad {acc0}, {a0}, {x0}, {acc0}",
            "smlad {acc0}, {a1}, {x1}, {acc0}",
            "ldrd {a0}, {a1}, [{w1}], #8",
            "smlad {acc1}, {a0}, {x0}, {acc1}",
            "smlad {acc1}, {a1}, {x1}, {acc1}",
            "subs {quads}, {quads}, #1",
            "bne 1b",
            "2:",
            "cmp {rest}, #0",
            "beq 4f",
            "3:",
            "ldr {x0}, [{x}], #4",
            "ldr {a0}, [{w0}], #4",
            "smlad {acc0}, {a0}, {x0}, {acc0}",
            "ldr {a0}, [{w1}], #4",
            "smlad {acc1}, {a0}, {x0}, {acc1}",
            "subs {rest}, {rest}, #1",
            "bne 3b",
            "4:",
            x = inout(reg) x.as_ptr() => _,
            w0 = inout(reg) w0.as_ptr() => _,
            w1 = inout(reg) w1.as_ptr() => _,
            quads = inout(reg) pairs / 4 => _,
            rest = inout(reg) pairs % 4 => _,
            acc0 = inout(reg) acc0,
            acc1 = inout(reg) acc1,
            x0 = out(reg) _,
            x1 = out(reg) _,
            a0 = out(reg) _,
            a1 = out(reg) _,
            options(nostack, readonly),
        );
    }
    [acc0, acc1]
}
