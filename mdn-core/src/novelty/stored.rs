//! Each signal to and from its novelty blob ([`super::blob`]).

use super::blob::{self, next, next_i16, words_of, NoveltyBlob, NoveltyHeader, SignalKind};
use super::{
    Coreset, CoresetParts, FeatureDensity, FeatureDensityParts, QCoreset, QCoresetParts, QFeatureDensity,
    QFeatureDensityParts,
};
use crate::blob::Note;
use crate::error::{BlobError, Dim, Field};

/// `n` as a header size (saturating: a size above the format's limit is
/// refused by the header check).
fn size(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

/// The sizes a density's blob must have.
fn density_sizes(h: usize, r: usize, c: usize) -> [(Dim, Option<u32>); 3] {
    [(Dim::NoveltyFeatures, Some(size(h))), (Dim::NoveltyRank, Some(size(r))), (Dim::NoveltyComponents, Some(size(c)))]
}

/// The sizes a coreset's blob must have: its features (any row count).
fn coreset_sizes(features: usize) -> [(Dim, Option<u32>); 3] {
    [(Dim::NoveltyFeatures, Some(size(features))), (Dim::NoveltyFeatures, None), (Dim::NoveltyFeatures, None)]
}

/// A novelty header.
fn header(kind: SignalKind, sizes: [usize; 3], data_hash: u64, note: &str, ln_threshold: Option<f32>) -> NoveltyHeader {
    NoveltyHeader { kind, sizes: sizes.map(size), data_hash, note: Note::new(note), ln_threshold }
}

/// Fills `out` from the next words, as f32 bit patterns.
fn fill_f32<'a>(
    out: impl IntoIterator<Item = &'a mut f32>,
    w: &mut impl Iterator<Item = u32>,
    i: &mut usize,
) -> Result<(), BlobError> {
    for v in out {
        *v = f32::from_bits(next(w, i)?);
    }
    Ok(())
}

macro_rules! blob_methods {
    () => {
        /// The gate's calibrated threshold on ln(score) its blob carries
        /// (`None` for a signal built from parts, or a version-1 blob).
        pub fn ln_threshold(&self) -> Option<f32> {
            self.threshold.get()
        }

        /// The same signal with `threshold` as its calibrated one (written
        /// into its blob; a non-finite one is refused there).
        pub const fn with_ln_threshold(mut self, threshold: Option<f32>) -> Self {
            self.threshold = crate::network::Optional::<f32>::of(threshold);
            self
        }

        /// Bytes of its novelty blob.
        ///
        /// # Errors
        /// As [`blob::encoded_len`].
        pub fn blob_len(&self) -> Result<usize, BlobError> {
            blob::encoded_len(&self.blob_header(0, ""))
        }

        /// Writes its novelty blob into `out`, with the training data's hash
        /// `data_hash` (the network blob's) and a note; returns the bytes
        /// written.
        ///
        /// # Errors
        /// As [`blob::write`].
        pub fn write_blob(&self, data_hash: u64, note: &str, out: &mut [u8]) -> Result<usize, BlobError> {
            blob::write(&self.blob_header(data_hash, note), self.words(), out)
        }
    };
}

impl<const IN: usize, const N: usize> Coreset<IN, N> {
    fn blob_header(&self, data_hash: u64, note: &str) -> NoveltyHeader {
        header(SignalKind::Coreset, [IN, self.parts.rows, 0], data_hash, note, self.threshold.get())
    }

    fn words(&self) -> impl Iterator<Item = u32> + '_ {
        let p = &self.parts;
        let rows = p.rows_z.iter().take(p.rows).flatten();
        p.input_mean.iter().chain(&p.input_std).chain(rows).map(|v| v.to_bits())
    }

    blob_methods!();

    /// The coreset of a novelty blob: its rows in use must fit `N`.
    ///
    /// # Errors
    /// As [`NoveltyBlob::parse`]; [`Field::SignalKind`] for another signal;
    /// [`BlobError::ShapeMismatch`] for another feature count;
    /// [`Field::CoresetRows`] for more rows than `N`; then as
    /// [`Coreset::from_parts`].
    pub fn from_blob(bytes: &[u8]) -> Result<Self, BlobError> {
        let b = NoveltyBlob::parse(bytes)?;
        let rows = b.header().sizes[1] as usize;
        if rows > N {
            return Err(Field::CoresetRows { rows, capacity: N }.into());
        }
        let mut w = words_of(&b, SignalKind::Coreset, coreset_sizes(IN))?;
        let mut p = CoresetParts { input_mean: [0.0; IN], input_std: [0.0; IN], rows_z: [[0.0; IN]; N], rows };
        let mut i = 0usize;
        fill_f32(p.input_mean.iter_mut().chain(p.input_std.iter_mut()), &mut w, &mut i)?;
        fill_f32(p.rows_z.iter_mut().take(rows).flatten(), &mut w, &mut i)?;
        Ok(Coreset::from_parts(p)?.with_ln_threshold(b.header().ln_threshold))
    }
}

