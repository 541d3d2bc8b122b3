//! Built-in NGSIM-like traffic: car following by IDM, lane changes by MOBIL,
//! heterogeneous vehicles and desired speeds, congested like the US-101
//! morning (mean speed 5–15 m/s), seeded. The result is an NGSIM
//! [`Recording`], so generated and real traffic go through the same replay.
//!
//! Vehicles never overlap: a lane change needs room in the target lane, a
//! changing vehicle is a leader in both lanes until it has arrived, and each
//! step ends with a guard that keeps every front at least [`MIN_GAP_M`]
//! behind its leader's rear.

use crate::sim::ngsim::{Record, Recording};
use crate::sim::world::{lane_centre_m, LANES, ROAD_LENGTH_M};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Simulation step: 10 Hz, as NGSIM [s].
pub const DT_S: f32 = 0.1;
/// Smallest bumper-to-bumper gap the guard allows [m].
pub const MIN_GAP_M: f32 = 0.5;
/// The simulated stretch starts this far upstream of the study area [m]…
pub const UPSTREAM_M: f32 = 150.0;
/// …and ends this far downstream [m].
pub const DOWNSTREAM_M: f32 = 150.0;
/// Duration of a lane change [s].
pub const LANE_CHANGE_S: f32 = 2.0;

/// Settings of the generator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrafficConfig {
    /// Seed.
    pub seed: u64,
    /// Frames to record after the warm-up.
    pub frames: u32,
    /// Warm-up before recording [s].
    pub warmup_s: f32,
    /// Mean desired speed [m/s] (spread ±30 %).
    pub desired_speed_m_s: f32,
    /// Vehicles per km per lane at the start and in the inflow.
    pub density_per_km: f32,
    /// Share of trucks.
    pub trucks: f64,
}

impl Default for TrafficConfig {
    fn default() -> Self {
        TrafficConfig {
            seed: 1,
            frames: 600,
            warmup_s: 30.0,
            desired_speed_m_s: 16.0,
            density_per_km: 15.0,
            trucks: 0.05,
        }
    }
}

// IDM parameters.
const ACCEL: f32 = 1.2;
const DECEL: f32 = 2.0;
const HEADWAY_S: f32 = 1.2;
const JAM_GAP_M: f32 = 2.0;
// MOBIL parameters.
const POLITENESS: f32 = 0.3;
const CHANGE_THRESHOLD: f32 = 0.2;
const SAFE_DECEL: f32 = 3.0;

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

/// What a car sees in one lane: its leader's (bumper gap [m], speed [m/s])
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
    /// The longest car [m]: a car whose front is more than this beyond the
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
            cars.push(spawn(&mut rng, cfg, next_id, lane, x, cfg.desired_speed_m_s * 0.6));
            next_id += 1;
            x -= spacing * rng.random_range(0.7..1.3);
        }
    }
    let warmup = (cfg.warmup_s / DT_S).round() as u32;
    let mut records = Vec::new();
    let mut time = 0.0f32;
    for step in 0..warmup + cfg.frames {
        time += DT_S;
        index.rebuild(&cars);
        // Lane changes (MOBIL), decided about once a second per car.
        for i in 0..cars.len() {
            if cars[i].from.is_some() || time < cars[i].next_decision {
                continue;
            }
            cars[i].next_decision = time + 1.0;
            let (front, rear, speed, desired, lane) =
                (cars[i].front, cars[i].rear(), cars[i].speed, cars[i].desired, cars[i].lane);
            let (lead_now, follow_now) = index.query(&cars, lane, front, rear, i);
            let a_now = idm(speed, desired, lead_now);
            let mut best: Option<(u8, f32)> = None;
            for target in [lane.wrapping_sub(1), lane + 1] {
                if !(1..=LANES).contains(&target) {
                    continue;
                }
                let (lead, follow) = index.query(&cars, target, front, rear, i);
                let room_ahead = lead.is_none_or(|(g, _)| g > JAM_GAP_M + speed * 0.5);
                let (follow_ok, follow_gain) = match follow {
                    Some(f) => {
                        let fc = &cars[f];
                        let gap = rear - fc.front;
                        let after = idm(fc.speed, fc.desired, Some((gap, speed)));
                        let before = idm(fc.speed, fc.desired, index.query(&cars, target, fc.front, fc.rear(), f).0);
                        (gap > JAM_GAP_M + fc.speed * 0.5 && after > -SAFE_DECEL, after - before)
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
                    idm(fc.speed, fc.desired, lead_now.map(|(g, v)| (g + (front - fc.front) - cars[i].length, v)))
                        - idm(fc.speed, fc.desired, without.0)
                });
                let gain = idm(speed, desired, lead) - a_now + POLITENESS * (follow_gain + old_follower_gain);
                if gain > CHANGE_THRESHOLD && best.is_none_or(|(_, g)| gain > g) {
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
                    .map(|l| idm(c.speed, c.desired, index.query(&cars, l, c.front, c.rear(), i).0))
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
            if last - start > spacing * rng.random_range(0.8..1.2) {
                let speed =
                    cars.iter().filter(|c| c.occupies(lane)).map(|c| c.speed).fold(cfg.desired_speed_m_s, f32::min);
                cars.push(spawn(&mut rng, cfg, next_id, lane, start, speed));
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
    use crate::sim::world::LANE_WIDTH_M;

    fn overlap(a: &Record, b: &Record) -> bool {
        let long = a.front_m - a.length_m < b.front_m && b.front_m - b.length_m < a.front_m;
        let lat = (a.lateral_m - b.lateral_m).abs() < (a.width_m + b.width_m) / 2.0;
        long && lat
    }

    #[test]
    fn generated_traffic_never_overlaps_and_is_congested() {
        let rec = generate(&TrafficConfig { frames: 900, ..TrafficConfig::default() });
        let (first, last) = rec.frame_range().unwrap();
        assert_eq!((first, last), (0, 899));
        let (mut sum, mut n) = (0.0f64, 0usize);
        let mut changes = 0;
        for f in first..=last {
            let cars = rec.frame(f);
            assert!(cars.len() > 50, "frame {f}: only {} vehicles", cars.len());
            for (i, a) in cars.iter().enumerate() {
                for b in &cars[i + 1..] {
                    assert!(!overlap(a, b), "frame {f}: vehicles {} and {} overlap", a.vehicle, b.vehicle);
                }
                assert!(a.lateral_m > 0.0 && a.lateral_m < 5.0 * LANE_WIDTH_M);
                if (0.0..ROAD_LENGTH_M).contains(&a.front_m) {
                    sum += a.speed_m_s as f64;
                    n += 1;
                }
                if (a.lateral_m - lane_centre_m(a.lane)).abs() > 0.1 {
                    changes += 1;
                }
            }
        }
        let mean = sum / n as f64;
        assert!((5.0..=15.0).contains(&mean), "mean speed {mean:.2} m/s");
        assert!(changes > 0, "some vehicles change lanes");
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
        let cfg = TrafficConfig { frames: 300, ..TrafficConfig::default() };
        assert_eq!(run::<Scan>(&cfg), generate(&cfg));
    }

    #[test]
    fn same_seed_same_traffic() {
        let cfg = TrafficConfig { frames: 50, warmup_s: 5.0, ..TrafficConfig::default() };
        assert_eq!(generate(&cfg), generate(&cfg));
        assert_ne!(generate(&cfg), generate(&TrafficConfig { seed: 2, ..cfg }));
    }
}
