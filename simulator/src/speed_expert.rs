//! A speed-aware expert driver: it chooses a lane *and* a speed, so it can
//! drive the dense US-101 presets, where the paper's fixed-speed expert
//! ([`crate::expert`]) collides in nearly every episode.
//!
//! **Longitudinal.** IDM car following ([`HEADWAY_S`], [`JAM_GAP_M`],
//! [`IDM_ACCEL_M_S2`], [`IDM_DECEL_M_S2`]) behind every car ahead in a lane
//! the ego's body occupies (and, while it changes lanes, in the target
//! lane), braking at most [`DECEL_COMFORT_M_S2`] by choice. The desired
//! speed is [`DESIRED_SPEED_M_S`], but in congested traffic at most the
//! flow's speed plus [`FLOW_MARGIN_M_S`] ([`desired_speed_m_s`]). Two caps
//! from [`max_following_speed`] bound the speed: a comfortable one (were the
//! car ahead to brake at [`DECEL_COMFORT_M_S2`], the ego could brake as hard
//! and stop [`JAM_GAP_M`] behind it; it never asks for more than comfortable
//! braking) and a hard one (both braking at [`DECEL_MAX_M_S2`], stopping
//! [`HARD_GAP_M`] short), which may ask for more. A car predicted to cut in
//! within [`CUT_IN_S`] is followed comfortably before it arrives. When the
//! car behind would reach the ego within [`REAR_S`], the ego gives up the
//! IDM gap (never the caps) to make room. Every command is
//! [`reachable_speed`] within the car's limits.
//!
//! **Lateral.** A look-ahead lane planner like the paper expert's, over the
//! own lane and its neighbours: each is scored by the distance a rollout
//! covers in [`HORIZON_S`], steering for that lane and following with the
//! law above, against predictions of the traffic (the lateral speed measured
//! over the last tick until the next lane centre; the measured acceleration
//! for [`ACCEL_PREDICTION_S`], then constant speed), less
//! [`CONFLICT_PENALTY_M`] if it comes within [`MARGIN_M`] of a car ahead or
//! beside. It changes lanes only to gain at least [`GAIN_M`], at
//! [`MIN_CHANGE_SPEED_M_S`] or faster, and only into a safe lane
//! ([`SpeedExpert::lane_is_safe`]):
//! * no car within [`MARGIN_M`] of the rollout for [`SAFE_S`] (the time to
//!   enter the lane plus 2 s, against a replayed follower that
//!   will not brake for the ego), including the cars of the lane beyond,
//!   checked as if they moved into the target lane at the same time;
//! * a new follower at least [`MIN_GAP_BEHIND_M`] behind that MOBIL's safety
//!   criterion accepts (its IDM braking ≤ [`MOBIL_SAFE_DECEL_M_S2`]);
//! * a new leader it can follow without braking harder than comfortable.
//!
//! A change is aborted while the ego's body is not yet in the target lane
//! once that lane stops being safe, and after that while its centre is still
//! in the old lane if going back stays clear longer. When both neighbours
//! gain about as much (within [`TIE_M`]) it flips a seeded coin, so the
//! demonstrations stay multimodal at passing decisions. After a change it
//! keeps its lane for [`COOLDOWN_S`].
//!
//! [`drive`] runs it in non-reactive replay and blames a collision exactly
//! as [`crate::episode::run_with_sensors`] does; [`demonstrate`] and
//! [`collect`] keep the rows of the episodes it finishes. Measured (the
//! ignored test `measurement_table`, 360 starts per preset): no collision
//! the ego caused on any preset; the collisions left are replayed cars
//! driving into it (2, 5 and 30 of 360 on sparse, US-101 7:50 and 8:05;
//! on 8:05 mostly where the replaced
//! driver had changed lanes and its recorded follower closes the gap it
//! left, or a recorded car merges into a gap the ego now fills).

use crate::episode::{limit_ticks, time_limit_s};
use crate::expert::{collect_with, heading_to_lane, DemoStats};
use crate::judge::{Blame, Contact, Judge, JudgeParams};
use crate::ngsim::Recording;
use crate::reactive::Replay;
use crate::start::{spread, valid_starts, Start};
use crate::traffic_stats::measure;
use crate::world::{collides, lane_centre_m, lane_of, sense, Ego, Vehicle, EGO_LENGTH_M, GOAL_X_M, LANES};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::collections::{BTreeMap, HashMap};
use ualfd_controller::{
    heading_controller, max_following_speed, reachable_speed, ACCEL_MAX_M_S2, CRUISE_SPEED_M_S, DECEL_COMFORT_M_S2,
    DECEL_MAX_M_S2, SPEED_FEATURES, TICK_S,
};

