//! The walk over an ONNX graph: every node, in order, on values that are
//! either constants (folded) or the input's way through the MDN layout
//! ([`Stage`]). A node that does not fit the layout is refused, named.

use super::error::{ImportError, NodeRef};
use super::proto::{AttributeProto, GraphProto, NodeProto};
use super::tensor::{binary, broadcast_to, Const, Int};
use nalgebra::DMatrix;
use std::collections::HashMap;
use std::rc::Rc;

mod fold;
use fold::{cast, constant};

/// The input's normalisation and the hidden layers before a value:
/// `z = (x − mean) / std`, then `tanh(z·W + b)` per layer.
#[derive(Clone, Debug, PartialEq)]
pub struct Trunk {
    /// Input mean, per feature.
    pub mean: Vec<f32>,
    /// Input standard deviation, per feature.
    pub std: Vec<f32>,
    /// Whether the graph normalises its input at all.
    pub normalises: bool,
    /// The hidden layers so far: `W` (inputs × outputs) and `b`.
    pub layers: Vec<(DMatrix<f32>, Vec<f32>)>,
}

/// A linear map of the trunk's last layer, and what followed it: the value
/// is `scale ⊙ (h·W + b) + offset`, element by element of a row.
#[derive(Clone, Debug, PartialEq)]
pub struct Linear {
    /// The trunk it reads.
    pub trunk: Rc<Trunk>,
    /// Weights, inputs × outputs.
    pub w: DMatrix<f32>,
    /// Bias.
    pub b: Vec<f32>,
    /// Scale applied after the bias.
    pub scale: Vec<f32>,
    /// Offset applied after the scale.
    pub offset: Vec<f32>,
}

impl Linear {
    /// The map folded into one `(W, b)`: `W·diag(scale)`, `b ⊙ scale + offset`.
    pub fn folded(&self) -> (DMatrix<f32>, Vec<f32>) {
        let mut w = self.w.clone();
        for (mut col, &s) in w.column_iter_mut().zip(&self.scale) {
            col *= s;
        }
        let b = self.b.iter().zip(&self.scale).zip(&self.offset).map(|((&b, &s), &o)| b * s + o).collect();
        (w, b)
    }

    /// Whether nothing followed the bias.
    fn plain(&self) -> bool {
        self.scale.iter().all(|&s| s == 1.0) && self.offset.iter().all(|&o| o == 0.0)
    }
}

/// Where a value that depends on the input stands in the MDN layout.
#[derive(Clone, Debug, PartialEq)]
pub enum Stage {
    /// The input, possibly normalised (the trunk has no layer).
    Input(Rc<Trunk>),
    /// A linear map of the trunk's last layer.
    Linear(Linear),
    /// After a tanh: the trunk's last layer.
    Hidden(Rc<Trunk>),
    /// The mixture logits head, after its softmax.
    Logits(Linear),
    /// The variance head: `factor ⊙ sigmoid(h·W + b)`.
    Variance(Linear, Vec<f32>),
}

/// A value that depends on the input: its stage and its shape.
#[derive(Clone, Debug, PartialEq)]
pub struct Act {
    /// Whether it has a leading batch axis.
    pub batch: bool,
    /// The shape of one row (without the batch axis).
    pub row: Vec<usize>,
    /// Its stage.
    pub stage: Stage,
}

impl Act {
    fn len(&self) -> usize {
        self.row.iter().product()
    }

    fn full_shape(&self) -> Vec<usize> {
        if self.batch {
            std::iter::once(1).chain(self.row.iter().copied()).collect()
        } else {
            self.row.clone()
        }
    }

    fn rank(&self) -> usize {
        self.row.len() + usize::from(self.batch)
    }
}

/// A value of the walk.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// Known before run time.
    Const(Const),
    /// Depends on the input.
    Act(Act),
}

/// The walk's result: the graph's outputs by name.
pub struct Walked {
    /// Every output, in the graph's order.
    pub outputs: Vec<(String, Act)>,
}

