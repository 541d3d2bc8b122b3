//! The shipped network's feature density, for the firmware and the C API:
//! fitted on the very demonstrations the shipped MDN (K = 10) was trained on,
//! with its gate threshold at a percentile of the validation rows, in f32
//! and in integers, written beside the network blobs.
//!
//! The demonstrations are regenerated from the pipeline's seed
//! ([`crate::pipeline::demonstrations`], deterministic), split as the
//! training split them ([`mdn_train::train::validation_split`], whole
//! recordings), and checked against the blob: the input normalisation the
//! trainer fitted on the training rows must be the blob's, bit for bit, or
//! the regenerated data is not the network's and nothing is written.
//!
//! The density is fitted on the training rows' features (rank
//! [`DENSITY_RANK`], [`DENSITY_COMPONENTS`] components, EM seeded by the
//! pipeline's seed). Each arithmetic gets its own threshold, computed with
//! its own evaluator on the validation rows: the f32 density on the f32
//! network's features, the integer density (quantised from the f32 one) on
//! the fixed-point network's Q15 features, its Q32 score taken to ln.

use crate::pipeline::{dataset, demonstrations, train_config, PipelineConfig};
use anyhow::{anyhow, bail, Result};
use mdn_core::fixed::QPaperNetwork;
use mdn_core::novelty::QFeatureDensity;
use mdn_core::PaperNetwork;
use mdn_train::novelty::{DENSITY_COMPONENTS, DENSITY_RANK};
use ualfd_controller::{PolicyNet, Scalar, WithNovelty};

/// The shipped density of the paper network's features.
pub type PaperDensity = mdn_core::novelty::FeatureDensity<256, DENSITY_RANK, DENSITY_COMPONENTS>;
/// Its integer twin.
pub type QPaperDensity = QFeatureDensity<256, DENSITY_RANK, DENSITY_COMPONENTS>;

/// What [`fit`] made.
pub struct Fitted {
    /// The f32 density's blob (its calibrated threshold inside).
    pub f32_blob: Vec<u8>,
    /// The integer density's blob.
    pub fixed_blob: Vec<u8>,
    /// The thresholds on ln(score): f32, integer.
    pub ln_thresholds: [f32; 2],
    /// Rows the density was fitted on, and validation rows.
    pub rows: [usize; 2],
    /// Validation rows over each threshold (f32, integer): about
    /// `100 − percentile` percent by construction.
    pub over: [usize; 2],
    /// Validation rows over both thresholds.
    pub over_both: usize,
    /// Each arithmetic's score against the exact one (f64,
    /// [`mdn_train::novelty::exact_density_score`]) on the same features (the
    /// fixed-point network's): the median and the largest relative error
    /// over the validation rows, `[[f32 median, f32 max], [integer median,
    /// integer max]]`.
    pub arithmetic_error: [[f64; 2]; 2],
}

/// The nearest-rank `percentile` of `v`.
fn percentile_of(mut v: Vec<f32>, percentile: f64) -> Result<f32> {
    v.sort_by(f32::total_cmp);
    let t = mdn_train::stats::nearest_rank(&v, percentile).ok_or_else(|| anyhow!("no validation rows"))?;
    if !t.is_finite() {
        bail!("the {percentile}th percentile of ln(score) is {t}");
    }
    Ok(t)
}

