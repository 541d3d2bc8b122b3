//! The fixed-point blob: format version 2 ([`FIXED_FORMAT_VERSION`]).
//!
//! Same framing as the f32 blob ([`crate::blob`]): postcard header (its
//! `version` field is 2; its f32 σ_max is 1 and its threshold none — the
//! integer ones are in the payload's [`QSection::Scalars`]), payload, CRC-32
//! of everything before it. The payload is the [`QSection`]s in order, each a
//! little-endian array of `i16` (weights) or `i32` (everything else); lengths
//! follow from the header's dimensions. Weights are in the output-major
//! layout of [`crate::layout`].
//!
//! [`QBlob::parse`] checks as strictly as the f32 loader: framing, length,
//! CRC, and every value's range — exponents, shifts, positive scales, the
//! threshold flag — and, for every output of every layer, the no-overflow
//! bound `Σ_j |w_j| · 2^15 + |b| ≤ 2^31 − 1`, so no blob can make the
//! integer evaluator overflow.

use crate::blob::{frame_len, parse_frame, write_frame, Dims, Header, FIXED_FORMAT_VERSION};
use crate::fixed::kernel::row_fits;
use crate::{BlobError, Field};

/// Largest weight exponent (`w_q = round(w · 2^e)`).
pub const MAX_WEIGHT_EXP: i32 = 24;
/// Largest input-normalisation shift.
pub const MAX_INPUT_SHIFT: i32 = 62;

/// Number of payload sections of a fixed-point blob.
const QSECTION_COUNT: usize = 21;

/// A payload section of a fixed-point blob (format version 2), in storage
/// order: `QSection::ALL[i]` is stored `i`-th. Weight sections hold `i16`,
/// the others `i32`; `[n]` below is a length, `e` a weight exponent.
///
/// The set is fixed by the format version, so the enum is exhaustive.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum QSection {
    /// `[4]`: σ_max (Q16, > 0), threshold present (0 or 1), threshold low and
    /// high 32 bits (a `u64`, Q32 raw units²).
    Scalars,
    /// `[input]` raw feature mean, Q16.16.
    InputOffset,
    /// `[input]` > 0: z (Q12) = round((x − offset) · scale / 2^shift).
    InputScale,
    /// `[input]` normalisation shifts, 0..=[`MAX_INPUT_SHIFT`].
    InputShift,
    /// `[D]` output mean, Q16.16 raw units.
    OutputOffset,
    /// `[D]` output std, Q16.16, > 0.
    OutputScale,
    /// `input × hidden1` `i16` weights, output-major.
    W1,
    /// `[hidden1]` biases, Q(e + 12).
    B1,
    /// `[hidden1]` weight exponents, 0..=[`MAX_WEIGHT_EXP`].
    E1,
    /// `hidden1 × hidden2` `i16` weights.
    W2,
    /// `[hidden2]` biases, Q(e + 15).
    B2,
    /// `[hidden2]` weight exponents.
    E2,
    /// `hidden2 × K` `i16` weights of the logit head.
    LogitW,
    /// `[K]` logit biases, Q(e + 15).
    LogitB,
    /// `[K]` logit weight exponents.
    LogitE,
    /// `hidden2 × K·D` `i16` weights of the mean head (output `k·D + d`).
    MeanW,
    /// `[K·D]` mean biases, Q(e + 15).
    MeanB,
    /// `[K·D]` mean weight exponents.
    MeanE,
    /// `hidden2 × K·D` `i16` weights of the raw-variance head
    /// (Σ = σ_max · sigmoid(raw)).
    VarW,
    /// `[K·D]` raw-variance biases, Q(e + 15).
    VarB,
    /// `[K·D]` raw-variance weight exponents.
    VarE,
}

impl QSection {
    /// Every section, in storage order.
    pub const ALL: [QSection; QSECTION_COUNT] = [
        QSection::Scalars,
        QSection::InputOffset,
        QSection::InputScale,
        QSection::InputShift,
        QSection::OutputOffset,
        QSection::OutputScale,
        QSection::W1,
        QSection::B1,
        QSection::E1,
        QSection::W2,
        QSection::B2,
        QSection::E2,
        QSection::LogitW,
        QSection::LogitB,
        QSection::LogitE,
        QSection::MeanW,
        QSection::MeanB,
        QSection::MeanE,
        QSection::VarW,
        QSection::VarB,
        QSection::VarE,
    ];

    /// The section's name (`scalars`, `input_offset`, …, `var_e`).
    pub const fn name(self) -> &'static str {
        match self {
            QSection::Scalars => "scalars",
            QSection::InputOffset => "input_offset",
            QSection::InputScale => "input_scale",
            QSection::InputShift => "input_shift",
            QSection::OutputOffset => "output_offset",
            QSection::OutputScale => "output_scale",
            QSection::W1 => "w1",
            QSection::B1 => "b1",
            QSection::E1 => "e1",
            QSection::W2 => "w2",
            QSection::B2 => "b2",
            QSection::E2 => "e2",
            QSection::LogitW => "logit_w",
            QSection::LogitB => "logit_b",
            QSection::LogitE => "logit_e",
            QSection::MeanW => "mean_w",
            QSection::MeanB => "mean_b",
            QSection::MeanE => "mean_e",
            QSection::VarW => "var_w",
            QSection::VarB => "var_b",
            QSection::VarE => "var_e",
        }
    }

    /// Bytes per value: 2 for the `i16` weight sections, 4 for the others.
    const fn width(self) -> usize {
        match self {
            QSection::W1 | QSection::W2 | QSection::LogitW | QSection::MeanW | QSection::VarW => 2,
            _ => 4,
        }
    }
}

