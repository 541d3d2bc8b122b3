//! One 10 Hz tick: validate the frame, run the network, choose the mode, and
//! command the car. Everything lives in the [`Controller`] value, so its RAM
//! is fixed at compile time (scratch included).
//!
//! A frame that is lost, non-finite, out of range or stale (it repeats the
//! previous frame's alive counter) puts the tick in safe mode on the last
//! valid frame, which is dead-reckoned by each such tick's command
//! ([`dead_reckon`]), so a sensor outage does not freeze the yaw rate. So
//! does a frame that is implausible after the previous one
//! ([`super::plausibility`]: a gap or the lateral deviation jumped, or the
//! alive counter skipped), for up to [`IMPLAUSIBLE_DEAD_RECKON_TICKS`] ticks
//! in a row; in a longer run of implausible frames the sensor is degraded,
//! the last plausible frame grows old, and the safe controller drives on the
//! newest frame (still in safe mode, with the implausibility as its reason).
//!
//! Leaving safe mode is debounced: after any safe tick the learned policy
//! takes over again only once the gate has been clear for
//! [`SAFE_HOLD_TICKS`] ticks in a row; the ticks in between are safe with
//! [`Reason::Hold`]. The paper says when to hand over, not when to hand
//! back; without the hold a gap gate lets the car leave safe mode at
//! exactly the gate's gap and cover it at 90 km/h in the next tick.
//!
//! The tick is written once, over its arithmetic ([`Scalar`]): f32 with an
//! FPU, Q16.16 without ([`crate::fixed::QController`], which calls no
//! floating-point routine in a tick: `qemu-cortex-m/check-no-float.sh`).
//! The integer tick is [`Scalar::PREDICTABLE`]: every fresh frame computes
//! the safe command and every inference the heading command, whichever the
//! tick sends, so a tick costs about the same on either path; a command
//! computed but not sent changes nothing the tick reports.

pub use crate::control::stopping_gap;
use crate::control::{heading_controller, reachable_speed, rear_floor, safe_controller, within_stopping_caps, Command};
use crate::frame::{Frame, FrameFault, Input};
pub use crate::params::{IMPLAUSIBLE_DEAD_RECKON_TICKS, LANE_SPEED_TAU_S, SAFE_HOLD_TICKS};
use crate::plausibility::{Implausible, Plausibility};
use crate::policy::{InferenceError, InferenceErrorKind, PolicyNet};
use crate::scalar::Scalar;

/// When the learned policy hands over to the safe controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Gate {
    /// UALfD: safe when `ln(explained variance) > ln_threshold` (summed over
    /// the two outputs) or the gap ahead is below `min_front_gap_m`.
    Explained {
        /// Threshold on the natural log of the explained variance.
        ln_threshold: f32,
        /// Gap ahead \[m\] below which to hand over regardless.
        min_front_gap_m: f32,
    },
    /// UALfD2: the same with the unexplained variance.
    Unexplained {
        /// Threshold on the natural log of the unexplained variance.
        ln_threshold: f32,
        /// Gap ahead \[m\] below which to hand over regardless.
        min_front_gap_m: f32,
    },
    /// Safe when `ln(novelty) > ln_threshold` ([`crate::WithNovelty`]'s
    /// score: a distance to the training data, not a variance) or the gap
    /// ahead is below `min_front_gap_m`. A network without a novelty score
    /// gives [`Reason::InferenceError`] (kind `Shape`) every tick.
    Novelty {
        /// Threshold on the natural log of the novelty score.
        ln_threshold: f32,
        /// Gap ahead \[m\] below which to hand over regardless.
        min_front_gap_m: f32,
    },
    /// MDN (K = 10), MDN (K = 1), RegNet: only on the gap ahead.
    FrontGap {
        /// Gap ahead \[m\] below which to hand over.
        min_front_gap_m: f32,
    },
    /// Safe Mode: always the rule-based controller.
    AlwaysSafe,
}

impl Gate {
    /// The paper's UALfD gate: ln V > −2 or dF_C < 1.5 m.
    pub const UALFD: Gate = Gate::Explained { ln_threshold: -2.0, min_front_gap_m: 1.5 };
    /// The paper's UALfD2 gate (unexplained variance).
    pub const UALFD2: Gate = Gate::Unexplained { ln_threshold: -2.0, min_front_gap_m: 1.5 };
    /// The gate of the other learned policies: dF_C < 2.5 m.
    pub const FRONT_GAP: Gate = Gate::FrontGap { min_front_gap_m: 2.5 };

    /// This gate with its variance threshold replaced by `threshold` (e.g. the
    /// calibrated one stored in a blob); gates without one are unchanged.
    pub fn with_threshold(self, threshold: Option<f32>) -> Gate {
        match (self, threshold) {
            (Gate::Explained { min_front_gap_m, .. }, Some(t)) => Gate::Explained { ln_threshold: t, min_front_gap_m },
            (Gate::Unexplained { min_front_gap_m, .. }, Some(t)) => {
                Gate::Unexplained { ln_threshold: t, min_front_gap_m }
            }
            (Gate::Novelty { min_front_gap_m, .. }, Some(t)) => Gate::Novelty { ln_threshold: t, min_front_gap_m },
            (g, _) => g,
        }
    }
}

/// Which controller commanded the tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// The learned policy and the heading controller.
    Learned,
    /// The rule-based safe controller (or a stop, see [`Reason`]).
    Safe,
}

/// Why the tick is in its mode. One byte in telemetry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Reason {
    /// Learned mode: the gate did not fire.
    Confident = 0,
    /// The uncertainty gate fired: a variance, or the novelty score, above
    /// its threshold.
    Uncertain = 1,
    /// The gap ahead is below the gate's minimum.
    FrontGap = 2,
    /// A sensor value is NaN or ±∞ (the last valid frame drives the safe controller).
    NonFiniteSensor = 3,
    /// A sensor value is out of its physical range (as above).
    OutOfRangeSensor = 4,
    /// The evaluator returned an error.
    InferenceError = 5,
    /// No valid network (missing or corrupt blob at start-up).
    NoNetwork = 6,
    /// No new sensor frame this tick (the last valid frame drives the safe controller).
    LostFrame = 7,
    /// The policy is Safe Mode.
    SafePolicy = 8,
    /// The gate is clear, but has not been for [`SAFE_HOLD_TICKS`] ticks
    /// since the last safe tick.
    Hold = 9,
    /// The frame repeats the previous frame's alive counter: the sensor is
    /// frozen (the last valid frame drives the safe controller).
    StaleFrame = 10,
    /// The own lane's gap ahead or behind changed faster than the cars can
    /// move ([`Implausible::GapJump`]).
    ImplausibleGap = 11,
    /// The lateral deviation changed faster than the ego can move
    /// ([`Implausible::LaneDevJump`]).
    ImplausibleLaneDev = 12,
    /// The alive counter skipped frames that cannot have been sent
    /// ([`Implausible::CounterJump`]).
    CounterJump = 13,
}

