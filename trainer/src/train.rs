//! The training loop: seeded shuffling, minibatches, Adam, L2 weight decay,
//! a validation split and early stopping on the validation loss (NLL for
//! mixtures, MSE for RegNet).

use crate::data::{Dataset, Normaliser};
use crate::loss;
use crate::model::{forward, forward_backward, Arch, Head, Params, Workspace};
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::DMatrix;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};

/// Everything that controls a training run. The defaults are the CLI's.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainConfig {
    /// Passes over the training split.
    pub epochs: usize,
    /// Minibatch size.
    pub batch: usize,
    /// Adam learning rate.
    pub lr: f64,
    /// Adam β1.
    pub beta1: f64,
    /// Adam β2.
    pub beta2: f64,
    /// Adam ε.
    pub adam_eps: f64,
    /// L2 weight decay λ: the loss gets `λ · Σ w²` over the weight matrices.
    pub weight_decay: f64,
    /// Share of the rows held out for validation (0 = none).
    pub val_fraction: f64,
    /// Stop after this many epochs without a better validation loss.
    pub patience: Option<usize>,
    /// Seed of initialisation, split, shuffling and dropout masks.
    pub seed: u64,
    /// z-score the outputs too (the blob then de-normalises).
    pub normalise_outputs: bool,
    /// Dropout keep probability on both hidden layers (MC dropout).
    pub dropout_keep: Option<f64>,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Threads each minibatch is split across (results depend on this
    /// number, never on timing).
    pub threads: usize,
    /// Spectral normalisation (Miyato et al. 2018): the largest spectral
    /// norm (> 0) each hidden layer's weight matrix may keep. After every
    /// step a matrix whose power-iteration estimate exceeds it is scaled down
    /// to it, and the kept epoch's matrices are scaled exactly (by their
    /// largest singular value), so the bound holds for the exported network.
    /// `None`: no normalisation (and no change to any other draw).
    pub spectral_norm: Option<f64>,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            epochs: 100,
            batch: 128,
            lr: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            adam_eps: 1e-8,
            weight_decay: 1e-6,
            val_fraction: 0.1,
            patience: Some(20),
            seed: 1,
            normalise_outputs: false,
            dropout_keep: None,
            progress: false,
            threads: 1,
            spectral_norm: None,
        }
    }
}

/// Losses after one epoch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpochLoss {
    /// Mean training loss over the epoch's minibatches (weight decay included).
    pub train: f64,
    /// Validation loss (no weight decay, no dropout); the training loss when
    /// there is no validation split.
    pub val: f64,
}

/// A trained model and how it got there.
#[derive(Clone, Debug, PartialEq)]
pub struct Trained {
    /// Sizes and head.
    pub arch: Arch,
    /// The parameters of the best epoch.
    pub params: Params<f32>,
    /// Input statistics.
    pub input_norm: Normaliser,
    /// Output statistics (identity unless outputs were normalised).
    pub output_norm: Normaliser,
    /// Loss per epoch run.
    pub history: Vec<EpochLoss>,
    /// Index of the epoch whose parameters were kept.
    pub best_epoch: usize,
    /// Validation loss of the initial parameters (the training rows' loss
    /// when there is no validation split): the reference of [`check_converged`].
    pub untrained_val: f64,
    /// The configuration used.
    pub config: TrainConfig,
    /// Hash of the training data.
    pub data_hash: u64,
}

/// Adam's moment estimates.
struct Adam {
    m: Params<f32>,
    v: Params<f32>,
    t: i32,
}

impl Adam {
    fn step(&mut self, p: &mut Params<f32>, g: &Params<f32>, c: &TrainConfig) {
        self.t += 1;
        let (b1, b2) = (c.beta1 as f32, c.beta2 as f32);
        let c1 = 1.0 - b1.powi(self.t);
        let c2 = 1.0 - b2.powi(self.t);
        let (lr, eps) = (c.lr as f32, c.adam_eps as f32);
        let (step, inv_c2) = (lr / c1, 1.0 / c2);
        for (((p, g), m), v) in
            p.blocks.iter_mut().zip(&g.blocks).zip(self.m.blocks.iter_mut()).zip(self.v.blocks.iter_mut())
        {
            let slices = (p.as_mut_slice(), g.as_slice(), m.as_mut_slice(), v.as_mut_slice());
            for (((p, &g), m), v) in slices.0.iter_mut().zip(slices.1).zip(slices.2.iter_mut()).zip(slices.3.iter_mut())
            {
                *m = b1 * *m + (1.0 - b1) * g;
                *v = b2 * *v + (1.0 - b2) * g * g;
                *p -= step * *m / ((*v * inv_c2).sqrt() + eps);
            }
        }
    }
}

