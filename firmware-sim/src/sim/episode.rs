//! One episode: replay traffic, sense, run the firmware, move the ego, and
//! measure what the paper's driving tables report.
//!
//! Metrics of an episode (the evaluation averages them over episodes):
//! * **collision**: the ego rectangle overlapped a vehicle or left the road;
//!   each is blamed on the ego or on the replayed traffic ([`blame`]);
//! * **min distance to cars** [m]: the smallest distance, over the episode,
//!   between the ego's bounding box and any vehicle's box (0 when touching);
//! * **lane deviation** [mm] and [deg]: the mean over ticks of |lateral
//!   distance to the centre of the lane the ego is in| and of |heading|;
//! * **elapsed time** [s]: from the start until the ego's front reaches the
//!   goal (episodes that collide or time out have none);
//! * **lane changes**: how often the lane under the ego's centre changed.

use crate::firmware::{Controller, Mode, SensorFrame, Telemetry, TICK_S};
use crate::sim::ngsim::Recording;
use crate::sim::world::{blame, lane_of, sense, Blame, Ego, Vehicle, EGO_LENGTH_M, GOAL_X_M, START_LANE};
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use std::collections::HashSet;

/// Anything that runs one firmware tick: the real [`Controller`] of any size.
pub trait Firmware {
    /// One tick (see [`Controller::tick`]).
    fn tick(&mut self, frame: Option<&SensorFrame>) -> Telemetry;
}

impl<N: crate::firmware::PolicyNet> Firmware for Controller<'_, N> {
    fn tick(&mut self, frame: Option<&SensorFrame>) -> Telemetry {
        Controller::tick(self, frame)
    }
}

/// The vehicles of one frame as world objects.
pub fn vehicles(rec: &Recording, frame: u32) -> Vec<Vehicle> {
    rec.frame(frame)
        .iter()
        .map(|r| Vehicle {
            id: r.vehicle,
            front_m: r.front_m,
            y_m: r.lateral_m,
            length_m: r.length_m,
            width_m: r.width_m,
            speed_m_s: r.speed_m_s,
        })
        .collect()
}

/// A seeded random `keep` share of the vehicles (by id), e.g. 0.8 for the
/// paper's 80 %-density runs.
pub fn thin(rec: &Recording, keep: f64, seed: u64) -> Recording {
    let mut ids: Vec<u32> = {
        let mut set = HashSet::new();
        if let Some((a, b)) = rec.frame_range() {
            for f in a..=b {
                set.extend(rec.frame(f).iter().map(|r| r.vehicle));
            }
        }
        let mut v: Vec<u32> = set.into_iter().collect();
        v.sort_unstable();
        v
    };
    ids.shuffle(&mut StdRng::seed_from_u64(seed));
    let kept: HashSet<u32> = ids.iter().take((ids.len() as f64 * keep).round() as usize).copied().collect();
    let mut records = Vec::new();
    if let Some((a, b)) = rec.frame_range() {
        for f in a..=b {
            records.extend(rec.frame(f).iter().filter(|r| kept.contains(&r.vehicle)).copied());
        }
    }
    Recording::from_records(records)
}

/// Distance between the ego's bounding box and a vehicle's box [m].
pub fn box_distance(ego: &Ego, car: &Vehicle) -> f32 {
    let (xs, ys): (Vec<f32>, Vec<f32>) = ego.corners().iter().copied().unzip();
    let (ex0, ex1) =
        (xs.iter().copied().fold(f32::INFINITY, f32::min), xs.iter().copied().fold(f32::NEG_INFINITY, f32::max));
    let (ey0, ey1) =
        (ys.iter().copied().fold(f32::INFINITY, f32::min), ys.iter().copied().fold(f32::NEG_INFINITY, f32::max));
    let dx = (car.rear_m() - ex1).max(ex0 - car.front_m).max(0.0);
    let dy = ((car.y_m - car.width_m / 2.0) - ey1).max(ey0 - (car.y_m + car.width_m / 2.0)).max(0.0);
    (dx * dx + dy * dy).sqrt()
}

/// Clear road the start needs ahead of the ego in its lane [m]: at 90 km/h
/// through 10–15 m/s traffic, 40 m is about 3 s to steer around the car ahead.
pub const START_CLEAR_AHEAD_M: f32 = 40.0;
/// Clear road the start needs behind the ego in its lane [m].
pub const START_CLEAR_BEHIND_M: f32 = 10.0;

/// The first frame at or after `frame` where the ego's start spot is clear:
/// no vehicle in the start lane within [`START_CLEAR_AHEAD_M`] ahead of the
/// ego's box or [`START_CLEAR_BEHIND_M`] behind it.
pub fn clear_start(rec: &Recording, frame: u32) -> Option<u32> {
    let (_, last) = rec.frame_range()?;
    let ego = Ego::at_start();
    let clear = |c: &Vehicle| {
        let room = if c.front_m > ego.x_m { START_CLEAR_AHEAD_M } else { START_CLEAR_BEHIND_M };
        !c.occupies(START_LANE) || box_distance(&ego, c) > room
    };
    (frame..=last).find(|&f| vehicles(rec, f).iter().all(clear))
}

/// One tick of the episode, for figures and replays.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// The frame the firmware was given (`None`: a lost frame).
    pub frame: Option<SensorFrame>,
    /// Ego state after the tick.
    pub ego: Ego,
    /// The firmware's telemetry.
    pub telemetry: Telemetry,
}

