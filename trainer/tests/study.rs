//! The synthetic study end to end on `--quick` settings.

use mdn_train::study::{run, StudyConfig};

#[test]
fn quick_study_writes_everything_and_sees_the_noisy_quadrant() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().to_path_buf();
    let report = run(&StudyConfig::quick(1), &out, false).unwrap();

    for f in [
        "absence.png",
        "heavy_noise.png",
        "composition.png",
        "absence_weight_decay.png",
        "composition_reconstruction.png",
    ] {
        let bytes = std::fs::read(out.join(f)).unwrap_or_else(|_| panic!("{f} missing"));
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n") && bytes.len() > 10_000, "{f} is not a real PNG");
    }
    let md = std::fs::read_to_string(out.join("metrics.md")).unwrap();
    assert!(md.contains("Table 1") && md.contains("Table 2") && md.contains("25.15x"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(json["table1"], report["table1"]);
    assert_eq!(json["measures"].as_array().map(Vec::len), report["measures"].as_array().map(Vec::len));
    // Per scenario: MDN, density network, MC dropout, the spectrally normalised MDN; two more weight decays.
    assert_eq!(std::fs::read_dir(out.join("models")).unwrap().count(), 14);

    let rows = report["measures"].as_array().unwrap();
    assert!(rows.len() >= 24);
    for r in rows {
        let auroc = r["auroc"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&auroc), "{r}");
        for k in ["inside", "outside"] {
            let v = r[k].as_f64().unwrap();
            assert!(v.is_finite() && v >= 0.0, "{r}");
        }
    }
    let find = |scenario: &str, model: &str, measure: &str| {
        rows.iter().find(|r| r["scenario"] == scenario && r["model"] == model && r["measure"] == measure).unwrap()
    };
    // The robust claim: the MDN's unexplained variance is higher in the noisy quadrant.
    let noisy = find("heavy_noise", "MDN K=10", "unexplained");
    assert!(noisy["inside"].as_f64().unwrap() > noisy["outside"].as_f64().unwrap(), "{noisy}");
    // An input distance finds the quadrant without data by construction; the
    // ensemble and the feature density are scored in every scenario.
    let empty = find("absence", "MDN K=10 novelty", "coreset distance");
    assert!(empty["auroc"].as_f64().unwrap() > 0.8, "{empty}");
    for scenario in ["absence", "heavy_noise", "composition"] {
        find(scenario, "MDN K=10 novelty", "feature density");
        find(scenario, "MDN K=10 novelty", "feature density (SN)");
        find(scenario, "ensemble (M=5)", "epistemic");
    }

    let c = &report["composition"];
    assert!(c["test_nll_mdn_k10"].as_f64().unwrap().is_finite() && c["test_nll_mdn_k1"].as_f64().unwrap().is_finite());
    let rho = c["spearman_explained_vs_abs_f"].as_f64().unwrap();
    assert!((-1.0..=1.0).contains(&rho));
    let t = &report["timing"];
    assert!(t["mc_dropout_ms"].as_f64().unwrap() > 0.0 && t["mdn_mdn_core_ms"].as_f64().unwrap() > 0.0);
    assert_eq!(report["table1"].as_array().unwrap().len(), 3);
}
