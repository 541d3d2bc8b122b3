//! A low-rank Gaussian-mixture density of the last hidden layer's features.

use crate::error::{BlobError, Error, Field};
use crate::parts::first_non_finite;

/// The parts of a [`FeatureDensity`] over `H` features, `R` principal
/// directions and `C` components: plain data, checked by
/// [`FeatureDensity::from_parts`].
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureDensityParts<const H: usize, const R: usize, const C: usize> {
    /// Mean of the training features.
    pub mean: [f32; H],
    /// The `R` principal directions, orthonormal rows (`y = basis · (h − mean)`).
    pub basis: [[f32; H]; R],
    /// Per component, its mean in the projected space.
    pub centres: [[f32; R]; C],
    /// Per component, its precision (1 / variance) along each direction, ≥ 0.
    pub precisions: [[f32; R]; C],
    /// Per component, `Σ_r ln variance_r − 2 ln weight` (the normaliser of
    /// `−2 ln` of its weighted density), less the smallest of them, so each
    /// is ≥ 0 (and so is every score).
    pub offsets: [f32; C],
    /// Precision of the residual outside the `R` directions (1 / its
    /// variance per dimension), ≥ 0.
    pub residual_precision: f32,
}

/// `−2 ln p(h)` of a class-free Gaussian mixture over the features `h`,
/// up to a constant (≥ 0: the offsets are), with the mixture's sum replaced by its largest term:
///
/// `score(h) = min_c [ Σ_r p_cr · (y_r − m_cr)² + o_c ] + ρ · max(0, ‖h − μ‖² − ‖y‖²)`,
/// `y = basis · (h − μ)`.
///
/// The components live in the `R`-dimensional principal subspace (diagonal
/// there); the rest of the feature space gets one isotropic variance (as in
/// probabilistic PCA), so a feature vector that leaves the subspace the
/// training data spans scores high even when its projection looks familiar.
/// The largest-term form needs no exponential or logarithm at run time, so
/// the integer twin can compute it exactly, and it is within `2 ln C` of the
/// full mixture's `−2 ln p` (the sum of `C` terms is at most `C` times its
/// largest).
///
/// ```
/// use mdn_core::novelty::{FeatureDensity, FeatureDensityParts};
/// // Two features, one direction (the first axis), one unit component at 0.
/// let parts = FeatureDensityParts {
///     mean: [0.0; 2],
///     basis: [[1.0, 0.0]],
///     centres: [[0.0]],
///     precisions: [[1.0]],
///     offsets: [0.0],
///     residual_precision: 4.0,
/// };
/// let d = FeatureDensity::from_parts(parts)?;
/// assert_eq!(d.score(&[0.5, 0.0])?, 0.25); // in the subspace: y² · 1
/// assert_eq!(d.score(&[0.0, 0.5])?, 1.0); // off it: 0.25 · 4
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureDensity<const H: usize, const R: usize, const C: usize> {
    pub(crate) parts: FeatureDensityParts<H, R, C>,
    /// The gate's calibrated threshold on ln(score), from its blob.
    pub(crate) threshold: crate::network::Optional<f32>,
}

impl<const H: usize, const R: usize, const C: usize> FeatureDensity<H, R, C> {
    /// Bytes of flash its values take.
    pub const BYTES: usize = (H + R * H + 2 * R * C + C + 1) * 4;

