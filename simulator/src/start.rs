//! Episode starts by vehicle replacement, the usual practice on NGSIM (as in
//! ngsim_env): a recorded vehicle whose centre crosses the ego's start
//! position is removed from the whole recording, and the ego takes its
//! place — its front, lateral position, heading and speed at that frame.
//!
//! A start is used only if it is valid ([`validate`]); an invalid one is
//! skipped and counted by its [`Invalid`] reason, never run:
//! * the start frame and the whole time limit lie inside the recording, with
//!   no frame missing;
//! * the ego is on the main lanes;
//! * no other vehicle is within [`START_MIN_GAP_M`] of the ego's box;
//! * the ego can brake behind the car ahead: driving one more tick at its
//!   speed and then braking at [`ualfd_controller::DECEL_MAX_M_S2`] leaves at
//!   least [`START_MIN_GAP_M`] ([`ualfd_controller::controller::stopping_gap`],
//!   the same test as the firmware's gates).
//!
//! Start lanes are used in tiers ([`START_LANE_TIERS`]): the paper's lane 3
//! first, then 2 and 4, then 1 and 5, only as far as needed to supply the
//! requested number of episodes. A vehicle is replaced at most once, so no
//! start is used twice.

use crate::ngsim::Recording;
use crate::world::{box_distance, collides, lane_of, sense, vehicles_without, Ego, EGO_LENGTH_M, GOAL_X_M, START_X_M};
use std::collections::{BTreeMap, HashMap, HashSet};
use ualfd_controller::controller::stopping_gap;
use ualfd_controller::frame::MAX_SPEED_M_S;

/// Smallest distance \[m\] between the ego's box and any vehicle's box at the
/// start, and smallest gap left after an emergency stop behind the car ahead.
pub const START_MIN_GAP_M: f32 = 1.0;
/// Largest start heading \[deg\] (NGSIM has no heading: it is taken from the
/// replaced vehicle's motion over the start frame and clamped to this).
pub const MAX_START_HEADING_DEG: f32 = 10.0;
/// Start lanes in the order they are used.
pub const START_LANE_TIERS: [&[u8]; 3] = [&[3], &[2, 4], &[1, 5]];

/// One episode start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Start {
    /// The replaced vehicle (removed from the whole recording).
    pub vehicle: u32,
    /// The start frame.
    pub frame: u32,
    /// Its lane (1 = leftmost).
    pub lane: u8,
    /// The ego at the start frame.
    pub ego: Ego,
}

/// Why a start was skipped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Invalid {
    /// The start frame plus the time limit runs past the recording's end, or
    /// a frame in between is missing.
    RecordingTooShort,
    /// The ego would not be on the main lanes.
    OffRoad,
    /// Another vehicle overlaps or is within [`START_MIN_GAP_M`] of the ego.
    TooClose,
    /// The ego could not brake behind the car ahead.
    CannotBrake,
}

impl Invalid {
    /// A short name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Invalid::RecordingTooShort => "recording too short",
            Invalid::OffRoad => "off the main lanes",
            Invalid::TooClose => "too close to a vehicle",
            Invalid::CannotBrake => "cannot brake behind the car ahead",
        }
    }
}

/// The ego's x \[m\] (centre) at the nominal start: rear on the segment start.
pub fn start_centre_m() -> f32 {
    START_X_M + EGO_LENGTH_M / 2.0
}

/// Every replacement candidate in `lanes`: for each vehicle, the first frame
/// at which its centre crosses the ego's start position ([`start_centre_m`])
/// between two consecutive frames, in a lane of `lanes`. Ordered by frame,
/// then vehicle. Walks the records, never the range of frame numbers.
pub fn crossings(rec: &Recording, lanes: &[u8]) -> Vec<Start> {
    let x0 = start_centre_m();
    // vehicle -> (frame, centre, front, lateral) of its previous record.
    let mut prev: HashMap<u32, (u32, f32, f32, f32)> = HashMap::new();
    let mut done: HashSet<u32> = HashSet::new();
    let mut out = Vec::new();
    for r in rec.records() {
        let centre = r.front_m - r.length_m / 2.0;
        if let Some(&(f, c, front, y)) = prev.get(&r.vehicle) {
            if f + 1 == r.frame && c < x0 && centre >= x0 && lanes.contains(&r.lane) && !done.contains(&r.vehicle) {
                done.insert(r.vehicle);
                let (dx, dy) = (r.front_m - front, r.lateral_m - y);
                let heading = if dx > 0.0 { (-dy).atan2(dx).to_degrees() } else { 0.0 };
                out.push(Start {
                    vehicle: r.vehicle,
                    frame: r.frame,
                    lane: r.lane,
                    ego: Ego {
                        x_m: r.front_m - EGO_LENGTH_M / 2.0,
                        y_m: r.lateral_m,
                        heading_deg: heading.clamp(-MAX_START_HEADING_DEG, MAX_START_HEADING_DEG),
                        speed_m_s: r.speed_m_s.clamp(0.0, MAX_SPEED_M_S),
                    },
                });
            }
        }
        prev.insert(r.vehicle, (r.frame, centre, r.front_m, r.lateral_m));
    }
    out.sort_by_key(|s| (s.frame, s.vehicle));
    out
}

