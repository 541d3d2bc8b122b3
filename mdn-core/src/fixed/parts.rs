//! A fixed-point network's storage as plain data, and the one constructor
//! that checks it: [`QNetworkParts`] and [`super::QNetwork::from_parts`],
//! with the loader's checks in a `const fn` — above all the bound that no
//! accumulator can overflow, which the integer evaluator relies on. Each
//! `*_output_major` array holds a layer's weights output after output
//! ([`crate::layout::qweight_index`]); its array shape only fixes the size.

use super::blob::{QSection, MAX_INPUT_SHIFT, MAX_WEIGHT_EXP};
use super::kernel::l1_fits;
use crate::blob::Metadata;
use crate::{BlobError, Field};

/// Everything a [`super::QNetwork`] stores, as public fields (formats in
/// the [`crate::fixed`] docs).
#[derive(Clone, Debug, PartialEq)]
pub struct QNetworkParts<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize> {
    /// Raw feature means, Q16.16.
    pub input_offset: [i32; IN],
    /// Normalisation multipliers (> 0).
    pub input_scale: [i32; IN],
    /// Normalisation shifts (0..=[`MAX_INPUT_SHIFT`]).
    pub input_shift: [i32; IN],
    /// Output means, Q16.16.
    pub output_offset: [i32; D],
    /// Output stds, Q16.16 (> 0).
    pub output_scale: [i32; D],
    /// First layer weights, output-major.
    pub w1_output_major: [[i16; H1]; IN],
    /// First layer biases, Q(e + 12).
    pub b1: [i32; H1],
    /// First layer weight exponents (0..=[`MAX_WEIGHT_EXP`]).
    pub e1: [i32; H1],
    /// Second layer weights, output-major.
    pub w2_output_major: [[i16; H2]; H1],
    /// Second layer biases, Q(e + 15).
    pub b2: [i32; H2],
    /// Second layer exponents.
    pub e2: [i32; H2],
    /// Logit head weights, output-major.
    pub logit_w_output_major: [[i16; K]; H2],
    /// Logit head biases.
    pub logit_b: [i32; K],
    /// Logit head exponents.
    pub logit_e: [i32; K],
    /// Mean head weights (output k·D + d), output-major.
    pub mean_w_output_major: [[[i16; D]; K]; H2],
    /// Mean head biases.
    pub mean_b: [[i32; D]; K],
    /// Mean head exponents.
    pub mean_e: [[i32; D]; K],
    /// Raw-variance head weights, output-major.
    pub var_w_output_major: [[[i16; D]; K]; H2],
    /// Raw-variance head biases.
    pub var_b: [[i32; D]; K],
    /// Raw-variance head exponents.
    pub var_e: [[i32; D]; K],
    /// σ_max, Q16 (> 0).
    pub sigma_max_q16: i32,
    /// Calibrated safe-mode threshold on the summed explained variance,
    /// Q32 raw units².
    pub safe_threshold_q32: Option<u64>,
    /// Provenance.
    pub meta: Metadata,
}

