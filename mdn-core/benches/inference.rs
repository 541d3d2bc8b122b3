//! Host latency of one forward pass + variance decomposition of the paper's
//! network (7 → 256 → 256, K = 10, D = 2), batch 1.
//!
//! Run: `cargo bench -p mdn-core --bench inference`. Criterion reports the
//! median; the README quotes it.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use mdn_core::{PaperNetwork, Scratch};

fn paper_network() -> Box<PaperNetwork> {
    // Deterministic, non-trivial weights (values do not change the timing:
    // the evaluator has no data-dependent branches in its kernels).
    let mut net = Box::new(PaperNetwork::zeroed());
    let mut s = 0x1234_5678u32;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        (s as f32 / u32::MAX as f32 - 0.5) * 0.15
    };
    for w in net.w1.as_flattened_mut() {
        *w = next() * 4.0;
    }
    for w in net.w2.as_flattened_mut() {
        *w = next();
    }
    for w in net.logit_w.as_flattened_mut() {
        *w = next();
    }
    for w in net.mean_w.as_flattened_mut().as_flattened_mut() {
        *w = next();
    }
    for w in net.var_w.as_flattened_mut().as_flattened_mut() {
        *w = next();
    }
    net
}

fn bench(c: &mut Criterion) {
    let net = paper_network();
    let mut scratch = Scratch::new();
    let x = [12.0f32, 30.0, 8.5, 20.0, 44.0, 3.0, 0.4];
    c.bench_function("paper_mdn_forward_and_decomposition", |b| {
        b.iter(|| net.evaluate(black_box(&x), &mut scratch).map(|p| p.uncertainty.explained_sum()))
    });
    let h1 = [0.3f32; 256];
    let mut h2 = [0.0f32; 256];
    c.bench_function("dense_256x256", |b| {
        b.iter(|| mdn_core::kernel::dense(net.w2.as_flattened(), &net.b2, black_box(&h1), &mut h2))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
