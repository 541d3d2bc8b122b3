//! The paper's driving evaluation: every policy on the same episodes, at
//! 100 % and 80 % density, and the metrics of Tables 3–4, with the validity
//! counts of the starts ([`ualfd_simulator::start`]).
//!
//! Built-in traffic: one generated recording per [`STARTS_PER_RECORDING`]
//! episodes; their starts are spread over the recording's valid ones. A
//! recording that supplies fewer is made up by further recordings (up to
//! [`MAX_RECORDING_FACTOR`] times as many). NGSIM files: the valid starts of
//! all files, spread evenly; when they cannot supply the requested count,
//! all of them run and the report says so.

pub use crate::mc_gate::McDropoutGate;
use mdn_core::novelty::{Coreset, FeatureDensity};
use mdn_core::Network;
use mdn_train::stats::{auroc, cluster_resamples, median_range, RankedScores};
use rayon::prelude::*;
use std::collections::BTreeMap;
use ualfd_controller::{Controller, Ensemble, Gate, PolicyNet, WithNovelty};
use ualfd_simulator::episode::{limit_ticks, run, thin, time_limit_s, EpisodeResult, Firmware, SafeReasons, Scene};
use ualfd_simulator::judge::{Blame, Contact};
use ualfd_simulator::ngsim::Recording;
use ualfd_simulator::start::{spread, valid_starts, Start, StartReport};
use ualfd_simulator::traffic::{generate, TrafficConfig};
use ualfd_simulator::traffic_stats::{measure, TrafficStats};

/// Episodes drawn from one generated recording.
pub const STARTS_PER_RECORDING: usize = 5;
/// At most this many times the planned recordings are generated to supply
/// the requested episodes.
pub const MAX_RECORDING_FACTOR: usize = 4;

/// The driving networks of a policy family: `IN` features, 2 × 256 tanh,
/// `K` components over `D` outputs.
pub type FamilyNet<const IN: usize, const K: usize, const D: usize> = Network<IN, 256, 256, K, D>;
/// The paper's driving network sizes.
pub type Net<const K: usize> = FamilyNet<7, K, 2>;
/// The speed-aware family's (our extension): 10 features, outputs
/// `(cos θ, sin θ, acceleration)`.
pub type SpeedNet<const K: usize> = FamilyNet<10, K, 3>;

/// Index of the MDN (K = 10) policy in [`POLICIES`].
pub const MDN_K10: usize = 2;

/// The six policies of the paper's tables, in their order.
pub const POLICIES: [&str; 6] = ["UALfD (K=10)", "UALfD2 (K=10)", "MDN (K=10)", "MDN (K=1)", "RegNet", "Safe Mode"];

/// A policy: a network and a gate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Policy {
    /// UALfD: MDN (K = 10) behind the explained-variance gate; `None` takes
    /// the blob's calibrated threshold (the paper's −2 without one).
    Ualfd(Option<f32>),
    /// UALfD2: the same on the unexplained variance; `None` is the paper's −2.
    Ualfd2(Option<f32>),
    /// MDN (K = 10) behind the front-gap gate only.
    Mdn10,
    /// The density network (MDN K = 1) behind the front-gap gate.
    Mdn1,
    /// RegNet behind the front-gap gate.
    RegNet,
    /// Always the rule-based safe controller.
    SafeMode,
    /// MDN (K = 10) behind a front-gap gate of this many metres (the
    /// paper's policies use [`Gate::FRONT_GAP`]'s 2.5 m): the way to buy
    /// safety with time in safe mode without any variance.
    GapGate(f32),
    /// UALfD (the blob's calibrated threshold) behind a front-gap gate of
    /// this many metres instead of the paper's 1.5 m: an ablation that gives
    /// UALfD the other policies' 2.5 m.
    UalfdGap(f32),
    /// The deep ensemble ([`Models::ensemble`], our reference beyond the
    /// paper) behind the explained-variance gate on its members'
    /// disagreement, at this ln threshold (UALfD's gap gate of 1.5 m).
    Ensemble(f32),
    /// MDN (K = 10) behind a novelty gate ([`Gate::Novelty`]) on one of
    /// its novelty signals ([`Models::novelty`]) at this ln threshold
    /// (UALfD's gap gate of 1.5 m).
    Novelty(NoveltyKind, f32),
    /// MDN (K = 10) behind the explained-variance gate on the epistemic
    /// variance of the MC-dropout network beside it ([`Models::mc_dropout`],
    /// [`McDropoutGate`]) at this ln threshold (UALfD's gap gate of 1.5 m).
    McDropout(f32),
    /// A gated learned policy with its controller's plausibility checks
    /// ignored ([`Controller::without_plausibility_checks`]): the ablation
    /// that measures what the checks, not the gate, contribute.
    Unchecked(Gated),
}

/// Which novelty signal a [`Policy::Novelty`] gates on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoveltyKind {
    /// The squared z-distance to the nearest of [`CORESET_ROWS`] k-center
    /// rows of the demonstrations.
    Coreset,
    /// The low-rank mixture density of MDN (K = 10)'s last hidden layer.
    FeatureDensity,
    /// DDU's variant: the same density of a second MDN (K = 10), trained
    /// like the first but with spectral normalisation, which then drives.
    SnFeatureDensity,
}

impl NoveltyKind {
    /// Its name in the tables.
    pub fn name(self) -> &'static str {
        match self {
            NoveltyKind::Coreset => "coreset distance",
            NoveltyKind::FeatureDensity => "feature density",
            NoveltyKind::SnFeatureDensity => "SN feature density",
        }
    }
}

pub use mdn_train::novelty::{CORESET_ROWS, DENSITY_COMPONENTS, DENSITY_RANK, ENSEMBLE_M, SPECTRAL_NORM_BOUND};
/// The coreset of a family of `IN` features.
pub type StudyCoreset<const IN: usize> = Coreset<IN, CORESET_ROWS>;
/// The feature density over the family's 256 features.
pub type StudyDensity = FeatureDensity<256, DENSITY_RANK, DENSITY_COMPONENTS>;
/// MDN (K = 10) with novelty signal `G`.
pub type NoveltyNet<const IN: usize, const D: usize, G> = WithNovelty<Box<FamilyNet<IN, 10, D>>, Box<G>>;

