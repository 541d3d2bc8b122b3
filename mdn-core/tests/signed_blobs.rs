//! Signed blobs: RFC 8032's vectors, a real blob's round trip through
//! signing, verification and loading, and every refusal the module
//! documents, including every single-bit flip of a signed blob.

use mdn_core::blob::{self, Activation, Dims, Header, Metadata};
use mdn_core::signed::rfc8032::RFC8032_VECTORS;
use mdn_core::signed::{self, PublicKey, SignedError, HEADER_LEN, SIGNATURE_LEN};
use mdn_core::{BlobError, Network};

const SECRET: [u8; 32] = [0x42; 32];
const OTHER_SECRET: [u8; 32] = [0x17; 32];

/// A real f32 blob of a 1 → 2 → 2, K = 1, D = 1 network.
fn blob() -> Vec<u8> {
    let dims = Dims { input: 1, hidden1: 2, hidden2: 2, mixtures: 1, outputs: 1 };
    let header =
        Header { dims, activation: Activation::Tanh, sigma_max: 5.0, safe_threshold: None, meta: Metadata::UNTRAINED };
    let n = dims.payload_len().unwrap();
    // Standard deviations (values 1 and 3 of the statistics) must be positive.
    let values = (0..n).map(|i| if i == 1 || i == 3 { 1.0 } else { 0.01 * i as f32 });
    let mut out = vec![0u8; blob::encoded_len(&header).unwrap()];
    let len = blob::write(&header, values, &mut out).unwrap();
    out.truncate(len);
    out
}

fn signed_with(secret: &[u8; 32], version: u32, payload: &[u8]) -> Vec<u8> {
    let mut out = vec![0u8; signed::signed_len(payload.len()).unwrap()];
    let n = signed::sign_into(secret, version, payload, &mut out).unwrap();
    assert_eq!(n, out.len());
    out
}

fn key(secret: &[u8; 32]) -> PublicKey {
    PublicKey::from_bytes(&signed::public_key(secret)).unwrap()
}

#[test]
fn rfc8032_vectors_sign_and_verify() {
    for v in &RFC8032_VECTORS {
        assert_eq!(signed::public_key(&v.secret_key), v.public_key, "{}", v.name);
        let key = PublicKey::from_bytes(&v.public_key).unwrap();
        assert_eq!(signed::sign_message(&v.secret_key, v.message), v.signature, "{}: deterministic", v.name);
        assert_eq!(signed::verify_message(&key, v.message, &v.signature), Ok(()), "{}", v.name);
        let mut forged = v.signature;
        forged[40] ^= 0x01;
        assert_eq!(signed::verify_message(&key, v.message, &forged), Err(SignedError::BadSignature), "{}", v.name);
    }
}

#[test]
fn a_second_encoding_of_s_is_refused() {
    // S + L verifies in the curve equation; RFC 8032 (5.1.7) requires S < L.
    let l: [u8; 32] = [
        0xed, 0xd3, 0xf5, 0x5c, 0x1a, 0x63, 0x12, 0x58, 0xd6, 0x9c, 0xf7, 0xa2, 0xde, 0xf9, 0xde, 0x14, 0, 0, 0, 0, 0,
        0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x10,
    ];
    for v in &RFC8032_VECTORS {
        let mut sig = v.signature;
        let mut carry = 0u16;
        for (s, l) in sig[32..].iter_mut().zip(l) {
            let sum = u16::from(*s) + u16::from(l) + carry;
            *s = sum as u8;
            carry = sum >> 8;
        }
        assert_eq!(carry, 0, "{}: S + L fits 256 bits", v.name);
        let key = PublicKey::from_bytes(&v.public_key).unwrap();
        assert_eq!(signed::verify_message(&key, v.message, &sig), Err(SignedError::BadSignature), "{}", v.name);
    }
}

#[test]
fn a_signed_current_blob_verifies_and_loads() {
    let payload = blob();
    let signed = signed_with(&SECRET, 7, &payload);
    assert_eq!(signed.len(), HEADER_LEN + payload.len() + SIGNATURE_LEN);
    let v = signed::verify(&signed, &key(&SECRET), 7).unwrap();
    assert_eq!((v.model_version, v.blob), (7, &payload[..]));
    assert!(signed::verify(&signed, &key(&SECRET), 0).is_ok(), "a newer model than the minimum loads");
    let mut net = Network::<1, 2, 2, 1, 1>::zeroed();
    net.load_into(v.blob).unwrap();
    // The container is not a blob: the unsigned loader refuses it.
    assert_eq!(Network::<1, 2, 2, 1, 1>::zeroed().load_into(&signed), Err(BlobError::BadMagic));
}

