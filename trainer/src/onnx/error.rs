//! Why an ONNX graph was refused: every error names the node (its name, or
//! its operator and position when it has none) or the value, and says what
//! the blob format expected.

use thiserror::Error;

/// A node of the graph, as an error names it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NodeRef {
    /// Position in the graph's node list.
    pub index: usize,
    /// The node's name (empty if it has none).
    pub name: String,
    /// Its operator.
    pub op: String,
}

impl std::fmt::Display for NodeRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.name.is_empty() {
            write!(f, "node {} ({})", self.index, self.op)
        } else {
            write!(f, "node {:?} ({})", self.name, self.op)
        }
    }
}

/// An ONNX graph the importer cannot map to a blob.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum ImportError {
    /// The bytes are not an ONNX model (a protobuf decode error).
    #[error("not an ONNX model: {0}")]
    Decode(String),
    /// The model has no graph.
    #[error("the model has no graph")]
    NoGraph,
    /// An operator set other than the default domain's, or a version outside
    /// the supported range.
    #[error("operator set {domain:?} version {version}: the importer reads the default domain, versions 7 to 23")]
    Opset {
        /// The domain (empty: `ai.onnx`).
        domain: String,
        /// Its version.
        version: i64,
    },
    /// An operator the MDN layout does not use.
    #[error("{node}: operator {op:?} is not part of the MDN layout ({expected})")]
    UnsupportedOp {
        /// The node.
        node: NodeRef,
        /// Its operator (with its domain if not the default).
        op: String,
        /// What the layout allows there.
        expected: &'static str,
    },
    /// An activation the blob format cannot hold.
    #[error("{node}: {found} {place}; the blob format holds {expected}")]
    Activation {
        /// The node.
        node: NodeRef,
        /// The operator found.
        found: String,
        /// Where (`on hidden layer 1`, `on the variance head`).
        place: String,
        /// What the blob holds there.
        expected: &'static str,
    },
    /// A node whose inputs do not form the documented layout.
    #[error("{node}: {found}; expected {expected}")]
    Layout {
        /// The node.
        node: NodeRef,
        /// What it does.
        found: String,
        /// What the layout expects.
        expected: String,
    },
    /// A value or tensor with a shape the layout does not allow.
    #[error("{what}: shape {found}; expected {expected}")]
    Shape {
        /// The value, tensor or node.
        what: String,
        /// The shape found.
        found: String,
        /// The shape expected.
        expected: String,
    },
    /// A feature axis with a named (dynamic) size: only the batch axis may
    /// be dynamic.
    #[error("input {input:?}: axis {axis} has the dynamic size {param:?}; only the leading batch axis may be dynamic")]
    DynamicShape {
        /// The graph input.
        input: String,
        /// The axis.
        axis: usize,
        /// The size's name.
        param: String,
    },
    /// A tensor of an element type the importer does not read.
    #[error("tensor {tensor:?}: element type {data_type} (the importer reads float, int32, int64 and double)")]
    DataType {
        /// The tensor.
        tensor: String,
        /// `TensorProto.DataType` code.
        data_type: i32,
    },
    /// A tensor whose data is in another file.
    #[error("tensor {tensor:?} keeps its data in an external file; export with the weights inside (PyTorch: external_data=False)")]
    ExternalData {
        /// The tensor.
        tensor: String,
    },
    /// A tensor whose data does not match its shape.
    #[error("tensor {tensor:?}: {found} elements for shape {dims:?}")]
    TensorData {
        /// The tensor.
        tensor: String,
        /// Its dims.
        dims: Vec<i64>,
        /// Elements found.
        found: usize,
    },
    /// A value no node, initializer or input defines.
    #[error("{node}: input {value:?} is defined by no earlier node, initializer or graph input")]
    Undefined {
        /// The node.
        node: NodeRef,
        /// The value.
        value: String,
    },
    /// The graph's inputs, outputs or heads are not the layout's.
    #[error("{0}")]
    Graph(String),
    /// The three heads' sizes disagree.
    #[error("head sizes disagree: {0}")]
    HeadSizes(String),
    /// The normalisation is given twice (in the graph and on the command
    /// line), or has the wrong length or a non-positive scale.
    #[error("normalisation: {0}")]
    Normalisation(String),
}
