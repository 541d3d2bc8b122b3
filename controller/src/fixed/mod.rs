//! The integer controller tick, for ECUs without an FPU: the one
//! [`crate::Controller`] in Q16.16 arithmetic (`i32` as Q16.16, see
//! [`crate::scalar`]) with the integer network
//! ([`mdn_core::fixed::QNetwork`]), so a soft-float build calls no
//! floating-point routine in a tick (`qemu-cortex-m/check-no-float.sh`
//! checks it).
//!
//! Units and formats: every physical value is Q16.16 in the f32
//! controller's unit (m, m/s, m/s², deg, deg/s: [`q16`]); variances are Q32
//! (`u64`), as the integer network gives them. Where the integer and the
//! f32 tick disagree, it is at a threshold that a value straddles after
//! rounding (measured on the recorded drives: docs/fixed-point/README.md).
//!
//! The names below are the integer instances of the generic types.

pub mod q16;

use crate::control::Command;
use crate::controller::{Controller, Telemetry};
use crate::frame::{Frame, Input};
use crate::params::SENSING_RANGE_M;
use crate::plausibility::Plausibility;
use crate::policy::Inference;

/// [`crate::Controller`] in Q16.16, with no floating-point operation in
/// its tick.
pub type QController<'n, N> = Controller<'n, N, i32>;
/// [`crate::SensorFrame`] in Q16.16 (value · 2^16): metres, degrees, m/s.
pub type QSensorFrame = Frame<i32>;
/// [`crate::Command`] in Q16.16.
pub type QCommand = Command<i32>;
/// [`crate::Telemetry`] of the integer tick: Q16.16 command, Q32 variances.
pub type QTelemetry = Telemetry<i32>;
/// [`crate::frame::Input`] of Q16.16 frames.
pub type QInput<'f> = Input<'f, i32>;
/// [`crate::Plausibility`] on Q16.16 frames.
pub type QPlausibility = Plausibility<i32>;
/// [`crate::Inference`] of the integer network in the integer tick.
pub type QInference = Inference<i32>;
/// [`SENSING_RANGE_M`] in Q16.16.
pub const SENSING_RANGE_Q16: i32 = q16::q16(SENSING_RANGE_M);
