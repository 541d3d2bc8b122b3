//! The ensemble blob: M network blobs of one shape and one format (f32 or
//! fixed point) in one checked container, so that a deep ensemble ships,
//! loads and is validated as one file.
//!
//! # Layout (ensemble format version 1)
//!
//! ```text
//! +-------+---------+-------+------------------+-----------------+-----------+
//! | MDNE  | version | count | count × length   | count members   | CRC-32 LE |
//! | 4 B   | u16 LE  | u16 LE| u32 LE each      | (network blobs) | 4 B       |
//! +-------+---------+-------+------------------+-----------------+-----------+
//! ```
//!
//! Each member is a complete network blob (`MDNB`, format 1 or 2, with its
//! own CRC), `length` bytes long. The container's CRC-32
//! ([`crate::blob::checksum`]) covers every byte before it. [`EnsembleBlob::parse`]
//! accepts a container only if:
//!
//! * `count` is 1 to [`MAX_MEMBERS`] ([`Field::EnsembleMembers`]);
//! * the lengths add up to the bytes present, the CRC matches;
//! * every member passes its own full check ([`crate::Blob::parse`] or
//!   [`crate::fixed::QBlob::parse`]);
//! * every member has the first one's format version
//!   ([`BlobError::UnsupportedVersion`]) and sizes ([`BlobError::ShapeMismatch`]);
//! * no two members are the same bytes ([`Field::DuplicateMember`]): an
//!   ensemble of copies would report zero disagreement everywhere.
//!
//! An error names the member it is in ([`EnsembleError::member`]).
//!
//! ```
//! use mdn_core::ensemble::{self, EnsembleBlob};
//! use mdn_core::{Network, NetworkParts};
//! type Tiny = Network<2, 3, 3, 1, 1>;
//! let blobs: Vec<Vec<u8>> = (0..3)
//!     .map(|i| {
//!         let net = Tiny::from_parts(NetworkParts { mean_b: [[i as f32]], ..NetworkParts::zeroed() }).unwrap();
//!         let mut b = vec![0; net.blob_len().unwrap()];
//!         net.write_blob(&mut b).unwrap();
//!         b
//!     })
//!     .collect();
//! let members: Vec<&[u8]> = blobs.iter().map(|b| b.as_slice()).collect();
//! let mut bytes = vec![0; ensemble::encoded_len(&members)?];
//! ensemble::write(&members, &mut bytes)?;
//!
//! let blob = EnsembleBlob::parse(&bytes)?;
//! assert_eq!(blob.len(), 3);
//! let mut nets: [Tiny; 3] = core::array::from_fn(|_| Tiny::zeroed());
//! blob.load_into(&mut nets)?;
//! # Ok::<(), mdn_core::ensemble::EnsembleError>(())
//! ```

use crate::blob::{Dims, FIXED_FORMAT_VERSION, FORMAT_VERSION};
use crate::crc32::crc32;
use crate::error::{BlobError, Dim, Field};
use crate::fixed::{QBlob, QNetwork};
use crate::{Blob, Network};
use core::fmt;

/// The four bytes every ensemble blob starts with.
pub const ENSEMBLE_MAGIC: [u8; 4] = *b"MDNE";
/// The format version of ensemble blobs.
pub const ENSEMBLE_FORMAT_VERSION: u16 = 1;
/// The most members an ensemble blob holds.
pub const MAX_MEMBERS: usize = 16;
/// Magic, version and count.
const FIXED_HEADER_LEN: usize = 8;
const CRC_LEN: usize = 4;

/// Why an ensemble blob was rejected: the error, and the member it is in
/// (`None`: the container itself).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnsembleError {
    /// The member (0-based) whose blob failed, or `None` for the container.
    pub member: Option<usize>,
    /// What failed.
    pub error: BlobError,
}

impl EnsembleError {
    fn container(error: impl Into<BlobError>) -> EnsembleError {
        EnsembleError { member: None, error: error.into() }
    }
}

