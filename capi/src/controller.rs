//! The controller tick: frame in; command, mode, reason and variances out.
//! The f32 tick (`ualfd_controller_tick`) for cores with an FPU, the
//! integer tick (`ualfd_qcontroller_tick`, Q16.16 frames, no
//! floating-point operation) for cores without.

use crate::policy::{Policy, QPolicy, UALFD_ENSEMBLE_MEMBERS};
use crate::status::{done, ualfd_error_t, ualfd_status_t};
use crate::storage::answer;
use crate::storage::{
    self, ualfd_controller_t, ualfd_density_t, ualfd_net_t, ualfd_qcontroller_t, ualfd_qdensity_t, ualfd_qnet_t, Plain,
};
use ualfd_controller::fixed::QController;
use ualfd_controller::fixed::{QInput, QSensorFrame, QTelemetry};
use ualfd_controller::frame::FrameFault;
use ualfd_controller::{Controller, Ensemble, Gate, Mode, Reason, SensorFrame, Telemetry, WithNovelty};

/// Which controller drove the tick (`ualfd_telemetry_t.mode`).
#[repr(u8)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ualfd_mode_t {
    /// The learned policy and the heading controller.
    UALFD_MODE_LEARNED = 0,
    /// The rule-based safe controller (or a stop).
    UALFD_MODE_SAFE = 1,
}

/// Why the tick is in its mode (`ualfd_telemetry_t.reason`); the
/// controller's `Reason`, same numbers.
#[repr(u8)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ualfd_reason_t {
    /// Learned mode: the gate did not fire.
    UALFD_REASON_CONFIDENT = 0,
    /// The variance gate fired.
    UALFD_REASON_UNCERTAIN = 1,
    /// The gap ahead is below the gate's minimum.
    UALFD_REASON_FRONT_GAP = 2,
    /// A sensor value is NaN or ±∞ (the last valid frame drives the safe controller).
    UALFD_REASON_NON_FINITE_SENSOR = 3,
    /// A sensor value is out of its physical range (as above).
    UALFD_REASON_OUT_OF_RANGE_SENSOR = 4,
    /// The evaluator returned an error.
    UALFD_REASON_INFERENCE_ERROR = 5,
    /// No network (the controller was initialised without one).
    UALFD_REASON_NO_NETWORK = 6,
    /// No frame this tick (the last valid frame drives the safe controller).
    UALFD_REASON_LOST_FRAME = 7,
    /// The gate is always safe.
    UALFD_REASON_SAFE_POLICY = 8,
    /// The gate is clear, but has not been for 5 ticks since the last safe one.
    UALFD_REASON_HOLD = 9,
    /// The frame repeats the previous alive counter: the sensor is frozen.
    UALFD_REASON_STALE_FRAME = 10,
    /// The own lane's gap changed faster than the cars can move.
    UALFD_REASON_IMPLAUSIBLE_GAP = 11,
    /// The lateral deviation changed faster than the ego can move.
    UALFD_REASON_IMPLAUSIBLE_LANE_DEV = 12,
    /// The alive counter skipped frames that cannot have been sent.
    UALFD_REASON_COUNTER_JUMP = 13,
}

impl From<Reason> for ualfd_reason_t {
    fn from(r: Reason) -> Self {
        use ualfd_reason_t::*;
        match r {
            Reason::Confident => UALFD_REASON_CONFIDENT,
            Reason::Uncertain => UALFD_REASON_UNCERTAIN,
            Reason::FrontGap => UALFD_REASON_FRONT_GAP,
            Reason::NonFiniteSensor => UALFD_REASON_NON_FINITE_SENSOR,
            Reason::OutOfRangeSensor => UALFD_REASON_OUT_OF_RANGE_SENSOR,
            Reason::InferenceError => UALFD_REASON_INFERENCE_ERROR,
            Reason::NoNetwork => UALFD_REASON_NO_NETWORK,
            Reason::LostFrame => UALFD_REASON_LOST_FRAME,
            Reason::SafePolicy => UALFD_REASON_SAFE_POLICY,
            Reason::Hold => UALFD_REASON_HOLD,
            Reason::StaleFrame => UALFD_REASON_STALE_FRAME,
            Reason::ImplausibleGap => UALFD_REASON_IMPLAUSIBLE_GAP,
            Reason::ImplausibleLaneDev => UALFD_REASON_IMPLAUSIBLE_LANE_DEV,
            Reason::CounterJump => UALFD_REASON_COUNTER_JUMP,
        }
    }
}

