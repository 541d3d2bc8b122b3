//! The arithmetic the controller is written in: one [`Scalar`] trait with the
//! few operations a tick needs, implemented for `f32` (the FPU build) and
//! for `i32` read as Q16.16 (value · 2^16, for ECUs without an FPU). The
//! tick, the plausibility check, the safe and heading controllers and the
//! frame checks are written once over it ([`crate::Controller`]).
//!
//! Units do not change with the arithmetic: a Q16.16 gap is in metres, a
//! Q16.16 speed in m/s, an angle in degrees. Variances are `f32` in the
//! f32 instance and Q32 (`u64`, units² · 2^32) in the integer one, as the
//! two networks give them.
//!
//! Each instance keeps the operations it always had, so both recorded
//! replays stay bit for bit: f32 uses IEEE-754 operations and libm; Q16.16
//! rounds to nearest and saturates ([`crate::fixed::q16`] states each
//! operation's error), divides by no variable (the braking rates'
//! quotients are constants, [`QBraking`]) and computes both sides of its
//! few selections ([`Scalar::PREDICTABLE`]), so its instruction count does
//! not depend on the data.
//!
//! ```
//! use ualfd_controller::fixed::QSensorFrame;
//! use ualfd_controller::frame::example_frame;
//! use ualfd_controller::{safe_controller, Scalar};
//! // The same safe controller on the f32 frame and on its Q16.16 conversion.
//! let f = example_frame();
//! let q = QSensorFrame::from_frame(&f).unwrap();
//! let a = safe_controller(&f, 11.0);
//! let b = safe_controller(&q, <i32 as Scalar>::from_f32(11.0));
//! assert!((f64::from(b.v_m_s) / 65536.0 - f64::from(a.v_m_s)).abs() < 1e-3);
//! assert!((f64::from(b.w_deg_s) / 65536.0 - f64::from(a.w_deg_s)).abs() < 1e-3);
//! ```

use crate::fixed::q16::{self, q16};
use crate::params::{
    ACCEL_MAX_M_S2, CRUISE_SPEED_M_S, DECEL_COMFORT_M_S2, DECEL_MAX_M_S2, EMERGENCY_GAP_M, GAP_TOLERANCE_M,
    LANE_DEV_TOLERANCE_M, LANE_SPEED_TAU_S, LANE_WIDTH_M, MAX_HEADING_DEV_DEG, MAX_LANE_DEV_M, MAX_SPEED_M_S,
    REAR_GAP_M, REAR_HORIZON_S, SAFE_GAP_M, SENSING_RANGE_M, TICK_S, W_MAX_DEG_S,
};

/// A number the controller computes with: `f32`, or `i32` as Q16.16.
///
/// Every operation is total (no panic, no NaN from finite inputs in Q16.16;
/// IEEE semantics in f32). The f32 instance's sums, products and quotients
/// are the IEEE ones in the order the generic code writes them, so its
/// results are those of the f32 controller written out by hand.
pub trait Scalar: Copy + PartialOrd + core::fmt::Debug {
    /// A variance as the network gives it: `f32`, or Q32 `u64`.
    type Variance: Copy + PartialEq + core::fmt::Debug;
    /// A variance threshold in the gate's form: `ln V` in f32 (the gate
    /// takes a log per tick), `V` in Q32 for the integer tick (converted
    /// once, no log per tick).
    type Threshold: Copy + PartialEq + core::fmt::Debug;
    /// A braking rate in the form the stopping envelope needs
    /// ([`Scalar::over_2_decel`], [`Scalar::twice_over_decel`]).
    type Braking: Copy + core::fmt::Debug;
    /// Whether the tick computes both sides of its selections and both
    /// commands every tick (a predictable instruction count: the integer
    /// tick); the f32 tick computes only what it sends.
    const PREDICTABLE: bool;
    /// 0.
    const ZERO: Self;
    /// Larger than any speed: the stopping cap without a car ahead.
    const UNBOUNDED: Self;
    /// The tick's constants in this arithmetic.
    const TICK: Constants<Self>;

