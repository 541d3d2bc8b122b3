//! MC dropout as a gate: MDN (K = 10) steers, and beside it an MC-dropout
//! density network runs its stochastic passes on the same features every
//! tick; the controller's explained-variance gate reads their epistemic
//! variance ([`McDropoutGate`]). A host-only policy of the studies: the
//! trainer's passes (`mdn_train::mc_dropout`), in f64 with nalgebra, not an
//! ECU form.

use mdn_core::{Network, Scratch};
use mdn_train::mc_dropout::{predict_with, McNet};
use mdn_train::train::Trained;
use nalgebra::DMatrix;
use rand::rngs::StdRng;
use rand::SeedableRng;
use ualfd_controller::{Inference, InferenceError, PolicyNet};

/// MC-dropout keep probability (the synthetic study's).
pub const MC_KEEP: f64 = 0.8;
/// MC-dropout passes per tick.
pub const MC_PASSES: usize = 20;
/// Seed of a gate's mask stream: every episode's controller starts its own
/// stream from it, so an episode's masks do not depend on which thread or
/// in which order the episodes run.
pub const MC_GATE_SEED: u64 = 0x4D43_6761_7465;

/// MDN (K = 10) steering behind the MC-dropout network's epistemic variance.
///
/// Its [`Inference`] is the driver's, with `variances` replaced by the
/// MC-dropout network's `[epistemic, aleatoric, total]`, each summed over
/// the outputs (raw units): the variance over [`MC_PASSES`] passes (keep
/// [`MC_KEEP`]) of the sampled mixture means, the mean of the sampled
/// variances, and their sum. A [`ualfd_controller::Gate::Explained`]
/// therefore switches on MC dropout's epistemic variance, as it switches on
/// the ensemble's disagreement for [`ualfd_controller::Ensemble`].
pub struct McDropoutGate<const IN: usize, const D: usize> {
    /// The network that steers: MDN (K = 10) of the family's shape
    /// (`eval::FamilyNet<IN, 10, D>`, spelt out: `eval` builds on this module).
    pub driver: Box<Network<IN, 256, 256, 10, D>>,
    /// The MC-dropout density network (trained with dropout).
    pub mc: Trained,
}

impl<const IN: usize, const D: usize> PolicyNet<f32> for McDropoutGate<IN, D> {
    /// The driver's scratch and the tick's mask stream.
    type Scratch = (Scratch<256, 256>, StdRng);

    fn scratch() -> Self::Scratch {
        (Scratch::new(), StdRng::seed_from_u64(MC_GATE_SEED))
    }

    /// The driver's error first; [`InferenceError::TooFewFeatures`] for fewer
    /// than `IN` features; `Evaluator(NonFiniteOutput)` when the passes give
    /// a variance that is not finite.
    fn infer(&self, features: &[f32], scratch: &mut Self::Scratch) -> Result<Inference, InferenceError> {
        let mut out = self.driver.infer(features, &mut scratch.0)?;
        let x = features.get(..IN).ok_or(InferenceError::TooFewFeatures { needed: IN, given: features.len() })?;
        let t = &self.mc;
        let net = McNet { arch: &t.arch, params: &t.params, input_norm: &t.input_norm, output_norm: &t.output_norm };
        let p = predict_with(net, &DMatrix::from_row_slice(1, IN, x), MC_PASSES, MC_KEEP, &mut scratch.1);
        let epistemic = p.epistemic.row(0).sum() as f32;
        let aleatoric = p.aleatoric.row(0).sum() as f32;
        if !(epistemic.is_finite() && aleatoric.is_finite()) {
            return Err(InferenceError::Evaluator(mdn_core::Error::NonFiniteOutput));
        }
        out.variances = [epistemic, aleatoric, epistemic + aleatoric];
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::{dataset, load_models, mdn_head};
    use mdn_train::mc_dropout::McPrediction;
    use mdn_train::model::Arch;
    use mdn_train::train::{train, TrainConfig};

    /// The shipped MDN (K = 10) beside a small MC-dropout network trained on
    /// a few made-up rows (2 epochs: its numbers, not its quality, matter).
    fn gate() -> McDropoutGate<7, 2> {
        let dir = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../models"));
        let driver = load_models::<7, 2>(&dir).unwrap().mdn10;
        let rows: Vec<([f32; 7], [f32; 2])> = (0..64)
            .map(|i| {
                let t = i as f32 / 64.0;
                ([t, 1.0 - t, 2.0 * t, 0.5, t * t, 3.0, -t], [1.0 - 0.1 * t, 0.2 * t])
            })
            .collect();
        let arch = Arch { input: 7, hidden: [16, 16], head: mdn_head(1, 2) };
        let config = TrainConfig { epochs: 2, dropout_keep: Some(MC_KEEP), ..TrainConfig::default() };
        McDropoutGate { driver, mc: train(arch, &dataset(&rows, &[]).unwrap(), &config) }
    }

    fn passes(g: &McDropoutGate<7, 2>, x: &[f32; 7], rng: &mut StdRng) -> McPrediction {
        let t = &g.mc;
        let net = McNet { arch: &t.arch, params: &t.params, input_norm: &t.input_norm, output_norm: &t.output_norm };
        predict_with(net, &DMatrix::from_row_slice(1, 7, x), MC_PASSES, MC_KEEP, rng)
    }

    #[test]
    fn steers_like_its_driver_and_gates_on_the_passes_epistemic_variance() {
        let g = gate();
        let x = [0.3, 0.7, 0.6, 0.5, 0.09, 3.0, -0.3];
        let mut s = McDropoutGate::<7, 2>::scratch();
        let out = g.infer(&x, &mut s).unwrap();
        let driven = g.driver.infer(&x, &mut Scratch::new()).unwrap();
        assert_eq!((out.heading, out.accel_m_s2, out.mean), (driven.heading, driven.accel_m_s2, driven.mean));
        let p = passes(&g, &x, &mut StdRng::seed_from_u64(MC_GATE_SEED));
        let (epistemic, aleatoric) = (p.epistemic.row(0).sum() as f32, p.aleatoric.row(0).sum() as f32);
        assert!(epistemic > 0.0, "dropout passes disagree: {epistemic}");
        assert_eq!(out.variances, [epistemic, aleatoric, epistemic + aleatoric]);
        assert_ne!(out.variances[0], driven.variances[0], "not the driver's explained variance");
    }

    #[test]
    fn the_mask_stream_goes_on_within_an_episode_and_restarts_with_a_fresh_controller() {
        let g = gate();
        let x = [0.3, 0.7, 0.6, 0.5, 0.09, 3.0, -0.3];
        let mut s = McDropoutGate::<7, 2>::scratch();
        let first = g.infer(&x, &mut s).unwrap().variances;
        let second = g.infer(&x, &mut s).unwrap().variances;
        assert_ne!(first, second, "the second tick draws new masks");
        let again = g.infer(&x, &mut McDropoutGate::<7, 2>::scratch()).unwrap().variances;
        assert_eq!(first, again, "a fresh scratch restarts the stream");
    }

    #[test]
    fn too_few_or_non_finite_features_are_the_drivers_errors() {
        let g = gate();
        let mut s = McDropoutGate::<7, 2>::scratch();
        let e = g.infer(&[0.0; 5], &mut s).unwrap_err();
        assert_eq!(e, InferenceError::TooFewFeatures { needed: 7, given: 5 });
        let e = g.infer(&[f32::NAN, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], &mut s).unwrap_err();
        assert_eq!(e.kind(), ualfd_controller::InferenceErrorKind::NonFiniteInput);
    }
}
