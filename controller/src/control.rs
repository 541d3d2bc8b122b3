//! The two controllers in either arithmetic ([`crate::scalar::Scalar`]):
//! the heading controller after the learned policy, and the paper's
//! rule-based safe controller, with the stopping envelope both plan with
//! and the gap the gates test.

use crate::frame::Frame;
pub use crate::params::{EMERGENCY_GAP_M, REAR_GAP_M, REAR_HORIZON_S, SAFE_GAP_M};
use crate::scalar::{computed_if, Scalar};

/// A drive command, in arithmetic `S`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Command<S = f32> {
    /// Speed [m/s], ≥ 0.
    pub v_m_s: S,
    /// Yaw rate [deg/s], counter-clockwise positive, `|w| ≤ W_MAX_DEG_S`.
    pub w_deg_s: S,
}

/// Wraps an angle \[deg\] to `(−180, 180]`.
pub fn wrap_deg(a: f32) -> f32 {
    f32::wrap_deg(a)
}

/// `target` [m/s] limited to what the car reaches in one tick from
/// `current` [m/s]: within `−DECEL_MAX_M_S2 … +ACCEL_MAX_M_S2`, never below 0
/// and never above [`crate::frame::MAX_SPEED_M_S`], the largest speed a
/// frame may report (without that bound, ticks that dead-reckon the last
/// frame through an outage could raise the command by one tick's
/// acceleration each).
pub fn reachable_speed<S: Scalar>(target: S, current: S) -> S {
    let c = S::TICK;
    let lo = S::max(S::sub(current, c.decel_step), S::ZERO);
    let hi = S::add(current, c.accel_step);
    // max/min rather than clamp: no panic even if `current` is not finite.
    S::max(S::min(S::max(target, lo), S::min(hi, c.max_speed)), S::ZERO)
}

/// The highest speed [m/s] at which the car, after one more tick at that
/// speed, can still stop `room_m` \[m\] short of where the car ahead, now at
/// `v_front_m_s` [m/s], would stop if both braked at `braking` (f32: the
/// rate in m/s²): the positive root of
/// `v·TICK_S + v²/(2·decel) = room + v_front²/(2·decel)` (0 when the
/// right-hand side is ≤ 0). Assuming the car ahead may brake as hard as we
/// can makes the cap hold behind a car that is slowing down.
pub fn max_following_speed<S: Scalar>(room_m: S, v_front_m_s: S, braking: S::Braking) -> S {
    let tick = S::TICK.tick;
    let reach = S::add(room_m, S::over_2_decel(S::mul(v_front_m_s, v_front_m_s), braking));
    // `!(reach <= 0)`: a NaN reach (f32) is computed, as it always was.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    let positive = !(reach <= S::ZERO);
    computed_if::<S, _>(positive, || {
        let root = S::sqrt(S::add(S::mul(tick, tick), S::twice_over_decel(reach, braking)));
        S::mul(S::decel(braking), S::sub(root, tick))
    })
    .unwrap_or(S::ZERO)
}

/// `w = clamp(2 · sign(θdiff) · θdiff², ±W_MAX)` [deg/s], where `θdiff` is
/// the desired heading `atan2(sin, cos)` minus the current heading deviation,
/// wrapped to `(−180, 180]` degrees (0 if not finite).
pub fn heading_controller<S: Scalar>(cos_sin: [S; 2], heading_dev_deg: S) -> S {
    let [c, s] = cos_sin;
    let diff = S::wrap_deg(S::angle_sub(S::atan2_deg(s, c), heading_dev_deg));
    let w = S::mul(S::scale(diff, 2), S::abs(diff));
    let w_max = S::TICK.w_max;
    S::clamp_finite(w, S::neg(w_max), w_max)
}

