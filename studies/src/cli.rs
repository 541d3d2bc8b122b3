//! The `driving-study` command line (and its old name, `firmware-sim`, kept
//! for one release): `pipeline` runs everything from nothing; `eval`
//! evaluates given models, on built-in traffic or NGSIM files; `study`,
//! `seeds`, `sweep`, `shift` and `faults` run the studies.

use crate::eval::{EvalConfig, NamedRecording, Traffic};
use crate::pipeline::{demonstrations, evaluate_and_report, train_models, write_demos, Family, PipelineConfig, Run};
use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use mdn_train::cli::say;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use ualfd_simulator::expert::DemoStats;
use ualfd_simulator::ngsim::Recording;
use ualfd_simulator::traffic::TrafficPreset;

/// The committed default weights, relative to the repository root.
const SHIPPED_MODELS: &str = "models";

/// `given`, or else the shipped path `rel` (relative to the repository root)
/// in the nearest of the current folder and the folders above it that holds
/// the shipped models (`models/mdn_k10.blob`), so the default works from the
/// repository root and from anywhere inside it.
///
/// # Errors
/// No such path in any of those folders; the message names `flag`.
fn shipped(given: &Option<PathBuf>, rel: &str, flag: &str) -> Result<PathBuf> {
    if let Some(p) = given {
        return Ok(p.clone());
    }
    let here = std::env::current_dir().context("cannot read the current folder")?;
    let root = here.ancestors().find(|d| d.join(SHIPPED_MODELS).join("mdn_k10.blob").is_file());
    root.map(|d| d.join(rel)).filter(|p| p.exists()).with_context(|| {
        format!("no {rel} in {} or a folder above it: run from the repository, or give {flag}", here.display())
    })
}

#[derive(Parser)]
#[command(
    name = "driving-study",
    version,
    about = "Drive the 10 Hz MDN controller firmware on a simulated US-101 highway and reproduce the paper's driving tables",
    long_about = "Runs the no_std controller firmware (the code an ECU runs) against a simulated US-101 highway: \
                  built-in IDM/MOBIL traffic (presets sparse, gen-us101-0750, gen-us101-0805) or NGSIM trajectory files, replayed \
                  as recorded or reactive. Policies: UALfD (K=10, explained-variance gate), UALfD2 (unexplained), MDN (K=10), \
                  MDN (K=1), RegNet and Safe Mode, all on the same valid starts at 100 % and 80 % density. Writes report.md \
                  (Tables 3-4 with the paper's numbers, starts, completion, collisions by kind), report.json, PNG figures \
                  and an animated GIF. The rules: docs/driving/method.md.\n\n\
                  Exit codes: 0 on success, also when the reader of standard output closes it early (`| head`); \
                  1 for an error, reported on stderr; 2 for a usage error (an unknown option or an unparsable \
                  value), reported by the argument parser."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// How the replayed traffic treats the ego.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Replay {
    /// The paper's: replayed cars drive as recorded and cannot see the ego.
    NonReactive,
    /// A replayed car becomes IDM-controlled once its gap to the ego (or to
    /// an already switched car) falls below IDM's desired gap.
    Reactive,
    /// Both, one after the other, in one report.
    Both,
}

impl Replay {
    fn modes(self) -> &'static [bool] {
        match self {
            Replay::NonReactive => &[false],
            Replay::Reactive => &[true],
            Replay::Both => &[false, true],
        }
    }
}

/// Frames of a generated recording (150 s at 10 Hz).
const GENERATED_FRAMES: u32 = 1500;

/// The traffic, replay and size of a study over all presets (seeds, sweep, study).
#[derive(clap::Args)]
struct RunArgs {
    /// Built-in traffic presets, comma-separated (as for eval), or all.
    #[arg(long, default_value = "all", value_delimiter = ',')]
    traffic: Vec<String>,
    /// Replay mode of the traffic.
    #[arg(long, value_enum, default_value_t = Replay::Both)]
    replay: Replay,
    /// Episodes per density and policy.
    #[arg(long, default_value_t = 500)]
    episodes: usize,
}

