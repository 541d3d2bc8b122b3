//! A policy network with a novelty signal beside it ([`WithNovelty`]): the
//! score [`crate::Gate::Novelty`] gates on, from mdn-core's
//! [`mdn_core::novelty`] signals, f32 or integer (then in the integer
//! tick, Q32 like its variances).

use crate::policy::{inputs, Inference, InferenceError, PolicyNet};
use crate::scalar::Scalar;
use mdn_core::fixed::QScratch;
use mdn_core::novelty::{Coreset, FeatureDensity, QCoreset, QFeatureDensity};
use mdn_core::Scratch;

/// A novelty score in arithmetic `S`, computed after the network's forward
/// pass from the features and the scratch the pass left (`Sc`, the
/// network's scratch): f32 for the f32 signals, Q32 (`u64`, the integer
/// tick's variance format) for the integer ones.
pub trait NoveltySignal<S: Scalar, Sc> {
    /// The score, ≥ 0; larger: farther from the training data.
    ///
    /// # Errors
    /// [`InferenceError`]: too few features, or the signal's evaluator
    /// refused (a non-finite value).
    fn novelty(&self, features: &[S], scratch: &Sc) -> Result<S::Variance, InferenceError>;
}

/// The squared z-distance to the nearest coreset row; reads no scratch.
impl<const IN: usize, const M: usize, Sc> NoveltySignal<f32, Sc> for Coreset<IN, M> {
    fn novelty(&self, features: &[f32], _: &Sc) -> Result<f32, InferenceError> {
        Ok(self.distance_sq(inputs(features)?)?)
    }
}

/// The integer coreset's squared distance, Q32.
impl<const IN: usize, const M: usize, Sc> NoveltySignal<i32, Sc> for QCoreset<IN, M> {
    fn novelty(&self, features: &[i32], _: &Sc) -> Result<u64, InferenceError> {
        Ok(self.distance_sq_q32(inputs(features)?))
    }
}

/// The feature density's score on the last hidden layer the pass left in
/// the scratch: no second pass, and a density whose width is not the
/// network's does not compile.
impl<const H1: usize, const H2: usize, const R: usize, const C: usize> NoveltySignal<f32, Scratch<H1, H2>>
    for FeatureDensity<H2, R, C>
{
    fn novelty(&self, _: &[f32], scratch: &Scratch<H1, H2>) -> Result<f32, InferenceError> {
        Ok(self.score(scratch.features())?)
    }
}

/// The integer feature density's score, Q32, on the integer network's
/// features.
impl<const H1: usize, const H2: usize, const R: usize, const C: usize> NoveltySignal<i32, QScratch<H1, H2>>
    for QFeatureDensity<H2, R, C>
{
    fn novelty(&self, _: &[i32], scratch: &QScratch<H1, H2>) -> Result<u64, InferenceError> {
        Ok(self.score_q32(scratch.features()))
    }
}

/// A policy network and a novelty signal as one [`PolicyNet`]: the
/// network's inference with [`Inference::novelty`] set. Both are anything
/// that dereferences to them (`&T` in firmware, `Box<T>` on the host).
///
/// ```
/// use mdn_core::novelty::{Coreset, CoresetParts};
/// use mdn_core::{Network, NetworkParts};
/// use ualfd_controller::{PolicyNet, WithNovelty};
/// type Tiny = Network<7, 4, 4, 1, 2>;
/// let net = Tiny::from_parts(NetworkParts { mean_b: [[1.0, 0.0]], ..NetworkParts::zeroed() })?;
/// let rows = CoresetParts { input_mean: [0.0; 7], input_std: [1.0; 7], rows_z: [[0.0; 7]], rows: 1 };
/// let coreset = Coreset::from_parts(rows)?;
/// let gated = WithNovelty { net: &net, signal: &coreset };
/// let mut scratch = <WithNovelty<&Tiny, &Coreset<7, 1>> as PolicyNet>::scratch();
/// let out = gated.infer(&[3.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0], &mut scratch).unwrap();
/// assert_eq!(out.novelty, Some(25.0)); // 3² + 4² from the one row at 0
/// # Ok::<(), mdn_core::BlobError>(())
/// ```
#[derive(Clone, Copy, Debug)]
pub struct WithNovelty<B, G> {
    /// The policy network.
    pub net: B,
    /// Its novelty signal.
    pub signal: G,
}

