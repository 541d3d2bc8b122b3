//! One episode: replay traffic, sense, run the firmware, move the ego, and
//! measure what the paper's driving tables report.
//!
//! An episode starts by vehicle replacement ([`crate::start`]) and runs
//! until a collision, the goal, or its time limit ([`time_limit_s`]).
//! Metrics of an episode (the evaluation averages them over episodes):
//! * **collision**: the ego rectangle overlapped a vehicle or left the road;
//!   each is blamed on the ego or on the traffic by the simulator's judge
//!   ([`crate::judge`]), under its default constants and under every
//!   variant of its sensitivity grid;
//! * **min distance to cars** \[m\]: the smallest distance, over the episode,
//!   between the ego's bounding box and any vehicle's box (0 when touching);
//! * **lane deviation** \[mm\] and \[deg\]: the mean over ticks of |lateral
//!   distance to the centre of the lane the ego is in| and of |heading|;
//! * **elapsed time** \[s\]: from the start until the ego's front reaches the
//!   goal (episodes that collide or time out have none);
//! * **time-out**: neither a collision nor the goal within the limit;
//! * **lane changes**: how often the lane under the ego's centre changed.

use crate::judge::{Blame, Contact, Judge, PRIMARY};
use crate::ngsim::Recording;
use crate::reactive::Replay;
use crate::start::Start;
use crate::world::{box_distance, lane_of, sense, Ego, Vehicle, EGO_LENGTH_M, GOAL_X_M, START_X_M};
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use std::collections::HashSet;
use ualfd_controller::{Controller, Mode, Reason, SensorFrame, Telemetry, TICK_S};

/// Shortest time limit of an episode \[s\].
pub const MIN_TIME_LIMIT_S: f32 = 60.0;
/// Longest time limit of an episode \[s\] (traffic at a standstill).
pub const MAX_TIME_LIMIT_S: f32 = 300.0;

/// The time limit \[s\] for traffic whose space-mean speed is
/// `mean_speed_m_s`: three times the time the segment takes at that speed,
/// within [`MIN_TIME_LIMIT_S`] … [`MAX_TIME_LIMIT_S`].
pub fn time_limit_s(mean_speed_m_s: f64) -> f32 {
    let t = 3.0 * f64::from(GOAL_X_M - START_X_M) / mean_speed_m_s;
    if t.is_finite() && t > 0.0 {
        (t as f32).clamp(MIN_TIME_LIMIT_S, MAX_TIME_LIMIT_S)
    } else {
        MAX_TIME_LIMIT_S
    }
}

/// Ticks of an episode of `limit_s` seconds.
pub fn limit_ticks(limit_s: f32) -> u32 {
    (limit_s / TICK_S).round() as u32
}

/// Anything that runs one firmware tick: the real [`Controller`] of any size.
pub trait Firmware {
    /// One tick (see [`Controller::tick`]).
    fn tick(&mut self, frame: Option<&SensorFrame>) -> Telemetry;
}

impl<N: ualfd_controller::PolicyNet> Firmware for Controller<'_, N> {
    fn tick(&mut self, frame: Option<&SensorFrame>) -> Telemetry {
        Controller::tick(self, frame)
    }
}

/// A seeded random `keep` share of the vehicles (by id), e.g. 0.8 for the
/// paper's 80 %-density runs. Walks the records, not the frame numbers.
pub fn thin(rec: &Recording, keep: f64, seed: u64) -> Recording {
    let mut ids: Vec<u32> = rec.records().iter().map(|r| r.vehicle).collect::<HashSet<_>>().into_iter().collect();
    ids.sort_unstable();
    ids.shuffle(&mut StdRng::seed_from_u64(seed));
    let kept: HashSet<u32> = ids.iter().take((ids.len() as f64 * keep).round() as usize).copied().collect();
    Recording::from_records(rec.records().iter().filter(|r| kept.contains(&r.vehicle)).copied().collect())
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

/// Shares of ticks in safe mode by why, grouped as the studies report them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SafeReasons {
    /// The gap gate ([`Reason::FrontGap`]).
    pub gap: f64,
    /// The hold after a safe tick ([`Reason::Hold`]).
    pub hold: f64,
    /// The variance gate ([`Reason::Uncertain`]).
    pub variance: f64,
    /// A lost, non-finite, out-of-range or stale frame.
    pub sensor: f64,
    /// Safe Mode itself, no network, or an inference error.
    pub other: f64,
}

