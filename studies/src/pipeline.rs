//! From nothing to the driving tables: demonstrations → training (through
//! the trainer library) → blobs → evaluation → report.

use crate::eval::{
    evaluate, DensityResult, EvalConfig, Evaluation, FamilyNet, Models, Traffic, MDN_K10, POLICIES, WARNING_TICKS,
};
use anyhow::{anyhow, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use mdn_core::blob::ModelKind;
use mdn_train::calibrate::calibrated_blob;
use mdn_train::data::Dataset;
use mdn_train::export::to_blob;
use mdn_train::model::{Arch, Head};
use mdn_train::train::{train, TrainConfig};
use nalgebra::DMatrix;
use rayon::prelude::*;
use serde_json::json;
use std::io::Write;
use std::path::Path;
use ualfd_controller::{PolicyNet, FEATURES, SPEED_FEATURES};
use ualfd_simulator::episode::{run, Scene};
use ualfd_simulator::expert::{collect, Demo, DemoStats};
use ualfd_simulator::judge::{Blame, Contact};
use ualfd_simulator::traffic::{generate, TrafficConfig};

/// Sizes of a pipeline run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PipelineConfig {
    /// Seed of everything.
    pub seed: u64,
    /// Traffic recordings for the demonstrations.
    pub demo_traffic: usize,
    /// Expert episodes per recording.
    pub demo_episodes: usize,
    /// Training epochs (early stopping on 10 % validation).
    pub epochs: usize,
    /// Hidden widths.
    pub hidden: [usize; 2],
    /// Evaluation episodes per density.
    pub eval_episodes: usize,
    /// UALfD's threshold: this percentile of ln(explained variance) on the
    /// MDN's validation rows, stored in `mdn_k10.blob`.
    pub threshold_percentile: f64,
}

impl PipelineConfig {
    /// The full run.
    pub fn full(seed: u64) -> Self {
        PipelineConfig {
            seed,
            demo_traffic: 60,
            demo_episodes: 8,
            epochs: 60,
            hidden: [256, 256],
            eval_episodes: 500,
            threshold_percentile: 99.0,
        }
    }
}

/// Feature and target column names of the demonstration CSV.
pub const DEMO_COLUMNS: [&str; 9] = ["dF_L", "dF_C", "dF_R", "dB_L", "dB_C", "dB_R", "d_dev", "cos_theta", "sin_theta"];
/// The same for the speed-aware family: its 10 features, then
/// `(cos θ, sin θ, acceleration [m/s²])`.
pub const SPEED_DEMO_COLUMNS: [&str; 13] = [
    "dF_L",
    "dF_C",
    "dF_R",
    "dB_L",
    "dB_C",
    "dB_R",
    "d_dev",
    "v_ego",
    "dv_F_C",
    "dv_B_C",
    "cos_theta",
    "sin_theta",
    "accel",
];

/// One demonstration row of either family: `IN` features, `D` targets.
pub type DemoRow<const IN: usize, const D: usize> = ([f32; IN], [f32; D]);

/// The policy family of a driving model set or of demonstration rows; it
/// follows from the input and output counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Family {
    /// The paper's: 7 features, heading only, 90 km/h.
    Paper,
    /// Ours: 10 features, heading and acceleration.
    #[value(name = "speed")]
    SpeedAware,
}

impl Family {
    /// The family of `inputs` features and `outputs` targets, if any.
    pub fn from_sizes(inputs: usize, outputs: usize) -> Option<Family> {
        match (inputs, outputs) {
            (FEATURES, 2) => Some(Family::Paper),
            (SPEED_FEATURES, 3) => Some(Family::SpeedAware),
            _ => None,
        }
    }

    /// Its demonstration columns: features, then targets.
    pub fn columns(self) -> &'static [&'static str] {
        match self {
            Family::Paper => &DEMO_COLUMNS,
            Family::SpeedAware => &SPEED_DEMO_COLUMNS,
        }
    }

    /// What the report says of it.
    pub fn description(self) -> &'static str {
        match self {
            Family::Paper => "the paper's (7 features; the policies steer at a fixed 90 km/h)",
            Family::SpeedAware => "speed-aware, our extension (10 features; the policies steer and accelerate)",
        }
    }

    /// The prefix of its blobs' notes (`driving speed-aware mdn_k10 seed 1`).
    fn note_prefix(self) -> &'static str {
        match self {
            Family::Paper => "",
            Family::SpeedAware => "speed-aware ",
        }
    }
}

