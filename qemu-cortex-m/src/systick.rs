//! Instruction counts on the Cortex-M4 firmwares (`mps2-an386`) by SysTick,
//! and the small arithmetic their reports share.

use cortex_m::peripheral::{syst::SystClkSource, SYST};

/// With `-icount shift=0` QEMU runs one instruction per ns and the an386's
/// 25 MHz SysTick decrements once per 40 instructions.
pub const INSTRUCTIONS_PER_TICK: u32 = 40;

/// Starts SysTick free-running from the core clock over its full 24 bits.
pub fn start(syst: &mut SYST) {
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(0x00FF_FFFF);
    syst.enable_counter();
}

/// Runs `f` and counts its SysTick ticks (resolution: one tick, i.e.
/// [`INSTRUCTIONS_PER_TICK`] instructions; spans up to 2²⁴ ticks, 671
/// million instructions).
pub fn instructions<R>(syst: &mut SYST, f: impl FnOnce() -> R) -> (R, u32) {
    syst.clear_current();
    let start = SYST::get_current();
    let r = f();
    let end = SYST::get_current();
    // SysTick counts down from 0xFF_FFFF; the spans measured are shorter.
    (r, start.wrapping_sub(end) & 0x00FF_FFFF)
}

/// `a / b` in hundredths, rounded to nearest.
pub fn hundredths(a: u32, b: u32) -> u32 {
    ((a as u64 * 100 + b as u64 / 2) / b as u64) as u32
}

/// Median (and min, max) of `counts`, which it sorts; `counts` must not be
/// empty.
pub fn spread(counts: &mut [u32]) -> (u32, u32, u32) {
    counts.sort_unstable();
    let n = counts.len();
    (counts[n / 2], counts[0], counts[n - 1])
}
