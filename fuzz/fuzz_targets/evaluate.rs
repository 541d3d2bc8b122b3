//! Arbitrary input bit patterns through the valid paper-sized golden
//! networks: the f32 evaluator returns finite outputs or a typed error; the
//! fixed-point evaluator returns weights that sum to 1 within its rounding.
#![no_main]
use libfuzzer_sys::fuzz_target;
use mdn_core::fixed::{QPaperNetwork, QScratch};
use mdn_core::{PaperNetwork, Scratch};
use std::sync::OnceLock;

static F32: OnceLock<Box<PaperNetwork>> = OnceLock::new();
static FIXED: OnceLock<Box<QPaperNetwork>> = OnceLock::new();

fuzz_target!(|data: &[u8]| {
    let f = F32.get_or_init(|| {
        let mut n = Box::new(PaperNetwork::zeroed());
        n.load_into(include_bytes!("../../tests/golden/paper_f32.blob")).unwrap();
        n
    });
    let q = FIXED.get_or_init(|| {
        let mut n = Box::new(QPaperNetwork::zeroed());
        n.load_into(include_bytes!("../../tests/golden/paper_fixed.blob")).unwrap();
        n
    });
    let mut words = [0u32; 7];
    for (w, c) in words.iter_mut().zip(data.chunks(4)) {
        let mut b = [0u8; 4];
        b[..c.len()].copy_from_slice(c);
        *w = u32::from_le_bytes(b);
    }
    if let Ok(p) = f.evaluate(&words.map(f32::from_bits), &mut Scratch::new()) {
        assert!(p.mixture.is_finite() && p.uncertainty.is_finite());
        assert!(p.uncertainty.explained_sum() >= 0.0 && p.uncertainty.unexplained_sum() > 0.0);
    }
    let p = q.evaluate(&words.map(|w| w as i32), &mut QScratch::new());
    let sum: u32 = p.weights.iter().sum();
    assert!(sum.abs_diff(32768) <= 6, "fixed-point weights sum to {sum}");
});
