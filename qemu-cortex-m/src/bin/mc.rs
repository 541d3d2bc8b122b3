//! MC dropout on the Cortex-M4 (`mps2-an386`, hard- and soft-float), as the
//! distribution-shift study's MC-dropout gate runs it: every tick the MDN
//! that steers (the golden paper network, K = 10) and beside it the passes
//! of the shipped density network (K = 1, `models/mdn_k1.blob`) with fresh
//! inverted-dropout masks (`mdn_core::mc_dropout`). Checks the passes'
//! statistics bit for bit against the host's on the first finite golden
//! inputs (one mask stream over them, as build.rs ran it) and reports
//! instructions per tick against one inference in the same run, stack and
//! flash.
//!
//! A firmware of its own: the main one's flash (`src/main.rs`) has no room
//! for a fourth network shape. The cost of a pass does not depend on the
//! weights, nor on the masks but for the branch that keeps or drops a unit.
//!
//! Run: `./run.sh` (it builds this with `--bin mc` for both M4 targets).
//! Exit status is non-zero on any mismatch.
#![no_std]
#![no_main]

use core::num::NonZeroU16;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use mdn_core::mc_dropout::{self, DropoutMasks, McPrediction};
use mdn_core::{Error, PaperNetwork, Prediction, Scratch};
use panic_semihosting as _;
use qemu_cortex_m::stack;
use qemu_cortex_m::systick::{hundredths, instructions, spread, INSTRUCTIONS_PER_TICK};

static NET: PaperNetwork = include!(concat!(env!("OUT_DIR"), "/paper_net.rs"));
type McNetwork = mdn_core::Network<7, 256, 256, 1, 2>;
static MC_NET: McNetwork = include!(concat!(env!("OUT_DIR"), "/mc_net.rs"));
/// `(keep, passes, seed)`.
const MC_CONFIG: (f32, u16, u64) = include!(concat!(env!("OUT_DIR"), "/mc_dropout_config.rs"));
/// Input bits and the host's `[mean, epistemic, aleatoric]` bits (2 outputs each).
type McCase = ([u32; 7], [u32; 6]);
static MC_CASES: &[McCase] = include!(concat!(env!("OUT_DIR"), "/mc_dropout_cases.rs"));

/// Stack bytes painted for the stack figure (the machine has 4 MiB of RAM).
const PAINT_BYTES: usize = 32 * 1024;

const TARGET: &str =
    if cfg!(target_abi = "eabihf") { "thumbv7em-none-eabihf (FPU)" } else { "thumbv7em-none-eabi (soft-float)" };

/// One f32 inference of the steering network.
#[inline(never)]
#[no_mangle]
pub fn infer(x: &[f32; 7]) -> Result<Prediction<10, 2>, Error> {
    let mut scratch = Scratch::new();
    NET.evaluate(core::hint::black_box(x), &mut scratch)
}

/// One tick's MC-dropout work: the steering inference, then the passes.
#[inline(never)]
#[no_mangle]
pub fn mc_dropout_tick(
    x: &[f32; 7],
    masks: &mut DropoutMasks,
) -> (Result<Prediction<10, 2>, Error>, Result<McPrediction<2>, Error>) {
    let steer = infer(x);
    let passes = NonZeroU16::new(MC_CONFIG.1).unwrap_or(NonZeroU16::MIN);
    let mut scratch = Scratch::new();
    (steer, mc_dropout::evaluate(&MC_NET, core::hint::black_box(x), passes, masks, &mut scratch))
}

/// The statistics as the golden words: mean, epistemic, aleatoric, each per output.
fn words(p: &McPrediction<2>) -> [u32; 6] {
    let mut w = [0u32; 6];
    for (w, v) in w.iter_mut().zip(p.mean.iter().chain(&p.epistemic).chain(&p.aleatoric)) {
        *w = v.to_bits();
    }
    w
}

#[entry]
fn main() -> ! {
    let mut cp = cortex_m::Peripherals::take().unwrap();
    qemu_cortex_m::systick::start(&mut cp.SYST);
    let syst = &mut cp.SYST;
    hprintln!("target: {}", TARGET);

    let (keep, passes, seed) = MC_CONFIG;
    let mut masks = DropoutMasks::new(keep, seed).unwrap();
    let mut failures = 0u32;
    let mut ticks = [0u32; 8];
    let mut one = [0u32; 8];
    let n = MC_CASES.len().min(ticks.len());
    for (i, (input, want)) in MC_CASES.iter().take(n).enumerate() {
        let x = input.map(f32::from_bits);
        let ((_, got), t) = instructions(syst, || mc_dropout_tick(core::hint::black_box(&x), &mut masks));
        ticks[i] = t * INSTRUCTIONS_PER_TICK;
        let (_, t) = instructions(syst, || infer(core::hint::black_box(&x)));
        one[i] = t * INSTRUCTIONS_PER_TICK;
        if got.as_ref().ok().map(words) != Some(*want) {
            failures += 1;
            hprintln!("MISMATCH MC dropout case {}: {:?}", i, got);
        }
    }
    hprintln!("MC dropout golden: {}/{} cases bit-exact", n as u32 - failures, n);
    let (tick, tick_lo, tick_hi) = spread(&mut ticks[..n]);
    let (inference, _, _) = spread(&mut one[..n]);
    let r = hundredths(tick, inference);
    hprintln!(
        "MC dropout tick ({} passes, keep {}, beside the steering MDN): median {} instructions (min {}, max {}) = {}.{:02} x one inference ({} instructions, same inputs)",
        passes,
        keep,
        tick,
        tick_lo,
        tick_hi,
        r / 100,
        r % 100,
        inference
    );
    let x0 = MC_CASES[0].0.map(f32::from_bits);
    let used = stack::measure(PAINT_BYTES, || {
        let mut masks = DropoutMasks::new(keep, seed).unwrap();
        let _ = core::hint::black_box(mc_dropout_tick(&x0, &mut masks));
    });
    hprintln!(
        "MC dropout stack: {} bytes (two scratches inside); weights: steering MDN {} bytes, density network {} bytes of flash",
        used,
        core::mem::size_of::<PaperNetwork>(),
        core::mem::size_of::<McNetwork>()
    );

    if failures == 0 && n == MC_CASES.len() && n > 0 {
        hprintln!("qemu-cortex-m mc: PASS");
        debug::exit(debug::EXIT_SUCCESS);
    } else {
        hprintln!("qemu-cortex-m mc: FAIL");
        debug::exit(debug::EXIT_FAILURE);
    }
    // Semihosting exit does not return under QEMU; wait here if it ever does.
    loop {
        cortex_m::asm::wfi();
    }
}
