//! Status codes: every mdn-core error mapped to a stable integer, and the
//! detail of a failed load.
//!
//! The codes are part of the API: a code keeps its number and meaning in
//! every later version; new ones get new numbers. Ranges: 0 success, 1–9 the
//! caller's arguments, 10–39 a rejected weight blob, 40–49 an evaluation,
//! 50–59 a sensor frame.

use core::ffi::c_char;
use mdn_core::{BlobError, Dim, Field};

/// What a call did. `UALFD_OK` is 0; every other value is an error, and the
/// call's outputs are then all zero (storages are left as they were).
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ualfd_status_t {
    /// Success.
    UALFD_OK = 0,
    /// A required pointer is NULL.
    UALFD_ERR_NULL_POINTER = 1,
    /// A pointer is not aligned for its type (storage types: 8 bytes).
    UALFD_ERR_MISALIGNED = 2,
    /// The network or controller storage holds no successfully loaded
    /// network or initialised controller.
    UALFD_ERR_NOT_READY = 3,
    /// An argument is out of its documented range (`ualfd_error_t.index`
    /// names which field).
    UALFD_ERR_INVALID_ARGUMENT = 4,
    /// The blob does not start with its kind's magic (`MDNB` a network,
    /// `MDNE` an ensemble, `MDNV` a novelty signal).
    UALFD_ERR_BAD_MAGIC = 10,
    /// The blob's format version is not read by this build (`found`).
    UALFD_ERR_UNSUPPORTED_VERSION = 11,
    /// The blob ends before its header or payload (`found` bytes of `expected`).
    UALFD_ERR_TRUNCATED = 12,
    /// Bytes follow the checksum (`found` of them).
    UALFD_ERR_TRAILING_BYTES = 13,
    /// The blob's header could not be decoded.
    UALFD_ERR_MALFORMED_HEADER = 14,
    /// The CRC-32 does not match (`found` computed, `expected` stored).
    UALFD_ERR_CHECKSUM_MISMATCH = 15,
    /// The blob's network (or signal, or ensemble) has other sizes than the
    /// storage's (`index`: which size, see `ualfd_error_t`; `found` in the
    /// blob, `expected` here).
    UALFD_ERR_SHAPE_MISMATCH = 16,
    /// Payload value `index` is NaN or ±∞.
    UALFD_ERR_NON_FINITE_WEIGHT = 17,
    /// The activation code `found` is unknown.
    UALFD_ERR_FIELD_ACTIVATION = 20,
    /// σ_max (`value`) is not finite and > 0.
    UALFD_ERR_FIELD_SIGMA_MAX = 21,
    /// The safe-mode threshold (`value`) is not finite.
    UALFD_ERR_FIELD_SAFE_THRESHOLD = 22,
    /// The model kind code `found` is unknown.
    UALFD_ERR_FIELD_MODEL_KIND = 23,
    /// The note is `found` bytes long, more than 32.
    UALFD_ERR_FIELD_NOTE = 24,
    /// A dimension is 0 or above 4096.
    UALFD_ERR_FIELD_DIMENSIONS = 25,
    /// Normalisation standard deviation `index` (`value`) is not > 0.
    UALFD_ERR_FIELD_NORM_STD = 26,
    /// Fixed-point value `index` (`found`) is out of its section's range.
    UALFD_ERR_FIELD_FIXED_POINT = 27,
    /// Fixed-point output `index` could overflow the i32 accumulator.
    UALFD_ERR_FIELD_OVERFLOW = 28,
    /// Novelty value `index` (`value`), a precision or offset, is below 0.
    UALFD_ERR_FIELD_NEGATIVE = 29,
    /// The novelty blob holds another signal (kind code `found`).
    UALFD_ERR_FIELD_SIGNAL_KIND = 30,
    /// A novelty blob's sizes are above the format's limit.
    UALFD_ERR_FIELD_NOVELTY_SIZES = 31,
    /// Novelty payload word `index` (`found`) is outside its field's type.
    UALFD_ERR_FIELD_NOVELTY_WORD = 32,
    /// The ensemble blob has `found` members: 0 or more than `expected`.
    UALFD_ERR_FIELD_ENSEMBLE_MEMBERS = 33,
    /// Ensemble members `expected` and `found` are the same blob.
    UALFD_ERR_FIELD_DUPLICATE_MEMBER = 34,
    /// The blob was rejected for a reason newer than this table.
    UALFD_ERR_BLOB_OTHER = 39,
    /// Input element `index` is NaN or ±∞.
    UALFD_ERR_NON_FINITE_INPUT = 40,
    /// The network produced a non-finite output (only with extreme weights).
    UALFD_ERR_NON_FINITE_OUTPUT = 41,
    /// The evaluation failed for a reason newer than this table.
    UALFD_ERR_EVALUATION_OTHER = 49,
    /// A sensor value of the frame is NaN or ±∞.
    UALFD_ERR_NON_FINITE_SENSOR = 50,
    /// A sensor value of the frame is out of its physical range.
    UALFD_ERR_SENSOR_OUT_OF_RANGE = 51,
    /// A signed blob's signature does not verify: changed after signing, or forged.
    UALFD_ERR_BAD_SIGNATURE = 60,
    /// A signed blob signed for another key (`found`: its key id, the first
    /// 8 public-key bytes little-endian; `expected`: this key's).
    UALFD_ERR_WRONG_KEY = 61,
    /// A genuine signed blob older than the minimum model version
    /// (`found` its version, `expected` the minimum).
    UALFD_ERR_ROLLED_BACK = 62,
    /// The 32 public-key bytes encode no Ed25519 point.
    UALFD_ERR_INVALID_PUBLIC_KEY = 63,
    /// The signed container was rejected for another reason (a reserved
    /// field that is not zero: `found`).
    UALFD_ERR_SIGNED_OTHER = 69,
}

