//! The host simulator (feature `sim`). Built so far: the NGSIM trajectory
//! format ([`ngsim`]), the road, ego and sensors ([`world`]), the IDM/MOBIL
//! traffic generator ([`traffic`]), the episode runner with the paper's
//! metrics ([`episode`]) and the expert with its demonstrations ([`expert`]).
//! Training the driving models, the evaluation and the report are the rest
//! of the firmware-sim issue.

pub mod episode;
pub mod eval;
pub mod expert;
pub mod ngsim;
pub mod pipeline;
pub mod plot;
pub mod traffic;
pub mod world;
