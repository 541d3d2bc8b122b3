//! # mdn-train
//!
//! The host side of the project: trains the paper's models on CSV data and
//! exports them as `mdn-core` weight blobs.
//!
//! | module | job |
//! |---|---|
//! | [`cli`] | what `mdn-train` and `driving-study` share: printing to a closable stdout, exit codes |
//! | [`calibrate`] | the safe-mode threshold as a percentile of validation ln(explained variance) |
//! | [`data`] | CSV reading with line-numbered errors, z-score statistics |
//! | [`scalar`] | `f32`/`f64` with a strided GEMM (matrixmultiply) |
//! | [`head`] | what a network predicts: a Gaussian mixture or a linear head |
//! | [`model`] | the MLP trunk (two tanh layers) and its head's forward and backward passes |
//! | [`loss`] | mixture NLL (log-sum-exp, optional `+ε` form) and squared loss, with gradients |
//! | [`train`] | Adam, minibatches, weight decay, validation, early stopping |
//! | [`mc_dropout`] | Kendall & Gal's MC-dropout prediction |
//! | [`novelty`] | fits mdn-core's novelty signals: a k-center coreset of the inputs, a feature-space density |
//! | [`kind`] | the blob's model kind of a trained network |
//! | [`export`] | blob and JSON export, blob → model import |
//! | [`onnx`] | import of an MDN trained elsewhere (PyTorch via ONNX) into a blob |
//! | [`quantise`] | post-training quantisation into the fixed-point blob (format v2) |
//! | [`predict`] | batch prediction through `mdn-core` (or MC dropout) |
//!
//! Every run is reproducible from its seed: the same seed and data give the
//! same blob bytes on the same machine.

pub mod calibrate;
pub mod cli;
pub mod data;
pub mod ensemble;
pub mod export;
pub mod figure;
pub mod head;
pub mod kind;
pub mod loss;
pub mod mc_dropout;
pub mod model;
pub mod novelty;
pub mod onnx;
pub mod predict;
pub mod quantise;
pub mod scalar;
pub mod signing;
pub mod stats;
pub mod study;
pub mod train;