/// The error for sizes of no family.
fn no_family(what: &str, inputs: usize, outputs: usize) -> anyhow::Error {
    anyhow!(
        "{what}: {inputs} inputs and {outputs} outputs is no driving policy family (the paper's has 7 and 2, the speed-aware 10 and 3)"
    )
}

/// A progress bar over `len` steps (hidden when `show` is false).
pub fn progress_bar(len: usize, prefix: &str, show: bool) -> ProgressBar {
    let bar = if show { ProgressBar::new(len as u64) } else { ProgressBar::hidden() };
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_prefix(prefix.to_string());
    bar
}

/// Demonstrations from the expert on generated traffic (a progress bar
/// over the recordings if `progress`): recordings `0..cfg.demo_traffic`.
pub fn demonstrations(cfg: &PipelineConfig, progress: bool) -> (Vec<Demo>, DemoStats) {
    demonstrations_on(cfg, 0..cfg.demo_traffic, progress)
}

/// Demonstrations on the generated recordings `recordings` of `cfg`'s seed
/// (recording `i` has traffic seed `1000·seed + 10 000 + i`), `cfg.demo_episodes`
/// expert episodes each. Recordings past `cfg.demo_traffic` are never
/// trained on: the distribution-shift study holds them out.
pub fn demonstrations_on(
    cfg: &PipelineConfig,
    recordings: std::ops::Range<usize>,
    progress: bool,
) -> (Vec<Demo>, DemoStats) {
    let demo_episodes = cfg.demo_episodes;
    gather(recordings, progress, |i| {
        let seed = cfg.seed.wrapping_mul(1000).wrapping_add(10_000 + i as u64);
        let rec = generate(&TrafficConfig { seed, frames: 1500, ..TrafficConfig::default() });
        collect(&rec, demo_episodes, seed)
    })
}

/// Runs `demonstrate` for every recording index in `recordings` in
/// parallel and concatenates the rows in recording order (the same rows on
/// any number of threads), adding up the statistics; a progress bar over
/// the recordings if `progress`.
pub fn gather<R: Send>(
    recordings: std::ops::Range<usize>,
    progress: bool,
    demonstrate: impl Fn(usize) -> (Vec<R>, DemoStats) + Sync,
) -> (Vec<R>, DemoStats) {
    let bar = progress_bar(recordings.len(), "demonstrations", progress);
    let per_recording: Vec<(Vec<R>, DemoStats)> = recordings
        .into_par_iter()
        .map(|i| {
            let out = demonstrate(i);
            bar.inc(1);
            out
        })
        .collect();
    bar.finish_and_clear();
    let mut rows = Vec::new();
    let mut stats = DemoStats { episodes: 0, discarded: 0, rows: 0, recording_rows: Vec::new() };
    for (r, s) in per_recording {
        stats.recording_rows.push(r.len());
        rows.extend(r);
        stats.episodes += s.episodes;
        stats.discarded += s.discarded;
    }
    stats.rows = rows.len();
    (rows, stats)
}

/// Writes demonstrations as the trainer's CSV.
///
/// # Errors
/// Rows of no family (before anything is written), or I/O errors.
pub fn write_demos<const IN: usize, const D: usize>(path: &Path, rows: &[DemoRow<IN, D>]) -> Result<()> {
    let family = Family::from_sizes(IN, D).ok_or_else(|| no_family(&path.display().to_string(), IN, D))?;
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?,
    );
    writeln!(f, "{}", family.columns().join(","))?;
    for (x, y) in rows {
        let v: Vec<String> = x.iter().chain(y).map(|v| format!("{v}")).collect();
        writeln!(f, "{}", v.join(","))?;
    }
    Ok(())
}

