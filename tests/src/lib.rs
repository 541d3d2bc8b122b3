//! Cross-crate end-to-end tests; the tests themselves are in `tests/tests/`.
//!
//! The golden files live in `tests/golden/` (see its README): their formats
//! and the golden network are the `ualfd-test-vectors` crate (`tests/vectors/`),
//! shared with the Cortex-M firmware in `qemu-cortex-m/`; `cargo xtask golden` and
//! `cargo xtask replay` regenerate them.
