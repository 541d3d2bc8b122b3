//! The weight-blob format: one definition, written by the trainer and read by
//! the firmware.
//!
//! # Layout (format version 1)
//!
//! ```text
//! +-------------------------+----------------------------+-----------+
//! | header (postcard)       | payload: f32 little-endian | CRC-32 LE |
//! +-------------------------+----------------------------+-----------+
//! ```
//!
//! The header is the postcard encoding of, in order: magic `b"MDNB"` (4
//! raw bytes), format version (`u16` varint), the dimensions input, hidden1,
//! hidden2, K, D (`u32` varints), activation code (`u8`, 0 = tanh), σ_max
//! (`f32`), the optional calibrated safe-mode threshold (`Option<f32>`, in
//! ln(explained variance) units), model kind (`u8`, see [`ModelKind`]), seed
//! (`u64` varint), training-data hash (`u64` varint), note length (`u8`) and
//! the note (32 raw bytes, UTF-8, zero padded).
//!
//! The payload is [`Dims::payload_len`] `f32` values, the [`Section`]s in
//! order: first the normalisation statistics, then each layer's weights
//! followed by its biases. Each layer's weights are in the tiled layout of
//! [`crate::layout`], exactly as the evaluator holds them in memory; use
//! [`crate::layout::tiled_index`] to find weight (input `j`, output `i`).
//! In the mean and variance heads, output `k·D + d` belongs to component `k`,
//! dimension `d`.
//!
//! The last 4 bytes are the CRC-32 ([`checksum`]) of every byte before
//! them, header included, so any single flipped bit or truncation is rejected.

use crate::{crc32::crc32, BlobError, Dim, Field};
use serde::{Deserialize, Serialize};

/// The four bytes every blob starts with.
pub const MAGIC: [u8; 4] = *b"MDNB";
/// The format version of f32 blobs.
pub const FORMAT_VERSION: u16 = 1;
/// The format version of fixed-point blobs ([`crate::fixed::blob`]).
pub const FIXED_FORMAT_VERSION: u16 = 2;
/// Largest accepted size of any one dimension.
pub const MAX_DIM: u32 = 4096;
/// Capacity of the free-form note, in bytes.
pub const NOTE_CAPACITY: usize = 32;
/// Upper bound of an encoded header, in bytes.
pub(crate) const MAX_HEADER_LEN: usize = 128;
const CRC_LEN: usize = 4;

/// Number of payload sections of an f32 blob.
pub(crate) const SECTION_COUNT: usize = 14;

/// A payload section of an f32 blob (format version 1), in storage order:
/// `Section::ALL[i]` is stored `i`-th. Lengths follow from the header's
/// [`Dims`] ([`Dims::section_len`]); `[n]` below is a length.
///
/// The set is fixed by the format version (another section would be a new
/// version), so the enum is exhaustive.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Section {
    /// `[input]` z-score mean of each raw feature.
    InputMean,
    /// `[input]` z-score std of each raw feature (> 0; the trainer adds 1e-8).
    InputStd,
    /// `[D]` mean used to de-normalise outputs (0 if not normalised).
    OutputMean,
    /// `[D]` std used to de-normalise outputs (> 0; 1 if not normalised).
    OutputStd,
    /// `input × hidden1` weights of the first dense layer, tiled.
    W1,
    /// `[hidden1]` biases of the first dense layer.
    B1,
    /// `hidden1 × hidden2` weights of the second dense layer, tiled.
    W2,
    /// `[hidden2]` biases of the second dense layer.
    B2,
    /// `hidden2 × K` weights of the mixture-logit head, tiled.
    LogitW,
    /// `[K]` biases of the mixture-logit head.
    LogitB,
    /// `hidden2 × K·D` weights of the mean head, tiled (output `k·D + d`).
    MeanW,
    /// `[K·D]` biases of the mean head.
    MeanB,
    /// `hidden2 × K·D` weights of the raw-variance head, tiled
    /// (Σ = σ_max · sigmoid(raw)).
    VarW,
    /// `[K·D]` biases of the raw-variance head.
    VarB,
}

