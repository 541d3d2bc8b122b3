//! The mdn-core side of `scripts/compare_onnxruntime.py`: evaluates and times
//! the paper-shaped network (7 → 256 → 256, K = 10, D = 2) of a blob, so that
//! the script can compare it with onnxruntime in the same run.
//!
//! ```text
//! host_timing eval  BLOB INPUTS OUTPUTS             # every row: 56 f32 out (NaN row on error)
//! host_timing batch1 BLOB INPUTS ISA [MILLIS]       # median µs of one inference (first row)
//! host_timing grid  BLOB INPUTS ISA THREADS [REPS]  # median ms for all rows
//! ```
//!
//! `INPUTS` holds rows of 7 little-endian f32 (raw features); `OUTPUTS` gets
//! per row π[10], μ[10][2], Σ[10][2], mean[2], explained[2], unexplained[2].
//! `ISA` is `scalar` or `avx2` (AVX2 on a processor without it runs the
//! scalar kernels; `batch1` and `grid` print which ran). Each line printed is
//! `key value`, for the script to read.
use anyhow::{anyhow, bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use mdn_core::__kernels::{evaluate_with, Isa};
use mdn_core::{PaperNetwork, Prediction, Scratch};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const OUT: usize = 10 + 20 + 20 + 6;

/// Evaluates and times mdn-core's paper-shaped network for
/// scripts/compare_onnxruntime.py; prints `key value` lines.
#[derive(Parser)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Every row of INPUTS: 56 f32 into OUTPUTS (a NaN row on an evaluation error).
    Eval {
        /// The blob (7 → 256 → 256, K = 10, D = 2).
        blob: PathBuf,
        /// Rows of 7 little-endian f32 (raw features).
        inputs: PathBuf,
        /// Written: per row π[10], μ[10][2], Σ[10][2], mean[2], explained[2], unexplained[2].
        outputs: PathBuf,
    },
    /// Median µs of one inference of the first row.
    Batch1 {
        /// The blob.
        blob: PathBuf,
        /// Rows of 7 little-endian f32.
        inputs: PathBuf,
        /// The kernels.
        isa: IsaName,
        /// Sampling time [ms].
        #[arg(default_value_t = 1000)]
        millis: u64,
    },
    /// Median ms for all rows on THREADS threads.
    Grid {
        /// The blob.
        blob: PathBuf,
        /// Rows of 7 little-endian f32.
        inputs: PathBuf,
        /// The kernels.
        isa: IsaName,
        /// Threads (at least 1).
        threads: usize,
        /// Timed repetitions after one warm-up.
        #[arg(default_value_t = 5)]
        reps: usize,
    },
}

/// The kernels to run.
#[derive(Clone, Copy, ValueEnum)]
enum IsaName {
    /// Portable scalar kernels.
    Scalar,
    /// AVX2 kernels (the scalar ones on a processor without AVX2).
    Avx2,
}

fn read_rows(path: &Path) -> Result<Vec<[f32; 7]>> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    if bytes.is_empty() || bytes.len() % 28 != 0 {
        bail!("{}: {} bytes are not rows of 7 f32 (28 bytes each)", path.display(), bytes.len());
    }
    Ok(bytes
        .chunks_exact(28)
        .map(|r| std::array::from_fn(|i| f32::from_le_bytes([0, 1, 2, 3].map(|b| r[4 * i + b]))))
        .collect())
}

fn load(path: &Path) -> Result<Box<PaperNetwork>> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut net = Box::new(PaperNetwork::zeroed());
    net.load_into(&bytes).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    Ok(net)
}

fn isa(name: IsaName) -> Isa {
    let isa = match name {
        IsaName::Scalar => Isa::Scalar,
        IsaName::Avx2 => Isa::Avx2,
    };
    if !isa.is_available() {
        eprintln!("{isa:?} is not available on this processor: the scalar kernels run");
    }
    isa
}

fn flat(p: &Prediction<10, 2>) -> [f32; OUT] {
    let u = &p.uncertainty;
    let m = &p.mixture;
    let mut v = [0.0; OUT];
    let parts: [&[f32]; 6] =
        [&m.weights, m.means.as_flattened(), m.variances.as_flattened(), &u.mean, &u.explained, &u.unexplained];
    for (d, s) in v.iter_mut().zip(parts.into_iter().flatten()) {
        *d = *s;
    }
    v
}

/// The upper median of `v` (not empty).
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<()> {
    match Cli::parse().command {
        Command::Eval { blob, inputs, outputs } => {
            let net = load(&blob)?;
            let mut scratch = Scratch::new();
            let mut out = Vec::new();
            for x in read_rows(&inputs)? {
                let row = net.evaluate(&x, &mut scratch).map_or([f32::NAN; OUT], |p| flat(&p));
                out.extend(row.iter().flat_map(|v| v.to_le_bytes()));
            }
            std::fs::write(&outputs, out).with_context(|| format!("cannot write {}", outputs.display()))?;
        }
        Command::Batch1 { blob, inputs, isa: name, millis } => {
            let net = load(&blob)?;
            let x = read_rows(&inputs)?[0];
            let isa = isa(name);
            let mut scratch = Scratch::new();
            let mut run = |n: usize| {
                let t = Instant::now();
                for _ in 0..n {
                    black_box(evaluate_with(&net, isa, black_box(&x), &mut scratch).ok());
                }
                t.elapsed().as_secs_f64() / n as f64
            };
            run(20_000); // warm-up: caches, branch predictors, clock
            let (start, mut samples) = (Instant::now(), Vec::new());
            while start.elapsed() < Duration::from_millis(millis) || samples.len() < 20 {
                samples.push(run(200));
            }
            println!("isa {:?}", if isa.is_available() { isa } else { Isa::Scalar });
            println!("samples {}", samples.len());
            println!("median_us {:.4}", median(samples) * 1e6);
        }
        Command::Grid { blob, inputs, isa: name, threads, reps } => {
            if threads == 0 || reps == 0 {
                bail!("threads and reps must be at least 1 (got {threads} and {reps})");
            }
            let net = load(&blob)?;
            let rows = read_rows(&inputs)?;
            let isa = isa(name);
            let chunk = rows.len().div_ceil(threads);
            let mut sink = vec![0.0f32; rows.len()];
            let mut once = || {
                let t = Instant::now();
                std::thread::scope(|s| {
                    for (xs, out) in rows.chunks(chunk).zip(sink.chunks_mut(chunk)) {
                        let net = &net;
                        s.spawn(move || {
                            let mut scratch = Scratch::new();
                            for (x, o) in xs.iter().zip(out) {
                                *o = evaluate_with(net, isa, x, &mut scratch)
                                    .map_or(f32::NAN, |p| p.uncertainty.explained_sum());
                            }
                        });
                    }
                });
                t.elapsed().as_secs_f64()
            };
            once();
            let samples: Vec<f64> = (0..reps).map(|_| once()).collect();
            black_box(&sink);
            println!("isa {:?}", if isa.is_available() { isa } else { Isa::Scalar });
            println!("rows {}", rows.len());
            println!("threads {threads}");
            println!("median_ms {:.4}", median(samples) * 1e3);
        }
    }
    Ok(())
}
