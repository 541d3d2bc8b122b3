//! The distribution-shift study over several training seeds on one set of
//! starts ([`run_seeds`], `driving-study shift --training-seeds`).
//!
//! Every seed trains its own models ([`study`]) and drives the same starts
//! of every regime (one traffic seed). A figure is then reported as its
//! mean over the seeds with a 95 % interval, and as the seeds' median
//! \[range\]. The interval is a cluster bootstrap over the regime's
//! recordings: [`SHIFT_BOOTSTRAP_REPS`] resamples, the same for every seed,
//! signal and policy (`RegimeResult::resamples`), so the mean over the
//! seeds, and every difference between two signals or between a gate and
//! the gap gates, is resampled paired. It holds the training seeds fixed
//! and resamples the traffic; the range shows what the seeds add.

use crate::eval::Row;
use crate::pipeline::{file_part, write_staged};
pub use crate::shift::GATED;
use crate::shift::{
    cost, f, markdown, plot_regime, study, to_json, Label, Regime, ShiftConfig, Signal, Study, SHIFT_BOOTSTRAP_REPS,
    SIGNALS,
};
use anyhow::{anyhow, Result};
use mdn_train::stats::{median_range, percentile_interval};
use serde_json::json;
use std::path::Path;

/// One figure over the training seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct Pooled {
    /// Each seed's value (NaN where undefined, e.g. no positive tick).
    pub per_seed: Vec<f64>,
    /// Seeds with a defined value.
    pub seeds: usize,
    /// Their mean.
    pub mean: f64,
    /// The 95 % percentile interval of that mean over the resamples.
    pub interval: (f64, f64),
    /// Resamples in which the mean is defined (for every seed used).
    pub resamples: usize,
    /// The seeds' median, minimum and maximum.
    pub median_range: (f64, f64, f64),
}

impl Pooled {
    /// Pools the seeds' `points` and their `replicates` (one vector of
    /// resampled values per seed, resamples in the same order): the mean over
    /// the seeds with a defined point, and its interval from the resamples'
    /// means over the same seeds.
    pub fn new(points: &[f64], replicates: &[Vec<f64>]) -> Pooled {
        let used: Vec<usize> = (0..points.len()).filter(|&s| points[s].is_finite()).collect();
        let mean_of = |v: &dyn Fn(usize) -> f64| used.iter().map(|&s| v(s)).sum::<f64>() / used.len() as f64;
        let reps = replicates.iter().map(Vec::len).min().unwrap_or(0);
        let means: Vec<f64> = (0..reps)
            .map(|b| mean_of(&|s| replicates.get(s).and_then(|r| r.get(b)).copied().unwrap_or(f64::NAN)))
            .collect();
        Pooled {
            per_seed: points.to_vec(),
            seeds: used.len(),
            mean: if used.is_empty() { f64::NAN } else { mean_of(&|s| points[s]) },
            interval: if used.is_empty() { (f64::NAN, f64::NAN) } else { percentile_interval(&means) },
            resamples: means.iter().filter(|m| m.is_finite()).count(),
            median_range: median_range(points),
        }
    }

    /// The difference `a − b`, seed by seed and resample by resample.
    pub fn difference(a: (&[f64], &[Vec<f64>]), b: (&[f64], &[Vec<f64>])) -> Pooled {
        let points: Vec<f64> = a.0.iter().zip(b.0).map(|(x, y)| x - y).collect();
        let reps: Vec<Vec<f64>> =
            a.1.iter().zip(b.1).map(|(x, y)| x.iter().zip(y).map(|(p, q)| p - q).collect()).collect();
        Pooled::new(&points, &reps)
    }

    /// `mean [low–high] · median [min–max]` with `digits` decimals; `–` if
    /// no seed has a value.
    pub fn cell(&self, digits: usize) -> String {
        if !self.mean.is_finite() {
            return "–".into();
        }
        let (m, lo, hi) = self.median_range;
        format!(
            "{} [{}–{}] · {} [{}–{}]",
            f(self.mean, digits),
            f(self.interval.0, digits),
            f(self.interval.1, digits),
            f(m, digits),
            f(lo, digits),
            f(hi, digits)
        )
    }

