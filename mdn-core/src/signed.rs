//! Signed blobs: an Ed25519 signature over a whole weight blob, with a
//! monotonic model version against rollback.
//!
//! A CRC (every blob has one) catches corruption; a signature catches a
//! blob that someone other than the key's holder wrote or changed. The
//! signed container wraps any blob this crate reads (f32, fixed point,
//! ensemble, novelty) unchanged, CRC included; [`verify`] checks the
//! container and hands back the inner bytes for the usual loader.
//!
//! # Layout (signed format version 1)
//!
//! ```text
//! offset  size  field
//!      0     4  magic b"MDNS"
//!      4     2  signed format version, u16 LE (1)
//!      6     2  reserved, u16 LE, zero
//!      8     4  model version, u32 LE (monotonic; anti-rollback)
//!     12     8  key id: the first 8 bytes of the signer's public key
//!     20     4  payload length n, u32 LE
//!     24     n  payload: the blob, exactly as written unsigned
//!   24+n    64  Ed25519 signature (RFC 8032, pure) over bytes 0 .. 24+n
//! ```
//!
//! The signature covers the header, so the model version and the key id
//! cannot be changed without the key.
//!
//! # Checks, in order
//!
//! 1. shape: magic, version, reserved field, length ([`SignedError::BadMagic`],
//!    [`SignedError::UnsupportedVersion`], [`SignedError::ReservedNotZero`],
//!    [`SignedError::Truncated`], [`SignedError::TrailingBytes`]);
//! 2. the key id against the caller's key ([`SignedError::WrongKey`]: a blob
//!    signed for another key, told apart from a forgery);
//! 3. the signature ([`SignedError::BadSignature`]);
//! 4. the model version against the caller's minimum, the ECU's stored
//!    counter ([`SignedError::RolledBack`]); only now, because only now is
//!    the version known to be the signer's.
//!
//! # Cost
//!
//! The verification is salty's (written for Cortex-M; the choice on
//! measured figures is in `docs/signed-blobs.md`): no heap, constant stack,
//! one pass of SHA-512 over the container. Instructions, stack and flash
//! per target are in `docs/performance.md`.
//!
//! ```
//! use mdn_core::signed::{self, PublicKey, SignedError};
//! # let blob = [0u8; 40]; // any bytes: the container does not parse them
//! let secret = [7u8; 32]; // host side only: from `mdn-train keygen`
//! let public = signed::public_key(&secret);
//! let mut out = [0u8; 256];
//! let n = signed::sign_into(&secret, 3, &blob, &mut out)?;
//! let key = PublicKey::from_bytes(&public)?;
//! let v = signed::verify(&out[..n], &key, 3)?;
//! assert_eq!((v.model_version, v.blob), (3, &blob[..]));
//! assert_eq!(signed::verify(&out[..n], &key, 4).err(), Some(SignedError::RolledBack { version: 3, minimum: 4 }));
//! out[30] ^= 1; // one bit of the payload
//! assert_eq!(signed::verify(&out[..n], &key, 3).err(), Some(SignedError::BadSignature));
//! # Ok::<(), SignedError>(())
//! ```

pub mod rfc8032;

use core::fmt;

/// The four bytes a signed container starts with.
pub const SIGNED_MAGIC: [u8; 4] = *b"MDNS";
/// The signed container's format version.
pub const SIGNED_FORMAT_VERSION: u16 = 1;
/// Bytes before the payload.
pub const HEADER_LEN: usize = 24;
/// Bytes of the signature at the end.
pub const SIGNATURE_LEN: usize = 64;
/// Bytes of a public key, and of a secret key (the seed).
pub const KEY_LEN: usize = 32;
/// Bytes of the key id: the first bytes of the public key.
pub const KEY_ID_LEN: usize = 8;
/// Bytes of the smallest container (an empty payload).
const MIN_LEN: usize = HEADER_LEN + SIGNATURE_LEN;

