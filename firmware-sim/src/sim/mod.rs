//! The host simulator (feature `sim`). Built so far: the NGSIM trajectory
//! format ([`ngsim`]) and the road, ego and sensors ([`world`]). The traffic
//! generator, expert, evaluation and report are the rest of the firmware-sim
//! issue.

pub mod ngsim;
pub mod traffic;
pub mod world;
