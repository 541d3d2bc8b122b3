//! The test key of the signed-blob checks (host C test, C firmware,
//! Cortex-M firmware) and, with feature `std`, the signed blobs their
//! builds make from the golden blobs.
//!
//! The key is RFC 8032 TEST 1's: public knowledge, so a key no product may
//! ever trust.

use mdn_core::signed::rfc8032::RFC8032_VECTORS;

/// The secret key the checks' blobs are signed with (RFC 8032 TEST 1).
pub const TEST_SIGNING_KEY: [u8; 32] = RFC8032_VECTORS[0].secret_key;
/// Its public key.
pub const TEST_PUBLIC_KEY: [u8; 32] = RFC8032_VECTORS[0].public_key;
/// Another key's public key (RFC 8032 TEST 2), for the wrong-key checks.
pub const OTHER_PUBLIC_KEY: [u8; 32] = RFC8032_VECTORS[1].public_key;
/// The model version of the checks' signed blobs.
pub const TEST_MODEL_VERSION: u32 = 7;

/// `blob` signed with [`TEST_SIGNING_KEY`] at [`TEST_MODEL_VERSION`], and
/// the same container with one payload bit flipped (bit 2 of its middle
/// byte).
///
/// # Errors
/// A blob too long for the container.
#[cfg(feature = "std")]
pub fn signed_and_tampered(blob: &[u8]) -> Result<(Vec<u8>, Vec<u8>), mdn_core::signed::SignedError> {
    let len = mdn_core::signed::signed_len(blob.len())
        .ok_or(mdn_core::signed::SignedError::PayloadTooLong { len: blob.len() })?;
    let mut signed = vec![0u8; len];
    mdn_core::signed::sign_into(&TEST_SIGNING_KEY, TEST_MODEL_VERSION, blob, &mut signed)?;
    let mut tampered = signed.clone();
    let middle = mdn_core::signed::HEADER_LEN + blob.len() / 2;
    if let Some(b) = tampered.get_mut(middle) {
        *b ^= 0x04;
    }
    Ok((signed, tampered))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_test_public_key_is_the_signing_keys() {
        assert_eq!(mdn_core::signed::public_key(&TEST_SIGNING_KEY), TEST_PUBLIC_KEY);
        assert_ne!(OTHER_PUBLIC_KEY, TEST_PUBLIC_KEY);
    }
}
