//! The distribution-shift study: does the explained variance flag states
//! unlike the demonstrations, and does switching on it prevent collisions?
//! The paper's central claim, measured on traffic the models were not
//! trained on ([`crate::shift_seeds::run_seeds`], `driving-study shift`).
//!
//! From one seed, in one command:
//! 1. the expert's demonstrations on the training regime (the sparse
//!    built-in traffic, as [`PipelineConfig::full`]) and, as the
//!    in-distribution reference, held-out demonstrations of the same expert
//!    on [`HELD_OUT_RECORDINGS`] further recordings no model trains on;
//! 2. the three driving models ([`train_blobs`]), a deep ensemble of
//!    [`ENSEMBLE_M`] MDNs (K = 10; member 0 is the MDN itself, member `m`
//!    trains with seed `seed + 1000·m`), an MC-dropout density network
//!    (keep [`MC_KEEP`], [`MC_PASSES`] passes) and MDN (K = 10) trained
//!    with spectral normalisation ([`SPECTRAL_NORM_BOUND`]);
//! 3. every regime ([`built_in_regimes`], then NGSIM files): the table
//!    policies ([`table_policies`]: the paper's six and one gate per further
//!    signal) with every tick kept, and the operating curves
//!    ([`curve_policies`]) on the same starts;
//! 4. per regime and table policy, over its valid ticks: the signals of
//!    [`Signal::ALL`] (ln of the explained and unexplained variance of the
//!    MDN, of the ensemble's disagreement and of MC dropout's epistemic
//!    variance, each summed over the outputs; of the novelty signals'
//!    scores), their percentiles, the share of ticks over each signal's p99,
//!    and their AUROCs for "far from the demonstrations", for "a collision
//!    follows within 1 s" ([`warning_label`]), for an ego-caused one, and for
//!    a shifted regime's ticks against the training regime's.
//!
//! Every threshold is a percentile of its signal on the held-out rows. A
//! state is *far from the demonstrations* when its Euclidean distance to
//! the nearest demonstration row (all training rows; z-scored with the
//! MDN's input statistics, the space the network sees; [`KdTree`]) exceeds
//! the [`FAR_PERCENTILE`]-th percentile of the held-out rows' distances.
//!
//! "At equal time in safe mode": the MDN (K = 10) behind other gap gates
//! ([`GAP_GATES_M`], plus its own 2.5 m and Safe Mode as the 100 % end)
//! buys safety with time in safe mode without any variance; its
//! ego-caused collision rate, linearly interpolated at a variance-gated
//! policy's time in safe mode ([`at_equal_safe_time`]), is what the
//! variance gate has to beat.

use crate::eval::{
    recording_clusters, warning_label, EvalConfig, McDropoutGate, Models, Net, NoveltyKind, NoveltyModels, Outcome,
    Policy, Row, StartKey, StudyCoreset, StudyDensity, Traffic, CORESET_ROWS, DENSITY_COMPONENTS, DENSITY_RANK,
    ENSEMBLE_M, SPECTRAL_NORM_BOUND,
};
use crate::nearest::KdTree;
use crate::pipeline::{
    dataset, demonstrations, demonstrations_on, evaluate_runs, file_part, mdn_head, model_from_bytes, progress_bar,
    train_blobs, train_config, PipelineConfig, Run, KINDS,
};
use crate::sweep::{plot_curves, CurveSeries, PAPER_LN_THRESHOLD};
use anyhow::{anyhow, Result};
use mdn_core::blob::ModelKind;
use mdn_train::export::to_blob;
use mdn_train::model::Arch;
use mdn_train::stats::{auroc, cluster_resamples, nearest_rank, spearman, RankedScores};
use mdn_train::train::{train, TrainConfig, Trained};
use nalgebra::DMatrix;
use plotters::style::{RGBColor, BLACK, BLUE, GREEN, RED};
use rayon::prelude::*;
use serde_json::json;
use std::path::Path;
use ualfd_controller::{Ensemble, PolicyNet, WithNovelty};
use ualfd_simulator::episode::EpisodeResult;
use ualfd_simulator::expert::Demo;
use ualfd_simulator::judge::Blame;
use ualfd_simulator::start::StartReport;
use ualfd_simulator::traffic::{LaneChanging, TrafficConfig, TrafficPreset};
use ualfd_simulator::traffic_stats::TrafficStats;

/// Further recordings of the training regime whose demonstrations are held
/// out as the in-distribution reference.
pub const HELD_OUT_RECORDINGS: usize = 20;
pub use crate::mc_gate::{MC_KEEP, MC_PASSES};
/// A state is far from the demonstrations beyond this percentile of the
/// held-out rows' nearest-demonstration distances.
pub const FAR_PERCENTILE: f64 = 99.0;
/// The percentile of the held-out rows at which the table's gated policies
/// switch (UALfD, UALfD2, ensemble).
pub const TABLE_PERCENTILE: f64 = 99.0;
/// The other percentiles of the operating curves.
pub const CURVE_PERCENTILES: [f64; 4] = [90.0, 95.0, 99.5, 99.9];
/// The other gap gates \[m\] of MDN (K = 10), the curve without variance
/// (its own is 2.5 m). 1.5 m is UALfD's own gap gate: MDN (K = 10) there is
/// UALfD without its variance gate.
pub const GAP_GATES_M: [f32; 6] = [0.0, 1.5, 5.0, 10.0, 20.0, 40.0];
/// Frames of a built-in regime's recording (150 s at 10 Hz).
pub const REGIME_FRAMES: u32 = 1500;
/// Resamples of a regime's recordings in the cluster bootstrap of its
/// AUROCs and equal-safe-time differences.
pub const SHIFT_BOOTSTRAP_REPS: usize = 1000;
/// Seed of regime `i`'s bootstrap resamples is this plus `i`: a constant,
/// so every training seed, signal and policy is resampled alike (paired).
pub const SHIFT_BOOTSTRAP_SEED: u64 = 0x5_41F7;

/// One of the uncertainty signals, each the natural log of a variance
/// summed over the two outputs, of a density score or of a distance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signal {
    /// The MDN's explained variance V(E[y|x,k]) (UALfD's gate).
    Explained,
    /// The MDN's unexplained variance E[V(y|x,k)] (UALfD2's gate).
    Unexplained,
    /// The deep ensemble's disagreement of means.
    Ensemble,
    /// MC dropout's epistemic variance (variance of the sampled means).
    McDropout,
    /// The low-rank mixture density of MDN (K = 10)'s last hidden layer
    /// (`−2 ln p`, [`StudyDensity`]): single pass.
    FeatureDensity,
    /// The squared z-distance to the nearest of [`CORESET_ROWS`] k-center
    /// rows of the demonstrations ([`StudyCoreset`]): single pass.
    Coreset,
    /// DDU's variant: the same density of the last hidden layer of an MDN
    /// (K = 10) trained with spectral normalisation (its own network; on
    /// every policy's ticks it runs beside the policy).
    SnFeatureDensity,
}

/// The number of signals.
pub const SIGNALS: usize = 7;

impl Signal {
    /// All, in table order.
    pub const ALL: [Signal; SIGNALS] = [
        Signal::Explained,
        Signal::Unexplained,
        Signal::Ensemble,
        Signal::McDropout,
        Signal::FeatureDensity,
        Signal::Coreset,
        Signal::SnFeatureDensity,
    ];

    /// The single-pass signals compared with the ensemble.
    pub const SINGLE_PASS: [Signal; 5] =
        [Signal::Explained, Signal::Unexplained, Signal::FeatureDensity, Signal::Coreset, Signal::SnFeatureDensity];

    /// Its position in [`Signal::ALL`].
    pub fn index(self) -> usize {
        Signal::ALL.iter().position(|&s| s == self).unwrap_or(0)
    }

    /// Its name in the report.
    pub fn name(self) -> &'static str {
        match self {
            Signal::Explained => "explained V(E)",
            Signal::Unexplained => "unexplained E[V]",
            Signal::Ensemble => "ensemble",
            Signal::McDropout => "MC dropout",
            Signal::FeatureDensity => "feature density",
            Signal::Coreset => "coreset distance",
            Signal::SnFeatureDensity => "SN feature density",
        }
    }

    /// Its key in the JSON.
    pub fn key(self) -> &'static str {
        match self {
            Signal::Explained => "explained",
            Signal::Unexplained => "unexplained",
            Signal::Ensemble => "ensemble",
            Signal::McDropout => "mc_dropout",
            Signal::FeatureDensity => "feature_density",
            Signal::Coreset => "coreset",
            Signal::SnFeatureDensity => "sn_feature_density",
        }
    }
}

/// The signals at one tick, ln, [`Signal::ALL`] order.
pub type Scores = [f64; SIGNALS];

/// Everything the study trains, and its reference set.
pub struct StudyModels {
    /// The driving models with the ensemble, the novelty signals and the
    /// MC-dropout network ([`Models::mc_dropout`]).
    pub models: Models,
    /// Seed of the MC-dropout masks of the scores.
    pub seed: u64,
}