impl core::fmt::Display for QSection {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// The five layers as (weights, biases, exponents) sections, input to output.
pub(crate) const LAYERS: [(QSection, QSection, QSection); 5] = [
    (QSection::W1, QSection::B1, QSection::E1),
    (QSection::W2, QSection::B2, QSection::E2),
    (QSection::LogitW, QSection::LogitB, QSection::LogitE),
    (QSection::MeanW, QSection::MeanB, QSection::MeanE),
    (QSection::VarW, QSection::VarB, QSection::VarE),
];

/// Element count of each section, in [`QSection::ALL`] order; `None` for
/// invalid dimensions.
fn section_lens(d: &Dims) -> Option<[usize; QSECTION_COUNT]> {
    let f = d.section_lens()?;
    let [i, _, dd, _, w1, h1, w2, h2, lw, k, mw, kd, vw, _] = f;
    Some([4, i, i, i, dd, dd, w1, h1, h1, w2, h2, h2, lw, k, k, mw, kd, kd, vw, kd, kd])
}

/// Payload bytes of a fixed-point blob with these dimensions.
fn payload_bytes(d: &Dims) -> Option<usize> {
    let lens = section_lens(d)?;
    lens.iter().zip(QSection::ALL).try_fold(0usize, |acc, (&n, s)| acc.checked_add(n.checked_mul(s.width())?))
}

/// `(input, output)` sizes of each of the [`LAYERS`].
fn layer_shapes(d: &Dims) -> [(usize, usize); 5] {
    let (i, h1, h2, k, kd) = (
        d.input as usize,
        d.hidden1 as usize,
        d.hidden2 as usize,
        d.mixtures as usize,
        d.mixtures.saturating_mul(d.outputs) as usize,
    );
    [(i, h1), (h1, h2), (h2, k), (h2, kd), (h2, kd)]
}

/// A validated fixed-point blob, borrowing its bytes.
#[derive(Clone, Copy, Debug)]
pub struct QBlob<'a> {
    header: Header,
    payload: &'a [u8],
}

impl<'a> QBlob<'a> {
    /// Validates `bytes` as a fixed-point blob (see the module docs).
    ///
    /// # Errors
    /// The first failed check: framing errors as for [`crate::Blob::parse`]
    /// (an f32 blob is `UnsupportedVersion { found: 1 }`),
    /// [`Field::FixedPoint`] for a value out of range and [`Field::Overflow`]
    /// for a layer that could overflow (both in [`BlobError::InvalidField`]).
    /// Never panics.
    pub fn parse(bytes: &'a [u8]) -> Result<QBlob<'a>, BlobError> {
        let (header, payload) = parse_frame(bytes, FIXED_FORMAT_VERSION, payload_bytes)?;
        let blob = QBlob { header, payload };
        blob.validate()?;
        Ok(blob)
    }

    /// The decoded header.
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// σ_max in Q16 (> 0), from [`QSection::Scalars`].
    pub fn sigma_max_q16(&self) -> i32 {
        self.section(QSection::Scalars).next().unwrap_or(1)
    }

    /// The calibrated safe-mode threshold on the explained variance summed
    /// over the outputs (Q32 raw units², a `u64`), if the blob has one.
    pub fn safe_threshold_q32(&self) -> Option<u64> {
        let mut scalars = self.section(QSection::Scalars).skip(1);
        let flag = scalars.next().unwrap_or(0);
        let lo = scalars.next().unwrap_or(0) as u32;
        let hi = scalars.next().unwrap_or(0) as u32;
        (flag == 1).then_some(u64::from(lo) | (u64::from(hi) << 32))
    }

    /// The values of one section, widened to `i32`.
    pub fn section(&self, section: QSection) -> impl Iterator<Item = i32> + 'a {
        let lens = section_lens(&self.header.dims).unwrap_or([0; QSECTION_COUNT]);
        let index = section as usize;
        let start: usize = lens.iter().zip(QSection::ALL).take(index).map(|(&n, s)| n.saturating_mul(s.width())).sum();
        let len = lens.get(index).copied().unwrap_or(0);
        let bytes = self.payload.get(start..).unwrap_or(&[]);
        let (pairs, _) = bytes.as_chunks::<2>();
        let (quads, _) = bytes.as_chunks::<4>();
        let narrow = pairs.iter().map(|c| i32::from(i16::from_le_bytes(*c)));
        let wide = quads.iter().map(|c| i32::from_le_bytes(*c));
        let (n16, n32) = if section.width() == 2 { (len, 0) } else { (0, len) };
        narrow.take(n16).chain(wide.take(n32))
    }

