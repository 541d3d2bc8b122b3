//! `mdn-train`: train MDNs and the paper's baselines on CSV data, export
//! `mdn-core` weight blobs, inspect them, and predict through `mdn-core`.

use anyhow::{anyhow, bail, Context, Result};
use clap::builder::PossibleValue;
use clap::{Args, Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use mdn_core::blob::ModelKind;
use mdn_train::cli::say;
use mdn_train::data::{open_csv, read_csv, Columns, CsvRows, HeaderRow};
use mdn_train::export::{blob_dims, check_kind, to_blob, to_json};
use mdn_train::model::{Arch, Head};
use mdn_train::predict::{at_input_mean, McOptions, Predictor, RowFailure};
use mdn_train::train::{check_converged, train, validation_split, TrainConfig};
use nalgebra::DMatrix;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "mdn-train",
    version,
    about = "Train Mixture Density Networks and the paper's baselines; export mdn-core weight blobs",
    long_about = "Train Mixture Density Networks (MDN), density networks (MDN with K = 1), squared-loss \
                  regression networks (RegNet) and MC-dropout density networks on CSV data, export them as \
                  mdn-core weight blobs, inspect blobs, and predict through mdn-core's evaluator with the \
                  sampling-free variance decomposition (explained = epistemic, unexplained = aleatoric).\n\n\
                  Every run is reproducible from --seed. Every command that reads a blob takes it as its first \
                  argument.\n\n\
                  Exit codes: 0 on success, also when the reader of standard output closes it early (`| head`); \
                  1 for an error, reported on stderr naming the file and the value; 2 for a usage error (an \
                  unknown option or an unparsable value), reported by the argument parser."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train a model on a CSV file (with a header row) and write its weight blob.
    ///
    /// A run that diverges writes no blob and fails: the kept epoch's validation loss is NaN, infinite or
    /// beyond f32 (|loss| > 3.4e38), or more than 1000 x max(1, |the untrained network's loss|);
    /// so does a network whose output at the input mean is not finite.
    Train(TrainArgs),
    /// Predict every row of a CSV file with a blob: mixture mean, MAP prediction, explained,
    /// unexplained and total variance (per output and summed), as CSV.
    ///
    /// Rows are read, predicted and
    /// written in chunks (constant memory), with a progress bar on a terminal and a summary line
    /// on stderr. On a bad row the error names its line: --out then keeps its old content (the
    /// output goes to a temporary file renamed at the end), standard output has every row before it.
    Predict(PredictArgs),
    /// Print a blob's header, sizes and checksum status.
    ///
    /// It is also evaluated once at its input mean: a blob that gives no finite output there is reported as an error.
    Inspect {
        /// The weight blob.
        blob: PathBuf,
    },
    /// Quantise an f32 blob into a fixed-point blob (format v2) for mdn-core's integer-only
    /// evaluator: i16 weights with a per-output exponent chosen so the i32 accumulator can never
    /// overflow, Q16.16 inputs and means, Q32 variances (formats in docs/fixed-point/README.md).
    /// An f32 ensemble blob becomes a fixed-point ensemble, member by member.
    Quantise {
        /// The f32 weight blob.
        blob: PathBuf,
        /// Output fixed-point blob.
        #[arg(long, short)]
        out: PathBuf,
        /// Calibration data (CSV with a header, the training inputs): reports the share of
        /// normalised inputs that saturate the fixed-point input range.
        #[arg(long)]
        data: Option<PathBuf>,
        #[command(flatten)]
        columns: ColumnArgs,
    },
    /// Pack M network blobs (one shape, one format: all f32 or all fixed point) into one ensemble
    /// blob (format MDNE v1, docs/blob-format.md), which mdn-core and the C API load as a deep
    /// ensemble. Every member is checked as the loader checks it; a member given twice is refused.
    Ensemble {
        /// The member blobs, in order (the first one steers the controller); 1 to 16.
        #[arg(required = true)]
        members: Vec<PathBuf>,
        /// Output ensemble blob.
        #[arg(long, short)]
        out: PathBuf,
    },
    /// Import an MDN trained elsewhere (PyTorch: torch.onnx.export) from ONNX into an f32 blob.
    ///
    /// The graph must have the layout in docs/onnx-import.md: [(x - mean) / std] -> Linear -> tanh ->
    /// Linear -> tanh -> three Linear heads: logits -> softmax; means [* std + mean]; variances
    /// sigma_max * sigmoid(raw) [* std^2]. Linear is Gemm or MatMul + Add; constants and shape
    /// computations are folded; the input may have a (dynamic) batch axis. Any other graph is refused
    /// with the node named and what was expected. Give the statistics here when the graph expects
    /// normalised inputs or gives normalised outputs (not both here and in the graph). Quantise the
    /// blob with `mdn-train quantise` for the integer-only evaluator.
    Import {
        /// The ONNX model (weights inside the file).
        onnx: PathBuf,
        /// Output blob.
        #[arg(long, short)]
        out: PathBuf,
        /// Input means, comma-separated, one per feature (with --input-std).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true, requires = "input_std")]
        input_mean: Option<Vec<f32>>,
        /// Input standard deviations, comma-separated, each > 0.
        #[arg(long, value_delimiter = ',', requires = "input_mean")]
        input_std: Option<Vec<f32>>,
        /// Output means, comma-separated, one per output (with --output-std).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true, requires = "output_std")]
        output_mean: Option<Vec<f32>>,
        /// Output standard deviations, comma-separated, each > 0.
        #[arg(long, value_delimiter = ',', requires = "output_mean")]
        output_std: Option<Vec<f32>>,
    },
    /// Make an Ed25519 key pair for signed blobs: the secret key to --out (a new file, mode 0600,
    /// never overwritten), the public key to --out with .pub appended (the key the ECU compiles in),
    /// and the public key and its key id printed. Keep the secret key offline (docs/signed-blobs.md).
    Keygen {
        /// The secret key file to create.
        #[arg(long, short)]
        out: PathBuf,
    },
    /// Sign a blob (any blob mdn-core reads: f32 or fixed-point network, ensemble, novelty) for
    /// mdn-core's signed loader: an MDNS container with the model version and an Ed25519 signature
    /// over all of it (docs/signed-blobs.md). The secret key file must not be readable by group or
    /// others.
    Sign {
        /// The blob to sign.
        blob: PathBuf,
        /// The secret key file (from `mdn-train keygen`).
        #[arg(long)]
        key: PathBuf,
        /// The model version, a monotonic counter: an ECU refuses versions below the one it stores.
        #[arg(long)]
        model_version: u32,
        /// Output signed blob.
        #[arg(long, short)]
        out: PathBuf,
    },
    /// Check a signed blob as the ECU does: shape, key id, signature, then the model version against
    /// --minimum-version; print what it holds. Exit 1 with the reason when it is refused.
    Verify {
        /// The signed blob.
        signed: PathBuf,
        /// The public key file (`<secret key>.pub` from keygen).
        #[arg(long)]
        public: PathBuf,
        /// The lowest model version accepted (the ECU's stored counter).
        #[arg(long, default_value_t = 0)]
        minimum_version: u32,
    },
    /// Write a blob as JSON: header, normalisation and every layer as a logical matrix
    /// (layout in docs/trainer.md), enough to recompute the forward pass in numpy.
    Export {
        /// The weight blob.
        blob: PathBuf,
        /// Output file (default: standard output).
        #[arg(long, short)]
        out: Option<PathBuf>,
    },
    /// Reproduce the paper's synthetic study (Sec. V): absence of data, heavy noise and composition of
    /// functions on x in [-6, 6]^2; trains MDN K = 10, MDN K = 1 and MC dropout per scenario, writes
    /// heatmaps (PNG), metrics (JSON, markdown, Tables 1-2) and the model blobs to --out.
    Study {
        /// Output folder.
        #[arg(long, short, default_value = "study-out")]
        out: PathBuf,
        /// Seed of data, training and dropout.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Small settings (seconds, for tests): 2000 samples, 21x21 grid, 2 x 64 hidden, 60 epochs.
        #[arg(long)]
        quick: bool,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
    },
    /// Measure training throughput on the paper-sized MDN (7 -> 256 -> 256, K = 10, D = 2, Adam)
    /// with synthetic data.
    Bench {
        /// Training samples.
        #[arg(long, default_value_t = 20_000)]
        samples: usize,
        /// Epochs to time (the median epoch is reported).
        #[arg(long, default_value_t = 3)]
        epochs: usize,
        /// Minibatch size.
        #[arg(long, default_value_t = 128)]
        batch: usize,
        /// Threads each minibatch is split across.
        #[arg(long, default_value_t = 1)]
        threads: usize,
    },
}

