//! Batch prediction from a blob: every row through `mdn-core`'s evaluator
//! (the same code the firmware runs), or through MC dropout for an
//! MC-dropout blob.

use crate::export::from_blob;
use crate::mc_dropout;
use anyhow::{anyhow, bail, Result};
use mdn_core::blob::ModelKind;
use mdn_core::{Blob, DynNetwork, DynPrediction};
use nalgebra::DMatrix;

/// MC-dropout settings (used only for MC-dropout blobs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct McOptions {
    /// Stochastic passes T.
    pub passes: usize,
    /// Keep probability.
    pub keep: f64,
    /// Seed of the dropout masks.
    pub seed: u64,
}

impl Default for McOptions {
    fn default() -> Self {
        McOptions { passes: 50, keep: 0.8, seed: 1 }
    }
}

/// One output row per input row; the columns are named by [`Predictions::header`].
#[derive(Clone, Debug, PartialEq)]
pub struct Predictions {
    /// Output dimension D.
    pub outputs: usize,
    /// Per row: for each output d, `mean, map, explained, unexplained, total`;
    /// then `explained_sum, unexplained_sum, total_sum, ln_explained_sum`.
    pub rows: Vec<Vec<f64>>,
}

impl Predictions {
    /// Column names, output dimensions numbered from 0.
    pub fn header(&self) -> Vec<String> {
        let mut h = Vec::new();
        for d in 0..self.outputs {
            for q in ["mean", "map", "explained", "unexplained", "total"] {
                h.push(format!("{q}_{d}"));
            }
        }
        h.extend(["explained_sum", "unexplained_sum", "total_sum", "ln_explained_sum"].map(String::from));
        h
    }
}

fn push_row(row: &mut Vec<f64>, mean: &[f64], map: &[f64], ex: &[f64], un: &[f64]) {
    for d in 0..mean.len() {
        row.extend([mean[d], map[d], ex[d], un[d], ex[d] + un[d]]);
    }
    let (e, u): (f64, f64) = (ex.iter().sum(), un.iter().sum());
    row.extend([e, u, e + u, e.ln()]);
}

/// Predicts every row of `x` (raw units).
///
/// # Errors
/// An invalid blob, a column count that does not match the blob, or a row the
/// evaluator rejects (named by its 1-based index).
pub fn predict(bytes: &[u8], x: &DMatrix<f32>, mc: McOptions) -> Result<Predictions> {
    let blob = Blob::parse(bytes).map_err(|e| anyhow!("invalid weight blob: {e}"))?;
    let header = *blob.header();
    let dims = header.dims;
    if x.ncols() != dims.input as usize {
        bail!("the data has {} input columns, the network expects {}", x.ncols(), dims.input);
    }
    let (k, d) = (dims.mixtures as usize, dims.outputs as usize);
    let mut rows = Vec::with_capacity(x.nrows());
    if header.meta.kind == ModelKind::McDropout {
        let m = from_blob(bytes)?;
        let p = mc_dropout::predict(&m.arch, &m.params, &m.input_norm, &m.output_norm, x, mc.passes, mc.keep, mc.seed);
        for r in 0..x.nrows() {
            let g = |m: &DMatrix<f64>| (0..d).map(|c| m[(r, c)]).collect::<Vec<f64>>();
            let mut row = Vec::new();
            push_row(&mut row, &g(&p.mean), &g(&p.mean), &g(&p.epistemic), &g(&p.aleatoric));
            rows.push(row);
        }
        return Ok(Predictions { outputs: d, rows });
    }
    let values: Vec<f32> = blob.values().collect();
    let net = DynNetwork::new(&header, &values).map_err(|e| anyhow!("{e}"))?;
    let mut scratch = vec![0.0f32; net.scratch_len()];
    let (mut w, mut mu, mut var) = (vec![0.0f32; k], vec![0.0f32; k * d], vec![0.0f32; k * d]);
    let (mut mean, mut ex, mut un) = (vec![0.0f32; d], vec![0.0f32; d], vec![0.0f32; d]);
    let mut input = vec![0.0f32; x.ncols()];
    for r in 0..x.nrows() {
        for (c, v) in input.iter_mut().enumerate() {
            *v = x[(r, c)];
        }
        let mut out = DynPrediction {
            weights: &mut w,
            means: &mut mu,
            variances: &mut var,
            mean: &mut mean,
            explained: &mut ex,
            unexplained: &mut un,
        };
        net.evaluate(&input, &mut scratch, &mut out).map_err(|e| anyhow!("data row {}: {e}", r + 1))?;
        let best = out.map_component();
        let f = |v: &[f32]| v.iter().map(|&x| x as f64).collect::<Vec<f64>>();
        let map: Vec<f64> = (0..d).map(|dd| mu[best * d + dd] as f64).collect();
        let mut row = Vec::new();
        push_row(&mut row, &f(&mean), &map, &f(&ex), &f(&un));
        rows.push(row);
    }
    Ok(Predictions { outputs: d, rows })
}
