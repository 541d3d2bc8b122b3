//! MC dropout on the ECU (Gal & Ghahramani 2016, as in the paper's
//! baselines): `T` stochastic passes of a network trained with inverted
//! dropout, each with fresh masks on both hidden layers; the spread of the
//! passes' means is the epistemic variance, the mean of their variances the
//! aleatoric one. Heap-free; the masks come from a caller-owned, seeded
//! [`DropoutMasks`] stream, so the same seed gives the same bits on every
//! target.
//!
//! A pass is [`crate::Network::evaluate`] with each hidden activation, after
//! its `tanh`, multiplied by `1/keep` with probability `keep` and by 0
//! otherwise (the trainer's inverted dropout). Its sample is the pass's
//! mixture mean `μ_t` and total variance `σ²_t` = explained + unexplained (for
//! a density network, K = 1, its μ and σ²). Per output dimension, in raw
//! output units:
//!
//! * `mean` = mean of the `μ_t`;
//! * `epistemic` = population variance of the `μ_t` (Welford's update, f32);
//! * `aleatoric` = mean of the `σ²_t`.
//!
//! Cost: `T` inferences plus one 64-bit draw per two hidden units per pass
//! (the workspace's SplitMix64). On a Cortex-M4F, 20 passes of a
//! 7 → 256 → 256 density network (K = 1) beside one paper-sized MDN cost
//! 2 667 360 instructions, 20.07× the MDN's inference alone
//! (`qemu-cortex-m/src/bin/mc.rs`; docs/performance.md). Stack: one
//! [`Scratch`] plus the pass's frame.
//!
//! ```
//! use core::num::NonZeroU16;
//! use mdn_core::mc_dropout::{self, DropoutMasks};
//! use mdn_core::{Network, NetworkParts, Scratch};
//! type Tiny = Network<2, 4, 4, 1, 1>;
//! let mut parts = NetworkParts::<2, 4, 4, 1, 1>::zeroed();
//! parts.w1_tiled = [[0.5; 4]; 2];
//! parts.w2_tiled = [[0.5; 4]; 4];
//! parts.mean_w_tiled = [[[1.0]]; 4];
//! let net = Tiny::from_parts(parts).unwrap();
//! let passes = NonZeroU16::new(20).unwrap();
//!
//! // keep = 1 masks nothing: the passes agree, the spread is exactly zero.
//! let mut all = DropoutMasks::new(1.0, 7).unwrap();
//! let p = mc_dropout::evaluate(&net, &[1.0, 1.0], passes, &mut all, &mut Scratch::new())?;
//! assert_eq!(p.epistemic, [0.0]);
//!
//! // keep = 0.8: the passes disagree.
//! let mut masks = DropoutMasks::new(0.8, 7).unwrap();
//! let p = mc_dropout::evaluate(&net, &[1.0, 1.0], passes, &mut masks, &mut Scratch::new())?;
//! assert!(p.epistemic[0] > 0.0);
//! # Ok::<(), mdn_core::Error>(())
//! ```

use crate::test_rng::SplitMix64;
use crate::{DynPrediction, Error, Mixture, Network, Scratch, Uncertainty};
use core::num::NonZeroU16;

/// A seeded stream of inverted-dropout masks: each hidden unit is kept (and
/// scaled by `1/keep`) when a 32-bit draw is below `keep · 2³²`, else set to
/// 0. Two units per 64-bit SplitMix64 draw, low half first.
#[derive(Clone, Debug)]
pub struct DropoutMasks {
    rng: SplitMix64,
    /// `keep · 2³²`, rounded down (2³² for keep = 1: every draw is below).
    threshold: u64,
    /// `1 / keep`.
    scale: f32,
}

impl DropoutMasks {
    /// A stream with keep probability `keep` (the training's; `(0, 1]`)
    /// starting from `seed`. `None` if `keep` is NaN, ≤ 0 or > 1.
    pub fn new(keep: f32, seed: u64) -> Option<Self> {
        if !(keep > 0.0 && keep <= 1.0) {
            return None;
        }
        // keep ∈ (0, 1]: the product is in (0, 2³²], exact in f64 to 2⁻²⁰.
        let threshold = (f64::from(keep) * 4_294_967_296.0) as u64;
        Some(DropoutMasks { rng: SplitMix64(seed), threshold, scale: 1.0 / keep })
    }

    /// The keep probability this stream was made with.
    pub fn keep(&self) -> f32 {
        1.0 / self.scale
    }

