//! Built-in NGSIM-like traffic: car following by IDM, lane changes by MOBIL,
//! heterogeneous vehicles and desired speeds, seeded. The result is an NGSIM
//! [`Recording`], so generated and real traffic go through the same replay.
//! [`TrafficPreset`] names ready-made settings: the original sparse traffic
//! and two matched to the NGSIM US-101 periods (measured with
//! [`crate::traffic_stats`]).
//!
//! Vehicles never overlap: a lane change needs room in the target lane, a
//! changing vehicle is a leader in both lanes until it has arrived, and each
//! step ends with a guard that keeps every front at least [`MIN_GAP_M`]
//! behind its leader's rear.
//!
//! Neighbours are found through a per-lane index sorted by position (a car
//! changing lanes is in both), rebuilt once a step: O(n log n) a step instead
//! of the O(n²) of scanning every car for every query, with exactly the same
//! answers (a test runs both).

use crate::ngsim::{Record, Recording};
use crate::world::{lane_centre_m, LANES, ROAD_LENGTH_M};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::fmt;
use std::str::FromStr;

/// Simulation step: 10 Hz, as NGSIM \[s\].
pub const DT_S: f32 = 0.1;
/// Smallest bumper-to-bumper gap the guard allows \[m\].
pub const MIN_GAP_M: f32 = 0.5;
/// The simulated stretch starts this far upstream of the study area \[m\]…
pub const UPSTREAM_M: f32 = 150.0;
/// …and ends this far downstream \[m\].
pub const DOWNSTREAM_M: f32 = 150.0;
/// Duration of a lane change \[s\].
pub const LANE_CHANGE_S: f32 = 2.0;

/// Settings of the generator. [`Default`] is the [`TrafficPreset::Sparse`]
/// traffic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrafficConfig {
    /// Seed.
    pub seed: u64,
    /// Frames to record after the warm-up.
    pub frames: u32,
    /// Warm-up before recording \[s\].
    pub warmup_s: f32,
    /// Mean desired speed [m/s] (spread ±30 %, trucks 15 % slower).
    pub desired_speed_m_s: f32,
    /// Vehicles per km per lane at the start: front-to-front spacing
    /// 1000 m / this (±30 %) [vehicles/km].
    pub density_per_km: f32,
    /// The inflow: a vehicle enters a lane once the rear of the last one is
    /// 1000 m / this (±20 %) downstream of the entry. That is a bumper-to-
    /// bumper spacing, so the inflow's density is lower than this by the
    /// vehicle lengths [vehicles/km].
    pub inflow_per_km: f32,
    /// Share of trucks [0–1].
    pub trucks: f64,
    /// Speed at the start, as a share of the mean desired speed.
    pub start_speed_share: f32,
    /// Speed of a vehicle entering upstream.
    pub entry: Entry,
    /// Stop-and-go arriving from downstream, if any.
    pub waves: Option<Waves>,
    /// How the drivers change lanes (MOBIL's parameters).
    pub lane_changing: LaneChanging,
}

/// MOBIL's lane-change parameters (Kesting, Treiber and Helbing 2007) and
/// the gap a driver accepts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaneChanging {
    /// Weight of the other drivers' gain against the own (0 = selfish).
    pub politeness: f32,
    /// Least net gain in acceleration that makes a change worth it [m/s²].
    pub threshold_m_s2: f32,
    /// Hardest braking a change may force on the new follower [m/s²].
    pub safe_decel_m_s2: f32,
    /// Gap accepted ahead and behind in the target lane: the jam gap plus
    /// this time at the own (or the follower's) speed \[s\].
    pub accepted_gap_s: f32,
    /// Time between a driver's lane-change decisions \[s\].
    pub decision_period_s: f32,
}

impl LaneChanging {
    /// The generator's usual drivers (every preset).
    pub const NORMAL: LaneChanging = LaneChanging {
        politeness: 0.3,
        threshold_m_s2: 0.2,
        safe_decel_m_s2: 3.0,
        accepted_gap_s: 0.5,
        decision_period_s: 1.0,
    };
    /// Selfish, eager drivers who squeeze into short gaps: many more cut-ins
    /// (the distribution-shift study's `cut-ins` regime).
    pub const AGGRESSIVE: LaneChanging = LaneChanging {
        politeness: 0.0,
        threshold_m_s2: 0.05,
        safe_decel_m_s2: 4.5,
        accepted_gap_s: 0.2,
        decision_period_s: 0.5,
    };
}