/// The activations that mean the graph is some other network, named as in
/// the errors.
const OTHER_ACTIVATIONS: [&str; 12] = [
    "Relu",
    "LeakyRelu",
    "Elu",
    "Selu",
    "Gelu",
    "Softplus",
    "Softsign",
    "HardSigmoid",
    "HardSwish",
    "Mish",
    "Clip",
    "PRelu",
];

struct Walk<'g> {
    values: HashMap<&'g str, Value>,
    opset: i64,
}

/// Runs every node of `graph` from `input` (a row of `features`, with a
/// batch axis if `batch`; the trunk `start`).
///
/// # Errors
/// The first node that does not fit the MDN layout, or a graph output that
/// no node defines.
pub fn walk(graph: &GraphProto, input: &str, batch: bool, features: usize, opset: i64) -> Result<Walked, ImportError> {
    let mut w = Walk { values: HashMap::new(), opset };
    for t in &graph.initializer {
        w.values.insert(&t.name, Value::Const(Const::from_proto(t)?));
    }
    let trunk = Trunk { mean: vec![0.0; features], std: vec![1.0; features], normalises: false, layers: Vec::new() };
    w.values.insert(input, Value::Act(Act { batch, row: vec![features], stage: Stage::Input(Rc::new(trunk)) }));
    for (index, node) in graph.node.iter().enumerate() {
        let at = NodeRef { index, name: node.name.clone(), op: node.op_type.clone() };
        let outs = w.node(node, &at)?;
        for (name, v) in node.output.iter().zip(outs) {
            if !name.is_empty() {
                w.values.insert(name, v);
            }
        }
    }
    let mut outputs = Vec::new();
    for o in &graph.output {
        match w.values.get(o.name.as_str()) {
            Some(Value::Act(a)) => outputs.push((o.name.clone(), a.clone())),
            Some(Value::Const(_)) => {
                return Err(ImportError::Graph(format!("output {:?} does not depend on the input", o.name)))
            }
            None => return Err(ImportError::Graph(format!("output {:?} is defined by no node", o.name))),
        }
    }
    Ok(Walked { outputs })
}

fn attr<'n>(node: &'n NodeProto, name: &str) -> Option<&'n AttributeProto> {
    node.attribute.iter().find(|a| a.name == name)
}

fn attr_i(node: &NodeProto, name: &str, default: i64) -> i64 {
    attr(node, name).map_or(default, |a| a.i)
}

fn attr_f(node: &NodeProto, name: &str, default: f32) -> f32 {
    attr(node, name).map_or(default, |a| a.f)
}

fn layout(at: &NodeRef, found: impl Into<String>, expected: impl Into<String>) -> ImportError {
    ImportError::Layout { node: at.clone(), found: found.into(), expected: expected.into() }
}

fn unsupported(at: &NodeRef, node: &NodeProto, expected: &'static str) -> ImportError {
    let op = if node.domain.is_empty() { node.op_type.clone() } else { format!("{}::{}", node.domain, node.op_type) };
    ImportError::UnsupportedOp { node: at.clone(), op, expected }
}

/// The place of a stage, as errors name it.
fn place(stage: &Stage) -> String {
    match stage {
        Stage::Input(_) => "on the input".into(),
        Stage::Linear(l) if l.trunk.layers.len() < 2 => format!("on hidden layer {}", l.trunk.layers.len() + 1),
        Stage::Linear(_) => "on a head".into(),
        Stage::Hidden(t) => format!("after hidden layer {}", t.layers.len()),
        Stage::Logits(_) => "after the softmax".into(),
        Stage::Variance(..) => "after the variance's sigmoid".into(),
    }
}

impl<'g> Walk<'g> {
    fn get(&self, node: &NodeProto, at: &NodeRef, i: usize) -> Result<Option<&Value>, ImportError> {
        match node.input.get(i).map(String::as_str) {
            None | Some("") => Ok(None),
            Some(name) => self
                .values
                .get(name)
                .map(Some)
                .ok_or_else(|| ImportError::Undefined { node: at.clone(), value: name.to_string() }),
        }
    }

    fn need(&self, node: &NodeProto, at: &NodeRef, i: usize) -> Result<&Value, ImportError> {
        self.get(node, at, i)?.ok_or_else(|| layout(at, format!("no input {i}"), format!("input {i} given")))
    }

