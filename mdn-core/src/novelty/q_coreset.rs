//! The coreset distance in integers: Q16.16 features in, no floating-point
//! operation.

use crate::error::{BlobError, Field};
use crate::fixed::blob::{QSection, MAX_INPUT_SHIFT};
use crate::fixed::network::z_q12;
use crate::fixed::parts::all_within;
use crate::fixed::Q_VAR;
use crate::novelty::CoresetParts;

/// Fraction bits of the coreset's z-scores: Q10, saturated to ±8 (the
/// network's Q12 z-scores rounded by two bits), so that a difference is
/// below 2^14 and its square below 2^28.
pub const Q_CORESET_Z: u32 = 10;
/// Fraction bits of [`QCoreset::distance_sq`] (Q10 z-scores, squared).
pub const Q_DISTANCE: u32 = 2 * Q_CORESET_Z;

/// The parts of a [`QCoreset`]: plain data, checked by
/// [`QCoreset::from_parts`]. The normalisation is the integer network's
/// ([`QNetworkParts`](crate::fixed::QNetworkParts)'s `input_*`), so that the
/// distance is measured on the z-scores the network sees.
#[derive(Clone, Debug, PartialEq)]
pub struct QCoresetParts<const IN: usize, const N: usize> {
    /// Raw feature means, Q16.16.
    pub input_offset: [i32; IN],
    /// Normalisation multipliers (> 0).
    pub input_scale: [i32; IN],
    /// Normalisation shifts (0..=[`MAX_INPUT_SHIFT`]).
    pub input_shift: [i32; IN],
    /// The rows' z-scores, Q10 ([`Q_CORESET_Z`]), in −8192..=8191.
    pub rows_z: [[i16; IN]; N],
    /// Rows in use: 1 to `N`.
    pub rows: usize,
}

/// [`Coreset`](crate::novelty::Coreset)'s distance in integers: the squared
/// distance between the Q10 z-scores of the input (the network's Q12
/// z-scores, rounded) and of the nearest row, exact in `u32` (each
/// difference below 2^14, each square below 2^28; at most 15 features,
/// checked at compile time). Its only error against the f32 distance `d` is
/// the Q10 rounding of the z-scores and the rows (half an LSB each per
/// coordinate) and their ±8 saturation, which the integer network shares:
/// below the saturation, `|Δ| ≤ 2^−9 · IN · (2√d + 1) + IN · 2^−20`
/// z-units², tested.
///
/// ```
/// use mdn_core::novelty::{QCoreset, QCoresetParts, Q_DISTANCE};
/// // Identity normalisation (scale 1, shift 4 maps Q16.16 to Q12), one row at z = (0, 0).
/// let parts = QCoresetParts { input_offset: [0; 2], input_scale: [1; 2], input_shift: [4; 2], rows_z: [[0, 0]], rows: 1 };
/// let c = QCoreset::from_parts(parts)?;
/// // x = (3, 4) in Q16.16: 25 in Q20.
/// assert_eq!(c.distance_sq(&[3 << 16, 4 << 16]), 25 << Q_DISTANCE);
/// # Ok::<(), mdn_core::BlobError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct QCoreset<const IN: usize, const N: usize> {
    pub(crate) parts: QCoresetParts<IN, N>,
    /// The gate's calibrated threshold on ln(score), from its blob.
    pub(crate) threshold: crate::network::Optional<f32>,
}

impl<const IN: usize, const N: usize> QCoreset<IN, N> {
    /// Bytes of flash the rows take (`N · IN · 2`).
    pub const ROWS_BYTES: usize = N * IN * 2;

    /// Refuses, at compile time, more features than the `u32` sum holds
    /// exactly (15 · 2^28 < 2^32).
    const SIZES: () = assert!(IN <= 15, "an integer coreset over at most 15 features");

    /// The coreset of `parts`, checked.
    ///
    /// # Errors
    /// [`Field::CoresetRows`] for 0 rows or more than `N`;
    /// [`Field::FixedPoint`] for a scale not > 0 or a shift outside
    /// 0..=[`MAX_INPUT_SHIFT`] (sections `InputScale`, `InputShift`).
    pub const fn from_parts(parts: QCoresetParts<IN, N>) -> Result<Self, BlobError> {
        let () = Self::SIZES;
        if parts.rows == 0 || parts.rows > N {
            return Err(BlobError::InvalidField(Field::CoresetRows { rows: parts.rows, capacity: N }));
        }
        if let Err(e) = all_within(&parts.input_scale, 1, i32::MAX, QSection::InputScale) {
            return Err(e);
        }
        if let Err(e) = all_within(&parts.input_shift, 0, MAX_INPUT_SHIFT, QSection::InputShift) {
            return Err(e);
        }
        Ok(QCoreset { parts, threshold: crate::network::Optional::<f32>::NONE })
    }

    /// The parts back.
    pub fn to_parts(&self) -> QCoresetParts<IN, N> {
        self.parts.clone()
    }

    /// The parts of the f32 coreset `p` with the integer network's
    /// normalisation (`offset`, `scale`, `shift`): its rows' z-scores in Q10,
    /// rounded to nearest and saturated to ±8 (a floating-point operation,
    /// for the host). Rows beyond `p.rows` stay 0.
    pub fn quantise(
        p: &CoresetParts<IN, N>,
        offset: [i32; IN],
        scale: [i32; IN],
        shift: [i32; IN],
    ) -> QCoresetParts<IN, N> {
        let q10 = |v: f32| libm::roundf(v * 1024.0).clamp(-8192.0, 8191.0) as i16;
        let mut rows_z = [[0i16; IN]; N];
        for (q, f) in rows_z.iter_mut().zip(&p.rows_z).take(p.rows) {
            *q = f.map(q10);
        }
        QCoresetParts { input_offset: offset, input_scale: scale, input_shift: shift, rows_z, rows: p.rows }
    }

