//! The integer dense kernel, `acc = b + Σ_j w(j, i)·x[j]` with `i16`
//! weights and inputs and an `i32` accumulator, and its weight layout.
//!
//! # Layout (the fixed-point blob stores exactly this)
//!
//! Outputs are split into tiles of [`QTILE`] = 4 (then at most one tile each
//! of 2 and 1, [`qtile_widths`]). Inside a tile of width `T`, inputs go in
//! pairs `(2p, 2p + 1)`; for each pair, output after output, the two weights
//! `w(2p, t), w(2p + 1, t)` side by side; an odd last input follows with its
//! `T` weights. So one 32-bit load fetches the two weights a dual 16-bit
//! multiply-accumulate (Cortex-M4 `SMLAD`) needs, and each input pair is
//! loaded once per tile. [`qtiled_index`] maps `(input, output)` to a position.
//!
//! # No overflow, by construction
//!
//! Inputs are `i16`, so `|x| ≤ 2^15`. The loader accepts a layer only if
//! every output satisfies `Σ_j |w(j, i)| · 2^15 + |b_i| ≤ 2^31 − 1`
//! ([`row_fits`]); then no partial sum can leave the `i32` range, whatever the
//! input, and the wrapping adds below are exact.

/// Width of the full tiles.
pub const QTILE: usize = 4;

/// Widths of the tiles `outputs` outputs are split into, in storage order.
///
/// ```
/// let w: Vec<usize> = mdn_core::fixed::kernel::qtile_widths(11).collect();
/// assert_eq!(w, [4, 4, 2, 1]);
/// ```
pub fn qtile_widths(outputs: usize) -> impl Iterator<Item = usize> {
    let full = outputs / QTILE;
    let rest = outputs % QTILE;
    core::iter::repeat_n(QTILE, full).chain([2, 1].into_iter().filter(move |&w| rest & w != 0))
}

/// Position of weight `(input, output)` of an `inputs × outputs` layer in the
/// pair-tiled layout; `None` if out of range or on overflow.
///
/// ```
/// use mdn_core::fixed::kernel::qtiled_index;
/// assert_eq!(qtiled_index(3, 4, 0, 0), Some(0));
/// assert_eq!(qtiled_index(3, 4, 1, 0), Some(1));  // same pair, same output
/// assert_eq!(qtiled_index(3, 4, 0, 1), Some(2));  // next output
/// assert_eq!(qtiled_index(3, 4, 2, 0), Some(8));  // the odd last input
/// ```
pub fn qtiled_index(inputs: usize, outputs: usize, input: usize, output: usize) -> Option<usize> {
    if input >= inputs || output >= outputs {
        return None;
    }
    let mut first = 0usize;
    let mut offset = 0usize;
    for width in qtile_widths(outputs) {
        let end = first.checked_add(width)?;
        if output < end {
            let t = output.checked_sub(first)?;
            let paired = inputs & !1;
            let within = if input < paired {
                // pair p = input / 2: 2·T weights per pair.
                (input >> 1)
                    .checked_mul(width.checked_mul(2)?)?
                    .checked_add(t.checked_mul(2)?)?
                    .checked_add(input & 1)?
            } else {
                paired.checked_mul(width)?.checked_add(t)?
            };
            return offset.checked_add(within);
        }
        first = end;
        offset = offset.checked_add(inputs.checked_mul(width)?)?;
    }
    None
}

/// The `(input, output)` pair at each position of the pair-tiled layout, in
/// storage order (the inverse of [`qtiled_index`]).
pub fn qtiled_order(inputs: usize, outputs: usize) -> impl Iterator<Item = (usize, usize)> {
    let paired = inputs & !1;
    qtile_widths(outputs)
        .scan(0usize, |first, width| {
            let start = *first;
            *first = first.saturating_add(width);
            Some((start, width))
        })
        .flat_map(move |(start, width)| {
            let pairs = (0..paired >> 1).flat_map(move |p| {
                (0..width)
                    .flat_map(move |t| [(p << 1, start.saturating_add(t)), ((p << 1) | 1, start.saturating_add(t))])
            });
            let odd = (paired..inputs).flat_map(move |j| (0..width).map(move |t| (j, start.saturating_add(t))));
            pairs.chain(odd)
        })
}

/// Whether an output with these weights and bias can never overflow the
/// `i32` accumulator for any `i16` input (see the module docs).
pub fn row_fits(weights: impl IntoIterator<Item = i16>, bias: i32) -> bool {
    let l1: u64 = weights.into_iter().map(|w| u64::from(w.unsigned_abs())).sum();
    l1.saturating_mul(1 << 15).saturating_add(u64::from(bias.unsigned_abs())) <= i32::MAX as u64
}