/// Why a signed container was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum SignedError {
    /// The first four bytes are not `MDNS`.
    BadMagic,
    /// A signed format version this build does not read.
    UnsupportedVersion {
        /// Version found.
        found: u16,
    },
    /// The reserved header field is not zero.
    ReservedNotZero {
        /// Value found.
        found: u16,
    },
    /// The container ends before its header, payload or signature does.
    Truncated {
        /// Bytes it should have.
        needed: usize,
        /// Bytes present.
        found: usize,
    },
    /// Bytes follow the signature.
    TrailingBytes {
        /// Number of extra bytes.
        extra: usize,
    },
    /// Signed for another key: the key id is not the caller's key's.
    WrongKey {
        /// Key id in the container.
        found: [u8; KEY_ID_LEN],
        /// Key id of the caller's key.
        expected: [u8; KEY_ID_LEN],
    },
    /// The signature does not verify: the container was changed after
    /// signing, or forged.
    BadSignature,
    /// A genuine container, but older than the caller's minimum model version.
    RolledBack {
        /// Its model version.
        version: u32,
        /// The minimum the caller accepts.
        minimum: u32,
    },
    /// The 32 public-key bytes are not a point of the curve.
    InvalidPublicKey,
    /// The output buffer is too small for the container.
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
    },
    /// The payload is longer than the header can state (`u32::MAX` bytes).
    PayloadTooLong {
        /// Its length.
        len: usize,
    },
}

impl fmt::Display for SignedError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SignedError::BadMagic => write!(f, "not a signed MDN blob (bad magic)"),
            SignedError::UnsupportedVersion { found } => {
                write!(f, "unsupported signed format version {found} (this build reads {SIGNED_FORMAT_VERSION})")
            }
            SignedError::ReservedNotZero { found } => write!(f, "reserved header field is {found}, not 0"),
            SignedError::Truncated { needed, found } => {
                write!(f, "signed blob truncated: {found} bytes, needs {needed}")
            }
            SignedError::TrailingBytes { extra } => write!(f, "{extra} bytes after the signature"),
            SignedError::WrongKey { found, expected } => {
                write!(f, "signed for key ")?;
                hex(f, found)?;
                write!(f, ", not for this key (")?;
                hex(f, expected)?;
                write!(f, ")")
            }
            SignedError::BadSignature => write!(f, "the signature does not verify: the blob was changed or forged"),
            SignedError::RolledBack { version, minimum } => {
                write!(f, "model version {version} is below the minimum {minimum} (rollback refused)")
            }
            SignedError::InvalidPublicKey => write!(f, "the public key is not a valid Ed25519 point"),
            SignedError::BufferTooSmall { needed } => write!(f, "output buffer too small: needs {needed} bytes"),
            SignedError::PayloadTooLong { len } => write!(f, "payload of {len} bytes is longer than u32::MAX"),
        }
    }
}

impl core::error::Error for SignedError {}

fn hex(f: &mut fmt::Formatter<'_>, bytes: &[u8]) -> fmt::Result {
    bytes.iter().try_for_each(|b| write!(f, "{b:02x}"))
}

/// An Ed25519 public key, checked to be a curve point (decompressed once).
#[derive(Clone, Debug)]
pub struct PublicKey {
    bytes: [u8; KEY_LEN],
    point: salty::PublicKey,
}

impl PublicKey {
    /// The key from its 32 bytes (RFC 8032 encoding).
    ///
    /// # Errors
    /// [`SignedError::InvalidPublicKey`] if they encode no curve point.
    pub fn from_bytes(bytes: &[u8; KEY_LEN]) -> Result<PublicKey, SignedError> {
        let point = salty::PublicKey::try_from(bytes).map_err(|_| SignedError::InvalidPublicKey)?;
        Ok(PublicKey { bytes: *bytes, point })
    }

    /// Its 32 bytes.
    pub fn to_bytes(&self) -> [u8; KEY_LEN] {
        self.bytes
    }

    /// Its key id: its first [`KEY_ID_LEN`] bytes.
    pub fn key_id(&self) -> [u8; KEY_ID_LEN] {
        key_id(&self.bytes)
    }
}

fn key_id(public: &[u8; KEY_LEN]) -> [u8; KEY_ID_LEN] {
    let [a, b, c, d, e, f, g, h, ..] = *public;
    [a, b, c, d, e, f, g, h]
}

