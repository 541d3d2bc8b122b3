//! Error types. Both implement `Display` (naming the offending value) and
//! are `#[non_exhaustive]`.

use crate::blob::{Dims, Section, MAX_DIM, NOTE_CAPACITY};
use crate::fixed::blob::QSection;
use core::fmt;

/// Why an evaluation returned no prediction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Error {
    /// Element `index` of the input (feature or target) is NaN or ±∞.
    NonFiniteInput {
        /// Position of the first offending element.
        index: usize,
    },
    /// A slice passed to [`crate::DynNetwork::evaluate`] or
    /// [`crate::DynPrediction::new`] has the wrong length.
    BufferLength {
        /// Which slice.
        buffer: Buffer,
        /// Length required by the network's sizes.
        expected: usize,
        /// Length given.
        found: usize,
    },
    /// The computation overflowed: some mixture parameter or variance is not
    /// finite (only possible with extreme weights; see the crate docs).
    NonFiniteOutput,
    /// Element `index` of a quantiser's input does not fit its fixed-point
    /// format ([`crate::novelty::QFeatureDensity::quantise`]).
    OutOfRange {
        /// Position of the element.
        index: usize,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::NonFiniteInput { index } => {
                write!(f, "input element {index} is NaN or infinite")
            }
            Error::NonFiniteOutput => write!(f, "the network produced a non-finite output"),
            Error::OutOfRange { index } => write!(f, "element {index} does not fit its fixed-point format"),
            Error::BufferLength { buffer, expected, found } => {
                write!(f, "the {buffer} buffer has length {found}, the network needs {expected}")
            }
        }
    }
}

/// A caller-owned slice of a [`crate::DynNetwork`] evaluation, named in
/// [`Error::BufferLength`]. `K` is the mixture count, `D` the output dimension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Buffer {
    /// The raw features: input dimension.
    Input,
    /// The scratch: input + hidden1 + hidden2 ([`crate::DynNetwork::scratch_len`]).
    Scratch,
    /// The single slice split by [`crate::DynPrediction::new`]: `K + 2·K·D + 3·D`
    /// ([`crate::DynNetwork::output_len`]).
    Outputs,
    /// π: `K`.
    Weights,
    /// μ: `K·D`.
    Means,
    /// Σ: `K·D`.
    Variances,
    /// The mixture mean: `D`.
    Mean,
    /// The explained variance: `D`.
    Explained,
    /// The unexplained variance: `D`.
    Unexplained,
}

impl fmt::Display for Buffer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Buffer::Input => "input",
            Buffer::Scratch => "scratch",
            Buffer::Outputs => "outputs",
            Buffer::Weights => "weights",
            Buffer::Means => "means",
            Buffer::Variances => "variances",
            Buffer::Mean => "mean",
            Buffer::Explained => "explained",
            Buffer::Unexplained => "unexplained",
        })
    }
}

/// One of the network's sizes, named in [`BlobError::ShapeMismatch`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Dim {
    /// Input features.
    Input,
    /// First hidden layer width.
    Hidden1,
    /// Second hidden layer width.
    Hidden2,
    /// Mixture components K.
    Mixtures,
    /// Output dimension D.
    Outputs,
    /// A novelty signal's features (input features, or the last hidden
    /// layer's width).
    NoveltyFeatures,
    /// A feature density's principal directions R.
    NoveltyRank,
    /// A feature density's components C.
    NoveltyComponents,
    /// The members of an ensemble ([`crate::ensemble`]).
    EnsembleMembers,
}

impl fmt::Display for Dim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Dim::Input => "input dimension",
            Dim::Hidden1 => "hidden layer 1 width",
            Dim::Hidden2 => "hidden layer 2 width",
            Dim::Mixtures => "mixture count K",
            Dim::Outputs => "output dimension D",
            Dim::NoveltyFeatures => "novelty signal features",
            Dim::NoveltyRank => "feature density rank R",
            Dim::NoveltyComponents => "feature density components C",
            Dim::EnsembleMembers => "ensemble member count",
        })
    }
}

