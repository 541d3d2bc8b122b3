//! The integer dense kernel, `acc = b + Σ_j w(j, i)·x[j]` with `i16`
//! weights and inputs and an `i32` accumulator, and its weight layout.
//!
//! # Layout
//!
//! Output-major ([`crate::layout::qweight_index`]). Inputs are consumed in
//! pairs `(2p, 2p + 1)`, adjacent in memory in both `w` and `x`, which is what
//! the Cortex-M4 dual 16-bit multiply-accumulate (`SMLAD`) needs; two outputs
//! are computed per pass so that each input pair is loaded once for both.
//! On those cores (`thumbv7em-*`) [`dense_q`] runs the hand-scheduled
//! `SMLAD` loop of `super::smlad` wherever a layer is word-aligned; for this
//! portable loop LLVM emits `SMLABB`, one 16 × 16 multiply-accumulate, at
//! about twice the instructions (docs/performance.md has both).
//!
//! # No overflow, by construction
//!
//! Inputs are `i16`, so `|x| ≤ 2^15`. The loader accepts a layer only if
//! every output satisfies `Σ_j |w(j, i)| · 2^15 + |b_i| ≤ 2^31 − 1`
//! ([`row_fits`]); then no partial sum can leave the `i32` range, whatever the
//! input, and the wrapping adds below are exact.

use crate::kernel::dot::dot;

/// Whether an output with these weights and bias can never overflow the
/// `i32` accumulator for any `i16` input (see the module docs).
///
/// The weights are widened to `i32` (a blob's sections are read that way);
/// the sum saturates, so any count of any values is safe.
pub(crate) fn row_fits(weights: impl IntoIterator<Item = i32>, bias: i32) -> bool {
    let l1 = weights.into_iter().fold(0u64, |a, w| a.saturating_add(u64::from(w.unsigned_abs())));
    l1_fits(l1, bias)
}

/// [`row_fits`] for a row whose `Σ|w|` is `l1`.
pub(crate) const fn l1_fits(l1: u64, bias: i32) -> bool {
    l1.saturating_mul(1 << 15).saturating_add(bias.unsigned_abs() as u64) <= i32::MAX as u64
}

/// `out[i] = bias[i] + Σ_j w(j, i)·x[j]`, `w` in the output-major layout of an
/// `x.len() × bias.len()` layer. Like the f32 kernel, it stops at the first
/// output whose weights do not fit the slices (never the case for a
/// [`super::QNetwork`]).
///
/// On Armv7E-M cores it runs the `SMLAD` kernel when the layer allows
/// (word-aligned, even input count, exact lengths), else
/// [`dense_q_portable`]; both give the same bits for every input.
#[inline]
pub fn dense_q(w: &[i16], bias: &[i32], x: &[i16], out: &mut [i32]) {
    #[cfg(mdn_smlad)]
    if crate::kernel::smlad::dense_q(w, bias, x, out) {
        return;
    }
    dense_q_portable(w, bias, x, out);
}

/// [`dense_q`] in portable Rust, on every target: the reference the `SMLAD`
/// kernel is tested against.
pub fn dense_q_portable(w: &[i16], bias: &[i32], x: &[i16], out: &mut [i32]) {
    if x.is_empty() {
        for (o, &b) in out.iter_mut().zip(bias) {
            *o = b;
        }
        return;
    }
    let n = x.len();
    // Two outputs at a time share each load of an input pair.
    let (out2, out_rest) = out.as_chunks_mut::<2>();
    let (bias2, bias_rest) = bias.as_chunks::<2>();
    let rows2 = w.chunks_exact(n.saturating_mul(2));
    let done = out2.len().min(bias2.len()).min(rows2.len());
    for ((o, b), rows) in out2.iter_mut().zip(bias2).zip(rows2) {
        let (r0, r1) = rows.split_at_checked(n).unwrap_or((rows, &[]));
        *o = dot2(r0, r1, x, *b);
    }
    let w_rest = w.get(done.saturating_mul(2).saturating_mul(n)..).unwrap_or(&[]);
    if done == out2.len() {
        for ((o, &b), row) in
            out_rest.iter_mut().zip(bias.get(done.saturating_mul(2)..).unwrap_or(bias_rest)).zip(w_rest.chunks_exact(n))
        {
            *o = dot(row, x, b);
        }
    }
}