fn mode_of(m: Mode) -> ualfd_mode_t {
    match m {
        Mode::Learned => ualfd_mode_t::UALFD_MODE_LEARNED,
        Mode::Safe => ualfd_mode_t::UALFD_MODE_SAFE,
    }
}

/// `ualfd_gate_t.kind`: UALfD, on the explained variance.
pub const UALFD_GATE_EXPLAINED: u8 = 0;
/// `ualfd_gate_t.kind`: UALfD2, on the unexplained variance.
pub const UALFD_GATE_UNEXPLAINED: u8 = 1;
/// `ualfd_gate_t.kind`: only on the gap ahead.
pub const UALFD_GATE_FRONT_GAP: u8 = 2;
/// `ualfd_gate_t.kind`: always the safe controller.
pub const UALFD_GATE_ALWAYS_SAFE: u8 = 3;
/// `ualfd_gate_t.kind`: on the novelty score (ln of the feature density's
/// `−2 ln p`; a controller set up by `ualfd_controller_init_density`).
pub const UALFD_GATE_NOVELTY: u8 = 4;

/// The gate (NULL in the init functions: UALfD's, `ln V > threshold or
/// dF_C < 1.5 m`, at the blob's calibrated threshold, −2 without one).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ualfd_gate_t {
    /// `UALFD_GATE_EXPLAINED`, `_UNEXPLAINED`, `_FRONT_GAP`, `_ALWAYS_SAFE`
    /// or `_NOVELTY`.
    pub kind: u8,
    /// Threshold on ln of the summed (un)explained variance, or of the
    /// novelty score; not NaN (±∞ allowed: never or always).
    pub ln_threshold: f32,
    /// Gap ahead (m) below which to hand over regardless; not NaN.
    pub min_front_gap_m: f32,
}

// SAFETY: repr(C), integers and floats.
unsafe impl Plain for ualfd_gate_t {}

/// UALfD's threshold on ln of the summed explained variance when a blob has
/// no calibrated one (the paper's −2).
pub const UALFD_DEFAULT_LN_THRESHOLD: f32 = -2.0;
/// UALfD's gap ahead (m) below which the gate hands over regardless.
pub const UALFD_DEFAULT_MIN_FRONT_GAP_M: f32 = 1.5;

impl ualfd_gate_t {
    /// The controller's gate; `UALFD_ERR_INVALID_ARGUMENT` with `index` 0
    /// (kind), 1 (threshold) or 2 (gap) for a value out of range.
    fn gate(&self) -> Result<Gate, ualfd_error_t> {
        let bad = |index| ualfd_error_t { index, ..ualfd_error_t::of(ualfd_status_t::UALFD_ERR_INVALID_ARGUMENT) };
        let (ln_threshold, min_front_gap_m) = (self.ln_threshold, self.min_front_gap_m);
        if ln_threshold.is_nan() {
            return Err(ualfd_error_t { value: ln_threshold, ..bad(1) });
        }
        if min_front_gap_m.is_nan() {
            return Err(ualfd_error_t { value: min_front_gap_m, ..bad(2) });
        }
        match self.kind {
            UALFD_GATE_EXPLAINED => Ok(Gate::Explained { ln_threshold, min_front_gap_m }),
            UALFD_GATE_UNEXPLAINED => Ok(Gate::Unexplained { ln_threshold, min_front_gap_m }),
            UALFD_GATE_FRONT_GAP => Ok(Gate::FrontGap { min_front_gap_m }),
            UALFD_GATE_ALWAYS_SAFE => Ok(Gate::AlwaysSafe),
            UALFD_GATE_NOVELTY => Ok(Gate::Novelty { ln_threshold, min_front_gap_m }),
            kind => Err(ualfd_error_t { found: kind.into(), ..bad(0) }),
        }
    }
}

/// `gate`, or UALfD's at `threshold` when it is NULL.
///
/// # Safety
/// `gate` is NULL or valid for reads.
unsafe fn gate_or_default(gate: *const ualfd_gate_t, threshold: Option<f32>) -> Result<Gate, ualfd_error_t> {
    if gate.is_null() {
        return Ok(Gate::UALFD.with_threshold(threshold));
    }
    // SAFETY: the caller's promise.
    unsafe { storage::input(gate) }?.gate()
}

