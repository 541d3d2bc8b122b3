//! `mdn-train import`: an MDN trained elsewhere (PyTorch, exported with
//! `torch.onnx.export`) into the blob format `mdn-core` loads.
//!
//! The graph must have the documented layout (docs/onnx-import.md), the
//! network `mdn-core` evaluates:
//!
//! ```text
//! x ─[(x − mean) / std]─ Linear ─ tanh ─ Linear ─ tanh ─┬─ Linear ─ softmax            → π   [K]
//!                                                       ├─ Linear [─ reshape] [· std + mean] → μ [K·D]
//!                                                       └─ Linear [─ reshape] ─ sigmoid · σ_max [· std²] → Σ [K·D]
//! ```
//!
//! A linear map is `Gemm` or `MatMul` (+ `Add`); the normalisation, the
//! output scaling and anything else constant (a `Pow(std, 2)`, a reshape's
//! shape computed from `Shape` of the input) is folded. The input may have
//! a leading batch axis, fixed or dynamic; every other axis must be fixed.
//! Anything else is refused with an [`ImportError`] that names the node and
//! what the layout expected: another operator, another activation (ReLU;
//! `exp` or softplus variances, which σ_max·sigmoid cannot hold), a
//! residual, heads whose sizes disagree, a dynamic feature axis.
//!
//! The normalisation is the graph's, or given here ([`Normalisation`]) for a
//! graph that expects normalised inputs and gives normalised outputs; not
//! both.

pub mod error;
mod graph;
pub mod proto;
pub mod tensor;

pub use error::{ImportError, NodeRef};

use crate::data::Normaliser;
use crate::export::blob_of;
use crate::model::{Arch, Head, Params};
use graph::{Linear, Stage};
use mdn_core::blob::{Metadata, ModelKind, Note};
use nalgebra::DMatrix;
use prost::Message;

/// The statistics the importer puts in the blob when the graph has none.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Normalisation {
    /// Input mean and standard deviation, per feature.
    pub input: Option<Normaliser>,
    /// Output mean and standard deviation, per output.
    pub output: Option<Normaliser>,
}

/// Where an imported network came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Provenance {
    /// The exporting tool and its version (`pytorch 2.16.0`).
    pub producer: String,
    /// The default domain's operator set version.
    pub opset: i64,
    /// The ONNX IR version.
    pub ir_version: i64,
    /// Whether the input has a batch axis.
    pub batch: bool,
    /// Nodes in the graph.
    pub nodes: usize,
    /// FNV-1a 64 of the ONNX file's bytes (stored as the blob's data hash).
    pub file_hash: u64,
    /// Whether the graph itself normalises its input and scales its outputs.
    pub graph_statistics: [bool; 2],
}

/// A network read from an ONNX graph, in the trainer's layout.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportedOnnx {
    /// Sizes and head.
    pub arch: Arch,
    /// Parameters.
    pub params: Params<f32>,
    /// Input statistics.
    pub input_norm: Normaliser,
    /// Output statistics.
    pub output_norm: Normaliser,
    /// Where it came from.
    pub provenance: Provenance,
}

/// The highest default-domain operator set whose operators the importer
/// knows.
pub const MAX_OPSET: i64 = 25;

/// FNV-1a 64, the blob's data hash.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3))
}

/// Reads an ONNX model's bytes as an MDN.
///
/// # Errors
/// [`ImportError`]: bytes that are not ONNX, a graph that is not the
/// layout (the node named), sizes that disagree, a normalisation given twice.
pub fn import(bytes: &[u8], given: &Normalisation) -> Result<ImportedOnnx, ImportError> {
    let model = proto::ModelProto::decode(bytes).map_err(|e| ImportError::Decode(e.to_string()))?;
    let graph = model.graph.as_ref().ok_or(ImportError::NoGraph)?;
    let opset = opset(&model)?;
    if !graph.sparse_initializer.is_empty() {
        return Err(ImportError::Graph("the graph has sparse initializers".into()));
    }
    let (input, batch, features) = input_of(graph)?;
    let walked = graph::walk(graph, input, batch, features, opset)?;
    let heads = Heads::of(walked.outputs)?;
    let provenance = Provenance {
        producer: format!("{} {}", model.producer_name, model.producer_version).trim().to_string(),
        opset,
        ir_version: model.ir_version,
        batch,
        nodes: graph.node.len(),
        file_hash: fnv1a(bytes),
        graph_statistics: [false; 2],
    };
    heads.assemble(given, provenance)
}

