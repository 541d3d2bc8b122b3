//! The integer-only path for FPU-less ECUs (Cortex-M0/M3, soft-float M4
//! builds): the same network shape as [`crate::Network`], evaluated with
//! `i16` weights and activations, `i32`/`i64` accumulators and integer
//! activations, including the variance decomposition. No floating-point
//! operation runs in [`QNetwork::evaluate`]; CI checks that its soft-float
//! Cortex-M build calls no `__aeabi_f*`/`__aeabi_d*` routine.
//!
//! # Formats
//!
//! | quantity | type | format |
//! |---|---|---|
//! | raw input feature | `i32` | Q16.16 (value · 2^16) |
//! | normalised input z | `i16` | Q3.12, saturated to ±8 |
//! | weight of output i | `i16` | `round(w · 2^e_i)`, exponent `e_i` ∈ 0..=24 per output |
//! | bias of output i | `i32` | Q(e_i + q_in): q_in = 12 (layer 1) or 15 |
//! | accumulator | `i32` | Q(e_i + q_in); cannot overflow (below) |
//! | hidden activation | `i16` | Q15, tanh in [−32767, 32767] |
//! | logit | `i32` | Q12 |
//! | mixture weight π | `u32` | Q15 (1.0 = 32768) |
//! | component mean μ (normalised) | `i32` | Q16 |
//! | variance (normalised and raw) | `u64` | Q32 |
//! | outputs: μ, mean | `i32` | Q16.16 raw units |
//! | outputs: Σ, explained, unexplained | `u64` | Q32 raw units² |
//!
//! Rounding: every right shift rounds half up; every narrowing saturates.
//!
//! # Integer activations
//!
//! | function | input | output | max. error (tested against f64 on every input / a dense sweep) |
//! |---|---|---|---|
//! | tanh | Q12 `i32` (saturates at ±8) | Q15 `i32`, `[−32767, 32767]` | 5 LSB = 1.5e-4 |
//! | exp(−x) | Q12 `i32` ≥ 0 (negative reads 0) | Q30 `u32`, `(0, 2^30]` | 2e-6 relative (+1 LSB) |
//! | sigmoid | Q12 `i32` | Q30 `u32`, `[0, 2^30]` | 2e-6 relative (+1 LSB) |
//! | softmax | Q12 logits | Q15 weights, sum within ±K/2 LSB of 32768 | 2 LSB per weight |
//!
//! # Overflow analysis
//!
//! * Dense layers: `|x| ≤ 2^15`; the loader admits a layer only if
//!   `Σ_j |w_ij|·2^15 + |b_i| ≤ 2^31 − 1` for every output, so the `i32`
//!   accumulator is exact.
//! * Normalisation: `|x − offset| < 2^32`, `scale < 2^31`: the `i64` product
//!   is exact; the result saturates to `i16`.
//! * Softmax: `e_k ≤ 2^15` after rounding, `Σ e ≤ K·2^15 < 2^28`, and
//!   `e_k · 2^15 ≤ 2^30` fits `u32`.
//! * Mean: `π·μ < 2^46` per term, at most 4096 terms: `< 2^58` in `i64`.
//! * Explained: `|Δ|` is capped at `2^31 − 1`, so `Δ² < 2^62`; `π·Δ²/2^15`
//!   is computed as `(Δ² >> 15)·π + ((Δ² mod 2^15)·π >> 15)`, exact floor,
//!   `< 2^62`; sums saturate.
//! * Unexplained: `σ_max·sigmoid < 2^61` for σ_max < 2^15 (Q16 fits `i32`).
//! * Raw variances: `v · std²` in `u128`, then saturated to `u64`.
//!
//! # Error against the f32 path
//!
//! Measured on the driving model and the synthetic study, with the commands,
//! in docs/fixed-point/README.md.
//!
//! ```
//! use mdn_core::fixed::{QNetwork, QNetworkParts, QScratch};
//! // Two components at y = −1 and +1 (Q16 means: e = 0, bias in Q15 → ±32768 is ±1.0).
//! let parts = QNetworkParts { mean_b: [[-32768], [32768]], ..QNetworkParts::zeroed() };
//! let net = QNetwork::<2, 4, 4, 2, 1>::from_parts(parts)?;
//! let p = net.evaluate(&[0, 0], &mut QScratch::new());
//! assert_eq!(p.weights, [16384, 16384]);                 // ½, ½
//! assert_eq!(p.mean, [0]);
//! assert_eq!(p.explained, [1 << 32]);                   // 1.0 in Q32
//! assert_eq!(p.unexplained, [(5u64 << 32) / 2]);        // σ_max · sigmoid(0) = 2.5
//! # Ok::<(), mdn_core::BlobError>(())
//! ```