/// The demonstrations as the trainer's data set, each row in group
/// `groups[row]` (its recording, [`DemoStats::groups`]; empty: rows split
/// one by one). The columns are named by the rows' family (`x0…`, `y0…`
/// for sizes of none).
///
/// # Errors
/// Groups given, but not one per row.
pub fn dataset<const IN: usize, const D: usize>(rows: &[DemoRow<IN, D>], groups: &[u64]) -> Result<Dataset> {
    if !groups.is_empty() && groups.len() != rows.len() {
        return Err(anyhow!("{} demonstration rows but {} row groups", rows.len(), groups.len()));
    }
    let n = rows.len();
    let names: Vec<String> = match Family::from_sizes(IN, D) {
        Some(f) => f.columns().iter().map(|s| s.to_string()).collect(),
        None => (0..IN).map(|i| format!("x{i}")).chain((0..D).map(|i| format!("y{i}"))).collect(),
    };
    let (inputs, outputs) = names.split_at(IN);
    Ok(Dataset {
        input_names: inputs.to_vec(),
        output_names: outputs.to_vec(),
        x: DMatrix::from_fn(n, IN, |r, c| rows[r].0[c]),
        y: DMatrix::from_fn(n, D, |r, c| rows[r].1[c]),
        hash: 0,
        groups: groups.to_vec(),
    })
}

/// The training settings of the driving models (their validation split
/// included, which the calibration and the threshold sweep use).
pub fn train_config(cfg: &PipelineConfig, progress: bool) -> TrainConfig {
    // The heading targets are small (|sin θ| ≤ 0.26, cos θ ≈ 1): z-score them
    // so the network sees their structure; the blob de-normalises.
    TrainConfig {
        epochs: cfg.epochs,
        seed: cfg.seed,
        progress,
        patience: Some(15),
        normalise_outputs: true,
        ..TrainConfig::default()
    }
}

/// Trains the three driving models and writes their blobs to `dir`;
/// `groups` are the rows' recordings ([`DemoStats::groups`]), which the
/// validation split (early stopping, calibration) keeps whole.
///
/// # Errors
/// File errors, or groups that are not one per row.
pub fn train_models<const IN: usize, const D: usize>(
    rows: &[DemoRow<IN, D>],
    groups: &[u64],
    cfg: &PipelineConfig,
    dir: &Path,
    progress: bool,
) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    for (name, bytes) in train_blobs(rows, groups, cfg, progress)? {
        std::fs::write(dir.join(name), bytes)?;
    }
    Ok(())
}

/// Trains the three driving models of the rows' family: `(file name,
/// blob)` for MDN (K = 10) with its calibrated threshold, MDN (K = 1) and
/// RegNet, in [`KINDS`] order.
///
/// # Errors
/// Sizes of no family, groups that are not one per row ([`dataset`]), or
/// blob export errors.
pub fn train_blobs<const IN: usize, const D: usize>(
    rows: &[DemoRow<IN, D>],
    groups: &[u64],
    cfg: &PipelineConfig,
    progress: bool,
) -> Result<Vec<(String, Vec<u8>)>> {
    let data = dataset(rows, groups)?;
    let family = Family::from_sizes(IN, D).ok_or_else(|| no_family("the demonstrations", IN, D))?.note_prefix();
    let heads = [("mdn_k10", mdn_head(10, D)), ("mdn_k1", mdn_head(1, D)), ("regnet", Head::Linear { d: D })];
    // The three trainings are independent and each deterministic: in
    // parallel, one bar over them.
    let bar = progress_bar(heads.len(), "training", progress);
    let out = heads
        .into_par_iter()
        .map(|(name, head)| {
            let arch = Arch { input: IN, hidden: cfg.hidden, head };
            let t = train(arch, &data, &train_config(cfg, false));
            let note = format!("driving {family}{name} seed {}", cfg.seed);
            let bytes = match name {
                "mdn_k10" => calibrated_blob(&t, &data, &note, cfg.threshold_percentile)?.0,
                _ => to_blob(&t, &note, None)?,
            };
            bar.inc(1);
            Ok((format!("{name}.blob"), bytes))
        })
        .collect::<Result<Vec<_>>>();
    bar.finish_and_clear();
    out
}

/// The driving MDNs' head: `k` components over `d` outputs (z-scored), σ ≤ 5.
pub fn mdn_head(k: usize, d: usize) -> Head {
    Head::Mixture { k, d, sigma_max: 5.0, epsilon: None }
}

/// The model kinds each blob of the driving study may hold.
pub const KINDS: [(&str, &[ModelKind]); 3] = [
    ("mdn_k10.blob", &[ModelKind::Mdn]),
    ("mdn_k1.blob", &[ModelKind::DensityNet, ModelKind::Mdn]),
    ("regnet.blob", &[ModelKind::RegNet]),
];