/// `--kind`: a model kind the trainer can produce, named as `inspect` and
/// the JSON export name it (`ModelKind::name`, the one mapping).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
struct KindArg(ModelKind);

impl ValueEnum for KindArg {
    fn value_variants<'a>() -> &'a [Self] {
        const KINDS: [KindArg; 4] = [
            KindArg(ModelKind::Mdn),
            KindArg(ModelKind::DensityNet),
            KindArg(ModelKind::RegNet),
            KindArg(ModelKind::McDropout),
        ];
        &KINDS
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        let help = match self.0 {
            ModelKind::Mdn => "Mixture density network with --mixtures components",
            ModelKind::DensityNet => "Density network: an MDN with K = 1",
            ModelKind::RegNet => "Same trunk, linear head, squared loss",
            ModelKind::McDropout => "Density network trained with dropout (keep --keep) for MC-dropout prediction",
            _ => return None,
        };
        Some(PossibleValue::new(self.0.name()).help(help))
    }
}

#[derive(Args)]
struct ColumnArgs {
    /// Input columns by name, comma-separated (default: the first --n-inputs columns).
    #[arg(long, value_delimiter = ',', conflicts_with = "n_inputs")]
    inputs: Option<Vec<String>>,
    /// Number of leading columns that are inputs (used when --inputs is not given).
    #[arg(long)]
    n_inputs: Option<usize>,
    /// The CSV has no header row: every line is data, and the columns are named 1, 2, ... for
    /// --inputs and --outputs. Without it, a first line of numbers only is refused as a missing header.
    #[arg(long)]
    no_header: bool,
}

impl ColumnArgs {
    fn header(&self) -> HeaderRow {
        if self.no_header {
            HeaderRow::Absent
        } else {
            HeaderRow::Present
        }
    }
}