/// The default domain's operator set.
fn opset(model: &proto::ModelProto) -> Result<i64, ImportError> {
    let default = model.opset_import.iter().find(|o| o.domain.is_empty() || o.domain == "ai.onnx");
    match default {
        Some(o) if (7..=MAX_OPSET).contains(&o.version) => Ok(o.version),
        Some(o) => Err(ImportError::Opset { domain: o.domain.clone(), version: o.version }),
        None => Err(ImportError::Graph("the model imports no default-domain operator set".into())),
    }
}

/// The one graph input that is not an initializer: its name, whether it
/// has a batch axis, and its features.
fn input_of(graph: &proto::GraphProto) -> Result<(&str, bool, usize), ImportError> {
    let inputs: Vec<&proto::ValueInfoProto> =
        graph.input.iter().filter(|i| !graph.initializer.iter().any(|t| t.name == i.name)).collect();
    let [input] = inputs[..] else {
        let names: Vec<&str> = inputs.iter().map(|i| i.name.as_str()).collect();
        return Err(ImportError::Graph(format!("the graph has {} inputs {names:?}; an MDN has one", inputs.len())));
    };
    let tensor = input.r#type.as_ref().and_then(|t| t.tensor_type.as_ref());
    let shape_of = |found: String| ImportError::Shape {
        what: format!("input {:?}", input.name),
        found,
        expected: "[features] or [batch, features], float".into(),
    };
    let tensor = tensor.ok_or_else(|| shape_of("no tensor type".into()))?;
    if tensor.elem_type != 1 {
        return Err(shape_of(format!("element type {}", tensor.elem_type)));
    }
    let dims = &tensor.shape.as_ref().ok_or_else(|| shape_of("no shape".into()))?.dim;
    let batch = match dims.len() {
        1 => false,
        2 => true,
        n => return Err(shape_of(format!("{n} axes"))),
    };
    let last = &dims[dims.len() - 1];
    let features = match (last.dim_value, &last.dim_param) {
        (Some(v), _) if v > 0 && v <= i64::from(mdn_core::blob::MAX_DIM) => v as usize,
        (Some(v), _) if v > 0 => {
            return Err(shape_of(format!("{v} features, above the blob's {}", mdn_core::blob::MAX_DIM)))
        }
        (_, Some(p)) => {
            return Err(ImportError::DynamicShape { input: input.name.clone(), axis: dims.len() - 1, param: p.clone() })
        }
        _ => return Err(shape_of("a feature axis of unknown size".into())),
    };
    Ok((&input.name, batch, features))
}

/// The three heads found among the graph's outputs.
struct Heads {
    logits: (Linear, Vec<usize>),
    means: (Linear, Vec<usize>),
    variances: (Linear, Vec<f32>, Vec<usize>),
}