impl<const H: usize, const R: usize, const C: usize> FeatureDensity<H, R, C> {
    fn blob_header(&self, data_hash: u64, note: &str) -> NoveltyHeader {
        header(SignalKind::FeatureDensity, [H, R, C], data_hash, note, self.threshold.get())
    }

    fn words(&self) -> impl Iterator<Item = u32> + '_ {
        let p = &self.parts;
        p.mean
            .iter()
            .chain(p.basis.as_flattened())
            .chain(p.centres.as_flattened())
            .chain(p.precisions.as_flattened())
            .chain(&p.offsets)
            .chain(core::iter::once(&p.residual_precision))
            .map(|v| v.to_bits())
    }

    blob_methods!();

    /// The density of a novelty blob of the same sizes.
    ///
    /// # Errors
    /// As [`Self::load_into`].
    pub fn from_blob(bytes: &[u8]) -> Result<Self, BlobError> {
        let mut d = Self::zeroed();
        d.load_into(bytes)?;
        Ok(d)
    }

    /// All zero: a valid density (every score is 0) to load into. All-zero
    /// bytes are this value, so memory set to zero (a C `static`) holds it.
    pub const fn zeroed() -> Self {
        FeatureDensity {
            threshold: crate::network::Optional::<f32>::NONE,
            parts: FeatureDensityParts {
                mean: [0.0; H],
                basis: [[0.0; H]; R],
                centres: [[0.0; R]; C],
                precisions: [[0.0; R]; C],
                offsets: [0.0; C],
                residual_precision: 0.0,
            },
        }
    }

    /// Loads a novelty blob of the same sizes in place (no copy of the
    /// density through the stack), after checking every value: on an error
    /// `self` is unchanged.
    ///
    /// # Errors
    /// As [`NoveltyBlob::parse`]; [`Field::SignalKind`] for another signal;
    /// [`BlobError::ShapeMismatch`] for other sizes; then the first value,
    /// in word order, that [`FeatureDensity::from_parts`] refuses:
    /// [`BlobError::NonFiniteWeight`] or [`Field::Negative`].
    pub fn load_into(&mut self, bytes: &[u8]) -> Result<(), BlobError> {
        let b = NoveltyBlob::parse(bytes)?;
        let words = || words_of(&b, SignalKind::FeatureDensity, density_sizes(H, R, C));
        // Precisions, offsets and the residual's precision come after these.
        let signed = H.saturating_add(R.saturating_mul(H)).saturating_add(R.saturating_mul(C));
        for (index, word) in words()?.enumerate() {
            let value = f32::from_bits(word);
            if !value.is_finite() {
                return Err(BlobError::NonFiniteWeight { index });
            }
            if index >= signed && value < 0.0 {
                return Err(Field::Negative { index, value }.into());
            }
        }
        let p = &mut self.parts;
        let fields = p
            .mean
            .iter_mut()
            .chain(p.basis.as_flattened_mut())
            .chain(p.centres.as_flattened_mut())
            .chain(p.precisions.as_flattened_mut())
            .chain(p.offsets.iter_mut())
            .chain(core::iter::once(&mut p.residual_precision));
        fill_f32(fields, &mut words()?, &mut 0)?;
        self.threshold = crate::network::Optional::<f32>::of(b.header().ln_threshold);
        Ok(())
    }
}

impl<const IN: usize, const N: usize> QCoreset<IN, N> {
    fn blob_header(&self, data_hash: u64, note: &str) -> NoveltyHeader {
        header(SignalKind::QCoreset, [IN, self.parts.rows, 0], data_hash, note, self.threshold.get())
    }