impl Default for TrafficConfig {
    fn default() -> Self {
        TrafficConfig {
            seed: 1,
            frames: 600,
            warmup_s: 30.0,
            desired_speed_m_s: 16.0,
            density_per_km: 15.0,
            inflow_per_km: 15.0,
            trucks: 0.05,
            start_speed_share: 0.6,
            entry: Entry::LaneMin,
            waves: None,
            lane_changing: LaneChanging::NORMAL,
        }
    }
}

/// Speed of a vehicle entering upstream.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Entry {
    /// The slowest speed in its lane, at most the mean desired speed (a
    /// single slow car anywhere in the lane throttles the inflow).
    LaneMin,
    /// The speed of the vehicle it will follow, at most its own desired speed.
    Follow,
}

/// Stop-and-go arriving from downstream, as a stop line in the downstream
/// stretch: every `period_s` each lane is closed at `at_m` for `stop_s`,
/// each lane at its own random phase (so the lanes' waves are out of step,
/// and lanes differ enough for MOBIL to change between them). A closed line
/// is a standing leader for every car that can still stop at it braking at
/// most [`STOP_DECEL`]; the others pass. The queues it leaves behind travel
/// upstream, into the study area, as waves (how far depends on the
/// traffic's stability).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Waves {
    /// The stop line [m, the study area's axis].
    pub at_m: f32,
    /// Period \[s\].
    pub period_s: f32,
    /// Time closed per period \[s\].
    pub stop_s: f32,
}

/// Strongest braking a closing stop line asks for [m/s²].
pub const STOP_DECEL: f32 = 4.0;

/// Ready-made traffic: today's sparse default and two calibrated to the
/// NGSIM US-101 periods (density within ±10 % and speed below the data's
/// upper bound; see [`TrafficPreset::config`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TrafficPreset {
    /// The original default: about 14 vehicles/km/lane at 14 m/s.
    Sparse,
    /// US-101, 7:50–8:05 (about 41 vehicles/km/lane, at most 11.8 m/s).
    Us101Early,
    /// US-101, 8:05–8:20 (about 49 vehicles/km/lane, at most 9.2 m/s,
    /// stop-and-go).
    Us101Late,
}

impl TrafficPreset {
    /// Every preset, in CLI order.
    pub const ALL: [TrafficPreset; 3] = [TrafficPreset::Sparse, TrafficPreset::Us101Early, TrafficPreset::Us101Late];

    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            TrafficPreset::Sparse => "sparse",
            TrafficPreset::Us101Early => "gen-us101-0750",
            TrafficPreset::Us101Late => "gen-us101-0805",
        }
    }

    /// One line on what it is.
    pub fn description(self) -> &'static str {
        match self {
            TrafficPreset::Sparse => "the original default: ~14 vehicles/km/lane at ~14 m/s, free-flowing",
            TrafficPreset::Us101Early => {
                "generated traffic fitted to NGSIM US-101 7:50-8:05's density and speed: ~41 vehicles/km/lane at ~10 m/s, dense and moving"
            }
            TrafficPreset::Us101Late => {
                "generated traffic fitted to NGSIM US-101 8:05-8:20's density and speed: ~49 vehicles/km/lane at ~7 m/s, stop-and-go waves from downstream"
            }
        }
    }

    /// The generator settings. `Sparse` is [`TrafficConfig::default`].
    ///
    /// The US-101 presets share one driver population: desired speeds
    /// 14 m/s ± 30 %, the original 5 % trucks, and vehicles entering at the
    /// speed of the one they follow. The desired speeds are low for a freeway
    /// on purpose: with IDM's 1.2 s headway, drivers wanting 28 m/s ± 30 % run
    /// at about 14 m/s at 40 vehicles/km/lane and 11 m/s at 48, above the
    /// data's bounds, and in such uniform queues MOBIL finds no lane worth
    /// changing to (no lane changes at all); heterogeneous, modest desired
    /// speeds keep both the density–speed pair and the lane changes. The
    /// start density and the inflow are set so that the early period is
    /// stationary from the start (no drift between the recording's halves).
    ///
    /// The late period adds a stop line 80 m downstream of the study area,
    /// closed 20 s every 2 min in each lane at its own phase; its queues
    /// travel upstream as stop-and-go waves, and its 150 s warm-up lets them
    /// in. They fade on the way (IDM with these desired speeds is string
    /// stable): vehicle-frames below 2 m/s are about a quarter in the study
    /// area's downstream third, a few per cent in the middle third and none
    /// in the upstream third. Measured over 10 seeds × 1 500 frames by the
    /// ignored test `preset_table` (`--ignored --nocapture`).
    pub fn config(self, seed: u64, frames: u32) -> TrafficConfig {
        let base = TrafficConfig { seed, frames, ..TrafficConfig::default() };
        match self {
            TrafficPreset::Sparse => base,
            TrafficPreset::Us101Early => TrafficConfig {
                desired_speed_m_s: 14.0,
                density_per_km: 41.0,
                inflow_per_km: 47.0,
                start_speed_share: 0.7,
                entry: Entry::Follow,
                ..base
            },
            TrafficPreset::Us101Late => TrafficConfig {
                warmup_s: 150.0,
                desired_speed_m_s: 14.0,
                density_per_km: 49.0,
                inflow_per_km: 36.5,
                start_speed_share: 0.6,
                entry: Entry::Follow,
                waves: Some(Waves { at_m: ROAD_LENGTH_M + 80.0, period_s: 120.0, stop_s: 20.0 }),
                ..base
            },
        }
    }
}