/// [`RunArgs`] and the evaluation traffic's seed (seeds, sweep).
#[derive(clap::Args)]
struct StudyArgs {
    #[command(flatten)]
    run: RunArgs,
    /// Seed of the evaluation's traffic.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

#[derive(Subcommand)]
enum Command {
    /// From nothing: expert demonstrations -> train MDN K=10, MDN K=1, RegNet -> evaluate -> report.
    Pipeline {
        /// Output folder (demos.csv, models/, report).
        #[arg(long, short, default_value = "pipeline-out")]
        out: PathBuf,
        /// Seed of everything.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Evaluation episodes per density (500: one collision is 0.2 %; the paper ran 53 and 86).
        #[arg(long, default_value_t = 500)]
        episodes: usize,
        /// UALfD's threshold: this percentile (0-100) of ln(explained variance) on the MDN's
        /// validation rows, stored in mdn_k10.blob (as `mdn-train train --calibrate-percentile`;
        /// `--percentile` is the old spelling).
        #[arg(long, alias = "percentile", default_value_t = 99.0)]
        calibrate_percentile: f64,
        /// Policy family: the paper's (7 features, steering at 90 km/h, trained and evaluated on
        /// the sparse preset) or speed-aware (our extension: 10 features, steering and
        /// acceleration, trained on all presets and evaluated on all of them).
        #[arg(long, value_enum, default_value_t = Family::Paper)]
        family: Family,
    },
    /// Evaluate the blobs in a folder (mdn_k10.blob, mdn_k1.blob, regnet.blob); by default the
    /// shipped ones, made by `driving-study pipeline --seed 1` (see models/README.md).
    ///
    /// Every episode starts by vehicle replacement: a recorded car crossing the start line is
    /// removed and the ego takes its place, speed and heading; starts that overlap a car or
    /// cannot brake behind the car ahead are skipped and counted. The report states requested,
    /// valid, skipped and distinct episodes, the time limit (3 x the segment at the traffic's
    /// mean speed, at least 60 s), completion and time-outs, and blames every collision.
    Eval {
        /// Folder with the three blobs [default: models, looked up in the current folder
        /// and the folders above it].
        #[arg(long, value_name = "DIR")]
        models: Option<PathBuf>,
        /// Output folder of the report (written only when everything succeeded).
        #[arg(long, short, default_value = "eval-out")]
        out: PathBuf,
        /// NGSIM trajectory files (text or CSV layout); they replace the built-in traffic.
        #[arg(long)]
        ngsim: Vec<PathBuf>,
        /// Built-in traffic presets, comma-separated: sparse (14 vehicles/km/lane, the
        /// first study's), gen-us101-0750 and gen-us101-0805 (generated traffic fitted to the two NGSIM US-101 periods' density
        /// and speed), or all.
        #[arg(long, default_value = "sparse", value_delimiter = ',')]
        traffic: Vec<String>,
        /// Replay mode of the traffic.
        #[arg(long, value_enum, default_value_t = Replay::NonReactive)]
        replay: Replay,
        /// Episodes per density (500: one collision is 0.2 %; the paper ran 53 and 86).
        #[arg(long, default_value_t = 500)]
        episodes: usize,
        /// Seed of traffic and start times.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// The driving tables over several training seeds: for each seed the pipeline trains its own
    /// three models, and all of them drive the same evaluation episodes; writes seeds.md (median
    /// and range per policy, and how often the paper's ordering holds) and seeds.json.
    Seeds {
        /// Output folder (written only when everything succeeded).
        #[arg(long, short, default_value = "seeds-out")]
        out: PathBuf,
        /// Training seeds first..first+count-1.
        #[arg(long, default_value_t = 5)]
        count: u64,
        /// The first training seed.
        #[arg(long, default_value_t = 1)]
        first: u64,
        /// Policy family: the paper's or the speed-aware one (our extension), trained by the
        /// pipeline as `pipeline --family` does.
        #[arg(long, value_enum, default_value_t = Family::Paper)]
        family: Family,
        #[command(flatten)]
        study: StudyArgs,
    },
    /// The evidence-grade driving study: for each training seed the pipeline trains its own models;
    /// UALfD, UALfD2 (at -2 and at its own validation p99), MDN (K=10), MDN (K=1), RegNet, Safe Mode
    /// and two ablations (MDN K=10 at UALfD's 1.5 m gap, UALfD at the others' 2.5 m) drive the same
    /// starts at 100 % density, judged by the simulator's own judge (ualfd_simulator::judge). Writes study.md
    /// (rates with 95 % intervals and seed ranges, paired McNemar tests, paired and censored time
    /// differences, warning AUROCs, the judge's sensitivity), study.json and every episode in
    /// episodes.jsonl.gz (scripts/driving_study.py recomputes the tables from it). The default seeds
    /// are the frozen test seeds (docs/driving/method.md); the development set is traffic seed 1 and
    /// training seeds 1-5.
    Study {
        /// Output folder (written only when everything succeeded).
        #[arg(long, short, default_value = "study-out")]
        out: PathBuf,
        /// Policy family, trained as `pipeline --family` does.
        #[arg(long, value_enum, default_value_t = Family::Paper)]
        family: Family,
        /// Training seeds, comma-separated [default: the family's frozen test seeds, 101-105 for the
        /// paper's, 111-115 for the speed-aware].
        #[arg(long, value_delimiter = ',')]
        training_seeds: Vec<u64>,
        /// Seed of the evaluation traffic [default: the family's frozen test seed, 2026121801 for the
        /// paper's, 2026121901 for the speed-aware].
        #[arg(long)]
        traffic_seed: Option<u64>,
        #[command(flatten)]
        run: RunArgs,
    },
    /// The variance gate's operating curve: UALfD and UALfD2 at thresholds from percentiles
    /// 50-99.9 of their variance on the MDN's validation rows (and the paper's -2), MDN (K=10)
    /// behind the gap gate and Safe Mode, on the same episodes at 100 % density; writes sweep.md,
    /// sweep.json and one sweep_<run>.png per run (ego-caused collisions against time in safe
    /// mode and against elapsed time).
    Sweep {
        /// Folder with the three blobs [default: models, looked up in the current folder
        /// and the folders above it].
        #[arg(long, value_name = "DIR", conflicts_with = "training_seeds")]
        models: Option<PathBuf>,
        /// Instead of one folder of blobs: train the paper family for each of these seeds
        /// (comma-separated; each its own demonstrations, networks and thresholds) and report the
        /// seeds' median [range] on the same starts. The committed sweep uses the paper family's
        /// frozen test seeds, 101-105 with --seed 2026121801.
        #[arg(long, value_delimiter = ',')]
        training_seeds: Vec<u64>,
        /// Output folder (written only when everything succeeded).
        #[arg(long, short, default_value = "sweep-out")]
        out: PathBuf,
        #[command(flatten)]
        study: StudyArgs,
    },
    /// The distribution-shift study, from nothing: demonstrations on the sparse traffic ->
    /// train MDN K=10, MDN K=1, RegNet, a deep ensemble of 5 MDNs, an MC-dropout network and a
    /// spectrally normalised MDN K=10; fit the novelty signals -> evaluate on the training regime
    /// and on shifted ones (denser, slower, more cut-ins, the two US-101 presets, and NGSIM files
    /// if given) -> per regime and policy the collisions, time in safe mode by reason, the
    /// percentiles of seven uncertainty signals (explained, unexplained, ensemble, MC dropout,
    /// feature density, coreset distance, SN feature density) and their AUROCs for "far from the
    /// demonstrations", "a collision follows within 1 s" (all, ego-caused) and "a shifted
    /// regime's tick", and the gates' operating curves against ever larger gap gates. Over several training seeds
    /// (--training-seeds) on the same starts: each figure's mean with a paired 95 % bootstrap
    /// interval over the recordings, and the seeds' median [range]. Writes shift.md and
    /// shift.json (the seeds pooled), shift_seed<seed>.md and .json (each seed) and one
    /// curve_<regime>.png per regime (the seeds' medians).
    Shift {
        /// Output folder (written only when everything succeeded).
        #[arg(long, short, default_value = "shift-out")]
        out: PathBuf,
        /// Seed of the evaluation's traffic, and of the demonstrations and the training unless
        /// --training-seeds is given.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Train for each of these seeds (comma-separated; each its own demonstrations, networks
        /// and thresholds) on the same starts, and report the seeds' mean with a paired bootstrap
        /// interval over the recordings, and their median [range]. The committed study uses the
        /// paper family's frozen test seeds, 101-105 with --seed 2026121801
        #[arg(long, value_delimiter = ',')]
        training_seeds: Vec<u64>,
        /// Episodes per regime and policy.
        #[arg(long, default_value_t = 300)]
        episodes: usize,
        /// NGSIM trajectory files: one more regime, all files together.
        #[arg(long)]
        ngsim: Vec<PathBuf>,
        /// Only these built-in regimes, comma-separated (train, denser, slower, cut-ins,
        /// gen-us101-0750, gen-us101-0805); default all.
        #[arg(long, value_delimiter = ',')]
        regimes: Vec<String>,
        /// Replay the traffic reactively.
        #[arg(long)]
        reactive: bool,
    },
    /// Fit the shipped network's feature density (the novelty gate's signal) in f32 and integers:
    /// regenerates the demonstrations of pipeline seed --seed, checks that they are the network's
    /// training data (its input normalisation, bit for bit), fits the density on the training
    /// rows' last-layer features and calibrates each arithmetic's gate threshold at --percentile
    /// of the validation rows; writes mdn_k10.density.blob and mdn_k10_fixed.density.blob beside
    /// the network blobs (format MDNV v2, docs/blob-format.md).
    Novelty {
        /// Folder of mdn_k10.blob and mdn_k10_fixed.blob, where the density blobs are written
        /// [default: models, looked up in the current folder and the folders above it].
        #[arg(long, value_name = "DIR")]
        models: Option<PathBuf>,
        /// The pipeline seed the network was made with.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// The gate thresholds: this percentile of ln(score) on the validation rows.
        #[arg(long, default_value_t = 99.0)]
        percentile: f64,
    },
    /// Fault-injection campaign: UALfD and Safe Mode on the same episodes under each sensor fault
    /// (NaN dropout, stuck-at, bias, noise, out-of-range, lost frames) and a corrupt or missing
    /// blob at start-up; writes a table of collisions, time in safe mode, NaN commands and reasons.
    Faults {
        /// The UALfD blob [default: models/mdn_k10.blob, looked up in the current folder
        /// and the folders above it]. `--model` is the old spelling.
        #[arg(long, alias = "model", value_name = "FILE")]
        blob: Option<PathBuf>,
        /// Output folder (faults.md).
        #[arg(long, short, default_value = "faults-out")]
        out: PathBuf,
        /// Episodes per fault.
        #[arg(long, default_value_t = 100)]
        episodes: usize,
        /// Seed of traffic, start times and faults.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
}

/// The presets named on the command line (`all` for every one).
fn presets(names: &[String]) -> Result<Vec<TrafficPreset>> {
    let mut out = Vec::new();
    for n in names {
        if n == "all" {
            out.extend(TrafficPreset::ALL);
        } else {
            out.push(n.parse::<TrafficPreset>().map_err(|e| anyhow::anyhow!("--traffic: {e}"))?);
        }
    }
    out.dedup();
    Ok(out)
}

/// Every named preset in every replay mode of `replay`, preset by preset.
fn preset_runs(names: &[String], replay: Replay) -> Result<Vec<Run<'static>>> {
    let mut runs = Vec::new();
    for p in presets(names)? {
        runs.extend(replay.modes().iter().map(|&reactive| Run {
            traffic: Traffic::Generated { name: p.to_string(), cfg: p.config(1, GENERATED_FRAMES) },
            reactive,
        }));
    }
    Ok(runs)
}

fn read_ngsim(p: &Path) -> Result<NamedRecording> {
    let f = std::fs::File::open(p).with_context(|| format!("cannot open {}", p.display()))?;
    let rec = Recording::from_reader(std::io::BufReader::new(f)).with_context(|| p.display().to_string())?;
    Ok(NamedRecording {
        name: p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into()),
        rec,
    })
}

fn report(models: &Path, out: &Path, runs: &[Run<'_>], cfg: &EvalConfig) -> Result<()> {
    let start = Instant::now();
    let md = evaluate_and_report(models, out, runs, cfg, true)?;
    say(&md)?;
    say(&format!(
        "evaluation of 6 policies x {} densities x {} episodes x {} run(s) in {:.1} s; report in {}",
        cfg.densities.len(),
        cfg.episodes,
        runs.len(),
        start.elapsed().as_secs_f64(),
        out.display()
    ))
}

fn faults(blob: &Option<PathBuf>, out: &Path, episodes: usize, seed: u64) -> Result<()> {
    if episodes == 0 {
        anyhow::bail!("--episodes must be at least 1 (got 0)");
    }
    let model = shipped(blob, &format!("{SHIPPED_MODELS}/mdn_k10.blob"), "--blob FILE")?;
    let start = Instant::now();
    let blob = std::fs::read(&model).with_context(|| format!("cannot read {}", model.display()))?;
    let (rows, skipped) = crate::faults::campaign(&blob, episodes, seed);
    let md = crate::faults::markdown(&rows);
    let title = format!(
        "# Fault-injection campaign\n\n`driving-study faults --episodes {episodes} --seed {seed}`: {} episodes run, \
         {skipped} recordings without a valid start skipped.\n\n",
        episodes - skipped
    );
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    std::fs::write(out.join("faults.md"), title + &md)?;
    say(&md)?;
    let nan: u64 = rows.iter().map(|r| r.nan_commands).sum();
    say(&format!(
        "campaign in {:.1} s; NaN commands: {nan}; report in {}",
        start.elapsed().as_secs_f64(),
        out.display()
    ))
}

fn novelty(models: &Option<PathBuf>, seed: u64, percentile: f64) -> Result<()> {
    let dir = shipped(models, SHIPPED_MODELS, "--models DIR")?;
    let start = Instant::now();
    let read = |f: &str| std::fs::read(dir.join(f)).with_context(|| format!("cannot read {}", dir.join(f).display()));
    let mut net = Box::new(mdn_core::PaperNetwork::zeroed());
    net.load_into(&read("mdn_k10.blob")?)
        .map_err(|e| anyhow::anyhow!("{}: {e}", dir.join("mdn_k10.blob").display()))?;
    let mut qnet = Box::new(mdn_core::fixed::QPaperNetwork::zeroed());
    qnet.load_into(&read("mdn_k10_fixed.blob")?)
        .map_err(|e| anyhow::anyhow!("{}: {e}", dir.join("mdn_k10_fixed.blob").display()))?;
    let fitted = crate::novelty_blobs::fit(&net, &qnet, seed, percentile, true)?;
    // Both blobs or neither (a staging folder beside the models, moved in at the end).
    crate::pipeline::write_staged(&dir, |staging| {
        let files = [("mdn_k10.density.blob", &fitted.f32_blob), ("mdn_k10_fixed.density.blob", &fitted.fixed_blob)];
        for (f, bytes) in files {
            std::fs::write(staging.join(f), bytes)
                .with_context(|| format!("cannot write {}", staging.join(f).display()))?;
        }
        Ok(files.map(|(f, _)| f.to_string()).to_vec())
    })?;
    let [t, tq] = fitted.ln_thresholds;
    let [fit_rows, val_rows] = fitted.rows;
    say(&format!(
        "fitted on {fit_rows} training rows; thresholds at p{percentile} of {val_rows} validation rows: \
         ln(score) > {t:.4} (f32, {} rows over), > {tq:.4} (integer, {} over; {} over both); against the exact \
         score on the same features, f32 errs by {:.1e} of the score (median; largest {:.1e}), the integers by \
         {:.1e} (largest {:.1e}); wrote \
         mdn_k10.density.blob ({} bytes) and mdn_k10_fixed.density.blob ({} bytes) to {} in {:.1} s",
        fitted.over[0],
        fitted.over[1],
        fitted.over_both,
        fitted.arithmetic_error[0][0],
        fitted.arithmetic_error[0][1],
        fitted.arithmetic_error[1][0],
        fitted.arithmetic_error[1][1],
        fitted.f32_blob.len(),
        fitted.fixed_blob.len(),
        dir.display(),
        start.elapsed().as_secs_f64()
    ))
}

/// Runs the command line in `std::env::args`; the exit code is 0 on
/// success, 1 on an error (printed to stderr) and 2 on a usage error.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let eval_cfg = |episodes: usize, seed: u64| EvalConfig::paper(episodes, seed);
    let result = match &cli.command {
        Command::Pipeline { out, seed, episodes, calibrate_percentile, family } => (|| {
            if *episodes == 0 {
                anyhow::bail!("--episodes must be at least 1 (got 0)");
            }
            let start = Instant::now();
            let cfg = PipelineConfig {
                eval_episodes: *episodes,
                threshold_percentile: *calibrate_percentile,
                ..PipelineConfig::full(*seed)
            };
            std::fs::create_dir_all(out)?;
            eprintln!("[1/3] expert demonstrations ({family:?} family)");
            let demos_done = |stats: DemoStats| {
                eprintln!(
                    "      {} rows from {} episodes ({} discarded for a collision)",
                    stats.rows, stats.episodes, stats.discarded
                );
                eprintln!("[2/3] training MDN K=10, MDN K=1, RegNet ({:.0} s so far)", start.elapsed().as_secs_f64());
            };
            let traffic = match family {
                Family::Paper => {
                    let (rows, stats) = demonstrations(&cfg, true);
                    write_demos(&out.join("demos.csv"), &rows)?;
                    let groups = stats.groups();
                    demos_done(stats);
                    train_models(&rows, &groups, &cfg, &out.join("models"), true)?;
                    TrafficPreset::Sparse.to_string()
                }
                Family::SpeedAware => {
                    let (rows, stats) = crate::speed_family::demonstrations(&cfg, true);
                    write_demos(&out.join("demos.csv"), &rows)?;
                    let groups = stats.groups();
                    demos_done(stats);
                    train_models(&rows, &groups, &cfg, &out.join("models"), true)?;
                    "all".to_string()
                }
            };
            eprintln!("[3/3] evaluation ({:.0} s so far)", start.elapsed().as_secs_f64());
            let runs = preset_runs(&[traffic], Replay::NonReactive)?;
            report(&out.join("models"), out, &runs, &eval_cfg(cfg.eval_episodes, *seed))?;
            say(&format!("pipeline finished in {:.1} s", start.elapsed().as_secs_f64()))?;
            Ok(())
        })(),
        Command::Faults { blob, out, episodes, seed } => faults(blob, out, *episodes, *seed),
        Command::Novelty { models, seed, percentile } => novelty(models, *seed, *percentile),
        Command::Study { out, family, training_seeds, traffic_seed, run: RunArgs { traffic, replay, episodes } } => {
            (|| {
                use crate::study;
                if *episodes == 0 {
                    anyhow::bail!("--episodes must be at least 1 (got 0)");
                }
                let (test_traffic, test_training) = study::test_seeds(*family);
                let seeds = if training_seeds.is_empty() { test_training.to_vec() } else { training_seeds.clone() };
                let traffic_seed = &traffic_seed.unwrap_or(test_traffic);
                let start = Instant::now();
                let runs = preset_runs(traffic, *replay)?;
                let work = tempfile::Builder::new()
                    .prefix("driving-study-study-")
                    .tempdir()
                    .context("cannot create a temporary directory for the study's blobs")?;
                let configs: Vec<PipelineConfig> = seeds.iter().map(|&s| PipelineConfig::full(s)).collect();
                let all = study::run(*family, &configs, &runs, *episodes, *traffic_seed, work.path(), true)?;
                let md = study::markdown(*family, *traffic_seed, &all);
                let title = format!(
                "# The driving study\n\n`driving-study study --family {} --training-seeds {} --traffic-seed {traffic_seed} --episodes {episodes}` ({:.0} s)\n\n",
                family.to_possible_value().map_or_else(String::new, |v| v.get_name().to_string()),
                seeds.iter().map(u64::to_string).collect::<Vec<_>>().join(","),
                start.elapsed().as_secs_f64()
            );
                crate::pipeline::write_staged(out, |dir| {
                    std::fs::write(dir.join("study.md"), title.clone() + &md)?;
                    std::fs::write(
                        dir.join("study.json"),
                        serde_json::to_string_pretty(&study::json(*family, *traffic_seed, &all))?,
                    )?;
                    let f = std::fs::File::create(dir.join("episodes.jsonl.gz"))?;
                    study::write_episodes(std::io::BufWriter::new(f), &all)?;
                    Ok(vec!["study.md".into(), "study.json".into(), "episodes.jsonl.gz".into()])
                })?;
                say(&md)?;
                say(&format!("study in {:.1} s; report in {}", start.elapsed().as_secs_f64(), out.display()))
            })()
        }
        Command::Shift { out, seed, training_seeds, episodes, ngsim, regimes, reactive } => (|| {
            use crate::shift::{built_in_regimes, Regime, ShiftConfig};
            use crate::shift_seeds::run_seeds;
            if *episodes == 0 {
                anyhow::bail!("--episodes must be at least 1 (got 0)");
            }
            let start = Instant::now();
            let recs: Vec<NamedRecording> = ngsim.iter().map(|p| read_ngsim(p)).collect::<Result<_>>()?;
            let all = built_in_regimes();
            if let Some(bad) = regimes.iter().find(|r| !all.iter().any(|g| &g.name == *r)) {
                let names: Vec<&str> = all.iter().map(|g| g.name.as_str()).collect();
                anyhow::bail!("--regimes: no regime {bad:?} (known: {})", names.join(", "));
            }
            let mut chosen: Vec<Regime<'_>> =
                all.into_iter().filter(|g| regimes.is_empty() || regimes.contains(&g.name)).collect();
            if !recs.is_empty() {
                let names: Vec<&str> = recs.iter().map(|r| r.name.as_str()).collect();
                chosen.push(Regime {
                    name: "ngsim".into(),
                    description: format!("NGSIM files: {}", names.join(", ")),
                    traffic: Traffic::Recorded(&recs),
                });
            }
            let training = if training_seeds.is_empty() { vec![*seed] } else { training_seeds.clone() };
            if let Some(t) = training.iter().enumerate().find(|(i, t)| training[..*i].contains(t)).map(|x| x.1) {
                anyhow::bail!("--training-seeds: seed {t} is given twice");
            }
            let cfgs: Vec<ShiftConfig> = training
                .iter()
                .map(|&t| ShiftConfig { reactive: *reactive, ..ShiftConfig::full(t, *seed, *episodes) })
                .collect();
            let command = std::env::args()
                .skip(1)
                .map(|a| a.replace(env!("CARGO_MANIFEST_DIR"), "studies"))
                .collect::<Vec<_>>()
                .join(" ");
            let md = run_seeds(&cfgs, &chosen, out, &format!("driving-study {command}"), true)?;
            say(&md)?;
            say(&format!("shift study in {:.1} s; report in {}", start.elapsed().as_secs_f64(), out.display()))
        })(),
        Command::Sweep { models, training_seeds, out, study } => (|| {
            let cfg = eval_cfg(study.run.episodes, study.seed);
            if cfg.episodes == 0 {
                anyhow::bail!("--episodes must be at least 1 (got 0)");
            }
            let start = Instant::now();
            let runs = preset_runs(&study.run.traffic, study.run.replay)?;
            let md = if training_seeds.is_empty() {
                let models = shipped(models, SHIPPED_MODELS, "--models DIR")?;
                crate::sweep::run(&models, out, &runs, &cfg, true)?
            } else {
                let work = tempfile::Builder::new()
                    .prefix("driving-study-sweep-")
                    .tempdir()
                    .context("cannot create a temporary directory for the sweep's blobs")?;
                let seeds: Vec<PipelineConfig> = training_seeds.iter().map(|&s| PipelineConfig::full(s)).collect();
                crate::sweep::run_seeds(&seeds, out, &runs, &cfg, work.path(), true)?
            };
            say(&md)?;
            say(&format!("sweep in {:.1} s; report in {}", start.elapsed().as_secs_f64(), out.display()))
        })(),
        Command::Seeds { out, count, first, family, study } => (|| {
            let (episodes, seed) = (study.run.episodes, study.seed);
            let cfg = eval_cfg(episodes, seed);
            if cfg.episodes == 0 || *count == 0 {
                anyhow::bail!("--episodes and --count must be at least 1 (got {episodes} and {count})");
            }
            let start = Instant::now();
            let runs = preset_runs(&study.run.traffic, study.run.replay)?;
            let seeds: Vec<u64> = (*first..first.saturating_add(*count)).collect();
            // The trained blobs go to a temporary directory, removed on every exit.
            let work = tempfile::Builder::new()
                .prefix("driving-study-seeds-")
                .tempdir()
                .context("cannot create a temporary directory for the seeds' blobs")?;
            let all = crate::seeds::train_and_evaluate(*family, &seeds, &runs, &cfg, work.path(), true);
            let all = all?;
            let md = crate::seeds::markdown(*family, &seeds, &all);
            let title = format!(
                "# Driving tables over training seeds\n\n`driving-study seeds --family {} --count {count} --first {first} --episodes {episodes} --seed {seed}` ({:.0} s)\n\n",
                family.to_possible_value().map_or_else(String::new, |v| v.get_name().to_string()),
                start.elapsed().as_secs_f64()
            );
            std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
            std::fs::write(out.join("seeds.md"), title + &md)?;
            std::fs::write(out.join("seeds.json"), serde_json::to_string_pretty(&crate::seeds::json(&seeds, &all))?)?;
            say(&md)?;
            say(&format!("seed study in {:.1} s; report in {}", start.elapsed().as_secs_f64(), out.display()))?;
            Ok(())
        })(),
        Command::Eval { models, out, ngsim, traffic, replay, episodes, seed } => (|| {
            let cfg = eval_cfg(*episodes, *seed);
            if cfg.episodes == 0 {
                anyhow::bail!("--episodes must be at least 1 (got 0)");
            }
            let recs: Vec<NamedRecording> = ngsim.iter().map(|p| read_ngsim(p)).collect::<Result<_>>()?;
            let mut runs = Vec::new();
            if recs.is_empty() {
                runs = preset_runs(traffic, *replay)?;
            } else {
                runs.extend(replay.modes().iter().map(|&reactive| Run { traffic: Traffic::Recorded(&recs), reactive }));
            }
            report(&shipped(models, SHIPPED_MODELS, "--models DIR")?, out, &runs, &cfg)
        })(),
    };
    mdn_train::cli::exit_code(result)
}
