//! Arbitrary bytes into the f32 blob loader: it must return Ok or a typed
//! error, never panic; on error the destination must be unchanged; a blob it
//! accepts must evaluate to finite outputs or a typed error.
#![no_main]
use libfuzzer_sys::fuzz_target;
use mdn_core::{Blob, DynNetwork, Network, Scratch};

type Small = Network<2, 4, 4, 2, 1>;

use ualfd_fuzz::crc_fixup::with_valid_crc;

fuzz_target!(|raw: &[u8]| {
    for data in [raw, &with_valid_crc(raw)[..]] {
        check(data);
    }
});

fn check(data: &[u8]) {
    if let Ok(blob) = Blob::parse(data) {
        let header = *blob.header();
        let values: Vec<f32> = blob.values().collect();
        if let Ok(net) = DynNetwork::new(&header, &values) {
            assert!(net.scratch_len() > 0);
        }
    }
    let mut net = Box::new(Small::zeroed());
    let before = net.clone();
    match net.load_into(data) {
        Ok(()) => {
            if let Ok(p) = net.evaluate(&[0.5, -1.0], &mut Scratch::new()) {
                assert!(p.mixture.is_finite() && p.uncertainty.is_finite());
            }
        }
        Err(_) => assert!(net == before, "a failed load changed the destination"),
    }
}
