//! The ECU's MC dropout (`mdn_core::mc_dropout`) computes what the trainer's
//! passes (`mdn_train::mc_dropout`, which the distribution-shift study's gate
//! runs) compute: on one network trained with dropout, exported to a blob,
//! the same passes without masks agree to rounding, and with masks (keep
//! 0.8, their own streams) the statistics agree within their sampling error.

use core::num::NonZeroU16;
use mdn_core::mc_dropout::{self, DropoutMasks};
use mdn_core::{Network, Scratch};
use mdn_train::data::Dataset;
use mdn_train::export::to_blob;
use mdn_train::mc_dropout::predict;
use mdn_train::model::{Arch, Head};
use mdn_train::train::{train, TrainConfig, Trained};
use nalgebra::DMatrix;

type McNet = Network<3, 16, 16, 1, 2>;

/// A density network (K = 1) trained with inverted dropout (keep 0.8) on
/// made-up rows whose outputs depend on the inputs.
fn trained() -> (Trained, Box<McNet>) {
    let n = 256;
    let x = DMatrix::from_fn(n, 3, |r, c| ((r * (c + 3)) % 17) as f32 / 8.0 - 1.0);
    let y = DMatrix::from_fn(n, 2, |r, c| if c == 0 { x[(r, 0)] * x[(r, 1)] } else { 0.5 * x[(r, 2)] - 0.2 });
    let data = Dataset {
        input_names: vec!["a".into(), "b".into(), "c".into()],
        output_names: vec!["u".into(), "v".into()],
        x,
        y,
        hash: 0,
        groups: Vec::new(),
    };
    let arch = Arch { input: 3, hidden: [16, 16], head: Head::Mixture { k: 1, d: 2, sigma_max: 5.0, epsilon: None } };
    let t = train(arch, &data, &TrainConfig { epochs: 20, dropout_keep: Some(0.8), ..TrainConfig::default() });
    let mut net = Box::new(McNet::zeroed());
    net.load_into(&to_blob(&t, "mc dropout", None).unwrap()).unwrap();
    (t, net)
}

const X: [f32; 3] = [0.4, -0.6, 0.9];

fn trainer_passes(t: &Trained, passes: usize, keep: f64) -> mdn_train::mc_dropout::McPrediction {
    predict(&t.arch, &t.params, &t.input_norm, &t.output_norm, &DMatrix::from_row_slice(1, 3, &X), passes, keep, 7)
}

#[test]
fn without_masks_both_are_the_plain_network() {
    let (t, net) = trained();
    let host = trainer_passes(&t, 3, 1.0);
    let mut all = DropoutMasks::new(1.0, 1).unwrap();
    let ecu = mc_dropout::evaluate(&net, &X, NonZeroU16::new(3).unwrap(), &mut all, &mut Scratch::new()).unwrap();
    for d in 0..2 {
        let (m, a) = (host.mean[(0, d)], host.aleatoric[(0, d)]);
        assert!((f64::from(ecu.mean[d]) - m).abs() <= 1e-4 * m.abs().max(1.0), "{ecu:?} {host:?}");
        assert!((f64::from(ecu.aleatoric[d]) - a).abs() <= 1e-4 * a, "{ecu:?} {host:?}");
        assert_eq!(ecu.epistemic[d], 0.0);
        assert!(host.epistemic[(0, d)] <= 1e-9 * a, "{host:?}");
    }
}

/// 4 000 passes each: the epistemic variance's relative standard error is
/// about √(2/4000) ≈ 2 % per estimate (more for a skewed spread; three ECU
/// seeds gave ratios 0.98–1.06), so ±15 % is far outside chance, while a
/// keep of 0.7 or 0.9 on the ECU moves the ratio to 1.72–1.82 and 0.41–0.45
/// (tried once by hand, three seeds each).
#[test]
fn with_masks_the_statistics_agree_within_their_sampling_error() {
    let (t, net) = trained();
    let passes = 4_000;
    let host = trainer_passes(&t, passes, 0.8);
    let mut masks = DropoutMasks::new(0.8, 99).unwrap();
    let n = NonZeroU16::new(passes as u16).unwrap();
    let ecu = mc_dropout::evaluate(&net, &X, n, &mut masks, &mut Scratch::new()).unwrap();
    for d in 0..2 {
        let (e, a) = (host.epistemic[(0, d)], host.aleatoric[(0, d)]);
        assert!(e > 0.0 && (f64::from(ecu.epistemic[d]) / e - 1.0).abs() <= 0.15, "epistemic {ecu:?} {host:?}");
        assert!((f64::from(ecu.aleatoric[d]) / a - 1.0).abs() <= 0.05, "aleatoric {ecu:?} {host:?}");
        let se = (e / passes as f64).sqrt();
        assert!((f64::from(ecu.mean[d]) - host.mean[(0, d)]).abs() <= 6.0 * se, "mean {ecu:?} {host:?}");
    }
}
