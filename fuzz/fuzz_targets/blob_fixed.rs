//! Arbitrary bytes into the fixed-point blob loader: Ok or a typed error,
//! never a panic; on error the destination is unchanged; an accepted blob
//! evaluates (integers, no error case) without panicking.
#![no_main]
use libfuzzer_sys::fuzz_target;
use mdn_core::fixed::{QBlob, QNetwork, QScratch};

type Small = QNetwork<2, 4, 4, 2, 1>;

/// The input with its last four bytes replaced by the CRC-32 of the rest, so
/// that mutations also reach the checks behind the checksum.
fn with_valid_crc(data: &[u8]) -> Vec<u8> {
    let mut v = data.to_vec();
    if v.len() >= 4 {
        let n = v.len() - 4;
        let crc = mdn_core::crc32::crc32(&v[..n]);
        v[n..].copy_from_slice(&crc.to_le_bytes());
    }
    v
}

fuzz_target!(|raw: &[u8]| {
    for data in [raw, &with_valid_crc(raw)[..]] {
        check(data);
    }
});

fn check(data: &[u8]) {
    if let Ok(blob) = QBlob::parse(data) {
        for s in 0..21 {
            let _ = blob.section(s).count();
        }
    }
    let mut net = Box::new(Small::zeroed());
    let before = net.clone();
    match net.load_into(data) {
        Ok(()) => {
            let p = net.evaluate(&[1 << 16, -(3 << 16)], &mut QScratch::new());
            assert!(p.explained_sum() <= p.total_sum());
        }
        Err(_) => assert!(net == before, "a failed load changed the destination"),
    }
}
