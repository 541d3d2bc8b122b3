//! The evidence-grade driving study (`driving-study study`): every policy
//! and its ablations over several training seeds on one frozen set of
//! evaluation starts, judged by the simulator's judge ([`ualfd_simulator::judge`]),
//! with intervals, paired tests and every episode's outcome on file.
//!
//! For each training seed the pipeline makes its demonstrations and trains
//! its own three networks; UALfD2's own threshold is the 99th percentile of
//! ln(unexplained variance) on that seed's validation rows. Every seed's
//! policies drive the same starts (one evaluation traffic seed), at 100 %
//! density, on every run (preset × replay). The statistics
//! ([`mdn_train::stats`]):
//! * a rate is the mean over the seeds, with a 95 % interval that is the
//!   union of the Wilson interval at one seed's episode count and a
//!   bootstrap over recordings (the starts of one generated recording share
//!   its traffic), and the seeds' median \[range\];
//! * a comparison of two policies is paired on the shared starts: the exact
//!   McNemar test per seed on the discordant starts, the paired time
//!   difference over starts both completed, and the difference of the
//!   restricted mean time to the goal (a crash censors; the horizon is the
//!   time limit), both with recording-bootstrap intervals over the seeds
//!   pooled;
//! * a warning AUROC is the mean over the seeds with a 95 % interval from a
//!   bootstrap over recordings whose resamples every seed shares (the same
//!   starts, [`crate::eval::WARNING_BOOTSTRAP_SEED`]), and the seeds'
//!   median \[range\].
//!
//! The design constants are frozen before a headline run on each family's
//! [`test_seeds`], which no development run used; [`DEV_TRAFFIC_SEED`] and
//! [`DEV_TRAINING_SEEDS`] are the development set every earlier table of
//! the project was made on.

use crate::eval::{CollisionWarning, EvalConfig, Evaluation, FamilyNet, Gated, Outcome, Policy, StartKey};
use crate::pipeline::{
    demonstrations, evaluate_runs, load_models, run_title, train_models, DemoRow, Family, PipelineConfig, Run,
};
use crate::shift_seeds::Pooled;
use crate::sweep::thresholds_on;
use anyhow::{anyhow, Context, Result};
use mdn_train::stats::{cluster_bootstrap, mcnemar_exact, median_range, restricted_mean, wilson};
use serde_json::json;
use std::io::Write;
use std::path::Path;
use ualfd_simulator::judge::{sensitivity_grid, Blame, VARIANTS};

/// The paper family's frozen test seeds: evaluation traffic and training,
/// used by no development run (frozen at `1de0c5a`).
pub const TEST_TRAFFIC_SEED: u64 = 2_026_121_801;
/// The paper family's frozen training seeds.
pub const TEST_TRAINING_SEEDS: [u64; 5] = [101, 102, 103, 104, 105];
/// The speed-aware family's frozen test seeds, drawn anew when its rear
/// floor was added: its first test run (on the paper family's seeds) showed
/// the rear-ends the floor answers, so those seeds became development data
/// for this family.
pub const SPEED_TEST_TRAFFIC_SEED: u64 = 2_026_121_901;
/// The speed-aware family's frozen training seeds.
pub const SPEED_TEST_TRAINING_SEEDS: [u64; 5] = [111, 112, 113, 114, 115];
/// The evaluation traffic seed every earlier table used (development).
pub const DEV_TRAFFIC_SEED: u64 = 1;
/// The training seeds every earlier table used (development).
pub const DEV_TRAINING_SEEDS: [u64; 5] = [1, 2, 3, 4, 5];
/// Bootstrap resamples per interval.
pub const BOOTSTRAP_REPS: usize = 2000;

/// The frozen test seeds of `family`: (evaluation traffic, training).
pub fn test_seeds(family: Family) -> (u64, [u64; 5]) {
    match family {
        Family::Paper => (TEST_TRAFFIC_SEED, TEST_TRAINING_SEEDS),
        Family::SpeedAware => (SPEED_TEST_TRAFFIC_SEED, SPEED_TEST_TRAINING_SEEDS),
    }
}

