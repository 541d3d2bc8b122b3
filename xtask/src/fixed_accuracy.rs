//! Measures the fixed-point path against the f32 path and writes
//! `docs/fixed-point/accuracy.md` (or the file named by the first argument):
//!
//! 1. the shipped driving MDN (`models/mdn_k10.blob`) on 10 000
//!    held-out demonstration rows (expert runs on traffic seeds the pipeline
//!    never trains on): mixture-mean error as a fraction of the output range,
//!    ln(explained variance) error, and agreement of UALfD's safe-mode decision;
//! 2. the synthetic absence-of-data MDN (the study's full settings, seed 1):
//!    AUROC of the explained variance for the missing quadrant, f32 vs fixed;
//! 3. blob sizes of the paper network, f32 vs fixed.
//!
//! Usage: `cargo xtask fixed-accuracy [--out FILE.md]`

use mdn_core::fixed::{q16_from_f32, q16_to_f64, q32_to_f64};
use mdn_core::fixed::{QNetwork, QScratch};
use mdn_core::{Network, Scratch};
use mdn_train::export::to_blob;
use mdn_train::model::{Arch, Head};
use mdn_train::quantise::quantise;
use mdn_train::stats::{auroc, nearest_rank};
use mdn_train::study::scenario::{self, Scenario};
use mdn_train::study::StudyConfig;
use mdn_train::train::{train, TrainConfig};
use rand::SeedableRng;
use std::fmt::Write as _;
use std::path::PathBuf;
use ualfd_simulator::expert::collect;
use ualfd_simulator::traffic::{generate, TrafficConfig};

/// The nearest-rank percentile `p` of `v` (sorted in place; NaN if empty).
fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    nearest_rank(v, p).unwrap_or(f64::NAN)
}

