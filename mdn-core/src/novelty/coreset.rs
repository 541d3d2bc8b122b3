//! The nearest-row distance to a coreset of z-scored training inputs.

use crate::error::{BlobError, Error, Field};
use crate::normalise::z_score;
use crate::parts::{first_non_finite, first_non_positive};

/// The parts of a [`Coreset`]: plain data, checked by [`Coreset::from_parts`].
#[derive(Clone, Debug, PartialEq)]
pub struct CoresetParts<const IN: usize, const N: usize> {
    /// Raw-feature mean of the z-score (the network's input statistics, so
    /// that the distance is measured in the space the network sees).
    pub input_mean: [f32; IN],
    /// Raw-feature standard deviation of the z-score, each > 0.
    pub input_std: [f32; IN],
    /// The coreset's rows, z-scored; only the first `rows` are used.
    pub rows_z: [[f32; IN]; N],
    /// Rows in use: 1 to `N`.
    pub rows: usize,
}

/// The squared distance from an input to its nearest coreset row, in
/// z-score units² (`Σ_i (z_i − r_i)²`, minimised over the rows).
///
/// ```
/// use mdn_core::novelty::{Coreset, CoresetParts};
/// let parts = CoresetParts { input_mean: [0.0; 2], input_std: [2.0; 2], rows_z: [[0.0, 0.0], [3.0, 4.0]], rows: 2 };
/// let c = Coreset::from_parts(parts)?;
/// assert_eq!(c.distance_sq(&[6.0, 6.0])?, 1.0); // z = (3, 3); nearest row (3, 4)
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Coreset<const IN: usize, const N: usize> {
    pub(crate) parts: CoresetParts<IN, N>,
    /// The gate's calibrated threshold on ln(score), from its blob.
    pub(crate) threshold: crate::network::Optional<f32>,
}

impl<const IN: usize, const N: usize> Coreset<IN, N> {
    /// Bytes of flash the coreset's rows take (`N · IN · 4`).
    pub const ROWS_BYTES: usize = N * IN * 4;

    /// The coreset of `parts`, checked (a `const fn`: a coreset can be a
    /// flash `static`).
    ///
    /// # Errors
    /// [`BlobError::NonFiniteWeight`] for a NaN or ±∞ (positions counted
    /// over mean, std, then the rows in use); [`Field::NormStd`] for a
    /// standard deviation not > 0; [`Field::CoresetRows`] for 0 rows or more
    /// than `N`.
    pub const fn from_parts(parts: CoresetParts<IN, N>) -> Result<Self, BlobError> {
        if parts.rows == 0 || parts.rows > N {
            return Err(BlobError::InvalidField(Field::CoresetRows { rows: parts.rows, capacity: N }));
        }
        let stats: [&[f32]; 2] = [&parts.input_mean, &parts.input_std];
        let mut base = 0usize;
        let mut rest: &[&[f32]] = &stats;
        while let [s, tail @ ..] = rest {
            if let Some(i) = first_non_finite(s) {
                return Err(BlobError::NonFiniteWeight { index: base.saturating_add(i) });
            }
            base = base.saturating_add(s.len());
            rest = tail;
        }
        // The rows in use only.
        let mut rows: &[[f32; IN]] = &parts.rows_z;
        let mut k = 0usize;
        while let [row, tail @ ..] = rows {
            if k == parts.rows {
                break;
            }
            if let Some(i) = first_non_finite(row) {
                return Err(BlobError::NonFiniteWeight { index: base.saturating_add(i) });
            }
            base = base.saturating_add(IN);
            k = k.saturating_add(1);
            rows = tail;
        }
        if let Some((index, value)) = first_non_positive(&parts.input_std) {
            let section = crate::blob::Section::InputStd;
            return Err(BlobError::InvalidField(Field::NormStd { section, index, value }));
        }
        Ok(Coreset { parts, threshold: crate::network::Optional::<f32>::NONE })
    }

    /// The parts back.
    pub fn to_parts(&self) -> CoresetParts<IN, N> {
        self.parts.clone()
    }

    /// Rows in use.
    pub fn rows(&self) -> usize {
        self.parts.rows
    }

