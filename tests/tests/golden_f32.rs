//! The committed f32 golden vectors, checked bit for bit on the host (the
//! Cortex-M4F firmware in `qemu-cortex-m/` checks the same file under QEMU).

use mdn_core::{PaperNetwork, Scratch};
use ualfd_test_vectors::golden::{self, Case};
use ualfd_test_vectors::golden_words::prediction_words;
use ualfd_test_vectors::paper_net::{golden_inputs, golden_network};

const BLOB: &[u8] = include_bytes!("../golden/paper_f32.blob");
const TEXT: &str = include_str!("../golden/paper_f32.txt");

#[test]
fn host_outputs_match_the_golden_file_bit_for_bit() {
    let mut net = Box::new(PaperNetwork::zeroed());
    net.load_into(BLOB).unwrap();
    let cases = golden::parse(TEXT).unwrap();
    assert!(cases.len() >= 50);
    assert!(cases.iter().any(|c| c.output.is_none()), "the file must hold failing (NaN/∞) cases too");
    let mut scratch = Scratch::new();
    for (i, Case { input, output }) in cases.iter().enumerate() {
        let got = net.evaluate(&input.map(f32::from_bits), &mut scratch).ok().map(|p| prediction_words(&p));
        assert_eq!(&got, output, "golden case {i}");
    }
}

#[test]
fn the_generator_reproduces_the_committed_files() {
    let net = golden_network();
    let mut bytes = vec![0u8; net.blob_len().unwrap()];
    net.write_blob(&mut bytes).unwrap();
    assert!(bytes == BLOB, "`cargo xtask golden` would write a different blob: rerun it and commit");
    let inputs: Vec<[u32; 7]> = golden_inputs().iter().map(|x| x.map(f32::to_bits)).collect();
    let committed: Vec<[u32; 7]> = golden::parse(TEXT).unwrap().iter().map(|c| c.input).collect();
    assert_eq!(inputs, committed);
}

#[test]
fn parser_names_the_bad_line() {
    let err = golden::parse("# c\n00000000 | ERR\n").unwrap_err();
    assert!(err.contains("line 2"), "{err}");
    let err = golden::parse("nonsense\n").unwrap_err();
    assert!(err.contains("line 1"), "{err}");
}

#[test]
fn run_time_sized_network_matches_the_typed_one_bit_for_bit() {
    use mdn_core::{Blob, Buffer, DynNetwork, DynPrediction};
    let blob = Blob::parse(BLOB).unwrap();
    let values: Vec<f32> = blob.values().collect();
    let dynet = DynNetwork::new(blob.header(), &values).unwrap();
    let mut net = Box::new(PaperNetwork::zeroed());
    net.load_into(BLOB).unwrap();
    let mut scratch = Scratch::new();
    let mut dyn_scratch = vec![0.0; dynet.scratch_len()];
    let mut outputs = [0.0f32; 10 + 20 + 20 + 3 * 2];
    for x in golden_inputs() {
        let mut out = DynPrediction::new(&dynet, &mut outputs).unwrap();
        let dyn_ok = dynet.evaluate(&x, &mut dyn_scratch, &mut out).is_ok();
        let typed = net.evaluate(&x, &mut scratch);
        assert_eq!(dyn_ok, typed.is_ok());
        if let Ok(p) = typed {
            let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(out.weights), bits(&p.mixture.weights));
            assert_eq!(bits(out.means), bits(p.mixture.means.as_flattened()));
            assert_eq!(bits(out.variances), bits(p.mixture.variances.as_flattened()));
            assert_eq!(bits(out.explained), bits(&p.uncertainty.explained));
            assert_eq!(bits(out.unexplained), bits(&p.uncertainty.unexplained));
            assert_eq!(bits(out.mean), bits(&p.uncertainty.mean));
            // The features either pass leaves are the same too.
            assert_eq!(bits(dynet.features(&dyn_scratch)), bits(scratch.features()));
        }
    }
    let mut short = vec![0.0; 3];
    assert!(dynet.features(&short).is_empty());
    let mut out = DynPrediction::new(&dynet, &mut outputs).unwrap();
    let e = dynet.evaluate(&[0.0; 7], &mut short, &mut out).unwrap_err();
    assert_eq!(e, mdn_core::Error::BufferLength { buffer: Buffer::Scratch, expected: 519, found: 3 });
    assert_eq!(e.to_string(), "the scratch buffer has length 3, the network needs 519");
    let e = DynPrediction::new(&dynet, &mut outputs[1..]).unwrap_err();
    assert_eq!(e, mdn_core::Error::BufferLength { buffer: Buffer::Outputs, expected: 56, found: 55 });
}

