//! Writes the seed corpora of the fuzz targets to `fuzz/corpus/<target>/`:
//! small valid blobs (f32 and fixed point, the 2 → 4 → 4, K = 2, D = 1 shape
//! the loader targets use), golden inputs as evaluator bytes, the committed
//! NGSIM samples, a small CSV, two ensembles of two members (f32, fixed), one novelty blob of each signal, and frame
//! sequences for the controller target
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
    // The signed loader's: the blob as a payload (two version bytes first),
    // and as a container signed with the test key.
    write("signed", "payload.bin", &[&[3, 0][..], &blob].concat())?;
    let (signed, _) = ualfd_test_vectors::signing::signed_and_tampered(&blob)?;
    write("signed", "container.bin", &signed)?;
    let (q, _) = mdn_train::quantise::quantise(&blob, None)?;
    write("blob_fixed", "small.blob", &q)?;
    // A second member: the first with its mean biases swapped.
    let mut p2 = net.to_parts();
    p2.mean_b = [[1.0], [-1.0]];
    let mut blob2 = vec![0u8; net.blob_len()?];
    Network::from_parts(p2)?.write_blob(&mut blob2)?;
    let (q2, _) = mdn_train::quantise::quantise(&blob2, None)?;
    for (name, members) in [("f32.blob", [&blob[..], &blob2[..]]), ("fixed.blob", [&q[..], &q2[..]])] {
        let mut e = vec![0u8; mdn_core::ensemble::encoded_len(&members)?];
        mdn_core::ensemble::write(&members, &mut e)?;
        write("ensemble", name, &e)?;
    }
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
    // The PyTorch fixtures: two importable graphs and two refused ones.
    let onnx = root.join("trainer/tests/onnx");
    for f in ["mdn_batch_opset17.onnx", "mdn_single_opset18.onnx", "refused_relu.onnx", "refused_exp.onnx"] {
        write("onnx", f, &std::fs::read(onnx.join(f))?)?;
    }
    for (name, bytes) in novelty_seeds(&mut rng)? {
        write("novelty", name, &bytes)?;
    }
    println!("wrote the seed corpora to {}", corpus.display());
    Ok(())
}

/// A seed file: its name and bytes.
type Seed = (&'static str, Vec<u8>);

/// One novelty blob of each signal, at the novelty target's sizes (a
/// coreset of 2 features with 5 of 8 rows in use; a density over 4
/// features, rank 2, 2 components), f32 and integer.
fn novelty_seeds(rng: &mut SplitMix64) -> Result<Vec<Seed>, Box<dyn std::error::Error>> {
    use mdn_core::novelty::{Coreset, CoresetParts, FeatureDensity, FeatureDensityParts, QCoreset, QFeatureDensity};
    let mut rows_z = [[0.0f32; 2]; 8];
    for r in rows_z.iter_mut().take(5) {
        *r = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
    }
    let c = Coreset::from_parts(CoresetParts { input_mean: [0.0, 1.0], input_std: [1.0, 2.0], rows_z, rows: 5 })?;
    let mut basis = [[0.0f32; 4]; 2];
    basis[0][0] = 1.0;
    basis[1][1] = 1.0;
    let d = FeatureDensity::from_parts(FeatureDensityParts {
        mean: [0.1, -0.1, 0.0, 0.2],
        basis,
        centres: [[0.0, 0.5], [-0.5, 0.0]],
        precisions: [[2.0, 1.0], [1.0, 4.0]],
        offsets: [0.0, 0.7],
        residual_precision: 10.0,
    })?;
    let qc = QCoreset::from_parts(QCoreset::quantise(&c.to_parts(), [0; 2], [1; 2], [4; 2]))?;
    let qd = QFeatureDensity::from_parts(QFeatureDensity::quantise(&d.to_parts())?);
    let blob = |len: usize, write: &dyn Fn(&mut [u8]) -> Result<usize, mdn_core::BlobError>| {
        let mut b = vec![0u8; len];
        write(&mut b).map(|_| b)
    };
    Ok(vec![
        ("coreset.blob", blob(c.blob_len()?, &|o| c.write_blob(1, "seed", o))?),
        ("feature_density.blob", blob(d.blob_len()?, &|o| d.write_blob(1, "seed", o))?),
        ("qcoreset.blob", blob(qc.blob_len()?, &|o| qc.write_blob(1, "seed", o))?),
        ("qfeature_density.blob", blob(qd.blob_len()?, &|o| qd.write_blob(1, "seed", o))?),
    ])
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
