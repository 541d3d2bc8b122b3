//! The road, the ego car and its sensors.
//!
//! Coordinates: `x` \[m\] along the road (direction of travel), `y` \[m\] across
//! it from the left edge, increasing to the right (as NGSIM's `Local_X`).
//! Headings are relative to the road in degrees, counter-clockwise positive
//! (= turned left, towards smaller `y`).
//!
//! The road models the US-101 study area: [`ROAD_LENGTH_M`] = 640 m of
//! [`LANES`] = 5 lanes of 12 ft, split into three equal segments. The ego
//! starts at the start of the third lane of the second segment
//! ([`START_X_M`]); its goal is the start of the third ([`GOAL_X_M`]).

use crate::ngsim::{Record, Recording};
use ualfd_controller::unicycle::{Pose, Trig};
use ualfd_controller::{SensorFrame, ACCEL_MAX_M_S2, CRUISE_SPEED_M_S, DECEL_MAX_M_S2, SENSING_RANGE_M};

/// Lane width: 12 ft \[m\].
pub const LANE_WIDTH_M: f32 = ualfd_controller::LANE_WIDTH_M;
/// Main lanes.
pub const LANES: u8 = 5;
/// Length of the study area \[m\].
pub const ROAD_LENGTH_M: f32 = 640.0;
/// Start of the second segment: where the ego starts \[m\].
pub const START_X_M: f32 = ROAD_LENGTH_M / 3.0;
/// Start of the third segment: the goal \[m\].
pub const GOAL_X_M: f32 = 2.0 * ROAD_LENGTH_M / 3.0;
/// The ego's start lane (1 = leftmost).
pub const START_LANE: u8 = 3;
/// Ego size \[m\].
pub const EGO_LENGTH_M: f32 = 4.5;
/// Ego width \[m\].
pub const EGO_WIDTH_M: f32 = 1.8;

/// Centre `y` of lane `lane` (1-based) \[m\].
pub fn lane_centre_m(lane: u8) -> f32 {
    (f32::from(lane) - 0.5) * LANE_WIDTH_M
}

/// A 4.5 m × 1.8 m car at a constant `speed_m_s` [m/s] in the centre of
/// `lane`, its front at `front0_m` \[m\] in frame 0, for `frames` frames: the
/// building block of hand-made recordings in tests and examples.
pub fn steady_track(vehicle: u32, lane: u8, front0_m: f32, speed_m_s: f32, frames: u32) -> Vec<Record> {
    (0..frames)
        .map(|f| Record {
            vehicle,
            frame: f,
            lateral_m: lane_centre_m(lane),
            front_m: front0_m + speed_m_s * 0.1 * f as f32,
            length_m: 4.5,
            width_m: 1.8,
            class: 2,
            speed_m_s,
            accel_m_s2: 0.0,
            lane,
        })
        .collect()
}

/// The lane (1-based) a lateral position lies in, if on the road.
pub fn lane_of(y_m: f32) -> Option<u8> {
    let l = (y_m / LANE_WIDTH_M).floor();
    (0.0..f32::from(LANES)).contains(&l).then(|| l as u8 + 1)
}

/// Another vehicle at one instant, axis-aligned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vehicle {
    /// Id (NGSIM `Vehicle_ID`).
    pub id: u32,
    /// Longitudinal position of its front \[m\].
    pub front_m: f32,
    /// Lateral position of its centre \[m\].
    pub y_m: f32,
    /// Length \[m\].
    pub length_m: f32,
    /// Width \[m\].
    pub width_m: f32,
    /// Speed [m/s].
    pub speed_m_s: f32,
}

/// How far a vehicle's side must reach into a lane for it to count as in
/// that lane \[m\]. A car changing lanes is seen in both lanes as soon as it
/// crosses the marking by this much, as a radar tracking the lane corridor
/// would see it; a car centred in its lane reaches no neighbour.
pub const INTRUSION_M: f32 = 0.3;

impl Vehicle {
    /// Longitudinal position of its rear \[m\].
    pub fn rear_m(&self) -> f32 {
        self.front_m - self.length_m
    }

    /// Whether its body reaches more than [`INTRUSION_M`] into `lane`.
    pub fn occupies(&self, lane: u8) -> bool {
        let reach = LANE_WIDTH_M / 2.0 + self.width_m / 2.0 - INTRUSION_M;
        (1..=LANES).contains(&lane) && (self.y_m - lane_centre_m(lane)).abs() < reach
    }
}

