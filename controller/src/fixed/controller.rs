//! The integer controller tick: [`crate::Controller`]'s tick, every step in
//! integer arithmetic. Frame screening, plausibility, lane-speed estimate,
//! features, inference, gate, hold, heading and safe controllers and dead
//! reckoning follow the f32 controller's rules (its module docs), with the
//! same modes and reasons; the values are Q16.16 and the variances Q32.
//!
//! The gate compares the Q32 variance with the threshold `e^ln_threshold`,
//! converted once by [`QController::new`], instead of taking a log per tick.
//!
//! For a predictable tick, every fresh frame computes the safe command and
//! every inference the heading command, whichever the tick sends; the
//! stopping caps are computed with or without a car ahead. A command that is
//! computed but not sent changes nothing the tick reports (the replays check
//! every tick against the recorded telemetry).

use super::control::{
    heading_controller, reachable_speed, rear_floor, safe_controller, stopping_gap, within_stopping_caps, QCommand,
    TICK,
};
use super::frame::{QSensorFrame, SENSING_RANGE_Q16};
use super::plausibility::QPlausibility;
use super::policy::QPolicyNet;
use super::q16::{mul, q16, sin_deg};
use crate::car::{CRUISE_SPEED_M_S, TICK_S};
use crate::controller::{next_hold, Gate, Mode, Reason, IMPLAUSIBLE_DEAD_RECKON_TICKS, LANE_SPEED_TAU_S};
use crate::frame::FrameFault;

/// What the sensor interface delivers in one tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QInput<'f> {
    /// A frame (its ranges and plausibility are still checked).
    Frame(&'f QSensorFrame),
    /// A frame arrived but its signals are invalid (e.g. NaN before the
    /// conversion, [`QSensorFrame::from_frame`]).
    Faulty(FrameFault),
    /// No new frame this tick.
    Lost,
}

impl<'f> QInput<'f> {
    /// The input for the result of [`QSensorFrame::from_frame`] (`None`: no
    /// frame arrived).
    pub fn of(converted: &'f Option<Result<QSensorFrame, FrameFault>>) -> QInput<'f> {
        match converted {
            None => QInput::Lost,
            Some(Ok(f)) => QInput::Frame(f),
            Some(Err(fault)) => QInput::Faulty(*fault),
        }
    }
}

/// [`crate::Telemetry`] of the integer tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QTelemetry {
    /// Mode of the tick.
    pub mode: Mode,
    /// Why.
    pub reason: Reason,
    /// Explained, unexplained and total variance (summed over outputs), Q32,
    /// if the network ran this tick.
    pub variances: Option<[u64; 3]>,
    /// The command sent, Q16.16.
    pub command: QCommand,
}

/// [`Gate`] with its thresholds in the integer tick's units.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum QGate {
    /// On the explained (`unexplained: false`) or unexplained variance.
    Variance {
        unexplained: bool,
        threshold_q32: u64,
        min_front_gap: i32,
    },
    FrontGap {
        min_front_gap: i32,
    },
    AlwaysSafe,
}

/// `e^ln_threshold` in Q32, saturated (computed once, at construction).
fn threshold_q32(ln_threshold: f32) -> u64 {
    // f64 `as u64` saturates; NaN reads 0.
    (libm::exp(f64::from(ln_threshold)) * 4_294_967_296.0) as u64
}

impl QGate {
    fn from_gate(g: Gate) -> QGate {
        match g {
            Gate::Explained { ln_threshold, min_front_gap_m } => QGate::Variance {
                unexplained: false,
                threshold_q32: threshold_q32(ln_threshold),
                min_front_gap: q16(min_front_gap_m),
            },
            Gate::Unexplained { ln_threshold, min_front_gap_m } => QGate::Variance {
                unexplained: true,
                threshold_q32: threshold_q32(ln_threshold),
                min_front_gap: q16(min_front_gap_m),
            },
            Gate::FrontGap { min_front_gap_m } => QGate::FrontGap { min_front_gap: q16(min_front_gap_m) },
            Gate::AlwaysSafe => QGate::AlwaysSafe,
        }
    }
}

