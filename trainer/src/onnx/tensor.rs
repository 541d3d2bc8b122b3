//! Constant tensors of an ONNX graph: initializers, `Constant` nodes and
//! whatever the importer folds from them (`Pow(std, 2)`, a reshape's shape
//! computed from `Shape` of the input), with numpy broadcasting.

use super::error::ImportError;
use super::proto::TensorProto;

/// An integer of a shape computation: known, or the graph input's dynamic
/// batch size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Int {
    /// A known value.
    Known(i64),
    /// The batch size (unknown until run time).
    Batch,
}

/// A constant's elements.
#[derive(Clone, Debug, PartialEq)]
pub enum Data {
    /// Float (float, double).
    F32(Vec<f32>),
    /// Integer (int32, int64, and shapes).
    Int(Vec<Int>),
}

/// A constant tensor, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Const {
    /// Its shape (empty: a scalar).
    pub dims: Vec<usize>,
    /// Its elements, as many as the dims' product.
    pub data: Data,
}

/// `TensorProto.DataType` codes the importer reads.
const FLOAT: i32 = 1;
const INT32: i32 = 6;
const INT64: i32 = 7;
const DOUBLE: i32 = 11;

impl Const {
    /// A float constant of `dims`.
    pub fn f32(dims: Vec<usize>, values: Vec<f32>) -> Const {
        Const { dims, data: Data::F32(values) }
    }

    /// A 1-D integer constant.
    pub fn ints(values: Vec<Int>) -> Const {
        Const { dims: vec![values.len()], data: Data::Int(values) }
    }

    /// Decodes a `TensorProto`.
    ///
    /// # Errors
    /// External data, an element type other than float, double, int32 or
    /// int64, a negative dimension, or data that does not fill the shape.
    pub fn from_proto(t: &TensorProto) -> Result<Const, ImportError> {
        if t.data_location == 1 {
            return Err(ImportError::ExternalData { tensor: t.name.clone() });
        }
        let bad = |found| ImportError::TensorData { tensor: t.name.clone(), dims: t.dims.clone(), found };
        let dims: Vec<usize> =
            t.dims.iter().map(|&d| usize::try_from(d)).collect::<Result<_, _>>().map_err(|_| bad(0))?;
        let want = elements(&dims).ok_or_else(|| bad(0))?;
        let width = match t.data_type {
            FLOAT | INT32 => 4,
            INT64 | DOUBLE => 8,
            other => return Err(ImportError::DataType { tensor: t.name.clone(), data_type: other }),
        };
        if !t.raw_data.len().is_multiple_of(width) {
            return Err(bad(t.raw_data.len() / width));
        }
        let raw = (!t.raw_data.is_empty()).then(|| t.raw_data.chunks_exact(width));
        let data = match (t.data_type, raw) {
            (FLOAT, Some(c)) => Data::F32(c.map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect()),
            (FLOAT, None) => Data::F32(t.float_data.clone()),
            (DOUBLE, Some(c)) => {
                Data::F32(c.map(|b| f64::from_le_bytes(std::array::from_fn(|i| b[i])) as f32).collect())
            }
            (DOUBLE, None) => Data::F32(t.double_data.iter().map(|&v| v as f32).collect()),
            (INT64, Some(c)) => {
                Data::Int(c.map(|b| Int::Known(i64::from_le_bytes(std::array::from_fn(|i| b[i])))).collect())
            }
            (INT64, None) => Data::Int(t.int64_data.iter().map(|&v| Int::Known(v)).collect()),
            (_, Some(c)) => {
                Data::Int(c.map(|b| Int::Known(i32::from_le_bytes([b[0], b[1], b[2], b[3]]).into())).collect())
            }
            (_, None) => Data::Int(t.int32_data.iter().map(|&v| Int::Known(v.into())).collect()),
        };
        let found = match &data {
            Data::F32(v) => v.len(),
            Data::Int(v) => v.len(),
        };
        if found != want {
            return Err(bad(found));
        }
        Ok(Const { dims, data })
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.dims.iter().product()
    }

    /// Whether it has no element.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The elements as floats (integers converted), `None` if an element is
    /// the batch size.
    pub fn floats(&self) -> Option<Vec<f32>> {
        match &self.data {
            Data::F32(v) => Some(v.clone()),
            Data::Int(v) => v.iter().map(|i| if let Int::Known(k) = i { Some(*k as f32) } else { None }).collect(),
        }
    }

    /// The elements as integers, `None` for float data.
    pub fn ints_of(&self) -> Option<&[Int]> {
        match &self.data {
            Data::Int(v) => Some(v),
            Data::F32(_) => None,
        }
    }

    /// The elements as known integers, `None` for float data or the batch size.
    pub fn known_ints(&self) -> Option<Vec<i64>> {
        self.ints_of()?.iter().map(|i| if let Int::Known(k) = i { Some(*k) } else { None }).collect()
    }

    /// The same elements with other dims (same count), or `None`.
    pub fn reshaped(&self, dims: Vec<usize>) -> Option<Const> {
        (elements(&dims) == Some(self.len())).then(|| Const { dims, data: self.data.clone() })
    }
}

/// The most elements a folded constant may have (64 MiB of f32): a graph
/// whose constants broadcast to more is refused, not allocated.
pub const MAX_ELEMENTS: usize = 1 << 24;