/// One thread's share of every minibatch: its workspaces (one per part size
/// seen, made in the first epoch), its dropout RNG, and its last result.
struct Shard {
    spaces: Vec<Workspace<f32>>,
    rng: StdRng,
    loss: f64,
    rows: usize,
    last: usize,
}

/// Index of the workspace for `rows` rows, made on first use.
fn space_for(spaces: &mut Vec<Workspace<f32>>, arch: &Arch, rows: usize) -> usize {
    spaces.iter().position(|w| w.rows() == rows).unwrap_or_else(|| {
        spaces.push(Workspace::new(arch, rows));
        spaces.len() - 1
    })
}

/// Forward and backward pass of one minibatch, split into contiguous parts
/// computed on `shards.len()` threads; `grad` receives the row-weighted mean
/// of their gradients. Deterministic: the split and the summation order
/// depend only on the batch, never on thread timing.
#[allow(clippy::too_many_arguments)]
fn parallel_step(
    arch: &Arch,
    params: &Params<f32>,
    config: &TrainConfig,
    x: &DMatrix<f32>,
    y: &DMatrix<f32>,
    rows: &[usize],
    shards: &mut [Shard],
    grad: &mut Params<f32>,
) -> f64 {
    let parts = shards.len();
    let (base, extra) = (rows.len() / parts, rows.len() % parts);
    let work = |p: usize, shard: &mut Shard| {
        let start = p * base + p.min(extra);
        let part = &rows[start..start + base + usize::from(p < extra)];
        shard.rows = part.len();
        if part.is_empty() {
            return;
        }
        shard.last = space_for(&mut shard.spaces, arch, part.len());
        let w = &mut shard.spaces[shard.last];
        gather(x, part, &mut w.x);
        gather(y, part, &mut w.y);
        w.set_dropout(config.dropout_keep, &mut shard.rng);
        shard.loss = forward_backward(params, &arch.head, config.weight_decay, w);
    };
    join_all(shards, 0, &work);
    let total = rows.len() as f64;
    let mut loss = 0.0;
    // Shard 0 always has rows (it gets the first share of a non-empty batch).
    for (i, shard) in shards.iter().enumerate().filter(|(_, s)| s.rows > 0) {
        let share = shard.rows as f64 / total;
        loss += share * shard.loss;
        for (dst, src) in grad.blocks.iter_mut().zip(&shard.spaces[shard.last].grad.blocks) {
            let (dst, src, share) = (dst.as_mut_slice(), src.as_slice(), share as f32);
            if i == 0 {
                dst.iter_mut().zip(src).for_each(|(d, &s)| *d = share * s);
            } else {
                dst.iter_mut().zip(src).for_each(|(d, &s)| *d += share * s);
            }
        }
    }
    loss
}

/// Runs `f(index, shard)` for every shard, in parallel by recursive
/// `rayon::join` (no allocation per call).
fn join_all<F: Fn(usize, &mut Shard) + Sync>(shards: &mut [Shard], first: usize, f: &F) {
    match shards.len() {
        0 => {}
        1 => f(first, &mut shards[0]),
        n => {
            let (a, b) = shards.split_at_mut(n / 2);
            rayon::join(|| join_all(a, first, f), || join_all(b, first + n / 2, f));
        }
    }
}

/// Copies rows `rows` of `src` into the first `rows.len()` rows of `dst`.
fn gather(src: &DMatrix<f32>, rows: &[usize], dst: &mut DMatrix<f32>) {
    for c in 0..src.ncols() {
        for (i, &r) in rows.iter().enumerate() {
            dst[(i, c)] = src[(r, c)];
        }
    }
}