impl From<Implausible> for Reason {
    fn from(i: Implausible) -> Reason {
        match i {
            Implausible::GapJump => Reason::ImplausibleGap,
            Implausible::LaneDevJump => Reason::ImplausibleLaneDev,
            Implausible::CounterJump => Reason::CounterJump,
        }
    }
}

/// The fixed-size record every tick reports, in arithmetic `S`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Telemetry<S: Scalar = f32> {
    /// Mode of the tick.
    pub mode: Mode,
    /// Why.
    pub reason: Reason,
    /// Explained, unexplained and total variance (summed over outputs), if
    /// the network ran this tick (f32, or Q32 in the integer tick).
    pub variances: Option<[S::Variance; 3]>,
    /// The command sent; always finite.
    pub command: Command<S>,
    /// What kind of error the network gave instead of an inference, in
    /// ticks with reason [`Reason::InferenceError`]; `None` in every other
    /// tick. One byte: the error itself is [`PolicyNet::infer`]'s.
    pub inference_error: Option<InferenceErrorKind>,
}

/// A tick's frame after [`Controller::screen`].
enum Screened<'f, S> {
    /// Valid, new and plausible: it drives the tick.
    Fresh(&'f Frame<S>),
    /// Valid and new, but implausible after the previous fresh frame.
    Implausible(&'f Frame<S>, Reason),
    /// Lost, invalid or stale, for this reason.
    Unusable(Reason),
}

/// [`Gate`] in the tick's arithmetic, converted once at construction.
#[derive(Clone, Copy, Debug, PartialEq)]
enum TickGate<S: Scalar> {
    /// On the explained or unexplained variance, or the novelty score.
    Variance {
        signal: GateSignal,
        threshold: S::Threshold,
        min_front_gap: S,
    },
    FrontGap {
        min_front_gap: S,
    },
    AlwaysSafe,
}

/// What a [`TickGate::Variance`] compares with its threshold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum GateSignal {
    Explained,
    Unexplained,
    Novelty,
}

impl<S: Scalar> TickGate<S> {
    fn of(g: Gate) -> TickGate<S> {
        match g {
            Gate::Explained { ln_threshold, min_front_gap_m } => TickGate::Variance {
                signal: GateSignal::Explained,
                threshold: S::threshold(ln_threshold),
                min_front_gap: S::from_f32(min_front_gap_m),
            },
            Gate::Unexplained { ln_threshold, min_front_gap_m } => TickGate::Variance {
                signal: GateSignal::Unexplained,
                threshold: S::threshold(ln_threshold),
                min_front_gap: S::from_f32(min_front_gap_m),
            },
            Gate::Novelty { ln_threshold, min_front_gap_m } => TickGate::Variance {
                signal: GateSignal::Novelty,
                threshold: S::threshold(ln_threshold),
                min_front_gap: S::from_f32(min_front_gap_m),
            },
            Gate::FrontGap { min_front_gap_m } => TickGate::FrontGap { min_front_gap: S::from_f32(min_front_gap_m) },
            Gate::AlwaysSafe => TickGate::AlwaysSafe,
        }
    }
}

/// The controller's network: borrowed (a network in flash or a `static`), or
/// held by value (a small combinator of references, such as
/// [`crate::WithNovelty`]`<&Net, &Signal>` or [`crate::Ensemble`]`<&Net, M>`).
enum Held<'n, N> {
    Borrowed(&'n N),
    Owned(N),
}

impl<N> Held<'_, N> {
    fn get(&self) -> &N {
        match self {
            Held::Borrowed(n) => n,
            Held::Owned(n) => n,
        }
    }
}

/// The firmware's state: the network (borrowed, e.g. from flash; f32
/// `Network` or integer `QNetwork`, see [`PolicyNet`]), its scratch, the
/// gate, the last valid frame, the previous fresh frame for the
/// plausibility check, and the lane-speed estimate; in arithmetic `S`
/// (f32, or `i32` as Q16.16: [`crate::fixed::QController`]).
///
/// The lane-speed estimate [m/s] is what the safe controller assumes for a
/// car ahead that is not in range: a first-order filter (time constant
/// [`LANE_SPEED_TAU_S`]) over the speeds of the cars sensed ahead and behind
/// in the own lane, started at the ego's own speed. A fixed guess (we had
/// 10 m/s) makes the car crawl on an empty lane and be tailgated by the
/// replayed traffic, or race into a jam.
pub struct Controller<'n, N: PolicyNet<S>, S: Scalar = f32> {
    net: Option<Held<'n, N>>,
    scratch: N::Scratch,
    gate: TickGate<S>,
    last_valid: Option<Frame<S>>,
    /// Clear ticks still needed before the learned policy drives again.
    hold: u8,
    lane_speed_m_s: Option<S>,
    plausibility: Plausibility<S>,
    /// Whether an implausible frame sends the tick to safe mode (always, but
    /// in the studies' ablation [`Controller::without_plausibility_checks`]).
    check_plausibility: bool,
    /// Implausible frames in a row.
    implausible_run: u8,
}

impl<'n, S: Scalar, N: PolicyNet<S>> Controller<'n, N, S> {
    /// A controller for `net` (`None` when the blob was missing or invalid:
    /// every tick is then safe mode with [`Reason::NoNetwork`]) behind
    /// `gate`, whose thresholds are converted here, once (in the integer
    /// tick, the only floating-point operations of the type).
    pub fn new(net: Option<&'n N>, gate: Gate) -> Self {
        Self::holding(net.map(Held::Borrowed), gate)
    }

    /// A controller that holds its network by value: for a combinator of
    /// references (a network with its novelty signal, an ensemble of
    /// networks) that has no other place to live; otherwise as [`Self::new`].
    pub fn new_owned(net: Option<N>, gate: Gate) -> Self {
        Self::holding(net.map(Held::Owned), gate)
    }