impl fmt::Display for TrafficPreset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is no [`TrafficPreset`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownPreset(pub String);

impl fmt::Display for UnknownPreset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<&str> = TrafficPreset::ALL.iter().map(|p| p.name()).collect();
        write!(f, "unknown traffic preset '{}' (valid: {})", self.0, names.join(", "))?;
        match renamed(&self.0) {
            Some(new) => write!(f, "; '{}' is generated traffic and is now called '{new}'", self.0),
            None => Ok(()),
        }
    }
}

impl std::error::Error for UnknownPreset {}

impl FromStr for TrafficPreset {
    type Err = UnknownPreset;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        TrafficPreset::ALL.into_iter().find(|p| p.name() == s).ok_or_else(|| UnknownPreset(s.to_string()))
    }
}

/// The names the US-101-fitted presets had before they said that they are
/// generated (`us101-0750` is now `gen-us101-0750`): refused with a hint.
pub fn renamed(s: &str) -> Option<&'static str> {
    TrafficPreset::ALL.into_iter().find(|p| p.name().strip_prefix("gen-") == Some(s)).map(TrafficPreset::name)
}

// IDM parameters.
const ACCEL: f32 = 1.2;
const DECEL: f32 = 2.0;
const HEADWAY_S: f32 = 1.2;
const JAM_GAP_M: f32 = 2.0;

#[derive(Clone, Debug)]
struct Car {
    id: u32,
    lane: u8,
    /// Lane it is leaving while changing (counts as occupied), and time left.
    from: Option<(u8, f32)>,
    front: f32,
    speed: f32,
    desired: f32,
    length: f32,
    width: f32,
    class: u8,
    next_decision: f32,
}

impl Car {
    fn occupies(&self, lane: u8) -> bool {
        self.lane == lane || self.from.is_some_and(|(l, _)| l == lane)
    }

    fn rear(&self) -> f32 {
        self.front - self.length
    }

    fn y(&self) -> f32 {
        match self.from {
            Some((from, left)) => {
                let t = 1.0 - left / LANE_CHANGE_S;
                lane_centre_m(from) + (lane_centre_m(self.lane) - lane_centre_m(from)) * t
            }
            None => lane_centre_m(self.lane),
        }
    }
}

/// The driving law of one step: IDM, with a closed stop line as a standing
/// leader.
struct Law {
    /// The stop line, if any, and whether it is closed in each lane.
    stop: Option<(f32, [bool; LANES as usize])>,
}

impl Law {
    /// `phases`: each lane's lag behind the cycle [share of a period].
    fn new(cfg: &TrafficConfig, time: f32, phases: &[f32; LANES as usize]) -> Law {
        let stop = cfg
            .waves
            .map(|w| (w.at_m, phases.map(|phase| (time / w.period_s - phase).rem_euclid(1.0) * w.period_s < w.stop_s)));
        Law { stop }
    }

    /// IDM acceleration of a car at `front` in `lane` [m/s²].
    fn accel(&self, front: f32, lane: u8, speed: f32, desired: f32, leader: Option<(f32, f32)>) -> f32 {
        let leader = match self.stop {
            Some((at, closed)) if closed[usize::from(lane - 1)] && at - front >= speed * speed / (2.0 * STOP_DECEL) => {
                let line = (at - front, 0.0);
                Some(leader.map_or(line, |l| if l.0 < line.0 { l } else { line }))
            }
            _ => leader,
        };
        idm(speed, desired, leader)
    }
}

