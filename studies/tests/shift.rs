//! The distribution-shift study end to end on small settings: demonstrations
//! → the study's eight trainings → two regimes → analyses → report files.

use ualfd_simulator::traffic::TrafficConfig;
use ualfd_studies::eval::{EvalConfig, EvalError, NoveltyKind, Policy, Traffic};
use ualfd_studies::pipeline::{evaluate_runs, load_models, PipelineConfig, Run};
use ualfd_studies::shift::{
    built_in_regimes, Label, Regime, ShiftConfig, Signal, CURVE_PERCENTILES, GAP_GATES_M, SHIFT_BOOTSTRAP_REPS,
};
use ualfd_studies::shift_seeds::{studies, write_seeds, GATED};

fn small(seed: u64) -> ShiftConfig {
    ShiftConfig {
        seed,
        traffic_seed: 7,
        episodes: 3,
        reactive: false,
        pipeline: PipelineConfig {
            seed,
            demo_traffic: 2,
            demo_episodes: 3,
            epochs: 2,
            hidden: [256, 256],
            eval_episodes: 3,
            threshold_percentile: 99.0,
        },
    }
}

#[test]
fn small_study_analyses_every_table_policy_and_writes_the_report() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().to_path_buf();
    let short = |name: &str, cfg| Regime {
        name: name.into(),
        description: name.into(),
        traffic: Traffic::Generated { name: name.into(), cfg: TrafficConfig { frames: 900, ..cfg } },
    };
    let regimes = [
        short("train", TrafficConfig::default()),
        short("denser", TrafficConfig { density_per_km: 30.0, inflow_per_km: 30.0, ..TrafficConfig::default() }),
    ];
    let all = studies(&[small(3), small(4)], &regimes, false).unwrap();
    for s in &all {
        for g in &s.regimes {
            // The weighted outcomes with every weight 1 are the table's rows.
            let ones = vec![1; g.resamples[0].len()];
            for (i, row) in g.rows.iter().enumerate() {
                let (safe, ego) = g.weighted_point(i, None).unwrap();
                assert!((safe - row.safe_share).abs() < 1e-6 && (ego - row.ego_caused_pct).abs() < 1e-9, "{i}");
                assert_eq!(g.weighted_point(i, Some(&ones)), Some((safe, ego)));
            }
            assert_eq!(g.resamples.len(), SHIFT_BOOTSTRAP_REPS);
            assert_eq!(g.clusters.len(), g.keys.len());
            for family in GATED {
                assert_eq!(g.equal_safe_difference(family, Some(&ones)), g.equal_safe_difference(family, None));
            }
            // Only MDN (K=10)'s ticks are resampled; all resamples of an AUROC lie in [0, 1] or are undefined.
            // The shifted label has none in the training regime, where it is undefined.
            let mdn = g.mdn_analysis().unwrap();
            let reps = mdn.replicates.as_ref().unwrap();
            let train = g.name == "train";
            for (k, per_label) in reps.iter().enumerate() {
                for (l, r) in per_label.iter().enumerate() {
                    let want = if train && Label::ALL[l] == Label::Shifted { 0 } else { SHIFT_BOOTSTRAP_REPS };
                    assert_eq!(r.len(), want, "{} {k} {l}", g.name);
                    assert!(r.iter().all(|v| v.is_nan() || (0.0..=1.0).contains(v)));
                }
                let shifted = mdn.signals[k].auroc_shifted;
                assert_eq!(shifted.is_nan(), train, "{} {k}: {shifted}", g.name);
                assert!(train || (0.0..=1.0).contains(&shifted));
            }
            assert_eq!(mdn.points.len(), mdn.ticks);
            assert_eq!(g.analyses.iter().filter(|a| a.replicates.is_some()).count(), 1);
        }
    }
    assert_eq!(all[0].regimes[0].keys, all[1].regimes[0].keys, "both seeds drive the same starts");
    let md = write_seeds(&all, &out, "driving-study shift (test)").unwrap();
    assert!(md.contains("## At equal time in safe mode") && md.contains("### train: ") && md.contains("### denser: "));
    assert!(md.contains("driving-study shift (test)"), "the report names its command");
    let pooled: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("shift.json")).unwrap()).unwrap();
    assert_eq!(pooled["training_seeds"], serde_json::json!([3, 4]));
    for regime in pooled["regimes"].as_array().unwrap() {
        for s in Signal::ALL {
            for l in Label::ALL {
                let p = &regime["auroc"][s.key()][l.key()];
                assert_eq!(p["per_seed"].as_array().unwrap().len(), 2, "{p}");
                if let (Some(m), Some(lo), Some(hi)) =
                    (p["mean"].as_f64(), p["interval_95"][0].as_f64(), p["interval_95"][1].as_f64())
                {
                    assert!(lo <= hi && (0.0..=1.0).contains(&m), "{p}");
                }
            }
        }
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("shift_seed3.json")).unwrap()).unwrap();
    assert!(out.join("shift_seed4.md").exists());
    let thresholds = json["thresholds"].as_array().unwrap();
    assert_eq!(thresholds.len(), Signal::ALL.len());
    for t in thresholds {
        let ln: Vec<f64> = t["percentiles"].as_array().unwrap().iter().map(|p| p["ln"].as_f64().unwrap()).collect();
        assert_eq!(ln.len(), CURVE_PERCENTILES.len() + 1);
        assert!(ln.windows(2).all(|w| w[0] <= w[1]), "{}: percentiles ascend: {ln:?}", t["signal"]);
    }
    assert!(json["far_distance"].as_f64().unwrap() > 0.0);
    for regime in json["regimes"].as_array().unwrap() {
        let name = regime["name"].as_str().unwrap();
        assert!(out.join(format!("curve_{name}.png")).exists(), "{name}: no curve picture");
        let policies = regime["policies"].as_array().unwrap();
        // 11 table policies; 4 percentiles × 3 families + 2 at the paper's −2 + the gap gates.
        assert_eq!(policies.len(), 11 + 3 * CURVE_PERCENTILES.len() + 2 + GAP_GATES_M.len(), "{name}");
        let analysed: Vec<&serde_json::Value> = policies.iter().filter_map(|p| p.get("analysis")).collect();
        assert_eq!(analysed.len(), 11, "{name}: every table policy is analysed");
        for (family, driver) in [
            ("feature density", "MDN (K=10) + "),
            ("coreset", "MDN (K=10) + "),
            ("SN feature density", "MDN (K=10) SN + "),
            ("MC dropout", "MDN (K=10) + MC dropout"),
        ] {
            let p = policies.iter().find(|p| p["family"] == family).unwrap();
            assert!(p["policy"].as_str().unwrap().starts_with(driver), "{p}");
        }
        for (p, a) in policies.iter().zip(&analysed) {
            assert_eq!(p["episodes"].as_u64(), Some(3), "{name}: {}", p["policy"]);
            assert!(a["ticks"].as_u64().unwrap() > 20, "{name} {}: {a}", p["policy"]);
            for s in Signal::ALL {
                let x = &a["signals"][s.key()];
                assert!((0.0..=1.0).contains(&x["share_over_p99"].as_f64().unwrap()), "{x}");
                for key in ["auroc_far", "auroc_collision_within_1s", "auroc_ego_collision_within_1s"] {
                    // null: undefined (no tick of one class).
                    if let Some(v) = x[key].as_f64() {
                        assert!((0.0..=1.0).contains(&v), "{name} {} {}: {key} = {v}", p["policy"], s.key());
                    }
                }
            }
            let by = &p["safe_by_reason"];
            let sum: f64 = ["gap", "hold", "variance", "sensor", "other"].iter().map(|k| by[k].as_f64().unwrap()).sum();
            assert!((sum - p["safe_share"].as_f64().unwrap()).abs() < 1e-6, "{name}: reasons add up: {p}");
        }
        let safe = policies.iter().find(|p| p["family"] == "Safe Mode").unwrap();
        // Safe Mode is always safe: by policy, or on a frame the sensor checks refused.
        assert_eq!(safe["safe_share"].as_f64(), Some(1.0), "{safe}");
        let by = &safe["safe_by_reason"];
        assert!(by["other"].as_f64().unwrap() > 0.9 && by["gap"] == 0.0 && by["variance"] == 0.0, "{safe}");
    }
}