#[derive(Args)]
struct TrainArgs {
    /// Training data: CSV with a header row.
    #[arg(long)]
    data: PathBuf,
    #[command(flatten)]
    columns: ColumnArgs,
    /// Output columns by name, comma-separated (default: every column that is not an input).
    #[arg(long, value_delimiter = ',')]
    outputs: Option<Vec<String>>,
    /// Where to write the weight blob.
    #[arg(long, short)]
    out: PathBuf,
    /// Which kind of model to train (the kind `inspect` shows; `--model` is the old spelling).
    #[arg(long, alias = "model", value_enum, default_value_t = KindArg(ModelKind::Mdn))]
    kind: KindArg,
    /// Mixture components K of an MDN (density and MC-dropout models use 1); at most 4096.
    #[arg(long, default_value_t = 10)]
    mixtures: usize,
    /// Hidden layer widths, two, comma-separated (tanh); each at most 4096.
    #[arg(long, value_delimiter = ',', default_value = "256,256")]
    hidden: Vec<usize>,
    /// Largest component variance σ_max (paper eq. 3), normalised units; stored as f32.
    #[arg(long, default_value_t = 5.0)]
    sigma_max: f64,
    /// Train the paper's −ln(p + ε) form with this ε (e.g. 1e-6) instead of the exact −ln p.
    #[arg(long)]
    nll_epsilon: Option<f64>,
    /// Passes over the training split.
    #[arg(long, default_value_t = 100)]
    epochs: usize,
    /// Minibatch size.
    #[arg(long, default_value_t = 128)]
    batch: usize,
    /// Adam learning rate.
    #[arg(long, default_value_t = 1e-3)]
    lr: f64,
    /// Adam β1.
    #[arg(long, default_value_t = 0.9)]
    beta1: f64,
    /// Adam β2.
    #[arg(long, default_value_t = 0.999)]
    beta2: f64,
    /// Adam ε.
    #[arg(long, default_value_t = 1e-8)]
    adam_eps: f64,
    /// L2 weight decay λ (loss += λ·Σw² over weight matrices); the paper compares 1e-8, 1e-6, 1e-2.
    #[arg(long, default_value_t = 1e-6)]
    weight_decay: f64,
    /// Spectral normalisation: the largest spectral norm each hidden weight matrix may keep
    /// (> 0; e.g. 1). Off by default. DDU-style feature densities train with it.
    #[arg(long)]
    spectral_norm: Option<f64>,
    /// Share of rows held out for validation and early stopping (0 disables both; the divergence
    /// check then uses the training loss).
    #[arg(long, default_value_t = 0.1)]
    val_fraction: f64,
    /// Stop after this many epochs without a better validation loss (0 = never stop early).
    #[arg(long, default_value_t = 20)]
    patience: usize,
    /// Seed of initialisation, split, shuffling and dropout.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Also z-score the outputs (the blob de-normalises, so predictions stay in raw units).
    /// `--normalize-outputs` is the old spelling.
    #[arg(long, alias = "normalize-outputs")]
    normalise_outputs: bool,
    /// Dropout keep probability of the MC-dropout model.
    #[arg(long, default_value_t = 0.8)]
    keep: f64,
    /// Threads each minibatch is split across. Results depend on this number (never on timing),
    /// so keep it fixed to reproduce a blob. On this project's 2-vCPU machines 2 did not pay.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Store a safe-mode threshold in the blob: this percentile (0-100) of ln(summed explained
    /// variance) over the validation rows, evaluated through mdn-core (MDN with K >= 2 only; needs
    /// validation rows, so --val-fraction 0 is refused). Firmware using the blob's threshold
    /// switches to safe mode above it.
    #[arg(long, value_name = "PERCENT")]
    calibrate_percentile: Option<f64>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(Args)]
struct PredictArgs {
    /// The weight blob.
    #[arg(required_unless_present = "model")]
    blob: Option<PathBuf>,
    /// The weight blob, old spelling of the positional BLOB.
    #[arg(long, hide = true, conflicts_with = "blob")]
    model: Option<PathBuf>,
    /// Inputs: CSV with a header row (default: its first columns, as many as the network has inputs).
    #[arg(long)]
    data: PathBuf,
    #[command(flatten)]
    columns: ColumnArgs,
    /// Output CSV (default: standard output).
    #[arg(long, short)]
    out: Option<PathBuf>,
    /// MC-dropout blobs only: stochastic passes T.
    #[arg(long, default_value_t = 50)]
    passes: usize,
    /// MC-dropout blobs only: keep probability.
    #[arg(long, default_value_t = 0.8)]
    keep: f64,
    /// MC-dropout blobs only: seed of the dropout masks.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// No progress bar and no summary line.
    #[arg(long)]
    quiet: bool,
}

fn input_columns(c: &ColumnArgs, default: Option<usize>) -> Result<Columns> {
    Ok(match (&c.inputs, c.n_inputs.or(default)) {
        (Some(names), _) => Columns::Names(names.clone()),
        (None, Some(n)) => Columns::First(n),
        (None, None) => bail!("name the input columns with --inputs or count them with --n-inputs"),
    })
}

