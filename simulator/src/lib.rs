//! # ualfd-simulator
//!
//! The host highway simulator that drives the 10 Hz controller,
//! [`ualfd_controller`] (every simulated tick runs exactly that code):
//! the NGSIM trajectory format ([`ngsim`]), the road, ego and sensors
//! ([`world`]), the judge of collisions ([`judge`]), the IDM/MOBIL traffic
//! generator with its presets ([`traffic`]) and statistics
//! ([`traffic_stats`]), starts by vehicle replacement ([`start`]), the
//! replayed or reactive traffic of an episode ([`reactive`]), the episode
//! runner with the paper's metrics ([`episode`]), and the experts whose
//! drives are the demonstrations: the paper's ([`expert`]) and the
//! speed-aware one for dense traffic ([`speed_expert`]).
//!
//! The studies built on it (evaluation, seeds, sweep, shift, faults,
//! reports) are the `ualfd-studies` crate. The rules are in
//! `docs/driving/method.md`.
//!
//! Units everywhere: metres, seconds, m/s; angles in degrees,
//! counter-clockwise positive, the road direction is 0.
#![forbid(unsafe_code)]

pub mod episode;
pub mod expert;
pub mod judge;
pub mod ngsim;
pub mod reactive;
pub mod speed_expert;
pub mod start;
pub mod traffic;
pub mod traffic_stats;
pub mod world;
