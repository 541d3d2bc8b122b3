//! Hand-built scenarios whose blame is known, pinned against the
//! simulator's judge (`ualfd_simulator::judge`, default constants: hard braking above
//! 4 m/s², a 3 s window, 0.5 s reaction). Each scenario moves the ego and
//! the other cars by fixed plans, tick by tick, and asks the judge about the
//! first contact. They replace the old validity check "Safe Mode is never
//! blamed": Safe Mode's blame is now a measured figure of the study.

use ualfd_simulator::judge::{Blame, Contact, Judge, JudgeParams};
use ualfd_simulator::world::{collides, lane_centre_m, Ego, Vehicle, EGO_LENGTH_M, LANE_WIDTH_M};

const DT_S: f32 = 0.1;

/// A road user's plan: at tick `t`, its acceleration \[m/s²\] and lateral
/// speed \[m/s\] (positive: to the right, larger `y`).
type Plan = Box<dyn Fn(u32) -> (f32, f32)>;

fn steady() -> Plan {
    Box::new(|_| (0.0, 0.0))
}

/// A car of 4.5 m × 1.8 m in `lane` whose front is at `front_m`.
fn car(id: u32, lane: u8, front_m: f32, speed_m_s: f32) -> Vehicle {
    Vehicle { id, front_m, y_m: lane_centre_m(lane), length_m: 4.5, width_m: 1.8, speed_m_s }
}

/// The ego's centre in `lane` at x = 300 m.
fn ego(lane: u8, speed_m_s: f32) -> Ego {
    Ego { x_m: 300.0, y_m: lane_centre_m(lane), heading_deg: 0.0, speed_m_s }
}

const EGO_FRONT_M: f32 = 300.0 + EGO_LENGTH_M / 2.0;
const EGO_REAR_M: f32 = 300.0 - EGO_LENGTH_M / 2.0;

/// Moves a speed and a position by one tick of `(accel, lateral speed)`.
fn advance(speed: &mut f32, x: &mut f32, y: &mut f32, (a, lat): (f32, f32)) {
    let v0 = *speed;
    *speed = (v0 + a * DT_S).max(0.0);
    *x += (v0 + *speed) / 2.0 * DT_S;
    *y += lat * DT_S;
}

/// Plays the scenario for at most 10 s; the kind of the first contact under
/// the judge's `params`, or `None` if nothing touched.
fn play_with(params: JudgeParams, mut e: Ego, ego_plan: Plan, mut cars: Vec<(Vehicle, Plan)>) -> Option<Contact> {
    let mut judge = Judge::new(&[params], DT_S);
    for t in 0..100 {
        let (before, traffic_before) = (e, cars.iter().map(|c| c.0).collect::<Vec<_>>());
        let (a, lat) = ego_plan(t);
        let mut x = e.x_m;
        advance(&mut e.speed_m_s, &mut x, &mut e.y_m, (a, lat));
        e.x_m = x;
        e.heading_deg = -(lat.atan2(e.speed_m_s.max(0.1))).to_degrees();
        for (v, plan) in &mut cars {
            advance(&mut v.speed_m_s, &mut v.front_m, &mut v.y_m, plan(t));
        }
        let after: Vec<Vehicle> = cars.iter().map(|c| c.0).collect();
        judge.observe(&before, &e, &traffic_before, &after);
        if let Some(kinds) = judge.contact(&before, &e, &traffic_before, &after) {
            assert!(collides(&e, &after) || kinds[0] == Contact::OffRoad);
            return kinds.first().copied();
        }
    }
    None
}

fn play(e: Ego, ego_plan: Plan, cars: Vec<(Vehicle, Plan)>) -> Option<Contact> {
    play_with(JudgeParams::default(), e, ego_plan, cars)
}

/// Brakes at `a` \[m/s²\] for `ticks`, then holds the speed.
fn brake(a: f32, ticks: u32) -> Plan {
    Box::new(move |t| (if t < ticks { -a } else { 0.0 }, 0.0))
}

#[test]
fn a_brake_check_with_the_road_ahead_empty_is_the_egos() {
    let follower = car(2, 3, EGO_REAR_M - 12.0, 20.0);
    let kind = play(ego(3, 20.0), brake(8.0, 15), vec![(follower, steady())]);
    assert_eq!(kind, Some(Contact::BrakeCheck));
}

