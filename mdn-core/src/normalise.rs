//! How every input is normalised: the z-score and its clamp.

/// Normalised inputs are clamped to `±NORM_CLAMP` standard deviations, so a
/// huge but finite raw feature cannot overflow the first layer. Training data
/// lies far inside (|z| ≲ 10), so the clamp never acts on in-distribution
/// inputs.
pub const NORM_CLAMP: f32 = 1.0e4;

/// The z-score of one raw feature as every network sees it:
/// `((x − mean) / std)` clamped to `±`[`NORM_CLAMP`]. `std` is the blob's
/// (> 0, it includes the `+1e-8` of the format). The trainer and the
/// simulator's distance measures call this too, so there is one definition.
///
/// ```
/// assert_eq!(mdn_core::z_score(3.0, 1.0, 0.5), 4.0);
/// assert_eq!(mdn_core::z_score(1e30, 0.0, 1.0), mdn_core::NORM_CLAMP);
/// ```
#[inline]
pub fn z_score(x: f32, mean: f32, std: f32) -> f32 {
    ((x - mean) / std).clamp(-NORM_CLAMP, NORM_CLAMP)
}