    /// Masks `h` in place with the next `h.len()` decisions.
    fn apply(&mut self, h: &mut [f32]) {
        for pair in h.chunks_mut(2) {
            let bits = self.rng.next_u64();
            for (v, draw) in pair.iter_mut().zip([bits & 0xFFFF_FFFF, bits >> 32]) {
                *v = if draw < self.threshold { *v * self.scale } else { 0.0 };
            }
        }
    }
}

/// The MC-dropout statistics per output dimension, raw output units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct McPrediction<const D: usize> {
    /// Mean over the passes of each pass's mixture mean.
    pub mean: [f32; D],
    /// Population variance over the passes of the mixture means: epistemic.
    pub epistemic: [f32; D],
    /// Mean over the passes of each pass's total variance: aleatoric.
    pub aleatoric: [f32; D],
}

/// `passes` dropout passes of `net` on the raw features `x`, masks from
/// `masks` (which goes on where it stopped, so consecutive ticks draw fresh
/// masks). `scratch` holds the last pass's activations afterwards.
///
/// # Errors
/// [`Error::NonFiniteInput`] if a feature is NaN or ±∞ (before any pass);
/// [`Error::NonFiniteOutput`] if a pass or a statistic is not finite. Never
/// panics.
pub fn evaluate<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize>(
    net: &Network<IN, H1, H2, K, D>,
    x: &[f32; IN],
    passes: NonZeroU16,
    masks: &mut DropoutMasks,
    scratch: &mut Scratch<H1, H2>,
) -> Result<McPrediction<D>, Error> {
    let mut mixture = Mixture { weights: [0.0; K], means: [[0.0; D]; K], variances: [[0.0; D]; K] };
    let mut u = Uncertainty { mean: [0.0; D], explained: [0.0; D], unexplained: [0.0; D] };
    let mut acc = McPrediction { mean: [0.0; D], epistemic: [0.0; D], aleatoric: [0.0; D] };
    let isa = crate::kernel::Isa::detect();
    for t in 1..=passes.get() {
        let mut out = DynPrediction {
            weights: &mut mixture.weights,
            means: mixture.means.as_flattened_mut(),
            variances: mixture.variances.as_flattened_mut(),
            mean: &mut u.mean,
            explained: &mut u.explained,
            unexplained: &mut u.unexplained,
        };
        net.evaluate_masked(isa, x, scratch, &mut out, Some(&mut |h| masks.apply(h)))?;
        let n = f32::from(t);
        let per_dim = acc.mean.iter_mut().zip(&mut acc.epistemic).zip(&mut acc.aleatoric);
        for ((((mean, m2), alea), &mu), (&ex, &un)) in per_dim.zip(&u.mean).zip(u.explained.iter().zip(&u.unexplained))
        {
            let delta = mu - *mean;
            *mean += delta / n;
            *m2 += delta * (mu - *mean);
            *alea += (ex + un - *alea) / n;
        }
    }
    let n = f32::from(passes.get());
    acc.epistemic.iter_mut().for_each(|m2| *m2 /= n);
    let all = acc.mean.iter().chain(&acc.epistemic).chain(&acc.aleatoric);
    if all.clone().all(|v| v.is_finite()) {
        Ok(acc)
    } else {
        Err(Error::NonFiniteOutput)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::tiled_index;
    use crate::NetworkParts;

    type Small = Network<3, 8, 6, 2, 2>;

    /// A network whose every weight is a different made-up value.
    fn parts(seed: u64) -> NetworkParts<3, 8, 6, 2, 2> {
        let mut rng = SplitMix64(seed);
        let mut p = NetworkParts::<3, 8, 6, 2, 2>::zeroed();
        p.input_mean = [0.1, -0.2, 0.3];
        p.input_std = [1.0, 2.0, 0.5];
        p.output_mean = [1.0, -3.0];
        p.output_std = [2.0, 0.5];
        p.sigma_max = 2.0;
        let mut fill = |s: &mut [f32]| s.iter_mut().for_each(|v| *v = rng.uniform(-0.8, 0.8));
        fill(p.w1_tiled.as_flattened_mut());
        fill(&mut p.b1);
        fill(p.w2_tiled.as_flattened_mut());
        fill(&mut p.b2);
        fill(p.logit_w_tiled.as_flattened_mut());
        fill(&mut p.logit_b);
        fill(p.mean_w_tiled.as_flattened_mut().as_flattened_mut());
        fill(p.mean_b.as_flattened_mut());
        fill(p.var_w_tiled.as_flattened_mut().as_flattened_mut());
        fill(p.var_b.as_flattened_mut());
        p
    }

    fn passes(n: u16) -> NonZeroU16 {
        NonZeroU16::new(n).unwrap()
    }

    #[test]
    fn keep_must_be_a_probability_above_zero() {
        for bad in [0.0, -0.1, 1.0001, f32::NAN, f32::INFINITY] {
            assert!(DropoutMasks::new(bad, 1).is_none(), "{bad}");
        }
        for good in [1e-6, 0.5, 0.8, 1.0] {
            assert_eq!(DropoutMasks::new(good, 1).unwrap().keep(), 1.0 / (1.0 / good));
        }
    }

    #[test]
    fn keep_one_is_the_plain_evaluation_with_no_spread() {
        let net = Small::from_parts(parts(1)).unwrap();
        let x = [0.4, -1.2, 2.0];
        let plain = net.evaluate(&x, &mut Scratch::new()).unwrap();
        let mut masks = DropoutMasks::new(1.0, 9).unwrap();
        let p = evaluate(&net, &x, passes(7), &mut masks, &mut Scratch::new()).unwrap();
        assert_eq!(p.mean, plain.uncertainty.mean);
        assert_eq!(p.epistemic, [0.0; 2]);
        let total: [f32; 2] =
            core::array::from_fn(|d| plain.uncertainty.explained[d] + plain.uncertainty.unexplained[d]);
        for d in 0..2 {
            assert!((p.aleatoric[d] - total[d]).abs() <= 1e-6 * total[d], "{p:?} {total:?}");
        }
    }

    /// One pass equals the plain evaluation of the network whose weights do
    /// what the mask does: a dropped unit's outgoing weights zeroed, a kept
    /// one's scaled by `1/keep`.
    #[test]
    fn a_pass_is_the_network_with_the_masked_units_rewired() {
        let keep = 0.6;
        let p = parts(2);
        let net = Small::from_parts(p.clone()).unwrap();
        let x = [1.5, 0.3, -0.7];
        let mut masks = DropoutMasks::new(keep, 78).unwrap();
        let one = evaluate(&net, &x, passes(1), &mut masks.clone(), &mut Scratch::new()).unwrap();
        // The same decisions, read off the same stream: 8 then 6 units.
        let mut m1 = [1.0f32; 8];
        let mut m2 = [1.0f32; 6];
        masks.apply(&mut m1);
        masks.apply(&mut m2);
        assert!(m1.contains(&0.0) && m1.iter().any(|&v| v > 1.0), "a mask that drops and keeps: {m1:?}");
        // Scales every weight leaving input unit `i` of a tiled layer by `mask[i]`.
        fn rewire(w: &mut [f32], outputs: usize, mask: &[f32]) {
            for (i, &m) in mask.iter().enumerate() {
                for j in 0..outputs {
                    w[tiled_index(mask.len(), outputs, i, j).unwrap()] *= m;
                }
            }
        }
        let mut rewired = p;
        rewire(rewired.w2_tiled.as_flattened_mut(), 6, &m1);
        rewire(rewired.logit_w_tiled.as_flattened_mut(), 2, &m2);
        rewire(rewired.mean_w_tiled.as_flattened_mut().as_flattened_mut(), 4, &m2);
        rewire(rewired.var_w_tiled.as_flattened_mut().as_flattened_mut(), 4, &m2);
        let plain = Small::from_parts(rewired).unwrap().evaluate(&x, &mut Scratch::new()).unwrap();
        for d in 0..2 {
            let total = plain.uncertainty.explained[d] + plain.uncertainty.unexplained[d];
            assert!((one.mean[d] - plain.uncertainty.mean[d]).abs() <= 1e-5, "{one:?} {plain:?}");
            assert!((one.aleatoric[d] - total).abs() <= 1e-5 * total.max(1.0), "{one:?} {plain:?}");
        }
        assert_eq!(one.epistemic, [0.0; 2], "one pass has no spread");
    }

    /// The statistics are the mean, population variance and mean of the
    /// single passes' samples (each pass run alone on the same stream).
    #[test]
    fn the_statistics_are_those_of_the_single_passes() {
        let net = Small::from_parts(parts(3)).unwrap();
        let x = [-0.5, 0.9, 0.1];
        let start = DropoutMasks::new(0.8, 5).unwrap();
        let t = 25u16;
        let all = evaluate(&net, &x, passes(t), &mut start.clone(), &mut Scratch::new()).unwrap();
        let mut stream = start;
        let singles: [McPrediction<2>; 25] =
            core::array::from_fn(|_| evaluate(&net, &x, passes(1), &mut stream, &mut Scratch::new()).unwrap());
        for d in 0..2 {
            let mu: f64 = singles.iter().map(|s| f64::from(s.mean[d])).sum::<f64>() / 25.0;
            let var: f64 = singles.iter().map(|s| (f64::from(s.mean[d]) - mu).powi(2)).sum::<f64>() / 25.0;
            let alea: f64 = singles.iter().map(|s| f64::from(s.aleatoric[d])).sum::<f64>() / 25.0;
            assert!((f64::from(all.mean[d]) - mu).abs() <= 1e-5 * mu.abs().max(1.0), "{all:?} {mu}");
            assert!(var > 0.0 && (f64::from(all.epistemic[d]) - var).abs() <= 1e-3 * var, "{all:?} {var}");
            assert!((f64::from(all.aleatoric[d]) - alea).abs() <= 1e-5 * alea, "{all:?} {alea}");
        }
    }

    #[test]
    fn the_kept_share_is_keep_and_a_seed_repeats_its_masks() {
        let mut masks = DropoutMasks::new(0.8, 11).unwrap();
        let mut h = [1.0f32; 10_000];
        masks.apply(&mut h);
        let kept = h.iter().filter(|&&v| v != 0.0).count();
        // Binomial(10 000, 0.8): sd 40, so ±200 is five of them.
        assert!((7_800..=8_200).contains(&kept), "{kept}");
        assert!(h.iter().all(|&v| v == 0.0 || v == 1.0 / 0.8));
        let mut again = [1.0f32; 10_000];
        DropoutMasks::new(0.8, 11).unwrap().apply(&mut again);
        assert_eq!(h, again);
        let mut other = [1.0f32; 10_000];
        DropoutMasks::new(0.8, 12).unwrap().apply(&mut other);
        assert_ne!(h, other);
    }

    /// A draw of exactly `keep · 2³²` drops its unit: `keep · 2³²` of the
    /// 2³² draws keep theirs, so the kept share is `keep` to the last draw.
    #[test]
    fn a_draw_at_the_threshold_drops_its_unit() {
        // A seed whose first draw's low half is some keep · 2³² in f32 exactly.
        let (seed, draw) = (0u64..)
            .map(|s| (s, SplitMix64(s).next_u64() & 0xFFFF_FFFF))
            .find(|&(_, d)| d >= 1 << 31 && d & 0xFF == 0)
            .unwrap();
        let keep = draw as f32 / 4_294_967_296.0;
        assert_eq!(f64::from(keep) * 4_294_967_296.0, draw as f64, "keep · 2³² is the draw");
        let mut h = [1.0f32];
        DropoutMasks::new(keep, seed).unwrap().apply(&mut h);
        assert_eq!(h, [0.0]);
        let above = keep.next_up();
        let mut h = [1.0f32];
        DropoutMasks::new(above, seed).unwrap().apply(&mut h);
        assert_eq!(h, [1.0 / above]);
    }

    #[test]
    fn consecutive_calls_draw_fresh_masks() {
        let net = Small::from_parts(parts(4)).unwrap();
        let x = [0.2, 0.2, 0.2];
        let mut masks = DropoutMasks::new(0.5, 3).unwrap();
        let a = evaluate(&net, &x, passes(3), &mut masks, &mut Scratch::new()).unwrap();
        let b = evaluate(&net, &x, passes(3), &mut masks, &mut Scratch::new()).unwrap();
        assert_ne!(a, b);
    }

    #[test]
    fn bad_input_and_overflow_are_errors() {
        let net = Small::from_parts(parts(5)).unwrap();
        let mut masks = DropoutMasks::new(0.8, 1).unwrap();
        let e = evaluate(&net, &[0.0, f32::NAN, 0.0], passes(4), &mut masks, &mut Scratch::new());
        assert_eq!(e, Err(Error::NonFiniteInput { index: 1 }));
        let mut p = parts(5);
        p.output_std = [f32::MAX, 1.0];
        p.output_mean = [f32::MAX, 0.0];
        let huge = Small::from_parts(p).unwrap();
        let e = evaluate(&huge, &[0.0; 3], passes(4), &mut masks, &mut Scratch::new());
        assert_eq!(e, Err(Error::NonFiniteOutput));
    }
}