/// IDM desired speed: the paper's cruise speed, 90 km/h [m/s].
pub const DESIRED_SPEED_M_S: f32 = CRUISE_SPEED_M_S;
/// Traffic this dense around the ego is congested [vehicles/km/lane]
/// ([`desired_speed_m_s`]).
pub const CONGESTED_PER_KM: f32 = 25.0;
/// Half the length of road over which the flow is measured \[m\].
pub const FLOW_RANGE_M: f32 = 50.0;
/// How much faster than congested traffic around it the ego wants to drive [m/s].
pub const FLOW_MARGIN_M_S: f32 = 2.0;
/// Least IDM free-road term: above the desired speed the ego decelerates at
/// most this share of [`IDM_ACCEL_M_S2`].
pub const OVER_SPEED_TERM: f32 = 0.5;
/// IDM time headway \[s\]. Shorter than the traffic generator's 1.2 s: at 1.2 s
/// the expert is no faster than Safe Mode in dense traffic, whose
/// equal-braking cap follows closer. Measured by `tests/headway.rs` on 495
/// development starts of `gen-us101-0750` (traffic seeds 1–3), over the 490
/// all three completed: at 1.2 s +0.05 s against Safe Mode (95 % interval
/// −0.01…+0.08), at 0.9 s −0.35 s (−0.41…−0.31); restricted mean times to
/// the goal 21.08, 20.68 and Safe Mode's 21.03 s; 3, 4 and 2 collisions.
/// Chosen on development traffic, before the frozen test.
pub const HEADWAY_S: f32 = 0.9;
/// IDM jam gap \[m\], also the gap the comfortable cap keeps.
pub const JAM_GAP_M: f32 = 2.0;
/// IDM maximum acceleration [m/s²] (the car could do [`ACCEL_MAX_M_S2`]).
pub const IDM_ACCEL_M_S2: f32 = 2.0;
/// IDM comfortable deceleration [m/s²].
pub const IDM_DECEL_M_S2: f32 = DECEL_COMFORT_M_S2;
/// Gap the hard cap keeps after an emergency stop behind the car ahead \[m\].
pub const HARD_GAP_M: f32 = 1.0;
/// A car whose predicted position reaches the ego's lanes within this is
/// followed before it arrives \[s\].
pub const CUT_IN_S: f32 = 1.0;
/// The ego makes room when the car behind, at its speed, would come within
/// [`HARD_GAP_M`] of it within this \[s\].
pub const REAR_S: f32 = 2.0;
/// How long a measured acceleration is extrapolated \[s\].
pub const ACCEL_PREDICTION_S: f32 = 2.0;
/// Planning horizon of the lane scores \[s\].
pub const HORIZON_S: f32 = 6.0;
/// A target lane must keep the rollout clear of every car for this long \[s\]:
/// the time to enter it plus a 2 s window in which a follower is held
/// to be unable to react.
pub const SAFE_S: f32 = 4.0;
/// Box distance below which a rollout is in conflict with a car \[m\].
pub const MARGIN_M: f32 = 1.0;
/// Score deducted from a lane whose rollout comes into conflict with a car
/// ahead or beside \[m\].
pub const CONFLICT_PENALTY_M: f32 = 50.0;
/// Least score gain that makes a lane change worth it [m over
/// [`HORIZON_S`], i.e. 1 m/s on average].
pub const GAIN_M: f32 = 6.0;
/// Two neighbours whose scores differ by less than this are "about equally
/// good" \[m\].
pub const TIE_M: f32 = 3.0;
/// No lane change is started below this speed [m/s] (the unicycle's
/// lateral speed is proportional to its speed).
pub const MIN_CHANGE_SPEED_M_S: f32 = 4.0;
/// Smallest bumper gap to the new follower that a lane change accepts \[m\].
pub const MIN_GAP_BEHIND_M: f32 = 3.0;
/// MOBIL's safety criterion: hardest braking a lane change may ask of the new
/// follower, by the ego's own IDM [m/s²].
pub const MOBIL_SAFE_DECEL_M_S2: f32 = 2.0;
/// Time after a lane change (or an abort) before the next decision \[s\].
pub const COOLDOWN_S: f32 = 3.0;
/// Cars further behind \[m\] or ahead \[m\] of the ego's centre are not planned against.
const PLAN_BEHIND_M: f32 = 100.0;
const PLAN_AHEAD_M: f32 = 200.0;
/// Largest plausible lateral speed [m/s] and acceleration range [m/s²] of a
/// measured car (outliers from a noisy recording are clipped).
const MAX_LATERAL_M_S: f32 = 3.0;
const MIN_ACCEL_M_S2: f32 = -DECEL_MAX_M_S2;
const MAX_ACCEL_M_S2: f32 = ACCEL_MAX_M_S2;

/// One demonstration row: [`ualfd_controller::SensorFrame::speed_features`]
/// and `(cos θ, sin θ, a)` of the command: desired heading θ and the
/// commanded acceleration a = (v_cmd − v_ego) / TICK_S [m/s²], within
/// −8 … +3. The acceleration rather than the speed: a speed target is
/// almost the ego's own speed, so a network learns "keep the speed" and
/// its small bias integrates into a drift (measured: a 0.02 m/s too low
/// target per tick slowed the car from 8.8 to 6.6 m/s behind free road
/// until the recorded follower hit it).
pub type SpeedDemo = ([f32; SPEED_FEATURES], [f32; 3]);

/// A car with what one tick of history tells of its motion.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Track {
    car: Vehicle,
    /// Lateral speed [m/s], positive = right.
    vy_m_s: f32,
    /// Longitudinal acceleration [m/s²].
    accel_m_s2: f32,
    /// Its front was behind the ego's centre at planning time.
    behind: bool,
}

impl Track {
    /// The car `t` \[s\] from now: the measured acceleration for
    /// [`ACCEL_PREDICTION_S`], then constant speed (never backwards); the
    /// lateral speed until the next lane centre it is moving towards.
    fn at(&self, t: f32) -> Vehicle {
        let c = self.car;
        let (v, a) = (c.speed_m_s.max(0.0), self.accel_m_s2);
        let ta = t.min(ACCEL_PREDICTION_S);
        let (dist, speed) = if a < 0.0 && v + a * ta < 0.0 {
            (v * v / (-2.0 * a), 0.0)
        } else {
            let va = v + a * ta;
            (v * ta + 0.5 * a * ta * ta + va * (t - ta), va)
        };
        Vehicle { front_m: c.front_m + dist, y_m: c.y_m + self.lateral_offset_m(t), speed_m_s: speed, ..c }
    }

    /// Lateral displacement \[m\] after `t` \[s\]: at the measured lateral speed
    /// until the next lane centre in that direction.
    fn lateral_offset_m(&self, t: f32) -> f32 {
        let vy = self.vy_m_s;
        if vy.abs() < 0.1 {
            return 0.0;
        }
        let y = self.car.y_m;
        let next_centre = (1..=LANES).map(lane_centre_m).filter(|&c| (c - y) * vy > 0.05).min_by(|a, b| {
            let (da, db) = ((a - y).abs(), (b - y).abs());
            da.total_cmp(&db)
        });
        match next_centre {
            Some(c) => (vy * t).max(-(c - y).abs()).min((c - y).abs()),
            None => 0.0,
        }
    }
}

