//! The expert driver the learned policies imitate. Like them it drives at a
//! fixed 90 km/h ([`CRUISE_SPEED_M_S`]) and only chooses a heading, so the
//! demonstrations cover the regime the policies drive in (paper Sec. VI: the
//! velocity is fixed and the policy maps features to a heading).
//!
//! It is a look-ahead planner over target lanes: for each of the
//! [`LANES`] lanes it rolls the ego forward at cruise speed, steering for
//! that lane, against constant-speed predictions of the traffic, and scores
//! the lane by the time until the ego would first come within [`MARGIN_M`]
//! of a car or leave the road (capped at [`HORIZON_S`]). It keeps its
//! committed lane while that lane is within [`TIE_S`] of the best, else it
//! moves to the nearest lane that is; when the nearest good lanes are one
//! left and one right (pass left or right), it flips a seeded coin, so the
//! demonstrations are multimodal like human ones. It never
//! brakes: an episode it cannot finish without a collision is discarded.

use crate::episode::limit_ticks;
use crate::ngsim::Recording;
use crate::start::{spread, valid_starts, Start};
use crate::world::{box_distance, vehicles_without};
use crate::world::{collides, lane_centre_m, lane_of, sense, Ego, Vehicle, GOAL_X_M, LANES};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use ualfd_controller::{heading_controller, CRUISE_SPEED_M_S, TICK_S};

/// Planning horizon \[s\].
pub const HORIZON_S: f32 = 5.0;
/// Look-ahead distance of the lane-following heading \[m\].
pub const LOOKAHEAD_M: f32 = 15.0;
/// Largest desired heading \[deg\].
pub const MAX_HEADING_DEG: f32 = 15.0;
/// Safety margin of the planner's conflict test \[m\].
pub const MARGIN_M: f32 = 1.0;
/// Two lanes whose times to conflict differ by less than this are "about
/// equally good" \[s\].
pub const TIE_S: f32 = 0.3;

/// The expert's state: its seeded coin and its committed target lane.
pub struct Expert {
    rng: StdRng,
    target: Option<u8>,
}

/// Desired heading \[deg\] towards the centre of `lane` from `ego`.
pub fn heading_to_lane(ego: &Ego, lane: u8) -> f32 {
    let dy = lane_centre_m(lane) - ego.y_m;
    libm::atan2f(-dy, LOOKAHEAD_M).to_degrees().clamp(-MAX_HEADING_DEG, MAX_HEADING_DEG)
}

fn yaw_rate(desired_deg: f32, heading_deg: f32) -> f32 {
    let r = desired_deg.to_radians();
    heading_controller([r.cos(), r.sin()], heading_deg)
}

/// Time \[s\] until the ego, driving at cruise speed and steering for `lane`,
/// first comes within [`MARGIN_M`] of a constant-speed prediction of a car
/// or leaves the road; [`HORIZON_S`] if neither happens within the horizon.
pub fn time_to_conflict(ego: &Ego, cars: &[Vehicle], lane: u8) -> f32 {
    let mut e = *ego;
    let steps = (HORIZON_S / TICK_S).round() as u32;
    for s in 1..=steps {
        let t = s as f32 * TICK_S;
        e.step(CRUISE_SPEED_M_S, yaw_rate(heading_to_lane(&e, lane), e.heading_deg), TICK_S);
        let too_close =
            cars.iter().any(|c| box_distance(&e, &Vehicle { front_m: c.front_m + c.speed_m_s * t, ..*c }) < MARGIN_M);
        if too_close || collides(&e, &[]) {
            return t - TICK_S;
        }
    }
    HORIZON_S
}

impl Expert {
    /// A fresh expert with its own coin.
    pub fn new(seed: u64) -> Expert {
        Expert { rng: StdRng::seed_from_u64(seed), target: None }
    }

    /// The desired heading \[deg\] for this tick (see the module docs).
    pub fn decide(&mut self, ego: &Ego, cars: &[Vehicle]) -> f32 {
        let Some(lane) = lane_of(ego.y_m) else { return 0.0 };
        let keep = self.target.unwrap_or(lane);
        let ttc: Vec<(u8, f32)> = (1..=LANES).map(|l| (l, time_to_conflict(ego, cars, l))).collect();
        let best = ttc.iter().map(|o| o.1).fold(f32::NEG_INFINITY, f32::max);
        let good = |l: u8| ttc.iter().any(|o| o.0 == l && o.1 + TIE_S >= best);
        let target = if good(keep) {
            keep
        } else {
            let nearest = ttc.iter().filter(|o| good(o.0)).map(|o| o.0.abs_diff(lane)).min().unwrap_or(0);
            let (left, right) = (lane.checked_sub(nearest), lane + nearest);
            match (left.filter(|&l| l >= 1 && good(l)), (right <= LANES && good(right)).then_some(right)) {
                (Some(a), Some(b)) if a != b => {
                    if self.rng.random_bool(0.5) {
                        a
                    } else {
                        b
                    }
                }
                (Some(a), _) => a,
                (None, Some(b)) => b,
                (None, None) => lane,
            }
        };
        self.target = Some(target);
        heading_to_lane(ego, target)
    }
}

/// One demonstration row: the 7 features and `(cos θ, sin θ)` of the desired heading.
pub type Demo = ([f32; 7], [f32; 2]);