/// Detail of an error, for a diagnostic record: which value, what was found
/// and what was expected. Fields a status does not use are 0.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ualfd_error_t {
    /// The status the call returned.
    pub status: ualfd_status_t,
    /// Position: payload value, section element, output row, input element,
    /// or which size (0 input, 1 hidden 1, 2 hidden 2, 3 K, 4 D; 5 a novelty
    /// signal's features, 6 its rank R, 7 its components C, 8 an ensemble's
    /// members).
    pub index: u32,
    /// The integer found (bytes, version, code, length, value, size, CRC).
    pub found: i64,
    /// The integer expected (bytes needed, size, stored CRC).
    pub expected: i64,
    /// The real value found (σ_max, threshold, standard deviation).
    pub value: f32,
    /// In an ensemble blob: 1 + the member whose blob failed (the error is
    /// that member's); 0 for an error that is not in a member.
    pub member: u32,
}

impl ualfd_error_t {
    /// No error.
    pub(crate) const OK: ualfd_error_t =
        ualfd_error_t { status: ualfd_status_t::UALFD_OK, index: 0, found: 0, expected: 0, value: 0.0, member: 0 };

    /// Just a status.
    pub const fn of(status: ualfd_status_t) -> ualfd_error_t {
        ualfd_error_t { status, ..ualfd_error_t::OK }
    }
}

/// `usize` as `i64`, saturated.
fn wide(n: usize) -> i64 {
    i64::try_from(n).unwrap_or(i64::MAX)
}