/// MDN (K = 10) with each of its novelty signals, fitted on its training
/// rows (the distribution-shift study builds them).
pub struct NoveltyModels<const IN: usize = 7, const D: usize = 2> {
    /// With the coreset distance.
    pub coreset: NoveltyNet<IN, D, StudyCoreset<IN>>,
    /// With the feature density.
    pub density: NoveltyNet<IN, D, StudyDensity>,
    /// The MDN (K = 10) trained with spectral normalisation
    /// ([`SPECTRAL_NORM_BOUND`]) and the feature density
    /// of its own last hidden layer.
    pub sn_density: NoveltyNet<IN, D, StudyDensity>,
}

/// The gated learned policies, for [`Policy::Unchecked`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Gated {
    /// [`Policy::Ualfd`].
    Ualfd(Option<f32>),
    /// [`Policy::Ualfd2`].
    Ualfd2(Option<f32>),
    /// [`Policy::Mdn10`].
    Mdn10,
    /// [`Policy::Mdn1`].
    Mdn1,
    /// [`Policy::RegNet`].
    RegNet,
}

impl Gated {
    /// The policy with its plausibility checks.
    pub fn checked(self) -> Policy {
        match self {
            Gated::Ualfd(t) => Policy::Ualfd(t),
            Gated::Ualfd2(t) => Policy::Ualfd2(t),
            Gated::Mdn10 => Policy::Mdn10,
            Gated::Mdn1 => Policy::Mdn1,
            Gated::RegNet => Policy::RegNet,
        }
    }
}

/// The six policies of the paper's tables, in the order of [`POLICIES`].
pub const STANDARD: [Policy; 6] =
    [Policy::Ualfd(None), Policy::Ualfd2(None), Policy::Mdn10, Policy::Mdn1, Policy::RegNet, Policy::SafeMode];

impl Policy {
    /// Its name in the tables: the paper's, with an explicit threshold
    /// appended (`UALfD (K=10), ln V > -3.33`).
    pub fn name(&self) -> String {
        match *self {
            Policy::Ualfd(Some(t)) => format!("{}, ln V > {t:.2}", POLICIES[0]),
            Policy::Ualfd2(Some(t)) => format!("{}, ln V > {t:.2}", POLICIES[1]),
            Policy::GapGate(m) => format!("{}, gap < {m:.1} m", POLICIES[2]),
            Policy::UalfdGap(m) => format!("{}, gap < {m:.1} m", POLICIES[0]),
            Policy::Ensemble(t) => format!("Ensemble (M={ENSEMBLE_M}), ln V > {t:.2}"),
            Policy::Novelty(NoveltyKind::SnFeatureDensity, t) => {
                format!("MDN (K=10) SN + feature density, ln > {t:.2}")
            }
            Policy::Novelty(k, t) => format!("{} + {}, ln > {t:.2}", POLICIES[2], k.name()),
            Policy::McDropout(t) => format!("{} + MC dropout, ln V > {t:.2}", POLICIES[2]),
            Policy::Unchecked(g) => format!("{}, no plausibility checks", g.checked().name()),
            p => STANDARD.iter().position(|s| *s == p).map_or("?", |i| POLICIES[i]).to_string(),
        }
    }
}

/// The three trained networks the policies use, of the paper's family
/// (`Models`) or the speed-aware one ([`SpeedModels`]).
pub struct Models<const IN: usize = 7, const D: usize = 2> {
    /// MDN K = 10 (UALfD, UALfD2, MDN K = 10).
    pub mdn10: Box<FamilyNet<IN, 10, D>>,
    /// Density network (MDN K = 1).
    pub mdn1: Box<FamilyNet<IN, 1, D>>,
    /// RegNet (stored as K = 1).
    pub regnet: Box<FamilyNet<IN, 1, D>>,
    /// A deep ensemble of MDNs (K = 10) trained with different seeds, if
    /// loaded (the distribution-shift study trains one).
    pub ensemble: Option<Ensemble<Box<FamilyNet<IN, 10, D>>, ENSEMBLE_M>>,
    /// MDN (K = 10) with novelty signals, if fitted (the
    /// distribution-shift study fits them).
    pub novelty: Option<NoveltyModels<IN, D>>,
    /// MDN (K = 10) with an MC-dropout network beside it, if trained (the
    /// distribution-shift study trains one).
    pub mc_dropout: Option<McDropoutGate<IN, D>>,
}

/// The speed-aware family's models.
pub type SpeedModels = Models<10, 3>;