/// A blob value out of its allowed range, with the value found.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum Field {
    /// The activation code is not one this version knows (only 0, tanh).
    Activation {
        /// Code found.
        code: u8,
    },
    /// σ_max must be finite and > 0.
    SigmaMax {
        /// Value found.
        value: f32,
    },
    /// The safe-mode threshold must be finite when present.
    SafeThreshold {
        /// Value found.
        value: f32,
    },
    /// The model kind code is not one this version knows.
    ModelKind {
        /// Code found.
        code: u8,
    },
    /// The note is longer than [`NOTE_CAPACITY`] bytes.
    Note {
        /// Length found.
        len: u8,
    },
    /// A dimension is 0 or above [`MAX_DIM`], or the payload of these sizes
    /// does not fit the address space.
    Dimensions(Dims),
    /// A normalisation standard deviation (input or output) is not > 0.
    NormStd {
        /// [`Section::InputStd`] or [`Section::OutputStd`].
        section: Section,
        /// Position in the section.
        index: usize,
        /// Value found.
        value: f32,
    },
    /// A fixed-point value is out of the range its [`QSection`] documents
    /// (exponent, shift, scale, σ_max, threshold flag, or an `i16` weight).
    FixedPoint {
        /// Section holding it.
        section: QSection,
        /// Position in the section.
        index: usize,
        /// Value found (widened to `i32`).
        value: i32,
    },
    /// A novelty signal's precision (inverse variance) or offset is below
    /// 0 (both must be ≥ 0, so that its score is).
    Negative {
        /// Position in the signal's values, counted in f32 values in the
        /// order of its parts' fields.
        index: usize,
        /// Value found.
        value: f32,
    },
    /// A novelty blob's signal kind code is not one this version knows.
    SignalKind {
        /// Code found.
        code: u8,
    },
    /// A novelty blob's sizes are above the format's limit, or its payload
    /// does not fit the address space.
    NoveltySizes {
        /// Sizes found.
        sizes: [u32; 3],
        /// The largest size the format accepts.
        max: u32,
    },
    /// A novelty blob's integer value is outside its field's type (an `i16`
    /// stored sign-extended in a word, a count above the capacity).
    NoveltyWord {
        /// Position in the payload, in words.
        index: usize,
        /// The word.
        word: u32,
    },
    /// A coreset's row count is 0 or above its capacity.
    CoresetRows {
        /// Rows given.
        rows: usize,
        /// Rows the type holds.
        capacity: usize,
    },
    /// An ensemble blob's member count is 0 or above the format's limit.
    EnsembleMembers {
        /// Members found.
        count: usize,
        /// The most the format holds.
        max: usize,
    },
    /// Two members of an ensemble blob are the same bytes.
    DuplicateMember {
        /// The earlier member.
        first: usize,
        /// The later one.
        second: usize,
    },
    /// Output `output` of a fixed-point layer could overflow the `i32`
    /// accumulator: `Σ_j |w_j| · 2^15 + |b| > 2^31 − 1`.
    Overflow {
        /// The layer's weight section.
        section: QSection,
        /// The output (row) index.
        output: usize,
    },
}

impl fmt::Display for Field {
    /// The field, the value found and the allowed range.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Field::Activation { code } => write!(f, "activation code {code} (only 0, tanh, is known)"),
            Field::SigmaMax { value } => write!(f, "sigma_max {value} (must be finite and > 0)"),
            Field::SafeThreshold { value } => write!(f, "safe-mode threshold {value} (must be finite)"),
            Field::ModelKind { code } => write!(f, "model kind code {code} (not one this version knows)"),
            Field::Note { len } => write!(f, "note length {len} (at most {NOTE_CAPACITY} bytes)"),
            Field::Dimensions(d) => write!(
                f,
                "dimensions input {}, hidden {} and {}, K {}, D {} (each must be 1 to {MAX_DIM})",
                d.input, d.hidden1, d.hidden2, d.mixtures, d.outputs
            ),
            Field::NormStd { section, index, value } => {
                write!(f, "{section}[{index}] = {value} (a normalisation standard deviation must be > 0)")
            }
            Field::FixedPoint { section, index, value } => {
                write!(f, "fixed-point {section}[{index}] = {value} (out of the section's range)")
            }
            Field::Negative { index, value } => {
                write!(f, "novelty value {index} = {value} (a precision or offset must be >= 0)")
            }
            Field::SignalKind { code } => write!(f, "novelty signal kind code {code} (1 to 4 are known)"),
            Field::NoveltySizes { sizes, max } => {
                write!(f, "novelty sizes {sizes:?} (each at most {max})")
            }
            Field::NoveltyWord { index, word } => {
                write!(f, "novelty payload word {index} = {word:#010x} (outside its field's type)")
            }
            Field::CoresetRows { rows, capacity } => {
                write!(f, "coreset rows {rows} (must be 1 to the capacity, {capacity})")
            }
            Field::EnsembleMembers { count, max } => {
                write!(f, "ensemble member count {count} (must be 1 to {max})")
            }
            Field::DuplicateMember { first, second } => {
                write!(
                    f,
                    "ensemble members {first} and {second} are the same blob (an ensemble of copies never disagrees)"
                )
            }
            Field::Overflow { section, output } => write!(
                f,
                "fixed-point layer {section}, output {output}: could overflow the i32 accumulator \
                 (sum of |w| * 2^15 + |b| above 2^31 - 1)"
            ),
        }
    }
}

