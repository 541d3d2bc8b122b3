//! Between trained models and `mdn-core` blobs: export (blob, JSON) and
//! import (blob → trainer parameters, for MC-dropout prediction and tests).
//!
//! A RegNet is stored as a K = 1 mixture whose logit and variance heads are
//! zero (so `mdn-core` evaluates its mean exactly) and whose kind says
//! `RegNet`: its variances mean nothing.

use crate::data::Normaliser;
use crate::model::{Arch, Head, Params};
use crate::train::Trained;
use anyhow::{bail, Context, Result};
use mdn_core::blob::{self, Blob, Dims, Header, Metadata, ModelKind, Note, SECTIONS};
use mdn_core::kernel::{tiled_index, tiled_order};
use nalgebra::DMatrix;
use serde_json::{json, Value};

/// The `mdn-core` kind of a trained model.
pub fn kind_of(t: &Trained) -> ModelKind {
    match t.arch.head {
        Head::Linear { .. } => ModelKind::RegNet,
        Head::Mixture { .. } if t.config.dropout_keep.is_some() => ModelKind::McDropout,
        Head::Mixture { k: 1, .. } => ModelKind::DensityNet,
        Head::Mixture { .. } => ModelKind::Mdn,
    }
}

/// Columns `col0 .. col0 + cols` of `m`, in the tiled order of `mdn-core`.
fn tiled(m: &DMatrix<f32>, col0: usize, cols: usize) -> impl Iterator<Item = f32> + '_ {
    tiled_order(m.nrows(), cols).map(move |(j, i)| m[(j, col0 + i)])
}

/// Blob bytes of a trained model; `safe_threshold` is stored as given.
///
/// # Errors
/// If the sizes do not fit the format (a dimension above 4096).
pub fn to_blob(t: &Trained, note: &str, safe_threshold: Option<f32>) -> Result<Vec<u8>> {
    let [h1, h2] = t.arch.hidden;
    let (k, d, sigma_max) = match t.arch.head {
        Head::Mixture { k, d, sigma_max, .. } => (k, d, sigma_max as f32),
        Head::Linear { d } => (1, d, 5.0),
    };
    let dim = |v: usize| u32::try_from(v).context("dimension too large");
    let header = Header {
        dims: Dims {
            input: dim(t.arch.input)?,
            hidden1: dim(h1)?,
            hidden2: dim(h2)?,
            mixtures: dim(k)?,
            outputs: dim(d)?,
        },
        activation: blob::Activation::Tanh,
        sigma_max,
        safe_threshold,
        meta: Metadata { kind: kind_of(t), seed: t.config.seed, data_hash: t.data_hash, note: Note::new(note) },
    };
    let [w1, b1, w2, b2, w3, b3] = &t.params.blocks;
    let mut values: Vec<f32> = Vec::new();
    values.extend(&t.input_norm.mean);
    values.extend(&t.input_norm.std);
    values.extend(&t.output_norm.mean);
    values.extend(&t.output_norm.std);
    values.extend(tiled(w1, 0, h1));
    values.extend(b1.iter());
    values.extend(tiled(w2, 0, h2));
    values.extend(b2.iter());
    match t.arch.head {
        Head::Mixture { .. } => {
            values.extend(tiled(w3, 0, k));
            values.extend(b3.iter().take(k));
            values.extend(tiled(w3, k, k * d));
            values.extend(b3.iter().skip(k).take(k * d));
            values.extend(tiled(w3, k + k * d, k * d));
            values.extend(b3.iter().skip(k + k * d));
        }
        Head::Linear { .. } => {
            values.extend(std::iter::repeat_n(0.0, h2 + 1));
            values.extend(tiled(w3, 0, d));
            values.extend(b3.iter());
            values.extend(std::iter::repeat_n(0.0, h2 * d + d));
        }
    }
    let mut bytes = vec![0u8; blob::encoded_len(&header).map_err(|e| anyhow::anyhow!("{e}"))?];
    blob::write(&header, values, &mut bytes).map_err(|e| anyhow::anyhow!("cannot encode the blob: {e}"))?;
    Ok(bytes)
}

/// A model read back from a blob.
#[derive(Clone, Debug, PartialEq)]
pub struct Imported {
    /// The blob header.
    pub header: Header,
    /// Sizes and head (a RegNet blob becomes a linear head again).
    pub arch: Arch,
    /// Parameters in the trainer's layout.
    pub params: Params<f32>,
    /// Input statistics.
    pub input_norm: Normaliser,
    /// Output statistics.
    pub output_norm: Normaliser,
}

/// The logical `inputs × outputs` matrix of a tiled section.
fn untile(values: &[f32], inputs: usize, outputs: usize) -> DMatrix<f32> {
    DMatrix::from_fn(inputs, outputs, |j, i| {
        tiled_index(inputs, outputs, j, i).and_then(|p| values.get(p)).copied().unwrap_or(0.0)
    })
}

/// The payload sections of a validated blob, as vectors.
pub fn sections(blob: &Blob<'_>) -> Vec<Vec<f32>> {
    (0..SECTIONS.len()).map(|i| blob.section(i).collect()).collect()
}