impl<const IN: usize, const D: usize> Models<IN, D> {
    /// The firmware for policy `i` of [`POLICIES`] ([`STANDARD`]).
    pub fn firmware(&self, i: usize) -> Box<dyn Firmware + '_> {
        self.firmware_for(STANDARD.get(i).copied().unwrap_or(Policy::SafeMode))
    }

    /// The firmware of `policy`.
    pub fn firmware_for(&self, policy: Policy) -> Box<dyn Firmware + '_> {
        match policy {
            Policy::Unchecked(g) => self.firmware_checked(g.checked(), false),
            p => self.firmware_checked(p, true),
        }
    }

    /// The firmware of `policy`, with its plausibility checks or without.
    fn firmware_checked(&self, policy: Policy, checks: bool) -> Box<dyn Firmware + '_> {
        let mdn10 = Some(&*self.mdn10);
        match policy {
            Policy::Ualfd(t) => {
                boxed(Controller::new(mdn10, Gate::UALFD.with_threshold(t.or(self.mdn10.safe_threshold()))), checks)
            }
            Policy::Ualfd2(t) => boxed(Controller::new(mdn10, Gate::UALFD2.with_threshold(t)), checks),
            Policy::UalfdGap(m) => {
                let ln_threshold = self.mdn10.safe_threshold().unwrap_or(-2.0);
                boxed(Controller::new(mdn10, Gate::Explained { ln_threshold, min_front_gap_m: m }), checks)
            }
            Policy::Mdn10 => boxed(Controller::new(mdn10, Gate::FRONT_GAP), checks),
            Policy::Mdn1 => boxed(Controller::new(Some(&*self.mdn1), Gate::FRONT_GAP), checks),
            Policy::RegNet => boxed(Controller::new(Some(&*self.regnet), Gate::FRONT_GAP), checks),
            Policy::SafeMode => boxed(Controller::<Net<1>>::new(None, Gate::AlwaysSafe), checks),
            Policy::GapGate(m) => boxed(Controller::new(mdn10, Gate::FrontGap { min_front_gap_m: m }), checks),
            // `evaluate` refuses an ensemble policy without an ensemble.
            Policy::Ensemble(t) => {
                let gate = Gate::Explained { ln_threshold: t, min_front_gap_m: 1.5 };
                boxed(Controller::new(self.ensemble.as_ref(), gate), checks)
            }
            // `evaluate` refuses a novelty policy without novelty signals.
            Policy::Novelty(kind, t) => {
                let gate = Gate::Novelty { ln_threshold: t, min_front_gap_m: 1.5 };
                let n = self.novelty.as_ref();
                match kind {
                    NoveltyKind::Coreset => boxed(Controller::new(n.map(|n| &n.coreset), gate), checks),
                    NoveltyKind::FeatureDensity => boxed(Controller::new(n.map(|n| &n.density), gate), checks),
                    NoveltyKind::SnFeatureDensity => boxed(Controller::new(n.map(|n| &n.sn_density), gate), checks),
                }
            }
            // `evaluate` refuses an MC-dropout policy without its network.
            Policy::McDropout(t) => {
                let gate = Gate::Explained { ln_threshold: t, min_front_gap_m: 1.5 };
                boxed(Controller::new(self.mc_dropout.as_ref(), gate), checks)
            }
            Policy::Unchecked(g) => self.firmware_checked(g.checked(), false),
        }
    }
}

/// `controller` as the simulator's firmware, with its plausibility checks
/// or without ([`Controller::without_plausibility_checks`]).
fn boxed<'n, N: PolicyNet + 'n>(controller: Controller<'n, N>, checks: bool) -> Box<dyn Firmware + 'n> {
    if checks {
        Box::new(controller)
    } else {
        Box::new(controller.without_plausibility_checks())
    }
}

/// An NGSIM file's recording and the name the report gives it.
#[derive(Clone, Debug)]
pub struct NamedRecording {
    /// The file name.
    pub name: String,
    /// Its vehicles.
    pub rec: Recording,
}

/// Where the episodes' traffic comes from.
#[derive(Clone)]
pub enum Traffic<'a> {
    /// The built-in generator: `cfg` with one seed per recording.
    Generated {
        /// The preset's name, for the report.
        name: String,
        /// Generator settings (the seed is replaced per recording).
        cfg: TrafficConfig,
    },
    /// NGSIM recordings.
    Recorded(&'a [NamedRecording]),
}

/// Why an evaluation cannot run.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EvalError {
    /// No episodes requested.
    #[error("--episodes must be at least 1 (got 0)")]
    NoEpisodes,
    /// A density outside (0, 1].
    #[error("density {0} is not in (0, 1]")]
    BadDensity(f64),
    /// No policy or no density to evaluate.
    #[error("no policy or no density to evaluate")]
    NothingToRun,
    /// No NGSIM file given.
    #[error("no NGSIM recording given")]
    NoRecordings,
    /// An ensemble policy, but no ensemble among the models.
    #[error("policy {0} needs an ensemble of MDNs, and none is loaded")]
    NoEnsemble(String),
    /// A novelty policy, but no novelty signals among the models.
    #[error("policy {0} needs novelty signals, and none are fitted")]
    NoNovelty(String),
    /// An MC-dropout policy, but no MC-dropout network among the models.
    #[error("policy {0} needs an MC-dropout network, and none is trained")]
    NoMcDropout(String),
    /// A recording too short for one episode of the time limit.
    #[error("{name}: {frames} frames cannot hold one episode of {limit_s:.0} s ({ticks} ticks)")]
    TooShort {
        /// Recording name.
        name: String,
        /// Its frames.
        frames: usize,
        /// The time limit \[s\].
        limit_s: f32,
        /// Ticks of an episode.
        ticks: u32,
    },
    /// Not one valid start anywhere.
    #[error("no valid start in {name}: {summary}")]
    NoValidStart {
        /// Where.
        name: String,
        /// The start search's counts.
        summary: String,
    },
}

/// One policy's averages over the episodes of one density.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Policy name.
    pub policy: String,
    /// Episodes run.
    pub episodes: usize,
    /// Share of episodes with a collision [%].
    pub collision_pct: f64,
    /// Collisions at the first tick (must be 0 with valid starts).
    pub first_tick_collisions: usize,
    /// Share of episodes that reached the goal [%].
    pub completed_pct: f64,
    /// Share of episodes that timed out [%].
    pub timeout_pct: f64,
    /// Mean replayed cars switched to IDM per episode (reactive mode).
    pub switched_cars: f64,
    /// Share of episodes with a collision the ego caused [%] (the rest were
    /// replayed cars driving into it; see [`ualfd_simulator::judge`]).
    pub ego_caused_pct: f64,
    /// Mean of the per-episode minimum distance to cars \[m\].
    pub min_distance_m: f64,
    /// Mean lateral deviation from the lane centre \[mm\].
    pub lane_dev_mm: f64,
    /// Mean |heading| relative to the road \[deg\].
    pub lane_dev_deg: f64,
    /// Mean time to the goal over episodes that reached it \[s\] (NaN if none;
    /// read it with [`Row::completed_pct`]).
    pub elapsed_s: f64,
    /// Mean number of lane changes.
    pub lane_changes: f64,
    /// Mean share of ticks in safe mode.
    pub safe_share: f64,
    /// The same by reason.
    pub safe_by_reason: SafeReasons,
    /// Commands that were not finite (must be 0).
    pub nan_commands: u64,
    /// Collisions by kind of contact.
    pub contacts: BTreeMap<Contact, usize>,
}

