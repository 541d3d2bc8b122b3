//! Losses and their gradients with respect to the head outputs.
//!
//! Mixture (per row, normalised units): `t_k = ln π_k + ln N(y; μ_k, Σ_k)`,
//! loss `−ln Σ_k e^{t_k}` by log-sum-exp, or with `ε`, `−ln(Σ_k e^{t_k} + ε)`
//! (paper eq. 5). Linear: `Σ_d (o_d − y_d)²`. Both are averaged over rows.

use crate::head::Head;
use crate::scalar::Scalar;
use nalgebra::DMatrix;

/// Raw variances are clamped to `±RAW_CLAMP` before the sigmoid, exactly as
/// `mdn-core` does (its gradient is zero beyond).
pub const RAW_CLAMP: f64 = mdn_core::activation::SIGMOID_CLAMP as f64;
const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// The parameters of one row's mixture, in `f64`.
#[derive(Clone, Debug, PartialEq)]
pub struct RowMixture {
    /// π_k.
    pub weights: Vec<f64>,
    /// μ, `k·D + d`.
    pub means: Vec<f64>,
    /// Σ, `k·D + d`.
    pub variances: Vec<f64>,
}

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

fn log_sum_exp(v: &[f64]) -> f64 {
    let m = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + v.iter().map(|t| (t - m).exp()).sum::<f64>().ln()
}

/// π, μ, Σ of row `r` of the head outputs.
pub fn row_mixture<T: Scalar>(out: &DMatrix<T>, r: usize, k: usize, d: usize, sigma_max: f64) -> RowMixture {
    let logits: Vec<f64> = (0..k).map(|c| out[(r, c)].f64()).collect();
    let lse = log_sum_exp(&logits);
    RowMixture {
        weights: logits.iter().map(|l| (l - lse).exp()).collect(),
        means: (0..k * d).map(|c| out[(r, k + c)].f64()).collect(),
        variances: (0..k * d)
            .map(|c| sigma_max * sigmoid(out[(r, k + k * d + c)].f64().clamp(-RAW_CLAMP, RAW_CLAMP)))
            .collect(),
    }
}

/// Mean loss over the rows of `out` against `y`; if `grad` is given, it
/// receives `∂loss/∂out` (same shape as `out`). `buf` is reused scratch (it
/// grows once to 3·K values, then never allocates again).
pub fn loss_and_grad<T: Scalar>(
    head: &Head,
    out: &DMatrix<T>,
    y: &DMatrix<T>,
    mut grad: Option<&mut DMatrix<T>>,
    buf: &mut Vec<f64>,
) -> f64 {
    let rows = out.nrows();
    let inv = 1.0 / rows as f64;
    let mut total = 0.0;
    match *head {
        Head::Linear { d } => {
            for r in 0..rows {
                for c in 0..d {
                    let e = out[(r, c)].f64() - y[(r, c)].f64();
                    total += e * e;
                    if let Some(g) = grad.as_deref_mut() {
                        g[(r, c)] = T::c(2.0 * e * inv);
                    }
                }
            }
        }
        Head::Mixture { k, d, sigma_max, epsilon } => {
            buf.resize(3 * k, 0.0);
            let (logits, rest) = buf.split_at_mut(k);
            let (t, gamma) = rest.split_at_mut(k);
            for r in 0..rows {
                for (c, l) in logits.iter_mut().enumerate() {
                    *l = out[(r, c)].f64();
                }
                let lse_l = log_sum_exp(logits);
                for kk in 0..k {
                    let mut q = 0.0;
                    for dd in 0..d {
                        let mu = out[(r, k + kk * d + dd)].f64();
                        let raw = out[(r, k + k * d + kk * d + dd)].f64().clamp(-RAW_CLAMP, RAW_CLAMP);
                        let var = sigma_max * sigmoid(raw);
                        let e = y[(r, dd)].f64() - mu;
                        q += LN_2PI + var.ln() + e * e / var;
                    }
                    t[kk] = logits[kk] - lse_l - 0.5 * q;
                }
                let lse_t = log_sum_exp(t);
                // With ε: loss = −ln(e^{lse_t} + ε), and every responsibility
                // is scaled by e^{lse_t} / (e^{lse_t} + ε).
                let (row_loss, scale) = match epsilon {
                    None => (-lse_t, 1.0),
                    Some(eps) => {
                        let l = log_sum_exp(&[lse_t, eps.ln()]);
                        (-l, (lse_t - l).exp())
                    }
                };
                total += row_loss;
                let Some(g) = grad.as_deref_mut() else { continue };
                for (g, tk) in gamma.iter_mut().zip(t.iter()) {
                    *g = (tk - lse_t).exp() * scale;
                }
                let gamma_sum: f64 = gamma.iter().sum();
                for kk in 0..k {
                    let pi = (logits[kk] - lse_l).exp();
                    g[(r, kk)] = T::c((pi * gamma_sum - gamma[kk]) * inv);
                    for dd in 0..d {
                        let mu = out[(r, k + kk * d + dd)].f64();
                        let raw_unclamped = out[(r, k + k * d + kk * d + dd)].f64();
                        let raw = raw_unclamped.clamp(-RAW_CLAMP, RAW_CLAMP);
                        let s = sigmoid(raw);
                        let var = sigma_max * s;
                        let e = y[(r, dd)].f64() - mu;
                        g[(r, k + kk * d + dd)] = T::c(-gamma[kk] * e / var * inv);
                        let d_var = gamma[kk] * 0.5 * (1.0 / var - e * e / (var * var));
                        let d_raw = if raw_unclamped.abs() < RAW_CLAMP { sigma_max * s * (1.0 - s) } else { 0.0 };
                        g[(r, k + k * d + kk * d + dd)] = T::c(d_var * d_raw * inv);
                    }
                }
            }
        }
    }
    total * inv
}
