//! The `mdn-train` binary end to end: train, inspect, export, predict, and
//! its errors (exit code 1, a message naming the problem).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mdn-train"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run mdn-train")
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mdn-train-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write_data(path: &Path, rows: usize) {
    let mut s = String::from("a,b,y0,y1\n");
    for i in 0..rows {
        let a = (i as f32 * 0.37).sin() * 3.0;
        let b = (i as f32 * 0.11).cos();
        let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
        s.push_str(&format!("{a},{b},{},{}\n", sign * (1.0 + a.abs()), a * b));
    }
    std::fs::write(path, s).unwrap();
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn train_inspect_export_predict() {
    let d = dir("flow");
    let data = d.join("train.csv");
    write_data(&data, 300);
    for (model, extra) in
        [("mdn", vec!["--mixtures", "3"]), ("density", vec![]), ("regnet", vec![]), ("mc-dropout", vec![])]
    {
        let blob = d.join(format!("{model}.blob"));
        let mut args = vec![
            "train",
            "--data",
            s(&data),
            "--n-inputs",
            "2",
            "--out",
            s(&blob),
            "--model",
            model,
            "--hidden",
            "8,8",
            "--epochs",
            "3",
            "--quiet",
        ];
        args.extend(extra);
        let out = run(&args);
        assert!(out.status.success(), "{model}: {}", String::from_utf8_lossy(&out.stderr));

        let out = run(&["inspect", s(&blob)]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success());
        assert!(text.contains("checksum OK") && text.contains("2 -> 8 -> 8"), "{text}");
        assert!(text.contains(&format!("kind:        {model}")), "{text}");

        let json_path = d.join(format!("{model}.json"));
        assert!(run(&["export", s(&blob), "--out", s(&json_path)]).status.success());
        let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json_path).unwrap()).unwrap();
        assert_eq!(json["dims"]["input"], 2);
        assert_eq!(json["layers"]["w1"].as_array().unwrap().len(), 2);
        assert_eq!(json["layers"]["w1"][0].as_array().unwrap().len(), 8);

        let pred = d.join(format!("{model}.pred.csv"));
        let out = run(&["predict", "--model", s(&blob), "--data", s(&data), "--out", s(&pred)]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let text = std::fs::read_to_string(&pred).unwrap();
        let mut lines = text.lines();
        let header = lines.next().unwrap();
        assert!(header.starts_with("mean_0,map_0,explained_0,unexplained_0,total_0,mean_1"), "{header}");
        let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
        assert_eq!(rows.len(), 300);
        for r in &rows {
            assert!(r.iter().take(13).all(|v| v.is_finite()), "{r:?}");
            assert!(r[13] == r[10].ln() || (r[10] == 0.0 && r[13] == f64::NEG_INFINITY));
            assert!(r[2] >= 0.0 && r[3] > 0.0, "variances must be non-negative: {r:?}");
            assert!((r[4] - (r[2] + r[3])).abs() <= 1e-9 * r[4].max(1.0));
        }
        if model == "density" || model == "regnet" {
            assert!(rows.iter().all(|r| r[2] == 0.0), "{model}: K = 1 has no explained variance");
        }
        if model == "mc-dropout" {
            assert!(rows.iter().any(|r| r[2] > 0.0), "MC dropout's epistemic variance must be positive somewhere");
        }
    }
}

