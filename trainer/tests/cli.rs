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

/// A fresh temporary directory, removed when dropped (also when a test fails).
fn dir(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("mdn-train-cli-{name}-")).tempdir().unwrap()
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
    let tmp = dir("flow");
    let d = tmp.path().to_path_buf();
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
    let tmp = dir("errors");
    let d = tmp.path().to_path_buf();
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
    let tmp = dir("calibrate");
    let d = tmp.path().to_path_buf();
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
    let tmp = dir("quantise");
    let d = tmp.path().to_path_buf();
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
/// Runs with stdout a pipe whose reader is closed before the program starts,
/// so its first write fails whatever the timing (as `mdn-train … | head -0`).
fn run_with_closed_stdout(args: &[&str]) -> Output {
    let (reader, writer) = std::io::pipe().expect("pipe");
    drop(reader);
    bin().args(args).stdout(writer).output().expect("run mdn-train")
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
    let tmp = dir("pipe");
    let d = tmp.path().to_path_buf();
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
    let tmp = dir("noheader");
    let d = tmp.path().to_path_buf();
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

/// Runs `mdn-train ARGS`; asserts exit 1 and that stderr holds every needle; returns stderr.
fn fails(args: &[&str], needles: &[&str]) -> String {
    let out = run(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: stderr lacks '{n}': {err}");
    }
    err
}

#[test]
fn diverged_training_fails_and_writes_no_blob() {
    let tmp = dir("diverged");
    let d = tmp.path().to_path_buf();
    let data = d.join("train.csv");
    write_data(&data, 200);
    let mut text = std::fs::read_to_string(&data).unwrap();
    text.push_str("0.5,0.5,1e30,0\n");
    let huge = d.join("huge.csv");
    std::fs::write(&huge, text).unwrap();
    let blob = d.join("m.blob");
    let base = ["train", "--n-inputs", "2", "--hidden", "8,8", "--epochs", "3", "--quiet", "--out", s(&blob)];
    for (file, extra, needle) in [
        (&data, &["--lr", "1e10"][..], "training diverged"),
        (&data, &["--sigma-max", "1e-45"][..], "training diverged"),
        (&huge, &["--val-fraction", "0"][..], "training diverged"),
        (&huge, &["--normalise-outputs"][..], "no finite output at the input mean"),
    ] {
        fails(&[&base[..], &["--data", s(file)], extra].concat(), &[needle, "no blob written"]);
        assert!(!blob.exists(), "{extra:?} wrote a blob");
    }
}

#[test]
fn sizes_the_blob_cannot_hold_are_refused_before_training() {
    let tmp = dir("sizes");
    let d = tmp.path().to_path_buf();
    let data = d.join("train.csv");
    write_data(&data, 100);
    let blob = d.join("m.blob");
    let base = ["train", "--data", s(&data), "--n-inputs", "2", "--epochs", "100000", "--quiet", "--out", s(&blob)];
    let t0 = std::time::Instant::now();
    fails(&[&base[..], &["--mixtures", "5000", "--hidden", "8,8"]].concat(), &["mixture count K 5000", "1 to 4096"]);
    fails(&[&base[..], &["--hidden", "5000,8"]].concat(), &["hidden layer 1 width 5000", "1 to 4096"]);
    fails(&[&base[..], &["--sigma-max", "1e-50"]].concat(), &["sigma_max 1e-50", "f32"]);
    assert!(t0.elapsed().as_secs() < 20, "refused only after training: {:?}", t0.elapsed());
    assert!(!blob.exists());
    // Calibrating on validation rows needs some.
    fails(
        &[&base[..], &["--hidden", "8,8", "--mixtures", "3", "--calibrate-percentile", "99", "--val-fraction", "0"]]
            .concat(),
        &["--calibrate-percentile", "--val-fraction > 0"],
    );
    assert!(!blob.exists());
}

/// A `Network` blob with `kind`, written by mdn-core: second hidden layer
/// tanh(1) everywhere, every mean weight `mean_w`.
fn forged<const K: usize>(kind: mdn_core::blob::ModelKind, mean_w: f32) -> Vec<u8> {
    let mut p = mdn_core::NetworkParts::<2, 4, 4, K, 2>::zeroed();
    p.meta.kind = kind;
    p.b2 = [1.0; 4];
    for row in p.mean_w_tiled.iter_mut() {
        for w in row.iter_mut() {
            *w = [mean_w; 2];
        }
    }
    let net = mdn_core::Network::from_parts(p).unwrap();
    let mut out = vec![0u8; net.blob_len().unwrap()];
    let n = net.write_blob(&mut out).unwrap();
    out.truncate(n);
    out
}

#[test]
fn inconsistent_or_unusable_blobs_are_refused_by_every_command() {
    let tmp = dir("forged");
    let d = tmp.path().to_path_buf();
    let data = d.join("in.csv");
    write_data(&data, 20);
    let regnet = d.join("regnet10.blob");
    std::fs::write(&regnet, forged::<10>(mdn_core::blob::ModelKind::RegNet, 0.0)).unwrap();
    let q = d.join("q.blob");
    for args in [
        vec!["inspect", s(&regnet)],
        vec!["export", s(&regnet)],
        vec!["quantise", s(&regnet), "--out", s(&q)],
        vec!["predict", s(&regnet), "--data", s(&data)],
    ] {
        fails(&args, &["regnet10.blob", "a regnet blob must have K = 1, this one has K = 10"]);
    }
    assert!(!q.exists());
    // Well-formed, but every output overflows: inspect says so and fails.
    let broken = d.join("overflow.blob");
    std::fs::write(&broken, forged::<3>(mdn_core::blob::ModelKind::Mdn, 3.0e38)).unwrap();
    let out = run(&["inspect", s(&broken)]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stdout).contains("checksum OK"));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("overflow.blob: well-formed but unusable: no finite output at the input mean"), "{err}");
    let good = d.join("good.blob");
    std::fs::write(&good, forged::<3>(mdn_core::blob::ModelKind::Mdn, 0.5)).unwrap();
    let out = run(&["inspect", s(&good)]);
    assert!(out.status.success() && String::from_utf8_lossy(&out.stdout).contains("finite at the input mean"));
}