/// Reads a blob (validated by `mdn-core`) back into trainer parameters.
///
/// # Errors
/// The blob's [`mdn_core::BlobError`], as text.
pub fn from_blob(bytes: &[u8]) -> Result<Imported> {
    let blob = Blob::parse(bytes).map_err(|e| anyhow::anyhow!("invalid weight blob: {e}"))?;
    let h = *blob.header();
    let s = sections(&blob);
    let d = h.dims;
    let (i, h1, h2, k, o) =
        (d.input as usize, d.hidden1 as usize, d.hidden2 as usize, d.mixtures as usize, d.outputs as usize);
    let row = |v: &[f32]| DMatrix::from_row_slice(1, v.len(), v);
    let (head, w3, b3) = if h.meta.kind == ModelKind::RegNet {
        if k != 1 {
            bail!("a RegNet blob must have K = 1, found {k}");
        }
        (Head::Linear { d: o }, untile(&s[10], h2, o), row(&s[11]))
    } else {
        let mut w3 = DMatrix::zeros(h2, k * (1 + 2 * o));
        w3.columns_mut(0, k).copy_from(&untile(&s[8], h2, k));
        w3.columns_mut(k, k * o).copy_from(&untile(&s[10], h2, k * o));
        w3.columns_mut(k + k * o, k * o).copy_from(&untile(&s[12], h2, k * o));
        let b3: Vec<f32> = s[9].iter().chain(&s[11]).chain(&s[13]).copied().collect();
        (Head::Mixture { k, d: o, sigma_max: h.sigma_max as f64, epsilon: None }, w3, row(&b3))
    };
    Ok(Imported {
        header: h,
        arch: Arch { input: i, hidden: [h1, h2], head },
        params: Params { blocks: [untile(&s[4], i, h1), row(&s[5]), untile(&s[6], h1, h2), row(&s[7]), w3, b3] },
        input_norm: Normaliser { mean: s[0].clone(), std: s[1].clone() },
        output_norm: Normaliser { mean: s[2].clone(), std: s[3].clone() },
    })
}

/// Name of a model kind as used in the CLI and JSON.
pub fn kind_name(kind: ModelKind) -> &'static str {
    match kind {
        ModelKind::Untrained => "untrained",
        ModelKind::Mdn => "mdn",
        ModelKind::DensityNet => "density",
        ModelKind::RegNet => "regnet",
        ModelKind::McDropout => "mc-dropout",
        _ => "unknown",
    }
}

/// The JSON export of a blob: header, normalisation, and every layer as a
/// logical input-major matrix (`w[j][i]`: input j → output i), enough to
/// recompute the forward pass in numpy (layout in docs/trainer.md).
///
/// # Errors
/// If the blob is invalid.
pub fn to_json(bytes: &[u8]) -> Result<Value> {
    let blob = Blob::parse(bytes).map_err(|e| anyhow::anyhow!("invalid weight blob: {e}"))?;
    let h = *blob.header();
    let s = sections(&blob);
    let d = h.dims;
    let (i, h1, h2, k, o) =
        (d.input as usize, d.hidden1 as usize, d.hidden2 as usize, d.mixtures as usize, d.outputs as usize);
    let matrix = |v: &[f32], n: usize, m: usize| -> Value {
        let w = untile(v, n, m);
        Value::Array((0..n).map(|j| json!((0..m).map(|c| w[(j, c)]).collect::<Vec<f32>>())).collect())
    };
    Ok(json!({
        "format": "mdn-core weight blob",
        "version": blob::FORMAT_VERSION,
        "dims": { "input": i, "hidden1": h1, "hidden2": h2, "mixtures": k, "outputs": o },
        "activation": "tanh",
        "sigma_max": h.sigma_max,
        "safe_threshold": h.safe_threshold,
        "meta": {
            "kind": kind_name(h.meta.kind),
            "seed": h.meta.seed,
            "data_hash": format!("{:016x}", h.meta.data_hash),
            "note": h.meta.note.as_str(),
        },
        "normalisation": { "input_mean": s[0], "input_std": s[1], "output_mean": s[2], "output_std": s[3] },
        "layers": {
            "w1": matrix(&s[4], i, h1), "b1": s[5],
            "w2": matrix(&s[6], h1, h2), "b2": s[7],
            "logit_w": matrix(&s[8], h2, k), "logit_b": s[9],
            "mean_w": matrix(&s[10], h2, k * o), "mean_b": s[11],
            "var_w": matrix(&s[12], h2, k * o), "var_b": s[13],
        },
        "forward": "z = clip((x - input_mean) / input_std, -1e4, 1e4); h1 = tanh(z @ w1 + b1); \
                    h2 = tanh(h1 @ w2 + b2); pi = softmax(h2 @ logit_w + logit_b); \
                    mu[k][d] = (h2 @ mean_w + mean_b)[k*D + d] * output_std[d] + output_mean[d]; \
                    var[k][d] = sigma_max * sigmoid(clip((h2 @ var_w + var_b)[k*D + d], -80, 80)) * output_std[d]**2; \
                    mean = sum_k pi_k mu_k; explained = sum_k pi_k (mu_k - mean)**2; unexplained = sum_k pi_k var_k",
    }))
}