pub(crate) mod activation;
pub mod blob;
pub(crate) mod kernel;
pub(crate) mod network;
pub(crate) mod parts;

pub use blob::QBlob;
pub use network::{QLayer, QNetwork, QPrediction, QScratch, Q_HIDDEN, Q_RAW, Q_VAR, Q_WEIGHT, Q_Z};
pub use parts::QNetworkParts;

/// 2^16, one in Q16.16.
const Q16_ONE: f32 = (1u32 << Q_RAW) as f32;
/// 2^32, one in Q32.
const Q32_ONE: f32 = (1u64 << Q_VAR) as f32;

/// A raw f32 value in Q16.16, the input format of [`QNetwork::evaluate`]:
/// rounded to nearest (halves away from zero), saturated to `i32`, NaN
/// reads 0. A float operation — it runs where the features are produced, not
/// in the integer inference path.
///
/// ```
/// use mdn_core::fixed::q16_from_f32;
/// assert_eq!(q16_from_f32(1.5), 98_304);
/// assert_eq!(q16_from_f32(-1.0 / 131072.0), -1, "half an LSB rounds away from zero");
/// assert_eq!(q16_from_f32(1e30), i32::MAX);
/// assert_eq!(q16_from_f32(f32::NAN), 0);
/// ```
pub fn q16_from_f32(v: f32) -> i32 {
    // Scaling by 2^16 is exact (or overflows to ±∞), so rounding here equals
    // rounding the exact product.
    let scaled = libm::roundf(v * 65536.0);
    if scaled.is_nan() {
        0
    } else if scaled >= 2_147_483_647.0 {
        i32::MAX
    } else if scaled <= -2_147_483_648.0 {
        i32::MIN
    } else {
        scaled as i32
    }
}

/// A Q16.16 value (a [`QPrediction`] mean, μ or output offset) as f32:
/// rounded once to the nearest f32 (exact for `|v| < 2^24`, i.e. below 256.0).
///
/// ```
/// use mdn_core::fixed::q16_to_f32;
/// assert_eq!(q16_to_f32(98_304), 1.5);
/// assert_eq!(q16_to_f32(-1), -1.0 / 65536.0);
/// ```
pub fn q16_to_f32(v: i32) -> f32 {
    v as f32 / Q16_ONE
}

/// A Q32 value (a [`QPrediction`] variance, in units²) as f32: rounded once
/// to the nearest f32.
///
/// ```
/// use mdn_core::fixed::q32_to_f32;
/// assert_eq!(q32_to_f32(5 << 31), 2.5);
/// ```
pub fn q32_to_f32(v: u64) -> f32 {
    v as f32 / Q32_ONE
}

/// A Q16.16 value as f64, exactly (host tools).
///
/// ```
/// assert_eq!(mdn_core::fixed::q16_to_f64(-98_304), -1.5);
/// ```
pub fn q16_to_f64(v: i32) -> f64 {
    f64::from(v) / f64::from(Q16_ONE)
}

/// A Q32 value as f64 (host tools): exact below 2^53, else rounded once.
///
/// ```
/// assert_eq!(mdn_core::fixed::q32_to_f64(1 << 30), 0.25);
/// ```
pub fn q32_to_f64(v: u64) -> f64 {
    v as f64 / f64::from(Q32_ONE)
}

/// The paper's network in fixed point.
pub type QPaperNetwork = QNetwork<7, 256, 256, 10, 2>;