#[test]
fn blob_errors_name_the_file_and_the_stored_value() {
    let tmp = dir("fields");
    let d = tmp.path().to_path_buf();
    let (data, blob) = small_mdn(&d);
    let mut bytes = std::fs::read(&blob).unwrap();
    assert_eq!(&bytes[5..10], &[2, 8, 8, 3, 2], "the varint dimensions");
    bytes.splice(8..9, [0x88, 0x27]); // K = 5000
    let bad = d.join("k5000.blob");
    std::fs::write(&bad, &bytes).unwrap();
    let needles = ["k5000.blob", "each must be 1 to 4096", "K 5000"];
    for args in [vec!["inspect", s(&bad)], vec!["export", s(&bad)], vec!["predict", s(&bad), "--data", s(&data)]] {
        fails(&args, &needles);
    }
    let missing = d.join("absent.blob");
    fails(&["predict", s(&missing), "--data", s(&data)], &["cannot read", "absent.blob"]);
    fails(&["export", s(&missing)], &["cannot read", "absent.blob"]);
}

#[test]
fn help_documents_exit_codes_and_usage_errors_exit_2() {
    let text = String::from_utf8_lossy(&run(&["--help"]).stdout).into_owned();
    assert!(text.contains("0 on success") && text.contains("1 for an error") && text.contains("2 for a usage error"));
    assert_eq!(run(&["train", "--epochs", "x"]).status.code(), Some(2));
    let text = String::from_utf8_lossy(&run(&["train", "--help"]).stdout).into_owned();
    assert!(text.contains("[default: 256,256]") && text.contains("--kind") && text.contains("3.4e38"), "{text}");
}