    /// Seeds whose value is below zero, as `k of n`.
    pub fn seeds_below_zero(&self) -> String {
        format!("{} of {}", self.per_seed.iter().filter(|v| **v < 0.0).count(), self.seeds)
    }

    /// −1 if the interval lies below `v`, 1 if above, 0 if it holds `v` or
    /// is undefined.
    pub fn side_of(&self, v: f64) -> i8 {
        match self.interval {
            (_, hi) if hi < v => -1,
            (lo, _) if lo > v => 1,
            _ => 0,
        }
    }

    /// The interval's half width.
    pub fn half_width(&self) -> f64 {
        (self.interval.1 - self.interval.0) / 2.0
    }

    /// As JSON.
    pub fn json(&self) -> serde_json::Value {
        let num = |v: f64| if v.is_finite() { json!(v) } else { json!(null) };
        let (m, lo, hi) = self.median_range;
        json!({
            "per_seed": self.per_seed.iter().map(|&v| num(v)).collect::<Vec<_>>(),
            "seeds": self.seeds, "mean": num(self.mean),
            "interval_95": [num(self.interval.0), num(self.interval.1)],
            "resamples_defined": self.resamples, "median": num(m), "min": num(lo), "max": num(hi),
        })
    }
}

/// One regime over the seeds.
pub struct PooledRegime {
    /// Its name.
    pub name: String,
    /// Recordings (the bootstrap's clusters).
    pub recordings: usize,
    /// AUROC of each signal ([`Signal::ALL`]) for each label
    /// ([`Label::ALL`]) on MDN (K = 10)'s ticks.
    pub auroc: [[Pooled; 4]; SIGNALS],
    /// Each single-pass signal's ([`Signal::SINGLE_PASS`]) AUROC minus the
    /// ensemble's, per label.
    pub minus_ensemble: [[Pooled; 4]; Signal::SINGLE_PASS.len()],
    /// The SN feature density's AUROC minus the feature density's (the same
    /// density without spectral normalisation), per label.
    pub sn_minus_plain: [Pooled; 4],
    /// Each gated family's ([`GATED`]) equal-safe-time difference \[pp\].
    pub equal_safe: [Pooled; GATED.len()],
    /// MDN (K = 10)'s far share, per seed.
    pub far_share: Pooled,
    /// MDN (K = 10)'s collisions, per seed.
    pub collisions: Vec<usize>,
    /// MDN (K = 10)'s ego-caused collisions, per seed.
    pub ego_collisions: Vec<usize>,
}

/// The seeds' values and replicates of one signal and label in regime `r`.
fn auroc_of(all: &[Study], r: usize, k: usize, l: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
    let analyses: Vec<_> = all.iter().map(|s| s.regimes[r].mdn_analysis()).collect();
    let points = analyses.iter().map(|a| a.map_or(f64::NAN, |a| Label::ALL[l].of(&a.signals[k]))).collect();
    let reps = analyses
        .iter()
        .map(|a| a.and_then(|a| a.replicates.as_ref()).map_or_else(Vec::new, |r| r[k][l].clone()))
        .collect();
    (points, reps)
}

/// Pools regime `r` of every study.
pub fn pool_regime(all: &[Study], r: usize) -> PooledRegime {
    let g = &all[0].regimes[r];
    let auroc = std::array::from_fn(|k| {
        std::array::from_fn(|l| {
            let (p, reps) = auroc_of(all, r, k, l);
            Pooled::new(&p, &reps)
        })
    });
    // Signal `a`'s AUROC minus signal `b`'s, per label, paired.
    let minus = |a: Signal, b: Signal| -> [Pooled; 4] {
        std::array::from_fn(|l| {
            let (e, er) = auroc_of(all, r, a.index(), l);
            let (n, nr) = auroc_of(all, r, b.index(), l);
            Pooled::difference((&e, &er), (&n, &nr))
        })
    };
    let minus_ensemble = Signal::SINGLE_PASS.map(|sig| minus(sig, Signal::Ensemble));
    let sn_minus_plain = minus(Signal::SnFeatureDensity, Signal::FeatureDensity);
    let equal_safe = GATED.map(|family| {
        let points: Vec<f64> =
            all.iter().map(|s| s.regimes[r].equal_safe_difference(family, None).unwrap_or(f64::NAN)).collect();
        let reps: Vec<Vec<f64>> = all
            .iter()
            .map(|s| {
                let g = &s.regimes[r];
                g.resamples.iter().map(|w| g.equal_safe_difference(family, Some(w)).unwrap_or(f64::NAN)).collect()
            })
            .collect();
        Pooled::new(&points, &reps)
    });
    let far: Vec<f64> = all.iter().map(|s| s.regimes[r].mdn_analysis().map_or(f64::NAN, |a| a.far_share)).collect();
    PooledRegime {
        name: g.name.clone(),
        recordings: g.resamples.first().map_or(0, Vec::len),
        auroc,
        minus_ensemble,
        sn_minus_plain,
        equal_safe,
        far_share: Pooled::new(&far, &[]),
        collisions: all.iter().map(|s| s.regimes[r].mdn_analysis().map_or(0, |a| a.collisions)).collect(),
        ego_collisions: all.iter().map(|s| s.regimes[r].mdn_analysis().map_or(0, |a| a.ego_collisions)).collect(),
    }
}