/// Mean loss of `params` over `rows` (no dropout, no weight decay).
pub fn evaluate_loss(arch: &Arch, params: &Params<f32>, x: &DMatrix<f32>, y: &DMatrix<f32>, rows: &[usize]) -> f64 {
    const CHUNK: usize = 1024;
    let mut total = 0.0;
    let mut buf = Vec::new();
    let mut ws: Option<Workspace<f32>> = None;
    for chunk in rows.chunks(CHUNK) {
        let w = match &mut ws {
            Some(w) if w.rows() == chunk.len() => w,
            _ => ws.insert(Workspace::new(arch, chunk.len())),
        };
        gather(x, chunk, &mut w.x);
        gather(y, chunk, &mut w.y);
        forward(params, w);
        total += loss::loss_and_grad(&arch.head, &w.out, &w.y, None, &mut buf) * chunk.len() as f64;
    }
    total / rows.len().max(1) as f64
}

/// The validation and training rows [`train`] uses for `data`: a seeded
/// shuffle, the first `val_fraction` of it held out (at least one row is
/// always left for training). With [`Dataset::groups`], whole groups are
/// shuffled and held out until they hold at least `val_fraction` of the
/// rows (at least one group is left for training): rows of one recording,
/// 10 Hz apart and nearly alike, never sit on both sides.
pub fn validation_split(data: &Dataset, config: &TrainConfig) -> (Vec<usize>, Vec<usize>) {
    split_rows(data, config, &mut StdRng::seed_from_u64(config.seed))
}

fn split_rows(data: &Dataset, config: &TrainConfig, rng: &mut StdRng) -> (Vec<usize>, Vec<usize>) {
    let n = data.x.nrows();
    let wanted = if n >= 2 { ((n as f64 * config.val_fraction).round() as usize).min(n - 1) } else { 0 };
    if data.groups.len() != n || data.groups.is_empty() {
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(rng);
        let train = order.split_off(wanted);
        return (order, train);
    }
    let mut ids: Vec<u64> = data.groups.clone();
    ids.sort_unstable();
    ids.dedup();
    ids.shuffle(rng);
    let (mut held, mut count) = (std::collections::HashSet::new(), 0usize);
    for id in ids.iter().take(ids.len().saturating_sub(1)) {
        if count >= wanted {
            break;
        }
        held.insert(*id);
        count += data.groups.iter().filter(|g| *g == id).count();
    }
    (0..n).partition(|&r| held.contains(&data.groups[r]))
}

