//! Bakes the golden blob into a flash `static` (no copy to RAM at run time)
//! and the golden vectors into constant tables.

use std::{
    env, fs,
    path::{Path, PathBuf},
};

use ualfd_test_vectors::{golden, replay};

/// MC dropout on the firmware: keep probability, passes per tick and the
/// mask stream's seed (the distribution-shift study's keep and passes).
const MC_KEEP: f32 = 0.8;
const MC_PASSES: u16 = 20;
const MC_SEED: u64 = 0x4D43_6761_7465;
/// Golden inputs whose MC-dropout outputs the firmware checks bit for bit.
const MC_CASES: usize = 5;

fn main() {
    let root = PathBuf::from(env::var("CARGO_MANIFEST_DIR").unwrap());
    let out = PathBuf::from(env::var("OUT_DIR").unwrap());
    let blob_path = root.join("../tests/golden/paper_f32.blob");
    let text_path = root.join("../tests/golden/paper_f32.txt");
    println!("cargo:rerun-if-changed={}", blob_path.display());
    println!("cargo:rerun-if-changed={}", text_path.display());
    // The linker's memory map: mps2-an386 for the Cortex-M4 builds, the
    // nRF51 of QEMU's microbit for the Cortex-M0 one (src/bin/m0.rs).
    let memory =
        if env::var("TARGET").is_ok_and(|t| t.starts_with("thumbv6m")) { "memory-m0.x" } else { "memory-m4.x" };
    println!("cargo:rerun-if-changed={memory}");
    fs::copy(root.join(memory), out.join("memory.x")).unwrap();
    println!("cargo:rustc-link-search={}", out.display());

    let blob = fs::read(&blob_path).expect("read golden blob");
    let mut net = Box::new(mdn_core::PaperNetwork::zeroed());
    net.load_into(&blob).expect("golden blob is valid");
    let mut src = String::new();
    mdn_core::codegen::write_expr(&net, &mut src).unwrap();
    fs::write(out.join("paper_net.rs"), src).unwrap();

    // The fixed-point twin.
    let qblob_path = root.join("../tests/golden/paper_fixed.blob");
    let qtext_path = root.join("../tests/golden/paper_fixed.txt");
    println!("cargo:rerun-if-changed={}", qblob_path.display());
    println!("cargo:rerun-if-changed={}", qtext_path.display());
    let mut qnet = Box::new(mdn_core::fixed::QPaperNetwork::zeroed());
    qnet.load_into(&fs::read(&qblob_path).expect("read fixed golden blob")).expect("fixed golden blob is valid");
    let mut src = String::new();
    mdn_core::codegen::write_qexpr(&qnet, &mut src).unwrap();
    fs::write(out.join("paper_qnet.rs"), src).unwrap();
    let qcases: Vec<golden::FixedCase> =
        golden::parse_words(&fs::read_to_string(&qtext_path).unwrap()).expect("fixed golden file parses");
    let mut g = String::from("&[\n");
    for c in qcases {
        g.push_str(&format!("({:?}, {:?}),\n", c.input, c.output.expect("fixed cases always have outputs")));
    }
    g.push(']');
    fs::write(out.join("golden_fixed_cases.rs"), g).unwrap();

    // The recorded drives and their driving networks: the paper's family and
    // the speed-aware one.
    drive::<7, 2>(&root, &out, "models/mdn_k10.blob", "models/mdn_k10_fixed.blob", "tests/golden/replay.txt", "drive");
    drive::<10, 3>(
        &root,
        &out,
        "models/speed/mdn_k10.blob",
        "models/speed/mdn_k10_fixed.blob",
        "tests/golden/replay_speed.txt",
        "speed",
    );

    // Signed blobs and their tampered copies (the test key): the golden
    // networks and the fixed-point feature density (18.5 KB) for the
    // Cortex-M4; for the M0, whose flash holds the network already, the
    // density's first 4 KiB as a payload (verification does not parse it).
    let payloads: [(&str, Vec<u8>); 4] = [
        ("signed_f32", read(&root, "tests/golden/paper_f32.blob")),
        ("signed_fixed", read(&root, "tests/golden/paper_fixed.blob")),
        ("signed_density", read(&root, "models/mdn_k10_fixed.density.blob")),
        ("signed_4k", read(&root, "models/mdn_k10_fixed.density.blob")[..4096].to_vec()),
    ];
    for (name, payload) in payloads {
        let (signed, tampered) = ualfd_test_vectors::signing::signed_and_tampered(&payload).unwrap();
        fs::write(out.join(format!("{name}.blob")), signed).unwrap();
        fs::write(out.join(format!("{name}_tampered.blob")), tampered).unwrap();
    }

    let cases = golden::parse(&fs::read_to_string(&text_path).unwrap()).expect("golden file parses");
    mc_dropout(&root, &out, &cases);
    let mut g = String::from("&[\n");
    for c in cases {
        let out = match c.output {
            Some(o) => format!("Some({o:?})"),
            None => "None".to_string(),
        };
        g.push_str(&format!("({:?}, {out}),\n", c.input));
    }
    g.push(']');
    fs::write(out.join("golden_cases.rs"), g).unwrap();
}