/// The study's policies, in table order, with their seed-independent labels.
pub const LABELS: [&str; 14] = [
    "UALfD",
    "UALfD2 (-2)",
    "UALfD2 (own p99)",
    "MDN (K=10)",
    "MDN (K=1)",
    "RegNet",
    "Safe Mode",
    "MDN (K=10), gap 1.5 m",
    "UALfD, gap 2.5 m",
    "UALfD, no plausibility checks",
    "UALfD2 (own p99), no plausibility checks",
    "MDN (K=10), no plausibility checks",
    "MDN (K=1), no plausibility checks",
    "RegNet, no plausibility checks",
];

/// UALfD's and Safe Mode's indices in [`LABELS`] and [`policies`].
const UALFD: usize = 0;
const SAFE_MODE: usize = 6;

/// The policies of [`LABELS`] for one seed: `ualfd2_p99` is UALfD2's own
/// calibrated threshold (ln).
pub fn policies(ualfd2_p99: f32) -> Vec<Policy> {
    vec![
        Policy::Ualfd(None),
        Policy::Ualfd2(None),
        Policy::Ualfd2(Some(ualfd2_p99)),
        Policy::Mdn10,
        Policy::Mdn1,
        Policy::RegNet,
        Policy::SafeMode,
        Policy::GapGate(1.5),
        Policy::UalfdGap(2.5),
        Policy::Unchecked(Gated::Ualfd(None)),
        Policy::Unchecked(Gated::Ualfd2(Some(ualfd2_p99))),
        Policy::Unchecked(Gated::Mdn10),
        Policy::Unchecked(Gated::Mdn1),
        Policy::Unchecked(Gated::RegNet),
    ]
}

/// The paired comparisons the study reports: (A, B), indices into [`LABELS`].
/// Each asks one question: is the variance gate safer than no gate, than
/// Safe Mode, than the same gap margin without a variance, is UALfD2
/// at its own threshold different from at the paper's, and what does each
/// gated policy's plausibility check change.
pub const COMPARISONS: [(usize, usize); 11] = [
    (UALFD, SAFE_MODE),
    (UALFD, 3),
    (UALFD, 7),
    (8, 3),
    (2, 1),
    (2, UALFD),
    (UALFD, 9),
    (2, 10),
    (3, 11),
    (4, 12),
    (5, 13),
];

/// One training seed's part of the study.
pub struct SeedRun {
    /// The training seed.
    pub seed: u64,
    /// UALfD's calibrated threshold (from the blob) and UALfD2's own p99 (ln).
    pub thresholds: (Option<f32>, f32),
    /// One evaluation per run, policies in [`LABELS`] order.
    pub evaluations: Vec<Evaluation>,
}

