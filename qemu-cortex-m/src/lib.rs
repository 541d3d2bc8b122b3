//! What the Cortex-M firmwares of this folder share: stack measurement by
//! painting, instruction counts by SysTick, the check of the integer kernel
//! against its portable reference, and the signed-blob checks. The
//! firmwares are `src/main.rs` (Cortex-M4, `mps2-an386`), `src/bin/mc.rs`
//! (MC dropout on the same Cortex-M4) and `src/bin/m0.rs` (Cortex-M0,
//! `microbit`).
#![no_std]

pub mod kernel_check;
pub mod signed_check;
pub mod stack;
pub mod systick;
