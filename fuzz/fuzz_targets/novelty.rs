//! Arbitrary bytes into the novelty-blob loaders (every signal, f32 and
//! integer): Ok or a typed error, never a panic; an accepted signal scores
//! without panicking, and an f32 score is never negative or NaN.
#![no_main]
use libfuzzer_sys::fuzz_target;
use mdn_core::novelty::blob::NoveltyBlob;
use mdn_core::novelty::{Coreset, FeatureDensity, QCoreset, QFeatureDensity};
use ualfd_fuzz::crc_fixup::with_valid_crc;

fuzz_target!(|raw: &[u8]| {
    for data in [raw, &with_valid_crc(raw)[..]] {
        check(data);
    }
});

fn check(data: &[u8]) {
    if let Ok(b) = NoveltyBlob::parse(data) {
        let _ = b.words().count();
    }
    let ok = |s: f32| assert!(s >= 0.0, "score {s}");
    if let Ok(c) = Coreset::<2, 8>::from_blob(data) {
        if let Ok(s) = c.distance_sq(&[0.5, -3.0]) {
            ok(s);
        }
    }
    if let Ok(d) = FeatureDensity::<4, 2, 2>::from_blob(data) {
        if let Ok(s) = d.score(&[0.1, -0.9, 0.5, 0.0]) {
            ok(s);
        }
    }
    if let Ok(c) = QCoreset::<2, 8>::from_blob(data) {
        let _ = c.distance_sq_q32(&[1 << 16, i32::MIN]);
    }
    if let Ok(d) = QFeatureDensity::<4, 2, 2>::from_blob(data) {
        let _ = d.score_q32(&[i16::MAX, i16::MIN, 0, 100]);
    }
}
