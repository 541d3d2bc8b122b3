//! The judge: who is at fault for a collision, by rules of the simulator's
//! own, with constants of its own.
//!
//! The judge imports nothing from the controller it judges: its hard-braking
//! threshold, its windows and its reaction time are stated here, from the
//! literature on responsibility (Responsibility-Sensitive Safety,
//! Shalev-Shwartz et al. 2017: a response time and a braking a road user
//! must be able to apply) and on traffic conflicts (time-to-collision and
//! headway thresholds), not from the controller's caps. The controller
//! brakes comfortably at 3 m/s²; the judge calls braking hard above
//! [`HARD_BRAKE_M_S2`] = 4 m/s², and [`sensitivity_grid`] reruns every
//! verdict at 2–4 m/s² and 2–4 s windows.
//!
//! One braking rate `b` (the variant's `hard_brake_m_s2`) is both "hard" and
//! "what a road user can be expected to do": braking no harder than `b` is
//! comfortable, and the checks below ask whether braking at `b` would have
//! sufficed.
//!
//! **Events** the judge records every tick (`observe`):
//! * **hard braking** of the ego, harder than `b`: *forced* only when braking
//!   at `b` from the tick's start would have run into the leader (the nearest
//!   car ahead in the ego's lanes, assumed to keep its measured deceleration
//!   until it stops, [`min_gap_m`]) at some tick of the braking (the ticks in
//!   a row harder than `b`): a stop that began for a reason keeps it to the
//!   end. Otherwise it is a brake check;
//! * **a slow-down** of the ego, deceleration above [`NOTICE_DECEL_M_S2`],
//!   that the own lane did not require at any tick of it (the ticks in a
//!   row above that): no leader within [`CLOSE_HEADWAY_S`] of time headway,
//!   none closing with a time-to-collision below [`CONFLICT_TTC_S`], none
//!   within [`CONFLICT_TTC_S`] of travel slowing down itself by more than
//!   [`NOTICE_DECEL_M_S2`], and braking at `b` would not have run into it;
//! * **a cut-in ahead**: a car entered a lane the ego held (or appeared in
//!   it) ahead of the ego. It is *avoidable* when the ego, reacting after
//!   [`REACTION_S`] and then braking at `b`, would have stayed behind it (the
//!   car keeping its measured deceleration);
//! * **a lane entry of the ego** ahead of a car behind in that lane: the
//!   entry is *unsafe* for that follower when the follower, reacting after
//!   [`REACTION_S`] and braking at `b`, could not have stayed behind the ego
//!   (the ego keeping its deceleration).
//!
//! **Verdicts** at the first contact ([`Judge::contact`]), within the
//! variant's window `w` (default [`WINDOW_S`]) of the event:
//! * leaving the road: the ego's ([`Contact::OffRoad`]);
//! * hitting a car ahead: the ego's ([`Contact::HitAhead`]), unless the car
//!   cut in within `w` and it was unavoidable ([`Contact::CutInAhead`],
//!   traffic's); an avoidable one is [`Contact::AvoidableCutIn`], the ego's;
//! * hit from behind by a car for which the ego's lane entry within `w` was
//!   unsafe: [`Contact::CutIn`], the ego's; else after an unforced hard brake
//!   within `w`: [`Contact::BrakeCheck`]; else after an unrequired slow-down
//!   within `w`: [`Contact::NeedlessSlowdown`]; else [`Contact::RearEnded`],
//!   the traffic's (a non-reactive car driving into an ego that drives
//!   slowly but steadily is the traffic's);
//! * a sideways contact while the ego straddles two lanes or is turned more
//!   than [`LANE_CHANGE_HEADING_DEG`] from the road and moves: the ego's
//!   ([`Contact::SideWhileManoeuvring`]); otherwise the traffic's
//!   ([`Contact::SideSwiped`]);
//! * a car that was not there before the tick: the traffic's
//!   ([`Contact::Appeared`]).
//!
//! With several cars in contact, one that is the ego's fault wins. The rules
//! are pinned by hand-built scenarios (`tests/blame_scenarios.rs`).

use crate::world::{collides, leader, overlaps, Ego, Vehicle, EGO_LENGTH_M, EGO_WIDTH_M, LANES};

