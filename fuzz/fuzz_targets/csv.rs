//! Arbitrary bytes into the trainer's CSV reader: a dataset or an error
//! naming the line, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use mdn_train::data::{parse_csv, Columns, HeaderRow};

fuzz_target!(|data: &[u8]| {
    for (inputs, outputs) in [(Columns::First(1), Columns::Rest), (Columns::First(2), Columns::Rest)] {
        match parse_csv(data, "fuzz.csv", &inputs, &outputs, HeaderRow::Present) {
            Ok(d) => assert_eq!(d.x.nrows(), d.y.nrows()),
            Err(e) => assert!(!e.to_string().is_empty()),
        }
    }
});