impl SafeReasons {
    /// Counts one safe tick of `reason` (learned ticks are not counted).
    pub fn count(&mut self, reason: Reason) {
        let slot = match reason {
            Reason::Confident => return,
            Reason::FrontGap => &mut self.gap,
            Reason::Hold => &mut self.hold,
            Reason::Uncertain => &mut self.variance,
            Reason::NonFiniteSensor
            | Reason::OutOfRangeSensor
            | Reason::LostFrame
            | Reason::StaleFrame
            | Reason::ImplausibleGap
            | Reason::ImplausibleLaneDev
            | Reason::CounterJump => &mut self.sensor,
            Reason::SafePolicy | Reason::NoNetwork | Reason::InferenceError => &mut self.other,
        };
        *slot += 1.0;
    }

    /// Every share multiplied by `f`.
    pub fn scaled(self, f: f64) -> SafeReasons {
        SafeReasons {
            gap: self.gap * f,
            hold: self.hold * f,
            variance: self.variance * f,
            sensor: self.sensor * f,
            other: self.other * f,
        }
    }

    /// The sum of the shares of `self` and `o`.
    pub fn plus(self, o: SafeReasons) -> SafeReasons {
        SafeReasons {
            gap: self.gap + o.gap,
            hold: self.hold + o.hold,
            variance: self.variance + o.variance,
            sensor: self.sensor + o.sensor,
            other: self.other + o.other,
        }
    }
}

/// The outcome of one episode.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeResult {
    /// The ego collided (with a vehicle or the road edge).
    pub collided: bool,
    /// Who was at fault, if there was a collision (the judge's default
    /// constants).
    pub blame: Option<Blame>,
    /// What kind of contact it was (the judge's default constants).
    pub contact: Option<Contact>,
    /// The kind under every variant of the judge's sensitivity grid
    /// ([`crate::judge::sensitivity_grid`]); empty without a collision.
    pub contact_by_variant: Vec<Contact>,
    /// The tick (0-based) at whose end the collision happened.
    pub collision_tick: Option<usize>,
    /// Ticks driven: to the goal, the collision or the time limit (kept
    /// when the evaluation drops [`EpisodeResult::steps`]).
    pub ticks: usize,
    /// Time to the goal \[s\], if reached.
    pub elapsed_s: Option<f32>,
    /// Neither collided nor reached the goal within the time limit.
    pub timed_out: bool,
    /// Smallest box distance to any vehicle \[m\].
    pub min_distance_m: f32,
    /// Mean |lateral deviation| \[mm\].
    pub lane_dev_mm: f32,
    /// Mean |heading| \[deg\].
    pub lane_dev_deg: f32,
    /// Lane changes.
    pub lane_changes: u32,
    /// Share of ticks in safe mode.
    pub safe_share: f32,
    /// The same by reason (the shares add up to `safe_share`).
    pub safe_by_reason: SafeReasons,
    /// Ticks whose command was not finite (must be 0).
    pub nan_commands: u32,
    /// Replayed cars that became IDM-controlled (reactive mode).
    pub switched_cars: usize,
    /// Every tick.
    pub steps: Vec<Step>,
    /// The vehicles at every tick (after it), if the scene asked for them.
    pub traffic: Vec<Vec<Vehicle>>,
}

/// What an episode drives in.
#[derive(Clone, Copy, Debug)]
pub struct Scene<'a> {
    /// The traffic recording.
    pub rec: &'a Recording,
    /// The start (the replaced vehicle is removed from the recording).
    pub start: Start,
    /// Time limit \[s\].
    pub limit_s: f32,
    /// Replayed cars become IDM-controlled near the ego ([`crate::reactive`]).
    pub reactive: bool,
    /// Keep every tick's vehicles in [`EpisodeResult::traffic`] (for figures).
    pub keep_traffic: bool,
}

/// Drives one episode.
pub fn run(scene: &Scene<'_>, firmware: &mut dyn Firmware) -> EpisodeResult {
    run_with_sensors(scene, firmware, &mut |f| Some(f))
}