/// Rejects option values the trainer cannot use, with the option's name.
fn check_train_args(a: &TrainArgs) -> Result<()> {
    let checks: [(bool, &str); 13] = [
        (a.epochs >= 1, "--epochs must be at least 1"),
        (a.batch >= 1, "--batch must be at least 1"),
        (a.mixtures >= 1, "--mixtures must be at least 1"),
        (a.hidden.iter().all(|&h| h >= 1), "--hidden widths must be at least 1"),
        (a.sigma_max > 0.0 && a.sigma_max.is_finite(), "--sigma-max must be a positive number"),
        (a.keep > 0.0 && a.keep <= 1.0, "--keep must be in (0, 1]"),
        ((0.0..1.0).contains(&a.val_fraction), "--val-fraction must be in [0, 1)"),
        (a.lr > 0.0 && a.weight_decay >= 0.0, "--lr must be > 0 and --weight-decay >= 0"),
        (a.threads >= 1, "--threads must be at least 1"),
        (a.spectral_norm.is_none_or(|c| c > 0.0 && c.is_finite()), "--spectral-norm must be a positive number"),
        (
            a.calibrate_percentile.is_none_or(|p| (0.0..=100.0).contains(&p)),
            "--calibrate-percentile must be in [0, 100]",
        ),
        (
            a.calibrate_percentile.is_none() || (a.kind.0 == ModelKind::Mdn && a.mixtures >= 2),
            "--calibrate-percentile needs an explained variance: use it with --kind mdn and --mixtures >= 2",
        ),
        (
            a.calibrate_percentile.is_none() || a.val_fraction > 0.0,
            "--calibrate-percentile is calibrated on the validation rows: it needs --val-fraction > 0",
        ),
    ];
    match checks.iter().find(|(ok, _)| !ok) {
        Some((_, msg)) => bail!("{msg}"),
        None => Ok(()),
    }
}

fn cmd_train(a: &TrainArgs) -> Result<()> {
    check_train_args(a)?;
    let outputs = a.outputs.clone().map_or(Columns::Rest, Columns::Names);
    let data = read_csv(&a.data, &input_columns(&a.columns, None)?, &outputs, a.columns.header())?;
    if data.y.ncols() == 0 {
        bail!("{}: no output columns", a.data.display());
    }
    let [h1, h2] = <[usize; 2]>::try_from(a.hidden.as_slice())
        .map_err(|_| anyhow!("--hidden takes two widths, comma-separated (e.g. 256,256)"))?;
    let d = data.y.ncols();
    let k = match a.kind.0 {
        ModelKind::Mdn => a.mixtures,
        _ => 1,
    };
    let head = match a.kind.0 {
        ModelKind::RegNet => Head::Linear { d },
        _ => Head::Mixture { k, d, sigma_max: a.sigma_max, epsilon: a.nll_epsilon },
    };
    let arch = Arch { input: data.x.ncols(), hidden: [h1, h2], head };
    blob_dims(&arch).context("the weight blob cannot hold this network")?;
    let config = TrainConfig {
        epochs: a.epochs,
        batch: a.batch,
        lr: a.lr,
        beta1: a.beta1,
        beta2: a.beta2,
        adam_eps: a.adam_eps,
        weight_decay: a.weight_decay,
        val_fraction: a.val_fraction,
        patience: (a.patience > 0).then_some(a.patience),
        seed: a.seed,
        normalise_outputs: a.normalise_outputs,
        dropout_keep: (a.kind.0 == ModelKind::McDropout).then_some(a.keep),
        progress: !a.quiet,
        threads: a.threads,
        spectral_norm: a.spectral_norm,
    };
    let validation_rows = validation_split(&data, &config).0.len();
    if a.calibrate_percentile.is_some() && validation_rows == 0 {
        bail!(
            "--calibrate-percentile: --val-fraction {} of {} rows leaves no validation row",
            a.val_fraction,
            data.x.nrows()
        );
    }
    let start = Instant::now();
    let t = train(arch, &data, &config);
    check_converged(&t).with_context(|| format!("{}: no blob written", a.data.display()))?;
    let note = match a.kind.0 {
        ModelKind::McDropout => format!("mc-dropout keep={}", a.keep),
        _ => format!("mdn-train wd={:e}", a.weight_decay),
    };
    let (bytes, threshold) = match a.calibrate_percentile {
        Some(p) => {
            let (bytes, threshold) = mdn_train::calibrate::calibrated_blob(&t, &data, &note, p)?;
            (bytes, Some((p, threshold)))
        }
        None => (to_blob(&t, &note, None)?, None),
    };
    at_input_mean(&bytes)
        .with_context(|| format!("the trained network is unusable, no blob written to {}", a.out.display()))?;
    std::fs::write(&a.out, &bytes).with_context(|| format!("cannot write {}", a.out.display()))?;
    if let Some((p, threshold)) = threshold {
        say(&format!(
            "safe-mode threshold: ln(explained variance) > {threshold:.4} ({p}th percentile of the {validation_rows} validation rows)"
        ))?;
    }
    let best = t.history[t.best_epoch];
    say(&format!(
        "{}: {} rows ({} in, {} out), {} epochs in {:.1} s, best epoch {} (train loss {:.4}, validation {:.4}); wrote {} ({} bytes)",
        mdn_train::export::kind_of(&t).name(),
        data.x.nrows(),
        data.x.ncols(),
        d,
        t.history.len(),
        start.elapsed().as_secs_f64(),
        t.best_epoch + 1,
        best.train,
        best.val,
        a.out.display(),
        bytes.len()
    ))
}

/// The bytes of the blob at `path`, checked: an f32 blob valid for
/// `mdn-core` or a fixed-point one, whose kind agrees with its sizes.
/// Errors name the file.
/// Reads and checks a network blob (f32 or fixed point); an ensemble blob
/// is refused with its name.
fn load(path: &Path) -> Result<Vec<u8>> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    if mdn_train::ensemble::is_ensemble(&bytes) {
        bail!(
            "{}: an ensemble blob; this command takes one network blob (inspect and quantise take ensembles)",
            path.display()
        );
    }
    check_network(path, bytes)
}

