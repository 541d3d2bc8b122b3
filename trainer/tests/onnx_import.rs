//! `mdn-train import` on the committed PyTorch fixtures (tests/onnx/, made by
//! `scripts/pytorch_fixtures.py`): mdn-core on the imported blob against
//! PyTorch's own outputs, and the refusals.

use mdn_core::blob::Blob;
use mdn_core::{DynNetwork, DynPrediction};
use mdn_train::data::Normaliser;
use mdn_train::onnx::{import, ImportError, Normalisation};
use serde_json::Value;
use std::path::PathBuf;

fn fixture(name: &str) -> Vec<u8> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/onnx").join(name);
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn expected() -> Value {
    serde_json::from_slice(&fixture("expected.json")).unwrap()
}

fn rows(v: &Value) -> Vec<Vec<f32>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect())
        .collect()
}

fn floats(v: &Value) -> Vec<f32> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect()
}

/// The normalisation the single-row graph leaves out, as the command line gives it.
fn given() -> Normalisation {
    let n = &expected()["normalisation"];
    let norm = |m: &str, s: &str| Some(Normaliser { mean: floats(&n[m]), std: floats(&n[s]) });
    Normalisation { input: norm("in_mean", "in_std"), output: norm("out_mean", "out_std") }
}

/// The tolerance of mdn-core against PyTorch, both f32: |a − b| ≤ 1e-5 + 1e-4·|b|.
/// Weights, statistics and σ_max reach the blob bit for bit; what differs is
/// the order of the sums and the tanh/sigmoid/exp implementations.
fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-5 + 1e-4 * b.abs()
}

/// Evaluates the blob on every fixture input and checks each output against PyTorch's.
fn check_against_pytorch(blob: &[u8]) -> f32 {
    let e = expected();
    let blob = Blob::parse(blob).unwrap();
    let values: Vec<f32> = blob.values().collect();
    let net = DynNetwork::new(blob.header(), &values).unwrap();
    let mut scratch = vec![0.0; net.scratch_len()];
    let mut outputs = vec![0.0; net.output_len()];
    let mut worst = 0.0f32;
    for (r, x) in rows(&e["inputs"]).iter().enumerate() {
        let mut p = DynPrediction::new(&net, &mut outputs).unwrap();
        net.evaluate(x, &mut scratch, &mut p).unwrap();
        let got: [(&str, &[f32]); 6] = [
            ("pi", p.weights),
            ("mu", p.means),
            ("var", p.variances),
            ("mean", p.mean),
            ("explained", p.explained),
            ("unexplained", p.unexplained),
        ];
        for (key, got) in got {
            let want = &rows(&e[key])[r];
            assert_eq!(got.len(), want.len(), "{key}");
            for (g, w) in got.iter().zip(want) {
                assert!(close(*g, *w), "row {r} {key}: mdn-core {g}, PyTorch {w}");
                worst = worst.max((g - w).abs() / w.abs().max(1e-3));
            }
        }
    }
    worst
}

#[test]
fn the_batched_graph_with_its_normalisation_matches_pytorch() {
    let bytes = fixture("mdn_batch_opset17.onnx");
    let m = import(&bytes, &Normalisation::default()).unwrap();
    assert_eq!((m.arch.input, m.arch.hidden), (4, [16, 16]));
    assert_eq!(m.provenance.opset, 17);
    assert!(m.provenance.batch);
    assert!(m.provenance.producer.starts_with("pytorch"), "{}", m.provenance.producer);
    let n = &expected()["normalisation"];
    assert_eq!(m.input_norm.mean, floats(&n["in_mean"]), "the graph's statistics reach the blob bit for bit");
    assert_eq!(m.input_norm.std, floats(&n["in_std"]));
    assert_eq!(m.output_norm.std, floats(&n["out_std"]));
    let blob = m.to_blob("test").unwrap();
    let worst = check_against_pytorch(&blob);
    assert!(worst > 0.0, "the comparison compares something");
}

#[test]
fn the_single_row_graph_with_the_normalisation_given_matches_pytorch_and_the_batched_import() {
    let bytes = fixture("mdn_single_opset18.onnx");
    let m = import(&bytes, &given()).unwrap();
    assert_eq!(m.provenance.opset, 18);
    assert!(!m.provenance.batch);
    check_against_pytorch(&m.to_blob("test").unwrap());
    // The same weights through the other exporter: the same network.
    let batched = import(&fixture("mdn_batch_opset17.onnx"), &Normalisation::default()).unwrap();
    assert_eq!(m.params, batched.params);
    assert_eq!((m.input_norm, m.output_norm), (batched.input_norm, batched.output_norm));
}

#[test]
fn without_the_normalisation_the_single_row_graph_is_a_different_network() {
    let m = import(&fixture("mdn_single_opset18.onnx"), &Normalisation::default()).unwrap();
    assert_eq!(m.input_norm.std, vec![1.0; 4]);
    let blob = m.to_blob("test").unwrap();
    let r = std::panic::catch_unwind(|| check_against_pytorch(&blob));
    assert!(r.is_err(), "without its statistics the import must not match PyTorch");
}

#[test]
fn the_normalisation_cannot_be_given_twice() {
    let err = import(&fixture("mdn_batch_opset17.onnx"), &given()).unwrap_err();
    assert!(matches!(err, ImportError::Normalisation(_)), "{err}");
}

#[test]
fn a_relu_trunk_is_refused_naming_the_node() {
    let err = import(&fixture("refused_relu.onnx"), &Normalisation::default()).unwrap_err();
    let ImportError::Activation { node, found, place, .. } = &err else { panic!("{err}") };
    assert_eq!((found.as_str(), place.as_str(), node.op.as_str()), ("Relu", "on hidden layer 1", "Relu"));
    assert!(err.to_string().contains("tanh"), "{err}");
}

#[test]
fn exp_variances_are_refused_naming_the_node() {
    let err = import(&fixture("refused_exp.onnx"), &Normalisation::default()).unwrap_err();
    let ImportError::Activation { found, place, .. } = &err else { panic!("{err}") };
    assert_eq!((found.as_str(), place.as_str()), ("Exp", "on a head"));
    assert!(err.to_string().contains("sigmoid"), "{err}");
}

#[test]
fn bytes_that_are_not_onnx_are_a_decode_error() {
    let err = import(b"not a protobuf at all \xff\xff", &Normalisation::default()).unwrap_err();
    assert!(matches!(err, ImportError::Decode(_)), "{err}");
}
