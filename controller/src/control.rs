//! The two controllers: the heading controller after the learned policy, and
//! the paper's rule-based safe controller.

use super::car::{max_following_speed, reachable_speed, DECEL_COMFORT_M_S2, DECEL_MAX_M_S2, TICK_S, W_MAX_DEG_S};
use super::frame::{SensorFrame, SENSING_RANGE_M};

/// A drive command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Speed [m/s], ≥ 0.
    pub v_m_s: f32,
    /// Yaw rate [deg/s], counter-clockwise positive, `|w| ≤ W_MAX_DEG_S`.
    pub w_deg_s: f32,
}

/// Gap below which the safe controller reacts to the car ahead or behind \[m\];
/// also the gap its comfortable-braking cap keeps to the car ahead.
pub const SAFE_GAP_M: f32 = 3.0;
/// Gap its emergency-braking cap keeps to the car ahead \[m\].
pub const EMERGENCY_GAP_M: f32 = 1.0;

/// How far ahead the speed-aware family's rear floor looks at the car
/// behind \[s\] ([`rear_floor`]).
pub const REAR_HORIZON_S: f32 = 2.0;
/// Gap the rear floor keeps to the car behind over that horizon \[m\].
pub const REAR_GAP_M: f32 = SAFE_GAP_M;

/// Wraps an angle \[deg\] to `(−180, 180]`.
pub fn wrap_deg(a: f32) -> f32 {
    let r = a - 360.0 * libm::floorf((a + 180.0) / 360.0);
    // r ∈ [−180, 180); map −180 to +180.
    if r <= -180.0 {
        r + 360.0
    } else {
        r
    }
}

/// `w = clamp(2 · sign(θdiff) · θdiff², ±W_MAX)` [deg/s], where `θdiff` is
/// the desired heading `atan2(sin, cos)` minus the current heading deviation,
/// wrapped to `(−180, 180]` degrees.
pub fn heading_controller(cos_sin: [f32; 2], heading_dev_deg: f32) -> f32 {
    let [c, s] = cos_sin;
    let desired_deg = libm::atan2f(s, c).to_degrees();
    let diff = wrap_deg(desired_deg - heading_dev_deg);
    let w = 2.0 * diff * libm::fabsf(diff);
    if w.is_finite() {
        w.clamp(-W_MAX_DEG_S, W_MAX_DEG_S)
    } else {
        0.0
    }
}

/// The paper's safe controller with the car's limits (see the module docs
/// of [`super`]). `lane_speed_m_s` [m/s] stands in for the speed of a car
/// ahead that is not in range (the [`super::Controller`] keeps it as a
/// running estimate of the own lane's speed).
///
/// Speed, in order:
/// 1. the paper's rule: `vF_C − 5` if `dF_C < 3 m`, `vB_C + 3` if
///    `dB_C < 3 m`, else `(vF_C + vB_C)/2`;
/// 2. capped so that, if the car ahead braked at [`DECEL_COMFORT_M_S2`],
///    the car could brake as hard and stop [`SAFE_GAP_M`] behind it
///    ([`super::max_following_speed`]);
/// 3. braking no harder than comfortable towards that speed…
/// 4. …unless the emergency cap (both braking at [`DECEL_MAX_M_S2`],
///    stopping [`EMERGENCY_GAP_M`] short) needs more;
/// 5. what the car reaches in one tick ([`reachable_speed`]).
///
/// Steering: `w = −5·θ_dev + 50·d_dev` [deg/s], clamped to `±W_MAX_DEG_S`.
pub fn safe_controller(f: &SensorFrame, lane_speed_m_s: f32) -> Command {
    let front = f.front_m[1];
    let back = f.back_m[1];
    let ahead = f.speed_front_m_s.filter(|_| front < SENSING_RANGE_M);
    let v_front = ahead.unwrap_or(lane_speed_m_s);
    let v_back = f.speed_back_m_s.filter(|_| back < SENSING_RANGE_M).unwrap_or(v_front);
    let rule = if front < SAFE_GAP_M {
        v_front - 5.0
    } else if back < SAFE_GAP_M {
        v_back + 3.0
    } else {
        0.5 * (v_front + v_back)
    };
    let w = -5.0 * f.heading_dev_deg + 50.0 * f.lane_dev_m;
    Command { v_m_s: within_stopping_caps(f, rule), w_deg_s: w.clamp(-W_MAX_DEG_S, W_MAX_DEG_S) }
}

/// `wanted` [m/s] within the car's stopping envelope: steps 2–5 of
/// [`safe_controller`] (the comfortable cap behind the car ahead in range,
/// braking no harder than comfortable unless the emergency cap needs it,
/// what the car reaches in one tick). The safe controller's rule goes
/// through it, and so does the speed-aware family's learned speed.
pub fn within_stopping_caps(f: &SensorFrame, wanted: f32) -> f32 {
    let front = f.front_m[1];
    let ahead = f.speed_front_m_s.filter(|_| front < SENSING_RANGE_M);
    let cap = |gap_m: f32, decel: f32| ahead.map_or(f32::INFINITY, |v| max_following_speed(front - gap_m, v, decel));
    let v = wanted
        .min(cap(SAFE_GAP_M, DECEL_COMFORT_M_S2))
        .max(f.ego_speed_m_s - DECEL_COMFORT_M_S2 * TICK_S)
        .min(cap(EMERGENCY_GAP_M, DECEL_MAX_M_S2));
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
pub fn rear_floor(f: &SensorFrame) -> f32 {
    let back = f.back_m[1];
    f.speed_back_m_s
        .filter(|_| back < SENSING_RANGE_M)
        .map_or(0.0, |v_back| v_back - (back - REAR_GAP_M) / REAR_HORIZON_S)
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
