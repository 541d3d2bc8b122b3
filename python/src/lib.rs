//! `ualfd._ualfd`: the native half of the `ualfd` Python package.
//!
//! One class, `Network`: a validated f32 blob (the same checks as every
//! loader of the project) evaluated by `mdn-core`'s run-time sized
//! evaluator, row by row, with the GIL released. Its numbers are
//! `mdn-train predict`'s: the same evaluator, the same f32 outputs, and the
//! same f64 sums for the totals. Errors are Python exceptions that carry
//! `mdn-core`'s: `BlobError` (with `kind`, e.g. `"ChecksumMismatch"`) and
//! `EvaluationError` (with `row`). The pure-Python half (`ualfd/__init__.py`)
//! converts inputs and shapes the results.

use mdn_core::blob::Header;
use mdn_core::{Blob, BlobError as CoreBlobError, DynNetwork, DynPrediction};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

create_exception!(ualfd, UalfdError, PyException, "Base class of the errors of ualfd.");
create_exception!(
    ualfd,
    BlobError,
    UalfdError,
    "A weight blob mdn-core refuses; `kind` names mdn-core's error (e.g. \"ChecksumMismatch\")."
);
create_exception!(
    ualfd,
    EvaluationError,
    UalfdError,
    "A row mdn-core cannot evaluate (a NaN or infinite input, a non-finite output); `row` is its 0-based index."
);

/// The error's variant name (`ChecksumMismatch`), from its `Debug` form.
fn variant(e: &impl std::fmt::Debug) -> String {
    let text = format!("{e:?}");
    text.split(['(', ' ', '{']).next().unwrap_or("").to_string()
}

fn blob_error(py: Python<'_>, what: &str, kind: &str, message: String) -> PyErr {
    let err = BlobError::new_err(format!("{what}: {message}"));
    let value = err.value(py);
    // Setting attributes on a fresh exception instance cannot fail.
    let _ = value.setattr("kind", kind);
    let _ = value.setattr("source", what);
    err
}

/// A network from an f32 weight blob.
#[pyclass(frozen, module = "ualfd._ualfd")]
struct Network {
    header: Header,
    values: Vec<f32>,
}

impl Network {
    fn parse(py: Python<'_>, bytes: &[u8], what: &str) -> PyResult<Network> {
        if mdn_core::fixed::QBlob::parse(bytes).is_ok() {
            let m = "a fixed-point blob (format v2); ualfd evaluates f32 blobs".to_string();
            return Err(blob_error(py, what, "FixedPointBlob", m));
        }
        if mdn_core::ensemble::EnsembleBlob::parse(bytes).is_ok() {
            let m = "an ensemble blob; load its members one by one".to_string();
            return Err(blob_error(py, what, "EnsembleBlob", m));
        }
        let blob = Blob::parse(bytes).map_err(|e: CoreBlobError| blob_error(py, what, &variant(&e), e.to_string()))?;
        let header = *blob.header();
        let values: Vec<f32> = blob.values().collect();
        // Blob::parse checked the sizes against the payload, so this cannot fail.
        DynNetwork::new(&header, &values).map_err(|e| blob_error(py, what, &variant(&e), e.to_string()))?;
        Ok(Network { header, values })
    }
}