/// MDN (K = 10)'s novelty signals fitted on the demonstration rows `x`: the
/// coreset of their z-scores and the density of the network's features
/// (mixture start from `seed`).
///
/// # Errors
/// A fit that fails (no finite row, too few rows).
pub fn fit_novelty(mdn10: &Net<10>, x: &[[f32; 7]], seed: u64) -> Result<(Box<StudyCoreset<7>>, Box<StudyDensity>)> {
    let coreset = mdn_train::novelty::coreset(mdn10.input_mean(), mdn10.input_std(), x)?;
    let features = mdn_train::novelty::features(mdn10, x);
    let density = mdn_train::novelty::feature_density::<256, DENSITY_RANK, DENSITY_COMPONENTS>(&features, seed)?;
    Ok((coreset, density))
}

impl StudyModels {
    /// The signals for each feature row ([`Scores`]); a row whose signals
    /// are not all numbers below +∞ gives `None` (ln 0 = −∞ is kept: a
    /// state on a coreset row). Deterministic: the
    /// MC-dropout masks of chunk `c` come from seed `seed + c`.
    pub fn scores(&self, x: &[[f32; 7]]) -> Vec<Option<Scores>> {
        let (Some(ensemble), Some(novelty), Some(mc)) =
            (self.models.ensemble.as_ref(), self.models.novelty.as_ref(), self.models.mc_dropout.as_ref())
        else {
            return vec![None; x.len()];
        };
        let nets: Vec<Option<[f64; 6]>> = x
            .par_iter()
            .map_init(<Net<10> as PolicyNet>::scratch, |s, f| {
                let m = self.models.mdn10.infer(f, s).ok()?;
                // The features MDN (K = 10)'s pass left, before the ensemble's overwrite them.
                let density = novelty.density.signal.score(s.features()).ok()?;
                let coreset = novelty.coreset.signal.distance_sq(f).ok()?;
                let sn = &novelty.sn_density;
                sn.net.infer(f, s).ok()?;
                let sn_density = sn.signal.score(s.features()).ok()?;
                let e = ensemble.infer(f, s).ok()?;
                let v = [m.variances[0], m.variances[1], e.variances[0], density, coreset, sn_density];
                Some(v.map(|v| f64::from(v).ln()))
            })
            .collect();
        const CHUNK: usize = 8192;
        let mc: Vec<f64> = x
            .par_chunks(CHUNK)
            .enumerate()
            .flat_map_iter(|(c, rows)| {
                let m = DMatrix::from_fn(rows.len(), 7, |r, k| rows[r][k]);
                let t = &mc.mc;
                let p = mdn_train::mc_dropout::predict(
                    &t.arch,
                    &t.params,
                    &t.input_norm,
                    &t.output_norm,
                    &m,
                    MC_PASSES,
                    MC_KEEP,
                    self.seed.wrapping_add(c as u64),
                );
                (0..rows.len()).map(move |r| (p.epistemic[(r, 0)] + p.epistemic[(r, 1)]).ln()).collect::<Vec<_>>()
            })
            .collect();
        nets.into_iter()
            .zip(mc)
            .map(|(n, mc)| {
                let [e, u, ens, density, coreset, sn_density] = n?;
                let s = [e, u, ens, mc, density, coreset, sn_density];
                s.iter().all(|v| !v.is_nan() && *v < f64::INFINITY).then_some(s)
            })
            .collect()
    }
}

/// The reference set: the demonstrations' nearest-neighbour index and the
/// held-out rows' signal and distance percentiles.
pub struct Reference {
    /// Nearest-neighbour index over the z-scored demonstration rows.
    pub tree: KdTree<7>,
    /// z-score of the features: the MDN's input mean and standard deviation.
    pub mean: [f32; 7],
    /// As above.
    pub std: [f32; 7],
    /// Held-out rows used (those with every signal defined).
    pub held_out: usize,
    /// Held-out rows skipped for a non-finite signal.
    pub held_out_skipped: usize,
    /// Distance beyond which a state is far ([`FAR_PERCENTILE`]).
    pub far_distance: f64,
    /// Each signal's percentiles on the held-out rows: `(p, ln value)`,
    /// [`Signal::ALL`] order, percentiles ascending.
    pub thresholds: [Vec<(f64, f64)>; SIGNALS],
}

impl Reference {
    /// The z-scored distance from `x` to the nearest demonstration row.
    pub fn distance(&self, x: &[f32; 7]) -> Option<f64> {
        self.tree.nearest_distance(&z_scored(x, &self.mean, &self.std)).map(f64::from)
    }

    /// Signal `s`'s threshold at percentile `p` (one of the study's).
    pub fn threshold(&self, s: Signal, p: f64) -> Option<f64> {
        let i = Signal::ALL.iter().position(|&x| x == s)?;
        self.thresholds[i].iter().find(|t| t.0 == p).map(|t| t.1)
    }
}

/// The features as the networks see them (`mdn-core`'s z-score).
fn z_scored(x: &[f32; 7], mean: &[f32; 7], std: &[f32; 7]) -> [f32; 7] {
    std::array::from_fn(|i| mdn_core::z_score(x[i], mean[i], std[i]))
}

/// All percentiles the study uses, ascending.
fn study_percentiles() -> Vec<f64> {
    let mut p: Vec<f64> = CURVE_PERCENTILES.iter().copied().chain([TABLE_PERCENTILE]).collect();
    p.sort_by(f64::total_cmp);
    p
}

/// Builds the reference from the demonstrations (the tree) and the
/// held-out rows (percentiles).
///
/// # Errors
/// No held-out row with finite signals.
pub fn reference(study: &StudyModels, demos: &[Demo], held_out: &[Demo]) -> Result<Reference> {
    let (mean, std) = (*study.models.mdn10.input_mean(), *study.models.mdn10.input_std());
    let tree = KdTree::new(demos.iter().map(|d| z_scored(&d.0, &mean, &std)).collect());
    let x: Vec<[f32; 7]> = held_out.iter().map(|d| d.0).collect();
    let scores = study.scores(&x);
    let mut columns: [Vec<f64>; SIGNALS] = Default::default();
    let mut used = 0;
    for s in scores.iter().flatten() {
        used += 1;
        for (c, v) in columns.iter_mut().zip(s) {
            c.push(*v);
        }
    }
    if used == 0 {
        return Err(anyhow!("no held-out demonstration row has every signal defined"));
    }
    let mut distances: Vec<f64> =
        x.par_iter().filter_map(|r| tree.nearest_distance(&z_scored(r, &mean, &std)).map(f64::from)).collect();
    distances.sort_by(f64::total_cmp);
    let percentiles = study_percentiles();
    let thresholds = columns.map(|mut c| {
        c.sort_by(f64::total_cmp);
        percentiles.iter().filter_map(|&p| Some((p, nearest_rank(&c, p)?))).collect()
    });
    Ok(Reference {
        tree,
        mean,
        std,
        held_out: used,
        held_out_skipped: scores.len() - used,
        far_distance: nearest_rank(&distances, FAR_PERCENTILE).ok_or_else(|| anyhow!("no held-out distance"))?,
        thresholds,
    })
}

/// A policy of the study with the family its curve draws it in.
#[derive(Clone, Debug, PartialEq)]
pub struct Planned {
    /// The policy.
    pub policy: Policy,
    /// Its family: `UALfD`, `UALfD2`, `ensemble`, `gap gate`, or the paper's
    /// other policies' names.
    pub family: &'static str,
    /// Its point label in the curve (`p99`, `5 m`).
    pub label: String,
}

/// The table's policies: the paper's six (UALfD and UALfD2 at the held-out
/// p99 of their variance), the ensemble and MDN (K = 10) behind each
/// novelty signal at its p99, the spectrally normalised MDN behind its
/// own feature density at its p99, and MDN (K = 10) behind MC dropout's
/// epistemic variance at its p99 ([`McDropoutGate`]: its passes on the
/// tick's features, their own mask stream; the threshold is the scores'
/// p99, whose masks come from other draws of the same distribution). Every
/// tick is kept and analysed.
pub fn table_policies(r: &Reference) -> Vec<Planned> {
    let t = |s| r.threshold(s, TABLE_PERCENTILE).unwrap_or(f64::from(PAPER_LN_THRESHOLD)) as f32;
    let label = format!("p{TABLE_PERCENTILE}");
    vec![
        Planned { policy: Policy::Ualfd(Some(t(Signal::Explained))), family: "UALfD", label: label.clone() },
        Planned { policy: Policy::Ualfd2(Some(t(Signal::Unexplained))), family: "UALfD2", label: label.clone() },
        Planned { policy: Policy::Mdn10, family: "gap gate", label: "2.5 m".into() },
        Planned { policy: Policy::Mdn1, family: "MDN (K=1)", label: String::new() },
        Planned { policy: Policy::RegNet, family: "RegNet", label: String::new() },
        Planned { policy: Policy::SafeMode, family: "Safe Mode", label: String::new() },
        Planned { policy: Policy::Ensemble(t(Signal::Ensemble)), family: "ensemble", label: label.clone() },
        Planned {
            policy: Policy::Novelty(NoveltyKind::FeatureDensity, t(Signal::FeatureDensity)),
            family: "feature density",
            label: label.clone(),
        },
        Planned {
            policy: Policy::Novelty(NoveltyKind::Coreset, t(Signal::Coreset)),
            family: "coreset",
            label: label.clone(),
        },
        Planned {
            policy: Policy::Novelty(NoveltyKind::SnFeatureDensity, t(Signal::SnFeatureDensity)),
            family: "SN feature density",
            label: label.clone(),
        },
        Planned { policy: Policy::McDropout(t(Signal::McDropout)), family: "MC dropout", label },
    ]
}