impl Section {
    /// Every section, in storage order.
    pub const ALL: [Section; SECTION_COUNT] = [
        Section::InputMean,
        Section::InputStd,
        Section::OutputMean,
        Section::OutputStd,
        Section::W1,
        Section::B1,
        Section::W2,
        Section::B2,
        Section::LogitW,
        Section::LogitB,
        Section::MeanW,
        Section::MeanB,
        Section::VarW,
        Section::VarB,
    ];

    /// The section's name (`input_mean`, …, `var_b`), as in the JSON export.
    pub const fn name(self) -> &'static str {
        match self {
            Section::InputMean => "input_mean",
            Section::InputStd => "input_std",
            Section::OutputMean => "output_mean",
            Section::OutputStd => "output_std",
            Section::W1 => "w1",
            Section::B1 => "b1",
            Section::W2 => "w2",
            Section::B2 => "b2",
            Section::LogitW => "logit_w",
            Section::LogitB => "logit_b",
            Section::MeanW => "mean_w",
            Section::MeanB => "mean_b",
            Section::VarW => "var_w",
            Section::VarB => "var_b",
        }
    }
}

impl core::fmt::Display for Section {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// The network's sizes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Dims {
    /// Input features.
    pub input: u32,
    /// First hidden layer width.
    pub hidden1: u32,
    /// Second hidden layer width.
    pub hidden2: u32,
    /// Mixture components K.
    pub mixtures: u32,
    /// Output dimension D.
    pub outputs: u32,
}

impl Dims {
    /// The sizes of a network type, for its `DIMS` constant.
    pub(crate) const fn of(input: usize, hidden1: usize, hidden2: usize, mixtures: usize, outputs: usize) -> Dims {
        Dims {
            input: input as u32,
            hidden1: hidden1 as u32,
            hidden2: hidden2 as u32,
            mixtures: mixtures as u32,
            outputs: outputs as u32,
        }
    }

    /// `Ok` if every size equals `expected`'s, else the first that differs,
    /// as [`BlobError::ShapeMismatch`] (what `load_into` reports).
    pub(crate) fn expect(&self, expected: &Dims) -> Result<(), BlobError> {
        let pairs = [
            (Dim::Input, expected.input, self.input),
            (Dim::Hidden1, expected.hidden1, self.hidden1),
            (Dim::Hidden2, expected.hidden2, self.hidden2),
            (Dim::Mixtures, expected.mixtures, self.mixtures),
            (Dim::Outputs, expected.outputs, self.outputs),
        ];
        match pairs.into_iter().find(|&(_, e, f)| e != f) {
            Some((dim, expected, found)) => Err(BlobError::ShapeMismatch { dim, expected, found }),
            None => Ok(()),
        }
    }

    /// [`Field::Dimensions`] of these sizes, the error for sizes the format
    /// cannot hold.
    pub(crate) fn invalid(&self) -> BlobError {
        BlobError::InvalidField(Field::Dimensions(*self))
    }

    /// Length of `section` in `f32` values; `None` if a dimension is 0 or
    /// above [`MAX_DIM`].
    pub fn section_len(&self, section: Section) -> Option<usize> {
        self.section_lens()?.get(section as usize).copied()
    }

    /// Length of each payload section (in `f32` values), in [`Section::ALL`]
    /// order. `None` if a dimension is 0 or above [`MAX_DIM`].
    pub(crate) fn section_lens(&self) -> Option<[usize; SECTION_COUNT]> {
        let all = [self.input, self.hidden1, self.hidden2, self.mixtures, self.outputs];
        if all.iter().any(|&d| d == 0 || d > MAX_DIM) {
            return None;
        }
        // Each dimension is at most 4096, so every product below fits in u64
        // and, being at most 2^36, in usize on 64-bit hosts; checked_mul keeps
        // 32-bit targets honest.
        let [i, h1, h2, k, d] = all.map(|v| v as usize);
        let m = |a: usize, b: usize| a.checked_mul(b);
        Some([
            i,
            i,
            d,
            d,
            m(h1, i)?,
            h1,
            m(h2, h1)?,
            h2,
            m(k, h2)?,
            k,
            m(m(k, d)?, h2)?,
            m(k, d)?,
            m(m(k, d)?, h2)?,
            m(k, d)?,
        ])
    }

    /// Total number of `f32` values in the payload.
    pub fn payload_len(&self) -> Option<usize> {
        self.section_lens()?.iter().try_fold(0usize, |a, &b| a.checked_add(b))
    }

