//! The expert driver the learned policies imitate: 90 km/h whenever it can,
//! a look-ahead planner over target lanes against constant-speed predictions
//! of the traffic, and — unlike the learned policies — it slows down behind a
//! car when no lane is free (the replayed traffic does not react to it).
//! When passing on the left and on the right are about equally good, it
//! flips a seeded coin, so the demonstrations are multimodal like human ones
//! (design.md).

use crate::firmware::{heading_controller, CRUISE_SPEED_M_S, TICK_S};
use crate::sim::episode::{box_distance, clear_start, vehicles};
use crate::sim::ngsim::Recording;
use crate::sim::world::{collides, lane_centre_m, lane_of, sense, Ego, Vehicle, GOAL_X_M, LANES};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Planning horizon [s].
pub const HORIZON_S: f32 = 4.0;
/// Look-ahead distance of the lane-following heading [m].
pub const LOOKAHEAD_M: f32 = 15.0;
/// Largest desired heading [deg].
pub const MAX_HEADING_DEG: f32 = 15.0;
/// Safety margin of the planner's conflict test [m].
pub const MARGIN_M: f32 = 1.0;
/// Two lanes whose progress over the horizon differs by less than this [m]
/// are "about equally good".
pub const TIE_M: f32 = 3.0;
/// Time gap the expert keeps to the car ahead when it has to follow [s].
pub const FOLLOW_GAP_S: f32 = 1.5;
/// Standstill gap [m].
pub const FOLLOW_MIN_M: f32 = 8.0;
/// Braking the expert plans with [m/s²].
pub const BRAKE_M_S2: f32 = 4.0;
/// Braking it uses when a car cuts in [m/s²].
pub const EMERGENCY_BRAKE_M_S2: f32 = 8.0;

/// The expert's state: its seeded coin, its committed target lane, its speed.
pub struct Expert {
    rng: StdRng,
    target: Option<u8>,
    speed_m_s: f32,
}

/// Desired heading [deg] towards the centre of `lane` from `ego`.
pub fn heading_to_lane(ego: &Ego, lane: u8) -> f32 {
    let dy = lane_centre_m(lane) - ego.y_m;
    libm::atan2f(-dy, LOOKAHEAD_M).to_degrees().clamp(-MAX_HEADING_DEG, MAX_HEADING_DEG)
}

fn yaw_rate(desired_deg: f32, heading_deg: f32) -> f32 {
    let r = desired_deg.to_radians();
    heading_controller([r.cos(), r.sin()], heading_deg)
}

/// The speed the expert allows itself behind a leader `gap_m` ahead moving
/// at `lead_m_s`: cruise, or what keeps [`FOLLOW_GAP_S`] and [`FOLLOW_MIN_M`].
fn follow_speed(gap_m: f32, lead_m_s: f32) -> f32 {
    let room = (gap_m - FOLLOW_MIN_M).max(0.0);
    // Keep the time gap, and never more than what 4 m/s² of braking can shed
    // before the standstill gap: v² = v_lead² + 2·b·room.
    let by_gap = lead_m_s + room / FOLLOW_GAP_S;
    let by_braking = (lead_m_s * lead_m_s + 2.0 * BRAKE_M_S2 * room).sqrt();
    by_gap.min(by_braking).clamp(0.0, CRUISE_SPEED_M_S)
}

