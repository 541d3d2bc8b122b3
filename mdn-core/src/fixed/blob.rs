//! The fixed-point blob: format version 2 ([`FIXED_FORMAT_VERSION`]).
//!
//! Same framing as the f32 blob ([`crate::blob`]): postcard header (its
//! `version` field is 2; its f32 σ_max is 1 and its threshold none — the
//! integer ones are in the payload's `scalars`), payload, CRC-32 of everything before it. The payload is the
//! [`QSECTIONS`] in order, each a little-endian array of `i16` (weights) or
//! `i32` (everything else); lengths follow from the header's dimensions
//! ([`section_lens`]). Weights are in the output-major layout of
//! [`super::kernel`].
//!
//! [`QBlob::parse`] checks as strictly as the f32 loader: framing, length,
//! CRC, and every value's range — exponents, shifts, positive scales, the
//! threshold flag — and, for every output of every layer, the no-overflow
//! bound of [`super::kernel::row_fits`], so no blob can make the integer
//! evaluator overflow.

use crate::blob::{parse_frame, write_frame, Dims, Header, FIXED_FORMAT_VERSION};
use crate::{BlobError, Field};

/// Largest weight exponent (`w_q = round(w · 2^e)`).
pub const MAX_WEIGHT_EXP: i32 = 24;
/// Largest input-normalisation shift.
pub const MAX_INPUT_SHIFT: i32 = 62;

/// Element type of a section.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Elem {
    /// 16-bit weights.
    I16,
    /// 32-bit values.
    I32,
}

/// Payload sections, in order: `(name, element type, what it holds)`.
pub const QSECTIONS: [(&str, Elem, &str); 21] = [
    (
        "scalars",
        Elem::I32,
        "[4] σ_max (Q16), threshold present (0/1), threshold low and high 32 bits (u64, Q32 raw units²)",
    ),
    ("input_offset", Elem::I32, "[input] raw feature mean, Q16.16"),
    ("input_scale", Elem::I32, "[input] > 0: z (Q12) = round((x − offset) · scale / 2^shift)"),
    ("input_shift", Elem::I32, "[input] 0..=62"),
    ("output_offset", Elem::I32, "[D] output mean, Q16.16 raw units"),
    ("output_scale", Elem::I32, "[D] output std, Q16.16, > 0"),
    ("w1", Elem::I16, "input × hidden1, output-major"),
    ("b1", Elem::I32, "[hidden1] Q(e + 12)"),
    ("e1", Elem::I32, "[hidden1] weight exponents 0..=24"),
    ("w2", Elem::I16, "hidden1 × hidden2"),
    ("b2", Elem::I32, "[hidden2] Q(e + 15)"),
    ("e2", Elem::I32, "[hidden2]"),
    ("logit_w", Elem::I16, "hidden2 × K"),
    ("logit_b", Elem::I32, "[K]"),
    ("logit_e", Elem::I32, "[K]"),
    ("mean_w", Elem::I16, "hidden2 × K·D (output k·D + d)"),
    ("mean_b", Elem::I32, "[K·D]"),
    ("mean_e", Elem::I32, "[K·D]"),
    ("var_w", Elem::I16, "hidden2 × K·D (Σ = σ_max · sigmoid(raw))"),
    ("var_b", Elem::I32, "[K·D]"),
    ("var_e", Elem::I32, "[K·D]"),
];

/// Element count of each section, in [`QSECTIONS`] order; `None` for
/// invalid dimensions.
pub fn section_lens(d: &Dims) -> Option<[usize; 21]> {
    let f = d.section_lens()?;
    let [i, _, dd, _, w1, h1, w2, h2, lw, k, mw, kd, vw, _] = f;
    Some([4, i, i, i, dd, dd, w1, h1, h1, w2, h2, h2, lw, k, k, mw, kd, kd, vw, kd, kd])
}

