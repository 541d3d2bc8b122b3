//! The variance gate's operating curve: UALfD and UALfD2 at a sweep of
//! thresholds, each the `p`-th percentile of its variance (ln, summed over
//! the outputs) on the MDN's validation rows, and the paper's −2, on the
//! same episodes, with MDN (K = 10) behind the gap gate alone and Safe Mode
//! as the two ends. Ego-caused collisions against time in safe mode and
//! against elapsed time, one picture per run: does the variance buy safety
//! per unit of lost progress, and which threshold should a user pick?
//!
//! The validation rows are those the pipeline trained the blob with: the
//! demonstrations of the blob's seed ([`PipelineConfig::full`]) split by
//! the training settings ([`train_config`]); the variances come from the
//! firmware's own inference ([`PolicyNet::infer`]), so a threshold is
//! exactly the value the gate compares. The report checks that the 99th
//! percentile is the blob's calibrated threshold.

use crate::eval::{EvalConfig, FamilyNet, Models, Policy, Row};
use crate::pipeline::{
    dataset, demonstrations, evaluate_runs, load_models, run_title, slug, train_config, train_models, wilson_cell,
    wilson_pct, write_staged, DemoRow, PipelineConfig, Run,
};
use anyhow::{anyhow, Context, Result};
use mdn_train::stats::{median_range, nearest_rank};
use mdn_train::train::validation_split;
use plotters::prelude::*;
use serde_json::json;
use std::path::Path;
use ualfd_controller::PolicyNet;

/// The percentiles of the sweep (0–100).
pub const PERCENTILES: [f64; 7] = [50.0, 75.0, 90.0, 95.0, 99.0, 99.5, 99.9];
/// The paper's threshold on ln(variance).
pub const PAPER_LN_THRESHOLD: f32 = -2.0;

/// One threshold of the sweep, for both gates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Threshold {
    /// The percentile it is (`None`: the paper's −2).
    pub percentile: Option<f64>,
    /// On ln(explained variance), UALfD's gate.
    pub explained: f32,
    /// On ln(unexplained variance), UALfD2's gate.
    pub unexplained: f32,
}

impl Threshold {
    /// `p99` or `paper`.
    pub fn label(&self) -> String {
        self.percentile.map_or("paper -2".into(), |p| format!("p{p}"))
    }
}

/// The sweep's thresholds for the MDN of `models`: [`PERCENTILES`] of the
/// ln variances on the validation rows of the demonstrations of seed
/// `seed`, then the paper's −2. Regenerates the demonstrations (about 20 s).
///
/// # Errors
/// No validation rows, or a row whose variance is not finite and positive.
pub fn validation_thresholds(models: &Models, seed: u64, progress: bool) -> Result<Vec<Threshold>> {
    let pc = PipelineConfig::full(seed);
    let (demos, stats) = demonstrations(&pc, progress);
    thresholds_on(&*models.mdn10, &demos, &stats.groups(), &pc)
}

/// [`PERCENTILES`] of `mdn10`'s ln variances on the validation rows of
/// `demos` (the split the pipeline trains with under `pc`, whole recordings
/// `groups` held out), then the paper's −2; either policy family.
///
/// # Errors
/// No validation rows, or a row whose variance is not finite and positive.
pub fn thresholds_on<const IN: usize, const D: usize>(
    mdn10: &FamilyNet<IN, 10, D>,
    demos: &[DemoRow<IN, D>],
    groups: &[u64],
    pc: &PipelineConfig,
) -> Result<Vec<Threshold>> {
    let (rows, _) = validation_split(&dataset(demos, groups)?, &train_config(pc, false));
    let mut scratch = <FamilyNet<IN, 10, D> as PolicyNet>::scratch();
    let (mut ex, mut un) = (Vec::with_capacity(rows.len()), Vec::with_capacity(rows.len()));
    for &r in &rows {
        let v = mdn10.infer(&demos[r].0, &mut scratch).map_err(|e| anyhow!("validation row {r}: {e}"))?;
        let [e, u, _] = v.variances;
        if !(e > 0.0 && u > 0.0 && e.is_finite() && u.is_finite()) {
            return Err(anyhow!("validation row {r}: variances {e}, {u}"));
        }
        ex.push(e.ln());
        un.push(u.ln());
    }
    if ex.is_empty() {
        return Err(anyhow!("no validation rows"));
    }
    ex.sort_by(f32::total_cmp);
    un.sort_by(f32::total_cmp);
    let mut out: Vec<Threshold> = PERCENTILES
        .iter()
        .filter_map(|&p| {
            Some(Threshold {
                percentile: Some(p),
                explained: nearest_rank(&ex, p)?,
                unexplained: nearest_rank(&un, p)?,
            })
        })
        .collect();
    out.push(Threshold { percentile: None, explained: PAPER_LN_THRESHOLD, unexplained: PAPER_LN_THRESHOLD });
    Ok(out)
}

