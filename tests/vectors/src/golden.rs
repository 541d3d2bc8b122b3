//! The f32 golden-vector file: a paper-sized network with seeded random
//! weights, a set of raw inputs, and the exact outputs `mdn-core` computes.
//!
//! Text format, one case per line (`#` starts a comment):
//!
//! ```text
//! <7 input words> | <56 output words>
//! ```
//!
//! Every word is the 8-hex-digit bit pattern of an `f32`. The output words
//! are, in order: π (K = 10), μ (K·D = 20, `[k][d]`), Σ (20), mean (2),
//! explained (2), unexplained (2). A case whose evaluation fails is written
//! with the single output word `ERR`.
//!
//! Feature `std`: the generators and `qemu-cortex-m/build.rs` use it.

use std::fmt::Write as _;

/// Input words per case.
pub const INPUT_WORDS: usize = 7;
/// Output words per case.
pub const OUTPUT_WORDS: usize = 56;

/// Output words per case of the fixed-point file: π (10), μ (20), Σ (20
/// `u64` as low, high words: 40), mean (2), explained (2 × 2), unexplained
/// (2 × 2).
pub const FIXED_OUTPUT_WORDS: usize = 80;

/// One golden case (`I` input words, `O` output words).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Case<const I: usize = INPUT_WORDS, const O: usize = OUTPUT_WORDS> {
    /// Raw input bit patterns.
    pub input: [u32; I],
    /// Output bit patterns, or `None` when evaluation must fail.
    pub output: Option<[u32; O]>,
}

/// A case of the fixed-point file: Q16.16 inputs, integer outputs.
pub type FixedCase = Case<INPUT_WORDS, FIXED_OUTPUT_WORDS>;

/// Parses an f32 golden file; the error names the line.
pub fn parse(text: &str) -> Result<Vec<Case>, String> {
    parse_words(text)
}

/// Parses a golden file with `I` input and `O` output words per case.
pub fn parse_words<const I: usize, const O: usize>(text: &str) -> Result<Vec<Case<I, O>>, String> {
    let mut cases = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let err = |what: &str| format!("golden file line {}: {what}", n + 1);
        let (a, b) = line.split_once('|').ok_or_else(|| err("missing '|'"))?;
        let input = words::<I>(a).ok_or_else(|| err("bad input words"))?;
        let output = match b.trim() {
            "ERR" => None,
            b => Some(words::<O>(b).ok_or_else(|| err("bad output words"))?),
        };
        cases.push(Case { input, output });
    }
    Ok(cases)
}

fn words<const N: usize>(s: &str) -> Option<[u32; N]> {
    let v: Vec<u32> = s.split_whitespace().map(|w| u32::from_str_radix(w, 16).ok()).collect::<Option<_>>()?;
    v.try_into().ok()
}

/// Formats cases as a golden file with a header comment.
pub fn format<const I: usize, const O: usize>(cases: &[Case<I, O>], header: &str) -> String {
    let mut s = String::new();
    for l in header.lines() {
        let _ = writeln!(s, "# {l}");
    }
    for c in cases {
        for w in c.input {
            let _ = write!(s, "{w:08x} ");
        }
        s.push('|');
        match &c.output {
            None => s.push_str(" ERR"),
            Some(o) => {
                for w in o {
                    let _ = write!(s, " {w:08x}");
                }
            }
        }
        s.push('\n');
    }
    s
}