    fn holding(net: Option<Held<'n, N>>, gate: Gate) -> Self {
        Controller {
            net,
            scratch: N::scratch(),
            gate: TickGate::of(gate),
            last_valid: None,
            hold: 0,
            lane_speed_m_s: None,
            plausibility: Plausibility::new(),
            check_plausibility: true,
            implausible_run: 0,
        }
    }

    /// The same controller with the plausibility checks' verdicts ignored:
    /// an implausible frame drives the tick like a plausible one (invalid,
    /// stale and lost frames still go to safe mode). For ablation studies
    /// only: it measures what the checks add, and no ECU should run it.
    #[must_use]
    pub fn without_plausibility_checks(self) -> Self {
        Controller { check_plausibility: false, ..self }
    }

    /// The lane-speed estimate [m/s] (`None` before the first valid frame).
    pub fn lane_speed_m_s(&self) -> Option<S> {
        self.lane_speed_m_s
    }

    /// One tick. `frame` is `None` when no new sensor data arrived.
    pub fn tick(&mut self, frame: Option<&Frame<S>>) -> Telemetry<S> {
        self.tick_input(Input::from(frame))
    }

    /// One tick on what the sensor interface delivered, a faulty frame
    /// included (e.g. one that could not be converted to Q16.16).
    pub fn tick_input(&mut self, input: Input<'_, S>) -> Telemetry<S> {
        let telemetry = self.decide(input);
        self.hold = next_hold(self.hold, telemetry.mode, telemetry.reason);
        telemetry
    }

    /// Folds a valid frame into the lane-speed estimate; returns it [m/s].
    fn update_lane_speed(&mut self, f: &Frame<S>) -> S {
        let seen = match (f.car_ahead(), f.car_behind()) {
            (Some(a), Some(b)) => Some(S::midpoint(a, b)),
            (a, b) => a.or(b),
        };
        let estimate = self.lane_speed_m_s.unwrap_or(f.ego_speed_m_s);
        let gain = S::TICK.lane_speed_gain;
        let updated = seen.map_or(estimate, |v| S::add(estimate, S::mul(gain, S::sub(v, estimate))));
        self.lane_speed_m_s = Some(updated);
        updated
    }

    /// Safe mode without a fresh frame: the safe controller on the last
    /// valid frame, which is then dead-reckoned by the command (see
    /// [`dead_reckon`]); a stop if there has been none. With an
    /// `implausible` frame, its gaps are used where they are shorter (for
    /// this tick's command only): a car that cut in must not wait for the
    /// confirming frame; a jump away does.
    fn safe_on_last(&mut self, reason: Reason, implausible: Option<&Frame<S>>) -> Telemetry<S> {
        let lane_speed = self.lane_speed_m_s;
        let command = match self.last_valid.as_mut() {
            Some(last) => {
                let mut seen = *last;
                if let Some(f) = implausible {
                    for (g, n) in seen.front_m.iter_mut().zip(f.front_m).chain(seen.back_m.iter_mut().zip(f.back_m)) {
                        *g = S::min(*g, n);
                    }
                }
                let command = safe_controller(&seen, lane_speed.unwrap_or(last.ego_speed_m_s));
                dead_reckon(last, command);
                command
            }
            None => Command { v_m_s: S::ZERO, w_deg_s: S::ZERO },
        };
        Telemetry { mode: Mode::Safe, reason, variances: None, command, inference_error: None }
    }

    /// What this tick's input is: a fresh and plausible frame, one
    /// implausible after the previous fresh frame, or no use at all (lost,
    /// invalid, stale).
    fn screen<'f>(&mut self, input: Input<'f, S>) -> Screened<'f, S> {
        let fault = match input {
            Input::Lost => Reason::LostFrame,
            Input::Faulty(fault) => Reason::from(fault),
            Input::Frame(f) => match f.validate() {
                Err(fault) => Reason::from(fault),
                Ok(()) if self.plausibility.previous_counter() == Some(f.counter) => Reason::StaleFrame,
                Ok(()) => {
                    return match self.plausibility.check(f) {
                        Err(why) if self.check_plausibility => {
                            self.implausible_run = self.implausible_run.saturating_add(1);
                            Screened::Implausible(f, Reason::from(why))
                        }
                        _ => {
                            self.implausible_run = 0;
                            Screened::Fresh(f)
                        }
                    }
                }
            },
        };
        self.plausibility.no_fresh_frame();
        Screened::Unusable(fault)
    }

    fn decide(&mut self, input: Input<'_, S>) -> Telemetry<S> {
        let (frame, implausible) = match self.screen(input) {
            Screened::Fresh(f) => (f, None),
            Screened::Unusable(reason) => return self.safe_on_last(reason, None),
            Screened::Implausible(f, reason)
                if self.implausible_run <= IMPLAUSIBLE_DEAD_RECKON_TICKS && self.last_valid.is_some() =>
            {
                return self.safe_on_last(reason, Some(f))
            }
            // A long run of implausible frames: the newest is the best there is.
            Screened::Implausible(f, reason) => (f, Some(reason)),
        };
        self.last_valid = Some(*frame);
        let lane_speed = self.update_lane_speed(frame);
        // Predictable arithmetic computes the safe command on every fresh
        // frame, whichever mode the tick ends in (`black_box` keeps the
        // compiler from moving it into the safe branches).
        let early_safe = S::PREDICTABLE.then(|| core::hint::black_box(safe_controller(frame, lane_speed)));
        let safe = |reason, variances| Telemetry {
            mode: Mode::Safe,
            reason,
            variances,
            command: early_safe.unwrap_or_else(|| safe_controller(frame, lane_speed)),
            inference_error: None,
        };
        if let Some(reason) = implausible {
            return safe(reason, None);
        }
        if self.gate == TickGate::AlwaysSafe {
            return safe(Reason::SafePolicy, None);
        }
        let Some(net) = self.net.as_ref().map(Held::get) else {
            return safe(Reason::NoNetwork, None);
        };
        let inference = match net.infer(&frame.speed_features(), &mut self.scratch) {
            Ok(inference) => inference,
            Err(e) => return Telemetry { inference_error: Some(e.kind()), ..safe(Reason::InferenceError, None) },
        };
        let [explained, unexplained, _] = inference.variances;
        let variances = Some(inference.variances);
        // The MAP component's heading (paper Sec. III-B): with two equally
        // good manoeuvres it commits to one instead of averaging them.
        let heading = || heading_controller(inference.heading, frame.heading_dev_deg);
        let early_w = S::PREDICTABLE.then(|| core::hint::black_box(heading()));
        // The paper's family cruises at 90 km/h (reachable in one tick). The
        // speed-aware one accelerates as its network says, but at least to
        // the rear floor (a closing car behind), within the same stopping
        // envelope as the safe controller: no harder braking than
        // comfortable unless the emergency cap needs it.
        let c = S::TICK;
        let cruise = match inference.accel_m_s2 {
            Some(a) => {
                within_stopping_caps(frame, S::max(S::add(frame.ego_speed_m_s, S::mul(a, c.tick)), rear_floor(frame)))
            }
            None => reachable_speed(c.cruise, frame.ego_speed_m_s),
        };
        let front = stopping_gap(frame, cruise);
        let reason = match self.gate {
            TickGate::Variance { min_front_gap, .. } if front < min_front_gap => Reason::FrontGap,
            TickGate::Variance { signal: GateSignal::Explained, threshold, .. } if S::exceeds(explained, threshold) => {
                Reason::Uncertain
            }
            TickGate::Variance { signal: GateSignal::Unexplained, threshold, .. }
                if S::exceeds(unexplained, threshold) =>
            {
                Reason::Uncertain
            }
            TickGate::Variance { signal: GateSignal::Novelty, threshold, .. } => match inference.novelty {
                Some(n) if S::exceeds(n, threshold) => Reason::Uncertain,
                Some(_) => Reason::Confident,
                None => {
                    let kind = Some(InferenceError::NoNovelty.kind());
                    return Telemetry { inference_error: kind, ..safe(Reason::InferenceError, variances) };
                }
            },
            TickGate::Variance { .. } => Reason::Confident,
            TickGate::FrontGap { min_front_gap } if front < min_front_gap => Reason::FrontGap,
            TickGate::FrontGap { .. } => Reason::Confident,
            TickGate::AlwaysSafe => Reason::SafePolicy,
        };
        if reason != Reason::Confident {
            return safe(reason, variances);
        }
        if self.hold > 0 {
            return safe(Reason::Hold, variances);
        }
        let w = early_w.unwrap_or_else(heading);
        Telemetry {
            mode: Mode::Learned,
            reason,
            variances,
            command: Command { v_m_s: cruise, w_deg_s: w },
            inference_error: None,
        }
    }
}

