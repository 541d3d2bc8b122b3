//! Frames and telemetry as replay-file words (see `replay.rs`). `no_std`,
//! so the Cortex-M firmware replays with this same code.

use ualfd_controller::fixed::{QController, QInput, QSensorFrame, QTelemetry};
use ualfd_controller::{Command, Mode, PolicyNet, SensorFrame, Telemetry};

/// A frame as 14 words.
pub fn frame_words(f: &SensorFrame) -> [u32; 14] {
    let opt = |v: Option<f32>| match v {
        Some(x) => [1, x.to_bits()],
        None => [0, 0],
    };
    let [a, b] = opt(f.speed_front_m_s);
    let [c, d] = opt(f.speed_back_m_s);
    [
        f.front_m[0].to_bits(),
        f.front_m[1].to_bits(),
        f.front_m[2].to_bits(),
        f.back_m[0].to_bits(),
        f.back_m[1].to_bits(),
        f.back_m[2].to_bits(),
        f.lane_dev_m.to_bits(),
        f.heading_dev_deg.to_bits(),
        a,
        b,
        c,
        d,
        f.ego_speed_m_s.to_bits(),
        u32::from(f.counter),
    ]
}

/// The frame of 14 words.
pub fn frame_of(w: &[u32; 14]) -> SensorFrame {
    let f = f32::from_bits;
    let opt = |flag: u32, v: u32| (flag == 1).then_some(f32::from_bits(v));
    SensorFrame {
        front_m: [f(w[0]), f(w[1]), f(w[2])],
        back_m: [f(w[3]), f(w[4]), f(w[5])],
        lane_dev_m: f(w[6]),
        heading_dev_deg: f(w[7]),
        speed_front_m_s: opt(w[8], w[9]),
        speed_back_m_s: opt(w[10], w[11]),
        ego_speed_m_s: f(w[12]),
        counter: w[13] as u8,
    }
}

/// Mode, reason and command as 4 words.
pub fn telemetry_words(t: &Telemetry) -> [u32; 4] {
    let Command { v_m_s, w_deg_s } = t.command;
    [u32::from(t.mode == Mode::Safe), t.reason as u32, v_m_s.to_bits(), w_deg_s.to_bits()]
}

/// The integer tick's mode, reason and Q16.16 command as 4 words.
pub fn integer_telemetry_words(t: &QTelemetry) -> [u32; 4] {
    [u32::from(t.mode == Mode::Safe), t.reason as u32, t.command.v_m_s as u32, t.command.w_deg_s as u32]
}

/// One integer tick on an f32 frame (`None`: lost), converted by
/// [`QSensorFrame::from_frame`] first, as a sensor gateway would: how every
/// replay (host, xtask, Cortex-M) feeds the integer controller.
pub fn integer_tick<N: PolicyNet<i32>>(c: &mut QController<'_, N>, frame: Option<&SensorFrame>) -> QTelemetry {
    c.tick_input(QInput::of(&frame.map(QSensorFrame::from_frame)))
}
