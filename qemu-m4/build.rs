//! Bakes the golden blob into a flash `static` (no copy to RAM at run time)
//! and the golden vectors into constant tables.

use std::{env, fs, path::PathBuf};

#[path = "../tests/src/golden.rs"]
#[allow(dead_code)]
mod golden;
#[path = "../tests/src/replay.rs"]
#[allow(dead_code)]
mod replay;

fn main() {
    let root = PathBuf::from(env::var("CARGO_MANIFEST_DIR").unwrap());
    let out = PathBuf::from(env::var("OUT_DIR").unwrap());
    let blob_path = root.join("../tests/golden/paper_f32.blob");
    let text_path = root.join("../tests/golden/paper_f32.txt");
    println!("cargo:rerun-if-changed={}", blob_path.display());
    println!("cargo:rerun-if-changed={}", text_path.display());
    println!("cargo:rerun-if-changed=memory.x");
    fs::copy(root.join("memory.x"), out.join("memory.x")).unwrap();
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

    // The recorded drive and its two driving networks.
    let drive_f32 = root.join("../firmware-sim/models/mdn_k10.blob");
    let drive_fixed = root.join("../tests/golden/driving_mdn_k10_fixed.blob");
    let replay_path = root.join("../tests/golden/replay.txt");
    for p in [&drive_f32, &drive_fixed, &replay_path] {
        println!("cargo:rerun-if-changed={}", p.display());
    }
    let mut dnet = Box::new(mdn_core::PaperNetwork::zeroed());
    dnet.load_into(&fs::read(&drive_f32).unwrap()).expect("driving blob is valid");
    let mut src = String::new();
    mdn_core::codegen::write_expr(&dnet, &mut src).unwrap();
    fs::write(out.join("drive_net.rs"), src).unwrap();
    let mut dq = Box::new(mdn_core::fixed::QPaperNetwork::zeroed());
    dq.load_into(&fs::read(&drive_fixed).unwrap()).expect("fixed driving blob is valid");
    let mut src = String::new();
    mdn_core::codegen::write_qexpr(&dq, &mut src).unwrap();
    fs::write(out.join("drive_qnet.rs"), src).unwrap();
    let ticks = replay::parse(&fs::read_to_string(&replay_path).unwrap()).expect("replay file parses");
    let mut g = String::from("&[\n");
    for t in ticks {
        g.push_str(&format!("({:?}, {:?}, {:?}),\n", t.frame, t.f32, t.fixed));
    }
    g.push(']');
    fs::write(out.join("replay_ticks.rs"), g).unwrap();

    let cases = golden::parse(&fs::read_to_string(&text_path).unwrap()).expect("golden file parses");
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
