//! The feature density in integers: the integer network's features (Q15),
//! no floating-point operation.

use crate::error::Error;
use crate::fixed::Q_VAR;
use crate::novelty::FeatureDensityParts;

/// Fraction bits of the precisions (`1/variance`): Q8, so that a `u32`
/// holds precisions up to 2^24 (a residual variance down to 6·10⁻⁸ in
/// feature units, as a trained network's nearly degenerate last layer has:
/// the shipped one needs 6·10⁶).
pub const Q_PRECISION: u32 = 8;
/// Fraction bits of the score ([`QFeatureDensity::score`]).
pub const Q_SCORE: u32 = 16;
/// A Q32 square times a Q8 precision, back to the score's Q16.
const TERM_SHIFT: u32 = 32 + Q_PRECISION - Q_SCORE;

/// The parts of a [`QFeatureDensity`]: plain data, checked by
/// [`QFeatureDensity::from_parts`].
///
/// | field | type | format |
/// |---|---|---|
/// | `mean` | `i16` | Q15 (the features' format) |
/// | `basis` | `i32` | Q30 (a trained network's last layer is nearly degenerate: the residual's precision reaches 10⁶–10⁷, and a Q15 basis, orthonormal only to 2⁻¹⁶, would leave an error of that size times 10⁻⁴ in the residual) |
/// | `centres` | `i32` | Q24 (the projections' format) |
/// | `precisions`, `residual_precision` | `u32` | Q8 (`1/variance`; up to 2^24) |
/// | `offsets` | `u32` | Q16 ([`Q_SCORE`]) |
#[derive(Clone, Debug, PartialEq)]
pub struct QFeatureDensityParts<const H: usize, const R: usize, const C: usize> {
    /// Mean of the training features, Q15.
    pub mean: [i16; H],
    /// The principal directions, Q30.
    pub basis: [[i32; H]; R],
    /// Component means in the projected space, Q24.
    pub centres: [[i32; R]; C],
    /// Component precisions, Q8.
    pub precisions: [[u32; R]; C],
    /// Component offsets, Q16.
    pub offsets: [u32; C],
    /// The residual's precision, Q8.
    pub residual_precision: u32,
}