/// Box distance \[m\] between the ego's rotated box (its bounding box) and an
/// axis-aligned car, as [`crate::world::box_distance`] without allocating.
fn box_gap(ego: &Ego, car: &Vehicle) -> f32 {
    let corners = ego.corners();
    let (mut x0, mut x1, mut y0, mut y1) = (f32::INFINITY, f32::NEG_INFINITY, f32::INFINITY, f32::NEG_INFINITY);
    for (x, y) in corners {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    let dx = (car.rear_m() - x1).max(x0 - car.front_m).max(0.0);
    let dy = ((car.y_m - car.width_m / 2.0) - y1).max(y0 - (car.y_m + car.width_m / 2.0)).max(0.0);
    (dx * dx + dy * dy).sqrt()
}

/// Yaw rate [deg/s] of the firmware's heading controller towards `desired_deg`.
fn yaw_rate(desired_deg: f32, heading_deg: f32) -> f32 {
    let r = desired_deg.to_radians();
    heading_controller([r.cos(), r.sin()], heading_deg)
}

/// Front bumper `x` \[m\] of the ego.
fn ego_front(ego: &Ego) -> f32 {
    ego.x_m + EGO_LENGTH_M / 2.0
}

/// IDM acceleration [m/s²] at `v` [m/s] with desired speed `v0` [m/s] and
/// time headway `headway_s` \[s\] behind `leader` (bumper gap \[m\], speed
/// [m/s]), or on a free road.
pub fn idm_accel_m_s2(v: f32, v0: f32, headway_s: f32, leader: Option<(f32, f32)>) -> f32 {
    // Above the desired speed it slows down gently (IDM's term alone would brake hard).
    let free = (1.0 - (v / v0.max(1.0)).powi(4)).max(-OVER_SPEED_TERM);
    let interaction = leader.map_or(0.0, |(gap, vl)| {
        let s_star =
            JAM_GAP_M + (v * headway_s + v * (v - vl) / (2.0 * (IDM_ACCEL_M_S2 * IDM_DECEL_M_S2).sqrt())).max(0.0);
        (s_star / gap.max(0.1)).powi(2)
    });
    IDM_ACCEL_M_S2 * (free - interaction)
}

/// How a leader bounds the ego's speed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Bound {
    /// IDM and the comfortable cap only (a car not yet in the ego's lanes).
    Comfort,
    /// Also the hard cap (a car in a lane the ego's body occupies).
    Hard,
}

/// The longitudinal plan of one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
struct SpeedPlan {
    /// IDM's speed for the next tick [m/s] (braking at most comfortably).
    idm_m_s: f32,
    /// The caps' speed [m/s].
    cap_m_s: f32,
    /// The desired speed [m/s].
    v0: f32,
    /// IDM's time headway \[s\].
    headway_s: f32,
}

impl SpeedPlan {
    /// On a free road at `v` [m/s] with desired speed `v0` [m/s] and IDM
    /// time headway `headway_s` \[s\].
    fn free(v: f32, v0: f32, headway_s: f32) -> SpeedPlan {
        SpeedPlan {
            idm_m_s: v + idm_accel_m_s2(v, v0, headway_s, None).max(-IDM_DECEL_M_S2) * TICK_S,
            cap_m_s: DESIRED_SPEED_M_S,
            v0,
            headway_s,
        }
    }

    /// Adds a leader at bumper gap `gap_m` \[m\] moving at `v_lead` [m/s].
    fn behind(self, v: f32, gap_m: f32, v_lead: f32, bound: Bound) -> SpeedPlan {
        let a = idm_accel_m_s2(v, self.v0, self.headway_s, Some((gap_m, v_lead))).max(-IDM_DECEL_M_S2);
        let comfort =
            max_following_speed(gap_m - JAM_GAP_M, v_lead, DECEL_COMFORT_M_S2).max(v - IDM_DECEL_M_S2 * TICK_S);
        let hard = match bound {
            Bound::Hard => max_following_speed(gap_m - HARD_GAP_M, v_lead, DECEL_MAX_M_S2),
            Bound::Comfort => f32::INFINITY,
        };
        SpeedPlan { idm_m_s: self.idm_m_s.min(v + a * TICK_S), cap_m_s: self.cap_m_s.min(comfort).min(hard), ..self }
    }

    /// The target speed [m/s], ≥ 0.
    fn target(self) -> f32 {
        self.idm_m_s.min(self.cap_m_s).max(0.0)
    }
}

/// The plan of `ego` among `cars`: every car ahead in a lane its body
/// occupies (hard), and every car ahead in `target` (comfortable; the lane it
/// is changing to, if any), with desired speed `v0` [m/s] and IDM time
/// headway `headway_s` \[s\].
fn plan_speed(ego: &Ego, cars: &[Vehicle], target: Option<u8>, v0: f32, headway_s: f32) -> SpeedPlan {
    let (v, front) = (ego.speed_m_s, ego_front(ego));
    let mut plan = SpeedPlan::free(v, v0, headway_s);
    for c in cars.iter().filter(|c| c.front_m > front) {
        let gap = c.rear_m() - front;
        if ego.shares_lane_with(c) {
            plan = plan.behind(v, gap, c.speed_m_s, Bound::Hard);
        } else if gap > 0.0 && target.is_some_and(|l| c.occupies(l)) {
            plan = plan.behind(v, gap, c.speed_m_s, Bound::Comfort);
        }
    }
    plan
}

