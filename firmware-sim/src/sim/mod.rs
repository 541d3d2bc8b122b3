//! The host simulator (feature `sim`). Built so far: the NGSIM trajectory
//! format ([`ngsim`]). The highway, traffic generator, expert, evaluation and
//! report are the rest of the firmware-sim issue.

pub mod ngsim;
