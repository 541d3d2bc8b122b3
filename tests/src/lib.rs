//! Shared helpers of the cross-crate tests and of the golden-file generators.
//!
//! Golden files live in `tests/golden/`; `cargo run -p mdn-tests --bin
//! gen-golden` rewrites them (see `tests/golden/README.md`). The parser and
//! the word packing are plain files that the Cortex-M firmware in `qemu-m4/`
//! includes by path, so host and target check the same thing.

pub mod golden;
#[path = "golden_words.rs"]
pub mod golden_words;
pub mod paper_net;
pub mod replay;
#[path = "replay_words.rs"]
pub mod replay_words;