/// The number of elements of `dims`, `None` above [`MAX_ELEMENTS`].
pub fn elements(dims: &[usize]) -> Option<usize> {
    dims.iter().try_fold(1usize, |n, &d| n.checked_mul(d)).filter(|&n| n <= MAX_ELEMENTS)
}

/// The numpy broadcast of two shapes, `None` if they do not broadcast or
/// the result would have more than [`MAX_ELEMENTS`].
pub fn broadcast_shape(a: &[usize], b: &[usize]) -> Option<Vec<usize>> {
    let n = a.len().max(b.len());
    let at = |s: &[usize], i: usize| if i + s.len() >= n { s[i + s.len() - n] } else { 1 };
    let shape: Vec<usize> = (0..n)
        .map(|i| match (at(a, i), at(b, i)) {
            (x, y) if x == y => Some(x),
            (1, y) => Some(y),
            (x, 1) => Some(x),
            _ => None,
        })
        .collect::<Option<_>>()?;
    elements(&shape).map(|_| shape)
}

/// `c`'s floats broadcast to `shape` (row-major), `None` if `c` does not
/// broadcast to exactly `shape` or holds the batch size.
pub fn broadcast_to(c: &Const, shape: &[usize]) -> Option<Vec<f32>> {
    if broadcast_shape(&c.dims, shape)? != shape {
        return None;
    }
    let values = c.floats()?;
    let n = elements(shape)?;
    let offset = shape.len() - c.dims.len();
    Some(
        (0..n)
            .map(|flat| {
                // The source index: each axis of `c` takes the output's index, or 0 where it is 1.
                let (mut rest, mut src, mut stride) = (flat, 0, 1);
                for axis in (0..shape.len()).rev() {
                    let i = rest % shape[axis];
                    rest /= shape[axis];
                    if axis >= offset {
                        let d = c.dims[axis - offset];
                        src += if d == 1 { 0 } else { i * stride };
                        stride *= d;
                    }
                }
                values[src]
            })
            .collect(),
    )
}

/// An element-wise binary operation on two float constants, broadcast;
/// `None` if the shapes do not broadcast or one holds the batch size.
pub fn binary(a: &Const, b: &Const, op: impl Fn(f32, f32) -> f32) -> Option<Const> {
    let dims = broadcast_shape(&a.dims, &b.dims)?;
    let (x, y) = (broadcast_to(a, &dims)?, broadcast_to(b, &dims)?);
    Some(Const::f32(dims, x.iter().zip(&y).map(|(&p, &q)| op(p, q)).collect()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn broadcasting_follows_numpy() {
        assert_eq!(broadcast_shape(&[3, 1], &[2]), Some(vec![3, 2]));
        assert_eq!(broadcast_shape(&[], &[4]), Some(vec![4]));
        assert_eq!(broadcast_shape(&[3], &[2]), None);
        assert_eq!(broadcast_shape(&[1 << 13, 1], &[1, 1 << 12]), None, "2^25 elements is over the limit");
        assert_eq!(elements(&[usize::MAX, 2]), None, "no overflow");
        let row = Const::f32(vec![2], vec![1.0, 2.0]);
        assert_eq!(broadcast_to(&row, &[3, 2]), Some(vec![1.0, 2.0, 1.0, 2.0, 1.0, 2.0]));
        let col = Const::f32(vec![3, 1], vec![1.0, 2.0, 3.0]);
        assert_eq!(broadcast_to(&col, &[3, 2]), Some(vec![1.0, 1.0, 2.0, 2.0, 3.0, 3.0]));
        assert_eq!(broadcast_to(&col, &[2]), None, "a constant larger than the target does not broadcast to it");
        let sum = binary(&row, &col, |a, b| a + b).unwrap();
        assert_eq!((sum.dims, sum.data), (vec![3, 2], Data::F32(vec![2.0, 3.0, 3.0, 4.0, 4.0, 5.0])));
    }

    #[test]
    fn tensors_decode_from_raw_and_typed_data_and_refuse_short_data() {
        let raw = TensorProto {
            dims: vec![2],
            data_type: FLOAT,
            raw_data: [1.5f32.to_le_bytes(), (-2.0f32).to_le_bytes()].concat(),
            ..Default::default()
        };
        assert_eq!(Const::from_proto(&raw).unwrap().floats(), Some(vec![1.5, -2.0]));
        let ints = TensorProto { dims: vec![3], data_type: INT64, int64_data: vec![-1, 3, 2], ..Default::default() };
        assert_eq!(Const::from_proto(&ints).unwrap().known_ints(), Some(vec![-1, 3, 2]));
        let short = TensorProto {
            name: "w".into(),
            dims: vec![2, 2],
            data_type: FLOAT,
            float_data: vec![1.0; 3],
            ..Default::default()
        };
        assert!(matches!(Const::from_proto(&short), Err(ImportError::TensorData { found: 3, .. })));
        let half = TensorProto { name: "h".into(), dims: vec![1], data_type: 10, ..Default::default() };
        assert!(matches!(Const::from_proto(&half), Err(ImportError::DataType { data_type: 10, .. })));
        let external = TensorProto { name: "e".into(), data_location: 1, ..Default::default() };
        assert_eq!(Const::from_proto(&external), Err(ImportError::ExternalData { tensor: "e".into() }));
    }
}
