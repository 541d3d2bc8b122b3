//! Dense-layer kernels: `y = W·x + b`, optionally followed by tanh.
//!
//! # Summation order (the reason results are bit-identical across targets)
//!
//! Each output is the dot product of one weight row with `x`, accumulated in
//! [`LANES`] = 8 partial sums: lane `l` adds `w[j]·x[j]` for `j ≡ l (mod 8)`,
//! in increasing `j`, each step rounded as `acc + w·x` (a multiply then an
//! add, never fused). The lanes are then summed as
//! `((l0+l1)+(l2+l3))+((l4+l5)+(l6+l7))` and the bias is added last.
//! Rust keeps this order as written (no fast-math), so the host and the
//! Cortex-M builds produce the same bits. Rows may be processed two at a time
//! (sharing the loads of `x`); that changes speed, not results.
//!
//! The kernels take slices of rows and zip them with the bias and output
//! slices, so they cannot index out of bounds: if the lengths differ, the
//! shortest wins (the network types make them equal at compile time).

/// Number of partial sums per dot product.
pub const LANES: usize = 8;

/// Dot product of `w` and `x` in the documented lane order.
#[inline(always)]
pub fn dot<const N: usize>(w: &[f32; N], x: &[f32; N]) -> f32 {
    let [a] = dot_rows([w], x);
    a
}

/// `R` dot products sharing one pass over `x`; each equals [`dot`] bit for bit.
#[inline(always)]
fn dot_rows<const N: usize, const R: usize>(w: [&[f32; N]; R], x: &[f32; N]) -> [f32; R] {
    let mut acc = [[0.0f32; LANES]; R];
    let (x_chunks, x_tail) = x.as_chunks::<LANES>();
    for (c, x8) in x_chunks.iter().enumerate() {
        for (acc_r, w_r) in acc.iter_mut().zip(w) {
            if let Some(w8) = w_r.as_chunks::<LANES>().0.get(c) {
                for ((a, &wv), &xv) in acc_r.iter_mut().zip(w8).zip(x8) {
                    *a += wv * xv;
                }
            }
        }
    }
    for (acc_r, w_r) in acc.iter_mut().zip(w) {
        let w_tail = w_r.as_chunks::<LANES>().1;
        for ((a, &wv), &xv) in acc_r.iter_mut().zip(w_tail).zip(x_tail) {
            *a += wv * xv;
        }
    }
    acc.map(|[l0, l1, l2, l3, l4, l5, l6, l7]| ((l0 + l1) + (l2 + l3)) + ((l4 + l5) + (l6 + l7)))
}

/// `out[i] = rows[i]·x + bias[i]` for every row `i < M`.
#[inline]
pub fn dense<const N: usize, const M: usize>(
    rows: &[[f32; N]; M],
    bias: &[f32; M],
    x: &[f32; N],
    out: &mut [f32; M],
) {
    dense_map(rows, bias, x, out, |v| v);
}

/// `out[i] = tanh(rows[i]·x + bias[i])`, with [`crate::activation::tanh`].
#[inline]
pub fn dense_tanh<const N: usize, const M: usize>(
    rows: &[[f32; N]; M],
    bias: &[f32; M],
    x: &[f32; N],
    out: &mut [f32; M],
) {
    dense_map(rows, bias, x, out, crate::activation::tanh);
}

#[inline(always)]
fn dense_map<const N: usize, const M: usize>(
    rows: &[[f32; N]; M],
    bias: &[f32; M],
    x: &[f32; N],
    out: &mut [f32; M],
    f: impl Fn(f32) -> f32,
) {
    // All three have M elements, so their pair counts and remainders agree.
    let (row_pairs, row_rest) = rows.as_chunks::<2>();
    let (bias_pairs, bias_rest) = bias.as_chunks::<2>();
    let (out_pairs, out_rest) = out.as_chunks_mut::<2>();
    for (([r0, r1], [b0, b1]), o) in row_pairs.iter().zip(bias_pairs).zip(out_pairs) {
        let [d0, d1] = dot_rows([r0, r1], x);
        *o = [f(d0 + b0), f(d1 + b1)];
    }
    for ((r, b), o) in row_rest.iter().zip(bias_rest).zip(out_rest) {
        *o = f(dot(r, x) + b);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dot_matches_documented_order() {
        let w: [f32; 19] = core::array::from_fn(|i| 0.1 * i as f32 - 0.7);
        let x: [f32; 19] = core::array::from_fn(|i| 1.3 - 0.17 * i as f32);
        let mut lanes = [0.0f32; LANES];
        for j in 0..19 {
            lanes[j % LANES] += w[j] * x[j];
        }
        let l = lanes;
        let want = ((l[0] + l[1]) + (l[2] + l[3])) + ((l[4] + l[5]) + (l[6] + l[7]));
        assert_eq!(dot(&w, &x).to_bits(), want.to_bits());
    }

    #[test]
    fn paired_rows_equal_single_rows() {
        let rows: [[f32; 13]; 5] =
            core::array::from_fn(|i| core::array::from_fn(|j| ((i * 13 + j) as f32 * 0.37).sin()));
        let bias: [f32; 5] = core::array::from_fn(|i| i as f32 * 0.01);
        let x: [f32; 13] = core::array::from_fn(|j| (j as f32 * 0.11).cos());
        let mut out = [0.0f32; 5];
        dense(&rows, &bias, &x, &mut out);
        for i in 0..5 {
            assert_eq!(out[i].to_bits(), (dot(&rows[i], &x) + bias[i]).to_bits());
        }
        let mut t = [0.0f32; 5];
        dense_tanh(&rows, &bias, &x, &mut t);
        for i in 0..5 {
            assert_eq!(t[i].to_bits(), crate::activation::tanh(out[i]).to_bits());
        }
    }

    #[test]
    fn dense_hand_computed() {
        let rows = [[1.0, 2.0], [-1.0, 0.5], [0.0, 0.0]];
        let bias = [0.5, 0.0, -2.0];
        let mut out = [0.0; 3];
        dense(&rows, &bias, &[3.0, -1.0], &mut out);
        assert_eq!(out, [1.5, -3.5, -2.0]);
    }
}
