//! The two controllers: the heading controller after the learned policy, and
//! the paper's rule-based safe controller.

use super::frame::SensorFrame;
use super::{SENSING_RANGE_M, W_MAX_DEG_S};

/// A drive command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Speed [m/s], ≥ 0.
    pub v_m_s: f32,
    /// Yaw rate [deg/s], counter-clockwise positive, `|w| ≤ W_MAX_DEG_S`.
    pub w_deg_s: f32,
}

/// Gap below which the safe controller reacts to the car ahead or behind [m].
pub const SAFE_GAP_M: f32 = 3.0;
/// Assumed speed of a car that is not in range, for the safe controller
/// [m/s]: the typical congested US-101 morning speed.
pub const UNSEEN_CAR_SPEED_M_S: f32 = 10.0;

/// Wraps an angle [deg] to `(−180, 180]`.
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

/// The paper's safe controller (see the module docs of [`super`]).
pub fn safe_controller(f: &SensorFrame) -> Command {
    let front = f.front_m[1];
    let back = f.back_m[1];
    let v_front = f.speed_front_m_s.filter(|_| front < SENSING_RANGE_M).unwrap_or(UNSEEN_CAR_SPEED_M_S);
    let v_back = f.speed_back_m_s.filter(|_| back < SENSING_RANGE_M).unwrap_or(v_front);
    let v = if front < SAFE_GAP_M {
        v_front - 5.0
    } else if back < SAFE_GAP_M {
        v_back + 3.0
    } else {
        0.5 * (v_front + v_back)
    };
    let w = -5.0 * f.heading_dev_deg + 50.0 * f.lane_dev_m;
    Command { v_m_s: v.max(0.0), w_deg_s: w.clamp(-W_MAX_DEG_S, W_MAX_DEG_S) }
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
            counter: 0,
        }
    }

    #[test]
    fn safe_controller_three_branches() {
        let mut f = frame();
        assert_eq!(safe_controller(&f).v_m_s, 10.0, "between cars: mean of their speeds");
        f.front_m[1] = 2.0;
        assert_eq!(safe_controller(&f).v_m_s, 7.0, "close ahead: vF_C − 5");
        f.front_m[1] = 20.0;
        f.back_m[1] = 2.5;
        assert_eq!(safe_controller(&f).v_m_s, 11.0, "close behind: vB_C + 3");
        f.front_m[1] = 1.0;
        assert_eq!(safe_controller(&f).v_m_s, 7.0, "ahead wins when both are close");
        f.speed_front_m_s = Some(3.0);
        assert_eq!(safe_controller(&f).v_m_s, 0.0, "never negative");
    }

    #[test]
    fn safe_controller_steers_back_to_the_centre() {
        let mut f = frame();
        f.lane_dev_m = 0.2; // right of centre → turn left (w > 0)
        assert_eq!(safe_controller(&f).w_deg_s, 10.0);
        f.lane_dev_m = 0.0;
        f.heading_dev_deg = 2.0; // turned left → turn right
        assert_eq!(safe_controller(&f).w_deg_s, -10.0);
        f.heading_dev_deg = -40.0;
        assert_eq!(safe_controller(&f).w_deg_s, W_MAX_DEG_S, "clamped");
    }

    #[test]
    fn safe_controller_without_cars_in_range() {
        let mut f = frame();
        f.front_m[1] = SENSING_RANGE_M;
        f.back_m[1] = SENSING_RANGE_M;
        f.speed_front_m_s = None;
        f.speed_back_m_s = None;
        assert_eq!(safe_controller(&f).v_m_s, UNSEEN_CAR_SPEED_M_S);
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