/// The paper-sized blob: every truncation, every single-bit flip of the
/// header and of the first and last 512 payload bytes, and 2 000 flips spread
/// over the rest — all rejected with a typed error, none panics, the
/// destination untouched. (Every flip of a whole small blob is tested in
/// mdn-core's blob_properties; CRC-32 detects every single-bit error, so the
/// 2.6 million flips of this blob would all reach the same check.)
#[test]
fn the_paper_blob_rejects_truncations_and_bit_flips() {
    let mut dest = Box::new(PaperNetwork::zeroed());
    let before = dest.clone();
    for n in 0..BLOB.len() {
        assert!(mdn_core::Blob::parse(&BLOB[..n]).is_err(), "truncation to {n} bytes accepted");
    }
    let header_len = BLOB.len() - PaperNetwork::DIMS.payload_len().unwrap() * 4 - 4;
    let mut bits: Vec<usize> = (0..(header_len + 512) * 8).collect();
    bits.extend((BLOB.len() - 512) * 8..BLOB.len() * 8);
    let mut rng = ualfd_test_vectors::rng::SplitMix64(99);
    bits.extend((0..2000).map(|_| (rng.next_u64() % (BLOB.len() as u64 * 8)) as usize));
    let mut bytes = BLOB.to_vec();
    for bit in bits {
        bytes[bit / 8] ^= 1 << (bit % 8);
        assert!(dest.load_into(&bytes).is_err(), "flip of bit {bit} accepted");
        bytes[bit / 8] ^= 1 << (bit % 8);
    }
    assert!(dest == before, "rejected blobs left the destination untouched");
    assert!(dest.load_into(&bytes).is_ok());
}

/// Every one of the 2.6 million single-bit flips of the paper-sized blob
/// (34 minutes on 2 threads of a shared machine in release; not in CI — run it with
/// `cargo test --release -p ualfd-tests --test golden_f32 -- --ignored`).
#[test]
#[ignore]
fn every_bit_flip_of_the_paper_blob_is_rejected() {
    let bits = BLOB.len() * 8;
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    std::thread::scope(|s| {
        for t in 0..threads {
            s.spawn(move || {
                let mut bytes = BLOB.to_vec();
                for bit in (t..bits).step_by(threads) {
                    bytes[bit / 8] ^= 1 << (bit % 8);
                    assert!(mdn_core::Blob::parse(&bytes).is_err(), "flip of bit {bit} accepted");
                    bytes[bit / 8] ^= 1 << (bit % 8);
                }
            });
        }
    });
}

/// The scalar and the AVX2 dense kernels, each asked for explicitly, give the
/// golden file's bits on every case (where the processor has no AVX2, both
/// runs take the scalar kernels, and the test says so).
#[test]
fn scalar_and_avx2_kernels_both_give_the_golden_bits() {
    use mdn_core::__kernels::{evaluate_with, Isa};
    if !Isa::Avx2.is_available() {
        eprintln!("this processor has no AVX2: only the scalar kernels are checked");
    }
    let mut net = Box::new(PaperNetwork::zeroed());
    net.load_into(BLOB).unwrap();
    let cases = golden::parse(TEXT).unwrap();
    let mut scratch = Scratch::new();
    for isa in [Isa::Scalar, Isa::Avx2] {
        for (i, Case { input, output }) in cases.iter().enumerate() {
            let x = input.map(f32::from_bits);
            let got = evaluate_with(&net, isa, &x, &mut scratch).ok().map(|p| prediction_words(&p));
            assert_eq!(&got, output, "golden case {i}, {isa:?} kernels");
        }
    }
}

/// The shipped driving blobs (K = 10 over D = 2 and D = 3, K = 1, the RegNet:
/// each head shape the AVX2 kernels fuse in its own way) on the golden inputs
/// and on 500 seeded random inputs around each blob's input mean: the AVX2
/// kernels give the scalar kernels' bits on every output.
#[test]
fn avx2_kernels_match_scalar_on_the_shipped_blobs() {
    use mdn_core::__kernels::{evaluate_with, Isa};
    fn check<const IN: usize, const D: usize, const K: usize>(bytes: &[u8], name: &str) {
        let mut net = Box::new(mdn_core::Network::<IN, 256, 256, K, D>::zeroed());
        net.load_into(bytes).unwrap();
        let mut rng = ualfd_test_vectors::rng::SplitMix64(7);
        let mut inputs: Vec<[f32; IN]> = (0..500)
            .map(|_| {
                std::array::from_fn(|i| {
                    let u = (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
                    net.input_mean()[i] + (u - 0.5) * 8.0 * net.input_std()[i]
                })
            })
            .collect();
        if IN == 7 {
            inputs.extend(golden_inputs().iter().map(|x| std::array::from_fn(|i| x[i])));
        }
        let (mut s1, mut s2) = (Scratch::new(), Scratch::new());
        for (n, x) in inputs.iter().enumerate() {
            let a = evaluate_with(&net, Isa::Scalar, x, &mut s1);
            let b = evaluate_with(&net, Isa::Avx2, x, &mut s2);
            let words = |p: &Result<mdn_core::Prediction<K, D>, mdn_core::Error>| {
                p.as_ref().ok().map(|p| {
                    let m = &p.mixture;
                    let u = &p.uncertainty;
                    let parts: [&[f32]; 6] = [
                        &m.weights,
                        m.means.as_flattened(),
                        m.variances.as_flattened(),
                        &u.mean,
                        &u.explained,
                        &u.unexplained,
                    ];
                    parts.concat().iter().map(|v| v.to_bits()).collect::<Vec<u32>>()
                })
            };
            assert_eq!(words(&a), words(&b), "{name}, input {n}");
        }
    }
    check::<7, 2, 10>(include_bytes!("../../models/mdn_k10.blob"), "mdn_k10");
    check::<7, 2, 1>(include_bytes!("../../models/mdn_k1.blob"), "mdn_k1");
    check::<7, 2, 1>(include_bytes!("../../models/regnet.blob"), "regnet");
    check::<10, 3, 10>(include_bytes!("../../models/speed/mdn_k10.blob"), "speed/mdn_k10");
}
