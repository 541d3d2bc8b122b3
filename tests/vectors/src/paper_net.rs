//! The paper-sized network with seeded random weights used by the golden
//! vectors (the Cortex-M run also measures its instruction counts, which do
//! not depend on the weights' values).

use crate::rng::SplitMix64;
use mdn_core::blob::{Metadata, ModelKind, Note};
use mdn_core::{NetworkParts, PaperNetwork};

/// Seed of the golden network.
pub const GOLDEN_SEED: u64 = 20_181_001;

/// Builds the golden network: Xavier-uniform weights, small biases, driving-
/// like input statistics and a non-trivial output de-normalisation.
pub fn golden_network() -> Box<PaperNetwork> {
    let mut rng = SplitMix64(GOLDEN_SEED);
    let mut net = Box::new(NetworkParts::zeroed());
    let xavier = |rng: &mut SplitMix64, fan_in: usize, fan_out: usize, w: &mut [f32]| {
        let a = (6.0 / (fan_in + fan_out) as f32).sqrt();
        w.iter_mut().for_each(|v| *v = rng.uniform(-a, a));
    };
    xavier(&mut rng, 7, 256, net.w1_tiled.as_flattened_mut());
    xavier(&mut rng, 256, 256, net.w2_tiled.as_flattened_mut());
    xavier(&mut rng, 256, 10, net.logit_w_tiled.as_flattened_mut());
    xavier(&mut rng, 256, 20, net.mean_w_tiled.as_flattened_mut().as_flattened_mut());
    xavier(&mut rng, 256, 20, net.var_w_tiled.as_flattened_mut().as_flattened_mut());
    for b in [&mut net.b1[..], &mut net.b2[..], &mut net.logit_b[..]] {
        b.iter_mut().for_each(|v| *v = rng.uniform(-0.1, 0.1));
    }
    for b in [net.mean_b.as_flattened_mut(), net.var_b.as_flattened_mut()] {
        b.iter_mut().for_each(|v| *v = rng.uniform(-0.5, 0.5));
    }
    net.input_mean = [30.0, 30.0, 30.0, 25.0, 25.0, 25.0, 0.0];
    net.input_std = [20.0, 20.0, 20.0, 18.0, 18.0, 18.0, 0.6];
    net.output_mean = [0.9, 0.0];
    net.output_std = [0.1, 0.3];
    net.safe_threshold = Some(-2.0);
    net.meta = Metadata {
        kind: ModelKind::Untrained,
        seed: GOLDEN_SEED,
        data_hash: 0,
        note: Note::new("golden: seeded random weights"),
    };
    // The values above pass every check (finite, positive stds).
    Box::new(PaperNetwork::from_parts(*net).expect("the golden network's parts are valid"))
}

/// Golden raw inputs: random features around the statistics, then edge cases
/// (all zero, clamped huge values, tiny values, a NaN and an ∞ that must fail).
pub fn golden_inputs() -> Vec<[f32; 7]> {
    let mut rng = SplitMix64(GOLDEN_SEED ^ 0xABCD);
    let mut v: Vec<[f32; 7]> = (0..48)
        .map(|_| {
            let mut x = [0.0; 7];
            for (i, x) in x.iter_mut().enumerate() {
                *x = if i < 6 { rng.uniform(0.0, 80.0) } else { rng.uniform(-1.8, 1.8) };
            }
            x
        })
        .collect();
    v.push([0.0; 7]);
    v.push([1e30, -1e30, 3.0e38, 0.0, 80.0, 1e-30, -1e20]);
    v.push([f32::MIN_POSITIVE, -0.0, 1e-38, 5.0, 5.0, 5.0, 0.001]);
    v.push([80.0, 0.0, 80.0, 80.0, 0.0, 80.0, -1.8]);
    v.push([f32::NAN, 1.0, 2.0, 3.0, 4.0, 5.0, 0.0]);
    v.push([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, f32::INFINITY]);
    v
}