/// Checks a start (see the module docs) for an episode of `ticks` ticks.
///
/// # Errors
/// The first reason it is invalid.
pub fn validate(rec: &Recording, start: &Start, ticks: u32) -> Result<(), Invalid> {
    let last = start.frame.checked_add(ticks).ok_or(Invalid::RecordingTooShort)?;
    if (start.frame..=last).any(|f| rec.frame(f).is_empty()) {
        return Err(Invalid::RecordingTooShort);
    }
    let ego = &start.ego;
    if lane_of(ego.y_m).is_none() || collides(ego, &[]) || ego.x_m + EGO_LENGTH_M / 2.0 >= GOAL_X_M {
        return Err(Invalid::OffRoad);
    }
    let others = vehicles_without(rec, start.frame, Some(start.vehicle));
    if others.iter().any(|c| box_distance(ego, c) < START_MIN_GAP_M) {
        return Err(Invalid::TooClose);
    }
    if stopping_gap(&sense(ego, &others), ego.speed_m_s) < START_MIN_GAP_M {
        return Err(Invalid::CannotBrake);
    }
    Ok(())
}

/// What the start search found, for the report.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StartReport {
    /// Episodes requested.
    pub requested: usize,
    /// Candidates examined (crossings in the lanes searched).
    pub candidates: usize,
    /// Of those, valid.
    pub valid: usize,
    /// Of those, skipped, by reason.
    pub skipped: BTreeMap<Invalid, usize>,
    /// Episodes run (≤ requested).
    pub used: usize,
    /// Distinct (recording, vehicle, frame) among those run (must equal `used`).
    pub distinct: usize,
    /// Start lanes searched.
    pub lanes: Vec<u8>,
    /// Recordings searched.
    pub recordings: usize,
}

impl StartReport {
    /// Adds another report's counts (lanes merged, sorted).
    pub fn merge(&mut self, other: &StartReport) {
        self.candidates += other.candidates;
        self.valid += other.valid;
        for (k, v) in &other.skipped {
            *self.skipped.entry(*k).or_insert(0) += v;
        }
        self.used += other.used;
        self.recordings += other.recordings;
        for l in &other.lanes {
            if !self.lanes.contains(l) {
                self.lanes.push(*l);
            }
        }
        self.lanes.sort_unstable();
    }

    /// Skipped candidates in all.
    pub fn skipped_total(&self) -> usize {
        self.skipped.values().sum()
    }

    /// One line for the report.
    pub fn summary(&self) -> String {
        let skipped: Vec<String> = self.skipped.iter().map(|(k, v)| format!("{v} {}", k.name())).collect();
        let lanes: Vec<String> = self.lanes.iter().map(u8::to_string).collect();
        format!(
            "{} episodes requested, {} run ({} distinct starts); {} candidates in {} recording(s), start lanes {}: {} valid, {} skipped ({})",
            self.requested,
            self.used,
            self.distinct,
            self.candidates,
            self.recordings,
            lanes.join(", "),
            self.valid,
            self.skipped_total(),
            if skipped.is_empty() { "none".to_string() } else { skipped.join(", ") }
        )
    }
}

/// The valid starts of `rec` for episodes of `ticks` ticks, searching the
/// lane tiers in order until at least `wanted` are found (or all tiers are
/// searched); with the counts.
pub fn valid_starts(rec: &Recording, ticks: u32, wanted: usize) -> (Vec<Start>, StartReport) {
    let mut report = StartReport { recordings: 1, ..StartReport::default() };
    let mut valid = Vec::new();
    for tier in START_LANE_TIERS {
        for s in crossings(rec, tier) {
            report.candidates += 1;
            match validate(rec, &s, ticks) {
                Ok(()) => valid.push(s),
                Err(why) => *report.skipped.entry(why).or_insert(0) += 1,
            }
        }
        report.lanes.extend_from_slice(tier);
        if valid.len() >= wanted {
            break;
        }
    }
    report.lanes.sort_unstable();
    report.valid = valid.len();
    valid.sort_by_key(|s| (s.frame, s.vehicle));
    (valid, report)
}

