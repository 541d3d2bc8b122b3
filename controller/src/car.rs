//! The car and the control period: the acceleration limits both controllers
//! plan with, the learned policies' speed, the yaw-rate limit, and the two
//! kinematic bounds built on them.

use crate::frame::MAX_SPEED_M_S;

/// Largest yaw rate either controller commands [deg/s].
pub const W_MAX_DEG_S: f32 = 30.0;
/// Speed of the learned policies: 90 km/h [m/s].
pub const CRUISE_SPEED_M_S: f32 = 25.0;
/// Control period \[s\] (10 Hz).
pub const TICK_S: f32 = 0.1;
/// Largest acceleration of the car [m/s²]: a passenger car's full throttle at
/// highway speed (0–100 km/h in about 9 s). Both controllers command speeds
/// reachable within it, and the simulated car is limited to it.
pub const ACCEL_MAX_M_S2: f32 = 3.0;
/// Largest deceleration of the car [m/s²]: an emergency stop on dry asphalt
/// (about 0.8 g). The gates plan with it; the simulated car is limited to it.
pub const DECEL_MAX_M_S2: f32 = 8.0;
/// Comfortable deceleration [m/s²] (IDM's usual comfortable braking): the
/// safe controller brakes harder only when its stopping cap needs it. (The
/// simulator's judge has its own hard-braking threshold and imports none of
/// these constants.)
pub const DECEL_COMFORT_M_S2: f32 = 3.0;

/// `target` [m/s] limited to what the car reaches in one tick from
/// `current` [m/s]: within `−DECEL_MAX_M_S2 … +ACCEL_MAX_M_S2`, never below 0
/// and never above [`MAX_SPEED_M_S`], the largest speed a frame may
/// report (without that bound, ticks that dead-reckon the last frame through
/// an outage could raise the command by one tick's acceleration each).
pub fn reachable_speed(target: f32, current: f32) -> f32 {
    let lo = (current - DECEL_MAX_M_S2 * TICK_S).max(0.0);
    let hi = current + ACCEL_MAX_M_S2 * TICK_S;
    // max/min rather than clamp: no panic even if `current` is not finite.
    target.max(lo).min(hi.min(MAX_SPEED_M_S)).max(0.0)
}

/// The highest speed [m/s] at which the car, after one more tick at that
/// speed, can still stop `room_m` \[m\] short of where the car ahead, now at
/// `v_front_m_s` [m/s], would stop if both braked at `decel_m_s2` [m/s²]:
/// the positive root of `v·TICK_S + v²/(2·decel) = room + v_front²/(2·decel)`
/// (0 when the right-hand side is ≤ 0). Assuming the car ahead may brake as
/// hard as we can makes the cap hold behind a car that is slowing down.
pub fn max_following_speed(room_m: f32, v_front_m_s: f32, decel_m_s2: f32) -> f32 {
    let reach = room_m + v_front_m_s * v_front_m_s / (2.0 * decel_m_s2);
    if reach <= 0.0 {
        return 0.0;
    }
    decel_m_s2 * (libm::sqrtf(TICK_S * TICK_S + 2.0 * reach / decel_m_s2) - TICK_S)
}
