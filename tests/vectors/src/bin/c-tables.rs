//! `c-tables DIR`: writes the committed test vectors as C headers into DIR
//! (`ualfd_vectors.h`, `ualfd_blob_paths.h`), for the C firmware's build
//! (`capi/firmware/run.sh`).

use std::path::Path;
use std::process::ExitCode;

fn main() -> ExitCode {
    let Some(dir) = std::env::args_os().nth(1) else {
        eprintln!(
            "usage: c-tables DIR  (writes ualfd_vectors.h, ualfd_blob_paths.h and the signed golden blobs into DIR)"
        );
        return ExitCode::from(2);
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let root = root.canonicalize().unwrap_or(root);
    match ualfd_test_vectors::c_tables::write(&ualfd_test_vectors::c_tables::Sources { root: &root }, Path::new(&dir)) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