/// Two outputs' [`dot`]s in one pass over `x`.
#[inline(always)]
fn dot2(w0: &[i16], w1: &[i16], x: &[i16], bias: [i32; 2]) -> [i32; 2] {
    let (a_pairs, a_rest) = w0.as_chunks::<2>();
    let (b_pairs, b_rest) = w1.as_chunks::<2>();
    let (x_pairs, x_rest) = x.as_chunks::<2>();
    let [mut acc0, mut acc1] = bias;
    for ((&[a0, a1], &[b0, b1]), &[x0, x1]) in a_pairs.iter().zip(b_pairs).zip(x_pairs) {
        let (x0, x1) = (i32::from(x0), i32::from(x1));
        acc0 = acc0.wrapping_add(i32::from(a0).wrapping_mul(x0).wrapping_add(i32::from(a1).wrapping_mul(x1)));
        acc1 = acc1.wrapping_add(i32::from(b0).wrapping_mul(x0).wrapping_add(i32::from(b1).wrapping_mul(x1)));
    }
    for ((&a, &b), &xj) in a_rest.iter().zip(b_rest).zip(x_rest) {
        acc0 = acc0.wrapping_add(i32::from(a).wrapping_mul(i32::from(xj)));
        acc1 = acc1.wrapping_add(i32::from(b).wrapping_mul(i32::from(xj)));
    }
    [acc0, acc1]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::qweight_order;

    #[test]
    fn dense_matches_the_naive_sum_at_the_extremes() {
        for (n, m) in [(7, 11), (256, 10), (1, 3), (6, 4)] {
            let mut logical = vec![vec![0i16; m]; n];
            for (j, row) in logical.iter_mut().enumerate() {
                for (i, w) in row.iter_mut().enumerate() {
                    // Largest weights that still fit row_fits for n inputs.
                    let cap = ((1i64 << 16) / n as i64 - 1).min(i16::MAX as i64) as i16;
                    *w = if (i + j) % 3 == 0 { -cap } else { cap };
                }
            }
            let mut flat = vec![0i16; n * m];
            for (p, (j, i)) in qweight_order(n, m).enumerate() {
                flat[p] = logical[j][i];
            }
            let bias: Vec<i32> = (0..m as i32).map(|i| i * 7 - 20).collect();
            for (i, b) in bias.iter().enumerate() {
                assert!(row_fits((0..n).map(|j| i32::from(logical[j][i])), *b));
            }
            for x in [vec![i16::MIN; n], vec![i16::MAX; n], (0..n).map(|j| (j as i16).wrapping_mul(997)).collect()] {
                let mut out = vec![0i32; m];
                dense_q(&flat, &bias, &x, &mut out);
                for i in 0..m {
                    let want: i64 = bias[i] as i64 + (0..n).map(|j| logical[j][i] as i64 * x[j] as i64).sum::<i64>();
                    assert_eq!(out[i] as i64, want, "n={n} m={m} output {i}");
                }
            }
        }
    }

    #[test]
    fn row_fits_is_the_overflow_bound() {
        assert!(row_fits([1i32; 65_535], 32_767));
        assert!(!row_fits([1i32; 65_536], 0));
        assert!(row_fits([-32768], 0), "2^15 · 2^15 = 2^30 fits");
        assert!(!row_fits([-32768; 2], 0), "2^31 does not");
        assert!(!row_fits([], i32::MIN), "|i32::MIN| = 2^31 does not either");
    }
}
