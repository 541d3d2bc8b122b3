//! The distribution-shift study end to end on small settings: demonstrations
//! → the study's eight trainings → two regimes → analyses → report files.

use firmware_sim::sim::eval::{EvalConfig, EvalError, Policy, Traffic};
use firmware_sim::sim::pipeline::{evaluate_runs, load_models, PipelineConfig, Run};
use firmware_sim::sim::shift::{built_in_regimes, run, Regime, ShiftConfig, Signal, CURVE_PERCENTILES, GAP_GATES_M};
use firmware_sim::sim::traffic::TrafficConfig;

fn small() -> ShiftConfig {
    ShiftConfig {
        seed: 3,
        episodes: 3,
        reactive: false,
        pipeline: PipelineConfig {
            seed: 3,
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
    let md = run(&small(), &regimes, &out, "firmware-sim shift (test)", false).unwrap();
    assert!(md.contains("## Answers") && md.contains("## train: ") && md.contains("## denser: "));
    assert!(md.contains("firmware-sim shift (test)"), "the report names its command");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("shift.json")).unwrap()).unwrap();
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
        // 7 table policies; 4 percentiles × 3 families + 2 at the paper's −2 + the gap gates.
        assert_eq!(policies.len(), 7 + 3 * CURVE_PERCENTILES.len() + 2 + GAP_GATES_M.len(), "{name}");
        let analysed: Vec<&serde_json::Value> = policies.iter().filter_map(|p| p.get("analysis")).collect();
        assert_eq!(analysed.len(), 7, "{name}: every table policy is analysed");
        for (p, a) in policies.iter().zip(&analysed) {
            assert_eq!(p["episodes"].as_u64(), Some(3), "{name}: {}", p["policy"]);
            assert!(a["ticks"].as_u64().unwrap() > 20, "{name} {}: {a}", p["policy"]);
            for s in Signal::ALL {
                let x = &a["signals"][s.key()];
                for key in ["auroc_far", "auroc_collision_within_1s", "share_over_p99"] {
                    let v = x[key].as_f64().unwrap();
                    assert!((0.0..=1.0).contains(&v), "{name} {} {}: {key} = {v}", p["policy"], s.key());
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
fn an_ensemble_policy_without_an_ensemble_is_a_typed_error() {
    let models =
        load_models::<7, 2>(&std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/models"))).unwrap();
    assert!(models.ensemble.is_none());
    let run = [Run {
        traffic: Traffic::Generated {
            name: "sparse".into(),
            cfg: TrafficConfig { frames: 900, ..TrafficConfig::default() },
        },
        reactive: false,
    }];
    let cfg = EvalConfig { policies: vec![Policy::Ensemble(-3.0)], ..EvalConfig::paper(1, 1) };
    let err = evaluate_runs(&models, &run, &cfg, false).err().unwrap();
    assert_eq!(err.downcast_ref::<EvalError>(), Some(&EvalError::NoEnsemble(Policy::Ensemble(-3.0).name())));
    assert!(err.to_string().contains("Ensemble (M=5)"), "{err}");
}

#[test]
fn the_built_in_regimes_and_policies_are_complete() {
    let names: Vec<String> = built_in_regimes().into_iter().map(|r| r.name).collect();
    assert_eq!(names, ["train", "denser", "slower", "cut-ins", "gen-us101-0750", "gen-us101-0805"]);
}
