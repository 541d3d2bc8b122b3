//! The dense kernels that run on this core against their portable
//! references, on random layers, bit for bit: the integer one ([`dense_q`]:
//! the `SMLAD` assembly on Armv7E-M, where a layer is word-aligned) against
//! [`dense_q_portable`], and the f32 one ([`dense`]: VFP assembly tiles on
//! `thumbv7em-none-eabihf`) against [`dense_portable`].

use mdn_core::__kernels::{dense, dense_portable, dense_q, dense_q_portable};
use ualfd_test_vectors::rng::SplitMix64;

/// Most inputs of a random layer.
pub const MAX_INPUTS: usize = 300;
/// Most outputs of a random layer.
pub const MAX_OUTPUTS: usize = 9;

/// What [`compare_random_layers`] found.
#[derive(Clone, Copy, Debug, Default)]
pub struct KernelCheck {
    /// Layers compared.
    pub layers: u32,
    /// Layers with at least one output that differs.
    pub mismatches: u32,
    /// Layers with extreme values: for the integer kernel, at the loader's
    /// no-overflow bound (largest weights, inputs at ±2^15); for the f32 one,
    /// values from subnormal to 2^40.
    pub extreme: u32,
    /// Layers given a slice that starts off a word boundary (the kernel must
    /// fall back to the portable loop there).
    pub unaligned: u32,
}

/// Word-aligned storage, so that an offset of one `i16` is the only thing
/// that makes a slice unaligned.
#[repr(C, align(4))]
struct Aligned<const N: usize>([i16; N]);

/// Compares the two kernels on `layers` random layers of 1…[`MAX_INPUTS`]
/// inputs (odd counts included) and 1…[`MAX_OUTPUTS`] outputs: a third with
/// random weights and inputs, a third at the no-overflow bound
/// `Σ|w|·2^15 + |b| ≤ 2^31 − 1` with every product at its largest, and a
/// sixth shifted off the word boundary.
pub fn compare_random_layers(seed: u64, layers: u32) -> KernelCheck {
    let mut rng = SplitMix64(seed);
    let mut w = Aligned([0i16; MAX_INPUTS * MAX_OUTPUTS + 2]);
    let mut x = Aligned([0i16; MAX_INPUTS + 2]);
    let mut bias = [0i32; MAX_OUTPUTS];
    let mut check = KernelCheck::default();
    for layer in 0..layers {
        let n = 1 + (rng.next_u64() % MAX_INPUTS as u64) as usize;
        let m = 1 + (rng.next_u64() % MAX_OUTPUTS as u64) as usize;
        let extreme = layer % 3 == 1;
        let shift = usize::from(layer % 6 == 5);
        let (ws, xs) = (&mut w.0[shift..shift + n * m], &mut x.0[shift..shift + n]);
        if extreme {
            // |w| = c with n·c·2^15 ≤ 2^31 − 1, x = ±2^15 with the weight's
            // sign flipped, so every product is +c·2^15 (or all −c·2^15).
            let c = ((i32::MAX as u32 >> 15) / n as u32).min(32767) as i16;
            let down = rng.next_u64() & 1 == 1;
            for (i, row) in ws.chunks_exact_mut(n).enumerate() {
                let headroom = i32::MAX - (n as i32) * i32::from(c) * 32768;
                bias[i] = if down { -headroom } else { headroom };
                for (j, v) in row.iter_mut().enumerate() {
                    *v = if (rng.next_u64() >> (j % 64)) & 1 == 1 { c } else { -c };
                }
            }
            for (j, xj) in xs.iter_mut().enumerate() {
                // Sign of row 0's weight decides; other rows get mixed signs.
                let positive = (ws[j] > 0) != down;
                *xj = if positive { i16::MAX } else { i16::MIN };
            }
            // i16::MAX is 2^15 − 1, i16::MIN is −2^15: either way |product| ≤ c·2^15.
            check.extreme += 1;
        } else {
            for v in ws.iter_mut() {
                *v = rng.next_u64() as i16 / 128;
            }
            for xj in xs.iter_mut() {
                *xj = rng.next_u64() as i16;
            }
            for b in bias.iter_mut().take(m) {
                *b = (rng.next_u64() as i32) >> 4;
            }
        }
        check.unaligned += shift as u32;
        let mut fast = [0i32; MAX_OUTPUTS];
        let mut portable = [0i32; MAX_OUTPUTS];
        dense_q(ws, &bias[..m], xs, &mut fast[..m]);
        dense_q_portable(ws, &bias[..m], xs, &mut portable[..m]);
        check.layers += 1;
        if fast[..m] != portable[..m] {
            check.mismatches += 1;
        }
    }
    check
}

/// Most outputs of a random f32 layer: two 16-wide tiles and every narrower one.
pub const MAX_OUTPUTS_F32: usize = 47;
/// Most inputs of a random f32 layer.
pub const MAX_INPUTS_F32: usize = 64;

/// A random `f32` whose exponent spans subnormals to 2^40, either sign.
fn wide_f32(rng: &mut SplitMix64) -> f32 {
    let r = rng.next_u64();
    let exponent = ((r >> 32) % 168) as u32; // biased 0..=167: subnormal..2^40
    f32::from_bits(((r as u32) & 0x807F_FFFF) | (exponent << 23))
}

/// Compares [`dense`] with [`dense_portable`] on `layers` random layers of
/// 1…[`MAX_INPUTS_F32`] inputs and 1…[`MAX_OUTPUTS_F32`] outputs (so every
/// tile width occurs), half with values of every magnitude from subnormal to
/// 2^40 (products overflow to ±∞ and sums to NaN in some), half uniform in
/// ±1. Outputs are compared as bits. The `unaligned` count stays 0 (f32
/// slices are always word-aligned).
pub fn compare_random_f32_layers(seed: u64, layers: u32) -> KernelCheck {
    let mut rng = SplitMix64(seed);
    let mut w = [0.0f32; MAX_INPUTS_F32 * MAX_OUTPUTS_F32];
    let mut x = [0.0f32; MAX_INPUTS_F32];
    let mut bias = [0.0f32; MAX_OUTPUTS_F32];
    let mut check = KernelCheck::default();
    for layer in 0..layers {
        let n = 1 + (rng.next_u64() % MAX_INPUTS_F32 as u64) as usize;
        let m = 1 + (rng.next_u64() % MAX_OUTPUTS_F32 as u64) as usize;
        let extreme = layer % 2 == 1;
        let draw = |rng: &mut SplitMix64| if extreme { wide_f32(rng) } else { rng.uniform(-1.0, 1.0) };
        for v in w[..n * m].iter_mut().chain(x[..n].iter_mut()).chain(bias[..m].iter_mut()) {
            *v = draw(&mut rng);
        }
        check.extreme += u32::from(extreme);
        let mut fast = [0.0f32; MAX_OUTPUTS_F32];
        let mut portable = [0.0f32; MAX_OUTPUTS_F32];
        dense(&w[..n * m], &bias[..m], &x[..n], &mut fast[..m]);
        dense_portable(&w[..n * m], &bias[..m], &x[..n], &mut portable[..m]);
        check.layers += 1;
        if fast[..m].iter().zip(&portable[..m]).any(|(a, b)| a.to_bits() != b.to_bits()) {
            check.mismatches += 1;
        }
    }
    check
}