/// The rows of regime `r` with every plotted figure the seeds' median.
fn median_rows(all: &[Study], r: usize) -> Vec<Row> {
    (0..all[0].regimes[r].rows.len())
        .filter_map(|p| Row::seeds_median(&all.iter().map(|s| &s.regimes[r].rows[p]).collect::<Vec<_>>()))
        .collect()
}

/// Checks that every study drove the same regimes, policies and starts as
/// the first.
fn check_same_starts(all: &[Study]) -> Result<()> {
    let first = all.first().ok_or_else(|| anyhow!("no training seed"))?;
    for s in &all[1..] {
        let same = s.regimes.len() == first.regimes.len()
            && s.regimes.iter().zip(&first.regimes).all(|(a, b)| {
                a.name == b.name && a.keys == b.keys && a.resamples == b.resamples && a.rows.len() == b.rows.len()
            });
        if !same {
            return Err(anyhow!("training seed {} drove other starts than seed {}", s.cfg.seed, first.cfg.seed));
        }
    }
    Ok(())
}

/// Runs the study for every configuration in `cfgs` (one per training
/// seed, the same traffic seed) and writes its report ([`write_seeds`]);
/// returns the markdown. `command` is the command line the report names.
///
/// # Errors
/// As [`studies`] and [`write_seeds`].
pub fn run_seeds(
    cfgs: &[ShiftConfig],
    regimes: &[Regime<'_>],
    out: &Path,
    command: &str,
    progress: bool,
) -> Result<String> {
    write_seeds(&studies(cfgs, regimes, progress)?, out, command)
}

/// The study of every configuration in `cfgs` (one per training seed).
///
/// # Errors
/// No configuration, configurations with different traffic seeds, episodes
/// or replay, a seed that drove other starts than the first, or as
/// [`study`].
pub fn studies(cfgs: &[ShiftConfig], regimes: &[Regime<'_>], progress: bool) -> Result<Vec<Study>> {
    let first = cfgs.first().ok_or_else(|| anyhow!("no training seed"))?;
    if let Some(c) = cfgs
        .iter()
        .find(|c| (c.traffic_seed, c.episodes, c.reactive) != (first.traffic_seed, first.episodes, first.reactive))
    {
        return Err(anyhow!("training seed {} evaluates other traffic than seed {}", c.seed, first.seed));
    }
    let mut all = Vec::new();
    for (i, cfg) in cfgs.iter().enumerate() {
        if progress {
            eprintln!("[training seed {}: {} of {}]", cfg.seed, i + 1, cfgs.len());
        }
        all.push(study(cfg, regimes, progress)?);
    }
    check_same_starts(&all)?;
    Ok(all)
}

/// Writes into `out`, all or nothing: `shift.md` and `shift.json` (the
/// seeds pooled, [`Pooled`]), `shift_seed<seed>.{md,json}` (each seed's own
/// report) and one `curve_<regime>.png` per regime (the seeds' medians);
/// returns the markdown.
///
/// # Errors
/// No study, studies that drove other starts, file and plotting errors.
pub fn write_seeds(all: &[Study], out: &Path, command: &str) -> Result<String> {
    check_same_starts(all)?;
    let pooled: Vec<PooledRegime> = (0..all[0].regimes.len()).map(|r| pool_regime(all, r)).collect();
    let md = pooled_markdown(all, &pooled, command);
    write_staged(out, |dir| {
        std::fs::write(dir.join("shift.md"), &md)?;
        std::fs::write(dir.join("shift.json"), serde_json::to_string_pretty(&pooled_json(all, &pooled))?)?;
        let mut files = vec!["shift.md".to_string(), "shift.json".to_string()];
        for s in all {
            let name = format!("shift_seed{}", s.cfg.seed);
            std::fs::write(dir.join(format!("{name}.md")), markdown(s, command, false))?;
            std::fs::write(dir.join(format!("{name}.json")), serde_json::to_string_pretty(&to_json(s))?)?;
            files.extend([format!("{name}.md"), format!("{name}.json")]);
        }
        for (r, g) in all[0].regimes.iter().enumerate() {
            let name = format!("curve_{}.png", file_part(&g.name));
            plot_regime(&dir.join(&name), g, &median_rows(all, r))?;
            files.push(name);
        }
        Ok(files)
    })?;
    Ok(md)
}

/// Regimes whose interval lies below (−1), around (0) and above (1) `v`,
/// as a sentence part.
fn sides(items: &[(&str, &Pooled)], v: f64, below: &str, above: &str) -> String {
    let names = |side: i8| -> Vec<&str> { items.iter().filter(|x| x.1.side_of(v) == side).map(|x| x.0).collect() };
    let list = |n: Vec<&str>| if n.is_empty() { String::new() } else { format!(" ({})", n.join(", ")) };
    let (lo, mid, hi) = (names(-1), names(0), names(1));
    format!(
        "{below} in **{} of {}**{}, {above} in {}{}, not resolved in {}{}",
        lo.len(),
        items.len(),
        list(lo.clone()),
        hi.len(),
        list(hi.clone()),
        mid.len(),
        list(mid.clone())
    )
}

/// The pooled report's markdown.
fn pooled_markdown(all: &[Study], pooled: &[PooledRegime], command: &str) -> String {
    let c = &all[0].cfg;
    let seeds: Vec<u64> = all.iter().map(|s| s.cfg.seed).collect();
    let recordings: Vec<usize> = pooled.iter().map(|p| p.recordings).collect();
    let mut md = format!(
        "# Distribution-shift study over training seeds\n\nRegenerate: `{command}`.\n\nTraining seeds {seeds:?}, each \
         with its own demonstrations, networks (MDN K=10 and K=1, RegNet, a deep ensemble of 5 MDNs, an MC-dropout \
         network, an MDN trained with spectral normalisation) and held-out thresholds; traffic seed {}: every seed \
         drives the same {} starts per regime and policy ({} replay, 100 % density). Each seed's own report: `shift_seed<seed>.md`. Method: \
         `docs/driving/method.md`, section *Distribution-shift study*.\n\n\
         **Reading a cell:** `mean [95 % interval] · median [min–max]` over the seeds. The interval is a cluster \
         bootstrap of the seeds' mean over the regime's recordings ({} to {} recordings, 5 starts each; \
         {SHIFT_BOOTSTRAP_REPS} resamples, the same for every seed, signal and policy, so differences are paired): it \
         holds the training seeds fixed and resamples the traffic; the range shows what the seeds add. AUROCs are \
         taken on MDN (K=10)'s ticks: its gate ignores every variance, so the states are the learned policy's own.\n",
        c.traffic_seed,
        c.episodes,
        if c.reactive { "reactive" } else { "non-reactive" },
        recordings.iter().min().unwrap_or(&0),
        recordings.iter().max().unwrap_or(&0),
    );
    md += &equal_safe_section(pooled);
    for (l, label) in Label::ALL.iter().enumerate() {
        md += &auroc_section(pooled, l, *label);
    }
    md += &versus_ensemble_section(pooled);
    md += &spectral_norm_section(pooled);
    md += &power_section(pooled);
    md += &regimes_section(all);
    md += &cost(all[0].host_ns);
    md
}

fn equal_safe_section(pooled: &[PooledRegime]) -> String {
    let mut md = String::from(
        "\n## At equal time in safe mode, do the uncertainty gates cause fewer collisions than the gap gates?\n\n\
         Ego-caused collisions [percentage points] of each gated policy at its held-out p99 minus those of the \
         gap-gate curve (MDN K=10 at gap gates of 0–40 m, Safe Mode at 100 %) interpolated at the same time in safe \
         mode; negative: the uncertainty gate is better. In parentheses: the seeds below zero.\n\n\
         | regime |",
    );
    for family in GATED {
        md += &format!(" {family} |");
    }
    md += &format!("\n|---|{}\n", "---|".repeat(GATED.len()));
    for p in pooled {
        md += &format!("| {} |", p.name);
        for e in &p.equal_safe {
            md += &format!(" {} ({}) |", e.cell(1), e.seeds_below_zero());
        }
        md += "\n";
    }
    md += "\n";
    for (i, family) in GATED.iter().enumerate() {
        let items: Vec<(&str, &Pooled)> = pooled.iter().map(|p| (p.name.as_str(), &p.equal_safe[i])).collect();
        md += &format!("- {family}: {}.\n", sides(&items, 0.0, "fewer", "more"));
    }
    md
}

fn auroc_section(pooled: &[PooledRegime], l: usize, label: Label) -> String {
    let mut md = format!(
        "\n## AUROC for {}\n\n| regime | {} |",
        label.name(),
        match label {
            Label::Far => "MDN (K=10)'s far ticks [%]",
            Label::Collision => "its collisions per seed",
            Label::EgoCollision => "its ego-caused collisions per seed",
            Label::Shifted => "recordings",
        }
    );
    for sig in Signal::ALL {
        md += &format!(" {} |", sig.name());
    }
    md += &format!("\n|---|---|{}\n", "---|".repeat(SIGNALS));
    for p in pooled {
        let first = match label {
            Label::Far => {
                let (m, lo, hi) = p.far_share.median_range;
                format!("{} [{}–{}]", f(100.0 * m, 1), f(100.0 * lo, 1), f(100.0 * hi, 1))
            }
            Label::Collision => format!("{:?}", p.collisions),
            Label::EgoCollision => format!("{:?}", p.ego_collisions),
            Label::Shifted => p.recordings.to_string(),
        };
        md += &format!("| {} | {first} |", p.name);
        for k in 0..Signal::ALL.len() {
            md += &format!(" {} |", p.auroc[k][l].cell(3));
        }
        md += "\n";
    }
    md += "\n";
    for (k, s) in Signal::ALL.iter().enumerate() {
        let items: Vec<(&str, &Pooled)> = pooled
            .iter()
            .filter(|p| label != Label::Shifted || p.auroc[k][l].mean.is_finite())
            .map(|p| (p.name.as_str(), &p.auroc[k][l]))
            .collect();
        md += &format!("- {}: {}.\n", s.name(), sides(&items, 0.5, "below chance", "above chance"));
    }
    md
}

fn versus_ensemble_section(pooled: &[PooledRegime]) -> String {
    let mut md = String::from(
        "\n## The single-pass signals against the deep ensemble\n\nEach single-pass signal's AUROC minus the \
         ensemble's (5 inferences per tick), paired seed by seed and resample by resample; positive: the single pass \
         is better. The goal: far and shifted at least the ensemble's in every regime.\n",
    );
    for (l, label) in Label::ALL.iter().enumerate() {
        md += &format!("\n### {}\n\n| regime |", label.name());
        for sig in Signal::SINGLE_PASS {
            md += &format!(" {} |", sig.name());
        }
        md += &format!("\n|---|{}\n", "---|".repeat(Signal::SINGLE_PASS.len()));
        for p in pooled {
            md += &format!("| {} |", p.name);
            for d in &p.minus_ensemble {
                md += &format!(" {} |", d[l].cell(3));
            }
            md += "\n";
        }
        md += "\n";
        for (i, sig) in Signal::SINGLE_PASS.iter().enumerate() {
            let items: Vec<(&str, &Pooled)> = pooled
                .iter()
                .filter(|p| p.minus_ensemble[i][l].mean.is_finite())
                .map(|p| (p.name.as_str(), &p.minus_ensemble[i][l]))
                .collect();
            md += &format!(
                "- {}: {}.\n",
                sig.name(),
                sides(&items, 0.0, "the ensemble better", "the single pass better")
            );
        }
    }
    md
}

fn spectral_norm_section(pooled: &[PooledRegime]) -> String {
    let mut md = String::from(
        "\n## Does spectral normalisation change the feature density?\n\nThe SN feature density's AUROC minus the \
         feature density's (the same density, fitted alike, on the last hidden layer of an MDN trained without \
         spectral normalisation), paired seed by seed and resample by resample, on MDN (K=10)'s ticks; positive: \
         spectral normalisation helps.\n\n| regime |",
    );
    for label in Label::ALL {
        md += &format!(" {} |", label.name());
    }
    md += &format!("\n|---|{}\n", "---|".repeat(Label::ALL.len()));
    for p in pooled {
        md += &format!("| {} |", p.name);
        for d in &p.sn_minus_plain {
            md += &format!(" {} |", d.cell(3));
        }
        md += "\n";
    }
    md += "\n";
    for (l, label) in Label::ALL.iter().enumerate() {
        let items: Vec<(&str, &Pooled)> = pooled
            .iter()
            .filter(|p| p.sn_minus_plain[l].mean.is_finite())
            .map(|p| (p.name.as_str(), &p.sn_minus_plain[l]))
            .collect();
        md += &format!("- {}: {}.\n", label.name(), sides(&items, 0.0, "without SN better", "with SN better"));
    }
    md
}

fn power_section(pooled: &[PooledRegime]) -> String {
    let median_half = |v: Vec<f64>| median_range(&v).0;
    let far = median_half(pooled.iter().flat_map(|p| p.auroc.iter().map(|a| a[0].half_width())).collect());
    let ego = median_half(pooled.iter().flat_map(|p| p.auroc.iter().map(|a| a[2].half_width())).collect());
    let safe = median_half(pooled.iter().flat_map(|p| p.equal_safe.iter().map(Pooled::half_width)).collect());
    format!(
        "\n## Power\n\nMedian half width of the 95 % intervals: {} for a far-from-data AUROC, {} for an ego-caused \
         warning AUROC, {} percentage points for an equal-safe-time difference. A difference smaller than that is not \
         resolved by this study; more starts per regime would narrow it, more seeds would not (the interval holds \
         the seeds fixed).\n",
        f(far, 3),
        f(ego, 3),
        f(safe, 1)
    )
}

fn regimes_section(all: &[Study]) -> String {
    let mut md = String::from(
        "\n## Per regime\n\nSeeds' median [range] per policy; the pictures draw the medians. A policy whose threshold \
         each seed calibrates itself is named by its percentile (each seed's threshold: `shift_seed<seed>.md`).\n",
    );
    for (r, g) in all[0].regimes.iter().enumerate() {
        let t = &g.traffic;
        md += &format!(
            "\n### {}: {}\n\n{:.1} vehicles/km/lane, space-mean speed {:.1} m/s, {:.2} lane changes per vehicle-km. \
             Starts: {}. Time limit {:.0} s.\n\n| policy | collisions [%] | ego-caused [%] | safe [%] | completed [%] |\n\
             |---|---|---|---|---|\n",
            g.name,
            g.description,
            t.vehicles_per_km_lane,
            t.space_mean_speed_m_s,
            t.lane_changes_per_vehicle_km,
            g.starts.summary(),
            g.limit_s
        );
        for p in 0..g.rows.len() {
            let cell = |v: fn(&Row) -> f64, scale: f64| {
                let (m, lo, hi) =
                    median_range(&all.iter().map(|s| scale * v(&s.regimes[r].rows[p])).collect::<Vec<_>>());
                format!("{} [{}–{}]", f(m, 1), f(lo, 1), f(hi, 1))
            };
            md += &format!(
                "| {} | {} | {} | {} | {} |\n",
                pooled_name(all.iter().map(|s| s.regimes[r].rows[p].policy.as_str()), &g.plan[p].label),
                cell(|x| x.collision_pct, 1.0),
                cell(|x| x.ego_caused_pct, 1.0),
                cell(|x| x.safe_share, 100.0),
                cell(|x| x.completed_pct, 1.0)
            );
        }
        md += &format!("\n![operating curve](curve_{}.png)\n", file_part(&g.name));
    }
    md
}

/// A policy's name over the seeds: the name if every seed gives the same,
/// else (a threshold each seed calibrates) the name before its threshold
/// and the curve point `label`: `UALfD (K=10), at p99`.
fn pooled_name<'a>(mut names: impl Iterator<Item = &'a str>, label: &str) -> String {
    let first = names.next().unwrap_or_default();
    if names.all(|n| n == first) {
        first.to_string()
    } else {
        format!("{}, at {label}", first.split(',').next().unwrap_or(first))
    }
}

/// The pooled report as JSON (every seed's own report is beside it).
fn pooled_json(all: &[Study], pooled: &[PooledRegime]) -> serde_json::Value {
    let c = &all[0].cfg;
    json!({
        "training_seeds": all.iter().map(|s| s.cfg.seed).collect::<Vec<_>>(),
        "traffic_seed": c.traffic_seed,
        "episodes": c.episodes,
        "reactive": c.reactive,
        "bootstrap_resamples": SHIFT_BOOTSTRAP_REPS,
        "regimes": pooled.iter().map(|p| json!({
            "name": p.name,
            "recordings": p.recordings,
            "mdn_far_share": p.far_share.json(),
            "mdn_collisions": p.collisions,
            "mdn_ego_collisions": p.ego_collisions,
            "auroc": Signal::ALL.iter().enumerate().map(|(k, s)| (s.key().to_string(), json!(
                Label::ALL.iter().enumerate().map(|(l, label)| (label.key().to_string(), p.auroc[k][l].json()))
                    .collect::<serde_json::Map<_, _>>()
            ))).collect::<serde_json::Map<_, _>>(),
            "minus_ensemble": Signal::SINGLE_PASS.iter().enumerate().map(|(i, s)| (s.key().to_string(), json!(
                Label::ALL.iter().enumerate().map(|(l, label)| (label.key().to_string(), p.minus_ensemble[i][l].json()))
                    .collect::<serde_json::Map<_, _>>()
            ))).collect::<serde_json::Map<_, _>>(),
            "sn_minus_plain_feature_density": Label::ALL.iter().enumerate()
                .map(|(l, label)| (label.key().to_string(), p.sn_minus_plain[l].json()))
                .collect::<serde_json::Map<_, _>>(),
            "equal_safe_time_difference_pp": GATED.iter().enumerate()
                .map(|(i, g)| (g.to_string(), p.equal_safe[i].json())).collect::<serde_json::Map<_, _>>(),
        })).collect::<Vec<_>>(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pooling_means_the_defined_seeds_and_their_paired_resamples() {
        let p = Pooled::new(&[0.6, f64::NAN, 0.8], &[vec![0.5, 0.7], vec![0.0, 0.0], vec![0.7, 0.9]]);
        assert_eq!(p.seeds, 2);
        assert!((p.mean - 0.7).abs() < 1e-12);
        assert_eq!(p.resamples, 2);
        assert!((p.interval.0 - 0.6).abs() < 1e-12 && (p.interval.1 - 0.8).abs() < 1e-12, "{:?}", p.interval);
        assert_eq!(p.side_of(0.5), 1);
        assert_eq!(p.side_of(0.7), 0);
        assert_eq!(p.side_of(0.9), -1);
        let d = Pooled::difference((&[0.6, 0.8], &[vec![0.5], vec![0.9]]), (&[0.5, 0.9], &[vec![0.5], vec![0.5]]));
        assert_eq!(d.per_seed.len(), 2);
        assert!((d.mean - 0.0).abs() < 1e-12);
        assert!((d.interval.0 - 0.2).abs() < 1e-12, "paired: the resample's mean difference, {:?}", d.interval);
        assert_eq!(d.seeds_below_zero(), "1 of 2");
        let none = Pooled::new(&[f64::NAN], &[vec![0.1]]);
        assert_eq!(
            pooled_name(["UALfD (K=10), ln V > -3.50", "UALfD (K=10), ln V > -3.61"].into_iter(), "p99"),
            "UALfD (K=10), at p99"
        );
        assert_eq!(pooled_name(["MDN (K=10), gap < 5.0 m"; 2].into_iter(), "5 m"), "MDN (K=10), gap < 5.0 m");
        assert!(none.mean.is_nan() && none.interval.0.is_nan() && none.side_of(0.0) == 0);
    }
}
