//! The driving pipeline end to end on small settings: demonstrations →
//! training → blobs → every policy on short episodes → report.

use ualfd_simulator::traffic::TrafficConfig;
use ualfd_studies::eval::{EvalConfig, Traffic, POLICIES};
use ualfd_studies::pipeline::{
    demonstrations, evaluate_and_report, load_models, train_models, write_demos, PipelineConfig, Run,
};

fn sparse(frames: u32, reactive: bool) -> Run<'static> {
    Run {
        traffic: Traffic::Generated {
            name: "sparse".into(),
            cfg: TrafficConfig { frames, ..TrafficConfig::default() },
        },
        reactive,
    }
}

fn eval_cfg(episodes: usize, seed: u64) -> EvalConfig {
    EvalConfig::paper(episodes, seed)
}

#[test]
fn small_pipeline_runs_every_policy_and_writes_the_report() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    let cfg = tiny(3);
    let (rows, stats) = demonstrations(&cfg, false);
    assert!(stats.rows > 300 && stats.discarded < stats.episodes, "{stats:?}");
    std::fs::create_dir_all(&dir).unwrap();
    write_demos(&dir.join("demos.csv"), &rows).unwrap();
    let csv = std::fs::read_to_string(dir.join("demos.csv")).unwrap();
    assert!(csv.starts_with("dF_L,dF_C,dF_R,dB_L,dB_C,dB_R,d_dev,cos_theta,sin_theta\n"));
    assert_eq!(csv.lines().count(), rows.len() + 1);

    train_models(&rows, &stats.groups(), &cfg, &dir.join("models"), false).unwrap();
    assert!(load_models::<7, 2>(&dir.join("models")).is_ok());
    let runs = [sparse(900, false), sparse(900, true)];
    let md = evaluate_and_report(&dir.join("models"), &dir, &runs, &eval_cfg(2, 1), false).unwrap();
    for p in POLICIES {
        assert!(md.contains(p), "report lacks {p}");
    }
    assert!(md.contains("Table 3") && md.contains("Table 4"));
    assert!(md.contains("non-reactive replay") && md.contains("sparse, reactive replay"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    let runs = json.as_array().unwrap();
    assert_eq!(runs.len(), 2);
    for run in runs {
        let st = &run["starts"];
        assert_eq!(
            (st["requested"].as_u64(), st["used"].as_u64(), st["distinct"].as_u64()),
            (Some(2), Some(2), Some(2))
        );
        assert!(run["time_limit_s"].as_f64().unwrap() >= 60.0);
        let densities = run["densities"].as_array().unwrap();
        assert_eq!(densities.len(), 2);
        for d in densities {
            let rows = d["rows"].as_array().unwrap();
            assert_eq!(rows.len(), 6);
            for r in rows {
                assert_eq!(r["nan_commands"], 0, "{r}");
                assert_eq!(r["first_tick_collisions"], 0, "{r}");
                assert_eq!(r["episodes"], 2);
                let c = r["collision_pct"].as_f64().unwrap();
                assert!((0.0..=100.0).contains(&c));
                let done = r["completed_pct"].as_f64().unwrap() + r["timeout_pct"].as_f64().unwrap();
                assert!(done <= 100.0 + 1e-9 && done + c >= 100.0 - 1e-9, "every episode ends one way: {r}");
            }
            assert_eq!(rows[5]["safe_share"], 1.0, "Safe Mode is always safe");
            assert_eq!(rows[5]["ego_caused_collision_pct"], 0.0, "Safe Mode causes no collision");
        }
    }
    for f in ["trajectories_sparse.png", "trajectories_sparse-reactive.png", "variance_along_road.png"] {
        let b = std::fs::read(dir.join(f)).unwrap();
        assert!(b.starts_with(b"\x89PNG") && b.len() > 5000, "{f}");
    }
    // A corrupt blob is a named error, not a panic.
    let bad = dir.join("models").join("mdn_k1.blob");
    let mut bytes = std::fs::read(&bad).unwrap();
    bytes[100] ^= 1;
    std::fs::write(&bad, bytes).unwrap();
    let err = load_models::<7, 2>(&dir.join("models")).err().expect("corrupt blob rejected").to_string();
    assert!(err.contains("mdn_k1.blob") && err.contains("checksum"), "{err}");
}

#[test]
fn the_same_seed_gives_the_same_report_bytes_twice() {
    let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let runs = [sparse(900, false)];
    let read = |dir: &std::path::Path| {
        ["report.md", "report.json", "trajectories_sparse.png"].map(|f| std::fs::read(dir.join(f)).unwrap())
    };
    let tmp = tempfile::tempdir().unwrap();
    let dirs: Vec<std::path::PathBuf> = (0..2).map(|i| tmp.path().join(format!("run{i}"))).collect();
    for d in &dirs {
        evaluate_and_report(&models, d, &runs, &eval_cfg(6, 42), false).unwrap();
    }
    assert!(read(&dirs[0]) == read(&dirs[1]), "two runs with seed 42 wrote different bytes");
    evaluate_and_report(&models, &dirs[1], &runs, &eval_cfg(6, 43), false).unwrap();
    assert!(read(&dirs[0])[1] != read(&dirs[1])[1], "another seed must give another report");
}

/// Cars (id, front at frame 0 \[m\], length \[m\]) in lane 3 at 10 m/s, 1000 frames.
fn lane3(cars: &[(u32, f32, f32)]) -> ualfd_simulator::ngsim::Recording {
    use ualfd_simulator::ngsim::{Record, Recording};
    use ualfd_simulator::world::steady_track;
    let tracks = cars.iter().flat_map(|&(id, front0, length_m)| {
        steady_track(id, 3, front0, 10.0, 1000).into_iter().map(move |r| Record { length_m, ..r })
    });
    Recording::from_records(tracks.collect())
}

#[test]
fn a_recording_that_cannot_supply_the_episodes_says_so_and_one_without_a_valid_start_is_an_error() {
    use ualfd_studies::eval::{EvalError, NamedRecording};
    let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("report");
    // Three cars 30 m apart: three valid starts for five requested episodes.
    let three =
        [NamedRecording { name: "three.txt".into(), rec: lane3(&[(1, 200.0, 4.5), (2, 170.0, 4.5), (3, 140.0, 4.5)]) }];
    let run = [Run { traffic: Traffic::Recorded(&three), reactive: false }];
    let md = evaluate_and_report(&models, &dir, &run, &eval_cfg(5, 1), false).unwrap();
    assert!(md.contains("5 episodes requested, 3 run (3 distinct starts)"), "{md}");
    assert!(md.contains("the traffic supplies only 3 valid starts of the 5 requested"), "{md}");
    std::fs::remove_dir_all(&dir).unwrap();
    // A motorcycle with a car 2 m behind it and another 0.5 m behind that: every start is
    // inside or against a car, so nothing runs and nothing is written.
    let none = [NamedRecording {
        name: "packed.txt".into(),
        rec: lane3(&[(1, 200.0, 2.0), (2, 196.0, 4.5), (3, 191.0, 4.5)]),
    }];
    let run = [Run { traffic: Traffic::Recorded(&none), reactive: false }];
    let err = evaluate_and_report(&models, &dir, &run, &eval_cfg(5, 1), false).unwrap_err();
    let e = err.downcast_ref::<EvalError>().expect("an evaluation error");
    assert!(matches!(e, EvalError::NoValidStart { .. }), "{e}");
    assert!(e.to_string().contains("packed.txt") && e.to_string().contains("3 too close to a vehicle"), "{e}");
    assert!(!dir.exists(), "nothing written");
}

/// A pipeline small enough for a test: 2 recordings of 3 demonstrations, 2 epochs.
fn tiny(seed: u64) -> PipelineConfig {
    PipelineConfig {
        seed,
        demo_traffic: 2,
        demo_episodes: 3,
        epochs: 2,
        hidden: [256, 256],
        eval_episodes: 2,
        threshold_percentile: 99.0,
    }
}

#[test]
fn the_study_and_the_sweep_train_every_seed_and_drive_the_same_starts() {
    use ualfd_studies::pipeline::Family;
    use ualfd_studies::{study, sweep};
    let tmp = tempfile::tempdir().unwrap();
    let runs = [sparse(900, false)];
    let seeds = [tiny(3), tiny(4)];
    let all = study::run(Family::Paper, &seeds, &runs, 3, 7, tmp.path(), false).unwrap();
    assert_eq!(all.iter().map(|s| s.seed).collect::<Vec<_>>(), [3, 4]);
    let outcomes = |s: &study::SeedRun| s.evaluations[0].densities[0].outcomes.clone();
    assert_eq!(all[0].evaluations[0].keys, all[1].evaluations[0].keys, "the same starts");
    assert_eq!(outcomes(&all[0]).len(), study::LABELS.len(), "one row per label");
    let safe_mode = study::LABELS.iter().position(|l| *l == "Safe Mode").unwrap();
    assert_eq!(outcomes(&all[0])[safe_mode], outcomes(&all[1])[safe_mode], "Safe Mode does not depend on the seed");
    let js = study::json(Family::Paper, 7, &all);
    let pairs = js["comparisons"].as_array().unwrap();
    assert_eq!(pairs.len(), study::COMPARISONS.len());
    assert!(pairs.iter().any(|p| p[1] == "UALfD, no plausibility checks"), "{pairs:?}");
    let md = study::markdown(Family::Paper, 7, &all);
    for label in study::LABELS {
        assert!(md.contains(&format!("| {label} |")), "study lacks the row {label}");
    }
    // No file is left of the seeds' blobs.
    assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 0);

    let out = tmp.path().join("sweep");
    let md = sweep::run_seeds(&seeds, &out, &runs, &eval_cfg(3, 7), tmp.path(), false).unwrap();
    assert!(md.contains("training seeds [3, 4]") && md.contains("| UALfD at p99 |"), "{md}");
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    let per_seed = js["training_seeds"].as_array().unwrap();
    assert_eq!(per_seed.len(), 2);
    for s in per_seed {
        let rows = s["runs"][0]["rows"].as_array().unwrap();
        assert_eq!(
            rows.len(),
            2 * (sweep::PERCENTILES.len() + 1) + 2,
            "UALfD and UALfD2 per threshold, MDN, Safe Mode"
        );
        assert_eq!(s["runs"][0]["episodes"], 3);
    }
    let png = std::fs::read(out.join("sweep_sparse.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG") && png.len() > 5000);
}