/// [`FeatureDensity`](crate::novelty::FeatureDensity)'s score in integers,
/// on the integer network's features ([`QScratch::features`](crate::fixed::QScratch::features)):
/// the same formula, every product exact in 64 bits, every shift rounding
/// half up and every sum saturating.
///
/// Arithmetic: `u = h − μ` (Q15, `|u| < 2^16`); `‖u‖²` in Q30;
/// `y_r = Σ_j w_rj u_j` (Q45 sums, exact for `H ≤ 2^16`), rounded to Q30
/// for `Σ y_r²` (Q60, in `u128`) and to Q24 for the components; per component
/// `Σ_r p_cr · round((y_r − m_cr)² / 2^16)` (Q32 squares times Q8 precisions:
/// Q40), rounded to Q16, plus the offset; the residual `max(0, ‖u‖² − Σ y²)`
/// (Q60, rounded to Q32) times its precision likewise. A score from about 2^24 (ln 16.6) on saturates: far above
/// any calibrated threshold, so a saturated score always gates.
///
/// Errors against the exact score (f64) of the same parts, stated and tested
/// (`q_feature_density::tests`): within `10⁻³` of the score plus `0.02` on
/// random densities, and within `10⁻³` of the score plus `0.1` on a nearly
/// degenerate one like a trained network's (residual precision 4·10⁶).
///
/// ```
/// use mdn_core::novelty::{QFeatureDensity, QFeatureDensityParts, Q_SCORE};
/// // Two features, one direction (the first axis), one unit component at 0.
/// let parts = QFeatureDensityParts {
///     mean: [0; 2],
///     basis: [[1 << 30, 0]],
///     centres: [[0]],
///     precisions: [[1 << 8]],
///     offsets: [0],
///     residual_precision: 4 << 8,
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
    pub const BYTES: usize = 2 * H + 4 * R * H + 8 * R * C + 4 * C + 4;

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
    /// operation, for the host): the mean to `i16` Q15, the basis to `i32`
    /// Q30 (an entry of ±1.0 saturates to ±(2^31 − 1) / 2), centres to `i32`
    /// Q24, precisions to `u32` Q8, offsets to `u32` Q16; all round to
    /// nearest.
    ///
    /// # Errors
    /// [`Error::NonFiniteInput`] if a value is NaN or ±∞,
    /// [`Error::OutOfRange`] if a precision or offset does not fit its `u32`
    /// (a precision above 2^24, an offset above 2^16): never a silent
    /// saturation. Positions count over the fields in declaration order.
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
        // Precisions, offsets and the residual's precision: the last fields.
        let first_unsigned = H.saturating_add(R.saturating_mul(H)).saturating_add(R.saturating_mul(C));
        let unsigned_q = |i: usize| {
            let offsets = first_unsigned.saturating_add(R.saturating_mul(C));
            if (offsets..offsets.saturating_add(C)).contains(&i) {
                Q_SCORE
            } else {
                Q_PRECISION
            }
        };
        let too_large = all
            .enumerate()
            .skip(first_unsigned)
            .find(|&(i, &v)| libm::round(f64::from(v) * f64::from(1u32 << unsigned_q(i))) > f64::from(u32::MAX));
        if let Some((index, _)) = too_large {
            return Err(Error::OutOfRange { index });
        }
        let q15 = |v: f32| libm::roundf(v * 32768.0).clamp(-32768.0, 32767.0) as i16;
        let signed = |v: f32, q: u32| libm::round(f64::from(v) * f64::from(1u32 << q)).clamp(-2.147e9, 2.147e9) as i32;
        let unsigned =
            |v: f32, q: u32| libm::round(f64::from(v) * f64::from(1u32 << q)).clamp(0.0, 4_294_967_295.0) as u32;
        Ok(QFeatureDensityParts {
            mean: p.mean.map(q15),
            basis: p.basis.map(|r| r.map(|v| signed(v, 30))),
            centres: p.centres.map(|c| c.map(|v| signed(v, 24))),
            precisions: p.precisions.map(|c| c.map(|v| unsigned(v, Q_PRECISION))),
            offsets: p.offsets.map(|v| unsigned(v, Q_SCORE)),
            residual_precision: unsigned(p.residual_precision, Q_PRECISION),
        })
    }

    /// The score of the features `h` (Q15, the integer network's last hidden
    /// layer), in Q16 ([`Q_SCORE`]); larger: rarer. Saturating (see the type).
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
        let mut projected = 0u128; // Q60
        for (y, row) in y.iter_mut().zip(&p.basis) {
            let mut acc = 0i64; // Q45, |·| < H · 2^46 ≤ 2^62
            for (&w, &u) in row.iter().zip(&u) {
                acc = acc.wrapping_add(i64::from(w).wrapping_mul(i64::from(u)));
            }
            // Round half up to Q30 for the residual (|y| < 2^47: its square
            // is exact in u128), and on to Q24 for the components.
            let fine = acc.saturating_add(1 << 14) >> 15;
            let sq = u128::from(fine.unsigned_abs());
            projected = projected.saturating_add(sq.saturating_mul(sq));
            *y = fine.saturating_add(1 << 5) >> 6;
        }
        let mut best = u64::MAX;
        for ((centre, precision), &offset) in p.centres.iter().zip(&p.precisions).zip(&p.offsets) {
            let mut s = 0u64; // Q40
            for ((&y, &m), &q) in y.iter().zip(centre).zip(precision) {
                let d = y.saturating_sub(i64::from(m)).unsigned_abs();
                let d2 = round_down(d.saturating_mul(d), 16); // Q32
                s = s.saturating_add(d2.saturating_mul(u64::from(q)));
            }
            let s = round_down(s, TERM_SHIFT).saturating_add(u64::from(offset));
            if s < best {
                best = s;
            }
        }
        // ‖u‖² in Q60, less the projections' part: the residual, in Q32.
        let residual = (u128::from(norm) << 30).saturating_sub(projected).saturating_add(1 << 27) >> 28;
        let residual = u64::try_from(residual).unwrap_or(u64::MAX);
        let r = round_down(residual.saturating_mul(u64::from(p.residual_precision)), TERM_SHIFT);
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

    /// The stated flash is the size of the parts' values (an even `H`, so
    /// that no padding follows the `i16` mean).
    #[test]
    fn bytes_is_the_size_of_the_values() {
        assert_eq!(QFeatureDensity::<6, 4, 3>::BYTES, core::mem::size_of::<QFeatureDensityParts<6, 4, 3>>());
    }

    /// The projection rounds half up to Q30, as documented: a feature of 0.5
    /// on a basis row one Q30 step short of 1 projects to 2^29 − ½ steps,
    /// which rounds to exactly 0.5, so nothing is left for the residual
    /// (rounding down would leave one, scored at the largest precision).
    #[test]
    fn the_projection_rounds_half_up() {
        let d = QFeatureDensity::<1, 1, 1>::from_parts(QFeatureDensityParts {
            mean: [0],
            basis: [[(1 << 30) - 1]],
            centres: [[1 << 23]],
            precisions: [[1 << Q_PRECISION]],
            offsets: [0],
            residual_precision: u32::MAX,
        });
        assert_eq!(d.score(&[1 << 14]), 0);
    }

    /// A projection half a Q24 step past 0 (32 in Q30) rounds up to 1: it
    /// scores as one exactly 1 (64 in Q30), against a centre 2^20 steps away.
    #[test]
    fn the_components_round_half_up() {
        let density = |basis: i32| {
            QFeatureDensity::<1, 1, 1>::from_parts(QFeatureDensityParts {
                mean: [0],
                basis: [[basis]],
                centres: [[1 - (1 << 20)]],
                precisions: [[u32::MAX]],
                offsets: [0],
                residual_precision: 0,
            })
        };
        // u = 1 (Q15): the projection is basis · 2^−15 in Q30.
        let (half, whole) = (density(32 << 15).score(&[1]), density(64 << 15).score(&[1]));
        assert!(whole > 0);
        assert_eq!(half, whole);
    }

    /// `round_down` drops `s` bits rounding to nearest, halves up, and saturates.
    #[test]
    fn round_down_rounds_to_nearest() {
        assert_eq!([round_down(0x17F, 8), round_down(0x180, 8), round_down(0x27F, 8)], [1, 2, 2]);
        assert_eq!(round_down(u64::MAX, 8), u64::MAX >> 8);
    }

    /// The residual ‖u‖² − ‖y‖² = 2^−30 − 2^−60 is 4 − 2^−28 in Q32: it
    /// rounds to 4, which a residual precision of 2^16 (Q8) scores as 4 (Q16).
    #[test]
    fn the_residual_rounds_to_nearest() {
        let d = QFeatureDensity::<1, 1, 1>::from_parts(QFeatureDensityParts {
            mean: [0],
            basis: [[1 << 15]],
            centres: [[0]],
            precisions: [[1 << Q_PRECISION]],
            offsets: [0],
            residual_precision: 1 << 24,
        });
        assert_eq!(d.score(&[1]), 4);
    }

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
                // The exact score of the features the integers see.
                let want = exact(&p, &hq.map(|v| f64::from(v) / 32768.0));
                let _ = &f;
                let got = q.score(&hq) as f64 / 65536.0;
                let err = (got - want).abs() / (1e-3 * want + 0.02);
                worst = worst.max(err);
            }
        }
        assert!(worst <= 1.0, "error {worst} of the bound 1e-3 · score + 0.02");
    }

    /// The exact score (f64) of the f32 parts `p` on the features `h`.
    fn exact<const H: usize, const R: usize, const C: usize>(p: &FeatureDensityParts<H, R, C>, h: &[f64; H]) -> f64 {
        let u: Vec<f64> = h.iter().zip(&p.mean).map(|(h, &m)| h - f64::from(m)).collect();
        let y: Vec<f64> = p.basis.iter().map(|w| w.iter().zip(&u).map(|(&w, u)| f64::from(w) * u).sum()).collect();
        let norm: f64 = u.iter().map(|u| u * u).sum();
        let residual = (norm - y.iter().map(|y| y * y).sum::<f64>()).max(0.0);
        let best = (0..C)
            .map(|c| {
                let s: f64 =
                    (0..R).map(|r| f64::from(p.precisions[c][r]) * (y[r] - f64::from(p.centres[c][r])).powi(2)).sum();
                s + f64::from(p.offsets[c])
            })
            .fold(f64::INFINITY, f64::min);
        best + f64::from(p.residual_precision) * residual
    }

    #[test]
    fn a_nearly_degenerate_density_scores_as_the_exact_one() {
        // As a trained network's last layer: the features live in 4 of 64
        // directions up to a residual of variance 2.5e-7 (precision 4e6), the
        // components are narrow (precisions up to 6e6).
        let mut rng = SplitMix64(17);
        let mut basis = [[0.0f32; 64]; 4];
        for (r, row) in basis.iter_mut().enumerate() {
            for j in 0..16 {
                row[r * 16 + j] = if rng.unit() < 0.5 { -0.25 } else { 0.25 };
            }
        }
        let p = FeatureDensityParts::<64, 4, 3> {
            mean: core::array::from_fn(|_| rng.uniform(-0.5, 0.5)),
            basis,
            centres: core::array::from_fn(|_| core::array::from_fn(|_| rng.uniform(-1.0, 1.0))),
            precisions: core::array::from_fn(|_| core::array::from_fn(|_| rng.uniform(1.0, 6e6))),
            offsets: core::array::from_fn(|_| rng.uniform(0.0, 60.0)),
            residual_precision: 4e6,
        };
        let qp = QFeatureDensity::quantise(&p).unwrap();
        let q = QFeatureDensity::from_parts(qp.clone());
        // The quantised parts, back in reals: what the integer arithmetic computes on.
        let back = FeatureDensityParts::<64, 4, 3> {
            mean: qp.mean.map(|v| f32::from(v) / 32768.0),
            basis: qp.basis.map(|r| r.map(|v| (f64::from(v) / f64::from(1u32 << 30)) as f32)),
            centres: qp.centres.map(|r| r.map(|v| (f64::from(v) / f64::from(1u32 << 24)) as f32)),
            precisions: qp.precisions.map(|r| r.map(|v| (f64::from(v) / 256.0) as f32)),
            offsets: qp.offsets.map(|v| (f64::from(v) / 65536.0) as f32),
            residual_precision: (f64::from(qp.residual_precision) / 256.0) as f32,
        };
        let (mut worst, mut worst_total) = (0.0f64, 0.0f64);
        for _ in 0..200 {
            // A point near a component: its projection plus a small residual.
            let c = &p.centres[(rng.unit() * 3.0) as usize % 3];
            let h: [f32; 64] = core::array::from_fn(|j| {
                let along: f32 = (0..4).map(|r| p.basis[r][j] * (c[r] + rng.uniform(-1e-3, 1e-3))).sum();
                (p.mean[j] + along + rng.uniform(-5e-4, 5e-4)).clamp(-0.99, 0.99)
            });
            let hq = h.map(|v| libm::roundf(v * 32768.0) as i16);
            let hf = hq.map(|v| f64::from(v) / 32768.0);
            let got = q.score(&hq) as f64 / 65536.0;
            // The arithmetic: against the exact score of the parts it holds.
            let want = exact(&back, &hf);
            worst = worst.max((got - want).abs() / (1e-3 * want + 0.1));
            // In all: against the exact score of the f32 parts (the mean's
            // Q15 rounding, the features' format, dominates).
            let want = exact(&p, &hf);
            worst_total = worst_total.max((got - want).abs() / (3e-2 * want + 0.1));
        }
        assert!(worst <= 1.0, "arithmetic error {worst} of the bound 1e-3 · score + 0.1");
        assert!(worst_total <= 1.0, "error {worst_total} of the bound 3e-2 · score + 0.1");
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

    /// A precision fits `u32` in Q8 up to 2^24 (exclusive), an offset in Q16
    /// up to 2^16: one more is refused at its position, never saturated.
    #[test]
    fn values_past_their_u32_are_refused() {
        let mut rng = SplitMix64(3);
        let good = parts(&mut rng);
        // Mean 32, basis 4 · 32, centres 4 · 3: the precisions start at 172.
        let (precision, offset, residual) = (172, 172 + 12, 172 + 12 + 3);
        let mut p = good.clone();
        p.precisions[0][0] = 16_777_215.0;
        p.offsets[0] = 65_535.0;
        p.residual_precision = 16_777_215.0;
        let q = QFeatureDensity::quantise(&p).unwrap();
        assert_eq!(
            (q.precisions[0][0], q.offsets[0], q.residual_precision),
            (u32::MAX - 255, u32::MAX - 65_535, u32::MAX - 255)
        );
        for (index, change) in [
            (precision, (|p| p.precisions[0][0] = 16_777_216.0) as fn(&mut FeatureDensityParts<32, 4, 3>)),
            (offset, |p| p.offsets[0] = 65_536.0),
            (residual, |p| p.residual_precision = 16_777_216.0),
        ] {
            let mut p = good.clone();
            change(&mut p);
            assert_eq!(QFeatureDensity::quantise(&p), Err(Error::OutOfRange { index }), "position {index}");
        }
    }
}
