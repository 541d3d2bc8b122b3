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
    eprintln!("f32 against PyTorch: largest relative difference {worst:.2e}");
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

/// The quantised import against PyTorch, with the fixed-point path's stated
/// bounds (docs/fixed-point/README.md): the mixture mean within 1 % of each
/// output's range over the fixture rows, ln(explained variance summed over
/// the outputs) within 0.1.
#[test]
fn the_quantised_import_stays_within_the_fixed_point_bounds_of_pytorch() {
    use mdn_core::fixed::{q16_from_f32, q16_to_f64, q32_to_f64, QNetwork, QScratch};
    let e = expected();
    let m = import(&fixture("mdn_batch_opset17.onnx"), &Normalisation::default()).unwrap();
    let (qblob, _) = mdn_train::quantise::quantise(&m.to_blob("test").unwrap(), None).unwrap();
    let mut q = Box::new(QNetwork::<4, 16, 16, 3, 2>::zeroed());
    q.load_into(&qblob).unwrap();
    let mut s = QScratch::new();
    let means = rows(&e["mean"]);
    let range: Vec<f64> = (0..2)
        .map(|d| {
            let col = means.iter().map(|r| f64::from(r[d]));
            col.clone().fold(f64::MIN, f64::max) - col.fold(f64::MAX, f64::min)
        })
        .collect();
    let (mut worst_mean, mut worst_ln) = (0.0f64, 0.0f64);
    let explained = rows(&e["explained"]);
    for (r, x) in rows(&e["inputs"]).iter().enumerate() {
        let p = q.evaluate(&std::array::from_fn(|i| q16_from_f32(x[i])), &mut s);
        for d in 0..2 {
            worst_mean = worst_mean.max((q16_to_f64(p.mean[d]) - f64::from(means[r][d])).abs() / range[d]);
        }
        // The gate's signal: summed over the outputs, as the bound is stated.
        let want = explained[r].iter().map(|&v| f64::from(v)).sum::<f64>().ln();
        worst_ln = worst_ln.max((q32_to_f64(p.explained_sum()).ln() - want).abs());
    }
    eprintln!(
        "fixed point against PyTorch: mixture mean {:.4} % of the range, |ln explained| {worst_ln:.4}",
        100.0 * worst_mean
    );
    assert!(worst_mean < 0.01, "mixture mean off by {:.3} % of the range", 100.0 * worst_mean);
    assert!(worst_ln < 0.1, "ln explained variance off by {worst_ln}");
}

/// Graphs built here, each one change away from the layout.
mod built {
    use mdn_train::onnx::proto::*;
    use prost::Message;

    pub fn tensor(name: &str, dims: &[i64], values: Vec<f32>) -> TensorProto {
        TensorProto { name: name.into(), dims: dims.to_vec(), data_type: 1, float_data: values, ..Default::default() }
    }

    pub fn node(op: &str, name: &str, inputs: &[&str], output: &str) -> NodeProto {
        NodeProto {
            op_type: op.into(),
            name: name.into(),
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![output.into()],
            ..Default::default()
        }
    }

