//! Bad input to `driving-study eval` and `shift`, each case found by trying it: a clear
//! error naming the file and the value (exit 1), never a panic (exit 101),
//! and no output folder left behind.

use mdn_core::blob::ModelKind;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_driving-study");
const SHIPPED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models");

/// A fresh temporary directory, removed when dropped (also when a test fails).
fn temp(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("fw-bad-input-{name}-")).tempdir().unwrap()
}

/// Runs `driving-study eval ARGS --out OUT`; returns (exit code, stderr).
fn eval(args: &[&str], out: &Path) -> (i32, String) {
    let o = Command::new(BIN).arg("eval").args(args).arg("--out").arg(out).output().expect("run driving-study");
    (o.status.code().unwrap_or(-1), String::from_utf8_lossy(&o.stderr).into_owned())
}

/// Asserts a clean failure: exit 1, stderr containing every `needle`, no output folder.
fn fails_cleanly(args: &[&str], dir: &Path, needles: &[&str]) {
    let out = dir.join("out");
    let (code, err) = eval(args, &out);
    assert_eq!(code, 1, "exit code for {args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr for {args:?} lacks '{n}': {err}");
    }
    assert!(!out.exists(), "{args:?} left an output folder");
    let leftovers: Vec<_> = std::fs::read_dir(dir).unwrap().flatten().filter(|e| e.file_name() != "in").collect();
    assert!(
        leftovers.iter().all(|e| !e.file_name().to_string_lossy().contains("partial")),
        "a staging folder was left"
    );
}

#[test]
fn zero_episodes_is_an_error_and_writes_nothing() {
    let tmp = temp("zero");
    let d = tmp.path().to_path_buf();
    fails_cleanly(&["--episodes", "0"], &d, &["--episodes", "0"]);
}

#[test]
fn unknown_traffic_preset_lists_the_valid_ones() {
    let tmp = temp("preset");
    let d = tmp.path().to_path_buf();
    fails_cleanly(&["--traffic", "us101-0900", "--episodes", "1"], &d, &["us101-0900", "sparse"]);
}

#[test]
fn bad_ngsim_files_are_named_errors() {
    let tmp = temp("ngsim");
    let d = tmp.path().to_path_buf();
    let header = "Vehicle_ID,Frame_ID,Total_Frames,Global_Time,Local_X,Local_Y,Global_X,Global_Y,v_Length,v_Width,v_Class,v_Vel,v_Acc,Lane_ID,Preceding,Following,Space_Headway,Time_Headway";
    let row = |frame: &str, y: &str, vel: &str| format!("1 {frame} 1 0 18.0 {y} 0 0 15 6 2 {vel} 0 3 0 0 0 0");
    let cases: [(&str, String, &[&str]); 6] = [
        ("empty.txt", String::new(), &["empty.txt", "no vehicle records"]),
        ("blank.txt", "\n  \n\n".into(), &["blank.txt", "no vehicle records"]),
        ("header.csv", format!("{header}\n"), &["header.csv", "no vehicle records"]),
        // One row with the largest frame number: refused at once, not after hours.
        ("one_row.txt", row("4294967295", "100", "30"), &["one_row.txt", "frames"]),
        ("huge_y.txt", row("1", "1e40", "30"), &["huge_y.txt", "Local_Y"]),
        ("huge_v.txt", row("1", "100", "1e40"), &["huge_v.txt", "v_Vel"]),
    ];
    for (name, text, needles) in cases {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        let t0 = std::time::Instant::now();
        fails_cleanly(&["--ngsim", p.to_str().unwrap(), "--episodes", "2"], &d, needles);
        assert!(t0.elapsed().as_secs() < 60, "{name} took {:?}", t0.elapsed());
        std::fs::remove_file(&p).unwrap();
    }
}

#[test]
fn a_csv_with_a_byte_order_mark_is_read() {
    let tmp = temp("bom");
    let d = tmp.path().to_path_buf();
    let csv = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../simulator/tests/data/us101_sample.csv"))
        .unwrap();
    let p = d.join("bom.csv");
    std::fs::write(&p, format!("\u{feff}{csv}")).unwrap();
    // It reads; its 3 frames are then too short for an episode, which is the error.
    fails_cleanly(&["--ngsim", p.to_str().unwrap(), "--episodes", "2"], &d, &["bom.csv", "3 frames cannot hold"]);
}

/// The shipped blobs copied into a fresh folder, with `edit` applied.
fn models_with(dir: &Path, edit: impl FnOnce(&Path)) -> PathBuf {
    let m = dir.join("models");
    std::fs::create_dir_all(&m).unwrap();
    for f in ["mdn_k10.blob", "mdn_k1.blob", "regnet.blob"] {
        std::fs::copy(Path::new(SHIPPED).join(f), m.join(f)).unwrap();
    }
    edit(&m);
    m
}