    /// `x` in this arithmetic (Q16.16: rounded to nearest, saturated). Used
    /// at construction only, never in a tick.
    fn from_f32(x: f32) -> Self;
    /// `a + b`.
    fn add(a: Self, b: Self) -> Self;
    /// `a − b`.
    fn sub(a: Self, b: Self) -> Self;
    /// `a · b`.
    fn mul(a: Self, b: Self) -> Self;
    /// `k · a` for a small integer `k`.
    fn scale(a: Self, k: i8) -> Self;
    /// `n · a` for a tick count `n`.
    fn times(a: Self, n: u8) -> Self;
    /// `−a`.
    fn neg(a: Self) -> Self;
    /// `|a|`.
    fn abs(a: Self) -> Self;
    /// The smaller of the two (f32: the non-NaN one).
    fn min(a: Self, b: Self) -> Self;
    /// The larger of the two (f32: the non-NaN one).
    fn max(a: Self, b: Self) -> Self;
    /// `(a + b) / 2`, without overflow in Q16.16.
    fn midpoint(a: Self, b: Self) -> Self;
    /// `√a` (Q16.16: 0 for a < 0).
    fn sqrt(a: Self) -> Self;
    /// `sin(a)` of `a` in degrees.
    fn sin_deg(a: Self) -> Self;
    /// `atan2(y, x)` in degrees.
    fn atan2_deg(y: Self, x: Self) -> Self;
    /// `a` wrapped to `(−180, 180]` degrees.
    fn wrap_deg(a: Self) -> Self;
    /// `b − a` for two angles in degrees, before wrapping (Q16.16 wraps
    /// around the `i32` range; [`Scalar::wrap_deg`] takes any angle).
    fn angle_sub(b: Self, a: Self) -> Self;
    /// `a` within `lo..=hi`; a non-finite `a` (f32 only) reads 0.
    fn clamp_finite(a: Self, lo: Self, hi: Self) -> Self;
    /// Whether `a` is finite (always, in Q16.16).
    fn is_finite(a: Self) -> bool;
    /// `x / (2 · decel)` \[s²/m · x\].
    fn over_2_decel(x: Self, braking: Self::Braking) -> Self;
    /// `2 · x / decel`.
    fn twice_over_decel(x: Self, braking: Self::Braking) -> Self;
    /// The braking rate itself [m/s²].
    fn decel(braking: Self::Braking) -> Self;
    /// The gate's form of the threshold `ln V > ln_threshold`.
    fn threshold(ln_threshold: f32) -> Self::Threshold;
    /// Whether `variance` is above the threshold.
    fn exceeds(variance: Self::Variance, threshold: Self::Threshold) -> bool;
}

/// `f()`, computed only if `needed` — or always, then dropped if not needed,
/// when the arithmetic is [`Scalar::PREDICTABLE`] (`black_box` keeps the
/// compiler from moving it back into the branch).
#[inline(always)]
pub(crate) fn computed_if<S: Scalar, T>(needed: bool, f: impl FnOnce() -> T) -> Option<T> {
    if S::PREDICTABLE {
        let v = core::hint::black_box(f());
        needed.then_some(v)
    } else if needed {
        Some(f())
    } else {
        None
    }
}

