//! The AVX2 kernels give the scalar kernels' bits: random layers of many odd
//! sizes (every tile width and mix of widths), short slices, the activation
//! over a sweep of bit patterns, and whole networks of odd shapes (the heads'
//! side-by-side pass takes another path for each shape). On a processor
//! without AVX2 both sides run the scalar kernels and the tests say so.

use mdn_core::__kernels::{dense_tanh_with, dense_with, evaluate_with, Isa};
use mdn_core::__test_rng::SplitMix64;
use mdn_core::{Network, NetworkParts, Scratch};

/// The workspace's test generator, with the draws these tests need.
struct Rng(SplitMix64);

impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(SplitMix64(seed))
    }

    fn next(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform in [-1, 1), times a magnitude spread over 2^-20 … 2^12 now and then,
    /// so sums round differently in every order.
    fn value(&mut self) -> f32 {
        let u = (self.next() >> 40) as f32 / (1u64 << 23) as f32 - 1.0;
        match self.next() % 8 {
            0 => u * f32::powi(2.0, (self.next() % 33) as i32 - 20),
            _ => u,
        }
    }

    fn vec(&mut self, n: usize) -> Vec<f32> {
        (0..n).map(|_| self.value()).collect()
    }
}

fn note_if_no_avx2() {
    if !Isa::Avx2.is_available() {
        eprintln!("this processor has no AVX2: both sides run the scalar kernels");
    }
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn detection_is_consistent() {
    assert!(Isa::Scalar.is_available());
    assert_eq!(Isa::detect() == Isa::Avx2, Isa::Avx2.is_available());
    assert_eq!(Isa::detect(), Isa::detect(), "cached");
}

#[test]
fn random_layers_of_odd_sizes_are_bit_identical() {
    note_if_no_avx2();
    let mut rng = Rng::new(0x9e37_79b9_7f4a_7c15);
    let inputs = [0, 1, 2, 3, 7, 13, 31, 64, 127, 256, 257];
    let outputs =
        [1, 2, 3, 4, 5, 7, 8, 9, 10, 15, 16, 17, 20, 23, 30, 31, 32, 33, 47, 50, 63, 64, 65, 100, 255, 256, 257];
    for &n in &inputs {
        for &m in &outputs {
            let w = rng.vec(n * m);
            let b = rng.vec(m);
            let x = rng.vec(n);
            for tanh in [false, true] {
                let f = if tanh { dense_tanh_with } else { dense_with };
                let mut scalar = vec![f32::NAN; m];
                let mut avx2 = vec![f32::NAN; m];
                f(Isa::Scalar, &w, &b, &x, &mut scalar);
                f(Isa::Avx2, &w, &b, &x, &mut avx2);
                assert_eq!(bits(&scalar), bits(&avx2), "{n} inputs, {m} outputs, tanh {tanh}");
                assert!(scalar.iter().all(|v| v.is_finite()));
            }
        }
    }
}

#[test]
fn short_slices_compute_and_leave_the_same_outputs() {
    let mut rng = Rng::new(5);
    let (n, m) = (9, 45); // tiles 16 + 16 + 8 + 4 + 1
    let w = rng.vec(n * m);
    let b = rng.vec(m);
    let x = rng.vec(n);
    for cut_w in [0, 1, 16 * n - 1, 16 * n, 32 * n + 3, 40 * n, 44 * n, n * m - 1, n * m] {
        for cut_b in [0, 15, 16, 33, 40, 44, 45] {
            for cut_out in [0, 8, 16, 32, 41, 45] {
                for f in [dense_with, dense_tanh_with] {
                    let mut scalar = vec![9.0f32; cut_out];
                    let mut avx2 = vec![9.0f32; cut_out];
                    f(Isa::Scalar, &w[..cut_w], &b[..cut_b], &x, &mut scalar);
                    f(Isa::Avx2, &w[..cut_w], &b[..cut_b], &x, &mut avx2);
                    assert_eq!(bits(&scalar), bits(&avx2), "w {cut_w}, bias {cut_b}, out {cut_out}");
                }
            }
        }
    }
}

#[test]
fn tanh_layers_are_bit_identical_on_special_and_swept_values() {
    // Identity weights (0 + v·1 is v, −0 apart), so the activation sees each
    // value as given: ±0, ±∞, NaN, subnormals, the clamp and its neighbours, and a
    // stride through all 2^32 bit patterns.
    let c = mdn_core::activation::TANH_CLAMP;
    let mut values = vec![
        0.0,
        -0.0,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        -f32::NAN,
        f32::MIN_POSITIVE,
        1.0e-40,
        -1.0e-40,
        f32::MAX,
        f32::MIN,
        c,
        -c,
        f32::from_bits(c.to_bits() + 1),
        f32::from_bits(c.to_bits() - 1),
        -f32::from_bits(c.to_bits() + 1),
    ];
    values.extend((0..=u32::MAX).step_by(4099).map(f32::from_bits));
    for chunk in values.chunks(257) {
        let m = chunk.len();
        // One input of value 1: out[i] = w(0, i)·1 + 0, tiled layout of a 1 × m layer = w in order.
        let mut scalar = vec![0.0f32; m];
        let mut avx2 = vec![0.0f32; m];
        dense_tanh_with(Isa::Scalar, chunk, &vec![0.0; m], &[1.0], &mut scalar);
        dense_tanh_with(Isa::Avx2, chunk, &vec![0.0; m], &[1.0], &mut avx2);
        for ((s, a), v) in scalar.iter().zip(&avx2).zip(chunk) {
            assert!(s.to_bits() == a.to_bits() || (s.is_nan() && a.is_nan()), "tanh({v:e}): {s:e} vs {a:e}");
            if !v.is_nan() {
                // The pre-activation is 0 + v·1 (so −0 arrives as +0).
                assert_eq!(s.to_bits(), mdn_core::activation::tanh(0.0 + *v * 1.0).to_bits());
            }
        }
    }
}

/// A network of random weights, scaled so the hidden units do not all saturate.
fn random_network<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize>(
    seed: u64,
) -> Box<Network<IN, H1, H2, K, D>> {
    let mut rng = Rng::new(seed);
    let mut p = Box::new(NetworkParts::<IN, H1, H2, K, D>::zeroed());
    let mut fill = |w: &mut [f32], scale: f32| w.iter_mut().for_each(|v| *v = rng.value() * scale);
    fill(p.w1_tiled.as_flattened_mut(), 1.0);
    fill(&mut p.b1, 0.5);
    fill(p.w2_tiled.as_flattened_mut(), 2.0 / (H1 as f32).sqrt());
    fill(&mut p.b2, 0.5);
    fill(p.logit_w_tiled.as_flattened_mut(), 2.0 / (H2 as f32).sqrt());
    fill(&mut p.logit_b, 1.0);
    fill(p.mean_w_tiled.as_flattened_mut().as_flattened_mut(), 1.0);
    fill(p.mean_b.as_flattened_mut(), 1.0);
    fill(p.var_w_tiled.as_flattened_mut().as_flattened_mut(), 1.0);
    fill(p.var_b.as_flattened_mut(), 1.0);
    Box::new(Network::from_parts(*p).unwrap())
}

fn check_network<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize>(seed: u64) {
    let net = random_network::<IN, H1, H2, K, D>(seed);
    let mut rng = Rng::new(seed ^ 0xabcdef);
    let (mut s1, mut s2) = (Scratch::new(), Scratch::new());
    for case in 0..40 {
        let x: [f32; IN] = std::array::from_fn(|_| rng.value() * 3.0);
        let a = evaluate_with(&net, Isa::Scalar, &x, &mut s1).unwrap();
        let b = evaluate_with(&net, Isa::Avx2, &x, &mut s2).unwrap();
        let words = |p: &mdn_core::Prediction<K, D>| {
            let (m, u) = (&p.mixture, &p.uncertainty);
            [&m.weights[..], m.means.as_flattened(), m.variances.as_flattened(), &u.mean, &u.explained, &u.unexplained]
                .concat()
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<u32>>()
        };
        assert_eq!(words(&a), words(&b), "Network<{IN}, {H1}, {H2}, {K}, {D}>, case {case}");
    }
}

#[test]
fn networks_of_odd_shapes_are_bit_identical() {
    note_if_no_avx2();
    check_network::<7, 256, 256, 10, 2>(1); // the paper's: heads 8 + 2, 16 + 4, 16 + 4 in one pass
    check_network::<10, 64, 48, 10, 3>(2); // heads 8 + 2, 16 + 8 + 4 + 2 twice
    check_network::<7, 32, 32, 1, 2>(3); // heads 1, 2, 2
    check_network::<3, 37, 50, 7, 5>(4); // heads 4 + 2 + 1, 32 + 2 + 1 twice: one pass per width
    check_network::<1, 1, 1, 1, 1>(5);
    check_network::<5, 17, 200, 33, 2>(6); // 64 + 2 outputs per mean head: full tiles across heads
    check_network::<2, 100, 9, 3, 4>(7);
}