/// The shipped MDN (K = 10) blob rewritten with `change` applied to its network.
fn rewritten_mdn(change: impl FnOnce(&mut mdn_core::NetworkParts<7, 256, 256, 10, 2>)) -> Vec<u8> {
    let mut net = Box::new(mdn_core::Network::<7, 256, 256, 10, 2>::zeroed());
    net.load_into(&std::fs::read(Path::new(SHIPPED).join("mdn_k10.blob")).unwrap()).unwrap();
    let mut parts = Box::new(net.to_parts());
    change(&mut parts);
    let net = Box::new(mdn_core::Network::from_parts(*parts).unwrap());
    let mut out = vec![0u8; net.blob_len().unwrap()];
    let n = net.write_blob(&mut out).unwrap();
    out.truncate(n);
    out
}

#[test]
fn blobs_of_the_wrong_kind_or_without_finite_outputs_are_refused() {
    let tmp = temp("models");
    let d = tmp.path().to_path_buf();
    // A RegNet where the density network belongs.
    let m = models_with(&d, |m| {
        std::fs::copy(m.join("regnet.blob"), m.join("mdn_k1.blob")).unwrap();
    });
    fails_cleanly(&["--models", m.to_str().unwrap(), "--episodes", "1"], &d, &["mdn_k1.blob", "RegNet"]);
    // An untrained blob as the MDN.
    std::fs::write(m.join("mdn_k10.blob"), rewritten_mdn(|p| p.meta.kind = ModelKind::Untrained)).unwrap();
    std::fs::copy(Path::new(SHIPPED).join("mdn_k1.blob"), m.join("mdn_k1.blob")).unwrap();
    fails_cleanly(&["--models", m.to_str().unwrap(), "--episodes", "1"], &d, &["mdn_k10.blob", "Untrained"]);
    // A valid MDN whose every output overflows.
    let broken = rewritten_mdn(|p| {
        for row in p.mean_w_tiled.iter_mut() {
            for w in row.iter_mut() {
                *w = [3.0e38; 2];
            }
        }
    });
    std::fs::write(m.join("mdn_k10.blob"), broken).unwrap();
    fails_cleanly(&["--models", m.to_str().unwrap(), "--episodes", "1"], &d, &["mdn_k10.blob", "no finite output"]);
    // A missing blob.
    std::fs::copy(Path::new(SHIPPED).join("mdn_k10.blob"), m.join("mdn_k10.blob")).unwrap();
    std::fs::remove_file(m.join("regnet.blob")).unwrap();
    fails_cleanly(&["--models", m.to_str().unwrap(), "--episodes", "1"], &d, &["regnet.blob"]);
}

#[test]
fn a_closed_stdout_is_a_normal_end() {
    let tmp = temp("pipe");
    let d = tmp.path().to_path_buf();
    let out = d.join("out");
    // The reader is gone before the program starts, so its first write fails.
    let (reader, writer) = std::io::pipe().expect("pipe");
    drop(reader);
    let o = Command::new(BIN).args(["eval", "--episodes", "2", "--out"]).arg(&out).stdout(writer).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("report.md").exists(), "the report was still written");
}

#[test]
fn models_of_two_families_or_of_none_are_refused() {
    let tmp = temp("families");
    let d = tmp.path().to_path_buf();
    // The speed-aware MDN beside the paper's density network and RegNet.
    let m = models_with(&d, |m| {
        std::fs::copy(Path::new(SHIPPED).join("speed/mdn_k10.blob"), m.join("mdn_k10.blob")).unwrap();
    });
    fails_cleanly(&["--models", m.to_str().unwrap(), "--episodes", "1"], &d, &["mdn_k1.blob"]);
    // A network of 8 inputs is no policy family.
    let net = mdn_core::Network::<8, 4, 4, 2, 2>::zeroed();
    let mut bytes = vec![0u8; net.blob_len().unwrap()];
    let n = net.write_blob(&mut bytes).unwrap();
    bytes.truncate(n);
    std::fs::write(m.join("mdn_k10.blob"), bytes).unwrap();
    fails_cleanly(&["--models", m.to_str().unwrap(), "--episodes", "1"], &d, &["mdn_k10.blob", "8 inputs"]);
}

/// Runs `driving-study shift ARGS --out OUT`: exit 1 naming every `needle`,
/// before any training, and no output folder.
fn shift_fails_cleanly(args: &[&str], needles: &[&str]) {
    let tmp = temp("shift");
    let d = tmp.path().to_path_buf();
    let out = d.join("out");
    let o = Command::new(BIN).arg("shift").args(args).arg("--out").arg(&out).output().expect("run driving-study");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "exit code for {args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr for {args:?} lacks '{n}': {err}");
    }
    assert!(!out.exists(), "{args:?} left an output folder");
}

