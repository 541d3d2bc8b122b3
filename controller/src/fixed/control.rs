//! The heading and safe controllers, the stopping envelope and the gate's
//! stopping gap in Q16.16: the integer twins of [`crate::control`],
//! [`crate::reachable_speed`], [`crate::max_following_speed`] and
//! [`crate::controller::stopping_gap`], step for step (the f32 functions'
//! docs state the rules).

use super::frame::{QSensorFrame, SENSING_RANGE_Q16};
use super::q16::{atan2_deg, mul, q16, sqrt, wrap_deg};
use crate::car::{ACCEL_MAX_M_S2, DECEL_COMFORT_M_S2, DECEL_MAX_M_S2, TICK_S, W_MAX_DEG_S};
use crate::control::{EMERGENCY_GAP_M, REAR_GAP_M, REAR_HORIZON_S, SAFE_GAP_M};
use crate::frame::MAX_SPEED_M_S;

/// A drive command in Q16.16.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QCommand {
    /// Speed [m/s], ≥ 0.
    pub v: i32,
    /// Yaw rate [deg/s], counter-clockwise positive, `|w| ≤ W_MAX_DEG_S`.
    pub w: i32,
}

pub(crate) const TICK: i32 = q16(TICK_S);
const W_MAX: i32 = q16(W_MAX_DEG_S);
const MAX_SPEED: i32 = q16(MAX_SPEED_M_S);
const ACCEL_STEP: i32 = q16(ACCEL_MAX_M_S2 * TICK_S);
const DECEL_STEP: i32 = q16(DECEL_MAX_M_S2 * TICK_S);
const COMFORT_STEP: i32 = q16(DECEL_COMFORT_M_S2 * TICK_S);
/// A braking rate [m/s²] with the two quotients the stopping envelope needs,
/// as multipliers: `1 / (2·decel)` [s²/m] and `2 / decel` [s²/m]. With them
/// the tick divides by no variable (a 64-bit division is a routine of
/// operand-dependent length on Cortex-M).
#[derive(Clone, Copy, Debug)]
pub struct Braking {
    decel: i32,
    half_inverse: i32,
    two_over: i32,
}

impl Braking {
    /// `decel_m_s2` > 0 [m/s²], converted at compile time.
    pub const fn new(decel_m_s2: f32) -> Braking {
        Braking { decel: q16(decel_m_s2), half_inverse: q16(0.5 / decel_m_s2), two_over: q16(2.0 / decel_m_s2) }
    }
}

const DECEL_MAX: Braking = Braking::new(DECEL_MAX_M_S2);
const DECEL_COMFORT: Braking = Braking::new(DECEL_COMFORT_M_S2);
const SAFE_GAP: i32 = q16(SAFE_GAP_M);
const EMERGENCY_GAP: i32 = q16(EMERGENCY_GAP_M);
/// The safe rule's speed steps [m/s]: `vF_C − 5`, `vB_C + 3`.
const RULE_SLOWER: i32 = q16(5.0);
const RULE_FASTER: i32 = q16(3.0);

/// [`crate::reachable_speed`]: `target` within what the car reaches from
/// `current` in one tick, and within `0..=MAX_SPEED_M_S`.
pub fn reachable_speed(target: i32, current: i32) -> i32 {
    let lo = current.saturating_sub(DECEL_STEP).max(0);
    let hi = current.saturating_add(ACCEL_STEP);
    target.max(lo).min(hi.min(MAX_SPEED)).max(0)
}

/// [`crate::max_following_speed`]:
/// `decel · (√(TICK² + 2·reach/decel) − TICK)`, `reach = room + v_front²/(2·decel)`.
///
/// The root is taken whatever `reach` is, and the result selected after,
/// so that the instruction count does not depend on the gap.
pub fn max_following_speed(room: i32, v_front: i32, braking: Braking) -> i32 {
    let reach = room.saturating_add(mul(mul(v_front, v_front), braking.half_inverse));
    let root = sqrt(mul(TICK, TICK).saturating_add(mul(reach, braking.two_over)));
    // black_box: computed on both sides of the select (else the compiler
    // would move the root into the branch that uses it).
    let v = core::hint::black_box(mul(braking.decel, root.saturating_sub(TICK)));
    if reach > 0 {
        v
    } else {
        0
    }
}

/// [`crate::control::within_stopping_caps`].
pub fn within_stopping_caps(f: &QSensorFrame, wanted: i32) -> i32 {
    let front = f.front[1];
    let ahead = f.speed_front.filter(|_| front < SENSING_RANGE_Q16);
    // Both caps are computed with or without a car ahead (then selected), so
    // that the tick's instruction count does not depend on one being there.
    let cap = |gap: i32, braking: Braking| {
        let v = core::hint::black_box(max_following_speed(front.saturating_sub(gap), ahead.unwrap_or(0), braking));
        if ahead.is_some() {
            v
        } else {
            i32::MAX
        }
    };
    let v = wanted
        .min(cap(SAFE_GAP, DECEL_COMFORT))
        .max(f.ego_speed.saturating_sub(COMFORT_STEP))
        .min(cap(EMERGENCY_GAP, DECEL_MAX));
    reachable_speed(v, f.ego_speed)
}

const REAR_GAP: i32 = q16(REAR_GAP_M);
const REAR_INVERSE_HORIZON: i32 = q16(1.0 / REAR_HORIZON_S);