/// Loads one blob of the driving study: the file must exist and load as
/// `Net<K>` (format, checksum, sizes), hold one of the model kinds `kinds`,
/// and give finite outputs on probe inputs (the blob's own input mean, an
/// open road, and a car close ahead), or the firmware would spend every tick
/// in safe mode with an inference error.
///
/// # Errors
/// Each of these, naming the file and the value found.
pub fn load_model<const IN: usize, const K: usize, const D: usize>(
    path: &Path,
    kinds: &[ModelKind],
) -> Result<Box<FamilyNet<IN, K, D>>> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    model_from_bytes(&bytes, &path.display().to_string(), kinds)
}

/// [`load_model`] from the bytes of a blob called `name` in the errors.
///
/// # Errors
/// As [`load_model`].
pub fn model_from_bytes<const IN: usize, const K: usize, const D: usize>(
    bytes: &[u8],
    name: &str,
    kinds: &[ModelKind],
) -> Result<Box<FamilyNet<IN, K, D>>> {
    let mut net = Box::new(FamilyNet::<IN, K, D>::zeroed());
    net.load_into(bytes).map_err(|e| anyhow!("{name}: {e}"))?;
    if !kinds.contains(&net.meta().kind) {
        return Err(anyhow!(
            "{name}: the blob holds a {:?} model, expected {}",
            net.meta().kind,
            kinds.iter().map(|k| format!("{k:?}")).collect::<Vec<_>>().join(" or ")
        ));
    }
    // The input mean, and with the paper's features replaced by an open road
    // and by a car close ahead (any further features at their mean).
    let with = |first: [f32; 7]| -> [f32; IN] {
        let mut x = *net.input_mean();
        x.iter_mut().zip(first).for_each(|(v, f)| *v = f);
        x
    };
    let probes = [
        *net.input_mean(),
        with([60.0, 60.0, 60.0, 60.0, 60.0, 60.0, 0.0]),
        with([60.0, 5.0, 60.0, 60.0, 30.0, 60.0, 0.2]),
    ];
    let mut scratch = <FamilyNet<IN, K, D> as PolicyNet>::scratch();
    for x in probes {
        let ok = net.infer(&x, &mut scratch).is_ok_and(|i| i.heading.iter().chain(&i.variances).all(|v| v.is_finite()));
        if !ok {
            return Err(anyhow!("{name}: the network gives no finite output for the input {x:?}"));
        }
    }
    Ok(net)
}

/// Loads and checks the three blobs written by [`train_models`] ([`load_model`]).
///
/// # Errors
/// A missing, invalid or wrong blob, named.
pub fn load_models<const IN: usize, const D: usize>(dir: &Path) -> Result<Models<IN, D>> {
    Ok(Models {
        mdn10: load_model(&dir.join(KINDS[0].0), KINDS[0].1)?,
        mdn1: load_model(&dir.join(KINDS[1].0), KINDS[1].1)?,
        regnet: load_model(&dir.join(KINDS[2].0), KINDS[2].1)?,
        ensemble: None,
        novelty: None,
        mc_dropout: None,
    })
}

/// The paper's Table 3 (100 %) and Table 4 (80 %): collision %, min
/// distance, lane dev mm, lane dev deg, elapsed s, lane changes.
pub const PAPER: [[[f64; 6]; 6]; 2] = [
    [
        [0.00, 3.67, 154.29, 2.13, 15.83, 1.62],
        [0.00, 6.48, 75.56, 0.94, 17.47, 0.09],
        [7.55, 3.43, 289.01, 3.41, 16.40, 1.67],
        [15.09, 3.34, 373.03, 3.94, 17.22, 1.38],
        [28.30, 3.49, 393.48, 4.86, 17.42, 2.05],
        [0.00, 13.59, 5.78, 0.06, 18.46, 0.00],
    ],
    [
        [0.00, 4.28, 197.03, 2.80, 15.54, 2.52],
        [1.16, 6.68, 113.38, 1.43, 18.26, 0.04],
        [3.49, 4.15, 286.07, 3.54, 15.60, 2.05],
        [25.58, 4.05, 368.23, 3.91, 16.19, 2.42],
        [41.86, 4.49, 403.08, 5.01, 17.79, 2.52],
        [1.16, 23.57, 5.54, 0.06, 20.71, 0.00],
    ],
];