    /// Number of trainable parameters (payload minus normalisation statistics).
    pub fn parameters(&self) -> Option<usize> {
        let s = self.section_lens()?;
        s.get(Section::W1 as usize..)?.iter().try_fold(0usize, |a, &b| a.checked_add(b))
    }
}

/// Hidden-layer activation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Activation {
    /// `tanh`, the paper's choice.
    Tanh,
}

/// What the network was trained as; recorded for tools, not used by the
/// evaluator. `repr(u8)` with the header's codes as discriminants, so that a
/// zero byte is `Untrained` (all-zero bytes are a valid network).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
#[repr(u8)]
pub enum ModelKind {
    /// Random or hand-set weights (tests, golden vectors).
    Untrained = 0,
    /// Mixture density network, K ≥ 1.
    Mdn = 1,
    /// Density network: an MDN with K = 1.
    DensityNet = 2,
    /// Squared-loss regression network stored as K = 1 whose variance head
    /// is meaningless (its weights are zero).
    RegNet = 3,
    /// A density network trained with dropout for MC-dropout prediction
    /// (Kendall & Gal). `mdn-core` evaluates its deterministic pass; the
    /// trainer's `predict` samples dropout masks.
    McDropout = 4,
}

impl ModelKind {
    /// The kind's name in the tools' output: `untrained`, `mdn`, `density`,
    /// `regnet`, `mc-dropout`.
    ///
    /// ```
    /// assert_eq!(mdn_core::blob::ModelKind::McDropout.name(), "mc-dropout");
    /// ```
    pub const fn name(self) -> &'static str {
        match self {
            ModelKind::Untrained => "untrained",
            ModelKind::Mdn => "mdn",
            ModelKind::DensityNet => "density",
            ModelKind::RegNet => "regnet",
            ModelKind::McDropout => "mc-dropout",
        }
    }

    /// The kind's code in the blob header: 0 untrained, 1 MDN, 2 density
    /// network, 3 RegNet, 4 MC dropout.
    pub fn code(self) -> u8 {
        match self {
            ModelKind::Untrained => 0,
            ModelKind::Mdn => 1,
            ModelKind::DensityNet => 2,
            ModelKind::RegNet => 3,
            ModelKind::McDropout => 4,
        }
    }

    fn from_code(c: u8) -> Option<Self> {
        Some(match c {
            0 => ModelKind::Untrained,
            1 => ModelKind::Mdn,
            2 => ModelKind::DensityNet,
            3 => ModelKind::RegNet,
            4 => ModelKind::McDropout,
            _ => return None,
        })
    }
}

/// A short free-form UTF-8 note (at most [`NOTE_CAPACITY`] bytes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Note {
    /// Used bytes (≤ [`NOTE_CAPACITY`]).
    pub len: u8,
    /// UTF-8 text, zero padded.
    pub bytes: [u8; NOTE_CAPACITY],
}

impl Note {
    /// The empty note.
    pub const EMPTY: Note = Note { len: 0, bytes: [0; NOTE_CAPACITY] };

    /// The note holding `text`, cut to the last character boundary that fits.
    pub fn new(text: &str) -> Note {
        let mut end = text.len().min(NOTE_CAPACITY);
        while !text.is_char_boundary(end) {
            end = end.saturating_sub(1);
        }
        let mut bytes = [0; NOTE_CAPACITY];
        for (d, s) in bytes.iter_mut().zip(text.as_bytes().iter().take(end)) {
            *d = *s;
        }
        Note { len: end as u8, bytes }
    }

    /// The note's text (empty if the bytes are not valid UTF-8).
    pub fn as_str(&self) -> &str {
        self.bytes.get(..usize::from(self.len)).and_then(|b| core::str::from_utf8(b).ok()).unwrap_or("")
    }
}

/// Free-form provenance of a blob.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Metadata {
    /// What the network was trained as.
    pub kind: ModelKind,
    /// Seed of the run that produced it.
    pub seed: u64,
    /// Hash of the training data (the trainer uses FNV-1a 64 of the CSV bytes).
    pub data_hash: u64,
    /// Free text, e.g. the command that produced it.
    pub note: Note,
}

impl Metadata {
    /// Metadata of an untrained network.
    pub const UNTRAINED: Metadata = Metadata { kind: ModelKind::Untrained, seed: 0, data_hash: 0, note: Note::EMPTY };
}