/// The tick's constants in one arithmetic: each the f32 constant (or the
/// f32 expression its name states) converted once, at compile time.
#[derive(Clone, Copy, Debug)]
pub struct Constants<S: Scalar> {
    /// [`TICK_S`].
    pub tick: S,
    /// [`W_MAX_DEG_S`].
    pub w_max: S,
    /// [`CRUISE_SPEED_M_S`].
    pub cruise: S,
    /// [`MAX_SPEED_M_S`].
    pub max_speed: S,
    /// [`SENSING_RANGE_M`].
    pub sensing_range: S,
    /// [`MAX_LANE_DEV_M`].
    pub max_lane_dev: S,
    /// [`MAX_HEADING_DEV_DEG`].
    pub max_heading_dev: S,
    /// `ACCEL_MAX_M_S2 · TICK_S`: one tick's largest speed gain.
    pub accel_step: S,
    /// `DECEL_MAX_M_S2 · TICK_S`.
    pub decel_step: S,
    /// `DECEL_COMFORT_M_S2 · TICK_S`.
    pub comfort_step: S,
    /// [`DECEL_MAX_M_S2`] as a braking rate.
    pub decel_max: S::Braking,
    /// [`DECEL_COMFORT_M_S2`] as a braking rate.
    pub decel_comfort: S::Braking,
    /// [`SAFE_GAP_M`].
    pub safe_gap: S,
    /// [`EMERGENCY_GAP_M`].
    pub emergency_gap: S,
    /// The safe rule's 5 m/s below the car ahead.
    pub rule_slower: S,
    /// The safe rule's 3 m/s above the car behind.
    pub rule_faster: S,
    /// [`REAR_GAP_M`].
    pub rear_gap: S,
    /// `1 / REAR_HORIZON_S` (exact in f32: the horizon is 2 s).
    pub rear_inverse_horizon: S,
    /// `TICK_S / LANE_SPEED_TAU_S`: the lane-speed filter's gain per tick.
    pub lane_speed_gain: S,
    /// [`LANE_WIDTH_M`].
    pub lane_width: S,
    /// [`LANE_DEV_TOLERANCE_M`].
    pub lane_dev_tolerance: S,
    /// [`GAP_TOLERANCE_M`].
    pub gap_tolerance: S,
    /// `½ · (ACCEL_MAX_M_S2 + DECEL_MAX_M_S2)`.
    pub half_accel_span: S,
}

/// The constants in one arithmetic, from a `const fn` conversion of an f32
/// and one of a braking rate.
macro_rules! constants {
    ($value:path, $braking:path) => {
        Constants {
            tick: $value(TICK_S),
            w_max: $value(W_MAX_DEG_S),
            cruise: $value(CRUISE_SPEED_M_S),
            max_speed: $value(MAX_SPEED_M_S),
            sensing_range: $value(SENSING_RANGE_M),
            max_lane_dev: $value(MAX_LANE_DEV_M),
            max_heading_dev: $value(MAX_HEADING_DEV_DEG),
            accel_step: $value(ACCEL_MAX_M_S2 * TICK_S),
            decel_step: $value(DECEL_MAX_M_S2 * TICK_S),
            comfort_step: $value(DECEL_COMFORT_M_S2 * TICK_S),
            decel_max: $braking(DECEL_MAX_M_S2),
            decel_comfort: $braking(DECEL_COMFORT_M_S2),
            safe_gap: $value(SAFE_GAP_M),
            emergency_gap: $value(EMERGENCY_GAP_M),
            rule_slower: $value(5.0),
            rule_faster: $value(3.0),
            rear_gap: $value(REAR_GAP_M),
            rear_inverse_horizon: $value(1.0 / REAR_HORIZON_S),
            lane_speed_gain: $value(TICK_S / LANE_SPEED_TAU_S),
            lane_width: $value(LANE_WIDTH_M),
            lane_dev_tolerance: $value(LANE_DEV_TOLERANCE_M),
            gap_tolerance: $value(GAP_TOLERANCE_M),
            half_accel_span: $value(0.5 * (ACCEL_MAX_M_S2 + DECEL_MAX_M_S2)),
        }
    };
}

/// The f32 constant as it is.
const fn same(x: f32) -> f32 {
    x
}

impl Scalar for f32 {
    type Variance = f32;
    type Threshold = f32;
    /// The rate [m/s²] itself.
    type Braking = f32;
    const PREDICTABLE: bool = false;
    const ZERO: f32 = 0.0;
    const UNBOUNDED: f32 = f32::INFINITY;
    const TICK: Constants<f32> = constants!(same, same);