    fn words(&self) -> impl Iterator<Item = u32> + '_ {
        let p = &self.parts;
        let norm = p.input_offset.iter().chain(&p.input_scale).chain(&p.input_shift).map(|&v| v as u32);
        norm.chain(p.rows_z.iter().take(p.rows).flatten().map(|&v| i32::from(v) as u32))
    }

    blob_methods!();

    /// The integer coreset of a novelty blob: its rows in use must fit `N`.
    ///
    /// # Errors
    /// As [`Coreset::from_blob`], with [`Field::NoveltyWord`] for a row
    /// value outside `i16`; then as [`QCoreset::from_parts`].
    pub fn from_blob(bytes: &[u8]) -> Result<Self, BlobError> {
        let b = NoveltyBlob::parse(bytes)?;
        let rows = b.header().sizes[1] as usize;
        if rows > N {
            return Err(Field::CoresetRows { rows, capacity: N }.into());
        }
        let mut w = words_of(&b, SignalKind::QCoreset, coreset_sizes(IN))?;
        let mut p = QCoresetParts {
            input_offset: [0; IN],
            input_scale: [0; IN],
            input_shift: [0; IN],
            rows_z: [[0; IN]; N],
            rows,
        };
        let mut i = 0usize;
        for v in p.input_offset.iter_mut().chain(p.input_scale.iter_mut()).chain(p.input_shift.iter_mut()) {
            *v = next(&mut w, &mut i)? as i32;
        }
        for v in p.rows_z.iter_mut().take(rows).flatten() {
            *v = next_i16(&mut w, &mut i)?;
        }
        Ok(QCoreset::from_parts(p)?.with_ln_threshold(b.header().ln_threshold))
    }
}

impl<const H: usize, const R: usize, const C: usize> QFeatureDensity<H, R, C> {
    fn blob_header(&self, data_hash: u64, note: &str) -> NoveltyHeader {
        header(SignalKind::QFeatureDensity, [H, R, C], data_hash, note, self.threshold.get())
    }