    fn need_const(&self, node: &NodeProto, at: &NodeRef, i: usize, what: &str) -> Result<&Const, ImportError> {
        match self.need(node, at, i)? {
            Value::Const(c) => Ok(c),
            Value::Act(_) => Err(layout(at, format!("its {what} depends on the input"), format!("a constant {what}"))),
        }
    }

    /// The values a node produces.
    fn node(&self, node: &NodeProto, at: &NodeRef) -> Result<Vec<Value>, ImportError> {
        if !node.domain.is_empty() && node.domain != "ai.onnx" {
            return Err(unsupported(at, node, "operators of the default domain"));
        }
        let op = node.op_type.as_str();
        let one = |v: Value| Ok(vec![v]);
        match op {
            "Constant" => one(Value::Const(constant(node, at)?)),
            "Identity" | "Dropout" => {
                if node.output.len() > 1 && node.output.get(1).is_some_and(|m| !m.is_empty()) {
                    return Err(layout(at, "its dropout mask is used", "an inference graph (no mask)"));
                }
                one(self.need(node, at, 0)?.clone())
            }
            "Cast" => match self.need(node, at, 0)? {
                Value::Const(c) => one(Value::Const(cast(c, attr_i(node, "to", 1), at)?)),
                Value::Act(a) if attr_i(node, "to", 1) == 1 => one(Value::Act(a.clone())),
                Value::Act(_) => Err(layout(at, "casts the input's way to a non-float type", "float throughout")),
            },
            "Add" | "Sub" | "Mul" | "Div" => one(self.arithmetic(node, at, op)?),
            "Pow" | "Sqrt" | "Reciprocal" | "Neg" => one(Value::Const(self.const_math(node, at, op)?)),
            "Gemm" | "MatMul" => one(self.linear(node, at, op)?),
            "Tanh" | "Sigmoid" | "Softmax" | "LogSoftmax" | "Exp" => one(self.activation(node, at, op)?),
            a if OTHER_ACTIVATIONS.contains(&a) => match self.need(node, at, 0)? {
                Value::Act(x) => Err(ImportError::Activation {
                    node: at.clone(),
                    found: a.to_string(),
                    place: place(&x.stage),
                    expected: expected_activation(&x.stage),
                }),
                Value::Const(_) => Err(unsupported(at, node, "constant folding of arithmetic and shapes only")),
            },
            "Reshape" | "Flatten" => one(self.reshape(node, at, op)?),
            "Shape" => one(Value::Const(self.shape(node, at)?)),
            "Gather" => one(Value::Const(self.gather(node, at)?)),
            "Unsqueeze" | "Squeeze" => one(Value::Const(self.squeeze(node, at, op)?)),
            "Concat" => one(Value::Const(self.concat(node, at)?)),
            _ => Err(unsupported(at, node, "Gemm/MatMul, Add, Tanh, Softmax, Sigmoid, Mul and shape operators")),
        }
    }

    fn arithmetic(&self, node: &NodeProto, at: &NodeRef, op: &str) -> Result<Value, ImportError> {
        let (a, b) = (self.need(node, at, 0)?, self.need(node, at, 1)?);
        let f: fn(f32, f32) -> f32 = match op {
            "Add" => |a, b| a + b,
            "Sub" => |a, b| a - b,
            "Mul" => |a, b| a * b,
            _ => |a, b| a / b,
        };
        match (a, b) {
            (Value::Const(x), Value::Const(y)) => binary(x, y, f).map(Value::Const).ok_or_else(|| {
                layout(at, format!("constants of shapes {:?} and {:?}", x.dims, y.dims), "shapes that broadcast")
            }),
            (Value::Act(x), Value::Act(_)) => Err(layout(
                at,
                format!("{op} of two values that depend on the input ({})", place(&x.stage)),
                "a plain feed-forward stack (no residual, no product of branches)",
            )),
            (Value::Act(x), Value::Const(c)) => Ok(Value::Act(affine(x, c, op, false, at)?)),
            (Value::Const(c), Value::Act(x)) => Ok(Value::Act(affine(x, c, op, true, at)?)),
        }
    }