/// The paper's ordering by collisions, RegNet ≥ MDN (K=1) ≥ MDN (K=10) ≥
/// UALfD, checked on the ego-caused collisions of one density: the sentence
/// for the report.
pub fn ordering(r: &DensityResult) -> String {
    let by = |name: &str| r.rows.iter().find(|x| x.policy.starts_with(name)).map_or(f64::NAN, |x| x.ego_caused_pct);
    let v = [by("RegNet"), by("MDN (K=1)"), by("MDN (K=10)"), by("UALfD (K=10)")];
    let holds = v.windows(2).all(|w| w[0] >= w[1]);
    format!(
        "Paper's ordering by ego-caused collisions, RegNet ≥ MDN (K=1) ≥ MDN (K=10) ≥ UALfD: {} ({:.1} / {:.1} / {:.1} / {:.1} %).",
        if holds { "holds" } else { "does not hold" },
        v[0],
        v[1],
        v[2],
        v[3]
    )
}

/// A heading for one evaluation: `traffic, (non-)reactive replay`.
pub fn run_title(e: &Evaluation) -> String {
    format!("{}, {} replay", e.traffic, if e.reactive { "reactive" } else { "non-reactive" })
}

/// Markdown of one evaluation: its starts and time limit, then per density
/// a table laid out like the paper's Tables 3 and 4 (theirs in brackets),
/// with the validity and completion columns, the ordering and the warning
/// AUROC.
pub fn markdown(e: &Evaluation) -> String {
    let mut s = format!("## {}\n\n", run_title(e));
    let st = &e.starts;
    s += &format!("- Starts by vehicle replacement: {}.\n", st.summary());
    if st.used < st.requested {
        s += &format!(
            "- **Warning: the traffic supplies only {} valid starts of the {} requested**; all of them ran.\n",
            st.used, st.requested
        );
    }
    s += &format!("- Traffic, measured over the study area: {}.\n", e.traffic_stats);
    s += &format!(
        "- Time limit {:.1} s: three times the {:.0} m segment at the traffic's space-mean speed of {:.2} m/s, at least {:.0} s.\n",
        e.limit_s,
        ualfd_simulator::world::GOAL_X_M - ualfd_simulator::world::START_X_M,
        e.traffic_stats.space_mean_speed_m_s,
        ualfd_simulator::episode::MIN_TIME_LIMIT_S
    );
    for (i, r) in e.densities.iter().enumerate() {
        let paper = PAPER.get(i);
        s += &format!(
            "\n### {} % density, {} episodes per policy (in brackets the paper's Table {}, measured on the real NGSIM US-101 recordings, not on this traffic)\n\n",
            (r.density * 100.0).round(),
            r.rows.first().map_or(0, |x| x.episodes),
            3 + i
        );
        s += "| policy | collisions [%] [Wilson 95 %] | caused by the ego [%] [Wilson 95 %] | completed [%] | timed out [%] | elapsed, completed [s] | min. dist. [m] | lane dev. [mm] | lane dev. [deg] | lane changes | time in safe mode | first-tick collisions | NaN commands |";
        s += if e.reactive { " IDM cars per episode |\n" } else { "\n" };
        s += "|---|---|---|---|---|---|---|---|---|---|---|---|---|";
        s += if e.reactive { "---|\n" } else { "\n" };
        for (p, row) in r.rows.iter().enumerate() {
            let pp = paper.and_then(|t| t.get(p)).copied().unwrap_or([f64::NAN; 6]);
            s += &format!(
                "| {} | {:.2} {} ({:.2}) | {:.2} {} | {:.1} | {:.1} | {:.2} ({:.2}) | {:.2} ({:.2}) | {:.1} ({:.2}) | {:.2} ({:.2}) | {:.2} ({:.2}) | {:.0} % | {} | {} |",
                row.policy,
                row.collision_pct,
                wilson_cell(row.collision_pct, row.episodes),
                pp[0],
                row.ego_caused_pct,
                wilson_cell(row.ego_caused_pct, row.episodes),
                row.completed_pct,
                row.timeout_pct,
                row.elapsed_s,
                pp[4],
                row.min_distance_m,
                pp[1],
                row.lane_dev_mm,
                pp[2],
                row.lane_dev_deg,
                pp[3],
                row.lane_changes,
                pp[5],
                row.safe_share * 100.0,
                row.first_tick_collisions,
                row.nan_commands
            );
            s += &if e.reactive { format!(" {:.1} |\n", row.switched_cars) } else { "\n".to_string() };
        }
        s += &format!("\n{}\n", ordering(r));
        s += &contacts_table(r);
        if let Some(w) = &r.warning {
            s += &format!(
                "\nWarning before a collision (MDN K=10, {} collisions): AUROC of the explained / unexplained / total \
                 variance for the last {} ticks before one ({} ticks) against the ticks of episodes without one ({}): \
                 {:.2} / {:.2} / {:.2} (0.5 = chance); with only the {} ego-caused collisions as positives: \
                 {:.2} / {:.2} / {:.2}.\n",
                w.collisions,
                WARNING_TICKS,
                w.positive_ticks,
                w.negative_ticks,
                w.auroc[0],
                w.auroc[1],
                w.auroc[2],
                w.ego_collisions,
                w.auroc_ego[0],
                w.auroc_ego[1],
                w.auroc_ego[2]
            );
        }
    }
    s
}