#[test]
fn the_shift_study_refuses_bad_arguments_before_training() {
    shift_fails_cleanly(&["--episodes", "0"], &["--episodes", "0"]);
    shift_fails_cleanly(&["--regimes", "train,rush-hour"], &["rush-hour", "cut-ins", "gen-us101-0805"]);
    shift_fails_cleanly(&["--ngsim", "/nonexistent/us101.txt"], &["/nonexistent/us101.txt"]);
}

/// Runs `driving-study ARGS` in `cwd`; returns (exit code, stdout, stderr).
fn run_in(cwd: &Path, args: &[&str]) -> (i32, String, String) {
    let o = Command::new(BIN).args(args).current_dir(cwd).output().expect("run driving-study");
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    (o.status.code().unwrap_or(-1), text(&o.stdout), text(&o.stderr))
}

#[test]
fn the_shipped_models_are_looked_up_at_run_time_not_baked_in() {
    let (_, help, _) = run_in(Path::new("."), &["eval", "--help"]);
    assert!(help.contains("models, looked up"), "{help}");
    assert!(!help.contains(env!("CARGO_MANIFEST_DIR")), "the build path is in the help: {help}");
    // From a folder inside the repository the default is found...
    let tmp = temp("lookup");
    let d = tmp.path().to_path_buf();
    let out = d.join("out");
    let inside = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests");
    let (code, _, err) = run_in(&inside, &["eval", "--episodes", "1", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.join("report.md").exists());
    // ... and outside it the error says where it looked and how to name the folder.
    for (args, flag) in
        [(vec!["eval", "--episodes", "1"], "--models DIR"), (vec!["faults", "--episodes", "1"], "--blob FILE")]
    {
        let (code, _, err) = run_in(&d, &[&args[..], &["--out", out.to_str().unwrap()]].concat());
        assert_eq!(code, 1, "{err}");
        assert!(err.contains("no models") && err.contains(flag), "{err}");
    }
}

#[test]
fn the_old_command_name_runs_the_same_command() {
    let old = Command::new(env!("CARGO_BIN_EXE_firmware-sim")).args(["eval", "--help"]).output().unwrap();
    let new = Command::new(BIN).args(["eval", "--help"]).output().unwrap();
    assert_eq!(old.status.code(), Some(0));
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    // Its usage line names the program as it was called; the rest is the same.
    assert!(text(&old.stdout).contains("Usage: firmware-sim eval"), "{}", text(&old.stdout));
    assert_eq!(
        text(&old.stdout).replace("Usage: firmware-sim", "Usage: driving-study"),
        text(&new.stdout),
        "firmware-sim is driving-study under its old name"
    );
}

#[test]
fn old_flag_spellings_are_aliases() {
    let tmp = temp("aliases");
    let d = tmp.path().to_path_buf();
    let missing = d.join("absent.blob");
    for flag in ["--blob", "--model"] {
        let (code, _, err) = run_in(&d, &["faults", flag, missing.to_str().unwrap(), "--episodes", "1"]);
        assert_eq!(code, 1, "{flag}: {err}");
        assert!(err.contains("cannot read") && err.contains("absent.blob"), "{flag}: {err}");
    }
    for flag in ["--calibrate-percentile", "--percentile"] {
        let (code, _, err) = run_in(&d, &["pipeline", flag, "99", "--episodes", "0"]);
        assert_eq!(code, 1, "{flag} must parse, then --episodes 0 is refused: {err}");
        assert!(err.contains("--episodes"), "{err}");
    }
    let (code, _, _) = run_in(&d, &["eval", "--episodes", "x"]);
    assert_eq!(code, 2, "a usage error exits with 2, as --help says");
    let (_, help, _) = run_in(&d, &["--help"]);
    assert!(help.contains("2 for a usage error"), "{help}");
}

/// Runs `driving-study novelty ARGS`; returns (exit code, stderr).
fn novelty(args: &[&str]) -> (i32, String) {
    let o = Command::new(BIN).arg("novelty").args(args).output().expect("run driving-study");
    (o.status.code().unwrap_or(-1), String::from_utf8_lossy(&o.stderr).into_owned())
}

#[test]
fn the_density_fit_refuses_bad_arguments_before_the_demonstrations() {
    let tmp = temp("novelty");
    let d = tmp.path().to_path_buf();
    // No network blob: named, nothing written.
    let (code, err) = novelty(&["--models", d.to_str().unwrap()]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("mdn_k10.blob"), "{err}");
    // A percentile outside 0-100, on copies of the shipped networks.
    for f in ["mdn_k10.blob", "mdn_k10_fixed.blob"] {
        std::fs::copy(Path::new(SHIPPED).join(f), d.join(f)).unwrap();
    }
    let (code, err) = novelty(&["--models", d.to_str().unwrap(), "--percentile", "101"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("--percentile 101"), "{err}");
    let names: Vec<String> =
        std::fs::read_dir(&d).unwrap().flatten().map(|e| e.file_name().to_string_lossy().into()).collect();
    assert_eq!(names.len(), 2, "nothing but the two networks: {names:?}");
}
