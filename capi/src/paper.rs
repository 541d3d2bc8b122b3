//! The paper's network as the C API serves it: its sizes, the Rust types
//! behind the network storage, and its threshold in the gates' form.

/// Input features of the paper's network.
pub const UALFD_INPUTS: usize = 7;
/// Mixture components K of the paper's network.
pub const UALFD_MIXTURES: usize = 10;
/// Output dimension D of the paper's network: `(cos θ, sin θ)` of the heading.
pub const UALFD_OUTPUTS: usize = 2;

/// Principal directions R of the feature density the C API serves (the
/// trainer's `DENSITY_RANK`).
pub const UALFD_DENSITY_RANK: usize = 16;
/// Components C of that density (the trainer's `DENSITY_COMPONENTS`).
pub const UALFD_DENSITY_COMPONENTS: usize = 8;

/// The feature density behind [`crate::ualfd_density_t`]: over the paper
/// network's 256 last-layer features.
pub type Density = mdn_core::novelty::FeatureDensity<256, UALFD_DENSITY_RANK, UALFD_DENSITY_COMPONENTS>;
/// The integer feature density behind [`crate::ualfd_qdensity_t`].
pub type QDensity = mdn_core::novelty::QFeatureDensity<256, UALFD_DENSITY_RANK, UALFD_DENSITY_COMPONENTS>;

/// The network type behind [`crate::ualfd_net_t`].
pub type Net = mdn_core::PaperNetwork;
/// The network type behind [`crate::ualfd_qnet_t`].
pub type QNet = mdn_core::fixed::QPaperNetwork;

/// ln of a Q32 threshold (how a fixed-point blob stores its calibrated
/// one), the form the controllers' gates take.
pub(crate) fn ln_of_q32(q: Option<u64>) -> Option<f32> {
    q.map(|q| libm::logf(mdn_core::fixed::q32_to_f32(q)))
}
