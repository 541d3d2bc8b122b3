//! Dense-layer kernels, `y = Wᵀx + b` (optionally followed by tanh), and the
//! tiled weight layout they read.
//!
//! The weights are in the tiled layout of [`crate::layout`]: a pass over a
//! tile of up to 16 outputs streams contiguous memory once and keeps the
//! tile's sums in registers.
//!
//! # Summation order (why results are bit-identical across targets)
//!
//! Every output is computed as
//!
//! ```text
//! acc = b[i];  for j in 0..N { acc = acc + w(j, i) · x[j] }   // multiply, round, add, round
//! ```
//!
//! strictly in increasing `j`, never fused. Rust keeps this order (no
//! fast-math and no contraction into FMA), so the host and every Cortex-M
//! build produce the same bits.
//!
//! # Two implementations, one result
//!
//! [`Isa::Scalar`] is the portable code below. [`Isa::Avx2`] (x86-64, chosen
//! at run time by [`Isa::detect`]) is the `avx2` submodule: eight outputs per
//! 256-bit register, several tiles (of one layer or of the three heads) side
//! by side so that their independent sums overlap in the pipeline, and tanh
//! eight at a time. It keeps every output's order above, with a separate
//! multiply and add (`vmulps` then `vaddps`, never `vfmadd`), and its tanh is
//! [`crate::activation::tanh`] operation for operation, so both give the
//! same bits; the tests compare them on every golden vector. [`Isa::Vfp`]
//! (Cortex-M4F/M7 with the hard-float ABI, `cfg(mdn_vfp)` from the build
//! script) runs tiles of 16 and 8 outputs in VFP assembly (`kernel/vfp.rs`: one
//! `VLDM` loads 8 weights) with the same operations in the same order; the
//! qemu-cortex-m firmware compares it with the scalar kernel on the target.
//!
//! # No panics
//!
//! The kernels split slices with checked operations instead of indexing. If
//! `w`, `bias` or `out` is shorter than `N`·`M`, `M`, `M` (`N` = `x.len()`), the kernel stops at
//! the first tile that does not fit and leaves the remaining outputs untouched
//! (which outputs were computed is then unspecified); the network type makes
//! the lengths exact at compile time, so this never happens there.

use crate::layout::TILE;

// The instruction-set kernels, one module each, all here: AVX2 (x86-64,
// chosen at run time), the M4F's VFP tiles (`cfg(mdn_vfp)`) and the
// integer `SMLAD` kernel of the fixed-point path (`cfg(mdn_smlad)`), beside
// the portable integer dot product they and the fixed-point portable kernel
// share. Each is tested bit for bit against the portable kernel.
#[cfg(target_arch = "x86_64")]
// The crate's only unsafe code: CPUID, the entry into the AVX2 functions, and
// their vector loads and stores, each block with its `// SAFETY:` comment.
#[allow(unsafe_code)]
mod avx2;
pub(crate) mod dot;
#[cfg(mdn_smlad)]
pub(crate) mod smlad;
#[cfg(mdn_vfp)]
mod vfp;

/// Which implementation of the f32 dense kernels runs. Both give the same
/// bits (see the module docs); only the speed differs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// The portable kernels: what every Cortex-M build runs, and what LLVM
    /// vectorises with SSE2 on a baseline x86-64 build.
    Scalar,
    /// The hand-written AVX2 kernels (x86-64 only). Asked for where the
    /// processor or the operating system lacks AVX2, the scalar ones run.
    Avx2,
    /// The scalar kernels with their 16- and 8-output tiles in VFP assembly
    /// (`thumbv7em-none-eabihf` only; elsewhere the scalar ones run).
    Vfp,
}

impl Isa {
    /// The fastest implementation this processor runs: AVX2 where CPUID and
    /// the operating system's saved register state (XCR0) allow it, else
    /// scalar. Detected once, then read from a cached atomic.
    #[inline]
    pub fn detect() -> Isa {
        if Isa::Avx2.is_available() {
            Isa::Avx2
        } else if Isa::Vfp.is_available() {
            Isa::Vfp
        } else {
            Isa::Scalar
        }
    }

    /// Whether this processor can run `self` (always true for `Scalar`).
    #[inline]
    pub fn is_available(self) -> bool {
        match self {
            Isa::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => avx2::available(),
            #[cfg(not(target_arch = "x86_64"))]
            Isa::Avx2 => false,
            Isa::Vfp => cfg!(mdn_vfp),
        }
    }
}

/// `out[i] = Σ_j w(j, i)·x[j] + bias[i]`, `w` in the tiled layout of an
/// `x.len() × bias.len()` layer.
#[inline]
pub fn dense(w: &[f32], bias: &[f32], x: &[f32], out: &mut [f32]) {
    dense_with(Isa::detect(), w, bias, x, out);
}

/// `out[i] = tanh(Σ_j w(j, i)·x[j] + bias[i])`, with [`crate::activation::tanh`].
#[inline]
pub fn dense_tanh(w: &[f32], bias: &[f32], x: &[f32], out: &mut [f32]) {
    dense_tanh_with(Isa::detect(), w, bias, x, out);
}