/// One sensor frame in SI units (the controller's `SensorFrame`): gaps (m)
/// to the closest car ahead and behind in the left, own and right lane (0:
/// no such lane; 60: no car within range), lateral deviation from the lane
/// centre (m) (positive right), heading deviation from the road (deg),
/// speeds (m/s) and the sensor's alive counter.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ualfd_frame_t {
    /// Gaps ahead (m), left / own / right lane, 0 … 60.
    pub front_m: [f32; 3],
    /// Gaps behind (m), left / own / right lane, 0 … 60.
    pub back_m: [f32; 3],
    /// Lateral deviation (m), ±7.5.
    pub lane_dev_m: f32,
    /// Heading deviation (deg), ±90.
    pub heading_dev_deg: f32,
    /// Speed of the car ahead in the own lane (m/s), if `has_speed_front`.
    pub speed_front_m_s: f32,
    /// Speed of the car behind in the own lane (m/s), if `has_speed_back`.
    pub speed_back_m_s: f32,
    /// Own speed (m/s), 0 … 60.
    pub ego_speed_m_s: f32,
    /// Non-zero: a car ahead is sensed and `speed_front_m_s` is its speed.
    pub has_speed_front: u8,
    /// Non-zero: a car behind is sensed and `speed_back_m_s` is its speed.
    pub has_speed_back: u8,
    /// The sensor's alive counter, incremented with every frame.
    pub counter: u8,
}

// SAFETY: repr(C), floats and integers.
unsafe impl Plain for ualfd_frame_t {}

impl ualfd_frame_t {
    fn frame(&self) -> SensorFrame {
        SensorFrame {
            front_m: self.front_m,
            back_m: self.back_m,
            lane_dev_m: self.lane_dev_m,
            heading_dev_deg: self.heading_dev_deg,
            speed_front_m_s: (self.has_speed_front != 0).then_some(self.speed_front_m_s),
            speed_back_m_s: (self.has_speed_back != 0).then_some(self.speed_back_m_s),
            ego_speed_m_s: self.ego_speed_m_s,
            counter: self.counter,
        }
    }
}

/// One sensor frame in Q16.16 (value · 2^16; the fields and ranges of
/// `ualfd_frame_t`), for the integer tick.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ualfd_qframe_t {
    /// Gaps ahead (m), Q16.16.
    pub front: [i32; 3],
    /// Gaps behind (m), Q16.16.
    pub back: [i32; 3],
    /// Lateral deviation (m), Q16.16.
    pub lane_dev: i32,
    /// Heading deviation (deg), Q16.16.
    pub heading_dev: i32,
    /// Speed of the car ahead (m/s), Q16.16, if `has_speed_front`.
    pub speed_front: i32,
    /// Speed of the car behind (m/s), Q16.16, if `has_speed_back`.
    pub speed_back: i32,
    /// Own speed (m/s), Q16.16.
    pub ego_speed: i32,
    /// Non-zero: `speed_front` is valid.
    pub has_speed_front: u8,
    /// Non-zero: `speed_back` is valid.
    pub has_speed_back: u8,
    /// The sensor's alive counter.
    pub counter: u8,
}

// SAFETY: repr(C), integers.
unsafe impl Plain for ualfd_qframe_t {}

impl ualfd_qframe_t {
    /// All zero: the output of a failed conversion.
    pub(crate) const ZERO: ualfd_qframe_t = ualfd_qframe_t {
        front: [0; 3],
        back: [0; 3],
        lane_dev: 0,
        heading_dev: 0,
        speed_front: 0,
        speed_back: 0,
        ego_speed: 0,
        has_speed_front: 0,
        has_speed_back: 0,
        counter: 0,
    };

    fn frame(&self) -> QSensorFrame {
        QSensorFrame {
            front_m: self.front,
            back_m: self.back,
            lane_dev_m: self.lane_dev,
            heading_dev_deg: self.heading_dev,
            speed_front_m_s: (self.has_speed_front != 0).then_some(self.speed_front),
            speed_back_m_s: (self.has_speed_back != 0).then_some(self.speed_back),
            ego_speed_m_s: self.ego_speed,
            counter: self.counter,
        }
    }

    fn of(q: &QSensorFrame) -> ualfd_qframe_t {
        ualfd_qframe_t {
            front: q.front_m,
            back: q.back_m,
            lane_dev: q.lane_dev_m,
            heading_dev: q.heading_dev_deg,
            speed_front: q.speed_front_m_s.unwrap_or(0),
            speed_back: q.speed_back_m_s.unwrap_or(0),
            ego_speed: q.ego_speed_m_s,
            has_speed_front: q.speed_front_m_s.is_some().into(),
            has_speed_back: q.speed_back_m_s.is_some().into(),
            counter: q.counter,
        }
    }
}

