//! Measures one Ed25519 verification with one candidate crate on the
//! Cortex-M4F (QEMU `mps2-an386`, `-icount shift=0`: one instruction per ns,
//! the 25 MHz SysTick counts one tick per 40 instructions): instructions and
//! painted stack for each RFC 8032 vector, and every vector is checked to
//! verify and, with one bit of its signature flipped, to be refused.
//! The crate is chosen by a feature (`compact`, `dalek`, `salty`); `none`
//! builds the same program without a verifier, the flash baseline.
//!
//! Run: `./run.sh` (all four builds). Exit status is non-zero on a failed check.
#![no_std]
#![no_main]

use cortex_m::peripheral::{syst::SystClkSource, SYST};
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use panic_semihosting as _;

/// The vectors, from mdn-core (one table).
#[allow(dead_code)]
#[path = "../../../mdn-core/src/signed/rfc8032.rs"]
mod rfc8032;
use rfc8032::RFC8032_VECTORS;

/// A long message: what the hash costs per byte (a blob is ~10^5 bytes).
static LONG: [u8; 65536] = [0x5a; 65536];

/// SysTick ticks per instruction count (see the module docs).
const INSTRUCTIONS_PER_TICK: u32 = 40;
/// Stack bytes painted (the machine has 4 MiB of RAM).
const PAINT_BYTES: usize = 64 * 1024;

/// The painter of the firmware next door (its 256-byte guard included in
/// the figure).
#[path = "../../src/stack.rs"]
mod stack;

#[cfg(all(feature = "compact", not(feature = "compact-opt-size")))]
const CRATE: &str = "ed25519-compact 2 (default-features = false)";
#[cfg(feature = "compact-opt-size")]
const CRATE: &str = "ed25519-compact 2 (default-features = false, opt_size)";
#[cfg(feature = "dalek")]
const CRATE: &str = "ed25519-dalek 2 (default-features = false, verify_strict)";
#[cfg(feature = "salty")]
const CRATE: &str = "salty 0.3 (default-features = false)";
#[cfg(feature = "none")]
const CRATE: &str = "none (the flash baseline)";

/// Whether `signature` is `public_key`'s over `message`.
#[inline(never)]
fn verify(public_key: &[u8; 32], message: &[u8], signature: &[u8; 64]) -> bool {
    #[cfg(feature = "compact")]
    {
        let pk = ed25519_compact::PublicKey::new(*public_key);
        pk.verify(message, &ed25519_compact::Signature::new(*signature)).is_ok()
    }
    #[cfg(feature = "dalek")]
    {
        let Ok(pk) = ed25519_dalek::VerifyingKey::from_bytes(public_key) else { return false };
        pk.verify_strict(message, &ed25519_dalek::Signature::from_bytes(signature)).is_ok()
    }
    #[cfg(feature = "salty")]
    {
        let Ok(pk) = salty::PublicKey::try_from(public_key) else { return false };
        pk.verify(message, &salty::Signature::from(signature)).is_ok()
    }
    #[cfg(feature = "none")]
    {
        // Reads every byte, so the baseline keeps the vectors in flash.
        message.iter().chain(public_key).chain(signature).fold(0u8, |a, &b| a ^ b) == 0x5a
    }
}

/// Instructions of `f`, by SysTick.
fn instructions<R>(syst: &mut SYST, f: impl FnOnce() -> R) -> (R, u32) {
    syst.clear_current();
    let start = SYST::get_current();
    let r = f();
    let end = SYST::get_current();
    (r, (start.wrapping_sub(end) & 0x00FF_FFFF) * INSTRUCTIONS_PER_TICK)
}

#[entry]
fn main() -> ! {
    let mut p = cortex_m::Peripherals::take().unwrap();
    p.SYST.set_clock_source(SystClkSource::Core);
    p.SYST.set_reload(0x00FF_FFFF);
    p.SYST.enable_counter();
    hprintln!("crate: {}", CRATE);
    let mut failures = 0;
    for v in &RFC8032_VECTORS {
        let (ok, n) =
            instructions(&mut p.SYST, || verify(&v.public_key, core::hint::black_box(v.message), &v.signature));
        let stack = stack::measure(PAINT_BYTES, || {
            core::hint::black_box(verify(&v.public_key, core::hint::black_box(v.message), &v.signature));
        });
        let mut flipped = v.signature;
        flipped[17] ^= 0x08;
        let refused = !verify(&v.public_key, v.message, &flipped);
        let checked = cfg!(feature = "none") || (ok && refused);
        failures += usize::from(!checked);
        hprintln!(
            "{} ({} bytes): {} instructions, stack {} bytes, verifies {}, flipped bit refused {}",
            v.name,
            v.message.len(),
            n,
            stack,
            ok,
            refused
        );
    }
    // The hash's cost per byte: the same verification over 64 KiB (refused,
    // since the signature is TEST 1's; the work is the same up to the last
    // comparison).
    let v = &RFC8032_VECTORS[0];
    let (ok, n) = instructions(&mut p.SYST, || verify(&v.public_key, core::hint::black_box(&LONG[..]), &v.signature));
    failures += usize::from(ok);
    hprintln!("64 KiB message (timing only, refused {}): {} instructions", !ok, n);
    if failures == 0 {
        debug::exit(debug::EXIT_SUCCESS);
    } else {
        hprintln!("FAILED: {} vectors", failures);
        debug::exit(debug::EXIT_FAILURE);
    }
    loop {}
}
