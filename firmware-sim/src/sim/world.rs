//! The road, the ego car and its sensors.
//!
//! Coordinates: `x` [m] along the road (direction of travel), `y` [m] across
//! it from the left edge, increasing to the right (as NGSIM's `Local_X`).
//! Headings are relative to the road in degrees, counter-clockwise positive
//! (= turned left, towards smaller `y`).
//!
//! The road models the US-101 study area: [`ROAD_LENGTH_M`] = 640 m of
//! [`LANES`] = 5 lanes of 12 ft, split into three equal segments. The ego
//! starts at the start of the third lane of the second segment
//! ([`START_X_M`]); its goal is the start of the third ([`GOAL_X_M`]).

use crate::firmware::{SensorFrame, SENSING_RANGE_M};

/// Lane width: 12 ft [m].
pub const LANE_WIDTH_M: f32 = 12.0 * crate::sim::ngsim::FT_TO_M;
/// Main lanes.
pub const LANES: u8 = 5;
/// Length of the study area [m].
pub const ROAD_LENGTH_M: f32 = 640.0;
/// Start of the second segment: where the ego starts [m].
pub const START_X_M: f32 = ROAD_LENGTH_M / 3.0;
/// Start of the third segment: the goal [m].
pub const GOAL_X_M: f32 = 2.0 * ROAD_LENGTH_M / 3.0;
/// The ego's start lane (1 = leftmost).
pub const START_LANE: u8 = 3;
/// Ego size [m].
pub const EGO_LENGTH_M: f32 = 4.5;
/// Ego width [m].
pub const EGO_WIDTH_M: f32 = 1.8;

/// Centre `y` of lane `lane` (1-based) [m].
pub fn lane_centre_m(lane: u8) -> f32 {
    (f32::from(lane) - 0.5) * LANE_WIDTH_M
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
    /// Longitudinal position of its front [m].
    pub front_m: f32,
    /// Lateral position of its centre [m].
    pub y_m: f32,
    /// Length [m].
    pub length_m: f32,
    /// Width [m].
    pub width_m: f32,
    /// Speed [m/s].
    pub speed_m_s: f32,
}

/// How far a vehicle's side must reach into a lane for it to count as in
/// that lane [m]. A car changing lanes is seen in both lanes as soon as it
/// crosses the marking by this much, as a radar tracking the lane corridor
/// would see it; a car centred in its lane reaches no neighbour.
pub const INTRUSION_M: f32 = 0.3;

impl Vehicle {
    /// Longitudinal position of its rear [m].
    pub fn rear_m(&self) -> f32 {
        self.front_m - self.length_m
    }

    /// Whether its body reaches more than [`INTRUSION_M`] into `lane`.
    pub fn occupies(&self, lane: u8) -> bool {
        let reach = LANE_WIDTH_M / 2.0 + self.width_m / 2.0 - INTRUSION_M;
        (1..=LANES).contains(&lane) && (self.y_m - lane_centre_m(lane)).abs() < reach
    }
}

/// The ego car: a unicycle whose reference point is its centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ego {
    /// Longitudinal position of the centre [m].
    pub x_m: f32,
    /// Lateral position of the centre [m].
    pub y_m: f32,
    /// Heading relative to the road [deg], positive = left.
    pub heading_deg: f32,
}

impl Ego {
    /// At the start: centre of lane 3, rear on the segment start, straight.
    pub fn at_start() -> Ego {
        Ego { x_m: START_X_M + EGO_LENGTH_M / 2.0, y_m: lane_centre_m(START_LANE), heading_deg: 0.0 }
    }

    /// Integrates `v` [m/s] and `w` [deg/s] over `dt` [s] (explicit Euler on
    /// the heading, then the position, as a 10 Hz unicycle).
    pub fn step(&mut self, v_m_s: f32, w_deg_s: f32, dt_s: f32) {
        self.heading_deg += w_deg_s * dt_s;
        let th = self.heading_deg.to_radians();
        self.x_m += v_m_s * th.cos() * dt_s;
        self.y_m -= v_m_s * th.sin() * dt_s;
    }

    /// Front and rear bumper `x` [m] (along the road, ignoring the small heading).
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
        for car in cars.iter().filter(|c| c.occupies(target)) {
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
        counter: 0,
    }
}

/// Separating-axis test of the ego rectangle against an axis-aligned car.
fn overlaps(ego: &Ego, car: &Vehicle) -> bool {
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

/// Who closed the gap in a collision.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Blame {
    /// The ego drove into a car (or off the road): its policy is at fault.
    Ego,
    /// A replayed car, which cannot see the ego, drove into it: from behind,
    /// or sideways while changing lanes.
    Traffic,
}

