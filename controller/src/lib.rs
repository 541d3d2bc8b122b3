//! # ualfd-controller
//!
//! The controller an ECU runs every 10 Hz tick: sensor frame → plausibility
//! → features → `mdn-core` inference and variance decomposition → mode
//! switch → heading or safe controller → `(v, w)` command. `no_std` without
//! features, no heap, RAM fixed at compile time, no `unsafe`; the host
//! simulator (`driving-study`) drives exactly this code.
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
//!   integrate (the dead reckoning writes the same step over the tick's
//!   arithmetic; in f32 it gives the same bits, tested).
//!
//! The tick is written once, generic over its arithmetic ([`Scalar`]): f32,
//! and for ECUs without an FPU `i32` as Q16.16 (Q16.16 frames and commands,
//! the integer network, a Q32 variance gate: [`fixed::QController`]).
//!
//! | module | what |
//! |---|---|
//! | [`params`] | every parameter in SI units |
//! | [`scalar`] | the arithmetic: [`Scalar`] for f32 and Q16.16 |
//! | [`frame`] | [`Frame`], its validation and features; [`frame::Input`] |
//! | [`plausibility`] | [`Plausibility`] across frames |
//! | [`control`] | heading and safe controllers, stopping envelope, [`Command`] |
//! | [`policy`] | [`PolicyNet`]: what the tick needs from a network; [`Ensemble`] |
//! | [`novelty`] | [`WithNovelty`]: a network with a novelty signal, for [`Gate::Novelty`] |
//! | [`controller`] | [`Controller`]: the tick, [`Gate`], [`Telemetry`] |
//! | [`fixed`] | the Q16.16 names and operations ([`fixed::q16`]) |
//! | [`unicycle`] | the car's kinematics, the simulator's ego car |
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
pub mod novelty;
pub mod params;
pub mod plausibility;
pub mod policy;
pub mod scalar;
pub mod unicycle;

pub use control::{heading_controller, max_following_speed, reachable_speed, safe_controller, Command};
pub use controller::{Controller, Gate, Mode, Reason, Telemetry};
pub use frame::{Frame, SensorFrame, FEATURES, SPEED_FEATURES};
pub use novelty::{NoveltySignal, WithNovelty};
pub use params::{
    ACCEL_MAX_M_S2, CRUISE_SPEED_M_S, DECEL_COMFORT_M_S2, DECEL_MAX_M_S2, LANE_WIDTH_M, SENSING_RANGE_M, TICK_S,
    W_MAX_DEG_S,
};
pub use plausibility::{Implausible, Plausibility};
pub use policy::{Ensemble, Inference, InferenceError, InferenceErrorKind, PolicyNet};
pub use scalar::Scalar;