/// The sine and cosine the simulator has always moved the ego with: the
/// host's (`f32::sin`, `f32::cos`, glibc's on Linux). They differ from the
/// controller's libm ones in the last bit for about one angle in 1 300, so
/// taking libm's here would move the recorded drives and reports.
#[derive(Clone, Copy, Debug)]
pub enum HostTrig {}

impl Trig for HostTrig {
    fn sin(x: f32) -> f32 {
        x.sin()
    }
    fn cos(x: f32) -> f32 {
        x.cos()
    }
}

/// The ego car: a unicycle whose reference point is its centre, with a
/// speed that follows the command within the car's limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ego {
    /// Longitudinal position of the centre \[m\].
    pub x_m: f32,
    /// Lateral position of the centre \[m\].
    pub y_m: f32,
    /// Heading relative to the road \[deg\], positive = left.
    pub heading_deg: f32,
    /// Speed [m/s], ≥ 0.
    pub speed_m_s: f32,
}

impl Ego {
    /// The nominal start (tests, figures): centre of lane 3, rear on the
    /// segment start, straight, at the cruise speed. Episodes start by
    /// vehicle replacement instead ([`crate::start`]).
    pub fn at_start() -> Ego {
        Ego {
            x_m: START_X_M + EGO_LENGTH_M / 2.0,
            y_m: lane_centre_m(START_LANE),
            heading_deg: 0.0,
            speed_m_s: CRUISE_SPEED_M_S,
        }
    }

    /// Integrates the command `v` [m/s] and `w` [deg/s] over `dt` \[s\]: the
    /// speed moves towards `v` by at most [`ACCEL_MAX_M_S2`]·dt up and
    /// [`DECEL_MAX_M_S2`]·dt down (never below 0), then the heading and the
    /// position take the controller's unicycle step ([`Pose::step`]) at that
    /// speed, with the host's sine and cosine ([`HostTrig`]).
    pub fn step(&mut self, v_m_s: f32, w_deg_s: f32, dt_s: f32) {
        let lo = (self.speed_m_s - DECEL_MAX_M_S2 * dt_s).max(0.0);
        let hi = self.speed_m_s + ACCEL_MAX_M_S2 * dt_s;
        self.speed_m_s = if v_m_s.is_finite() { v_m_s.clamp(lo, hi) } else { lo };
        let mut pose = Pose { x_m: self.x_m, y_m: self.y_m, heading_deg: self.heading_deg };
        pose.step::<HostTrig>(self.speed_m_s, w_deg_s, dt_s);
        (self.x_m, self.y_m, self.heading_deg) = (pose.x_m, pose.y_m, pose.heading_deg);
    }

    /// Lateral extent of the body \[m\]: smallest and largest `y` of its corners.
    pub fn y_extent(&self) -> (f32, f32) {
        self.corners().iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &(_, y)| (lo.min(y), hi.max(y)))
    }

    /// Whether its body reaches more than [`INTRUSION_M`] into `lane`, by
    /// the same rule as [`Vehicle::occupies`].
    pub fn occupies(&self, lane: u8) -> bool {
        let (lo, hi) = self.y_extent();
        let (l0, l1) = ((f32::from(lane) - 1.0) * LANE_WIDTH_M, f32::from(lane) * LANE_WIDTH_M);
        (1..=LANES).contains(&lane) && hi.min(l1) - lo.max(l0) > INTRUSION_M
    }

    /// Whether `car` is in one of the ego's own lanes: a lane its body
    /// occupies or the lane under its centre.
    pub fn shares_lane_with(&self, car: &Vehicle) -> bool {
        let centre = lane_of(self.y_m);
        (1..=LANES).any(|l| (self.occupies(l) || Some(l) == centre) && car.occupies(l))
    }

    /// Whether its body is in more than one lane.
    pub fn straddles(&self) -> bool {
        (1..=LANES).filter(|&l| self.occupies(l)).count() > 1
    }

    /// Front and rear bumper `x` \[m\] (along the road, ignoring the small heading).
    fn front_rear(&self) -> (f32, f32) {
        (self.x_m + EGO_LENGTH_M / 2.0, self.x_m - EGO_LENGTH_M / 2.0)
    }

    /// The four corners of the ego rectangle.
    pub fn corners(&self) -> [(f32, f32); 4] {
        let th = self.heading_deg.to_radians();
        let (c, s) = (th.cos(), th.sin());
        let (hl, hw) = (EGO_LENGTH_M / 2.0, EGO_WIDTH_M / 2.0);
        // Body axes: forward (c, −s) in (x, y); left (−s, −c).
        [(hl, hw), (hl, -hw), (-hl, -hw), (-hl, hw)].map(|(f, l)| (self.x_m + f * c - l * s, self.y_m - f * s - l * c))
    }
}

