//! The novelty-signal blob: one signal (f32 or integer), with the hash of
//! the data it was fitted on, checked like the network blob.
//!
//! # Layout (novelty format version 1)
//!
//! ```text
//! +-------------------------+--------------------------+-----------+
//! | header (postcard)       | payload: u32 words, LE   | CRC-32 LE |
//! +-------------------------+--------------------------+-----------+
//! ```
//!
//! The header is the postcard encoding of, in order: magic `b"MDNV"` (4 raw
//! bytes), format version (`u16` varint, 1), the signal's kind (`u8`,
//! [`SignalKind`]), three sizes (`u32` varints: features and rows in use for
//! a coreset, `[IN, rows, 0]`; features, rank and components for a density,
//! `[H, R, C]`), the training data's hash (`u64` varint; the network blob's,
//! so that a signal can be matched with its network), note length (`u8`) and
//! the note (32 raw bytes, UTF-8, zero padded); from format version 2 on,
//! then the calibrated gate threshold on ln(score) (postcard `Option<f32>`:
//! a 0 byte for none, or a 1 byte and the f32's 4 bytes; finite). Version 1
//! blobs (no threshold) are still read.
//!
//! The payload is one 32-bit word per value, the parts' fields in
//! declaration order: f32 bit patterns for the f32 signals; for the integer
//! ones `i32` and `u32` as they are and `i16` sign-extended. A coreset
//! stores its rows in use only, so a blob loads into any capacity that holds
//! them. The last 4 bytes are the CRC-32 ([`crate::blob::checksum`]) of every
//! byte before them.

use crate::blob::{checked_payload, Note, NOTE_CAPACITY};
use crate::crc32::crc32;
use crate::error::{BlobError, Field};
use serde::{Deserialize, Serialize};

/// The four bytes every novelty blob starts with.
pub const NOVELTY_MAGIC: [u8; 4] = *b"MDNV";
/// The format version of novelty blobs this build writes (2: with the
/// calibrated threshold); version 1 is read too.
pub const NOVELTY_FORMAT_VERSION: u16 = 2;
/// The first format version, without a threshold (read, never written).
pub const NOVELTY_FORMAT_VERSION_1: u16 = 1;
/// Largest accepted size in a novelty header (rows, features, rank,
/// components).
pub const MAX_NOVELTY_SIZE: u32 = 65_536;
/// Upper bound of an encoded header, in bytes.
const MAX_HEADER_LEN: usize = 88;
const CRC_LEN: usize = 4;

/// Which signal a novelty blob holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
#[repr(u8)]
pub enum SignalKind {
    /// [`super::Coreset`].
    Coreset = 1,
    /// [`super::FeatureDensity`].
    FeatureDensity = 2,
    /// [`super::QCoreset`].
    QCoreset = 3,
    /// [`super::QFeatureDensity`].
    QFeatureDensity = 4,
}

impl SignalKind {
    /// The kind of code `c`, if one.
    pub const fn from_code(c: u8) -> Option<SignalKind> {
        match c {
            1 => Some(SignalKind::Coreset),
            2 => Some(SignalKind::FeatureDensity),
            3 => Some(SignalKind::QCoreset),
            4 => Some(SignalKind::QFeatureDensity),
            _ => None,
        }
    }
}

/// Everything in a novelty blob except the payload.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoveltyHeader {
    /// The signal.
    pub kind: SignalKind,
    /// Its sizes: `[IN, rows, 0]` for a coreset, `[H, R, C]` for a density.
    pub sizes: [u32; 3],
    /// Hash of the training data (the network blob's `data_hash`).
    pub data_hash: u64,
    /// Provenance note.
    pub note: Note,
    /// The gate's calibrated threshold on ln(score) (e.g. a percentile over
    /// held-out recordings), if one; finite.
    pub ln_threshold: Option<f32>,
}