/// Payload bytes of a fixed-point blob with these dimensions.
pub fn payload_bytes(d: &Dims) -> Option<usize> {
    let lens = section_lens(d)?;
    lens.iter()
        .zip(QSECTIONS.iter())
        .try_fold(0usize, |acc, (&n, s)| acc.checked_add(n.checked_mul(if s.1 == Elem::I16 { 2 } else { 4 })?))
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
    /// [`BlobError::InvalidField`] with [`Field::FixedPoint`] for a value out
    /// of range or a layer that could overflow. Never panics.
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

    /// The values of section `index` (widened to `i32`); empty if out of range.
    pub fn section(&self, index: usize) -> impl Iterator<Item = i32> + 'a {
        let lens = section_lens(&self.header.dims).unwrap_or([0; 21]);
        let width = |i: usize| if QSECTIONS.get(i).is_some_and(|s| s.1 == Elem::I16) { 2usize } else { 4 };
        let start: usize = (0..index.min(21)).map(|i| lens.get(i).copied().unwrap_or(0).saturating_mul(width(i))).sum();
        let len = lens.get(index).copied().unwrap_or(0);
        let w = width(index);
        let bytes = self.payload.get(start..).unwrap_or(&[]);
        let (pairs, _) = bytes.as_chunks::<2>();
        let (quads, _) = bytes.as_chunks::<4>();
        let narrow = pairs.iter().map(|c| i32::from(i16::from_le_bytes(*c)));
        let wide = quads.iter().map(|c| i32::from_le_bytes(*c));
        let (n16, n32) = if w == 2 { (len, 0) } else { (0, len) };
        narrow.take(n16).chain(wide.take(n32))
    }

    fn validate(&self) -> Result<(), BlobError> {
        let bad = Err(BlobError::InvalidField(Field::FixedPoint));
        let d = self.header.dims;
        let mut scalars = self.section(0);
        let (sigma, flag) = (scalars.next().unwrap_or(0), scalars.next().unwrap_or(-1));
        if sigma <= 0 || !(flag == 0 || flag == 1) {
            return bad;
        }
        if self.section(2).any(|s| s <= 0) || self.section(3).any(|s| !(0..=MAX_INPUT_SHIFT).contains(&s)) {
            return bad;
        }
        if self.section(5).any(|s| s <= 0) {
            return bad;
        }
        let (i, h1, h2, k, kd) = (
            d.input as usize,
            d.hidden1 as usize,
            d.hidden2 as usize,
            d.mixtures as usize,
            d.mixtures.saturating_mul(d.outputs) as usize,
        );
        for (first, inputs, outputs) in [(6usize, i, h1), (9, h1, h2), (12, h2, k), (15, h2, kd), (18, h2, kd)] {
            if self.section(first.wrapping_add(2)).any(|e| !(0..=MAX_WEIGHT_EXP).contains(&e)) {
                return bad;
            }
            // Output by output (each row's weights are contiguous): the L1 bound.
            let mut weights = self.section(first);
            let mut bias = self.section(first.wrapping_add(1));
            for _ in 0..outputs {
                let l1 = weights.by_ref().take(inputs).fold(0u64, |a, w| a.saturating_add(u64::from(w.unsigned_abs())));
                let b = bias.next().unwrap_or(i32::MAX);
                if l1.saturating_mul(1 << 15).saturating_add(u64::from(b.unsigned_abs())) > i32::MAX as u64 {
                    return bad;
                }
            }
        }
        Ok(())
    }
}

/// Encodes a fixed-point blob: `header` (its dimensions fix the section
/// lengths) and `values`, every section in [`QSECTIONS`] order, each value
/// widened to `i32`. Returns the bytes written.
///
/// # Errors
/// [`BlobError::BufferTooSmall`], [`BlobError::Truncated`] /
/// [`BlobError::TrailingBytes`] for a wrong value count, and
/// [`BlobError::InvalidField`] (`FixedPoint`) for a weight outside `i16`.
/// The result is checked with [`QBlob::parse`] before returning.
pub fn write(header: &Header, values: impl IntoIterator<Item = i32>, out: &mut [u8]) -> Result<usize, BlobError> {
    let lens = section_lens(&header.dims).ok_or(BlobError::InvalidField(Field::Dimension))?;
    let total = payload_bytes(&header.dims).ok_or(BlobError::InvalidField(Field::Dimension))?;
    let n = write_frame(header, FIXED_FORMAT_VERSION, total, out, |payload| {
        let mut values = values.into_iter();
        let mut at = 0usize;
        for (&len, s) in lens.iter().zip(QSECTIONS.iter()) {
            for _ in 0..len {
                let v = values.next().ok_or(BlobError::Truncated { needed: total, found: at })?;
                let bytes_needed = if s.1 == Elem::I16 { 2 } else { 4 };
                let dst = payload
                    .get_mut(at..at.saturating_add(bytes_needed))
                    .ok_or(BlobError::BufferTooSmall { needed: total })?;
                match s.1 {
                    Elem::I16 => {
                        let w = i16::try_from(v).map_err(|_| BlobError::InvalidField(Field::FixedPoint))?;
                        dst.copy_from_slice(&w.to_le_bytes());
                    }
                    Elem::I32 => dst.copy_from_slice(&v.to_le_bytes()),
                }
                at = at.saturating_add(bytes_needed);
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