impl From<BlobError> for EnsembleError {
    fn from(error: BlobError) -> Self {
        EnsembleError::container(error)
    }
}

impl fmt::Display for EnsembleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.member {
            Some(m) => write!(f, "ensemble member {m}: {}", self.error),
            None => write!(f, "ensemble blob: {}", self.error),
        }
    }
}

impl core::error::Error for EnsembleError {}

/// A validated ensemble blob (see the module docs). Borrows the bytes
/// (zero copy), so it works over flash.
#[derive(Clone, Copy, Debug)]
pub struct EnsembleBlob<'a> {
    lengths: &'a [u8],
    members: &'a [u8],
    version: u16,
    dims: Dims,
}

/// The members' format and sizes, from one member blob.
fn member_shape(bytes: &[u8]) -> Result<(u16, Dims), BlobError> {
    match Blob::parse(bytes) {
        Ok(b) => Ok((FORMAT_VERSION, b.header().dims)),
        Err(BlobError::UnsupportedVersion { found: FIXED_FORMAT_VERSION }) => {
            Ok((FIXED_FORMAT_VERSION, QBlob::parse(bytes)?.header().dims))
        }
        Err(e) => Err(e),
    }
}

/// Checks a list of members: each member's blob, one format and one shape,
/// no duplicates; returns the format version and sizes. Its callers have
/// checked the count (1 to [`MAX_MEMBERS`]); an empty list is still refused.
fn check_members<'m>(members: impl Iterator<Item = &'m [u8]> + Clone) -> Result<(u16, Dims), EnsembleError> {
    let mut shape = None;
    for (i, m) in members.clone().enumerate() {
        let at = |error| EnsembleError { member: Some(i), error };
        let (version, dims) = member_shape(m).map_err(at)?;
        let (v0, d0) = *shape.get_or_insert((version, dims));
        if version != v0 {
            return Err(at(BlobError::UnsupportedVersion { found: version }));
        }
        dims.expect(&d0).map_err(at)?;
        if let Some(first) = members.clone().take(i).position(|earlier| earlier == m) {
            return Err(at(Field::DuplicateMember { first, second: i }.into()));
        }
    }
    shape.ok_or(EnsembleError::container(Field::EnsembleMembers { count: 0, max: MAX_MEMBERS }))
}

fn read_u16(bytes: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(bytes.get(at..at.checked_add(2)?)?.try_into().ok()?))
}