impl<S, B, G> PolicyNet<S> for WithNovelty<B, G>
where
    S: Scalar,
    B: core::ops::Deref,
    B::Target: PolicyNet<S>,
    G: core::ops::Deref,
    G::Target: NoveltySignal<S, <B::Target as PolicyNet<S>>::Scratch>,
{
    type Scratch = <B::Target as PolicyNet<S>>::Scratch;

    fn scratch() -> Self::Scratch {
        <B::Target as PolicyNet<S>>::scratch()
    }

    /// The network's error first, then the signal's.
    fn infer(&self, features: &[S], scratch: &mut Self::Scratch) -> Result<Inference<S>, InferenceError> {
        let inference = self.net.infer(features, scratch)?;
        let novelty = self.signal.novelty(features, scratch)?;
        Ok(Inference { novelty: Some(novelty), ..inference })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mdn_core::novelty::{CoresetParts, FeatureDensityParts};
    use mdn_core::{Network, NetworkParts};

    type Tiny = Network<7, 4, 3, 1, 2>;

    /// One direction along the first of 3 features, weight 2; the residual weighs 1.
    fn one_direction() -> FeatureDensityParts<3, 1, 1> {
        FeatureDensityParts {
            mean: [0.0; 3],
            basis: [[1.0, 0.0, 0.0]],
            centres: [[0.0]],
            precisions: [[2.0]],
            offsets: [0.0],
            residual_precision: 1.0,
        }
    }

    #[test]
    fn the_feature_density_reads_the_pass_it_follows() {
        let parts = NetworkParts { b2: [0.5, -0.25, 0.0], mean_b: [[1.0, 0.0]], ..NetworkParts::zeroed() };
        let net = Tiny::from_parts(parts).unwrap();
        let density = FeatureDensity::from_parts(one_direction()).unwrap();
        let gated = WithNovelty { net: &net, signal: &density };
        let mut scratch = Scratch::new();
        let out = gated.infer(&[0.0; 7], &mut scratch).unwrap();
        let h = [0.5f32.tanh(), (-0.25f32).tanh(), 0.0];
        let want = 2.0 * h[0] * h[0] + h[1] * h[1];
        assert!((out.novelty.unwrap() - want).abs() < 1e-6, "{out:?}");
        // The network's own answer is unchanged.
        assert_eq!(Inference { novelty: None, ..out }, net.infer(&[0.0; 7], &mut scratch).unwrap());
    }

    /// The integer density scores the integer pass's own features, in Q32.
    #[test]
    fn the_integer_feature_density_reads_the_pass_it_follows() {
        use mdn_core::fixed::{QNetwork, QNetworkParts, QScratch};
        use mdn_core::novelty::QFeatureDensity;
        // Zero weights: the last hidden layer is tanh of its biases (Q15 at exponent 0).
        let parts = QNetworkParts { b2: [16384, -8192, 0], mean_b: [[32768, 0]], ..QNetworkParts::zeroed() };
        let net = QNetwork::<7, 4, 3, 1, 2>::from_parts(parts).unwrap();
        let density = QFeatureDensity::from_parts(QFeatureDensity::quantise(&one_direction()).unwrap());
        let gated = WithNovelty { net: &net, signal: &density };
        let mut scratch = QScratch::new();
        let out = PolicyNet::<i32>::infer(&gated, &[0; 7], &mut scratch).unwrap();
        let h = scratch.features();
        assert!(h[0] > 0 && h[1] < 0, "{h:?}");
        assert_eq!(out.novelty, Some(density.score_q32(h)));
        // 2·tanh(0.5)² + tanh(0.25)² ≈ 0.488, within the quantisation.
        let score = out.novelty.unwrap() as f64 / 2f64.powi(32);
        let want = 2.0 * 0.5f64.tanh().powi(2) + 0.25f64.tanh().powi(2);
        assert!((score - want).abs() < 1e-3, "{score} vs {want}");
    }

    #[test]
    fn errors_come_through() {
        let net = Tiny::from_parts(NetworkParts::zeroed()).unwrap();
        let rows = CoresetParts { input_mean: [0.0; 7], input_std: [1.0; 7], rows_z: [[0.0; 7]], rows: 1 };
        let coreset = Coreset::from_parts(rows).unwrap();
        let gated = WithNovelty { net: &net, signal: &coreset };
        let mut scratch = Scratch::new();
        let e = gated.infer(&[0.0; 6], &mut scratch).unwrap_err();
        assert_eq!(e, InferenceError::TooFewFeatures { needed: 7, given: 6 });
        let nan = [f32::NAN, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert_eq!(
            gated.infer(&nan, &mut scratch).unwrap_err(),
            InferenceError::Evaluator(mdn_core::Error::NonFiniteInput { index: 0 })
        );
    }
}