#[derive(Serialize, Deserialize)]
pub(crate) struct Wire {
    magic: [u8; 4],
    version: u16,
    kind: u8,
    sizes: [u32; 3],
    data_hash: u64,
    note_len: u8,
    note: [u8; NOTE_CAPACITY],
}

impl NoveltyHeader {
    /// Payload words of a signal with this header; `None` for sizes out of
    /// range.
    pub fn payload_words(&self) -> Option<usize> {
        let [a, b, c] = self.sizes.map(|s| s as usize);
        if self.sizes.iter().any(|&s| s > MAX_NOVELTY_SIZE) {
            return None;
        }
        match self.kind {
            // mean, std (or offset, scale, shift), the rows in use.
            SignalKind::Coreset => a.checked_mul(b.checked_add(2)?),
            SignalKind::QCoreset => a.checked_mul(b.checked_add(3)?),
            // mean, basis, centres, precisions, offsets, residual.
            SignalKind::FeatureDensity | SignalKind::QFeatureDensity => {
                let rc = b.checked_mul(c)?;
                a.checked_mul(b.checked_add(1)?)?.checked_add(rc.checked_mul(2)?)?.checked_add(c)?.checked_add(1)
            }
        }
    }

    fn check(&self) -> Result<(), BlobError> {
        if let Some(value) = self.ln_threshold.filter(|t| !t.is_finite()) {
            return Err(Field::SafeThreshold { value }.into());
        }
        if usize::from(self.note.len) > NOTE_CAPACITY {
            return Err(Field::Note { len: self.note.len }.into());
        }
        self.payload_words().map(|_| ()).ok_or(Field::NoveltySizes { sizes: self.sizes, max: MAX_NOVELTY_SIZE }.into())
    }

    pub(crate) fn wire(&self) -> Wire {
        Wire {
            magic: NOVELTY_MAGIC,
            version: NOVELTY_FORMAT_VERSION,
            kind: self.kind as u8,
            sizes: self.sizes,
            data_hash: self.data_hash,
            note_len: self.note.len,
            note: self.note.bytes,
        }
    }
}

/// A validated novelty blob: header, length and checksum checked; the
/// values are checked by the signal that loads them. Borrows the bytes.
#[derive(Clone, Copy, Debug)]
pub struct NoveltyBlob<'a> {
    header: NoveltyHeader,
    version: u16,
    payload: &'a [u8],
}

impl<'a> NoveltyBlob<'a> {
    /// Validates `bytes` as a novelty blob: magic, header, version, kind,
    /// sizes, total length, CRC-32.
    ///
    /// # Errors
    /// The first failed check, as a [`BlobError`]. Never panics.
    pub fn parse(bytes: &'a [u8]) -> Result<NoveltyBlob<'a>, BlobError> {
        match bytes.get(..NOVELTY_MAGIC.len()) {
            Some(m) if m == NOVELTY_MAGIC => {}
            None if NOVELTY_MAGIC.starts_with(bytes) => {
                return Err(BlobError::Truncated { needed: NOVELTY_MAGIC.len(), found: bytes.len() })
            }
            _ => return Err(BlobError::BadMagic),
        }
        let (wire, rest) = match postcard::take_from_bytes::<Wire>(bytes) {
            Ok(v) => v,
            Err(postcard::Error::DeserializeUnexpectedEnd) => {
                return Err(BlobError::Truncated { needed: bytes.len().saturating_add(1), found: bytes.len() })
            }
            Err(_) => return Err(BlobError::MalformedHeader),
        };
        let (ln_threshold, rest) = match wire.version {
            NOVELTY_FORMAT_VERSION_1 => (None, rest),
            NOVELTY_FORMAT_VERSION => match postcard::take_from_bytes::<Option<f32>>(rest) {
                Ok(v) => v,
                Err(postcard::Error::DeserializeUnexpectedEnd) => {
                    return Err(BlobError::Truncated { needed: bytes.len().saturating_add(1), found: bytes.len() })
                }
                Err(_) => return Err(BlobError::MalformedHeader),
            },
            found => return Err(BlobError::UnsupportedVersion { found }),
        };
        let kind = SignalKind::from_code(wire.kind).ok_or(Field::SignalKind { code: wire.kind })?;
        let header = NoveltyHeader {
            kind,
            sizes: wire.sizes,
            data_hash: wire.data_hash,
            note: Note { len: wire.note_len, bytes: wire.note },
            ln_threshold,
        };
        header.check()?;
        let words = header.payload_words().ok_or(Field::NoveltySizes { sizes: header.sizes, max: MAX_NOVELTY_SIZE })?;
        let header_len = bytes.len().saturating_sub(rest.len());
        let payload = checked_payload(bytes, header_len, words.saturating_mul(4))?;
        Ok(NoveltyBlob { header, version: wire.version, payload })
    }

    /// The decoded header.
    pub fn header(&self) -> &NoveltyHeader {
        &self.header
    }

    /// The blob's format version (1 or 2).
    pub fn version(&self) -> u16 {
        self.version
    }

    /// The payload's words, in order.
    pub fn words(&self) -> impl Iterator<Item = u32> + 'a {
        self.payload.as_chunks::<4>().0.iter().map(|c| u32::from_le_bytes(*c))
    }
}

