//! Between trained models and `mdn-core` blobs: export (blob, JSON) and
//! import (blob → trainer parameters, for MC-dropout prediction and tests).
//!
//! A RegNet is stored as a K = 1 mixture whose logit and variance heads are
//! zero (so `mdn-core` evaluates its mean exactly) and whose kind says
//! `RegNet`: its variances mean nothing.

use crate::data::Normaliser;
pub use crate::kind::kind_of_arch;
use crate::model::{Arch, Head, Params};
use crate::train::Trained;
use anyhow::{bail, Result};
use mdn_core::blob::{self, Blob, Dims, Header, Metadata, ModelKind, Note, Section as S};
use mdn_core::layout::{tiled_index, tiled_order};
use mdn_core::Dim;
use nalgebra::DMatrix;
use serde_json::{json, Value};

/// The `mdn-core` kind of a trained model.
pub fn kind_of(t: &Trained) -> ModelKind {
    kind_of_arch(&t.arch, t.config.dropout_keep)
}

/// Columns `col0 .. col0 + cols` of `m`, in the tiled order of `mdn-core`.
fn tiled(m: &DMatrix<f32>, col0: usize, cols: usize) -> impl Iterator<Item = f32> + '_ {
    tiled_order(m.nrows(), cols).map(move |(j, i)| m[(j, col0 + i)])
}

/// The blob's K, D and σ_max for `arch` (a RegNet is stored as K = 1 with
/// σ_max 5, which means nothing for it).
fn head_fields(arch: &Arch) -> (usize, usize, f64) {
    match arch.head {
        Head::Mixture { k, d, sigma_max, .. } => (k, d, sigma_max),
        Head::Linear { d } => (1, d, 5.0),
    }
}

/// The blob dimensions of `arch`, after checking that the blob format can hold
/// them, so a training run can be refused before it starts.
///
/// # Errors
/// A size outside 1 to [`blob::MAX_DIM`] (named, e.g. "mixture count K 5000"),
/// or a σ_max that is not a positive finite f32 (the blob stores it as f32:
/// 1e-50 would become 0, 1e39 infinite).
pub fn blob_dims(arch: &Arch) -> Result<Dims> {
    let (k, d, sigma_max) = head_fields(arch);
    let [h1, h2] = arch.hidden;
    let dims =
        [(Dim::Input, arch.input), (Dim::Hidden1, h1), (Dim::Hidden2, h2), (Dim::Mixtures, k), (Dim::Outputs, d)].map(
            |(name, v)| match u32::try_from(v) {
                Ok(v) if (1..=blob::MAX_DIM).contains(&v) => Ok(v),
                _ => Err(anyhow::anyhow!("{name} {v} is outside the blob format's range 1 to {}", blob::MAX_DIM)),
            },
        );
    let [input, hidden1, hidden2, mixtures, outputs] = dims;
    let sigma = sigma_max as f32;
    if !(sigma.is_finite() && sigma > 0.0) {
        bail!("sigma_max {sigma_max:e} is not a positive finite f32 (the blob stores it as f32: 1.4e-45 to 3.4e38)");
    }
    Ok(Dims { input: input?, hidden1: hidden1?, hidden2: hidden2?, mixtures: mixtures?, outputs: outputs? })
}

/// Blob bytes of a trained model; `safe_threshold` is stored as given.
///
/// # Errors
/// As [`blob_dims`]: sizes or σ_max the format cannot hold.
pub fn to_blob(t: &Trained, note: &str, safe_threshold: Option<f32>) -> Result<Vec<u8>> {
    let meta = Metadata { kind: kind_of(t), seed: t.config.seed, data_hash: t.data_hash, note: Note::new(note) };
    blob_of(&t.arch, &t.params, [&t.input_norm, &t.output_norm], meta, safe_threshold)
}

