//! The nodes the walk folds into constants: arithmetic on constants, and
//! the shape computations an exporter emits for a reshape (`Shape`,
//! `Gather`, `Unsqueeze`, `Squeeze`, `Concat`), where the batch size is the
//! symbol [`Int::Batch`].

use super::{attr, attr_i, layout, Value, Walk};
use crate::onnx::error::{ImportError, NodeRef};
use crate::onnx::proto::NodeProto;
use crate::onnx::tensor::{binary, Const, Data, Int};

impl Walk<'_> {
    pub(super) fn const_math(&self, node: &NodeProto, at: &NodeRef, op: &str) -> Result<Const, ImportError> {
        let x = self.need_const(node, at, 0, "operand")?;
        let r = match op {
            "Pow" => binary(x, self.need_const(node, at, 1, "exponent")?, f32::powf),
            "Sqrt" => binary(x, &Const::f32(vec![], vec![0.0]), |a, _| a.sqrt()),
            "Reciprocal" => binary(x, &Const::f32(vec![], vec![0.0]), |a, _| 1.0 / a),
            _ => binary(x, &Const::f32(vec![], vec![0.0]), |a, _| -a),
        };
        r.ok_or_else(|| layout(at, "operands that do not broadcast or are not numbers", "float constants"))
    }

    pub(super) fn shape(&self, node: &NodeProto, at: &NodeRef) -> Result<Const, ImportError> {
        let dims: Vec<Int> = match self.need(node, at, 0)? {
            Value::Const(c) => c.dims.iter().map(|&d| Int::Known(d as i64)).collect(),
            Value::Act(a) => std::iter::once(Int::Batch)
                .filter(|_| a.batch)
                .chain(a.row.iter().map(|&d| Int::Known(d as i64)))
                .collect(),
        };
        let n = dims.len() as i64;
        let clamp = |v: i64| (if v < 0 { v + n } else { v }).clamp(0, n) as usize;
        let (start, end) = (clamp(attr_i(node, "start", 0)), clamp(attr_i(node, "end", n)));
        Ok(Const::ints(dims.get(start..end.max(start)).unwrap_or(&[]).to_vec()))
    }

    pub(super) fn gather(&self, node: &NodeProto, at: &NodeRef) -> Result<Const, ImportError> {
        let data = self.need_const(node, at, 0, "data")?;
        let idx = self.need_const(node, at, 1, "indices")?;
        let bad = || {
            layout(
                at,
                format!("a gather from {:?} at {:?}", data.dims, idx.dims),
                "a gather from a 1-D constant (a shape)",
            )
        };
        if data.dims.len() != 1 || attr_i(node, "axis", 0) != 0 {
            return Err(bad());
        }
        let n = data.dims[0] as i64;
        let picks: Vec<usize> = idx
            .known_ints()
            .ok_or_else(bad)?
            .iter()
            .map(|&i| usize::try_from(if i < 0 { i + n } else { i }).ok().filter(|&i| (i as i64) < n))
            .collect::<Option<_>>()
            .ok_or_else(bad)?;
        let data = match &data.data {
            Data::F32(v) => Data::F32(picks.iter().map(|&i| v[i]).collect()),
            Data::Int(v) => Data::Int(picks.iter().map(|&i| v[i]).collect()),
        };
        Ok(Const { dims: idx.dims.clone(), data })
    }

    pub(super) fn squeeze(&self, node: &NodeProto, at: &NodeRef, op: &str) -> Result<Const, ImportError> {
        let x = self.need_const(node, at, 0, "operand")?;
        let axes: Vec<i64> = match self.get(node, at, 1)? {
            Some(Value::Const(c)) => {
                c.known_ints().ok_or_else(|| layout(at, "axes that are not integers", "int64 axes"))?
            }
            Some(Value::Act(_)) => return Err(layout(at, "axes that depend on the input", "constant axes")),
            None => attr(node, "axes").map(|a| a.ints.clone()).unwrap_or_default(),
        };
        let rank = x.dims.len() as i64 + if op == "Unsqueeze" { axes.len() as i64 } else { 0 };
        let mut axes: Vec<usize> = axes.iter().map(|&a| (if a < 0 { a + rank } else { a }) as usize).collect();
        axes.sort_unstable();
        let mut dims = x.dims.clone();
        if op == "Unsqueeze" {
            for &a in &axes {
                if a > dims.len() {
                    return Err(layout(at, format!("axis {a} of rank {}", dims.len()), "an axis within the rank"));
                }
                dims.insert(a, 1);
            }
        } else if axes.is_empty() {
            dims.retain(|&d| d != 1);
        } else {
            for &a in axes.iter().rev() {
                if dims.get(a) != Some(&1) {
                    return Err(layout(at, format!("squeezes axis {a} of {:?}", x.dims), "axes of size 1"));
                }
                dims.remove(a);
            }
        }
        Ok(x.reshaped(dims).unwrap_or_else(|| x.clone()))
    }

    pub(super) fn concat(&self, node: &NodeProto, at: &NodeRef) -> Result<Const, ImportError> {
        let mut ints = Vec::new();
        let mut floats = Vec::new();
        for i in 0..node.input.len() {
            let c = self.need_const(node, at, i, "operand")?;
            if c.dims.len() != 1 {
                return Err(layout(at, format!("an operand of shape {:?}", c.dims), "1-D operands (a shape)"));
            }
            match &c.data {
                Data::Int(v) => ints.extend(v),
                Data::F32(v) => floats.extend(v),
            }
        }
        match (ints.is_empty(), floats.is_empty()) {
            (_, true) => Ok(Const::ints(ints)),
            (true, false) => Ok(Const::f32(vec![floats.len()], floats)),
            _ => Err(layout(at, "integer and float operands", "operands of one type")),
        }
    }
}

/// A `Constant` node's value.
pub(super) fn constant(node: &NodeProto, at: &NodeRef) -> Result<Const, ImportError> {
    let a = node.attribute.first().ok_or_else(|| layout(at, "a constant without a value", "a value attribute"))?;
    match a.name.as_str() {
        "value" => Const::from_proto(a.t.as_ref().ok_or_else(|| layout(at, "an empty value", "a tensor"))?),
        "value_float" => Ok(Const::f32(vec![], vec![a.f])),
        "value_floats" => Ok(Const::f32(vec![a.floats.len()], a.floats.clone())),
        "value_int" => Ok(Const { dims: vec![], data: Data::Int(vec![Int::Known(a.i)]) }),
        "value_ints" => Ok(Const::ints(a.ints.iter().map(|&i| Int::Known(i)).collect())),
        other => Err(layout(at, format!("a constant given as {other:?}"), "value, value_float(s) or value_int(s)")),
    }
}

/// `Cast` of a constant to `to` (`TensorProto.DataType`).
pub(super) fn cast(c: &Const, to: i64, at: &NodeRef) -> Result<Const, ImportError> {
    match to {
        1 | 11 => Ok(Const::f32(
            c.dims.clone(),
            c.floats().ok_or_else(|| layout(at, "a cast of the batch size to float", "a known value"))?,
        )),
        6 | 7 => {
            let data = match &c.data {
                Data::Int(v) => v.clone(),
                Data::F32(v) => v.iter().map(|&f| Int::Known(f as i64)).collect(),
            };
            Ok(Const { dims: c.dims.clone(), data: Data::Int(data) })
        }
        other => Err(layout(at, format!("a cast to element type {other}"), "float, int32 or int64")),
    }
}
