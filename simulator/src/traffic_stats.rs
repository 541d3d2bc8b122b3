//! Macroscopic statistics of a [`Recording`] over the study area, to compare
//! generated traffic with the real NGSIM US-101 periods: density, Edie's
//! space-mean speed, lane changes per vehicle-km and the share of nearly
//! stopped vehicle-frames.
//!
//! The study area is every record with its front in [0, [`ROAD_LENGTH_M`])
//! on a main lane (1–[`LANES`]); auxiliary and ramp lanes (6–8 in NGSIM)
//! and the generator's upstream/downstream stretches are outside it. Every
//! frame lasts [`FRAME_S`] (NGSIM and the generator record at 10 Hz).

use std::collections::{HashMap, HashSet};
use std::fmt;

use crate::ngsim::Recording;
use crate::world::{LANES, ROAD_LENGTH_M};

/// Duration of one frame \[s\].
pub const FRAME_S: f64 = 0.1;
/// A vehicle-frame slower than this counts as (nearly) stopped [m/s].
pub const SLOW_M_S: f64 = 2.0;
/// Traffic statistics over the study area.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrafficStats {
    /// Mean number of vehicles in the study area per frame, divided by its
    /// length (0.64 km) and the number of main lanes (5) [vehicles/km/lane].
    pub vehicles_per_km_lane: f64,
    /// Edie's space-mean speed: distance travelled in the study area divided
    /// by the time spent in it, summed over all vehicle-frames in the area.
    /// A vehicle-frame stands for one frame ([`FRAME_S`]) at its recorded
    /// speed, so this is the mean recorded speed over those vehicle-frames
    /// [m/s]. NaN if no vehicle-frame is in the area.
    pub space_mean_speed_m_s: f64,
    /// Changes of a vehicle's `lane` between two of its consecutive records
    /// that are both in the study area, per vehicle-km travelled in the area
    /// (the same distance as above) [1/(vehicle·km)]. NaN if no distance was
    /// travelled.
    pub lane_changes_per_vehicle_km: f64,
    /// Share of the vehicle-frames in the study area slower than
    /// [`SLOW_M_S`], a stop-and-go indicator [0–1]. NaN if no vehicle-frame
    /// is in the area.
    pub slow_share: f64,
    /// Frames in the recording (frame numbers with at least one record,
    /// whether or not in the area); the density's denominator.
    pub frames: usize,
    /// Distinct vehicles with at least one record in the study area.
    pub vehicles: usize,
}

impl fmt::Display for TrafficStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:.1} veh/km/lane, {:.2} m/s, {:.3} lane changes/veh-km, {:.1} % below {SLOW_M_S} m/s \
             ({} frames, {} vehicles)",
            self.vehicles_per_km_lane,
            self.space_mean_speed_m_s,
            self.lane_changes_per_vehicle_km,
            100.0 * self.slow_share,
            self.frames,
            self.vehicles
        )
    }
}

/// `true` for a record in the study area.
fn in_area(front_m: f32, lane: u8) -> bool {
    (0.0..ROAD_LENGTH_M).contains(&front_m) && (1..=LANES).contains(&lane)
}

/// [`TrafficStats`] of any recording, generated or real. Walks the frames
/// that exist ([`Recording::frames`]), so gaps in the frame numbers cost
/// nothing and a missing frame counts neither as a frame nor as time; per
/// vehicle it keeps only its previous record (for lane changes).
pub fn measure(rec: &Recording) -> TrafficStats {
    // Per vehicle: was its previous record in the area, and on which lane.
    let mut previous: HashMap<u32, (bool, u8)> = HashMap::new();
    let mut seen = HashSet::new();
    let (mut frames, mut vehicle_frames, mut slow, mut changes) = (0usize, 0usize, 0usize, 0usize);
    let mut speed_sum = 0.0f64;
    for (_, records) in rec.frames() {
        frames += 1;
        for r in records {
            let inside = in_area(r.front_m, r.lane);
            if inside {
                vehicle_frames += 1;
                speed_sum += f64::from(r.speed_m_s);
                slow += usize::from(f64::from(r.speed_m_s) < SLOW_M_S);
                seen.insert(r.vehicle);
            }
            if let Some((was_inside, lane)) = previous.insert(r.vehicle, (inside, r.lane)) {
                changes += usize::from(inside && was_inside && lane != r.lane);
            }
        }
    }
    stats(frames, vehicle_frames, slow, speed_sum, changes, seen.len())
}