/// `usize` as `u32`, saturated.
fn narrow(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

fn dim_index(dim: Dim) -> u32 {
    match dim {
        Dim::Input => 0,
        Dim::Hidden1 => 1,
        Dim::Hidden2 => 2,
        Dim::Mixtures => 3,
        Dim::Outputs => 4,
        Dim::NoveltyFeatures => 5,
        Dim::NoveltyRank => 6,
        Dim::NoveltyComponents => 7,
        Dim::EnsembleMembers => 8,
        _ => u32::MAX,
    }
}

impl From<Field> for ualfd_error_t {
    fn from(field: Field) -> Self {
        use ualfd_status_t::*;
        let of = ualfd_error_t::of;
        match field {
            Field::Activation { code } => ualfd_error_t { found: code.into(), ..of(UALFD_ERR_FIELD_ACTIVATION) },
            Field::SigmaMax { value } => ualfd_error_t { value, ..of(UALFD_ERR_FIELD_SIGMA_MAX) },
            Field::SafeThreshold { value } => ualfd_error_t { value, ..of(UALFD_ERR_FIELD_SAFE_THRESHOLD) },
            Field::ModelKind { code } => ualfd_error_t { found: code.into(), ..of(UALFD_ERR_FIELD_MODEL_KIND) },
            Field::Note { len } => ualfd_error_t { found: len.into(), ..of(UALFD_ERR_FIELD_NOTE) },
            Field::Dimensions(_) => of(UALFD_ERR_FIELD_DIMENSIONS),
            Field::NormStd { index, value, .. } => {
                ualfd_error_t { index: narrow(index), value, ..of(UALFD_ERR_FIELD_NORM_STD) }
            }
            Field::FixedPoint { index, value, .. } => {
                ualfd_error_t { index: narrow(index), found: value.into(), ..of(UALFD_ERR_FIELD_FIXED_POINT) }
            }
            Field::Overflow { output, .. } => ualfd_error_t { index: narrow(output), ..of(UALFD_ERR_FIELD_OVERFLOW) },
            Field::Negative { index, value } => {
                ualfd_error_t { index: narrow(index), value, ..of(UALFD_ERR_FIELD_NEGATIVE) }
            }
            Field::SignalKind { code } => ualfd_error_t { found: code.into(), ..of(UALFD_ERR_FIELD_SIGNAL_KIND) },
            Field::NoveltySizes { max, .. } => {
                ualfd_error_t { expected: max.into(), ..of(UALFD_ERR_FIELD_NOVELTY_SIZES) }
            }
            Field::NoveltyWord { index, word } => {
                ualfd_error_t { index: narrow(index), found: word.into(), ..of(UALFD_ERR_FIELD_NOVELTY_WORD) }
            }
            Field::EnsembleMembers { count, max } => {
                ualfd_error_t { found: wide(count), expected: wide(max), ..of(UALFD_ERR_FIELD_ENSEMBLE_MEMBERS) }
            }
            Field::DuplicateMember { first, second } => {
                ualfd_error_t { expected: wide(first), found: wide(second), ..of(UALFD_ERR_FIELD_DUPLICATE_MEMBER) }
            }
            _ => of(UALFD_ERR_BLOB_OTHER),
        }
    }
}

impl From<BlobError> for ualfd_error_t {
    fn from(e: BlobError) -> Self {
        use ualfd_status_t::*;
        let of = ualfd_error_t::of;
        match e {
            BlobError::BadMagic => of(UALFD_ERR_BAD_MAGIC),
            BlobError::UnsupportedVersion { found } => {
                ualfd_error_t { found: found.into(), ..of(UALFD_ERR_UNSUPPORTED_VERSION) }
            }
            BlobError::Truncated { needed, found } => {
                ualfd_error_t { found: wide(found), expected: wide(needed), ..of(UALFD_ERR_TRUNCATED) }
            }
            BlobError::TrailingBytes { extra } => ualfd_error_t { found: wide(extra), ..of(UALFD_ERR_TRAILING_BYTES) },
            BlobError::MalformedHeader => of(UALFD_ERR_MALFORMED_HEADER),
            BlobError::InvalidField(field) => field.into(),
            BlobError::ChecksumMismatch { stored, computed } => {
                ualfd_error_t { found: computed.into(), expected: stored.into(), ..of(UALFD_ERR_CHECKSUM_MISMATCH) }
            }
            BlobError::ShapeMismatch { dim, expected, found } => ualfd_error_t {
                index: dim_index(dim),
                found: found.into(),
                expected: expected.into(),
                ..of(UALFD_ERR_SHAPE_MISMATCH)
            },
            BlobError::NonFiniteWeight { index } => {
                ualfd_error_t { index: narrow(index), ..of(UALFD_ERR_NON_FINITE_WEIGHT) }
            }
            _ => of(UALFD_ERR_BLOB_OTHER),
        }
    }
}

impl From<mdn_core::ensemble::EnsembleError> for ualfd_error_t {
    /// The blob error, with the member it is in.
    fn from(e: mdn_core::ensemble::EnsembleError) -> Self {
        let member = e.member.map_or(0, |m| narrow(m).saturating_add(1));
        ualfd_error_t { member, ..e.error.into() }
    }
}

impl From<mdn_core::signed::SignedError> for ualfd_error_t {
    /// The container's shape errors as the blob's (`BAD_MAGIC`: not `MDNS`;
    /// `UNSUPPORTED_VERSION`, `TRUNCATED`, `TRAILING_BYTES`), the rest as
    /// the signed statuses 60–69.
    fn from(e: mdn_core::signed::SignedError) -> Self {
        use mdn_core::signed::SignedError as S;
        use ualfd_status_t::*;
        let of = ualfd_error_t::of;
        let id = |k: [u8; 8]| i64::from_le_bytes(k);
        match e {
            S::BadMagic => of(UALFD_ERR_BAD_MAGIC),
            S::UnsupportedVersion { found } => {
                ualfd_error_t { found: found.into(), ..of(UALFD_ERR_UNSUPPORTED_VERSION) }
            }
            S::Truncated { needed, found } => {
                ualfd_error_t { found: wide(found), expected: wide(needed), ..of(UALFD_ERR_TRUNCATED) }
            }
            S::TrailingBytes { extra } => ualfd_error_t { found: wide(extra), ..of(UALFD_ERR_TRAILING_BYTES) },
            S::BadSignature => of(UALFD_ERR_BAD_SIGNATURE),
            S::WrongKey { found, expected } => {
                ualfd_error_t { found: id(found), expected: id(expected), ..of(UALFD_ERR_WRONG_KEY) }
            }
            S::RolledBack { version, minimum } => {
                ualfd_error_t { found: version.into(), expected: minimum.into(), ..of(UALFD_ERR_ROLLED_BACK) }
            }
            S::InvalidPublicKey => of(UALFD_ERR_INVALID_PUBLIC_KEY),
            S::ReservedNotZero { found } => ualfd_error_t { found: found.into(), ..of(UALFD_ERR_SIGNED_OTHER) },
            _ => of(UALFD_ERR_SIGNED_OTHER),
        }
    }
}

impl From<mdn_core::Error> for ualfd_error_t {
    fn from(e: mdn_core::Error) -> Self {
        use ualfd_status_t::*;
        match e {
            mdn_core::Error::NonFiniteInput { index } => {
                ualfd_error_t { index: narrow(index), ..ualfd_error_t::of(UALFD_ERR_NON_FINITE_INPUT) }
            }
            mdn_core::Error::NonFiniteOutput => ualfd_error_t::of(UALFD_ERR_NON_FINITE_OUTPUT),
            _ => ualfd_error_t::of(UALFD_ERR_EVALUATION_OTHER),
        }
    }
}

impl From<ualfd_controller::InferenceErrorKind> for ualfd_status_t {
    /// The evaluator's non-finite input and output as their own statuses;
    /// any other kind (a shape error, another evaluator error) as
    /// `UALFD_ERR_EVALUATION_OTHER`.
    fn from(kind: ualfd_controller::InferenceErrorKind) -> Self {
        use ualfd_controller::InferenceErrorKind as K;
        match kind {
            K::NonFiniteInput => ualfd_status_t::UALFD_ERR_NON_FINITE_INPUT,
            K::NonFiniteOutput => ualfd_status_t::UALFD_ERR_NON_FINITE_OUTPUT,
            _ => ualfd_status_t::UALFD_ERR_EVALUATION_OTHER,
        }
    }
}

impl From<ualfd_status_t> for ualfd_error_t {
    fn from(status: ualfd_status_t) -> Self {
        ualfd_error_t::of(status)
    }
}

/// Every status with its name and meaning, in code order (the docs' table
/// and `ualfd_status_name` come from here).
pub const STATUS_TABLE: [(ualfd_status_t, &core::ffi::CStr); 39] = {
    use ualfd_status_t::*;
    [
        (UALFD_OK, c"UALFD_OK: success"),
        (UALFD_ERR_NULL_POINTER, c"UALFD_ERR_NULL_POINTER: a required pointer is NULL"),
        (UALFD_ERR_MISALIGNED, c"UALFD_ERR_MISALIGNED: a pointer is not aligned for its type"),
        (UALFD_ERR_NOT_READY, c"UALFD_ERR_NOT_READY: the storage holds no loaded network or initialised controller"),
        (UALFD_ERR_INVALID_ARGUMENT, c"UALFD_ERR_INVALID_ARGUMENT: an argument is out of its documented range"),
        (UALFD_ERR_BAD_MAGIC, c"UALFD_ERR_BAD_MAGIC: not a blob of the kind expected (bad magic)"),
        (UALFD_ERR_UNSUPPORTED_VERSION, c"UALFD_ERR_UNSUPPORTED_VERSION: blob format version not read by this build"),
        (UALFD_ERR_TRUNCATED, c"UALFD_ERR_TRUNCATED: the blob ends before its header or payload"),
        (UALFD_ERR_TRAILING_BYTES, c"UALFD_ERR_TRAILING_BYTES: bytes follow the blob's checksum"),
        (UALFD_ERR_MALFORMED_HEADER, c"UALFD_ERR_MALFORMED_HEADER: the blob header could not be decoded"),
        (UALFD_ERR_CHECKSUM_MISMATCH, c"UALFD_ERR_CHECKSUM_MISMATCH: the blob's CRC-32 does not match"),
        (UALFD_ERR_SHAPE_MISMATCH, c"UALFD_ERR_SHAPE_MISMATCH: the blob's network has other sizes"),
        (UALFD_ERR_NON_FINITE_WEIGHT, c"UALFD_ERR_NON_FINITE_WEIGHT: a payload value is NaN or infinite"),
        (UALFD_ERR_FIELD_ACTIVATION, c"UALFD_ERR_FIELD_ACTIVATION: unknown activation code"),
        (UALFD_ERR_FIELD_SIGMA_MAX, c"UALFD_ERR_FIELD_SIGMA_MAX: sigma_max is not finite and > 0"),
        (UALFD_ERR_FIELD_SAFE_THRESHOLD, c"UALFD_ERR_FIELD_SAFE_THRESHOLD: the safe-mode threshold is not finite"),
        (UALFD_ERR_FIELD_MODEL_KIND, c"UALFD_ERR_FIELD_MODEL_KIND: unknown model kind code"),
        (UALFD_ERR_FIELD_NOTE, c"UALFD_ERR_FIELD_NOTE: the note is longer than 32 bytes"),
        (UALFD_ERR_FIELD_DIMENSIONS, c"UALFD_ERR_FIELD_DIMENSIONS: a dimension is 0 or above 4096"),
        (UALFD_ERR_FIELD_NORM_STD, c"UALFD_ERR_FIELD_NORM_STD: a normalisation standard deviation is not > 0"),
        (UALFD_ERR_FIELD_FIXED_POINT, c"UALFD_ERR_FIELD_FIXED_POINT: a fixed-point value is out of its range"),
        (UALFD_ERR_FIELD_OVERFLOW, c"UALFD_ERR_FIELD_OVERFLOW: a fixed-point layer could overflow its accumulator"),
        (UALFD_ERR_FIELD_NEGATIVE, c"UALFD_ERR_FIELD_NEGATIVE: a novelty precision or offset is below 0"),
        (UALFD_ERR_FIELD_SIGNAL_KIND, c"UALFD_ERR_FIELD_SIGNAL_KIND: the novelty blob holds another signal"),
        (UALFD_ERR_FIELD_NOVELTY_SIZES, c"UALFD_ERR_FIELD_NOVELTY_SIZES: a novelty blob's sizes are above the limit"),
        (UALFD_ERR_FIELD_NOVELTY_WORD, c"UALFD_ERR_FIELD_NOVELTY_WORD: a novelty value is outside its field's type"),
        (UALFD_ERR_FIELD_ENSEMBLE_MEMBERS, c"UALFD_ERR_FIELD_ENSEMBLE_MEMBERS: an ensemble has 0 or too many members"),
        (UALFD_ERR_FIELD_DUPLICATE_MEMBER, c"UALFD_ERR_FIELD_DUPLICATE_MEMBER: two ensemble members are the same blob"),
        (UALFD_ERR_BLOB_OTHER, c"UALFD_ERR_BLOB_OTHER: the blob was rejected for another reason"),
        (UALFD_ERR_NON_FINITE_INPUT, c"UALFD_ERR_NON_FINITE_INPUT: an input element is NaN or infinite"),
        (UALFD_ERR_NON_FINITE_OUTPUT, c"UALFD_ERR_NON_FINITE_OUTPUT: the network produced a non-finite output"),
        (UALFD_ERR_EVALUATION_OTHER, c"UALFD_ERR_EVALUATION_OTHER: the evaluation failed for another reason"),
        (UALFD_ERR_NON_FINITE_SENSOR, c"UALFD_ERR_NON_FINITE_SENSOR: a sensor value is NaN or infinite"),
        (UALFD_ERR_SENSOR_OUT_OF_RANGE, c"UALFD_ERR_SENSOR_OUT_OF_RANGE: a sensor value is out of its physical range"),
        (UALFD_ERR_BAD_SIGNATURE, c"UALFD_ERR_BAD_SIGNATURE: the signed blob's signature does not verify"),
        (UALFD_ERR_WRONG_KEY, c"UALFD_ERR_WRONG_KEY: the blob is signed for another key"),
        (UALFD_ERR_ROLLED_BACK, c"UALFD_ERR_ROLLED_BACK: the blob's model version is below the minimum"),
        (UALFD_ERR_INVALID_PUBLIC_KEY, c"UALFD_ERR_INVALID_PUBLIC_KEY: the public key is no Ed25519 point"),
        (UALFD_ERR_SIGNED_OTHER, c"UALFD_ERR_SIGNED_OTHER: the signed container was rejected for another reason"),
    ]
};

/// The name and meaning of status `code` as a static NUL-terminated string,
/// e.g. `"UALFD_ERR_TRUNCATED: the blob ends before its header or payload"`;
/// `"unknown status"` for a code that is none.
#[no_mangle]
pub extern "C" fn ualfd_status_name(code: i32) -> *const c_char {
    STATUS_TABLE.iter().find(|(s, _)| *s as i32 == code).map_or(c"unknown status".as_ptr(), |(_, text)| text.as_ptr())
}

/// Writes `e` to `detail` if it is not NULL, and returns its status.
///
/// # Safety
/// `detail` is NULL or valid for writes of a `ualfd_error_t`.
pub unsafe fn report(detail: *mut ualfd_error_t, e: ualfd_error_t) -> ualfd_status_t {
    if detail.is_aligned() {
        // SAFETY: NULL or valid for writes (the caller's promise), aligned;
        // written whole, never read.
        if let Some(d) = unsafe { detail.as_mut() } {
            *d = e;
        }
    }
    e.status
}

/// The status of `r`, its detail written to `detail`.
///
/// # Safety
/// `detail` is NULL or valid for writes of a `ualfd_error_t`.
pub unsafe fn done(detail: *mut ualfd_error_t, r: Result<(), ualfd_error_t>) -> ualfd_status_t {
    // SAFETY: the caller's promise, passed on.
    unsafe { report(detail, r.err().unwrap_or(ualfd_error_t::OK)) }
}