/// Blob bytes of a network given by its parts (a trained model, or one
/// imported from another framework): sizes and head, parameters in the
/// trainer's layout, input and output statistics, metadata and the
/// threshold, stored as given.
///
/// # Errors
/// As [`blob_dims`]: sizes or σ_max the format cannot hold.
pub fn blob_of(
    arch: &Arch,
    params: &Params<f32>,
    [input_norm, output_norm]: [&Normaliser; 2],
    meta: Metadata,
    safe_threshold: Option<f32>,
) -> Result<Vec<u8>> {
    let [h1, h2] = arch.hidden;
    let (k, d, sigma_max) = head_fields(arch);
    let header = Header {
        dims: blob_dims(arch)?,
        activation: blob::Activation::Tanh,
        sigma_max: sigma_max as f32,
        safe_threshold,
        meta,
    };
    let [w1, b1, w2, b2, w3, b3] = &params.blocks;
    let mut values: Vec<f32> = Vec::new();
    values.extend(&input_norm.mean);
    values.extend(&input_norm.std);
    values.extend(&output_norm.mean);
    values.extend(&output_norm.std);
    values.extend(tiled(w1, 0, h1));
    values.extend(b1.iter());
    values.extend(tiled(w2, 0, h2));
    values.extend(b2.iter());
    match arch.head {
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

/// Checks that a blob's kind agrees with its sizes: a RegNet and a density
/// network have exactly one component (K = 1).
///
/// # Errors
/// The kind and the K found.
pub fn check_kind(header: &Header) -> Result<()> {
    let k = header.dims.mixtures;
    match header.meta.kind {
        ModelKind::RegNet | ModelKind::DensityNet if k != 1 => {
            bail!("a {} blob must have K = 1, this one has K = {k}", header.meta.kind.name())
        }
        _ => Ok(()),
    }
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

/// The payload sections of a validated blob, as vectors, indexed by
/// [`mdn_core::blob::Section`].
pub struct Sections(Vec<Vec<f32>>);

impl std::ops::Index<S> for Sections {
    type Output = Vec<f32>;

    fn index(&self, section: S) -> &Vec<f32> {
        &self.0[section as usize]
    }
}

/// The payload sections of a validated blob.
pub fn sections(blob: &Blob<'_>) -> Sections {
    Sections(S::ALL.iter().map(|&s| blob.section(s).collect()).collect())
}

/// `bytes` as an f32 blob, validated by `mdn-core` and by [`check_kind`].
///
/// # Errors
/// Why it was refused: the text of the [`mdn_core::BlobError`] (which names
/// the value found), or [`check_kind`]'s.
pub fn parse(bytes: &[u8]) -> Result<Blob<'_>> {
    let blob = Blob::parse(bytes).map_err(|e| anyhow::anyhow!("invalid weight blob: {e}"))?;
    check_kind(blob.header())?;
    Ok(blob)
}

/// Reads a blob (validated by [`parse`]) back into trainer parameters.
///
/// # Errors
/// The blob's [`mdn_core::BlobError`], as text.
pub fn from_blob(bytes: &[u8]) -> Result<Imported> {
    let blob = parse(bytes)?;
    let h = *blob.header();
    let s = sections(&blob);
    let d = h.dims;
    let (i, h1, h2, k, o) =
        (d.input as usize, d.hidden1 as usize, d.hidden2 as usize, d.mixtures as usize, d.outputs as usize);
    let row = |v: &[f32]| DMatrix::from_row_slice(1, v.len(), v);
    let (head, w3, b3) = if h.meta.kind == ModelKind::RegNet {
        (Head::Linear { d: o }, untile(&s[S::MeanW], h2, o), row(&s[S::MeanB]))
    } else {
        let mut w3 = DMatrix::zeros(h2, k * (1 + 2 * o));
        w3.columns_mut(0, k).copy_from(&untile(&s[S::LogitW], h2, k));
        w3.columns_mut(k, k * o).copy_from(&untile(&s[S::MeanW], h2, k * o));
        w3.columns_mut(k + k * o, k * o).copy_from(&untile(&s[S::VarW], h2, k * o));
        let b3: Vec<f32> = s[S::LogitB].iter().chain(&s[S::MeanB]).chain(&s[S::VarB]).copied().collect();
        (Head::Mixture { k, d: o, sigma_max: h.sigma_max as f64, epsilon: None }, w3, row(&b3))
    };
    Ok(Imported {
        header: h,
        arch: Arch { input: i, hidden: [h1, h2], head },
        params: Params {
            blocks: [untile(&s[S::W1], i, h1), row(&s[S::B1]), untile(&s[S::W2], h1, h2), row(&s[S::B2]), w3, b3],
        },
        input_norm: Normaliser { mean: s[S::InputMean].clone(), std: s[S::InputStd].clone() },
        output_norm: Normaliser { mean: s[S::OutputMean].clone(), std: s[S::OutputStd].clone() },
    })
}

/// The JSON export of a blob: header, normalisation, and every layer as a
/// logical input-major matrix (`w[j][i]`: input j → output i), enough to
/// recompute the forward pass in numpy (layout in docs/trainer.md).
///
/// # Errors
/// If the blob is invalid.
pub fn to_json(bytes: &[u8]) -> Result<Value> {
    let blob = parse(bytes)?;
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
            "kind": h.meta.kind.name(),
            "seed": h.meta.seed,
            "data_hash": format!("{:016x}", h.meta.data_hash),
            "note": h.meta.note.as_str(),
        },
        "normalisation": { "input_mean": s[S::InputMean], "input_std": s[S::InputStd], "output_mean": s[S::OutputMean], "output_std": s[S::OutputStd] },
        "layers": {
            "w1": matrix(&s[S::W1], i, h1), "b1": s[S::B1],
            "w2": matrix(&s[S::W2], h1, h2), "b2": s[S::B2],
            "logit_w": matrix(&s[S::LogitW], h2, k), "logit_b": s[S::LogitB],
            "mean_w": matrix(&s[S::MeanW], h2, k * o), "mean_b": s[S::MeanB],
            "var_w": matrix(&s[S::VarW], h2, k * o), "var_b": s[S::VarB],
        },
        "forward": format!(
            "z = clip((x - input_mean) / input_std, -{n}, {n}); h1 = tanh(z @ w1 + b1); \
             h2 = tanh(h1 @ w2 + b2); pi = softmax(h2 @ logit_w + logit_b); \
             mu[k][d] = (h2 @ mean_w + mean_b)[k*D + d] * output_std[d] + output_mean[d]; \
             var[k][d] = sigma_max * sigmoid(clip((h2 @ var_w + var_b)[k*D + d], -{c}, {c})) * output_std[d]**2; \
             mean = sum_k pi_k mu_k; explained = sum_k pi_k (mu_k - mean)**2; unexplained = sum_k pi_k var_k",
            n = mdn_core::NORM_CLAMP,
            c = mdn_core::activation::SIGMOID_CLAMP
        ),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A valid blob of a 1 -> 1 -> 1 network, K = 1, D = 1, written by
    /// mdn-core's writer, with payload value `index` set to `value` and a
    /// correct checksum (the writer does not check the std's sign).
    fn blob_with(index: usize, value: f32) -> Vec<u8> {
        let header = Header {
            dims: Dims { input: 1, hidden1: 1, hidden2: 1, mixtures: 1, outputs: 1 },
            activation: blob::Activation::Tanh,
            sigma_max: 5.0,
            safe_threshold: None,
            meta: Metadata { kind: ModelKind::Mdn, seed: 0, data_hash: 0, note: Note::new("") },
        };
        let mut values = vec![1.0f32; header.dims.payload_len().unwrap()];
        values[index] = value;
        let mut bytes = vec![0u8; blob::encoded_len(&header).unwrap()];
        blob::write(&header, values, &mut bytes).unwrap();
        bytes
    }

    #[test]
    fn refused_fields_are_explained_with_their_stored_value() {
        let e = parse(&blob_with(3, -2.0)).unwrap_err().to_string();
        assert!(e.ends_with("output_std[0] = -2 (a normalisation standard deviation must be > 0)"), "{e}");
        let e = parse(&blob_with(1, 0.0)).unwrap_err().to_string();
        assert!(e.ends_with("input_std[0] = 0 (a normalisation standard deviation must be > 0)"), "{e}");
        // σ_max is the f32 after the magic, version, five dimensions and activation.
        let mut bytes = blob_with(0, 0.0);
        bytes[11..15].copy_from_slice(&(-1.5f32).to_le_bytes());
        let e = parse(&bytes).unwrap_err().to_string();
        assert!(e.ends_with("sigma_max -1.5 (must be finite and > 0)"), "{e}");
        assert!(parse(&blob_with(0, 0.0)).is_ok());
    }
}