    fn value(name: &str, dims: &[DimensionProto]) -> ValueInfoProto {
        let shape = TensorShapeProto { dim: dims.to_vec() };
        let t = TensorTypeProto { elem_type: 1, shape: Some(shape) };
        ValueInfoProto { name: name.into(), r#type: Some(TypeProto { tensor_type: Some(t) }) }
    }

    pub fn fixed(v: i64) -> DimensionProto {
        DimensionProto { dim_value: Some(v), dim_param: None }
    }

    pub fn named(p: &str) -> DimensionProto {
        DimensionProto { dim_value: None, dim_param: Some(p.into()) }
    }

    /// `name = x·Wᵀ + b` as PyTorch's Gemm, with small deterministic weights.
    fn gemm(g: &mut GraphProto, name: &str, x: &str, n_in: usize, n_out: usize) {
        let w = (0..n_in * n_out).map(|i| ((i * 7919 % 97) as f32 / 97.0 - 0.5) * 0.6).collect();
        g.initializer.push(tensor(&format!("{name}.w"), &[n_out as i64, n_in as i64], w));
        g.initializer.push(tensor(&format!("{name}.b"), &[n_out as i64], vec![0.01; n_out]));
        let mut n = node("Gemm", name, &[x, &format!("{name}.w"), &format!("{name}.b")], name);
        n.attribute.push(AttributeProto { name: "transB".into(), i: 1, ..Default::default() });
        g.node.push(n);
    }

    /// A valid MDN graph: 3 inputs, 8 and 8 hidden, K = 2, D = 2 (means and
    /// variances `mean_out` wide), σ_max 4.
    pub fn mdn(feature_dim: DimensionProto, mean_out: usize, var_out: usize) -> GraphProto {
        let mut g = GraphProto::default();
        g.input.push(value("x", &[named("batch"), feature_dim]));
        gemm(&mut g, "l1", "x", 3, 8);
        g.node.push(node("Tanh", "t1", &["l1"], "h1"));
        gemm(&mut g, "l2", "h1", 8, 8);
        g.node.push(node("Tanh", "t2", &["l2"], "h2"));
        gemm(&mut g, "logits", "h2", 8, 2);
        g.node.push(node("Softmax", "softmax", &["logits"], "pi"));
        gemm(&mut g, "mu", "h2", 8, mean_out);
        gemm(&mut g, "raw", "h2", 8, var_out);
        g.node.push(node("Sigmoid", "sigmoid", &["raw"], "s"));
        g.initializer.push(tensor("sigma_max", &[], vec![4.0]));
        g.node.push(node("Mul", "scale", &["s", "sigma_max"], "var"));
        for o in ["pi", "mu", "var"] {
            g.output.push(ValueInfoProto { name: o.into(), r#type: None });
        }
        g
    }

    pub fn bytes(graph: GraphProto, opset: i64) -> Vec<u8> {
        let opset_import = vec![OperatorSetIdProto { domain: String::new(), version: opset }];
        ModelProto {
            ir_version: 8,
            opset_import,
            producer_name: "test".into(),
            graph: Some(graph),
            ..Default::default()
        }
        .encode_to_vec()
    }
}

fn import_built(graph: mdn_train::onnx::proto::GraphProto) -> Result<mdn_train::onnx::ImportedOnnx, ImportError> {
    import(&built::bytes(graph, 17), &Normalisation::default())
}

#[test]
fn a_built_graph_of_the_layout_imports_with_its_sigma_max() {
    let m = import_built(built::mdn(built::fixed(3), 4, 4)).unwrap();
    let mdn_train::model::Head::Mixture { k, d, sigma_max, .. } = m.arch.head else { panic!() };
    assert_eq!((m.arch.input, m.arch.hidden, k, d, sigma_max), (3, [8, 8], 2, 2, 4.0));
    assert_eq!(m.input_norm.std, vec![1.0; 3], "no normalisation in the graph: the identity");
}

#[test]
fn a_dynamic_feature_axis_is_refused() {
    let err = import_built(built::mdn(built::named("features"), 4, 4)).unwrap_err();
    assert_eq!(err, ImportError::DynamicShape { input: "x".into(), axis: 1, param: "features".into() });
}

#[test]
fn heads_whose_sizes_disagree_are_refused() {
    let err = import_built(built::mdn(built::fixed(3), 4, 6)).unwrap_err();
    assert!(matches!(err, ImportError::HeadSizes(_)), "{err}");
    let err = import_built(built::mdn(built::fixed(3), 5, 5)).unwrap_err();
    assert!(err.to_string().contains("K·D"), "{err}");
}

#[test]
fn an_operator_outside_the_layout_is_refused_naming_the_node() {
    let mut g = built::mdn(built::fixed(3), 4, 4);
    g.node[1] = built::node("LayerNormalization", "norm1", &["l1"], "h1");
    let err = import_built(g).unwrap_err();
    let ImportError::UnsupportedOp { node, op, .. } = &err else { panic!("{err}") };
    assert_eq!((node.name.as_str(), node.index, op.as_str()), ("norm1", 1, "LayerNormalization"));
}

#[test]
fn a_residual_connection_is_refused() {
    let mut g = built::mdn(built::fixed(3), 4, 4);
    // h2 = tanh(l2) + h1: the second layer's output adds the first's.
    g.node[3] = built::node("Tanh", "t2", &["l2"], "t2out");
    g.node.insert(4, built::node("Add", "residual", &["t2out", "h1"], "h2"));
    let err = import_built(g).unwrap_err();
    let ImportError::Layout { node, expected, .. } = &err else { panic!("{err}") };
    assert_eq!(node.name, "residual");
    assert!(expected.contains("feed-forward"), "{err}");
}

#[test]
fn a_head_on_the_first_hidden_layer_is_refused() {
    let mut g = built::mdn(built::fixed(3), 4, 4);
    for n in &mut g.node {
        for i in &mut n.input {
            if i == "h2" {
                *i = "h1".into();
            }
        }
    }
    // The softmax then sits where the second tanh belongs.
    let err = import_built(g).unwrap_err();
    let ImportError::Activation { found, place, .. } = &err else { panic!("{err}") };
    assert_eq!((found.as_str(), place.as_str()), ("Softmax", "on hidden layer 2"));
}

#[test]
fn an_unknown_opset_and_a_missing_value_are_refused() {
    let err = import(&built::bytes(built::mdn(built::fixed(3), 4, 4), 99), &Normalisation::default()).unwrap_err();
    assert!(matches!(err, ImportError::Opset { version: 99, .. }), "{err}");
    let mut g = built::mdn(built::fixed(3), 4, 4);
    g.node[1].input[0] = "nowhere".into();
    let err = import_built(g).unwrap_err();
    assert!(matches!(&err, ImportError::Undefined { value, .. } if value == "nowhere"), "{err}");
}

#[test]
fn a_means_scale_that_is_no_standard_deviation_is_refused() {
    // The fuzzer's find: the means multiplied by a negative constant.
    let mut g = built::mdn(built::fixed(3), 4, 4);
    g.initializer.push(built::tensor("flip", &[], vec![-1.5]));
    let mu = g.node.iter().position(|n| n.output[0] == "mu").unwrap();
    g.node[mu].output[0] = "mu_raw".into();
    g.node.push(built::node("Mul", "flip_means", &["mu_raw", "flip"], "mu"));
    let err = import_built(g).unwrap_err();
    assert!(matches!(err, ImportError::Normalisation(_)), "{err}");
    assert!(err.to_string().contains("output 0's standard deviation -1.5"), "{err}");
}
