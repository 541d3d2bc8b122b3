//! The traffic of an episode: the recording without the replaced vehicle,
//! replayed as recorded (the paper's non-reactive replay, the default) or
//! reactive, as Huang et al. (2021) do on NGSIM: a replayed car becomes
//! IDM-controlled once its gap to the ego, or to an already switched car
//! ahead, falls below IDM's desired gap, and stays so for the rest of the
//! episode. A switched car keeps its lateral position (no lane changes); its
//! desired speed is its recorded speed at each frame (its last one once the
//! recording has lost it); its acceleration is limited to
//! `−DECEL_MAX_M_S2 … IDM_ACCEL_M_S2`, so it cannot always avoid a car that
//! cuts in too close.

use crate::ngsim::Recording;
use crate::world::{vehicles_without, Ego, Vehicle, EGO_LENGTH_M, EGO_WIDTH_M, LANES};
use std::collections::BTreeMap;
use ualfd_controller::{DECEL_MAX_M_S2, TICK_S};

/// IDM jam distance s0 \[m\] (Huang et al.).
pub const IDM_JAM_GAP_M: f32 = 1.0;
/// IDM time headway T \[s\].
pub const IDM_HEADWAY_S: f32 = 0.5;
/// IDM maximum acceleration a [m/s²].
pub const IDM_ACCEL_M_S2: f32 = 5.0;
/// IDM comfortable deceleration b [m/s²].
pub const IDM_DECEL_M_S2: f32 = 3.0;
/// Cars further than this behind the ego or a switched car are not checked
/// for switching \[m\] (beyond it no desired gap is reached below 60 m/s).
pub const SWITCH_RANGE_M: f32 = 60.0;
/// The id the ego has when it is a leader of a switched car.
pub const EGO_ID: u32 = u32::MAX;

/// IDM's desired gap s* \[m\] for a car at `v` [m/s] closing at `dv` [m/s].
pub fn desired_gap_m(v: f32, dv: f32) -> f32 {
    IDM_JAM_GAP_M + (v * IDM_HEADWAY_S + v * dv / (2.0 * (IDM_ACCEL_M_S2 * IDM_DECEL_M_S2).sqrt())).max(0.0)
}

/// IDM acceleration [m/s²] at `v` with desired speed `v0` behind `leader`
/// (gap \[m\], speed [m/s]), limited to `−DECEL_MAX_M_S2 … IDM_ACCEL_M_S2`.
pub fn idm_accel(v: f32, v0: f32, leader: Option<(f32, f32)>) -> f32 {
    let free = 1.0 - (v / v0.max(0.1)).powi(4);
    let interaction = leader.map_or(0.0, |(gap, vl)| (desired_gap_m(v, v - vl) / gap.max(0.1)).powi(2));
    (IDM_ACCEL_M_S2 * (free - interaction)).clamp(-DECEL_MAX_M_S2, IDM_ACCEL_M_S2)
}

/// The ego as a vehicle (axis-aligned box at its centre), for the IDM cars.
pub fn ego_vehicle(ego: &Ego) -> Vehicle {
    Vehicle {
        id: EGO_ID,
        front_m: ego.x_m + EGO_LENGTH_M / 2.0,
        y_m: ego.y_m,
        length_m: EGO_LENGTH_M,
        width_m: EGO_WIDTH_M,
        speed_m_s: ego.speed_m_s,
    }
}

fn share_lane(a: &Vehicle, b: &Vehicle) -> bool {
    (1..=LANES).any(|l| a.occupies(l) && b.occupies(l))
}

/// The nearest of `others` ahead of `car` in a lane they share: (it, gap \[m\]).
fn leader<'v>(car: &Vehicle, others: impl Iterator<Item = &'v Vehicle>) -> Option<(&'v Vehicle, f32)> {
    others
        .filter(|o| o.id != car.id && o.front_m > car.front_m && share_lane(car, o))
        .map(|o| (o, o.rear_m() - car.front_m))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// The traffic of one episode.
pub struct Replay<'a> {
    rec: &'a Recording,
    start_frame: u32,
    removed: Option<u32>,
    reactive: bool,
    /// Switched cars: their state and desired speed [m/s].
    switched: BTreeMap<u32, (Vehicle, f32)>,
}