/// A container that passed every check.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Verified<'a> {
    /// Its model version (≥ the caller's minimum).
    pub model_version: u32,
    /// The blob inside, for its loader (e.g. [`crate::Network::load_into`]).
    pub blob: &'a [u8],
}

/// The header fields, read without any check beyond the length.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Header {
    /// Signed format version.
    pub format_version: u16,
    /// Reserved field (0).
    pub reserved: u16,
    /// Model version.
    pub model_version: u32,
    /// Key id of the signer's key.
    pub key_id: [u8; KEY_ID_LEN],
    /// Payload length \[bytes\].
    pub payload_len: u32,
}

impl Header {
    /// The header of `signed`, checked for magic, version, reserved field
    /// and total length; the signature is not checked.
    ///
    /// # Errors
    /// The shape errors of [the module docs](self).
    pub fn parse(signed: &[u8]) -> Result<Header, SignedError> {
        let head: &[u8; HEADER_LEN] = signed
            .get(..HEADER_LEN)
            .and_then(|h| h.try_into().ok())
            .ok_or(SignedError::Truncated { needed: MIN_LEN, found: signed.len() })?;
        let [m0, m1, m2, m3, v0, v1, r0, r1, n0, n1, n2, n3, k0, k1, k2, k3, k4, k5, k6, k7, l0, l1, l2, l3] = *head;
        if [m0, m1, m2, m3] != SIGNED_MAGIC {
            return Err(SignedError::BadMagic);
        }
        let header = Header {
            format_version: u16::from_le_bytes([v0, v1]),
            reserved: u16::from_le_bytes([r0, r1]),
            model_version: u32::from_le_bytes([n0, n1, n2, n3]),
            key_id: [k0, k1, k2, k3, k4, k5, k6, k7],
            payload_len: u32::from_le_bytes([l0, l1, l2, l3]),
        };
        if header.format_version != SIGNED_FORMAT_VERSION {
            return Err(SignedError::UnsupportedVersion { found: header.format_version });
        }
        if header.reserved != 0 {
            return Err(SignedError::ReservedNotZero { found: header.reserved });
        }
        let needed = signed_len(header.payload_len as usize).unwrap_or(usize::MAX);
        if signed.len() < needed {
            return Err(SignedError::Truncated { needed, found: signed.len() });
        }
        if signed.len() > needed {
            return Err(SignedError::TrailingBytes { extra: signed.len().saturating_sub(needed) });
        }
        Ok(header)
    }
}

/// Bytes of the signed container of a `payload_len`-byte blob (`None` on
/// overflow).
pub const fn signed_len(payload_len: usize) -> Option<usize> {
    match payload_len.checked_add(HEADER_LEN) {
        Some(n) => n.checked_add(SIGNATURE_LEN),
        None => None,
    }
}

/// Checks `signed` against `key` and `minimum_version`, in the order of
/// [the module docs](self), and returns the blob inside.
///
/// # Errors
/// The first check that fails, as a [`SignedError`].
pub fn verify<'a>(signed: &'a [u8], key: &PublicKey, minimum_version: u32) -> Result<Verified<'a>, SignedError> {
    let header = Header::parse(signed)?;
    if header.key_id != key.key_id() {
        return Err(SignedError::WrongKey { found: header.key_id, expected: key.key_id() });
    }
    let end = HEADER_LEN.saturating_add(header.payload_len as usize);
    let (message, signature) = signed.split_at_checked(end).ok_or(SignedError::BadSignature)?;
    let signature: &[u8; SIGNATURE_LEN] = signature.try_into().map_err(|_| SignedError::BadSignature)?;
    verify_message(key, message, signature)?;
    if header.model_version < minimum_version {
        return Err(SignedError::RolledBack { version: header.model_version, minimum: minimum_version });
    }
    Ok(Verified { model_version: header.model_version, blob: message.get(HEADER_LEN..).unwrap_or(&[]) })
}