impl<'a> EnsembleBlob<'a> {
    /// Validates `bytes` as an ensemble blob (the checks of the module docs,
    /// every member's own included).
    ///
    /// # Errors
    /// The first failed check: [`BlobError::BadMagic`],
    /// [`BlobError::Truncated`], [`BlobError::UnsupportedVersion`] (of the
    /// container), [`Field::EnsembleMembers`], [`BlobError::TrailingBytes`],
    /// [`BlobError::ChecksumMismatch`] with `member: None`; a member's own
    /// error, a format or shape that differs from member 0's, or
    /// [`Field::DuplicateMember`] with `member: Some(i)`. Never panics.
    pub fn parse(bytes: &'a [u8]) -> Result<EnsembleBlob<'a>, EnsembleError> {
        match bytes.get(..ENSEMBLE_MAGIC.len()) {
            Some(m) if m == ENSEMBLE_MAGIC => {}
            None if ENSEMBLE_MAGIC.starts_with(bytes) => {
                return Err(BlobError::Truncated { needed: FIXED_HEADER_LEN, found: bytes.len() }.into())
            }
            _ => return Err(BlobError::BadMagic.into()),
        }
        let truncated = |needed: usize| EnsembleError::container(BlobError::Truncated { needed, found: bytes.len() });
        let version = read_u16(bytes, 4).ok_or(truncated(FIXED_HEADER_LEN))?;
        if version != ENSEMBLE_FORMAT_VERSION {
            return Err(BlobError::UnsupportedVersion { found: version }.into());
        }
        let count = usize::from(read_u16(bytes, 6).ok_or(truncated(FIXED_HEADER_LEN))?);
        if count == 0 || count > MAX_MEMBERS {
            return Err(EnsembleError::container(Field::EnsembleMembers { count, max: MAX_MEMBERS }));
        }
        // count ≤ 16, so these sums cannot overflow.
        let header_len = FIXED_HEADER_LEN.saturating_add(count.saturating_mul(4));
        let lengths = bytes.get(FIXED_HEADER_LEN..header_len).ok_or(truncated(header_len))?;
        let payload_len = lengths
            .as_chunks::<4>()
            .0
            .iter()
            .try_fold(0usize, |sum, l| sum.checked_add(u32::from_le_bytes(*l) as usize))
            .ok_or(EnsembleError::container(BlobError::MalformedHeader))?;
        let members = crate::blob::checked_payload(bytes, header_len, payload_len)?;
        let blob = EnsembleBlob { lengths, members, version: 0, dims: Dims::of(0, 0, 0, 0, 0) };
        let (version, dims) = check_members(blob.members())?;
        Ok(EnsembleBlob { version, dims, ..blob })
    }

    /// Number of members, 1 to [`MAX_MEMBERS`].
    #[allow(clippy::len_without_is_empty)] // never empty
    pub fn len(&self) -> usize {
        self.lengths.len() / 4
    }

    /// The members' blob format version: [`FORMAT_VERSION`] (f32) or
    /// [`FIXED_FORMAT_VERSION`].
    pub fn format_version(&self) -> u16 {
        self.version
    }

    /// The members' sizes.
    pub fn dims(&self) -> Dims {
        self.dims
    }

    /// The members' blobs, in order (each valid: [`crate::Network::load_into`]
    /// or [`crate::fixed::QNetwork::load_into`] takes it).
    pub fn members(&self) -> impl Iterator<Item = &'a [u8]> + Clone + 'a {
        let mut rest = self.members;
        self.lengths.as_chunks::<4>().0.iter().map(move |l| {
            let (m, r) = rest.split_at_checked(u32::from_le_bytes(*l) as usize).unwrap_or((rest, &[]));
            rest = r;
            m
        })
    }

    /// Checks that `count` networks of type `N` take this blob: as many as
    /// members, the type's format and sizes. After it, loading every member
    /// into an `N` succeeds (each was checked whole by [`Self::parse`]).
    ///
    /// # Errors
    /// [`BlobError::ShapeMismatch`] with [`Dim::EnsembleMembers`] for a
    /// count that differs; the type's format or shape error, as member 0's.
    pub fn fits<N: EnsembleMember>(&self, count: usize) -> Result<(), EnsembleError> {
        if count != self.len() {
            let (expected, found) = (u32::try_from(count).unwrap_or(u32::MAX), self.len() as u32);
            return Err(BlobError::ShapeMismatch { dim: Dim::EnsembleMembers, expected, found }.into());
        }
        let first = |error| EnsembleError { member: Some(0), error };
        if self.version != N::FORMAT_VERSION {
            return Err(first(BlobError::UnsupportedVersion { found: self.version }));
        }
        self.dims.expect(&N::DIMS).map_err(first)
    }

    /// Loads member `i` into `nets[i]` for every member, after
    /// [`Self::fits`]: on an error no network has changed.
    ///
    /// # Errors
    /// As [`Self::fits`].
    pub fn load_into<N: EnsembleMember>(&self, nets: &mut [N]) -> Result<(), EnsembleError> {
        self.fits::<N>(nets.len())?;
        for (i, (net, m)) in nets.iter_mut().zip(self.members()).enumerate() {
            net.load_member(m).map_err(|error| EnsembleError { member: Some(i), error })?;
        }
        Ok(())
    }
}

/// A network type an ensemble blob loads into: [`Network`] (format 1) or
/// [`QNetwork`] (format 2).
pub trait EnsembleMember {
    /// The blob format version it loads.
    const FORMAT_VERSION: u16;
    /// Its sizes.
    const DIMS: Dims;
    /// Its `load_into`.
    ///
    /// # Errors
    /// As `load_into`.
    fn load_member(&mut self, bytes: &[u8]) -> Result<(), BlobError>;
}

impl<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize> EnsembleMember
    for Network<IN, H1, H2, K, D>
{
    const FORMAT_VERSION: u16 = FORMAT_VERSION;
    const DIMS: Dims = Self::DIMS;
    fn load_member(&mut self, bytes: &[u8]) -> Result<(), BlobError> {
        self.load_into(bytes)
    }
}

impl<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize> EnsembleMember
    for QNetwork<IN, H1, H2, K, D>
{
    const FORMAT_VERSION: u16 = FIXED_FORMAT_VERSION;
    const DIMS: Dims = Self::DIMS;
    fn load_member(&mut self, bytes: &[u8]) -> Result<(), BlobError> {
        self.load_into(bytes)
    }
}

/// Bytes of the ensemble blob of these members.
///
/// # Errors
/// [`Field::EnsembleMembers`] for 0 or more than [`MAX_MEMBERS`] members;
/// `MalformedHeader` for a member longer than `u32::MAX` bytes.
pub fn encoded_len(members: &[&[u8]]) -> Result<usize, EnsembleError> {
    if members.is_empty() || members.len() > MAX_MEMBERS {
        return Err(EnsembleError::container(Field::EnsembleMembers { count: members.len(), max: MAX_MEMBERS }));
    }
    let mut n = FIXED_HEADER_LEN.saturating_add(members.len().saturating_mul(4)).saturating_add(CRC_LEN);
    for m in members {
        u32::try_from(m.len()).map_err(|_| EnsembleError::container(BlobError::MalformedHeader))?;
        n = n.checked_add(m.len()).ok_or(EnsembleError::container(BlobError::MalformedHeader))?;
    }
    Ok(n)
}

/// Writes the ensemble blob of `members` (each a network blob) into `out`;
/// returns the bytes written. The members are checked as
/// [`EnsembleBlob::parse`] would, so a written blob always parses.
///
/// # Errors
/// As [`encoded_len`] and [`EnsembleBlob::parse`];
/// [`BlobError::BufferTooSmall`] for a short `out`.
pub fn write(members: &[&[u8]], out: &mut [u8]) -> Result<usize, EnsembleError> {
    let needed = encoded_len(members)?;
    check_members(members.iter().copied())?;
    let out = out.get_mut(..needed).ok_or(EnsembleError::container(BlobError::BufferTooSmall { needed }))?;
    let count = members.len() as u16; // ≤ MAX_MEMBERS
    let lengths = members.iter().flat_map(|m| (m.len() as u32).to_le_bytes());
    let body = ENSEMBLE_MAGIC
        .into_iter()
        .chain(ENSEMBLE_FORMAT_VERSION.to_le_bytes())
        .chain(count.to_le_bytes())
        .chain(lengths)
        .chain(members.iter().flat_map(|m| m.iter().copied()));
    let body_len = needed.saturating_sub(CRC_LEN);
    for (d, s) in out.iter_mut().zip(body) {
        *d = s;
    }
    let (body, crc) = out.split_at_mut_checked(body_len).ok_or(BlobError::BufferTooSmall { needed })?;
    for (d, s) in crc.iter_mut().zip(crc32(body).to_le_bytes()) {
        *d = s;
    }
    Ok(needed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::NetworkParts;

    type Tiny = Network<2, 3, 3, 1, 1>;

    fn member(bias: f32) -> Vec<u8> {
        let net = Tiny::from_parts(NetworkParts { mean_b: [[bias]], ..NetworkParts::zeroed() }).unwrap();
        let mut b = vec![0; net.blob_len().unwrap()];
        net.write_blob(&mut b).unwrap();
        b
    }

    fn ensemble(members: &[Vec<u8>]) -> Vec<u8> {
        let refs: Vec<&[u8]> = members.iter().map(|m| m.as_slice()).collect();
        let mut out = vec![0; encoded_len(&refs).unwrap()];
        assert_eq!(write(&refs, &mut out).unwrap(), out.len());
        out
    }

    fn zeroed() -> Tiny {
        Tiny::from_parts(NetworkParts::zeroed()).unwrap()
    }

    /// The container's own count field: 0 and more than [`MAX_MEMBERS`] are
    /// refused before anything else is read.
    #[test]
    fn a_count_of_none_or_too_many_is_refused() {
        let mut bytes = ensemble(&[member(0.0), member(1.0)]);
        for count in [0u16, MAX_MEMBERS as u16 + 1] {
            bytes[6..8].copy_from_slice(&count.to_le_bytes());
            let e = EnsembleBlob::parse(&bytes).unwrap_err();
            let want = Field::EnsembleMembers { count: usize::from(count), max: MAX_MEMBERS };
            assert_eq!(e, EnsembleError::container(want), "count {count}");
        }
    }

    /// A set of fixed-point networks reports the fixed-point format.
    #[test]
    fn a_fixed_point_set_has_the_fixed_point_format() {
        let q = crate::fixed::QNetwork::<2, 3, 3, 1, 1>::zeroed();
        let mut m = vec![0; q.blob_len().unwrap()];
        q.write_blob(&mut m).unwrap();
        let mut other = m.clone();
        let mut q2 = q.to_parts();
        q2.mean_b = [[1 << 16]];
        crate::fixed::QNetwork::from_parts(q2.clone()).unwrap().write_blob(&mut other).unwrap();
        let bytes = ensemble(&[m, other]);
        let blob = EnsembleBlob::parse(&bytes).unwrap();
        assert_eq!(blob.format_version(), FIXED_FORMAT_VERSION);
        // And its members load, in order.
        let mut nets: [crate::fixed::QNetwork<2, 3, 3, 1, 1>; 2] = core::array::from_fn(|_| q.clone());
        blob.load_into(&mut nets).unwrap();
        assert_eq!([nets[0].to_parts(), nets[1].to_parts()], [q.to_parts(), q2]);
    }

    #[test]
    fn members_round_trip_and_load_in_order() {
        let members: Vec<Vec<u8>> = (0..5).map(|i| member(i as f32)).collect();
        let bytes = ensemble(&members);
        let blob = EnsembleBlob::parse(&bytes).unwrap();
        assert_eq!((blob.len(), blob.format_version(), blob.dims()), (5, FORMAT_VERSION, Tiny::DIMS));
        assert!(blob.members().eq(members.iter().map(|m| m.as_slice())));
        let mut nets: [Tiny; 5] = core::array::from_fn(|_| zeroed());
        blob.load_into(&mut nets).unwrap();
        let mut scratch = crate::Scratch::new();
        for (i, net) in nets.iter().enumerate() {
            assert_eq!(net.evaluate(&[0.0, 0.0], &mut scratch).unwrap().mixture.mean(), [i as f32]);
        }
    }

    #[test]
    fn every_bit_flip_and_truncation_is_refused() {
        let bytes = ensemble(&[member(0.0), member(1.0)]);
        for i in 0..bytes.len() {
            for bit in 0..8 {
                let mut b = bytes.clone();
                b[i] ^= 1 << bit;
                assert!(EnsembleBlob::parse(&b).is_err(), "flip at byte {i} bit {bit}");
            }
        }
        for n in 0..bytes.len() {
            assert!(EnsembleBlob::parse(&bytes[..n]).is_err(), "truncated to {n}");
        }
        let mut long = bytes.clone();
        long.push(0);
        assert_eq!(EnsembleBlob::parse(&long).unwrap_err().error, BlobError::TrailingBytes { extra: 1 });
    }

    #[test]
    fn nonsense_members_are_refused_by_index() {
        let dup = [member(0.0), member(1.0), member(0.0)];
        let dup_refs: Vec<&[u8]> = dup.iter().map(|m| m.as_slice()).collect();
        let e = write(&dup_refs, &mut [0; 4096]).unwrap_err();
        assert_eq!(e, EnsembleError { member: Some(2), error: Field::DuplicateMember { first: 0, second: 2 }.into() });

        let other = Network::<2, 4, 3, 1, 1>::from_parts(NetworkParts::zeroed()).unwrap();
        let mut wide = vec![0; other.blob_len().unwrap()];
        other.write_blob(&mut wide).unwrap();
        let a = member(0.0);
        let e = write(&[a.as_slice(), wide.as_slice()], &mut [0; 4096]).unwrap_err();
        assert_eq!(e.member, Some(1));
        assert_eq!(e.error, BlobError::ShapeMismatch { dim: Dim::Hidden1, expected: 3, found: 4 });

        assert_eq!(
            write(&[], &mut [0; 64]).unwrap_err().error,
            BlobError::InvalidField(Field::EnsembleMembers { count: 0, max: MAX_MEMBERS })
        );
        let mut bad = member(0.0);
        let payload_byte = bad.len() - 10;
        bad[payload_byte] ^= 1;
        let e = write(&[a.as_slice(), bad.as_slice()], &mut [0; 4096]).unwrap_err();
        assert_eq!(e.member, Some(1));
        assert!(matches!(e.error, BlobError::ChecksumMismatch { .. }), "{e}");
    }

    #[test]
    fn loading_checks_count_format_and_shape_before_changing_anything() {
        let bytes = ensemble(&[member(1.0), member(2.0)]);
        let blob = EnsembleBlob::parse(&bytes).unwrap();
        let mut three: [Tiny; 3] = core::array::from_fn(|_| zeroed());
        let e = blob.load_into(&mut three).unwrap_err();
        assert_eq!(e.error, BlobError::ShapeMismatch { dim: Dim::EnsembleMembers, expected: 3, found: 2 });
        let mut q = [crate::fixed::QNetwork::<2, 3, 3, 1, 1>::zeroed(), crate::fixed::QNetwork::zeroed()];
        let e = blob.load_into(&mut q).unwrap_err();
        assert_eq!(e, EnsembleError { member: Some(0), error: BlobError::UnsupportedVersion { found: 1 } });
        let mut other: [Network<2, 3, 3, 2, 1>; 2] = core::array::from_fn(|_| Network::zeroed());
        let before = other.clone();
        let e = blob.load_into(&mut other).unwrap_err();
        assert_eq!(e.error, BlobError::ShapeMismatch { dim: Dim::Mixtures, expected: 2, found: 1 });
        assert_eq!(other, before);
        assert_eq!(e.to_string(), "ensemble member 0: shape mismatch: mixture count K is 1 in the blob, 2 expected");
    }

    #[test]
    fn a_network_blob_is_not_an_ensemble() {
        let m = member(0.0);
        assert_eq!(EnsembleBlob::parse(&m).unwrap_err().error, BlobError::BadMagic);
        assert_eq!(EnsembleBlob::parse(b"MD").unwrap_err().error, BlobError::Truncated { needed: 8, found: 2 });
        assert_eq!(EnsembleBlob::parse(b"MX").unwrap_err().error, BlobError::BadMagic, "short, not the magic");
    }

    /// The largest set the container holds parses and loads.
    #[test]
    fn a_full_set_parses() {
        let members: Vec<Vec<u8>> = (0..MAX_MEMBERS).map(|i| member(i as f32)).collect();
        let blob = ensemble(&members);
        assert_eq!(EnsembleBlob::parse(&blob).map(|b| b.len()), Ok(MAX_MEMBERS));
    }

    #[test]
    fn a_set_of_none_or_too_many_has_no_length() {
        let m = member(0.0);
        let want = |count| Err(EnsembleError::container(Field::EnsembleMembers { count, max: MAX_MEMBERS }));
        assert_eq!(encoded_len(&[]), want(0));
        assert_eq!(encoded_len(&[m.as_slice(); MAX_MEMBERS + 1]), want(MAX_MEMBERS + 1));
        assert!(encoded_len(&[m.as_slice(); MAX_MEMBERS]).is_ok());
    }
}