    fn words(&self) -> impl Iterator<Item = u32> + '_ {
        let p = &self.parts;
        let wide = |v: &i16| i32::from(*v) as u32;
        p.mean
            .iter()
            .map(wide)
            .chain(p.basis.as_flattened().iter().map(|&v| v as u32))
            .chain(p.centres.as_flattened().iter().map(|&v| v as u32))
            .chain(p.precisions.as_flattened().iter().copied())
            .chain(p.offsets.iter().copied())
            .chain(core::iter::once(p.residual_precision))
    }

    blob_methods!();

    /// The integer density of a novelty blob of the same sizes.
    ///
    /// # Errors
    /// As [`Self::load_into`].
    pub fn from_blob(bytes: &[u8]) -> Result<Self, BlobError> {
        let mut d = Self::zeroed();
        d.load_into(bytes)?;
        Ok(d)
    }

    /// All zero: a valid density (every score is 0) to load into. All-zero
    /// bytes are this value, so memory set to zero (a C `static`) holds it.
    pub const fn zeroed() -> Self {
        QFeatureDensity::from_parts(QFeatureDensityParts {
            mean: [0; H],
            basis: [[0; H]; R],
            centres: [[0; R]; C],
            precisions: [[0; R]; C],
            offsets: [0; C],
            residual_precision: 0,
        })
    }

    /// Loads a novelty blob of the same sizes in place, after checking
    /// every value: on an error `self` is unchanged.
    ///
    /// # Errors
    /// As [`FeatureDensity::load_into`], with [`Field::NoveltyWord`] for a
    /// mean value outside `i16`, and [`BlobError::UnsupportedVersion`] for a
    /// version-1 blob (its integer density had a Q15 basis, Q15 centres and
    /// Q12 precisions: an arithmetic too coarse for a trained network's
    /// density, never shipped).
    pub fn load_into(&mut self, bytes: &[u8]) -> Result<(), BlobError> {
        let b = NoveltyBlob::parse(bytes)?;
        if b.version() == blob::NOVELTY_FORMAT_VERSION_1 {
            return Err(BlobError::UnsupportedVersion { found: blob::NOVELTY_FORMAT_VERSION_1 });
        }
        let words = || words_of(&b, SignalKind::QFeatureDensity, density_sizes(H, R, C));
        let (mut w, mut i) = (words()?.take(H), 0usize);
        while i < H {
            next_i16(&mut w, &mut i)?;
        }
        let (mut w, mut i) = (words()?, 0usize);
        let p = &mut self.parts;
        for v in p.mean.iter_mut() {
            *v = next_i16(&mut w, &mut i)?;
        }
        for v in p.basis.as_flattened_mut().iter_mut().chain(p.centres.as_flattened_mut()) {
            *v = next(&mut w, &mut i)? as i32;
        }
        for v in p.precisions.as_flattened_mut().iter_mut().chain(p.offsets.iter_mut()) {
            *v = next(&mut w, &mut i)?;
        }
        p.residual_precision = next(&mut w, &mut i)?;
        self.threshold = crate::network::Optional::<f32>::of(b.header().ln_threshold);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::SplitMix64;

    fn coreset(rng: &mut SplitMix64) -> Coreset<3, 8> {
        // Five rows in use; the unused ones are zero, as a loaded coreset's are.
        let rows_z =
            core::array::from_fn(|i| core::array::from_fn(|_| if i < 5 { rng.uniform(-2.0, 2.0) } else { 0.0 }));
        Coreset::from_parts(CoresetParts { input_mean: [0.5; 3], input_std: [2.0; 3], rows_z, rows: 5 }).unwrap()
    }

    fn density(rng: &mut SplitMix64) -> FeatureDensity<6, 2, 3> {
        FeatureDensity::from_parts(FeatureDensityParts {
            mean: core::array::from_fn(|_| rng.uniform(-0.5, 0.5)),
            basis: core::array::from_fn(|_| core::array::from_fn(|_| rng.uniform(-1.0, 1.0))),
            centres: core::array::from_fn(|_| core::array::from_fn(|_| rng.uniform(-1.0, 1.0))),
            precisions: core::array::from_fn(|_| core::array::from_fn(|_| rng.uniform(0.0, 9.0))),
            offsets: core::array::from_fn(|_| rng.uniform(0.0, 3.0)),
            residual_precision: 4.0,
        })
        .unwrap()
    }

    /// Writes `bytes` from `write`, checks every single-bit flip and every
    /// truncation is refused, and returns the bytes.
    fn written(len: usize, write: impl Fn(&mut [u8]) -> Result<usize, BlobError>) -> Vec<u8> {
        let mut bytes = vec![0u8; len];
        assert_eq!(write(&mut bytes), Ok(len));
        assert_eq!(write(&mut vec![0u8; len - 1]), Err(BlobError::BufferTooSmall { needed: len }));
        bytes
    }

    fn refuses_every_flip_and_cut<T>(bytes: &[u8], load: impl Fn(&[u8]) -> Result<T, BlobError>) {
        for i in 0..bytes.len() {
            for bit in 0..8 {
                let mut b = bytes.to_vec();
                b[i] ^= 1 << bit;
                assert!(load(&b).is_err(), "a flip of bit {bit} of byte {i} was accepted");
            }
            assert!(load(&bytes[..i]).is_err(), "a cut at {i} was accepted");
        }
    }

    #[test]
    fn every_signal_round_trips_and_refuses_corruption() {
        let mut rng = SplitMix64(13);
        let c = coreset(&mut rng);
        let bytes = written(c.blob_len().unwrap(), |o| c.write_blob(7, "coreset", o));
        assert_eq!(Coreset::<3, 8>::from_blob(&bytes), Ok(c.clone()));
        assert_eq!(NoveltyBlob::parse(&bytes).map(|b| b.version()), Ok(blob::NOVELTY_FORMAT_VERSION));
        // Rows in use only: a capacity of 5 holds them, 4 does not.
        assert_eq!(Coreset::<3, 5>::from_blob(&bytes).unwrap().rows(), 5);
        assert_eq!(
            Coreset::<3, 4>::from_blob(&bytes),
            Err(BlobError::InvalidField(Field::CoresetRows { rows: 5, capacity: 4 }))
        );
        assert_eq!(
            Coreset::<2, 8>::from_blob(&bytes),
            Err(BlobError::ShapeMismatch { dim: Dim::NoveltyFeatures, expected: 2, found: 3 })
        );
        assert_eq!(NoveltyBlob::parse(&bytes).unwrap().header().data_hash, 7);
        refuses_every_flip_and_cut(&bytes, Coreset::<3, 8>::from_blob);

        let d = density(&mut rng);
        let bytes = written(d.blob_len().unwrap(), |o| d.write_blob(9, "density", o));
        assert_eq!(FeatureDensity::<6, 2, 3>::from_blob(&bytes), Ok(d.clone()));
        assert!(matches!(FeatureDensity::<6, 3, 3>::from_blob(&bytes), Err(BlobError::ShapeMismatch { .. })));
        assert_eq!(
            Coreset::<6, 8>::from_blob(&bytes),
            Err(BlobError::InvalidField(Field::SignalKind { code: SignalKind::FeatureDensity as u8 }))
        );
        refuses_every_flip_and_cut(&bytes, FeatureDensity::<6, 2, 3>::from_blob);

        let qc = QCoreset::from_parts(QCoreset::quantise(&c.to_parts(), [1, -2, 3], [5, 6, 7], [4, 5, 6])).unwrap();
        let bytes = written(qc.blob_len().unwrap(), |o| qc.write_blob(1, "", o));
        assert_eq!(QCoreset::<3, 8>::from_blob(&bytes), Ok(qc.clone()));
        refuses_every_flip_and_cut(&bytes, QCoreset::<3, 8>::from_blob);

        let qd = QFeatureDensity::from_parts(QFeatureDensity::quantise(&d.to_parts()).unwrap());
        let bytes = written(qd.blob_len().unwrap(), |o| qd.write_blob(2, "q", o));
        assert_eq!(QFeatureDensity::<6, 2, 3>::from_blob(&bytes), Ok(qd.clone()));
        refuses_every_flip_and_cut(&bytes, QFeatureDensity::<6, 2, 3>::from_blob);
    }

    #[test]
    fn the_fuzzers_nan_score_is_a_typed_error() {
        // A valid density blob with extreme values whose score was NaN (the
        // fuzz target `novelty` found it; kept in its corpus).
        let mut bytes = include_bytes!("../../../fuzz/corpus/novelty/regression-nan-score.blob").to_vec();
        // The target re-fuzzes every input with its CRC fixed up; this is that one.
        let n = bytes.len() - 4;
        let crc = crate::blob::checksum(&bytes[..n]);
        bytes[n..].copy_from_slice(&crc.to_le_bytes());
        let d = FeatureDensity::<4, 2, 2>::from_blob(&bytes).unwrap();
        let s = d.score(&[0.1, -0.9, 0.5, 0.0]);
        assert!(matches!(s, Err(crate::Error::NonFiniteOutput)) || s.is_ok_and(|v| v.is_finite() && v >= 0.0), "{s:?}");
    }

    #[test]
    fn a_word_outside_i16_is_refused_with_its_position() {
        let p = QCoresetParts {
            input_offset: [0; 2],
            input_scale: [1; 2],
            input_shift: [4; 2],
            rows_z: [[3, -4]],
            rows: 1,
        };
        let c = QCoreset::from_parts(p).unwrap();
        // The same words with a row value of 40 000: a valid blob, a value no i16 holds.
        let words: Vec<u32> = c.words().enumerate().map(|(i, w)| if i == 7 { 40_000 } else { w }).collect();
        let header = c.blob_header(0, "");
        let mut bytes = vec![0u8; blob::encoded_len(&header).unwrap()];
        blob::write(&header, words, &mut bytes).unwrap();
        assert_eq!(
            QCoreset::<2, 1>::from_blob(&bytes),
            Err(BlobError::InvalidField(Field::NoveltyWord { index: 7, word: 40_000 }))
        );
    }

    #[test]
    fn a_refused_density_leaves_the_loaded_one_unchanged() {
        let mut rng = SplitMix64(21);
        let (a, b) = (density(&mut rng), density(&mut rng));
        let good = written(b.blob_len().unwrap(), |o| b.write_blob(0, "", o));
        // b's words with a negative offset, then with a NaN in the mean: valid blobs, refused values.
        let header = b.blob_header(0, "");
        let with = |at: usize, value: f32| {
            let words: Vec<u32> =
                b.words().enumerate().map(|(i, w)| if i == at { value.to_bits() } else { w }).collect();
            let mut bytes = vec![0u8; blob::encoded_len(&header).unwrap()];
            blob::write(&header, words, &mut bytes).unwrap();
            bytes
        };
        let offset = 6 + 2 * 6 + 2 * 3 + 2 * 3;
        let mut loaded = a.clone();
        let e = loaded.load_into(&with(offset + 1, -0.5)).unwrap_err();
        assert_eq!(e, BlobError::InvalidField(Field::Negative { index: offset + 1, value: -0.5 }));
        assert_eq!(loaded.load_into(&with(2, f32::NAN)), Err(BlobError::NonFiniteWeight { index: 2 }));
        assert_eq!(loaded, a);
        loaded.load_into(&good).unwrap();
        assert_eq!(loaded, b);
        // The same values through from_parts give the same errors.
        let mut parts = b.to_parts();
        parts.offsets[1] = -0.5;
        assert_eq!(FeatureDensity::from_parts(parts).unwrap_err(), e);

        let [qa, qb] = [a, b].map(|d| QFeatureDensity::from_parts(QFeatureDensity::quantise(&d.to_parts()).unwrap()));
        let header = qb.blob_header(0, "");
        let words: Vec<u32> = qb.words().enumerate().map(|(i, w)| if i == 3 { 40_000 } else { w }).collect();
        let mut bytes = vec![0u8; blob::encoded_len(&header).unwrap()];
        blob::write(&header, words, &mut bytes).unwrap();
        let mut qloaded = qa.clone();
        assert_eq!(
            qloaded.load_into(&bytes),
            Err(BlobError::InvalidField(Field::NoveltyWord { index: 3, word: 40_000 }))
        );
        assert_eq!(qloaded, qa);
        assert_eq!(QFeatureDensity::<6, 2, 3>::zeroed().score(&[7; 6]), 0);
        assert_eq!(FeatureDensity::<6, 2, 3>::zeroed().score(&[0.5; 6]), Ok(0.0));
    }

    #[test]
    fn the_calibrated_threshold_travels_in_the_blob_and_version_1_still_reads() {
        let mut rng = SplitMix64(5);
        let d = density(&mut rng).with_ln_threshold(Some(4.25));
        let bytes = written(d.blob_len().unwrap(), |o| d.write_blob(3, "t", o));
        let back = FeatureDensity::<6, 2, 3>::from_blob(&bytes).unwrap();
        assert_eq!((back.ln_threshold(), back.clone()), (Some(4.25), d.clone()));
        assert_eq!(NoveltyBlob::parse(&bytes).unwrap().header().ln_threshold, Some(4.25));
        refuses_every_flip_and_cut(&bytes, FeatureDensity::<6, 2, 3>::from_blob);
        let c = coreset(&mut rng).with_ln_threshold(Some(-1.5));
        let cbytes = written(c.blob_len().unwrap(), |o| c.write_blob(0, "", o));
        assert_eq!(Coreset::<3, 8>::from_blob(&cbytes).unwrap().ln_threshold(), Some(-1.5));
        // A non-finite threshold is never written.
        let bad = d.clone().with_ln_threshold(Some(f32::NAN));
        let e = bad.write_blob(0, "", &mut vec![0; 4096]).unwrap_err();
        assert!(matches!(e, BlobError::InvalidField(Field::SafeThreshold { value }) if value.is_nan()), "{e:?}");
        // Version 1: the same header without the threshold, the same payload.
        let header = d.blob_header(3, "t");
        let wire = NoveltyHeader { ln_threshold: None, ..header };
        let mut buf = [0u8; 128];
        let mut v1 = postcard::to_slice(&blob::v1_wire(&wire), &mut buf).unwrap().to_vec();
        let v2_head = postcard::to_slice(&(header.wire(), header.ln_threshold), &mut buf).unwrap().len();
        v1.extend_from_slice(&bytes[v2_head..bytes.len() - 4]);
        let crc = crate::blob::checksum(&v1);
        v1.extend_from_slice(&crc.to_le_bytes());
        let old = FeatureDensity::<6, 2, 3>::from_blob(&v1).unwrap();
        assert_eq!(old.ln_threshold(), None);
        assert_eq!(old.to_parts(), d.to_parts());
    }
}