fn idm(speed: f32, desired: f32, leader: Option<(f32, f32)>) -> f32 {
    let free = 1.0 - (speed / desired.max(0.1)).powi(4);
    match leader {
        None => ACCEL * free,
        Some((gap, leader_speed)) => {
            let dv = speed - leader_speed;
            let s_star = JAM_GAP_M + (speed * HEADWAY_S + speed * dv / (2.0 * (ACCEL * DECEL).sqrt())).max(0.0);
            ACCEL * (free - (s_star / gap.max(0.1)).powi(2))
        }
    }
}

/// What a car sees in one lane: its leader's (bumper gap \[m\], speed [m/s])
/// and its follower's index.
type Seen = (Option<(f32, f32)>, Option<usize>);

/// Neighbour queries. The leader of a position (`front`, `rear`) in a lane is
/// the car, other than `skip`, occupying the lane with its front ahead of
/// `front` and the smallest gap from `front` to its rear; the follower, the
/// one with its front not ahead and the smallest gap from its front to
/// `rear`. Equal gaps go to the smaller index.
trait Neighbours: Default {
    /// Indexes `cars` afresh (once a step, after cars moved, left or entered).
    fn rebuild(&mut self, cars: &[Car]);
    /// Car `i`, not moved, now also occupies `lane`.
    fn entered(&mut self, cars: &[Car], lane: u8, i: usize);
    /// Leader and follower of a position in `lane`.
    fn query(&self, cars: &[Car], lane: u8, front: f32, rear: f32, skip: usize) -> Seen;
}

/// The cars occupying each lane, sorted by front (then index), so a query is
/// a binary search and a short walk: O(log n) instead of a scan of every car.
#[derive(Default)]
struct LaneIndex {
    /// Lane `l`'s cars at `[l - 1]`.
    lanes: Vec<Vec<usize>>,
    /// The longest car \[m\]: a car whose front is more than this beyond the
    /// best rear so far cannot have a nearer rear.
    longest: f32,
}

impl LaneIndex {
    fn ordered(cars: &[Car], a: usize, b: usize) -> std::cmp::Ordering {
        cars[a].front.total_cmp(&cars[b].front).then(a.cmp(&b))
    }
}

impl Neighbours for LaneIndex {
    fn rebuild(&mut self, cars: &[Car]) {
        self.lanes.resize_with(usize::from(LANES), Vec::new);
        for l in &mut self.lanes {
            l.clear();
        }
        self.longest = 0.0;
        for (i, c) in cars.iter().enumerate() {
            self.longest = self.longest.max(c.length);
            for lane in [Some(c.lane), c.from.map(|(l, _)| l)].into_iter().flatten() {
                self.lanes[usize::from(lane - 1)].push(i);
            }
        }
        for l in &mut self.lanes {
            l.sort_unstable_by(|&a, &b| LaneIndex::ordered(cars, a, b));
        }
    }

    fn entered(&mut self, cars: &[Car], lane: u8, i: usize) {
        let l = &mut self.lanes[usize::from(lane - 1)];
        let at = l.partition_point(|&j| LaneIndex::ordered(cars, j, i).is_lt());
        l.insert(at, i);
    }

    fn query(&self, cars: &[Car], lane: u8, front: f32, rear: f32, skip: usize) -> Seen {
        let l = &self.lanes[usize::from(lane - 1)];
        // Cars with their front not ahead of `front` come first.
        let ahead = l.partition_point(|&j| cars[j].front <= front);
        let mut leader: Option<(f32, usize)> = None;
        for &j in &l[ahead..] {
            if let Some((g, _)) = leader {
                // Every further car's rear is at least its front minus the longest length.
                if (cars[j].front - self.longest) - front > g {
                    break;
                }
            }
            if j == skip {
                continue;
            }
            let gap = cars[j].rear() - front;
            if leader.is_none_or(|(g, k)| gap < g || (gap == g && j < k)) {
                leader = Some((gap, j));
            }
        }
        // Behind: the gap grows as the fronts fall, so walk back past equal gaps only.
        let mut follower: Option<(f32, usize)> = None;
        for &j in l[..ahead].iter().rev() {
            if j == skip {
                continue;
            }
            let gap = rear - cars[j].front;
            match follower {
                Some((g, _)) if gap > g => break,
                Some((g, k)) if gap == g && j > k => {}
                _ => follower = Some((gap, j)),
            }
        }
        (leader.map(|(g, j)| (g, cars[j].speed)), follower.map(|(_, j)| j))
    }
}

