//! The paper's synthetic uncertainty study (Sec. V, Figs. 3–4, Tables 1–2),
//! end to end with one call: data, training, grid evaluation, metrics,
//! figures and timing, written to one folder.
//!
//! Per scenario it trains an MDN (K = 10), a density network (K = 1) and an
//! MC-dropout density network (keep 0.8, T = 50), all on 2 × 256 tanh; the
//! absence-of-data MDN also at weight decay 1e-8 and 1e-2 (Fig. 4a–c). The
//! MDNs are evaluated with `mdn-core`, MC dropout with the trainer's batched
//! forward pass (`mdn-core` has no dropout).
//!
//! Beside the paper's measures, every scenario scores the signals of the
//! distribution-shift study: a deep ensemble of [`ENSEMBLE_M`] MDNs (the
//! first is the MDN itself; its epistemic variance is the variance of the
//! members' mixture means), and the MDN's two novelty signals
//! ([`mdn_core::novelty`], fitted by [`crate::novelty`] on the scenario's
//! training inputs): the feature density of its last hidden layer and the
//! squared z-distance to a coreset of [`CORESET_ROWS`] training inputs; and
//! DDU's variant, the feature density of a second MDN trained with spectral
//! normalisation (bound [`SPECTRAL_NORM_BOUND`]).

pub mod plot;
pub mod scenario;

use crate::export::to_blob;
use crate::mc_dropout;
use crate::model::{Arch, Head};
use crate::stats;
use crate::train::{evaluate_loss, train, TrainConfig, Trained};
use anyhow::{Context, Result};
use mdn_core::{Blob, DynNetwork, DynPrediction};
use nalgebra::DMatrix;
use rand::rngs::StdRng;
use rand::SeedableRng;
use scenario::{f, generate, grid, in_quadrant, Scenario};
use serde::Serialize;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub use crate::novelty::{CORESET_ROWS, DENSITY_COMPONENTS, DENSITY_RANK, ENSEMBLE_M, SPECTRAL_NORM_BOUND};

/// Sizes of a study run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StudyConfig {
    /// Training points per scenario.
    pub samples: usize,
    /// Test points for the composition NLL.
    pub test_samples: usize,
    /// Grid points per axis.
    pub grid: usize,
    /// Hidden widths.
    pub hidden: [usize; 2],
    /// Training epochs (early stopping on a 10 % validation split).
    pub epochs: usize,
    /// Early-stopping patience.
    pub patience: usize,
    /// Weight decay of the main models.
    pub weight_decay: f64,
    /// Weight decays of the absence-of-data MDN sweep (Fig. 4a–c).
    pub weight_decay_sweep: [f64; 3],
    /// MC-dropout passes T and keep probability.
    pub mc_passes: usize,
    /// MC-dropout keep probability.
    pub mc_keep: f64,
    /// Repetitions of each timing (the median is reported).
    pub timing_reps: usize,
    /// Components of the MDN.
    pub mixtures: usize,
    /// Weight above which a component is drawn in the reconstruction.
    pub pi_threshold: f64,
    /// Seed of everything.
    pub seed: u64,
}

impl StudyConfig {
    /// The full study (about 3 minutes here; see docs/study/README.md).
    pub fn full(seed: u64) -> Self {
        StudyConfig {
            samples: 5000,
            test_samples: 2000,
            grid: 61,
            hidden: [256, 256],
            epochs: 150,
            patience: 30,
            weight_decay: 1e-6,
            weight_decay_sweep: [1e-8, 1e-6, 1e-2],
            mc_passes: 50,
            mc_keep: 0.8,
            timing_reps: 5,
            mixtures: 10,
            pi_threshold: 0.1,
            seed,
        }
    }

    /// A few seconds, for tests: same pipeline, smaller everything.
    pub fn quick(seed: u64) -> Self {
        StudyConfig {
            samples: 2000,
            test_samples: 500,
            grid: 21,
            hidden: [64, 64],
            epochs: 60,
            patience: 60,
            timing_reps: 2,
            ..Self::full(seed)
        }
    }
}

/// One uncertainty measure's summary on one scenario and model.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MeasureRow {
    /// Scenario name.
    pub scenario: &'static str,
    /// Model name.
    pub model: String,
    /// Measure name.
    pub measure: &'static str,
    /// Mean over grid points in the special quadrant.
    pub inside: f64,
    /// Mean over the other grid points.
    pub outside: f64,
    /// inside / outside.
    pub ratio: f64,
    /// AUROC of the measure for telling the quadrant from the rest.
    pub auroc: f64,
}