/// What the f32 tick reports.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ualfd_telemetry_t {
    /// Speed command (m/s), finite, ≥ 0.
    pub v_m_s: f32,
    /// Yaw-rate command (deg/s), counter-clockwise positive, within ±30.
    pub w_deg_s: f32,
    /// Explained variance summed over the outputs (0 unless `ran_network`).
    pub explained: f32,
    /// Unexplained variance summed (0 unless `ran_network`).
    pub unexplained: f32,
    /// Total variance summed (0 unless `ran_network`).
    pub total: f32,
    /// A `ualfd_mode_t` value.
    pub mode: u8,
    /// A `ualfd_reason_t` value.
    pub reason: u8,
    /// 1 if the network ran this tick (the variances are its), else 0.
    pub ran_network: u8,
    /// A `ualfd_status_t` value: why the network gave no inference in a tick
    /// with reason `UALFD_REASON_INFERENCE_ERROR` (`UALFD_ERR_NON_FINITE_INPUT`,
    /// `UALFD_ERR_NON_FINITE_OUTPUT`, `UALFD_ERR_EVALUATION_OTHER`);
    /// `UALFD_OK` in every other tick.
    pub inference_status: u8,
}

// SAFETY: repr(C), floats and integers.
unsafe impl Plain for ualfd_telemetry_t {}

impl ualfd_telemetry_t {
    /// All zero: the output of a failed call.
    pub(crate) const ZERO: ualfd_telemetry_t = ualfd_telemetry_t {
        v_m_s: 0.0,
        w_deg_s: 0.0,
        explained: 0.0,
        unexplained: 0.0,
        total: 0.0,
        mode: 0,
        reason: 0,
        ran_network: 0,
        inference_status: 0,
    };

    fn of(t: &Telemetry) -> ualfd_telemetry_t {
        let [explained, unexplained, total] = t.variances.unwrap_or([0.0; 3]);
        ualfd_telemetry_t {
            v_m_s: t.command.v_m_s,
            w_deg_s: t.command.w_deg_s,
            explained,
            unexplained,
            total,
            mode: mode_of(t.mode) as u8,
            reason: ualfd_reason_t::from(t.reason) as u8,
            ran_network: t.variances.is_some().into(),
            inference_status: inference_status(t.inference_error),
        }
    }
}

/// What the integer tick reports: the command in Q16.16, the variances in Q32.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ualfd_qtelemetry_t {
    /// Explained variance summed, Q32 (0 unless `ran_network`).
    pub explained: u64,
    /// Unexplained variance summed, Q32.
    pub unexplained: u64,
    /// Total variance summed, Q32.
    pub total: u64,
    /// Speed command (m/s), Q16.16, ≥ 0.
    pub v: i32,
    /// Yaw-rate command (deg/s), Q16.16, within ±30.
    pub w: i32,
    /// A `ualfd_mode_t` value.
    pub mode: u8,
    /// A `ualfd_reason_t` value.
    pub reason: u8,
    /// 1 if the network ran this tick, else 0.
    pub ran_network: u8,
    /// A `ualfd_status_t` value, as in `ualfd_telemetry_t`.
    pub inference_status: u8,
}

// SAFETY: repr(C), integers.
unsafe impl Plain for ualfd_qtelemetry_t {}

impl ualfd_qtelemetry_t {
    /// All zero: the output of a failed call.
    pub(crate) const ZERO: ualfd_qtelemetry_t = ualfd_qtelemetry_t {
        explained: 0,
        unexplained: 0,
        total: 0,
        v: 0,
        w: 0,
        mode: 0,
        reason: 0,
        ran_network: 0,
        inference_status: 0,
    };

    fn of(t: &QTelemetry) -> ualfd_qtelemetry_t {
        let [explained, unexplained, total] = t.variances.unwrap_or([0; 3]);
        ualfd_qtelemetry_t {
            explained,
            unexplained,
            total,
            v: t.command.v_m_s,
            w: t.command.w_deg_s,
            mode: mode_of(t.mode) as u8,
            reason: ualfd_reason_t::from(t.reason) as u8,
            ran_network: t.variances.is_some().into(),
            inference_status: inference_status(t.inference_error),
        }
    }
}

/// The telemetry's `inference_status`: `UALFD_OK` without an error.
fn inference_status(kind: Option<ualfd_controller::InferenceErrorKind>) -> u8 {
    kind.map_or(ualfd_status_t::UALFD_OK, ualfd_status_t::from) as u8
}

