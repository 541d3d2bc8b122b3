//! Cortex-M0 firmware for QEMU `microbit` (nRF51822: ARMv6-M, no DSP, no FPU;
//! 256 KiB flash, 16 KiB RAM), the smallest ECU class: evaluates the
//! fixed-point golden network (weights in flash) on the golden inputs,
//! checks every output word against the host's, and reports instructions per
//! inference, stack and flash.
//!
//! The nRF51 has no SysTick, so instructions are counted with its TIMER0 at
//! 16 MHz: under `-icount shift=0` one instruction is 1 ns of virtual time,
//! so one timer tick is 62.5 instructions (the figure's resolution).
//!
//! Run: `./run.sh` (it builds this with `--bin m0 --target thumbv6m-none-eabi`).
//! Exit status is non-zero on any mismatch.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use mdn_core::fixed::{QPaperNetwork, QPrediction, QScratch};
use panic_semihosting as _;
use qemu_cortex_m::{signed_check, stack};
use ualfd_test_vectors::golden_words::fixed_prediction_words;

static QNET: QPaperNetwork = include!(concat!(env!("OUT_DIR"), "/paper_qnet.rs"));
type FixedCase = ([u32; 7], [u32; 80]);
static QCASES: &[FixedCase] = include!(concat!(env!("OUT_DIR"), "/golden_fixed_cases.rs"));

/// Stack bytes painted for the stack figure (of the 16 KiB of RAM).
const PAINT_BYTES: usize = 8 * 1024;
/// The nRF51's RAM starts here (memory-m0.x).
const RAM_START: usize = 0x2000_0000;

/// nRF51 TIMER0 (nRF51 Series Reference Manual, ch. 19), the registers used.
mod timer0 {
    const BASE: usize = 0x4000_8000;
    const TASKS_START: usize = BASE;
    const TASKS_CLEAR: usize = BASE + 0x00C;
    const TASKS_CAPTURE0: usize = BASE + 0x040;
    const MODE: usize = BASE + 0x504;
    const BITMODE: usize = BASE + 0x508;
    const PRESCALER: usize = BASE + 0x510;
    const CC0: usize = BASE + 0x540;

    fn write(reg: usize, v: u32) {
        // SAFETY: a TIMER0 register of the nRF51's memory map; nothing else
        // uses the peripheral.
        unsafe { core::ptr::write_volatile(reg as *mut u32, v) }
    }

    /// Timer mode, 32 bits, 16 MHz (prescaler 0), cleared and running.
    pub fn start() {
        write(MODE, 0);
        write(BITMODE, 3);
        write(PRESCALER, 0);
        write(TASKS_CLEAR, 1);
        write(TASKS_START, 1);
    }

    /// The counter now (16 MHz ticks).
    pub fn now() -> u32 {
        write(TASKS_CAPTURE0, 1);
        // SAFETY: CC[0] of TIMER0, as above.
        unsafe { core::ptr::read_volatile(CC0 as *const u32) }
    }
}

/// Timer ticks (16 MHz) per 1000 instructions at 1 ns per instruction.
const TICKS_PER_KILO_INSTRUCTION: u32 = 16;

/// Instructions of `f`, from TIMER0 (resolution 62.5 instructions).
fn instructions<R>(f: impl FnOnce() -> R) -> (R, u32) {
    let start = timer0::now();
    let r = f();
    let ticks = timer0::now().wrapping_sub(start);
    (r, ticks * 1000 / TICKS_PER_KILO_INSTRUCTION)
}

/// `n` iterations of a two-instruction loop (`subs`, `bne`): 2·n
/// instructions, to check the timer's conversion.
#[inline(never)]
fn two_instruction_loop(n: u32) {
    // SAFETY: register-only arithmetic on a scratch register; no memory access.
    unsafe {
        core::arch::asm!("1:", "subs {0}, #1", "bne 1b", inout(reg) n => _, options(nomem, nostack));
    }
}

/// The fixed-point forward pass.
#[inline(never)]
fn infer_fixed(x: &[i32; 7], scratch: &mut QScratch<256, 256>) -> QPrediction<10, 2> {
    QNET.evaluate(core::hint::black_box(x), scratch)
}

