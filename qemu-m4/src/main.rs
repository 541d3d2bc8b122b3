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
use mdn_core::fixed::{QPaperNetwork, QPrediction, QScratch};
use mdn_core::{kernel, PaperNetwork, Scratch};
use panic_semihosting as _;

#[path = "../../tests/src/golden_words.rs"]
mod golden_words;
mod stack;

static NET: PaperNetwork = include!(concat!(env!("OUT_DIR"), "/paper_net.rs"));
type GoldenCase = ([u32; 7], Option<[u32; 56]>);
static CASES: &[GoldenCase] = include!(concat!(env!("OUT_DIR"), "/golden_cases.rs"));
static QNET: QPaperNetwork = include!(concat!(env!("OUT_DIR"), "/paper_qnet.rs"));
type FixedCase = ([u32; 7], [u32; 80]);
static QCASES: &[FixedCase] = include!(concat!(env!("OUT_DIR"), "/golden_fixed_cases.rs"));

/// The float ABI of this build: the same source runs hard- and soft-float.
const TARGET: &str =
    if cfg!(target_abi = "eabihf") { "thumbv7em-none-eabihf (FPU)" } else { "thumbv7em-none-eabi (soft-float)" };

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

/// `a / b` in hundredths, rounded to nearest.
fn hundredths(a: u32, b: u32) -> u32 {
    ((a as u64 * 100 + b as u64 / 2) / b as u64) as u32
}

#[inline(never)]
#[no_mangle]
pub fn infer(x: &[f32; 7]) -> Result<mdn_core::Prediction<10, 2>, mdn_core::Error> {
    let mut scratch = Scratch::new();
    NET.evaluate(core::hint::black_box(x), &mut scratch)
}

/// The fixed-point forward pass: no floating-point operation inside (CI
/// checks this function's soft-float build for `__aeabi_f*`/`__aeabi_d*`).
#[inline(never)]
#[no_mangle]
pub fn infer_fixed(x: &[i32; 7], scratch: &mut QScratch<256, 256>) -> QPrediction<10, 2> {
    QNET.evaluate(core::hint::black_box(x), scratch)
}

/// [`infer_fixed`] with its scratch on the stack (for the stack figure).
#[inline(never)]
fn infer_fixed_own_scratch(x: &[i32; 7]) -> QPrediction<10, 2> {
    let mut scratch = QScratch::new();
    infer_fixed(x, core::hint::black_box(&mut scratch))
}

/// Median (and min, max) of `counts`.
fn spread(counts: &mut [u32]) -> (u32, u32, u32) {
    counts.sort_unstable();
    let n = counts.len();
    (counts[n / 2], counts[0], counts[n - 1])
}

