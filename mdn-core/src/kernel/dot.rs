//! The portable dot product of one output, shared by the portable kernel
//! ([`crate::fixed::kernel`]) and the `SMLAD` kernel's left-over rows
//! (`super::smlad`).

/// `bias + Σ_j w[j]·x[j]`, inputs in pairs: two 16×16 products summed into
/// 32 bits per step, which LLVM turns into one `SMLAD` on Cortex-M4.
#[inline(always)]
pub(crate) fn dot(w: &[i16], x: &[i16], bias: i32) -> i32 {
    let (w_pairs, w_rest) = w.as_chunks::<2>();
    let (x_pairs, x_rest) = x.as_chunks::<2>();
    let mut acc = bias;
    for (&[w0, w1], &[x0, x1]) in w_pairs.iter().zip(x_pairs) {
        let pair = i32::from(w0).wrapping_mul(i32::from(x0)).wrapping_add(i32::from(w1).wrapping_mul(i32::from(x1)));
        acc = acc.wrapping_add(pair);
    }
    for (&wj, &xj) in w_rest.iter().zip(x_rest) {
        acc = acc.wrapping_add(i32::from(wj).wrapping_mul(i32::from(xj)));
    }
    acc
}
