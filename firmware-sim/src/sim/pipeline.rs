//! From nothing to the driving tables: demonstrations → training (through
//! the trainer library) → blobs → evaluation → report.

use crate::sim::eval::{evaluate, DensityResult, Models, Net, Traffic, MDN_K10, POLICIES, WARNING_TICKS};
use crate::sim::expert::{collect, Demo, DemoStats};
use crate::sim::traffic::{generate, TrafficConfig};
use anyhow::{anyhow, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::DMatrix;
use serde_json::json;
use std::io::Write;
use std::path::Path;
use trainer::calibrate::calibrated_blob;
use trainer::data::Dataset;
use trainer::export::to_blob;
use trainer::model::{Arch, Head};
use trainer::train::{train, TrainConfig};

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
/// over the recordings if `progress`).
pub fn demonstrations(cfg: &PipelineConfig, progress: bool) -> (Vec<Demo>, DemoStats) {
    let bar = progress_bar(cfg.demo_traffic, "demonstrations", progress);
    let mut rows = Vec::new();
    let mut stats = DemoStats { episodes: 0, discarded: 0, rows: 0 };
    for i in 0..cfg.demo_traffic {
        let seed = cfg.seed.wrapping_mul(1000).wrapping_add(10_000 + i as u64);
        let rec = generate(&TrafficConfig { seed, frames: 1500, ..TrafficConfig::default() });
        let (r, s) = collect(&rec, cfg.demo_episodes, seed);
        rows.extend(r);
        stats.episodes += s.episodes;
        stats.discarded += s.discarded;
        bar.inc(1);
    }
    bar.finish_and_clear();
    stats.rows = rows.len();
    (rows, stats)
}

/// Writes demonstrations as the trainer's CSV.
///
/// # Errors
/// I/O errors.
pub fn write_demos(path: &Path, rows: &[Demo]) -> Result<()> {
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?,
    );
    writeln!(f, "{}", DEMO_COLUMNS.join(","))?;
    for (x, y) in rows {
        let v: Vec<String> = x.iter().chain(y).map(|v| format!("{v}")).collect();
        writeln!(f, "{}", v.join(","))?;
    }
    Ok(())
}

fn dataset(rows: &[Demo]) -> Dataset {
    let n = rows.len();
    Dataset {
        input_names: DEMO_COLUMNS[..7].iter().map(|s| s.to_string()).collect(),
        output_names: DEMO_COLUMNS[7..].iter().map(|s| s.to_string()).collect(),
        x: DMatrix::from_fn(n, 7, |r, c| rows[r].0[c]),
        y: DMatrix::from_fn(n, 2, |r, c| rows[r].1[c]),
        hash: 0,
    }
}

/// Trains the three driving models and writes their blobs to `dir`.
///
/// # Errors
/// File errors.
pub fn train_models(rows: &[Demo], cfg: &PipelineConfig, dir: &Path, progress: bool) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    let data = dataset(rows);
    let mixture = |k| Head::Mixture { k, d: 2, sigma_max: 5.0, epsilon: None };
    for (name, head) in [("mdn_k10", mixture(10)), ("mdn_k1", mixture(1)), ("regnet", Head::Linear { d: 2 })] {
        let arch = Arch { input: 7, hidden: cfg.hidden, head };
        let tc =
            // The heading targets are small (|sin θ| ≤ 0.26, cos θ ≈ 1): z-score them
            // so the network sees their structure; the blob de-normalises.
            TrainConfig {
                epochs: cfg.epochs,
                seed: cfg.seed,
                progress,
                patience: Some(15),
                normalise_outputs: true,
                ..TrainConfig::default()
            };
        let t = train(arch, &data, &tc);
        let note = format!("driving {name} seed {}", cfg.seed);
        let bytes = match name {
            "mdn_k10" => calibrated_blob(&t, &data, &note, cfg.threshold_percentile)?.0,
            _ => to_blob(&t, &note, None)?,
        };
        std::fs::write(dir.join(format!("{name}.blob")), bytes)?;
    }
    Ok(())
}