#[test]
fn old_flag_spellings_still_work() {
    let tmp = dir("aliases");
    let d = tmp.path().to_path_buf();
    let (data, blob) = small_mdn(&d);
    let base = ["train", "--data", s(&data), "--n-inputs", "2", "--hidden", "4,4", "--epochs", "1", "--quiet"];
    for (extra, kind) in [
        (["--kind", "density", "--normalise-outputs"], "density"),
        (["--model", "regnet", "--normalize-outputs"], "regnet"),
    ] {
        let out_blob = d.join(format!("{kind}.blob"));
        let out = run(&[&base[..], &extra[..], &["--out", s(&out_blob)]].concat());
        assert!(out.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&out.stderr));
        let shown = String::from_utf8_lossy(&run(&["inspect", s(&out_blob)]).stdout).into_owned();
        assert!(shown.contains(&format!("kind:        {kind}")), "{shown}");
    }
    let new = run(&["predict", s(&blob), "--data", s(&data)]);
    let old = run(&["predict", "--model", s(&blob), "--data", s(&data)]);
    assert!(new.status.success() && !new.stdout.is_empty());
    assert_eq!(new.stdout, old.stdout);
    assert_eq!(run(&["predict", s(&blob), "--model", s(&blob), "--data", s(&data)]).status.code(), Some(2));
}