/// Everything in a blob except the payload.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Header {
    /// Sizes.
    pub dims: Dims,
    /// Hidden activation.
    pub activation: Activation,
    /// Largest component variance in normalised units (paper eq. 3), > 0.
    pub sigma_max: f32,
    /// Calibrated safe-mode threshold on ln(explained variance), if any.
    pub safe_threshold: Option<f32>,
    /// Provenance.
    pub meta: Metadata,
}

#[derive(Serialize, Deserialize)]
struct WireHeader {
    magic: [u8; 4],
    version: u16,
    dims: Dims,
    activation: u8,
    sigma_max: f32,
    safe_threshold: Option<f32>,
    kind: u8,
    seed: u64,
    data_hash: u64,
    note_len: u8,
    note: [u8; NOTE_CAPACITY],
}

impl Header {
    fn validate(&self) -> Result<(), BlobError> {
        if self.dims.section_lens().is_none() {
            return Err(self.dims.invalid());
        }
        if !(self.sigma_max.is_finite() && self.sigma_max > 0.0) {
            return Err(Field::SigmaMax { value: self.sigma_max }.into());
        }
        if let Some(t) = self.safe_threshold.filter(|t| !t.is_finite()) {
            return Err(Field::SafeThreshold { value: t }.into());
        }
        if usize::from(self.meta.note.len) > NOTE_CAPACITY {
            return Err(Field::Note { len: self.meta.note.len }.into());
        }
        Ok(())
    }

    fn to_wire(self, version: u16) -> WireHeader {
        WireHeader {
            magic: MAGIC,
            version,
            dims: self.dims,
            activation: 0,
            sigma_max: self.sigma_max,
            safe_threshold: self.safe_threshold,
            kind: self.meta.kind.code(),
            seed: self.meta.seed,
            data_hash: self.meta.data_hash,
            note_len: self.meta.note.len,
            note: self.meta.note.bytes,
        }
    }

    fn from_wire(w: WireHeader) -> Result<Header, BlobError> {
        if w.activation != 0 {
            return Err(Field::Activation { code: w.activation }.into());
        }
        let kind = ModelKind::from_code(w.kind).ok_or(Field::ModelKind { code: w.kind })?;
        let h = Header {
            dims: w.dims,
            activation: Activation::Tanh,
            sigma_max: w.sigma_max,
            safe_threshold: w.safe_threshold,
            meta: Metadata {
                kind,
                seed: w.seed,
                data_hash: w.data_hash,
                note: Note { len: w.note_len, bytes: w.note },
            },
        };
        h.validate()?;
        Ok(h)
    }
}

/// Checks the framing shared by every format version — magic, header,
/// `version`, header fields, total length (`payload_bytes` of the decoded
/// dimensions), CRC-32 — and returns the header and the payload bytes.
pub(crate) fn parse_frame(
    bytes: &[u8],
    version: u16,
    payload_bytes: impl Fn(&Dims) -> Option<usize>,
) -> Result<(Header, &[u8]), BlobError> {
    match bytes.get(..MAGIC.len()) {
        Some(m) if m == MAGIC => {}
        Some(_) => return Err(BlobError::BadMagic),
        None if MAGIC.starts_with(bytes) => {
            return Err(BlobError::Truncated { needed: MAGIC.len(), found: bytes.len() })
        }
        None => return Err(BlobError::BadMagic),
    }
    let (wire, rest) = match postcard::take_from_bytes::<WireHeader>(bytes) {
        Ok(v) => v,
        Err(postcard::Error::DeserializeUnexpectedEnd) => {
            return Err(BlobError::Truncated { needed: bytes.len().saturating_add(1), found: bytes.len() })
        }
        Err(_) => return Err(BlobError::MalformedHeader),
    };
    if wire.version != version {
        return Err(BlobError::UnsupportedVersion { found: wire.version });
    }
    let header = Header::from_wire(wire)?;
    let header_len = bytes.len().saturating_sub(rest.len());
    let payload_len = payload_bytes(&header.dims).ok_or(header.dims.invalid())?;
    let payload = checked_payload(bytes, header_len, payload_len)?;
    Ok((header, payload))
}

