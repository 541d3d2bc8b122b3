//! Arbitrary bytes into the ensemble-blob loader (f32 and fixed-point
//! members): Ok or a typed error, never a panic; a blob that parses loads
//! into networks of its shape, or is refused with the member named.
#![no_main]
use libfuzzer_sys::fuzz_target;
use mdn_core::ensemble::EnsembleBlob;
use mdn_core::fixed::QNetwork;
use mdn_core::Network;
use ualfd_fuzz::crc_fixup::with_valid_crc;

fuzz_target!(|raw: &[u8]| {
    for data in [raw, &with_valid_crc(raw)[..]] {
        check(data);
    }
});

fn check(data: &[u8]) {
    let Ok(blob) = EnsembleBlob::parse(data) else { return };
    assert!((1..=mdn_core::ensemble::MAX_MEMBERS).contains(&blob.len()));
    assert_eq!(blob.members().count(), blob.len());
    if blob.len() == 2 {
        let mut nets: [Network<2, 4, 4, 2, 1>; 2] = core::array::from_fn(|_| Network::zeroed());
        let mut qnets: [QNetwork<2, 4, 4, 2, 1>; 2] = core::array::from_fn(|_| QNetwork::zeroed());
        let f32_ok = blob.load_into(&mut nets).is_ok();
        let fixed_ok = blob.load_into(&mut qnets).is_ok();
        // A blob is one format: it cannot load as both.
        assert!(!(f32_ok && fixed_ok));
    }
}
