//! The host simulator (feature `sim`). Built so far: the NGSIM trajectory
//! format ([`ngsim`]), the road, ego and sensors ([`world`]), the IDM/MOBIL
//! traffic generator ([`traffic`]), the episode runner with the paper's
//! metrics ([`episode`]), the expert with its demonstrations ([`expert`]),
//! the six-policy evaluation ([`eval`]), the pipeline and report
//! ([`pipeline`]) and the figures ([`plot`]). The learned policies do not yet
//! drive well; see the README.

pub mod episode;
pub mod eval;
pub mod expert;
pub mod faults;
pub mod ngsim;
pub mod pipeline;
pub mod plot;
pub mod reactive;
pub mod start;
pub mod traffic;
pub mod traffic_stats;
pub mod world;