/// The seven features and the safe controller's inputs for `ego` among `cars`
/// (alive counter 0: the episode stamps each tick's frame).
///
/// The own-lane gaps (`dF_C`, `dB_C`) and the speeds of those cars cover
/// every lane the ego's body occupies ([`Ego::occupies`]), so a car in the
/// lane the ego is moving into is sensed before the ego's centre crosses
/// the marking. The left and right gaps are of the lanes beside the lane
/// under the ego's centre. A car counts as ahead when its front is ahead of
/// the ego's front.
pub fn sense(ego: &Ego, cars: &[Vehicle]) -> SensorFrame {
    let lane = lane_of(ego.y_m);
    let (front, rear) = ego.front_rear();
    let mut front_m = [SENSING_RANGE_M; 3];
    let mut back_m = [SENSING_RANGE_M; 3];
    let mut speeds: [Option<(f32, f32)>; 2] = [None, None];
    for (slot, offset) in [-1i8, 0, 1].into_iter().enumerate() {
        let target = lane.and_then(|l| l.checked_add_signed(offset)).filter(|&l| (1..=LANES).contains(&l));
        let Some(target) = target else {
            front_m[slot] = 0.0;
            back_m[slot] = 0.0;
            continue;
        };
        let in_slot = |c: &Vehicle| if offset == 0 { ego.shares_lane_with(c) } else { c.occupies(target) };
        for car in cars.iter().filter(|c| in_slot(c)) {
            let ahead = car.rear_m() - front;
            let behind = rear - car.front_m;
            if car.front_m > front && ahead < front_m[slot] {
                front_m[slot] = ahead.max(0.0);
                if offset == 0 {
                    speeds[0] = Some((ahead, car.speed_m_s));
                }
            }
            if car.front_m <= front && behind < back_m[slot] {
                back_m[slot] = behind.max(0.0);
                if offset == 0 {
                    speeds[1] = Some((behind, car.speed_m_s));
                }
            }
        }
    }
    let lane_dev_m = lane.map_or(0.0, |l| ego.y_m - lane_centre_m(l));
    SensorFrame {
        front_m,
        back_m,
        lane_dev_m,
        heading_dev_deg: ego.heading_deg,
        speed_front_m_s: speeds[0].filter(|(g, _)| *g < SENSING_RANGE_M).map(|(_, v)| v),
        speed_back_m_s: speeds[1].filter(|(g, _)| *g < SENSING_RANGE_M).map(|(_, v)| v),
        ego_speed_m_s: ego.speed_m_s,
        counter: 0,
    }
}

/// The nearest car ahead of the ego (front beyond its front) in a lane its
/// body occupies, as the own-lane slot of [`sense`] finds it.
pub fn leader<'c>(ego: &Ego, cars: &'c [Vehicle]) -> Option<&'c Vehicle> {
    let (front, _) = ego.front_rear();
    cars.iter()
        .filter(|c| c.front_m > front && ego.shares_lane_with(c))
        .min_by(|a, b| a.rear_m().total_cmp(&b.rear_m()))
}

/// Separating-axis test of the ego rectangle against an axis-aligned car.
pub fn overlaps(ego: &Ego, car: &Vehicle) -> bool {
    let corners = ego.corners();
    let (cx0, cx1) = (car.rear_m(), car.front_m);
    let (cy0, cy1) = (car.y_m - car.width_m / 2.0, car.y_m + car.width_m / 2.0);
    let car_corners = [(cx0, cy0), (cx1, cy0), (cx1, cy1), (cx0, cy1)];
    let th = ego.heading_deg.to_radians();
    let axes = [(1.0, 0.0), (0.0, 1.0), (th.cos(), -th.sin()), (-th.sin(), -th.cos())];
    axes.iter().all(|&(ax, ay)| {
        let project = |pts: &[(f32, f32)]| {
            pts.iter()
                .map(|&(x, y)| x * ax + y * ay)
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| (lo.min(p), hi.max(p)))
        };
        let (a0, a1) = project(&corners);
        let (b0, b1) = project(&car_corners);
        a0 < b1 && b0 < a1
    })
}