/// A version-1 header's wire form (tests write old blobs with it).
#[cfg(test)]
pub(crate) fn v1_wire(h: &NoveltyHeader) -> Wire {
    Wire { version: NOVELTY_FORMAT_VERSION_1, ..h.wire() }
}

/// Bytes of a novelty blob with this header.
///
/// # Errors
/// [`Field::NoveltySizes`] or [`Field::Note`] for a header out of range.
pub fn encoded_len(header: &NoveltyHeader) -> Result<usize, BlobError> {
    header.check()?;
    let words = header.payload_words().ok_or(Field::NoveltySizes { sizes: header.sizes, max: MAX_NOVELTY_SIZE })?;
    let mut buf = [0u8; MAX_HEADER_LEN];
    let head =
        postcard::to_slice(&(header.wire(), header.ln_threshold), &mut buf).map_err(|_| BlobError::MalformedHeader)?;
    Ok(head.len().saturating_add(words.saturating_mul(4)).saturating_add(CRC_LEN))
}

/// Encodes `header` and `words` (the payload) into `out`; returns the bytes
/// written.
///
/// # Errors
/// As [`encoded_len`]; [`BlobError::BufferTooSmall`] if `out` is shorter;
/// [`BlobError::Truncated`] / [`BlobError::TrailingBytes`] if `words` yields
/// fewer / more words than the header's sizes require.
pub fn write(header: &NoveltyHeader, words: impl IntoIterator<Item = u32>, out: &mut [u8]) -> Result<usize, BlobError> {
    let needed = encoded_len(header)?;
    let out = out.get_mut(..needed).ok_or(BlobError::BufferTooSmall { needed })?;
    let head =
        postcard::to_slice(&(header.wire(), header.ln_threshold), out).map_err(|_| BlobError::MalformedHeader)?.len();
    let too_small = BlobError::BufferTooSmall { needed };
    let (body, crc) = out.split_at_mut_checked(needed.saturating_sub(CRC_LEN)).ok_or(too_small)?;
    let payload = body.get_mut(head..).ok_or(too_small)?;
    let expected = payload.len() / 4;
    let mut chunks = payload.as_chunks_mut::<4>().0.iter_mut();
    let mut written = 0usize;
    for w in words {
        match chunks.next() {
            Some(c) => *c = w.to_le_bytes(),
            None => return Err(BlobError::TrailingBytes { extra: 4 }),
        }
        written = written.saturating_add(1);
    }
    if written != expected {
        return Err(BlobError::Truncated { needed: expected.saturating_mul(4), found: written.saturating_mul(4) });
    }
    let sum = crc32(body);
    for (d, s) in crc.iter_mut().zip(sum.to_le_bytes()) {
        *d = s;
    }
    Ok(needed)
}