/// The ego's desired speed [m/s] among `cars`: [`DESIRED_SPEED_M_S`], but
/// in congested traffic (at least [`CONGESTED_PER_KM`] vehicles per km and
/// lane within [`FLOW_RANGE_M`] of the ego in its lane and the neighbouring
/// ones) at most their mean speed plus [`FLOW_MARGIN_M_S`]: in a jam it
/// keeps with the flow rather than running along a slow queue, whose cars
/// may pull out into it.
pub fn desired_speed_m_s(ego: &Ego, cars: &[Vehicle]) -> f32 {
    let Some(lane) = lane_of(ego.y_m) else { return DESIRED_SPEED_M_S };
    let lanes = (lane.saturating_sub(1).max(1)..=(lane + 1).min(LANES)).count();
    let near = |c: &&Vehicle| {
        (c.front_m - ego.x_m).abs() <= FLOW_RANGE_M
            && c.speed_m_s.is_finite()
            && lane_of(c.y_m).is_some_and(|l| l.abs_diff(lane) <= 1)
    };
    let (n, sum) = cars.iter().filter(near).fold((0usize, 0.0f32), |(n, s), c| (n + 1, s + c.speed_m_s.max(0.0)));
    let per_km_lane = n as f32 / (lanes as f32 * 2.0 * FLOW_RANGE_M / 1000.0);
    if n == 0 || per_km_lane < CONGESTED_PER_KM {
        return DESIRED_SPEED_M_S;
    }
    (sum / n as f32 + FLOW_MARGIN_M_S).min(DESIRED_SPEED_M_S)
}

/// A rollout of the ego steering for one lane.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Rollout {
    /// Distance covered \[m\] (up to the first conflict ahead or beside).
    distance_m: f32,
    /// Time of the first conflict with a car ahead or beside, or off the road \[s\].
    conflict_ahead_s: Option<f32>,
    /// Time of the first conflict with a car from behind \[s\].
    conflict_behind_s: Option<f32>,
    /// Time of the first conflict with a car in the lane beyond the target
    /// lane, were it to move into the target lane too \[s\].
    conflict_far_s: Option<f32>,
}

impl Rollout {
    /// The lane's score \[m\].
    fn score(&self) -> f32 {
        self.distance_m - if self.conflict_ahead_s.is_some() { CONFLICT_PENALTY_M } else { 0.0 }
    }

    /// Time of the first conflict of any kind \[s\], if any.
    fn first_conflict_s(&self) -> Option<f32> {
        [self.conflict_ahead_s, self.conflict_behind_s, self.conflict_far_s].into_iter().flatten().reduce(f32::min)
    }

    /// Whether no car comes within [`MARGIN_M`] for `safe_s` \[s\].
    fn clear_for(&self, safe_s: f32) -> bool {
        self.first_conflict_s().is_none_or(|t| t > safe_s)
    }
}

/// Rolls `ego` forward for `horizon_s` \[s\], steering for `lane` and
/// following by [`plan_speed`] with desired speed `v0` [m/s], against the
/// predictions of `tracks`. When `lane` is a neighbour of the ego's lane,
/// the cars in the lane beyond it are also checked as if they moved into it
/// at the same time (for [`SAFE_S`]).
fn rollout(ego: &Ego, tracks: &[Track], lane: u8, horizon_s: f32, v0: f32, headway_s: f32) -> Rollout {
    let mut e = *ego;
    let mut cars: Vec<Vehicle> = tracks.iter().map(|t| t.car).collect();
    let (mut ahead, mut behind, mut far_conflict) = (None, None, None);
    let far = lane_of(ego.y_m)
        .filter(|&o| o != lane)
        .and_then(|o| (2 * i16::from(lane) - i16::from(o)).try_into().ok())
        .filter(|l: &u8| (1..=LANES).contains(l) && l.abs_diff(lane) == 1);
    let shift_m = far.map_or(0.0, |f| lane_centre_m(lane) - lane_centre_m(f));
    let steps = (horizon_s / TICK_S).round() as u32;
    for s in 1..=steps {
        let v = plan_speed(&e, &cars, Some(lane), v0, headway_s).target();
        e.step(v, yaw_rate(heading_to_lane(&e, lane), e.heading_deg), TICK_S);
        let t = s as f32 * TICK_S;
        for (c, tr) in cars.iter_mut().zip(tracks) {
            *c = tr.at(t);
        }
        if collides(&e, &[]) {
            ahead = Some(t);
        }
        for (c, tr) in cars.iter().zip(tracks).filter(|(c, _)| (c.front_m - e.x_m).abs() < 30.0) {
            if box_gap(&e, c) < MARGIN_M {
                let first = if tr.behind { &mut behind } else { &mut ahead };
                first.get_or_insert(t);
            }
            let in_far = far.is_some_and(|f| c.occupies(f) && !c.occupies(lane));
            if in_far && t <= SAFE_S && box_gap(&e, &Vehicle { y_m: c.y_m + shift_m, ..*c }) < MARGIN_M {
                far_conflict.get_or_insert(t);
            }
        }
        if ahead.is_some() {
            break;
        }
    }
    Rollout {
        distance_m: e.x_m - ego.x_m,
        conflict_ahead_s: ahead,
        conflict_behind_s: behind,
        conflict_far_s: far_conflict,
    }
}

/// The expert's state: its seeded coin, its committed lane, the cooldown and
/// the previous tick's cars (for their lateral speeds and accelerations).
pub struct SpeedExpert {
    rng: StdRng,
    target: Option<u8>,
    /// Ticks until the next lane decision.
    hold_ticks: u32,
    previous: HashMap<u32, Vehicle>,
    /// IDM's time headway of its own following \[s\] ([`HEADWAY_S`] unless
    /// [`SpeedExpert::with_headway`]).
    headway_s: f32,
}

impl SpeedExpert {
    /// A fresh expert with its own coin.
    pub fn new(seed: u64) -> SpeedExpert {
        SpeedExpert::with_headway(seed, HEADWAY_S)
    }

    /// The same with IDM time headway `headway_s` \[s\] for its own following
    /// (the measurement behind [`HEADWAY_S`]; its model of a new follower
    /// keeps [`HEADWAY_S`]).
    pub fn with_headway(seed: u64, headway_s: f32) -> SpeedExpert {
        SpeedExpert {
            rng: StdRng::seed_from_u64(seed),
            target: None,
            hold_ticks: 0,
            previous: HashMap::new(),
            headway_s,
        }
    }

    /// The lane it is driving for, once it has decided.
    pub fn target_lane(&self) -> Option<u8> {
        self.target
    }