/// A tick's input after [`QController::screen`].
enum Screened<'f> {
    Fresh(&'f QSensorFrame),
    Implausible(&'f QSensorFrame, Reason),
    Unusable(Reason),
}

/// A stop.
const STOP: QCommand = QCommand { v: 0, w: 0 };
const CRUISE: i32 = q16(CRUISE_SPEED_M_S);
/// The lane-speed filter's gain per tick, `TICK_S / LANE_SPEED_TAU_S`.
const LANE_SPEED_GAIN: i32 = q16(TICK_S / LANE_SPEED_TAU_S);

/// [`crate::Controller`] for an integer network ([`QPolicyNet`]), with no
/// floating-point operation in [`QController::tick`].
pub struct QController<'n, N: QPolicyNet> {
    net: Option<&'n N>,
    scratch: N::Scratch,
    gate: QGate,
    last_valid: Option<QSensorFrame>,
    hold: u8,
    lane_speed: Option<i32>,
    plausibility: QPlausibility,
    check_plausibility: bool,
    implausible_run: u8,
}

impl<'n, N: QPolicyNet> QController<'n, N> {
    /// A controller for `net` (`None`: every tick is safe with
    /// [`Reason::NoNetwork`]) behind `gate`, whose thresholds are converted
    /// here, once (the only floating-point operations of this type).
    pub fn new(net: Option<&'n N>, gate: Gate) -> Self {
        QController {
            net,
            scratch: N::scratch(),
            gate: QGate::from_gate(gate),
            last_valid: None,
            hold: 0,
            lane_speed: None,
            plausibility: QPlausibility::new(),
            check_plausibility: true,
            implausible_run: 0,
        }
    }

    /// [`crate::Controller::without_plausibility_checks`]: for ablation
    /// studies only.
    #[must_use]
    pub fn without_plausibility_checks(self) -> Self {
        QController { check_plausibility: false, ..self }
    }

    /// The lane-speed estimate [m/s], Q16.16.
    pub fn lane_speed(&self) -> Option<i32> {
        self.lane_speed
    }

    /// One tick.
    pub fn tick(&mut self, input: QInput<'_>) -> QTelemetry {
        let telemetry = self.decide(input);
        self.hold = next_hold(self.hold, telemetry.mode, telemetry.reason);
        telemetry
    }

    fn update_lane_speed(&mut self, f: &QSensorFrame) -> i32 {
        let front = f.speed_front.filter(|_| f.front[1] < SENSING_RANGE_Q16);
        let back = f.speed_back.filter(|_| f.back[1] < SENSING_RANGE_Q16);
        let seen = match (front, back) {
            (Some(a), Some(b)) => Some(a.wrapping_add(b) >> 1), // validated: ≤ 60 m/s each
            (a, b) => a.or(b),
        };
        let estimate = self.lane_speed.unwrap_or(f.ego_speed);
        let updated =
            seen.map_or(estimate, |v| estimate.saturating_add(mul(LANE_SPEED_GAIN, v.saturating_sub(estimate))));
        self.lane_speed = Some(updated);
        updated
    }

    fn safe_on_last(&mut self, reason: Reason, implausible: Option<&QSensorFrame>) -> QTelemetry {
        let lane_speed = self.lane_speed;
        let command = match self.last_valid.as_mut() {
            Some(last) => {
                let mut seen = *last;
                if let Some(f) = implausible {
                    for (g, n) in seen.front.iter_mut().zip(f.front).chain(seen.back.iter_mut().zip(f.back)) {
                        *g = (*g).min(n);
                    }
                }
                let command = safe_controller(&seen, lane_speed.unwrap_or(last.ego_speed));
                dead_reckon(last, command);
                command
            }
            None => STOP,
        };
        QTelemetry { mode: Mode::Safe, reason, variances: None, command }
    }