/// The loaded network `net`, or none when `net` is NULL.
///
/// # Safety
/// `net` is NULL or points to storage of type `S` that lives, unchanged, for
/// `'static` (the init functions' promise).
unsafe fn optional_net<S: storage::Storage>(net: *const S) -> Result<Option<&'static S::Value>, ualfd_error_t> {
    if net.is_null() {
        return Ok(None);
    }
    // SAFETY: the caller's promise.
    Ok(Some(unsafe { storage::ready(net) }?))
}

/// Sets up an f32 controller in `ctrl` for the network `net` (NULL: no
/// network, every tick safe with `UALFD_REASON_NO_NETWORK`) behind `gate`
/// (NULL: UALfD's at the blob's calibrated threshold). The controller, its
/// 2 KB scratch included, is built on the stack once and copied in.
///
/// # Errors
/// `UALFD_ERR_NOT_READY` if `net` is not loaded, `UALFD_ERR_INVALID_ARGUMENT`
/// for a gate out of range, `UALFD_ERR_NULL_POINTER`, `UALFD_ERR_MISALIGNED`.
///
/// # Safety
/// `ctrl` is NULL or points to a `ualfd_controller_t` nothing else uses
/// during the call. `net` is NULL or points to a loaded `ualfd_net_t` that
/// stays where it is, and is not loaded again, for as long as `ctrl` ticks
/// (e.g. both `static`; initialise the controller again after a new load).
/// `gate` and `detail` are NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn ualfd_controller_init(
    ctrl: *mut ualfd_controller_t,
    net: *const ualfd_net_t,
    gate: *const ualfd_gate_t,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe {
        init(ctrl, detail, || {
            let net = optional_net(net)?;
            let gate = gate_or_default(gate, net.and_then(|n| n.safe_threshold()))?;
            Ok(Controller::new_owned(net.map(Policy::Network), gate))
        })
    }
}

/// One f32 controller tick on `frame` (NULL: no frame arrived this tick);
/// writes the command, mode, reason and variances to `out`. A frame with
/// NaN, ±∞ or out-of-range values is no error: the tick then drives the safe
/// controller on the last valid frame and says why in `out->reason`.
///
/// # Errors
/// `UALFD_ERR_NOT_READY` if `ctrl` was never initialised,
/// `UALFD_ERR_NULL_POINTER` (`ctrl` or `out`), `UALFD_ERR_MISALIGNED`.
///
/// # Safety
/// `ctrl` is NULL or points to a `ualfd_controller_t` nothing else uses
/// during the call, whose network is still valid (see
/// `ualfd_controller_init`); `frame` is NULL or valid for reads; `out` and
/// `detail` are NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ualfd_controller_tick(
    ctrl: *mut ualfd_controller_t,
    frame: *const ualfd_frame_t,
    out: *mut ualfd_telemetry_t,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe {
        answer(out, detail, ualfd_telemetry_t::ZERO, |out| {
            let c = storage::ready_mut(ctrl)?;
            let frame = storage::optional_input(frame)?.map(ualfd_frame_t::frame);
            *out = ualfd_telemetry_t::of(&c.tick(frame.as_ref()));
            Ok(())
        })
    }
}

/// Sets up an integer controller in `ctrl` for the fixed-point network `net`
/// (NULL: none) behind `gate` (NULL: UALfD's at the blob's calibrated
/// threshold). The gate's thresholds are converted to Q32 here, once: the
/// only floating-point operations of the integer controller (in software on
/// a core without an FPU).
///
/// # Errors
/// As `ualfd_controller_init`.
///
/// # Safety
/// As `ualfd_controller_init`, for a `ualfd_qcontroller_t` and a
/// `ualfd_qnet_t`.
#[no_mangle]
pub unsafe extern "C" fn ualfd_qcontroller_init(
    ctrl: *mut ualfd_qcontroller_t,
    net: *const ualfd_qnet_t,
    gate: *const ualfd_gate_t,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe {
        init(ctrl, detail, || {
            let net = optional_net(net)?;
            let gate = gate_or_default(gate, crate::paper::ln_of_q32(net.and_then(|n| n.safe_threshold_q32())))?;
            Ok(QController::new_owned(net.map(QPolicy::Network), gate))
        })
    }
}