#[entry]
fn main() -> ! {
    let mut cp = cortex_m::Peripherals::take().unwrap();
    cp.SYST.set_clock_source(SystClkSource::Core);
    cp.SYST.set_reload(0x00FF_FFFF);
    cp.SYST.enable_counter();
    let syst = &mut cp.SYST;

    hprintln!("target: {}", TARGET);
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
        hundredths(median, macs) / 100,
        hundredths(median, macs) % 100
    );

    // 3. Where the instructions go: each stage of the forward pass alone.
    let z = [0.25f32; 7];
    let mut h1 = [0.0f32; 256];
    let mut h2 = [0.0f32; 256];
    let (_, l1) =
        instructions(syst, || kernel::dense_tanh(NET.w1.as_flattened(), &NET.b1, core::hint::black_box(&z), &mut h1));
    let (_, l2) =
        instructions(syst, || kernel::dense_tanh(NET.w2.as_flattened(), &NET.b2, core::hint::black_box(&h1), &mut h2));
    let (_, l2_plain) =
        instructions(syst, || kernel::dense(NET.w2.as_flattened(), &NET.b2, core::hint::black_box(&h1), &mut h2));
    let mut logits = [0.0f32; 10];
    let mut heads = [[0.0f32; 2]; 20];
    let (_, hd) = instructions(syst, || {
        let h2 = core::hint::black_box(&h2);
        kernel::dense(NET.logit_w.as_flattened(), &NET.logit_b, h2, &mut logits);
        kernel::dense(
            NET.mean_w.as_flattened().as_flattened(),
            NET.mean_b.as_flattened(),
            h2,
            heads[..10].as_flattened_mut(),
        );
        kernel::dense(
            NET.var_w.as_flattened().as_flattened(),
            NET.var_b.as_flattened(),
            h2,
            heads[10..].as_flattened_mut(),
        );
    });
    core::hint::black_box((&logits, &heads));
    let per_mac = |ticks: u32, macs: u32| {
        let i = ticks * INSTRUCTIONS_PER_TICK;
        (i, hundredths(i, macs) / 100, hundredths(i, macs) % 100)
    };
    let (i, a, b) = per_mac(l1, 7 * 256);
    hprintln!("stage layer 1 (7x256 + tanh): {} instructions, {}.{:02}/MAC", i, a, b);
    let (i, a, b) = per_mac(l2, 256 * 256);
    hprintln!("stage layer 2 (256x256 + tanh): {} instructions, {}.{:02}/MAC", i, a, b);
    let (i, a, b) = per_mac(l2_plain, 256 * 256);
    hprintln!("kernel 256x256 dense (no tanh): {} instructions, {}.{:02}/MAC", i, a, b);
    let (i, a, b) = per_mac(hd, 256 * 50);
    hprintln!("stage heads (256x50): {} instructions, {}.{:02}/MAC", i, a, b);

    // 4. Stack used by one inference, scratch included (stack painting).
    let x = CASES[0].0.map(f32::from_bits);
    let used = stack::measure(|| {
        let _ = core::hint::black_box(infer(&x));
    });
    hprintln!("stack: {} bytes for one inference (scratch {} bytes inside)", used, Scratch::<256, 256>::SIZE_BYTES);

    // 5. Non-finite input is a typed error, never NaN.
    let nan_ok = infer(&[f32::NAN; 7]).is_err() && infer(&[f32::INFINITY; 7]).is_err();
    hprintln!("non-finite inputs rejected: {}", nan_ok);

    // 6. The fixed-point path: golden vectors bit for bit, instructions, stack.
    let mut qscratch = QScratch::new();
    let mut qfailures = 0u32;
    for (i, (input, want)) in QCASES.iter().enumerate() {
        let got = golden_words::fixed_prediction_words(&infer_fixed(&input.map(|w| w as i32), &mut qscratch));
        if got != *want {
            qfailures += 1;
            hprintln!("MISMATCH fixed golden case {}", i);
        }
    }
    hprintln!("fixed golden: {}/{} cases bit-exact", QCASES.len() as u32 - qfailures, QCASES.len());
    let mut qcounts = [0u32; 64];
    let qn = QCASES.len().min(qcounts.len());
    for (c, (input, _)) in qcounts.iter_mut().zip(QCASES.iter()) {
        let x = input.map(|w| w as i32);
        let (_, ticks) = instructions(syst, || infer_fixed(&x, &mut qscratch));
        *c = ticks * INSTRUCTIONS_PER_TICK;
    }
    let (qmedian, qmin, qmax) = spread(&mut qcounts[..qn]);
    hprintln!(
        "fixed inference: median {} instructions (min {}, max {}) = {}.{:02} instructions/MAC",
        qmedian,
        qmin,
        qmax,
        hundredths(qmedian, macs) / 100,
        hundredths(qmedian, macs) % 100
    );
    let zq = [1000i16; 7];
    let mut acc = [0i32; 256];
    let hq = [1000i16; 256];
    let (_, k1) = instructions(syst, || {
        mdn_core::fixed::kernel::dense_q(QNET.w2.as_flattened(), &QNET.b2, core::hint::black_box(&hq), &mut acc)
    });
    core::hint::black_box((&zq, &acc));
    let (i, a, b) = per_mac(k1, 256 * 256);
    hprintln!("fixed kernel 256x256 dense (i16 x i16 -> i32): {} instructions, {}.{:02}/MAC", i, a, b);
    let qx = QCASES[0].0.map(|w| w as i32);
    let qused = stack::measure(|| {
        let _ = core::hint::black_box(infer_fixed_own_scratch(&qx));
    });
    hprintln!(
        "fixed stack: {} bytes for one inference (scratch {} bytes inside)",
        qused,
        QScratch::<256, 256>::SIZE_BYTES
    );

    if failures == 0 && qfailures == 0 && nan_ok && used <= 8192 && qused <= 8192 {
        hprintln!("qemu-m4: PASS");
        debug::exit(debug::EXIT_SUCCESS);
    } else {
        hprintln!("qemu-m4: FAIL");
        debug::exit(debug::EXIT_FAILURE);
    }
    // Semihosting exit does not return under QEMU; wait here if it ever does.
    loop {
        cortex_m::asm::wfi();
    }
}
