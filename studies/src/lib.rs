//! # ualfd-studies
//!
//! The driving studies on the [simulator](ualfd_simulator), and the `driving-study`
//! binary that runs them: the six-policy evaluation ([`eval`]), fault
//! injection ([`faults`]), the pipeline from demonstrations to blobs and
//! report ([`pipeline`]), the speed-aware family's demonstrations
//! ([`speed_family`]), the tables over several training seeds ([`seeds`]),
//! the variance gate's operating curve ([`sweep`]), the evidence-grade
//! study over training seeds on frozen test starts ([`study`]), the
//! distribution-shift study ([`shift`]) over training seeds
//! ([`shift_seeds`]) with its nearest-demonstration index ([`nearest`]),
//! and the figures ([`plot`]); the command line is [`cli`]. The rules are
//! in `docs/driving/method.md`.
//!
//! Units everywhere: metres, seconds, m/s; angles in degrees,
//! counter-clockwise positive, the road direction is 0.
#![forbid(unsafe_code)]

pub mod cli;
pub mod eval;
pub mod faults;
pub mod mc_gate;
pub mod nearest;
pub mod novelty_blobs;
pub mod pipeline;
pub mod plot;
pub mod seeds;
pub mod shift;
pub mod shift_seeds;
pub mod speed_family;
pub mod study;
pub mod sweep;