/// The operating curves' further points: UALfD, UALfD2 and the ensemble at
/// [`CURVE_PERCENTILES`] (UALfD and UALfD2 also at the paper's −2), and MDN
/// (K = 10) behind the gap gates [`GAP_GATES_M`].
pub fn curve_policies(r: &Reference) -> Vec<Planned> {
    let mut v = Vec::new();
    for (family, signal) in
        [("UALfD", Signal::Explained), ("UALfD2", Signal::Unexplained), ("ensemble", Signal::Ensemble)]
    {
        for p in CURVE_PERCENTILES {
            let Some(t) = r.threshold(signal, p) else { continue };
            let policy = match signal {
                Signal::Explained => Policy::Ualfd(Some(t as f32)),
                Signal::Unexplained => Policy::Ualfd2(Some(t as f32)),
                _ => Policy::Ensemble(t as f32),
            };
            v.push(Planned { policy, family, label: format!("p{p}") });
        }
        let paper = Some(PAPER_LN_THRESHOLD);
        match signal {
            Signal::Explained => v.push(Planned { policy: Policy::Ualfd(paper), family, label: "-2".into() }),
            Signal::Unexplained => v.push(Planned { policy: Policy::Ualfd2(paper), family, label: "-2".into() }),
            _ => {}
        }
    }
    v.extend(GAP_GATES_M.iter().map(|&m| Planned {
        policy: Policy::GapGate(m),
        family: "gap gate",
        label: format!("{m} m"),
    }));
    v
}

/// Percentiles and shares of one signal over a policy's ticks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignalStats {
    /// AUROC for "far from the demonstrations" (0.5 = chance).
    pub auroc_far: f64,
    /// AUROC for "a collision follows within 1 s".
    pub auroc_collision: f64,
    /// AUROC for "an ego-caused collision follows within 1 s" (the last
    /// second of ego-caused collisions against episodes without one; other
    /// collisions left out). NaN without an ego-caused collision.
    pub auroc_ego_collision: f64,
    /// AUROC of this regime's ticks against the training regime's (MDN
    /// (K = 10)'s ticks in both): a label no input distance decides. NaN
    /// in the training regime and for the other policies.
    pub auroc_shifted: f64,
    /// Spearman correlation with the nearest-demonstration distance.
    pub spearman_distance: f64,
    /// Median, 90th and 99th percentile of the ln signal.
    pub percentiles: [f64; 3],
    /// Share of ticks above the signal's held-out p99 (1 % in distribution).
    pub over_p99: f64,
}

/// The signals on one policy's ticks in one regime.
#[derive(Clone, Debug, PartialEq)]
pub struct Analysis {
    /// Ticks analysed (a valid frame and every signal defined).
    pub ticks: usize,
    /// Ticks skipped: no frame, an invalid frame, or a non-finite signal.
    pub skipped: usize,
    /// Share of the ticks far from the demonstrations.
    pub far_share: f64,
    /// Median nearest-demonstration distance (z-scored).
    pub median_distance: f64,
    /// Ticks in the last second before a collision (positives).
    pub warning_ticks: usize,
    /// Ticks of episodes without a collision (negatives).
    pub clear_ticks: usize,
    /// Collisions among the episodes.
    pub collisions: usize,
    /// Ego-caused collisions among the episodes.
    pub ego_collisions: usize,
    /// Per signal, [`Signal::ALL`] order.
    pub signals: [SignalStats; SIGNALS],
    /// If resamples were given: per signal the AUROCs of each label
    /// ([`Label::ALL`] order), one per resample of the recordings (NaN
    /// where a resample holds no positive or no negative; the shifted
    /// label's are filled in by [`study`], empty in the training regime).
    pub replicates: Option<[[Vec<f64>; 4]; SIGNALS]>,
    /// If resamples were given: every analysed tick's signals and
    /// recording, for the shifted-regime label.
    pub points: Vec<(Scores, u32)>,
}

/// The labels a signal is scored against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Label {
    /// Far from the demonstrations.
    Far,
    /// A collision follows within 1 s.
    Collision,
    /// An ego-caused collision follows within 1 s.
    EgoCollision,
    /// A tick of a shifted regime (against the training regime's).
    Shifted,
}

impl Label {
    /// All, in [`Analysis::replicates`] order.
    pub const ALL: [Label; 4] = [Label::Far, Label::Collision, Label::EgoCollision, Label::Shifted];

    /// Its name in the report.
    pub fn name(self) -> &'static str {
        match self {
            Label::Far => "far from the demonstrations",
            Label::Collision => "a collision within 1 s",
            Label::EgoCollision => "an ego-caused collision within 1 s",
            Label::Shifted => "a shifted regime's ticks against the training regime's",
        }
    }

    /// Its key in the JSON.
    pub fn key(self) -> &'static str {
        match self {
            Label::Far => "far",
            Label::Collision => "collision_within_1s",
            Label::EgoCollision => "ego_collision_within_1s",
            Label::Shifted => "shifted",
        }
    }

    /// Its AUROC in `s`.
    pub fn of(self, s: &SignalStats) -> f64 {
        match self {
            Label::Far => s.auroc_far,
            Label::Collision => s.auroc_collision,
            Label::EgoCollision => s.auroc_ego_collision,
            Label::Shifted => s.auroc_shifted,
        }
    }
}

/// One tick's analysis inputs.
struct TickPoint {
    scores: Scores,
    distance: f64,
    warning: Option<bool>,
    ego_warning: Option<bool>,
    cluster: u32,
}

/// The ego-caused warning label: [`warning_label`] with the collisions
/// the ego did not cause left out.
fn ego_warning_label(warning: Option<bool>, ego_caused: bool) -> Option<bool> {
    match warning {
        Some(true) => ego_caused.then_some(true),
        w => w,
    }
}

