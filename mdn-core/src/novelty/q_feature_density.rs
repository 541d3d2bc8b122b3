//! The feature density in integers: the integer network's features (Q15),
//! no floating-point operation.

use crate::error::Error;
use crate::fixed::Q_VAR;
use crate::novelty::FeatureDensityParts;

/// Fraction bits of the precisions (`1/variance`).
pub const Q_PRECISION: u32 = 12;
/// Fraction bits of the score ([`QFeatureDensity::score`]).
pub const Q_SCORE: u32 = 16;

/// The parts of a [`QFeatureDensity`]: plain data, checked by
/// [`QFeatureDensity::from_parts`].
///
/// | field | type | format |
/// |---|---|---|
/// | `mean`, `basis` | `i16` | Q15 (the features' format; a basis entry of 1.0 saturates to 32 767) |
/// | `centres` | `i32` | Q15 |
/// | `precisions`, `residual_precision` | `u32` | Q12 (`1/variance`; up to 2^20) |
/// | `offsets` | `u32` | Q16 ([`Q_SCORE`]) |
#[derive(Clone, Debug, PartialEq)]
pub struct QFeatureDensityParts<const H: usize, const R: usize, const C: usize> {
    /// Mean of the training features, Q15.
    pub mean: [i16; H],
    /// The principal directions, Q15.
    pub basis: [[i16; H]; R],
    /// Component means in the projected space, Q15.
    pub centres: [[i32; R]; C],
    /// Component precisions, Q12.
    pub precisions: [[u32; R]; C],
    /// Component offsets, Q16.
    pub offsets: [u32; C],
    /// The residual's precision, Q12.
    pub residual_precision: u32,
}

/// [`FeatureDensity`](crate::novelty::FeatureDensity)'s score in integers,
/// on the integer network's features ([`QScratch::features`](crate::fixed::QScratch::features)):
/// the same formula, every product exact in `i64`, every shift rounding half
/// up and every sum saturating.
///
/// Arithmetic: `u = h − μ` (Q15, `|u| < 2^16`); `y_r = round(Σ_j w_rj u_j / 2^15)`
/// (Q15); `‖u‖²` and `Σ y_r²` in Q30; per component
/// `Σ_r p_cr · round((y_r − m_cr)² / 2^14)` (Q28) rounded to Q16, plus the offset;
/// the residual `max(0, ‖u‖² − Σ y²)` likewise. The error against the f32
/// score of the same parts is stated and tested on random features
/// (`q_feature_density::tests`): within `10⁻³` of the score plus `0.02`.
///
/// ```
/// use mdn_core::novelty::{QFeatureDensity, QFeatureDensityParts, Q_SCORE};
/// // Two features, one direction (the first axis), one unit component at 0.
/// let parts = QFeatureDensityParts {
///     mean: [0; 2],
///     basis: [[32767, 0]],
///     centres: [[0]],
///     precisions: [[1 << 12]],
///     offsets: [0],
///     residual_precision: 4 << 12,
/// };
/// let d = QFeatureDensity::from_parts(parts);
/// // h = (0, 0.5): off the subspace, 0.25 · 4 = 1.0.
/// assert_eq!(d.score(&[0, 16384]), 1 << Q_SCORE);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct QFeatureDensity<const H: usize, const R: usize, const C: usize> {
    pub(crate) parts: QFeatureDensityParts<H, R, C>,
    /// The gate's calibrated threshold on ln(score), from its blob.
    pub(crate) threshold: crate::network::Optional<f32>,
}

/// `x` shifted right by `s` with rounding half up (`x ≥ 0`).
#[inline(always)]
fn round_down(x: u64, s: u32) -> u64 {
    x.saturating_add((1u64 << s) >> 1) >> s
}

impl<const H: usize, const R: usize, const C: usize> QFeatureDensity<H, R, C> {
    /// Bytes of flash its values take.
    pub const BYTES: usize = 2 * H + 2 * R * H + 8 * R * C + 4 * C + 4;