/// Braking harder than this counts as hard \[m/s²\] (0.41 g; RSS's
/// minimum braking a following road user must be able to apply is of this
/// order). The default variant's `b`.
pub const HARD_BRAKE_M_S2: f32 = 4.0;
/// How long after an event (a cut-in, a brake, a lane entry) a collision is
/// traced back to it \[s\]. The default variant's `w`.
pub const WINDOW_S: f32 = 3.0;
/// Response time of a road user before it brakes \[s\] (RSS's ρ; 0.5 s is
/// the value its authors use for an automated vehicle).
pub const REACTION_S: f32 = 0.5;
/// Decelerations below this are not a slow-down \[m/s²\] (coasting).
pub const NOTICE_DECEL_M_S2: f32 = 1.0;
/// A leader closer than this time headway requires slowing down \[s\].
pub const CLOSE_HEADWAY_S: f32 = 1.0;
/// A closing leader with a time-to-collision below this requires slowing
/// down \[s\] (the traffic-conflict literature's usual 4 s).
pub const CONFLICT_TTC_S: f32 = 4.0;
/// A heading beyond this \[deg\] counts as changing lanes in a side contact.
pub const LANE_CHANGE_HEADING_DEG: f32 = 2.0;
/// Below this speed \[m/s\] the ego counts as stopped.
pub const STOPPED_M_S: f32 = 0.1;
/// Followers farther behind than this are not judged at a lane entry \[m\].
pub const FOLLOWER_RANGE_M: f32 = 100.0;
/// Cars that cut in farther ahead than this are not recorded \[m\] (at a
/// closing speed of 25 m/s, 6 s away: beyond every window).
pub const CUT_IN_RANGE_M: f32 = 150.0;

/// Who is at fault for a collision.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Blame {
    /// The ego: its policy is at fault.
    Ego,
    /// The traffic: a replayed car drove into the ego, or cut in where the
    /// ego could not have avoided it.
    Traffic,
}

/// What kind of contact a collision was (the rule that blamed it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Contact {
    /// A corner left the paved lanes (the ego's).
    OffRoad,
    /// The ego drove into a car ahead that had not cut in within the
    /// window (the ego's).
    HitAhead,
    /// The ego drove into a car that had cut in within the window, where
    /// reacting and braking at `b` would have avoided it (the ego's).
    AvoidableCutIn,
    /// The ego drove into a car that had cut in within the window too close
    /// to avoid within `b` (the traffic's).
    CutInAhead,
    /// A car behind drove into the ego within the window of the ego entering
    /// its lane where that car could not have stopped within `b` (the ego's).
    CutIn,
    /// A car behind drove into the ego within the window of the ego braking
    /// harder than `b` without the leader forcing it (the ego's).
    BrakeCheck,
    /// A car behind drove into the ego within the window of a slow-down the
    /// own lane did not require (the ego's).
    NeedlessSlowdown,
    /// A car behind drove into the ego otherwise (the traffic's).
    RearEnded,
    /// A sideways contact while the ego changed lanes or straddled two (the ego's).
    SideWhileManoeuvring,
    /// A sideways contact while the ego kept its lane or stood still (the traffic's).
    SideSwiped,
    /// A car that was not there before the tick (the traffic's).
    Appeared,
}

impl Contact {
    /// Every kind, in report order.
    pub const ALL: [Contact; 11] = [
        Contact::OffRoad,
        Contact::HitAhead,
        Contact::AvoidableCutIn,
        Contact::CutInAhead,
        Contact::CutIn,
        Contact::BrakeCheck,
        Contact::NeedlessSlowdown,
        Contact::RearEnded,
        Contact::SideWhileManoeuvring,
        Contact::SideSwiped,
        Contact::Appeared,
    ];

    /// Its name in the reports.
    pub fn label(self) -> &'static str {
        match self {
            Contact::OffRoad => "off road",
            Contact::HitAhead => "hit ahead",
            Contact::AvoidableCutIn => "avoidable cut-in ahead",
            Contact::CutInAhead => "cut in ahead",
            Contact::CutIn => "cut-in",
            Contact::BrakeCheck => "brake check",
            Contact::NeedlessSlowdown => "needless slow-down",
            Contact::RearEnded => "rear-ended",
            Contact::SideWhileManoeuvring => "sideways while manoeuvring",
            Contact::SideSwiped => "side-swiped",
            Contact::Appeared => "appeared",
        }
    }

    /// Who is at fault for this kind of contact.
    pub fn blame(self) -> Blame {
        match self {
            Contact::OffRoad
            | Contact::HitAhead
            | Contact::AvoidableCutIn
            | Contact::CutIn
            | Contact::BrakeCheck
            | Contact::NeedlessSlowdown
            | Contact::SideWhileManoeuvring => Blame::Ego,
            Contact::CutInAhead | Contact::RearEnded | Contact::SideSwiped | Contact::Appeared => Blame::Traffic,
        }
    }
}