impl Row {
    /// The row of several training seeds' runs of one policy on the same
    /// starts, for the pictures: collisions, ego-caused collisions, safe
    /// share, time to goal and completion are the seeds' medians
    /// ([`mdn_train::stats::median_range`]); everything else is the first
    /// row's. `None` if `rows` is empty.
    pub fn seeds_median(rows: &[&Row]) -> Option<Row> {
        let first = rows.first()?;
        let of = |v: fn(&Row) -> f64| median_range(&rows.iter().map(|r| v(r)).collect::<Vec<_>>()).0;
        Some(Row {
            ego_caused_pct: of(|x| x.ego_caused_pct),
            collision_pct: of(|x| x.collision_pct),
            safe_share: of(|x| x.safe_share),
            elapsed_s: of(|x| x.elapsed_s),
            completed_pct: of(|x| x.completed_pct),
            ..(*first).clone()
        })
    }
}

fn summarise(policy: String, rs: &[EpisodeResult]) -> Row {
    let n = rs.len().max(1) as f64;
    let mean = |f: &dyn Fn(&EpisodeResult) -> f64| rs.iter().map(f).sum::<f64>() / n;
    let reached: Vec<f64> = rs.iter().filter_map(|r| r.elapsed_s.map(f64::from)).collect();
    Row {
        policy,
        episodes: rs.len(),
        collision_pct: 100.0 * rs.iter().filter(|r| r.collided).count() as f64 / n,
        first_tick_collisions: rs.iter().filter(|r| r.collision_tick == Some(0)).count(),
        completed_pct: 100.0 * reached.len() as f64 / n,
        timeout_pct: 100.0 * rs.iter().filter(|r| r.timed_out).count() as f64 / n,
        switched_cars: mean(&|r| r.switched_cars as f64),
        ego_caused_pct: 100.0 * rs.iter().filter(|r| r.blame == Some(Blame::Ego)).count() as f64 / n,
        min_distance_m: mean(&|r| r.min_distance_m as f64),
        lane_dev_mm: mean(&|r| r.lane_dev_mm as f64),
        lane_dev_deg: mean(&|r| r.lane_dev_deg as f64),
        elapsed_s: if reached.is_empty() { f64::NAN } else { reached.iter().sum::<f64>() / reached.len() as f64 },
        lane_changes: mean(&|r| r.lane_changes as f64),
        safe_share: mean(&|r| r.safe_share as f64),
        safe_by_reason: rs.iter().fold(SafeReasons::default(), |a, r| a.plus(r.safe_by_reason)).scaled(1.0 / n),
        nan_commands: rs.iter().map(|r| u64::from(r.nan_commands)).sum(),
        contacts: rs.iter().filter_map(|r| r.contact).fold(BTreeMap::new(), |mut m, c| {
            *m.entry(c).or_insert(0) += 1;
            m
        }),
    }
}

/// Ticks before a collision that count as its warning period (1 s).
pub const WARNING_TICKS: usize = 10;

/// Seed of the recording bootstrap of the warning AUROCs
/// ([`EvalConfig::warning_resamples`]): one seed for every evaluation, so
/// evaluations on the same starts (e.g. of different training seeds) draw
/// the same resamples and their AUROCs can be pooled paired.
pub const WARNING_BOOTSTRAP_SEED: u64 = 0x003A_120C;

/// Does a variance rise before a collision? Over the ticks of the MDN
/// (K = 10) policy, whose gate ignores the variances: the AUROC of each
/// variance for telling the last [`WARNING_TICKS`] ticks before a collision
/// from the ticks of episodes without one (0.5 is chance). The paper's claim
/// is that the explained variance is high where the policy is about to fail.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionWarning {
    /// Collisions of the MDN (K = 10) policy.
    pub collisions: usize,
    /// Ticks in the warning periods.
    pub positive_ticks: usize,
    /// Ticks of episodes without a collision.
    pub negative_ticks: usize,
    /// AUROC of the explained, unexplained and total variance.
    pub auroc: [f64; 3],
    /// Collisions the ego caused (by the judge's default constants).
    pub ego_collisions: usize,
    /// The same AUROCs with only the ego-caused collisions' warning periods
    /// as positives (the traffic-caused collisions' episodes left out).
    pub auroc_ego: [f64; 3],
    /// [`Self::auroc`] on each of the recording-bootstrap resamples
    /// ([`EvalConfig::warning_resamples`] of them, drawn with
    /// [`WARNING_BOOTSTRAP_SEED`] over the starts' recordings; NaN in a
    /// resample without a positive or a negative tick); empty without.
    pub resampled: [Vec<f64>; 3],
    /// [`Self::auroc_ego`] on the same resamples.
    pub resampled_ego: [Vec<f64>; 3],
}

/// The label of tick `i` of an episode of `n` ticks for "a collision
/// follows within [`WARNING_TICKS`]": positive in the last
/// [`WARNING_TICKS`] ticks of an episode that ended in a collision,
/// negative in an episode without one, `None` (not used) earlier in a
/// collided episode.
pub fn warning_label(collided: bool, i: usize, n: usize) -> Option<bool> {
    match collided {
        true if i + WARNING_TICKS >= n => Some(true),
        true => None,
        false => Some(false),
    }
}