/// Analyses one policy's episodes (every tick kept). `clusters` gives each
/// episode's recording index; with `resamples` (counts per recording,
/// [`cluster_resamples`]) the AUROCs are also taken on every resample.
pub fn analyse(
    study: &StudyModels,
    reference: &Reference,
    episodes: &[EpisodeResult],
    clusters: &[u32],
    resamples: Option<&[Vec<u32>]>,
) -> Analysis {
    let mut x = Vec::new();
    let mut labels = Vec::new();
    let mut skipped = 0;
    for (e, r) in episodes.iter().enumerate() {
        let n = r.steps.len();
        let ego = r.blame == Some(Blame::Ego);
        let cluster = clusters.get(e).copied().unwrap_or(u32::MAX);
        for (i, s) in r.steps.iter().enumerate() {
            match s.frame.filter(|f| f.validate().is_ok()) {
                Some(f) => {
                    x.push(f.features());
                    let w = warning_label(r.collided, i, n);
                    labels.push((w, ego_warning_label(w, ego), cluster));
                }
                None => skipped += 1,
            }
        }
    }
    let scores = study.scores(&x);
    let distances: Vec<Option<f64>> = x.par_iter().map(|f| reference.distance(f)).collect();
    let points: Vec<TickPoint> = scores
        .into_iter()
        .zip(distances)
        .zip(labels)
        .filter_map(|((s, d), (w, ew, c))| {
            Some(TickPoint { scores: s?, distance: d?, warning: w, ego_warning: ew, cluster: c })
        })
        .collect();
    skipped += x.len() - points.len();
    let far: Vec<bool> = points.iter().map(|p| p.distance > reference.far_distance).collect();
    let distance: Vec<f64> = points.iter().map(|p| p.distance).collect();
    let labelled: Vec<(usize, bool)> =
        points.iter().enumerate().filter_map(|(i, p)| p.warning.map(|w| (i, w))).collect();
    let ego_labelled: Vec<(usize, bool)> =
        points.iter().enumerate().filter_map(|(i, p)| p.ego_warning.map(|w| (i, w))).collect();
    let warning_positive: Vec<bool> = labelled.iter().map(|l| l.1).collect();
    let ego_positive: Vec<bool> = ego_labelled.iter().map(|l| l.1).collect();
    let ego_collisions = episodes.iter().filter(|r| r.blame == Some(Blame::Ego)).count();
    // Undefined without a positive: NaN, not chance.
    let defined =
        |v: f64, labels: &[bool]| if labels.contains(&true) && labels.contains(&false) { v } else { f64::NAN };
    let all_clusters: Vec<u32> = points.iter().map(|p| p.cluster).collect();
    let replicates = resamples.map(|rs| {
        std::array::from_fn(|k| {
            let v: Vec<f64> = points.iter().map(|p| p.scores[k]).collect();
            let sets: [(Vec<f64>, Vec<bool>, Vec<u32>); 3] = [
                (v.clone(), far.clone(), all_clusters.clone()),
                (
                    labelled.iter().map(|l| v[l.0]).collect(),
                    warning_positive.clone(),
                    labelled.iter().map(|l| all_clusters[l.0]).collect(),
                ),
                (
                    ego_labelled.iter().map(|l| v[l.0]).collect(),
                    ego_positive.clone(),
                    ego_labelled.iter().map(|l| all_clusters[l.0]).collect(),
                ),
            ];
            let [far, warning, ego] = sets.map(|(score, positive, cluster)| {
                let ranked = RankedScores::new(&score, &positive, &cluster);
                rs.par_iter().map(|w| ranked.auroc(Some(w))).collect()
            });
            [far, warning, ego, Vec::new()]
        })
    });
    let signals = std::array::from_fn(|k| {
        let v: Vec<f64> = points.iter().map(|p| p.scores[k]).collect();
        let lv: Vec<f64> = labelled.iter().map(|l| v[l.0]).collect();
        let ev: Vec<f64> = ego_labelled.iter().map(|l| v[l.0]).collect();
        let mut sorted = v.clone();
        sorted.sort_by(f64::total_cmp);
        let pct = |p| nearest_rank(&sorted, p).unwrap_or(f64::NAN);
        let p99 = reference.threshold(Signal::ALL[k], TABLE_PERCENTILE).unwrap_or(f64::INFINITY);
        SignalStats {
            auroc_far: defined(auroc(&v, &far), &far),
            auroc_collision: defined(auroc(&lv, &warning_positive), &warning_positive),
            auroc_ego_collision: defined(auroc(&ev, &ego_positive), &ego_positive),
            auroc_shifted: f64::NAN,
            spearman_distance: spearman(&v, &distance),
            percentiles: [pct(50.0), pct(90.0), pct(99.0)],
            over_p99: share(v.iter().map(|&s| s > p99)),
        }
    });
    let mut sorted_d = distance.clone();
    sorted_d.sort_by(f64::total_cmp);
    let warning_ticks = warning_positive.iter().filter(|&&w| w).count();
    Analysis {
        ticks: points.len(),
        skipped,
        far_share: share(far.iter().copied()),
        median_distance: nearest_rank(&sorted_d, 50.0).unwrap_or(f64::NAN),
        warning_ticks,
        clear_ticks: warning_positive.len() - warning_ticks,
        collisions: episodes.iter().filter(|r| r.collided).count(),
        ego_collisions,
        signals,
        points: match replicates {
            Some(_) => points.iter().map(|p| (p.scores, p.cluster)).collect(),
            None => Vec::new(),
        },
        replicates,
    }
}

/// Fills in the shifted-regime AUROC of every regime but the training one
/// (`train`): MDN (K = 10)'s ticks there (positives) against its ticks in
/// the training regime (negatives), per signal, and on every resample with
/// both regimes' recordings resampled (each by its own resamples, the
/// training regime's recordings numbered first).
fn fill_shifted(regimes: &mut [RegimeResult], train: usize) {
    let Some(base) = regimes.get(train) else { return };
    let Some(a) = base.mdn_analysis() else { return };
    let negatives = a.points.clone();
    let base_recordings = base.resamples.first().map_or(0, Vec::len) as u32;
    let base_resamples = base.resamples.clone();
    for (r, g) in regimes.iter_mut().enumerate() {
        let Some(i) = g.plan.iter().position(|p| p.policy == Policy::Mdn10) else { continue };
        if r == train {
            continue;
        }
        let weights: Vec<Vec<u32>> =
            base_resamples.iter().zip(&g.resamples).map(|(a, b)| a.iter().chain(b).copied().collect()).collect();
        let Some(a) = g.analyses.get_mut(i) else { continue };
        let positive: Vec<bool> = negatives.iter().map(|_| false).chain(a.points.iter().map(|_| true)).collect();
        let cluster: Vec<u32> =
            negatives.iter().map(|p| p.1).chain(a.points.iter().map(|p| base_recordings + p.1)).collect();
        for k in 0..SIGNALS {
            let score: Vec<f64> = negatives.iter().chain(&a.points).map(|p| p.0[k]).collect();
            let ranked = RankedScores::new(&score, &positive, &cluster);
            a.signals[k].auroc_shifted = ranked.auroc(None);
            if let Some(reps) = a.replicates.as_mut() {
                reps[k][3] = weights.par_iter().map(|w| ranked.auroc(Some(w))).collect();
            }
        }
    }
}

/// Share of `true` (0 for none).
fn share(v: impl Iterator<Item = bool>) -> f64 {
    let (mut yes, mut n) = (0usize, 0usize);
    for b in v {
        yes += usize::from(b);
        n += 1;
    }
    if n == 0 {
        0.0
    } else {
        yes as f64 / n as f64
    }
}

/// The ego-caused collision rate [%] of the curve `points` (time in safe
/// mode [0–1], ego-caused [%]) at time in safe mode `safe`: linear between
/// the two neighbouring points after sorting by time in safe mode; `None`
/// outside the points' range.
pub fn at_equal_safe_time(points: &[(f64, f64)], safe: f64) -> Option<f64> {
    let mut p: Vec<(f64, f64)> = points.iter().copied().filter(|q| q.0.is_finite() && q.1.is_finite()).collect();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    let i = p.iter().position(|q| q.0 >= safe)?;
    if p[i].0 == safe || i == 0 {
        return (p[i].0 == safe).then_some(p[i].1);
    }
    let (a, b) = (p[i - 1], p[i]);
    Some(a.1 + (b.1 - a.1) * (safe - a.0) / (b.0 - a.0))
}

/// A traffic regime of the study.
pub struct Regime<'a> {
    /// Short name (`train`, `denser`, …).
    pub name: String,
    /// What is shifted.
    pub description: String,
    /// Its traffic.
    pub traffic: Traffic<'a>,
}

/// The name of the training regime: the shifted-regime label's negatives.
pub const TRAIN_REGIME: &str = "train";

/// The built-in regimes: the training regime itself (fresh recordings),
/// then denser, slower, more cut-ins, and the two US-101 presets.
pub fn built_in_regimes() -> Vec<Regime<'static>> {
    let base = TrafficPreset::Sparse.config(1, REGIME_FRAMES);
    let generated = |name: &str, description: &str, cfg: TrafficConfig| Regime {
        name: name.into(),
        description: description.into(),
        traffic: Traffic::Generated { name: name.into(), cfg },
    };
    vec![
        generated(TRAIN_REGIME, "the training regime (sparse preset), recordings no model saw", base),
        generated(
            "denser",
            "sparse drivers at twice the density (30 vehicles/km/lane at the start and inflow)",
            TrafficConfig { density_per_km: 30.0, inflow_per_km: 30.0, ..base },
        ),
        generated(
            "slower",
            "sparse density, desired speeds 9 m/s ± 30 % instead of 16",
            TrafficConfig { desired_speed_m_s: 9.0, ..base },
        ),
        generated(
            "cut-ins",
            "sparse traffic of selfish, eager lane changers who accept short gaps (LaneChanging::AGGRESSIVE)",
            TrafficConfig { lane_changing: LaneChanging::AGGRESSIVE, ..base },
        ),
        generated(
            "gen-us101-0750",
            TrafficPreset::Us101Early.description(),
            TrafficPreset::Us101Early.config(1, REGIME_FRAMES),
        ),
        generated(
            "gen-us101-0805",
            TrafficPreset::Us101Late.description(),
            TrafficPreset::Us101Late.config(1, REGIME_FRAMES),
        ),
    ]
}

/// Settings of a study.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShiftConfig {
    /// Seed of the demonstrations and the training (the training seed).
    pub seed: u64,
    /// Seed of the evaluation's traffic: the same for every training seed,
    /// so all drive the same starts.
    pub traffic_seed: u64,
    /// Episodes per regime and policy.
    pub episodes: usize,
    /// Reactive replay.
    pub reactive: bool,
    /// Training sizes (demonstrations, epochs, widths).
    pub pipeline: PipelineConfig,
}

impl ShiftConfig {
    /// The full study of training seed `seed` on the traffic of
    /// `traffic_seed`, with `episodes` per regime.
    pub fn full(seed: u64, traffic_seed: u64, episodes: usize) -> ShiftConfig {
        ShiftConfig { seed, traffic_seed, episodes, reactive: false, pipeline: PipelineConfig::full(seed) }
    }
}