/// The outcome of one episode.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeResult {
    /// The ego collided (with a vehicle or the road edge).
    pub collided: bool,
    /// Who caused the collision, if there was one.
    pub blame: Option<Blame>,
    /// Time to the goal [s], if reached.
    pub elapsed_s: Option<f32>,
    /// Smallest box distance to any vehicle [m].
    pub min_distance_m: f32,
    /// Mean |lateral deviation| [mm].
    pub lane_dev_mm: f32,
    /// Mean |heading| [deg].
    pub lane_dev_deg: f32,
    /// Lane changes.
    pub lane_changes: u32,
    /// Share of ticks in safe mode.
    pub safe_share: f32,
    /// Ticks whose command was not finite (must be 0).
    pub nan_commands: u32,
    /// Every tick.
    pub steps: Vec<Step>,
}

/// Drives one episode from `start_frame` for at most `max_s` seconds.
pub fn run(rec: &Recording, start_frame: u32, firmware: &mut dyn Firmware, max_s: f32) -> EpisodeResult {
    run_with_sensors(rec, start_frame, firmware, max_s, &mut |f| Some(f))
}

/// [`run`] with the sensor frames passed through `sensors` before the
/// firmware sees them (fault injection: it may alter a frame or drop it).
pub fn run_with_sensors(
    rec: &Recording,
    start_frame: u32,
    firmware: &mut dyn Firmware,
    max_s: f32,
    sensors: &mut dyn FnMut(SensorFrame) -> Option<SensorFrame>,
) -> EpisodeResult {
    let mut ego = Ego::at_start();
    let mut steps = Vec::new();
    let (mut min_d, mut dev_m, mut dev_deg) = (f32::INFINITY, 0.0f32, 0.0f32);
    let (mut changes, mut safe, mut nan) = (0u32, 0u32, 0u32);
    let mut lane = lane_of(ego.y_m);
    let mut collision = None;
    let mut elapsed = None;
    let ticks = (max_s / TICK_S).round() as u32;
    for t in 0..ticks {
        let cars = vehicles(rec, start_frame + t);
        // The sensor's alive counter advances with every new frame.
        let frame = sensors(SensorFrame { counter: t as u8, ..sense(&ego, &cars) });
        let tel = firmware.tick(frame.as_ref());
        let cmd = tel.command;
        if !(cmd.v_m_s.is_finite() && cmd.w_deg_s.is_finite()) {
            nan += 1;
        }
        if tel.mode == Mode::Safe {
            safe += 1;
        }
        let before = ego;
        ego.step(cmd.v_m_s, cmd.w_deg_s, TICK_S);
        let next = vehicles(rec, start_frame + t + 1);
        min_d = next.iter().map(|c| box_distance(&ego, c)).fold(min_d, f32::min);
        dev_m += sense(&ego, &[]).lane_dev_m.abs();
        dev_deg += ego.heading_deg.abs();
        let now = lane_of(ego.y_m);
        if now != lane {
            changes += 1;
            lane = now;
        }
        steps.push(Step { frame, ego, telemetry: tel });
        collision = blame(&before, &ego, &cars, &next);
        if collision.is_some() {
            break;
        }
        if ego.x_m + EGO_LENGTH_M / 2.0 >= GOAL_X_M {
            elapsed = Some((t + 1) as f32 * TICK_S);
            break;
        }
    }
    let n = steps.len().max(1) as f32;
    EpisodeResult {
        collided: collision.is_some(),
        blame: collision,
        elapsed_s: elapsed,
        min_distance_m: min_d,
        lane_dev_mm: dev_m / n * 1000.0,
        lane_dev_deg: dev_deg / n,
        lane_changes: changes,
        safe_share: safe as f32 / n,
        nan_commands: nan,
        steps,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::firmware::Gate;
    use crate::sim::traffic::{generate, TrafficConfig};

    #[test]
    fn safe_mode_drives_an_episode_on_generated_traffic() {
        let rec = generate(&TrafficConfig { frames: 500, ..TrafficConfig::default() });
        let start = clear_start(&rec, 0).expect("a clear start");
        let mut fw = Controller::<mdn_core::Network<7, 4, 4, 1, 2>>::new(None, Gate::AlwaysSafe);
        let r = run(&rec, start, &mut fw, 45.0);
        assert_eq!(r.nan_commands, 0);
        assert_eq!(r.safe_share, 1.0);
        assert!(!r.collided, "safe mode collided: {r:?}");
        assert!(r.elapsed_s.is_some(), "safe mode did not reach the goal in 45 s");
        assert!(r.lane_dev_mm < 50.0 && r.lane_changes == 0);
        assert!(r.min_distance_m.is_finite() && r.min_distance_m >= 0.0);
    }

    #[test]
    fn thinning_keeps_the_share_of_vehicles() {
        let rec = generate(&TrafficConfig { frames: 20, warmup_s: 5.0, ..TrafficConfig::default() });
        let thin80 = thin(&rec, 0.8, 3);
        let count = |r: &Recording| (0..20).map(|f| r.frame(f).len()).sum::<usize>() as f64;
        let share = count(&thin80) / count(&rec);
        assert!((0.7..0.9).contains(&share), "{share}");
        assert_eq!(thin(&rec, 0.8, 3), thin80, "seeded");
    }

    #[test]
    fn box_distance_cases() {
        let ego = Ego { x_m: 100.0, y_m: 5.0, heading_deg: 0.0 };
        let car = |front_m: f32, y_m: f32| Vehicle { id: 1, front_m, y_m, length_m: 4.0, width_m: 2.0, speed_m_s: 0.0 };
        assert!((box_distance(&ego, &car(110.25, 5.0)) - 4.0).abs() < 1e-4, "4 m ahead");
        assert!((box_distance(&ego, &car(100.0, 9.0)) - 2.1).abs() < 1e-4, "2.1 m beside");
        assert_eq!(box_distance(&ego, &car(101.0, 5.5)), 0.0);
    }
}
