//! Arbitrary frame sequences through `Controller::tick` with the shipped f32
//! network and its fixed-point twin, and through the integer tick
//! `QController::tick_input`: every command is finite, |w| ≤ `W_MAX_DEG_S`,
//! 0 ≤ v ≤ `MAX_SPEED_M_S`, and the mode is learned exactly when the reason
//! says the gate was clear.
//!
//! Input: byte 0 picks the gate (mod 4); then records of 46 bytes, one per
//! tick: a flags byte (bit 0: no frame this tick; bit 1 / bit 2: a car's
//! speed ahead / behind is present), the alive counter, and 11 f32
//! (little-endian): `front_m[3]`, `back_m[3]`, `lane_dev_m`,
//! `heading_dev_deg`, `speed_front_m_s`, `speed_back_m_s`, `ego_speed_m_s`.
//! A trailing partial record is ignored.
#![no_main]
use libfuzzer_sys::fuzz_target;
use mdn_core::fixed::QPaperNetwork;
use mdn_core::PaperNetwork;
use std::sync::OnceLock;
use ualfd_controller::fixed::q16::q16;
use ualfd_controller::fixed::{QController, QInput, QSensorFrame};
use ualfd_controller::frame::MAX_SPEED_M_S;
use ualfd_controller::{Controller, Gate, Mode, PolicyNet, Reason, SensorFrame, W_MAX_DEG_S};

static F32: OnceLock<Box<PaperNetwork>> = OnceLock::new();
static FIXED: OnceLock<Box<QPaperNetwork>> = OnceLock::new();

const RECORD: usize = 2 + 11 * 4;

fn frame(r: &[u8]) -> Option<SensorFrame> {
    let v: Vec<f32> = r[2..].chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    (r[0] & 1 == 0).then(|| SensorFrame {
        front_m: [v[0], v[1], v[2]],
        back_m: [v[3], v[4], v[5]],
        lane_dev_m: v[6],
        heading_dev_deg: v[7],
        speed_front_m_s: (r[0] & 2 != 0).then_some(v[8]),
        speed_back_m_s: (r[0] & 4 != 0).then_some(v[9]),
        ego_speed_m_s: v[10],
        counter: r[1],
    })
}

fn run<N: PolicyNet>(net: &N, gate: Gate, records: &[u8]) {
    let mut c = Controller::new(Some(net), gate);
    for r in records.chunks_exact(RECORD) {
        let f = frame(r);
        let t = c.tick(f.as_ref());
        let cmd = t.command;
        assert!(cmd.v_m_s.is_finite() && cmd.w_deg_s.is_finite(), "{t:?} after {f:?}");
        assert!(cmd.w_deg_s.abs() <= W_MAX_DEG_S, "{t:?}");
        assert!((0.0..=MAX_SPEED_M_S).contains(&cmd.v_m_s), "{t:?}");
        assert_eq!(t.mode == Mode::Learned, t.reason == Reason::Confident, "{t:?}");
    }
}

fn run_integer(net: &QPaperNetwork, gate: Gate, records: &[u8]) {
    let mut c = QController::new(Some(net), gate);
    for r in records.chunks_exact(RECORD) {
        let f = frame(r);
        let t = c.tick_input(QInput::of(&f.as_ref().map(QSensorFrame::from_frame)));
        let cmd = t.command;
        assert!(cmd.w_deg_s.abs() <= q16(W_MAX_DEG_S), "{t:?}");
        assert!((0..=q16(MAX_SPEED_M_S)).contains(&cmd.v_m_s), "{t:?}");
        assert_eq!(t.mode == Mode::Learned, t.reason == Reason::Confident, "{t:?}");
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&g, records)) = data.split_first() else { return };
    let f = F32.get_or_init(|| {
        let mut n = Box::new(PaperNetwork::zeroed());
        n.load_into(include_bytes!("../../models/mdn_k10.blob")).unwrap();
        n
    });
    let q = FIXED.get_or_init(|| {
        let mut n = Box::new(QPaperNetwork::zeroed());
        n.load_into(include_bytes!("../../models/mdn_k10_fixed.blob")).unwrap();
        n
    });
    let gate = [Gate::UALFD.with_threshold(f.safe_threshold()), Gate::UALFD2, Gate::FRONT_GAP, Gate::AlwaysSafe]
        [usize::from(g % 4)];
    run(&**f, gate, records);
    run(&**q, gate, records);
    run_integer(q, gate, records);
});