/// [`dense`] by the portable scalar kernel ([`Isa::Scalar`]) on every
/// target: the reference the hand-written kernels are tested against.
pub fn dense_portable(w: &[f32], bias: &[f32], x: &[f32], out: &mut [f32]) {
    dense_with(Isa::Scalar, w, bias, x, out);
}

/// [`dense`] by the implementation `isa`.
#[inline]
pub fn dense_with(isa: Isa, w: &[f32], bias: &[f32], x: &[f32], out: &mut [f32]) {
    layer(isa, w, bias, x, out, false);
}

/// [`dense_tanh`] by the implementation `isa`.
#[inline]
pub fn dense_tanh_with(isa: Isa, w: &[f32], bias: &[f32], x: &[f32], out: &mut [f32]) {
    layer(isa, w, bias, x, out, true);
}

#[inline]
fn layer(isa: Isa, w: &[f32], bias: &[f32], x: &[f32], out: &mut [f32], tanh: bool) {
    let total = out.len();
    let mut s = Stream { w, bias, out: &mut *out };
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => avx2::layers(core::slice::from_mut(&mut s), x),
        _ => s.scalar(x, isa == Isa::Vfp),
    }
    // Outputs computed: all but what is left in the stream.
    let done = total.saturating_sub(s.out.len());
    let Some(computed) = out.get_mut(..done) else { return };
    if tanh {
        match isa {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => avx2::tanh_in_place(computed),
            // The activation runs as its own loop so its constants stay in registers.
            _ => computed.iter_mut().for_each(|o| *o = crate::activation::tanh(*o)),
        }
    }
}

/// Three layers that read the same input (the network's heads), each as
/// [`dense`] of its own `w`, `bias` and `out`. The AVX2 kernels run the
/// tiles of all three side by side, the scalar ones one layer after the
/// other; every output's sum is the same either way.
#[inline]
pub(crate) fn dense3(isa: Isa, layers: [(&[f32], &[f32], &mut [f32]); 3], x: &[f32]) {
    let mut streams = layers.map(|(w, bias, out)| Stream { w, bias, out });
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => avx2::layers(&mut streams, x),
        _ => streams.iter_mut().for_each(|s| s.scalar(x, isa == Isa::Vfp)),
    }
}

/// What is left of a layer's weights, biases and outputs.
struct Stream<'a, 'o> {
    w: &'a [f32],
    bias: &'a [f32],
    out: &'o mut [f32],
}

/// One tile of width `T`: `rows[j]` holds the weights from input `j` to the
/// `T` outputs (`rows.len()` = the number of inputs).
struct Tile<'a, 'o, const T: usize> {
    rows: &'a [[f32; T]],
    bias: &'a [f32; T],
    out: &'o mut [f32; T],
}

impl<'a, 'o> Stream<'a, 'o> {
    /// The next tile of width `T` of a layer of `inputs` inputs, if the
    /// weights, the biases and the outputs left all hold one.
    #[inline(always)]
    fn take<const T: usize>(&mut self, inputs: usize) -> Option<Tile<'a, 'o, T>> {
        let tile_len = T.checked_mul(inputs)?;
        let (bias, bias_rest) = self.bias.split_first_chunk::<T>()?;
        let (w, w_rest) = self.w.split_at_checked(tile_len)?;
        if self.out.len() < T {
            return None;
        }
        let (out, out_rest) = core::mem::take(&mut self.out).split_first_chunk_mut::<T>()?;
        self.bias = bias_rest;
        self.w = w_rest;
        self.out = out_rest;
        Some(Tile { rows: w.as_chunks::<T>().0, bias, out })
    }

    /// The whole layer by the scalar kernel: tiles of [`TILE`] while they
    /// fit, then one each of 8, 4, 2 and 1 where it fits (the layout's order).
    /// With `vfp`, the tiles of 16 and 8 run in VFP assembly where the
    /// target has it.
    #[inline(always)]
    fn scalar(&mut self, x: &[f32], vfp: bool) {
        while let Some(t) = self.take::<TILE>(x.len()) {
            vfp_or_tile(t, x, vfp);
        }
        if let Some(t) = self.take::<8>(x.len()) {
            vfp_or_tile(t, x, vfp);
        }
        if let Some(t) = self.take::<4>(x.len()) {
            *t.out = tile(t.rows, t.bias, x);
        }
        if let Some(t) = self.take::<2>(x.len()) {
            *t.out = tile(t.rows, t.bias, x);
        }
        if let Some(t) = self.take::<1>(x.len()) {
            *t.out = tile(t.rows, t.bias, x);
        }
    }
}

/// One tile by the VFP assembly if `vfp` and the target has it (tiles of 16
/// and 8), else by [`tile`].
#[inline(always)]
#[cfg_attr(not(mdn_vfp), allow(unused_variables))]
fn vfp_or_tile<const T: usize>(t: Tile<'_, '_, T>, x: &[f32], vfp: bool) {
    #[cfg(mdn_vfp)]
    if vfp && vfp::tile(t.rows.as_flattened(), t.bias, x, t.out) {
        return;
    }
    *t.out = tile(t.rows, t.bias, x);
}

