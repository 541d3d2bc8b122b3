//! Regenerates `tests/golden/`: the paper-sized golden blob and the f32
//! golden vectors computed by this build of mdn-core.
//!
//! Usage: `cargo xtask golden [--out DIR]` (default `tests/golden/`).

use mdn_core::fixed::{QPaperNetwork, QScratch};
use mdn_core::Scratch;
use std::path::PathBuf;
use ualfd_test_vectors::golden::{format, Case, FixedCase};
use ualfd_test_vectors::golden_words::{fixed_prediction_words, prediction_words};
use ualfd_test_vectors::paper_net::{golden_inputs, golden_network};

/// Writes the golden files into `out` (default `tests/golden/`).
///
/// # Errors
/// The golden network cannot be serialised, or a file cannot be written.
pub fn run(out: Option<PathBuf>) -> Result<(), Box<dyn std::error::Error>> {
    let dir = out.unwrap_or_else(|| crate::repo::root().join("tests/golden"));
    std::fs::create_dir_all(&dir)?;
    let net = golden_network();
    let mut blob = vec![0u8; net.blob_len()?];
    net.write_blob(&mut blob)?;
    std::fs::write(dir.join("paper_f32.blob"), &blob)?;

    let mut scratch = Scratch::new();
    let cases: Vec<Case> = golden_inputs()
        .into_iter()
        .map(|x| Case {
            input: x.map(f32::to_bits),
            output: net.evaluate(&x, &mut scratch).ok().map(|p| prediction_words(&p)),
        })
        .collect();
    let header = "f32 golden vectors of tests/golden/paper_f32.blob (7 -> 256 -> 256, K = 10, D = 2)\n\
                  regenerate: cargo xtask golden\n\
                  input: 7 raw f32 bit patterns | output: pi[10] mu[10][2] var[10][2] mean[2] explained[2] unexplained[2], or ERR";
    std::fs::write(dir.join("paper_f32.txt"), format(&cases, header))?;
    println!("wrote paper_f32.blob ({} bytes) and {} cases to {}", blob.len(), cases.len(), dir.display());

    // The fixed-point twin: the same network quantised by the trainer, the
    // same inputs in Q16.16, the exact integer outputs.
    let (qblob, _) = mdn_train::quantise::quantise(&blob, None)?;
    std::fs::write(dir.join("paper_fixed.blob"), &qblob)?;
    let mut qnet = Box::new(QPaperNetwork::zeroed());
    qnet.load_into(&qblob)?;
    let mut qscratch = QScratch::new();
    let qcases: Vec<FixedCase> = golden_inputs()
        .into_iter()
        .map(|x| {
            let xq = x.map(mdn_core::fixed::q16_from_f32);
            Case {
                input: xq.map(|v| v as u32),
                output: Some(fixed_prediction_words(&qnet.evaluate(&xq, &mut qscratch))),
            }
        })
        .collect();
    let header =
        "fixed-point golden vectors of tests/golden/paper_fixed.blob (paper_f32.blob quantised by mdn_train::quantise)\n\
                  regenerate: cargo xtask golden\n\
                  input: 7 Q16.16 words (i32) | output: pi[10] (Q15) mu[10][2] (Q16.16) var[10][2] (Q32 u64: low high) \
                  mean[2] explained[2] unexplained[2]";
    std::fs::write(dir.join("paper_fixed.txt"), format(&qcases, header))?;
    println!("wrote paper_fixed.blob ({} bytes) and {} cases", qblob.len(), qcases.len());
    Ok(())
}