/// One expert episode from `start` (its vehicle replaced by the ego); the
/// rows if it reached the goal without a collision within `max_s`, `None`
/// otherwise. The car accelerates from the replaced vehicle's speed to the
/// cruise speed within its limits ([`Ego::step`]).
pub fn demonstrate(rec: &Recording, start: &Start, seed: u64, max_s: f32) -> Option<Vec<Demo>> {
    let mut ego = start.ego;
    let mut expert = Expert::new(seed);
    let mut rows = Vec::new();
    let at = |t: u32| vehicles_without(rec, start.frame + t, Some(start.vehicle));
    for t in 0..limit_ticks(max_s) {
        let cars = at(t);
        let desired = expert.decide(&ego, &cars);
        let r = desired.to_radians();
        rows.push((sense(&ego, &cars).features(), [r.cos(), r.sin()]));
        ego.step(CRUISE_SPEED_M_S, yaw_rate(desired, ego.heading_deg), TICK_S);
        if collides(&ego, &at(t + 1)) {
            return None;
        }
        if ego.x_m >= GOAL_X_M {
            return Some(rows);
        }
    }
    None
}

/// Statistics of a demonstration run.
#[derive(Clone, Debug, PartialEq)]
pub struct DemoStats {
    /// Episodes tried.
    pub episodes: usize,
    /// Episodes discarded for a collision or timeout.
    pub discarded: usize,
    /// Rows kept.
    pub rows: usize,
    /// Rows kept per recording, in row order (filled when several
    /// recordings are gathered, e.g. by the studies' `pipeline::gather`).
    pub recording_rows: Vec<usize>,
}

impl DemoStats {
    /// The recording of every row, in row order: the groups that the
    /// validation split keeps apart ([`mdn_train::train::validation_split`]).
    pub fn groups(&self) -> Vec<u64> {
        self.recording_rows.iter().enumerate().flat_map(|(i, &n)| std::iter::repeat_n(i as u64, n)).collect()
    }
}

/// Longest expert episode \[s\].
pub const DEMO_LIMIT_S: f32 = 35.0;

/// Demonstrations from up to `episodes` expert runs on `rec`, from valid
/// starts by vehicle replacement spread over the recording
/// ([`crate::start`]); a recording with fewer valid starts gives fewer
/// episodes.
pub fn collect(rec: &Recording, episodes: usize, seed: u64) -> (Vec<Demo>, DemoStats) {
    collect_with(rec, episodes, seed, DEMO_LIMIT_S, demonstrate)
}

/// Up to `episodes` runs of `demonstrate` (an expert episode of at most
/// `limit_s` seconds: its rows, or `None` when it is discarded) from valid
/// starts spread over `rec`; episode `e` gets the seed `seed ^ e`. Every
/// expert's demonstrations are collected this way.
pub fn collect_with<R>(
    rec: &Recording,
    episodes: usize,
    seed: u64,
    limit_s: f32,
    demonstrate: impl Fn(&Recording, &Start, u64, f32) -> Option<Vec<R>>,
) -> (Vec<R>, DemoStats) {
    let (valid, _) = valid_starts(rec, limit_ticks(limit_s), episodes);
    let starts = spread(&valid, episodes);
    let mut rows = Vec::new();
    let mut discarded = 0;
    for (e, start) in starts.iter().enumerate() {
        match demonstrate(rec, start, seed ^ e as u64, limit_s) {
            Some(r) => rows.extend(r),
            None => discarded += 1,
        }
    }
    let n = rows.len();
    (rows, DemoStats { episodes: starts.len(), discarded, rows: n, recording_rows: vec![n] })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::traffic::{generate, TrafficConfig};

    #[test]
    fn the_expert_gets_through_passes_and_is_multimodal() {
        let rec = generate(&TrafficConfig { frames: 2000, ..TrafficConfig::default() });
        let (rows, stats) = collect(&rec, 30, 5);
        assert!(stats.discarded * 3 < stats.episodes, "{stats:?}");
        let turning_left = rows.iter().filter(|(_, cs)| cs[1] > 0.05).count();
        let turning_right = rows.iter().filter(|(_, cs)| cs[1] < -0.05).count();
        assert!(
            turning_left > 20 && turning_right > 20,
            "lane changes both ways: {turning_left} left, {turning_right} right"
        );
    }

    #[test]
    fn a_slow_car_ahead_with_both_sides_open_is_passed_either_way() {
        let ego = Ego::at_start();
        let slow =
            Vehicle { id: 1, front_m: ego.x_m + 45.0, y_m: ego.y_m, length_m: 4.5, width_m: 1.8, speed_m_s: 10.0 };
        let mut seen = [0usize; 2];
        for seed in 0..40 {
            let mut expert = Expert::new(seed);
            let heading = expert.decide(&ego, &[slow]);
            assert!(heading.abs() > 1.0, "seed {seed}: it must change lanes, heading {heading}");
            seen[usize::from(heading < 0.0)] += 1;
        }
        assert!(seen[0] >= 10 && seen[1] >= 10, "left {} / right {} of 40", seen[0], seen[1]);
        // With the right lane taken beside it, only left remains.
        let beside = Vehicle { id: 2, front_m: ego.x_m + 2.0, y_m: lane_centre_m(4), ..slow };
        for seed in 0..10 {
            assert!(Expert::new(seed).decide(&ego, &[slow, beside]) > 1.0);
        }
    }
}