/// The two constants the sensitivity table varies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JudgeParams {
    /// `b`: braking harder than this is hard, braking at it is what a road
    /// user can be expected to do \[m/s²\], > 0.
    pub hard_brake_m_s2: f32,
    /// `w`: how long an event is held against a road user \[s\], ≥ 0.
    pub window_s: f32,
}

impl Default for JudgeParams {
    fn default() -> Self {
        JudgeParams { hard_brake_m_s2: HARD_BRAKE_M_S2, window_s: WINDOW_S }
    }
}

/// Hard-braking thresholds of the sensitivity table \[m/s²\].
pub const SENSITIVITY_BRAKES_M_S2: [f32; 4] = [2.0, 2.5, 3.0, 4.0];
/// Windows of the sensitivity table \[s\].
pub const SENSITIVITY_WINDOWS_S: [f32; 3] = [2.0, 3.0, 4.0];
/// Variants in [`sensitivity_grid`].
pub const VARIANTS: usize = SENSITIVITY_BRAKES_M_S2.len() * SENSITIVITY_WINDOWS_S.len();
/// The index of the default variant ([`JudgeParams::default`]) in [`sensitivity_grid`].
pub const PRIMARY: usize = 3 * SENSITIVITY_WINDOWS_S.len() + 1;

/// Every (threshold, window) pair of the sensitivity table, thresholds
/// outer; [`PRIMARY`] is the default.
pub fn sensitivity_grid() -> [JudgeParams; VARIANTS] {
    core::array::from_fn(|i| JudgeParams {
        hard_brake_m_s2: SENSITIVITY_BRAKES_M_S2[i / SENSITIVITY_WINDOWS_S.len()],
        window_s: SENSITIVITY_WINDOWS_S[i % SENSITIVITY_WINDOWS_S.len()],
    })
}

/// How a road user moves in a what-if: at `speed_m_s` for `delay_s`, then
/// braking at `decel_m_s2` (0: keeps its speed) until it stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion {
    /// Speed now \[m/s\], ≥ 0.
    pub speed_m_s: f32,
    /// Time before it starts braking \[s\], ≥ 0.
    pub delay_s: f32,
    /// Its deceleration once braking \[m/s²\], ≥ 0.
    pub decel_m_s2: f32,
}

impl Motion {
    fn stop_time_s(&self) -> f32 {
        if self.decel_m_s2 > 0.0 {
            self.delay_s + self.speed_m_s / self.decel_m_s2
        } else {
            f32::INFINITY
        }
    }

    fn speed_at(&self, t: f32) -> f32 {
        (self.speed_m_s - self.decel_m_s2 * (t - self.delay_s).max(0.0)).max(0.0)
    }

    fn distance_at(&self, t: f32) -> f32 {
        let braking = (t.min(self.stop_time_s()) - self.delay_s).max(0.0);
        self.speed_m_s * (t.min(self.delay_s) + braking) - self.decel_m_s2 * braking * braking / 2.0
    }
}

/// The smallest gap \[m\] between a road user behind (`rear`, which must
/// brake: `decel_m_s2` > 0) and one ahead (`front`) that start `gap_m`
/// apart, until the rear one stops (after that the gap cannot shrink).
/// Exact: the gap is piecewise quadratic in time, so it is evaluated at the
/// pieces' ends and where the two speeds are equal.
pub fn min_gap_m(gap_m: f32, rear: Motion, front: Motion) -> f32 {
    let end = rear.stop_time_s();
    if !end.is_finite() {
        return f32::NEG_INFINITY;
    }
    let gap = |t: f32| gap_m + front.distance_at(t) - rear.distance_at(t);
    let mut cuts = [0.0, rear.delay_s, front.delay_s, front.stop_time_s(), end];
    cuts.sort_by(f32::total_cmp);
    let mut best = gap(0.0).min(gap(end));
    for w in cuts.windows(2) {
        let (a, c) = (w[0].min(end), w[1].min(end));
        best = best.min(gap(a)).min(gap(c));
        let (sa, sc) = (rear.speed_at(a) - front.speed_at(a), rear.speed_at(c) - front.speed_at(c));
        if c > a && sa > 0.0 && sc < 0.0 {
            best = best.min(gap(a + (c - a) * sa / (sa - sc)));
        }
    }
    best
}

