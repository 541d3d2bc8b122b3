//! The driving tables over several training seeds: for each seed the whole
//! pipeline trains its own three models (demonstrations and training seeded
//! by it), and every model set drives the same evaluation episodes (one
//! evaluation seed), so the spread is the training's. Reported as median and
//! range over the seeds, with how often the paper's ordering holds. Either
//! policy family ([`Family`]).

use crate::eval::{EvalConfig, Evaluation, Row, POLICIES};
use crate::pipeline::{demonstrations, evaluate_runs, load_models, ordering, run_title, train_models};
use crate::pipeline::{Family, PipelineConfig, Run};
use anyhow::{Context, Result};
use mdn_train::stats::median_range;
use serde_json::json;
use std::path::Path;

fn cell(v: &[f64], digits: usize) -> String {
    let (m, lo, hi) = median_range(v);
    format!("{m:.digits$} [{lo:.digits$}–{hi:.digits$}]")
}

/// Trains the `family`'s models of every seed in `seeds` (in a scratch
/// folder under `work`, removed afterwards) and evaluates each on every run;
/// returns the evaluations, `[seed][run]`.
///
/// # Errors
/// Training, file or evaluation errors.
pub fn train_and_evaluate(
    family: Family,
    seeds: &[u64],
    runs: &[Run<'_>],
    cfg: &EvalConfig,
    work: &Path,
    progress: bool,
) -> Result<Vec<Vec<Evaluation>>> {
    let mut all = Vec::new();
    for (i, &seed) in seeds.iter().enumerate() {
        if progress {
            eprintln!(
                "[seed {seed}: {} of {}] demonstrations, training, {} evaluations",
                i + 1,
                seeds.len(),
                runs.len()
            );
        }
        let pc = PipelineConfig::full(seed);
        let dir = work.join(format!("seed-{seed}"));
        let mut per_run = match family {
            Family::Paper => {
                let (rows, stats) = demonstrations(&pc, progress);
                train_models(&rows, &stats.groups(), &pc, &dir, progress)?;
                evaluate_runs(&load_models::<7, 2>(&dir)?, runs, cfg, progress)?
            }
            Family::SpeedAware => {
                let (rows, stats) = crate::speed_family::demonstrations(&pc, progress);
                train_models(&rows, &stats.groups(), &pc, &dir, progress)?;
                evaluate_runs(&load_models::<10, 3>(&dir)?, runs, cfg, progress)?
            }
        };
        for e in &mut per_run {
            // The pictures' episodes are not needed here.
            for d in &mut e.densities {
                d.sample.clear();
            }
            e.sample = None;
        }
        std::fs::remove_dir_all(&dir).with_context(|| format!("cannot remove {}", dir.display()))?;
        all.push(per_run);
    }
    Ok(all)
}

/// Markdown of the seed study: per run and density, each policy's median
/// \[range\] over the seeds, and in how many seeds the paper's ordering holds.
pub fn markdown(family: Family, seeds: &[u64], all: &[Vec<Evaluation>]) -> String {
    let mut s = format!(
        "Policy family: {}. Training seeds {:?} (each trains its own MDN K=10, MDN K=1 and RegNet with the whole \
         pipeline); the same evaluation episodes for every seed. Median [min–max] over the {} seeds.\n",
        family.description(),
        seeds,
        seeds.len()
    );
    let Some(first) = all.first() else { return s };
    for (ri, e) in first.iter().enumerate() {
        s += &format!("\n## {}\n", run_title(e));
        for (di, d) in e.densities.iter().enumerate() {
            s += &format!(
                "\n### {} % density, {} episodes per policy and seed\n\n",
                (d.density * 100.0).round(),
                d.rows.first().map_or(0, |r| r.episodes)
            );
            s += "| policy | caused by the ego [%] | collisions [%] | completed [%] | elapsed, completed [s] | time in safe mode [%] |\n|---|---|---|---|---|---|\n";
            for (p, name) in POLICIES.iter().enumerate() {
                let rows: Vec<&Row> = all.iter().filter_map(|r| r.get(ri)?.densities.get(di)?.rows.get(p)).collect();
                let col = |f: fn(&Row) -> f64| rows.iter().map(|r| f(r)).collect::<Vec<_>>();
                s += &format!(
                    "| {name} | {} | {} | {} | {} | {} |\n",
                    cell(&col(|r| r.ego_caused_pct), 1),
                    cell(&col(|r| r.collision_pct), 1),
                    cell(&col(|r| r.completed_pct), 0),
                    cell(&col(|r| r.elapsed_s), 1),
                    cell(&col(|r| 100.0 * r.safe_share), 0)
                );
            }
            let holds = all
                .iter()
                .filter_map(|r| r.get(ri)?.densities.get(di))
                .filter(|d| ordering(d).contains(": holds"))
                .count();
            s += &format!(
                "\nThe paper's ordering by ego-caused collisions (RegNet ≥ MDN K=1 ≥ MDN K=10 ≥ UALfD) holds in {holds} of {} seeds.\n",
                all.len()
            );
        }
    }
    s
}

/// The seed study as JSON: per seed and run, the rows.
pub fn json(seeds: &[u64], all: &[Vec<Evaluation>]) -> serde_json::Value {
    json!(seeds
        .iter()
        .zip(all)
        .map(|(seed, runs)| json!({
            "seed": seed,
            "runs": runs.iter().map(crate::pipeline::json).collect::<Vec<_>>(),
        }))
        .collect::<Vec<_>>())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cell_is_median_and_range() {
        assert_eq!(cell(&[1.0, 2.0, 4.0], 1), "2.0 [1.0–4.0]");
        assert_eq!(cell(&[f64::NAN, 5.0], 0), "5 [5–5]", "NaN (no completed episode) is skipped");
    }
}
