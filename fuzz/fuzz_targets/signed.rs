//! Arbitrary bytes into the signed loader, two ways: as a signed container
//! (it must return a typed error, never panic, and accept nothing without
//! the key), and as a payload signed here with the test key (RFC 8032
//! TEST 1's), which must verify, hand back exactly the payload, refuse any
//! single flipped bit and a higher minimum version, and whose payload then
//! goes to the blob loader as a verified blob would.
#![no_main]
use libfuzzer_sys::fuzz_target;
use mdn_core::signed::rfc8032::RFC8032_VECTORS;
use mdn_core::signed::{self, PublicKey, SignedError};
use mdn_core::Network;

type Small = Network<2, 4, 4, 2, 1>;

fuzz_target!(|data: &[u8]| {
    let v = &RFC8032_VECTORS[0];
    let Ok(key) = PublicKey::from_bytes(&v.public_key) else { return };
    let (version, payload) = match data {
        [a, b, rest @ ..] => (u32::from(u16::from_le_bytes([*a, *b])), rest),
        _ => (0, data),
    };
    // 1. The bytes as a container: anything but a genuine one is refused.
    if let Ok(verified) = signed::verify(data, &key, 0) {
        // Only a container signed with the key verifies; libFuzzer cannot forge one.
        assert_eq!(signed::verify(data, &key, verified.model_version), Ok(verified));
    }
    // 2. The bytes signed: verify, refuse a flip and a rollback, load.
    let mut out = vec![0u8; signed::signed_len(payload.len()).unwrap()];
    let n = signed::sign_into(&v.secret_key, version, payload, &mut out).unwrap();
    let got = signed::verify(&out[..n], &key, version).unwrap();
    assert_eq!((got.model_version, got.blob), (version, payload));
    assert_eq!(
        signed::verify(&out[..n], &key, version + 1),
        Err(SignedError::RolledBack { version, minimum: version + 1 })
    );
    let at = usize::from(data.first().copied().unwrap_or(0)) * 7919 % n;
    let mut flipped = out[..n].to_vec();
    flipped[at] ^= 1 << (at % 8);
    assert!(signed::verify(&flipped, &key, 0).is_err(), "a flipped bit at {at} verified");
    let mut net = Box::new(Small::zeroed());
    let before = net.clone();
    if net.load_into(got.blob).is_err() {
        assert!(net == before, "a failed load changed the destination");
    }
});