/// One integer controller tick on the Q16.16 frame `frame` (NULL: no frame
/// arrived); as `ualfd_controller_tick`, with no floating-point operation.
///
/// # Errors
/// As `ualfd_controller_tick`.
///
/// # Safety
/// As `ualfd_controller_tick`, for a `ualfd_qcontroller_t` and a
/// `ualfd_qframe_t`.
#[no_mangle]
pub unsafe extern "C" fn ualfd_qcontroller_tick(
    ctrl: *mut ualfd_qcontroller_t,
    frame: *const ualfd_qframe_t,
    out: *mut ualfd_qtelemetry_t,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe {
        answer(out, detail, ualfd_qtelemetry_t::ZERO, |out| {
            let c = storage::ready_mut(ctrl)?;
            let frame = storage::optional_input(frame)?.map(ualfd_qframe_t::frame);
            *out = ualfd_qtelemetry_t::of(&c.tick(frame.as_ref()));
            Ok(())
        })
    }
}

/// The gate a novelty or ensemble controller is given; when it is NULL,
/// the novelty gate at `threshold` (the density blob's calibrated one), and
/// `UALFD_ERR_NULL_POINTER` without one (an ensemble blob stores none).
///
/// # Safety
/// `gate` is NULL or valid for reads.
unsafe fn gate_or_novelty(gate: *const ualfd_gate_t, threshold: Option<f32>) -> Result<Gate, ualfd_error_t> {
    if gate.is_null() {
        let ln_threshold = threshold.ok_or(ualfd_status_t::UALFD_ERR_NULL_POINTER)?;
        return Ok(Gate::Novelty { ln_threshold, min_front_gap_m: UALFD_DEFAULT_MIN_FRONT_GAP_M });
    }
    // SAFETY: the caller's promise.
    unsafe { storage::input(gate) }?.gate()
}

/// The `UALFD_ENSEMBLE_MEMBERS` loaded storages at `nets`.
///
/// # Safety
/// `nets` is NULL or points to `UALFD_ENSEMBLE_MEMBERS` consecutive storages
/// of type `S` that stay, unchanged, for `'static`.
unsafe fn members<S: storage::Storage>(
    nets: *const S,
) -> Result<[&'static S::Value; UALFD_ENSEMBLE_MEMBERS], ualfd_error_t> {
    // SAFETY: the caller's promise (NULL is refused by `ready`).
    let first = unsafe { storage::ready(nets) }?;
    let mut out = [first; UALFD_ENSEMBLE_MEMBERS];
    for (i, m) in out.iter_mut().enumerate().skip(1) {
        // SAFETY: `i` < UALFD_ENSEMBLE_MEMBERS: one of the caller's storages.
        *m = unsafe { storage::ready(nets.add(i)) }?;
    }
    Ok(out)
}

/// Puts the controller `make` builds into `ctrl`; the status of both steps,
/// its detail in `detail`.
///
/// # Safety
/// `ctrl` is NULL or points to storage of type `S` nothing else uses during
/// the call; `detail` is NULL or valid for writes.
unsafe fn init<S: storage::Storage>(
    ctrl: *mut S,
    detail: *mut ualfd_error_t,
    make: impl FnOnce() -> Result<S::Value, ualfd_error_t>,
) -> ualfd_status_t {
    // SAFETY: the caller's promise.
    let r = make().and_then(|c| Ok(unsafe { storage::put(ctrl, c) }?));
    // SAFETY: the caller's promise.
    unsafe { done(detail, r) }
}

/// Sets up an f32 controller in `ctrl` for the network `net` with its
/// feature density `density` beside it (`ualfd_density_load`), behind
/// `gate` (NULL: `UALFD_GATE_NOVELTY` at the density blob's calibrated
/// threshold, a percentile over held-out recordings, and the 1.5 m gap).
/// The telemetry's variances stay the network's. The density costs 1.13×
/// one inference on a Cortex-M4F (docs/performance.md).
///
/// # Errors
/// `UALFD_ERR_NULL_POINTER` if `net` or `density` is NULL, or `gate` is
/// NULL and the density blob has no calibrated threshold;
/// `UALFD_ERR_NOT_READY` if `net` or `density` is not loaded, and as
/// `ualfd_controller_init`.
///
/// # Safety
/// As `ualfd_controller_init`; `density` likewise stays where it is, loaded,
/// for as long as `ctrl` ticks.
#[no_mangle]
pub unsafe extern "C" fn ualfd_controller_init_density(
    ctrl: *mut ualfd_controller_t,
    net: *const ualfd_net_t,
    density: *const ualfd_density_t,
    gate: *const ualfd_gate_t,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe {
        init(ctrl, detail, || {
            let policy = WithNovelty { net: storage::ready(net)?, signal: storage::ready(density)? };
            let gate = gate_or_novelty(gate, policy.signal.ln_threshold())?;
            Ok(Controller::new_owned(Some(Policy::WithDensity(policy)), gate))
        })
    }
}