/// The 95 % Wilson interval \[%\] of a rate of `pct` % over `n` episodes.
pub fn wilson_pct(pct: f64, n: usize) -> [f64; 2] {
    let (lo, hi) = mdn_train::stats::wilson((pct / 100.0 * n as f64).round() as usize, n);
    [100.0 * lo, 100.0 * hi]
}

/// [`wilson_pct`] as a table cell, `[lo–hi]`.
pub fn wilson_cell(pct: f64, n: usize) -> String {
    let [lo, hi] = wilson_pct(pct, n);
    format!("[{lo:.1}–{hi:.1}]")
}

/// Collisions of each policy by kind of contact ([`Contact`]): the rule
/// that blamed them.
fn contacts_table(r: &DensityResult) -> String {
    let (ego, traffic): (Vec<Contact>, Vec<Contact>) = Contact::ALL.iter().partition(|k| k.blame() == Blame::Ego);
    let names = |ks: &[Contact], separator: &str| ks.iter().map(|k| k.label()).collect::<Vec<_>>().join(separator);
    let kinds: Vec<Contact> = ego.iter().chain(&traffic).copied().collect();
    let mut s = format!(
        "\nCollisions by kind (the judge's default constants, `ualfd_simulator::judge`; the ego's fault: {}; the traffic's: {}):\n\n| policy | {} |\n|---|{}\n",
        names(&ego, ", "),
        names(&traffic, ", "),
        names(&kinds, " | "),
        "---|".repeat(kinds.len())
    );
    for row in &r.rows {
        let cells: Vec<String> = kinds.iter().map(|k| row.contacts.get(k).copied().unwrap_or(0).to_string()).collect();
        s += &format!("| {} | {} |\n", row.policy, cells.join(" | "));
    }
    s
}

/// The report of one evaluation as JSON.
pub fn json(e: &Evaluation) -> serde_json::Value {
    let st = &e.starts;
    json!({
        "traffic": e.traffic,
        "reactive": e.reactive,
        "time_limit_s": e.limit_s,
        "traffic_stats": {
            "vehicles_per_km_lane": e.traffic_stats.vehicles_per_km_lane,
            "space_mean_speed_m_s": e.traffic_stats.space_mean_speed_m_s,
            "lane_changes_per_vehicle_km": e.traffic_stats.lane_changes_per_vehicle_km,
            "slow_share": e.traffic_stats.slow_share,
            "frames": e.traffic_stats.frames,
            "vehicles": e.traffic_stats.vehicles,
        },
        "starts": {
            "requested": st.requested, "used": st.used, "distinct": st.distinct,
            "candidates": st.candidates, "valid": st.valid, "skipped": st.skipped_total(),
            "skipped_by_reason": st.skipped.iter().map(|(k, v)| (k.name().to_string(), json!(v))).collect::<serde_json::Map<_, _>>(),
            "lanes": st.lanes, "recordings": st.recordings,
        },
        "densities": e.densities.iter().map(|r| json!({
            "density": r.density,
            "rows": r.rows.iter().map(|x| json!({
                "policy": x.policy, "episodes": x.episodes, "collision_pct": x.collision_pct,
                "collision_ci95_pct": wilson_pct(x.collision_pct, x.episodes),
                "ego_caused_ci95_pct": wilson_pct(x.ego_caused_pct, x.episodes),
                "ego_caused_collision_pct": x.ego_caused_pct,
                "first_tick_collisions": x.first_tick_collisions,
                "completed_pct": x.completed_pct, "timeout_pct": x.timeout_pct,
                "min_distance_m": x.min_distance_m, "lane_dev_mm": x.lane_dev_mm, "lane_dev_deg": x.lane_dev_deg,
                "elapsed_s": if x.elapsed_s.is_finite() { json!(x.elapsed_s) } else { json!(null) },
                "lane_changes": x.lane_changes, "safe_share": x.safe_share, "nan_commands": x.nan_commands,
                "switched_cars": x.switched_cars,
                "collisions_by_kind": x.contacts.iter().map(|(k, v)| (format!("{k:?}"), json!(v))).collect::<serde_json::Map<_, _>>(),
            })).collect::<Vec<_>>(),
            "ordering": ordering(r),
            "collision_warning": r.warning.as_ref().map(|w| json!({
                "policy": POLICIES[MDN_K10], "collisions": w.collisions,
                "warning_ticks": WARNING_TICKS, "positive_ticks": w.positive_ticks,
                "negative_ticks": w.negative_ticks,
                "auroc_explained": w.auroc[0], "auroc_unexplained": w.auroc[1],
                "auroc_total": w.auroc[2],
                "ego_collisions": w.ego_collisions,
                "auroc_ego_explained": w.auroc_ego[0], "auroc_ego_unexplained": w.auroc_ego[1],
                "auroc_ego_total": w.auroc_ego[2],
            })),
        })).collect::<Vec<_>>(),
    })
}