impl<N: PolicyNet<f32>> Controller<'_, N, f32> {
    /// The gate in use.
    pub fn gate(&self) -> Gate {
        match self.gate {
            TickGate::Variance { signal: GateSignal::Explained, threshold, min_front_gap } => {
                Gate::Explained { ln_threshold: threshold, min_front_gap_m: min_front_gap }
            }
            TickGate::Variance { signal: GateSignal::Unexplained, threshold, min_front_gap } => {
                Gate::Unexplained { ln_threshold: threshold, min_front_gap_m: min_front_gap }
            }
            TickGate::Variance { signal: GateSignal::Novelty, threshold, min_front_gap } => {
                Gate::Novelty { ln_threshold: threshold, min_front_gap_m: min_front_gap }
            }
            TickGate::FrontGap { min_front_gap } => Gate::FrontGap { min_front_gap_m: min_front_gap },
            TickGate::AlwaysSafe => Gate::AlwaysSafe,
        }
    }
}

impl From<FrameFault> for Reason {
    fn from(fault: FrameFault) -> Reason {
        match fault {
            FrameFault::NonFinite => Reason::NonFiniteSensor,
            FrameFault::OutOfRange => Reason::OutOfRangeSensor,
        }
    }
}

/// The clear ticks still needed after a tick of `mode` for `reason`: the
/// hold counts down through [`Reason::Hold`] ticks, restarts at
/// [`SAFE_HOLD_TICKS`] after any other safe tick and is 0 after a learned one.
fn next_hold(hold: u8, mode: Mode, reason: Reason) -> u8 {
    match (mode, reason) {
        (Mode::Safe, Reason::Hold) => hold.saturating_sub(1),
        (Mode::Safe, _) => SAFE_HOLD_TICKS,
        (Mode::Learned, _) => 0,
    }
}