/// The warning AUROCs of the episodes `rs`, whose starts' recordings are
/// `clusters` (one per episode, `0..`, [`recording_clusters`]), on the
/// recordings' `resamples` ([`cluster_resamples`]) too.
fn collision_warning(rs: &[EpisodeResult], clusters: &[u32], resamples: &[Vec<u32>]) -> CollisionWarning {
    let all = warning_scores(rs.iter().zip(clusters));
    let ego = warning_scores(rs.iter().zip(clusters).filter(|(r, _)| !r.collided || r.blame == Some(Blame::Ego)));
    CollisionWarning {
        collisions: rs.iter().filter(|r| r.collided).count(),
        positive_ticks: all.positive_ticks(),
        negative_ticks: all.positive.len() - all.positive_ticks(),
        auroc: all.scores.each_ref().map(|s| auroc(s, &all.positive)),
        ego_collisions: rs.iter().filter(|r| r.blame == Some(Blame::Ego)).count(),
        auroc_ego: ego.scores.each_ref().map(|s| auroc(s, &ego.positive)),
        resampled: all.resampled(resamples),
        resampled_ego: ego.resampled(resamples),
    }
}

/// The labelled ticks of some episodes ([`warning_label`]): the three
/// variances' scores, the labels and each tick's recording.
struct WarningTicks {
    scores: [Vec<f64>; 3],
    positive: Vec<bool>,
    cluster: Vec<u32>,
}

impl WarningTicks {
    fn positive_ticks(&self) -> usize {
        self.positive.iter().filter(|&&p| p).count()
    }

    /// Each variance's AUROC on each of `resamples` (its ticks weighted by
    /// their recording's count); empty without resamples.
    fn resampled(&self, resamples: &[Vec<u32>]) -> [Vec<f64>; 3] {
        self.scores.each_ref().map(|s| match resamples {
            [] => Vec::new(),
            _ => {
                let ranked = RankedScores::new(s, &self.positive, &self.cluster);
                resamples.iter().map(|w| ranked.auroc(Some(w))).collect()
            }
        })
    }
}

/// The ticks [`warning_label`] labels, of episodes paired with their
/// recording's cluster.
fn warning_scores<'a>(rs: impl Iterator<Item = (&'a EpisodeResult, &'a u32)>) -> WarningTicks {
    let mut t = WarningTicks { scores: Default::default(), positive: Vec::new(), cluster: Vec::new() };
    for (r, &c) in rs {
        let n = r.steps.len();
        for (i, step) in r.steps.iter().enumerate() {
            let Some(v) = step.telemetry.variances else { continue };
            let Some(label) = warning_label(r.collided, i, n) else { continue };
            t.positive.push(label);
            t.cluster.push(c);
            for (s, v) in t.scores.iter_mut().zip(v) {
                s.push(f64::from(v));
            }
        }
    }
    t
}

/// Numbers each start's recording `0..` in order of first appearance.
pub fn recording_clusters(keys: &[StartKey]) -> Vec<u32> {
    let mut seen: Vec<u64> = Vec::new();
    keys.iter()
        .map(|k| {
            let i = seen.iter().position(|&r| r == k.recording).unwrap_or_else(|| {
                seen.push(k.recording);
                seen.len() - 1
            });
            i as u32
        })
        .collect()
}

/// Where an episode started: the recording (the generator's seed, or the
/// NGSIM file's index), the replaced vehicle and the start frame. Episodes
/// of one recording share its traffic: the statistics resample recordings.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct StartKey {
    /// The recording.
    pub recording: u64,
    /// The replaced vehicle.
    pub vehicle: u32,
    /// The start frame.
    pub frame: u32,
}

/// What the statistics need of one episode.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// The collision's kind under the judge's default constants, if any.
    pub contact: Option<Contact>,
    /// The kind under every variant of the judge's sensitivity grid (empty
    /// without a collision).
    pub contact_by_variant: Vec<Contact>,
    /// Time to the goal \[s\], if reached.
    pub elapsed_s: Option<f32>,
    /// Time the episode ended \[s\]: the goal, the collision or the limit.
    pub end_s: f32,
    /// Share of ticks in safe mode.
    pub safe_share: f32,
}

impl Outcome {
    /// The outcome of `r`.
    pub fn of(r: &EpisodeResult) -> Outcome {
        Outcome {
            contact: r.contact,
            contact_by_variant: r.contact_by_variant.clone(),
            elapsed_s: r.elapsed_s,
            end_s: r.ticks as f32 * ualfd_controller::TICK_S,
            safe_share: r.safe_share,
        }
    }

    /// Whether it ended in a collision.
    pub fn collided(&self) -> bool {
        self.contact.is_some()
    }

    /// Whether the ego caused its collision (default constants).
    pub fn ego_caused(&self) -> bool {
        self.contact.is_some_and(|c| c.blame() == Blame::Ego)
    }
}

/// Results of one density: a row per policy, and one episode of every
/// policy kept whole for the figures.
pub struct DensityResult {
    /// Share of vehicles kept.
    pub density: f64,
    /// One row per policy.
    pub rows: Vec<Row>,
    /// How well the variances warn of the MDN (K = 10) policy's collisions
    /// (if it is among the policies).
    pub warning: Option<CollisionWarning>,
    /// The first episode of every policy, every tick.
    pub sample: Vec<EpisodeResult>,
    /// Every episode, `[policy][episode]`, with every tick, if
    /// [`EvalConfig::keep_steps`]; else empty.
    pub episodes: Vec<Vec<EpisodeResult>>,
    /// Every episode's outcome, `[policy][episode]`, in the order of
    /// [`Evaluation::keys`].
    pub outcomes: Vec<Vec<Outcome>>,
}

/// The scene of the episode the report draws (full density): the first in
/// which UALfD drove in both modes ([`pick_sample`]).
pub struct SampleScene {
    /// Its recording.
    pub rec: Recording,
    /// Its start.
    pub start: Start,
}

/// A whole evaluation.
pub struct Evaluation {
    /// Per density.
    pub densities: Vec<DensityResult>,
    /// What the start search found (over all recordings searched).
    pub starts: StartReport,
    /// Time limit of every episode \[s\].
    pub limit_s: f32,
    /// Statistics of the traffic: of the first recording (built-in
    /// traffic, whose space-mean speed sets the time limit) or of all files
    /// pooled (NGSIM: the mean over the files).
    pub traffic_stats: TrafficStats,
    /// Non-reactive or reactive replay.
    pub reactive: bool,
    /// The traffic's name (preset or files).
    pub traffic: String,
    /// The first episode's scene.
    pub sample: Option<SampleScene>,
    /// Where each episode started, in episode order.
    pub keys: Vec<StartKey>,
}

