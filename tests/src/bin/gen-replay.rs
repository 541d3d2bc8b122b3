//! Records the drive that `qemu-m4` replays: UALfD with the shipped driving
//! MDN (`firmware-sim/models/mdn_k10.blob`) on generated traffic, with 5 %
//! NaN dropouts and 5 % lost frames injected, and for every tick the
//! telemetry of the f32 controller and of the fixed-point controller (the
//! same blob quantised, written beside it) on the same frames.
//!
//! Writes `tests/golden/driving_mdn_k10_fixed.blob` and `tests/golden/replay.txt`.
//! Usage: `cargo run --release -p mdn-tests --bin gen-replay`

use firmware_sim::firmware::{Controller, Gate};
use firmware_sim::sim::episode::{limit_ticks, run_with_sensors, Scene};
use firmware_sim::sim::faults::{Fault, Injector};
use firmware_sim::sim::start::valid_starts;
use firmware_sim::sim::traffic::{generate, TrafficConfig};
use mdn_core::fixed::QNetwork;
use mdn_core::Network;
use mdn_tests::replay::{format, Tick};
use mdn_tests::replay_words::{frame_words, telemetry_words};
use std::path::PathBuf;

/// Time limit of the recorded drive [s].
const LIMIT_S: f32 = 60.0;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let blob = std::fs::read(root.join("firmware-sim/models/mdn_k10.blob"))?;
    let (qblob, _) = trainer::quantise::quantise(&blob, None)?;
    std::fs::write(root.join("tests/golden/driving_mdn_k10_fixed.blob"), &qblob)?;
    let mut f = Box::new(Network::<7, 256, 256, 10, 2>::zeroed());
    f.load_into(&blob)?;
    let mut q = Box::new(QNetwork::<7, 256, 256, 10, 2>::zeroed());
    q.load_into(&qblob)?;
    let gate = Gate::UALFD.with_threshold(f.safe_threshold);
    // The first seed whose drive lasts at least 12 s.
    for seed in 1..200u64 {
        let rec = generate(&TrafficConfig { seed, frames: 1500, ..TrafficConfig::default() });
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
                }
            })
            .collect();
        let header = format!(
            "replay of one UALfD drive: traffic seed {seed}, vehicle {} replaced at frame {}, {} ticks, 5 % NaN dropout and 5 % lost frames\n\
             networks: firmware-sim/models/mdn_k10.blob (f32) and tests/golden/driving_mdn_k10_fixed.blob (its quantisation)\n\
             regenerate: cargo run --release -p mdn-tests --bin gen-replay\n\
             frame (14 words) or LOST | f32 telemetry: mode reason v w | fixed telemetry: mode reason v w",
            start.vehicle,
            start.frame,
            ticks.len()
        );
        std::fs::write(root.join("tests/golden/replay.txt"), format(&ticks, &header))?;
        let differ = ticks.iter().filter(|t| t.f32 != t.fixed).count();
        println!(
            "wrote replay.txt: seed {seed}, {} ticks ({differ} where the fixed-point command differs from f32)",
            ticks.len()
        );
        return Ok(());
    }
    Err("no drive of 12 s found".into())
}