#[test]
fn a_policy_without_the_models_it_needs_is_a_typed_error() {
    let models =
        load_models::<7, 2>(&std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../models"))).unwrap();
    assert!(models.ensemble.is_none() && models.novelty.is_none() && models.mc_dropout.is_none());
    let run = [Run {
        traffic: Traffic::Generated {
            name: "sparse".into(),
            cfg: TrafficConfig { frames: 900, ..TrafficConfig::default() },
        },
        reactive: false,
    }];
    let novelty = Policy::Novelty(NoveltyKind::Coreset, 1.0);
    let cases = [
        (novelty, EvalError::NoNovelty(novelty.name()), "coreset distance"),
        (Policy::Ensemble(-3.0), EvalError::NoEnsemble(Policy::Ensemble(-3.0).name()), "Ensemble (M=5)"),
        (Policy::McDropout(-3.0), EvalError::NoMcDropout(Policy::McDropout(-3.0).name()), "MC dropout"),
    ];
    for (policy, want, named) in cases {
        let cfg = EvalConfig { policies: vec![policy], ..EvalConfig::paper(1, 1) };
        let err = evaluate_runs(&models, &run, &cfg, false).err().unwrap();
        assert_eq!(err.downcast_ref::<EvalError>(), Some(&want));
        assert!(err.to_string().contains(named), "{err}");
    }
}

#[test]
fn the_built_in_regimes_and_policies_are_complete() {
    let names: Vec<String> = built_in_regimes().into_iter().map(|r| r.name).collect();
    assert_eq!(names, ["train", "denser", "slower", "cut-ins", "gen-us101-0750", "gen-us101-0805"]);
}
