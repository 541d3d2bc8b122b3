//! MC-dropout prediction (Kendall & Gal): `T` stochastic forward passes with
//! fresh dropout masks; epistemic = variance of the sampled means, aleatoric
//! = mean of the sampled variances (per output dimension, raw units).

use crate::data::Normaliser;
use crate::loss::row_mixture;
use crate::model::{forward, Arch, Head, Params, Workspace};
use nalgebra::DMatrix;
use rand::rngs::StdRng;
use rand::SeedableRng;

/// Per-row MC-dropout statistics, each `rows × D`.
#[derive(Clone, Debug, PartialEq)]
pub struct McPrediction {
    /// Mean of the sampled means.
    pub mean: DMatrix<f64>,
    /// Variance (over passes) of the sampled means: epistemic.
    pub epistemic: DMatrix<f64>,
    /// Mean of the sampled variances: aleatoric.
    pub aleatoric: DMatrix<f64>,
}

/// Rows that share one dropout mask draw: [`predict_with`] over several
/// calls with chunks of this many rows gives the same numbers as one call.
pub const CHUNK: usize = 2048;

/// Runs `passes` dropout passes (keep probability `keep`) over the raw
/// inputs `x`, masks seeded by `seed`. A pass's sample is its mixture mean
/// and total variance (for the paper's density network, K = 1, simply μ and Σ).
///
/// # Panics
/// If `arch` has no mixture head.
#[allow(clippy::too_many_arguments)]
pub fn predict(
    arch: &Arch,
    params: &Params<f32>,
    input_norm: &Normaliser,
    output_norm: &Normaliser,
    x: &DMatrix<f32>,
    passes: usize,
    keep: f64,
    seed: u64,
) -> McPrediction {
    let net = McNet { arch, params, input_norm, output_norm };
    predict_with(net, x, passes, keep, &mut StdRng::seed_from_u64(seed))
}

/// A network for MC dropout: sizes, parameters and normalisation.
#[derive(Clone, Copy)]
pub struct McNet<'a> {
    /// Sizes and head (a mixture head).
    pub arch: &'a Arch,
    /// Parameters.
    pub params: &'a Params<f32>,
    /// Input statistics.
    pub input_norm: &'a Normaliser,
    /// Output statistics.
    pub output_norm: &'a Normaliser,
}

/// [`predict`] drawing the masks from `rng`, which goes on where it stopped.
///
/// # Panics
/// If the network has no mixture head.
pub fn predict_with(net: McNet<'_>, x: &DMatrix<f32>, passes: usize, keep: f64, rng: &mut StdRng) -> McPrediction {
    let McNet { arch, params, input_norm, output_norm } = net;
    let Head::Mixture { k, d, sigma_max, .. } = arch.head else { panic!("MC dropout needs a mixture head") };
    let n = x.nrows();
    let (mut s1, mut s2, mut sv) =
        (DMatrix::<f64>::zeros(n, d), DMatrix::<f64>::zeros(n, d), DMatrix::<f64>::zeros(n, d));
    let mut z = vec![0.0f32; arch.input];
    for start in (0..n).step_by(CHUNK) {
        let rows = CHUNK.min(n - start);
        let mut ws = Workspace::new(arch, rows);
        for r in 0..rows {
            input_norm.apply_row(x, start + r, &mut z);
            for (c, &v) in z.iter().enumerate() {
                ws.x[(r, c)] = v;
            }
        }
        for _ in 0..passes {
            ws.set_dropout(Some(keep), rng);
            forward(params, &mut ws);
            for r in 0..rows {
                let m = row_mixture(&ws.out, r, k, d, sigma_max);
                for dd in 0..d {
                    let (os, om) = (output_norm.std[dd] as f64, output_norm.mean[dd] as f64);
                    let mean_n: f64 = (0..k).map(|kk| m.weights[kk] * m.means[kk * d + dd]).sum();
                    let var_n: f64 = (0..k)
                        .map(|kk| m.weights[kk] * (m.variances[kk * d + dd] + (m.means[kk * d + dd] - mean_n).powi(2)))
                        .sum();
                    let mean = mean_n * os + om;
                    s1[(start + r, dd)] += mean;
                    s2[(start + r, dd)] += mean * mean;
                    sv[(start + r, dd)] += var_n * os * os;
                }
            }
        }
    }
    let t = passes.max(1) as f64;
    let mean = &s1 / t;
    let epistemic = DMatrix::from_fn(n, d, |r, c| (s2[(r, c)] / t - mean[(r, c)].powi(2)).max(0.0));
    McPrediction { mean, epistemic, aleatoric: sv / t }
}