/// Trains `family` for every pipeline configuration in `seeds` (one per
/// training seed, [`PipelineConfig::full`] in the study; blobs in a scratch
/// folder under `work`, removed afterwards) and evaluates [`policies`] on
/// every run with `episodes` starts of traffic seed `traffic_seed` at 100 %
/// density.
///
/// # Errors
/// Training, file or evaluation errors; runs whose seeds did not drive the
/// same starts.
pub fn run(
    family: Family,
    seeds: &[PipelineConfig],
    runs: &[Run<'_>],
    episodes: usize,
    traffic_seed: u64,
    work: &Path,
    progress: bool,
) -> Result<Vec<SeedRun>> {
    let mut out: Vec<SeedRun> = Vec::new();
    for (i, pc) in seeds.iter().enumerate() {
        let seed = pc.seed;
        if progress {
            eprintln!("[seed {seed}: {} of {}] demonstrations, training, {} runs", i + 1, seeds.len(), runs.len());
        }
        let dir = work.join(format!("seed-{seed}"));
        let cfg = |p2: f32| EvalConfig {
            episodes,
            densities: vec![1.0],
            seed: traffic_seed,
            reactive: false,
            policies: policies(p2),
            keep_steps: false,
            warning_resamples: BOOTSTRAP_REPS,
        };
        let (thresholds, evaluations) = match family {
            Family::Paper => {
                let (demos, stats) = demonstrations(pc, progress);
                seed_run::<7, 2>(&demos, &stats.groups(), pc, &dir, runs, &cfg, progress)?
            }
            Family::SpeedAware => {
                let (demos, stats) = crate::speed_family::demonstrations(pc, progress);
                seed_run::<10, 3>(&demos, &stats.groups(), pc, &dir, runs, &cfg, progress)?
            }
        };
        std::fs::remove_dir_all(&dir).with_context(|| format!("cannot remove {}", dir.display()))?;
        if let Some(first) = out.first() {
            for (a, b) in first.evaluations.iter().zip(&evaluations) {
                if a.keys != b.keys {
                    return Err(anyhow!("{}: seed {seed} drove other starts than seed {}", run_title(b), first.seed));
                }
            }
        }
        out.push(SeedRun { seed, thresholds, evaluations });
    }
    Ok(out)
}

type SeedEvaluations = ((Option<f32>, f32), Vec<Evaluation>);

fn seed_run<const IN: usize, const D: usize>(
    demos: &[DemoRow<IN, D>],
    groups: &[u64],
    pc: &PipelineConfig,
    dir: &Path,
    runs: &[Run<'_>],
    cfg: &dyn Fn(f32) -> EvalConfig,
    progress: bool,
) -> Result<SeedEvaluations>
where
    FamilyNet<IN, 10, D>: ualfd_controller::PolicyNet,
{
    train_models(demos, groups, pc, dir, progress)?;
    let models = load_models::<IN, D>(dir)?;
    let p99 = thresholds_on(&*models.mdn10, demos, groups, pc)?
        .iter()
        .find(|t| t.percentile == Some(99.0))
        .map(|t| t.unexplained)
        .ok_or_else(|| anyhow!("no 99th percentile of the unexplained variance"))?;
    let evaluations = evaluate_runs(&models, runs, &cfg(p99), progress)?;
    Ok(((models.mdn10.safe_threshold(), p99), evaluations))
}

/// The outcomes of policy `p` on run `r` of every seed.
fn outcomes(all: &[SeedRun], r: usize, p: usize) -> Vec<&[Outcome]> {
    all.iter().filter_map(|s| s.evaluations.get(r)?.densities.first()?.outcomes.get(p).map(|o| &o[..])).collect()
}

/// A rate over the seeds: mean, 95 % interval (Wilson ∪ recording
/// bootstrap), and the seeds' median, min and max, all in %.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rate {
    /// Mean over the seeds [%].
    pub mean: f64,
    /// 95 % interval [%].
    pub ci: (f64, f64),
    /// The seeds' median, min and max [%].
    pub seeds: (f64, f64, f64),
}

impl Rate {
    fn cell(&self) -> String {
        let (m, lo, hi) = self.seeds;
        let seeds = if lo == hi { String::new() } else { format!(" · {m:.1} [{lo:.1}–{hi:.1}]") };
        format!("{:.1} ({:.1}–{:.1}){seeds}", self.mean, self.ci.0, self.ci.1)
    }
}

/// [`Rate`] of `event` over `per_seed` (each seed's outcomes on the starts `keys`).
fn rate(per_seed: &[&[Outcome]], keys: &[StartKey], seed: u64, event: &dyn Fn(&Outcome) -> bool) -> Rate {
    let n = keys.len();
    let per: Vec<f64> =
        per_seed.iter().map(|o| 100.0 * o.iter().filter(|x| event(x)).count() as f64 / n.max(1) as f64).collect();
    let mean = per.iter().sum::<f64>() / per.len().max(1) as f64;
    let w = wilson((mean / 100.0 * n as f64).round() as usize, n);
    let clusters: Vec<u64> = keys.iter().map(|k| k.recording).collect();
    let boot = cluster_bootstrap(&clusters, BOOTSTRAP_REPS, seed, |items| {
        let hits: usize = per_seed.iter().map(|o| items.iter().filter(|&&i| event(&o[i])).count()).sum();
        100.0 * hits as f64 / (items.len() * per_seed.len()).max(1) as f64
    });
    let ci = (boot.0.min(100.0 * w.0), boot.1.max(100.0 * w.1));
    Rate { mean, ci, seeds: median_range(&per) }
}

/// A paired comparison of policies A and B on one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Paired {
    /// Per seed: starts where only A collided, only B collided, McNemar's p.
    pub collisions: Vec<(usize, usize, f64)>,
    /// The same for collisions the ego caused.
    pub ego_caused: Vec<(usize, usize, f64)>,
    /// Mean of A's minus B's time to the goal over starts both completed
    /// (all seeds pooled) \[s\], with its recording-bootstrap interval.
    pub time_diff_s: (f64, (f64, f64)),
    /// A's minus B's restricted mean time to the goal \[s\], with its interval.
    pub rmtg_diff_s: (f64, (f64, f64)),
}

