#![doc = include_str!("../README.md")]
//!
//! ## The API
//!
//! * [`Network`] with [`Scratch`] and [`Prediction`]: compile-time sizes;
//!   [`Network::load_into`] and [`Network::evaluate`]. [`PaperNetwork`] is the
//!   paper's network.
//! * [`Mixture`] and [`Uncertainty`]: π, μ, Σ and the decomposition, with
//!   its formulas; [`ComponentSplit`] for one component.
//! * [`DynNetwork`] and [`DynPrediction`]: sizes known at run time.
//! * [`Blob`] and the [`blob`] module: the f32 weight-blob format
//!   ([`blob::Section`], [`blob::write`], [`blob::checksum`]).
//! * [`Error`] (evaluation) and [`BlobError`] (loading), with [`Field`],
//!   [`Dim`] and [`Buffer`] naming what was wrong.
//! * [`ensemble`]: M network blobs as one checked blob, for a deep ensemble.
//! * [`fixed`]: the integer path ([`fixed::QNetwork`], [`fixed::QBlob`],
//!   Q-format conversions) and its blob format ([`fixed::blob`]).
//! * [`novelty`]: distance-aware signals beside the forward pass (a feature
//!   density, a coreset distance; f32 and integer) and their blob format.
//! * [`mc_dropout`]: MC dropout's stochastic passes, heap-free, masks from a
//!   seeded stream (the shift study's sampling baseline, for its ECU cost).
//! * [`signed`]: an Ed25519 signature and a model version around any blob,
//!   checked before it is loaded ([`signed::verify`]).
//! * [`codegen`]: networks as Rust expressions for flash `static`s.
//! * [`layout`]: where each weight is stored, for exporters.
//! * [`activation`]: the scalar tanh and sigmoid the evaluator uses, and their
//!   clamps; [`z_score`] and [`NORM_CLAMP`]: how every input is normalised.
#![cfg_attr(not(test), no_std)]
// `deny`, not `forbid`: the hand-written SIMD kernels (one module per
// instruction set, each behind its own `#[allow(unsafe_code)]`) are the only
// unsafe code, and every other module stays free of it.
#![deny(unsafe_code)]
#![deny(missing_docs)]
#![deny(
    clippy::indexing_slicing,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::unreachable,
    clippy::todo,
    clippy::unimplemented,
    clippy::arithmetic_side_effects
)]
// The guards above are for the deployable code; unit tests index and unwrap.
#![cfg_attr(
    test,
    allow(
        clippy::indexing_slicing,
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::arithmetic_side_effects
    )
)]
#![warn(rustdoc::unescaped_backticks)]

pub mod activation;
pub mod blob;
pub mod codegen;
mod crc32;
mod dynamic;
pub mod ensemble;
mod error;
pub mod fixed;
mod forward;
mod kernel;
pub mod layout;
pub mod mc_dropout;
mod mixture;
mod network;
mod normalise;
pub mod novelty;
mod parts;
pub mod signed;
mod test_rng;

pub use blob::Blob;
pub use dynamic::{DynNetwork, DynPrediction};
pub use error::{BlobError, Buffer, Dim, Error, Field};
pub use mixture::{ComponentSplit, Mixture, Uncertainty};
pub use network::{Network, Prediction, Scratch};
pub use normalise::{z_score, NORM_CLAMP};
pub use parts::NetworkParts;

/// Not part of the API, and not covered by semantic versioning: the dense
/// kernels on their own, for per-stage instruction counts (the `qemu-cortex-m`
/// firmware) and benchmarks.
#[doc(hidden)]
pub mod __kernels {
    pub use crate::fixed::kernel::{dense_q, dense_q_portable};
    pub use crate::kernel::{dense, dense_portable, dense_tanh, dense_tanh_with, dense_with, Isa};

    /// [`crate::Network::evaluate`] by the dense kernels `isa` (scalar or
    /// AVX2; AVX2 asked for on a processor without it runs the scalar ones).
    ///
    /// # Errors
    /// As [`crate::Network::evaluate`].
    pub fn evaluate_with<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize>(
        net: &crate::Network<IN, H1, H2, K, D>,
        isa: Isa,
        x: &[f32; IN],
        scratch: &mut crate::Scratch<H1, H2>,
    ) -> Result<crate::Prediction<K, D>, crate::Error> {
        net.evaluate_with(isa, x, scratch)
    }
}

/// Not part of the API, and not covered by semantic versioning: the
/// workspace's one test generator, SplitMix64 (tests, benchmarks, golden
/// files, the Cortex-M test firmware).
#[doc(hidden)]
pub mod __test_rng {
    pub use crate::test_rng::SplitMix64;
}

/// The paper's network: 7 features → 256 → 256 → K = 10 components over D = 2
/// outputs, `(cos θ, sin θ)` of the desired heading.
pub type PaperNetwork = Network<7, 256, 256, 10, 2>;