/// The ego's front and rear bumper `x` \[m\] (along the road).
fn bumpers(ego: &Ego) -> (f32, f32) {
    (ego.x_m + EGO_LENGTH_M / 2.0, ego.x_m - EGO_LENGTH_M / 2.0)
}

/// A car's deceleration over the tick \[m/s²\] (≥ 0), from its speed before
/// and after; a car not seen after keeps its speed.
fn decel_of(car: &Vehicle, after: &[Vehicle], dt_s: f32) -> f32 {
    after.iter().find(|c| c.id == car.id).map_or(0.0, |n| ((car.speed_m_s - n.speed_m_s) / dt_s).max(0.0))
}

/// The lanes the ego's body occupies.
fn ego_lanes(ego: &Ego) -> [bool; LANES as usize] {
    core::array::from_fn(|i| ego.occupies(i as u8 + 1))
}

/// One variant's memory of the events.
#[derive(Clone, Debug, PartialEq)]
struct Variant {
    params: JudgeParams,
    /// The tick of the last unforced hard brake.
    hard_brake: Option<u32>,
    /// Whether the hard braking in progress (ticks in a row harder than
    /// `b`) was forced at some tick of it; `None` when not braking hard.
    braking_forced: Option<bool>,
    /// The tick of the last unrequired slow-down.
    slowdown: Option<u32>,
    /// Whether the slow-down in progress (ticks in a row above
    /// [`NOTICE_DECEL_M_S2`]) was required at some tick of it.
    slowing_required: Option<bool>,
    /// Cars that cut in ahead: (id, tick, avoidable).
    cut_ins: Vec<(u32, u32, bool)>,
    /// Followers for which a lane entry of the ego was unsafe: (id, tick).
    unsafe_entries: Vec<(u32, u32)>,
}

impl Variant {
    fn recent(&self, now: u32, at: u32, dt_s: f32) -> bool {
        (now - at) as f32 * dt_s <= self.params.window_s + 1e-4
    }
}

/// The judge of one episode: it watches every tick and rules on the first
/// contact, under each of its variants at once.
#[derive(Clone, Debug, PartialEq)]
pub struct Judge {
    tick: u32,
    dt_s: f32,
    variants: Vec<Variant>,
}

impl Judge {
    /// A judge for ticks of `dt_s` \[s\] under each of `params`.
    pub fn new(params: &[JudgeParams], dt_s: f32) -> Judge {
        let variants = params
            .iter()
            .map(|&params| Variant {
                params,
                hard_brake: None,
                braking_forced: None,
                slowdown: None,
                slowing_required: None,
                cut_ins: Vec::new(),
                unsafe_entries: Vec::new(),
            })
            .collect();
        Judge { tick: 0, dt_s, variants }
    }

    /// A judge under the [`sensitivity_grid`]'s variants.
    pub fn with_sensitivity(dt_s: f32) -> Judge {
        Judge::new(&sensitivity_grid(), dt_s)
    }

