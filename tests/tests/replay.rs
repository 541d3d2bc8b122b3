//! The committed replay (`tests/golden/replay.txt`): its frames, replayed
//! through the firmware on the host, give every recorded command bit for bit,
//! with the f32 and with the fixed-point network, and through the integer
//! controller tick (qemu-cortex-m checks the same on Cortex-M4).

use mdn_core::fixed::QNetwork;
use mdn_core::Network;
use ualfd_controller::fixed::QController;
use ualfd_controller::{Controller, Gate};
use ualfd_test_vectors::replay::parse;
use ualfd_test_vectors::replay_words::{frame_of, integer_telemetry_words, integer_tick, telemetry_words};

const BLOB: &[u8] = include_bytes!("../../models/mdn_k10.blob");
const QBLOB: &[u8] = include_bytes!("../../models/mdn_k10_fixed.blob");
const TEXT: &str = include_str!("../golden/replay.txt");
const SPEED_BLOB: &[u8] = include_bytes!("../../models/speed/mdn_k10.blob");
const SPEED_QBLOB: &[u8] = include_bytes!("../../models/speed/mdn_k10_fixed.blob");
const SPEED_TEXT: &str = include_str!("../golden/replay_speed.txt");

#[test]
fn the_host_replays_every_command_bit_for_bit() {
    replay::<7, 2>(BLOB, QBLOB, TEXT);
}

#[test]
fn the_host_replays_the_speed_aware_drive_bit_for_bit() {
    replay::<10, 3>(SPEED_BLOB, SPEED_QBLOB, SPEED_TEXT);
    // The speed-aware policy sets its own speed: the learned ticks do not all cruise at 25 m/s.
    let ticks = parse(SPEED_TEXT).unwrap();
    let learned_speeds: Vec<u32> = ticks.iter().filter(|t| t.f32[0] == 0).map(|t| t.f32[2]).collect();
    assert!(learned_speeds.iter().any(|&v| f32::from_bits(v) < 24.0), "{learned_speeds:?}");
}

fn replay<const IN: usize, const D: usize>(blob: &[u8], qblob: &[u8], text: &str) {
    let mut f = Box::new(Network::<IN, 256, 256, 10, D>::zeroed());
    f.load_into(blob).unwrap();
    let mut q = Box::new(QNetwork::<IN, 256, 256, 10, D>::zeroed());
    q.load_into(qblob).unwrap();
    let gate = Gate::UALFD.with_threshold(f.safe_threshold());
    let (mut cf, mut cq) = (Controller::new(Some(&*f), gate), Controller::new(Some(&*q), gate));
    let mut ci = QController::new(Some(&*q), gate);
    let ticks = parse(text).unwrap();
    assert!(ticks.len() >= 120);
    assert!(ticks.iter().any(|t| t.frame.is_none()), "lost frames are part of the replay");
    let mut same_mode = 0;
    for (i, t) in ticks.iter().enumerate() {
        let frame = t.frame.as_ref().map(frame_of);
        assert_eq!(telemetry_words(&cf.tick(frame.as_ref())), t.f32, "f32 tick {i}");
        assert_eq!(telemetry_words(&cq.tick(frame.as_ref())), t.fixed, "fixed-point tick {i}");
        assert_eq!(integer_telemetry_words(&integer_tick(&mut ci, frame.as_ref())), t.integer, "integer tick {i}");
        same_mode += usize::from(t.f32[..2] == t.fixed[..2]);
        // The integer tick makes the f32 tick's decisions on the same network
        // (measured: every tick of both drives), and its command is within
        // 0.01 m/s and 0.01 deg/s of it.
        assert_eq!(t.integer[..2], t.fixed[..2], "integer tick {i}: mode and reason");
        let q = |w: u32| f64::from(w as i32) / 65536.0;
        let v = |w: u32| f64::from(f32::from_bits(w));
        assert!((q(t.integer[2]) - v(t.fixed[2])).abs() < 0.01, "integer tick {i}: speed");
        assert!((q(t.integer[3]) - v(t.fixed[3])).abs() < 0.01, "integer tick {i}: yaw rate");
    }
    assert!(
        same_mode * 100 >= ticks.len() * 99,
        "f32 and fixed point disagree on the mode of {} ticks",
        ticks.len() - same_mode
    );
}

#[test]
fn the_fixed_blobs_are_the_quantised_shipped_blobs() {
    for (blob, qblob) in [(BLOB, QBLOB), (SPEED_BLOB, SPEED_QBLOB)] {
        let (q, _) = mdn_train::quantise::quantise(blob, None).unwrap();
        assert!(q == qblob, "rerun `cargo xtask replay` and commit");
    }
}