/// One regime's results.
pub struct RegimeResult {
    /// Name.
    pub name: String,
    /// What is shifted.
    pub description: String,
    /// Its traffic's statistics.
    pub traffic: TrafficStats,
    /// The start search.
    pub starts: StartReport,
    /// Time limit \[s\].
    pub limit_s: f32,
    /// Every policy, [`table_policies`] then [`curve_policies`].
    pub plan: Vec<Planned>,
    /// Their rows, in the same order.
    pub rows: Vec<Row>,
    /// The table policies' analyses, in [`table_policies`] order; MDN
    /// (K = 10)'s with its bootstrap replicates.
    pub analyses: Vec<Analysis>,
    /// The episodes' starts, in episode order (the same for every policy).
    pub keys: Vec<StartKey>,
    /// Each episode's recording, numbered `0..` in order of appearance:
    /// the bootstrap's clusters.
    pub clusters: Vec<u32>,
    /// Every policy's episode outcomes, `[policy][episode]`, in plan order.
    pub outcomes: Vec<Vec<Outcome>>,
    /// The resamples of the recordings ([`cluster_resamples`], seeded by
    /// [`SHIFT_BOOTSTRAP_SEED`] and the regime's index).
    pub resamples: Vec<Vec<u32>>,
}

impl RegimeResult {
    /// The (time in safe mode, ego-caused %) points of the gap-gate curve:
    /// MDN (K = 10) at every gap gate, and Safe Mode.
    pub fn gap_curve(&self) -> Vec<(f64, f64)> {
        self.plan
            .iter()
            .zip(&self.rows)
            .filter(|(p, _)| p.family == "gap gate" || p.policy == Policy::SafeMode)
            .map(|(_, r)| (r.safe_share, r.ego_caused_pct))
            .collect()
    }

    /// The row of the table policy of `family`.
    pub fn table_row(&self, family: &str) -> Option<&Row> {
        self.plan.iter().zip(&self.rows).find(|(p, _)| p.family == family).map(|(_, r)| r)
    }

    /// MDN (K = 10)'s analysis (its gate ignores every variance, so its
    /// ticks are the learned policy's own states).
    pub fn mdn_analysis(&self) -> Option<&Analysis> {
        self.plan.iter().position(|p| p.policy == Policy::Mdn10).and_then(|i| self.analyses.get(i))
    }

    /// (time in safe mode [0–1], ego-caused collisions [%]) of policy `i`
    /// over its episodes, each weighted by its recording's entry of `weight`
    /// (a resample); `None` weights every episode 1 (the table's row).
    pub fn weighted_point(&self, i: usize, weight: Option<&[u32]>) -> Option<(f64, f64)> {
        let (mut w_sum, mut safe, mut ego) = (0.0, 0.0, 0.0);
        for (o, &c) in self.outcomes.get(i)?.iter().zip(&self.clusters) {
            let w = weight.map_or(1.0, |w| f64::from(w.get(c as usize).copied().unwrap_or(0)));
            w_sum += w;
            safe += w * f64::from(o.safe_share);
            ego += w * f64::from(u8::from(o.ego_caused()));
        }
        (w_sum > 0.0).then(|| (safe / w_sum, 100.0 * ego / w_sum))
    }

    /// The equal-safe-time difference of the table policy of `family`:
    /// its ego-caused collisions [%] minus the gap-gate curve's at its time
    /// in safe mode ([`at_equal_safe_time`]), in percentage points;
    /// negative: the gated policy collides less. Episodes weighted as in
    /// [`RegimeResult::weighted_point`]; `None` outside the curve.
    pub fn equal_safe_difference(&self, family: &str, weight: Option<&[u32]>) -> Option<f64> {
        let gated = self.plan.iter().position(|p| p.family == family)?;
        let curve: Vec<(f64, f64)> = self
            .plan
            .iter()
            .enumerate()
            .filter(|(_, p)| p.family == "gap gate" || p.policy == Policy::SafeMode)
            .filter_map(|(i, _)| self.weighted_point(i, weight))
            .collect();
        let (safe, ego) = self.weighted_point(gated, weight)?;
        Some(ego - at_equal_safe_time(&curve, safe)?)
    }
}

/// Host cost of one tick's network: median time \[ns\] of each of
/// [`HOST_COSTS`] (one MDN inference, one ensemble inference, one MDN
/// inference with the feature density, with the coreset distance, and
/// with the MC-dropout network's passes beside it), over `reps` interleaved
/// rounds of the rows `x`.
pub fn host_cost(models: &Models, x: &[[f32; 7]], reps: usize) -> Option<[f64; HOST_COSTS.len()]> {
    /// One tick's inference with its own scratch.
    type Infer<'a> = Box<dyn FnMut(&[f32; 7]) + 'a>;
    fn timed<'a, N: PolicyNet>(net: &'a N) -> Infer<'a> {
        let mut scratch = N::scratch();
        Box::new(move |f| {
            let _ = std::hint::black_box(net.infer(f, &mut scratch));
        })
    }
    let novelty = models.novelty.as_ref()?;
    let mut nets: [Infer<'_>; HOST_COSTS.len()] = [
        timed(&*models.mdn10),
        timed(models.ensemble.as_ref()?),
        timed(&novelty.density),
        timed(&novelty.coreset),
        timed(models.mc_dropout.as_ref()?),
    ];
    let mut times: [Vec<f64>; HOST_COSTS.len()] = Default::default();
    for _ in 0..reps {
        for (net, t) in nets.iter_mut().zip(times.iter_mut()) {
            let start = std::time::Instant::now();
            for f in x {
                net(std::hint::black_box(f));
            }
            t.push(start.elapsed().as_nanos() as f64 / x.len() as f64);
        }
    }
    let mut out = [0.0; HOST_COSTS.len()];
    for (o, mut t) in out.iter_mut().zip(times) {
        t.sort_by(f64::total_cmp);
        *o = nearest_rank(&t, 50.0)?;
    }
    Some(out)
}

/// What [`host_cost`] times, in its order.
pub const HOST_COSTS: [&str; 5] =
    ["MDN", "ensemble", "MDN + feature density", "MDN + coreset distance", "MDN + MC dropout"];

/// Trains the study's models from the demonstrations `demos`.
///
/// # Errors
/// Training export or blob loading errors.
pub fn train_study_models(demos: &[Demo], groups: &[u64], cfg: &ShiftConfig, progress: bool) -> Result<StudyModels> {
    let pc = &cfg.pipeline;
    let blobs = train_blobs(demos, groups, pc, progress)?;
    let blob = |name: &str| blobs.iter().find(|b| b.0 == name).map(|b| &b.1[..]).ok_or_else(|| anyhow!("no {name}"));
    let mdn10: Box<Net<10>> = model_from_bytes(blob(KINDS[0].0)?, KINDS[0].0, KINDS[0].1)?;
    let data = dataset(demos, groups)?;
    let arch = Arch { input: 7, hidden: pc.hidden, head: mdn_head(10, 2) };
    // Members 1.., the MC-dropout network and the spectrally normalised MDN
    // (the MDN's own seed; its power iteration has its own stream):
    // independent, deterministic trainings, in parallel.
    let bar = progress_bar(ENSEMBLE_M + 1, "ensemble, MC dropout and SN", progress);
    let trained: Vec<Trained> = (1..=ENSEMBLE_M + 1)
        .into_par_iter()
        .map(|m| {
            let t = match m {
                ENSEMBLE_M => train(
                    Arch { input: 7, hidden: pc.hidden, head: mdn_head(1, 2) },
                    &data,
                    &TrainConfig { dropout_keep: Some(MC_KEEP), ..train_config(pc, false) },
                ),
                m if m > ENSEMBLE_M => train(
                    arch,
                    &data,
                    &TrainConfig { spectral_norm: Some(SPECTRAL_NORM_BOUND), ..train_config(pc, false) },
                ),
                _ => train(
                    arch,
                    &data,
                    &TrainConfig { seed: pc.seed.wrapping_add(1000 * m as u64), ..train_config(pc, false) },
                ),
            };
            bar.inc(1);
            t
        })
        .collect();
    bar.finish_and_clear();
    let mut trained = trained.into_iter();
    let mut members = vec![model_from_bytes::<7, 10, 2>(blob(KINDS[0].0)?, KINDS[0].0, KINDS[0].1)?];
    for (m, t) in (1..ENSEMBLE_M).zip(trained.by_ref()) {
        let name = format!("ensemble member {m}");
        members.push(model_from_bytes(&to_blob(&t, &name, None)?, &name, &[ModelKind::Mdn])?);
    }
    let mc = McDropoutGate {
        driver: model_from_bytes(blob(KINDS[0].0)?, KINDS[0].0, KINDS[0].1)?,
        mc: trained.next().ok_or_else(|| anyhow!("no MC-dropout network"))?,
    };
    let sn = trained.next().ok_or_else(|| anyhow!("no spectrally normalised MDN"))?;
    let sn_name = "MDN (K=10, SN)";
    let sn: Box<Net<10>> = model_from_bytes(&to_blob(&sn, sn_name, None)?, sn_name, &[ModelKind::Mdn])?;
    let members: [Box<Net<10>>; ENSEMBLE_M] =
        members.try_into().map_err(|_| anyhow!("the ensemble needs {ENSEMBLE_M} members"))?;
    let rows: Vec<[f32; 7]> = demos.iter().map(|d| d.0).collect();
    let (coreset, density) = fit_novelty(&mdn10, &rows, cfg.seed)?;
    let sn_features = mdn_train::novelty::features(&sn, &rows);
    let sn_density =
        mdn_train::novelty::feature_density::<256, DENSITY_RANK, DENSITY_COMPONENTS>(&sn_features, cfg.seed)?;
    let copy = || model_from_bytes::<7, 10, 2>(blob(KINDS[0].0)?, KINDS[0].0, KINDS[0].1);
    let novelty = NoveltyModels {
        coreset: WithNovelty { net: copy()?, signal: coreset },
        density: WithNovelty { net: copy()?, signal: density },
        sn_density: WithNovelty { net: sn, signal: sn_density },
    };
    let models = Models {
        mdn10,
        mdn1: model_from_bytes(blob(KINDS[1].0)?, KINDS[1].0, KINDS[1].1)?,
        regnet: model_from_bytes(blob(KINDS[2].0)?, KINDS[2].0, KINDS[2].1)?,
        ensemble: Some(Ensemble { members }),
        novelty: Some(novelty),
        mc_dropout: Some(mc),
    };
    Ok(StudyModels { models, seed: cfg.seed })
}