    /// Records the tick in which the ego moved from `ego_before` to `ego`
    /// and the traffic from `before` to `after`.
    pub fn observe(&mut self, ego_before: &Ego, ego: &Ego, before: &[Vehicle], after: &[Vehicle]) {
        self.tick += 1;
        let (tick, dt) = (self.tick, self.dt_s);
        let decel = (ego_before.speed_m_s - ego.speed_m_s) / dt;
        let lead = leader(ego_before, before);
        let lead_gap = lead.map(|l| (l, l.rear_m() - bumpers(ego_before).0, decel_of(l, after, dt)));
        let (front_now, rear_now) = bumpers(ego);
        let (held, now) = (ego_lanes(ego_before), ego_lanes(ego));
        // Cars that entered a lane the ego held and holds, ahead of it and
        // near enough to matter within any window.
        let in_lane = |c: &Vehicle, l: u8| held[usize::from(l - 1)] && now[usize::from(l - 1)] && c.occupies(l);
        let cut_ins: Vec<(&Vehicle, f32)> = after
            .iter()
            .filter(|c| c.front_m - c.length_m / 2.0 > ego.x_m && c.rear_m() - front_now < CUT_IN_RANGE_M)
            .filter(|c| (1..=LANES).any(|l| in_lane(c, l)))
            .filter_map(|c| {
                let was = before.iter().find(|b| b.id == c.id);
                (1..=LANES)
                    .any(|l| in_lane(c, l) && was.is_none_or(|b| !b.occupies(l)))
                    .then(|| (c, was.map_or(0.0, |b| decel_of(b, after, dt))))
            })
            .collect();
        // Cars behind in a lane the ego has just entered.
        let entered = |l: u8| now[usize::from(l - 1)] && !held[usize::from(l - 1)];
        let followers: Vec<&Vehicle> = match (1..=LANES).any(entered) {
            false => Vec::new(),
            true => after
                .iter()
                .filter(|c| c.front_m - c.length_m / 2.0 <= ego.x_m && rear_now - c.front_m < FOLLOWER_RANGE_M)
                .filter(|c| (1..=LANES).any(|l| entered(l) && c.occupies(l)))
                .collect(),
        };
        let close = lead_gap.is_some_and(|(l, gap, a)| {
            let v = ego_before.speed_m_s;
            gap < CLOSE_HEADWAY_S * v
                || (v > l.speed_m_s && gap < CONFLICT_TTC_S * (v - l.speed_m_s))
                || (a > NOTICE_DECEL_M_S2 && gap < CONFLICT_TTC_S * v)
        });
        for var in &mut self.variants {
            let b = var.params.hard_brake_m_s2;
            let would_hit = lead_gap.is_some_and(|(l, gap, a)| {
                let rear = Motion { speed_m_s: ego_before.speed_m_s, delay_s: 0.0, decel_m_s2: b };
                min_gap_m(gap, rear, Motion { speed_m_s: l.speed_m_s, delay_s: 0.0, decel_m_s2: a }) < 0.0
            });
            var.braking_forced = (decel > b + 1e-3).then(|| var.braking_forced.unwrap_or(false) || would_hit);
            if var.braking_forced == Some(false) {
                var.hard_brake = Some(tick);
            }
            var.slowing_required =
                (decel > NOTICE_DECEL_M_S2).then(|| var.slowing_required.unwrap_or(false) || close || would_hit);
            if var.slowing_required == Some(false) {
                var.slowdown = Some(tick);
            }
            for &(c, a) in &cut_ins {
                let rear = Motion { speed_m_s: ego.speed_m_s, delay_s: REACTION_S, decel_m_s2: b };
                let car = Motion { speed_m_s: c.speed_m_s, delay_s: 0.0, decel_m_s2: a };
                let avoidable = min_gap_m(c.rear_m() - front_now, rear, car) >= 0.0;
                var.cut_ins.retain(|&(id, _, _)| id != c.id);
                var.cut_ins.push((c.id, tick, avoidable));
            }
            for c in &followers {
                let rear = Motion { speed_m_s: c.speed_m_s, delay_s: REACTION_S, decel_m_s2: b };
                let ahead = Motion { speed_m_s: ego.speed_m_s, delay_s: 0.0, decel_m_s2: decel.max(0.0) };
                if min_gap_m(rear_now - c.front_m, rear, ahead) < 0.0 {
                    var.unsafe_entries.retain(|&(id, _)| id != c.id);
                    var.unsafe_entries.push((c.id, tick));
                }
            }
        }
    }

    /// The kind of the collision of the last observed tick under each
    /// variant (in the order of [`Judge::new`]'s `params`), or `None` if
    /// `ego` touches nothing. `ego_before` and `before` are the ego and the
    /// traffic at the start of that tick, `after` at its end.
    pub fn contact(&self, ego_before: &Ego, ego: &Ego, before: &[Vehicle], after: &[Vehicle]) -> Option<Vec<Contact>> {
        if collides(ego, &[]) {
            return Some(vec![Contact::OffRoad; self.variants.len()]);
        }
        let touching: Vec<&Vehicle> = after.iter().filter(|c| overlaps(ego, c)).collect();
        if touching.is_empty() {
            return None;
        }
        Some(self.variants.iter().map(|v| self.rule(v, ego_before, ego, before, &touching)).collect())
    }

