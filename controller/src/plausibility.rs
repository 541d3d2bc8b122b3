//! Plausibility across frames, the usual automotive signal check: a frame
//! whose values passed [`Frame::validate`] is compared with the
//! previous fresh frame (the last one with a new alive counter), and flagged
//! when the change between them is impossible for the cars it describes.
//!
//! * **Counter jump**: the alive counter advanced by more than the ticks
//!   elapsed since that frame (lost and stale ticks count as elapsed).
//! * **Gap jump**: the own lane's gap ahead or behind changed by more than
//!   the measured relative speed explains, within [`GAP_TOLERANCE_M`] plus
//!   what the largest braking and acceleration of both cars add in the
//!   elapsed time. Checked only while a car is in range in both frames, and
//!   not in the tick the ego crosses into another lane (its own lane's cars
//!   change then).
//! * **Lane-deviation jump**: the lateral deviation changed by more than the
//!   ego's speed and heading explain (`Δd = −v·sin θ·Δt`), within
//!   [`LANE_DEV_TOLERANCE_M`] per tick; a change by one lane width is a lane
//!   crossing, not a jump.
//!
//! A real discontinuity (a car cutting in or leaving the lane) is flagged
//! once: the next frame is compared with the flagged one and, if it
//! confirms it, accepted (the check believes a jump 100 ms late). Noise that
//! jumps every frame is flagged every frame.
//!
//! A constant bias is invisible here: every frame is consistent with the
//! previous one. Finding it needs a second, independent reading of the same
//! quantity (see `docs/reliability.md`).

use crate::frame::Frame;
pub use crate::params::{GAP_TOLERANCE_M, LANE_DEV_TOLERANCE_M, LANE_WIDTH_M};
use crate::scalar::Scalar;

/// What made a frame implausible.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Implausible {
    /// The alive counter skipped frames that cannot have been sent.
    CounterJump,
    /// A gap in the own lane changed faster than the cars can move.
    GapJump,
    /// The lateral deviation changed faster than the ego can move.
    LaneDevJump,
}

/// The previous fresh frame and the ticks since it, in arithmetic `S`.
#[derive(Clone, Copy, Debug)]
pub struct Plausibility<S = f32> {
    previous: Option<Frame<S>>,
    /// Ticks since `previous` arrived (1 in the tick after it).
    elapsed: u8,
}

impl<S> Default for Plausibility<S> {
    fn default() -> Self {
        Plausibility { previous: None, elapsed: 0 }
    }
}

impl<S: Scalar> Plausibility<S> {
    /// Nothing seen yet: the first fresh frame is plausible.
    pub const fn new() -> Self {
        Plausibility { previous: None, elapsed: 0 }
    }

    /// The counter of the previous fresh frame, if any.
    pub fn previous_counter(&self) -> Option<u8> {
        self.previous.map(|p| p.counter)
    }

    /// A tick without a fresh frame (lost, invalid or stale).
    pub fn no_fresh_frame(&mut self) {
        self.elapsed = self.elapsed.saturating_add(1);
    }

    /// Checks fresh frame `f` (valid, with a new counter) against the
    /// previous fresh frame, then makes `f` the previous one.
    ///
    /// # Errors
    /// The first [`Implausible`] change found: counter, then the lateral
    /// deviation, then gaps.
    pub fn check(&mut self, f: &Frame<S>) -> Result<(), Implausible> {
        let elapsed = self.elapsed.saturating_add(1);
        let verdict = match &self.previous {
            None => Ok(()),
            Some(p) => compare(p, f, elapsed),
        };
        self.previous = Some(*f);
        self.elapsed = 0;
        verdict
    }
}