/// The file at `path` under the workspace root, watched for changes.
fn read(root: &Path, path: &str) -> Vec<u8> {
    let path = root.join("..").join(path);
    println!("cargo:rerun-if-changed={}", path.display());
    fs::read(&path).unwrap()
}

/// Writes `<name>_net.rs`, `<name>_qnet.rs` and `<name>_replay_ticks.rs` for
/// one recorded drive.
fn drive<const IN: usize, const D: usize>(
    root: &Path,
    out: &Path,
    f32_blob: &str,
    fixed_blob: &str,
    replay: &str,
    name: &str,
) {
    let (f, q, r) = (root.join("..").join(f32_blob), root.join("..").join(fixed_blob), root.join("..").join(replay));
    for p in [&f, &q, &r] {
        println!("cargo:rerun-if-changed={}", p.display());
    }
    let mut net = Box::new(mdn_core::Network::<IN, 256, 256, 10, D>::zeroed());
    net.load_into(&fs::read(&f).unwrap()).expect("driving blob is valid");
    let mut src = String::new();
    mdn_core::codegen::write_expr(&net, &mut src).unwrap();
    fs::write(out.join(format!("{name}_net.rs")), src).unwrap();
    let mut qnet = Box::new(mdn_core::fixed::QNetwork::<IN, 256, 256, 10, D>::zeroed());
    qnet.load_into(&fs::read(&q).unwrap()).expect("fixed driving blob is valid");
    let mut src = String::new();
    mdn_core::codegen::write_qexpr(&qnet, &mut src).unwrap();
    fs::write(out.join(format!("{name}_qnet.rs")), src).unwrap();
    let ticks = replay::parse(&fs::read_to_string(&r).unwrap()).expect("replay file parses");
    let mut g = String::from("&[\n");
    for t in ticks {
        g.push_str(&format!("({:?}, {:?}, {:?}, {:?}),\n", t.frame, t.f32, t.fixed, t.integer));
    }
    g.push(']');
    fs::write(out.join(format!("{name}_replay_ticks.rs")), g).unwrap();
}

/// Writes `mc_net.rs` (the shipped density network, K = 1, of
/// `models/mdn_k1.blob`), `mc_dropout_config.rs` (keep, passes, seed) and
/// `mc_dropout_cases.rs`: the first [`MC_CASES`] finite golden inputs and
/// the host's MC-dropout outputs on them, `[mean, epistemic, aleatoric]` ×
/// 2 outputs as f32 bits, one mask stream over the inputs in order.
fn mc_dropout(root: &Path, out: &Path, cases: &[golden::Case]) {
    use core::num::NonZeroU16;
    use mdn_core::mc_dropout::{self, DropoutMasks};
    let mut net = Box::new(mdn_core::Network::<7, 256, 256, 1, 2>::zeroed());
    net.load_into(&read(root, "models/mdn_k1.blob")).expect("density network blob is valid");
    let mut src = String::new();
    mdn_core::codegen::write_expr(&net, &mut src).unwrap();
    fs::write(out.join("mc_net.rs"), src).unwrap();
    fs::write(out.join("mc_dropout_config.rs"), format!("({MC_KEEP:?}, {MC_PASSES}, {MC_SEED})")).unwrap();
    let mut masks = DropoutMasks::new(MC_KEEP, MC_SEED).unwrap();
    let passes = NonZeroU16::new(MC_PASSES).unwrap();
    let mut scratch = mdn_core::Scratch::new();
    let mut g = String::from("&[\n");
    for c in cases.iter().filter(|c| c.output.is_some()).take(MC_CASES) {
        let x = c.input.map(f32::from_bits);
        let p = mc_dropout::evaluate(&net, &x, passes, &mut masks, &mut scratch).expect("finite golden input");
        let words: Vec<u32> = [p.mean, p.epistemic, p.aleatoric].as_flattened().iter().map(|v| v.to_bits()).collect();
        g.push_str(&format!("({:?}, {words:?}),\n", c.input));
    }
    g.push(']');
    fs::write(out.join("mc_dropout_cases.rs"), g).unwrap();
}