impl Heads {
    fn of(outputs: Vec<(String, graph::Act)>) -> Result<Heads, ImportError> {
        let (mut logits, mut means, mut variances) = (None, None, None);
        for (name, act) in outputs {
            let slot_taken = |what: &str| ImportError::Graph(format!("output {name:?} is a second {what} head"));
            match act.stage {
                Stage::Logits(l) if logits.is_none() => logits = Some((l, act.row)),
                Stage::Logits(_) => return Err(slot_taken("logits")),
                Stage::Linear(l) if l.trunk.layers.len() == 2 && means.is_none() => means = Some((l, act.row)),
                Stage::Linear(l) if l.trunk.layers.len() == 2 => return Err(slot_taken("means")),
                Stage::Variance(l, f) if variances.is_none() => variances = Some((l, f, act.row)),
                Stage::Variance(..) => return Err(slot_taken("variance")),
                other => {
                    let what = match other {
                        Stage::Input(_) => "the input".to_string(),
                        Stage::Hidden(t) => format!("hidden layer {}", t.layers.len()),
                        Stage::Linear(l) => {
                            format!("a linear map of hidden layer {} without its activation", l.trunk.layers.len())
                        }
                        _ => "a head".to_string(),
                    };
                    return Err(ImportError::Graph(format!(
                        "output {name:?} is {what}; the outputs are the three heads (softmax weights, means, variances)"
                    )));
                }
            }
        }
        let missing = |what: &str| ImportError::Graph(format!("no output is the {what} head"));
        Ok(Heads {
            logits: logits.ok_or_else(|| missing("mixture weights (a softmax of a linear map of hidden layer 2)"))?,
            means: means.ok_or_else(|| missing("means (a linear map of hidden layer 2)"))?,
            variances: variances
                .ok_or_else(|| missing("variances (sigma_max * sigmoid of a linear map of hidden layer 2)"))?,
        })
    }

    fn assemble(self, given: &Normalisation, mut provenance: Provenance) -> Result<ImportedOnnx, ImportError> {
        let (logits, logit_row) = self.logits;
        let (means, mean_row) = self.means;
        let (variances, factor, var_row) = self.variances;
        let trunk = &logits.trunk;
        if means.trunk != *trunk || variances.trunk != *trunk {
            return Err(ImportError::Graph("the three heads do not read the same hidden layers".into()));
        }
        let k = logits.b.len();
        let n = means.b.len();
        if k == 0 || n == 0 || n % k != 0 || variances.b.len() != n {
            return Err(ImportError::HeadSizes(format!(
                "{k} logits, {n} means and {} variances; the means and variances must be K·D each for K = {k}",
                variances.b.len()
            )));
        }
        let d = n / k;
        for (what, row) in [("means", &mean_row), ("variances", &var_row)] {
            if *row != [n] && *row != [k, d] {
                return Err(ImportError::HeadSizes(format!(
                    "the {what} are shaped {row:?} per row; expected [{n}] or [{k}, {d}] (component-major)"
                )));
            }
        }
        if logit_row != [k] {
            return Err(ImportError::HeadSizes(format!(
                "the weights are shaped {logit_row:?} per row; expected [{k}]"
            )));
        }
        let per_output = |v: &[f32], what: &str| -> Result<Vec<f32>, ImportError> {
            let first = &v[..d];
            if v.chunks(d).all(|c| c == first) {
                Ok(first.to_vec())
            } else {
                Err(ImportError::HeadSizes(format!(
                    "the {what} differ between components; the blob holds one per output"
                )))
            }
        };
        let (scale, offset) =
            (per_output(&means.scale, "means' scales")?, per_output(&means.offset, "means' offsets")?);
        let factor = per_output(&factor, "variances' factors")?;
        let graph_out = scale.iter().any(|&s| s != 1.0) || offset.iter().any(|&o| o != 0.0);
        let output_norm = match (&given.output, graph_out) {
            (Some(_), true) => {
                return Err(ImportError::Normalisation(
                    "the output statistics are given on the command line and the graph scales its means too".into(),
                ))
            }
            (Some(o), false) => checked(o, d, "output")?,
            // A scale ≤ 0 on the means is not a standard deviation the blob can hold.
            (None, _) => checked(&Normaliser { mean: offset, std: scale.clone() }, d, "output")?,
        };
        // The graph's own output scale (1 when the statistics come from the command line).
        let sigma: Vec<f64> =
            factor.iter().zip(&scale).map(|(&f, &s)| f64::from(f) / (f64::from(s) * f64::from(s))).collect();
        let sigma_max = sigma[0];
        if !(sigma_max.is_finite() && sigma_max > 0.0) || sigma.iter().any(|s| (s / sigma_max - 1.0).abs() > 1e-5) {
            return Err(ImportError::HeadSizes(format!(
                "the variances' factor per output over the outputs' std² is {sigma:?}; the blob holds one sigma_max > 0 \
                 (sigma_max · sigmoid(raw) · std²)"
            )));
        }
        let input_norm = match (&given.input, trunk.normalises) {
            (Some(_), true) => {
                return Err(ImportError::Normalisation(
                    "the input statistics are given on the command line and the graph normalises its input too".into(),
                ))
            }
            (Some(i), false) => checked(i, trunk.mean.len(), "input")?,
            (None, _) => {
                checked(&Normaliser { mean: trunk.mean.clone(), std: trunk.std.clone() }, trunk.mean.len(), "input")?
            }
        };
        provenance.graph_statistics = [trunk.normalises, graph_out];
        let [(w1, b1), (w2, b2)] = [&trunk.layers[0], &trunk.layers[1]].map(|(w, b)| (w.clone(), b.clone()));
        let parts: [(&str, &[f32]); 10] = [
            ("hidden layer 1's weights", w1.as_slice()),
            ("hidden layer 1's bias", &b1),
            ("hidden layer 2's weights", w2.as_slice()),
            ("hidden layer 2's bias", &b2),
            ("the logits' weights", logits.w.as_slice()),
            ("the logits' bias", &logits.b),
            ("the means' weights", means.w.as_slice()),
            ("the means' bias", &means.b),
            ("the variances' weights", variances.w.as_slice()),
            ("the variances' bias", &variances.b),
        ];
        if let Some((what, _)) = parts.iter().find(|(_, v)| v.iter().any(|x| !x.is_finite())) {
            return Err(ImportError::Graph(format!(
                "{what} hold a NaN or infinite value (after folding the graph's constants)"
            )));
        }
        let h2 = w2.ncols();
        let mut w3 = DMatrix::zeros(h2, k + 2 * n);
        w3.columns_mut(0, k).copy_from(&logits.w);
        w3.columns_mut(k, n).copy_from(&means.w);
        w3.columns_mut(k + n, n).copy_from(&variances.w);
        let b3: Vec<f32> = logits.b.iter().chain(&means.b).chain(&variances.b).copied().collect();
        let row = |v: &[f32]| DMatrix::from_row_slice(1, v.len(), v);
        Ok(ImportedOnnx {
            arch: Arch {
                input: w1.nrows(),
                hidden: [w1.ncols(), h2],
                head: Head::Mixture { k, d, sigma_max, epsilon: None },
            },
            params: Params { blocks: [w1, row(&b1), w2, row(&b2), w3, row(&b3)] },
            input_norm,
            output_norm,
            provenance,
        })
    }
}