    fn from_f32(x: f32) -> f32 {
        x
    }
    #[inline(always)]
    fn add(a: f32, b: f32) -> f32 {
        a + b
    }
    #[inline(always)]
    fn sub(a: f32, b: f32) -> f32 {
        a - b
    }
    #[inline(always)]
    fn mul(a: f32, b: f32) -> f32 {
        a * b
    }
    #[inline(always)]
    fn scale(a: f32, k: i8) -> f32 {
        f32::from(k) * a
    }
    #[inline(always)]
    fn times(a: f32, n: u8) -> f32 {
        f32::from(n) * a
    }
    #[inline(always)]
    fn neg(a: f32) -> f32 {
        -a
    }
    #[inline(always)]
    fn abs(a: f32) -> f32 {
        libm::fabsf(a)
    }
    #[inline(always)]
    fn min(a: f32, b: f32) -> f32 {
        a.min(b)
    }
    #[inline(always)]
    fn max(a: f32, b: f32) -> f32 {
        a.max(b)
    }
    #[inline(always)]
    fn midpoint(a: f32, b: f32) -> f32 {
        0.5 * (a + b)
    }
    fn sqrt(a: f32) -> f32 {
        libm::sqrtf(a)
    }
    fn sin_deg(a: f32) -> f32 {
        libm::sinf(a.to_radians())
    }
    fn atan2_deg(y: f32, x: f32) -> f32 {
        libm::atan2f(y, x).to_degrees()
    }
    fn wrap_deg(a: f32) -> f32 {
        let r = a - 360.0 * libm::floorf((a + 180.0) / 360.0);
        // r ∈ [−180, 180); map −180 to +180.
        if r <= -180.0 {
            r + 360.0
        } else {
            r
        }
    }
    #[inline(always)]
    fn angle_sub(b: f32, a: f32) -> f32 {
        b - a
    }
    #[inline(always)]
    fn clamp_finite(a: f32, lo: f32, hi: f32) -> f32 {
        if a.is_finite() {
            a.clamp(lo, hi)
        } else {
            0.0
        }
    }
    #[inline(always)]
    fn is_finite(a: f32) -> bool {
        a.is_finite()
    }
    #[inline(always)]
    fn over_2_decel(x: f32, decel: f32) -> f32 {
        x / (2.0 * decel)
    }
    #[inline(always)]
    fn twice_over_decel(x: f32, decel: f32) -> f32 {
        2.0 * x / decel
    }
    #[inline(always)]
    fn decel(decel: f32) -> f32 {
        decel
    }
    fn threshold(ln_threshold: f32) -> f32 {
        ln_threshold
    }
    fn exceeds(variance: f32, ln_threshold: f32) -> bool {
        libm::logf(variance) > ln_threshold
    }
}

/// A braking rate in Q16.16 with the two quotients the stopping envelope
/// needs, as multipliers: `1 / (2·decel)` and `2 / decel` [s²/m]. With them
/// the integer tick divides by no variable (a 64-bit division is a routine
/// of operand-dependent length on Cortex-M).
#[derive(Clone, Copy, Debug)]
pub struct QBraking {
    decel: i32,
    half_inverse: i32,
    two_over: i32,
}

impl QBraking {
    /// `decel_m_s2` > 0 [m/s²], converted at compile time.
    pub const fn new(decel_m_s2: f32) -> QBraking {
        QBraking { decel: q16(decel_m_s2), half_inverse: q16(0.5 / decel_m_s2), two_over: q16(2.0 / decel_m_s2) }
    }
}

/// Q32 (`u64`) of `e^ln_threshold`, saturated; NaN reads 0.
fn threshold_q32(ln_threshold: f32) -> u64 {
    // f64 `as u64` saturates.
    (libm::exp(f64::from(ln_threshold)) * 4_294_967_296.0) as u64
}

/// Q16.16: `i32` scaled by 2^16, rounded to nearest and saturated
/// ([`crate::fixed::q16`]).
impl Scalar for i32 {
    type Variance = u64;
    type Threshold = u64;
    type Braking = QBraking;
    const PREDICTABLE: bool = true;
    const ZERO: i32 = 0;
    const UNBOUNDED: i32 = i32::MAX;
    const TICK: Constants<i32> = constants!(q16, QBraking::new);