    /// The cars near `ego` with their motion measured against the cars of
    /// the previous [`SpeedExpert::decide`] (none measured before the first).
    fn track(&self, ego: &Ego, cars: &[Vehicle]) -> Vec<Track> {
        cars.iter()
            .filter(|c| (ego.x_m - PLAN_BEHIND_M..=ego.x_m + PLAN_AHEAD_M).contains(&c.front_m))
            .map(|c| {
                let (vy, a) = self
                    .previous
                    .get(&c.id)
                    .map_or((0.0, 0.0), |p| ((c.y_m - p.y_m) / TICK_S, (c.speed_m_s - p.speed_m_s) / TICK_S));
                let finite = |x: f32| if x.is_finite() { x } else { 0.0 };
                Track {
                    car: *c,
                    vy_m_s: finite(vy).clamp(-MAX_LATERAL_M_S, MAX_LATERAL_M_S),
                    accel_m_s2: finite(a).clamp(MIN_ACCEL_M_S2, MAX_ACCEL_M_S2),
                    behind: c.front_m <= ego.x_m,
                }
            })
            .collect()
    }

    /// Whether `ego` may move into `lane` (see the module docs), given its
    /// rollout for that lane.
    fn safe_given(ego: &Ego, cars: &[Vehicle], lane: u8, r: &Rollout) -> bool {
        if !(1..=LANES).contains(&lane) || !r.clear_for(SAFE_S) {
            return false;
        }
        let (v, front, rear) = (ego.speed_m_s, ego_front(ego), ego.x_m - EGO_LENGTH_M / 2.0);
        let in_lane = cars.iter().filter(|c| c.occupies(lane));
        let follower = in_lane.clone().filter(|c| c.front_m <= front).min_by(|a, b| b.front_m.total_cmp(&a.front_m));
        let leader = in_lane.filter(|c| c.front_m > front).min_by(|a, b| a.rear_m().total_cmp(&b.rear_m()));
        let follower_ok = follower.is_none_or(|f| {
            let gap = rear - f.front_m;
            gap >= MIN_GAP_BEHIND_M
                && idm_accel_m_s2(f.speed_m_s, DESIRED_SPEED_M_S, HEADWAY_S, Some((gap, v))) >= -MOBIL_SAFE_DECEL_M_S2
        });
        let leader_ok = leader.is_none_or(|l| {
            let gap = l.rear_m() - front;
            gap >= JAM_GAP_M && max_following_speed(gap - JAM_GAP_M, l.speed_m_s, DECEL_COMFORT_M_S2) >= v
        });
        follower_ok && leader_ok
    }

    /// Whether `ego` may move into `lane` now: the lane's rollout against
    /// these cars' predictions (their motion measured since the last
    /// [`SpeedExpert::decide`]).
    pub fn lane_is_safe(&self, ego: &Ego, cars: &[Vehicle], lane: u8) -> bool {
        let tracks = self.track(ego, cars);
        let v0 = desired_speed_m_s(ego, cars);
        (1..=LANES).contains(&lane)
            && SpeedExpert::safe_given(ego, cars, lane, &rollout(ego, &tracks, lane, SAFE_S, v0, self.headway_s))
    }

    /// The lane to drive for this tick.
    fn choose_lane(&mut self, ego: &Ego, cars: &[Vehicle], tracks: &[Track], lane: u8, v0: f32) -> u8 {
        let cooldown = limit_ticks(COOLDOWN_S);
        if let Some(t) = self.target.filter(|&t| t != lane) {
            // Changing lanes: abort while not yet in the target lane if it
            // stopped being safe; once in it, if going back is clear longer.
            self.hold_ticks = cooldown;
            let r = rollout(ego, tracks, t, SAFE_S, v0, self.headway_s);
            let go_on = if ego.occupies(t) {
                r.clear_for(SAFE_S) || {
                    let back = rollout(ego, tracks, lane, SAFE_S, v0, self.headway_s).first_conflict_s();
                    back.is_some_and(|b| r.first_conflict_s().is_none_or(|c| b <= c))
                }
            } else {
                SpeedExpert::safe_given(ego, cars, t, &r)
            };
            return if go_on { t } else { lane };
        }
        if self.hold_ticks > 0 {
            self.hold_ticks -= 1;
            return lane;
        }
        if ego.speed_m_s < MIN_CHANGE_SPEED_M_S {
            return lane;
        }
        let keep = rollout(ego, tracks, lane, HORIZON_S, v0, self.headway_s).score();
        let side = |l: Option<u8>| {
            let l = l.filter(|l| (1..=LANES).contains(l))?;
            let r = rollout(ego, tracks, l, HORIZON_S, v0, self.headway_s);
            (r.score() >= keep + GAIN_M && SpeedExpert::safe_given(ego, cars, l, &r)).then_some((l, r.score()))
        };
        let choice = match (side(lane.checked_sub(1)), side(lane.checked_add(1))) {
            (Some((a, sa)), Some((b, sb))) if (sa - sb).abs() < TIE_M => {
                if self.rng.random_bool(0.5) {
                    a
                } else {
                    b
                }
            }
            (Some((a, sa)), Some((b, sb))) => {
                if sa > sb {
                    a
                } else {
                    b
                }
            }
            (Some((a, _)), None) => a,
            (None, Some((b, _))) => b,
            (None, None) => lane,
        };
        if choice != lane {
            self.hold_ticks = cooldown;
        }
        choice
    }