impl<'a> Replay<'a> {
    /// The traffic of `rec` from `start_frame`, without vehicle `removed`.
    pub fn new(rec: &'a Recording, start_frame: u32, removed: Option<u32>, reactive: bool) -> Replay<'a> {
        Replay { rec, start_frame, removed, reactive, switched: BTreeMap::new() }
    }

    /// The vehicles at tick 0.
    pub fn first(&self) -> Vec<Vehicle> {
        vehicles_without(self.rec, self.start_frame, self.removed)
    }

    /// Cars switched to IDM so far.
    pub fn switched(&self) -> usize {
        self.switched.len()
    }

    /// The vehicles at tick `t + 1`, from those at tick `t` (`now`), the ego
    /// at tick `t` (`ego_now`, the switched cars' leader in the step) and
    /// after it (`ego_next`, against which new switches are decided).
    pub fn advance(&mut self, t: u32, now: &[Vehicle], ego_now: &Ego, ego_next: &Ego) -> Vec<Vehicle> {
        let frame = self.start_frame.saturating_add(t + 1);
        let recorded = vehicles_without(self.rec, frame, self.removed);
        // The switched cars step by IDM behind whatever is ahead of them now.
        let ego_now = ego_vehicle(ego_now);
        let ids: Vec<u32> = self.switched.keys().copied().collect();
        let mut stepped = Vec::with_capacity(ids.len());
        for id in ids {
            let Some(&(car, desired)) = self.switched.get(&id) else { continue };
            let desired = recorded.iter().find(|r| r.id == id).map_or(desired, |r| r.speed_m_s);
            let lead = leader(&car, now.iter().chain([&ego_now])).map(|(o, gap)| (gap, o.speed_m_s));
            let speed = (car.speed_m_s + idm_accel(car.speed_m_s, desired, lead) * TICK_S).max(0.0);
            stepped.push((Vehicle { front_m: car.front_m + speed * TICK_S, speed_m_s: speed, ..car }, desired));
        }
        for (car, desired) in stepped {
            self.switched.insert(car.id, (car, desired));
        }
        let mut next: Vec<Vehicle> = recorded.into_iter().filter(|r| !self.switched.contains_key(&r.id)).collect();
        next.extend(self.switched.values().map(|(c, _)| *c));
        if self.reactive {
            self.switch_new(&mut next, ego_next);
        }
        next
    }

    /// Switches every replayed car whose nearest leader is the ego or a
    /// switched car, closer than IDM's desired gap.
    fn switch_new(&mut self, next: &mut [Vehicle], ego_next: &Ego) {
        let ego = ego_vehicle(ego_next);
        let leaders: Vec<Vehicle> = std::iter::once(ego).chain(self.switched.values().map(|(c, _)| *c)).collect();
        let near = |c: &Vehicle| {
            leaders.iter().any(|l| l.front_m > c.front_m && l.rear_m() - c.front_m < SWITCH_RANGE_M && share_lane(c, l))
        };
        let candidates: Vec<usize> =
            (0..next.len()).filter(|&i| !self.switched.contains_key(&next[i].id) && near(&next[i])).collect();
        for i in candidates {
            let car = next[i];
            let Some((lead, gap)) = leader(&car, next.iter().chain([&ego])) else { continue };
            let lead_is_reactive = lead.id == EGO_ID || self.switched.contains_key(&lead.id);
            if lead_is_reactive && gap < desired_gap_m(car.speed_m_s, car.speed_m_s - lead.speed_m_s) {
                self.switched.insert(car.id, (car, car.speed_m_s));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::lane_centre_m;

    fn rec_of(cars: &[(u32, f32, f32)], frames: u32) -> Recording {
        Recording::from_records(
            cars.iter()
                .flat_map(|&(id, front0, speed)| crate::world::steady_track(id, 3, front0, speed, frames))
                .collect(),
        )
    }

    #[test]
    fn idm_law() {
        assert!((desired_gap_m(10.0, 0.0) - 6.0).abs() < 1e-5, "s0 + vT");
        assert_eq!(idm_accel(0.0, 10.0, None), IDM_ACCEL_M_S2);
        assert!(idm_accel(10.0, 10.0, None).abs() < 1e-5, "at the desired speed");
        assert_eq!(idm_accel(20.0, 20.0, Some((1.0, 0.0))), -DECEL_MAX_M_S2, "limited braking");
    }

    #[test]
    fn a_follower_switches_to_idm_and_stops_behind_a_braking_ego() {
        // A replayed car 8 m behind the ego, both at 10 m/s; the ego stops.
        let rec = rec_of(&[(7, 290.0, 10.0)], 300);
        let ego = Ego { x_m: 300.0, y_m: lane_centre_m(3), heading_deg: 0.0, speed_m_s: 10.0 };
        for reactive in [false, true] {
            let mut replay = Replay::new(&rec, 0, None, reactive);
            let mut e = ego;
            let mut cars = replay.first();
            let mut min_gap = f32::INFINITY;
            for t in 0..150 {
                let before = e;
                e.step(0.0, 0.0, TICK_S);
                cars = replay.advance(t, &cars, &before, &e);
                min_gap = min_gap.min(e.x_m - EGO_LENGTH_M / 2.0 - cars[0].front_m);
            }
            if reactive {
                assert_eq!(replay.switched(), 1);
                assert!(min_gap > 0.0, "the IDM car stopped behind the ego: {min_gap}");
                assert!(cars[0].speed_m_s < 0.1);
            } else {
                assert_eq!(replay.switched(), 0);
                assert!(min_gap < 0.0, "the replayed car drives through the ego");
            }
        }
    }

    #[test]
    fn the_replaced_vehicle_is_gone_and_far_cars_are_not_switched() {
        let rec = rec_of(&[(1, 300.0, 10.0), (2, 100.0, 10.0)], 20);
        let replay = Replay::new(&rec, 0, Some(1), true);
        assert_eq!(replay.first().iter().map(|c| c.id).collect::<Vec<_>>(), vec![2]);
        let mut replay = Replay::new(&rec, 0, Some(1), true);
        let ego = Ego { x_m: 297.75, y_m: lane_centre_m(3), heading_deg: 0.0, speed_m_s: 10.0 };
        let cars = replay.first();
        replay.advance(0, &cars, &ego, &ego);
        assert_eq!(replay.switched(), 0, "200 m behind: still replayed");
    }
}
