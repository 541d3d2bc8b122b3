//! The driving pipeline end to end on small settings: demonstrations →
//! training → blobs → every policy on short episodes → report.

use firmware_sim::sim::eval::{Traffic, POLICIES};
use firmware_sim::sim::pipeline::{
    demonstrations, evaluate_and_report, load_models, train_models, write_demos, PipelineConfig,
};
use firmware_sim::sim::traffic::TrafficConfig;

#[test]
fn small_pipeline_runs_every_policy_and_writes_the_report() {
    let dir = std::env::temp_dir().join(format!("fw-pipeline-{}", std::process::id()));
    let cfg = PipelineConfig {
        seed: 3,
        demo_traffic: 2,
        demo_episodes: 3,
        epochs: 2,
        hidden: [256, 256],
        eval_episodes: 2,
        threshold_percentile: 99.0,
    };
    let (rows, stats) = demonstrations(&cfg, false);
    assert!(stats.rows > 300 && stats.discarded < stats.episodes, "{stats:?}");
    std::fs::create_dir_all(&dir).unwrap();
    write_demos(&dir.join("demos.csv"), &rows).unwrap();
    let csv = std::fs::read_to_string(dir.join("demos.csv")).unwrap();
    assert!(csv.starts_with("dF_L,dF_C,dF_R,dB_L,dB_C,dB_R,d_dev,cos_theta,sin_theta\n"));
    assert_eq!(csv.lines().count(), rows.len() + 1);

    train_models(&rows, &cfg, &dir.join("models"), false).unwrap();
    assert!(load_models(&dir.join("models")).is_ok());
    let traffic = Traffic::Generated(TrafficConfig { frames: 700, ..TrafficConfig::default() });
    let md = evaluate_and_report(&dir.join("models"), &dir, 2, 1, &traffic, false).unwrap();
    for p in POLICIES {
        assert!(md.contains(p), "report lacks {p}");
    }
    assert!(md.contains("Table 3") && md.contains("Table 4"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    let densities = json.as_array().unwrap();
    assert_eq!(densities.len(), 2);
    for d in densities {
        let rows = d["rows"].as_array().unwrap();
        assert_eq!(rows.len(), 6);
        for r in rows {
            assert_eq!(r["nan_commands"], 0, "{r}");
            assert_eq!(r["episodes"], 2);
            let c = r["collision_pct"].as_f64().unwrap();
            assert!((0.0..=100.0).contains(&c));
        }
        assert_eq!(rows[5]["safe_share"], 1.0, "Safe Mode is always safe");
    }
    for f in ["trajectories.png", "variance_along_road.png"] {
        let b = std::fs::read(dir.join(f)).unwrap();
        assert!(b.starts_with(b"\x89PNG") && b.len() > 5000, "{f}");
    }
    // A corrupt blob is a named error, not a panic.
    let bad = dir.join("models").join("mdn_k1.blob");
    let mut bytes = std::fs::read(&bad).unwrap();
    bytes[100] ^= 1;
    std::fs::write(&bad, bytes).unwrap();
    let err = load_models(&dir.join("models")).err().expect("corrupt blob rejected").to_string();
    assert!(err.contains("mdn_k1.blob") && err.contains("checksum"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_same_seed_gives_the_same_report_bytes_twice() {
    let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let traffic = Traffic::Generated(TrafficConfig { frames: 700, ..TrafficConfig::default() });
    let read = |dir: &std::path::Path| {
        ["report.md", "report.json", "trajectories.png"].map(|f| std::fs::read(dir.join(f)).unwrap())
    };
    let dirs: Vec<std::path::PathBuf> =
        (0..2).map(|i| std::env::temp_dir().join(format!("fw-sim-determinism-{i}-{}", std::process::id()))).collect();
    for d in &dirs {
        evaluate_and_report(&models, d, 6, 42, &traffic, false).unwrap();
    }
    assert!(read(&dirs[0]) == read(&dirs[1]), "two runs with seed 42 wrote different bytes");
    evaluate_and_report(&models, &dirs[1], 6, 43, &traffic, false).unwrap();
    assert!(read(&dirs[0])[1] != read(&dirs[1])[1], "another seed must give another report");
}