/// Per-grid-point uncertainties of one model.
struct GridEval {
    model: String,
    measures: Vec<(&'static str, Vec<f64>)>,
}

/// Per grid point: explained and unexplained variance, and the (weight,
/// mean) of every component.
struct MdnGrid {
    explained: Vec<f64>,
    unexplained: Vec<f64>,
    components: Vec<Vec<(f64, f64)>>,
}

/// Evaluates an exported MDN blob on raw inputs with `mdn-core`.
fn mdn_core_eval(blob: &[u8], x: &DMatrix<f32>, with_components: bool) -> Result<MdnGrid> {
    let blob = Blob::parse(blob).map_err(|e| anyhow::anyhow!("{e}"))?;
    let values: Vec<f32> = blob.values().collect();
    let net = DynNetwork::new(blob.header(), &values).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut scratch = vec![0.0; net.scratch_len()];
    let mut outputs = vec![0.0; net.output_len()];
    let (mut explained, mut unexplained, mut comps) = (Vec::new(), Vec::new(), Vec::new());
    for r in 0..x.nrows() {
        let mut out = DynPrediction::new(&net, &mut outputs).map_err(|e| anyhow::anyhow!("{e}"))?;
        net.evaluate(&[x[(r, 0)], x[(r, 1)]], &mut scratch, &mut out)
            .map_err(|e| anyhow::anyhow!("grid point {r}: {e}"))?;
        explained.push(out.explained[0] as f64);
        unexplained.push(out.unexplained[0] as f64);
        if with_components {
            comps.push(out.weights.iter().zip(out.means.iter()).map(|(&p, &m)| (p as f64, m as f64)).collect());
        }
    }
    Ok(MdnGrid { explained, unexplained, components: comps })
}

/// The mixture mean `Σ π μ` of each grid point's components.
fn mixture_means(comps: &[Vec<(f64, f64)>]) -> Vec<f64> {
    comps.iter().map(|c| c.iter().map(|(w, m)| w * m).sum()).collect()
}

/// The ensemble's epistemic variance per grid point: the variance of the
/// members' mixture means (member 0's components are `first`).
fn ensemble_epistemic(first: &[Vec<(f64, f64)>], members: &[Vec<u8>], x: &DMatrix<f32>) -> Result<Vec<f64>> {
    let mut means = vec![mixture_means(first)];
    for b in members {
        means.push(mixture_means(&mdn_core_eval(b, x, true)?.components));
    }
    let n = means.len() as f64;
    Ok((0..x.nrows())
        .map(|r| {
            let mean = means.iter().map(|m| m[r]).sum::<f64>() / n;
            means.iter().map(|m| (m[r] - mean).powi(2)).sum::<f64>() / n
        })
        .collect())
}

/// The last hidden layer's features of the blob's network on each row of `x`.
fn mdn_features<const H: usize>(blob: &[u8], x: &DMatrix<f32>) -> Result<Vec<[f32; H]>> {
    let blob = Blob::parse(blob).map_err(|e| anyhow::anyhow!("{e}"))?;
    let values: Vec<f32> = blob.values().collect();
    let net = DynNetwork::new(blob.header(), &values).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut scratch = vec![0.0; net.scratch_len()];
    let mut outputs = vec![0.0; net.output_len()];
    (0..x.nrows())
        .map(|r| {
            let mut out = DynPrediction::new(&net, &mut outputs).map_err(|e| anyhow::anyhow!("{e}"))?;
            net.evaluate(&[x[(r, 0)], x[(r, 1)]], &mut scratch, &mut out)
                .map_err(|e| anyhow::anyhow!("row {r}: {e}"))?;
            net.features(&scratch).try_into().map_err(|_| anyhow::anyhow!("the network's last hidden layer is not {H}"))
        })
        .collect()
}

/// The feature density of the blob's network, fitted on the training
/// inputs `train`, scored on the grid `x`.
fn density_scores<const H: usize>(blob: &[u8], train: &DMatrix<f32>, x: &DMatrix<f32>, seed: u64) -> Result<Vec<f64>> {
    let train_features = mdn_features::<H>(blob, train)?;
    let density = crate::novelty::feature_density::<H, DENSITY_RANK, DENSITY_COMPONENTS>(&train_features, seed)?;
    mdn_features::<H>(blob, x)?
        .iter()
        .map(|h| density.score(h).map(f64::from).map_err(|e| anyhow::anyhow!("feature density: {e}")))
        .collect()
}

/// The MDN's novelty signals on the grid `x`: the feature density, the
/// coreset distance (both fitted on the scenario's training inputs) and the
/// feature density of the spectrally normalised MDN.
fn novelty_scores<const H: usize>(m: &ScenarioModels, x: &DMatrix<f32>) -> Result<[Vec<f64>; 3]> {
    let density = density_scores::<H>(&m.mdn_blob, &m.data.x, x, m.seed)?;
    let density_sn = density_scores::<H>(&m.sn_blob, &m.data.x, x, m.seed)?;
    let norm = &m.mdn.input_norm;
    let (mean, std) = ([norm.mean[0], norm.mean[1]], [norm.std[0], norm.std[1]]);
    let rows: Vec<[f32; 2]> = (0..m.data.x.nrows()).map(|r| [m.data.x[(r, 0)], m.data.x[(r, 1)]]).collect();
    let coreset = crate::novelty::coreset::<2, CORESET_ROWS>(&mean, &std, &rows)?;
    let coreset = (0..x.nrows())
        .map(|r| coreset.distance_sq(&[x[(r, 0)], x[(r, 1)]]).map(f64::from).map_err(|e| anyhow::anyhow!("{e}")))
        .collect::<Result<Vec<_>>>()?;
    Ok([density, coreset, density_sn])
}

fn summarise(scenario: Scenario, eval: &GridEval, x: &DMatrix<f32>) -> Vec<MeasureRow> {
    let inside: Vec<bool> = (0..x.nrows()).map(|r| in_quadrant(x[(r, 0)] as f64, x[(r, 1)] as f64)).collect();
    eval.measures
        .iter()
        .map(|(name, v)| {
            let mean_of = |want: bool| {
                let sel: Vec<f64> = v.iter().zip(&inside).filter(|(_, &i)| i == want).map(|(v, _)| *v).collect();
                sel.iter().sum::<f64>() / sel.len().max(1) as f64
            };
            let (i, o) = (mean_of(true), mean_of(false));
            MeasureRow {
                scenario: scenario.name(),
                model: eval.model.clone(),
                measure: name,
                inside: i,
                outside: o,
                ratio: if o > 0.0 { i / o } else { f64::INFINITY },
                auroc: stats::auroc(v, &inside),
            }
        })
        .collect()
}

/// The "High"/"Low" rule of Table 1: in the absence-of-data and heavy-noise
/// scenarios a measure is High when its mean inside the special quadrant is
/// at least twice its mean outside. The composition scenario has no special
/// region, so there a measure is High when its grid mean is at least half the
/// density network's (K = 1) variance on the same data — the variance a model
/// that cannot represent two branches must report.
pub fn high_or_low(scenario: Scenario, row: &MeasureRow, grid_mean: f64, k1_grid_mean: f64) -> &'static str {
    let high = match scenario {
        Scenario::Composition => grid_mean >= 0.5 * k1_grid_mean,
        _ => row.ratio >= 2.0,
    };
    if high {
        "High"
    } else {
        "Low"
    }
}