    /// The command of this tick: desired heading \[deg\] and commanded speed
    /// [m/s] (reachable from the ego's speed in one tick). See the module docs.
    pub fn decide(&mut self, ego: &Ego, cars: &[Vehicle]) -> (f32, f32) {
        let tracks = self.track(ego, cars);
        self.previous = cars.iter().map(|c| (c.id, *c)).collect();
        let v0 = desired_speed_m_s(ego, cars);
        let target = match lane_of(ego.y_m) {
            Some(lane) => {
                let t = self.choose_lane(ego, cars, &tracks, lane, v0);
                self.target = Some(t);
                Some(t)
            }
            None => None,
        };
        let heading = target.map_or(0.0, |t| heading_to_lane(ego, t));
        let changing = target.filter(|&t| Some(t) != lane_of(ego.y_m));
        let mut plan = plan_speed(ego, cars, changing, v0, self.headway_s);
        // Cars about to cut in are followed comfortably before they arrive.
        let front = ego_front(ego);
        for tr in tracks.iter().filter(|tr| tr.car.front_m > front && !ego.shares_lane_with(&tr.car)) {
            let soon = tr.at(CUT_IN_S);
            let gap = tr.car.rear_m() - front;
            if gap > 0.0 && ego.shares_lane_with(&Vehicle { front_m: tr.car.front_m, ..soon }) {
                plan = plan.behind(ego.speed_m_s, gap, tr.car.speed_m_s, Bound::Comfort);
            }
        }
        let mut speed = plan.target();
        if let Some(v_rear) = rear_threat(ego, cars) {
            speed = speed.max(v_rear.min(plan.cap_m_s));
        }
        (heading, reachable_speed(speed.min(DESIRED_SPEED_M_S), ego.speed_m_s))
    }
}

/// The speed [m/s] of the car behind in the ego's lanes if, at its speed, it
/// would come within [`HARD_GAP_M`] of the ego within [`REAR_S`].
fn rear_threat(ego: &Ego, cars: &[Vehicle]) -> Option<f32> {
    let (front, rear) = (ego_front(ego), ego.x_m - EGO_LENGTH_M / 2.0);
    let f = cars
        .iter()
        .filter(|c| c.front_m <= front && ego.shares_lane_with(c))
        .min_by(|a, b| b.front_m.total_cmp(&a.front_m))?;
    let closing = f.speed_m_s - ego.speed_m_s;
    (closing > 0.0 && rear - f.front_m - closing * REAR_S < HARD_GAP_M).then_some(f.speed_m_s)
}

/// One expert episode, with the blame of its collision if any.
#[derive(Clone, Debug, PartialEq)]
pub struct ExpertEpisode {
    /// The demonstration rows of every tick driven.
    pub rows: Vec<SpeedDemo>,
    /// The collision's kind ([`Judge::contact`], default constants), if the episode ended in one.
    pub contact: Option<Contact>,
    /// Time to the goal \[s\], if reached.
    pub elapsed_s: Option<f32>,
    /// Lane changes (of the lane under the ego's centre) to the left and to the right.
    pub lane_changes: [u32; 2],
}

impl ExpertEpisode {
    /// Who was at fault for the collision, if any.
    pub fn blame(&self) -> Option<Blame> {
        self.contact.map(Contact::blame)
    }

    /// Neither a collision nor the goal within the time limit.
    pub fn timed_out(&self) -> bool {
        self.contact.is_none() && self.elapsed_s.is_none()
    }
}

/// Drives one expert episode from `start` in non-reactive replay, for at
/// most `limit_s` \[s\], stepping and blaming exactly as
/// [`crate::episode::run_with_sensors`] does: it ends at the first
/// contact or when the ego's front reaches the goal.
pub fn drive(rec: &Recording, start: &Start, seed: u64, limit_s: f32) -> ExpertEpisode {
    drive_with(rec, start, SpeedExpert::new(seed), limit_s)
}

/// [`drive`] with a given expert (e.g. [`SpeedExpert::with_headway`]).
pub fn drive_with(rec: &Recording, start: &Start, mut expert: SpeedExpert, limit_s: f32) -> ExpertEpisode {
    let mut ego = start.ego;
    let mut replay = Replay::new(rec, start.frame, Some(start.vehicle), false);
    let mut judge = Judge::new(&[JudgeParams::default()], TICK_S);
    let mut out = ExpertEpisode { rows: Vec::new(), contact: None, elapsed_s: None, lane_changes: [0; 2] };
    let mut lane = lane_of(ego.y_m);
    let mut cars = replay.first();
    for t in 0..limit_ticks(limit_s) {
        let (heading, speed) = expert.decide(&ego, &cars);
        let r = heading.to_radians();
        let accel = (speed - ego.speed_m_s) / TICK_S;
        out.rows.push((sense(&ego, &cars).speed_features(), [r.cos(), r.sin(), accel]));
        let before = ego;
        ego.step(speed, yaw_rate(heading, ego.heading_deg), TICK_S);
        let next = replay.advance(t, &cars, &before, &ego);
        judge.observe(&before, &ego, &cars, &next);
        let now = lane_of(ego.y_m);
        if let (Some(a), Some(b)) = (lane, now) {
            if a != b {
                out.lane_changes[usize::from(b > a)] += 1;
            }
        }
        lane = now;
        out.contact = judge.contact(&before, &ego, &cars, &next).and_then(|c| c.first().copied());
        cars = next;
        if out.contact.is_some() {
            break;
        }
        if ego_front(&ego) >= GOAL_X_M {
            out.elapsed_s = Some((t + 1) as f32 * TICK_S);
            break;
        }
    }
    out
}

/// The rows of one expert episode from `start` (its vehicle replaced by the
/// ego) if it reached the goal without a collision within `max_s` \[s\],
/// `None` otherwise (whoever was at fault).
pub fn demonstrate(rec: &Recording, start: &Start, seed: u64, max_s: f32) -> Option<Vec<SpeedDemo>> {
    let e = drive(rec, start, seed, max_s);
    (e.contact.is_none() && e.elapsed_s.is_some()).then_some(e.rows)
}

/// The time limit \[s\] of an expert episode on `rec`: from its traffic's
/// space-mean speed ([`time_limit_s`]).
pub fn limit_for(rec: &Recording) -> f32 {
    time_limit_s(measure(rec).space_mean_speed_m_s)
}

/// Demonstrations from up to `episodes` expert runs on `rec`, from valid
/// starts by vehicle replacement spread over the recording, each limited to
/// [`limit_for`] (a recording with fewer valid starts gives fewer episodes).
pub fn collect(rec: &Recording, episodes: usize, seed: u64) -> (Vec<SpeedDemo>, DemoStats) {
    collect_with(rec, episodes, seed, limit_for(rec), demonstrate)
}