    fn linear(&self, node: &NodeProto, at: &NodeRef, op: &str) -> Result<Value, ImportError> {
        let Value::Act(x) = self.need(node, at, 0)? else {
            return Err(layout(at, "its first operand is a constant", "the input's way as the first operand"));
        };
        let trunk = match &x.stage {
            Stage::Input(t) | Stage::Hidden(t) => t.clone(),
            s => {
                return Err(layout(
                    at,
                    format!("a linear map {}", place(s)),
                    "a linear map of the input or a tanh layer",
                ))
            }
        };
        if x.row.len() != 1 {
            return Err(ImportError::Shape {
                what: format!("{at}'s input"),
                found: format!("{:?} per row", x.row),
                expected: "one axis of features per row".into(),
            });
        }
        let n_in = x.row[0];
        let b_const = self.need_const(node, at, 1, "weight")?;
        if b_const.dims.len() != 2 {
            return Err(ImportError::Shape {
                what: format!("{at}'s weight"),
                found: format!("{:?}", b_const.dims),
                expected: "2 axes".into(),
            });
        }
        let values = b_const.floats().ok_or_else(|| layout(at, "an integer weight", "a float weight"))?;
        let (r, c) = (b_const.dims[0], b_const.dims[1]);
        let trans_b = op == "Gemm" && attr_i(node, "transB", 0) != 0;
        if op == "Gemm" && attr_i(node, "transA", 0) != 0 {
            return Err(layout(at, "transA = 1", "transA = 0 (rows are samples)"));
        }
        if op == "Gemm" && !x.batch {
            return Err(layout(
                at,
                "a Gemm on an input without a batch axis",
                "a batch axis (Gemm multiplies matrices)",
            ));
        }
        let alpha = if op == "Gemm" { attr_f(node, "alpha", 1.0) } else { 1.0 };
        let (rows, n_out) = if trans_b { (c, r) } else { (r, c) };
        if rows != n_in {
            return Err(ImportError::Shape {
                what: format!("{at}'s weight"),
                found: format!("{:?}{}", b_const.dims, if trans_b { " (transposed)" } else { "" }),
                expected: format!("{n_in} inputs, as the value it multiplies"),
            });
        }
        let w =
            DMatrix::from_fn(n_in, n_out, |j, i| alpha * if trans_b { values[i * c + j] } else { values[j * c + i] });
        let mut b = vec![0.0; n_out];
        if op == "Gemm" {
            if let Some(cv) = self.get(node, at, 2)? {
                let Value::Const(cc) = cv else {
                    return Err(layout(at, "a bias that depends on the input", "a constant bias"));
                };
                let beta = attr_f(node, "beta", 1.0);
                let full = if x.batch { vec![1, n_out] } else { vec![n_out] };
                let v = broadcast_to(cc, &full).ok_or_else(|| ImportError::Shape {
                    what: format!("{at}'s bias"),
                    found: format!("{:?}", cc.dims),
                    expected: format!("broadcastable to [{n_out}] for every row"),
                })?;
                b = v.iter().map(|&v| beta * v).collect();
            }
        }
        let stage = Stage::Linear(Linear { trunk, w, b, scale: vec![1.0; n_out], offset: vec![0.0; n_out] });
        Ok(Value::Act(Act { batch: x.batch, row: vec![n_out], stage }))
    }

