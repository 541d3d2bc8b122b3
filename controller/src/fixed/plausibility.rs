//! The plausibility check of consecutive frames in Q16.16: the integer twin
//! of [`crate::plausibility`] (whose docs state the rules and tolerances).

use super::control::TICK;
use super::frame::{QSensorFrame, SENSING_RANGE_Q16};
use super::q16::{mul, q16, sin_deg};
use crate::car::{ACCEL_MAX_M_S2, DECEL_MAX_M_S2};
use crate::frame::MAX_SPEED_M_S;
use crate::plausibility::{
    CheckedFrame, Implausible, Plausibility, GAP_TOLERANCE_M, LANE_DEV_TOLERANCE_M, LANE_WIDTH_M,
};

const LANE_WIDTH: i32 = q16(LANE_WIDTH_M);
const LANE_DEV_TOLERANCE: i32 = q16(LANE_DEV_TOLERANCE_M);
const GAP_TOLERANCE: i32 = q16(GAP_TOLERANCE_M);
/// `½·(a_max + d_max)` [m/s²].
const HALF_ACCEL_SPAN: i32 = q16(0.5 * (ACCEL_MAX_M_S2 + DECEL_MAX_M_S2));
const MAX_SPEED: i32 = q16(MAX_SPEED_M_S);

/// [`crate::Plausibility`] on integer frames.
pub type QPlausibility = Plausibility<QSensorFrame>;

impl CheckedFrame for QSensorFrame {
    fn counter(&self) -> u8 {
        self.counter
    }
    fn follows(previous: &Self, next: &Self, ticks: u8) -> Result<(), Implausible> {
        compare(previous, next, ticks)
    }
}

fn compare(p: &QSensorFrame, f: &QSensorFrame, ticks: u8) -> Result<(), Implausible> {
    if f.counter.wrapping_sub(p.counter) > ticks {
        return Err(Implausible::CounterJump);
    }
    let n = i32::from(ticks);
    let dt = TICK.saturating_mul(n);
    // Means of two validated values (|·| ≤ 90): no overflow.
    let v = p.ego_speed.wrapping_add(f.ego_speed) >> 1;
    let heading = p.heading_dev.wrapping_add(f.heading_dev) >> 1;
    let moved = mul(mul(v, sin_deg(heading)), dt).saturating_neg();
    let off = f.lane_dev.saturating_sub(p.lane_dev).saturating_sub(moved);
    let tolerance = LANE_DEV_TOLERANCE.saturating_mul(n);
    let crossed = off.saturating_sub(LANE_WIDTH).saturating_abs() <= tolerance
        || off.saturating_add(LANE_WIDTH).saturating_abs() <= tolerance;
    if off.saturating_abs() > tolerance && !crossed {
        return Err(Implausible::LaneDevJump);
    }
    if crossed {
        return Ok(());
    }
    let slack = GAP_TOLERANCE.saturating_add(mul(mul(HALF_ACCEL_SPAN, dt), dt));
    let gap_ok = |gap_then: i32, gap_now: i32, other: Option<i32>, closing_sign: i32| {
        if gap_then >= SENSING_RANGE_Q16 || gap_now >= SENSING_RANGE_Q16 {
            return true;
        }
        let rate = other.map_or(0, |o| o.saturating_sub(p.ego_speed).saturating_mul(closing_sign));
        let unknown = if other.is_some() { 0 } else { mul(MAX_SPEED, dt) };
        gap_now.saturating_sub(gap_then).saturating_sub(mul(rate, dt)).saturating_abs() <= slack.saturating_add(unknown)
    };
    let ahead = gap_ok(p.front[1], f.front[1], p.speed_front, 1);
    let behind = gap_ok(p.back[1], f.back[1], p.speed_back, -1);
    if ahead && behind {
        Ok(())
    } else {
        Err(Implausible::GapJump)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::example_frame;

    #[test]
    fn agrees_with_the_f32_check_away_from_its_thresholds() {
        // A drive of consistent frames with jumps of every kind mixed in.
        let (mut a, mut b) = (Plausibility::new(), QPlausibility::new());
        let mut f = example_frame();
        let mut rng = mdn_test_rng(7);
        let mut disagreements = 0;
        for i in 0..3000u32 {
            let mut n = f;
            n.counter = f.counter.wrapping_add(1 + u8::from(i % 97 == 0));
            n.front_m[1] = (f.front_m[1] + (f.speed_front_m_s.unwrap_or(0.0) - f.ego_speed_m_s) * 0.1).clamp(0.5, 59.0);
            n.back_m[1] = (f.back_m[1] - (f.speed_back_m_s.unwrap_or(0.0) - f.ego_speed_m_s) * 0.1).clamp(0.5, 59.0);
            n.heading_dev_deg = (f.heading_dev_deg + (rng() - 0.5) * 4.0).clamp(-20.0, 20.0);
            n.lane_dev_m = (f.lane_dev_m + (rng() - 0.5) * 0.2).clamp(-1.5, 1.5);
            match i % 13 {
                3 => n.front_m[1] = (n.front_m[1] + 6.0 * (rng() - 0.5)).clamp(0.5, 59.0),
                7 => n.lane_dev_m += 3.0 * (rng() - 0.5),
                _ => {}
            }
            let q = QSensorFrame::from_frame(&n).unwrap();
            if a.check(&n).is_ok() != b.check(&q).is_ok() {
                disagreements += 1;
            }
            f = n;
        }
        assert!(disagreements <= 3, "{disagreements} of 3000 verdicts differ");
    }

    /// Uniform in [0, 1) from the workspace's test generator, for the
    /// test's random walk.
    fn mdn_test_rng(seed: u64) -> impl FnMut() -> f32 {
        let mut rng = mdn_core::__test_rng::SplitMix64(seed);
        move || rng.unit()
    }
}