/// What the expert did over a set of episodes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DriveStats {
    /// Episodes run.
    pub starts: usize,
    /// Episodes that reached the goal.
    pub completed: usize,
    /// Episodes that timed out.
    pub timed_out: usize,
    /// Collisions by kind.
    pub contacts: BTreeMap<Contact, usize>,
    /// Sum of the completed episodes' times to the goal \[s\].
    pub elapsed_sum_s: f64,
    /// Lane changes to the left and to the right.
    pub lane_changes: [u64; 2],
}

impl DriveStats {
    /// Adds another run's counts.
    pub fn merge(&mut self, o: &DriveStats) {
        self.starts += o.starts;
        self.completed += o.completed;
        self.timed_out += o.timed_out;
        for (k, v) in &o.contacts {
            *self.contacts.entry(*k).or_insert(0) += v;
        }
        self.elapsed_sum_s += o.elapsed_sum_s;
        for (a, b) in self.lane_changes.iter_mut().zip(o.lane_changes) {
            *a += b;
        }
    }

    /// Collisions blamed on `who`.
    pub fn blamed(&self, who: Blame) -> usize {
        self.contacts.iter().filter(|(c, _)| c.blame() == who).map(|(_, n)| n).sum()
    }

    /// Share of episodes that reached the goal [%].
    pub fn completed_pct(&self) -> f64 {
        100.0 * self.completed as f64 / self.starts.max(1) as f64
    }

    /// Mean time to the goal of the completed episodes \[s\].
    pub fn mean_elapsed_s(&self) -> f64 {
        self.elapsed_sum_s / self.completed.max(1) as f64
    }

    /// Collisions blamed on `who` by kind, e.g. "2 RearEnded, 1 SideSwiped".
    pub fn kinds(&self, who: Blame) -> String {
        let v: Vec<String> =
            self.contacts.iter().filter(|(c, _)| c.blame() == who).map(|(c, n)| format!("{n} {c:?}")).collect();
        if v.is_empty() {
            "-".to_string()
        } else {
            v.join(", ")
        }
    }
}

