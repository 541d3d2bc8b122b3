//! # firmware-sim
//!
//! The host simulator that drives the 10 Hz controller, [`ualfd_controller`]
//! (its own `no_std` crate, `controller/`; every simulated tick
//! runs exactly that code): NGSIM replay and generated traffic, the expert
//! and its demonstrations, the six-policy evaluation and the report
//! (`firmware-sim pipeline`), in [`sim`].
//!
//! Units everywhere: metres, seconds, m/s; angles in degrees,
//! counter-clockwise positive, the road direction is 0.
#![forbid(unsafe_code)]

pub mod sim;