    fn screen<'f>(&mut self, input: QInput<'f>) -> Screened<'f> {
        let fault = match input {
            QInput::Lost => Reason::LostFrame,
            QInput::Faulty(FrameFault::NonFinite) => Reason::NonFiniteSensor,
            QInput::Faulty(FrameFault::OutOfRange) => Reason::OutOfRangeSensor,
            QInput::Frame(f) if f.validate().is_err() => Reason::OutOfRangeSensor,
            QInput::Frame(f) if self.plausibility.previous_counter() == Some(f.counter) => Reason::StaleFrame,
            QInput::Frame(f) => {
                return match self.plausibility.check(f) {
                    Err(why) if self.check_plausibility => {
                        self.implausible_run = self.implausible_run.saturating_add(1);
                        Screened::Implausible(f, Reason::from(why))
                    }
                    _ => {
                        self.implausible_run = 0;
                        Screened::Fresh(f)
                    }
                };
            }
        };
        self.plausibility.no_fresh_frame();
        Screened::Unusable(fault)
    }

    fn decide(&mut self, input: QInput<'_>) -> QTelemetry {
        let (frame, implausible) = match self.screen(input) {
            Screened::Fresh(f) => (f, None),
            Screened::Unusable(reason) => return self.safe_on_last(reason, None),
            Screened::Implausible(f, reason)
                if self.implausible_run <= IMPLAUSIBLE_DEAD_RECKON_TICKS && self.last_valid.is_some() =>
            {
                return self.safe_on_last(reason, Some(f))
            }
            Screened::Implausible(f, reason) => (f, Some(reason)),
        };
        self.last_valid = Some(*frame);
        let lane_speed = self.update_lane_speed(frame);
        // The safe command is computed on every fresh frame, whichever mode
        // the tick ends in (and the heading command whenever the network
        // ran), so a tick costs about the same on either path.
        // `black_box` keeps the compiler from moving it into the safe branches.
        let safe_command = core::hint::black_box(safe_controller(frame, lane_speed));
        let safe = |reason, variances| QTelemetry { mode: Mode::Safe, reason, variances, command: safe_command };
        if let Some(reason) = implausible {
            return safe(reason, None);
        }
        if self.gate == QGate::AlwaysSafe {
            return safe(Reason::SafePolicy, None);
        }
        let Some(net) = self.net else {
            return safe(Reason::NoNetwork, None);
        };
        let Some(inference) = net.infer(&frame.speed_features(), &mut self.scratch) else {
            return safe(Reason::InferenceError, None);
        };
        let [explained, unexplained, _] = inference.variances;
        let variances = Some(inference.variances);
        let w = core::hint::black_box(heading_controller(inference.heading, frame.heading_dev));
        let cruise = match inference.accel {
            Some(a) => within_stopping_caps(frame, frame.ego_speed.saturating_add(mul(a, TICK)).max(rear_floor(frame))),
            None => reachable_speed(CRUISE, frame.ego_speed),
        };
        let front = stopping_gap(frame, cruise);
        let reason = match self.gate {
            QGate::Variance { min_front_gap, .. } if front < min_front_gap => Reason::FrontGap,
            QGate::Variance { unexplained: false, threshold_q32, .. } if explained > threshold_q32 => Reason::Uncertain,
            QGate::Variance { unexplained: true, threshold_q32, .. } if unexplained > threshold_q32 => {
                Reason::Uncertain
            }
            QGate::Variance { .. } => Reason::Confident,
            QGate::FrontGap { min_front_gap } if front < min_front_gap => Reason::FrontGap,
            QGate::FrontGap { .. } => Reason::Confident,
            QGate::AlwaysSafe => Reason::SafePolicy,
        };
        if reason != Reason::Confident {
            return safe(reason, variances);
        }
        if self.hold > 0 {
            return safe(Reason::Hold, variances);
        }
        QTelemetry { mode: Mode::Learned, reason, variances, command: QCommand { v: cruise, w } }
    }
}

/// [`crate::controller::dead_reckon`] in Q16.16: the unicycle step of
/// [`crate::unicycle::Pose::step`] on the frame's heading and lateral
/// deviation; gaps and the other cars' speeds stay as last seen.
pub fn dead_reckon(frame: &mut QSensorFrame, command: QCommand) {
    let heading = frame.heading_dev.saturating_add(mul(command.w, TICK));
    frame.lane_dev = frame.lane_dev.saturating_sub(mul(mul(command.v, sin_deg(heading)), TICK));
    frame.heading_dev = heading;
    frame.ego_speed = command.v;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::example_frame;
    use mdn_core::fixed::QPaperNetwork;

    fn input(f: &crate::SensorFrame) -> Option<Result<QSensorFrame, FrameFault>> {
        Some(QSensorFrame::from_frame(f))
    }

    #[test]
    fn the_ablation_without_plausibility_checks_ignores_only_their_verdicts() {
        // No network: a plausible frame's reason is NoNetwork, an implausible
        // one's its implausibility, unless the checks are off.
        let steady = crate::SensorFrame { counter: 0, ..example_frame() };
        let jump = crate::SensorFrame { front_m: [60.0, 40.0, 60.0], counter: 1, ..example_frame() };
        for (checks, expected) in [(true, Reason::ImplausibleGap), (false, Reason::NoNetwork)] {
            let c = QController::<QPaperNetwork>::new(None, Gate::FRONT_GAP);
            let mut c = if checks { c } else { c.without_plausibility_checks() };
            assert_eq!(c.tick(QInput::of(&input(&steady))).reason, Reason::NoNetwork);
            assert_eq!(c.tick(QInput::of(&input(&jump))).reason, expected, "checks {checks}");
            assert_eq!(c.tick(QInput::of(&input(&jump))).reason, Reason::StaleFrame, "checks {checks}");
        }
    }
}