/// Advances `frame` by one tick of `command`: the ego's own heading, lateral
/// deviation and speed move as the unicycle does (the explicit-Euler step of
/// [`crate::unicycle::Pose::step`], the lane deviation as its `y`: the
/// heading first, then `y −= v·sin θ·dt`); the gaps and the other cars'
/// speeds stay as last seen. Without it, the safe controller would apply
/// the same yaw rate for as long as the sensors are out and turn the car
/// off the road.
pub fn dead_reckon<S: Scalar>(frame: &mut Frame<S>, command: Command<S>) {
    let tick = S::TICK.tick;
    let heading = S::add(frame.heading_dev_deg, S::mul(command.w_deg_s, tick));
    frame.lane_dev_m = S::sub(frame.lane_dev_m, S::mul(S::mul(command.v_m_s, S::sin_deg(heading)), tick));
    frame.heading_dev_deg = heading;
    frame.ego_speed_m_s = command.v_m_s;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::SensorFrame;
    use crate::params::{ACCEL_MAX_M_S2, CRUISE_SPEED_M_S, DECEL_COMFORT_M_S2, SENSING_RANGE_M, TICK_S, W_MAX_DEG_S};
    use mdn_core::fixed::QPaperNetwork;

    /// A stop.
    const STOP: Command = Command { v_m_s: 0.0, w_deg_s: 0.0 };

    use mdn_core::{Network, NetworkParts};

    type Tiny = Network<7, 4, 4, 2, 2>;

    /// Two components with heading means (cos, sin) = (1, ±s): explained
    /// variance s² on the sin output, unexplained 2·σ_max·sigmoid(b).
    fn net(s: f32, var_bias: f32) -> Tiny {
        Tiny::from_parts(net_parts(s, var_bias)).unwrap()
    }

    /// The parts of [`net`].
    fn net_parts(s: f32, var_bias: f32) -> NetworkParts<7, 4, 4, 2, 2> {
        NetworkParts {
            mean_b: [[1.0, s], [1.0, -s]],
            logit_b: [0.1, 0.0], // component 0 is the MAP
            var_b: [[var_bias; 2]; 2],
            ..NetworkParts::zeroed()
        }
    }

    use crate::frame::example_frame as frame;

    #[test]
    fn ualfd_switches_on_explained_variance() {
        let confident = net(0.1, -20.0); // explained ≈ 0.01 → ln ≈ −4.6
        let unsure = net(0.6, -20.0); // explained ≈ 0.36 → ln ≈ −1.0
        let mut c = Controller::new(Some(&confident), Gate::UALFD);
        let t = c.tick(Some(&frame()));
        assert_eq!((t.mode, t.reason), (Mode::Learned, Reason::Confident));
        assert_eq!(t.command.v_m_s, reachable_speed(CRUISE_SPEED_M_S, frame().ego_speed_m_s), "accelerating");
        assert!(t.command.w_deg_s > 0.0, "MAP heading is to the left");
        let ex = t.variances.unwrap()[0];
        assert!((ex.ln() - (-4.6)).abs() < 0.1, "{ex}");
        let mut c = Controller::new(Some(&unsure), Gate::UALFD);
        let t = c.tick(Some(&frame()));
        assert_eq!((t.mode, t.reason), (Mode::Safe, Reason::Uncertain));
        assert_eq!(t.command, safe_controller(&frame(), 11.0));
        // A calibrated threshold from the blob moves the switch.
        let mut c = Controller::new(Some(&unsure), Gate::UALFD.with_threshold(Some(0.0)));
        assert_eq!(c.tick(Some(&frame())).mode, Mode::Learned);
    }

    #[test]
    fn ualfd2_uses_the_unexplained_variance() {
        let noisy = net(0.1, 0.0); // unexplained = 2 · 2.5 = 5 → ln ≈ 1.6
        let mut c = Controller::new(Some(&noisy), Gate::UALFD2);
        assert_eq!(c.tick(Some(&frame())).reason, Reason::Uncertain);
        let mut c = Controller::new(Some(&noisy), Gate::UALFD);
        assert_eq!(c.tick(Some(&frame())).reason, Reason::Confident);
        // A quiet network stays learned behind the same gate.
        let quiet = net(0.1, -20.0);
        let mut c = Controller::new(Some(&quiet), Gate::UALFD2);
        assert_eq!(c.tick(Some(&frame())).reason, Reason::Confident);
    }

    #[test]
    fn the_novelty_gate_switches_on_the_distance_to_the_coreset() {
        use crate::novelty::WithNovelty;
        use mdn_core::novelty::{Coreset, CoresetParts};
        let n = net(0.1, -20.0);
        // One coreset row at the example frame's features (z-score 1:1).
        let rows = CoresetParts { input_mean: [0.0; 7], input_std: [1.0; 7], rows_z: [frame().features()], rows: 1 };
        let coreset = Coreset::from_parts(rows).unwrap();
        let gated = WithNovelty { net: &n, signal: &coreset };
        let gate = Gate::Novelty { ln_threshold: 0.0, min_front_gap_m: 1.5 };
        let t = Controller::new(Some(&gated), gate).tick(Some(&frame()));
        assert_eq!((t.mode, t.reason), (Mode::Learned, Reason::Confident));
        // 2 m of lateral deviation from the row: novelty 4, ln 4 > 0.
        let moved = SensorFrame { lane_dev_m: frame().lane_dev_m + 2.0, ..frame() };
        let t = Controller::new(Some(&gated), gate).tick(Some(&moved));
        assert_eq!((t.mode, t.reason), (Mode::Safe, Reason::Uncertain));
        let t = Controller::new(Some(&gated), gate.with_threshold(Some(2.0))).tick(Some(&moved));
        assert_eq!(t.mode, Mode::Learned, "ln 4 < 2");
        // Held by value (no other place for the combinator to live): the same ticks.
        let mut owned = Controller::new_owned(Some(gated), gate);
        let mut borrowed = Controller::new(Some(&gated), gate);
        for f in [frame(), moved, frame()] {
            assert_eq!(owned.tick(Some(&f)), borrowed.tick(Some(&f)));
        }
        // A network without a novelty score cannot feed the gate.
        let t = Controller::new(Some(&n), gate).tick(Some(&frame()));
        assert_eq!((t.reason, t.inference_error), (Reason::InferenceError, Some(InferenceErrorKind::Shape)));
        assert_eq!(Controller::new(Some(&gated), gate).gate(), gate);
        // The integer tick, on the integer network and coreset: the same decisions.
        use mdn_core::fixed::{QNetwork, QNetworkParts};
        use mdn_core::novelty::QCoreset;
        let qnet = QNetwork::<7, 4, 4, 2, 2>::from_parts(QNetworkParts::zeroed()).unwrap();
        // Identity normalisation: Q16.16 to the Q12 z-scores is a shift by 4.
        let qrows = QCoreset::quantise(&coreset.to_parts(), [0; 7], [1; 7], [4; 7]);
        let qcoreset = QCoreset::from_parts(qrows).unwrap();
        let qgated = WithNovelty { net: &qnet, signal: &qcoreset };
        for (f, want) in [(frame(), Reason::Confident), (moved, Reason::Uncertain)] {
            let q = crate::fixed::QSensorFrame::from_frame(&f).unwrap();
            let t = crate::fixed::QController::new(Some(&qgated), gate).tick(Some(&q));
            assert_eq!(t.reason, want, "integer tick");
        }
    }

    #[test]
    fn front_gap_gates_test_the_gap_left_after_a_tick_and_an_emergency_stop() {
        let n = net(0.1, -20.0);
        // At 24.7 m/s the next learned tick is at the cruise speed.
        let mut f = SensorFrame { ego_speed_m_s: 24.7, ..frame() };
        // A car ahead at the cruise speed: the gap stays what it is.
        f.speed_front_m_s = Some(CRUISE_SPEED_M_S);
        f.front_m[1] = 2.0;
        assert_eq!(Controller::new(Some(&n), Gate::FRONT_GAP).tick(Some(&f)).reason, Reason::FrontGap);
        assert_eq!(Controller::new(Some(&n), Gate::UALFD).tick(Some(&f)).reason, Reason::Confident, "2.0 m ≥ 1.5 m");
        f.front_m[1] = 1.0;
        assert_eq!(Controller::new(Some(&n), Gate::UALFD).tick(Some(&f)).reason, Reason::FrontGap);
        // A car ahead at 10 m/s: one tick at 25 m/s closes 1.5 m and braking
        // at 8 m/s² from 25 to 10 m/s another 15²/16 = 14.06 m, so 16.9 m
        // (→ 1.34 m) hands over and 17.1 m (→ 1.54 m) does not.
        f.speed_front_m_s = Some(10.0);
        f.front_m[1] = 16.9;
        assert!((stopping_gap(&f, CRUISE_SPEED_M_S) - 1.3375).abs() < 1e-4);
        assert_eq!(Controller::new(Some(&n), Gate::UALFD).tick(Some(&f)).reason, Reason::FrontGap);
        f.front_m[1] = 17.1;
        assert_eq!(Controller::new(Some(&n), Gate::UALFD).tick(Some(&f)).reason, Reason::Confident);
        // A slow ego closes less: at 10 m/s (next tick 10.3) the same car is no threat.
        f.ego_speed_m_s = 10.0;
        f.front_m[1] = 2.0;
        assert_eq!(Controller::new(Some(&n), Gate::UALFD).tick(Some(&f)).reason, Reason::Confident);
        // A gap of exactly the margin is not below it: both gates keep the
        // learned controller there and hand over one ulp above.
        f.ego_speed_m_s = 24.7;
        f.speed_front_m_s = Some(CRUISE_SPEED_M_S);
        f.front_m[1] = 1.5;
        assert_eq!(stopping_gap(&f, CRUISE_SPEED_M_S), 1.5);
        for (at, above) in [
            (Gate::UALFD, Gate::Explained { ln_threshold: -2.0, min_front_gap_m: 1.5f32.next_up() }),
            (Gate::FrontGap { min_front_gap_m: 1.5 }, Gate::FrontGap { min_front_gap_m: 1.5f32.next_up() }),
        ] {
            assert_eq!(Controller::new(Some(&n), at).tick(Some(&f)).reason, Reason::Confident, "{at:?}");
            assert_eq!(Controller::new(Some(&n), above).tick(Some(&f)).reason, Reason::FrontGap, "{above:?}");
        }
        // No car in range: the gap is the range.
        f.front_m[1] = SENSING_RANGE_M;
        assert_eq!(stopping_gap(&f, CRUISE_SPEED_M_S), SENSING_RANGE_M);
        let t = Controller::new(Some(&n), Gate::AlwaysSafe).tick(Some(&frame()));
        assert_eq!((t.mode, t.reason), (Mode::Safe, Reason::SafePolicy));
    }

    #[test]
    fn the_lane_speed_estimate_follows_the_sensed_cars() {
        let n = net(0.1, -20.0);
        let mut c = Controller::new(Some(&n), Gate::AlwaysSafe);
        // Empty lane: the estimate starts at the ego's own speed and stays.
        let empty = SensorFrame {
            front_m: [60.0; 3],
            back_m: [60.0; 3],
            speed_front_m_s: None,
            speed_back_m_s: None,
            ego_speed_m_s: 14.0,
            ..frame()
        };
        let t = c.tick(Some(&empty));
        assert_eq!(c.lane_speed_m_s(), Some(14.0));
        assert_eq!(t.command.v_m_s, 14.0, "no car ahead: drive at the lane's speed");
        // Cars at 20 m/s around: the estimate moves towards them.
        let busy = SensorFrame { speed_front_m_s: Some(20.0), speed_back_m_s: Some(20.0), counter: 1, ..frame() };
        let busy = SensorFrame { front_m: [60.0, 40.0, 60.0], back_m: [60.0, 40.0, 60.0], ..busy };
        for i in 0..50u8 {
            c.tick(Some(&SensorFrame { counter: i + 1, ..busy }));
        }
        let est = c.lane_speed_m_s().unwrap();
        assert!((19.0..20.0).contains(&est), "{est}");
    }

    /// `frame()` with alive counter `n`.
    fn frame_no(n: u8) -> SensorFrame {
        SensorFrame { counter: n, ..frame() }
    }

    #[test]
    fn safe_mode_is_held_until_the_gate_has_been_clear_for_the_hold() {
        let n = net(0.1, -20.0);
        let mut c = Controller::new(Some(&n), Gate::FRONT_GAP);
        let close = SensorFrame { front_m: [60.0, 1.0, 60.0], ..frame_no(0) };
        assert_eq!(c.tick(Some(&close)).reason, Reason::FrontGap);
        // The next frames arrive 3 s later, the car ahead 30 m away (a jump
        // the plausibility check allows in 3 s).
        for _ in 0..29 {
            assert_eq!(c.tick(None).reason, Reason::LostFrame);
        }
        for i in 1..=SAFE_HOLD_TICKS {
            let t = c.tick(Some(&frame_no(29 + i)));
            assert_eq!((t.mode, t.reason), (Mode::Safe, Reason::Hold), "clear tick {i}");
            assert!(t.variances.is_some(), "the network still runs");
            assert_eq!(t.command, safe_controller(&frame(), 11.0));
        }
        assert_eq!(c.tick(Some(&frame_no(30 + SAFE_HOLD_TICKS))).mode, Mode::Learned);
        // Any safe tick restarts the hold, a lost frame too.
        assert_eq!(c.tick(None).reason, Reason::LostFrame);
        assert_eq!(c.tick(Some(&frame_no(32 + SAFE_HOLD_TICKS))).reason, Reason::Hold);
    }

    #[test]
    fn an_implausible_frame_is_bridged_on_the_last_plausible_one_then_the_newest_drives() {
        let n = net(0.1, -20.0);
        let mut c = Controller::new(Some(&n), Gate::FRONT_GAP);
        assert_eq!(c.tick(Some(&frame_no(0))).mode, Mode::Learned);
        // The car ahead reads 12 m instead of 29.9 m: a cut-in, or a bad reading.
        let jump = SensorFrame { front_m: [60.0, 12.0, 60.0], ..frame_no(1) };
        let t = c.tick(Some(&jump));
        assert_eq!((t.mode, t.reason, t.variances), (Mode::Safe, Reason::ImplausibleGap, None));
        assert_eq!(t.command, safe_controller(&jump, 11.0), "the shorter gap is believed at once");
        // A jump away is not believed: the safe controller keeps the last plausible gap.
        let mut c = Controller::new(Some(&n), Gate::FRONT_GAP);
        let near = SensorFrame { front_m: [60.0, 5.0, 60.0], ..frame_no(0) };
        c.tick(Some(&near));
        let away = SensorFrame { front_m: [60.0, 50.0, 60.0], ..frame_no(1) };
        assert_eq!(c.tick(Some(&away)).command, safe_controller(&near, 11.0));
        // Jumping every frame: bridged for IMPLAUSIBLE_DEAD_RECKON_TICKS, then the newest drives.
        let mut c = Controller::new(Some(&n), Gate::FRONT_GAP);
        c.tick(Some(&frame_no(0)));
        for i in 1..=IMPLAUSIBLE_DEAD_RECKON_TICKS + 2 {
            let gap = if i % 2 == 0 { 40.0 } else { 15.0 };
            let f = SensorFrame { front_m: [60.0, gap, 60.0], ..frame_no(i) };
            let t = c.tick(Some(&f));
            assert_eq!(t.reason, Reason::ImplausibleGap, "tick {i}");
            if i > IMPLAUSIBLE_DEAD_RECKON_TICKS {
                assert_eq!(t.command, safe_controller(&f, c.lane_speed_m_s().unwrap()), "tick {i}");
            }
        }
        // A jumping alive counter.
        let t = c.tick(Some(&SensorFrame { front_m: [60.0, 40.0, 60.0], ..frame_no(100) }));
        assert_eq!(t.reason, Reason::CounterJump);
    }

    #[test]
    fn the_ablation_without_plausibility_checks_drives_on_an_implausible_frame() {
        let n = net(0.1, -20.0);
        let mut c = Controller::new(Some(&n), Gate::FRONT_GAP).without_plausibility_checks();
        assert_eq!(c.tick(Some(&frame_no(0))).mode, Mode::Learned);
        let jump = SensorFrame { front_m: [60.0, 40.0, 60.0], ..frame_no(1) };
        assert_eq!(c.tick(Some(&jump)).reason, Reason::Confident, "a gap jump is believed");
        let skip = SensorFrame { counter: 9, ..jump };
        assert_eq!(c.tick(Some(&skip)).reason, Reason::Confident, "a counter jump is believed");
        assert_eq!(c.tick(Some(&skip)).reason, Reason::StaleFrame, "a repeated counter is still stale");
        assert_eq!(c.tick(None).reason, Reason::LostFrame);
        let bad = SensorFrame { ego_speed_m_s: f32::NAN, ..frame_no(11) };
        assert_eq!(c.tick(Some(&bad)).reason, Reason::NonFiniteSensor, "an invalid frame is still refused");
    }

    #[test]
    fn a_frame_that_repeats_the_alive_counter_is_stale() {
        let n = net(0.1, -20.0);
        let mut c = Controller::new(Some(&n), Gate::FRONT_GAP);
        assert_eq!(c.tick(Some(&frame_no(7))).mode, Mode::Learned);
        // A frozen sensor repeats its last frame, counter included.
        let moved = SensorFrame { front_m: [60.0, 29.9, 60.0], ..frame_no(8) };
        assert_eq!(c.tick(Some(&moved)).mode, Mode::Learned);
        let t = c.tick(Some(&moved));
        assert_eq!((t.mode, t.reason), (Mode::Safe, Reason::StaleFrame));
        assert_eq!(t.variances, None, "a stale frame is not evaluated");
        assert_eq!(t.command, safe_controller(&moved, 11.0), "the last valid frame drives the safe controller");
        assert_eq!(c.tick(Some(&frame_no(9))).reason, Reason::Hold, "then the hold");
        // The counter wraps: 255 → 0 is a new frame.
        let mut c = Controller::new(Some(&n), Gate::FRONT_GAP);
        c.tick(Some(&frame_no(255)));
        assert_eq!(c.tick(Some(&frame_no(0))).mode, Mode::Learned);
    }

    #[test]
    fn bad_sensor_values_go_to_safe_mode_with_a_reason_and_no_nan() {
        let n = net(0.1, -20.0);
        let mut c = Controller::new(Some(&n), Gate::UALFD);
        let good = frame();
        c.tick(Some(&good));
        // The last valid frame drives the safe controller, dead-reckoned by each command.
        let mut reckoned = good;
        for (i, bad) in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY].into_iter().enumerate() {
            let mut f = good;
            match i {
                0 => f.front_m[0] = bad,
                1 => f.lane_dev_m = bad,
                _ => f.speed_front_m_s = Some(bad),
            }
            let t = c.tick(Some(&f));
            assert_eq!((t.mode, t.reason), (Mode::Safe, Reason::NonFiniteSensor));
            assert_eq!(t.command, safe_controller(&reckoned, 11.0), "tick {i}");
            dead_reckon(&mut reckoned, t.command);
        }
        let mut f = good;
        f.back_m[2] = -1.0;
        assert_eq!(c.tick(Some(&f)).reason, Reason::OutOfRangeSensor);
        f = good;
        f.heading_dev_deg = 120.0;
        assert_eq!(c.tick(Some(&f)).reason, Reason::OutOfRangeSensor);
        f = good;
        f.ego_speed_m_s = -0.5;
        assert_eq!(c.tick(Some(&f)).reason, Reason::OutOfRangeSensor, "the ego's own speed is checked too");
        f.ego_speed_m_s = f32::NAN;
        assert_eq!(c.tick(Some(&f)).reason, Reason::NonFiniteSensor);
        let t = c.tick(None);
        assert_eq!((t.mode, t.reason), (Mode::Safe, Reason::LostFrame));
        // With no valid frame ever seen, the car stops.
        let mut fresh = Controller::new(Some(&n), Gate::UALFD);
        let mut f = good;
        f.back_m[1] = f32::NAN;
        assert_eq!(fresh.tick(Some(&f)).command, STOP);
        assert_eq!(fresh.tick(None).command, STOP);
    }

    #[test]
    fn dead_reckoning_is_the_unicycle_step_bit_for_bit() {
        use crate::unicycle::{Libm, Pose};
        let mut f = SensorFrame { lane_dev_m: 0.37, heading_dev_deg: -4.2, ..frame() };
        for (v, w) in [(11.0, 25.0), (24.3, -30.0), (0.0, 7.5), (3.1, 0.0)] {
            let mut pose = Pose { x_m: 0.0, y_m: f.lane_dev_m, heading_deg: f.heading_dev_deg };
            pose.step::<Libm>(v, w, TICK_S);
            dead_reckon(&mut f, Command { v_m_s: v, w_deg_s: w });
            assert_eq!(
                (f.lane_dev_m.to_bits(), f.heading_dev_deg.to_bits()),
                (pose.y_m.to_bits(), pose.heading_deg.to_bits())
            );
            assert_eq!(f.ego_speed_m_s, v);
        }
    }

    #[test]
    fn dead_reckoning_moves_heading_and_deviation_like_the_car() {
        // Off centre to the right and straight: the safe controller turns left…
        let mut f = SensorFrame { lane_dev_m: 0.5, heading_dev_deg: 0.0, ..frame() };
        let cmd = safe_controller(&f, 11.0);
        assert_eq!(cmd.w_deg_s, 25.0);
        dead_reckon(&mut f, cmd);
        // …by 2.5° in the tick, which moves the car left (smaller deviation).
        assert!((f.heading_dev_deg - 2.5).abs() < 1e-5);
        let expected = 0.5 - cmd.v_m_s * 2.5f32.to_radians().sin() * TICK_S;
        assert!((f.lane_dev_m - expected).abs() < 1e-6, "{}", f.lane_dev_m);
        // Ticks without sensors converge back to the lane centre instead of
        // turning the car around with a frozen yaw rate.
        for _ in 0..100 {
            let cmd = safe_controller(&f, 11.0);
            dead_reckon(&mut f, cmd);
        }
        assert!(f.lane_dev_m.abs() < 0.05 && f.heading_dev_deg.abs() < 1.0, "{f:?}");
    }

    #[test]
    fn missing_or_broken_network_means_safe_mode() {
        let mut c = Controller::<Tiny>::new(None, Gate::UALFD);
        let t = c.tick(Some(&frame()));
        assert_eq!((t.mode, t.reason), (Mode::Safe, Reason::NoNetwork));
        let mut p = net_parts(0.1, -20.0);
        p.mean_w_tiled[0][0] = [f32::MAX; 2];
        p.b1 = [1.0; 4];
        p.w2_tiled[0] = [1.0; 4];
        let broken = Tiny::from_parts(p).unwrap();
        let mut c = Controller::new(Some(&broken), Gate::FRONT_GAP);
        let t = c.tick(Some(&frame()));
        assert_eq!((t.mode, t.reason), (Mode::Safe, Reason::InferenceError));
        assert_eq!(t.inference_error, Some(InferenceErrorKind::NonFiniteOutput), "the telemetry says which error");
        assert!(t.command.v_m_s.is_finite() && t.command.w_deg_s.abs() <= W_MAX_DEG_S);
    }

    #[test]
    fn the_speed_aware_family_drives_at_its_acceleration() {
        // 10 features, outputs (cos θ, sin θ, acceleration): one component at +1.5 m/s².
        let speed = |accel_m_s2: f32| {
            let p = NetworkParts { mean_b: [[1.0, 0.0, accel_m_s2]], var_b: [[-20.0; 3]], ..NetworkParts::zeroed() };
            Network::<10, 4, 4, 1, 3>::from_parts(p).unwrap()
        };
        let n = speed(1.5);
        let mut c = Controller::new(Some(&n), Gate::FRONT_GAP);
        let f = frame(); // the ego at 11 m/s, a car 30 m ahead
        let t = c.tick(Some(&f));
        assert_eq!((t.mode, t.reason), (Mode::Learned, Reason::Confident));
        assert_eq!(t.command.v_m_s, reachable_speed(f.ego_speed_m_s + 0.15, f.ego_speed_m_s));
        // An acceleration beyond the car's is limited to it.
        let n = speed(40.0);
        let t = Controller::new(Some(&n), Gate::FRONT_GAP).tick(Some(&f));
        assert_eq!(t.command.v_m_s, f.ego_speed_m_s + ACCEL_MAX_M_S2 * TICK_S);
        // Hard braking without a reason ahead is limited to comfortable braking.
        let n = speed(-8.0);
        let t = Controller::new(Some(&n), Gate::FRONT_GAP).tick(Some(&f));
        assert_eq!(t.command.v_m_s, f.ego_speed_m_s - DECEL_COMFORT_M_S2 * TICK_S);
        // The paper's family cruises at 90 km/h, reached within the car's limits.
        let t = Controller::new(Some(&net(0.0, -20.0)), Gate::FRONT_GAP).tick(Some(&f));
        assert_eq!(t.command.v_m_s, reachable_speed(CRUISE_SPEED_M_S, f.ego_speed_m_s));
        // The gap gate tests the gap the learned speed leaves: 30 m ahead of a
        // 10 m/s car is ample and the gate stays open; behind a stopped car
        // 3 m ahead it is not.
        let close = SensorFrame { front_m: [60.0, 3.0, 60.0], speed_front_m_s: Some(0.0), ..f };
        let n = speed(1.5);
        let t = Controller::new(Some(&n), Gate::FRONT_GAP).tick(Some(&close));
        assert_eq!((t.mode, t.reason), (Mode::Safe, Reason::FrontGap));
    }

    fn input(f: &SensorFrame) -> Option<Result<Frame<i32>, FrameFault>> {
        Some(Frame::<i32>::from_frame(f))
    }

    #[test]
    fn the_ablation_without_plausibility_checks_ignores_only_their_verdicts() {
        // No network: a plausible frame's reason is NoNetwork, an implausible
        // one's its implausibility, unless the checks are off.
        let steady = SensorFrame { counter: 0, ..frame() };
        let jump = SensorFrame { front_m: [60.0, 40.0, 60.0], counter: 1, ..frame() };
        for (checks, expected) in [(true, Reason::ImplausibleGap), (false, Reason::NoNetwork)] {
            let c = Controller::<QPaperNetwork, i32>::new(None, Gate::FRONT_GAP);
            let mut c = if checks { c } else { c.without_plausibility_checks() };
            assert_eq!(c.tick_input(Input::of(&input(&steady))).reason, Reason::NoNetwork);
            assert_eq!(c.tick_input(Input::of(&input(&jump))).reason, expected, "checks {checks}");
            assert_eq!(c.tick_input(Input::of(&input(&jump))).reason, Reason::StaleFrame, "checks {checks}");
        }
    }
}
