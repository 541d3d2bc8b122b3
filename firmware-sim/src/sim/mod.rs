//! The host simulator: the NGSIM trajectory format
//! ([`ngsim`]), the road, ego and sensors ([`world`]), the judge of
//! collisions ([`judge`]), the IDM/MOBIL
//! traffic generator with its presets ([`traffic`]) and statistics
//! ([`traffic_stats`]), starts by vehicle replacement ([`start`]), the
//! replayed or reactive traffic of an episode ([`reactive`]), the episode
//! runner with the paper's metrics ([`episode`]), the expert with its
//! demonstrations ([`expert`]) and its speed-aware variant for dense traffic
//! ([`speed_expert`]) with that family's demonstrations ([`speed_family`]),
//! the six-policy evaluation ([`eval`]), fault injection ([`faults`]), the
//! pipeline and report ([`pipeline`]), the tables over several training
//! seeds ([`seeds`]), the variance gate's operating curve ([`sweep`]), the evidence-grade
//! study over training seeds on frozen test starts ([`study`]), the
//! distribution-shift study ([`shift`]) over training seeds ([`shift_seeds`])
//! with its nearest-demonstration index ([`nearest`]), and the figures ([`plot`]). The rules are in
//! `docs/driving/method.md`.

pub mod episode;
pub mod eval;
pub mod expert;
pub mod faults;
pub mod judge;
pub mod nearest;
pub mod ngsim;
pub mod pipeline;
pub mod plot;
pub mod reactive;
pub mod seeds;
pub mod shift;
pub mod shift_seeds;
pub mod speed_expert;
pub mod speed_family;
pub mod start;
pub mod study;
pub mod sweep;
pub mod traffic;
pub mod traffic_stats;
pub mod world;
