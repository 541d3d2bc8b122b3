//! Records the drives that `qemu-cortex-m` replays: UALfD with a shipped driving
//! MDN on generated traffic, with 5 % NaN dropouts and 5 % lost frames
//! injected, and for every tick the telemetry of the f32 controller, of the
//! f32 controller with the fixed-point network (the same blob quantised,
//! written beside it) and of the integer controller tick with that network,
//! on the same frames. One drive per policy family: the paper's
//! (`models/mdn_k10.blob`, sparse traffic) and the speed-aware
//! one (`models/speed/mdn_k10.blob`, `gen-us101-0750` traffic).
//!
//! Writes `models/mdn_k10_fixed.blob`, `tests/golden/replay.txt`,
//! `models/speed/mdn_k10_fixed.blob` and `tests/golden/replay_speed.txt`.
//! Usage: `cargo xtask replay`

use mdn_core::fixed::QNetwork;
use mdn_core::Network;
use std::path::Path;
use ualfd_controller::fixed::QController;
use ualfd_controller::{Controller, Gate};
use ualfd_simulator::episode::{limit_ticks, run_with_sensors, Scene};
use ualfd_simulator::start::valid_starts;
use ualfd_simulator::traffic::{generate, TrafficConfig, TrafficPreset};
use ualfd_studies::faults::{Fault, Injector};
use ualfd_test_vectors::replay::{format, Tick};
use ualfd_test_vectors::replay_words::{frame_words, integer_telemetry_words, integer_tick, telemetry_words};

/// Time limit of the recorded drive \[s\].
const LIMIT_S: f32 = 60.0;

/// One recorded drive: the f32 blob it drives with, where its quantisation
/// and the replay go, and its traffic.
struct Drive {
    blob: &'static str,
    fixed: &'static str,
    replay: &'static str,
    traffic: fn(u64) -> TrafficConfig,
}

/// Records both drives into `tests/golden/`.
///
/// # Errors
/// A shipped blob cannot be read or quantised, no seed gives a long enough
/// drive, or a file cannot be written.
pub fn run() -> Result<(), Box<dyn std::error::Error>> {
    let root = crate::repo::root();
    record::<7, 2>(
        &root,
        &Drive {
            blob: "models/mdn_k10.blob",
            fixed: "models/mdn_k10_fixed.blob",
            replay: "tests/golden/replay.txt",
            traffic: |seed| TrafficConfig { seed, frames: 1500, ..TrafficConfig::default() },
        },
    )?;
    // The speed-aware family (10 features, 3 outputs) on US-101 density.
    record::<10, 3>(
        &root,
        &Drive {
            blob: "models/speed/mdn_k10.blob",
            fixed: "models/speed/mdn_k10_fixed.blob",
            replay: "tests/golden/replay_speed.txt",
            traffic: |seed| TrafficPreset::Us101Early.config(seed, 1500),
        },
    )
}

fn record<const IN: usize, const D: usize>(root: &Path, drive: &Drive) -> Result<(), Box<dyn std::error::Error>> {
    let blob = std::fs::read(root.join(drive.blob))?;
    let (qblob, _) = mdn_train::quantise::quantise(&blob, None)?;
    std::fs::write(root.join(drive.fixed), &qblob)?;
    let mut f = Box::new(Network::<IN, 256, 256, 10, D>::zeroed());
    f.load_into(&blob)?;
    let mut q = Box::new(QNetwork::<IN, 256, 256, 10, D>::zeroed());
    q.load_into(&qblob)?;
    let gate = Gate::UALFD.with_threshold(f.safe_threshold());
    // The first seed whose drive lasts at least 12 s.
    for seed in 1..200u64 {
        let rec = generate(&(drive.traffic)(seed));
        let Some(&start) = valid_starts(&rec, limit_ticks(LIMIT_S), 1).0.first() else { continue };
        let mut dropout = Injector::new(Fault::Dropout { rate: 0.05 }, seed);
        let mut lost = Injector::new(Fault::LostFrame { rate: 0.05 }, seed + 1);
        let mut fw = Controller::new(Some(&*f), gate);
        let scene = Scene { rec: &rec, start, limit_s: LIMIT_S, reactive: false, keep_traffic: false };
        let r = run_with_sensors(&scene, &mut fw, &mut |fr| dropout.apply(fr).and_then(|fr| lost.apply(fr)));
        if r.steps.len() < 120 {
            continue;
        }
        let mut open_f32 = Controller::new(Some(&*f), gate);
        let mut open_fixed = Controller::new(Some(&*q), gate);
        let mut open_integer = QController::new(Some(&*q), gate);
        let ticks: Vec<Tick> = r
            .steps
            .iter()
            .map(|s| {
                let a = open_f32.tick(s.frame.as_ref());
                assert_eq!(a, s.telemetry, "an open-loop replay must reproduce the closed-loop drive");
                Tick {
                    frame: s.frame.as_ref().map(frame_words),
                    f32: telemetry_words(&a),
                    fixed: telemetry_words(&open_fixed.tick(s.frame.as_ref())),
                    integer: integer_telemetry_words(&integer_tick(&mut open_integer, s.frame.as_ref())),
                }
            })
            .collect();
        let header = format!(
            "replay of one UALfD drive: traffic seed {seed}, vehicle {} replaced at frame {}, {} ticks, 5 % NaN dropout and 5 % lost frames\n\
             networks: {} (f32) and {} (its quantisation)\n\
             regenerate: cargo xtask replay\n\
             frame (14 words) or LOST | f32 telemetry: mode reason v w | fixed telemetry: mode reason v w | integer tick: mode reason v w (Q16.16)",
            start.vehicle,
            start.frame,
            ticks.len(),
            drive.blob,
            drive.fixed
        );
        std::fs::write(root.join(drive.replay), format(&ticks, &header))?;
        let differ = ticks.iter().filter(|t| t.f32 != t.fixed).count();
        let (modes, dv, dw) = integer_agreement(&ticks);
        println!(
            "wrote {}: seed {seed}, {} ticks ({differ} where the fixed-point command differs from f32); \
             integer tick: mode and reason as f32 in {modes} ticks, command within {dv:.4} m/s and {dw:.4} deg/s of it there",
            drive.replay,
            ticks.len()
        );
        return Ok(());
    }
    Err(format!("{}: no drive of 12 s found", drive.blob).into())
}

/// How the integer tick compares with the f32 controller with the same
/// fixed-point network: ticks with the same mode and reason, and the largest
/// speed [m/s] and yaw-rate [deg/s] differences among those.
pub fn integer_agreement(ticks: &[Tick]) -> (usize, f64, f64) {
    let q = |w: u32| f64::from(w as i32) / 65536.0;
    let f = |w: u32| f64::from(f32::from_bits(w));
    let same: Vec<&Tick> = ticks.iter().filter(|t| t.integer[..2] == t.fixed[..2]).collect();
    let dv = same.iter().map(|t| (q(t.integer[2]) - f(t.fixed[2])).abs()).fold(0.0, f64::max);
    let dw = same.iter().map(|t| (q(t.integer[3]) - f(t.fixed[3])).abs()).fold(0.0, f64::max);
    (same.len(), dv, dw)
}