/// The three models one scenario trains, with the two MDN blobs.
struct ScenarioModels {
    data: crate::data::Dataset,
    seed: u64,
    mdn: Trained,
    single: Trained,
    mc: Trained,
    mdn_blob: Vec<u8>,
    single_blob: Vec<u8>,
    /// Ensemble members 1.. (member 0 is `mdn_blob`).
    members: Vec<Vec<u8>>,
    /// The MDN trained with spectral normalisation (the DDU variant).
    sn_blob: Vec<u8>,
}

/// Every variance of one scenario's models over the grid.
struct ScenarioGrid {
    /// MDN (K = `config.mixtures`): explained, unexplained, components.
    ex: Vec<f64>,
    un: Vec<f64>,
    comps: Vec<Vec<(f64, f64)>>,
    /// Density network (K = 1): its variance and components.
    un1: Vec<f64>,
    comps1: Vec<Vec<(f64, f64)>>,
    /// MC dropout: epistemic and aleatoric.
    ep: Vec<f64>,
    al: Vec<f64>,
    /// The ensemble's epistemic variance.
    ens: Vec<f64>,
    /// The MDN's novelty signals: feature density, coreset distance.
    density: Vec<f64>,
    coreset: Vec<f64>,
    /// The feature density of the spectrally normalised MDN.
    density_sn: Vec<f64>,
}

/// Element-wise sum of two variances.
fn total(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(a, b)| a + b).collect()
}

/// One study run: its settings, output folder, grid and progress.
struct Study<'a> {
    config: &'a StudyConfig,
    out: &'a Path,
    x_grid: DMatrix<f32>,
    progress: bool,
    started: Instant,
    run_no: usize,
}