/// Settings of an evaluation.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalConfig {
    /// Episodes per density (≥ 1).
    pub episodes: usize,
    /// Shares of vehicles kept, each in (0, 1].
    pub densities: Vec<f64>,
    /// Seed of the traffic and the thinning.
    pub seed: u64,
    /// Reactive replay ([`ualfd_simulator::reactive`]).
    pub reactive: bool,
    /// The policies, in table order ([`STANDARD`] for the paper's six).
    pub policies: Vec<Policy>,
    /// Keep every episode's ticks ([`DensityResult::episodes`]).
    pub keep_steps: bool,
    /// Recording-bootstrap resamples of the warning AUROCs
    /// ([`CollisionWarning::resampled`]); 0 for none.
    pub warning_resamples: usize,
}

impl EvalConfig {
    /// The paper's six policies on `episodes` episodes at 100 % and 80 %
    /// density, non-reactive, with traffic seed `seed`.
    pub fn paper(episodes: usize, seed: u64) -> EvalConfig {
        EvalConfig {
            episodes,
            densities: vec![1.0, 0.8],
            seed,
            reactive: false,
            policies: STANDARD.to_vec(),
            keep_steps: false,
            warning_resamples: 0,
        }
    }
}

/// One start's episodes: `[density][policy]`.
type StartResults = Vec<Vec<EpisodeResult>>;

/// Runs every policy from every start at each density. Keeps the steps only
/// where they are used: the MDN (K = 10) policy (warning AUROC), the first
/// start (figures, `keep_first`), and everywhere if `cfg.keep_steps`.
#[allow(clippy::too_many_arguments)]
fn run_starts<const IN: usize, const D: usize>(
    models: &Models<IN, D>,
    cfg: &EvalConfig,
    by_density: &[Recording],
    starts: &[Start],
    limit_s: f32,
    keep_first: bool,
    bar: &indicatif::ProgressBar,
) -> Vec<StartResults> {
    let (policies, reactive) = (&cfg.policies, cfg.reactive);
    starts
        .iter()
        .enumerate()
        .map(|(i, &start)| {
            let per_density = by_density
                .iter()
                .map(|rec| {
                    let scene = Scene { rec, start, limit_s, reactive, keep_traffic: false };
                    policies
                        .iter()
                        .map(|&p| {
                            let mut r = run(&scene, &mut *models.firmware_for(p));
                            if p != Policy::Mdn10 && !(keep_first && i == 0) && !cfg.keep_steps {
                                r.steps = Vec::new();
                            }
                            r
                        })
                        .collect()
                })
                .collect();
            bar.inc(1);
            per_density
        })
        .collect()
}

/// The index of the first start at which UALfD spent 10–90 % of the ticks
/// of the first density in safe mode (a picture of both modes), else 0.
pub fn pick_sample(results: &[StartResults]) -> usize {
    results
        .iter()
        .position(|r| r.first().and_then(|d| d.first()).is_some_and(|u| (0.1..=0.9).contains(&u.safe_share)))
        .unwrap_or(0)
}

/// The recording at each density: thinned with `seed` below 1.
fn at_densities(rec: &Recording, densities: &[f64], seed: u64) -> Vec<Recording> {
    densities.iter().map(|&d| if d < 1.0 { thin(rec, d, seed) } else { rec.clone() }).collect()
}

/// Runs every policy on `cfg.episodes` episodes at each density, the same
/// starts for every policy and density; `bar` advances once per start.
///
/// # Errors
/// [`EvalError`]: no episodes, a bad density, no recording, a recording too
/// short for the time limit, or no valid start at all.
pub fn evaluate<const IN: usize, const D: usize>(
    models: &Models<IN, D>,
    traffic: &Traffic<'_>,
    cfg: &EvalConfig,
    bar: &indicatif::ProgressBar,
) -> Result<Evaluation, EvalError> {
    if cfg.episodes == 0 {
        return Err(EvalError::NoEpisodes);
    }
    if let Some(&d) = cfg.densities.iter().find(|&&d| !(d > 0.0 && d <= 1.0)) {
        return Err(EvalError::BadDensity(d));
    }
    if cfg.policies.is_empty() || cfg.densities.is_empty() {
        return Err(EvalError::NothingToRun);
    }
    if let Some(p) =
        cfg.policies.iter().find(|p| matches!(p, Policy::Ensemble(_))).filter(|_| models.ensemble.is_none())
    {
        return Err(EvalError::NoEnsemble(p.name()));
    }
    if let Some(p) = cfg.policies.iter().find(|p| matches!(p, Policy::Novelty(..))).filter(|_| models.novelty.is_none())
    {
        return Err(EvalError::NoNovelty(p.name()));
    }
    if let Some(p) =
        cfg.policies.iter().find(|p| matches!(p, Policy::McDropout(_))).filter(|_| models.mc_dropout.is_none())
    {
        return Err(EvalError::NoMcDropout(p.name()));
    }
    let (results, starts, limit_s, speed, name, sample, keys) = match traffic {
        Traffic::Generated { name, cfg: tc } => {
            let pilot = generate(&TrafficConfig { seed: cfg.seed, ..*tc });
            let speed = measure(&pilot);
            let limit_s = time_limit_s(speed.space_mean_speed_m_s);
            let ticks = limit_ticks(limit_s);
            if (tc.frames as usize) <= ticks as usize {
                let frames = tc.frames as usize;
                return Err(EvalError::TooShort { name: name.clone(), frames, limit_s, ticks });
            }
            let (results, report, sample, keys) = run_generated(models, tc, cfg, limit_s, bar);
            (results, report, limit_s, speed, name.clone(), sample, keys)
        }
        Traffic::Recorded(recs) => {
            if recs.is_empty() {
                return Err(EvalError::NoRecordings);
            }
            let (results, report, limit_s, speed, sample, keys) = run_recorded(models, recs, cfg, bar)?;
            let names: Vec<&str> = recs.iter().map(|r| r.name.as_str()).collect();
            (results, report, limit_s, speed, names.join(", "), sample, keys)
        }
    };
    if results.is_empty() {
        return Err(EvalError::NoValidStart { name, summary: starts.summary() });
    }
    let clusters = recording_clusters(&keys);
    let recordings = clusters.iter().max().map_or(0, |&m| m as usize + 1);
    let resamples = cluster_resamples(recordings, cfg.warning_resamples, WARNING_BOOTSTRAP_SEED);
    let densities = cfg
        .densities
        .iter()
        .enumerate()
        .map(|(di, &density)| DensityResult {
            density,
            rows: cfg
                .policies
                .iter()
                .enumerate()
                .map(|(p, policy)| {
                    summarise(policy.name(), &results.iter().map(|r| r[di][p].clone()).collect::<Vec<_>>())
                })
                .collect(),
            warning: cfg.policies.iter().position(|&p| p == Policy::Mdn10).map(|m| {
                let eps: Vec<EpisodeResult> = results.iter().map(|r| r[di][m].clone()).collect();
                collision_warning(&eps, &clusters, &resamples)
            }),
            sample: results.first().map(|r| r[di].clone()).unwrap_or_default(),
            outcomes: (0..cfg.policies.len())
                .map(|p| results.iter().map(|r| Outcome::of(&r[di][p])).collect())
                .collect(),
            episodes: match cfg.keep_steps {
                true => (0..cfg.policies.len()).map(|p| results.iter().map(|r| r[di][p].clone()).collect()).collect(),
                false => Vec::new(),
            },
        })
        .collect();
    Ok(Evaluation {
        densities,
        starts,
        limit_s,
        traffic_stats: speed,
        reactive: cfg.reactive,
        traffic: name,
        sample,
        keys,
    })
}