    /// The density of `parts`, checked (a `const fn`: a density can be a
    /// flash `static`).
    ///
    /// # Errors
    /// [`BlobError::NonFiniteWeight`] for a NaN or ±∞ (positions counted
    /// over the fields in declaration order); [`Field::Negative`] for a
    /// precision or offset below 0 (same positions).
    pub const fn from_parts(parts: FeatureDensityParts<H, R, C>) -> Result<Self, BlobError> {
        let residual = [parts.residual_precision];
        let sections: [&[f32]; 6] = [
            &parts.mean,
            parts.basis.as_flattened(),
            parts.centres.as_flattened(),
            parts.precisions.as_flattened(),
            &parts.offsets,
            &residual,
        ];
        let mut base = 0usize;
        let mut i = 0usize;
        let mut rest: &[&[f32]] = &sections;
        while let [s, tail @ ..] = rest {
            if let Some(j) = first_non_finite(s) {
                return Err(BlobError::NonFiniteWeight { index: base.saturating_add(j) });
            }
            // Precisions, offsets and the residual's precision: the last three.
            if i >= 3 {
                if let Some((j, value)) = first_negative(s) {
                    return Err(BlobError::InvalidField(Field::Negative { index: base.saturating_add(j), value }));
                }
            }
            base = base.saturating_add(s.len());
            i = i.saturating_add(1);
            rest = tail;
        }
        Ok(FeatureDensity { parts, threshold: crate::network::Optional::<f32>::NONE })
    }

    /// The parts back.
    pub fn to_parts(&self) -> FeatureDensityParts<H, R, C> {
        self.parts.clone()
    }

    /// The score of the features `h` (larger: rarer); `h` is typically
    /// [`crate::Scratch::features`] after an evaluation.
    ///
    /// # Errors
    /// [`Error::NonFiniteInput`] for a NaN or ±∞ feature;
    /// [`Error::NonFiniteOutput`] if the score would not be finite (only
    /// with extreme parts: values near f32's range). Never NaN.
    pub fn score(&self, h: &[f32; H]) -> Result<f32, Error> {
        crate::mixture::check_finite(h)?;
        let p = &self.parts;
        let mut u = [0.0f32; H];
        let mut norm = 0.0f32;
        for ((u, &h), &m) in u.iter_mut().zip(h).zip(&p.mean) {
            *u = h - m;
            norm += *u * *u;
        }
        let mut y = [0.0f32; R];
        let mut projected = 0.0f32;
        for (y, row) in y.iter_mut().zip(&p.basis) {
            let mut acc = 0.0f32;
            for (&w, &u) in row.iter().zip(&u) {
                acc += w * u;
            }
            *y = acc;
            projected += acc * acc;
        }
        let mut best = f32::INFINITY;
        for ((centre, precision), &offset) in p.centres.iter().zip(&p.precisions).zip(&p.offsets) {
            let mut s = offset;
            for ((&y, &m), &q) in y.iter().zip(centre).zip(precision) {
                let e = y - m;
                s += q * (e * e);
            }
            if s < best {
                best = s;
            }
        }
        let residual = norm - projected;
        let score = best + p.residual_precision * if residual > 0.0 { residual } else { 0.0 };
        // Only extreme parts (a product overflowing to ∞, then 0 · ∞) get here.
        if score.is_finite() {
            Ok(score)
        } else {
            Err(Error::NonFiniteOutput)
        }
    }
}