impl Study<'_> {
    /// Number of trainings in a run: per scenario three, the ensemble's
    /// other members and the spectrally normalised MDN; two more weight decays.
    const RUNS: usize = 3 * (3 + ENSEMBLE_M - 1 + 1) + 2;

    fn step(&mut self, what: &str) {
        self.run_no += 1;
        if self.progress {
            eprintln!("[{}/{}] {what} ({:.0} s so far)", self.run_no, Self::RUNS, self.started.elapsed().as_secs_f64());
        }
    }

    fn arch(&self, k: usize) -> Arch {
        Arch { input: 2, hidden: self.config.hidden, head: Head::Mixture { k, d: 1, sigma_max: 5.0, epsilon: None } }
    }

    fn train_config(&self, seed: u64, weight_decay: f64, dropout_keep: Option<f64>) -> TrainConfig {
        TrainConfig {
            epochs: self.config.epochs,
            patience: Some(self.config.patience),
            weight_decay,
            seed,
            dropout_keep,
            progress: self.progress,
            ..TrainConfig::default()
        }
    }

    /// Writes `t` as `models/<file>`; returns the blob.
    fn save(&self, t: &Trained, scenario: Scenario, file: &str) -> Result<Vec<u8>> {
        let bytes = to_blob(t, &format!("study {}", scenario.name()), None)?;
        std::fs::write(self.out.join("models").join(file), &bytes)?;
        Ok(bytes)
    }

    /// Scenario `si`'s data and its MDN, density network and MC-dropout model.
    fn train_scenario(&mut self, si: usize, scenario: Scenario) -> Result<ScenarioModels> {
        let c = self.config;
        let mut rng = StdRng::seed_from_u64(c.seed.wrapping_add(si as u64 * 1000));
        let data = generate(scenario, c.samples, &mut rng);
        let seed = c.seed.wrapping_add(si as u64 * 1000 + 1);
        let name = scenario.name();
        self.step(&format!("{name}: MDN K = {}", c.mixtures));
        let mdn = train(self.arch(c.mixtures), &data, &self.train_config(seed, c.weight_decay, None));
        self.step(&format!("{name}: density network K = 1"));
        let single = train(self.arch(1), &data, &self.train_config(seed, c.weight_decay, None));
        self.step(&format!("{name}: MC-dropout density network"));
        let mc = train(self.arch(1), &data, &self.train_config(seed, c.weight_decay, Some(c.mc_keep)));
        let mdn_blob = self.save(&mdn, scenario, &format!("{name}_mdn_k{}.blob", c.mixtures))?;
        let single_blob = self.save(&single, scenario, &format!("{name}_mdn_k1.blob"))?;
        self.save(&mc, scenario, &format!("{name}_mc_dropout.blob"))?;
        let mut members = Vec::new();
        for m in 1..ENSEMBLE_M {
            self.step(&format!("{name}: ensemble member {m}"));
            let member_seed = seed.wrapping_add(1_000_000 * m as u64);
            let t = train(self.arch(c.mixtures), &data, &self.train_config(member_seed, c.weight_decay, None));
            members.push(to_blob(&t, &format!("study {name} ensemble member {m}"), None)?);
        }
        self.step(&format!("{name}: MDN K = {}, spectral norm <= {SPECTRAL_NORM_BOUND}", c.mixtures));
        let sn_config =
            TrainConfig { spectral_norm: Some(SPECTRAL_NORM_BOUND), ..self.train_config(seed, c.weight_decay, None) };
        let sn = train(self.arch(c.mixtures), &data, &sn_config);
        let sn_blob = self.save(&sn, scenario, &format!("{name}_mdn_k{}_sn.blob", c.mixtures))?;
        Ok(ScenarioModels { data, seed, mdn, single, mc, mdn_blob, single_blob, members, sn_blob })
    }

    /// The three models' variances over the grid.
    fn evaluate_grid(&self, m: &ScenarioModels) -> Result<ScenarioGrid> {
        let MdnGrid { explained: ex, unexplained: un, components: comps } =
            mdn_core_eval(&m.mdn_blob, &self.x_grid, true)?;
        let MdnGrid { unexplained: un1, components: comps1, .. } = mdn_core_eval(&m.single_blob, &self.x_grid, true)?;
        let mcp = mc_dropout::predict(
            &m.mc.arch,
            &m.mc.params,
            &m.mc.input_norm,
            &m.mc.output_norm,
            &self.x_grid,
            self.config.mc_passes,
            self.config.mc_keep,
            m.seed,
        );
        let ep: Vec<f64> = mcp.epistemic.iter().copied().collect();
        let al: Vec<f64> = mcp.aleatoric.iter().copied().collect();
        let ens = ensemble_epistemic(&comps, &m.members, &self.x_grid)?;
        let [density, coreset, density_sn] = match self.config.hidden[1] {
            256 => novelty_scores::<256>(m, &self.x_grid)?,
            64 => novelty_scores::<64>(m, &self.x_grid)?,
            h => anyhow::bail!("the feature density is built for a last hidden layer of 64 or 256, not {h}"),
        };
        Ok(ScenarioGrid { ex, un, comps, un1, comps1, ep, al, ens, density, coreset, density_sn })
    }

    /// Each model's measures, as Table 1 compares them.
    fn grid_evals(&self, v: &ScenarioGrid) -> [GridEval; 5] {
        [
            GridEval {
                model: format!("MDN K={}", self.config.mixtures),
                measures: vec![
                    ("explained", v.ex.clone()),
                    ("unexplained", v.un.clone()),
                    ("total", total(&v.ex, &v.un)),
                ],
            },
            GridEval {
                model: format!("MDN K={} novelty", self.config.mixtures),
                measures: vec![
                    ("feature density", v.density.clone()),
                    ("coreset distance", v.coreset.clone()),
                    ("feature density (SN)", v.density_sn.clone()),
                ],
            },
            GridEval { model: format!("ensemble (M={ENSEMBLE_M})"), measures: vec![("epistemic", v.ens.clone())] },
            GridEval {
                model: "MDN K=1".into(),
                measures: vec![("unexplained", v.un1.clone()), ("total", v.un1.clone())],
            },
            GridEval {
                model: "MC dropout".into(),
                measures: vec![
                    ("epistemic", v.ep.clone()),
                    ("aleatoric", v.al.clone()),
                    ("total", total(&v.ep, &v.al)),
                ],
            },
        ]
    }

    /// The scenario's six heatmaps (paper Fig. 3); returns the file.
    fn scenario_figure(&self, scenario: Scenario, v: &ScenarioGrid) -> Result<PathBuf> {
        let path = self.out.join(format!("{}.png", scenario.name()));
        plot::heatmaps(
            &path,
            &format!(
                "{}: MDN (K = {}), MC dropout (T = {}), ensemble and novelty signals",
                scenario.title(),
                self.config.mixtures,
                self.config.mc_passes
            ),
            self.config.grid,
            &[
                plot::Panel { title: "MDN explained V(E[y|x,k])".into(), values: &v.ex },
                plot::Panel { title: "MDN unexplained E[V(y|x,k)]".into(), values: &v.un },
                plot::Panel { title: "MDN total V(y|x)".into(), values: &total(&v.ex, &v.un) },
                plot::Panel { title: "MC dropout epistemic".into(), values: &v.ep },
                plot::Panel { title: "MC dropout aleatoric".into(), values: &v.al },
                plot::Panel { title: "MDN K = 1 variance".into(), values: &v.un1 },
                plot::Panel { title: format!("ensemble (M = {ENSEMBLE_M}) epistemic"), values: &v.ens },
                plot::Panel { title: "MDN feature density (-2 ln p)".into(), values: &v.density },
                plot::Panel { title: "coreset distance (z^2)".into(), values: &v.coreset },
            ],
            3,
            scenario != Scenario::Composition,
        )?;
        Ok(path)
    }

    /// Absence of data against weight decay (paper Fig. 4a–c): trains the
    /// MDN at the sweep's other weight decays, appends their rows; returns
    /// the figure.
    fn weight_decay_sweep(
        &mut self,
        m: &ScenarioModels,
        v: &ScenarioGrid,
        rows: &mut Vec<MeasureRow>,
    ) -> Result<PathBuf> {
        let c = self.config;
        let mut sweep: Vec<(f64, Vec<f64>, Vec<f64>)> = Vec::new();
        for &wd in &c.weight_decay_sweep {
            if wd == c.weight_decay {
                sweep.push((wd, v.ex.clone(), v.un.clone()));
                continue;
            }
            self.step(&format!("absence: MDN K = {} at weight decay {wd:e}", c.mixtures));
            let t = train(self.arch(c.mixtures), &m.data, &self.train_config(m.seed, wd, None));
            let b = self.save(&t, Scenario::Absence, &format!("absence_mdn_k{}_wd{wd:e}.blob", c.mixtures))?;
            let g = mdn_core_eval(&b, &self.x_grid, false)?;
            let row = GridEval {
                model: format!("MDN K={} wd={wd:e}", c.mixtures),
                measures: vec![
                    ("explained", g.explained.clone()),
                    ("unexplained", g.unexplained.clone()),
                    ("total", total(&g.explained, &g.unexplained)),
                ],
            };
            rows.extend(summarise(Scenario::Absence, &row, &self.x_grid));
            sweep.push((wd, g.explained, g.unexplained));
        }
        let totals: Vec<Vec<f64>> = sweep.iter().map(|(_, e, u)| total(e, u)).collect();
        let mut panels = Vec::new();
        for ((wd, e, u), t) in sweep.iter().zip(&totals) {
            panels.push(plot::Panel { title: format!("explained, wd {wd:e}"), values: e });
            panels.push(plot::Panel { title: format!("unexplained, wd {wd:e}"), values: u });
            panels.push(plot::Panel { title: format!("total, wd {wd:e}"), values: t });
        }
        let path = self.out.join("absence_weight_decay.png");
        let title = "Absence of data: MDN variances against weight decay (paper Fig. 4a-c)";
        plot::heatmaps(&path, title, c.grid, &panels, 3, true)?;
        Ok(path)
    }

    /// Composition of functions: test NLL, rank correlations with |f|, and
    /// the reconstruction figure along x2 = 0 (paper Fig. 4d–e).
    fn composition(&self, m: &ScenarioModels, v: &ScenarioGrid) -> Result<(serde_json::Value, PathBuf)> {
        let (c, g, x_grid) = (self.config, self.config.grid, &self.x_grid);
        let mut trng = StdRng::seed_from_u64(c.seed.wrapping_add(77));
        let test = generate(Scenario::Composition, c.test_samples, &mut trng);
        let nll = |t: &Trained| {
            let x = t.input_norm.apply(&test.x);
            let idx: Vec<usize> = (0..x.nrows()).collect();
            evaluate_loss(&t.arch, &t.params, &x, &test.y, &idx)
        };
        let abs_f: Vec<f64> =
            (0..x_grid.nrows()).map(|r| f(x_grid[(r, 0)] as f64, x_grid[(r, 1)] as f64).abs()).collect();
        let metrics = json!({
            "test_nll_mdn_k10": nll(&m.mdn),
            "test_nll_mdn_k1": nll(&m.single),
            "spearman_explained_vs_abs_f": stats::spearman(&v.ex, &abs_f),
            "spearman_unexplained_vs_abs_f": stats::spearman(&v.un, &abs_f),
        });
        // Reconstruction along x2 = 0 (the middle grid row when g is odd).
        let mid = g / 2;
        let pick = |comps: &[Vec<(f64, f64)>]| -> Vec<(f64, f64, f64)> {
            (0..g)
                .flat_map(|i1| {
                    let p = mid * g + i1;
                    let x1 = x_grid[(p, 0)] as f64;
                    comps[p]
                        .iter()
                        .filter(|(w, _)| *w > c.pi_threshold)
                        .map(move |&(w, m)| (x1, m, w))
                        .collect::<Vec<_>>()
                })
                .collect()
        };
        let (p10, p1) = (pick(&v.comps), pick(&v.comps1));
        let path = self.out.join("composition_reconstruction.png");
        plot::reconstruction(
            &path,
            &format!("Composition of functions along x2 = 0: components with pi > {}", c.pi_threshold),
            &|x| f(x, 0.0),
            &[
                plot::Reconstruction { title: format!("MDN K = {}", c.mixtures), points: &p10 },
                plot::Reconstruction { title: "MDN K = 1 (density network)".into(), points: &p1 },
            ],
        )?;
        Ok((metrics, path))
    }

    /// Table 2: the sampling-free MDN against MC dropout over the whole grid
    /// (median of `timing_reps` runs each, ms).
    fn timing(&self, m: &ScenarioModels) -> serde_json::Value {
        let (c, x_grid) = (self.config, &self.x_grid);
        let reps = c.timing_reps.max(1);
        let time = |f: &mut dyn FnMut()| {
            let runs: Vec<f64> = (0..reps)
                .map(|_| {
                    let s = Instant::now();
                    f();
                    s.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            stats::median_range(&runs).0
        };
        let mdn_ms = time(&mut || {
            let _ = std::hint::black_box(mdn_core_eval(&m.mdn_blob, x_grid, false));
        });
        let batched = |t: &Trained, passes: usize, keep: f64, seed: u64| {
            std::hint::black_box(mc_dropout::predict(
                &t.arch,
                &t.params,
                &t.input_norm,
                &t.output_norm,
                x_grid,
                passes,
                keep,
                seed,
            ));
        };
        let mdn_batched_ms = time(&mut || batched(&m.mdn, 1, 1.0, 0));
        let mc_ms = time(&mut || batched(&m.mc, c.mc_passes, c.mc_keep, m.seed));
        json!({
            "grid_points": x_grid.nrows(),
            "mdn_mdn_core_ms": mdn_ms,
            "mdn_one_batched_pass_ms": mdn_batched_ms,
            "mc_dropout_ms": mc_ms,
            "ratio_mc_over_mdn_core": mc_ms / mdn_ms,
            "ratio_mc_over_batched_pass": mc_ms / mdn_batched_ms,
            "paper_ms": { "proposed": 48.08, "mc_dropout_50": 1209.12, "ratio_from_table": 1209.12 / 48.08, "ratio_in_text": 21.15 },
            "what_runs": "MDN: mdn-core DynNetwork, one point at a time, forward + decomposition (explained, unexplained). \
                          Batched pass: the trainer's batched GEMM forward of the MDN, once, with the decomposition per point. \
                          MC dropout: the trainer's batched GEMM forward of the density network, 50 passes with fresh masks, \
                          mean/variance statistics per point.",
        })
    }
}

/// Table 1 of this run: "High"/"Low" per scenario for the MDN's explained
/// and unexplained variance ([`high_or_low`]).
fn table1(config: &StudyConfig, rows: &[MeasureRow], grid_means: &[(String, f64)]) -> Vec<serde_json::Value> {
    Scenario::ALL
        .iter()
        .map(|&s| {
            let model = format!("MDN K={}", config.mixtures);
            let grid_mean = |key: String| grid_means.iter().find(|(k, _)| *k == key).map_or(0.0, |(_, v)| *v);
            let k1 = grid_mean(format!("{}/MDN K=1/unexplained", s.name()));
            let cell = |measure: &str| {
                let row = rows.iter().find(|r| r.scenario == s.name() && r.model == model && r.measure == measure);
                let gm = grid_mean(format!("{}/{model}/{measure}", s.name()));
                row.map_or("?", |r| high_or_low(s, r, gm, k1))
            };
            json!({ "scenario": s.title(), "unexplained": cell("unexplained"), "explained": cell("explained") })
        })
        .collect()
}

/// Runs the whole study into `out`; returns the metrics JSON.
///
/// # Errors
/// File or plotting errors.
pub fn run(config: &StudyConfig, out: &Path, progress: bool) -> Result<serde_json::Value> {
    std::fs::create_dir_all(out.join("models")).with_context(|| format!("cannot create {}", out.display()))?;
    let mut study = Study { config, out, x_grid: grid(config.grid), progress, started: Instant::now(), run_no: 0 };
    let mut rows: Vec<MeasureRow> = Vec::new();
    let mut grid_means: Vec<(String, f64)> = Vec::new();
    let mut composition = json!({});
    let mut timing = json!({});
    let mut figures: Vec<String> = Vec::new();

    for (si, &scenario) in Scenario::ALL.iter().enumerate() {
        let models = study.train_scenario(si, scenario)?;
        let variances = study.evaluate_grid(&models)?;
        for e in &study.grid_evals(&variances) {
            rows.extend(summarise(scenario, e, &study.x_grid));
            for (m, v) in &e.measures {
                let key = format!("{}/{}/{m}", scenario.name(), e.model);
                grid_means.push((key, v.iter().sum::<f64>() / v.len() as f64));
            }
        }
        figures.push(study.scenario_figure(scenario, &variances)?.display().to_string());
        match scenario {
            Scenario::Absence => {
                figures.push(study.weight_decay_sweep(&models, &variances, &mut rows)?.display().to_string());
                timing = study.timing(&models);
            }
            Scenario::Composition => {
                let (metrics, path) = study.composition(&models, &variances)?;
                composition = metrics;
                figures.push(path.display().to_string());
            }
            Scenario::HeavyNoise => {}
        }
    }

    let report = json!({
        "config": config,
        "elapsed_s": study.started.elapsed().as_secs_f64(),
        "measures": rows,
        "grid_means": grid_means.iter().map(|(k, v)| json!({ "key": k, "mean": v })).collect::<Vec<_>>(),
        "composition": composition,
        "table1": table1(config, &rows, &grid_means),
        "table1_paper": [
            { "scenario": "Heavy noise", "unexplained": "High", "explained": "High or Low" },
            { "scenario": "Absence of data", "unexplained": "High", "explained": "High" },
            { "scenario": "Composition of functions", "unexplained": "Low", "explained": "High" },
        ],
        "timing": timing,
        "figures": figures,
    });
    std::fs::write(out.join("metrics.json"), serde_json::to_string_pretty(&report)?)?;
    std::fs::write(out.join("metrics.md"), markdown(&report, &rows))?;
    Ok(report)
}

fn markdown(report: &serde_json::Value, rows: &[MeasureRow]) -> String {
    let mut s = String::from("# Synthetic uncertainty study (paper Sec. V)\n\n");
    s += &format!(
        "Configuration: `{}`\n\nElapsed: {:.1} s\n\n",
        report["config"],
        report["elapsed_s"].as_f64().unwrap_or(0.0)
    );
    s += "## Uncertainty inside vs outside the special quadrant (x1 > 0, x2 > 0), over the grid\n\n";
    s += "| scenario | model | measure | mean inside | mean outside | ratio | AUROC |\n|---|---|---|---|---|---|---|\n";
    for r in rows {
        s += &format!(
            "| {} | {} | {} | {:.4} | {:.4} | {:.2} | {:.3} |\n",
            r.scenario, r.model, r.measure, r.inside, r.outside, r.ratio, r.auroc
        );
    }
    s += "\n(In the composition scenario the quadrant has no special meaning; its rows are for completeness.)\n\n";
    s += "## Table 1 (MDN K = 10): measured vs paper\n\n";
    s += "Rule: absence/heavy noise: High when mean inside >= 2 x mean outside; composition: High when the grid mean >= half \
          the density network's (K = 1) variance grid mean.\n\n";
    s += "| scenario | unexplained E[V(y\\|x,k)], ours | paper | explained V(E[y\\|x,k]), ours | paper |\n|---|---|---|---|---|\n";
    let paper = report["table1_paper"].as_array().cloned().unwrap_or_default();
    for t in report["table1"].as_array().cloned().unwrap_or_default() {
        let p = paper.iter().find(|p| p["scenario"] == t["scenario"]).cloned().unwrap_or_default();
        s += &format!(
            "| {} | {} | {} | {} | {} |\n",
            t["scenario"].as_str().unwrap_or(""),
            t["unexplained"].as_str().unwrap_or(""),
            p["unexplained"].as_str().unwrap_or(""),
            t["explained"].as_str().unwrap_or(""),
            p["explained"].as_str().unwrap_or("")
        );
    }
    let c = &report["composition"];
    s += &format!(
        "\n## Composition of functions\n\n| quantity | value |\n|---|---|\n| test NLL, MDN K = 10 | {:.4} |\n| test NLL, MDN K = 1 | {:.4} |\n\
         | Spearman(explained, abs f) | {:.3} |\n| Spearman(unexplained, abs f) | {:.3} |\n",
        c["test_nll_mdn_k10"].as_f64().unwrap_or(f64::NAN),
        c["test_nll_mdn_k1"].as_f64().unwrap_or(f64::NAN),
        c["spearman_explained_vs_abs_f"].as_f64().unwrap_or(f64::NAN),
        c["spearman_unexplained_vs_abs_f"].as_f64().unwrap_or(f64::NAN),
    );
    let t = &report["timing"];
    s += &format!(
        "\n## Table 2: computation time over the {} grid points (median of repetitions)\n\n| method | ours [ms] | paper [ms] |\n|---|---|---|\n\
         | sampling-free MDN, mdn-core | {:.2} | 48.08 |\n| sampling-free MDN, one batched pass | {:.2} | |\n| MC dropout, 50 passes | {:.2} | 1209.12 |\n\
         | ratio MC / mdn-core MDN | {:.1}x | 25.15x (table values; the text says 21.15x) |\n| ratio MC / batched MDN pass | {:.1}x | |\n\n{}\n",
        t["grid_points"],
        t["mdn_mdn_core_ms"].as_f64().unwrap_or(f64::NAN),
        t["mdn_one_batched_pass_ms"].as_f64().unwrap_or(f64::NAN),
        t["mc_dropout_ms"].as_f64().unwrap_or(f64::NAN),
        t["ratio_mc_over_mdn_core"].as_f64().unwrap_or(f64::NAN),
        t["ratio_mc_over_batched_pass"].as_f64().unwrap_or(f64::NAN),
        t["what_runs"].as_str().unwrap_or("")
    );
    s
}

/// Default output folder of the CLI.
pub fn default_out() -> PathBuf {
    PathBuf::from("study-out")
}
