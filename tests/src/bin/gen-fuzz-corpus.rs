//! Writes the seed corpora of the fuzz targets to `fuzz/corpus/<target>/`:
//! small valid blobs (f32 and fixed point, the 2 → 4 → 4, K = 2, D = 1 shape
//! the loader targets use), golden inputs as evaluator bytes, the committed
//! NGSIM samples and a small CSV.
//!
//! Usage: `cargo run -p mdn-tests --bin gen-fuzz-corpus`

use mdn_core::Network;
use mdn_tests::paper_net::{golden_inputs, SplitMix64};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let corpus = root.join("fuzz/corpus");
    let mut rng = SplitMix64(7);
    let mut net = Network::<2, 4, 4, 2, 1>::zeroed();
    for w in net
        .w1
        .as_flattened_mut()
        .iter_mut()
        .chain(net.w2.as_flattened_mut())
        .chain(net.mean_w.as_flattened_mut().as_flattened_mut())
    {
        *w = rng.uniform(-0.8, 0.8);
    }
    net.mean_b = [[-1.0], [1.0]];
    net.safe_threshold = Some(-2.0);
    let mut blob = vec![0u8; net.blob_len()?];
    net.write_blob(&mut blob)?;
    let write = |target: &str, name: &str, bytes: &[u8]| -> std::io::Result<()> {
        std::fs::create_dir_all(corpus.join(target))?;
        std::fs::write(corpus.join(target).join(name), bytes)
    };
    write("blob_f32", "small.blob", &blob)?;
    let (q, _) = trainer::quantise::quantise(&blob, None)?;
    write("blob_fixed", "small.blob", &q)?;
    for (i, x) in golden_inputs().iter().enumerate().step_by(6) {
        let bytes: Vec<u8> = x.iter().flat_map(|v| v.to_le_bytes()).collect();
        write("evaluate", &format!("golden_{i}.bin"), &bytes)?;
    }
    let data = root.join("firmware-sim/tests/data");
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