fn mcnemar(a: &[Outcome], b: &[Outcome], event: &dyn Fn(&Outcome) -> bool) -> (usize, usize, f64) {
    let only_a = a.iter().zip(b).filter(|(x, y)| event(x) && !event(y)).count();
    let only_b = a.iter().zip(b).filter(|(x, y)| !event(x) && event(y)).count();
    (only_a, only_b, mcnemar_exact(only_a, only_b))
}

/// The restricted mean time to the goal \[s\] of `items` (start indices) over
/// every seed's outcomes, up to `horizon_s`.
fn rmtg(per_seed: &[&[Outcome]], items: &[usize], horizon_s: f64) -> f64 {
    let times: Vec<(f64, bool)> = per_seed
        .iter()
        .flat_map(|o| {
            items.iter().map(move |&i| (f64::from(o[i].elapsed_s.unwrap_or(o[i].end_s)), o[i].elapsed_s.is_some()))
        })
        .collect();
    restricted_mean(&times, horizon_s)
}

fn paired(a: &[&[Outcome]], b: &[&[Outcome]], keys: &[StartKey], horizon_s: f64, seed: u64) -> Paired {
    let clusters: Vec<u64> = keys.iter().map(|k| k.recording).collect();
    let all: Vec<usize> = (0..keys.len()).collect();
    let diff = |items: &[usize]| {
        let d: Vec<f64> = a
            .iter()
            .zip(b)
            .flat_map(|(x, y)| items.iter().filter_map(move |&i| Some(f64::from(x[i].elapsed_s? - y[i].elapsed_s?))))
            .collect();
        if d.is_empty() {
            f64::NAN
        } else {
            d.iter().sum::<f64>() / d.len() as f64
        }
    };
    let rm = |items: &[usize]| rmtg(a, items, horizon_s) - rmtg(b, items, horizon_s);
    Paired {
        collisions: a.iter().zip(b).map(|(x, y)| mcnemar(x, y, &Outcome::collided)).collect(),
        ego_caused: a.iter().zip(b).map(|(x, y)| mcnemar(x, y, &Outcome::ego_caused)).collect(),
        time_diff_s: (diff(&all), cluster_bootstrap(&clusters, BOOTSTRAP_REPS, seed, diff)),
        rmtg_diff_s: (rm(&all), cluster_bootstrap(&clusters, BOOTSTRAP_REPS, seed ^ 1, rm)),
    }
}

/// How a per-seed McNemar list reads: the pooled difference in points
/// (A − B, per seed mean), and in how many seeds A had significantly
/// (p < 0.05) fewer or more events.
fn verdict(tests: &[(usize, usize, f64)], n: usize) -> String {
    let diff = tests.iter().map(|&(b, c, _)| b as f64 - c as f64).sum::<f64>() / tests.len().max(1) as f64;
    let fewer = tests.iter().filter(|t| t.2 < 0.05 && t.0 < t.1).count();
    let more = tests.iter().filter(|t| t.2 < 0.05 && t.0 > t.1).count();
    let ps: Vec<f64> = tests.iter().map(|t| t.2).collect();
    let (pm, plo, phi) = median_range(&ps);
    format!(
        "{:+.1} pts; fewer in {fewer}, more in {more} of {} seeds (p {pm:.2} [{plo:.2}–{phi:.2}])",
        100.0 * diff / n.max(1) as f64,
        tests.len()
    )
}