/// Why a weight blob was rejected. Loading never panics and never changes the
/// destination when it returns one of these.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum BlobError {
    /// The first four bytes are not `MDNB`.
    BadMagic,
    /// The format version is not one this build reads.
    UnsupportedVersion {
        /// Version found in the blob.
        found: u16,
    },
    /// The blob ends before its header or payload does.
    Truncated {
        /// Bytes the blob should have.
        needed: usize,
        /// Bytes present.
        found: usize,
    },
    /// Bytes follow the checksum.
    TrailingBytes {
        /// Number of extra bytes.
        extra: usize,
    },
    /// The header could not be decoded.
    MalformedHeader,
    /// A header field or payload value is out of range.
    InvalidField(Field),
    /// The CRC-32 over header and payload does not match the stored one.
    ChecksumMismatch {
        /// CRC stored in the blob.
        stored: u32,
        /// CRC computed over the bytes.
        computed: u32,
    },
    /// The blob's network has other sizes than the compile-time type.
    ShapeMismatch {
        /// Which size differs.
        dim: Dim,
        /// Size of the destination type.
        expected: u32,
        /// Size in the blob.
        found: u32,
    },
    /// Payload number `index` (in the documented payload order) is NaN or ±∞.
    NonFiniteWeight {
        /// Position in the payload, counted in f32 values.
        index: usize,
    },
    /// The output buffer is too small for the encoded blob.
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
    },
}

impl From<Field> for BlobError {
    fn from(field: Field) -> Self {
        BlobError::InvalidField(field)
    }
}

impl fmt::Display for BlobError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BlobError::BadMagic => write!(f, "not an MDN weight blob (bad magic)"),
            BlobError::UnsupportedVersion { found } => {
                write!(
                    f,
                    "unsupported blob format version {found} here (version {} is f32, {} fixed point)",
                    crate::blob::FORMAT_VERSION,
                    crate::blob::FIXED_FORMAT_VERSION
                )
            }
            BlobError::Truncated { needed, found } => {
                write!(f, "blob truncated: {found} bytes, needs {needed}")
            }
            BlobError::TrailingBytes { extra } => {
                write!(f, "{extra} unexpected bytes after the checksum")
            }
            BlobError::MalformedHeader => write!(f, "blob header could not be decoded"),
            BlobError::InvalidField(field) => write!(f, "blob value out of range: {field}"),
            BlobError::ChecksumMismatch { stored, computed } => {
                write!(f, "checksum mismatch: stored {stored:#010x}, computed {computed:#010x}")
            }
            BlobError::ShapeMismatch { dim, expected, found } => {
                write!(f, "shape mismatch: {dim} is {found} in the blob, {expected} expected")
            }
            BlobError::NonFiniteWeight { index } => {
                write!(f, "payload value {index} is NaN or infinite")
            }
            BlobError::BufferTooSmall { needed } => {
                write!(f, "output buffer too small: {needed} bytes needed")
            }
        }
    }
}

impl core::error::Error for Error {}
impl core::error::Error for BlobError {}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every error says what is wrong and where.
    #[test]
    fn messages_name_the_value() {
        assert_eq!(Error::NonFiniteInput { index: 3 }.to_string(), "input element 3 is NaN or infinite");
        assert_eq!(Error::NonFiniteOutput.to_string(), "the network produced a non-finite output");
        assert_eq!(Error::OutOfRange { index: 5 }.to_string(), "element 5 does not fit its fixed-point format");
        let short = Error::BufferLength { buffer: Buffer::Scratch, expected: 9, found: 4 };
        assert_eq!(short.to_string(), "the scratch buffer has length 4, the network needs 9");
    }
}
