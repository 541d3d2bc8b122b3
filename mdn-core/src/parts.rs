//! A network's storage as plain data, and the one constructor that checks
//! it: [`NetworkParts`] and [`crate::Network::from_parts`].
//!
//! [`crate::Network`] keeps its weights private, so that every network in
//! memory passed the loader's checks: it comes from [`crate::Network::load_into`]
//! (a validated blob), from [`crate::Network::zeroed`], or from
//! [`crate::Network::from_parts`], which makes the same checks in a
//! `const fn` (so the flash `static`s [`crate::codegen`] writes are checked
//! by the compiler). The parts name the stored layout: each `*_tiled`
//! array holds a layer's `inputs × outputs` weights in the tiled layout of
//! [`crate::layout`] (its array shape only fixes the size: `w1_tiled[i][j]`
//! is not the weight from input `i` to output `j`; [`crate::layout::tiled_index`]
//! says where that one is).

use crate::blob::{Metadata, Section};
use crate::{BlobError, Field};

/// Everything a [`crate::Network`] stores, as public fields, for
/// [`crate::Network::from_parts`] (the loader's checks, in a `const fn`) and
/// [`crate::Network::to_parts`]. Each `*_tiled` array holds a layer's
/// `inputs × outputs` weights in the tiled layout of [`crate::layout`]: its
/// shape only fixes the size, so `w1_tiled[i][j]` is not the weight from
/// input `i` to output `j` ([`crate::layout::tiled_index`] says where that
/// one is).
#[derive(Clone, Debug, PartialEq)]
pub struct NetworkParts<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize> {
    /// Mean of each raw input feature (z-score).
    pub input_mean: [f32; IN],
    /// Standard deviation of each raw input feature (> 0).
    pub input_std: [f32; IN],
    /// Output de-normalisation mean (0 when outputs were not normalised).
    pub output_mean: [f32; D],
    /// Output de-normalisation std (> 0; 1 when outputs were not normalised).
    pub output_std: [f32; D],
    /// First layer weights (`IN × H1`), tiled.
    pub w1_tiled: [[f32; H1]; IN],
    /// First layer biases.
    pub b1: [f32; H1],
    /// Second layer weights (`H1 × H2`), tiled.
    pub w2_tiled: [[f32; H2]; H1],
    /// Second layer biases.
    pub b2: [f32; H2],
    /// Mixture-logit head weights (`H2 × K`), tiled.
    pub logit_w_tiled: [[f32; K]; H2],
    /// Mixture-logit head biases.
    pub logit_b: [f32; K],
    /// Mean head weights (`H2 × K·D`, output `k·D + d` is μ_kd), tiled.
    pub mean_w_tiled: [[[f32; D]; K]; H2],
    /// Mean head biases, `[k][d]`.
    pub mean_b: [[f32; D]; K],
    /// Raw-variance head weights (`H2 × K·D`, like the means), tiled.
    pub var_w_tiled: [[[f32; D]; K]; H2],
    /// Raw-variance head biases, `[k][d]`.
    pub var_b: [[f32; D]; K],
    /// σ_max of paper eq. 3 (normalised units; finite, > 0).
    pub sigma_max: f32,
    /// Calibrated safe-mode threshold on ln(explained variance), if any (finite).
    pub safe_threshold: Option<f32>,
    /// Provenance.
    pub meta: Metadata,
}

impl<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize> NetworkParts<IN, H1, H2, K, D> {
    /// The parts of [`crate::Network::zeroed`]: zero weights, unit
    /// normalisation, σ_max = 5, no threshold.
    pub const fn zeroed() -> Self {
        NetworkParts {
            input_mean: [0.0; IN],
            input_std: [1.0; IN],
            output_mean: [0.0; D],
            output_std: [1.0; D],
            w1_tiled: [[0.0; H1]; IN],
            b1: [0.0; H1],
            w2_tiled: [[0.0; H2]; H1],
            b2: [0.0; H2],
            logit_w_tiled: [[0.0; K]; H2],
            logit_b: [0.0; K],
            mean_w_tiled: [[[0.0; D]; K]; H2],
            mean_b: [[0.0; D]; K],
            var_w_tiled: [[[0.0; D]; K]; H2],
            var_b: [[0.0; D]; K],
            sigma_max: 5.0,
            safe_threshold: None,
            meta: Metadata::UNTRAINED,
        }
    }