    fn activation(&self, node: &NodeProto, at: &NodeRef, op: &str) -> Result<Value, ImportError> {
        let Value::Act(x) = self.need(node, at, 0)? else {
            return Err(unsupported(at, node, "constant folding of arithmetic and shapes only"));
        };
        let bad = |expected| ImportError::Activation {
            node: at.clone(),
            found: op.to_string(),
            place: place(&x.stage),
            expected,
        };
        let Stage::Linear(l) = &x.stage else { return Err(bad(expected_activation(&x.stage))) };
        let depth = l.trunk.layers.len();
        let stage = match (op, depth) {
            ("Tanh", 0 | 1) => {
                let mut t = (*l.trunk).clone();
                t.layers.push(l.folded());
                Stage::Hidden(Rc::new(t))
            }
            ("Softmax" | "LogSoftmax", 2) => {
                let default = if self.opset >= 13 { -1 } else { 1 };
                let axis = attr_i(node, "axis", default);
                let rank = x.rank() as i64;
                if x.row.len() != 1 || (axis != -1 && axis != rank - 1) {
                    return Err(layout(
                        at,
                        format!("{op} over axis {axis} of a value of rank {rank}"),
                        "a softmax over the last axis of the K logits",
                    ));
                }
                let (w, b) = l.folded();
                Stage::Logits(Linear {
                    scale: vec![1.0; b.len()],
                    offset: vec![0.0; b.len()],
                    w,
                    b,
                    trunk: l.trunk.clone(),
                })
            }
            ("Sigmoid", 2) => {
                let (w, b) = l.folded();
                let n = b.len();
                Stage::Variance(
                    Linear { scale: vec![1.0; n], offset: vec![0.0; n], w, b, trunk: l.trunk.clone() },
                    vec![1.0; n],
                )
            }
            _ => return Err(bad(expected_activation(&x.stage))),
        };
        Ok(Value::Act(Act { batch: x.batch, row: x.row.clone(), stage }))
    }

    fn reshape(&self, node: &NodeProto, at: &NodeRef, op: &str) -> Result<Value, ImportError> {
        let x = self.need(node, at, 0)?;
        let (full, len): (Vec<Int>, usize) = match x {
            Value::Const(c) => (c.dims.iter().map(|&d| Int::Known(d as i64)).collect(), c.len()),
            Value::Act(a) => {
                let mut s: Vec<Int> = a.row.iter().map(|&d| Int::Known(d as i64)).collect();
                if a.batch {
                    s.insert(0, Int::Batch);
                }
                (s, a.len())
            }
        };
        let target: Vec<Int> = if op == "Flatten" {
            let axis = attr_i(node, "axis", 1);
            if axis != 1 || !matches!(full.first(), Some(Int::Batch)) {
                return Err(layout(
                    at,
                    format!("Flatten at axis {axis}"),
                    "Flatten at axis 1 of a value with a batch axis",
                ));
            }
            vec![Int::Batch, Int::Known(len as i64)]
        } else {
            let s = self.need_const(node, at, 1, "shape")?;
            let ints = s.ints_of().ok_or_else(|| layout(at, "a float shape", "an int64 shape"))?;
            let allow_zero = attr_i(node, "allowzero", 0) != 0;
            let mut t: Vec<Int> = ints
                .iter()
                .enumerate()
                .map(|(i, &d)| match d {
                    Int::Known(0) if !allow_zero => full.get(i).copied().unwrap_or(Int::Known(0)),
                    d => d,
                })
                .collect();
            // A leading -1 of a batched value, with the rest known, keeps the batch axis.
            let batched = full.first() == Some(&Int::Batch);
            if batched && t.first() == Some(&Int::Known(-1)) && !t[1..].contains(&Int::Known(-1)) {
                t[0] = Int::Batch;
            }
            let minus: Vec<usize> = (0..t.len()).filter(|&i| t[i] == Int::Known(-1)).collect();
            if minus.len() > 1 {
                return Err(layout(at, "a shape with two -1", "at most one -1"));
            }
            if let Some(&i) = minus.first() {
                let known = t
                    .iter()
                    .try_fold(1i64, |n, d| n.checked_mul(if let Int::Known(k) = d { (*k).max(1) } else { 1 }))
                    .ok_or_else(|| {
                        layout(
                            at,
                            format!("a shape {t:?} of more elements than an i64 counts"),
                            "a shape of the value's size",
                        )
                    })?;
                t[i] = Int::Known(len as i64 / known);
            }
            t
        };
        let bad_shape =
            || layout(at, format!("a reshape from {full:?} to {target:?}"), "the same batch axis and elements per row");
        match x {
            Value::Const(c) => {
                let dims: Vec<usize> = target
                    .iter()
                    .map(|d| if let Int::Known(k) = d { usize::try_from(*k).ok() } else { None })
                    .collect::<Option<_>>()
                    .ok_or_else(bad_shape)?;
                Ok(Value::Const(c.reshaped(dims).ok_or_else(bad_shape)?))
            }
            Value::Act(a) => {
                let body = if a.batch {
                    if target.first() != Some(&Int::Batch) {
                        return Err(bad_shape());
                    }
                    &target[1..]
                } else {
                    &target[..]
                };
                let row: Vec<usize> = body
                    .iter()
                    .map(|d| if let Int::Known(k) = d { usize::try_from(*k).ok() } else { None })
                    .collect::<Option<_>>()
                    .ok_or_else(bad_shape)?;
                if super::tensor::elements(&row) != Some(a.len()) {
                    return Err(bad_shape());
                }
                Ok(Value::Act(Act { row, ..a.clone() }))
            }
        }
    }
}