/// The study's markdown: per run, the rates, the paired comparisons, the
/// warning AUROCs and the judge's sensitivity.
pub fn markdown(family: Family, traffic_seed: u64, all: &[SeedRun]) -> String {
    let seeds: Vec<u64> = all.iter().map(|s| s.seed).collect();
    let mut s = format!(
        "Policy family: {}. Training seeds {seeds:?}, evaluation traffic seed {traffic_seed}, 100 % density; every \
         seed's policies drive the same starts. A rate is the mean over the seeds with its 95 % interval (Wilson at \
         one seed's count ∪ a bootstrap over recordings, {BOOTSTRAP_REPS} resamples), then `·` the seeds' median \
         [range] where they differ. Collisions are judged by the simulator's judge (`ualfd_simulator::judge`: hard braking above \
         4 m/s², a 3 s window).\n",
        family.description()
    );
    let Some(first) = all.first() else { return s };
    for (r, e) in first.evaluations.iter().enumerate() {
        let keys = &e.keys;
        let n = keys.len();
        let horizon = f64::from(e.limit_s);
        let recs = keys.iter().map(|k| k.recording).collect::<std::collections::BTreeSet<_>>().len();
        s += &format!(
            "\n## {}\n\n{n} starts from {recs} recordings per policy and seed; time limit {:.0} s.\n\n\
             | policy | collisions [%] | caused by the ego [%] | completed [%] | restricted mean time to goal [s] | in safe mode [%] |\n|---|---|---|---|---|---|\n",
            run_title(e),
            e.limit_s
        );
        for (p, label) in LABELS.iter().enumerate() {
            let o = outcomes(all, r, p);
            let rm: Vec<f64> = o.iter().map(|x| rmtg(&[x], &(0..n).collect::<Vec<_>>(), horizon)).collect();
            let safe: Vec<f64> =
                o.iter().map(|x| 100.0 * x.iter().map(|y| f64::from(y.safe_share)).sum::<f64>() / n as f64).collect();
            let (rmm, rml, rmh) = median_range(&rm);
            let (sm, _, _) = median_range(&safe);
            s += &format!(
                "| {label} | {} | {} | {} | {rmm:.2} [{rml:.2}–{rmh:.2}] | {sm:.0} |\n",
                rate(&o, keys, 1, &Outcome::collided).cell(),
                rate(&o, keys, 2, &Outcome::ego_caused).cell(),
                rate(&o, keys, 3, &|x| x.elapsed_s.is_some()).cell(),
            );
        }
        s += "\nPaired on the shared starts (A − B; McNemar exact per seed; times over the seeds pooled, 95 % recording-bootstrap interval):\n\n\
              | A vs B | collisions | caused by the ego | time to goal, both completed [s] | restricted mean time to goal [s] |\n|---|---|---|---|---|\n";
        for &(a, b) in &COMPARISONS {
            let t = paired(&outcomes(all, r, a), &outcomes(all, r, b), keys, horizon, 7 + r as u64);
            s += &format!(
                "| {} vs {} | {} | {} | {:+.2} ({:+.2}…{:+.2}) | {:+.2} ({:+.2}…{:+.2}) |\n",
                LABELS[a],
                LABELS[b],
                verdict(&t.collisions, n),
                verdict(&t.ego_caused, n),
                t.time_diff_s.0,
                t.time_diff_s.1 .0,
                t.time_diff_s.1 .1,
                t.rmtg_diff_s.0,
                t.rmtg_diff_s.1 .0,
                t.rmtg_diff_s.1 .1
            );
        }
        let [all_collisions, ego] = warning_aurocs(all, r);
        s += &format!(
            "\nWarning AUROC of MDN (K=10)'s ticks, \"a collision follows within 1 s\" (mean over the seeds \
             [95 % recording-bootstrap interval, the resamples shared by the seeds] · seeds' median [range]; 0.5 = \
             chance): all collisions: explained {}, unexplained {}; ego-caused only: explained {}, unexplained {}.\n",
            warning_cell(&all_collisions[0]),
            warning_cell(&all_collisions[1]),
            warning_cell(&ego[0]),
            warning_cell(&ego[1]),
        );
    }
    s += &sensitivity(all);
    s
}

