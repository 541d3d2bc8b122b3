//! The host C test: the C API's checks (`capi/c/ualfd_checks.c`, compiled by
//! `build.rs` with the host's C compiler) call `libualfd_capi`'s exported
//! functions through the committed header `capi/include/ualfd.h`: the golden
//! vectors and the recorded drive bit for bit, every error path's status
//! and detail, and the shipped feature densities' gates. The Cortex-M C firmware (`capi/firmware`) runs the same checks.
#![allow(unsafe_code)]

use std::ffi::{c_char, CStr};
use std::sync::Mutex;

// The Rust side of the C API, linked for the C code's calls.
use ualfd_capi as _;
// This package's library, which carries the compiled C checks (build.rs).
use ualfd_tests as _;

#[repr(C)]
struct Blobs {
    paper_f32: *const u8,
    paper_f32_len: usize,
    paper_fixed: *const u8,
    paper_fixed_len: usize,
    drive_f32: *const u8,
    drive_f32_len: usize,
    drive_fixed: *const u8,
    drive_fixed_len: usize,
    density_f32: *const u8,
    density_f32_len: usize,
    density_fixed: *const u8,
    density_fixed_len: usize,
    signed_f32: *const u8,
    signed_f32_len: usize,
    signed_fixed: *const u8,
    signed_fixed_len: usize,
}

extern "C" {
    fn ualfd_check_all(blobs: *const Blobs, print: extern "C" fn(*const c_char)) -> u32;
    // capi/c/example.c, the docs' example.
    fn ecu_init(blob: *const u8, len: usize) -> i32;
    fn ecu_tick_10hz(frame: *const u8);
}

/// What the C checks printed.
static PRINTED: Mutex<String> = Mutex::new(String::new());

/// The platform's print function the checks are given (`ualfd_check_print_t`).
extern "C" fn print_to_buffer(s: *const c_char) {
    // SAFETY: the checks pass NUL-terminated strings.
    let s = unsafe { CStr::from_ptr(s) }.to_string_lossy();
    PRINTED.lock().unwrap().push_str(&s);
}

#[test]
fn c_checks_pass_on_the_host() {
    let read = |p: &str| std::fs::read(p).unwrap_or_else(|e| panic!("{p}: {e}"));
    let (a, b, c, d) = (
        read(env!("UALFD_BLOB_PAPER_F32")),
        read(env!("UALFD_BLOB_PAPER_FIXED")),
        read(env!("UALFD_BLOB_DRIVE_F32")),
        read(env!("UALFD_BLOB_DRIVE_FIXED")),
    );
    let (df, dq) = (read(env!("UALFD_BLOB_DENSITY_F32")), read(env!("UALFD_BLOB_DENSITY_FIXED")));
    let (sf, sq) = (read(env!("UALFD_BLOB_SIGNED_F32")), read(env!("UALFD_BLOB_SIGNED_FIXED")));
    let blobs = Blobs {
        paper_f32: a.as_ptr(),
        paper_f32_len: a.len(),
        paper_fixed: b.as_ptr(),
        paper_fixed_len: b.len(),
        drive_f32: c.as_ptr(),
        drive_f32_len: c.len(),
        drive_fixed: d.as_ptr(),
        drive_fixed_len: d.len(),
        density_f32: df.as_ptr(),
        density_f32_len: df.len(),
        density_fixed: dq.as_ptr(),
        density_fixed_len: dq.len(),
        signed_f32: sf.as_ptr(),
        signed_f32_len: sf.len(),
        signed_fixed: sq.as_ptr(),
        signed_fixed_len: sq.len(),
    };
    // SAFETY: the blobs outlive the call; the checks run single-threaded.
    let failures = unsafe { ualfd_check_all(&blobs, print_to_buffer) };
    let printed = PRINTED.lock().unwrap().clone();
    println!("{printed}");
    assert_eq!(failures, 0, "{printed}");
    // Each group ran and passed every case of its file.
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/golden/");
    let text = |f: &str| std::fs::read_to_string(format!("{root}{f}")).unwrap();
    let f32_cases = ualfd_test_vectors::golden::parse(&text("paper_f32.txt")).unwrap().len();
    let fixed_cases = ualfd_test_vectors::golden::parse_words::<7, 80>(&text("paper_fixed.txt")).unwrap().len();
    let ticks = ualfd_test_vectors::replay::parse(&text("replay.txt")).unwrap().len();
    for line in [
        format!("c golden f32: {f32_cases}/{f32_cases} "),
        format!("c golden fixed: {fixed_cases}/{fixed_cases} "),
        format!("c replay (f32 tick and integer tick): {ticks}/{ticks} "),
        "c error paths: all return".to_string(),
        "c signed blobs: all load or are refused with their documented status".to_string(),
        "ticks in the same mode; loads and refusals as documented".to_string(),
    ] {
        assert!(printed.contains(line.as_str()), "missing `{line}` in:\n{printed}");
    }
}

#[test]
fn the_docs_c_example_runs() {
    let blob = std::fs::read(env!("UALFD_BLOB_DRIVE_F32")).unwrap();
    // SAFETY: the blob outlives the calls; the example's statics are used
    // by this test only.
    unsafe {
        assert_eq!(ecu_init(blob.as_ptr(), blob.len()), 0, "a good blob loads");
        ecu_tick_10hz(std::ptr::null());
        // A truncated blob: the example logs it and drives without a network.
        assert_eq!(ecu_init(blob.as_ptr(), blob.len() - 1), 0);
        ecu_tick_10hz(std::ptr::null());
    }
}