/// The payload of `bytes` (a header of `header_len` bytes, a payload of
/// `payload_len`, the CRC-32), after the checks every blob format shares:
/// total length (truncated / trailing bytes) and checksum.
pub(crate) fn checked_payload(bytes: &[u8], header_len: usize, payload_len: usize) -> Result<&[u8], BlobError> {
    let needed = header_len.saturating_add(payload_len).saturating_add(CRC_LEN);
    if bytes.len() < needed {
        return Err(BlobError::Truncated { needed, found: bytes.len() });
    }
    if bytes.len() > needed {
        return Err(BlobError::TrailingBytes { extra: bytes.len().saturating_sub(needed) });
    }
    let (body, crc_bytes) = bytes.split_at_checked(needed.saturating_sub(CRC_LEN)).ok_or(BlobError::MalformedHeader)?;
    // (`crc_bytes` is exactly CRC_LEN long by the split above.)
    let stored = u32::from_le_bytes(crc_bytes.try_into().map_err(|_| BlobError::MalformedHeader)?);
    let computed = crc32(body);
    if stored != computed {
        return Err(BlobError::ChecksumMismatch { stored, computed });
    }
    body.get(header_len..).ok_or(BlobError::MalformedHeader)
}

/// Bytes of a blob with this header, format `version` and payload size.
pub(crate) fn frame_len(header: &Header, version: u16, payload_bytes: usize) -> Result<usize, BlobError> {
    let mut buf = [0u8; MAX_HEADER_LEN];
    let head = postcard::to_slice(&header.to_wire(version), &mut buf).map_err(|_| BlobError::MalformedHeader)?;
    payload_bytes.checked_add(head.len()).and_then(|n| n.checked_add(CRC_LEN)).ok_or(header.dims.invalid())
}

/// Writes header, a payload of `payload_bytes` bytes filled by `fill`, and
/// the CRC into `out`; returns the bytes written.
pub(crate) fn write_frame(
    header: &Header,
    version: u16,
    payload_bytes: usize,
    out: &mut [u8],
    fill: impl FnOnce(&mut [u8]) -> Result<(), BlobError>,
) -> Result<usize, BlobError> {
    header.validate()?;
    let needed = frame_len(header, version, payload_bytes)?;
    let out = out.get_mut(..needed).ok_or(BlobError::BufferTooSmall { needed })?;
    let head_len = postcard::to_slice(&header.to_wire(version), out).map_err(|_| BlobError::MalformedHeader)?.len();
    let too_small = BlobError::BufferTooSmall { needed };
    let (_, rest) = out.split_at_mut_checked(head_len).ok_or(too_small)?;
    let payload_end = rest.len().saturating_sub(CRC_LEN);
    let (payload, _) = rest.split_at_mut_checked(payload_end).ok_or(too_small)?;
    fill(payload)?;
    let (body, crc) = out.split_at_mut_checked(needed.saturating_sub(CRC_LEN)).ok_or(too_small)?;
    for (d, s) in crc.iter_mut().zip(crc32(body).to_le_bytes()) {
        *d = s;
    }
    Ok(needed)
}

/// A validated blob: header decoded, length, checksum and every payload value
/// checked. Borrows the bytes (zero copy), so it works over flash.
#[derive(Clone, Copy, Debug)]
pub struct Blob<'a> {
    header: Header,
    payload: &'a [u8],
}