fn spawn(rng: &mut StdRng, cfg: &TrafficConfig, id: u32, lane: u8, front: f32, speed: f32) -> Car {
    let truck = rng.random_bool(cfg.trucks);
    let (length, width, class) = if truck {
        (rng.random_range(12.0..16.0), 2.5, 3)
    } else {
        (rng.random_range(4.0..5.2), rng.random_range(1.7..2.0), 2)
    };
    let desired = cfg.desired_speed_m_s * rng.random_range(0.7..1.3) * if truck { 0.85 } else { 1.0 };
    Car { id, lane, from: None, front, speed, desired, length, width, class, next_decision: rng.random_range(0.0..1.0) }
}

/// The no-overlap guard: front to back in every lane, no front beyond its
/// leader's rear minus [`MIN_GAP_M`] (and no faster than that leader). A car
/// changing lanes is in two lanes, so passes repeat until nothing moves.
fn guard(cars: &mut [Car]) {
    let mut order: Vec<usize> = (0..cars.len()).collect();
    for _ in 0..8 {
        order.sort_by(|&a, &b| cars[b].front.total_cmp(&cars[a].front));
        let mut moved = false;
        for lane in 1..=LANES {
            let mut limit: Option<(f32, f32)> = None;
            for &i in &order {
                if !cars[i].occupies(lane) {
                    continue;
                }
                if let Some((max_front, leader_speed)) = limit {
                    if cars[i].front > max_front {
                        cars[i].front = max_front;
                        cars[i].speed = cars[i].speed.min(leader_speed);
                        moved = true;
                    }
                }
                limit = Some((cars[i].rear() - MIN_GAP_M, cars[i].speed));
            }
        }
        if !moved {
            break;
        }
    }
}

/// Generates `cfg.frames` frames of traffic over the study area.
pub fn generate(cfg: &TrafficConfig) -> Recording {
    run::<LaneIndex>(cfg)
}