/// Built-in traffic: batches of recordings in parallel until the episodes
/// are supplied or [`MAX_RECORDING_FACTOR`] times the planned recordings are
/// used.
fn run_generated<const IN: usize, const D: usize>(
    models: &Models<IN, D>,
    tc: &TrafficConfig,
    cfg: &EvalConfig,
    limit_s: f32,
    bar: &indicatif::ProgressBar,
) -> (Vec<StartResults>, StartReport, Option<SampleScene>, Vec<StartKey>) {
    let ticks = limit_ticks(limit_s);
    let planned = cfg.episodes.div_ceil(STARTS_PER_RECORDING);
    let mut report = StartReport { requested: cfg.episodes, ..StartReport::default() };
    let mut results: Vec<StartResults> = Vec::new();
    let mut keys: Vec<(u64, u32, u32)> = Vec::new();
    let mut sample = None;
    let mut next = 0usize;
    while results.len() < cfg.episodes && next < planned * MAX_RECORDING_FACTOR {
        let missing = cfg.episodes - results.len();
        let groups = missing.div_ceil(STARTS_PER_RECORDING).min(planned * MAX_RECORDING_FACTOR - next);
        type Group = (StartReport, Vec<StartResults>, Vec<(u64, u32, u32)>, Option<SampleScene>);
        let batch: Vec<Group> = (next..next + groups)
            .into_par_iter()
            .map(|g| {
                let quota = STARTS_PER_RECORDING.min(missing - (g - next) * STARTS_PER_RECORDING);
                let seed = cfg.seed.wrapping_add(g as u64);
                let rec = generate(&TrafficConfig { seed, ..*tc });
                let (valid, mut rep) = valid_starts(&rec, ticks, quota);
                let chosen = spread(&valid, quota);
                rep.used = chosen.len();
                let by_density = at_densities(&rec, &cfg.densities, seed);
                let res = run_starts(models, cfg, &by_density, &chosen, limit_s, g == 0, bar);
                let keys = chosen.iter().map(|s| (seed, s.vehicle, s.frame)).collect();
                let sample =
                    (g == 0).then(|| chosen.get(pick_sample(&res)).map(|&start| SampleScene { rec, start })).flatten();
                (rep, res, keys, sample)
            })
            .collect();
        next += groups;
        for (rep, res, k, s) in batch {
            report.merge(&rep);
            results.extend(res);
            keys.extend(k);
            sample = sample.or(s);
        }
    }
    results.truncate(cfg.episodes);
    keys.truncate(cfg.episodes);
    report.used = results.len();
    let keys: Vec<StartKey> =
        keys.into_iter().map(|(recording, vehicle, frame)| StartKey { recording, vehicle, frame }).collect();
    // Distinct (recording seed, replaced vehicle, start frame), counted.
    let mut distinct = keys.clone();
    distinct.sort_unstable();
    distinct.dedup();
    report.distinct = distinct.len();
    (results, report, sample, keys)
}

type RecordedRun = (Vec<StartResults>, StartReport, f32, TrafficStats, Option<SampleScene>, Vec<StartKey>);

/// The mean of several recordings' statistics (counts summed).
fn mean_stats(all: &[TrafficStats]) -> TrafficStats {
    let n = all.len() as f64;
    let mean = |f: fn(&TrafficStats) -> f64| all.iter().map(f).sum::<f64>() / n;
    TrafficStats {
        vehicles_per_km_lane: mean(|s| s.vehicles_per_km_lane),
        space_mean_speed_m_s: mean(|s| s.space_mean_speed_m_s),
        lane_changes_per_vehicle_km: mean(|s| s.lane_changes_per_vehicle_km),
        slow_share: mean(|s| s.slow_share),
        frames: all.iter().map(|s| s.frames).sum(),
        vehicles: all.iter().map(|s| s.vehicles).sum(),
    }
}