/// The warning AUROCs of run `r` over the seeds: for all collisions and
/// for the ego-caused ones, of the explained and the unexplained variance,
/// each pooled with its paired recording-bootstrap interval
/// ([`EvalConfig::warning_resamples`]).
///
/// A seed whose MDN (K = 10) had no such collision has no AUROC (not the
/// 0.5 the evaluation's report writes for it): it is left out of the mean,
/// and a resample in which a seed used has no such collision is left out
/// of the interval ([`Pooled`]; [`warning_cell`] says how many of each).
fn warning_aurocs(all: &[SeedRun], r: usize) -> [[Pooled; 2]; 2] {
    let warn: Vec<_> = all.iter().filter_map(|x| x.evaluations.get(r)?.densities.first()?.warning.clone()).collect();
    let pool = |point: &dyn Fn(&CollisionWarning) -> f64, reps: &dyn Fn(&CollisionWarning) -> Vec<f64>| {
        Pooled::new(&warn.iter().map(point).collect::<Vec<_>>(), &warn.iter().map(reps).collect::<Vec<_>>())
    };
    let defined = |count: usize, auroc: f64| if count == 0 { f64::NAN } else { auroc };
    [
        [0, 1].map(|v| pool(&|w| defined(w.collisions, w.auroc[v]), &|w| w.resampled[v].clone())),
        [0, 1].map(|v| pool(&|w| defined(w.ego_collisions, w.auroc_ego[v]), &|w| w.resampled_ego[v].clone())),
    ]
}

/// A pooled warning AUROC as a cell: [`Pooled::cell`], then how many of the
/// seeds had a collision to warn of and how many resamples defined the
/// interval, where not all.
fn warning_cell(p: &Pooled) -> String {
    let mut notes = Vec::new();
    if p.seeds < p.per_seed.len() {
        notes.push(format!("{} of {} seeds with a collision", p.seeds, p.per_seed.len()));
    }
    if p.seeds > 0 && p.resamples < BOOTSTRAP_REPS {
        notes.push(format!("{} of {BOOTSTRAP_REPS} resamples with one", p.resamples));
    }
    match notes.is_empty() {
        true => p.cell(2),
        false => format!("{} ({})", p.cell(2), notes.join(", ")),
    }
}

/// The judge's sensitivity: ego-caused collisions [%] (mean over seeds) of
/// Safe Mode and UALfD on every run, under every variant of the grid.
fn sensitivity(all: &[SeedRun]) -> String {
    let Some(first) = all.first() else { return String::new() };
    let runs: Vec<String> = first.evaluations.iter().map(run_title).collect();
    let mut s = format!(
        "\n## The judge's sensitivity\n\nCollisions caused by the ego [%], mean over the seeds, under each hard-braking \
         threshold b and window w (the default is b = 4 m/s², w = 3 s). Safe Mode / UALfD per run.\n\n| b [m/s²], w [s] | {} |\n|---|{}\n",
        runs.join(" | "),
        "---|".repeat(runs.len())
    );
    for (v, params) in sensitivity_grid().iter().enumerate() {
        let cells: Vec<String> = (0..runs.len())
            .map(|r| {
                let pct = |p: usize| {
                    let o = outcomes(all, r, p);
                    let hits: usize = o
                        .iter()
                        .map(|x| {
                            x.iter()
                                .filter(|y| y.contact_by_variant.get(v).is_some_and(|c| c.blame() == Blame::Ego))
                                .count()
                        })
                        .sum();
                    100.0 * hits as f64 / o.iter().map(|x| x.len()).sum::<usize>().max(1) as f64
                };
                format!("{:.1} / {:.1}", pct(SAFE_MODE), pct(UALFD))
            })
            .collect();
        s += &format!("| {}, {} | {} |\n", params.hard_brake_m_s2, params.window_s, cells.join(" | "));
    }
    s
}