#[test]
fn a_necessary_stop_behind_a_braking_leader_is_not() {
    let leader = car(1, 3, EGO_FRONT_M + 15.0 + 4.5, 20.0);
    let follower = car(2, 3, EGO_REAR_M - 6.0, 20.0);
    let kind = play(ego(3, 20.0), brake(8.0, 25), vec![(leader, brake(8.0, 25)), (follower, steady())]);
    assert_eq!(kind, Some(Contact::RearEnded));
}

#[test]
fn braking_hard_for_a_leader_far_ahead_is_a_brake_check() {
    // The leader 80 m ahead brakes hard; braking at 4 m/s² would have stopped
    // the ego 63 m behind where it stops, so the ego's 8 m/s² was not forced
    // (the old rule exempted any hard braking of the leader).
    let leader = car(1, 3, EGO_FRONT_M + 80.0 + 4.5, 20.0);
    let follower = car(2, 3, EGO_REAR_M - 10.0, 20.0);
    let kind = play(ego(3, 20.0), brake(8.0, 25), vec![(leader, brake(6.0, 34)), (follower, steady())]);
    assert_eq!(kind, Some(Contact::BrakeCheck));
}

/// A car in lane 4 whose rear is `gap_m` ahead of the ego's front, at
/// `speed_m_s`, moving into lane 3 at `lat_m_s` \[m/s\] for one lane width.
fn cutting_in(gap_m: f32, speed_m_s: f32, lat_m_s: f32) -> (Vehicle, Plan) {
    let ticks = (LANE_WIDTH_M / lat_m_s / DT_S).round() as u32;
    (car(1, 4, EGO_FRONT_M + gap_m + 4.5, speed_m_s), Box::new(move |t| (0.0, if t < ticks { -lat_m_s } else { 0.0 })))
}

#[test]
fn an_early_cut_in_the_ego_could_have_braked_for_is_the_egos() {
    let kind = play(ego(3, 25.0), steady(), vec![cutting_in(25.0, 15.0, 4.0)]);
    assert_eq!(kind, Some(Contact::AvoidableCutIn));
}

#[test]
fn a_late_cut_in_is_the_traffics_even_under_full_braking() {
    let kind = play(ego(3, 25.0), brake(8.0, 40), vec![cutting_in(5.0, 15.0, 6.0)]);
    assert_eq!(kind, Some(Contact::CutInAhead));
}

#[test]
fn a_cut_in_long_ago_is_a_hit_ahead() {
    // Cut in 40 m ahead, 10 m/s slower: the ego reaches it after 4 s, beyond the 3 s window.
    let kind = play(ego(3, 25.0), steady(), vec![cutting_in(40.0, 15.0, 6.0)]);
    assert_eq!(kind, Some(Contact::HitAhead));
}

/// The ego moves from lane 3 into lane 4 in 0.6 s, then straight.
fn change_right() -> Plan {
    let lat = LANE_WIDTH_M / 0.6;
    Box::new(move |t| (0.0, if t < 6 { lat } else { 0.0 }))
}

#[test]
fn a_lane_change_just_in_front_of_a_follower_is_the_egos() {
    // 6 m behind, 6 m/s faster: after 0.5 s of reaction and 4 m/s² it cannot stop behind the ego.
    let follower = car(2, 4, EGO_REAR_M - 6.0, 26.0);
    let kind = play(ego(3, 20.0), change_right(), vec![(follower, steady())]);
    assert_eq!(kind, Some(Contact::CutIn));
}

#[test]
fn a_lane_change_with_room_for_the_follower_is_not() {
    // 30 m behind, 10 m/s faster: it could have braked (17.5 m needed) but drives on.
    let follower = car(2, 4, EGO_REAR_M - 30.0, 30.0);
    let kind = play(ego(3, 20.0), change_right(), vec![(follower, steady())]);
    assert_eq!(kind, Some(Contact::RearEnded));
}

#[test]
fn driving_slowly_but_steadily_under_non_reactive_replay_is_the_traffics() {
    let follower = car(2, 3, EGO_REAR_M - 20.0, 15.0);
    assert_eq!(play(ego(3, 5.0), steady(), vec![(follower, steady())]), Some(Contact::RearEnded));
}

#[test]
fn slowing_down_for_nothing_is_the_egos() {
    // 2 m/s²: not hard braking, but no car ahead asked for it.
    let follower = car(2, 3, EGO_REAR_M - 10.0, 20.0);
    assert_eq!(play(ego(3, 20.0), brake(2.0, 60), vec![(follower, steady())]), Some(Contact::NeedlessSlowdown));
}