/// `n` statistics with finite means and positive finite deviations.
fn checked(norm: &Normaliser, n: usize, what: &str) -> Result<Normaliser, ImportError> {
    if norm.mean.len() != n || norm.std.len() != n {
        return Err(ImportError::Normalisation(format!(
            "{} {what} means and {} deviations for {n} {what}s",
            norm.mean.len(),
            norm.std.len()
        )));
    }
    if let Some((i, s)) = norm.std.iter().enumerate().find(|(_, s)| !(s.is_finite() && **s > 0.0)) {
        return Err(ImportError::Normalisation(format!(
            "{what} {i}'s standard deviation {s} is not positive and finite"
        )));
    }
    if let Some((i, m)) = norm.mean.iter().enumerate().find(|(_, m)| !m.is_finite()) {
        return Err(ImportError::Normalisation(format!("{what} {i}'s mean {m} is not finite")));
    }
    Ok(norm.clone())
}

impl ImportedOnnx {
    /// The blob of the imported network: kind MDN, seed 0, the ONNX file's
    /// hash as the data hash, `note` (e.g. the file's name and producer),
    /// no calibrated threshold.
    ///
    /// # Errors
    /// Sizes or σ_max the blob format cannot hold.
    pub fn to_blob(&self, note: &str) -> anyhow::Result<Vec<u8>> {
        let meta =
            Metadata { kind: ModelKind::Mdn, seed: 0, data_hash: self.provenance.file_hash, note: Note::new(note) };
        blob_of(&self.arch, &self.params, [&self.input_norm, &self.output_norm], meta, None)
    }
}