/// The first value of `v` below 0, with its position.
const fn first_negative(mut v: &[f32]) -> Option<(usize, f32)> {
    let mut i = 0usize;
    while let [x, rest @ ..] = v {
        if *x < 0.0 {
            return Some((i, *x));
        }
        i = i.saturating_add(1);
        v = rest;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::SplitMix64;

    /// The stated flash is the size of the parts' values.
    #[test]
    fn bytes_is_the_size_of_the_values() {
        assert_eq!(FeatureDensity::<6, 4, 3>::BYTES, core::mem::size_of::<FeatureDensityParts<6, 4, 3>>());
    }

    /// Four features, two directions (a rotation of the first two axes),
    /// two components.
    fn parts() -> FeatureDensityParts<4, 2, 2> {
        let r = core::f32::consts::FRAC_1_SQRT_2;
        FeatureDensityParts {
            mean: [0.1, -0.2, 0.0, 0.3],
            basis: [[r, r, 0.0, 0.0], [r, -r, 0.0, 0.0]],
            centres: [[0.0, 0.0], [1.0, -0.5]],
            precisions: [[4.0, 1.0], [0.5, 2.0]],
            offsets: [0.4, 0.0],
            residual_precision: 10.0,
        }
    }

    #[test]
    fn the_score_is_the_formula_in_f64() {
        let d = FeatureDensity::from_parts(parts()).unwrap();
        let p = parts();
        let mut rng = SplitMix64(3);
        for _ in 0..500 {
            let h: [f32; 4] = core::array::from_fn(|_| rng.uniform(-1.0, 1.0));
            let u: Vec<f64> = h.iter().zip(&p.mean).map(|(h, m)| f64::from(*h) - f64::from(*m)).collect();
            let y: Vec<f64> =
                p.basis.iter().map(|row| row.iter().zip(&u).map(|(w, u)| f64::from(*w) * u).sum()).collect();
            let residual = u.iter().map(|v| v * v).sum::<f64>() - y.iter().map(|v| v * v).sum::<f64>();
            let best = (0..2)
                .map(|c| {
                    f64::from(p.offsets[c])
                        + (0..2)
                            .map(|r| f64::from(p.precisions[c][r]) * (y[r] - f64::from(p.centres[c][r])).powi(2))
                            .sum::<f64>()
                })
                .fold(f64::INFINITY, f64::min);
            let want = best + 10.0 * residual.max(0.0);
            let got = f64::from(d.score(&h).unwrap());
            assert!((got - want).abs() <= 1e-5 * (1.0 + want.abs()), "{got} vs {want}");
        }
    }

    #[test]
    fn leaving_the_subspace_raises_the_score() {
        let d = FeatureDensity::from_parts(parts()).unwrap();
        let at_mean = d.score(&[0.1, -0.2, 0.0, 0.3]).unwrap();
        let off = d.score(&[0.1, -0.2, 0.5, 0.3]).unwrap();
        assert!((off - at_mean - 10.0 * 0.25).abs() < 1e-6, "{at_mean} {off}");
    }

    #[test]
    fn bad_parts_and_features_are_refused() {
        let mut p = parts();
        p.precisions[1][0] = -1.0;
        assert_eq!(
            FeatureDensity::from_parts(p.clone()),
            Err(BlobError::InvalidField(Field::Negative { index: 4 + 8 + 4 + 2, value: -1.0 }))
        );
        p.precisions[1][0] = 1.0;
        p.residual_precision = f32::NAN;
        assert_eq!(FeatureDensity::from_parts(p.clone()), Err(BlobError::NonFiniteWeight { index: 4 + 8 + 4 + 4 + 2 }));
        p.residual_precision = -0.5;
        assert_eq!(
            FeatureDensity::from_parts(p.clone()),
            Err(BlobError::InvalidField(Field::Negative { index: 4 + 8 + 4 + 4 + 2, value: -0.5 }))
        );
        p.residual_precision = 1.0;
        p.offsets[0] = -0.25;
        assert_eq!(
            FeatureDensity::from_parts(p.clone()),
            Err(BlobError::InvalidField(Field::Negative { index: 4 + 8 + 4 + 4, value: -0.25 }))
        );
        let d = FeatureDensity::from_parts(parts()).unwrap();
        assert_eq!(d.score(&[0.0, 0.0, f32::NAN, 0.0]), Err(Error::NonFiniteInput { index: 2 }));
        // Extreme but finite parts: a projection overflowing to ∞ times a zero
        // precision would be NaN; it is a typed error (found by the fuzzer).
        let mut huge = parts();
        huge.basis[0] = [3e38; 4];
        huge.precisions = [[0.0; 2]; 2];
        huge.residual_precision = 0.0;
        let d = FeatureDensity::from_parts(huge).unwrap();
        assert_eq!(d.score(&[1.0; 4]), Err(Error::NonFiniteOutput));
    }
}