/// Fits the density of `net` (the shipped f32 MDN, K = 10) and its integer
/// twin for `qnet` (the same network quantised), on the demonstrations of
/// pipeline seed `seed`, thresholds at `percentile` of the validation rows.
///
/// # Errors
/// Demonstrations that are not the network's (the normalisation check), a
/// fit that fails, a non-finite score or threshold.
pub fn fit(net: &PaperNetwork, qnet: &QPaperNetwork, seed: u64, percentile: f64, progress: bool) -> Result<Fitted> {
    if !(0.0..=100.0).contains(&percentile) {
        bail!("--percentile {percentile} is outside 0-100");
    }
    let cfg = PipelineConfig::full(seed);
    let (demos, stats) = demonstrations(&cfg, progress);
    let data = dataset(&demos, &stats.groups())?;
    let (val, train) = mdn_train::train::validation_split(&data, &train_config(&cfg, false));
    let norm = mdn_train::data::Normaliser::fit(&data.x, &train);
    let same = |a: &[f32], b: &[f32]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
    if !same(&norm.mean, net.input_mean()) || !same(&norm.std, net.input_std()) {
        bail!(
            "the demonstrations of seed {seed} are not the network's training data: input mean {:?} / std {:?} \
             here, {:?} / {:?} in the blob",
            norm.mean,
            norm.std,
            net.input_mean(),
            net.input_std()
        );
    }
    let row = |r: usize| -> [f32; 7] { core::array::from_fn(|c| data.x[(r, c)]) };
    let train_x: Vec<[f32; 7]> = train.iter().map(|&r| row(r)).collect();
    let features = mdn_train::novelty::features(net, &train_x);
    let density = mdn_train::novelty::feature_density::<256, DENSITY_RANK, DENSITY_COMPONENTS>(&features, seed)?;
    let qdensity = QPaperDensity::from_parts(QPaperDensity::quantise(&density.to_parts()).map_err(|e| anyhow!("{e}"))?);

    let val_x: Vec<[f32; 7]> = val.iter().map(|&r| row(r)).collect();
    let f32_policy = WithNovelty { net, signal: &*density };
    let mut scratch = <WithNovelty<&PaperNetwork, &PaperDensity> as PolicyNet>::scratch();
    let ln_f32 = val_x
        .iter()
        .map(|x| Ok(f32_policy.infer(x, &mut scratch)?.novelty.unwrap_or(f32::NAN).ln()))
        .collect::<Result<Vec<f32>, ualfd_controller::InferenceError>>()
        .map_err(|e| anyhow!("f32 density: {e}"))?;
    let q_policy = WithNovelty { net: qnet, signal: &qdensity };
    let mut qscratch = <WithNovelty<&QPaperNetwork, &QPaperDensity> as PolicyNet<i32>>::scratch();
    let (mut relative, mut relative_f32) = (Vec::with_capacity(val_x.len()), Vec::with_capacity(val_x.len()));
    let parts = density.to_parts();
    let ln_fixed = val_x
        .iter()
        .map(|x| {
            let q: [i32; 7] = x.map(i32::from_f32);
            let score = q_policy.infer(&q, &mut qscratch)?.novelty.unwrap_or(0);
            // Both arithmetics and the exact score on the very features the integer one saw.
            let h: [f32; 256] = qscratch.features().map(|v| f32::from(v) / 32768.0);
            let exact = mdn_train::novelty::exact_density_score(&parts, &h).max(f64::MIN_POSITIVE);
            let f32_score = f64::from(density.score(&h).map_err(ualfd_controller::InferenceError::Evaluator)?);
            let got = mdn_core::fixed::q32_to_f64(score);
            relative.push((got - exact).abs() / exact);
            relative_f32.push((f32_score - exact).abs() / exact);
            Ok(got.ln() as f32)
        })
        .collect::<Result<Vec<f32>, ualfd_controller::InferenceError>>()
        .map_err(|e| anyhow!("integer density: {e}"))?;
    let median_max = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        [v.get(v.len() / 2).copied().unwrap_or(f64::NAN), v.last().copied().unwrap_or(f64::NAN)]
    };
    let arithmetic_error = [median_max(relative_f32), median_max(relative)];
    let t = [percentile_of(ln_f32.clone(), percentile)?, percentile_of(ln_fixed.clone(), percentile)?];
    let over = [ln_f32.iter().filter(|&&v| v > t[0]).count(), ln_fixed.iter().filter(|&&v| v > t[1]).count()];
    let over_both = ln_f32.iter().zip(&ln_fixed).filter(|&(&a, &b)| a > t[0] && b > t[1]).count();

    let note = format!("density seed {seed} p{percentile}");
    let density = (*density).clone().with_ln_threshold(Some(t[0]));
    let mut f32_blob = vec![0; density.blob_len()?];
    density.write_blob(net.meta().data_hash, &note, &mut f32_blob)?;
    let qdensity = qdensity.with_ln_threshold(Some(t[1]));
    let mut fixed_blob = vec![0; qdensity.blob_len()?];
    qdensity.write_blob(net.meta().data_hash, &note, &mut fixed_blob)?;
    Ok(Fitted {
        f32_blob,
        fixed_blob,
        ln_thresholds: t,
        rows: [train.len(), val.len()],
        over,
        over_both,
        arithmetic_error,
    })
}
