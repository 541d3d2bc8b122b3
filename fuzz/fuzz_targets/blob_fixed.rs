//! Arbitrary bytes into the fixed-point blob loader: Ok or a typed error,
//! never a panic; on error the destination is unchanged; an accepted blob
//! evaluates (integers, no error case) without panicking.
#![no_main]
use libfuzzer_sys::fuzz_target;
use mdn_core::fixed::blob::QSection;
use mdn_core::fixed::{QBlob, QNetwork, QScratch};

type Small = QNetwork<2, 4, 4, 2, 1>;

use ualfd_fuzz::crc_fixup::with_valid_crc;

fuzz_target!(|raw: &[u8]| {
    for data in [raw, &with_valid_crc(raw)[..]] {
        check(data);
    }
});

fn check(data: &[u8]) {
    if let Ok(blob) = QBlob::parse(data) {
        for s in QSection::ALL {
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