/// Loads the three blobs written by [`train_models`].
///
/// # Errors
/// A missing or invalid blob, named.
pub fn load_models(dir: &Path) -> Result<Models> {
    fn load<const K: usize>(path: &Path) -> Result<Box<Net<K>>> {
        let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        let mut net = Box::new(Net::<K>::zeroed());
        net.load_into(&bytes).map_err(|e| anyhow!("{}: {e}", path.display()))?;
        Ok(net)
    }
    Ok(Models {
        mdn10: load(&dir.join("mdn_k10.blob"))?,
        mdn1: load(&dir.join("mdn_k1.blob"))?,
        regnet: load(&dir.join("regnet.blob"))?,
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

/// Markdown tables laid out like the paper's Tables 3 and 4, ours and theirs.
pub fn markdown(results: &[DensityResult]) -> String {
    let mut s = String::new();
    for (i, r) in results.iter().enumerate() {
        let paper = PAPER.get(i);
        s += &format!(
            "\n### Table {}: {} % density, {} episodes per policy (paper's numbers in brackets)\n\n",
            3 + i,
            (r.density * 100.0).round(),
            r.rows.first().map_or(0, |x| x.episodes)
        );
        s += "| policy | collision ratio [%] | min. dist. to cars [m] | lane dev. [mm] | lane dev. [deg] | elapsed time [s] | lane changes | caused by the ego [%] | time in safe mode | NaN commands |\n|---|---|---|---|---|---|---|---|---|---|\n";
        for (p, row) in r.rows.iter().enumerate() {
            let pp = paper.and_then(|t| t.get(p)).copied().unwrap_or([f64::NAN; 6]);
            s += &format!(
                "| {} | {:.2} ({:.2}) | {:.2} ({:.2}) | {:.1} ({:.2}) | {:.2} ({:.2}) | {:.2} ({:.2}) | {:.2} ({:.2}) | {:.2} | {:.0} % | {} |\n",
                row.policy,
                row.collision_pct,
                pp[0],
                row.min_distance_m,
                pp[1],
                row.lane_dev_mm,
                pp[2],
                row.lane_dev_deg,
                pp[3],
                row.elapsed_s,
                pp[4],
                row.lane_changes,
                pp[5],
                row.ego_caused_pct,
                row.safe_share * 100.0,
                row.nan_commands
            );
        }
        let w = &r.warning;
        s += &format!(
            "\nWarning before a collision (MDN K=10, {} collisions): AUROC of the explained / unexplained / total \
             variance for the last {} ticks before one ({} ticks) against the ticks of episodes without one ({}): \
             {:.2} / {:.2} / {:.2} (0.5 = chance).\n",
            w.collisions, WARNING_TICKS, w.positive_ticks, w.negative_ticks, w.auroc[0], w.auroc[1], w.auroc[2]
        );
    }
    s
}

/// The report as JSON.
pub fn json(results: &[DensityResult]) -> serde_json::Value {
    json!(results
        .iter()
        .map(|r| json!({
            "density": r.density,
            "rows": r.rows.iter().map(|x| json!({
                "policy": x.policy, "episodes": x.episodes, "collision_pct": x.collision_pct,
                "ego_caused_collision_pct": x.ego_caused_pct,
                "min_distance_m": x.min_distance_m, "lane_dev_mm": x.lane_dev_mm, "lane_dev_deg": x.lane_dev_deg,
                "elapsed_s": if x.elapsed_s.is_finite() { json!(x.elapsed_s) } else { json!(null) },
                "lane_changes": x.lane_changes, "safe_share": x.safe_share, "nan_commands": x.nan_commands,
            })).collect::<Vec<_>>(),
            "collision_warning": {
                "policy": POLICIES[MDN_K10], "collisions": r.warning.collisions,
                "warning_ticks": WARNING_TICKS, "positive_ticks": r.warning.positive_ticks,
                "negative_ticks": r.warning.negative_ticks,
                "auroc_explained": r.warning.auroc[0], "auroc_unexplained": r.warning.auroc[1],
                "auroc_total": r.warning.auroc[2],
            },
        }))
        .collect::<Vec<_>>())
}

/// Evaluates the models in `models_dir` on generated traffic and writes
/// `report.md`, `report.json` and the figures to `out`; returns the markdown.
/// Shows a progress bar over the episodes if `progress`.
///
/// # Errors
/// File or plotting errors.
pub fn evaluate_and_report(
    models_dir: &Path,
    out: &Path,
    episodes: usize,
    seed: u64,
    traffic: &Traffic<'_>,
    progress: bool,
) -> Result<String> {
    std::fs::create_dir_all(out)?;
    let models = load_models(models_dir)?;
    let bar = progress_bar(episodes, "episodes", progress);
    let results = evaluate(&models, traffic, episodes, &[1.0, 0.8], seed, &bar);
    bar.finish_and_clear();
    let md = markdown(&results);
    let threshold = match models.mdn10.safe_threshold {
        Some(t) => format!("UALfD switches at ln(explained variance) > {t} (calibrated, from mdn_k10.blob)"),
        None => {
            "UALfD switches at ln(explained variance) > -2 (the paper's; the blob has no calibrated threshold)".into()
        }
    };
    let md = format!("{threshold}; UALfD2 at ln(unexplained variance) > -2.\n{md}");
    std::fs::write(out.join("report.md"), format!("# Driving evaluation\n\n{md}"))?;
    std::fs::write(out.join("report.json"), serde_json::to_string_pretty(&json(&results))?)?;
    if let Some(r) = results.first() {
        crate::sim::plot::trajectories(&out.join("trajectories.png"), &r.sample, &POLICIES)?;
        let ln_threshold = models.mdn10.safe_threshold.unwrap_or(-2.0);
        crate::sim::plot::variance_along_road(&out.join("variance_along_road.png"), &r.sample[0], ln_threshold)?;
    }
    Ok(md)
}