impl<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize>
    QNetworkParts<IN, H1, H2, K, D>
{
    /// The parts of [`super::QNetwork::zeroed`].
    pub const fn zeroed() -> Self {
        QNetworkParts {
            input_offset: [0; IN],
            input_scale: [1; IN],
            input_shift: [4; IN],
            output_offset: [0; D],
            output_scale: [1 << 16; D],
            w1_output_major: [[0; H1]; IN],
            b1: [0; H1],
            e1: [0; H1],
            w2_output_major: [[0; H2]; H1],
            b2: [0; H2],
            e2: [0; H2],
            logit_w_output_major: [[0; K]; H2],
            logit_b: [0; K],
            logit_e: [0; K],
            mean_w_output_major: [[[0; D]; K]; H2],
            mean_b: [[0; D]; K],
            mean_e: [[0; D]; K],
            var_w_output_major: [[[0; D]; K]; H2],
            var_b: [[0; D]; K],
            var_e: [[0; D]; K],
            sigma_max_q16: 5 << 16,
            safe_threshold_q32: None,
            meta: Metadata::UNTRAINED,
        }
    }

    /// The loader's checks ([`super::QBlob::parse`]), in its order: σ_max,
    /// the normalisation, then layer by layer the exponents and every
    /// output's overflow bound.
    pub(crate) const fn check(&self) -> Result<(), BlobError> {
        if self.sigma_max_q16 <= 0 {
            return Err(fixed_point(QSection::Scalars, 0, self.sigma_max_q16));
        }
        if self.meta.note.len as usize > crate::blob::NOTE_CAPACITY {
            return Err(BlobError::InvalidField(Field::Note { len: self.meta.note.len }));
        }
        if let Err(e) = all_within(&self.input_scale, 1, i32::MAX, QSection::InputScale) {
            return Err(e);
        }
        if let Err(e) = all_within(&self.input_shift, 0, MAX_INPUT_SHIFT, QSection::InputShift) {
            return Err(e);
        }
        if let Err(e) = all_within(&self.output_scale, 1, i32::MAX, QSection::OutputScale) {
            return Err(e);
        }
        let layers = [
            Layer {
                w: self.w1_output_major.as_flattened(),
                b: &self.b1,
                e: &self.e1,
                inputs: IN,
                sections: (QSection::W1, QSection::E1),
            },
            Layer {
                w: self.w2_output_major.as_flattened(),
                b: &self.b2,
                e: &self.e2,
                inputs: H1,
                sections: (QSection::W2, QSection::E2),
            },
            Layer {
                w: self.logit_w_output_major.as_flattened(),
                b: &self.logit_b,
                e: &self.logit_e,
                inputs: H2,
                sections: (QSection::LogitW, QSection::LogitE),
            },
            Layer {
                w: self.mean_w_output_major.as_flattened().as_flattened(),
                b: self.mean_b.as_flattened(),
                e: self.mean_e.as_flattened(),
                inputs: H2,
                sections: (QSection::MeanW, QSection::MeanE),
            },
            Layer {
                w: self.var_w_output_major.as_flattened().as_flattened(),
                b: self.var_b.as_flattened(),
                e: self.var_e.as_flattened(),
                inputs: H2,
                sections: (QSection::VarW, QSection::VarE),
            },
        ];
        let mut rest: &[Layer<'_>] = &layers;
        while let [layer, tail @ ..] = rest {
            if let Err(err) = all_within(layer.e, 0, MAX_WEIGHT_EXP, layer.sections.1) {
                return Err(err);
            }
            if let Err(err) = rows_fit(layer.w, layer.b, layer.inputs, layer.sections.0) {
                return Err(err);
            }
            rest = tail;
        }
        Ok(())
    }
}

/// One layer as the checks walk it: weights (output-major), biases,
/// exponents, the input count, and the weight and exponent sections.
struct Layer<'a> {
    w: &'a [i16],
    b: &'a [i32],
    e: &'a [i32],
    inputs: usize,
    sections: (QSection, QSection),
}

/// The loader's error for value `value` at `index` of `section`.
const fn fixed_point(section: QSection, index: usize, value: i32) -> BlobError {
    BlobError::InvalidField(Field::FixedPoint { section, index, value })
}

/// `Err` for the first value of `v` outside `lo..=hi`.
pub(crate) const fn all_within(mut v: &[i32], lo: i32, hi: i32, section: QSection) -> Result<(), BlobError> {
    let mut index = 0usize;
    while let [x, rest @ ..] = v {
        if *x < lo || *x > hi {
            return Err(fixed_point(section, index, *x));
        }
        index = index.saturating_add(1);
        v = rest;
    }
    Ok(())
}

/// `Err(Overflow)` for the first output whose weights (`inputs` of them,
/// output-major in `w`) and bias could overflow the `i32` accumulator.
const fn rows_fit(mut w: &[i16], mut b: &[i32], inputs: usize, section: QSection) -> Result<(), BlobError> {
    let mut output = 0usize;
    while let [bias, rest_b @ ..] = b {
        let Some((mut row, rest_w)) = w.split_at_checked(inputs) else {
            return Err(BlobError::InvalidField(Field::Overflow { section, output }));
        };
        let mut l1 = 0u64;
        while let [x, rest @ ..] = row {
            l1 = l1.saturating_add(x.unsigned_abs() as u64);
            row = rest;
        }
        if !l1_fits(l1, *bias) {
            return Err(BlobError::InvalidField(Field::Overflow { section, output }));
        }
        output = output.saturating_add(1);
        w = rest_w;
        b = rest_b;
    }
    Ok(())
}