/// The study's summary as JSON: per run and policy the rates, per seed.
pub fn json(family: Family, traffic_seed: u64, all: &[SeedRun]) -> serde_json::Value {
    let Some(first) = all.first() else { return json!({}) };
    let runs: Vec<serde_json::Value> = first
        .evaluations
        .iter()
        .enumerate()
        .map(|(r, e)| {
            let policies: Vec<serde_json::Value> = LABELS
                .iter()
                .enumerate()
                .map(|(p, label)| {
                    let o = outcomes(all, r, p);
                    let count = |f: &dyn Fn(&Outcome) -> bool| {
                        o.iter().map(|x| x.iter().filter(|y| f(y)).count()).collect::<Vec<_>>()
                    };
                    json!({
                        "policy": label,
                        "collisions": count(&Outcome::collided),
                        "ego_caused": count(&Outcome::ego_caused),
                        "completed": count(&|y| y.elapsed_s.is_some()),
                    })
                })
                .collect();
            let [all_collisions, ego] = warning_aurocs(all, r);
            let warning = json!({
                "signal": ["explained", "unexplained"],
                "all_collisions": all_collisions.iter().map(Pooled::json).collect::<Vec<_>>(),
                "ego_caused": ego.iter().map(Pooled::json).collect::<Vec<_>>(),
            });
            json!({"run": run_title(e), "episodes": e.keys.len(), "time_limit_s": e.limit_s, "policies": policies,
                   "warning_auroc_mdn_k10": warning})
        })
        .collect();
    json!({
        "family": format!("{family:?}"),
        "traffic_seed": traffic_seed,
        "training_seeds": all.iter().map(|s| s.seed).collect::<Vec<_>>(),
        "thresholds": all.iter().map(|s| json!({"seed": s.seed, "ualfd": s.thresholds.0, "ualfd2_p99": s.thresholds.1})).collect::<Vec<_>>(),
        "judge_variants": sensitivity_grid().iter().map(|p| json!([p.hard_brake_m_s2, p.window_s])).collect::<Vec<_>>(),
        "comparisons": COMPARISONS.iter().map(|&(a, b)| json!([LABELS[a], LABELS[b]])).collect::<Vec<_>>(),
        "runs": runs,
    })
}

/// Writes every episode as one JSON line (gzip) to `w`: the seed, the run,
/// the policy, the start key, the outcome, the judge's kind and blame, the
/// times, the safe share and the blame under every judge variant (`E`/`T`,
/// grid order; empty without a collision).
///
/// # Errors
/// Write errors.
pub fn write_episodes(w: impl Write, all: &[SeedRun]) -> Result<()> {
    let mut gz = flate2::write::GzEncoder::new(w, flate2::Compression::best());
    for s in all {
        for e in &s.evaluations {
            let title = run_title(e);
            let Some(d) = e.densities.first() else { continue };
            for (p, label) in LABELS.iter().enumerate() {
                for (k, o) in e.keys.iter().zip(d.outcomes.get(p).map_or(&[][..], |x| &x[..])) {
                    let variants: String =
                        o.contact_by_variant.iter().map(|c| if c.blame() == Blame::Ego { 'E' } else { 'T' }).collect();
                    debug_assert!(variants.is_empty() || variants.len() == VARIANTS);
                    let line = json!({
                        "seed": s.seed, "run": title, "policy": label,
                        "recording": k.recording, "vehicle": k.vehicle, "frame": k.frame,
                        "outcome": if o.collided() { "collision" } else if o.elapsed_s.is_some() { "goal" } else { "timeout" },
                        "contact": o.contact.map(|c| format!("{c:?}")),
                        "blame": o.contact.map(|c| format!("{:?}", c.blame())),
                        "elapsed_s": o.elapsed_s, "end_s": o.end_s, "limit_s": e.limit_s,
                        "safe_share": (f64::from(o.safe_share) * 1e4).round() / 1e4,
                        "blame_by_variant": variants,
                    });
                    writeln!(gz, "{line}")?;
                }
            }
        }
    }
    gz.finish()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_warning_cell_says_how_many_seeds_and_resamples_it_rests_on() {
        let reps = |v: f64| vec![v; BOOTSTRAP_REPS];
        let all = Pooled::new(&[0.6, 0.7], &[reps(0.6), reps(0.7)]);
        assert_eq!(warning_cell(&all), all.cell(2), "every seed and resample: no note");
        // One seed without a collision (no AUROC), and the other's interval
        // defined in half the resamples.
        let mut half = reps(0.7);
        half[..BOOTSTRAP_REPS / 2].fill(f64::NAN);
        let some = Pooled::new(&[f64::NAN, 0.7], &[reps(f64::NAN), half]);
        let cell = warning_cell(&some);
        assert!(cell.starts_with("0.70 [0.70–0.70]"), "{cell}");
        assert!(cell.contains("1 of 2 seeds with a collision") && cell.contains("1000 of 2000 resamples"), "{cell}");
    }
}
