//! The controller firmware (`no_std`). Conventions (design.md):
//!
//! * Features, 7-dim: `(dF_L, dF_C, dF_R, dB_L, dB_C, dB_R, d_dev)` — gaps
//!   [m] to the closest car ahead / behind in the left, own and right lane,
//!   and the signed lateral deviation [m] from the lane centre (positive =
//!   right of centre). A lane that does not exist reads 0 (blocked); no car
//!   within [`SENSING_RANGE_M`] reads the range.
//! * Policy output: `(cos θ, sin θ)` of the desired heading relative to the
//!   road, followed by the heading controller
//!   `w = clamp(2 · sign(θdiff) · θdiff², ±W_MAX_DEG_S)` [deg/s].
//! * Safe controller (paper): `v = vF_C − 5` if `dF_C < 3 m`, `vB_C + 3` if
//!   `dB_C < 3 m`, else `(vF_C + vB_C)/2`; `w = −5·θ_dev + 50·d_dev` [deg/s],
//!   also clamped to `±W_MAX_DEG_S`.

pub mod control;
pub mod controller;
pub mod frame;
pub mod policy;

pub use control::{heading_controller, safe_controller, Command};
pub use controller::{Controller, Gate, Mode, Reason, Telemetry};
pub use frame::{SensorFrame, FEATURES};
pub use policy::{Inference, PolicyNet};

/// Sensing range of the gap features [m]: a gap with no car within it reads this.
pub const SENSING_RANGE_M: f32 = 60.0;
/// Largest yaw rate either controller commands [deg/s].
pub const W_MAX_DEG_S: f32 = 30.0;
/// Speed of the learned policies: 90 km/h [m/s].
pub const CRUISE_SPEED_M_S: f32 = 25.0;
/// Control period [s] (10 Hz).
pub const TICK_S: f32 = 0.1;
