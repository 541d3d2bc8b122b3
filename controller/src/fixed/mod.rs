//! The integer controller tick, for ECUs without an FPU: [`QController`]
//! runs the whole tick of [`crate::Controller`] — frame screening,
//! plausibility, lane-speed estimate, the integer network
//! ([`mdn_core::fixed::QNetwork`]), the variance gate, the hold, the heading
//! and safe controllers and dead reckoning — in integer arithmetic, so a
//! soft-float build calls no floating-point routine in a tick
//! (`qemu-cortex-m/check-no-float.sh` checks it).
//!
//! Units and formats: every physical value is Q16.16 in the f32
//! controller's unit (m, m/s, m/s², deg, deg/s: [`q16`]); variances are Q32
//! (`u64`), as the integer network gives them. Each function is the twin of
//! an f32 one, named in its docs, and the tests compare them; where the
//! integer and the f32 tick disagree, it is at a threshold that a value
//! straddles after rounding (measured on the recorded drives:
//! docs/fixed-point/README.md).
//!
//! | module | what |
//! |---|---|
//! | [`q16`] | Q16.16 multiply, divide, square root, sine, atan2, with error bounds |
//! | [`frame`] | [`QSensorFrame`], its validation and features |
//! | [`plausibility`] | [`QPlausibility`] |
//! | [`control`] | heading and safe controllers, stopping envelope, [`QCommand`] |
//! | [`policy`] | [`QPolicyNet`]: the integer network's MAP heading and variances |
//! | [`controller`] | [`QController`], [`QInput`], [`QTelemetry`] |

pub mod control;
pub mod controller;
pub mod frame;
pub mod plausibility;
pub mod policy;
pub mod q16;

pub use control::QCommand;
pub use controller::{QController, QInput, QTelemetry};
pub use frame::QSensorFrame;
pub use plausibility::QPlausibility;
pub use policy::{QInference, QPolicyNet};