/// Trains `arch` on `data` (which must have outputs matching the head).
///
/// # Panics
/// If `data` has groups but not one per row, or a different number of input or output columns than `arch`
/// (the CLI checks this first and reports it as an error).
pub fn train(arch: Arch, data: &Dataset, config: &TrainConfig) -> Trained {
    assert_eq!(data.x.ncols(), arch.input, "input columns");
    assert_eq!(data.y.ncols(), arch.head.outputs(), "output columns");
    assert!(data.groups.is_empty() || data.groups.len() == data.x.nrows(), "one group per row");
    let mut rng = StdRng::seed_from_u64(config.seed);
    let (val_rows, mut train_rows) = split_rows(data, config, &mut rng);
    let val_rows = &val_rows[..];

    let input_norm = Normaliser::fit(&data.x, &train_rows);
    let output_norm = if config.normalise_outputs {
        Normaliser::fit(&data.y, &train_rows)
    } else {
        Normaliser::identity(data.y.ncols())
    };
    let x = input_norm.apply(&data.x);
    let y = output_norm.apply_to_targets(&data.y);

    let mut params = Params::<f32>::init(&arch, &mut rng);
    let mut adam = Adam { m: Params::zeros(&arch), v: Params::zeros(&arch), t: 0 };
    let batch = config.batch.clamp(1, train_rows.len().max(1));
    let parts = config.threads.clamp(1, 16);
    let mut shards: Vec<Shard> = (0..parts)
        .map(|p| Shard {
            spaces: Vec::new(),
            rng: StdRng::seed_from_u64(config.seed ^ 0x9E37_79B9_7F4A_7C15u64.wrapping_mul(p as u64 + 1)),
            loss: 0.0,
            rows: 0,
            last: 0,
        })
        .collect();
    let mut grad = Params::<f32>::zeros(&arch);

    let bar = if config.progress { ProgressBar::new(config.epochs as u64) } else { ProgressBar::hidden() };
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] epoch {pos}/{len} {msg} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let kind = crate::kind::kind_of_arch(&arch, config.dropout_keep).name();
    bar.set_prefix(match arch.head {
        Head::Mixture { k, .. } => format!("{kind} K={k}"),
        Head::Linear { .. } => kind.to_string(),
    });

    // Its own stream, so that the other draws stay those of a run without it.
    let mut spectral = config.spectral_norm.map(|c| SpectralNorm::new(&params, c, config.seed));
    let reference_rows = if val_rows.is_empty() { &train_rows[..] } else { val_rows };
    let untrained_val = evaluate_loss(&arch, &params, &x, &y, reference_rows);
    let mut history = Vec::new();
    let mut best = (f64::INFINITY, 0usize, params.clone());
    for epoch in 0..config.epochs {
        train_rows.shuffle(&mut rng);
        let mut sum = 0.0;
        for rows in train_rows.chunks(batch) {
            sum += parallel_step(&arch, &params, config, &x, &y, rows, &mut shards, &mut grad) * rows.len() as f64;
            adam.step(&mut params, &grad, config);
            if let Some(sn) = spectral.as_mut() {
                sn.step(&mut params);
            }
        }
        let train_loss = sum / train_rows.len().max(1) as f64;
        let val = if val_rows.is_empty() { train_loss } else { evaluate_loss(&arch, &params, &x, &y, val_rows) };
        history.push(EpochLoss { train: train_loss, val });
        bar.set_message(format!("loss {train_loss:.4} val {val:.4}"));
        bar.inc(1);
        if val < best.0 {
            best = (val, epoch, params.clone());
        } else if config.patience.is_some_and(|p| epoch - best.1 >= p) {
            break;
        }
    }
    bar.finish_and_clear();
    let (_, best_epoch, mut params) = best;
    if let Some(c) = config.spectral_norm {
        for block in SpectralNorm::BLOCKS {
            scale_to_norm(&mut params.blocks[block], c as f32);
        }
    }
    Trained {
        arch,
        params,
        input_norm,
        output_norm,
        history,
        best_epoch,
        untrained_val,
        config: config.clone(),
        data_hash: data.hash,
    }
}

/// Spectral normalisation's power-iteration state: one left singular vector
/// estimate per hidden weight matrix, one iteration per step.
struct SpectralNorm {
    bound: f32,
    u: [nalgebra::DVector<f32>; 2],
}

impl SpectralNorm {
    /// The normalised blocks: `w1` and `w2`.
    const BLOCKS: [usize; 2] = [0, 2];

    fn new(p: &Params<f32>, bound: f64, seed: u64) -> SpectralNorm {
        let mut rng = StdRng::seed_from_u64(seed ^ 0x5EC7_0000_0000_0001);
        let u = Self::BLOCKS.map(|b| {
            let v = nalgebra::DVector::<f32>::from_fn(p.blocks[b].nrows(), |_, _| rng.random_range(-1.0..1.0));
            let n = v.norm().max(f32::MIN_POSITIVE);
            v / n
        });
        SpectralNorm { bound: bound as f32, u }
    }

    /// One power iteration per matrix; scales a matrix above the bound down.
    fn step(&mut self, p: &mut Params<f32>) {
        for (u, b) in self.u.iter_mut().zip(Self::BLOCKS) {
            let w = &mut p.blocks[b];
            let v = w.tr_mul(u);
            let v = &v / v.norm().max(f32::MIN_POSITIVE);
            let wv = &*w * &v;
            let sigma = wv.norm();
            *u = &wv / sigma.max(f32::MIN_POSITIVE);
            if sigma > self.bound {
                *w *= self.bound / sigma;
            }
        }
    }
}

/// Scales `w` down to spectral norm `bound` if its largest singular value
/// is above it.
fn scale_to_norm(w: &mut DMatrix<f32>, bound: f32) {
    let sigma = w.clone().singular_values().max();
    if sigma > bound {
        *w *= bound / sigma;
    }
}

