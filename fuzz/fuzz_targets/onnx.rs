//! Arbitrary bytes into `mdn-train import`'s ONNX reader: a network whose
//! blob `mdn-core` accepts, or a typed error, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use mdn_train::onnx::{import, Normalisation};

fuzz_target!(|data: &[u8]| {
    match import(data, &Normalisation::default()) {
        Ok(m) => {
            if let Ok(blob) = m.to_blob("fuzz") {
                assert!(mdn_core::Blob::parse(&blob).is_ok(), "the importer wrote a blob mdn-core refuses");
            }
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
});