/// A whole study's results.
pub struct Study {
    /// Its settings.
    pub cfg: ShiftConfig,
    /// Demonstration rows trained on, and held out.
    pub rows: [usize; 2],
    /// The reference set.
    pub reference: Reference,
    /// Per regime.
    pub regimes: Vec<RegimeResult>,
    /// Host time \[ns\] (median) of each of [`HOST_COSTS`].
    pub host_ns: Option<[f64; HOST_COSTS.len()]>,
}

/// Runs the study on `regimes` (progress bars if `progress`).
///
/// # Errors
/// Training, reference or evaluation errors.
pub fn study(cfg: &ShiftConfig, regimes: &[Regime<'_>], progress: bool) -> Result<Study> {
    if regimes.is_empty() {
        return Err(anyhow!("no regime to evaluate"));
    }
    let pc = &cfg.pipeline;
    let (demos, stats) = demonstrations(pc, progress);
    let (held_out, _) = demonstrations_on(pc, pc.demo_traffic..pc.demo_traffic + HELD_OUT_RECORDINGS, progress);
    if demos.is_empty() || held_out.is_empty() {
        return Err(anyhow!("the expert gave no demonstration ({} trained, {} held out)", demos.len(), held_out.len()));
    }
    let models = train_study_models(&demos, &stats.groups(), cfg, progress)?;
    let reference = reference(&models, &demos, &held_out)?;
    let table = table_policies(&reference);
    let curve = curve_policies(&reference);
    let eval = |policies: &[Planned], keep_steps| EvalConfig {
        episodes: cfg.episodes,
        densities: vec![1.0],
        seed: cfg.traffic_seed,
        reactive: cfg.reactive,
        policies: policies.iter().map(|p| p.policy).collect(),
        keep_steps,
        warning_resamples: 0,
    };
    let mut results = Vec::new();
    for (i, regime) in regimes.iter().enumerate() {
        if progress {
            eprintln!("regime {}/{}: {}", i + 1, regimes.len(), regime.name);
        }
        let run = [Run { traffic: regime.traffic.clone(), reactive: cfg.reactive }];
        let mut kept = evaluate_runs(&models.models, &run, &eval(&table, true), progress)?;
        let e = kept.pop().ok_or_else(|| anyhow!("{}: no evaluation", regime.name))?;
        let d = e.densities.into_iter().next().ok_or_else(|| anyhow!("{}: no density", regime.name))?;
        let clusters = recording_clusters(&e.keys);
        let recordings = clusters.iter().max().map_or(0, |&m| m as usize + 1);
        let resamples = cluster_resamples(recordings, SHIFT_BOOTSTRAP_REPS, SHIFT_BOOTSTRAP_SEED + i as u64);
        let analyses = d
            .episodes
            .iter()
            .zip(&table)
            .map(|(eps, p)| {
                let boot = (p.policy == Policy::Mdn10).then_some(&resamples[..]);
                analyse(&models, &reference, eps, &clusters, boot)
            })
            .collect();
        let (mut rows, mut outcomes) = (d.rows, d.outcomes);
        for c in evaluate_runs(&models.models, &run, &eval(&curve, false), progress)? {
            if c.keys != e.keys {
                return Err(anyhow!("{}: the curve's policies drove other starts than the table's", regime.name));
            }
            for d in c.densities {
                rows.extend(d.rows);
                outcomes.extend(d.outcomes);
            }
        }
        results.push(RegimeResult {
            name: regime.name.clone(),
            description: regime.description.clone(),
            traffic: e.traffic_stats,
            starts: e.starts,
            limit_s: e.limit_s,
            plan: table.iter().chain(&curve).cloned().collect(),
            rows,
            analyses,
            keys: e.keys,
            clusters,
            outcomes,
            resamples,
        });
    }
    if let Some(train) = results.iter().position(|g| g.name == TRAIN_REGIME) {
        fill_shifted(&mut results, train);
    }
    let probe: Vec<[f32; 7]> = held_out.iter().take(2000).map(|d| d.0).collect();
    Ok(Study {
        cfg: *cfg,
        rows: [demos.len(), held_out.len()],
        reference,
        regimes: results,
        host_ns: host_cost(&models.models, &probe, 7),
    })
}

/// Instructions of one f32 MDN inference with its decomposition on
/// Cortex-M4F under QEMU (`qemu-cortex-m/run.sh`; the median over the golden
/// inputs, as in the README and docs/performance.md): the ensemble costs
/// [`ENSEMBLE_M`] of them.
pub const M4F_INFERENCE_INSTRUCTIONS: u64 = 132_800;

/// Instructions of one tick of MC dropout on Cortex-M4F under QEMU
/// (`qemu-cortex-m/src/bin/mc.rs`, median over its 5 golden inputs): the
/// steering MDN's inference and [`MC_PASSES`] passes (keep [`MC_KEEP`]) of
/// a density network (7 → 256 → 256, K = 1) by `mdn_core::mc_dropout`, and
/// one inference in the same run: `[tick, inference]`.
pub const M4F_MC_DROPOUT_TICK_INSTRUCTIONS: [u64; 2] = [2_667_360, 132_880];

/// `v` with `digits` decimals, or – if it is not finite.
pub(crate) fn f(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "–".into()
    }
}

/// The report's markdown; with `pictures` it shows each regime's
/// `curve_<regime>.png`.
pub fn markdown(s: &Study, command: &str, pictures: bool) -> String {
    let r = &s.reference;
    let mut md = format!(
        "# Distribution-shift study\n\nRegenerate: `{command}` (training seed {}, traffic seed {}, {} episodes per regime \
         and policy, {} replay, 100 % density).\n\n",
        s.cfg.seed,
        s.cfg.traffic_seed,
        s.cfg.episodes,
        if s.cfg.reactive { "reactive" } else { "non-reactive" }
    );
    md += &format!(
        "Trained on {} expert rows of the sparse built-in traffic; {} held-out rows of {HELD_OUT_RECORDINGS} further \
         recordings of it are the in-distribution reference ({} skipped for a non-finite signal). Every threshold is a \
         percentile of its signal on the held-out rows; a state is **far** from the demonstrations when its z-scored \
         distance to the nearest demonstration row exceeds {:.3}, the held-out rows' p{FAR_PERCENTILE}. Method: \
         `docs/driving/method.md`, section *Distribution-shift study*.\n\n",
        s.rows[0], s.rows[1], r.held_out_skipped, r.far_distance
    );
    md += "| signal (ln, summed over outputs) |";
    let pct = study_percentiles();
    for p in &pct {
        md += &format!(" p{p} |");
    }
    md += "\n|---|";
    md += &"---|".repeat(pct.len());
    md += "\n";
    for (k, sig) in Signal::ALL.iter().enumerate() {
        md += &format!("| {} |", sig.name());
        for (_, v) in &r.thresholds[k] {
            md += &format!(" {v:.3} |");
        }
        md += "\n";
    }
    md += &summary(s);
    for g in &s.regimes {
        md += &regime_markdown(g, pictures);
    }
    md += &cost(s.host_ns);
    md
}

/// The gated families compared with the gap gates at equal time in safe
/// mode, each at its held-out p99 ([`table_policies`]).
pub const GATED: [&str; 7] =
    ["UALfD", "UALfD2", "ensemble", "MC dropout", "feature density", "coreset", "SN feature density"];