/// Reads and checks a network blob or an ensemble blob (every member's kind).
fn load_network_or_ensemble(path: &Path) -> Result<Vec<u8>> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    if !mdn_train::ensemble::is_ensemble(&bytes) {
        return check_network(path, bytes);
    }
    let e = mdn_core::ensemble::EnsembleBlob::parse(&bytes).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    for (i, m) in e.members().enumerate() {
        check_network(path, m.to_vec()).with_context(|| format!("ensemble member {i}"))?;
    }
    Ok(bytes)
}

fn check_network(path: &Path, bytes: Vec<u8>) -> Result<Vec<u8>> {
    match mdn_core::fixed::QBlob::parse(&bytes) {
        Ok(q) => check_kind(q.header()),
        Err(_) => mdn_train::export::parse(&bytes).map(|_| ()),
    }
    .with_context(|| path.display().to_string())?;
    Ok(bytes)
}

/// A progress bar over `len` bytes on stderr, shown only on a terminal.
fn byte_bar(len: u64, quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("predict [{bar:30}] {bytes}/{total_bytes} {msg} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}

/// Reads, predicts and writes `rows` chunk by chunk into `sink` (CSV with a
/// header); returns the number of rows. On a bad row, every row before it
/// has been written and flushed, and the error names its line.
fn stream_predictions<R: std::io::Read>(
    predictor: &mut Predictor,
    rows: &mut CsvRows<R>,
    data: &Path,
    sink: impl Write,
    bar: &ProgressBar,
) -> Result<u64> {
    let mut w = csv::Writer::from_writer(sink);
    let (mut xs, mut no_outputs, mut lines) = (Vec::new(), Vec::new(), Vec::new());
    let mut written = 0u64;
    loop {
        xs.clear();
        lines.clear();
        let mut failure = None;
        while lines.len() < Predictor::CHUNK {
            match rows.next_row(&mut xs, &mut no_outputs) {
                Ok(true) => lines.push(rows.line()),
                Ok(false) => break,
                Err(e) => {
                    failure = Some(e);
                    break;
                }
            }
        }
        if !lines.is_empty() {
            if written == 0 {
                w.write_record(predictor.header())?;
            }
            let x = DMatrix::from_row_slice(lines.len(), predictor.inputs(), &xs);
            let predicted = predictor.predict(&x).map_err(|e| match e.downcast_ref::<RowFailure>() {
                Some(f) => anyhow!("{}, line {}: {}", data.display(), lines[f.row], f.source),
                None => e.context(data.display().to_string()),
            })?;
            for row in &predicted {
                w.write_record(row.iter().map(|v| format!("{v}")))?;
            }
            written += lines.len() as u64;
            bar.set_position(rows.bytes_read());
        }
        if let Some(e) = failure {
            w.flush()?;
            return Err(e.into());
        }
        if lines.len() < Predictor::CHUNK {
            break;
        }
    }
    if written == 0 {
        bail!("{}: no data rows", data.display());
    }
    w.flush()?;
    Ok(written)
}

fn cmd_predict(a: &PredictArgs) -> Result<()> {
    if !(a.keep > 0.0 && a.keep <= 1.0) {
        bail!("--keep must be in (0, 1]");
    }
    let blob = a.blob.as_ref().or(a.model.as_ref()).context("name the weight blob")?;
    let start = Instant::now();
    let bytes = load(blob)?;
    let mut predictor = Predictor::new(&bytes, McOptions { passes: a.passes, keep: a.keep, seed: a.seed })
        .with_context(|| blob.display().to_string())?;
    let columns = input_columns(&a.columns, Some(predictor.inputs()))?;
    let mut rows = open_csv(&a.data, &columns, &Columns::First(0), a.columns.header())?;
    let bar = byte_bar(std::fs::metadata(&a.data).map_or(0, |m| m.len()), a.quiet);
    let (n, shown) = match &a.out {
        Some(out) if is_device_or_pipe(out) => {
            let file = std::fs::OpenOptions::new()
                .write(true)
                .open(out)
                .with_context(|| format!("cannot open {}", out.display()))?;
            (
                stream_predictions(&mut predictor, &mut rows, &a.data, std::io::BufWriter::new(file), &bar)?,
                out.display().to_string(),
            )
        }
        Some(out) => {
            // Written beside the target and renamed at the end, so an error leaves no half-written file.
            let name = out.file_name().map_or_else(|| "predictions".into(), |n| n.to_string_lossy().into_owned());
            let partial = out.with_file_name(format!(".{name}.partial-{}", std::process::id()));
            let file =
                std::fs::File::create(&partial).with_context(|| format!("cannot create {}", partial.display()))?;
            let result = stream_predictions(&mut predictor, &mut rows, &a.data, std::io::BufWriter::new(file), &bar)
                .and_then(|n| {
                    std::fs::rename(&partial, out).with_context(|| format!("cannot write {}", out.display()))?;
                    Ok(n)
                });
            if result.is_err() {
                std::fs::remove_file(&partial).ok();
            }
            (result?, out.display().to_string())
        }
        None => (
            stream_predictions(&mut predictor, &mut rows, &a.data, std::io::stdout().lock(), &bar)?,
            "standard output".to_string(),
        ),
    };
    bar.finish_and_clear();
    if !a.quiet {
        let s = start.elapsed().as_secs_f64();
        eprintln!(
            "predicted {n} rows of {} with {} in {s:.1} s ({:.0} rows/s); wrote {shown}",
            a.data.display(),
            blob.display(),
            n as f64 / s.max(1e-9)
        );
    }
    Ok(())
}

/// Whether `out` is a device, a pipe or a socket (`/dev/null`, a FIFO):
/// written in place, since renaming a file over it would replace the device
/// with a regular file, and there is no old content to keep.
fn is_device_or_pipe(out: &Path) -> bool {
    std::fs::metadata(out).is_ok_and(|m| !m.is_file() && !m.is_dir())
}

/// Writes `bytes` to `out` through a temporary file beside it, renamed at
/// the end: an error leaves `out` as it was. A device or pipe is written in
/// place ([`is_device_or_pipe`]).
fn write_whole(out: &Path, bytes: &[u8]) -> Result<()> {
    if is_device_or_pipe(out) {
        return std::fs::write(out, bytes).with_context(|| format!("cannot write {}", out.display()));
    }
    let name = out.file_name().map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let partial = out.with_file_name(format!(".{name}.partial-{}", std::process::id()));
    let result = std::fs::write(&partial, bytes).and_then(|()| std::fs::rename(&partial, out));
    if result.is_err() {
        std::fs::remove_file(&partial).ok();
    }
    result.with_context(|| format!("cannot write {}", out.display()))
}

fn cmd_ensemble(members: &[PathBuf], out: &Path) -> Result<()> {
    let blobs = members.iter().map(|m| load(m)).collect::<Result<Vec<_>>>()?;
    let refs: Vec<&[u8]> = blobs.iter().map(Vec::as_slice).collect();
    let packed = mdn_train::ensemble::pack(&refs).map_err(|e| {
        // Name the member's file, not only its index.
        let text = e.to_string();
        let file = (0..members.len()).find(|i| text.starts_with(&format!("ensemble member {i}:")));
        match file {
            Some(i) => anyhow!("{}: {text}", members[i].display()),
            None => e,
        }
    })?;
    write_whole(out, &packed)?;
    say(&format!("wrote {} ({} bytes): an ensemble of {} members", out.display(), packed.len(), members.len()))
}

fn cmd_quantise(path: &Path, out: &Path, data: Option<&PathBuf>, columns: &ColumnArgs) -> Result<()> {
    let bytes = load_network_or_ensemble(path)?;
    let ensemble = mdn_train::ensemble::is_ensemble(&bytes);
    let inputs = if ensemble {
        let e = mdn_core::ensemble::EnsembleBlob::parse(&bytes).map_err(|e| anyhow!("{}: {e}", path.display()))?;
        e.dims().input as usize
    } else {
        mdn_train::export::parse(&bytes).with_context(|| path.display().to_string())?.header().dims.input as usize
    };
    let calibration = match data {
        Some(d) => {
            Some(read_csv(d, &input_columns(columns, Some(inputs))?, &Columns::Names(vec![]), columns.header())?.x)
        }
        None => None,
    };
    if ensemble {
        let (q, reports) =
            mdn_train::ensemble::quantise(&bytes, calibration.as_ref()).with_context(|| path.display().to_string())?;
        write_whole(out, &q)?;
        say(&format!(
            "wrote {} ({} bytes): a fixed-point ensemble of {} members",
            out.display(),
            q.len(),
            reports.len()
        ))?;
        for (i, r) in reports.iter().enumerate() {
            let saturated =
                r.saturated_inputs.map_or(String::new(), |s| format!(", {:.4} % of inputs saturate", 100.0 * s));
            say(&format!("member {i}: weight exponents per layer (min, max): {:?}{saturated}", r.exponents))?;
        }
        return Ok(());
    }
    let (q, report) =
        mdn_train::quantise::quantise(&bytes, calibration.as_ref()).with_context(|| path.display().to_string())?;
    write_whole(out, &q)?;
    say(&format!(
        "wrote {} ({} bytes, {:.1} % of the f32 blob); weight exponents per layer (min, max): {:?}",
        out.display(),
        q.len(),
        100.0 * q.len() as f64 / bytes.len() as f64,
        report.exponents
    ))?;
    if let Some(s) = report.saturated_inputs {
        say(&format!("calibration: {:.4} % of the normalised inputs saturate the Q3.12 range (|z| >= 8)", 100.0 * s))?;
    }
    Ok(())
}

/// The lines `inspect` prints for any blob: file, format, kind, network.
fn inspect_head(path: &Path, bytes: &[u8], format: &str, h: &mdn_core::blob::Header) -> Result<()> {
    let d = h.dims;
    say(&format!("file:        {} ({} bytes)", path.display(), bytes.len()))?;
    say(&format!("format:      {format}"))?;
    say(&format!("kind:        {}", h.meta.kind.name()))?;
    say(&format!(
        "network:     {} -> {} -> {} (tanh) -> K = {} components, D = {} outputs",
        d.input, d.hidden1, d.hidden2, d.mixtures, d.outputs
    ))
}

fn cmd_inspect(path: &Path) -> Result<()> {
    let bytes = load_network_or_ensemble(path)?;
    if mdn_train::ensemble::is_ensemble(&bytes) {
        return inspect_ensemble(path, &bytes);
    }
    if let Ok(q) = mdn_core::fixed::QBlob::parse(&bytes) {
        let h = q.header();
        let format = format!("mdn-core fixed-point blob v{}, checksum OK", mdn_core::blob::FIXED_FORMAT_VERSION);
        inspect_head(path, &bytes, &format, h)?;
        let sigma = q.sigma_max_q16();
        say(&format!("sigma_max:   {} (Q16 {sigma})", mdn_core::fixed::q16_to_f64(sigma)))?;
        match q.safe_threshold_q32() {
            Some(t) => {
                let t = mdn_core::fixed::q32_to_f64(t);
                say(&format!("threshold:   explained variance > {t:e} (ln {:.4})", t.ln()))?
            }
            None => say("threshold:   none")?,
        }
        say(&format!("seed:        {}", h.meta.seed))?;
        return say(&format!("note:        {}", h.meta.note.as_str()));
    }
    let blob = mdn_train::export::parse(&bytes).with_context(|| path.display().to_string())?;
    let h = blob.header();
    let n = bytes.len();
    let crc = u32::from_le_bytes([bytes[n - 4], bytes[n - 3], bytes[n - 2], bytes[n - 1]]);
    let format = format!("mdn-core weight blob v{}, checksum OK (CRC-32 {crc:#010x})", mdn_core::blob::FORMAT_VERSION);
    inspect_head(path, &bytes, &format, h)?;
    say(&format!("parameters:  {}", h.dims.parameters().unwrap_or(0)))?;
    say(&format!("sigma_max:   {}", h.sigma_max))?;
    match h.safe_threshold {
        Some(t) => say(&format!("threshold:   ln(explained variance) > {t}"))?,
        None => say("threshold:   none")?,
    }
    say(&format!("seed:        {}", h.meta.seed))?;
    say(&format!("data hash:   {:016x}", h.meta.data_hash))?;
    say(&format!("note:        {}", h.meta.note.as_str()))?;
    at_input_mean(&bytes).with_context(|| format!("{}: well-formed but unusable", path.display()))?;
    say("output:      finite at the input mean")
}

fn inspect_ensemble(path: &Path, bytes: &[u8]) -> Result<()> {
    let e = mdn_core::ensemble::EnsembleBlob::parse(bytes).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let d = e.dims();
    say(&format!("file:        {} ({} bytes)", path.display(), bytes.len()))?;
    say(&format!(
        "format:      mdn-core ensemble blob v{}, checksum OK; {} members, blob format v{}",
        mdn_core::ensemble::ENSEMBLE_FORMAT_VERSION,
        e.len(),
        e.format_version()
    ))?;
    say(&format!(
        "network:     {} -> {} -> {} (tanh) -> K = {} components, D = {} outputs",
        d.input, d.hidden1, d.hidden2, d.mixtures, d.outputs
    ))?;
    for (i, m) in e.members().enumerate() {
        let h = match mdn_core::Blob::parse(m) {
            Ok(b) => *b.header(),
            Err(_) => *mdn_core::fixed::QBlob::parse(m).map_err(|e| anyhow!("member {i}: {e}"))?.header(),
        };
        say(&format!(
            "member {i}:    {} bytes, kind {}, seed {}, data hash {:016x}, note {}",
            m.len(),
            h.meta.kind.name(),
            h.meta.seed,
            h.meta.data_hash,
            h.meta.note.as_str()
        ))?;
    }
    Ok(())
}

/// The statistics given on the command line for `import`.
struct GivenStats<'a> {
    input: (&'a Option<Vec<f32>>, &'a Option<Vec<f32>>),
    output: (&'a Option<Vec<f32>>, &'a Option<Vec<f32>>),
}

fn cmd_import(onnx: &Path, out: &Path, given: GivenStats<'_>) -> Result<()> {
    use mdn_train::data::Normaliser;
    let start = std::time::Instant::now();
    let bytes = std::fs::read(onnx).with_context(|| format!("cannot read {}", onnx.display()))?;
    let norm = |(m, s): (&Option<Vec<f32>>, &Option<Vec<f32>>)| {
        m.as_ref().zip(s.as_ref()).map(|(m, s)| Normaliser { mean: m.clone(), std: s.clone() })
    };
    let normalisation = mdn_train::onnx::Normalisation { input: norm(given.input), output: norm(given.output) };
    let m = mdn_train::onnx::import(&bytes, &normalisation).with_context(|| onnx.display().to_string())?;
    let p = &m.provenance;
    // The note holds 32 bytes: the opset and producer; the file is its hash (the blob's data hash).
    let blob = m.to_blob(&format!("onnx opset {} {}", p.opset, p.producer))?;
    mdn_train::predict::at_input_mean(&blob).with_context(|| format!("{}: the imported network", onnx.display()))?;
    write_whole(out, &blob)?;
    let ms = start.elapsed().as_secs_f64() * 1e3;
    let mdn_train::model::Head::Mixture { k, d, sigma_max, .. } = m.arch.head else {
        return Err(anyhow!("the importer made a network without a mixture head"));
    };
    say(&format!(
        "{}: {} (opset {}, {}, {} nodes): {} -> {} -> {} tanh, K = {k}, D = {d}, sigma_max {}; \
         {}; wrote {} ({} bytes) in {ms:.1} ms",
        onnx.display(),
        p.producer,
        p.opset,
        if p.batch { "batch axis" } else { "single row" },
        p.nodes,
        m.arch.input,
        m.arch.hidden[0],
        m.arch.hidden[1],
        sigma_max as f32,
        [normalisation.input.is_some(), normalisation.output.is_some()]
            .iter()
            .zip(p.graph_statistics)
            .zip(["input", "output"])
            .map(|((&given, graph), what)| match (given, graph) {
                (true, _) => format!("{what} statistics from the command line"),
                (false, true) => format!("{what} statistics from the graph"),
                (false, false) => format!("no {what} statistics (the identity)"),
            })
            .collect::<Vec<_>>()
            .join(", "),
        out.display(),
        blob.len(),
    ))
}

fn cmd_export(path: &Path, out: &Option<PathBuf>) -> Result<()> {
    let bytes = load(path)?;
    let json = serde_json::to_string_pretty(&to_json(&bytes).with_context(|| path.display().to_string())?)?;
    match out {
        Some(o) => std::fs::write(o, json).with_context(|| format!("cannot write {}", o.display()))?,
        None => say(&json)?,
    }
    Ok(())
}

fn cmd_keygen(out: &Path) -> Result<()> {
    use mdn_train::signing::{hex, write_public, SecretKey};
    let public_path = PathBuf::from(format!("{}.pub", out.display()));
    if public_path.exists() {
        bail!("{}: exists already; keygen does not overwrite a key", public_path.display());
    }
    let key = SecretKey::generate()?;
    key.write_new(out)?;
    let public = key.public();
    write_public(&public_path, &public)?;
    say(&format!("wrote the secret key {} (mode 0600) and the public key {}", out.display(), public_path.display()))?;
    say(&format!("public key {} (key id {})", hex(&public), hex(&public[..mdn_core::signed::KEY_ID_LEN])))
}

fn cmd_sign(blob: &Path, key: &Path, model_version: u32, out: &Path) -> Result<()> {
    use mdn_train::signing::{blob_format, hex, SecretKey};
    let bytes = std::fs::read(blob).with_context(|| format!("cannot read {}", blob.display()))?;
    let format = blob_format(blob, &bytes)?;
    let key = SecretKey::read(key)?;
    let signed = key.sign(&bytes, model_version).with_context(|| blob.display().to_string())?;
    write_whole(out, &signed)?;
    let public = key.public();
    say(&format!(
        "wrote {} ({} bytes): {format}, model version {model_version}, signed by key id {}",
        out.display(),
        signed.len(),
        hex(&public[..mdn_core::signed::KEY_ID_LEN])
    ))
}

fn cmd_verify(signed: &Path, public: &Path, minimum_version: u32) -> Result<()> {
    use mdn_train::signing::{blob_format, hex, read_public, SigningError};
    let bytes = std::fs::read(signed).with_context(|| format!("cannot read {}", signed.display()))?;
    let key = read_public(public)?;
    let v = mdn_core::signed::verify(&bytes, &key, minimum_version)
        .map_err(|error| SigningError::Signed { path: signed.to_path_buf(), error })?;
    let format = blob_format(signed, v.blob)?;
    say(&format!(
        "{}: signature valid (key id {}), model version {} (minimum {minimum_version}); holds a {format} of {} bytes",
        signed.display(),
        hex(&key.key_id()),
        v.model_version,
        v.blob.len()
    ))
}

fn cmd_bench(samples: usize, epochs: usize, batch: usize, threads: usize) -> Result<()> {
    let report = mdn_train::train::throughput(samples, epochs, batch, threads);
    say(&format!(
        "training throughput, paper-sized MDN (7 -> 256 -> 256, K = 10, D = 2), Adam, batch {batch}, {samples} samples, \
         {threads} thread(s): median epoch {:.3} s = {:.0} samples/s (epochs: {})",
        report.median_epoch_s,
        samples as f64 / report.median_epoch_s,
        report.epoch_s.iter().map(|s| format!("{s:.3}")).collect::<Vec<_>>().join(", ")
    ))?;
    Ok(())
}

fn cmd_study(out: &std::path::Path, seed: u64, quick: bool, quiet: bool) -> Result<()> {
    let config =
        if quick { mdn_train::study::StudyConfig::quick(seed) } else { mdn_train::study::StudyConfig::full(seed) };
    let report = mdn_train::study::run(&config, out, !quiet)?;
    say(&format!(
        "study written to {} in {:.1} s: metrics.md, metrics.json, {} figures, models/",
        out.display(),
        report["elapsed_s"].as_f64().unwrap_or(0.0),
        report["figures"].as_array().map_or(0, |f| f.len())
    ))?;
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Train(a) => cmd_train(a),
        Command::Predict(a) => cmd_predict(a),
        Command::Inspect { blob } => cmd_inspect(blob),
        Command::Export { blob, out } => cmd_export(blob, out),
        Command::Import { onnx, out, input_mean, input_std, output_mean, output_std } => {
            cmd_import(onnx, out, GivenStats { input: (input_mean, input_std), output: (output_mean, output_std) })
        }
        Command::Ensemble { members, out } => cmd_ensemble(members, out),
        Command::Keygen { out } => cmd_keygen(out),
        Command::Sign { blob, key, model_version, out } => cmd_sign(blob, key, *model_version, out),
        Command::Verify { signed, public, minimum_version } => cmd_verify(signed, public, *minimum_version),
        Command::Quantise { blob, out, data, columns } => cmd_quantise(blob, out, data.as_ref(), columns),
        Command::Study { out, seed, quick, quiet } => cmd_study(out, *seed, *quick, *quiet),
        Command::Bench { samples, epochs, batch, threads } => cmd_bench(*samples, *epochs, *batch, *threads),
    };
    mdn_train::cli::exit_code(result)
}