    /// Rows in use.
    pub fn rows(&self) -> usize {
        self.parts.rows
    }

    /// The squared distance from the raw Q16.16 features `x` to the nearest
    /// row, in Q20 ([`Q_DISTANCE`]) z-units². Every row is visited.
    pub fn distance_sq(&self, x: &[i32; IN]) -> u32 {
        let p = &self.parts;
        let mut z = [0i32; IN];
        for ((((z, &x), &o), &s), &sh) in
            z.iter_mut().zip(x).zip(&p.input_offset).zip(&p.input_scale).zip(&p.input_shift)
        {
            // Q12 to Q10, rounding half up: within −8192..=8192.
            *z = i32::from(z_q12(x, o, s, sh)).wrapping_add(2) >> 2;
        }
        let mut best = u32::MAX;
        for row in p.rows_z.iter().take(p.rows) {
            let mut d = 0u32;
            for (&a, &b) in z.iter().zip(row) {
                let e = a.wrapping_sub(i32::from(b)); // |e| ≤ 2^14
                d = d.wrapping_add(e.wrapping_mul(e) as u32); // ≤ 2^28 each, ≤ 15 of them
            }
            if d < best {
                best = d;
            }
        }
        best
    }

    /// [`Self::distance_sq`] in the integer tick's variance format, Q32
    /// ([`Q_VAR`]): below 2^44, no saturation needed.
    pub fn distance_sq_q32(&self, x: &[i32; IN]) -> u64 {
        u64::from(self.distance_sq(x)) << (Q_VAR - Q_DISTANCE)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::novelty::Coreset;
    use crate::test_rng::SplitMix64;

    /// The stated flash is the rows' own size.
    #[test]
    fn rows_bytes_is_the_size_of_the_rows() {
        assert_eq!(QCoreset::<7, 16>::ROWS_BYTES, core::mem::size_of::<[[i16; 7]; 16]>());
    }

    #[test]
    fn the_integer_distance_follows_the_f32_one() {
        let mut rng = SplitMix64(21);
        let rows: [[f32; 3]; 40] = core::array::from_fn(|_| core::array::from_fn(|_| rng.uniform(-3.0, 3.0)));
        let f = Coreset::from_parts(CoresetParts { input_mean: [0.0; 3], input_std: [1.0; 3], rows_z: rows, rows: 40 })
            .unwrap();
        // Identity normalisation: Q16.16 to Q12 is a shift by 4.
        let parts = QCoreset::quantise(&f.to_parts(), [0; 3], [1; 3], [4; 3]);
        let q = QCoreset::from_parts(parts).unwrap();
        for _ in 0..500 {
            let x: [f32; 3] = core::array::from_fn(|_| rng.uniform(-7.0, 7.0));
            let xq = x.map(crate::fixed::q16_from_f32);
            let want = f64::from(f.distance_sq(&x).unwrap());
            let got = f64::from(q.distance_sq(&xq)) / f64::from(1u32 << 20);
            // Half a Q10 LSB per coordinate in z and in the row.
            let bound = 2f64.powi(-9) * 3.0 * (2.0 * want.sqrt() + 1.0) + 3.0 * 2f64.powi(-20);
            assert!((got - want).abs() <= bound, "{got} vs {want} (bound {bound})");
        }
    }

    #[test]
    fn bad_parts_are_refused_and_the_far_end_is_exact() {
        let p = QCoresetParts {
            input_offset: [0; 2],
            input_scale: [1; 2],
            input_shift: [4; 2],
            rows_z: [[0; 2]; 2],
            rows: 2,
        };
        assert!(QCoreset::from_parts(QCoresetParts { rows: 0, ..p.clone() }).is_err());
        assert!(QCoreset::from_parts(QCoresetParts { rows: 3, ..p.clone() }).is_err());
        assert_eq!(
            QCoreset::from_parts(QCoresetParts { input_scale: [1, 0], ..p.clone() }),
            Err(BlobError::InvalidField(Field::FixedPoint { section: QSection::InputScale, index: 1, value: 0 }))
        );
        assert!(QCoreset::from_parts(QCoresetParts { input_shift: [63, 4], ..p.clone() }).is_err());
        let c = QCoreset::from_parts(p).unwrap();
        assert_eq!(c.rows(), 2);
        // z saturates at ±8 (Q10 ±8192): 2 · 8² = 128 z-units² from the row at 0.
        let far = [i32::MAX, i32::MIN];
        assert_eq!(c.distance_sq(&far), 2 * 8192 * 8192);
        assert_eq!(c.distance_sq_q32(&far), 128 << 32);
        // The farthest a row can be: 15 features at +8 against rows at −8.
        let wide = QCoresetParts {
            input_offset: [0; 15],
            input_scale: [1; 15],
            input_shift: [4; 15],
            rows_z: [[-8192; 15]],
            rows: 1,
        };
        let w = QCoreset::from_parts(wide).unwrap();
        assert_eq!(w.distance_sq(&[i32::MAX; 15]), 15 * (16384 * 16384), "exact in u32");
    }
}