#[test]
fn errors_are_clear_and_exit_1() {
    let d = dir("errors");
    let data = d.join("bad.csv");
    std::fs::write(&data, "a,y\n1,2\n3,oops\n").unwrap();
    let out = run(&["train", "--data", s(&data), "--n-inputs", "1", "--out", s(&d.join("m.blob")), "--quiet"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("line 3") && err.contains("'oops' is not a number"), "{err}");

    // A corrupted blob: inspect and predict name the problem, no panic.
    let good = d.join("good.csv");
    write_data(&good, 50);
    let blob = d.join("m.blob");
    assert!(run(&[
        "train",
        "--data",
        s(&good),
        "--n-inputs",
        "2",
        "--out",
        s(&blob),
        "--hidden",
        "4,4",
        "--epochs",
        "1",
        "--quiet"
    ])
    .status
    .success());
    let mut bytes = std::fs::read(&blob).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x10;
    let bad = d.join("bad.blob");
    std::fs::write(&bad, &bytes).unwrap();
    for args in [vec!["inspect", s(&bad)], vec!["predict", "--model", s(&bad), "--data", s(&good)]] {
        let out = run(&args);
        assert_eq!(out.status.code(), Some(1));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("checksum mismatch"), "{err}");
        assert!(!err.contains("panicked"));
    }
    for (opt, value) in [("--epochs", "0"), ("--keep", "1.5"), ("--hidden", "0,4"), ("--val-fraction", "1")] {
        let out = run(&["train", "--data", s(&good), "--n-inputs", "2", "--out", s(&blob), opt, value, "--quiet"]);
        assert_eq!(out.status.code(), Some(1), "{opt} {value}");
        assert!(String::from_utf8_lossy(&out.stderr).contains(opt), "{opt}: {}", String::from_utf8_lossy(&out.stderr));
    }
    let out = run(&["inspect", s(&d.join("missing.blob"))]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read"));
}

#[test]
fn help_explains_every_option() {
    let out = run(&["train", "--help"]);
    let text = String::from_utf8_lossy(&out.stdout);
    for opt in [
        "--weight-decay",
        "--mixtures",
        "--sigma-max",
        "--nll-epsilon",
        "--patience",
        "--seed",
        "--keep",
        "[default: 10]",
    ] {
        assert!(text.contains(opt), "train --help lacks {opt}");
    }
}

#[test]
fn a_calibrated_threshold_is_stored_and_shown() {
    let d = dir("calibrate");
    let data = d.join("train.csv");
    write_data(&data, 200);
    let blob = d.join("mdn.blob");
    let base = ["train", "--data", s(&data), "--n-inputs", "2", "--hidden", "8,8", "--epochs", "2", "--quiet"];
    let out = run(&[&base[..], &["--out", s(&blob), "--mixtures", "3", "--calibrate-percentile", "95"]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("safe-mode threshold: ln(explained variance) >"), "{text}");
    let shown = String::from_utf8_lossy(&run(&["inspect", s(&blob)]).stdout).to_string();
    assert!(shown.contains("threshold:   ln(explained variance) > "), "{shown}");
    assert!(!shown.contains("threshold:   none"), "{shown}");
    // Nothing to calibrate on a RegNet; out-of-range percentiles are refused before training.
    for extra in [&["--model", "regnet", "--calibrate-percentile", "95"][..], &["--calibrate-percentile", "120"][..]] {
        let out = run(&[&base[..], &["--out", s(&d.join("x.blob"))], extra].concat());
        assert_eq!(out.status.code(), Some(1));
        assert!(String::from_utf8_lossy(&out.stderr).contains("--calibrate-percentile"));
        assert!(!d.join("x.blob").exists());
    }
}

#[test]
fn quantise_writes_a_fixed_point_blob_that_inspect_reads() {
    let d = dir("quantise");
    let data = d.join("train.csv");
    write_data(&data, 120);
    let blob = d.join("mdn.blob");
    let base = ["train", "--data", s(&data), "--n-inputs", "2", "--hidden", "8,8", "--epochs", "2", "--quiet"];
    assert!(run(&[&base[..], &["--out", s(&blob), "--mixtures", "3"]].concat()).status.success());
    let q = d.join("mdn.q.blob");
    let out = run(&["quantise", s(&blob), "--out", s(&q), "--data", s(&data)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("weight exponents") && text.contains("calibration:"), "{text}");
    let bytes = std::fs::read(&q).unwrap();
    assert!(mdn_core::fixed::QBlob::parse(&bytes).is_ok());
    let shown = String::from_utf8_lossy(&run(&["inspect", s(&q)]).stdout).to_string();
    assert!(shown.contains("fixed-point blob v2, checksum OK") && shown.contains("2 -> 8 -> 8"), "{shown}");
    // A fixed-point blob is not an f32 input to quantise; a corrupt one is named.
    let out = run(&["quantise", s(&q), "--out", s(&d.join("x.blob"))]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unsupported blob format version 2"));
}

/// Runs mdn-train with ARGS and a standard output whose reader has gone away
/// (`mdn-train … | head -c 0`); returns the output (stderr captured).
fn run_with_closed_stdout(args: &[&str]) -> Output {
    let mut child = bin()
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run mdn-train");
    drop(child.stdout.take());
    child.wait_with_output().unwrap()
}

/// A small trained MDN (K = 3, 2 -> 8 -> 8) and its training data, in `d`.
fn small_mdn(d: &Path) -> (PathBuf, PathBuf) {
    let (data, blob) = (d.join("train.csv"), d.join("mdn.blob"));
    write_data(&data, 200);
    let args = ["train", "--data", s(&data), "--n-inputs", "2", "--hidden", "8,8", "--epochs", "2", "--quiet"];
    let out = run(&[&args[..], &["--mixtures", "3", "--out", s(&blob)]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    (data, blob)
}

#[test]
fn a_closed_stdout_ends_quietly_with_exit_0() {
    let d = dir("pipe");
    let (data, blob) = small_mdn(&d);
    for args in [
        vec!["export", s(&blob)],
        vec!["inspect", s(&blob)],
        vec!["predict", "--model", s(&blob), "--data", s(&data)],
        vec!["train", "--data", s(&data), "--n-inputs", "2", "--hidden", "4,4", "--epochs", "1", "--quiet", "--out"],
    ] {
        let mut args = args.clone();
        let extra = d.join("pipe.blob");
        if args[0] == "train" {
            args.push(s(&extra));
        }
        let out = run_with_closed_stdout(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{args:?}: {err}");
        assert!(err.is_empty(), "{args:?} wrote to stderr: {err}");
    }
}

#[test]
fn predict_refuses_a_file_without_a_header_unless_told() {
    let d = dir("noheader");
    let (data, blob) = small_mdn(&d);
    let text = std::fs::read_to_string(&data).unwrap();
    let headerless = d.join("rows.csv");
    std::fs::write(&headerless, text.split_once('\n').unwrap().1).unwrap();
    let out = run(&["predict", "--model", s(&blob), "--data", s(&headerless)]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("rows.csv: the first line") && err.contains("--no-header"), "{err}");
    // With --no-header every line is predicted, in order: the same numbers as with the header.
    let with = run(&["predict", "--model", s(&blob), "--data", s(&data)]);
    let without = run(&["predict", "--model", s(&blob), "--data", s(&headerless), "--no-header"]);
    assert!(without.status.success(), "{}", String::from_utf8_lossy(&without.stderr));
    assert_eq!(String::from_utf8_lossy(&without.stdout), String::from_utf8_lossy(&with.stdout));
    assert_eq!(String::from_utf8_lossy(&with.stdout).lines().count(), 201);
}
