//! The f32 dense tile in hand-scheduled VFP assembly, for Cortex-M4F/M7 with
//! the hard-float ABI (`thumbv7em-none-eabihf`; the build script sets
//! `cfg(mdn_vfp)` there). Everywhere else, and for tiles of fewer than 8
//! outputs, the portable `tile` of the `kernel` module runs, and it stays the
//! reference.
//!
//! # What it computes
//!
//! One tile of `T` = 16 or 8 outputs: `acc[i] = bias[i]`, then for each input
//! `j` in increasing order `acc[i] = acc[i] + w(j, i)·x[j]` with `VMLA.F32`,
//! which rounds the product before the add (it is not the fused `VFMA`), so
//! every output is the portable kernel's, bit for bit: the same operations in
//! the same order. LLVM itself emits `VMLA` for the portable loop.
//!
//! # Why assembly
//!
//! The tiled layout stores a tile's `T` weights of one input contiguously. One
//! `VLDMIA` loads 8 of them into registers, so an input costs 1 load of `x[j]`,
//! `T / 8` loads of weights and `T` multiply-adds: 21 instructions for 16
//! multiply-adds with the loop's `SUBS`/`BNE`, against LLVM's one `VLDR` per
//! weight (docs/performance.md has both counts).
//!
//! # Safety
//!
//! This module's two `asm!` blocks are, with the `SMLAD` kernel, the crate's
//! only `unsafe` code. [`tile`] checks the lengths first: `bias` and `out`
//! hold `T` values, `w` holds `T · n` and `x` holds `n ≥ 1`, and the loop reads
//! exactly `n` inputs and `T · n` weights and writes the `T` outputs; `f32`
//! slices are word-aligned, as `VLDM`/`VSTM` need. The blocks declare every
//! FPU register they use as clobbered (the compiler saves the callee-saved
//! ones), use no stack, and change no FPSCR mode bits.
#![allow(unsafe_code)]

/// One tile with the portable `tile`'s result, when `out.len()` is 16 or 8
/// and the lengths fit (see the module docs); returns `false`, having written
/// nothing, otherwise.
#[inline(always)]
pub(crate) fn tile(w: &[f32], bias: &[f32], x: &[f32], out: &mut [f32]) -> bool {
    let t = out.len();
    let n = x.len();
    if n == 0 || bias.len() != t || t.checked_mul(n) != Some(w.len()) {
        return false;
    }
    match t {
        16 => tile16(w, bias, x, out),
        8 => tile8(w, bias, x, out),
        _ => return false,
    }
    true
}

/// 16 outputs: accumulators s0–s15, `x[j]` in s16, weights in s17–s24.
#[inline(always)]
fn tile16(w: &[f32], bias: &[f32], x: &[f32], out: &mut [f32]) {
    // SAFETY: see the module docs; `tile` checked `bias.len() == out.len() ==
    // 16`, `w.len() == 16 · x.len()` and `x.len() ≥ 1`, which is what the
    // loop reads and writes.
    unsafe {
        core::arch::asm!(
            "vldmia {bias}, {{s0-s15}}",
            "2:",
            "vldmia {x}!, {{s16}}",
            "vldmia {w}!, {{s17-s24}}",
            "vmla.f32 s0, s17, s16",
            "vmla.f32 s1, s18, s16",
            "vmla.f32 s2, s19, s16",
            "vmla.f32 s3, s20, s16",
            "vmla.f32 s4, s21, s16",
            "vmla.f32 s5, s22, s16",
            "vmla.f32 s6, s23, s16",
            "vmla.f32 s7, s24, s16",
            "vldmia {w}!, {{s17-s24}}",
            "vmla.f32 s8, s17, s16",
            "vmla.f32 s9, s18, s16",
            "vmla.f32 s10, s19, s16",
            "vmla.f32 s11, s20, s16",
            "vmla.f32 s12, s21, s16",
            "vmla.f32 s13, s22, s16",
            "vmla.f32 s14, s23, s16",
            "vmla.f32 s15, s24, s16",
            "subs {n}, {n}, #1",
            "bne 2b",
            "vstmia {out}, {{s0-s15}}",
            bias = in(reg) bias.as_ptr(),
            out = in(reg) out.as_mut_ptr(),
            x = inout(reg) x.as_ptr() => _,
            w = inout(reg) w.as_ptr() => _,
            n = inout(reg) x.len() => _,
            out("s0") _,
            out("s1") _,
            out("s2") _,
            out("s3") _,
            out("s4") _,
            out("s5") _,
            out("s6") _,
            out("s7") _,
            out("s8") _,
            out("s9") _,
            out("s10") _,
            out("s11") _,
            out("s12") _,
            out("s13") _,
            out("s14") _,
            out("s15") _,
            out("s16") _,
            out("s17") _,
            out("s18") _,
            out("s19") _,
            out("s20") _,
            out("s21") _,
            out("s22") _,
            out("s23") _,
            out("s24") _,
            options(nostack),
        );
    }
}

/// 8 outputs: accumulators s0–s7, `x[j]` in s8, weights in s9–s16.
#[inline(always)]
fn tile8(w: &[f32], bias: &[f32], x: &[f32], out: &mut [f32]) {
    // SAFETY: as in `tile16`, for 8 outputs.
    unsafe {
        core::arch::asm!(
            "vldmia {bias}, {{s0-s7}}",
            "2:",
            "vldmia {x}!, {{s8}}",
            "vldmia {w}!, {{s9-s16}}",
            "vmla.f32 s0, s9, s8",
            "vmla.f32 s1, s10, s8",
            "vmla.f32 s2, s11, s8",
            "vmla.f32 s3, s12, s8",
            "vmla.f32 s4, s13, s8",
            "vmla.f32 s5, s14, s8",
            "vmla.f32 s6, s15, s8",
            "vmla.f32 s7, s16, s8",
            "subs {n}, {n}, #1",
            "bne 2b",
            "vstmia {out}, {{s0-s7}}",
            bias = in(reg) bias.as_ptr(),
            out = in(reg) out.as_mut_ptr(),
            x = inout(reg) x.as_ptr() => _,
            w = inout(reg) w.as_ptr() => _,
            n = inout(reg) x.len() => _,
            out("s0") _,
            out("s1") _,
            out("s2") _,
            out("s3") _,
            out("s4") _,
            out("s5") _,
            out("s6") _,
            out("s7") _,
            out("s8") _,
            out("s9") _,
            out("s10") _,
            out("s11") _,
            out("s12") _,
            out("s13") _,
            out("s14") _,
            out("s15") _,
            out("s16") _,
            options(nostack),
        );
    }
}
