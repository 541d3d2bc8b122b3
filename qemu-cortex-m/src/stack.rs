//! Stack-use measurement by painting: fill the unused stack below the current
//! stack pointer with a pattern, run the function, and find the deepest word
//! that changed.

/// Bytes left alone right below the stack pointer (this function's frame).
const GUARD_BYTES: usize = 256;
const PATTERN: u32 = 0xDEAD_BEEF;

/// Stack bytes that `f` used, measured from this function's stack pointer;
/// `paint_bytes` below it are painted (they must be free RAM: 32 KiB on the
/// 4 MiB `mps2-an386`, less on a 16 KiB Cortex-M0).
#[inline(never)]
pub fn measure(paint_bytes: usize, f: impl FnOnce()) -> usize {
    let sp = cortex_m::register::msp::read() as usize;
    let top = sp - GUARD_BYTES;
    let bottom = sp - paint_bytes;
    let mut p = bottom;
    while p < top {
        // SAFETY: [bottom, top) lies in RAM below the live stack (the caller
        // sizes `paint_bytes` to free RAM) and nothing else uses it.
        unsafe { core::ptr::write_volatile(p as *mut u32, PATTERN) };
        p += 4;
    }
    f();
    let mut p = bottom;
    while p < top {
        // SAFETY: as above; reading back the painted words.
        if unsafe { core::ptr::read_volatile(p as *const u32) } != PATTERN {
            break;
        }
        p += 4;
    }
    sp - p
}
