//! Arbitrary bytes into the NGSIM trajectory reader (both layouts): a
//! recording or an error naming a line, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use ualfd_simulator::ngsim::Recording;

fuzz_target!(|data: &[u8]| {
    match Recording::from_reader(data) {
        Ok(rec) => {
            if let Some((a, b)) = rec.frame_range() {
                assert!(a <= b);
                let _ = rec.frame(a).len() + rec.frame(b).len();
            }
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
});