/// Measures and writes the report to `out` (default
/// `docs/fixed-point/accuracy.md`).
///
/// # Errors
/// A blob cannot be read, quantised or loaded, or the report cannot be written.
pub fn run(out: Option<PathBuf>) -> Result<(), Box<dyn std::error::Error>> {
    let root = crate::repo::root();
    let out = out.unwrap_or_else(|| root.join("docs/fixed-point/accuracy.md"));
    let mut md = String::from("# Fixed-point path: accuracy against f32\n\nRegenerate: `cargo xtask fixed-accuracy`\n");

    // 1. Driving model on held-out demonstrations.
    let f32_blob = std::fs::read(root.join("models/mdn_k10.blob"))?;
    let (q_blob, report) = quantise(&f32_blob, None)?;
    let mut f = Box::new(Network::<7, 256, 256, 10, 2>::zeroed());
    f.load_into(&f32_blob)?;
    let mut q = Box::new(QNetwork::<7, 256, 256, 10, 2>::zeroed());
    q.load_into(&q_blob)?;
    let mut rows = Vec::new();
    let mut seed = 900_000u64;
    while rows.len() < 10_000 {
        let rec = generate(&TrafficConfig { seed, frames: 1500, ..TrafficConfig::default() });
        rows.extend(collect(&rec, 8, seed).0);
        seed += 1;
    }
    rows.truncate(10_000);
    let threshold = f.safe_threshold().unwrap_or(-2.0);
    let threshold_q = q.safe_threshold_q32().unwrap_or(((-2.0f64).exp() * 2f64.powi(32)) as u64);
    let range: Vec<f64> = (0..2)
        .map(|d| {
            let (lo, hi) =
                rows.iter().fold((f64::MAX, f64::MIN), |(lo, hi), r| (lo.min(r.1[d] as f64), hi.max(r.1[d] as f64)));
            hi - lo
        })
        .collect();
    let (mut fs, mut qs) = (Scratch::new(), QScratch::new());
    let (mut mean_err, mut ln_err) = (vec![Vec::new(), Vec::new()], Vec::new());
    let (mut agree, mut agree_gate, mut uncertain_f) = (0usize, 0usize, 0usize);
    for (x, _) in &rows {
        let p = f.evaluate(x, &mut fs)?;
        let pq = q.evaluate(&x.map(q16_from_f32), &mut qs);
        for d in 0..2 {
            mean_err[d].push((q16_to_f64(pq.mean[d]) - p.uncertainty.mean[d] as f64).abs() / range[d]);
        }
        let lf = (p.uncertainty.explained_sum() as f64).ln();
        let lq = q32_to_f64(pq.explained_sum()).ln();
        ln_err.push((lf - lq).abs());
        let (uf, uq) = (libm::logf(p.uncertainty.explained_sum()) > threshold, pq.explained_sum() > threshold_q);
        uncertain_f += usize::from(uf);
        agree += usize::from(uf == uq);
        let gap = x[1] < 1.5;
        agree_gate += usize::from((uf || gap) == (uq || gap));
    }
    let n = rows.len() as f64;
    writeln!(md, "\n## Driving model (models/mdn_k10.blob), {} held-out demonstration rows\n", rows.len())?;
    writeln!(
        md,
        "Output ranges over these rows: cos θ {:.4}, sin θ {:.4}. Weight exponents per layer (min, max): {:?}.\n",
        range[0], range[1], report.exponents
    )?;
    writeln!(md, "| measure | median | 99th percentile | max | goal |\n|---|---|---|---|---|")?;
    for (d, name) in ["cos θ", "sin θ"].iter().enumerate() {
        let (a, b, c) = (
            percentile(&mut mean_err[d], 50.0),
            percentile(&mut mean_err[d], 99.0),
            percentile(&mut mean_err[d], 100.0),
        );
        writeln!(
            md,
            "| mixture-mean error, {name} [% of range] | {:.4} | {:.4} | {:.4} | ≤ 1 |",
            a * 100.0,
            b * 100.0,
            c * 100.0
        )?;
    }
    let (a, b, c) = (percentile(&mut ln_err, 50.0), percentile(&mut ln_err, 99.0), percentile(&mut ln_err, 100.0));
    writeln!(md, "| \\|ln explained variance error\\| | {a:.5} | {b:.5} | {c:.5} | ≤ 0.1 at p99 |")?;
    writeln!(
        md,
        "\nSafe-mode decision (ln V > {threshold:.4}, the blob's calibrated threshold): the two paths agree on {:.2} % of the rows \
         (goal ≥ 99.5 %); with UALfD's dF_C < 1.5 m rule added, {:.2} %. The f32 path calls {:.2} % of the rows uncertain.",
        100.0 * agree as f64 / n,
        100.0 * agree_gate as f64 / n,
        100.0 * uncertain_f as f64 / n
    )?;

    // 2. Synthetic absence of data.
    let cfg = StudyConfig::full(1);
    let mut rng = rand::rngs::StdRng::seed_from_u64(cfg.seed);
    let data = scenario::generate(Scenario::Absence, cfg.samples, &mut rng);
    let arch = Arch {
        input: 2,
        hidden: cfg.hidden,
        head: Head::Mixture { k: cfg.mixtures, d: 1, sigma_max: 5.0, epsilon: None },
    };
    let tc = TrainConfig {
        epochs: cfg.epochs,
        patience: Some(cfg.patience),
        weight_decay: cfg.weight_decay,
        seed: cfg.seed + 1,
        ..TrainConfig::default()
    };
    let t = train(arch, &data, &tc);
    let sblob = to_blob(&t, "absence", None)?;
    let (sq, _) = quantise(&sblob, Some(&data.x))?;
    let mut sf = Box::new(Network::<2, 256, 256, 10, 1>::zeroed());
    sf.load_into(&sblob)?;
    let mut sqn = Box::new(QNetwork::<2, 256, 256, 10, 1>::zeroed());
    sqn.load_into(&sq)?;
    let g = scenario::grid(cfg.grid);
    let (mut ef, mut eq, mut pos) = (Vec::new(), Vec::new(), Vec::new());
    for r in 0..g.nrows() {
        let x = [g[(r, 0)], g[(r, 1)]];
        ef.push(sf.evaluate(&x, &mut Scratch::new())?.uncertainty.explained_sum() as f64);
        eq.push(q32_to_f64(sqn.evaluate(&x.map(q16_from_f32), &mut QScratch::new()).explained_sum()));
        pos.push(scenario::in_quadrant(x[0] as f64, x[1] as f64));
    }
    let (af, aq) = (auroc(&ef, &pos), auroc(&eq, &pos));
    writeln!(md, "\n## Synthetic absence of data (study settings, seed 1, {}×{} grid)\n", cfg.grid, cfg.grid)?;
    writeln!(md, "AUROC of the explained variance for the missing quadrant: f32 {af:.4}, fixed point {aq:.4}, difference {:.4} (goal ≤ 0.01).", (af - aq).abs())?;

    // 3. Sizes.
    let paper_f = std::fs::read(root.join("tests/golden/paper_f32.blob"))?;
    let paper_q = std::fs::read(root.join("tests/golden/paper_fixed.blob"))?;
    writeln!(
        md,
        "\n## Size of the paper network (7 → 256 → 256, K = 10, D = 2)\n\nf32 blob {} bytes, fixed-point blob {} bytes ({:.1} % of f32).",
        paper_f.len(),
        paper_q.len(),
        100.0 * paper_q.len() as f64 / paper_f.len() as f64
    )?;
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(&out, &md)?;
    println!("{md}");
    Ok(())
}