/// Sets up an f32 controller in `ctrl` for the ensemble of the
/// `UALFD_ENSEMBLE_MEMBERS` networks at `nets` (an array, loaded by
/// `ualfd_ensemble_load`): the first member steers; the telemetry's
/// explained variance is the members' disagreement, the unexplained their
/// mean aleatoric variance. `gate` as for any controller (e.g.
/// `UALFD_GATE_EXPLAINED` at a threshold calibrated for the ensemble). Each
/// tick costs 5.0× one inference (docs/performance.md).
///
/// # Errors
/// `UALFD_ERR_NULL_POINTER` if `nets` or `gate` is NULL (no ensemble blob
/// stores a threshold calibrated for the ensemble's disagreement),
/// `UALFD_ERR_NOT_READY` if a member is not loaded, and as
/// `ualfd_controller_init`.
///
/// # Safety
/// As `ualfd_controller_init`, for every member storage of `nets`.
#[no_mangle]
pub unsafe extern "C" fn ualfd_controller_init_ensemble(
    ctrl: *mut ualfd_controller_t,
    nets: *const ualfd_net_t,
    gate: *const ualfd_gate_t,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe {
        init(ctrl, detail, || {
            let policy = Ensemble { members: members(nets)? };
            Ok(Controller::new_owned(Some(Policy::Ensemble(policy)), gate_or_novelty(gate, None)?))
        })
    }
}

/// As `ualfd_controller_init_density`, for the integer controller with the
/// fixed-point network and the integer feature density (its score in Q32,
/// no floating-point operation per tick; 1.26× one inference on the M4F,
/// 1.27× on the M4 without FPU).
///
/// # Errors
/// As `ualfd_controller_init_density`.
///
/// # Safety
/// As `ualfd_controller_init_density`, for the integer storages.
#[no_mangle]
pub unsafe extern "C" fn ualfd_qcontroller_init_density(
    ctrl: *mut ualfd_qcontroller_t,
    net: *const ualfd_qnet_t,
    density: *const ualfd_qdensity_t,
    gate: *const ualfd_gate_t,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe {
        init(ctrl, detail, || {
            let policy = WithNovelty { net: storage::ready(net)?, signal: storage::ready(density)? };
            let gate = gate_or_novelty(gate, policy.signal.ln_threshold())?;
            Ok(QController::new_owned(Some(QPolicy::WithDensity(policy)), gate))
        })
    }
}

/// As `ualfd_controller_init_ensemble`, for the integer controller and an
/// array of `UALFD_ENSEMBLE_MEMBERS` fixed-point networks
/// (`ualfd_qensemble_load`).
///
/// # Errors
/// As `ualfd_controller_init_ensemble`.
///
/// # Safety
/// As `ualfd_controller_init_ensemble`, for `ualfd_qnet_t` members.
#[no_mangle]
pub unsafe extern "C" fn ualfd_qcontroller_init_ensemble(
    ctrl: *mut ualfd_qcontroller_t,
    nets: *const ualfd_qnet_t,
    gate: *const ualfd_gate_t,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe {
        init(ctrl, detail, || {
            let policy = Ensemble { members: members(nets)? };
            Ok(QController::new_owned(Some(QPolicy::Ensemble(policy)), gate_or_novelty(gate, None)?))
        })
    }
}

/// Converts an f32 frame to Q16.16, as a sensor gateway with floating point
/// would before `ualfd_qcontroller_tick`: each value rounded to nearest and
/// saturated, so a value out of range stays out of range (the tick then
/// reports `UALFD_REASON_OUT_OF_RANGE_SENSOR`).
///
/// # Errors
/// `UALFD_ERR_NON_FINITE_SENSOR`: a value is NaN or ±∞, which Q16.16
/// cannot carry; tick with `ualfd_qcontroller_tick_faulty` then.
/// `UALFD_ERR_NULL_POINTER`, `UALFD_ERR_MISALIGNED`.
///
/// # Safety
/// `frame` is NULL or valid for reads; `out` and `detail` are NULL or valid
/// for writes.
#[no_mangle]
pub unsafe extern "C" fn ualfd_qframe_from_frame(
    frame: *const ualfd_frame_t,
    out: *mut ualfd_qframe_t,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    // SAFETY: the caller's promises, passed on.
    unsafe {
        answer(out, detail, ualfd_qframe_t::ZERO, |out| {
            let f = storage::input(frame)?.frame();
            *out = ualfd_qframe_t::of(&QSensorFrame::from_frame(&f).map_err(fault_error)?);
            Ok(())
        })
    }
}