/// One evaluation the report holds: the traffic and the replay mode.
pub struct Run<'a> {
    /// Where the traffic comes from.
    pub traffic: Traffic<'a>,
    /// Reactive replay.
    pub reactive: bool,
}

/// `name` as a file-name part: ASCII letters, digits and `-` kept, anything
/// else `_`, at most 40 characters.
pub fn file_part(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).take(40).collect()
}

/// A file name part for a run: the traffic's name, `-reactive` if so.
pub fn slug(e: &Evaluation) -> String {
    let base = file_part(&e.traffic);
    if e.reactive {
        format!("{base}-reactive")
    } else {
        base
    }
}

/// Evaluates `models` on every run (`cfg` with the run's replay mode), a
/// progress bar per run if `progress`.
///
/// # Errors
/// The first run's [`crate::eval::EvalError`].
pub fn evaluate_runs<const IN: usize, const D: usize>(
    models: &Models<IN, D>,
    runs: &[Run<'_>],
    cfg: &EvalConfig,
    progress: bool,
) -> Result<Vec<Evaluation>> {
    runs.iter()
        .map(|run| {
            let bar = progress_bar(cfg.episodes, "episodes", progress);
            let e = evaluate(models, &run.traffic, &EvalConfig { reactive: run.reactive, ..cfg.clone() }, &bar);
            bar.finish_and_clear();
            Ok(e?)
        })
        .collect()
}

/// Evaluates the models in `models_dir` on every run and writes `report.md`,
/// `report.json` and the figures to `out`; returns the markdown. Shows a
/// progress bar over the episodes if `progress`.
///
/// Nothing is written unless everything succeeds: the models are loaded and
/// checked and every evaluation runs before any output; the files are
/// written to a staging folder beside `out` and moved into `out` at the end.
///
/// # Errors
/// Model, evaluation, file or plotting errors.
pub fn evaluate_and_report(
    models_dir: &Path,
    out: &Path,
    runs: &[Run<'_>],
    cfg: &EvalConfig,
    progress: bool,
) -> Result<String> {
    match family_of(models_dir)? {
        Family::Paper => report_family(&load_models::<7, 2>(models_dir)?, out, runs, cfg, progress),
        Family::SpeedAware => report_family(&load_models::<10, 3>(models_dir)?, out, runs, cfg, progress),
    }
}

/// The family of the models in `dir`, from the input and output counts in
/// the header of its `mdn_k10.blob`.
///
/// # Errors
/// A missing or unreadable blob, or counts of no family (named).
pub fn family_of(dir: &Path) -> Result<Family> {
    let path = dir.join(KINDS[0].0);
    let bytes = std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?;
    let blob = mdn_core::blob::Blob::parse(&bytes).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let (inputs, outputs) = (blob.header().dims.input as usize, blob.header().dims.outputs as usize);
    Family::from_sizes(inputs, outputs).ok_or_else(|| no_family(&path.display().to_string(), inputs, outputs))
}

fn report_family<const IN: usize, const D: usize>(
    models: &Models<IN, D>,
    out: &Path,
    runs: &[Run<'_>],
    cfg: &EvalConfig,
    progress: bool,
) -> Result<String> {
    let evaluations = evaluate_runs(models, runs, cfg, progress)?;
    let threshold = match models.mdn10.safe_threshold() {
        Some(t) => format!("UALfD switches at ln(explained variance) > {t} (calibrated, from mdn_k10.blob)"),
        None => {
            "UALfD switches at ln(explained variance) > -2 (the paper's; the blob has no calibrated threshold)".into()
        }
    };
    let family = Family::from_sizes(IN, D).ok_or_else(|| no_family("the models", IN, D))?.description();
    let mut md = format!(
        "Policy family: {family}. {threshold}; UALfD2 at ln(unexplained variance) > -2. Seed {}.\n\n",
        cfg.seed
    );
    for e in &evaluations {
        md += &markdown(e);
        md += "\n";
    }
    write_staged(out, |dir| write_report(dir, &md, &evaluations, models))?;
    Ok(md)
}

/// Writes a report into `out` all or nothing: `write` fills a staging
/// folder beside `out` and returns the names of the files it wrote, which
/// are then moved into `out` (created); the staging folder is removed
/// either way.
///
/// # Errors
/// `write`'s error, or a file that cannot be moved.
pub fn write_staged(out: &Path, write: impl FnOnce(&Path) -> Result<Vec<String>>) -> Result<()> {
    let staging = out.with_file_name(format!(
        ".{}.partial-{}",
        out.file_name().map_or("out".into(), |n| n.to_string_lossy().into_owned()),
        std::process::id()
    ));
    let moved = std::fs::create_dir_all(&staging)
        .with_context(|| format!("cannot create {}", staging.display()))
        .and_then(|()| write(&staging))
        .and_then(|files| {
            std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
            for f in files {
                std::fs::rename(staging.join(&f), out.join(&f))
                    .with_context(|| format!("cannot move {f} into {}", out.display()))?;
            }
            Ok(())
        });
    std::fs::remove_dir_all(&staging).ok();
    moved
}

/// Writes the report files into `dir` (created); returns their names.
fn write_report<const IN: usize, const D: usize>(
    dir: &Path,
    md: &str,
    evaluations: &[Evaluation],
    models: &Models<IN, D>,
) -> Result<Vec<String>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut files = vec!["report.md".to_string(), "report.json".to_string()];
    std::fs::write(dir.join("report.md"), format!("# Driving evaluation\n\n{md}"))?;
    let all = serde_json::Value::Array(evaluations.iter().map(json).collect());
    std::fs::write(dir.join("report.json"), serde_json::to_string_pretty(&all)?)?;
    for (i, e) in evaluations.iter().enumerate() {
        let Some(r) = e.densities.first() else { continue };
        let name = format!("trajectories_{}.png", slug(e));
        crate::plot::trajectories(&dir.join(&name), &r.sample, &POLICIES)?;
        files.push(name);
        if let Some(sample) = &e.sample {
            // UALfD's first episode again, with the traffic kept, for the pictures.
            let scene = Scene {
                rec: &sample.rec,
                start: sample.start,
                limit_s: e.limit_s,
                reactive: e.reactive,
                keep_traffic: true,
            };
            let ep = run(&scene, &mut *models.firmware(0));
            let title = format!(
                "{}: {}, vehicle {} replaced at frame {}",
                POLICIES[0],
                run_title(e),
                sample.start.vehicle,
                sample.start.frame
            );
            let name = format!("snapshots_{}.png", slug(e));
            crate::plot::episode_snapshots(&dir.join(&name), &ep.steps, &ep.traffic, &title)?;
            files.push(name);
            if i == 0 {
                crate::plot::episode_gif(&dir.join("episode.gif"), &ep.steps, &ep.traffic, &title)?;
                files.push("episode.gif".into());
            }
        }
        if i == 0 {
            let ln_threshold = models.mdn10.safe_threshold().unwrap_or(-2.0);
            if let Some(first) = r.sample.first() {
                crate::plot::variance_along_road(&dir.join("variance_along_road.png"), first, ln_threshold)?;
                files.push("variance_along_road.png".into());
            }
        }
    }
    Ok(files)
}