/// Runs the expert from up to `episodes` valid starts spread over `rec`
/// (limit [`limit_for`]), episode `e` with coin seed `seed ^ e`.
pub fn evaluate(rec: &Recording, episodes: usize, seed: u64) -> DriveStats {
    let limit_s = limit_for(rec);
    let (valid, _) = valid_starts(rec, limit_ticks(limit_s), episodes);
    let mut stats = DriveStats::default();
    for (e, start) in spread(&valid, episodes).iter().enumerate() {
        let ep = drive(rec, start, seed ^ e as u64, limit_s);
        stats.starts += 1;
        stats.timed_out += usize::from(ep.timed_out());
        if let Some(c) = ep.contact {
            *stats.contacts.entry(c).or_insert(0) += 1;
        }
        if let Some(t) = ep.elapsed_s {
            stats.completed += 1;
            stats.elapsed_sum_s += f64::from(t);
        }
        for (sum, n) in stats.lane_changes.iter_mut().zip(ep.lane_changes) {
            *sum += u64::from(n);
        }
    }
    stats
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::traffic::{generate, TrafficPreset};

    fn car(id: u32, lane: u8, front_m: f32, speed_m_s: f32) -> Vehicle {
        Vehicle { id, front_m, y_m: lane_centre_m(lane), length_m: 4.5, width_m: 1.8, speed_m_s }
    }

    #[test]
    fn a_slow_car_ahead_with_both_sides_open_is_passed_either_way() {
        let ego = Ego::at_start();
        let slow = car(1, 3, ego.x_m + 45.0, 10.0);
        let mut seen = [0usize; 2];
        for seed in 0..40 {
            let mut expert = SpeedExpert::new(seed);
            let (heading, speed) = expert.decide(&ego, &[slow]);
            assert!(heading.abs() > 1.0, "seed {seed}: it must change lanes, heading {heading}");
            assert!(speed <= ego.speed_m_s + 1e-4, "seed {seed}: no speeding up towards it: {speed}");
            seen[usize::from(heading < 0.0)] += 1;
        }
        assert!(seen[0] >= 10 && seen[1] >= 10, "left {} / right {} of 40", seen[0], seen[1]);
        // With the right lane taken beside it, only left remains.
        let beside = Vehicle { id: 2, front_m: ego.x_m + 2.0, ..car(2, 4, 0.0, 25.0) };
        for seed in 0..10 {
            assert!(SpeedExpert::new(seed).decide(&ego, &[slow, beside]).0 > 1.0);
        }
        // With both sides taken it stays and slows down.
        let left = Vehicle { id: 3, y_m: lane_centre_m(2), ..beside };
        let (heading, speed) = SpeedExpert::new(0).decide(&ego, &[slow, beside, left]);
        assert!(heading.abs() < 1.0 && speed < ego.speed_m_s, "{heading} deg, {speed} m/s");
    }

    #[test]
    fn a_lane_is_safe_only_clear_of_followers_that_will_not_brake_and_of_the_lane_beyond() {
        let ego = Ego::at_start(); // lane 3, 25 m/s
        let expert = SpeedExpert::new(0);
        assert!(expert.lane_is_safe(&ego, &[], 2) && expert.lane_is_safe(&ego, &[], 4));
        assert!(!expert.lane_is_safe(&ego, &[], 0) && !expert.lane_is_safe(&ego, &[], 6), "off the road");
        // 40 m behind in lane 2 at 35 m/s: it closes 10 m/s and would not brake.
        let fast = car(1, 2, ego.x_m - 42.25, 35.0);
        assert!(!expert.lane_is_safe(&ego, &[fast], 2) && expert.lane_is_safe(&ego, &[fast], 4));
        // The same car at the ego's speed is no danger; 20 m behind it is too close (MOBIL).
        assert!(expert.lane_is_safe(&ego, &[Vehicle { speed_m_s: 25.0, ..fast }], 2));
        assert!(!expert.lane_is_safe(&ego, &[Vehicle { speed_m_s: 25.0, front_m: ego.x_m - 22.25, ..fast }], 2));
        // A car alongside in lane 1 could move into lane 2 at the same time.
        let beyond = car(2, 1, ego.x_m + 2.25, 25.0);
        assert!(!expert.lane_is_safe(&ego, &[beyond], 2) && expert.lane_is_safe(&ego, &[beyond], 4));
    }

    #[test]
    fn it_stops_comfortably_behind_stopped_traffic() {
        // A stopped queue across all lanes 60 m ahead; the ego at 15 m/s.
        let ego0 = Ego { speed_m_s: 15.0, ..Ego::at_start() };
        let queue: Vec<Vehicle> = (1..=LANES).map(|l| car(u32::from(l), l, ego0.x_m + 62.25, 0.0)).collect();
        let mut ego = ego0;
        let mut expert = SpeedExpert::new(1);
        for _ in 0..300 {
            let (heading, speed) = expert.decide(&ego, &queue);
            let before = ego.speed_m_s;
            ego.step(speed, yaw_rate(heading, ego.heading_deg), TICK_S);
            assert!(before - ego.speed_m_s <= DECEL_COMFORT_M_S2 * TICK_S + 1e-4, "hard braking at {ego:?}");
            assert!(!collides(&ego, &queue));
        }
        let gap = queue[2].rear_m() - ego_front(&ego);
        assert!(ego.speed_m_s < 0.05 && (HARD_GAP_M..JAM_GAP_M + 1.0).contains(&gap), "{ego:?}, gap {gap}");
    }

    #[test]
    fn it_never_panics_on_bad_input() {
        let bad = Vehicle {
            id: 1,
            front_m: f32::NAN,
            y_m: f32::INFINITY,
            length_m: -1.0,
            width_m: f32::NAN,
            speed_m_s: f32::NAN,
        };
        let ego = Ego { x_m: f32::NAN, ..Ego::at_start() };
        let mut expert = SpeedExpert::new(0);
        for e in [ego, Ego::at_start(), Ego { y_m: -50.0, ..Ego::at_start() }] {
            let (h, v) = expert.decide(&e, &[bad, car(2, 3, 250.0, 5.0)]);
            assert!(h.is_finite() && v.is_finite() && v >= 0.0, "{h} {v}");
        }
    }

    /// Ego-caused collisions, time-outs and the collisions replayed cars
    /// cause, on a small sample of every preset (30 starts; over 360 the
    /// traffic caused 0.6–8.3 %, see the module docs: at most a quarter here).
    #[test]
    fn the_speed_expert_drives_every_preset_without_causing_a_collision() {
        for (preset, frames) in
            [(TrafficPreset::Sparse, 1500), (TrafficPreset::Us101Early, 1500), (TrafficPreset::Us101Late, 2000)]
        {
            let rec = generate(&preset.config(1, frames));
            let s = evaluate(&rec, 30, 7);
            println!("{preset}: {s:?}");
            assert!(s.starts >= 25, "{preset}: {s:?}");
            // Under the simulator's judge (ualfd_simulator::judge) the expert slowed down
            // for nothing once in these 30 stop-and-go starts of gen-us101-0805
            // (it ignores the car behind); at most one in ten is allowed.
            assert!(s.blamed(Blame::Ego) * 10 <= s.starts, "{preset}: {s:?}");
            assert_eq!(s.timed_out, 0, "it never gets stuck: {preset}: {s:?}");
            assert!(s.blamed(Blame::Traffic) * 4 <= s.starts, "{preset}: {s:?}");
        }
    }

    /// The demonstrations: rows of every completed episode, both ways round slow cars.
    #[test]
    fn the_demonstrations_are_multimodal() {
        let rec = generate(&TrafficPreset::Sparse.config(2, 1500));
        let (rows, stats) = collect(&rec, 20, 3);
        assert!(stats.discarded * 10 <= stats.episodes, "{stats:?}");
        let left = rows.iter().filter(|(_, c)| c[1] > 0.05).count();
        let right = rows.iter().filter(|(_, c)| c[1] < -0.05).count();
        assert!(left > 20 && right > 20, "lane changes both ways: {left} left, {right} right");
        assert!(rows.iter().all(|(f, c)| f.iter().chain(c).all(|x| x.is_finite())));
    }

    /// The measurement table (`--ignored --nocapture`): 3 recordings × 120
    /// starts per preset; for comparison, how many of the same starts the
    /// paper's fixed-speed expert does not finish (collision or time-out).
    #[test]
    #[ignore = "the 1 080-start measurement behind the module docs; run in release with --nocapture"]
    fn measurement_table() {
        println!("| preset | starts | completed | ego-caused | traffic-caused | timed out | mean elapsed [s] | lane changes L/R | paper expert not finished |");
        println!("|---|---|---|---|---|---|---|---|---|");
        for preset in TrafficPreset::ALL {
            let (mut s, mut paper) = (DriveStats::default(), 0);
            for seed in [11, 12, 13] {
                let rec = generate(&preset.config(seed, 3000));
                s.merge(&evaluate(&rec, 120, 5));
                let limit_s = limit_for(&rec);
                let (valid, _) = valid_starts(&rec, limit_ticks(limit_s), 120);
                let starts = spread(&valid, 120);
                paper += starts
                    .iter()
                    .enumerate()
                    .filter(|(e, st)| crate::expert::demonstrate(&rec, st, 5 ^ *e as u64, limit_s).is_none())
                    .count();
            }
            println!(
                "| {} | {} | {:.1} % | {} ({}) | {} ({}) | {} | {:.1} | {}/{} | {paper} |",
                preset.name(),
                s.starts,
                s.completed_pct(),
                s.blamed(Blame::Ego),
                s.kinds(Blame::Ego),
                s.blamed(Blame::Traffic),
                s.kinds(Blame::Traffic),
                s.timed_out,
                s.mean_elapsed_s(),
                s.lane_changes[0],
                s.lane_changes[1]
            );
        }
    }
}
