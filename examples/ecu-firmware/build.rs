//! Path (a), weights in flash: loads and validates the blob on the host and
//! writes it as a Rust expression that `main.rs` makes a `static` (.rodata).
//! f32 on a core with an FPU (hard-float ABI), the fixed-point twin otherwise.
use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var("OUT_DIR").unwrap());
    let hard_float = env::var("CARGO_CFG_TARGET_ABI").as_deref() == Ok("eabihf");
    let blob = if hard_float { "../../models/mdn_k10.blob" } else { "../../models/mdn_k10_fixed.blob" };
    let bytes = fs::read(blob).unwrap();
    let mut src = String::new();
    if hard_float {
        let mut net = Box::new(mdn_core::PaperNetwork::zeroed());
        net.load_into(&bytes).expect("valid f32 blob");
        mdn_core::codegen::write_expr(&net, &mut src).unwrap();
    } else {
        let mut net = Box::new(mdn_core::fixed::QPaperNetwork::zeroed());
        net.load_into(&bytes).expect("valid fixed-point blob");
        mdn_core::codegen::write_qexpr(&net, &mut src).unwrap();
    }
    fs::write(out.join("net.rs"), src).unwrap();
    // `--features novelty`: the shipped feature density, validated and in flash too.
    let density =
        if hard_float { "../../models/mdn_k10.density.blob" } else { "../../models/mdn_k10_fixed.density.blob" };
    let bytes = fs::read(density).unwrap();
    let mut src = String::new();
    if hard_float {
        let d = Box::new(mdn_core::novelty::FeatureDensity::<256, 16, 8>::from_blob(&bytes).expect("valid density"));
        assert!(d.ln_threshold().is_some(), "{density} has no calibrated threshold");
        mdn_core::codegen::write_density_expr(&d, &mut src).unwrap();
    } else {
        let d = Box::new(mdn_core::novelty::QFeatureDensity::<256, 16, 8>::from_blob(&bytes).expect("valid density"));
        assert!(d.ln_threshold().is_some(), "{density} has no calibrated threshold");
        mdn_core::codegen::write_qdensity_expr(&d, &mut src).unwrap();
    }
    fs::write(out.join("density.rs"), src).unwrap();
    println!("cargo:rerun-if-changed={density}");
    // The same blob for path (b)'s include_bytes!, and the linker script.
    println!("cargo:rustc-env=NET_BLOB={}", fs::canonicalize(blob).unwrap().display());
    println!("cargo:rerun-if-changed={blob}");
    fs::copy("memory.x", out.join("memory.x")).unwrap();
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
}