/// Who caused the collision of the step from (`ego_before`, `cars_before`)
/// to (`ego`, `cars`); `None` if `ego` collides with nothing.
///
/// Leaving the road is the ego's fault. For each car it overlaps: if the two
/// overlapped laterally before the step, the contact is along the road and
/// the one behind is at fault (the ego if the car's centre is ahead of the
/// ego's); otherwise the contact is sideways and the one that moved further
/// towards the other across the road in the step is at fault (a tie is the
/// ego's). A car that was not there before is traffic's. Any contact that is
/// the ego's makes the collision the ego's.
pub fn blame(ego_before: &Ego, ego: &Ego, cars_before: &[Vehicle], cars: &[Vehicle]) -> Option<Blame> {
    // Off the road (the road-edge part of `collides`).
    if collides(ego, &[]) {
        return Some(Blame::Ego);
    }
    let mut hit = None;
    for car in cars.iter().filter(|c| overlaps(ego, c)) {
        let who = match cars_before.iter().find(|b| b.id == car.id) {
            None => Blame::Traffic,
            Some(before) if (before.y_m - ego_before.y_m).abs() < (before.width_m + EGO_WIDTH_M) / 2.0 => {
                let car_centre = before.front_m - before.length_m / 2.0;
                if car_centre > ego_before.x_m {
                    Blame::Ego
                } else {
                    Blame::Traffic
                }
            }
            Some(before) => {
                let towards_car = (car.y_m - ego.y_m).signum();
                let ego_moved = (ego.y_m - ego_before.y_m) * towards_car;
                let car_moved = (before.y_m - car.y_m) * towards_car;
                if ego_moved >= car_moved {
                    Blame::Ego
                } else {
                    Blame::Traffic
                }
            }
        };
        if who == Blame::Ego {
            return Some(Blame::Ego);
        }
        hit = Some(who);
    }
    hit
}

#[cfg(test)]
mod tests {
    use super::*;

    fn car(id: u32, lane: u8, front_m: f32, speed: f32) -> Vehicle {
        Vehicle { id, front_m, y_m: lane_centre_m(lane), length_m: 4.0, width_m: 1.8, speed_m_s: speed }
    }

    fn ego_in(lane: u8) -> Ego {
        Ego { x_m: 300.0, y_m: lane_centre_m(lane), heading_deg: 0.0 }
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
    fn collisions_are_blamed_on_whoever_closed_the_gap() {
        let before = ego_in(3); // x 300, front bumper at 302.25
        let mut after = before;
        after.step(25.0, 0.0, 0.1); // 2.5 m ahead
                                    // Into the back of a slow car ahead: the ego's fault.
        let slow = [car(1, 3, 306.5, 10.0)];
        let slow_after = [Vehicle { front_m: 307.5, ..slow[0] }];
        assert_eq!(blame(&before, &after, &slow, &slow_after), Some(Blame::Ego));
        // A fast car from behind into the ego's back: traffic's.
        let fast = [car(2, 3, 297.0, 40.0)];
        let fast_after = [Vehicle { front_m: 301.0, ..fast[0] }];
        assert_eq!(blame(&before, &after, &fast, &fast_after), Some(Blame::Traffic));
        // A car beside that moves into the ego's lane: traffic's.
        let beside = [Vehicle { y_m: lane_centre_m(3) + 2.2, ..car(3, 4, 304.0, 25.0) }];
        let cutting = [Vehicle { y_m: lane_centre_m(3) + 1.5, front_m: 306.5, ..beside[0] }];
        assert_eq!(blame(&before, &after, &beside, &cutting), Some(Blame::Traffic));
        // The ego steering into a car beside that keeps its lane: the ego's.
        let side = [Vehicle { front_m: 304.0, y_m: lane_centre_m(3) + 1.9, ..car(4, 4, 0.0, 25.0) }];
        let side_after = [Vehicle { front_m: 306.5, ..side[0] }];
        let steered = Ego { y_m: before.y_m + 0.3, ..after };
        assert_eq!(blame(&before, &steered, &side, &side_after), Some(Blame::Ego));
        // No contact, no blame; off the road is the ego's.
        assert_eq!(blame(&before, &after, &[], &[]), None);
        assert_eq!(blame(&before, &Ego { y_m: -0.5, ..after }, &[], &[]), Some(Blame::Ego));
    }

    #[test]
    fn start_and_goal() {
        let e = Ego::at_start();
        assert_eq!(lane_of(e.y_m), Some(START_LANE));
        assert!(GOAL_X_M > e.x_m && (GOAL_X_M - START_X_M - 213.33).abs() < 0.01);
        assert_eq!(lane_of(-0.1), None);
        assert_eq!(lane_of(5.0 * LANE_WIDTH_M), None);
    }
}
