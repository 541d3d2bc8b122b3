//! # firmware-sim
//!
//! * [`firmware`] — the controller that runs every 10 Hz tick on the ECU:
//!   sensor frame → features → `mdn-core` inference and variance
//!   decomposition → mode switch → heading or safe controller → `(v, w)`
//!   command. `no_std`, no heap, RAM fixed at compile time; the simulator
//!   calls exactly this code.
//! * the simulator (feature `sim`, on by default) — NGSIM replay and
//!   generated traffic, the expert and its demonstrations, the six-policy
//!   evaluation and the report (`firmware-sim pipeline`).
//!
//! Units everywhere: metres, seconds, m/s; angles in degrees,
//! counter-clockwise positive, the road direction is 0.
#![cfg_attr(not(any(test, feature = "sim")), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod firmware;
#[cfg(feature = "sim")]
pub mod sim;