/// Whether `f`, `ticks` ticks after `p`, is plausible.
fn compare<S: Scalar>(p: &Frame<S>, f: &Frame<S>, ticks: u8) -> Result<(), Implausible> {
    if f.counter.wrapping_sub(p.counter) > ticks {
        return Err(Implausible::CounterJump);
    }
    let c = S::TICK;
    let dt = S::times(c.tick, ticks);
    let v = S::midpoint(p.ego_speed_m_s, f.ego_speed_m_s);
    let heading = S::midpoint(p.heading_dev_deg, f.heading_dev_deg);
    let moved = S::neg(S::mul(S::mul(v, S::sin_deg(heading)), dt));
    let off = S::sub(S::sub(f.lane_dev_m, p.lane_dev_m), moved);
    let tolerance = S::times(c.lane_dev_tolerance, ticks);
    let crossed = S::abs(S::sub(off, c.lane_width)) <= tolerance || S::abs(S::add(off, c.lane_width)) <= tolerance;
    if S::abs(off) > tolerance && !crossed {
        return Err(Implausible::LaneDevJump);
    }
    if crossed {
        return Ok(());
    }
    // Both cars braking or accelerating as hard as a car can, for `dt`.
    let slack = S::add(c.gap_tolerance, S::mul(S::mul(c.half_accel_span, dt), dt));
    let gap_ok = |gap_then: S, gap_now: S, other: Option<S>, closing_sign: i8| {
        if gap_then >= c.sensing_range || gap_now >= c.sensing_range {
            return true;
        }
        // The gap grows at (v_other − v_ego) ahead and (v_ego − v_other) behind.
        let rate = other.map_or(S::ZERO, |o| S::scale(S::sub(o, p.ego_speed_m_s), closing_sign));
        let unknown = if other.is_some() { S::ZERO } else { S::mul(c.max_speed, dt) };
        S::abs(S::sub(S::sub(gap_now, gap_then), S::mul(rate, dt))) <= S::add(slack, unknown)
    };
    let ahead = gap_ok(p.front_m[1], f.front_m[1], p.speed_front_m_s, 1);
    let behind = gap_ok(p.back_m[1], f.back_m[1], p.speed_back_m_s, -1);
    if ahead && behind {
        Ok(())
    } else {
        Err(Implausible::GapJump)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::{example_frame, SensorFrame};
    use crate::params::{SENSING_RANGE_M, TICK_S};

    /// `example_frame` one tick later, moved as its speeds say.
    fn next(f: &SensorFrame) -> SensorFrame {
        let mut n = *f;
        n.counter = f.counter.wrapping_add(1);
        n.front_m[1] += (f.speed_front_m_s.unwrap_or(0.0) - f.ego_speed_m_s) * TICK_S;
        n.back_m[1] -= (f.speed_back_m_s.unwrap_or(0.0) - f.ego_speed_m_s) * TICK_S;
        n
    }

    #[test]
    fn frames_that_move_as_their_speeds_say_are_plausible() {
        let mut p = Plausibility::new();
        let mut f = example_frame();
        for _ in 0..300 {
            assert_eq!(p.check(&f), Ok(()), "{f:?}");
            f = next(&f);
        }
    }

    #[test]
    fn a_gap_jump_is_flagged_once_then_believed() {
        let mut p = Plausibility::new();
        let f = example_frame();
        p.check(&f).unwrap();
        let mut cut_in = next(&f);
        cut_in.front_m[1] = 8.0;
        assert_eq!(p.check(&cut_in), Err(Implausible::GapJump));
        assert_eq!(p.check(&next(&cut_in)), Ok(()), "the next frame confirms the cut-in");
        let mut behind = next(&next(&cut_in));
        behind.back_m[1] += 1.5 + GAP_TOLERANCE_M;
        assert_eq!(p.check(&behind), Err(Implausible::GapJump));
    }

    #[test]
    fn the_gap_tolerance_is_tight_but_not_tighter() {
        let f = example_frame();
        for (extra, ok) in [(0.9 * GAP_TOLERANCE_M, true), (GAP_TOLERANCE_M + 0.1, false)] {
            let mut p = Plausibility::new();
            p.check(&f).unwrap();
            let mut g = next(&f);
            g.front_m[1] += extra;
            assert_eq!(p.check(&g).is_ok(), ok, "{extra} m more than the speeds explain");
        }
    }

    #[test]
    fn a_car_entering_or_leaving_the_range_is_no_jump() {
        let mut p = Plausibility::new();
        let f = example_frame();
        p.check(&f).unwrap();
        let mut gone = next(&f);
        gone.front_m[1] = SENSING_RANGE_M;
        gone.speed_front_m_s = None;
        assert_eq!(p.check(&gone), Ok(()));
    }

    #[test]
    fn a_lane_deviation_jump_is_flagged_but_a_lane_crossing_is_not() {
        let mut p = Plausibility::new();
        let mut f = SensorFrame { lane_dev_m: 1.8, ..example_frame() };
        p.check(&f).unwrap();
        f = next(&f);
        f.lane_dev_m = 1.8 - LANE_WIDTH_M + 0.05;
        f.front_m[1] = 12.0; // the new lane's car ahead
        assert_eq!(p.check(&f), Ok(()), "crossed into the next lane");
        let mut g = next(&f);
        g.lane_dev_m += 0.5;
        assert_eq!(p.check(&g), Err(Implausible::LaneDevJump));
    }

    #[test]
    fn a_lane_deviation_change_of_exactly_the_tolerance_is_plausible() {
        // Straight ahead, so the heading explains no lateral motion: the
        // change is the tolerance itself, which is allowed; a hair more is not.
        for (change, ok) in [(LANE_DEV_TOLERANCE_M, true), (LANE_DEV_TOLERANCE_M + 0.01, false)] {
            let mut p = Plausibility::new();
            let f = SensorFrame { lane_dev_m: 0.0, heading_dev_deg: 0.0, ..example_frame() };
            p.check(&f).unwrap();
            let g = SensorFrame { lane_dev_m: change, ..next(&f) };
            assert_eq!(p.check(&g).is_ok(), ok, "a change of {change} m in one tick");
        }
    }

    #[test]
    fn the_lane_deviation_follows_the_heading() {
        // 20 m/s turned 3° left: 0.105 m to the left (negative) in one tick.
        let mut p = Plausibility::new();
        let f = SensorFrame { heading_dev_deg: 3.0, ego_speed_m_s: 20.0, ..example_frame() };
        p.check(&f).unwrap();
        let mut g = next(&f);
        g.lane_dev_m -= 20.0 * 3.0f32.to_radians().sin() * TICK_S;
        assert_eq!(p.check(&g), Ok(()));
        let mut h = next(&g);
        h.lane_dev_m += 0.105; // right instead of left: 0.21 m off
        assert_eq!(p.check(&h), Err(Implausible::LaneDevJump));
    }

    #[test]
    fn the_counter_may_skip_lost_ticks_but_not_more() {
        let mut p = Plausibility::new();
        let f = SensorFrame { counter: 254, ..example_frame() };
        p.check(&f).unwrap();
        p.no_fresh_frame();
        p.no_fresh_frame();
        let g = SensorFrame { counter: 1, ..f }; // 254 → 1: three ticks, wrapping
        assert_eq!(p.check(&g), Ok(()));
        let h = SensorFrame { counter: 3, ..g };
        assert_eq!(p.check(&h), Err(Implausible::CounterJump));
    }

    #[test]
    fn agrees_with_the_f32_check_away_from_its_thresholds() {
        // A drive of consistent frames with jumps of every kind mixed in.
        let (mut a, mut b) = (Plausibility::new(), Plausibility::<i32>::new());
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
            let q = Frame::<i32>::from_frame(&n).unwrap();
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
