//! Cortex-M4F firmware for QEMU `mps2-an386`: evaluates the paper-sized
//! network (weights in flash) on the golden inputs, checks every output bit
//! against the host's, and reports instructions per inference and stack use.
//!
//! Run: `./run.sh` (or `cargo run --release` in this folder). Exit status is
//! non-zero on any mismatch.
#![no_std]
#![no_main]

use cortex_m::peripheral::{syst::SystClkSource, SYST};
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use mdn_core::{kernel, PaperNetwork, Scratch};
use panic_semihosting as _;

#[path = "../../tests/src/golden_words.rs"]
mod golden_words;
mod stack;

static NET: PaperNetwork = include!(concat!(env!("OUT_DIR"), "/paper_net.rs"));
type GoldenCase = ([u32; 7], Option<[u32; 56]>);
static CASES: &[GoldenCase] = include!(concat!(env!("OUT_DIR"), "/golden_cases.rs"));

/// With `-icount shift=0` QEMU runs one instruction per ns and the an386's
/// 25 MHz SysTick decrements once per 40 instructions.
const INSTRUCTIONS_PER_TICK: u32 = 40;

/// Counts instructions of `f` by SysTick (resolution: one tick).
fn instructions<R>(syst: &mut SYST, f: impl FnOnce() -> R) -> (R, u32) {
    syst.clear_current();
    let start = SYST::get_current();
    let r = f();
    let end = SYST::get_current();
    // SysTick counts down from 0xFF_FFFF; spans used here are far shorter.
    (r, start.wrapping_sub(end) & 0x00FF_FFFF)
}

#[inline(never)]
fn infer(x: &[f32; 7]) -> Result<mdn_core::Prediction<10, 2>, mdn_core::Error> {
    let mut scratch = Scratch::new();
    NET.evaluate(core::hint::black_box(x), &mut scratch)
}

#[entry]
fn main() -> ! {
    let mut cp = cortex_m::Peripherals::take().unwrap();
    cp.SYST.set_clock_source(SystClkSource::Core);
    cp.SYST.set_reload(0x00FF_FFFF);
    cp.SYST.enable_counter();
    let syst = &mut cp.SYST;

    // 1. Golden check, bit for bit.
    let mut failures = 0u32;
    for (i, (input, want)) in CASES.iter().enumerate() {
        let x = input.map(f32::from_bits);
        let got = infer(&x).ok().map(|p| golden_words::prediction_words(&p));
        if got != *want {
            failures += 1;
            hprintln!("MISMATCH golden case {}", i);
        }
    }
    hprintln!("golden: {}/{} cases bit-exact", CASES.len() as u32 - failures, CASES.len());

    // 2. Instructions per inference (median over the finite golden inputs).
    let mut counts = [0u32; 64];
    let mut n = 0;
    for (input, want) in CASES.iter() {
        if want.is_some() && n < counts.len() {
            let x = input.map(f32::from_bits);
            let (_, ticks) = instructions(syst, || infer(&x));
            counts[n] = ticks * INSTRUCTIONS_PER_TICK;
            n += 1;
        }
    }
    let counts = &mut counts[..n];
    counts.sort_unstable();
    let median = counts[n / 2];
    let macs = PaperNetwork::MACS as u32;
    hprintln!(
        "inference: median {} instructions (min {}, max {}) for {} multiply-adds = {}.{:02} instructions/MAC",
        median,
        counts[0],
        counts[n - 1],
        macs,
        median / macs,
        (median % macs) * 100 / macs
    );

    // 3. The 256x256 layer-2 kernel alone.
    let h1 = [0.5f32; 256];
    let mut h2 = [0.0f32; 256];
    let (_, ticks) = instructions(syst, || {
        kernel::dense(&NET.w2, &NET.b2, core::hint::black_box(&h1), &mut h2);
        core::hint::black_box(&h2);
    });
    let k = ticks * INSTRUCTIONS_PER_TICK;
    hprintln!("kernel 256x256 dense: {} instructions = {}.{:02} instructions/MAC", k, k / 65536, (k % 65536) * 100 / 65536);

    // 4. Stack used by one inference, scratch included (stack painting).
    let x = CASES[0].0.map(f32::from_bits);
    let used = stack::measure(|| {
        let _ = core::hint::black_box(infer(&x));
    });
    hprintln!("stack: {} bytes for one inference (scratch {} bytes inside)", used, Scratch::<256, 256>::SIZE_BYTES);

    // 5. Non-finite input is a typed error, never NaN.
    let nan_ok = infer(&[f32::NAN; 7]).is_err() && infer(&[f32::INFINITY; 7]).is_err();
    hprintln!("non-finite inputs rejected: {}", nan_ok);

    if failures == 0 && nan_ok && used <= 8192 {
        hprintln!("qemu-m4: PASS");
        debug::exit(debug::EXIT_SUCCESS);
    } else {
        hprintln!("qemu-m4: FAIL");
        debug::exit(debug::EXIT_FAILURE);
    }
    loop {}
}
