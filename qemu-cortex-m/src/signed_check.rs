//! The signed-blob checks every firmware of this folder runs on its target:
//! RFC 8032's vectors verify, a signed blob verifies, and a tampered, a
//! wrongly keyed and a rolled-back one are refused with their error; with
//! the verification's instructions and stack.

use crate::stack;
use cortex_m_semihosting::hprintln;
use mdn_core::signed::rfc8032::RFC8032_VECTORS;
use mdn_core::signed::{self, PublicKey, SignedError};
use ualfd_test_vectors::signing::{OTHER_PUBLIC_KEY, TEST_MODEL_VERSION, TEST_PUBLIC_KEY};

/// A signed blob of the firmware (in flash) and a copy of it with one bit
/// of its payload flipped.
pub struct SignedBlob {
    /// What it holds, for the report.
    pub name: &'static str,
    /// The signed container.
    pub signed: &'static [u8],
    /// The same with one payload bit flipped.
    pub tampered: &'static [u8],
}

/// Runs the checks; `count` returns the instructions of the closure it runs
/// (the firmware's timer), `paint_bytes` is the stack painted. Returns the
/// number of failed checks.
pub fn run(blobs: &[SignedBlob], paint_bytes: usize, count: &mut dyn FnMut(&mut dyn FnMut()) -> u32) -> u32 {
    let mut failures = 0u32;
    let mut check = |ok: bool, what: &str| {
        if !ok {
            failures += 1;
            hprintln!("MISMATCH signed: {}", what);
        }
    };
    // RFC 8032's vectors, and one flipped signature bit each.
    let mut rfc_ok = 0;
    for v in &RFC8032_VECTORS {
        let key = PublicKey::from_bytes(&v.public_key);
        let mut forged = v.signature;
        forged[33] ^= 0x02;
        let ok = key.as_ref().is_ok_and(|k| {
            signed::verify_message(k, v.message, &v.signature).is_ok()
                && signed::verify_message(k, v.message, &forged) == Err(SignedError::BadSignature)
        });
        rfc_ok += u32::from(ok);
        check(ok, v.name);
    }
    let empty = &RFC8032_VECTORS[0];
    let mut n = 0;
    if let Ok(k) = PublicKey::from_bytes(&empty.public_key) {
        n = count(&mut || {
            let _ = core::hint::black_box(signed::verify_message(
                &k,
                core::hint::black_box(empty.message),
                &empty.signature,
            ));
        });
    }
    hprintln!(
        "signed: RFC 8032 vectors {}/{} verify and refuse a flipped bit; TEST 1 (empty message) {} instructions",
        rfc_ok,
        RFC8032_VECTORS.len(),
        n
    );
    let Ok(key) = PublicKey::from_bytes(&TEST_PUBLIC_KEY) else {
        check(false, "the test key decodes");
        return failures;
    };
    let Ok(other) = PublicKey::from_bytes(&OTHER_PUBLIC_KEY) else {
        check(false, "the other key decodes");
        return failures;
    };
    for b in blobs {
        let mut result = Err(SignedError::BadMagic);
        let n = count(&mut || result = signed::verify(core::hint::black_box(b.signed), &key, TEST_MODEL_VERSION));
        check(result.is_ok_and(|v| v.model_version == TEST_MODEL_VERSION), b.name);
        let used = stack::measure(paint_bytes, || {
            let _ = core::hint::black_box(signed::verify(core::hint::black_box(b.signed), &key, 0));
        });
        hprintln!("signed verify {} ({} bytes): {} instructions, stack {} bytes", b.name, b.signed.len(), n, used);
        let tampered = signed::verify(b.tampered, &key, 0).err();
        let wrong = signed::verify(b.signed, &other, 0).err();
        let rolled = signed::verify(b.signed, &key, TEST_MODEL_VERSION + 1).err();
        let refused = tampered == Some(SignedError::BadSignature)
            && matches!(wrong, Some(SignedError::WrongKey { .. }))
            && rolled == Some(SignedError::RolledBack { version: TEST_MODEL_VERSION, minimum: TEST_MODEL_VERSION + 1 });
        check(refused, "refusals");
        hprintln!(
            "signed refusals {}: tampered {}, wrong key {}, rolled back {}",
            b.name,
            tampered == Some(SignedError::BadSignature),
            matches!(wrong, Some(SignedError::WrongKey { .. })),
            matches!(rolled, Some(SignedError::RolledBack { .. }))
        );
    }
    failures
}
