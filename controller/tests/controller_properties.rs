//! Properties of `Controller::tick` over arbitrary frame sequences, for the
//! shipped f32 network and its fixed-point twin: lost frames, repeated and
//! jumping alive counters, NaN, ±∞, extremes and raw bit patterns mixed
//! with plausible driving. Every tick's command is finite, its yaw rate
//! within ±`W_MAX_DEG_S`, its speed within 0 … `MAX_SPEED_M_S`, and the mode
//! is learned exactly when the reason says the gate was clear. The cargo-fuzz
//! target `controller` checks the same on inputs libFuzzer chooses (it found
//! the case of the last test here).

use mdn_core::fixed::QPaperNetwork;
use mdn_core::PaperNetwork;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use ualfd_controller::frame::MAX_SPEED_M_S;
use ualfd_controller::{Controller, Gate, Mode, PolicyNet, Reason, SensorFrame, Telemetry, W_MAX_DEG_S};

/// Asserts the tick's invariants.
fn check(t: &Telemetry, frame: Option<&SensorFrame>) {
    let c = t.command;
    assert!(c.v_m_s.is_finite() && c.w_deg_s.is_finite(), "{t:?} after {frame:?}");
    assert!(c.w_deg_s.abs() <= W_MAX_DEG_S, "{t:?}");
    assert!((0.0..=MAX_SPEED_M_S).contains(&c.v_m_s), "{t:?}");
    assert_eq!(t.mode == Mode::Learned, t.reason == Reason::Confident, "{t:?}");
    if let Some(v) = t.variances {
        assert!(v.iter().all(|x| x.is_finite() && *x >= 0.0), "{t:?}");
    }
}

/// A value that is plausible, extreme, or any bit pattern.
fn value(rng: &mut StdRng, plausible: f32) -> f32 {
    match rng.random_range(0..20) {
        0 => f32::NAN,
        1 => f32::INFINITY,
        2 => f32::NEG_INFINITY,
        3 => f32::MAX,
        4 => -f32::MAX,
        5 => f32::MIN_POSITIVE,
        6 => -0.0,
        7 => f32::from_bits(rng.random()),
        _ => plausible,
    }
}

/// `frame` with some values replaced by [`value`], at a rate.
fn disturb(rng: &mut StdRng, f: &SensorFrame, rate: f64) -> SensorFrame {
    let mut g = *f;
    let mut pick = |x: f32| if rng.random_bool(rate) { value(rng, x) } else { x };
    g.front_m = g.front_m.map(&mut pick);
    g.back_m = g.back_m.map(&mut pick);
    g.lane_dev_m = pick(g.lane_dev_m);
    g.heading_dev_deg = pick(g.heading_dev_deg);
    g.ego_speed_m_s = pick(g.ego_speed_m_s);
    g.speed_front_m_s = g.speed_front_m_s.map(&mut pick);
    g.speed_back_m_s = g.speed_back_m_s.map(&mut pick);
    g
}

/// One sequence of `ticks` ticks from seed `seed` through `controller`.
fn drive<N: PolicyNet>(controller: &mut Controller<'_, N>, seed: u64, ticks: usize) {
    let mut rng = StdRng::seed_from_u64(seed);
    let rate = [0.0, 0.01, 0.1, 0.5][rng.random_range(0..4)];
    let mut f = SensorFrame {
        front_m: [60.0, 30.0, 60.0],
        back_m: [60.0, 20.0, 60.0],
        lane_dev_m: 0.0,
        heading_dev_deg: 0.0,
        speed_front_m_s: Some(20.0),
        speed_back_m_s: Some(22.0),
        ego_speed_m_s: 21.0,
        counter: 0,
    };
    for _ in 0..ticks {
        // Plausible driving underneath: a random walk of the gaps and the deviation.
        for g in f.front_m.iter_mut().chain(f.back_m.iter_mut()) {
            *g = (*g + rng.random_range(-0.5..0.5)).clamp(0.0, 60.0);
        }
        f.lane_dev_m = (f.lane_dev_m + rng.random_range(-0.05..0.05)).clamp(-2.0, 2.0);
        f.counter = match rng.random_range(0..50) {
            0 => f.counter,                 // repeated
            1 => rng.random(),              // jumps
            _ => f.counter.wrapping_add(1), // normal
        };
        let sent = disturb(&mut rng, &f, rate);
        let frame = (!rng.random_bool(0.05)).then_some(sent);
        let t = controller.tick(frame.as_ref());
        check(&t, frame.as_ref());
    }
}

fn gates() -> [Gate; 5] {
    [
        Gate::UALFD,
        Gate::UALFD2,
        Gate::FRONT_GAP,
        Gate::AlwaysSafe,
        Gate::Explained { ln_threshold: -30.0, min_front_gap_m: 0.0 },
    ]
}

#[test]
fn the_f32_controller_keeps_its_invariants_on_any_frame_sequence() {
    let mut net = Box::new(PaperNetwork::zeroed());
    net.load_into(include_bytes!("../../models/mdn_k10.blob")).expect("the shipped blob loads");
    for (i, gate) in gates().into_iter().enumerate() {
        for seed in 0..20 {
            drive(&mut Controller::new(Some(&*net), gate), 100 * i as u64 + seed, 300);
        }
    }
}

#[test]
fn the_fixed_point_controller_keeps_its_invariants_on_any_frame_sequence() {
    let mut net = Box::new(QPaperNetwork::zeroed());
    net.load_into(include_bytes!("../../models/mdn_k10_fixed.blob")).expect("the fixed blob loads");
    for (i, gate) in gates().into_iter().enumerate() {
        for seed in 0..20 {
            drive(&mut Controller::new(Some(&*net), gate), 1000 + 100 * i as u64 + seed, 300);
        }
    }
}

#[test]
fn a_controller_without_a_network_keeps_its_invariants() {
    for seed in 0..20 {
        drive(&mut Controller::<PaperNetwork>::new(None, Gate::UALFD), 5000 + seed, 300);
    }
}

/// Found by the fuzz target: an outage after a frame at top speed with a car
/// close behind dead-reckoned the command up by 0.3 m/s a tick, past the
/// largest speed a frame may report.
#[test]
fn an_outage_at_top_speed_never_commands_more_than_it() {
    let top = SensorFrame {
        front_m: [60.0, 60.0, 60.0],
        back_m: [60.0, 2.0, 60.0],
        lane_dev_m: 0.0,
        heading_dev_deg: 0.0,
        speed_front_m_s: None,
        speed_back_m_s: Some(MAX_SPEED_M_S),
        ego_speed_m_s: MAX_SPEED_M_S,
        counter: 0,
    };
    let mut c = Controller::<PaperNetwork>::new(None, Gate::AlwaysSafe);
    check(&c.tick(Some(&top)), Some(&top));
    for _ in 0..100 {
        let t = c.tick(None);
        check(&t, None);
    }
}