fn fault_error(f: FrameFault) -> ualfd_error_t {
    ualfd_error_t::of(match f {
        FrameFault::NonFinite => ualfd_status_t::UALFD_ERR_NON_FINITE_SENSOR,
        FrameFault::OutOfRange => ualfd_status_t::UALFD_ERR_SENSOR_OUT_OF_RANGE,
    })
}

/// One integer controller tick for a frame that arrived faulty: `fault` is
/// `UALFD_ERR_NON_FINITE_SENSOR` (what `ualfd_qframe_from_frame` returns
/// for NaN or ±∞) or `UALFD_ERR_SENSOR_OUT_OF_RANGE` (a gateway's own
/// range check). The
/// tick drives the safe controller on the last valid frame, with the
/// matching reason.
///
/// # Errors
/// `UALFD_ERR_INVALID_ARGUMENT` for another `fault`, and as
/// `ualfd_qcontroller_tick`.
///
/// # Safety
/// As `ualfd_qcontroller_tick`.
#[no_mangle]
pub unsafe extern "C" fn ualfd_qcontroller_tick_faulty(
    ctrl: *mut ualfd_qcontroller_t,
    fault: i32,
    out: *mut ualfd_qtelemetry_t,
    detail: *mut ualfd_error_t,
) -> ualfd_status_t {
    let fault = match fault {
        f if f == ualfd_status_t::UALFD_ERR_NON_FINITE_SENSOR as i32 => Ok(FrameFault::NonFinite),
        f if f == ualfd_status_t::UALFD_ERR_SENSOR_OUT_OF_RANGE as i32 => Ok(FrameFault::OutOfRange),
        f => Err(ualfd_error_t { found: f.into(), ..ualfd_error_t::of(ualfd_status_t::UALFD_ERR_INVALID_ARGUMENT) }),
    };
    // SAFETY: the caller's promises, passed on.
    unsafe {
        answer(out, detail, ualfd_qtelemetry_t::ZERO, |out| {
            let c = storage::ready_mut(ctrl)?;
            *out = ualfd_qtelemetry_t::of(&c.tick_input(QInput::Faulty(fault?)));
            Ok(())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_gate_constants_are_the_controllers() {
        assert_eq!(
            Gate::UALFD,
            Gate::Explained {
                ln_threshold: UALFD_DEFAULT_LN_THRESHOLD,
                min_front_gap_m: UALFD_DEFAULT_MIN_FRONT_GAP_M
            }
        );
    }

    #[test]
    fn the_telemetry_names_the_inference_error() {
        use ualfd_controller::{Command, InferenceError};
        let t = |e: Option<InferenceError>| Telemetry {
            mode: Mode::Safe,
            reason: if e.is_some() { Reason::InferenceError } else { Reason::Confident },
            variances: None,
            command: Command { v_m_s: 0.0, w_deg_s: 0.0 },
            inference_error: e.map(|e| e.kind()),
        };
        let status = |e: Option<InferenceError>| ualfd_telemetry_t::of(&t(e)).inference_status;
        use ualfd_status_t::*;
        assert_eq!(status(None), UALFD_OK as u8);
        let out = InferenceError::Evaluator(mdn_core::Error::NonFiniteOutput);
        assert_eq!(status(Some(out)), UALFD_ERR_NON_FINITE_OUTPUT as u8);
        let input = InferenceError::Evaluator(mdn_core::Error::NonFiniteInput { index: 3 });
        assert_eq!(status(Some(input)), UALFD_ERR_NON_FINITE_INPUT as u8);
        assert_eq!(status(Some(InferenceError::NoMember)), UALFD_ERR_EVALUATION_OTHER as u8);
    }

    #[test]
    fn reason_codes_are_the_controllers() {
        for code in 0u8..=13 {
            let r = [
                Reason::Confident,
                Reason::Uncertain,
                Reason::FrontGap,
                Reason::NonFiniteSensor,
                Reason::OutOfRangeSensor,
                Reason::InferenceError,
                Reason::NoNetwork,
                Reason::LostFrame,
                Reason::SafePolicy,
                Reason::Hold,
                Reason::StaleFrame,
                Reason::ImplausibleGap,
                Reason::ImplausibleLaneDev,
                Reason::CounterJump,
            ][usize::from(code)];
            assert_eq!(r as u8, code);
            assert_eq!(ualfd_reason_t::from(r) as u8, code);
        }
    }
}
