//! Novelty signals: how far a state is from what the network was trained
//! on, computed beside the forward pass without sampling.
//!
//! The explained variance is the paper's epistemic signal, but nothing
//! makes it grow away from the data: a network can be confidently wrong
//! there. The two signals here are distance-aware by construction:
//!
//! * [`Coreset`]: the squared Euclidean distance from the z-scored input to
//!   the nearest of `N` stored training rows (a k-center coreset, chosen by
//!   the trainer). Cost: `N · IN` subtract-multiply-adds per query.
//! * [`FeatureDensity`]: `−2 ln` of a Gaussian-mixture density of the last
//!   hidden layer's features (after Mukhoti et al.'s DDU, class-free),
//!   low-rank: an orthonormal projection onto `R` principal directions,
//!   `C` diagonal components there, and one isotropic variance for the
//!   residual outside them. It reads the features the forward pass left in
//!   [`crate::Scratch::features`], so it costs `R · H` multiply-adds and no
//!   second pass.
//!
//! Both are larger for a more novel state, and both are computed with plain
//! multiplies and adds in a fixed order (no fused multiply-add), so they
//! give the same bits on every target. A threshold is calibrated on held-out
//! data by whoever builds the signal (the trainer).
//!
//! Both are built from checked parts ([`CoresetParts`], [`FeatureDensityParts`]):
//! every value finite, every precision ≥ 0, the row count within capacity.

pub mod blob;
mod coreset;
mod feature_density;
mod q_coreset;
mod q_feature_density;
mod stored;

pub use coreset::{Coreset, CoresetParts};
pub use feature_density::{FeatureDensity, FeatureDensityParts};
pub use q_coreset::{QCoreset, QCoresetParts, Q_CORESET_Z, Q_DISTANCE};
pub use q_feature_density::{QFeatureDensity, QFeatureDensityParts, Q_PRECISION, Q_SCORE};