    /// The squared z-distance from the raw features `x` to the nearest row
    /// (the network's z-score, [`crate::z_score`], clamp included). Every
    /// row is visited, so the time does not depend on the input.
    ///
    /// # Errors
    /// [`Error::NonFiniteInput`] for a NaN or ±∞ feature;
    /// [`Error::NonFiniteOutput`] if the distance would not be finite (rows
    /// near f32's range).
    pub fn distance_sq(&self, x: &[f32; IN]) -> Result<f32, Error> {
        crate::mixture::check_finite(x)?;
        let mut z = [0.0f32; IN];
        for (((z, &x), &m), &s) in z.iter_mut().zip(x).zip(&self.parts.input_mean).zip(&self.parts.input_std) {
            *z = z_score(x, m, s);
        }
        let d = self.nearest_sq(&z);
        if d.is_finite() {
            Ok(d)
        } else {
            Err(Error::NonFiniteOutput)
        }
    }

    /// The squared distance from the z-scored `z` to the nearest row (+∞
    /// if every row's overflows).
    pub fn nearest_sq(&self, z: &[f32; IN]) -> f32 {
        let mut best = f32::INFINITY;
        for row in self.parts.rows_z.iter().take(self.parts.rows) {
            let mut d = 0.0f32;
            for (&a, &b) in z.iter().zip(row) {
                let e = a - b;
                d += e * e;
            }
            if d < best {
                best = d;
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::SplitMix64;

    /// The stated flash is the rows' own size.
    #[test]
    fn rows_bytes_is_the_size_of_the_rows() {
        assert_eq!(Coreset::<7, 16>::ROWS_BYTES, core::mem::size_of::<[[f32; 7]; 16]>());
    }

    fn parts<const N: usize>(rows: [[f32; 3]; N]) -> CoresetParts<3, N> {
        CoresetParts { input_mean: [1.0, -1.0, 0.0], input_std: [2.0, 0.5, 1.0], rows_z: rows, rows: N }
    }

    #[test]
    fn nearest_is_the_brute_force_minimum() {
        let mut rng = SplitMix64(7);
        let rows: [[f32; 3]; 64] = core::array::from_fn(|_| core::array::from_fn(|_| rng.uniform(-2.0, 2.0)));
        let c = Coreset::from_parts(parts(rows)).unwrap();
        for _ in 0..200 {
            let x: [f32; 3] = core::array::from_fn(|_| rng.uniform(-5.0, 5.0));
            let z = [(x[0] - 1.0) / 2.0, (x[1] + 1.0) / 0.5, x[2]];
            let want = rows
                .iter()
                .map(|r| r.iter().zip(&z).map(|(a, b)| f64::from(a - b).powi(2)).sum::<f64>())
                .fold(f64::INFINITY, f64::min);
            let got = f64::from(c.distance_sq(&x).unwrap());
            assert!((got - want).abs() <= 1e-5 * (1.0 + want), "{got} vs {want}");
        }
    }

    #[test]
    fn a_stored_row_is_at_distance_zero_and_unused_rows_are_ignored() {
        let mut p = parts([[0.5, 0.5, 0.5], [9.0, 9.0, 9.0]]);
        p.rows = 1;
        let c = Coreset::from_parts(p).unwrap();
        // The raw point of z = (0.5, 0.5, 0.5).
        assert_eq!(c.distance_sq(&[2.0, -0.75, 0.5]).unwrap(), 0.0);
        // (9, 9, 9) is not in use: the nearest is (0.5, 0.5, 0.5).
        assert_eq!(c.nearest_sq(&[9.0, 9.0, 9.0]), 3.0 * 8.5 * 8.5);
    }

    #[test]
    fn bad_parts_and_inputs_are_refused() {
        let mut p = parts([[0.0; 3]; 2]);
        p.rows = 0;
        assert_eq!(
            Coreset::from_parts(p.clone()),
            Err(BlobError::InvalidField(Field::CoresetRows { rows: 0, capacity: 2 }))
        );
        p.rows = 3;
        assert!(Coreset::from_parts(p.clone()).is_err());
        p.rows = 2;
        p.rows_z[1][2] = f32::NAN;
        assert_eq!(Coreset::from_parts(p.clone()), Err(BlobError::NonFiniteWeight { index: 6 + 5 }));
        p.rows_z[1][2] = 0.0;
        p.input_std[1] = 0.0;
        assert!(matches!(
            Coreset::from_parts(p.clone()),
            Err(BlobError::InvalidField(Field::NormStd { index: 1, .. }))
        ));
        p.input_std[1] = 1.0;
        let c = Coreset::from_parts(p.clone()).unwrap();
        assert_eq!(c.distance_sq(&[0.0, f32::INFINITY, 0.0]), Err(Error::NonFiniteInput { index: 1 }));
        p.rows_z = [[3e38; 3]; 2];
        let far = Coreset::from_parts(p).unwrap();
        assert_eq!(far.distance_sq(&[0.0; 3]), Err(Error::NonFiniteOutput));
    }
}