    /// The density of `parts`. Every integer value is admissible (the
    /// arithmetic saturates); the sizes are checked at compile time: `H` at
    /// most 2^16, so that `‖u‖²` and every projection are exact in `i64`.
    pub const fn from_parts(parts: QFeatureDensityParts<H, R, C>) -> Self {
        let () = Self::SIZES;
        QFeatureDensity { parts, threshold: crate::network::Optional::<f32>::NONE }
    }

    /// Refuses, at compile time, sizes the overflow analysis does not cover.
    const SIZES: () = assert!(H <= 65_536, "a feature density over at most 2^16 features");

    /// The parts back.
    pub fn to_parts(&self) -> QFeatureDensityParts<H, R, C> {
        self.parts.clone()
    }

    /// The parts of the f32 density `p`, quantised (a floating-point
    /// operation, for the host): Q15 values saturate to `i16`, precisions to
    /// `u32` Q12, offsets to `u32` Q16; all round to nearest.
    ///
    /// # Errors
    /// [`Error::NonFiniteInput`] if a value is NaN or ±∞ (its position over
    /// the fields in declaration order).
    pub fn quantise(p: &FeatureDensityParts<H, R, C>) -> Result<QFeatureDensityParts<H, R, C>, Error> {
        let all = p
            .mean
            .iter()
            .chain(p.basis.as_flattened())
            .chain(p.centres.as_flattened())
            .chain(p.precisions.as_flattened())
            .chain(&p.offsets)
            .chain(core::iter::once(&p.residual_precision));
        if let Some(index) = all.clone().position(|v| !v.is_finite()) {
            return Err(Error::NonFiniteInput { index });
        }
        let q15 = |v: f32| libm::roundf(v * 32768.0).clamp(-32768.0, 32767.0) as i16;
        let unsigned =
            |v: f32, q: u32| libm::round(f64::from(v) * f64::from(1u32 << q)).clamp(0.0, 4_294_967_295.0) as u32;
        Ok(QFeatureDensityParts {
            mean: p.mean.map(q15),
            basis: p.basis.map(|r| r.map(q15)),
            centres: p.centres.map(|c| c.map(|v| libm::round(f64::from(v) * 32768.0).clamp(-2e9, 2e9) as i32)),
            precisions: p.precisions.map(|c| c.map(|v| unsigned(v, Q_PRECISION))),
            offsets: p.offsets.map(|v| unsigned(v, Q_SCORE)),
            residual_precision: unsigned(p.residual_precision, Q_PRECISION),
        })
    }

    /// The score of the features `h` (Q15, the integer network's last hidden
    /// layer), in Q16 ([`Q_SCORE`]); larger: rarer. Saturates at `u64::MAX`.
    pub fn score(&self, h: &[i16; H]) -> u64 {
        let p = &self.parts;
        let mut u = [0i32; H];
        let mut norm = 0u64; // Q30, < H · 2^32
        for ((u, &h), &m) in u.iter_mut().zip(h).zip(&p.mean) {
            *u = i32::from(h).wrapping_sub(i32::from(m)); // |u| < 2^16
            let sq = i64::from(*u).wrapping_mul(i64::from(*u)) as u64;
            norm = norm.saturating_add(sq);
        }
        let mut y = [0i64; R];
        let mut projected = 0u64; // Q30
        for (y, row) in y.iter_mut().zip(&p.basis) {
            let mut acc = 0i64; // Q30, |·| < H · 2^31
            for (&w, &u) in row.iter().zip(&u) {
                acc = acc.wrapping_add(i64::from(w).wrapping_mul(i64::from(u)));
            }
            // Round half up to Q15.
            *y = acc.saturating_add(1 << 14) >> 15;
            projected = projected.saturating_add(y.unsigned_abs().saturating_mul(y.unsigned_abs()));
        }
        let mut best = u64::MAX;
        for ((centre, precision), &offset) in p.centres.iter().zip(&p.precisions).zip(&p.offsets) {
            let mut s = 0u64; // Q28
            for ((&y, &m), &q) in y.iter().zip(centre).zip(precision) {
                let d = y.saturating_sub(i64::from(m)).unsigned_abs();
                let d2 = round_down(d.saturating_mul(d), 14); // Q16
                s = s.saturating_add(d2.saturating_mul(u64::from(q)));
            }
            let s = round_down(s, Q_PRECISION).saturating_add(u64::from(offset));
            if s < best {
                best = s;
            }
        }
        let residual = round_down(norm.saturating_sub(projected), 14); // Q16
        let r = round_down(residual.saturating_mul(u64::from(p.residual_precision)), Q_PRECISION);
        best.saturating_add(r)
    }

