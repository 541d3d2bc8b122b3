//! Compiles the C API's checks (`capi/c/ualfd_checks.c`) and the docs' example
//! (`capi/c/example.c`) with the host's C
//! compiler against the committed header and the golden vectors (written
//! here as C tables), for the host C test `tests/c_api.rs`.
use std::{env, path::PathBuf};

fn main() {
    let root = PathBuf::from(env::var("CARGO_MANIFEST_DIR").unwrap()).join("..").canonicalize().unwrap();
    let out = PathBuf::from(env::var("OUT_DIR").unwrap());
    let src = ualfd_test_vectors::c_tables::Sources { root: &root };
    let signed = ualfd_test_vectors::c_tables::write(&src, &out).unwrap();
    for p in src.texts().iter().chain(src.blobs().iter().map(|(_, p)| p)) {
        println!("cargo:rerun-if-changed={}", p.display());
    }
    for f in ["capi/c/ualfd_checks.c", "capi/c/ualfd_checks.h", "capi/c/example.c", "capi/include/ualfd.h"] {
        println!("cargo:rerun-if-changed={}", root.join(f).display());
    }
    cc::Build::new()
        .file(root.join("capi/c/ualfd_checks.c"))
        .file(root.join("capi/c/example.c"))
        .include(root.join("capi/include"))
        .include(&out)
        .std("c99")
        .flag("-Wall")
        .flag("-Wextra")
        .flag("-pedantic")
        .warnings_into_errors(true)
        .compile("ualfd_checks");
    // The blobs' paths, for the test to read them.
    for (name, path) in src.blobs().into_iter().chain(signed) {
        println!("cargo:rustc-env=UALFD_BLOB_{}={}", name.to_uppercase(), path.display());
    }
}