    /// `Err(FixedPoint)` for the first value of `section` that is not `ok`.
    fn check(&self, section: QSection, ok: impl Fn(i32) -> bool) -> Result<(), BlobError> {
        match self.section(section).enumerate().find(|&(_, v)| !ok(v)) {
            Some((index, value)) => Err(Field::FixedPoint { section, index, value }.into()),
            None => Ok(()),
        }
    }

    fn validate(&self) -> Result<(), BlobError> {
        let mut scalars = self.section(QSection::Scalars);
        let (sigma, flag) = (scalars.next().unwrap_or(0), scalars.next().unwrap_or(-1));
        if sigma <= 0 {
            return Err(Field::FixedPoint { section: QSection::Scalars, index: 0, value: sigma }.into());
        }
        if !(flag == 0 || flag == 1) {
            return Err(Field::FixedPoint { section: QSection::Scalars, index: 1, value: flag }.into());
        }
        self.check(QSection::InputScale, |s| s > 0)?;
        self.check(QSection::InputShift, |s| (0..=MAX_INPUT_SHIFT).contains(&s))?;
        self.check(QSection::OutputScale, |s| s > 0)?;
        for ((w, b, e), (inputs, outputs)) in LAYERS.into_iter().zip(layer_shapes(&self.header.dims)) {
            self.check(e, |e| (0..=MAX_WEIGHT_EXP).contains(&e))?;
            // Output by output (each row's weights are contiguous): the L1 bound.
            let mut weights = self.section(w);
            let mut bias = self.section(b);
            for output in 0..outputs {
                if !row_fits(weights.by_ref().take(inputs), bias.next().unwrap_or(i32::MAX)) {
                    return Err(Field::Overflow { section: w, output }.into());
                }
            }
        }
        Ok(())
    }
}

/// Bytes needed to encode a fixed-point blob with this header.
///
/// # Errors
/// [`Field::Dimensions`] (in [`BlobError::InvalidField`]) for sizes the
/// format cannot hold.
pub fn encoded_len(header: &Header) -> Result<usize, BlobError> {
    let payload = payload_bytes(&header.dims).ok_or(header.dims.invalid())?;
    frame_len(header, FIXED_FORMAT_VERSION, payload)
}

/// Encodes a fixed-point blob: `header` (its dimensions fix the section
/// lengths) and `values`, every [`QSection`] in order, each value widened to
/// `i32`. Returns the bytes written.
///
/// # Errors
/// [`BlobError::BufferTooSmall`] if `out` is shorter than [`encoded_len`],
/// [`BlobError::Truncated`] / [`BlobError::TrailingBytes`] for a wrong value
/// count, [`Field::FixedPoint`] for a weight outside `i16`, and any error of
/// [`QBlob::parse`]: the result is checked with it before returning.
pub fn write(header: &Header, values: impl IntoIterator<Item = i32>, out: &mut [u8]) -> Result<usize, BlobError> {
    let lens = section_lens(&header.dims).ok_or(header.dims.invalid())?;
    let total = payload_bytes(&header.dims).ok_or(header.dims.invalid())?;
    let n = write_frame(header, FIXED_FORMAT_VERSION, total, out, |payload| {
        let mut values = values.into_iter();
        let mut at = 0usize;
        for (&len, section) in lens.iter().zip(QSection::ALL) {
            let width = section.width();
            for index in 0..len {
                let v = values.next().ok_or(BlobError::Truncated { needed: total, found: at })?;
                let dst =
                    payload.get_mut(at..at.saturating_add(width)).ok_or(BlobError::BufferTooSmall { needed: total })?;
                if width == 2 {
                    let w = i16::try_from(v).map_err(|_| Field::FixedPoint { section, index, value: v })?;
                    dst.copy_from_slice(&w.to_le_bytes());
                } else {
                    dst.copy_from_slice(&v.to_le_bytes());
                }
                at = at.saturating_add(width);
            }
        }
        if values.next().is_some() {
            return Err(BlobError::TrailingBytes { extra: 1 });
        }
        Ok(())
    })?;
    QBlob::parse(out.get(..n).unwrap_or(&[]))?;
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On the wire the weights take 2 bytes each (`i16`), every other value 4.
    #[test]
    fn weights_are_two_bytes_and_the_rest_four() {
        let dims = crate::fixed::QNetwork::<2, 3, 4, 2, 1>::zeroed().header().dims;
        let lens = section_lens(&dims).unwrap();
        let is_weight = |s: &QSection| {
            matches!(s, QSection::W1 | QSection::W2 | QSection::LogitW | QSection::MeanW | QSection::VarW)
        };
        let weights: usize = lens.iter().zip(QSection::ALL).filter(|(_, s)| is_weight(s)).map(|(n, _)| n).sum();
        let total: usize = lens.iter().sum();
        assert_eq!(weights, 2 * 3 + 3 * 4 + 4 * 2 + 2 * (4 * 2));
        assert_eq!(payload_bytes(&dims), Some(2 * weights + 4 * (total - weights)));
    }
}