#[test]
fn slowing_down_for_a_slower_leader_is_not() {
    let leader = car(1, 3, EGO_FRONT_M + 20.0 + 4.5, 12.0);
    let follower = car(2, 3, EGO_REAR_M - 10.0, 20.0);
    let kind = play(ego(3, 20.0), brake(2.0, 40), vec![(leader, steady()), (follower, steady())]);
    assert_eq!(kind, Some(Contact::RearEnded));
}

#[test]
fn a_brake_check_long_before_the_rear_end_is_not() {
    // 0.5 s at 8 m/s², then 16 m/s: the follower at 20 m/s arrives after 5 s.
    let follower = car(2, 3, EGO_REAR_M - 20.0, 20.0);
    assert_eq!(play(ego(3, 20.0), brake(8.0, 5), vec![(follower, steady())]), Some(Contact::RearEnded));
}

#[test]
fn running_into_a_slow_car_that_was_always_there_is_the_egos() {
    let slow = car(1, 3, EGO_FRONT_M + 30.0 + 4.5, 10.0);
    assert_eq!(play(ego(3, 25.0), steady(), vec![(slow, steady())]), Some(Contact::HitAhead));
}

/// A car beside the ego in lane 4, its side `clear_m` from the ego's,
/// drifting left at 0.5 m/s.
fn drifting_beside(ego_y_m: f32, clear_m: f32) -> (Vehicle, Plan) {
    let c = Vehicle { y_m: ego_y_m + 1.8 + clear_m, ..car(2, 4, 302.0, 20.0) };
    (c, Box::new(|_| (0.0, -0.5)))
}

#[test]
fn a_side_contact_while_straddling_is_the_egos() {
    let e = Ego { y_m: lane_centre_m(3) + 1.5, ..ego(3, 20.0) };
    assert!(e.straddles());
    assert_eq!(play(e, steady(), vec![drifting_beside(e.y_m, 0.22)]), Some(Contact::SideWhileManoeuvring));
}

#[test]
fn a_side_swipe_of_an_ego_in_its_lane_is_the_traffics() {
    let e = ego(3, 20.0);
    assert_eq!(play(e, steady(), vec![drifting_beside(e.y_m, 0.22)]), Some(Contact::SideSwiped));
}

#[test]
fn leaving_the_road_is_the_egos() {
    let kind = play(ego(1, 20.0), Box::new(|_| (0.0, -2.0)), Vec::new());
    assert_eq!(kind, Some(Contact::OffRoad));
}

#[test]
fn a_car_that_appears_on_the_ego_is_the_traffics() {
    let mut judge = Judge::new(&[JudgeParams::default()], DT_S);
    let (before, after) = (ego(3, 20.0), Ego { x_m: 302.0, ..ego(3, 20.0) });
    let ghost = [car(9, 3, 304.0, 20.0)];
    judge.observe(&before, &after, &[], &ghost);
    assert_eq!(judge.contact(&before, &after, &[], &ghost), Some(vec![Contact::Appeared]));
}

#[test]
fn the_window_and_the_threshold_move_the_verdicts_they_should() {
    // Braking at 3.5 m/s² with the road empty: below the default 4 m/s² it is no
    // brake check but a needless slow-down; at a 3 m/s² threshold it is a brake check.
    let follower = || vec![(car(2, 3, EGO_REAR_M - 10.0, 20.0), steady())];
    assert_eq!(play(ego(3, 20.0), brake(3.5, 30), follower()), Some(Contact::NeedlessSlowdown));
    let strict = JudgeParams { hard_brake_m_s2: 3.0, ..JudgeParams::default() };
    assert_eq!(play_with(strict, ego(3, 20.0), brake(3.5, 30), follower()), Some(Contact::BrakeCheck));
    // The rear-end 5 s after a brake check is the ego's within a 6 s window.
    let long = JudgeParams { window_s: 6.0, ..JudgeParams::default() };
    let far = || vec![(car(2, 3, EGO_REAR_M - 20.0, 20.0), steady())];
    assert_eq!(play_with(long, ego(3, 20.0), brake(8.0, 5), far()), Some(Contact::BrakeCheck));
    assert_eq!(Contact::BrakeCheck.blame(), Blame::Ego);
}