fn run<N: Neighbours>(cfg: &TrafficConfig) -> Recording {
    let mut index = N::default();
    let mut rng = StdRng::seed_from_u64(cfg.seed);
    let (start, end) = (-UPSTREAM_M, ROAD_LENGTH_M + DOWNSTREAM_M);
    let spacing = 1000.0 / cfg.density_per_km;
    let mut cars: Vec<Car> = Vec::new();
    let mut next_id = 1u32;
    for lane in 1..=LANES {
        let mut x = end - rng.random_range(0.0..spacing);
        while x > start {
            cars.push(spawn(&mut rng, cfg, next_id, lane, x, cfg.desired_speed_m_s * cfg.start_speed_share));
            next_id += 1;
            x -= spacing * rng.random_range(0.7..1.3);
        }
    }
    let warmup = (cfg.warmup_s / DT_S).round() as u32;
    // Each lane's lag behind the stop line's cycle [share of a period].
    let phases = match cfg.waves {
        Some(_) => std::array::from_fn(|_| rng.random_range(0.0..1.0)),
        None => [0.0; LANES as usize],
    };
    let mobil = cfg.lane_changing;
    let mut records = Vec::new();
    let mut time = 0.0f32;
    for step in 0..warmup + cfg.frames {
        time += DT_S;
        index.rebuild(&cars);
        let law = Law::new(cfg, time, &phases);
        // Lane changes (MOBIL), decided about once a second per car.
        for i in 0..cars.len() {
            if cars[i].from.is_some() || time < cars[i].next_decision {
                continue;
            }
            cars[i].next_decision = time + mobil.decision_period_s;
            let (front, rear, speed, desired, lane) =
                (cars[i].front, cars[i].rear(), cars[i].speed, cars[i].desired, cars[i].lane);
            let (lead_now, follow_now) = index.query(&cars, lane, front, rear, i);
            let a_now = law.accel(front, lane, speed, desired, lead_now);
            let mut best: Option<(u8, f32)> = None;
            for target in [lane.wrapping_sub(1), lane + 1] {
                if !(1..=LANES).contains(&target) {
                    continue;
                }
                let (lead, follow) = index.query(&cars, target, front, rear, i);
                let room_ahead = lead.is_none_or(|(g, _)| g > JAM_GAP_M + speed * mobil.accepted_gap_s);
                let (follow_ok, follow_gain) = match follow {
                    Some(f) => {
                        let fc = &cars[f];
                        let gap = rear - fc.front;
                        let accel = |leader| law.accel(fc.front, target, fc.speed, fc.desired, leader);
                        let after = accel(Some((gap, speed)));
                        let before = accel(index.query(&cars, target, fc.front, fc.rear(), f).0);
                        (
                            gap > JAM_GAP_M + fc.speed * mobil.accepted_gap_s && after > -mobil.safe_decel_m_s2,
                            after - before,
                        )
                    }
                    None => (true, 0.0),
                };
                if !(room_ahead && follow_ok) {
                    continue;
                }
                let old_follower_gain = follow_now.map_or(0.0, |f| {
                    let fc = &cars[f];
                    let without = index.query(&cars, lane, fc.front, fc.rear(), f);
                    // The old follower's new leader is whoever is ahead of the changer.
                    let accel = |leader| law.accel(fc.front, lane, fc.speed, fc.desired, leader);
                    accel(lead_now.map(|(g, v)| (g + (front - fc.front) - cars[i].length, v))) - accel(without.0)
                });
                let gain = law.accel(front, target, speed, desired, lead) - a_now
                    + mobil.politeness * (follow_gain + old_follower_gain);
                if gain > mobil.threshold_m_s2 && best.is_none_or(|(_, g)| gain > g) {
                    best = Some((target, gain));
                }
            }
            if let Some((target, _)) = best {
                cars[i].from = Some((lane, LANE_CHANGE_S));
                cars[i].lane = target;
                index.entered(&cars, target, i);
            }
        }
        // Car following (IDM) in every lane a car occupies.
        let accel: Vec<f32> = (0..cars.len())
            .map(|i| {
                let c = &cars[i];
                let lanes = [Some(c.lane), c.from.map(|(l, _)| l)];
                lanes
                    .into_iter()
                    .flatten()
                    .map(|l| law.accel(c.front, l, c.speed, c.desired, index.query(&cars, l, c.front, c.rear(), i).0))
                    .fold(f32::INFINITY, f32::min)
            })
            .collect();
        for (c, a) in cars.iter_mut().zip(accel) {
            c.speed = (c.speed + a.max(-9.0) * DT_S).max(0.0);
            c.front += c.speed * DT_S;
            if let Some((from, left)) = c.from {
                c.from = (left > DT_S).then_some((from, left - DT_S));
            }
        }
        guard(&mut cars);
        // Leave downstream, enter upstream.
        cars.retain(|c| c.rear() < end);
        for lane in 1..=LANES {
            let last = cars.iter().filter(|c| c.occupies(lane)).map(Car::rear).fold(f32::INFINITY, f32::min);
            if last - start > 1000.0 / cfg.inflow_per_km * rng.random_range(0.8..1.2) {
                let mut car = spawn(&mut rng, cfg, next_id, lane, start, 0.0);
                car.speed = match cfg.entry {
                    Entry::LaneMin => {
                        cars.iter().filter(|c| c.occupies(lane)).map(|c| c.speed).fold(cfg.desired_speed_m_s, f32::min)
                    }
                    Entry::Follow => cars
                        .iter()
                        .filter(|c| c.occupies(lane))
                        .min_by(|a, b| a.rear().total_cmp(&b.rear()))
                        .map_or(car.desired, |c| c.speed.min(car.desired)),
                };
                cars.push(car);
                next_id += 1;
            }
        }
        if step >= warmup {
            let frame = step - warmup;
            records.extend(cars.iter().map(|c| Record {
                vehicle: c.id,
                frame,
                lateral_m: c.y(),
                front_m: c.front,
                length_m: c.length,
                width_m: c.width,
                class: c.class,
                speed_m_s: c.speed,
                accel_m_s2: 0.0,
                lane: c.lane,
            }));
        }
    }
    Recording::from_records(records)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::traffic_stats::{measure, TrafficStats};
    use crate::world::LANE_WIDTH_M;

    fn overlap(a: &Record, b: &Record) -> bool {
        let long = a.front_m - a.length_m < b.front_m && b.front_m - b.length_m < a.front_m;
        let lat = (a.lateral_m - b.lateral_m).abs() < (a.width_m + b.width_m) / 2.0;
        long && lat
    }

    /// No two vehicles overlap and all are on the road, in every frame; the
    /// number of vehicles in frames where one is between lane centres.
    fn check_no_overlap(rec: &Recording) -> usize {
        let (first, last) = rec.frame_range().unwrap();
        let mut changing = 0;
        for f in first..=last {
            let cars = rec.frame(f);
            for (i, a) in cars.iter().enumerate() {
                for b in &cars[i + 1..] {
                    assert!(!overlap(a, b), "frame {f}: vehicles {} and {} overlap", a.vehicle, b.vehicle);
                }
                assert!(a.lateral_m > 0.0 && a.lateral_m < 5.0 * LANE_WIDTH_M);
                if (a.lateral_m - lane_centre_m(a.lane)).abs() > 0.1 {
                    changing += 1;
                }
            }
        }
        changing
    }

    #[test]
    fn generated_traffic_never_overlaps_and_is_congested() {
        let rec = generate(&TrafficConfig { frames: 900, ..TrafficConfig::default() });
        let (first, last) = rec.frame_range().unwrap();
        assert_eq!((first, last), (0, 899));
        let (mut sum, mut n) = (0.0f64, 0usize);
        for f in first..=last {
            let cars = rec.frame(f);
            assert!(cars.len() > 50, "frame {f}: only {} vehicles", cars.len());
            for a in cars {
                if (0.0..ROAD_LENGTH_M).contains(&a.front_m) {
                    sum += a.speed_m_s as f64;
                    n += 1;
                }
            }
        }
        let mean = sum / n as f64;
        assert!((5.0..=15.0).contains(&mean), "mean speed {mean:.2} m/s");
        assert!(check_no_overlap(&rec) > 0, "some vehicles change lanes");
    }

    #[test]
    fn dense_presets_never_overlap() {
        for preset in [TrafficPreset::Us101Early, TrafficPreset::Us101Late] {
            for seed in [1, 2] {
                let rec = generate(&preset.config(seed, 600));
                assert_eq!(rec.frame_range(), Some((0, 599)));
                assert!(rec.frame(0).len() > 150, "{preset}: only {} vehicles", rec.frame(0).len());
                assert!(check_no_overlap(&rec) > 0, "{preset}: some vehicles change lanes");
            }
        }
    }

    fn median(v: Vec<f64>) -> f64 {
        mdn_train::stats::median_range(&v).0
    }

    /// Median density and speed over `seeds` × 1 500 frames.
    fn medians(preset: TrafficPreset, seeds: u64) -> (f64, f64, Vec<TrafficStats>) {
        let stats: Vec<TrafficStats> = (1..=seeds).map(|s| measure(&generate(&preset.config(s, 1500)))).collect();
        let d = median(stats.iter().map(|s| s.vehicles_per_km_lane).collect());
        let v = median(stats.iter().map(|s| s.space_mean_speed_m_s).collect());
        (d, v, stats)
    }

    #[test]
    fn presets_match_their_periods() {
        // NGSIM US-101: 41 and 49 vehicles/km/lane (±10 %), at most 11.8 and 9.2 m/s.
        for (preset, density, speed) in [
            (TrafficPreset::Sparse, 13.8, 12.0..=16.0),
            (TrafficPreset::Us101Early, 41.0, 9.0..=11.8),
            (TrafficPreset::Us101Late, 49.0, 6.0..=9.2),
        ] {
            let (d, v, stats) = medians(preset, 5);
            let all: Vec<String> = stats.iter().map(ToString::to_string).collect();
            assert!((d / density - 1.0).abs() <= 0.1, "{preset}: median {d:.1} veh/km/lane: {all:#?}");
            assert!(speed.contains(&v), "{preset}: median {v:.2} m/s: {all:#?}");
            for s in &stats {
                assert!(s.lane_changes_per_vehicle_km > 0.05, "{preset}: lane changes: {s}");
                let stop_and_go = s.slow_share > 0.05;
                assert_eq!(stop_and_go, preset == TrafficPreset::Us101Late, "{preset}: {s}");
            }
        }
    }

    #[test]
    fn aggressive_drivers_change_lanes_more_and_never_overlap() {
        let lane_changes = |lc: LaneChanging| -> f64 {
            (1..=3)
                .map(|seed| {
                    let cfg = TrafficConfig { seed, frames: 600, lane_changing: lc, ..TrafficConfig::default() };
                    let rec = generate(&cfg);
                    assert!(check_no_overlap(&rec) > 0);
                    measure(&rec).lane_changes_per_vehicle_km
                })
                .sum::<f64>()
        };
        let (normal, aggressive) = (lane_changes(LaneChanging::NORMAL), lane_changes(LaneChanging::AGGRESSIVE));
        assert!(aggressive > 2.0 * normal, "lane changes per vehicle-km: {aggressive} vs {normal}");
    }

    #[test]
    fn presets_by_name() {
        let names: Vec<String> = TrafficPreset::ALL.iter().map(ToString::to_string).collect();
        assert_eq!(names, ["sparse", "gen-us101-0750", "gen-us101-0805"]);
        for p in TrafficPreset::ALL {
            assert_eq!(p.name().parse::<TrafficPreset>(), Ok(p));
            assert!(!p.description().is_empty() && !p.description().contains('\n'));
        }
        let e = "us101".parse::<TrafficPreset>().unwrap_err().to_string();
        assert_eq!(e, "unknown traffic preset 'us101' (valid: sparse, gen-us101-0750, gen-us101-0805)");
        let e = "us101-0805".parse::<TrafficPreset>().unwrap_err().to_string();
        assert!(e.ends_with("'us101-0805' is generated traffic and is now called 'gen-us101-0805'"), "{e}");
        assert_eq!(
            TrafficPreset::Sparse.config(7, 42),
            TrafficConfig { seed: 7, frames: 42, ..TrafficConfig::default() }
        );
    }

    /// Today's neighbour search, every car for every query: the reference
    /// [`LaneIndex`] must match exactly.
    #[derive(Default)]
    struct Scan;

    impl Neighbours for Scan {
        fn rebuild(&mut self, _: &[Car]) {}

        fn entered(&mut self, _: &[Car], _: u8, _: usize) {}

        fn query(&self, cars: &[Car], lane: u8, front: f32, rear: f32, skip: usize) -> Seen {
            let mut leader: Option<(f32, f32)> = None;
            let mut follower: Option<(usize, f32)> = None;
            for (i, c) in cars.iter().enumerate() {
                if i == skip || !c.occupies(lane) {
                    continue;
                }
                if c.front > front {
                    let gap = c.rear() - front;
                    if leader.is_none_or(|(g, _)| gap < g) {
                        leader = Some((gap, c.speed));
                    }
                } else {
                    let gap = rear - c.front;
                    if follower.is_none_or(|(_, g)| gap < g) {
                        follower = Some((i, gap));
                    }
                }
            }
            (leader, follower.map(|(i, _)| i))
        }
    }

    #[test]
    fn lane_index_finds_what_the_full_scan_finds() {
        for preset in TrafficPreset::ALL {
            let cfg = TrafficConfig { warmup_s: 10.0, ..preset.config(3, 300) };
            assert_eq!(run::<Scan>(&cfg), generate(&cfg), "{preset}");
        }
    }

    #[test]
    fn same_seed_same_traffic() {
        let cfg = TrafficConfig { frames: 50, warmup_s: 5.0, ..TrafficConfig::default() };
        assert_eq!(generate(&cfg), generate(&cfg));
        assert_ne!(generate(&cfg), generate(&TrafficConfig { seed: 2, ..cfg }));
        for preset in [TrafficPreset::Us101Early, TrafficPreset::Us101Late] {
            let cfg = preset.config(5, 100);
            assert_eq!(generate(&cfg), generate(&cfg), "{preset}");
            assert_ne!(generate(&cfg), generate(&preset.config(6, 100)), "{preset}");
        }
    }

    /// The presets' statistics over 10 seeds × 1 500 frames (median and
    /// range), with the share of slow vehicle-frames in each third of the
    /// study area: `cargo test --release -p ualfd-studies --lib preset_table
    /// -- --ignored --nocapture`.
    #[test]
    #[ignore = "a 30-recording measurement behind the preset docs; run in release"]
    fn preset_table() {
        for preset in TrafficPreset::ALL {
            let recs: Vec<Recording> = (1..=10).map(|s| generate(&preset.config(s, 1500))).collect();
            let stats: Vec<TrafficStats> = recs.iter().map(measure).collect();
            println!("{preset} ({}):", preset.description());
            type Column = (&'static str, fn(&TrafficStats) -> f64);
            let columns: [Column; 4] = [
                ("vehicles/km/lane", |s| s.vehicles_per_km_lane),
                ("space-mean speed [m/s]", |s| s.space_mean_speed_m_s),
                ("lane changes/vehicle-km", |s| s.lane_changes_per_vehicle_km),
                ("slow share (< 2 m/s)", |s| s.slow_share),
            ];
            for (name, get) in columns {
                let v: Vec<f64> = stats.iter().map(get).collect();
                let (m, lo, hi) = mdn_train::stats::median_range(&v);
                println!("  {name:24} median {m:7.3}  range {lo:7.3} … {hi:7.3}");
            }
            let mut thirds = [(0usize, 0usize); 3];
            for r in &recs {
                for f in 0..1500 {
                    for x in r.frame(f).iter().filter(|x| (0.0..ROAD_LENGTH_M).contains(&x.front_m) && x.lane <= LANES)
                    {
                        let t = ((x.front_m / ROAD_LENGTH_M * 3.0) as usize).min(2);
                        thirds[t].0 += usize::from(x.speed_m_s < 2.0);
                        thirds[t].1 += 1;
                    }
                }
            }
            let by_third: Vec<String> = thirds.iter().map(|&(s, n)| format!("{:.3}", s as f64 / n as f64)).collect();
            println!("  slow share by third of the study area (upstream first): {}", by_third.join(" / "));
        }
    }
}