/// The policies of the sweep, in table order: UALfD at every threshold,
/// UALfD2 at every threshold, then MDN (K = 10) and Safe Mode.
pub fn policies(thresholds: &[Threshold]) -> Vec<Policy> {
    let mut p: Vec<Policy> = thresholds.iter().map(|t| Policy::Ualfd(Some(t.explained))).collect();
    p.extend(thresholds.iter().map(|t| Policy::Ualfd2(Some(t.unexplained))));
    p.extend([Policy::Mdn10, Policy::SafeMode]);
    p
}

/// One run's operating curve: its title and rows ([`policies`] order).
pub struct Curve {
    /// The run (traffic, replay mode).
    pub title: String,
    /// File-name part.
    pub slug: String,
    /// The rows at 100 % density.
    pub rows: Vec<Row>,
    /// Episodes run per policy.
    pub episodes: usize,
}

/// Sweeps the thresholds on every run at 100 % density and writes
/// `sweep.md`, `sweep.json` and one `sweep_<run>.png` per run into `out`
/// (all or nothing); returns the markdown.
///
/// # Errors
/// Model, threshold, evaluation, file or plotting errors.
pub fn run(models_dir: &Path, out: &Path, runs: &[Run<'_>], cfg: &EvalConfig, progress: bool) -> Result<String> {
    let models = load_models::<7, 2>(models_dir)?;
    let seed = models.mdn10.meta().seed;
    let thresholds = validation_thresholds(&models, seed, progress)?;
    let cfg = EvalConfig { densities: vec![1.0], policies: policies(&thresholds), ..cfg.clone() };
    let curves = curves(evaluate_runs(&models, runs, &cfg, progress)?);
    let md = markdown(&thresholds, models.mdn10.safe_threshold(), seed, &curves);
    write_staged(out, |dir| {
        std::fs::write(dir.join("sweep.md"), format!("# The variance gate's operating curve\n\n{md}"))?;
        let js = json!({
            "training_seed": seed,
            "calibrated_threshold": models.mdn10.safe_threshold(),
            "thresholds": thresholds_json(&thresholds),
            "runs": curves_json(&curves),
        });
        std::fs::write(dir.join("sweep.json"), serde_json::to_string_pretty(&js)?)?;
        let mut files = vec!["sweep.md".to_string(), "sweep.json".to_string()];
        for c in &curves {
            let name = format!("sweep_{}.png", c.slug);
            plot(
                &dir.join(&name),
                &c.rows,
                &thresholds,
                &format!("Operating curve of the variance gate: {}", c.title),
            )?;
            files.push(name);
        }
        Ok(files)
    })?;
    Ok(md)
}

/// One training seed's sweep: its thresholds and one curve per run.
pub struct SeedSweep {
    /// The training seed.
    pub seed: u64,
    /// The seed's blob's calibrated threshold (ln).
    pub calibrated: Option<f32>,
    /// Its thresholds ([`thresholds_on`]).
    pub thresholds: Vec<Threshold>,
    /// One curve per run, rows in [`policies`] order.
    pub curves: Vec<Curve>,
}

/// The sweep over several training seeds on one set of starts: for each
/// pipeline configuration in `seeds` (one per training seed,
/// [`PipelineConfig::full`] for the committed sweep) the pipeline makes its
/// demonstrations and trains the paper family's networks (blobs in `work`,
/// removed after), takes its own thresholds and
/// drives the same starts; writes `sweep.md` (mean, Wilson interval at one
/// seed's count, the seeds' median \[range\]), `sweep.json` (every seed) and
/// one `sweep_<run>.png` per run (the seeds' medians) into `out`, all or
/// nothing; returns the markdown.
///
/// # Errors
/// No seed, training, threshold, evaluation, file or plotting errors, or a
/// seed that drove other starts than the first.
pub fn run_seeds(
    seeds: &[PipelineConfig],
    out: &Path,
    runs: &[Run<'_>],
    cfg: &EvalConfig,
    work: &Path,
    progress: bool,
) -> Result<String> {
    let mut all: Vec<SeedSweep> = Vec::new();
    let mut first_keys: Vec<Vec<crate::eval::StartKey>> = Vec::new();
    for (i, pc) in seeds.iter().enumerate() {
        let seed = pc.seed;
        if progress {
            eprintln!("[seed {seed}: {} of {}] demonstrations, training, {} runs", i + 1, seeds.len(), runs.len());
        }
        let (demos, stats) = demonstrations(pc, progress);
        let dir = work.join(format!("seed-{seed}"));
        train_models(&demos, &stats.groups(), pc, &dir, progress)?;
        let models = load_models::<7, 2>(&dir)?;
        let thresholds = thresholds_on(&*models.mdn10, &demos, &stats.groups(), pc)?;
        let cfg = EvalConfig { densities: vec![1.0], policies: policies(&thresholds), ..cfg.clone() };
        let evaluations = evaluate_runs(&models, runs, &cfg, progress)?;
        std::fs::remove_dir_all(&dir).with_context(|| format!("cannot remove {}", dir.display()))?;
        let keys: Vec<_> = evaluations.iter().map(|e| e.keys.clone()).collect();
        if first_keys.is_empty() {
            first_keys = keys;
        } else if first_keys != keys {
            return Err(anyhow!("seed {seed} drove other starts than seed {}", all.first().map_or(seed, |s| s.seed)));
        }
        all.push(SeedSweep {
            seed,
            calibrated: models.mdn10.safe_threshold(),
            thresholds,
            curves: curves(evaluations),
        });
    }
    let Some(first) = all.first() else { return Err(anyhow!("no training seed")) };
    let md = markdown_seeds(&all, cfg.seed);
    write_staged(out, |dir| {
        std::fs::write(dir.join("sweep.md"), format!("# The variance gate's operating curve\n\n{md}"))?;
        let js = json!({
            "traffic_seed": cfg.seed,
            "training_seeds": all.iter().map(|s| json!({
                "training_seed": s.seed,
                "calibrated_threshold": s.calibrated,
                "thresholds": thresholds_json(&s.thresholds),
                "runs": curves_json(&s.curves),
            })).collect::<Vec<_>>(),
        });
        std::fs::write(dir.join("sweep.json"), serde_json::to_string_pretty(&js)?)?;
        let mut files = vec!["sweep.md".to_string(), "sweep.json".to_string()];
        for (r, c) in first.curves.iter().enumerate() {
            let name = format!("sweep_{}.png", c.slug);
            let rows = median_rows(&all, r);
            let title = format!("Operating curve of the variance gate: {}, median of {} seeds", c.title, all.len());
            plot(&dir.join(&name), &rows, &first.thresholds, &title)?;
            files.push(name);
        }
        Ok(files)
    })?;
    Ok(md)
}

/// One curve per evaluation: its title, slug, episodes and rows at 100 %.
fn curves(evaluations: Vec<crate::eval::Evaluation>) -> Vec<Curve> {
    evaluations
        .into_iter()
        .map(|e| Curve {
            title: run_title(&e),
            slug: slug(&e),
            episodes: e.starts.used,
            rows: e.densities.into_iter().next().map(|d| d.rows).unwrap_or_default(),
        })
        .collect()
}

fn thresholds_json(thresholds: &[Threshold]) -> Vec<serde_json::Value> {
    thresholds
        .iter()
        .map(|t| json!({"percentile": t.percentile, "ln_explained": t.explained, "ln_unexplained": t.unexplained}))
        .collect()
}

fn curves_json(curves: &[Curve]) -> Vec<serde_json::Value> {
    curves
        .iter()
        .map(|c| {
            json!({
                "run": c.title, "episodes": c.episodes,
                "rows": c.rows.iter().map(|r| json!({
                    "policy": r.policy, "ego_caused_collision_pct": r.ego_caused_pct, "collision_pct": r.collision_pct,
                    "safe_share": r.safe_share, "completed_pct": r.completed_pct,
                    "elapsed_s": if r.elapsed_s.is_finite() { json!(r.elapsed_s) } else { json!(null) },
                })).collect::<Vec<_>>(),
            })
        })
        .collect()
}

/// The seed-independent labels of [`policies`]: `UALfD at p99`, …
fn labels(thresholds: &[Threshold]) -> Vec<String> {
    let mut l: Vec<String> = thresholds.iter().map(|t| format!("UALfD at {}", t.label())).collect();
    l.extend(thresholds.iter().map(|t| format!("UALfD2 at {}", t.label())));
    l.extend(["MDN (K=10)".to_string(), "Safe Mode".to_string()]);
    l
}

/// The rows of run `r` with every plotted figure the seeds' median.
fn median_rows(all: &[SeedSweep], r: usize) -> Vec<Row> {
    let Some(first) = all.first().and_then(|s| s.curves.get(r)) else { return Vec::new() };
    (0..first.rows.len())
        .filter_map(|p| Row::seeds_median(&all.iter().filter_map(|s| s.curves.get(r)?.rows.get(p)).collect::<Vec<_>>()))
        .collect()
}

/// The multi-seed sweep as markdown: the thresholds' median [range], then
/// per run a table over the seeds.
fn markdown_seeds(all: &[SeedSweep], traffic_seed: u64) -> String {
    let Some(first) = all.first() else { return String::new() };
    let seeds: Vec<u64> = all.iter().map(|s| s.seed).collect();
    let cell = |v: Vec<f64>, digits: usize| {
        let (m, lo, hi) = median_range(&v);
        format!("{m:.digits$} [{lo:.digits$}–{hi:.digits$}]")
    };
    let mut s = format!(
        "Paper family, training seeds {seeds:?} (each its own demonstrations, training and thresholds), evaluation \
         traffic seed {traffic_seed}, 100 % density; every seed drives the same starts. Thresholds: percentiles of \
         ln(explained variance) (UALfD) and ln(unexplained variance) (UALfD2), summed over the outputs, on each \
         seed's validation recordings, and the paper's -2; seeds' median [range]:\n\n\
         | threshold | ln V(E), UALfD | ln E[V], UALfD2 |\n|---|---|---|\n"
    );
    for (t, th) in first.thresholds.iter().enumerate() {
        let of = |f: fn(&Threshold) -> f32| {
            cell(all.iter().filter_map(|x| x.thresholds.get(t)).map(|x| f64::from(f(x))).collect(), 3)
        };
        s += &format!("| {} | {} | {} |\n", th.label(), of(|x| x.explained), of(|x| x.unexplained));
    }
    let p99_matches = all.iter().all(|x| {
        let p99 = x.thresholds.iter().find(|t| t.percentile == Some(99.0)).map(|t| t.explained);
        matches!((x.calibrated, p99), (Some(c), Some(p)) if (c - p).abs() < 1e-4)
    });
    s += if p99_matches {
        "\nCheck: every seed's calibrated threshold is its p99 recomputed here.\n"
    } else {
        "\n**Warning: a seed's calibrated threshold differs from its p99 recomputed here.**\n"
    };
    let names = labels(&first.thresholds);
    for (r, c) in first.curves.iter().enumerate() {
        s += &format!(
            "\n## {} ({} episodes per policy and seed)\n\nMean over the seeds (Wilson 95 % at one seed's count) · the \
             seeds' median [range]:\n\n| policy | collisions [%] | caused by the ego [%] | time in safe mode [%] | \
             completed [%] | elapsed, completed [s] |\n|---|---|---|---|---|---|\n",
            c.title, c.episodes
        );
        for (p, name) in names.iter().enumerate() {
            let rows: Vec<&Row> = all.iter().filter_map(|x| x.curves.get(r)?.rows.get(p)).collect();
            let rate = |f: fn(&Row) -> f64| {
                let v: Vec<f64> = rows.iter().map(|x| f(x)).collect();
                let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
                let [lo, hi] = wilson_pct(mean, c.episodes);
                format!("{mean:.1} ({lo:.1}–{hi:.1}) · {}", cell(v, 1))
            };
            s += &format!(
                "| {name} | {} | {} | {} | {} | {} |\n",
                rate(|x| x.collision_pct),
                rate(|x| x.ego_caused_pct),
                cell(rows.iter().map(|x| 100.0 * x.safe_share).collect(), 1),
                cell(rows.iter().map(|x| x.completed_pct).collect(), 1),
                cell(rows.iter().map(|x| x.elapsed_s).collect(), 2),
            );
        }
        s += &format!("\n![operating curve, the seeds' medians](sweep_{}.png)\n", c.slug);
    }
    s
}

/// The sweep as markdown: the thresholds, then per run a table.
pub fn markdown(thresholds: &[Threshold], calibrated: Option<f32>, seed: u64, curves: &[Curve]) -> String {
    let mut s = format!(
        "Thresholds: percentiles of ln(explained variance) (UALfD) and ln(unexplained variance) (UALfD2), summed \
         over the outputs, on the validation rows of the MDN's training (pipeline seed {seed}), and the paper's -2. \
         100 % density.\n\n| threshold | ln V(E), UALfD | ln E[V], UALfD2 |\n|---|---|---|\n"
    );
    for t in thresholds {
        s += &format!("| {} | {:.3} | {:.3} |\n", t.label(), t.explained, t.unexplained);
    }
    let p99 = thresholds.iter().find(|t| t.percentile == Some(99.0)).map(|t| t.explained);
    s += &match (calibrated, p99) {
        (Some(c), Some(p)) if (c - p).abs() < 1e-4 => {
            format!("\nCheck: the blob's calibrated threshold ({c:.4}) is the p99 recomputed here.\n")
        }
        (Some(c), Some(p)) => format!(
            "\n**Warning: the blob's calibrated threshold ({c:.4}) differs from the p99 recomputed here ({p:.4})**: \
             the blob was not trained on the pipeline's full demonstrations of its seed.\n"
        ),
        _ => "\nThe blob has no calibrated threshold to check against.\n".into(),
    };
    for c in curves {
        s += &format!(
            "\n## {} ({} episodes per policy)\n\n| policy | collisions [%] [Wilson 95 %] | caused by the ego [%] [Wilson 95 %] | time in safe mode [%] | completed [%] | elapsed, completed [s] |\n|---|---|---|---|---|---|\n",
            c.title, c.episodes
        );
        for r in &c.rows {
            s += &format!(
                "| {} | {:.1} {} | {:.1} {} | {:.1} | {:.1} | {:.2} |\n",
                r.policy,
                r.collision_pct,
                wilson_cell(r.collision_pct, r.episodes),
                r.ego_caused_pct,
                wilson_cell(r.ego_caused_pct, r.episodes),
                100.0 * r.safe_share,
                r.completed_pct,
                r.elapsed_s
            );
        }
        s += &format!("\n![operating curve](sweep_{}.png)\n", c.slug);
    }
    s
}

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plotting: {e}")
}

/// One line of an operating-curve picture: a policy family at several
/// settings, each point labelled (e.g. `p99`).
pub struct CurveSeries<'a> {
    /// Legend text.
    pub name: String,
    /// Colour.
    pub colour: RGBColor,
    /// The rows and their labels.
    pub points: Vec<(&'a Row, String)>,
}

/// One operating-curve picture of the sweep: UALfD and UALfD2 at every
/// threshold, MDN (K = 10) and Safe Mode as markers; `rows` in
/// [`policies`] order for `thresholds`.
///
/// # Errors
/// Rows that do not match the thresholds, or plotting errors.
pub fn plot(path: &Path, rows: &[Row], thresholds: &[Threshold], title: &str) -> Result<()> {
    let n = thresholds.len();
    if rows.len() != 2 * n + 2 {
        return Err(anyhow!("{} rows for {n} thresholds", rows.len()));
    }
    let family = |k: usize, name: &str, colour| CurveSeries {
        name: name.into(),
        colour,
        points: rows[k * n..(k + 1) * n].iter().zip(thresholds).map(|(r, t)| (r, t.label())).collect(),
    };
    let series = [family(0, "UALfD (explained variance)", BLUE), family(1, "UALfD2 (unexplained variance)", RED)];
    let markers = [(&rows[2 * n], GREEN, "MDN (K=10), gap gate only"), (&rows[2 * n + 1], BLACK, "Safe Mode")];
    plot_curves(path, title, &series, &markers)
}

/// An operating-curve picture: ego-caused collisions against time in safe
/// mode (left) and against elapsed time (right), a line per series and a
/// triangle per marker.
///
/// # Errors
/// Plotting errors.
pub fn plot_curves(
    path: &Path,
    title: &str,
    series: &[CurveSeries<'_>],
    markers: &[(&Row, RGBColor, &str)],
) -> Result<()> {
    let root = mdn_train::figure::canvas(path, (1400, 560))?;
    root.fill(&WHITE).map_err(err)?;
    let (top, body) = root.split_vertically(40);
    top.titled(title, ("sans-serif", 22)).map_err(err)?;
    let panels = body.split_evenly((1, 2));
    let ego = |r: &Row| r.ego_caused_pct;
    let all: Vec<&Row> =
        series.iter().flat_map(|s| s.points.iter().map(|p| p.0)).chain(markers.iter().map(|m| m.0)).collect();
    let max_y = all.iter().map(|r| ego(r)).fold(1.0f64, f64::max) * 1.15;
    type Axis = (&'static str, fn(&Row) -> f64);
    let axes: [Axis; 2] = [
        ("time in safe mode [%]", |r| 100.0 * r.safe_share),
        ("elapsed time, completed episodes [s]", |r| r.elapsed_s),
    ];
    for (panel, (x_desc, x_of)) in panels.iter().zip(axes) {
        let xs: Vec<f64> = all.iter().map(|r| x_of(r)).filter(|v| v.is_finite()).collect();
        let (lo, hi) = xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
        let pad = ((hi - lo) * 0.08).max(0.5);
        let mut chart = ChartBuilder::on(panel)
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d((lo - pad)..(hi + pad), 0.0..max_y)
            .map_err(err)?;
        chart.configure_mesh().x_desc(x_desc).y_desc("collisions caused by the ego [%]").draw().map_err(err)?;
        for s in series {
            let colour = s.colour;
            let pts: Vec<(f64, f64, String)> = s
                .points
                .iter()
                .filter(|(r, _)| x_of(r).is_finite())
                .map(|(r, l)| (x_of(r), ego(r), l.clone()))
                .collect();
            chart
                .draw_series(LineSeries::new(pts.iter().map(|p| (p.0, p.1)), colour.stroke_width(2)))
                .map_err(err)?
                .label(s.name.as_str())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], colour.stroke_width(2)));
            chart.draw_series(pts.iter().map(|p| Circle::new((p.0, p.1), 4, colour.filled()))).map_err(err)?;
            chart
                .draw_series(pts.iter().map(|p| {
                    Text::new(p.2.clone(), (p.0, p.1), ("sans-serif", 13).into_font().color(&colour.mix(0.8)))
                }))
                .map_err(err)?;
        }
        for &(r, colour, name) in markers {
            if x_of(r).is_finite() {
                chart
                    .draw_series([TriangleMarker::new((x_of(r), ego(r)), 9, colour.filled())])
                    .map_err(err)?
                    .label(name)
                    .legend(move |(x, y)| TriangleMarker::new((x + 9, y), 6, colour.filled()));
            }
        }
        chart
            .configure_series_labels()
            .border_style(BLACK.mix(0.4))
            .background_style(WHITE.mix(0.9))
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::eval::Net;
    use ualfd_controller::{Controller, Gate, Mode};

    #[test]
    fn safe_time_falls_as_the_threshold_rises_on_fixed_frames() {
        // The frames of one recorded drive, replayed open loop through UALfD
        // at rising thresholds: the safe ticks can only become fewer.
        let blob = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/mdn_k10.blob")).unwrap();
        let mut net = Box::new(Net::<10>::zeroed());
        net.load_into(&blob).unwrap();
        let rec =
            ualfd_simulator::traffic::generate(&ualfd_simulator::traffic::TrafficPreset::Us101Early.config(5, 1500));
        let ticks = ualfd_simulator::episode::limit_ticks(60.0);
        let (starts, _) = ualfd_simulator::start::valid_starts(&rec, ticks, 3);
        let mut frames = Vec::new();
        for start in starts.into_iter().take(3) {
            let scene = ualfd_simulator::episode::Scene {
                rec: &rec,
                start,
                limit_s: 60.0,
                reactive: false,
                keep_traffic: false,
            };
            let r = ualfd_simulator::episode::run(&scene, &mut Controller::new(Some(&*net), Gate::FRONT_GAP));
            frames.push(r.steps.into_iter().map(|s| s.frame).collect::<Vec<_>>());
        }
        let mut last = usize::MAX;
        let mut counts = Vec::new();
        for t in [-8.0f32, -5.0, -4.0, -3.5, -3.0, -2.0, 0.0] {
            let safe: usize = frames
                .iter()
                .map(|ep| {
                    let mut c = Controller::new(Some(&*net), Gate::UALFD.with_threshold(Some(t)));
                    ep.iter().filter(|f| c.tick(f.as_ref()).mode == Mode::Safe).count()
                })
                .sum();
            assert!(safe <= last, "threshold {t}: {safe} safe ticks, more than {last} at the lower one ({counts:?})");
            counts.push(safe);
            last = safe;
        }
        assert!(counts.first() > counts.last(), "the sweep moves something: {counts:?}");
    }
}
