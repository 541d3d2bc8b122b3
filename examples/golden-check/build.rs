//! Reads the blobs named by `GOLDEN_BLOB` (f32) and `GOLDEN_QBLOB` (its
//! fixed-point twin, optional), checks them as mdn-core's loaders do, and
//! writes `golden.rs`: the network's sizes as constants, the blobs as
//! `include_bytes!`, and [`ROWS`] inputs drawn around the blob's input
//! statistics (mean + std · u, u uniform in [−3, 3), the workspace's
//! SplitMix64 from a fixed seed), so host and target evaluate the same rows.
use mdn_core::fixed::QBlob;
use mdn_core::Blob;
use std::fmt::Write as _;
use std::{env, fs, path::PathBuf};

/// Rows evaluated.
const ROWS: usize = 64;

fn main() {
    println!("cargo:rerun-if-env-changed=GOLDEN_BLOB");
    println!("cargo:rerun-if-env-changed=GOLDEN_QBLOB");
    let Ok(path) = env::var("GOLDEN_BLOB") else {
        panic!("set GOLDEN_BLOB to the f32 blob to check (and GOLDEN_QBLOB to its fixed-point twin)")
    };
    let path = fs::canonicalize(&path).unwrap_or_else(|e| panic!("GOLDEN_BLOB {path}: {e}"));
    println!("cargo:rerun-if-changed={}", path.display());
    let bytes = fs::read(&path).unwrap();
    let blob = Blob::parse(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let d = blob.header().dims;
    let values: Vec<f32> = blob.values().collect();
    let (mean, std) = (&values[..d.input as usize], &values[d.input as usize..2 * d.input as usize]);
    let mut src = format!(
        "pub const IN: usize = {};\npub const H1: usize = {};\npub const H2: usize = {};\n\
         pub const K: usize = {};\npub const D: usize = {};\npub const ROWS: usize = {ROWS};\n\
         pub static BLOB: &[u8] = include_bytes!({:?});\n",
        d.input,
        d.hidden1,
        d.hidden2,
        d.mixtures,
        d.outputs,
        path.display().to_string()
    );
    match env::var("GOLDEN_QBLOB") {
        Ok(q) => {
            let q = fs::canonicalize(&q).unwrap_or_else(|e| panic!("GOLDEN_QBLOB {q}: {e}"));
            println!("cargo:rerun-if-changed={}", q.display());
            let qbytes = fs::read(&q).unwrap();
            let qd = QBlob::parse(&qbytes).unwrap_or_else(|e| panic!("{}: {e}", q.display())).header().dims;
            assert_eq!(qd, d, "{} and {} have different sizes", q.display(), path.display());
            writeln!(src, "pub static QBLOB: Option<&[u8]> = Some(include_bytes!({:?}));", q.display().to_string())
                .unwrap();
        }
        Err(_) => src.push_str("pub static QBLOB: Option<&[u8]> = None;\n"),
    }
    // The workspace's one test generator.
    let mut rng = mdn_core::__test_rng::SplitMix64(0x5EED_2026);
    src.push_str("pub static INPUTS: [[f32; IN]; ROWS] = [\n");
    for _ in 0..ROWS {
        let row: Vec<String> =
            mean.iter().zip(std).map(|(&m, &s)| format!("{:?}f32", m + s * rng.uniform(-3.0, 3.0))).collect();
        writeln!(src, "    [{}],", row.join(", ")).unwrap();
    }
    src.push_str("];\n");
    let out = PathBuf::from(env::var("OUT_DIR").unwrap());
    fs::write(out.join("golden.rs"), src).unwrap();
    fs::copy("memory.x", out.join("memory.x")).unwrap();
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
}