/// Checks an Ed25519 signature (RFC 8032, pure) of `message` by `key`: the
/// primitive under [`verify`], for test vectors.
///
/// # Errors
/// [`SignedError::BadSignature`] if it does not verify, also for a
/// signature whose S is not below the group order (RFC 8032, 5.1.7).
pub fn verify_message(key: &PublicKey, message: &[u8], signature: &[u8; SIGNATURE_LEN]) -> Result<(), SignedError> {
    // RFC 8032, 5.1.7: S must be below the group order L; salty does not
    // check it, so a second encoding S + L of a signature would verify.
    let mut s = [0u8; 32];
    s.copy_from_slice(signature.get(32..).unwrap_or(&[0; 32]));
    if !is_canonical_scalar(&s) {
        return Err(SignedError::BadSignature);
    }
    key.point.verify(message, &salty::Signature::from(signature)).map_err(|_| SignedError::BadSignature)
}

/// The group order L = 2^252 + 27742317777372353535851937790883648493,
/// little-endian.
const GROUP_ORDER: [u8; 32] = [
    0xed, 0xd3, 0xf5, 0x5c, 0x1a, 0x63, 0x12, 0x58, 0xd6, 0x9c, 0xf7, 0xa2, 0xde, 0xf9, 0xde, 0x14, 0, 0, 0, 0, 0, 0,
    0, 0, 0, 0, 0, 0, 0, 0, 0, 0x10,
];

/// Whether the little-endian scalar `s` is below [`GROUP_ORDER`].
fn is_canonical_scalar(s: &[u8; 32]) -> bool {
    for (a, l) in s.iter().rev().zip(GROUP_ORDER.iter().rev()) {
        if a != l {
            return a < l;
        }
    }
    false
}

/// The Ed25519 signature (RFC 8032, pure, deterministic) of `message` by
/// the secret key `secret` (its 32-byte seed). Host-side, as [`sign_into`].
pub fn sign_message(secret: &[u8; KEY_LEN], message: &[u8]) -> [u8; SIGNATURE_LEN] {
    salty::Keypair::from(secret).sign(message).to_bytes()
}

/// The public key of the secret key `secret` (its 32-byte seed).
pub fn public_key(secret: &[u8; KEY_LEN]) -> [u8; KEY_LEN] {
    salty::Keypair::from(secret).public.to_bytes()
}

/// Writes the signed container of `blob` with `model_version` into `out`,
/// signed with the secret key `secret` (its 32-byte seed); returns the
/// bytes written. Host-side: the secret key belongs on the signing machine,
/// never on the ECU.
///
/// # Errors
/// [`SignedError::BufferTooSmall`] if `out` is shorter than
/// [`signed_len`]; [`SignedError::PayloadTooLong`] for a blob over
/// `u32::MAX` bytes.
pub fn sign_into(
    secret: &[u8; KEY_LEN],
    model_version: u32,
    blob: &[u8],
    out: &mut [u8],
) -> Result<usize, SignedError> {
    let payload_len = u32::try_from(blob.len()).map_err(|_| SignedError::PayloadTooLong { len: blob.len() })?;
    let needed = signed_len(blob.len()).ok_or(SignedError::PayloadTooLong { len: blob.len() })?;
    let out = out.get_mut(..needed).ok_or(SignedError::BufferTooSmall { needed })?;
    let keypair = salty::Keypair::from(secret);
    let (message, signature) = out.split_at_mut(needed.saturating_sub(SIGNATURE_LEN));
    let (header, payload) = message.split_at_mut(HEADER_LEN);
    header.copy_from_slice(&header_bytes(model_version, &key_id(&keypair.public.to_bytes()), payload_len));
    payload.copy_from_slice(blob);
    signature.copy_from_slice(&keypair.sign(message).to_bytes());
    Ok(needed)
}

/// The 24 header bytes.
fn header_bytes(model_version: u32, key_id: &[u8; KEY_ID_LEN], payload_len: u32) -> [u8; HEADER_LEN] {
    let mut h = [0u8; HEADER_LEN];
    let parts: [&[u8]; 6] = [
        &SIGNED_MAGIC,
        &SIGNED_FORMAT_VERSION.to_le_bytes(),
        &0u16.to_le_bytes(),
        &model_version.to_le_bytes(),
        key_id,
        &payload_len.to_le_bytes(),
    ];
    let mut at = 0usize;
    for p in parts {
        let end = at.saturating_add(p.len());
        if let Some(dst) = h.get_mut(at..end) {
            dst.copy_from_slice(p);
        }
        at = end;
    }
    h
}
