//! # mdn-core
//!
//! A `no_std`, heap-free, panic-free evaluator for Mixture Density Networks
//! with the sampling-free variance decomposition of Choi et al., *Uncertainty-
//! Aware Learning from Demonstration Using Mixture Density Networks with
//! Sampling-Free Variance Modeling*: one forward pass gives the mixture
//! mean and its total variance split into
//!
//! * **explained** variance `Σ_k π_k ‖μ_k − E[y|x]‖²` — epistemic: high where
//!   the model has not seen data; the signal to hand over to a safe controller;
//! * **unexplained** variance `Σ_k π_k Σ_k` — aleatoric: noise in the data.
//!
//! ```
//! use mdn_core::{Network, Scratch};
//!
//! // A tiny network: 2 inputs, hidden 4 and 4, K = 2 components, D = 1 output.
//! let mut net = Network::<2, 4, 4, 2, 1>::zeroed();
//! net.mean_b = [[-1.0], [1.0]];          // two components at y = -1 and y = +1
//! let mut scratch = Scratch::new();
//! let p = net.evaluate(&[0.3, -2.0], &mut scratch).unwrap();
//! assert_eq!(p.mixture.weights, [0.5, 0.5]);
//! assert_eq!(p.uncertainty.mean, [0.0]);
//! assert_eq!(p.uncertainty.explained, [1.0]);      // ½·1² + ½·1²
//! assert_eq!(p.uncertainty.unexplained, [2.5]);    // σ_max · sigmoid(0)
//! assert_eq!(p.uncertainty.total_sum(), 3.5);
//!
//! // NaN in, typed error out: never a NaN prediction.
//! assert!(net.evaluate(&[f32::NAN, 0.0], &mut scratch).is_err());
//! ```
//!
//! ## Where the weights live
//!
//! * **Flash, no copy** — decode the blob at build time into a `static`
//!   (see [`codegen`]); the evaluator reads the weights in place.
//! * **RAM, at run time** — [`Network::load_into`] validates a blob (magic,
//!   version, sizes, CRC-32, finite values) and fills caller-owned memory,
//!   e.g. a `static` or a `Box` on a host; on error nothing is changed.
//!
//! Both use the same [`Network`] type and the same kernels.
//!
//! ## Numbers and saturation
//!
//! * Inputs: NaN/±∞ → [`Error::NonFiniteInput`]. Finite inputs are z-scored
//!   with the blob's statistics and clamped to `±`[`network::NORM_CLAMP`].
//! * Hidden units: tanh by a rational approximation (error < 4e-7,
//!   [`activation::tanh`]), so every hidden value is in `[−1, 1]`.
//! * Heads: π by softmax with the maximum subtracted; Σ = σ_max ·
//!   sigmoid(raw), with raw clamped to ±80 so Σ ≥ σ_max·1.8e-35 > 0.
//! * Any non-finite result (only possible with extreme weights, say |w| >
//!   1e35) is reported as [`Error::NonFiniteOutput`], never returned.
//! * Every sum has a fixed order ([`kernel`]), so a given blob and input give
//!   the same bits on the host and on Cortex-M.
//!
//! ## Fixed point
//!
//! [`fixed`] is the integer-only twin for FPU-less cores: `i16` weights with
//! a per-output exponent, an `i32` accumulator that provably cannot overflow,
//! integer tanh/exp/sigmoid/softmax, and the variance decomposition in Q
//! formats (documented there), loaded from blob format version 2. No floating
//! point runs in [`fixed::QNetwork::evaluate`].
//!
//! ## RAM
//!
//! An evaluation needs a [`Scratch`] (`4·(H1+H2)` bytes, 2 KiB for the paper's
//! network) and a little stack for the outputs; the README's measured figures
//! give the Cortex-M4F one.
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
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

pub mod activation;
pub mod blob;
pub mod codegen;
pub mod crc32;
mod dynamic;
mod error;
pub mod fixed;
mod forward;
pub mod kernel;
pub mod mixture;
pub mod network;

pub use blob::Blob;
pub use dynamic::{DynNetwork, DynPrediction};
pub use error::{BlobError, Dim, Error, Field};
pub use mixture::{ComponentSplit, Mixture, Uncertainty};
pub use network::{Network, Prediction, Scratch};

/// The paper's network: 7 features → 256 → 256 → K = 10 components over D = 2
/// outputs, `(cos θ, sin θ)` of the desired heading.
pub type PaperNetwork = Network<7, 256, 256, 10, 2>;