#[test]
fn a_rolled_back_blob_is_refused_after_its_signature_checks() {
    let signed = signed_with(&SECRET, 4, &blob());
    let key = key(&SECRET);
    assert_eq!(signed::verify(&signed, &key, 5).err(), Some(SignedError::RolledBack { version: 4, minimum: 5 }));
    assert_eq!(
        signed::verify(&signed, &key, u32::MAX).err(),
        Some(SignedError::RolledBack { version: 4, minimum: u32::MAX })
    );
    // A forged higher version fails the signature first.
    let mut bumped = signed.clone();
    bumped[8] = 9;
    assert_eq!(signed::verify(&bumped, &key, 5).err(), Some(SignedError::BadSignature));
}

#[test]
fn a_wrongly_keyed_blob_is_told_apart_from_a_forgery() {
    let signed = signed_with(&OTHER_SECRET, 1, &blob());
    let (mine, theirs) = (key(&SECRET), key(&OTHER_SECRET));
    assert_eq!(
        signed::verify(&signed, &mine, 0).err(),
        Some(SignedError::WrongKey { found: theirs.key_id(), expected: mine.key_id() })
    );
    // The other key's signature with my key id written over its own: a forgery.
    let mut relabelled = signed.clone();
    relabelled[12..20].copy_from_slice(&mine.key_id());
    assert_eq!(signed::verify(&relabelled, &mine, 0).err(), Some(SignedError::BadSignature));
}

#[test]
fn every_single_bit_flip_is_refused_with_the_error_of_its_field() {
    let signed = signed_with(&SECRET, 3, &blob());
    let key = key(&SECRET);
    let payload_end = signed.len() - SIGNATURE_LEN;
    for byte in 0..signed.len() {
        for bit in 0..8 {
            let mut s = signed.clone();
            s[byte] ^= 1 << bit;
            let e = signed::verify(&s, &key, 0).err();
            let ok = match byte {
                0..4 => e == Some(SignedError::BadMagic),
                4..6 => matches!(e, Some(SignedError::UnsupportedVersion { .. })),
                6..8 => matches!(e, Some(SignedError::ReservedNotZero { .. })),
                // The model version is only known after the signature.
                8..12 => e == Some(SignedError::BadSignature),
                12..20 => matches!(e, Some(SignedError::WrongKey { .. })),
                20..24 => matches!(e, Some(SignedError::Truncated { .. } | SignedError::TrailingBytes { .. })),
                _ => e == Some(SignedError::BadSignature),
            };
            assert!(ok, "byte {byte} bit {bit} (payload ends at {payload_end}): {e:?}");
        }
    }
}

#[test]
fn truncated_extended_and_malformed_containers_are_refused() {
    let signed = signed_with(&SECRET, 1, &blob());
    let key = key(&SECRET);
    let n = signed.len();
    for cut in [0, 3, HEADER_LEN - 1, HEADER_LEN, n - 1] {
        let e = signed::verify(&signed[..cut], &key, 0).err();
        assert!(matches!(e, Some(SignedError::Truncated { found, .. }) if found == cut), "{cut}: {e:?}");
    }
    // Shorter than a header: the smallest container is what is needed.
    for cut in [0, 3, HEADER_LEN - 1] {
        let e = signed::verify(&signed[..cut], &key, 0).err();
        assert_eq!(e, Some(SignedError::Truncated { needed: HEADER_LEN + SIGNATURE_LEN, found: cut }));
    }
    let mut longer = signed.clone();
    longer.push(0);
    assert_eq!(signed::verify(&longer, &key, 0).err(), Some(SignedError::TrailingBytes { extra: 1 }));
    // An empty payload signs and verifies (the loader then refuses it).
    let empty = signed_with(&SECRET, 1, &[]);
    assert_eq!(signed::verify(&empty, &key, 0).map(|v| v.blob.len()), Ok(0));
    // A payload length near u32::MAX: truncated, no overflow.
    let mut huge = signed.clone();
    huge[20..24].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(matches!(signed::verify(&huge, &key, 0), Err(SignedError::Truncated { .. })));
}

#[test]
fn keys_and_buffers_are_checked() {
    // y = 2 is no curve point: (y² − 1)/(d·y² + 1) has no square root mod 2^255 − 19.
    let mut not_a_point = [0u8; 32];
    not_a_point[0] = 2;
    assert_eq!(PublicKey::from_bytes(&not_a_point).err(), Some(SignedError::InvalidPublicKey));
    let k = key(&SECRET);
    assert_eq!(PublicKey::from_bytes(&k.to_bytes()).unwrap().key_id(), k.key_id());
    let payload = blob();
    let mut small = vec![0u8; HEADER_LEN + payload.len()];
    let needed = signed::signed_len(payload.len()).unwrap();
    assert_eq!(signed::sign_into(&SECRET, 1, &payload, &mut small), Err(SignedError::BufferTooSmall { needed }));
    assert!(SignedError::WrongKey { found: [0xab; 8], expected: [1; 8] }.to_string().contains("abababababababab"));
}