#[test]
fn predict_streams_and_a_bad_row_leaves_no_half_written_file() {
    let tmp = dir("stream");
    let d = tmp.path().to_path_buf();
    let (_, blob) = small_mdn(&d);
    let data = d.join("many.csv");
    write_data(&data, 5000);
    let out_csv = d.join("pred.csv");
    let out = run(&["predict", s(&blob), "--data", s(&data), "--out", s(&out_csv)]);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("predicted 5000 rows of ") && err.contains("pred.csv"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    let good = std::fs::read_to_string(&out_csv).unwrap();
    assert_eq!(good.lines().count(), 5001);
    // The same rows through the library, all at once: the same text.
    let x = mdn_train::data::read_csv(
        &data,
        &mdn_train::data::Columns::First(2),
        &mdn_train::data::Columns::First(0),
        mdn_train::data::HeaderRow::Present,
    )
    .unwrap()
    .x;
    let p = mdn_train::predict::predict(&std::fs::read(&blob).unwrap(), &x, Default::default()).unwrap();
    assert_eq!(
        good.lines().nth(4321).unwrap(),
        p.rows[4320].iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(",")
    );
    // Line 4500 is bad: --out keeps the previous predictions, stdout has the 4498 rows before it.
    let mut lines: Vec<String> = std::fs::read_to_string(&data).unwrap().lines().map(String::from).collect();
    lines[4499] = "1,oops".into();
    std::fs::write(&data, lines.join("\n")).unwrap();
    let needles = ["many.csv, line 4500", "has 2 fields"];
    fails(&["predict", s(&blob), "--data", s(&data), "--out", s(&out_csv)], &needles);
    assert_eq!(std::fs::read_to_string(&out_csv).unwrap(), good);
    let leftovers: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    let out = run(&["predict", s(&blob), "--data", s(&data)]);
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(text.lines().count(), 4499);
    assert!(good.starts_with(&*text), "stdout is the good prefix");
}

#[test]
fn an_ensemble_packs_inspects_quantises_and_refuses_nonsense() {
    let tmp = dir("ensemble");
    let d = tmp.path().to_path_buf();
    let data = d.join("train.csv");
    write_data(&data, 120);
    let base = ["train", "--data", s(&data), "--n-inputs", "2", "--hidden", "8,8", "--epochs", "2", "--quiet"];
    let members: Vec<PathBuf> = (1..=3).map(|i| d.join(format!("m{i}.blob"))).collect();
    for (i, m) in members.iter().enumerate() {
        let seed = (i + 1).to_string();
        let out = run(&[&base[..], &["--out", s(m), "--mixtures", "3", "--seed", &seed]].concat());
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let e = d.join("ensemble.blob");
    let out = run(&["ensemble", s(&members[0]), s(&members[1]), s(&members[2]), "--out", s(&e)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let bytes = std::fs::read(&e).unwrap();
    let blob = mdn_core::ensemble::EnsembleBlob::parse(&bytes).unwrap();
    assert!(blob.members().eq(members
        .iter()
        .map(|m| std::fs::read(m).unwrap())
        .collect::<Vec<_>>()
        .iter()
        .map(|m| m.as_slice())));
    let shown = String::from_utf8_lossy(&run(&["inspect", s(&e)]).stdout).to_string();
    assert!(
        shown.contains("ensemble blob v1, checksum OK; 3 members")
            && shown.contains("member 2:")
            && shown.contains("seed 3"),
        "{shown}"
    );

    let q = d.join("ensemble.q.blob");
    let out = run(&["quantise", s(&e), "--out", s(&q), "--data", s(&data)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let qbytes = std::fs::read(&q).unwrap();
    let qblob = mdn_core::ensemble::EnsembleBlob::parse(&qbytes).unwrap();
    assert_eq!((qblob.len(), qblob.format_version()), (3, mdn_core::blob::FIXED_FORMAT_VERSION));

    // A member twice, a member of another shape, a mixed format: refused, the file named, nothing written.
    let bad = d.join("bad.blob");
    fails(
        &["ensemble", s(&members[0]), s(&members[1]), s(&members[0]), "-o", s(&bad)],
        &["m1.blob", "members 0 and 2 are the same blob"],
    );
    let wide = d.join("wide.blob");
    assert!(run(&[&base[..], &["--out", s(&wide), "--mixtures", "4"]].concat()).status.success());
    fails(
        &["ensemble", s(&members[0]), s(&wide), "-o", s(&bad)],
        &["wide.blob", "mixture count K is 4 in the blob, 3 expected"],
    );
    let single_q = d.join("single.q.blob");
    assert!(run(&["quantise", s(&members[1]), "--out", s(&single_q)]).status.success());
    fails(
        &["ensemble", s(&members[0]), s(&single_q), "-o", s(&bad)],
        &["single.q.blob", "ensemble member 1", "version 2"],
    );
    assert!(!bad.exists());
}

#[test]
fn commands_that_take_one_network_name_an_ensemble() {
    let tmp = dir("ensemble-refused");
    let d = tmp.path().to_path_buf();
    let (data, blob) = small_mdn(&d);
    let e = d.join("e.blob");
    assert!(run(&["ensemble", s(&blob), "--out", s(&e)]).status.success());
    fails(
        &["predict", s(&e), "--data", s(&data), "--n-inputs", "2"],
        &["e.blob: an ensemble blob; this command takes one network blob"],
    );
    fails(&["export", s(&e)], &["an ensemble blob"]);
}

fn onnx_fixture(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/onnx").join(name).to_str().unwrap().to_string()
}

#[test]
fn import_writes_a_blob_that_inspect_and_quantise_read() {
    let tmp = dir("import");
    let blob = tmp.path().join("mdn.blob");
    let out = run(&["import", &onnx_fixture("mdn_batch_opset17.onnx"), "--out", s(&blob)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("opset 17")
            && text.contains("K = 3, D = 2")
            && text.contains("input statistics from the graph, output statistics from the graph"),
        "{text}"
    );
    let inspect = String::from_utf8_lossy(&run(&["inspect", s(&blob)]).stdout).into_owned();
    assert!(inspect.contains("4 -> 16 -> 16") && inspect.contains("onnx opset 17 pytorch"), "{inspect}");
    let fixed = tmp.path().join("mdn_fixed.blob");
    let q = run(&["quantise", s(&blob), "--out", s(&fixed)]);
    assert!(q.status.success(), "{}", String::from_utf8_lossy(&q.stderr));
    assert!(String::from_utf8_lossy(&run(&["inspect", s(&fixed)]).stdout).contains("fixed"));
}

#[test]
fn import_refusals_name_the_file_and_the_node_and_write_nothing() {
    let tmp = dir("import-bad");
    let blob = tmp.path().join("mdn.blob");
    let relu = onnx_fixture("refused_relu.onnx");
    let out = run(&["import", &relu, "--out", s(&blob)]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("refused_relu.onnx") && err.contains("\"/Relu\"") && err.contains("tanh"), "{err}");
    assert!(!blob.exists(), "no blob after a refusal");
    // Statistics of the wrong length, and statistics the graph has already.
    let single = onnx_fixture("mdn_single_opset18.onnx");
    let out = run(&["import", &single, "--out", s(&blob), "--input-mean", "0,0", "--input-std", "1,1"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("2 input means and 2 deviations for 4 inputs"));
    let batch = onnx_fixture("mdn_batch_opset17.onnx");
    let out = run(&["import", &batch, "--out", s(&blob), "--input-mean=0,0,0,0", "--input-std", "1,1,1,1"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("normalises its input too"));
    let out = run(&["import", &single, "--out", s(&blob), "--input-mean=0,0,0,0", "--input-std", "1,-1,1,1"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("input 1's standard deviation -1"));
    // Not ONNX at all, and a missing file.
    let out = run(&["import", s(&tmp.path().join("nothing.onnx")), "--out", s(&blob)]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read"));
    let junk = tmp.path().join("junk.onnx");
    std::fs::write(&junk, b"\xff\xff\xff\xff not protobuf").unwrap();
    let out = run(&["import", s(&junk), "--out", s(&blob)]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("not an ONNX model"));
    assert!(!blob.exists());
}

/// `--out /dev/null` writes into the device: renaming a finished file over it
/// (the atomic write of a regular file) would replace it with a regular file.
#[cfg(unix)]
#[test]
fn output_to_a_device_leaves_the_device_in_place() {
    use std::os::unix::fs::FileTypeExt;
    let tmp = dir("device");
    let (data, blob) = (tmp.path().join("d.csv"), tmp.path().join("m.blob"));
    write_data(&data, 200);
    let out = run(&["import", &onnx_fixture("mdn_batch_opset17.onnx"), "--out", s(&blob)]);
    assert!(out.status.success());
    for args in [
        vec!["predict", s(&blob), "--data", s(&data), "--out", "/dev/null"],
        vec!["quantise", s(&blob), "--out", "/dev/null"],
    ] {
        let out = run(&args);
        assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        let kind = std::fs::metadata("/dev/null").unwrap().file_type();
        assert!(kind.is_char_device(), "{args:?} replaced /dev/null");
    }
}

#[test]
fn keygen_sign_verify_and_every_refusal() {
    let tmp = dir("signed");
    let d = tmp.path();
    let (key, other) = (d.join("key"), d.join("other"));
    let blob = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/mdn_k10_fixed.blob"));
    for k in [&key, &other] {
        let o = run(&["keygen", "--out", s(k)]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let public = std::fs::read_to_string(d.join("key.pub")).unwrap();
    let secret = std::fs::read_to_string(&key).unwrap();
    let secret_hex = secret.split_once(' ').unwrap().1.trim();
    let signed = d.join("signed.blob");
    let o = run(&["sign", s(&blob), "--key", s(&key), "--model-version", "5", "--out", s(&signed)]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && out.contains("model version 5"), "{out}");
    assert!(
        !out.contains(secret_hex)
            && !std::fs::read(&signed).unwrap().windows(8).any(|w| secret.as_bytes().starts_with(w))
    );
    let verify = |file: &Path, public: &Path, minimum: &str| {
        run(&["verify", s(file), "--public", s(public), "--minimum-version", minimum])
    };
    let o = verify(&signed, &d.join("key.pub"), "5");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains(public.split_once(' ').unwrap().1.get(..16).unwrap()));
    // Refusals: exit 1, the file and the reason named.
    let mut tampered = std::fs::read(&signed).unwrap();
    tampered[1000] ^= 0x10;
    let bad = d.join("tampered.blob");
    std::fs::write(&bad, &tampered).unwrap();
    for (file, public, minimum, reason) in [
        (&bad, d.join("key.pub"), "0", "does not verify"),
        (&signed, d.join("other.pub"), "0", "not for this key"),
        (&signed, d.join("key.pub"), "6", "rollback refused"),
        (&blob, d.join("key.pub"), "0", "bad magic"),
    ] {
        let o = verify(file, &public, minimum);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains(reason) && err.contains(s(file)), "{reason}: {err}");
    }
    // A key file others can read, and a key that exists, are refused; nothing is written.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&other, std::fs::Permissions::from_mode(0o644)).unwrap();
        let out = d.join("never.blob");
        let o = run(&["sign", s(&blob), "--key", s(&other), "--model-version", "1", "--out", s(&out)]);
        assert_eq!(o.status.code(), Some(1));
        assert!(String::from_utf8_lossy(&o.stderr).contains("chmod 600") && !out.exists());
    }
    let o = run(&["keygen", "--out", s(&key)]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(std::fs::read_to_string(&key).unwrap(), secret, "the old key is kept");
    // Signing a signed blob is refused.
    let o = run(&["sign", s(&signed), "--key", s(&key), "--model-version", "1", "--out", s(&d.join("x"))]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("signed already"));
}
