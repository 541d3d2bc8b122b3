//! What the host tests, the generators (`cargo xtask`) and the Cortex-M
//! firmware in `qemu-cortex-m/` share about the committed test vectors in
//! `tests/golden/`, so every side checks the same thing:
//!
//! * `no_std`: [`golden_words`] and [`replay_words`] pack predictions,
//!   sensor frames and telemetry into the files' 32-bit words, and
//!   [`rng::SplitMix64`] is the fully specified generator of every seeded
//!   input (golden network, WCET frames, fuzz seeds); [`signing`] is the
//!   signed-blob checks' test key.
//! * feature `std`: [`golden`] and [`replay`] read and write the text
//!   formats, [`paper_net`] builds the golden network, and [`c_tables`]
//!   writes the vectors as a C header for the C API's checks. A `build.rs` uses
//!   these as a build-dependency.
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

#[cfg(feature = "std")]
pub mod c_tables;
#[cfg(feature = "std")]
pub mod golden;
pub mod golden_words;
#[cfg(feature = "std")]
pub mod paper_net;
#[cfg(feature = "std")]
pub mod replay;
pub mod replay_words;
pub mod signing;
/// The workspace's one test generator, kept in mdn-core (which every user of
/// these vectors already imports).
pub mod rng {
    pub use mdn_core::__test_rng::SplitMix64;
}