/// `n` of `items` spread evenly over them (all of them if there are fewer),
/// in order.
pub fn spread<T: Clone>(items: &[T], n: usize) -> Vec<T> {
    if items.len() <= n {
        return items.to_vec();
    }
    (0..n).filter_map(|i| items.get(i * items.len() / n).cloned()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ngsim::Record;
    use crate::world::lane_centre_m;

    fn track(vehicle: u32, lane: u8, front0: f32, speed: f32, frames: u32) -> Vec<Record> {
        crate::world::steady_track(vehicle, lane, front0, speed, frames)
    }

    #[test]
    fn the_replaced_vehicle_hands_the_ego_its_place() {
        // Vehicle 1 crosses the start at 10 m/s; its centre passes 215.58 m.
        let rec = Recording::from_records(track(1, 3, 200.0, 10.0, 400));
        let c = crossings(&rec, &[3]);
        assert_eq!(c.len(), 1);
        let s = c[0];
        assert_eq!(s.vehicle, 1);
        let centre = |f: u32| 200.0 + f as f32 - 2.25;
        assert!(centre(s.frame) >= start_centre_m() && centre(s.frame - 1) < start_centre_m());
        assert!((s.ego.x_m + EGO_LENGTH_M / 2.0 - (200.0 + s.frame as f32)).abs() < 1e-3, "fronts aligned");
        assert_eq!((s.ego.speed_m_s, s.ego.heading_deg, s.ego.y_m), (10.0, 0.0, lane_centre_m(3)));
        assert!(crossings(&rec, &[2, 4]).is_empty(), "not in those lanes");
        assert_eq!(validate(&rec, &s, 100), Ok(()));
        assert_eq!(validate(&rec, &s, 1000), Err(Invalid::RecordingTooShort));
        let (v, r) = valid_starts(&rec, 100, 5);
        assert_eq!((v.len(), r.candidates, r.lanes.as_slice()), (1, 1, &[1u8, 2, 3, 4, 5][..]), "all tiers searched");
    }

    #[test]
    fn a_start_inside_or_against_a_car_is_skipped() {
        // A 2 m motorcycle (vehicle 1) with a car 2 m behind it: the 4.5 m ego
        // in the motorcycle's place would reach into the car.
        let mut recs: Vec<Record> =
            track(1, 3, 200.0, 10.0, 300).into_iter().map(|r| Record { length_m: 2.0, ..r }).collect();
        recs.extend(track(2, 3, 196.0, 10.0, 300));
        let rec = Recording::from_records(recs);
        let c = crossings(&rec, &[3]);
        assert_eq!((c[0].vehicle, validate(&rec, &c[0], 100)), (1, Err(Invalid::TooClose)));
        // The car's own crossing is fine: 2 m behind the motorcycle at its speed.
        assert_eq!((c[1].vehicle, validate(&rec, &c[1], 100)), (2, Ok(())));
    }

    #[test]
    fn a_start_that_cannot_brake_behind_a_stopped_car_is_skipped() {
        // Vehicle 1 at 25 m/s, a stopped car 20 m ahead of the start: 25²/16 = 39 m needed.
        let mut recs = track(1, 3, 150.0, 25.0, 300);
        recs.extend(track(2, 3, 245.0, 0.0, 300));
        let rec = Recording::from_records(recs);
        let s = crossings(&rec, &[3])[0];
        assert_eq!(validate(&rec, &s, 100), Err(Invalid::CannotBrake));
        let (v, r) = valid_starts(&rec, 100, 1);
        assert!(v.is_empty());
        assert_eq!(r.skipped.get(&Invalid::CannotBrake), Some(&1));
    }

    #[test]
    fn each_vehicle_is_replaced_once_and_spread_picks_evenly() {
        // A vehicle that jitters back and forth over the start line crosses once.
        let mut recs = track(1, 3, 210.0, 10.0, 300);
        recs[9].front_m = recs[7].front_m; // crosses at frame 8, back at 9, forward again at 10
        let rec = Recording::from_records(recs);
        assert_eq!(crossings(&rec, &[3]).len(), 1);
        assert_eq!(spread(&[0, 1, 2, 3, 4, 5, 6, 7, 8, 9], 3), vec![0, 3, 6]);
        assert_eq!(spread(&[1, 2], 5), vec![1, 2]);
    }

    #[test]
    fn frame_gaps_do_not_make_a_start() {
        // Two records of the same vehicle 1000 frames apart do not "cross".
        let mut recs = track(1, 3, 200.0, 10.0, 10);
        recs.push(Record { frame: 4_000_000_000, front_m: 400.0, ..recs[0] });
        let rec = Recording::from_records(recs);
        assert!(crossings(&rec, &[3]).is_empty());
    }
}