/// [`run`] with the sensor frames passed through `sensors` before the
/// firmware sees them (fault injection: it may alter a frame or drop it).
pub fn run_with_sensors(
    scene: &Scene<'_>,
    firmware: &mut dyn Firmware,
    sensors: &mut dyn FnMut(SensorFrame) -> Option<SensorFrame>,
) -> EpisodeResult {
    let mut ego = scene.start.ego;
    let mut replay = Replay::new(scene.rec, scene.start.frame, Some(scene.start.vehicle), scene.reactive);
    let mut judge = Judge::with_sensitivity(TICK_S);
    let mut steps = Vec::new();
    let mut traffic = Vec::new();
    let (mut min_d, mut dev_m, mut dev_deg) = (f32::INFINITY, 0.0f32, 0.0f32);
    let (mut changes, mut safe, mut nan) = (0u32, 0u32, 0u32);
    let mut by_reason = SafeReasons::default();
    let mut lane = lane_of(ego.y_m);
    let mut collision = None;
    let mut elapsed = None;
    let mut cars = replay.first();
    for t in 0..limit_ticks(scene.limit_s) {
        // The sensor's alive counter advances with every new frame.
        let frame = sensors(SensorFrame { counter: t as u8, ..sense(&ego, &cars) });
        let tel = firmware.tick(frame.as_ref());
        let cmd = tel.command;
        if !(cmd.v_m_s.is_finite() && cmd.w_deg_s.is_finite()) {
            nan += 1;
        }
        if tel.mode == Mode::Safe {
            safe += 1;
            by_reason.count(tel.reason);
        }
        let before = ego;
        ego.step(cmd.v_m_s, cmd.w_deg_s, TICK_S);
        let next = replay.advance(t, &cars, &before, &ego);
        judge.observe(&before, &ego, &cars, &next);
        min_d = next.iter().map(|c| box_distance(&ego, c)).fold(min_d, f32::min);
        dev_m += sense(&ego, &[]).lane_dev_m.abs();
        dev_deg += ego.heading_deg.abs();
        let now = lane_of(ego.y_m);
        if now != lane {
            changes += 1;
            lane = now;
        }
        steps.push(Step { frame, ego, telemetry: tel });
        collision = judge.contact(&before, &ego, &cars, &next);
        if scene.keep_traffic {
            traffic.push(next.clone());
        }
        cars = next;
        if collision.is_some() {
            break;
        }
        if ego.x_m + EGO_LENGTH_M / 2.0 >= GOAL_X_M {
            elapsed = Some((t + 1) as f32 * TICK_S);
            break;
        }
    }
    let n = steps.len().max(1) as f32;
    let contact = collision.as_ref().and_then(|c| c.get(PRIMARY).copied());
    EpisodeResult {
        collided: contact.is_some(),
        blame: contact.map(Contact::blame),
        contact,
        contact_by_variant: collision.unwrap_or_default(),
        collision_tick: contact.map(|_| steps.len() - 1),
        ticks: steps.len(),
        elapsed_s: elapsed,
        timed_out: contact.is_none() && elapsed.is_none(),
        min_distance_m: min_d,
        lane_dev_mm: dev_m / n * 1000.0,
        lane_dev_deg: dev_deg / n,
        lane_changes: changes,
        safe_share: safe as f32 / n,
        safe_by_reason: by_reason.scaled(1.0 / f64::from(n)),
        nan_commands: nan,
        switched_cars: replay.switched(),
        steps,
        traffic,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::start::valid_starts;
    use crate::traffic::{generate, TrafficConfig};
    use ualfd_controller::Gate;

    #[test]
    fn safe_mode_drives_an_episode_on_generated_traffic() {
        let rec = generate(&TrafficConfig { frames: 900, ..TrafficConfig::default() });
        let (starts, _) = valid_starts(&rec, limit_ticks(60.0), 1);
        let start = *starts.first().expect("a valid start");
        for reactive in [false, true] {
            let mut fw = Controller::<mdn_core::Network<7, 4, 4, 1, 2>>::new(None, Gate::AlwaysSafe);
            let scene = Scene { rec: &rec, start, limit_s: 60.0, reactive, keep_traffic: true };
            let r = run(&scene, &mut fw);
            assert_eq!(r.nan_commands, 0);
            assert_eq!(r.safe_share, 1.0);
            assert!(r.collision_tick != Some(0), "a valid start never collides at once");
            assert_eq!(r.traffic.len(), r.steps.len());
            assert_eq!(r.ticks, r.steps.len());
            assert!(r.traffic[0].iter().all(|c| c.id != start.vehicle), "the replaced vehicle is gone");
            assert!(r.min_distance_m.is_finite() && r.min_distance_m >= 0.0);
            assert!(r.elapsed_s.is_some() || r.collided || r.timed_out);
        }
    }

    #[test]
    fn time_limit_from_the_traffic_speed() {
        assert_eq!(time_limit_s(14.4), MIN_TIME_LIMIT_S, "3 × 213 m / 14.4 m/s = 44 s → 60 s");
        assert!((time_limit_s(5.0) - 128.0).abs() < 0.1, "3 × 213.3 m / 5 m/s");
        assert_eq!(time_limit_s(0.0), MAX_TIME_LIMIT_S);
        assert_eq!(time_limit_s(f64::NAN), MAX_TIME_LIMIT_S);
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
}
