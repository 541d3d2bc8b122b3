//! Error types. Both implement `Display` and are `#[non_exhaustive]`.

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
    /// A slice passed to [`crate::DynNetwork::evaluate`] has the wrong length.
    BufferLength {
        /// Which one: 0 input, 1 scratch, 2 weights, 3 means, 4 variances,
        /// 5 mean, 6 explained, 7 unexplained.
        index: usize,
        /// Length required by the network's sizes.
        expected: usize,
        /// Length given.
        found: usize,
    },
    /// The computation overflowed: some mixture parameter or variance is not
    /// finite (only possible with extreme weights; see the crate docs).
    NonFiniteOutput,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::NonFiniteInput { index } => {
                write!(f, "input element {index} is NaN or infinite")
            }
            Error::NonFiniteOutput => write!(f, "the network produced a non-finite output"),
            Error::BufferLength { index, expected, found } => {
                write!(f, "buffer {index} has length {found}, the network needs {expected}")
            }
        }
    }
}

/// One of the network's sizes, named in [`BlobError::ShapeMismatch`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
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
}

impl fmt::Display for Dim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Dim::Input => "input dimension",
            Dim::Hidden1 => "hidden layer 1 width",
            Dim::Hidden2 => "hidden layer 2 width",
            Dim::Mixtures => "mixture count K",
            Dim::Outputs => "output dimension D",
        })
    }
}

/// A header field whose value is out of its allowed range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// Activation code not known to this version.
    Activation,
    /// σ_max must be finite and > 0.
    SigmaMax,
    /// The safe-mode threshold must be finite when present.
    SafeThreshold,
    /// Model kind code not known to this version.
    ModelKind,
    /// Note length above the note capacity.
    Note,
    /// A dimension is 0 or above [`crate::blob::MAX_DIM`].
    Dimension,
    /// A normalisation standard deviation (input or output) is not > 0.
    NormStd,
    /// A fixed-point payload value is out of range (exponent, shift, scale,
    /// flag), or a layer's weights and bias could overflow the accumulator.
    FixedPoint,
}

impl fmt::Display for Field {
    /// The field and its allowed range.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Field::Activation => f.write_str("activation code (only 0, tanh, is known)"),
            Field::SigmaMax => f.write_str("sigma_max (must be finite and > 0)"),
            Field::SafeThreshold => f.write_str("safe-mode threshold (must be finite)"),
            Field::ModelKind => f.write_str("model kind code (not one this version knows)"),
            Field::Note => write!(f, "note length (at most {} bytes)", crate::blob::NOTE_CAPACITY),
            Field::Dimension => {
                write!(f, "a dimension (input, hidden widths, K and D must each be 1 to {})", crate::blob::MAX_DIM)
            }
            Field::NormStd => f.write_str("a normalisation standard deviation (must be > 0)"),
            Field::FixedPoint => f.write_str(
                "a fixed-point value (exponent, shift, scale or flag out of range, or a layer that could overflow)",
            ),
        }
    }
}

/// Why a weight blob was rejected. Loading never panics and never changes the
/// destination when it returns one of these.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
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
    /// A header field is out of range.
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
            BlobError::InvalidField(field) => {
                write!(f, "blob header field out of range: {field}")
            }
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
