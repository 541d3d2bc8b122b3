//! The host simulator (feature `sim`). Built so far: the NGSIM trajectory
//! format ([`ngsim`]), the road, ego and sensors ([`world`]), the IDM/MOBIL
//! traffic generator ([`traffic`]) and the episode runner with the paper's
//! metrics ([`episode`]). The expert, demonstrations, evaluation and report
//! are the rest of the firmware-sim issue.

pub mod episode;
pub mod ngsim;
pub mod traffic;
pub mod world;