/// The paper's safe controller with the car's limits (see the module docs
/// of [`crate`]). `lane_speed_m_s` [m/s] stands in for the speed of a car
/// ahead that is not in range (the [`crate::Controller`] keeps it as a
/// running estimate of the own lane's speed).
///
/// Speed, in order:
/// 1. the paper's rule: `vF_C − 5` if `dF_C < 3 m`, `vB_C + 3` if
///    `dB_C < 3 m`, else `(vF_C + vB_C)/2`;
/// 2. capped so that, if the car ahead braked at `DECEL_COMFORT_M_S2`,
///    the car could brake as hard and stop [`SAFE_GAP_M`] behind it
///    ([`max_following_speed`]);
/// 3. braking no harder than comfortable towards that speed…
/// 4. …unless the emergency cap (both braking at `DECEL_MAX_M_S2`,
///    stopping [`EMERGENCY_GAP_M`] short) needs more;
/// 5. what the car reaches in one tick ([`reachable_speed`]).
///
/// Steering: `w = −5·θ_dev + 50·d_dev` [deg/s], clamped to `±W_MAX_DEG_S`.
pub fn safe_controller<S: Scalar>(f: &Frame<S>, lane_speed_m_s: S) -> Command<S> {
    let c = S::TICK;
    let v_front = f.car_ahead().unwrap_or(lane_speed_m_s);
    let v_back = f.car_behind().unwrap_or(v_front);
    let rule = if f.front_m[1] < c.safe_gap {
        S::sub(v_front, c.rule_slower)
    } else if f.back_m[1] < c.safe_gap {
        S::add(v_back, c.rule_faster)
    } else {
        S::midpoint(v_front, v_back)
    };
    let w = S::add(S::scale(f.heading_dev_deg, -5), S::scale(f.lane_dev_m, 50));
    Command { v_m_s: within_stopping_caps(f, rule), w_deg_s: S::clamp_finite(w, S::neg(c.w_max), c.w_max) }
}

/// `wanted` [m/s] within the car's stopping envelope: steps 2–5 of
/// [`safe_controller`] (the comfortable cap behind the car ahead in range,
/// braking no harder than comfortable unless the emergency cap needs it,
/// what the car reaches in one tick). The safe controller's rule goes
/// through it, and so does the speed-aware family's learned speed.
pub fn within_stopping_caps<S: Scalar>(f: &Frame<S>, wanted: S) -> S {
    let c = S::TICK;
    let front = f.front_m[1];
    let ahead = f.car_ahead();
    // Predictable arithmetic computes both caps with or without a car ahead.
    let cap = |gap: S, braking: S::Braking| {
        computed_if::<S, _>(ahead.is_some(), || {
            max_following_speed(S::sub(front, gap), ahead.unwrap_or(S::ZERO), braking)
        })
        .unwrap_or(S::UNBOUNDED)
    };
    let v = S::min(wanted, cap(c.safe_gap, c.decel_comfort));
    let v = S::max(v, S::sub(f.ego_speed_m_s, c.comfort_step));
    let v = S::min(v, cap(c.emergency_gap, c.decel_max));
    reachable_speed(v, f.ego_speed_m_s)
}

/// The speed-aware family's rear floor [m/s]: the lowest speed at which the
/// car behind in the own lane, were it to keep its measured speed, stays at
/// least [`REAR_GAP_M`] behind for the next [`REAR_HORIZON_S`]:
/// `vB_C − (dB_C − REAR_GAP_M) / REAR_HORIZON_S`. 0 without a car behind
/// in range. The learned acceleration is raised to it before the stopping
/// caps ([`within_stopping_caps`]), so the car ahead still wins: the rule is
/// the controller's, not learned, and plays the part of the paper's safe
/// rule `vB_C + 3` within 3 m, which looks at the car behind only once it
/// is that close.
pub fn rear_floor<S: Scalar>(f: &Frame<S>) -> S {
    let c = S::TICK;
    let behind = f.car_behind();
    computed_if::<S, _>(behind.is_some(), || {
        S::sub(behind.unwrap_or(S::ZERO), S::mul(S::sub(f.back_m[1], c.rear_gap), c.rear_inverse_horizon))
    })
    .unwrap_or(S::ZERO)
}

