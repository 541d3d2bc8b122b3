//! Writes the seed corpora of the fuzz targets to `fuzz/corpus/<target>/`:
//! small valid blobs (f32 and fixed point, the 2 → 4 → 4, K = 2, D = 1 shape
//! the loader targets use), golden inputs as evaluator bytes, the committed
//! NGSIM samples, a small CSV, and frame sequences for the controller target
//! (plausible driving; then a cut-in, a lost frame and a NaN). Files named
//! `regression-*` beside them are inputs the fuzzer found, kept as found.
//!
//! Usage: `cargo xtask fuzz-corpus`

use mdn_core::{Network, NetworkParts};
use ualfd_test_vectors::paper_net::golden_inputs;
use ualfd_test_vectors::rng::SplitMix64;

/// Writes the seed corpora into `fuzz/corpus/`.
///
/// # Errors
/// A blob cannot be serialised, or a file cannot be read or written.
pub fn run() -> Result<(), Box<dyn std::error::Error>> {
    let root = crate::repo::root();
    let corpus = root.join("fuzz/corpus");
    let mut rng = SplitMix64(7);
    let mut p = NetworkParts::<2, 4, 4, 2, 1>::zeroed();
    for w in p
        .w1_tiled
        .as_flattened_mut()
        .iter_mut()
        .chain(p.w2_tiled.as_flattened_mut())
        .chain(p.mean_w_tiled.as_flattened_mut().as_flattened_mut())
    {
        *w = rng.uniform(-0.8, 0.8);
    }
    p.mean_b = [[-1.0], [1.0]];
    p.safe_threshold = Some(-2.0);
    let net = Network::from_parts(p)?;
    let mut blob = vec![0u8; net.blob_len()?];
    net.write_blob(&mut blob)?;
    let write = |target: &str, name: &str, bytes: &[u8]| -> std::io::Result<()> {
        std::fs::create_dir_all(corpus.join(target))?;
        std::fs::write(corpus.join(target).join(name), bytes)
    };
    write("blob_f32", "small.blob", &blob)?;
    let (q, _) = mdn_train::quantise::quantise(&blob, None)?;
    write("blob_fixed", "small.blob", &q)?;
    for (i, x) in golden_inputs().iter().enumerate().step_by(6) {
        let bytes: Vec<u8> = x.iter().flat_map(|v| v.to_le_bytes()).collect();
        write("evaluate", &format!("golden_{i}.bin"), &bytes)?;
    }
    write("controller", "drive.bin", &controller_seed(false))?;
    write("controller", "faults.bin", &controller_seed(true))?;
    let data = root.join("simulator/tests/data");
    for f in ["us101_sample.txt", "us101_sample.csv"] {
        let text = std::fs::read(data.join(f))?;
        // The first rows suffice as a seed.
        let head: Vec<u8> = text.split_inclusive(|&b| b == b'\n').take(12).flatten().copied().collect();
        write("ngsim", f, &head)?;
    }
    write("csv", "small.csv", b"a,b,y\n1,2,3\n-0.5,1e3,0.25\n4,5,6\n")?;
    println!("wrote the seed corpora to {}", corpus.display());
    Ok(())
}

/// 50 ticks of plausible driving in the controller target's record layout
/// (see `fuzz/fuzz_targets/controller.rs`), UALfD's gate; with `faults`, a
/// cut-in at tick 20, a lost frame at 30 and a NaN gap at 40.
fn controller_seed(faults: bool) -> Vec<u8> {
    let mut out = vec![0u8];
    for t in 0..50u8 {
        let gap = 30.0 - 0.1 * f32::from(t);
        let ahead = if faults && t >= 20 { 8.0 } else { gap };
        let front = if faults && t == 40 { f32::NAN } else { ahead };
        let values = [60.0, front, 60.0, 60.0, 20.0, 60.0, 0.1, 0.0, 10.0, 12.0, 11.0f32];
        out.push(if faults && t == 30 { 1 } else { 6 });
        out.push(t);
        out.extend(values.iter().flat_map(|v| v.to_le_bytes()));
    }
    out
}