/// The words of `blob`, after checking that it holds `kind` with `sizes`
/// (`None`: any value of that size).
pub(crate) fn words_of<'a>(
    blob: &NoveltyBlob<'a>,
    kind: SignalKind,
    sizes: [(crate::Dim, Option<u32>); 3],
) -> Result<impl Iterator<Item = u32> + 'a, BlobError> {
    if blob.header.kind != kind {
        return Err(Field::SignalKind { code: blob.header.kind as u8 }.into());
    }
    for ((dim, want), &found) in sizes.iter().zip(&blob.header.sizes) {
        if let Some(expected) = *want {
            if expected != found {
                return Err(BlobError::ShapeMismatch { dim: *dim, expected, found });
            }
        }
    }
    Ok(blob.words())
}

/// Reads the next word from `w` (position `*i`) as an `i16` stored
/// sign-extended.
pub(crate) fn next_i16(w: &mut impl Iterator<Item = u32>, i: &mut usize) -> Result<i16, BlobError> {
    let word = next(w, i)?;
    i16::try_from(word as i32).map_err(|_| Field::NoveltyWord { index: i.saturating_sub(1), word }.into())
}

/// Reads the next word from `w`, counting its position in `*i`.
pub(crate) fn next(w: &mut impl Iterator<Item = u32>, i: &mut usize) -> Result<u32, BlobError> {
    let word = w.next().ok_or(BlobError::MalformedHeader)?;
    *i = i.saturating_add(1);
    Ok(word)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A note may fill its capacity, not one byte more.
    #[test]
    fn a_full_note_is_valid_and_a_longer_one_is_not() {
        let mut h = NoveltyHeader {
            kind: SignalKind::Coreset,
            sizes: [7, 16, 0],
            data_hash: 1,
            note: Note::new(&"n".repeat(NOTE_CAPACITY)),
            ln_threshold: None,
        };
        assert_eq!(usize::from(h.note.len), NOTE_CAPACITY);
        assert!(encoded_len(&h).is_ok());
        h.note.len = NOTE_CAPACITY as u8 + 1;
        assert_eq!(encoded_len(&h), Err(Field::Note { len: NOTE_CAPACITY as u8 + 1 }.into()));
    }

    /// Every size may be [`MAX_NOVELTY_SIZE`], not one more.
    #[test]
    fn sizes_up_to_the_maximum_are_valid() {
        let m = MAX_NOVELTY_SIZE;
        let h = |sizes| NoveltyHeader {
            kind: SignalKind::Coreset,
            sizes,
            data_hash: 0,
            note: Note::new(""),
            ln_threshold: None,
        };
        assert_eq!(h([m, 1, 0]).payload_words(), Some(m as usize * 3));
        assert_eq!(h([1, m, 0]).payload_words(), Some(m as usize + 2));
        for sizes in [[m + 1, 1, 0], [1, m + 1, 0], [1, 1, m + 1], [u32::MAX; 3]] {
            assert_eq!(h(sizes).payload_words(), None, "{sizes:?}");
        }
    }

    /// Bytes shorter than the magic: truncated if they begin it, else not a novelty blob.
    #[test]
    fn a_short_start_is_truncated_or_bad_magic() {
        assert_eq!(NoveltyBlob::parse(&NOVELTY_MAGIC[..2]).unwrap_err(), BlobError::Truncated { needed: 4, found: 2 });
        assert_eq!(NoveltyBlob::parse(b"").unwrap_err(), BlobError::Truncated { needed: 4, found: 0 });
        assert_eq!(NoveltyBlob::parse(b"MDX").unwrap_err(), BlobError::BadMagic);
        assert_eq!(NoveltyBlob::parse(b"MDNX").unwrap_err(), BlobError::BadMagic);
    }
}
