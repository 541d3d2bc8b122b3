//! # ualfd-controller
//!
//! The controller an ECU runs every 10 Hz tick: sensor frame → plausibility
//! → features → `mdn-core` inference and variance decomposition → mode
//! switch → heading or safe controller → `(v, w)` command. `no_std` without
//! features, no heap, RAM fixed at compile time, no `unsafe`; the host
//! simulator (`firmware-sim`) drives exactly this code.
//!
//! Conventions (the paper's, with our deviations in
//! `docs/driving/method.md`). Units everywhere: metres, seconds, m/s; angles
//! in degrees, counter-clockwise positive, the road direction is 0.
//!
//! * Features, 7-dim: `(dF_L, dF_C, dF_R, dB_L, dB_C, dB_R, d_dev)` — gaps
//!   \[m\] to the closest car ahead / behind in the left, own and right lane,
//!   and the signed lateral deviation \[m\] from the lane centre (positive =
//!   right of centre). A lane that does not exist reads 0 (blocked); no car
//!   within [`SENSING_RANGE_M`] reads the range.
//! * Policy output: `(cos θ, sin θ)` of the desired heading relative to the
//!   road, followed by the heading controller
//!   `w = clamp(2 · sign(θdiff) · θdiff², ±W_MAX_DEG_S)` [deg/s].
//! * Safe controller (paper): `v = vF_C − 5` if `dF_C < 3 m`, `vB_C + 3` if
//!   `dB_C < 3 m`, else `(vF_C + vB_C)/2`; `w = −5·θ_dev + 50·d_dev` [deg/s],
//!   also clamped to `±W_MAX_DEG_S`. Our additions, because a real car has
//!   finite acceleration ([`ACCEL_MAX_M_S2`], [`DECEL_MAX_M_S2`]): the speed
//!   is capped so the car can still stop behind the car ahead, braking is
//!   comfortable ([`DECEL_COMFORT_M_S2`]) unless that cap needs more, every
//!   speed command is one the car can reach in one tick, and a lane without a
//!   car in range ahead is assumed to move at the controller's lane-speed
//!   estimate (see [`control::safe_controller`]).
//! * Kinematics: the car is a unicycle ([`unicycle::Pose::step`]), the one
//!   model both the dead reckoning through a sensor outage and the simulator
//!   integrate.
//!
//! For ECUs without an FPU, [`fixed`] is the same tick in integer arithmetic
//! (Q16.16 frames and commands, the integer network, a Q32 variance gate):
//! [`fixed::QController`].
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
// `missing_docs` comes from the workspace lints. mdn-core's panic guards, for
// the deployable code (Cargo's lints cannot spare the unit tests, which index
// and unwrap): `panic-check/` proves at link time what these keep in view.
#![cfg_attr(
    not(test),
    deny(
        clippy::indexing_slicing,
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::unreachable,
        clippy::todo,
        clippy::unimplemented,
        clippy::arithmetic_side_effects
    )
)]

pub mod control;
pub mod controller;
pub mod fixed;
pub mod frame;
pub mod plausibility;
pub mod policy;
pub mod unicycle;

pub use control::{heading_controller, safe_controller, Command};
pub use controller::{Controller, Gate, Mode, Reason, Telemetry};
pub use frame::{SensorFrame, FEATURES, SPEED_FEATURES};
pub use plausibility::{Implausible, Plausibility, LANE_WIDTH_M};
pub use policy::{Ensemble, Inference, PolicyNet};

/// Sensing range of the gap features \[m\]: a gap with no car within it reads this.
pub const SENSING_RANGE_M: f32 = 60.0;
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
/// safe controller brakes harder only when its stopping cap needs it, and
/// the simulator's blame counts harder braking as the ego's doing.
pub const DECEL_COMFORT_M_S2: f32 = 3.0;

/// `target` [m/s] limited to what the car reaches in one tick from
/// `current` [m/s]: within `−DECEL_MAX_M_S2 … +ACCEL_MAX_M_S2`, never below 0
/// and never above [`frame::MAX_SPEED_M_S`], the largest speed a frame may
/// report (without that bound, ticks that dead-reckon the last frame through
/// an outage could raise the command by one tick's acceleration each).
pub fn reachable_speed(target: f32, current: f32) -> f32 {
    let lo = (current - DECEL_MAX_M_S2 * TICK_S).max(0.0);
    let hi = current + ACCEL_MAX_M_S2 * TICK_S;
    // max/min rather than clamp: no panic even if `current` is not finite.
    target.max(lo).min(hi.min(frame::MAX_SPEED_M_S)).max(0.0)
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