#[pymethods]
impl Network {
    /// Reads and validates the blob at `path` (magic, version, sizes, CRC, finite weights).
    #[staticmethod]
    fn load(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Network> {
        let bytes = std::fs::read(&path)?;
        Network::parse(py, &bytes, &path.display().to_string())
    }

    /// Validates a blob given as bytes.
    #[staticmethod]
    fn from_bytes(py: Python<'_>, data: &[u8]) -> PyResult<Network> {
        Network::parse(py, data, "<bytes>")
    }

    /// `(inputs, hidden1, hidden2, mixtures, outputs)`.
    #[getter]
    fn sizes(&self) -> (u32, u32, u32, u32, u32) {
        let d = self.header.dims;
        (d.input, d.hidden1, d.hidden2, d.mixtures, d.outputs)
    }

    /// σ_max of the variance head (Σ = σ_max · sigmoid(raw) · std²).
    #[getter]
    fn sigma_max(&self) -> f32 {
        self.header.sigma_max
    }

    /// The calibrated safe-mode threshold on ln(explained variance summed
    /// over the outputs), or None if the blob has none.
    #[getter]
    fn threshold(&self) -> Option<f32> {
        self.header.safe_threshold
    }

    /// `(kind, seed, data_hash, note)` from the blob's header.
    #[getter]
    fn provenance(&self) -> (&'static str, u64, u64, String) {
        let m = &self.header.meta;
        (m.kind.name(), m.seed, m.data_hash, m.note.as_str().to_string())
    }

    /// Evaluates every row of `x` (float32, C-contiguous, rows × inputs).
    /// Returns a dict of flat numpy arrays (see `ualfd.Prediction`).
    fn evaluate<'py>(&self, py: Python<'py>, x: PyReadonlyArray2<'py, f32>) -> PyResult<Bound<'py, PyDict>> {
        let d = self.header.dims;
        let (k, o, inputs) = (d.mixtures as usize, d.outputs as usize, d.input as usize);
        let view = x.as_array();
        let (n, cols) = view.dim();
        if cols != inputs {
            return Err(PyValueError::new_err(format!("x has {cols} columns; the network takes {inputs} inputs")));
        }
        let rows: Vec<f32> = view.iter().copied().collect();
        let (header, values) = (&self.header, &self.values);
        let out = py.detach(|| evaluate_rows(header, values, &rows, n));
        let out = out.map_err(|(row, e)| {
            let err = EvaluationError::new_err(format!("row {row}: {e}"));
            let _ = err.value(py).setattr("row", row);
            let _ = err.value(py).setattr("kind", variant(&e));
            err
        })?;
        let dict = PyDict::new(py);
        let shapes: [(&str, Vec<usize>); 7] = [
            ("weights", vec![n, k]),
            ("means", vec![n, k, o]),
            ("variances", vec![n, k, o]),
            ("mean", vec![n, o]),
            ("map", vec![n, o]),
            ("explained", vec![n, o]),
            ("unexplained", vec![n, o]),
        ];
        for ((name, shape), v) in shapes.into_iter().zip(out.f32) {
            dict.set_item(name, PyArray1::from_vec(py, v).reshape(shape)?)?;
        }
        let sums: [(&str, Vec<usize>); 5] = [
            ("total", vec![n, o]),
            ("explained_sum", vec![n]),
            ("unexplained_sum", vec![n]),
            ("total_sum", vec![n]),
            ("ln_explained_sum", vec![n]),
        ];
        for ((name, shape), v) in sums.into_iter().zip(out.f64) {
            dict.set_item(name, PyArray1::from_vec(py, v).reshape(shape)?)?;
        }
        Ok(dict)
    }
}

/// The outputs of every row, flat: seven f32 arrays (weights, means,
/// variances, mean, MAP, explained, unexplained) and five f64 ones (total
/// per output, then the sums and ln of the explained sum), as
/// `mdn-train predict` computes them.
struct Outputs {
    f32: [Vec<f32>; 7],
    f64: [Vec<f64>; 5],
}

fn evaluate_rows(header: &Header, values: &[f32], rows: &[f32], n: usize) -> Result<Outputs, (usize, mdn_core::Error)> {
    let net = DynNetwork::new(header, values).map_err(|_| (0, mdn_core::Error::NonFiniteOutput))?;
    let (k, o, inputs) = (header.dims.mixtures as usize, header.dims.outputs as usize, header.dims.input as usize);
    let mut f: [Vec<f32>; 7] = [k, k * o, k * o, o, o, o, o].map(|w| Vec::with_capacity(n * w));
    let mut g: [Vec<f64>; 5] = [o, 1, 1, 1, 1].map(|w| Vec::with_capacity(n * w));
    let mut scratch = vec![0.0; net.scratch_len()];
    let mut outputs = vec![0.0; net.output_len()];
    for (r, x) in rows.chunks_exact(inputs.max(1)).take(n).enumerate() {
        let mut p = DynPrediction::new(&net, &mut outputs).map_err(|e| (r, e))?;
        net.evaluate(x, &mut scratch, &mut p).map_err(|e| (r, e))?;
        let best = p.map_component();
        f[0].extend_from_slice(p.weights);
        f[1].extend_from_slice(p.means);
        f[2].extend_from_slice(p.variances);
        f[3].extend_from_slice(p.mean);
        f[4].extend_from_slice(&p.means[best * o..(best + 1) * o]);
        f[5].extend_from_slice(p.explained);
        f[6].extend_from_slice(p.unexplained);
        let (mut e, mut u) = (0.0f64, 0.0f64);
        for (&ex, &un) in p.explained.iter().zip(p.unexplained.iter()) {
            let (ex, un) = (f64::from(ex), f64::from(un));
            g[0].push(ex + un);
            e += ex;
            u += un;
        }
        g[1].push(e);
        g[2].push(u);
        g[3].push(e + u);
        g[4].push(e.ln());
    }
    Ok(Outputs { f32: f, f64: g })
}

/// The native module.
#[pymodule]
fn _ualfd(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Network>()?;
    m.add("UalfdError", m.py().get_type::<UalfdError>())?;
    m.add("BlobError", m.py().get_type::<BlobError>())?;
    m.add("EvaluationError", m.py().get_type::<EvaluationError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