/// [`crate::control::rear_floor`]: `vB_C − (dB_C − REAR_GAP_M) / REAR_HORIZON_S`,
/// 0 without a car behind in range. Computed either way and selected after,
/// like the stopping caps.
pub fn rear_floor(f: &QSensorFrame) -> i32 {
    let back = f.back[1];
    let behind = f.speed_back.filter(|_| back < SENSING_RANGE_Q16);
    let floor = core::hint::black_box(
        behind.unwrap_or(0).saturating_sub(mul(back.saturating_sub(REAR_GAP), REAR_INVERSE_HORIZON)),
    );
    if behind.is_some() {
        floor
    } else {
        0
    }
}

/// [`crate::safe_controller`]: the paper's rule within the stopping
/// envelope; `w = −5·θ_dev + 50·d_dev`, clamped.
pub fn safe_controller(f: &QSensorFrame, lane_speed: i32) -> QCommand {
    let front = f.front[1];
    let back = f.back[1];
    let ahead = f.speed_front.filter(|_| front < SENSING_RANGE_Q16);
    let v_front = ahead.unwrap_or(lane_speed);
    let v_back = f.speed_back.filter(|_| back < SENSING_RANGE_Q16).unwrap_or(v_front);
    let rule = if front < SAFE_GAP {
        v_front.saturating_sub(RULE_SLOWER)
    } else if back < SAFE_GAP {
        v_back.saturating_add(RULE_FASTER)
    } else {
        // (a + b) / 2 without overflow: both are ≤ 60 m/s after validation,
        // but the lane-speed estimate need not be.
        (i64::from(v_front).wrapping_add(i64::from(v_back)) >> 1) as i32
    };
    let w = f.heading_dev.saturating_mul(-5).saturating_add(f.lane_dev.saturating_mul(50));
    QCommand { v: within_stopping_caps(f, rule), w: w.clamp(-W_MAX, W_MAX) }
}

/// [`crate::heading_controller`]: `w = clamp(2 · θdiff · |θdiff|, ±W_MAX)`,
/// `θdiff = wrap(atan2(sin, cos) − θ_dev)` \[deg\]. `cos_sin` is the MAP
/// component's mean, Q16.16.
pub fn heading_controller(cos_sin: [i32; 2], heading_dev: i32) -> i32 {
    let [c, s] = cos_sin;
    let diff = wrap_deg(atan2_deg(s, c).wrapping_sub(heading_dev));
    mul(diff.saturating_mul(2), diff.saturating_abs()).clamp(-W_MAX, W_MAX)
}

/// [`crate::controller::stopping_gap`]: the gap ahead \[m\] left after one
/// more tick at `v_next` and braking at [`DECEL_MAX_M_S2`] to the speed of
/// the car ahead.
pub fn stopping_gap(f: &QSensorFrame, v_next: i32) -> i32 {
    let front = f.front[1];
    match f.speed_front {
        Some(v) if front < SENSING_RANGE_Q16 => {
            let closing = v_next.saturating_sub(v).max(0);
            front.saturating_sub(mul(closing, TICK)).saturating_sub(mul(mul(closing, closing), DECEL_MAX.half_inverse))
        }
        _ => front,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixed::q16::ONE;
    use crate::frame::example_frame;

    fn close(a: i32, b: f32, tol: f32) -> bool {
        (f64::from(a) / f64::from(ONE) - f64::from(b)).abs() <= f64::from(tol)
    }

    #[test]
    fn each_step_matches_the_f32_controller() {
        let mut f = example_frame();
        for (front, speed_front, ego, lane_dev, heading) in [
            (30.0, Some(10.0), 11.0, 0.1, 0.0),
            (2.0, Some(12.0), 25.0, -0.5, 4.0),
            (60.0, None, 0.0, 1.2, -30.0),
            (8.0, Some(0.0), 20.0, 0.0, 89.0),
        ] {
            f.front_m[1] = front;
            f.speed_front_m_s = speed_front;
            f.ego_speed_m_s = ego;
            f.lane_dev_m = lane_dev;
            f.heading_dev_deg = heading;
            let q = QSensorFrame::from_frame(&f).unwrap();
            let (a, b) = (safe_controller(&q, q16(14.0)), crate::safe_controller(&f, 14.0));
            assert!(close(a.v, b.v_m_s, 2e-3) && close(a.w, b.w_deg_s, 1e-3), "{a:?} vs {b:?} for {f:?}");
            for v in [0.0, 10.0, 25.0] {
                assert!(close(stopping_gap(&q, q16(v)), crate::controller::stopping_gap(&f, v), 1e-3));
                assert!(close(within_stopping_caps(&q, q16(v)), crate::control::within_stopping_caps(&f, v), 2e-3));
            }
        }
        for (back, speed_back) in
            [(60.0, Some(20.0)), (12.0, Some(20.0)), (2.0, Some(5.0)), (30.0, None), (0.5, Some(0.0))]
        {
            f.back_m[1] = back;
            f.speed_back_m_s = speed_back;
            let q = QSensorFrame::from_frame(&f).unwrap();
            assert!(close(rear_floor(&q), crate::control::rear_floor(&f), 1e-3), "{back} {speed_back:?}");
        }
        for (c, s, dev) in [(1.0, 0.0, 0.0), (0.9, 0.2, 3.0), (0.99, -0.05, -1.0), (-1.0, 0.01, 10.0), (0.0, 0.0, 0.0)]
        {
            let w = heading_controller([q16(c), q16(s)], q16(dev));
            assert!(close(w, crate::heading_controller([c, s], dev), 2e-3), "{c} {s} {dev}");
        }
    }
}