/// `out[i] = bias[i] + Σ_j w(j, i)·x[j]`, `w` in the pair-tiled layout of an
/// `x.len() × bias.len()` layer. Like the f32 kernel, it stops at the first
/// tile that does not fit the slices (never the case for a [`super::QNetwork`]).
pub fn dense_q(w: &[i16], bias: &[i32], x: &[i16], out: &mut [i32]) {
    let mut s = Stream { w, bias, out };
    s.tiles::<QTILE>(x);
    s.tiles::<2>(x);
    s.tiles::<1>(x);
}

struct Stream<'a, 'o> {
    w: &'a [i16],
    bias: &'a [i32],
    out: &'o mut [i32],
}

impl Stream<'_, '_> {
    #[inline(always)]
    fn tiles<const T: usize>(&mut self, x: &[i16]) {
        let Some(tile_len) = T.checked_mul(x.len()) else { return };
        loop {
            let Some((bias, bias_rest)) = self.bias.split_first_chunk::<T>() else { return };
            let Some((w, w_rest)) = self.w.split_at_checked(tile_len) else { return };
            if self.out.len() < T {
                return;
            }
            let Some((o, out_rest)) = core::mem::take(&mut self.out).split_first_chunk_mut::<T>() else { return };
            *o = tile::<T>(w, bias, x);
            self.bias = bias_rest;
            self.w = w_rest;
            self.out = out_rest;
            if T < QTILE {
                return;
            }
        }
    }
}

#[inline(always)]
fn tile<const T: usize>(w: &[i16], bias: &[i32; T], x: &[i16]) -> [i32; T] {
    let mut acc = *bias;
    let (x_pairs, x_rest) = x.as_chunks::<2>();
    let paired = w.len().min(x_pairs.len().saturating_mul(T.saturating_mul(2)));
    let (w_pairs, w_rest) = w.split_at_checked(paired).unwrap_or((w, &[]));
    let (w_pairs, _) = w_pairs.as_chunks::<2>();
    for (row, &[x0, x1]) in w_pairs.chunks_exact(T).zip(x_pairs) {
        let (x0, x1) = (i32::from(x0), i32::from(x1));
        for (a, &[w0, w1]) in acc.iter_mut().zip(row) {
            // Two 16×16 products summed into 32 bits: one SMLAD on Cortex-M4.
            *a = a.wrapping_add(i32::from(w0).wrapping_mul(x0).wrapping_add(i32::from(w1).wrapping_mul(x1)));
        }
    }
    for (row, &xj) in w_rest.chunks_exact(T).zip(x_rest) {
        let xj = i32::from(xj);
        for (a, &wv) in acc.iter_mut().zip(row) {
            *a = a.wrapping_add(i32::from(wv).wrapping_mul(xj));
        }
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn qtiled_index_is_a_bijection_and_order_is_its_inverse() {
        for (n, m) in [(7, 256), (256, 50), (3, 37), (1, 1), (5, 15), (2, 31), (256, 10), (4, 3)] {
            let mut seen = vec![false; n * m];
            for j in 0..n {
                for i in 0..m {
                    let p = qtiled_index(n, m, j, i).unwrap();
                    assert!(!seen[p], "({j},{i}) collides at {p}");
                    seen[p] = true;
                }
            }
            assert!(seen.iter().all(|&s| s));
            let order: Vec<(usize, usize)> = qtiled_order(n, m).collect();
            assert_eq!(order.len(), n * m);
            for (p, &(j, i)) in order.iter().enumerate() {
                assert_eq!(qtiled_index(n, m, j, i), Some(p), "({j},{i})");
            }
            assert_eq!(qtiled_index(n, m, n, 0), None);
        }
    }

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
            for (p, (j, i)) in qtiled_order(n, m).enumerate() {
                flat[p] = logical[j][i];
            }
            let bias: Vec<i32> = (0..m as i32).map(|i| i * 7 - 20).collect();
            for (i, b) in bias.iter().enumerate() {
                assert!(row_fits((0..n).map(|j| logical[j][i]), *b));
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
        assert!(row_fits([1i16; 65_535], 32_767));
        assert!(!row_fits([1i16; 65_536], 0));
        assert!(row_fits([i16::MIN], 0), "2^15 · 2^15 = 2^30 fits");
        assert!(!row_fits([i16::MIN; 2], 0), "2^31 does not");
        assert!(!row_fits([], i32::MIN), "|i32::MIN| = 2^31 does not either");
    }
}