    fn from_f32(x: f32) -> i32 {
        q16(x)
    }
    #[inline(always)]
    fn add(a: i32, b: i32) -> i32 {
        a.saturating_add(b)
    }
    #[inline(always)]
    fn sub(a: i32, b: i32) -> i32 {
        a.saturating_sub(b)
    }
    #[inline(always)]
    fn mul(a: i32, b: i32) -> i32 {
        q16::mul(a, b)
    }
    #[inline(always)]
    fn scale(a: i32, k: i8) -> i32 {
        a.saturating_mul(i32::from(k))
    }
    #[inline(always)]
    fn times(a: i32, n: u8) -> i32 {
        a.saturating_mul(i32::from(n))
    }
    #[inline(always)]
    fn neg(a: i32) -> i32 {
        a.saturating_neg()
    }
    #[inline(always)]
    fn abs(a: i32) -> i32 {
        a.saturating_abs()
    }
    #[inline(always)]
    fn min(a: i32, b: i32) -> i32 {
        Ord::min(a, b)
    }
    #[inline(always)]
    fn max(a: i32, b: i32) -> i32 {
        Ord::max(a, b)
    }
    #[inline(always)]
    fn midpoint(a: i32, b: i32) -> i32 {
        // In 64 bits: the lane-speed estimate need not be a validated value.
        (i64::from(a).wrapping_add(i64::from(b)) >> 1) as i32
    }
    fn sqrt(a: i32) -> i32 {
        q16::sqrt(a)
    }
    fn sin_deg(a: i32) -> i32 {
        q16::sin_deg(a)
    }
    fn atan2_deg(y: i32, x: i32) -> i32 {
        q16::atan2_deg(y, x)
    }
    fn wrap_deg(a: i32) -> i32 {
        q16::wrap_deg(a)
    }
    #[inline(always)]
    fn angle_sub(b: i32, a: i32) -> i32 {
        b.wrapping_sub(a)
    }
    #[inline(always)]
    fn clamp_finite(a: i32, lo: i32, hi: i32) -> i32 {
        a.clamp(lo, hi)
    }
    #[inline(always)]
    fn is_finite(_: i32) -> bool {
        true
    }
    #[inline(always)]
    fn over_2_decel(x: i32, braking: QBraking) -> i32 {
        q16::mul(x, braking.half_inverse)
    }
    #[inline(always)]
    fn twice_over_decel(x: i32, braking: QBraking) -> i32 {
        q16::mul(x, braking.two_over)
    }
    #[inline(always)]
    fn decel(braking: QBraking) -> i32 {
        braking.decel
    }
    fn threshold(ln_threshold: f32) -> u64 {
        threshold_q32(ln_threshold)
    }
    #[inline(always)]
    fn exceeds(variance: u64, threshold: u64) -> bool {
        variance > threshold
    }
}

#[cfg(test)]
mod tests {
    /// `e^0` is 1.0 in Q32, exactly; NaN reads 0 and a huge one saturates.
    #[test]
    fn the_integer_threshold_is_e_to_the_ln_threshold_in_q32() {
        assert_eq!(super::threshold_q32(0.0), 1 << 32);
        assert_eq!(super::threshold_q32(f32::NAN), 0);
        assert_eq!(super::threshold_q32(1e6), u64::MAX);
    }

    /// A variance exactly at the threshold does not exceed it, in both forms.
    #[test]
    fn a_variance_at_the_threshold_does_not_exceed_it() {
        use super::Scalar;
        let v = 2.0f32;
        let ln = libm::logf(v);
        assert!(!<f32 as Scalar>::exceeds(v, <f32 as Scalar>::threshold(ln)));
        assert!(<f32 as Scalar>::exceeds(v, <f32 as Scalar>::threshold(ln - 1e-6)));
        let t = <i32 as Scalar>::threshold(0.0);
        assert!(!<i32 as Scalar>::exceeds(t, t) && <i32 as Scalar>::exceeds(t + 1, t));
    }
}