fn stats(
    frames: usize,
    vehicle_frames: usize,
    slow: usize,
    speed_sum: f64,
    changes: usize,
    vehicles: usize,
) -> TrafficStats {
    let area_lane_km = f64::from(ROAD_LENGTH_M) / 1000.0 * f64::from(LANES);
    let km = speed_sum * FRAME_S / 1000.0;
    let (n, km_or_nan) = (vehicle_frames as f64, if km > 0.0 { km } else { f64::NAN });
    TrafficStats {
        vehicles_per_km_lane: if frames > 0 { n / frames as f64 / area_lane_km } else { f64::NAN },
        space_mean_speed_m_s: speed_sum / n,
        lane_changes_per_vehicle_km: changes as f64 / km_or_nan,
        slow_share: slow as f64 / n,
        frames,
        vehicles,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ngsim::Record;

    fn rec(vehicle: u32, frame: u32, front_m: f32, speed_m_s: f32, lane: u8) -> Record {
        let first = crate::world::steady_track(vehicle, lane, front_m, speed_m_s, 1)[0];
        Record { frame, ..first }
    }

    #[test]
    fn hand_built_recording_gives_hand_computed_numbers() {
        // Frames 10, 11 and 13 (12 is a gap). In the area: vehicle 1 in all
        // three (lanes 2, 3, 3: one change, at 10, 10 and 1 m/s), vehicle 2
        // in 10 and 11 (lane 4, 20 m/s; at 13 it has left downstream on lane
        // 5, which is no change in the area), vehicle 3 once at 13 (lane 1,
        // 0 m/s; at 11 it was upstream on lane 2: no change counted), and
        // vehicle 4 on the on-ramp (lane 7) never.
        let records = vec![
            rec(1, 10, 100.0, 10.0, 2),
            rec(2, 10, 600.0, 20.0, 4),
            rec(4, 10, 300.0, 15.0, 7),
            rec(1, 11, 101.0, 10.0, 3),
            rec(2, 11, 602.0, 20.0, 4),
            rec(3, 11, -5.0, 3.0, 2),
            rec(1, 13, 103.0, 1.0, 3),
            rec(2, 13, 645.0, 20.0, 5),
            rec(3, 13, 0.0, 0.0, 1),
        ];
        let s = measure(&Recording::from_records(records));
        assert_eq!((s.frames, s.vehicles), (3, 3));
        // 6 vehicle-frames in the area over 3 frames = 2 vehicles over 0.64 km × 5 lanes.
        assert!((s.vehicles_per_km_lane - 2.0 / 3.2).abs() < 1e-12, "{s}");
        // Speeds 10 + 10 + 1 + 20 + 20 + 0 = 61 m/s over 6 vehicle-frames.
        assert!((s.space_mean_speed_m_s - 61.0 / 6.0).abs() < 1e-12, "{s}");
        // 61 m/s × 0.1 s = 6.1 m = 0.0061 vehicle-km, one lane change.
        assert!((s.lane_changes_per_vehicle_km - 1.0 / 0.0061).abs() < 1e-9, "{s}");
        // 1 m/s and 0 m/s are below 2 m/s.
        assert!((s.slow_share - 2.0 / 6.0).abs() < 1e-12, "{s}");
    }

    #[test]
    fn a_real_ngsim_file() {
        let text = include_str!("../tests/data/us101_sample.txt");
        let s = measure(&Recording::from_reader(text.as_bytes()).unwrap());
        // Frames 12–14, all six rows in the area: 2 vehicles a frame on average.
        assert_eq!((s.frames, s.vehicles), (3, 3));
        assert!((s.vehicles_per_km_lane - 2.0 / 3.2).abs() < 1e-12, "{s}");
        // (40 + 40 + 35.5 + 40 + 35.6 + 30) ft/s over 6 vehicle-frames.
        let speed = 221.1 / 6.0 * 0.3048;
        assert!((s.space_mean_speed_m_s - speed).abs() < 1e-5, "{s}");
        assert_eq!((s.lane_changes_per_vehicle_km, s.slow_share), (0.0, 0.0));
    }

    #[test]
    fn empty_and_out_of_area_recordings() {
        let s = measure(&Recording::default());
        assert_eq!((s.frames, s.vehicles), (0, 0));
        assert!(s.vehicles_per_km_lane.is_nan() && s.space_mean_speed_m_s.is_nan());
        let s = measure(&Recording::from_records(vec![rec(1, 0, -10.0, 5.0, 2), rec(1, 1, 700.0, 5.0, 3)]));
        assert_eq!((s.frames, s.vehicles, s.vehicles_per_km_lane), (2, 0, 0.0));
        assert!(s.space_mean_speed_m_s.is_nan() && s.lane_changes_per_vehicle_km.is_nan());
    }

    #[test]
    fn a_span_of_billions_of_frames_costs_two_frames() {
        let r = Recording::from_records(vec![rec(1, 0, 10.0, 5.0, 2), rec(1, u32::MAX, 11.0, 5.0, 3)]);
        let s = measure(&r);
        assert_eq!((s.frames, s.vehicles), (2, 1));
        assert!((s.lane_changes_per_vehicle_km - 1.0 / 0.001).abs() < 1e-9, "{s}");
    }
}