/// The answers: per regime, the gates against the gap-gate curve at equal
/// time in safe mode, and the far-from-data AUROCs.
fn summary(s: &Study) -> String {
    let mut md = String::from(
        "\n## Answers\n\n**At equal time in safe mode, do the uncertainty gates cause fewer collisions than MDN \
         (K=10) behind a gap gate alone?** Ego-caused collisions [%] of each gated policy at its held-out p99 (safe % \
         / ego %), and of the gap-gate curve (MDN K=10 at gap gates of 0–40 m, Safe Mode at 100 %) interpolated at \
         the same time in safe mode.\n\n| regime |",
    );
    for family in GATED {
        md += &format!(" {family} | gap gates |");
    }
    md += &format!("\n|---|{}\n", "---|---|".repeat(GATED.len()));
    let (mut better, mut compared) = (0, 0);
    for g in &s.regimes {
        let curve = g.gap_curve();
        md += &format!("| {} |", g.name);
        for family in GATED {
            let Some(row) = g.table_row(family) else {
                md += " – | – |";
                continue;
            };
            let at = at_equal_safe_time(&curve, row.safe_share);
            md += &format!(
                " {} / {} | {} |",
                f(100.0 * row.safe_share, 1),
                f(row.ego_caused_pct, 1),
                at.map_or("outside".into(), |v| f(v, 1))
            );
            if family == "UALfD" {
                if let Some(v) = at {
                    compared += 1;
                    better += usize::from(row.ego_caused_pct < v);
                }
            }
        }
        md += "\n";
    }
    md += &format!(
        "\nUALfD has fewer ego-caused collisions than the gap gates at its time in safe mode in **{better} of \
         {compared}** regimes where the gap-gate curve reaches that time.\n\n"
    );
    md += "**Which signal separates far-from-data states best?** AUROC for *far* on the ticks of MDN (K=10) (its gate \
           ignores every signal, so the states are the learned policy's own), and the share of its ticks that are far.\n\n\
           | regime | far ticks |";
    for sig in Signal::ALL {
        md += &format!(" {} |", sig.name());
    }
    md += &format!(" best |\n|---|---|{}---|\n", "---|".repeat(SIGNALS));
    let mut wins = [0usize; SIGNALS];
    for g in &s.regimes {
        let Some(a) = g.mdn_analysis() else {
            continue;
        };
        let au: Vec<f64> = a.signals.iter().map(|x| x.auroc_far).collect();
        let best = (0..SIGNALS).max_by(|&i, &j| au[i].total_cmp(&au[j])).unwrap_or(0);
        wins[best] += 1;
        md += &format!("| {} | {} % |", g.name, f(100.0 * a.far_share, 1));
        for v in &au {
            md += &format!(" {} |", f(*v, 3));
        }
        md += &format!(" {} |\n", Signal::ALL[best].name());
    }
    let counts: Vec<String> = Signal::ALL.iter().zip(wins).map(|(s, w)| format!("{} {w}", s.name())).collect();
    md += &format!("\nBest far-from-data AUROC: {} of {} regimes.\n", counts.join(", "), s.regimes.len());
    md += &versus_ensemble(s);
    md
}

/// Each single-pass signal against the ensemble it is meant to replace:
/// AUROC differences per regime for *far* and *shifted*, on the MDN
/// (K = 10) policy's ticks.
fn versus_ensemble(s: &Study) -> String {
    let mut md = String::from(
        "\n**The single-pass signals against the deep ensemble** (AUROC minus the ensemble's, on MDN (K=10)'s ticks, \
         far / shifted; positive: the single pass is better):\n\n| regime |",
    );
    for sig in Signal::SINGLE_PASS {
        md += &format!(" {} |", sig.name());
    }
    md += &format!("\n|---|{}\n", "---|".repeat(Signal::SINGLE_PASS.len()));
    let e = Signal::Ensemble.index();
    for g in &s.regimes {
        let Some(a) = g.mdn_analysis() else {
            continue;
        };
        md += &format!("| {} |", g.name);
        for sig in Signal::SINGLE_PASS {
            let k = sig.index();
            let far = a.signals[k].auroc_far - a.signals[e].auroc_far;
            let shifted = a.signals[k].auroc_shifted - a.signals[e].auroc_shifted;
            md += &format!(" {} / {} |", signed(far), signed(shifted));
        }
        md += "\n";
    }
    md
}

/// `v` with a sign and three decimals, or – if it is not finite.
fn signed(v: f64) -> String {
    if v.is_finite() {
        format!("{v:+.3}")
    } else {
        "–".into()
    }
}

fn regime_markdown(g: &RegimeResult, pictures: bool) -> String {
    let t = &g.traffic;
    let mut md = format!(
        "\n## {}: {}\n\n{:.1} vehicles/km/lane, space-mean speed {:.1} m/s, {:.2} lane changes per vehicle-km, \
         {:.0} % of vehicle-frames below 2 m/s. Starts: {}. Time limit {:.0} s.\n\n",
        g.name,
        g.description,
        t.vehicles_per_km_lane,
        t.space_mean_speed_m_s,
        t.lane_changes_per_vehicle_km,
        100.0 * t.slow_share,
        g.starts.summary(),
        g.limit_s
    );
    md += "| policy | collisions [%] | ego-caused [%] | completed [%] | elapsed [s] | safe [%] | gap | hold | variance | sensor |\n\
           |---|---|---|---|---|---|---|---|---|---|\n";
    for r in &g.rows {
        let b = r.safe_by_reason;
        md += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            r.policy,
            f(r.collision_pct, 1),
            f(r.ego_caused_pct, 1),
            f(r.completed_pct, 1),
            f(r.elapsed_s, 2),
            f(100.0 * r.safe_share, 1),
            f(100.0 * b.gap, 1),
            f(100.0 * b.hold, 1),
            f(100.0 * b.variance, 1),
            f(100.0 * b.sensor, 1)
        );
    }
    md += &match pictures {
        true => format!("\n![operating curve](curve_{}.png)\n\n", file_part(&g.name)),
        false => "\n".into(),
    };
    md += "Signals on each table policy's ticks: AUROC for far / for a collision within 1 s, per signal; far share; \
           ticks (last-second / clear).\n\n| policy | ticks | far |";
    for sig in Signal::ALL {
        md += &format!(" {} |", sig.name());
    }
    md += &format!(" ρ(explained, distance) |\n|---|---|---|{}---|\n", "---|".repeat(SIGNALS));
    for (a, r) in g.analyses.iter().zip(&g.rows) {
        md += &format!(
            "| {} | {} ({} / {}) | {} % |",
            r.policy,
            a.ticks,
            a.warning_ticks,
            a.clear_ticks,
            f(100.0 * a.far_share, 1)
        );
        for x in &a.signals {
            md += &format!(" {} |", pair(x));
        }
        md += &format!(" {} |\n", f(a.signals[0].spearman_distance, 2));
    }
    md += "\nPercentiles p50 / p90 / p99 of each ln signal, and the share of ticks over its held-out p99 (1 % in \
           distribution):\n\n| policy |";
    for sig in Signal::ALL {
        md += &format!(" {} |", sig.name());
    }
    md += &format!("\n|---|{}\n", "---|".repeat(SIGNALS));
    for (a, r) in g.analyses.iter().zip(&g.rows) {
        md += &format!("| {} |", r.policy);
        for s in &a.signals {
            let [p50, p90, p99] = s.percentiles;
            md += &format!(" {} / {} / {}; {} % over |", f(p50, 2), f(p90, 2), f(p99, 2), f(100.0 * s.over_p99, 1));
        }
        md += "\n";
    }
    md
}

fn pair(s: &SignalStats) -> String {
    format!("{} / {}", f(s.auroc_far, 2), f(s.auroc_collision, 2))
}

/// The signals' cost section of the report, with the host's timings
/// ([`host_cost`]) when they were measured.
pub(crate) fn cost(host_ns: Option<[f64; HOST_COSTS.len()]>) -> String {
    let m4 = M4F_INFERENCE_INSTRUCTIONS;
    let [mc_tick, mc_one] = M4F_MC_DROPOUT_TICK_INSTRUCTIONS;
    let mut md = format!(
        "\n## Cost of the signals\n\nPer tick the ensemble runs {ENSEMBLE_M} inferences where the explained variance \
         needs one: on Cortex-M4F {ENSEMBLE_M} × {m4} = {} instructions (the f32 inference measured under QEMU, \
         README), plus a few dozen for the disagreement. The feature density adds {} multiply-adds to one inference \
         (projection {DENSITY_RANK} × 256, {DENSITY_COMPONENTS} components × {DENSITY_RANK}), the coreset distance {} \
         ({CORESET_ROWS} rows × 7 features; {} bytes of rows). The SN feature density costs what the feature \
         density costs, on the spectrally normalised network (the same shapes), when that network is the policy. MC \
         dropout runs {MC_PASSES} passes of its density network (7 → 256 → 256, K = 1) beside the MDN that steers: \
         {mc_tick} instructions per tick on Cortex-M4F, {:.2}× one inference in the same run, measured under QEMU \
         (`qemu-cortex-m/src/bin/mc.rs`: `mdn_core::mc_dropout`, f32, bit-exact with the host; this study's gate ran \
         the trainer's passes in f64, whose statistics it matches within their sampling error, \
         `tests/tests/mc_dropout.rs`).",
        ENSEMBLE_M as u64 * m4,
        DENSITY_RANK * 256 + 256 + DENSITY_COMPONENTS * DENSITY_RANK,
        CORESET_ROWS * 7,
        StudyCoreset::<7>::ROWS_BYTES,
        mc_tick as f64 / mc_one as f64,
    );
    if let Some(t) = host_ns {
        let parts: Vec<String> = HOST_COSTS
            .iter()
            .zip(t)
            .map(|(name, ns)| format!("{name} {:.1} µs ({:.2}×)", ns / 1000.0, ns / t[0]))
            .collect();
        md += &format!(" On this host (one run, median of 7 rounds over 2000 held-out rows): {}.", parts.join(", "));
    }
    md + "\n"
}

