//! The committed f32 golden vectors, checked bit for bit on the host (the
//! Cortex-M4F firmware in `qemu-m4/` checks the same file under QEMU).

use mdn_core::{PaperNetwork, Scratch};
use mdn_tests::golden::{self, Case};
use mdn_tests::golden_words::prediction_words;
use mdn_tests::paper_net::{golden_inputs, golden_network};

const BLOB: &[u8] = include_bytes!("../golden/paper_f32.blob");
const TEXT: &str = include_str!("../golden/paper_f32.txt");

#[test]
fn host_outputs_match_the_golden_file_bit_for_bit() {
    let mut net = Box::new(PaperNetwork::zeroed());
    net.load_into(BLOB).unwrap();
    let cases = golden::parse(TEXT).unwrap();
    assert!(cases.len() >= 50);
    assert!(cases.iter().any(|c| c.output.is_none()), "the file must hold failing (NaN/∞) cases too");
    let mut scratch = Scratch::new();
    for (i, Case { input, output }) in cases.iter().enumerate() {
        let got = net.evaluate(&input.map(f32::from_bits), &mut scratch).ok().map(|p| prediction_words(&p));
        assert_eq!(&got, output, "golden case {i}");
    }
}

#[test]
fn the_generator_reproduces_the_committed_files() {
    let net = golden_network();
    let mut bytes = vec![0u8; net.blob_len().unwrap()];
    net.write_blob(&mut bytes).unwrap();
    assert!(bytes == BLOB, "gen-golden would write a different blob: rerun it and commit");
    let inputs: Vec<[u32; 7]> = golden_inputs().iter().map(|x| x.map(f32::to_bits)).collect();
    let committed: Vec<[u32; 7]> = golden::parse(TEXT).unwrap().iter().map(|c| c.input).collect();
    assert_eq!(inputs, committed);
}

#[test]
fn parser_names_the_bad_line() {
    let err = golden::parse("# c\n00000000 | ERR\n").unwrap_err();
    assert!(err.contains("line 2"), "{err}");
    let err = golden::parse("nonsense\n").unwrap_err();
    assert!(err.contains("line 1"), "{err}");
}
