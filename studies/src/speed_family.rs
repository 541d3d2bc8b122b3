//! The speed-aware policy family, our extension beyond the paper: the
//! paper's policy only steers at 90 km/h and cannot drive US-101 densities,
//! so this family's expert ([`ualfd_simulator::speed_expert`]) controls its speed
//! as well as its lane, and its networks read
//! [`ualfd_controller::SPEED_FEATURES`] features (the paper's seven, the
//! ego's speed and the own lane's relative speeds) and output
//! `(cos θ, sin θ, acceleration)`. The firmware is the same: the
//! [`ualfd_controller::Controller`] takes the family from the network's
//! sizes, and the six policies are the paper's six on these networks.
//!
//! The demonstrations cycle through every built-in preset (recording `i`
//! is [`TrafficPreset::ALL`]`[i % 3]`), so the family is trained on the
//! densities it is evaluated on; the paper's family is trained on the
//! sparse preset only.

use crate::pipeline::{gather, PipelineConfig};
use ualfd_simulator::expert::DemoStats;
use ualfd_simulator::speed_expert::{collect, SpeedDemo};
use ualfd_simulator::traffic::{generate, TrafficPreset};

/// Frames of a demonstration recording (150 s at 10 Hz).
pub const DEMO_FRAMES: u32 = 1500;

/// The traffic seed of demonstration recording `i` of pipeline seed `seed`
/// (disjoint from the paper family's `1000·seed + 10 000 + i`).
pub fn demo_seed(seed: u64, i: usize) -> u64 {
    seed.wrapping_mul(1000).wrapping_add(20_000 + i as u64)
}

/// The speed-aware expert's demonstrations on `cfg.demo_traffic`
/// recordings cycling through the presets, `cfg.demo_episodes` episodes
/// each; in parallel, in recording order (the same rows on any number of
/// threads). A progress bar over the recordings if `progress`.
pub fn demonstrations(cfg: &PipelineConfig, progress: bool) -> (Vec<SpeedDemo>, DemoStats) {
    gather(0..cfg.demo_traffic, progress, |i| {
        let seed = demo_seed(cfg.seed, i);
        let preset = TrafficPreset::ALL[i % TrafficPreset::ALL.len()];
        collect(&generate(&preset.config(seed, DEMO_FRAMES)), cfg.demo_episodes, seed)
    })
}
