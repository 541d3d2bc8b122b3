//! Evaluates the blob of `GOLDEN_BLOB` (and the fixed-point twin of
//! `GOLDEN_QBLOB`) on the build's rows and prints every output as the hex
//! of its bits, one line per row and arithmetic, then `done`. The same
//! source runs on the host (`cargo run`) and on a Cortex-M4 under QEMU
//! (`cargo run --target thumbv7em-none-eabihf`); `run.sh` diffs the two.
#![cfg_attr(target_os = "none", no_std)]
#![cfg_attr(target_os = "none", no_main)]

use core::fmt::Write;
use mdn_core::fixed::{q16_from_f32, QNetwork, QScratch};
use mdn_core::{Network, Scratch};

mod golden {
    include!(concat!(env!("OUT_DIR"), "/golden.rs"));
}
use golden::{BLOB, D, H1, H2, IN, INPUTS, K, QBLOB, ROWS};

/// Writes one line per row: `f32 <row>` and the bits of π, μ, Σ, the
/// mean, the explained and unexplained variance; then `q16 <row>` and the
/// fixed-point outputs if a twin is given.
fn run(out: &mut impl Write) -> core::fmt::Result {
    let mut net = Network::<IN, H1, H2, K, D>::zeroed();
    if let Err(e) = net.load_into(BLOB) {
        return writeln!(out, "error: the f32 blob: {e}");
    }
    let mut s = Scratch::<H1, H2>::new();
    for (r, x) in INPUTS.iter().enumerate() {
        write!(out, "f32 {r}")?;
        match net.evaluate(x, &mut s) {
            Ok(p) => {
                let m = &p.mixture;
                let u = &p.uncertainty;
                let words = m.weights.iter().chain(m.means.iter().flatten()).chain(m.variances.iter().flatten());
                for v in words.chain(&u.mean).chain(&u.explained).chain(&u.unexplained) {
                    write!(out, " {:08x}", v.to_bits())?;
                }
            }
            Err(e) => write!(out, " error {e:?}")?,
        }
        writeln!(out)?;
    }
    if let Some(q) = QBLOB {
        let mut qnet = QNetwork::<IN, H1, H2, K, D>::zeroed();
        if let Err(e) = qnet.load_into(q) {
            return writeln!(out, "error: the fixed-point blob: {e}");
        }
        let mut qs = QScratch::<H1, H2>::new();
        for (r, x) in INPUTS.iter().enumerate() {
            let p = qnet.evaluate(&x.map(q16_from_f32), &mut qs);
            write!(out, "q16 {r}")?;
            for v in p.weights.iter().map(|&w| u64::from(w)).chain(p.means.iter().flatten().map(|&m| m as u32 as u64)) {
                write!(out, " {v:x}")?;
            }
            for v in p.variances.iter().flatten().chain(&p.explained).chain(&p.unexplained) {
                write!(out, " {v:x}")?;
            }
            for v in p.mean {
                write!(out, " {:x}", v as u32)?;
            }
            writeln!(out)?;
        }
    }
    writeln!(out, "done {ROWS} rows, {IN} -> {H1} -> {H2} -> K = {K}, D = {D}")
}

#[cfg(not(target_os = "none"))]
fn main() {
    let mut text = String::new();
    let _ = run(&mut text);
    print!("{text}");
}

#[cfg(target_os = "none")]
mod target {
    use cortex_m_semihosting::{debug, hio};
    use panic_semihosting as _;

    /// Semihosting stdout as a `core::fmt::Write`.
    struct Stdout(hio::HostStream);

    impl core::fmt::Write for Stdout {
        fn write_str(&mut self, s: &str) -> core::fmt::Result {
            self.0.write_all(s.as_bytes()).map_err(|_| core::fmt::Error)
        }
    }

    #[cortex_m_rt::entry]
    fn main() -> ! {
        let ok = match hio::hstdout() {
            Ok(h) => super::run(&mut Stdout(h)).is_ok(),
            Err(()) => false,
        };
        debug::exit(if ok { debug::EXIT_SUCCESS } else { debug::EXIT_FAILURE });
        loop {
            cortex_m::asm::wfi();
        }
    }
}
