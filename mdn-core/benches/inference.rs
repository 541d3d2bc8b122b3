//! Host latency of one forward pass + variance decomposition of the paper's
//! network (7 → 256 → 256, K = 10, D = 2), batch 1.
//!
//! Run: `cargo bench -p mdn-core --bench inference`. Criterion reports the
//! median; docs/performance.md quotes it. The `_scalar` benchmarks force the
//! portable kernels (SSE2 on a baseline build); the others take what
//! `Isa::detect` finds (AVX2 where the processor has it).
// criterion_group! defines an undocumented `pub fn benches`.
#![allow(missing_docs)]

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use mdn_core::__kernels::Isa;
use mdn_core::blob::Section;
use mdn_core::{PaperNetwork, Scratch};

fn paper_network() -> Box<PaperNetwork> {
    // Deterministic, non-trivial weights (values do not change the timing:
    // the evaluator has no data-dependent branches in its kernels).
    let mut net = Box::new(mdn_core::NetworkParts::zeroed());
    let mut rng = mdn_core::__test_rng::SplitMix64(0x1234_5678);
    let mut next = move || rng.uniform(-0.5, 0.5) * 0.15;
    for w in net.w1_tiled.as_flattened_mut() {
        *w = next() * 4.0;
    }
    for w in net.w2_tiled.as_flattened_mut() {
        *w = next();
    }
    for w in net.logit_w_tiled.as_flattened_mut() {
        *w = next();
    }
    for w in net.mean_w_tiled.as_flattened_mut().as_flattened_mut() {
        *w = next();
    }
    for w in net.var_w_tiled.as_flattened_mut().as_flattened_mut() {
        *w = next();
    }
    Box::new(PaperNetwork::from_parts(*net).unwrap())
}

/// The same forward pass as plain row-major loops with libm tanh: the
/// in-run reference that the README's speed-up ratio is measured against.
struct Naive {
    layers: Vec<(Vec<Vec<f32>>, Vec<f32>)>,
}

impl Naive {
    fn new(net: &PaperNetwork) -> Naive {
        use mdn_core::layout::tiled_index;
        let rows = |w: &[f32], n: usize, m: usize| -> Vec<Vec<f32>> {
            (0..m).map(|i| (0..n).map(|j| w[tiled_index(n, m, j, i).unwrap()]).collect()).collect()
        };
        let s = |section| net.section(section);
        let mut head_w = rows(s(Section::LogitW), 256, 10);
        head_w.extend(rows(s(Section::MeanW), 256, 20));
        head_w.extend(rows(s(Section::VarW), 256, 20));
        let mut head_b = s(Section::LogitB).to_vec();
        head_b.extend(s(Section::MeanB));
        head_b.extend(s(Section::VarB));
        Naive {
            layers: vec![
                (rows(s(Section::W1), 7, 256), s(Section::B1).to_vec()),
                (rows(s(Section::W2), 256, 256), s(Section::B2).to_vec()),
                (head_w, head_b),
            ],
        }
    }

    fn explained(&self, x: &[f32]) -> f32 {
        let mut h: Vec<f32> = x.to_vec();
        for (n, (w, b)) in self.layers.iter().enumerate() {
            let y: Vec<f32> =
                w.iter().zip(b).map(|(r, b)| r.iter().zip(&h).map(|(w, x)| w * x).sum::<f32>() + b).collect();
            h = if n < 2 { y.into_iter().map(libm::tanhf).collect() } else { y };
        }
        let max = h[..10].iter().copied().fold(f32::MIN, f32::max);
        let e: Vec<f32> = h[..10].iter().map(|l| libm::expf(l - max)).collect();
        let s: f32 = e.iter().sum();
        let mut mean = [0.0f32; 2];
        for k in 0..10 {
            for d in 0..2 {
                mean[d] += e[k] / s * h[10 + 2 * k + d];
            }
        }
        (0..10).map(|k| e[k] / s * (0..2).map(|d| (h[10 + 2 * k + d] - mean[d]).powi(2)).sum::<f32>()).sum()
    }
}

fn bench(c: &mut Criterion) {
    let net = paper_network();
    let mut scratch = Scratch::new();
    let x = [12.0f32, 30.0, 8.5, 20.0, 44.0, 3.0, 0.4];
    c.bench_function("paper_mdn_forward_and_decomposition", |b| {
        b.iter(|| net.evaluate(black_box(&x), &mut scratch).map(|p| p.uncertainty.explained_sum()))
    });
    c.bench_function("paper_mdn_forward_and_decomposition_scalar", |b| {
        b.iter(|| {
            mdn_core::__kernels::evaluate_with(&net, Isa::Scalar, black_box(&x), &mut scratch)
                .map(|p| p.uncertainty.explained_sum())
        })
    });
    let naive = Naive::new(&net);
    c.bench_function("naive_row_major_reference", |b| b.iter(|| naive.explained(black_box(&x))));
    let h1 = [0.3f32; 256];
    let mut h2 = [0.0f32; 256];
    c.bench_function("dense_256x256", |b| {
        b.iter(|| {
            mdn_core::__kernels::dense(net.section(Section::W2), net.section(Section::B2), black_box(&h1), &mut h2)
        })
    });
    c.bench_function("dense_256x256_scalar", |b| {
        b.iter(|| {
            mdn_core::__kernels::dense_with(
                Isa::Scalar,
                net.section(Section::W2),
                net.section(Section::B2),
                black_box(&h1),
                &mut h2,
            )
        })
    });
    println!("kernels detected: {:?}", Isa::detect());
}

criterion_group!(benches, bench);
criterion_main!(benches);