    /// [`Self::score`] in the integer tick's variance format, Q32
    /// ([`Q_VAR`]), saturated: what [`crate::fixed::QPrediction`]'s
    /// variances are, so that one gate compares either.
    pub fn score_q32(&self, h: &[i16; H]) -> u64 {
        score_to_q32(self.score(h))
    }
}

/// A Q16 score in Q32, saturated.
pub(crate) fn score_to_q32(s: u64) -> u64 {
    if s > u64::MAX >> (Q_VAR - Q_SCORE) {
        u64::MAX
    } else {
        s << (Q_VAR - Q_SCORE)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::novelty::FeatureDensity;
    use crate::test_rng::SplitMix64;

    /// A random density over 32 features, 4 orthonormal directions (signed
    /// unit vectors spread over the features), 3 components.
    fn parts(rng: &mut SplitMix64) -> FeatureDensityParts<32, 4, 3> {
        let mut basis = [[0.0f32; 32]; 4];
        for (r, row) in basis.iter_mut().enumerate() {
            // Four disjoint blocks of 8 features, each a unit vector.
            for j in 0..8 {
                row[r * 8 + j] = if rng.unit() < 0.5 { -1.0 } else { 1.0 } / 8f32.sqrt();
            }
        }
        FeatureDensityParts {
            mean: core::array::from_fn(|_| rng.uniform(-0.3, 0.3)),
            basis,
            centres: core::array::from_fn(|_| core::array::from_fn(|_| rng.uniform(-1.0, 1.0))),
            precisions: core::array::from_fn(|_| core::array::from_fn(|_| rng.uniform(0.5, 200.0))),
            offsets: core::array::from_fn(|_| rng.uniform(0.0, 30.0)),
            residual_precision: rng.uniform(1.0, 500.0),
        }
    }

    #[test]
    fn the_integer_score_follows_the_f32_one() {
        let mut rng = SplitMix64(9);
        let mut worst = 0.0f64;
        for _ in 0..20 {
            let p = parts(&mut rng);
            let f = FeatureDensity::from_parts(p.clone()).unwrap();
            let q = QFeatureDensity::from_parts(QFeatureDensity::quantise(&p).unwrap());
            for _ in 0..50 {
                let h: [f32; 32] = core::array::from_fn(|_| rng.uniform(-0.99, 0.99));
                let hq = h.map(|v| libm::roundf(v * 32768.0) as i16);
                // The f32 score of the features the integers see.
                let want = f64::from(f.score(&hq.map(|v| f32::from(v) / 32768.0)).unwrap());
                let got = q.score(&hq) as f64 / 65536.0;
                let err = (got - want).abs() / (1e-3 * want + 0.02);
                worst = worst.max(err);
            }
        }
        assert!(worst <= 1.0, "error {worst} of the bound 1e-3 · score + 0.02");
    }

    #[test]
    fn q32_is_the_score_shifted_and_saturates() {
        let mut rng = SplitMix64(2);
        let p = QFeatureDensity::quantise(&parts(&mut rng)).unwrap();
        let q = QFeatureDensity::from_parts(p.clone());
        let h = [1000i16; 32];
        assert_eq!(q.score_q32(&h), q.score(&h) << 16);
        assert_eq!(score_to_q32(u64::MAX >> 16), (u64::MAX >> 16) << 16);
        assert_eq!(score_to_q32((u64::MAX >> 16) + 1), u64::MAX);
        assert_eq!(score_to_q32(u64::MAX), u64::MAX);
        let mut bad = parts(&mut rng);
        bad.basis[1][3] = f32::NAN;
        assert_eq!(QFeatureDensity::quantise(&bad), Err(Error::NonFiniteInput { index: 32 + 32 + 3 }));
    }
}
