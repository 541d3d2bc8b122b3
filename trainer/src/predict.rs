//! Prediction from a blob: every row through `mdn-core`'s evaluator (the
//! same code the firmware runs), or through MC dropout for an MC-dropout
//! blob. [`Predictor`] takes the rows in chunks, so a file of any length can
//! be predicted in constant memory; [`predict`] takes them all at once.

use crate::export::{from_blob, parse, Imported};
use crate::mc_dropout;
use anyhow::{anyhow, bail, Result};
use mdn_core::blob::{Header, ModelKind, Section};
use mdn_core::{DynNetwork, DynPrediction};
use nalgebra::DMatrix;
use rand::rngs::StdRng;
use rand::SeedableRng;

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
        columns(self.outputs)
    }
}

/// The prediction columns for `outputs` output dimensions, numbered from 0.
pub fn columns(outputs: usize) -> Vec<String> {
    let mut h = Vec::new();
    for d in 0..outputs {
        for q in ["mean", "map", "explained", "unexplained", "total"] {
            h.push(format!("{q}_{d}"));
        }
    }
    h.extend(["explained_sum", "unexplained_sum", "total_sum", "ln_explained_sum"].map(String::from));
    h
}

fn push_row(row: &mut Vec<f64>, mean: &[f64], map: &[f64], ex: &[f64], un: &[f64]) {
    for d in 0..mean.len() {
        row.extend([mean[d], map[d], ex[d], un[d], ex[d] + un[d]]);
    }
    let (e, u): (f64, f64) = (ex.iter().sum(), un.iter().sum());
    row.extend([e, u, e + u, e.ln()]);
}

/// The evaluator refused a row (its output is not finite).
#[derive(Debug, thiserror::Error)]
#[error("data row {}: {source}", .row + 1)]
pub struct RowFailure {
    /// 0-based index of the row in the chunk given to [`Predictor::predict`].
    pub row: usize,
    /// The evaluator's error.
    pub source: mdn_core::Error,
}

/// `mdn-core`'s run-time sized evaluator with its buffers.
struct Evaluator {
    header: Header,
    values: Vec<f32>,
    scratch: Vec<f32>,
    /// The outputs, split by [`DynPrediction::new`].
    outputs: Vec<f32>,
}

impl Evaluator {
    fn new(header: Header, values: Vec<f32>) -> Result<Evaluator> {
        let net = DynNetwork::new(&header, &values).map_err(|e| anyhow!("{e}"))?;
        Ok(Evaluator { scratch: vec![0.0; net.scratch_len()], outputs: vec![0.0; net.output_len()], header, values })
    }

    /// One prediction row (see [`Predictions::rows`]) of the raw `input`.
    fn row(&mut self, input: &[f32]) -> Result<Vec<f64>, mdn_core::Error> {
        // `new` checked the sizes, so this cannot fail.
        let net = DynNetwork::new(&self.header, &self.values).map_err(|_| mdn_core::Error::NonFiniteOutput)?;
        let mut out = DynPrediction::new(&net, &mut self.outputs)?;
        net.evaluate(input, &mut self.scratch, &mut out)?;
        let best = out.map_component();
        let d = out.mean.len();
        let f = |v: &[f32]| v.iter().map(|&x| x as f64).collect::<Vec<f64>>();
        let map: Vec<f64> = (0..d).map(|dd| out.means[best * d + dd] as f64).collect();
        let mut row = Vec::new();
        push_row(&mut row, &f(out.mean), &map, &f(out.explained), &f(out.unexplained));
        Ok(row)
    }
}

enum Engine {
    Net(Evaluator),
    McDropout { model: Box<Imported>, rng: StdRng, mc: McOptions },
}

/// Predicts rows chunk by chunk. For an MC-dropout blob the dropout masks
/// are one seeded stream, so chunks of [`Predictor::CHUNK`] rows give the
/// same numbers as one call with all rows.
pub struct Predictor {
    inputs: usize,
    outputs: usize,
    engine: Engine,
}

impl Predictor {
    /// Rows per chunk that keep MC-dropout results independent of chunking.
    pub const CHUNK: usize = mc_dropout::CHUNK;

    /// A predictor for the blob `bytes`.
    ///
    /// # Errors
    /// An invalid blob (see [`crate::export::parse`]).
    pub fn new(bytes: &[u8], mc: McOptions) -> Result<Predictor> {
        let blob = parse(bytes)?;
        let header = *blob.header();
        let (inputs, outputs) = (header.dims.input as usize, header.dims.outputs as usize);
        let engine = if header.meta.kind == ModelKind::McDropout {
            Engine::McDropout { model: Box::new(from_blob(bytes)?), rng: StdRng::seed_from_u64(mc.seed), mc }
        } else {
            Engine::Net(Evaluator::new(header, blob.values().collect())?)
        };
        Ok(Predictor { inputs, outputs, engine })
    }