/// The gap ahead \[m\] that would be left if the car drove one more tick at
/// `v_next_m_s` and then braked at `DECEL_MAX_M_S2` to the speed of the
/// car ahead, which is assumed to keep its measured speed (the gap itself
/// when no car is in range). The gates test this rather than the gap now:
/// at 25 m/s behind a 10 m/s car one tick closes 1.5 m, UALfD's whole
/// margin, and braking to 10 m/s takes another 14 m. With unlimited braking
/// it is the gap one tick leaves.
pub fn stopping_gap<S: Scalar>(f: &Frame<S>, v_next_m_s: S) -> S {
    let c = S::TICK;
    let front = f.front_m[1];
    match f.car_ahead() {
        Some(v) => {
            let closing = S::max(S::sub(v_next_m_s, v), S::ZERO);
            S::sub(S::sub(front, S::mul(closing, c.tick)), S::over_2_decel(S::mul(closing, closing), c.decel_max))
        }
        None => front,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixed::q16::q16;
    use crate::frame::SensorFrame;
    use crate::params::{DECEL_COMFORT_M_S2, DECEL_MAX_M_S2, SENSING_RANGE_M, TICK_S, W_MAX_DEG_S};

    fn frame() -> SensorFrame {
        SensorFrame {
            front_m: [60.0, 20.0, 60.0],
            back_m: [60.0, 15.0, 60.0],
            lane_dev_m: 0.0,
            heading_dev_deg: 0.0,
            speed_front_m_s: Some(12.0),
            speed_back_m_s: Some(8.0),
            ego_speed_m_s: 10.0,
            counter: 0,
        }
    }

    /// The paper's rule alone: the car already at the target, far from the caps.
    fn rule_speed(f: &SensorFrame) -> f32 {
        let mut f = *f;
        for _ in 0..200 {
            f.ego_speed_m_s = safe_controller(&f, 10.0).v_m_s;
        }
        f.ego_speed_m_s
    }

    #[test]
    fn safe_controller_three_branches() {
        let mut f = frame();
        assert_eq!(safe_controller(&f, 10.0).v_m_s, 10.0, "between cars: mean of their speeds");
        f.front_m[1] = 2.0;
        // close ahead: vF_C − 5 = 7, and 7 m/s is below both caps (12 m/s ahead)
        assert!((rule_speed(&f) - 7.0).abs() < 1e-4, "{}", rule_speed(&f));
        f.front_m[1] = 20.0;
        f.back_m[1] = 2.5;
        assert!((rule_speed(&f) - 11.0).abs() < 1e-4, "close behind: vB_C + 3");
        f.front_m[1] = 1.0;
        assert!((rule_speed(&f) - 7.0).abs() < 1e-4, "ahead wins when both are close");
        f.speed_front_m_s = Some(3.0);
        assert_eq!(rule_speed(&f), 0.0, "never negative");
    }

    #[test]
    fn a_gap_of_exactly_the_safe_gap_is_not_close() {
        let mut f = frame();
        f.back_m[1] = SAFE_GAP_M;
        assert!((rule_speed(&f) - 10.0).abs() < 1e-4, "behind at the safe gap: the mean, {}", rule_speed(&f));
        let mut f = frame();
        f.front_m[1] = SAFE_GAP_M;
        assert!((rule_speed(&f) - 10.0).abs() < 1e-4, "ahead at the safe gap: the mean, {}", rule_speed(&f));
    }

    #[test]
    fn safe_controller_commands_only_reachable_speeds() {
        let mut f = frame();
        f.front_m[1] = 50.0;
        f.ego_speed_m_s = 25.0; // fast, the rule wants 10, the car ahead is far
        let v = safe_controller(&f, 10.0).v_m_s;
        assert!((v - (25.0 - DECEL_COMFORT_M_S2 * TICK_S)).abs() < 1e-5, "comfortable braking: {v}");
        f.ego_speed_m_s = 2.0; // slow, the rule wants 10
        assert!((safe_controller(&f, 10.0).v_m_s - 2.3).abs() < 1e-5, "+3 m/s² at most");
    }

    #[test]
    fn safe_controller_brakes_hard_only_when_the_emergency_cap_needs_it() {
        // 25 m/s, 8 m behind a car at 10 m/s: comfortable braking cannot make it.
        let f = SensorFrame {
            front_m: [60.0, 8.0, 60.0],
            back_m: [60.0; 3],
            speed_front_m_s: Some(10.0),
            speed_back_m_s: None,
            ego_speed_m_s: 25.0,
            ..frame()
        };
        let v = safe_controller(&f, 10.0).v_m_s;
        assert!((v - (25.0 - DECEL_MAX_M_S2 * TICK_S)).abs() < 1e-5, "emergency braking: {v}");
        // The cap keeps the car able to stop: simulate it against the car ahead.
        let (mut gap, mut ego) = (30.0f32, 25.0f32);
        for _ in 0..300 {
            let f = SensorFrame { front_m: [60.0, gap, 60.0], speed_front_m_s: Some(10.0), ego_speed_m_s: ego, ..f };
            ego = safe_controller(&f, 10.0).v_m_s;
            gap -= (ego - 10.0) * TICK_S;
            assert!(gap > EMERGENCY_GAP_M - 0.01, "gap {gap}");
        }
        assert!((ego - 10.0).abs() < 0.5, "follows at the car's speed: {ego}");
    }

    #[test]
    fn following_speed_root() {
        // v·0.1 + v²/16 = room + vF²/16, checked by substitution.
        for (room, vf) in [(0.5f32, 0.0f32), (3.0, 10.0), (14.0, 5.0), (40.0, 20.0)] {
            let v = max_following_speed(room, vf, 8.0);
            assert!((v * TICK_S + v * v / 16.0 - room - vf * vf / 16.0).abs() < 1e-3, "{room}, {vf}: {v}");
        }
        assert_eq!(max_following_speed(-1.0, 0.0, 8.0), 0.0);
        assert!(max_following_speed(-1.0, 10.0, 8.0) > 0.0, "a moving car ahead leaves room");
    }

    #[test]
    fn safe_controller_keeps_its_distance_behind_a_car_braking_to_a_stop() {
        // Following at 10 m/s, 12 m behind a car that brakes at 3 m/s² to a standstill.
        let (mut gap, mut ego, mut lead) = (12.0f32, 10.0f32, 10.0f32);
        let mut hardest = 0.0f32;
        for _ in 0..200 {
            let f = SensorFrame {
                front_m: [60.0, gap, 60.0],
                back_m: [60.0; 3],
                speed_front_m_s: Some(lead),
                speed_back_m_s: None,
                ego_speed_m_s: ego,
                ..frame()
            };
            let v = safe_controller(&f, 10.0).v_m_s;
            hardest = hardest.max((ego - v) / TICK_S);
            ego = v;
            lead = (lead - 0.3).max(0.0);
            gap += (lead - ego) * TICK_S;
            assert!(gap > EMERGENCY_GAP_M, "gap {gap}");
        }
        assert!(ego < 0.1 && gap >= 2.0, "stopped {gap} m behind");
        assert!(hardest <= DECEL_COMFORT_M_S2 + 1e-3, "no harder than comfortable: {hardest}");
    }

    #[test]
    fn the_rear_floor_keeps_a_closing_follower_behind() {
        let mut f = frame();
        f.speed_back_m_s = None;
        assert_eq!(rear_floor(&f), 0.0, "nobody behind");
        f.speed_back_m_s = Some(20.0);
        f.back_m[1] = SENSING_RANGE_M;
        assert_eq!(rear_floor(&f), 0.0, "out of range");
        f.back_m[1] = REAR_GAP_M;
        assert_eq!(rear_floor(&f), 20.0, "at the gap: the follower's speed");
        f.back_m[1] = REAR_GAP_M + 2.0 * REAR_HORIZON_S;
        assert!((rear_floor(&f) - 18.0).abs() < 1e-5, "2 m/s slower closes the gap in the horizon");
        // A follower at 20 m/s, 20 m behind the ego at 16 m/s with the road
        // clear ahead: raising the wanted speed to the floor, the car stays
        // clear of it (the follower does not brake).
        let (mut gap, mut ego) = (20.0f32, 16.0f32);
        for _ in 0..100 {
            let g = SensorFrame {
                front_m: [60.0; 3],
                back_m: [60.0, gap, 60.0],
                speed_front_m_s: None,
                speed_back_m_s: Some(20.0),
                ego_speed_m_s: ego,
                ..f
            };
            ego = within_stopping_caps(&g, ego.max(rear_floor(&g)));
            gap += (ego - 20.0) * TICK_S;
            assert!(gap > EMERGENCY_GAP_M, "gap {gap}");
        }
        assert!(ego > 19.0, "matches the follower's speed: {ego}");
    }

    #[test]
    fn heading_controller_law() {
        assert_eq!(heading_controller([1.0, 0.0], 0.0), 0.0);
        // desired 2° left of the road, car straight: w = 2·2² = 8 deg/s
        let a = 2.0f32.to_radians();
        assert!((heading_controller([a.cos(), a.sin()], 0.0) - 8.0).abs() < 1e-3);
        assert!((heading_controller([a.cos(), -a.sin()], 0.0) + 8.0).abs() < 1e-3);
        assert_eq!(heading_controller([a.cos(), a.sin()], 30.0), -W_MAX_DEG_S);
        assert_eq!(heading_controller([0.0, 0.0], 0.0), 0.0, "atan2(0, 0) = 0");
    }

    #[test]
    fn wrap_is_half_open() {
        assert_eq!(wrap_deg(180.0), 180.0);
        assert_eq!(wrap_deg(-180.0), 180.0);
        assert_eq!(wrap_deg(190.0), -170.0);
        assert_eq!(wrap_deg(-190.0), 170.0);
        assert_eq!(wrap_deg(720.0 + 10.0), 10.0);
    }

    /// Whether Q16.16 `a` is within `tol` of `b`.
    fn close(a: i32, b: f32, tol: f32) -> bool {
        (f64::from(a) / 65536.0 - f64::from(b)).abs() <= f64::from(tol)
    }

    #[test]
    fn each_step_matches_the_f32_controller() {
        let mut f = crate::frame::example_frame();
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
            let q = Frame::<i32>::from_frame(&f).unwrap();
            let (a, b) = (safe_controller(&q, q16(14.0)), safe_controller(&f, 14.0));
            assert!(close(a.v_m_s, b.v_m_s, 2e-3) && close(a.w_deg_s, b.w_deg_s, 1e-3), "{a:?} vs {b:?} for {f:?}");
            for v in [0.0, 10.0, 25.0] {
                assert!(close(stopping_gap(&q, q16(v)), stopping_gap(&f, v), 1e-3));
                assert!(close(within_stopping_caps(&q, q16(v)), within_stopping_caps(&f, v), 2e-3));
            }
        }
        for (back, speed_back) in
            [(60.0, Some(20.0)), (12.0, Some(20.0)), (2.0, Some(5.0)), (30.0, None), (0.5, Some(0.0))]
        {
            f.back_m[1] = back;
            f.speed_back_m_s = speed_back;
            let q = Frame::<i32>::from_frame(&f).unwrap();
            assert!(close(rear_floor(&q), rear_floor(&f), 1e-3), "{back} {speed_back:?}");
        }
        for (c, s, dev) in [(1.0, 0.0, 0.0), (0.9, 0.2, 3.0), (0.99, -0.05, -1.0), (-1.0, 0.01, 10.0), (0.0, 0.0, 0.0)]
        {
            let w = heading_controller([q16(c), q16(s)], q16(dev));
            assert!(close(w, heading_controller([c, s], dev), 2e-3), "{c} {s} {dev}");
        }
    }
}