/// [`infer_fixed`] with its scratch on the stack (for the stack figure).
#[inline(never)]
fn infer_fixed_own_scratch(x: &[i32; 7]) -> QPrediction<10, 2> {
    let mut scratch = QScratch::new();
    infer_fixed(x, core::hint::black_box(&mut scratch))
}

#[entry]
fn main() -> ! {
    timer0::start();
    hprintln!("target: thumbv6m-none-eabi (Cortex-M0, microbit)");

    // 0. The count is right: a loop of known length measures as its length
    // (within the timer's resolution and the call's few instructions).
    const LOOP: u32 = 100_000;
    let counted = instructions(|| two_instruction_loop(core::hint::black_box(LOOP))).1;
    let calibrated = counted.abs_diff(2 * LOOP) <= 2 * LOOP / 1000;
    hprintln!("timer check: a loop of {} instructions counts {} (within 0.1 %: {})", 2 * LOOP, counted, calibrated);

    // 1. Golden check, bit for bit.
    let mut scratch = QScratch::new();
    let mut failures = 0u32;
    for (i, (input, want)) in QCASES.iter().enumerate() {
        let got = fixed_prediction_words(&infer_fixed(&input.map(|w| w as i32), &mut scratch));
        if got != *want {
            failures += 1;
            hprintln!("MISMATCH fixed golden case {}", i);
        }
    }
    hprintln!("fixed golden: {}/{} cases bit-exact", QCASES.len() as u32 - failures, QCASES.len());

    // 2. Instructions per inference: median over the golden inputs.
    let mut counts = [0u32; 64];
    let n = QCASES.len().min(counts.len());
    for (c, (input, _)) in counts.iter_mut().zip(QCASES.iter()) {
        let x = input.map(|w| w as i32);
        *c = instructions(|| infer_fixed(&x, &mut scratch)).1;
    }
    let counts = &mut counts[..n];
    counts.sort_unstable();
    let (median, lo, hi) = (counts[n / 2], counts[0], counts[n - 1]);
    let macs = QPaperNetwork::MACS as u32;
    let per_mac = (median as u64 * 100 + macs as u64 / 2) / macs as u64;
    hprintln!(
        "fixed inference: median {} instructions (min {}, max {}) for {} multiply-adds = {}.{:02} instructions/MAC",
        median,
        lo,
        hi,
        macs,
        per_mac / 100,
        per_mac % 100
    );

    // 3. Stack of one inference, its scratch included.
    let x = QCASES[0].0.map(|w| w as i32);
    let used = stack::measure(PAINT_BYTES, || {
        let _ = core::hint::black_box(infer_fixed_own_scratch(&x));
    });
    hprintln!(
        "fixed stack: {} bytes for one inference (scratch {} bytes inside)",
        used,
        QScratch::<256, 256>::SIZE_BYTES
    );

    // 4. Signed blobs: RFC 8032, a 4 KiB payload signed, the refusals.
    let signed_blobs = [signed_check::SignedBlob {
        name: "4 KiB payload",
        signed: include_bytes!(concat!(env!("OUT_DIR"), "/signed_4k.blob")),
        tampered: include_bytes!(concat!(env!("OUT_DIR"), "/signed_4k_tampered.blob")),
    }];
    // The verification's stack is deeper than an inference's: paint all the
    // free RAM below the stack pointer but the lowest KiB (the firmware's
    // static RAM is 8 bytes at the bottom of the 16 KiB).
    let free = (cortex_m::register::msp::read() as usize).saturating_sub(RAM_START + 1024);
    let signed_failures = signed_check::run(&signed_blobs, free, &mut |f| instructions(f).1);

    // Half the RAM at most, so the stack leaves room for an application.
    if failures == 0 && signed_failures == 0 && calibrated && used <= 8192 {
        hprintln!("qemu-m0: PASS");
        debug::exit(debug::EXIT_SUCCESS);
    } else {
        hprintln!("qemu-m0: FAIL");
        debug::exit(debug::EXIT_FAILURE);
    }
    // Semihosting exit does not return under QEMU; wait here if it ever does.
    loop {
        cortex_m::asm::wfi();
    }
}