    /// Input columns the network takes.
    pub fn inputs(&self) -> usize {
        self.inputs
    }

    /// The prediction columns ([`columns`]).
    pub fn header(&self) -> Vec<String> {
        columns(self.outputs)
    }

    /// Predicts every row of `x` (raw units), one output row per input row.
    ///
    /// # Errors
    /// A column count that does not match the network, or a [`RowFailure`]
    /// for a row whose output is not finite.
    pub fn predict(&mut self, x: &DMatrix<f32>) -> Result<Vec<Vec<f64>>> {
        if x.ncols() != self.inputs {
            bail!("the data has {} input columns, the network expects {}", x.ncols(), self.inputs);
        }
        match &mut self.engine {
            Engine::Net(e) => {
                let mut input = vec![0.0f32; x.ncols()];
                (0..x.nrows())
                    .map(|r| {
                        input.iter_mut().enumerate().for_each(|(c, v)| *v = x[(r, c)]);
                        e.row(&input).map_err(|source| RowFailure { row: r, source }.into())
                    })
                    .collect()
            }
            Engine::McDropout { model: m, rng, mc } => {
                let net = mc_dropout::McNet {
                    arch: &m.arch,
                    params: &m.params,
                    input_norm: &m.input_norm,
                    output_norm: &m.output_norm,
                };
                let p = mc_dropout::predict_with(net, x, mc.passes, mc.keep, rng);
                let d = self.outputs;
                Ok((0..x.nrows())
                    .map(|r| {
                        let g = |m: &DMatrix<f64>| (0..d).map(|c| m[(r, c)]).collect::<Vec<f64>>();
                        let mut row = Vec::new();
                        push_row(&mut row, &g(&p.mean), &g(&p.mean), &g(&p.epistemic), &g(&p.aleatoric));
                        row
                    })
                    .collect())
            }
        }
    }
}

/// Predicts every row of `x` (raw units).
///
/// # Errors
/// As [`Predictor::new`] and [`Predictor::predict`].
pub fn predict(bytes: &[u8], x: &DMatrix<f32>, mc: McOptions) -> Result<Predictions> {
    let mut p = Predictor::new(bytes, mc)?;
    Ok(Predictions { outputs: p.outputs, rows: p.predict(x)? })
}

/// `mdn-core`'s prediction at the blob's input mean (its deterministic
/// pass, also for an MC-dropout blob), as one row of [`columns`].
///
/// # Errors
/// An invalid blob, or an output that is not finite there: such a network
/// gives no usable prediction anywhere near its training data.
pub fn at_input_mean(bytes: &[u8]) -> Result<Vec<f64>> {
    let blob = parse(bytes)?;
    let mean: Vec<f32> = blob.section(Section::InputMean).collect();
    let mut e = Evaluator::new(*blob.header(), blob.values().collect())?;
    e.row(&mean).map_err(|err| anyhow!("no finite output at the input mean: {err}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::Dataset;
    use crate::export::to_blob;
    use crate::model::{Arch, Head};
    use crate::train::{train, TrainConfig};

    #[test]
    fn chunks_of_chunk_rows_give_the_numbers_of_one_call() {
        let n = 2 * Predictor::CHUNK + 100;
        let x = DMatrix::from_fn(n, 1, |r, _| (r as f32 * 0.01).sin());
        let data = Dataset {
            input_names: vec![],
            output_names: vec![],
            y: x.map(|v| 2.0 * v),
            x,
            hash: 0,
            groups: Vec::new(),
        };
        let arch = Arch { input: 1, hidden: [4, 4], head: Head::Mixture { k: 1, d: 1, sigma_max: 5.0, epsilon: None } };
        for keep in [None, Some(0.8)] {
            let t = train(arch, &data, &TrainConfig { epochs: 1, dropout_keep: keep, ..TrainConfig::default() });
            let bytes = to_blob(&t, "chunks", None).unwrap();
            let mc = McOptions { passes: 5, ..McOptions::default() };
            let all = predict(&bytes, &data.x, mc).unwrap().rows;
            let mut p = Predictor::new(&bytes, mc).unwrap();
            let chunked: Vec<Vec<f64>> = (0..n)
                .step_by(Predictor::CHUNK)
                .flat_map(|s| p.predict(&data.x.rows(s, Predictor::CHUNK.min(n - s)).into_owned()).unwrap())
                .collect();
            assert_eq!(chunked, all, "keep {keep:?}");
            if keep.is_some() {
                assert!(all.iter().any(|r| r[2] > 0.0), "MC dropout has an epistemic variance");
            }
        }
    }

    #[test]
    fn a_row_failure_names_its_row() {
        let e = RowFailure { row: 4, source: mdn_core::Error::NonFiniteOutput };
        assert_eq!(e.to_string(), "data row 5: the network produced a non-finite output");
    }
}