/// What the blob format holds after a stage.
fn expected_activation(stage: &Stage) -> &'static str {
    match stage {
        Stage::Linear(l) if l.trunk.layers.len() < 2 => "tanh on the two hidden layers",
        Stage::Linear(_) => "softmax on the logits and sigma_max * sigmoid(raw) on the variances",
        _ => "an activation only after a linear map (Gemm or MatMul)",
    }
}

/// `x op c` (or `c op x` if `flipped`) on a value that depends on the input.
fn affine(x: &Act, c: &Const, op: &str, flipped: bool, at: &NodeRef) -> Result<Act, ImportError> {
    let v = broadcast_to(c, &x.full_shape()).ok_or_else(|| ImportError::Shape {
        what: format!("{at}'s constant"),
        found: format!("{:?}", c.dims),
        expected: format!("broadcastable to one row {:?}, the same for every row", x.row),
    })?;
    let not_affine = || layout(at, format!("{op} with the input's way as the divisor"), "x / constant");
    let stage = match &x.stage {
        Stage::Input(t) => {
            // z = (x − mean) / std; keep that form exactly for the usual Sub then Div.
            let mut t = (**t).clone();
            t.normalises = true;
            for ((m, s), &v) in t.mean.iter_mut().zip(t.std.iter_mut()).zip(&v) {
                match (op, flipped) {
                    ("Sub", false) => *m += v * *s,
                    ("Add", _) => *m -= v * *s,
                    ("Div", false) => *s *= v,
                    ("Mul", _) => *s /= v,
                    ("Sub", true) => {
                        // v − z = (x − (mean + v·std)) / (−std)
                        *m += v * *s;
                        *s = -*s;
                    }
                    _ => return Err(not_affine()),
                }
            }
            Stage::Input(Rc::new(t))
        }
        Stage::Linear(l) => {
            let mut l = l.clone();
            let plain = l.plain();
            for (((b, s), o), &v) in l.b.iter_mut().zip(l.scale.iter_mut()).zip(l.offset.iter_mut()).zip(&v) {
                match (op, flipped) {
                    ("Add", _) if plain => *b += v,
                    ("Sub", false) if plain => *b -= v,
                    ("Add", _) => *o += v,
                    ("Sub", false) => *o -= v,
                    ("Sub", true) => {
                        *s = -*s;
                        *o = v - *o;
                    }
                    ("Mul", _) => {
                        *s *= v;
                        *o *= v;
                    }
                    ("Div", false) => {
                        *s /= v;
                        *o /= v;
                    }
                    _ => return Err(not_affine()),
                }
            }
            Stage::Linear(l)
        }
        Stage::Variance(l, f) => {
            let f = match (op, flipped) {
                ("Mul", _) => f.iter().zip(&v).map(|(a, b)| a * b).collect(),
                ("Div", false) => f.iter().zip(&v).map(|(a, b)| a / b).collect(),
                _ => {
                    return Err(layout(
                        at,
                        format!("{op} on the variances after their sigmoid"),
                        "only constant factors (sigma_max, std^2) after the sigmoid",
                    ))
                }
            };
            Stage::Variance(l.clone(), f)
        }
        s => {
            return Err(layout(
                at,
                format!("{op} {}", place(s)),
                "arithmetic only on the input, a linear map or the variances",
            ))
        }
    };
    Ok(Act { stage, ..x.clone() })
}