/// NGSIM files: the valid starts of all files, spread over `cfg.episodes`.
fn run_recorded<const IN: usize, const D: usize>(
    models: &Models<IN, D>,
    recs: &[NamedRecording],
    cfg: &EvalConfig,
    bar: &indicatif::ProgressBar,
) -> Result<RecordedRun, EvalError> {
    // One time limit for all files, from their mean statistics.
    let all: Vec<TrafficStats> = recs.iter().map(|r| measure(&r.rec)).collect();
    let speed = mean_stats(&all);
    let limit_s = time_limit_s(speed.space_mean_speed_m_s);
    let ticks = limit_ticks(limit_s);
    let per_file = cfg.episodes.div_ceil(recs.len());
    let mut report = StartReport { requested: cfg.episodes, ..StartReport::default() };
    let mut pool: Vec<(usize, Start)> = Vec::new();
    for (i, r) in recs.iter().enumerate() {
        let frames = r.rec.frame_count();
        if frames <= ticks as usize {
            return Err(EvalError::TooShort { name: r.name.clone(), frames, limit_s, ticks });
        }
        let (valid, rep) = valid_starts(&r.rec, ticks, per_file);
        report.merge(&rep);
        pool.extend(valid.into_iter().map(|s| (i, s)));
    }
    let chosen = spread(&pool, cfg.episodes);
    let keys: Vec<StartKey> =
        chosen.iter().map(|(i, s)| StartKey { recording: *i as u64, vehicle: s.vehicle, frame: s.frame }).collect();
    let mut distinct = keys.clone();
    distinct.sort_unstable();
    distinct.dedup();
    report.used = chosen.len();
    report.distinct = distinct.len();
    let by_density: Vec<Vec<Recording>> = recs
        .iter()
        .enumerate()
        .map(|(i, r)| at_densities(&r.rec, &cfg.densities, cfg.seed.wrapping_add(i as u64)))
        .collect();
    let results: Vec<StartResults> = chosen
        .par_iter()
        .enumerate()
        .flat_map_iter(|(k, (i, s))| run_starts(models, cfg, &by_density[*i], &[*s], limit_s, k == 0, bar))
        .collect();
    let sample = chosen.get(pick_sample(&results)).map(|&(i, start)| SampleScene { rec: recs[i].rec.clone(), start });
    Ok((results, report, limit_s, speed, sample, keys))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ualfd_controller::{Command, Mode, Reason, Telemetry};
    use ualfd_simulator::episode::Step;
    use ualfd_simulator::world::Ego;

    /// An episode of `n` ticks whose explained variance is `v(i)` at tick `i`.
    fn episode(n: usize, collided: bool, v: impl Fn(usize) -> f32) -> EpisodeResult {
        let steps = (0..n)
            .map(|i| Step {
                frame: None,
                ego: Ego::at_start(),
                telemetry: Telemetry {
                    mode: Mode::Learned,
                    reason: Reason::Confident,
                    variances: Some([v(i), 1e-6, v(i) + 1e-6]),
                    command: Command { v_m_s: 25.0, w_deg_s: 0.0 },
                    inference_error: None,
                },
            })
            .collect();
        EpisodeResult {
            collided,
            blame: None,
            contact: None,
            contact_by_variant: Vec::new(),
            collision_tick: None,
            ticks: n,
            elapsed_s: None,
            timed_out: false,
            switched_cars: 0,
            traffic: Vec::new(),
            min_distance_m: 0.0,
            lane_dev_mm: 0.0,
            lane_dev_deg: 0.0,
            lane_changes: 0,
            safe_share: 0.0,
            safe_by_reason: SafeReasons::default(),
            nan_commands: 0,
            steps,
        }
    }

    #[test]
    fn an_outcome_keeps_the_end_time_when_the_ticks_are_dropped() {
        let mut crash = episode(37, true, |_| 0.01);
        crash.contact = Some(Contact::RearEnded);
        crash.steps.clear();
        let o = Outcome::of(&crash);
        assert!((o.end_s - 3.7).abs() < 1e-5, "{}", o.end_s);
        assert!(o.collided() && !o.ego_caused() && o.elapsed_s.is_none());
    }

    #[test]
    fn the_warning_auroc_scores_the_last_second_before_a_collision() {
        // The variance rises over the last second before the collision: a perfect warning.
        let crash = episode(50, true, |i| if i >= 40 { 0.5 } else { 0.01 });
        let calm = episode(50, false, |_| 0.01);
        let w = collision_warning(&[crash.clone(), calm.clone()], &[0, 1], &[]);
        assert_eq!((w.collisions, w.positive_ticks, w.negative_ticks), (1, WARNING_TICKS, 50));
        assert_eq!(w.auroc[0], 1.0);
        assert_eq!(w.auroc[1], 0.5, "the unexplained variance is constant: chance");
        // High variance everywhere but before the collision: worse than chance.
        let misleading = episode(50, false, |_| 0.9);
        assert_eq!(collision_warning(&[crash.clone(), misleading], &[0, 1], &[]).auroc[0], 0.0);
        // No collision at all: chance, not a division by zero.
        assert_eq!(collision_warning(std::slice::from_ref(&calm), &[0], &[]).auroc, [0.5; 3]);
        assert!(w.resampled.iter().all(Vec::is_empty), "no resamples asked for");
    }

    #[test]
    fn the_warning_auroc_is_resampled_over_recordings() {
        // Recording 0 warns perfectly, recording 1 misleads: each resample
        // weighs them by its counts, so a resample of recording 0 alone is
        // 1, of recording 1 alone (no positive tick) undefined.
        let crash = episode(50, true, |i| if i >= 40 { 0.5 } else { 0.01 });
        let calm = episode(50, false, |_| 0.01);
        let misleading = episode(50, false, |_| 0.9);
        let eps = [crash, calm, misleading];
        let resamples = vec![vec![2, 0], vec![0, 2], vec![1, 1]];
        let w = collision_warning(&eps, &[0, 0, 1], &resamples);
        assert_eq!(w.resampled[0][0], 1.0);
        assert!(w.resampled[0][1].is_nan(), "no positive tick in the resample");
        assert_eq!(w.resampled[0][2], w.auroc[0], "every recording once: the plain AUROC");
        assert_eq!(w.resampled_ego[0].len(), 3);
    }
}
