//! `firmware-sim`: the driving study. `pipeline` runs everything from
//! nothing; `eval` evaluates given models, on built-in traffic or NGSIM files.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use firmware_sim::sim::eval::Traffic;
use firmware_sim::sim::ngsim::Recording;
use firmware_sim::sim::pipeline::{demonstrations, evaluate_and_report, train_models, write_demos, PipelineConfig};
use firmware_sim::sim::traffic::TrafficConfig;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// The committed default weights.
const SHIPPED_MODELS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/models");

#[derive(Parser)]
#[command(
    name = "firmware-sim",
    version,
    about = "Drive the 10 Hz MDN controller firmware on a simulated US-101 highway and reproduce the paper's driving tables",
    long_about = "Runs the no_std controller firmware (the code an ECU runs) against a simulated US-101 highway: \
                  built-in IDM/MOBIL traffic or NGSIM trajectory files. Policies: UALfD (K=10, explained-variance gate), \
                  UALfD2 (unexplained), MDN (K=10), MDN (K=1), RegNet and Safe Mode, all on the same episodes at 100 % and 80 % \
                  density. Writes report.md (Tables 3-4 with the paper's numbers), report.json and PNG figures."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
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
        /// validation rows, stored in mdn_k10.blob.
        #[arg(long, default_value_t = 99.0)]
        percentile: f64,
    },
    /// Evaluate the blobs in a folder (mdn_k10.blob, mdn_k1.blob, regnet.blob); by default the
    /// shipped ones, made by `firmware-sim pipeline --seed 1` (see firmware-sim/models/README.md).
    Eval {
        /// Folder with the three blobs.
        #[arg(long, default_value = SHIPPED_MODELS)]
        models: PathBuf,
        /// Output folder of the report.
        #[arg(long, short, default_value = "eval-out")]
        out: PathBuf,
        /// NGSIM trajectory files (text or CSV layout); default: built-in traffic.
        #[arg(long)]
        ngsim: Vec<PathBuf>,
        /// Episodes per density (500: one collision is 0.2 %; the paper ran 53 and 86).
        #[arg(long, default_value_t = 500)]
        episodes: usize,
        /// Seed of traffic and start times.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Fault-injection campaign: UALfD and Safe Mode on the same episodes under each sensor fault
    /// (NaN dropout, stuck-at, bias, noise, out-of-range, lost frames) and a corrupt or missing
    /// blob at start-up; writes a table of collisions, time in safe mode, NaN commands and reasons.
    Faults {
        /// The UALfD blob.
        #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/models/mdn_k10.blob"))]
        model: PathBuf,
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

fn report(models: &Path, out: &Path, episodes: usize, seed: u64, traffic: &Traffic<'_>) -> Result<()> {
    let start = Instant::now();
    let md = evaluate_and_report(models, out, episodes, seed, traffic, true)?;
    println!("{md}");
    println!(
        "evaluation of 6 policies x 2 densities x {episodes} episodes in {:.1} s; report in {}",
        start.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

fn faults(model: &Path, out: &Path, episodes: usize, seed: u64) -> Result<()> {
    let start = Instant::now();
    let blob = std::fs::read(model).with_context(|| format!("cannot read {}", model.display()))?;
    let rows = firmware_sim::sim::faults::campaign(&blob, episodes, seed);
    let md = firmware_sim::sim::faults::markdown(&rows, episodes);
    std::fs::create_dir_all(out)?;
    let title = format!("# Fault-injection campaign\n\n`firmware-sim faults --episodes {episodes} --seed {seed}`\n\n");
    std::fs::write(out.join("faults.md"), title + &md)?;
    println!("{md}");
    let nan: u64 = rows.iter().map(|r| r.nan_commands).sum();
    println!("campaign in {:.1} s; NaN commands: {nan}; report in {}", start.elapsed().as_secs_f64(), out.display());
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let generated = Traffic::Generated(TrafficConfig { frames: 1500, ..TrafficConfig::default() });
    let result = match &cli.command {
        Command::Pipeline { out, seed, episodes, percentile } => (|| {
            let start = Instant::now();
            let cfg = PipelineConfig {
                eval_episodes: *episodes,
                threshold_percentile: *percentile,
                ..PipelineConfig::full(*seed)
            };
            std::fs::create_dir_all(out)?;
            eprintln!("[1/3] expert demonstrations");
            let (rows, stats) = demonstrations(&cfg, true);
            eprintln!(
                "      {} rows from {} episodes ({} discarded for a collision)",
                stats.rows, stats.episodes, stats.discarded
            );
            write_demos(&out.join("demos.csv"), &rows)?;
            eprintln!("[2/3] training MDN K=10, MDN K=1, RegNet ({:.0} s so far)", start.elapsed().as_secs_f64());
            train_models(&rows, &cfg, &out.join("models"), true)?;
            eprintln!("[3/3] evaluation ({:.0} s so far)", start.elapsed().as_secs_f64());
            report(&out.join("models"), out, cfg.eval_episodes, *seed, &generated)?;
            println!("pipeline finished in {:.1} s", start.elapsed().as_secs_f64());
            Ok(())
        })(),
        Command::Faults { model, out, episodes, seed } => faults(model, out, *episodes, *seed),
        Command::Eval { models, out, ngsim, episodes, seed } => (|| {
            if ngsim.is_empty() {
                return report(models, out, *episodes, *seed, &generated);
            }
            let recs: Vec<Recording> = ngsim
                .iter()
                .map(|p| {
                    let f = std::fs::File::open(p).with_context(|| format!("cannot open {}", p.display()))?;
                    Recording::from_reader(std::io::BufReader::new(f)).with_context(|| p.display().to_string())
                })
                .collect::<Result<_>>()?;
            report(models, out, *episodes, *seed, &Traffic::Recorded(&recs))
        })(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
