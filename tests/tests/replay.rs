//! The committed replay (`tests/golden/replay.txt`): its frames, replayed
//! through the firmware on the host, give every recorded command bit for bit,
//! with the f32 and with the fixed-point network (qemu-m4 checks the same on
//! Cortex-M4).

use firmware_sim::firmware::{Controller, Gate};
use mdn_core::fixed::QNetwork;
use mdn_core::Network;
use mdn_tests::replay::parse;
use mdn_tests::replay_words::{frame_of, telemetry_words};

const BLOB: &[u8] = include_bytes!("../../firmware-sim/models/mdn_k10.blob");
const QBLOB: &[u8] = include_bytes!("../golden/driving_mdn_k10_fixed.blob");
const TEXT: &str = include_str!("../golden/replay.txt");

#[test]
fn the_host_replays_every_command_bit_for_bit() {
    let mut f = Box::new(Network::<7, 256, 256, 10, 2>::zeroed());
    f.load_into(BLOB).unwrap();
    let mut q = Box::new(QNetwork::<7, 256, 256, 10, 2>::zeroed());
    q.load_into(QBLOB).unwrap();
    let gate = Gate::UALFD.with_threshold(f.safe_threshold);
    let (mut cf, mut cq) = (Controller::new(Some(&*f), gate), Controller::new(Some(&*q), gate));
    let ticks = parse(TEXT).unwrap();
    assert!(ticks.len() >= 120);
    assert!(ticks.iter().any(|t| t.frame.is_none()), "lost frames are part of the replay");
    let mut same_mode = 0;
    for (i, t) in ticks.iter().enumerate() {
        let frame = t.frame.as_ref().map(frame_of);
        assert_eq!(telemetry_words(&cf.tick(frame.as_ref())), t.f32, "f32 tick {i}");
        assert_eq!(telemetry_words(&cq.tick(frame.as_ref())), t.fixed, "fixed-point tick {i}");
        same_mode += usize::from(t.f32[..2] == t.fixed[..2]);
    }
    assert!(
        same_mode * 100 >= ticks.len() * 99,
        "f32 and fixed point disagree on the mode of {} ticks",
        ticks.len() - same_mode
    );
}

#[test]
fn the_fixed_blob_is_the_quantised_shipped_blob() {
    let (q, _) = trainer::quantise::quantise(BLOB, None).unwrap();
    assert!(q == QBLOB, "rerun gen-replay and commit");
}