/// How far above the untrained network's loss the kept epoch's validation
/// loss may be before [`check_converged`] calls the run diverged: this factor
/// times max(1, |untrained loss|).
pub const DIVERGED_FACTOR: f64 = 1000.0;

/// A training run whose result is unusable.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum Diverged {
    /// The kept epoch's validation loss is NaN, infinite or beyond f32's
    /// range (mdn-core evaluates in f32).
    #[error(
        "training diverged: the validation loss is {val:e} (epoch {epoch}), not finite in f32 (magnitude at most \
         3.4e38); try a smaller learning rate, a larger sigma_max or normalised outputs, and check the data's scale"
    )]
    NonFinite {
        /// 1-based epoch kept.
        epoch: usize,
        /// Its validation loss.
        val: f64,
    },
    /// The kept epoch's validation loss is far above the untrained network's.
    #[error(
        "training diverged: the best validation loss {val:e} (epoch {epoch}) is more than {DIVERGED_FACTOR} x \
         max(1, |{untrained:e}|), the untrained network's; try a smaller learning rate"
    )]
    Exploded {
        /// 1-based epoch kept.
        epoch: usize,
        /// Its validation loss.
        val: f64,
        /// The untrained network's validation loss.
        untrained: f64,
    },
}

/// Checks that a run converged: the kept epoch's validation loss is finite
/// in f32 (|loss| ≤ 3.4e38: mdn-core evaluates in f32, so a larger loss, e.g.
/// from an output of 1e30, cannot be represented where the blob runs) and at
/// most [`DIVERGED_FACTOR`] × max(1, |untrained loss|) (not exploded, as
/// 8.7e19 after a learning rate of 1e10).
///
/// # Errors
/// [`Diverged`], naming the loss and the epoch.
pub fn check_converged(t: &Trained) -> Result<(), Diverged> {
    let epoch = t.best_epoch + 1;
    let val = t.history.get(t.best_epoch).map_or(f64::NAN, |e| e.val);
    if val.is_nan() || val.abs() > f64::from(f32::MAX) {
        return Err(Diverged::NonFinite { epoch, val });
    }
    if val > DIVERGED_FACTOR * t.untrained_val.abs().max(1.0) {
        return Err(Diverged::Exploded { epoch, val, untrained: t.untrained_val });
    }
    Ok(())
}

/// Timing of [`throughput`].
#[derive(Clone, Debug, PartialEq)]
pub struct Throughput {
    /// Seconds of every timed epoch.
    pub epoch_s: Vec<f64>,
    /// Their median.
    pub median_epoch_s: f64,
}

/// Times `epochs` training epochs of the paper-sized MDN (7 → 256 → 256,
/// K = 10, D = 2, Adam, no validation) on `samples` synthetic rows.
pub fn throughput(samples: usize, epochs: usize, batch: usize, threads: usize) -> Throughput {
    use rand::Rng;
    let mut rng = StdRng::seed_from_u64(7);
    let x = DMatrix::from_fn(samples, 7, |_, _| rng.random_range(0.0f32..50.0));
    let y = DMatrix::from_fn(samples, 2, |r, c| (x[(r, c)] * 0.1).sin() + rng.random_range(-0.1f32..0.1));
    let data = Dataset { input_names: vec![], output_names: vec![], x, y, hash: 0, groups: Vec::new() };
    let arch =
        Arch { input: 7, hidden: [256, 256], head: Head::Mixture { k: 10, d: 2, sigma_max: 5.0, epsilon: None } };
    let mut epoch_s = Vec::new();
    for e in 0..epochs.max(1) {
        let config = TrainConfig {
            epochs: 1,
            batch,
            val_fraction: 0.0,
            patience: None,
            seed: e as u64,
            threads,
            ..TrainConfig::default()
        };
        let start = std::time::Instant::now();
        let _ = train(arch, &data, &config);
        epoch_s.push(start.elapsed().as_secs_f64());
    }
    Throughput { median_epoch_s: crate::stats::median_range(&epoch_s).0, epoch_s }
}