/// Collision: the ego rectangle overlaps a car, or a corner leaves the paved lanes.
pub fn collides(ego: &Ego, cars: &[Vehicle]) -> bool {
    let road = f32::from(LANES) * LANE_WIDTH_M;
    ego.corners().iter().any(|&(_, y)| !(0.0..=road).contains(&y)) || cars.iter().any(|c| overlaps(ego, c))
}

/// The vehicles of one frame as world objects, without vehicle `removed`.
pub fn vehicles_without(rec: &Recording, frame: u32, removed: Option<u32>) -> Vec<Vehicle> {
    rec.frame(frame)
        .iter()
        .filter(|r| Some(r.vehicle) != removed)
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

/// Distance between the ego's bounding box and a vehicle's box \[m\].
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

#[cfg(test)]
mod tests {
    use super::*;

    fn car(id: u32, lane: u8, front_m: f32, speed: f32) -> Vehicle {
        Vehicle { id, front_m, y_m: lane_centre_m(lane), length_m: 4.0, width_m: 1.8, speed_m_s: speed }
    }

    fn ego_in(lane: u8) -> Ego {
        Ego { x_m: 300.0, y_m: lane_centre_m(lane), heading_deg: 0.0, speed_m_s: 25.0 }
    }

    #[test]
    fn a_car_ahead_in_each_lane() {
        let ego = ego_in(3); // front bumper at 302.25
        let cars = [car(1, 2, 320.0, 9.0), car(2, 3, 312.25, 7.0), car(3, 4, 340.0, 11.0)];
        let f = sense(&ego, &cars);
        assert_eq!(f.front_m, [13.75, 6.0, 33.75]);
        assert_eq!(f.back_m, [SENSING_RANGE_M; 3]);
        assert_eq!(f.speed_front_m_s, Some(7.0));
        assert_eq!(f.speed_back_m_s, None);
        assert_eq!(f.lane_dev_m, 0.0);
    }

    #[test]
    fn cars_behind_and_the_closest_one_wins() {
        let ego = ego_in(3); // rear bumper at 297.75
        let cars = [car(1, 3, 290.0, 5.0), car(2, 3, 280.0, 6.0), car(3, 2, 295.0, 4.0)];
        let f = sense(&ego, &cars);
        assert_eq!(f.back_m[1], 7.75);
        assert_eq!(f.back_m[0], 2.75);
        assert_eq!(f.speed_back_m_s, Some(5.0));
    }

    #[test]
    fn missing_lanes_read_zero_and_empty_lanes_the_range() {
        let f = sense(&ego_in(1), &[]);
        assert_eq!(f.front_m, [0.0, SENSING_RANGE_M, SENSING_RANGE_M]);
        assert_eq!(f.back_m, [0.0, SENSING_RANGE_M, SENSING_RANGE_M]);
        let f = sense(&ego_in(5), &[]);
        assert_eq!(f.front_m[2], 0.0);
        // A car beyond the range is not seen.
        let f = sense(&ego_in(3), &[car(1, 3, 400.0, 5.0)]);
        assert_eq!(f.front_m[1], SENSING_RANGE_M);
        assert_eq!(f.speed_front_m_s, None);
    }

    #[test]
    fn a_car_changing_lanes_is_seen_in_both() {
        let ego = ego_in(3);
        let mut cutting_in = car(1, 4, 310.25, 7.0);
        assert_eq!(sense(&ego, &[cutting_in]).front_m, [SENSING_RANGE_M, SENSING_RANGE_M, 4.0]);
        // Its left side 0.5 m over the marking: it is ahead in our lane too.
        cutting_in.y_m -= LANE_WIDTH_M / 2.0 - cutting_in.width_m / 2.0 + 0.5;
        let f = sense(&ego, &[cutting_in]);
        assert_eq!(f.front_m, [SENSING_RANGE_M, 4.0, 4.0]);
        assert_eq!(f.speed_front_m_s, Some(7.0));
    }

    #[test]
    fn lateral_deviation_sign() {
        let mut ego = ego_in(3);
        ego.y_m += 0.4;
        assert!((sense(&ego, &[]).lane_dev_m - 0.4).abs() < 1e-5, "right of centre is positive");
    }

    #[test]
    fn unicycle_turns_left_towards_smaller_y() {
        let mut ego = ego_in(3);
        let y0 = ego.y_m;
        ego.step(25.0, 10.0, 0.1);
        assert_eq!(ego.heading_deg, 1.0);
        assert!(ego.y_m < y0 && ego.x_m > 300.0);
    }

    #[test]
    fn collision_detection() {
        let ego = ego_in(3);
        assert!(!collides(&ego, &[]));
        assert!(collides(&ego, &[car(1, 3, 303.0, 5.0)]), "rear of the car at 299 inside the ego");
        assert!(!collides(&ego, &[car(1, 3, 306.5, 5.0)]), "rear at 302.5, 0.25 m ahead");
        assert!(!collides(&ego, &[car(1, 4, 301.0, 5.0)]), "beside, in the next lane");
        // Turned 30° towards the car beside it: the front corner reaches it.
        let turned = Ego { heading_deg: -30.0, ..ego };
        let beside = Vehicle { y_m: ego.y_m + 2.2, ..car(1, 4, 304.0, 5.0) };
        assert!(!collides(&ego, &[beside]) && collides(&turned, &[beside]));
        // Leaving the road.
        assert!(collides(&Ego { y_m: 0.5, ..ego }, &[]));
        assert!(collides(&Ego { y_m: 5.0 * LANE_WIDTH_M - 0.5, ..ego }, &[]));
        assert!(!collides(&ego_in(1), &[]) && !collides(&ego_in(5), &[]));
    }

    #[test]
    fn the_car_accelerates_and_brakes_within_its_limits() {
        let mut e = Ego { speed_m_s: 10.0, ..ego_in(3) };
        e.step(25.0, 0.0, 0.1);
        assert!((e.speed_m_s - 10.3).abs() < 1e-5);
        e.step(0.0, 0.0, 0.1);
        assert!((e.speed_m_s - 9.5).abs() < 1e-5);
        e.step(f32::NAN, 0.0, 0.1);
        assert!((e.speed_m_s - 8.7).abs() < 1e-5, "a non-finite command brakes");
        let mut slow = Ego { speed_m_s: 0.3, ..ego_in(3) };
        slow.step(0.0, 0.0, 0.1);
        assert_eq!(slow.speed_m_s, 0.0, "never backwards");
    }

    #[test]
    fn cars_are_sensed_in_every_lane_the_body_occupies() {
        // 0.57 m into lane 4, centre still in lane 3.
        let ego = Ego { y_m: lane_centre_m(3) + 1.5, ..ego_in(3) };
        assert!(ego.occupies(3) && ego.occupies(4) && !ego.occupies(2));
        let in_4 = [car(1, 4, 297.0, 20.0)]; // 0.75 m behind the ego's rear, in lane 4
        let f = sense(&ego, &in_4);
        assert!((f.back_m[1] - 0.75).abs() < 1e-4, "the follower in lane 4 is the own-lane follower: {f:?}");
        assert_eq!(f.speed_back_m_s, Some(20.0));
        assert!((sense(&ego_in(3), &in_4).back_m[1] - SENSING_RANGE_M).abs() < 1e-6, "centred: not sensed");
    }

    #[test]
    fn start_and_goal() {
        let e = Ego::at_start();
        assert_eq!(lane_of(e.y_m), Some(START_LANE));
        assert!(GOAL_X_M > e.x_m && (GOAL_X_M - START_X_M - 213.33).abs() < 0.01);
        assert_eq!(lane_of(-0.1), None);
        assert_eq!(lane_of(5.0 * LANE_WIDTH_M), None);
    }

    #[test]
    fn box_distance_cases() {
        let ego = Ego { x_m: 100.0, y_m: 5.0, heading_deg: 0.0, speed_m_s: 0.0 };
        let car = |front_m: f32, y_m: f32| Vehicle { id: 1, front_m, y_m, length_m: 4.0, width_m: 2.0, speed_m_s: 0.0 };
        assert!((box_distance(&ego, &car(110.25, 5.0)) - 4.0).abs() < 1e-4, "4 m ahead");
        assert!((box_distance(&ego, &car(100.0, 9.0)) - 2.1).abs() < 1e-4, "2.1 m beside");
        assert_eq!(box_distance(&ego, &car(101.0, 5.5)), 0.0);
    }
}