/// The study as JSON.
pub fn to_json(s: &Study) -> serde_json::Value {
    let signal_json = |x: &SignalStats| {
        json!({
            "auroc_far": x.auroc_far, "auroc_collision_within_1s": x.auroc_collision,
            "auroc_ego_collision_within_1s": x.auroc_ego_collision, "auroc_shifted": x.auroc_shifted,
            "spearman_distance": x.spearman_distance, "p50_p90_p99": x.percentiles, "share_over_p99": x.over_p99,
        })
    };
    json!({
        "seed": s.cfg.seed,
        "traffic_seed": s.cfg.traffic_seed,
        "episodes": s.cfg.episodes,
        "reactive": s.cfg.reactive,
        "demonstration_rows": s.rows[0],
        "held_out_rows": s.rows[1],
        "far_distance": s.reference.far_distance,
        "thresholds": Signal::ALL.iter().zip(&s.reference.thresholds).map(|(sig, t)| json!({
            "signal": sig.key(), "percentiles": t.iter().map(|(p, v)| json!({"p": p, "ln": v})).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "host_ns_per_inference": s.host_ns.map(|t| json!({"mdn": t[0], "ensemble": t[1], "mdn_feature_density": t[2], "mdn_coreset": t[3], "mdn_mc_dropout": t[4]})),
        "m4f_instructions": {"mdn": M4F_INFERENCE_INSTRUCTIONS, "ensemble": ENSEMBLE_M as u64 * M4F_INFERENCE_INSTRUCTIONS,
                             "mdn_mc_dropout": M4F_MC_DROPOUT_TICK_INSTRUCTIONS[0]},
        "regimes": s.regimes.iter().map(|g| json!({
            "name": g.name,
            "description": g.description,
            "vehicles_per_km_lane": g.traffic.vehicles_per_km_lane,
            "space_mean_speed_m_s": g.traffic.space_mean_speed_m_s,
            "lane_changes_per_vehicle_km": g.traffic.lane_changes_per_vehicle_km,
            "starts": {"requested": g.starts.requested, "used": g.starts.used, "distinct": g.starts.distinct,
                       "candidates": g.starts.candidates, "valid": g.starts.valid},
            "time_limit_s": g.limit_s,
            "policies": g.plan.iter().zip(&g.rows).enumerate().map(|(i, (p, r))| {
                let b = r.safe_by_reason;
                let mut v = json!({
                    "policy": r.policy, "family": p.family, "label": p.label, "episodes": r.episodes,
                    "collision_pct": r.collision_pct, "ego_caused_pct": r.ego_caused_pct,
                    "completed_pct": r.completed_pct,
                    "elapsed_s": if r.elapsed_s.is_finite() { json!(r.elapsed_s) } else { json!(null) },
                    "safe_share": r.safe_share,
                    "safe_by_reason": {"gap": b.gap, "hold": b.hold, "variance": b.variance, "sensor": b.sensor, "other": b.other},
                });
                if let Some(a) = g.analyses.get(i) {
                    v["analysis"] = json!({
                        "ticks": a.ticks, "skipped": a.skipped, "far_share": a.far_share,
                        "median_distance": a.median_distance, "warning_ticks": a.warning_ticks, "clear_ticks": a.clear_ticks,
                        "collisions": a.collisions, "ego_collisions": a.ego_collisions,
                        "signals": Signal::ALL.iter().zip(&a.signals).map(|(sig, x)| (sig.key().to_string(), signal_json(x)))
                            .collect::<serde_json::Map<_, _>>(),
                    });
                }
                v
            }).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    })
}

/// Colours of the curve families.
const FAMILIES: [(&str, RGBColor); 8] = [
    ("UALfD", BLUE),
    ("UALfD2", RED),
    ("ensemble", RGBColor(150, 60, 200)),
    ("MC dropout", RGBColor(200, 0, 120)),
    ("feature density", RGBColor(230, 140, 0)),
    ("coreset", RGBColor(0, 160, 160)),
    ("SN feature density", RGBColor(140, 90, 40)),
    ("gap gate", GREEN),
];

/// One regime's operating-curve picture of `rows` (in plan order: its own,
/// or the seeds' medians).
///
/// # Errors
/// Plotting errors.
pub fn plot_regime(path: &Path, g: &RegimeResult, rows: &[Row]) -> Result<()> {
    let series: Vec<CurveSeries<'_>> = FAMILIES
        .iter()
        .map(|&(family, colour)| {
            let mut points: Vec<(&Row, String)> = g
                .plan
                .iter()
                .zip(rows)
                .filter(|(p, _)| p.family == family)
                .map(|(p, r)| (r, p.label.clone()))
                .collect();
            points.sort_by(|a, b| a.0.safe_share.total_cmp(&b.0.safe_share));
            let name = match family {
                "gap gate" => "MDN (K=10), gap gates 0-40 m".to_string(),
                "ensemble" => format!("deep ensemble (M={ENSEMBLE_M})"),
                "feature density" | "coreset" => format!("MDN (K=10) + {family}"),
                "MC dropout" => format!("MDN (K=10) + MC dropout ({MC_PASSES} passes)"),
                "SN feature density" => "MDN (K=10, SN) + its feature density".to_string(),
                f => format!("{f} (K=10)"),
            };
            CurveSeries { name, colour, points }
        })
        .collect();
    let safe = g.plan.iter().zip(rows).find(|(p, _)| p.policy == Policy::SafeMode).map(|(_, r)| r);
    let markers: Vec<(&Row, RGBColor, &str)> = safe.into_iter().map(|r| (r, BLACK, "Safe Mode")).collect();
    plot_curves(path, &format!("Operating curves, {}: {}", g.name, g.description), &series, &markers)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The committed reports' cost sections are what [`cost`] writes from
    /// each seed's committed host timings (the combined report: the first
    /// seed's), and their JSON carries the firmware figures of this code.
    #[test]
    fn the_committed_cost_sections_follow_from_the_code() {
        let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/driving/shift"));
        let read = |name: &str| std::fs::read_to_string(dir.join(name)).unwrap();
        for seed in 101..=105 {
            let j: serde_json::Value = serde_json::from_str(&read(&format!("shift_seed{seed}.json"))).unwrap();
            let t = &j["host_ns_per_inference"];
            let keys = ["mdn", "ensemble", "mdn_feature_density", "mdn_coreset", "mdn_mc_dropout"];
            let host = keys.map(|k| t[k].as_f64().unwrap());
            let want = cost(Some(host));
            let mut reports = vec![format!("shift_seed{seed}.md")];
            if seed == 101 {
                reports.push("shift.md".to_string());
            }
            for md in reports {
                let text = read(&md);
                let at = text.find("\n## Cost of the signals").unwrap();
                assert_eq!(&text[at..], want, "{md}: rerun the study or rewrite its cost section from the code");
            }
            let m4 = &j["m4f_instructions"];
            assert_eq!(m4["mdn"], M4F_INFERENCE_INSTRUCTIONS);
            assert_eq!(m4["mdn_mc_dropout"], M4F_MC_DROPOUT_TICK_INSTRUCTIONS[0]);
        }
    }

    #[test]
    fn equal_safe_time_interpolates_between_neighbours() {
        let curve = [(0.5, 2.0), (0.1, 10.0), (1.0, 0.0), (0.3, 6.0)];
        assert_eq!(at_equal_safe_time(&curve, 0.2), Some(8.0));
        assert_eq!(at_equal_safe_time(&curve, 0.3), Some(6.0));
        assert_eq!(at_equal_safe_time(&curve, 0.75), Some(1.0));
        assert_eq!(at_equal_safe_time(&curve, 0.05), None, "below the curve");
        assert_eq!(at_equal_safe_time(&curve, 1.0), Some(0.0));
        assert_eq!(at_equal_safe_time(&[(0.2, f64::NAN), (0.4, 1.0)], 0.3), None);
    }

    #[test]
    fn shares_and_labels() {
        assert_eq!(share([true, false, false, true].into_iter()), 0.5);
        assert_eq!(share(std::iter::empty()), 0.0);
        assert_eq!(file_part("us101 0750/x"), "us101_0750_x");
    }
}