/// Nearest car ahead of `ego` in any of `lanes`: (box distance, speed).
fn leader(ego: &Ego, cars: &[Vehicle], lanes: [u8; 2], t: f32) -> Option<(f32, f32)> {
    cars.iter()
        .filter(|c| lanes.iter().any(|&l| c.occupies(l)))
        .map(|c| Vehicle { front_m: c.front_m + c.speed_m_s * t, ..*c })
        .filter(|c| c.rear_m() > ego.x_m)
        .map(|c| (box_distance(ego, &c), c.speed_m_s))
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// Distance [m] the ego makes over the horizon steering for `lane` with the
/// following law against constant-speed predictions; `None` if it would come
/// within [`MARGIN_M`] of any car, or leave the road.
fn progress(ego: &Ego, speed_m_s: f32, cars: &[Vehicle], lane: u8) -> Option<f32> {
    let here = lane_of(ego.y_m)?;
    let mut e = *ego;
    let mut v = speed_m_s;
    let steps = (HORIZON_S / TICK_S).round() as u32;
    for s in 1..=steps {
        let t = s as f32 * TICK_S;
        let target = match lane_of(e.y_m) {
            Some(l) => [l, lane],
            None => [here, lane],
        };
        let limit = leader(&e, cars, target, t).map_or(CRUISE_SPEED_M_S, |(g, lv)| follow_speed(g, lv));
        // At most 4 m/s² of braking and 2 m/s² of acceleration.
        v = limit.clamp(v - BRAKE_M_S2 * TICK_S, v + 2.0 * TICK_S).max(0.0);
        e.step(v, yaw_rate(heading_to_lane(&e, lane), e.heading_deg), TICK_S);
        let too_close =
            cars.iter().any(|c| box_distance(&e, &Vehicle { front_m: c.front_m + c.speed_m_s * t, ..*c }) < MARGIN_M);
        if too_close || collides(&e, &[]) {
            return None;
        }
    }
    Some(e.x_m - ego.x_m)
}

impl Expert {
    /// A fresh expert with its own coin, at cruise speed.
    pub fn new(seed: u64) -> Expert {
        Expert { rng: StdRng::seed_from_u64(seed), target: None, speed_m_s: CRUISE_SPEED_M_S }
    }

    /// Speed [m/s] chosen by the last decision.
    pub fn speed_m_s(&self) -> f32 {
        self.speed_m_s
    }

    /// The desired heading [deg] for this tick (and the speed, see
    /// [`Self::speed_m_s`]): steer for the lane that makes the most progress
    /// over the horizon; keep a committed target unless another lane gains
    /// more than [`TIE_M`]; on a left/right tie flip the coin.
    pub fn decide(&mut self, ego: &Ego, cars: &[Vehicle]) -> f32 {
        let Some(lane) = lane_of(ego.y_m) else { return 0.0 };
        let keep = self.target.filter(|t| t.abs_diff(lane) <= 1).unwrap_or(lane);
        let options: Vec<(u8, f32)> = [lane.wrapping_sub(1), lane, lane + 1]
            .into_iter()
            .filter(|l| (1..=LANES).contains(l))
            .filter_map(|l| progress(ego, self.speed_m_s, cars, l).map(|p| (l, p)))
            .collect();
        let of = |l: u8| options.iter().find(|o| o.0 == l).map(|o| o.1);
        let best = options.iter().map(|o| o.1).fold(f32::NEG_INFINITY, f32::max);
        let target = match of(keep) {
            Some(p) if p + TIE_M >= best => keep,
            _ => {
                let good: Vec<u8> =
                    options.iter().filter(|o| o.1 + TIE_M >= best && o.0 != keep).map(|o| o.0).collect();
                match good.as_slice() {
                    [only] => *only,
                    [a, b] => {
                        if self.rng.random_bool(0.5) {
                            *a
                        } else {
                            *b
                        }
                    }
                    _ => keep,
                }
            }
        };
        self.target = Some(target);
        let limit = leader(ego, cars, [lane, target], 0.0).map_or(CRUISE_SPEED_M_S, |(g, v)| follow_speed(g, v));
        // Plans assume 4 m/s² of braking; a car cutting in may need up to 8.
        self.speed_m_s =
            limit.clamp(self.speed_m_s - EMERGENCY_BRAKE_M_S2 * TICK_S, self.speed_m_s + 2.0 * TICK_S).max(0.0);
        heading_to_lane(ego, target)
    }
}

/// One demonstration row: the 7 features and `(cos θ, sin θ)` of the desired heading.
pub type Demo = ([f32; 7], [f32; 2]);

/// One expert episode from `start_frame`; the rows if it reached the goal
/// without a collision within `max_s`, `None` otherwise.
pub fn demonstrate(rec: &Recording, start_frame: u32, seed: u64, max_s: f32) -> Option<Vec<Demo>> {
    let mut ego = Ego::at_start();
    let mut expert = Expert::new(seed);
    // Start no faster than the car ahead allows.
    let lane = lane_of(ego.y_m).unwrap_or(0);
    expert.speed_m_s = leader(&ego, &vehicles(rec, start_frame), [lane, lane], 0.0)
        .map_or(CRUISE_SPEED_M_S, |(g, v)| follow_speed(g, v));
    let mut rows = Vec::new();
    for t in 0..(max_s / TICK_S).round() as u32 {
        let cars = vehicles(rec, start_frame + t);
        let desired = expert.decide(&ego, &cars);
        let r = desired.to_radians();
        rows.push((sense(&ego, &cars).features(), [r.cos(), r.sin()]));
        ego.step(expert.speed_m_s(), yaw_rate(desired, ego.heading_deg), TICK_S);
        if collides(&ego, &vehicles(rec, start_frame + t + 1)) {
            return None;
        }
        if ego.x_m >= GOAL_X_M {
            return Some(rows);
        }
    }
    None
}

/// Statistics of a demonstration run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DemoStats {
    /// Episodes tried.
    pub episodes: usize,
    /// Episodes discarded for a collision or timeout.
    pub discarded: usize,
    /// Rows kept.
    pub rows: usize,
}

/// Demonstrations from `episodes` expert runs on `rec`, at seeded start
/// frames spread over the recording.
pub fn collect(rec: &Recording, episodes: usize, seed: u64) -> (Vec<Demo>, DemoStats) {
    let mut rng = StdRng::seed_from_u64(seed);
    let (first, last) = rec.frame_range().unwrap_or((0, 0));
    let latest = last.saturating_sub(400).max(first);
    let mut rows = Vec::new();
    let mut discarded = 0;
    for e in 0..episodes {
        let start = rng.random_range(first..=latest);
        match clear_start(rec, start).and_then(|s| demonstrate(rec, s, seed ^ e as u64, 35.0)) {
            Some(r) => rows.extend(r),
            None => discarded += 1,
        }
    }
    let n = rows.len();
    (rows, DemoStats { episodes, discarded, rows: n })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::traffic::{generate, TrafficConfig};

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