/// One tile: `rows[j]` holds the weights from input `j` to the `T` outputs.
#[inline(always)]
fn tile<const T: usize>(rows: &[[f32; T]], bias: &[f32; T], x: &[f32]) -> [f32; T] {
    let mut acc = *bias;
    // Two inputs per iteration (in order: j, then j + 1) halve the loop
    // overhead; the odd input, if any, follows.
    let (row_pairs, row_rest) = rows.as_chunks::<2>();
    let (x_pairs, x_rest) = x.as_chunks::<2>();
    for ([w0, w1], [x0, x1]) in row_pairs.iter().zip(x_pairs) {
        for ((a, &v0), &v1) in acc.iter_mut().zip(w0).zip(w1) {
            *a += v0 * x0;
            *a += v1 * x1;
        }
    }
    for (w, &xj) in row_rest.iter().zip(x_rest) {
        for (a, &v) in acc.iter_mut().zip(w) {
            *a += v * xj;
        }
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::tiled_index;

    /// The VFP kernels exist only where they are built, the scalar ones everywhere.
    #[test]
    fn availability_follows_the_build() {
        assert!(Isa::Scalar.is_available());
        assert_eq!(Isa::Vfp.is_available(), cfg!(mdn_vfp));
    }

    /// Logical `w[j][i]` → tiled flat vector.
    fn tiled<const N: usize, const M: usize>(w: &[[f32; M]; N]) -> Vec<f32> {
        let mut flat = vec![f32::NAN; N * M];
        for j in 0..N {
            for i in 0..M {
                flat[tiled_index(N, M, j, i).unwrap()] = w[j][i];
            }
        }
        flat
    }

    /// The documented order, written out naively.
    fn reference<const N: usize, const M: usize>(w: &[[f32; M]; N], b: &[f32; M], x: &[f32; N]) -> [f32; M] {
        let mut out = *b;
        for i in 0..M {
            for j in 0..N {
                out[i] += w[j][i] * x[j];
            }
        }
        out
    }

    #[test]
    fn every_shape_matches_the_documented_order_bit_for_bit() {
        fn check<const N: usize, const M: usize>() {
            let w: [[f32; M]; N] =
                core::array::from_fn(|j| core::array::from_fn(|i| ((j * M + i) as f32 * 0.37).sin()));
            let b: [f32; M] = core::array::from_fn(|i| i as f32 * 0.01);
            let x: [f32; N] = core::array::from_fn(|j| (j as f32 * 0.11).cos());
            let flat = tiled(&w);
            let mut out = [0.0f32; M];
            dense(&flat, &b, &x, &mut out);
            let want = reference(&w, &b, &x);
            assert_eq!(out.map(f32::to_bits), want.map(f32::to_bits), "N={N} M={M}");
            let mut portable = [0.0f32; M];
            dense_portable(&flat, &b, &x, &mut portable);
            assert_eq!(portable.map(f32::to_bits), want.map(f32::to_bits), "portable N={N} M={M}");
            let mut t = [0.0f32; M];
            dense_tanh(&flat, &b, &x, &mut t);
            assert_eq!(t.map(f32::to_bits), want.map(|v| crate::activation::tanh(v).to_bits()));
        }
        check::<7, 256>();
        check::<256, 50>();
        check::<13, 20>();
        check::<3, 37>();
        check::<1, 1>();
        check::<64, 3>();
    }

    #[test]
    fn dense_hand_computed() {
        // W = [[1, 2], [-1, 0.5], [0, 0]] (outputs × inputs); tiles 2 + 1.
        let w = tiled(&[[1.0, -1.0, 0.0], [2.0, 0.5, 0.0]]);
        assert_eq!(w, [1.0, -1.0, 2.0, 0.5, 0.0, 0.0]);
        let mut out = [0.0; 3];
        dense(&w, &[0.5, 0.0, -2.0], &[3.0, -1.0], &mut out);
        assert_eq!(out, [1.5, -3.5, -2.0]);
    }

    #[test]
    fn short_slices_leave_the_rest_untouched() {
        let w = [1.0f32; 2 * 5];
        let mut out = [9.0f32; 5];
        dense(&w, &[0.0; 3], &[1.0, 1.0], &mut out);
        assert_eq!(out, [2.0, 2.0, 2.0, 9.0, 9.0], "only 3 biases: outputs 3 and 4 cannot be computed");
        let mut out = [9.0f32; 5];
        dense(&w[..3], &[0.0; 5], &[1.0, 1.0], &mut out);
        assert_eq!(out, [2.0, 9.0, 9.0, 9.0, 9.0], "3 weights hold one width-1 tile of 2 inputs, no more");
        let mut out = [9.0f32; 5];
        dense_tanh(&w[..3], &[0.0; 5], &[1.0, 1.0], &mut out);
        assert_eq!(out, [crate::activation::tanh(2.0), 9.0, 9.0, 9.0, 9.0], "tanh only on computed outputs");
    }
}