    /// [`Judge::contact`] under one variant.
    fn rule(&self, var: &Variant, ego_before: &Ego, ego: &Ego, before: &[Vehicle], touching: &[&Vehicle]) -> Contact {
        let recent = |at: Option<u32>| at.is_some_and(|t| var.recent(self.tick, t, self.dt_s));
        let mut hit = Contact::Appeared;
        for car in touching {
            let kind = match before.iter().find(|b| b.id == car.id) {
                None => Contact::Appeared,
                Some(b) if (b.y_m - ego_before.y_m).abs() < (b.width_m + EGO_WIDTH_M) / 2.0 => {
                    if b.front_m - b.length_m / 2.0 > ego_before.x_m {
                        match var.cut_ins.iter().find(|c| c.0 == car.id && recent(Some(c.1))) {
                            Some(&(_, _, true)) => Contact::AvoidableCutIn,
                            Some(&(_, _, false)) => Contact::CutInAhead,
                            None => Contact::HitAhead,
                        }
                    } else if var.unsafe_entries.iter().any(|e| e.0 == car.id && recent(Some(e.1))) {
                        Contact::CutIn
                    } else if recent(var.hard_brake) {
                        Contact::BrakeCheck
                    } else if recent(var.slowdown) {
                        Contact::NeedlessSlowdown
                    } else {
                        Contact::RearEnded
                    }
                }
                Some(_) => {
                    let manoeuvring = ego.straddles() || ego.heading_deg.abs() > LANE_CHANGE_HEADING_DEG;
                    if manoeuvring && ego.speed_m_s >= STOPPED_M_S {
                        Contact::SideWhileManoeuvring
                    } else {
                        Contact::SideSwiped
                    }
                }
            };
            if kind.blame() == Blame::Ego {
                return kind;
            }
            hit = kind;
        }
        hit
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STILL: Motion = Motion { speed_m_s: 0.0, delay_s: 0.0, decel_m_s2: 0.0 };

    #[test]
    fn min_gap_cases() {
        // 20 m/s braking at 4 m/s² stops in 50 m: behind a standing car 60 m ahead, 10 m left.
        let rear = Motion { speed_m_s: 20.0, delay_s: 0.0, decel_m_s2: 4.0 };
        assert!((min_gap_m(60.0, rear, STILL) - 10.0).abs() < 1e-3);
        // With 0.5 s of reaction first: 10 m less.
        let late = Motion { delay_s: 0.5, ..rear };
        assert!(min_gap_m(60.0, late, STILL).abs() < 1e-3);
        // Behind a car at 10 m/s: the gap is smallest when the speeds are equal
        // (after 2.5 s: the rear one travelled 37.5 m, the front one 25 m).
        let front = Motion { speed_m_s: 10.0, delay_s: 0.0, decel_m_s2: 0.0 };
        assert!((min_gap_m(20.0, rear, front) - 7.5).abs() < 1e-3);
        // Slower than the car ahead: the gap never shrinks.
        assert_eq!(min_gap_m(5.0, Motion { speed_m_s: 5.0, ..rear }, front), 5.0);
        // A rear road user that never brakes is refused by the value.
        assert_eq!(min_gap_m(5.0, Motion { decel_m_s2: 0.0, ..rear }, front), f32::NEG_INFINITY);
    }

    #[test]
    fn the_grid_holds_the_default_once() {
        let g = sensitivity_grid();
        assert_eq!(g[PRIMARY], JudgeParams::default());
        assert_eq!(g.iter().filter(|p| **p == JudgeParams::default()).count(), 1);
        assert_eq!(g[0], JudgeParams { hard_brake_m_s2: 2.0, window_s: 2.0 });
    }

    #[test]
    fn every_kind_has_its_blame() {
        let ego: Vec<Contact> = Contact::ALL.into_iter().filter(|c| c.blame() == Blame::Ego).collect();
        assert_eq!(ego.len(), 7);
        assert!(!ego.contains(&Contact::RearEnded) && ego.contains(&Contact::NeedlessSlowdown));
    }

    #[test]
    fn every_label_fits_a_table_cell_and_a_list() {
        // The reports join the labels with ", " and " | ": neither may appear inside one.
        for c in Contact::ALL {
            assert!(!c.label().contains(',') && !c.label().contains('|'), "{c:?}: {}", c.label());
        }
        let mut labels: Vec<&str> = Contact::ALL.iter().map(|c| c.label()).collect();
        labels.sort_unstable();
        labels.dedup();
        assert_eq!(labels.len(), Contact::ALL.len(), "distinct labels");
    }
}