impl<'a> Blob<'a> {
    /// Validates `bytes` as a blob.
    ///
    /// Checks, in order: magic, header decoding, version, header fields, total
    /// length (truncated / trailing bytes), CRC-32, and that every payload
    /// value is finite and every normalisation std is > 0.
    ///
    /// ```
    /// use mdn_core::blob::Section;
    /// use mdn_core::{Blob, BlobError, Network};
    ///
    /// let net = Network::<2, 4, 4, 2, 1>::zeroed();
    /// let mut bytes = vec![0u8; net.blob_len()?];
    /// net.write_blob(&mut bytes)?;
    ///
    /// let blob = Blob::parse(&bytes)?;
    /// assert_eq!(blob.header().dims, Network::<2, 4, 4, 2, 1>::DIMS);
    /// assert_eq!(blob.section(Section::InputStd).collect::<Vec<_>>(), [1.0, 1.0]);
    /// // A truncated blob is a typed error.
    /// let short = &bytes[..bytes.len() - 1];
    /// assert!(matches!(Blob::parse(short), Err(BlobError::Truncated { .. })));
    /// # Ok::<(), BlobError>(())
    /// ```
    ///
    /// # Errors
    /// The first failed check, as a [`BlobError`]. Never panics.
    pub fn parse(bytes: &'a [u8]) -> Result<Blob<'a>, BlobError> {
        let (header, payload) = parse_frame(bytes, FORMAT_VERSION, f32_payload_bytes)?;
        let blob = Blob { header, payload };
        if let Some(index) = blob.values().position(|v| !v.is_finite()) {
            return Err(BlobError::NonFiniteWeight { index });
        }
        for section in [Section::InputStd, Section::OutputStd] {
            if let Some((index, value)) = blob.section(section).enumerate().find(|&(_, s)| s <= 0.0) {
                return Err(Field::NormStd { section, index, value }.into());
            }
        }
        Ok(blob)
    }

    /// The decoded header.
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// Every payload value, the [`Section`]s in order.
    pub fn values(&self) -> impl Iterator<Item = f32> + 'a {
        self.payload.as_chunks::<4>().0.iter().map(|c| f32::from_le_bytes(*c))
    }

    /// The values of one section, [`Dims::section_len`] of them.
    pub fn section(&self, section: Section) -> impl Iterator<Item = f32> + 'a {
        let lens = self.header.dims.section_lens().unwrap_or([0; SECTION_COUNT]);
        let index = section as usize;
        let start: usize = lens.iter().take(index).sum();
        let len = lens.get(index).copied().unwrap_or(0);
        self.values().skip(start).take(len)
    }
}

/// The CRC-32 a blob stores in its last four bytes (little-endian), computed
/// over every byte before them: for a blob `b`, `checksum(&b[..b.len() - 4])`.
/// Both blob formats use it.
///
/// It is CRC-32/IEEE 802.3 (reflected polynomial `0xEDB88320`, init and final
/// XOR `0xFFFFFFFF`), the checksum of zip, PNG and Ethernet: it detects every
/// single-bit flip and every burst up to 32 bits. Table-driven; the 1 KiB
/// table is computed at compile time.
///
/// ```
/// assert_eq!(mdn_core::blob::checksum(b"123456789"), 0xCBF4_3926);
/// ```
pub fn checksum(bytes: &[u8]) -> u32 {
    crc32(bytes)
}

/// Payload bytes of an f32 blob with these sizes.
fn f32_payload_bytes(dims: &Dims) -> Option<usize> {
    dims.payload_len()?.checked_mul(4)
}

/// Bytes needed to encode a blob with this header.
pub fn encoded_len(header: &Header) -> Result<usize, BlobError> {
    let payload = f32_payload_bytes(&header.dims).ok_or(header.dims.invalid())?;
    frame_len(header, FORMAT_VERSION, payload)
}

/// Encodes `header` and `values` (the payload, the [`Section`]s in order) into
/// `out`, returning the number of bytes written.
///
/// # Errors
/// [`BlobError::InvalidField`] for an out-of-range header field,
/// [`BlobError::BufferTooSmall`] if `out` is shorter than [`encoded_len`],
/// [`BlobError::NonFiniteWeight`] for a NaN/∞ value, and
/// [`BlobError::Truncated`] / [`BlobError::TrailingBytes`] if `values`
/// yields fewer / more values than the dimensions require.
pub fn write(header: &Header, values: impl IntoIterator<Item = f32>, out: &mut [u8]) -> Result<usize, BlobError> {
    let payload = f32_payload_bytes(&header.dims).ok_or(header.dims.invalid())?;
    write_frame(header, FORMAT_VERSION, payload, out, |payload| {
        let expected = payload.len() / 4;
        let mut written = 0usize;
        let mut chunks = payload.as_chunks_mut::<4>().0.iter_mut();
        for v in values {
            if !v.is_finite() {
                return Err(BlobError::NonFiniteWeight { index: written });
            }
            match chunks.next() {
                Some(c) => *c = v.to_le_bytes(),
                None => return Err(BlobError::TrailingBytes { extra: 4 }),
            }
            written = written.saturating_add(1);
        }
        if written != expected {
            return Err(BlobError::Truncated { needed: expected.saturating_mul(4), found: written.saturating_mul(4) });
        }
        Ok(())
    })
}