    /// The payload sections, in [`Section::ALL`] order (the blob's).
    pub(crate) const fn sections(&self) -> [&[f32]; crate::blob::SECTION_COUNT] {
        [
            &self.input_mean,
            &self.input_std,
            &self.output_mean,
            &self.output_std,
            self.w1_tiled.as_flattened(),
            &self.b1,
            self.w2_tiled.as_flattened(),
            &self.b2,
            self.logit_w_tiled.as_flattened(),
            &self.logit_b,
            self.mean_w_tiled.as_flattened().as_flattened(),
            self.mean_b.as_flattened(),
            self.var_w_tiled.as_flattened().as_flattened(),
            self.var_b.as_flattened(),
        ]
    }

    /// The loader's checks, in its order: σ_max and the threshold, then
    /// every payload value finite (its index counted over the sections in
    /// payload order, as [`BlobError::NonFiniteWeight`] counts it), then
    /// both standard deviations > 0.
    pub(crate) const fn check(&self) -> Result<(), BlobError> {
        if !(self.sigma_max.is_finite() && self.sigma_max > 0.0) {
            return Err(BlobError::InvalidField(Field::SigmaMax { value: self.sigma_max }));
        }
        if let Some(t) = self.safe_threshold {
            if !t.is_finite() {
                return Err(BlobError::InvalidField(Field::SafeThreshold { value: t }));
            }
        }
        if self.meta.note.len as usize > crate::blob::NOTE_CAPACITY {
            return Err(BlobError::InvalidField(Field::Note { len: self.meta.note.len }));
        }
        let sections = self.sections();
        let mut base = 0usize;
        let mut rest: &[&[f32]] = &sections;
        while let [section, tail @ ..] = rest {
            if let Some(i) = first_non_finite(section) {
                return Err(BlobError::NonFiniteWeight { index: base.saturating_add(i) });
            }
            base = base.saturating_add(section.len());
            rest = tail;
        }
        if let Some((index, value)) = first_non_positive(&self.input_std) {
            return Err(BlobError::InvalidField(Field::NormStd { section: Section::InputStd, index, value }));
        }
        if let Some((index, value)) = first_non_positive(&self.output_std) {
            return Err(BlobError::InvalidField(Field::NormStd { section: Section::OutputStd, index, value }));
        }
        Ok(())
    }
}

/// The position of the first NaN or ±∞ in `v`.
pub(crate) const fn first_non_finite(mut v: &[f32]) -> Option<usize> {
    let mut i = 0usize;
    while let [x, rest @ ..] = v {
        if !x.is_finite() {
            return Some(i);
        }
        i = i.saturating_add(1);
        v = rest;
    }
    None
}

/// The first value of `v` that is not > 0, with its position.
pub(crate) const fn first_non_positive(mut v: &[f32]) -> Option<(usize, f32)> {
    let mut i = 0usize;
    while let [x, rest @ ..] = v {
        if *x <= 0.0 || x.is_nan() {
            return Some((i, *x));
        }
        i = i.saturating_add(1);
        v = rest;
    }
    None
}

#[cfg(test)]
mod tests {
    use crate::blob::{Note, NOTE_CAPACITY};
    use crate::{BlobError, Field, Network, NetworkParts};

    /// A note may fill its capacity, not one byte more.
    #[test]
    fn a_full_note_is_valid_and_a_longer_one_is_not() {
        let full = Note::new(&"n".repeat(NOTE_CAPACITY + 5));
        assert_eq!(usize::from(full.len), NOTE_CAPACITY);
        let mut parts = NetworkParts::<1, 2, 2, 1, 1>::zeroed();
        parts.meta.note = full;
        assert!(Network::from_parts(parts.clone()).is_ok());
        parts.meta.note.len = NOTE_CAPACITY as u8 + 1;
        let e = Network::from_parts(parts).err();
        assert_eq!(e, Some(BlobError::InvalidField(Field::Note { len: NOTE_CAPACITY as u8 + 1 })));
    }
}
