//! The fixed-point path on the host: the committed integer golden vectors bit
//! for bit (qemu-cortex-m checks the same file on Cortex-M4, hard- and soft-float),
//! agreement with the f32 path, and the strictness of the version-2 loader.

use mdn_core::fixed::blob::QSection;
use mdn_core::fixed::{q16_from_f32, q16_to_f64, q32_to_f64, QBlob, QPaperNetwork, QScratch};
use mdn_core::{Blob, BlobError, Field, PaperNetwork, Scratch};
use mdn_train::quantise::quantise;
use ualfd_test_vectors::golden::{self, FixedCase};
use ualfd_test_vectors::golden_words::fixed_prediction_words;
use ualfd_test_vectors::paper_net::golden_inputs;

const F32_BLOB: &[u8] = include_bytes!("../golden/paper_f32.blob");
const BLOB: &[u8] = include_bytes!("../golden/paper_fixed.blob");
const TEXT: &str = include_str!("../golden/paper_fixed.txt");

fn qnet() -> Box<QPaperNetwork> {
    let mut net = Box::new(QPaperNetwork::zeroed());
    net.load_into(BLOB).unwrap();
    net
}

#[test]
fn host_outputs_match_the_fixed_golden_file_bit_for_bit() {
    let net = qnet();
    let cases: Vec<FixedCase> = golden::parse_words(TEXT).unwrap();
    assert!(cases.len() >= 50);
    let mut scratch = QScratch::new();
    for (i, c) in cases.iter().enumerate() {
        let got = fixed_prediction_words(&net.evaluate(&c.input.map(|w| w as i32), &mut scratch));
        assert_eq!(Some(got), c.output, "fixed golden case {i}");
    }
}

#[test]
fn the_quantiser_reproduces_the_committed_blob_and_inputs() {
    let (bytes, report) = quantise(F32_BLOB, None).unwrap();
    assert!(bytes == BLOB, "`cargo xtask golden` would write a different fixed blob: rerun it and commit");
    assert_eq!(report.bytes, BLOB.len());
    let inputs: Vec<[u32; 7]> = golden_inputs().iter().map(|x| x.map(|v| q16_from_f32(v) as u32)).collect();
    let committed: Vec<[u32; 7]> = golden::parse_words::<7, 80>(TEXT).unwrap().iter().map(|c| c.input).collect();
    assert_eq!(inputs, committed);
}

#[test]
fn fixed_point_agrees_with_f32_on_the_golden_inputs() {
    let mut f = Box::new(PaperNetwork::zeroed());
    f.load_into(F32_BLOB).unwrap();
    let q = qnet();
    let (mut fs, mut qs) = (Scratch::new(), QScratch::new());
    let mut checked = 0;
    for x in golden_inputs() {
        let Ok(p) = f.evaluate(&x, &mut fs) else { continue };
        // Inputs far outside Q16.16 saturate differently from f32's clamp.
        if x.iter().any(|v| v.abs() > 1000.0) {
            continue;
        }
        let pq = q.evaluate(&x.map(q16_from_f32), &mut qs);
        for d in 0..2 {
            let err = (q16_to_f64(pq.mean[d]) - p.uncertainty.mean[d] as f64).abs();
            assert!(err < 0.01 * p.uncertainty.mean[d].abs().max(0.1) as f64 + 2e-3, "mean[{d}] {err}");
        }
        let ln_f = (p.uncertainty.explained_sum() as f64).ln();
        let ln_q = q32_to_f64(pq.explained_sum()).ln();
        assert!((ln_f - ln_q).abs() < 0.1, "ln explained {ln_f} vs {ln_q}");
        let ln_fu = (p.uncertainty.unexplained_sum() as f64).ln();
        let ln_qu = q32_to_f64(pq.unexplained_sum()).ln();
        assert!((ln_fu - ln_qu).abs() < 0.02, "ln unexplained {ln_fu} vs {ln_qu}");
        checked += 1;
    }
    assert!(checked >= 45, "{checked}");
}

#[test]
fn every_truncation_and_sampled_bit_flips_are_rejected() {
    for n in 0..BLOB.len() {
        assert!(QBlob::parse(&BLOB[..n]).is_err(), "truncation to {n} bytes accepted");
    }
    let mut bytes = BLOB.to_vec();
    let bits = bytes.len() * 8;
    for i in 0..3000usize {
        let bit = (i.wrapping_mul(2_654_435_761) ^ (i >> 3)) % bits;
        bytes[bit / 8] ^= 1 << (bit % 8);
        assert!(QBlob::parse(&bytes).is_err(), "flip of bit {bit} accepted");
        bytes[bit / 8] ^= 1 << (bit % 8);
    }
    assert!(QBlob::parse(&bytes).is_ok());
}

#[test]
fn each_loader_refuses_the_other_format() {
    assert_eq!(QBlob::parse(F32_BLOB).unwrap_err(), BlobError::UnsupportedVersion { found: 1 });
    assert_eq!(Blob::parse(BLOB).unwrap_err(), BlobError::UnsupportedVersion { found: 2 });
}

#[test]
fn a_layer_that_could_overflow_is_rejected() {
    // No network is built around the check: from_parts makes the loader's
    // (mdn-core's tests compare the two error by error).
    let mut p = Box::new(qnet().to_parts());
    // Max out one row of layer 2: Σ|w|·2^15 far above 2^31.
    for row in p.w2_output_major.iter_mut().take(8) {
        row[0] = i16::MAX;
    }
    let e = QPaperNetwork::from_parts((*p).clone()).unwrap_err();
    assert!(matches!(e, BlobError::InvalidField(Field::Overflow { section: QSection::W2, output: 0..8 })), "{e}");
    let mut p = Box::new(qnet().to_parts());
    p.e1[3] = 25;
    let e = QPaperNetwork::from_parts(*p).unwrap_err();
    assert_eq!(e, BlobError::InvalidField(Field::FixedPoint { section: QSection::E1, index: 3, value: 25 }));
    assert_eq!(e.to_string(), "blob value out of range: fixed-point e1[3] = 25 (out of the section's range)");
    // And the untouched network round-trips to the same bytes.
    let net = qnet();
    let mut out = vec![0u8; net.blob_len().unwrap()];
    let n = net.write_blob(&mut out).unwrap();
    assert!(out[..n] == *BLOB);
    let mut dest = Box::new(QPaperNetwork::zeroed());
    let before = dest.clone();
    assert!(dest.load_into(&BLOB[..100]).is_err());
    assert_eq!(dest, before, "a failed load leaves the destination untouched");
}

#[test]
fn extreme_inputs_never_panic_and_give_finite_integers() {
    let net = qnet();
    let mut s = QScratch::new();
    for x in [[i32::MIN; 7], [i32::MAX; 7], [0; 7], [i32::MIN, i32::MAX, 0, -1, 1, i32::MAX, i32::MIN]] {
        let p = net.evaluate(&x, &mut s);
        let sum: u32 = p.weights.iter().sum();
        assert!(sum.abs_diff(32768) <= 6, "weights sum {sum}");
        assert!(p.explained_sum() <= p.total_sum());
    }
}
